#!/usr/bin/env bash
# Multi-host integration test: every Tessera process on a host of its own (a
# network namespace with its own /dev/shm), hosts joined by veth pairs to a bridge
# that lives in a namespace of its own, addresses 10.77.0.0/24 that exist only
# inside those namespaces.
#
#   s1 10.77.0.11  laser A (Intel lab log)      fu 10.77.0.21  fusion
#   s2 10.77.0.12  laser B (Freiburg 079 log)   gw 10.77.0.31  gateway (HTTP on its 127.0.0.1)
#   ds 10.77.0.2   fastdds discovery server (discovery-server run only)
#
# Four runs, each with fresh processes; in every run both lasers publish at the
# same time, as real sensors do:
#   0. the references: laser A alone and laser B alone, each to its own fusion and
#      gateway (two domains at once), no faults;
#   1. multicast discovery (deploy/profiles/lan.xml), no faults;
#   2. multicast discovery with faults;
#   3. discovery server (deploy/profiles/discovery-server.xml) with the same faults.
# Faults (nftables; this kernel has no netem): 20% loss both ways on s1 all along,
# s1's link down for 3 s (laser A cut off, laser B not), then a partition
# {s1, s2} | {fu, gw, ds} at the bridge for 3 s (both cut off), then healed; in
# run 3 the bridge also drops every multicast frame, so discovery must use the
# server. Nothing may cross a fault, a sensor cut off must be reported stale in
# /api/status and then recovered.
#
# Nothing accepted may be lost: each laser's writer keeps 16 models
# (dds/DdsContext.cc), which at RATE_HZ = 2 outlast a 3 s outage by 5 s, the time
# reliable delivery has to bring the backlog in once the link is back; a write
# that still timed out is a dropped scan, printed by the laser and failed here
# ("write timeouts 0"). Fusion runs --overflow back-pressure,
# so it never drops a sample it received either (samples_dropped 0 is checked).
#
# What "the same map" means when the arrival order differs. Fusion adds each
# model's log-odds delta d to a cell and clamps: L <- clamp(L + d, -c, c), with
# c = clamp_log_odds = 7 (fusion/GridFuser.h). Let f_d(x) = clamp(x + d, -c, c).
#   (a) f_d is monotone and 1-Lipschitz: a difference between two runs' values of a
#       cell never grows under later deltas.
#   (b) Deltas of the same sign commute: f_b(f_a(x)) = f_a(f_b(x)) = clamp(x + a + b)
#       when a b >= 0 (up to float rounding).
#   (c) Deltas of opposite signs commute up to min(|a|, |b|): with a > 0 > b,
#       |f_b(f_a(x)) - f_a(f_b(x))| <= min(a, |b|) (by cases: an inner clamp at +c
#       costs at most a and leaves the other order at most |b| away, and the same at
#       -c; with no inner clamp both are x + a + b).
# Each sensor's own models reach fusion in order (reliable, and fusion's sequence
# rule), so one arrival order turns into another by swapping adjacent models of
# different sensors, once per pair (i, j) of A's and B's models whose order
# differs. By (a)-(c), for a cell:
#   |L_run1 - L_run2| <= min(2c, sum over those pairs with a_i b_j < 0 of min(|a_i|, |b_j|))
# so a cell one sensor alone observed has the same value in fusion, bit for bit,
# whatever the order (as long as fusion evicts none of them: these scans stay well
# inside its eviction radius); a cell both observed can differ, and the partition makes the bound the
# whole clamp range here: about 6 models of each sensor (3 s at 2 Hz) queue behind
# it and arrive interleaved in any order, up to 36 pairs per cell. The check
# (map_compare, multihost_lib.sh and multihost_maps.py, on /map.png: one palette
# index per cell, docs/tiles.md):
#   - the cells observed are exactly those either reference observed;
#   - a cell only one reference observed has that reference's index, or one step
#     beside it: the gateway's copy is rebuilt from per-publication deltas
#     (value now - value then, added again) in a wavelet tree whose coarse
#     coefficients the other sensor's cells share, which rounds differently with
#     another mix, and a value on a palette step's edge can move by one step
#     (tests/integration/GatewayPersistenceTest.cc allows the same);
#   - a cell both observed is observed (any index: within 2c);
# with counts of the cells in each class, and of the shared cells whose index
# differs from the fault-free run, in the log.
#
# Needs root, ip netns, nft, curl, python3, the shared data and, for run 3,
# fastdds (fastdds-tools). Without them it prints SKIP and exits 77 (CTest's
# SKIP_RETURN_CODE). Everything it made is removed on exit, failure included.
#
#   bash tests/deploy/multihost_test.sh --tessera build/app/tessera \
#        --profiles deploy/profiles --data ../shared/data [--scans 40] [--keep-logs]
set -euo pipefail

source "$(dirname "${BASH_SOURCE[0]}")/multihost_lib.sh"
multihost_args multihost "$@"
for tool in ip nft curl python3 sha256sum; do
  command -v "$tool" >/dev/null || skip "needs $tool (deploy/install-deps.sh installs it)"
done
command -v fastdds >/dev/null && command -v fast-discovery-server >/dev/null ||
  skip "needs fastdds and fast-discovery-server (Debian package fastdds-tools)"
LOG_A="$DATA/intel-lab/intel-corrected.log.gz"
LOG_B="$DATA/fr079/freiburg-079-corrected.log.gz"
for f in "$LOG_A" "$LOG_B"; do [ -f "$f" ] || skip "needs $f"; done

P="tsr$$"  # namespace names unique to this run
NS=(sw s1 s2 fu gw ds)
WORK="$(mktemp -d "/tmp/tessera-multihost-$$-XXXX")"
DOMAIN=6
source "$(dirname "${BASH_SOURCE[0]}")/checks.sh"

trap teardown EXIT
trap 'exit 130' INT TERM

# The probe doubles as the check that ip netns works here at all (containers without CAP_SYS_ADMIN: no).
ip netns add "$(ns sw)" 2>/dev/null || skip "ip netns add failed (no CAP_SYS_ADMIN or no netns support)"

# ---------------------------------------------------------------- status
sensor_fused() { json "sum(s['samples_fused'] for s in j.get('sensors',[]) if s['sensor_id']=='$1')"; }
sensor_fused_is() { [ "$(sensor_fused "$1")" = "$2" ]; }
each_fused_at_least() {  # each_fused_at_least N: laser-a and laser-b N samples each
  local id n
  for id in laser-a laser-b; do n="$(sensor_fused "$id")"; [ -n "$n" ] && [ "$n" -ge "$1" ] || return 1; done
}
sensor_stale() { [ "$(json "[s.get('stale') for s in j.get('sensors',[]) if s['sensor_id']=='$1']")" = "[true]" ]; }
sensor_fresh() { [ "$(json "[s.get('stale') for s in j.get('sensors',[]) if s['sensor_id']=='$1']")" = "[false]" ]; }

# ---------------------------------------------------------------- faults
loss_on() {  # 20% of packets dropped each way on a host's eth0
  ip netns exec "$(ns "$1")" nft -f - <<EOF
table inet tessera_loss {
  chain out { type filter hook output priority 0; oifname "eth0" numgen random mod 100 < 20 counter drop; }
  chain in { type filter hook input priority 0; iifname "eth0" numgen random mod 100 < 20 counter drop; }
}
EOF
}
loss_off() { ip netns exec "$(ns "$1")" nft delete table inet tessera_loss; }
dropped() {  # dropped NS TABLE: packets its counters dropped
  ip netns exec "$(ns "$1")" nft list table $2 | awk '/counter packets/ { for (i = 1; i < NF; i++) if ($i == "packets") n += $(i + 1) } END { print n + 0 }'
}
link_down() { ip -n "$(ns "$1")" link set eth0 down; }
link_up() {
  ip -n "$(ns "$1")" link set eth0 up
  ip -n "$(ns "$1")" route replace 224.0.0.0/4 dev eth0  # went with the link
}
partition() {  # the sensors' side and the rest cannot reach each other; each side still works
  ip netns exec "$(ns sw)" nft -f - <<'EOF'
table bridge tessera_partition {
  chain forward_between_sides {
    type filter hook forward priority 0;
    iifname { "p-s1", "p-s2" } oifname { "p-fu", "p-gw", "p-ds" } counter drop
    iifname { "p-fu", "p-gw", "p-ds" } oifname { "p-s1", "p-s2" } counter drop
  }
}
EOF
}
heal() { ip netns exec "$(ns sw)" nft delete table bridge tessera_partition; }
no_multicast() {  # the switch forwards no multicast frame: discovery has to use the server
  ip netns exec "$(ns sw)" nft -f - <<'EOF'
table bridge tessera_no_multicast {
  chain forward_multicast { type filter hook forward priority 0; meta pkttype { broadcast, multicast } ether type ip counter drop; }
}
EOF
}
fused() { json 'j.get("samples_fused",0)'; }
now_ms() { date +%s%3N; }
sleep_until_ms() { local d=$(( $1 - $(now_ms) )); [ "$d" -le 0 ] || sleep "$(printf '%d.%03d' $((d / 1000)) $((d % 1000)))"; }
# outage SENSOR MS: watches /api/status while a fault already in place lasts MS
# milliseconds from now, and returns at that moment (the caller then removes the
# fault). FUSED_FROZEN=1 when fusion's count of SENSOR's samples did not move between
# the first read 1.3 s in and the last one (fusion publishes its status once a
# second, so both describe moments inside the fault; the other laser may go on);
# STALE_SEEN=1 when SENSOR was reported stale.
outage() {
  local sensor="$1" t0 end f1="" f2="" st
  t0="$(now_ms)" end=$(( $(now_ms) + $2 ))
  STALE_SEEN=0 FUSED_FROZEN=0
  sleep_until_ms $((t0 + 1300))
  while [ $(( $(now_ms) + 400 )) -lt "$end" ]; do
    st="$(json "[sum(s['samples_fused'] for s in j.get('sensors',[]) if s['sensor_id']=='$sensor'), [s.get('stale') for s in j.get('sensors',[]) if s['sensor_id']=='$sensor']]")"
    [ -n "$f1" ] || f1="${st%%,*}"
    f2="${st%%,*}"
    [ "${st#*, }" = "[true]]" ] && STALE_SEEN=1
    sleep 0.1
  done
  sleep_until_ms "$end"
  [ -n "$f1" ] && [ "$f1" = "$f2" ] && FUSED_FROZEN=1
  log "$sensor cut off: status ${f1#[} fused 1.3 s in, ${f2#[} at the end"
}
# stale_lag SENSOR: after the fault is gone, /api/status still describes fusion as
# it was up to 1 s ago (status at 1 Hz): a stale flag raised near the end of the
# fault shows there. Polls 1.5 s more for it.
stale_lag() {
  local end=$(( $(now_ms) + 1500 ))
  while [ "$STALE_SEEN" -eq 0 ] && [ "$(now_ms)" -lt "$end" ]; do
    sensor_stale "$1" && STALE_SEEN=1
    sleep 0.1
  done
}

# ---------------------------------------------------------------- one run
# laser HOST TAG NAME LOG ID DDS...: a laser replaying LOG at RATE_HZ as sensor ID.
laser() {
  local h="$1" tag="$2" name="$3" logf="$4" id="$5"; shift 5
  run_on "$h" "$tag-$name" "$TESSERA" laser --source log --log "$logf" --sensor-id "$id" \
    --replay recorded --max-scans "$SCANS" "$@"
}
# fusion TAG NAME DDS...: a fusion that never drops what it received (the header).
fusion() {
  local tag="$1" name="$2"; shift 2
  run_on fu "$tag-$name" "$TESSERA" fusion --overflow back-pressure "$@"
}
# laser_done TAG NAME: waits for a laser's exit; checks its status and that it
# published every scan without a write timeout (a dropped scan).
laser_done() {
  local pid; pid="$(cat "$WORK/$1-$2.pid")"
  wait_for 90 exited "$pid" || { log "$2 did not finish"; return 1; }
  check "$1: $2 exited with status 0" wait "$pid"
  check "$1: $2 published $SCANS scans without a write timeout" \
    grep -q "published $SCANS, .*write timeouts 0)" "$WORK/$1-$2.log"
}
# all_fused TAG ID...: fusion fused every scan of each sensor, and dropped nothing.
all_fused() {
  local tag="$1" id; shift
  for id in "$@"; do
    check "$tag: fusion fused all $SCANS scans of $id" \
      wait_for 30 sensor_fused_is "$id" "$SCANS"
  done
  check "$tag: fusion dropped no sample it received" [ "$(json 'j.get("samples_dropped")')" = 0 ]
  check "$tag: fusion rejected nothing" [ "$(json 'j.get("samples_rejected")')" = 0 ]
}

# references: laser A to fusion and gateway on one domain (gateway port 8080),
# laser B to another fusion and gateway on the next (8081), at the same time, no
# faults. Leaves the maps in $WORK/map-ref-a.png and $WORK/map-ref-b.png.
references() {
  local tag=ref t0; t0=$(date +%s)
  unset ROS_DISCOVERY_SERVER
  local da=$((DOMAIN + 1)) db=$((DOMAIN + 2))
  DOMAIN=$db
  log "run $tag: laser A and laser B each alone (domains $da, $db)"
  fusion "$tag" fusion-a --domain "$da" --profile "$PROFILES/lan.xml"
  fusion "$tag" fusion-b --domain "$db" --profile "$PROFILES/lan.xml"
  run_on gw "$tag-gateway-a" "$TESSERA" gateway --domain "$da" --profile "$PROFILES/lan.xml" --port 8080
  run_on gw "$tag-gateway-b" "$TESSERA" gateway --domain "$db" --profile "$PROFILES/lan.xml" --port 8081
  for g in a b; do
    wait_for 20 grep -qs "^http://" "$WORK/$tag-gateway-$g.log" || { log "gateway $g did not start"; return 1; }
  done
  laser s1 "$tag" laser-a "$WORK/a.log" laser-a --domain "$da" --profile "$PROFILES/lan.xml"
  laser s2 "$tag" laser-b "$WORK/b.log" laser-b --domain "$db" --profile "$PROFILES/lan.xml"
  laser_done "$tag" laser-a
  laser_done "$tag" laser-b
  GW_PORT=8080; all_fused "$tag-a" laser-a
  check "$tag: laser A's map settled" settle_map "$WORK/map-ref-a.png"
  GW_PORT=8081; all_fused "$tag-b" laser-b
  check "$tag: laser B's map settled" settle_map "$WORK/map-ref-b.png"
  GW_PORT=8080
  for h in s1 s2 fu gw; do kill_host_processes "$h"; done
  log "run $tag: done in $(( $(date +%s) - t0 )) s"
}

# run MODE FAULTS: MODE multicast|server, FAULTS none|all. Both lasers at once.
# Leaves the map in $WORK/map-$MODE-$FAULTS.png and the status in
# $WORK/status-$MODE-$FAULTS.json.
run() {
  local mode="$1" faults="$2" tag="$1-$2"
  local t0; t0=$(date +%s)
  local profile=(--profile "$PROFILES/lan.xml")
  if [ "$mode" = server ]; then
    profile=(--profile "$PROFILES/discovery-server.xml" --profile-name tessera-discovery-env)
    export ROS_DISCOVERY_SERVER=10.77.0.2:11811
    no_multicast
    # setsid: the fastdds script and the fast-discovery-server it starts share a
    # group and a namespace; both are stopped by PID from `ip netns pids`.
    run_on ds "$tag-discovery" setsid fastdds discovery -i 0 -l 10.77.0.2 -p 11811
  else
    unset ROS_DISCOVERY_SERVER
  fi
  DOMAIN=$((DOMAIN + 1))  # a fresh domain per run: nothing of the previous run can match
  local dds=(--domain "$DOMAIN" "${profile[@]}")
  log "run $tag: start fusion and gateway ($mode discovery)"
  fusion "$tag" fusion "${dds[@]}"
  run_on gw "$tag-gateway" "$TESSERA" gateway "${dds[@]}" --port 8080
  wait_for 20 grep -qs "^http://" "$WORK/$tag-gateway.log" || { log "gateway did not start"; cat "$WORK/$tag-gateway.log"; return 1; }
  # A trace of fusion's counters once a second, for the log of a failed run.
  ( while sleep 1; do
      printf '%s %s\n' "$(( $(date +%s) - t_start ))" \
        "$(json '[j.get("samples_received"), j.get("samples_fused"), [(s["sensor_id"], s["samples_fused"], s.get("stale")) for s in j.get("sensors", [])]]')"
    done ) >"$WORK/trace-$tag.log" 2>&1 &
  TRACER=$!

  # Both lasers at once; with faults, 20% loss on s1 all along.
  [ "$faults" = all ] && loss_on s1
  laser s1 "$tag" laser-a "$WORK/a.log" laser-a "${dds[@]}"
  laser s2 "$tag" laser-b "$WORK/b.log" laser-b "${dds[@]}"
  if [ "$faults" = all ]; then
    # Each laser heard first (laser A's discovery goes through the loss), so that
    # each fault cuts off a sensor fusion knows.
    wait_for 60 each_fused_at_least 3 || { log "a laser was not heard: $(json 'j.get("sensors")')"; return 1; }
    # s1's link down for 3 s: laser A cut off, laser B goes on.
    log "run $tag: s1 link down for 3 s"
    link_down s1
    outage laser-a 3000
    link_up s1
    log "run $tag: s1 link up"
    stale_lag laser-a
    check "$tag: nothing from laser A reached fusion while s1's link was down" [ "$FUSED_FROZEN" -eq 1 ]
    check "$tag: laser-a reported stale for its link-down (status up to 1 s late)" [ "$STALE_SEEN" -eq 1 ]
    check "$tag: laser-a reported recovered once its link was back" wait_for 15 sensor_fresh laser-a
    # The partition cuts both lasers off.
    log "run $tag: partition {s1,s2} | {fu,gw,ds} for 3 s"
    partition
    outage laser-b 3000
    local cut; cut="$(dropped sw "bridge tessera_partition")"  # a few ms: nft only
    heal
    log "run $tag: partition healed"
    stale_lag laser-b
    check "$tag: nothing from laser B crossed the partition ($cut frames dropped)" \
      test "$FUSED_FROZEN" -eq 1 -a "$cut" -gt 0
    check "$tag: laser-b reported stale for the partition (status up to 1 s late)" [ "$STALE_SEEN" -eq 1 ]
    check "$tag: laser-b reported recovered once it healed" wait_for 15 sensor_fresh laser-b
    check "$tag: laser-a recovered from the partition too" wait_for 15 sensor_fresh laser-a
  fi
  laser_done "$tag" laser-a
  laser_done "$tag" laser-b
  if [ "$faults" = all ]; then
    local lost; lost="$(dropped s1 "inet tessera_loss")"
    check "$tag: the 20% loss rules dropped packets on s1 ($lost)" [ "$lost" -gt 0 ]
    loss_off s1
  fi
  all_fused "$tag" laser-a laser-b
  check "$tag: the map settled (read twice, 1 s apart, the same)" settle_map "$WORK/map-$tag.png"
  http_get /api/status >"$WORK/status-$tag.json" || true
  check "$tag: two sensors seen" [ "$(json 'j.get("sensors_seen")')" = 2 ]

  kill "$TRACER" 2>/dev/null; wait "$TRACER" 2>/dev/null || true
  TRACER=""
  for h in s1 s2 fu gw ds; do kill_host_processes "$h"; done
  check "$tag: fusion stopped cleanly" grep -q "tessera fusion: stopping" "$WORK/$tag-fusion.log"
  if [ "$mode" = server ]; then
    local mc; mc="$(dropped sw "bridge tessera_no_multicast")"
    log "run $tag: the switch dropped $mc multicast frames: discovery went through the server"
    ip netns exec "$(ns sw)" nft delete table bridge tessera_no_multicast
  fi
  log "run $tag: done in $(( $(date +%s) - t0 )) s"
}

within_bound() {  # within_bound TAG: its map against the references (the header's rule)
  local out rc=0
  out="$(map_compare ${2:+--base "$WORK/map-$2.png"} "$WORK/map-$1.png" \
    "$WORK/map-ref-a.png" "$WORK/map-ref-b.png")" || rc=$?
  log "$1: $out"
  return "$rc"
}

setup_hosts s1:10.77.0.11 s2:10.77.0.12 fu:10.77.0.21 gw:10.77.0.31 ds:10.77.0.2
paced_log "$LOG_A" "$WORK/a.log"
paced_log "$LOG_B" "$WORK/b.log"
log "hosts up: $(ip netns list | grep -c "^$P-") namespaces; $SCANS scans per laser at $RATE_HZ Hz, both at once"

references
run multicast none
known_cells() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["map"]["known_cells"])' "$1"; }
check "the fault-free map is not empty (more than 20000 known cells; 40 + 40 scans make about 80000)" \
  test "$(known_cells "$WORK/status-multicast-none.json")" -gt 20000
check "fault-free, both lasers at once: the map is within the bound of the references" within_bound multicast-none
run multicast all
check "multicast with faults: the map is within the bound of the references" within_bound multicast-all multicast-none
run server all
check "discovery server with faults: the map is within the bound of the references" within_bound server-all multicast-none

log "multihost: $PASS passed, $FAIL failed in $(( $(date +%s) - t_start )) s"
[ "$FAIL" -eq 0 ]
