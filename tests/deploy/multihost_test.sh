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
# Three runs, each with fresh processes:
#   1. multicast discovery (deploy/profiles/lan.xml), no faults: the reference map;
#   2. multicast discovery with faults;
#   3. discovery server (deploy/profiles/discovery-server.xml) with the same faults.
# Faults (nftables; this kernel has no netem): 20% loss both ways on s1 while laser A
# publishes, s1's link down for 3 s in the middle of it, and a partition
# {s1, s2} | {fu, gw, ds} at the bridge for 3 s while laser B publishes, then healed;
# in run 3 the bridge also drops every multicast frame, so discovery must use the
# server. Nothing may cross a fault, the sensor cut off must be reported stale in
# /api/status and then recovered (when the status has per-sensor "stale" flags).
# Reliable QoS must make the faulted maps equal to the reference, cell for cell:
# the finest-zoom tiles (8-bit palette PNGs, deterministic encoding) must hash the
# same. The lasers publish one after the other because fused log-odds are clamped
# per sample (GridFuser): where two sensors overlap, their interleaving changes
# the map, so with both at once not even two fault-free runs would agree.
#
# Needs root, ip netns, nft, curl, python3, the shared data and, for run 3,
# fastdds (fastdds-tools). Without them it prints SKIP and exits 77 (CTest's
# SKIP_RETURN_CODE). Everything it made is removed on exit, failure included.
#
#   bash tests/deploy/multihost_test.sh --tessera build/app/tessera \
#        --profiles deploy/profiles --data ../shared/data [--scans 40] [--keep-logs]
set -euo pipefail

TESSERA="" PROFILES="" DATA="" SCANS=40 RATE_HZ=3 KEEP_LOGS=0
while [ $# -gt 0 ]; do
  case "$1" in
    --tessera) TESSERA="$2"; shift 2 ;;
    --profiles) PROFILES="$2"; shift 2 ;;
    --data) DATA="$2"; shift 2 ;;
    --scans) SCANS="$2"; shift 2 ;;
    --keep-logs) KEEP_LOGS=1; shift ;;
    *) echo "multihost: unknown argument $1" >&2; exit 2 ;;
  esac
done

skip() { echo "SKIP: multihost: $*"; exit 77; }
[ -x "$TESSERA" ] || { echo "multihost: --tessera must name the tessera binary" >&2; exit 2; }
[ -f "$PROFILES/lan.xml" ] || { echo "multihost: --profiles must name deploy/profiles" >&2; exit 2; }
[ "$(id -u)" -eq 0 ] || skip "needs root for network namespaces (run as root, e.g. in CI)"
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
PASS=0 FAIL=0 DOMAIN=6
t_start=$(date +%s)

ns() { echo "$P-$1"; }
log() { printf '[%3ds] %s\n' "$(( $(date +%s) - t_start ))" "$*"; }
check() {  # check "what" COMMAND...: counts and prints one assertion
  local what="$1"; shift
  if "$@"; then PASS=$((PASS + 1)); log "ok: $what"; else FAIL=$((FAIL + 1)); log "FAILED: $what"; fi
}

kill_host_processes() {  # every process in one namespace, by PID: TERM, then KILL
  local n; n="$(ns "$1")"
  ip netns list 2>/dev/null | grep -qw "$n" || return 0
  local pids; pids="$(ip netns pids "$n" 2>/dev/null || true)"
  [ -n "$pids" ] || return 0
  kill $pids 2>/dev/null || true
  for _ in $(seq 50); do
    pids="$(ip netns pids "$n" 2>/dev/null || true)"
    [ -z "$pids" ] && return 0
    sleep 0.1
  done
  kill -9 $pids 2>/dev/null || true
}

teardown() {
  local rc=$?
  set +e
  for h in "${NS[@]}"; do kill_host_processes "$h"; done
  sleep 0.2
  for h in "${NS[@]}"; do
    ip netns list 2>/dev/null | grep -qw "$(ns "$h")" && ip netns del "$(ns "$h")"
  done
  # The hosts' /dev/shm were folders under $WORK (bind-mounted in their own mount
  # namespaces): Fast DDS's segments and locks go with them.
  if [ "$rc" -ne 0 ]; then
    for f in "$WORK"/*.log; do [ -f "$f" ] && { echo "== ${f##*/}"; tail -n 8 "$f"; }; done
  fi
  if [ "$KEEP_LOGS" -eq 1 ] || [ "$rc" -ne 0 ]; then
    rm -rf "$WORK"/shm
    log "logs kept in $WORK"
  else
    rm -rf "$WORK"
  fi
  local left; left="$(ip netns list 2>/dev/null | grep -c "^$P-" || true)"
  [ "$left" -eq 0 ] || echo "multihost: WARNING: $left namespaces left behind" >&2
  exit "$rc"
}
trap teardown EXIT
trap 'exit 130' INT TERM

# The probe doubles as the check that ip netns works here at all (containers without CAP_SYS_ADMIN: no).
ip netns add "$(ns sw)" 2>/dev/null || skip "ip netns add failed (no CAP_SYS_ADMIN or no netns support)"

# ---------------------------------------------------------------- topology
setup_hosts() {
  local sw; sw="$(ns sw)"
  ip -n "$sw" link set lo up
  ip -n "$sw" link add br0 type bridge
  ip -n "$sw" link set br0 up
  local h addr
  for spec in s1:10.77.0.11 s2:10.77.0.12 fu:10.77.0.21 gw:10.77.0.31 ds:10.77.0.2; do
    h="${spec%%:*}" addr="${spec#*:}"
    ip netns add "$(ns "$h")"
    ip -n "$(ns "$h")" link set lo up
    ip link add eth0 netns "$(ns "$h")" type veth peer name "p-$h" netns "$sw"
    ip -n "$sw" link set "p-$h" master br0 up
    ip -n "$(ns "$h")" addr add "$addr/24" dev eth0
    ip -n "$(ns "$h")" link set eth0 up
    ip -n "$(ns "$h")" route add 224.0.0.0/4 dev eth0
    mkdir -p "$WORK/shm/$h"
  done
}

# run_on HOST NAME CMD...: starts CMD on HOST in the background, output in $WORK/NAME.log,
# with the host's own /dev/shm. Prints nothing; the PID is in $WORK/NAME.pid.
run_on() {
  local h="$1" name="$2"; shift 2
  # ip netns exec gives every command a mount namespace of its own: the bind mount stays in it.
  ip netns exec "$(ns "$h")" sh -c 'mount --bind "$0" /dev/shm && exec "$@"' "$WORK/shm/$h" "$@" \
    >"$WORK/$name.log" 2>&1 &
  echo $! >"$WORK/$name.pid"
}

http_get() {  # http_get PATH: from the gateway host's loopback
  ip netns exec "$(ns gw)" curl -sf --max-time 5 "http://127.0.0.1:8080$1"
}
json() {  # json EXPR: evaluates EXPR on the /api/status object j; empty if unreachable
  local body; body="$(http_get /api/status 2>/dev/null)" || return 0
  python3 -c 'import json,sys; j=json.loads(sys.argv[1]); v=eval(sys.argv[2]); print(json.dumps(v) if isinstance(v,(dict,list,bool)) else v)' \
    "$body" "$1" 2>/dev/null || true
}
wait_for() {  # wait_for TIMEOUT_S CONDITION...: polls every 0.2 s
  local timeout="$1"; shift
  local end=$(( $(date +%s) + timeout ))
  while [ "$(date +%s)" -lt "$end" ]; do "$@" && return 0; sleep 0.2; done
  return 1
}
exited() {  # exited PID: gone or a zombie (our child, not reaped until `wait`)
  local st; st="$(awk '{print $3}' "/proc/$1/stat" 2>/dev/null || true)"
  [ -z "$st" ] || [ "$st" = Z ]
}
fused_at_least() { local n; n="$(json 'j.get("samples_fused",0)')"; [ -n "$n" ] && [ "$n" -ge "$1" ]; }
has_stale_field() { [ "$(json 'any("stale" in s for s in j.get("sensors",[]))')" = "true" ]; }
sensor_stale() { [ "$(json "[s.get('stale') for s in j.get('sensors',[]) if s['sensor_id']=='$1']")" = "[true]" ]; }
sensor_fresh() { [ "$(json "[s.get('stale') for s in j.get('sensors',[]) if s['sensor_id']=='$1']")" = "[false]" ]; }

# The first $SCANS scans of a CARMEN log with their stamps rewritten to $RATE_HZ, so
# that `--replay recorded` publishes at a steady rate whatever the log's own stamps
# (the Intel log keeps one scan every ~3 s). Derived data, in $WORK only.
# Why 3 Hz: a recorded-rate laser is a live sensor, which drops a scan it cannot
# write within its writer history (16 models, dds/DdsContext.cc), and fusion then
# treats it newest-wins; 16 models at 3 Hz outlast a 3 s outage with 2 s to spare,
# so reliable delivery alone has to bring every scan in. "write timeouts 0" in the
# laser's summary is checked: a failure there means that margin was not enough.
paced_log() {
  python3 - "$1" "$2" "$SCANS" "$RATE_HZ" <<'EOF'
import gzip, sys
src, dst, scans, rate = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
n = 0
with gzip.open(src, "rt", errors="replace") as f, open(dst, "w") as out:
    for line in f:
        if not line.startswith("FLASER"):
            continue
        t = line.split()
        k = int(t[1])
        stamp = "%.3f" % (n / rate)
        t[2 + k + 6] = stamp   # ipc_timestamp
        t[2 + k + 8] = stamp   # logger_timestamp
        out.write(" ".join(t) + "\n")
        n += 1
        if n == scans:
            break
EOF
}

# finest-zoom tiles: "x y sha256" per tile, sorted
tile_hashes() {
  local z size_m cell n
  z="$(json 'j["pyramid"]["max_zoom"]')"
  [ -n "$z" ] || return 1
  n=$(( 1 << z ))
  local x y
  for ((x = 0; x < n; x++)); do
    for ((y = 0; y < n; y++)); do
      local png; png="$(http_get "/tiles/$z/$x/$y.png" | sha256sum | cut -c1-16)" || png=missing
      printf '%d %d %s\n' "$x" "$y" "$png"
    done
  done
}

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
# fault). FUSED_FROZEN=1 when fusion's count did not move between the first read
# 1.3 s in and the last one (fusion publishes its status once a second, so both
# describe moments inside the fault); STALE_SEEN=1 when SENSOR was reported stale.
outage() {
  local sensor="$1" t0 end f1="" f2="" st
  t0="$(now_ms)" end=$(( $(now_ms) + $2 ))
  STALE_SEEN=0 FUSED_FROZEN=0
  sleep_until_ms $((t0 + 1300))
  while [ $(( $(now_ms) + 400 )) -lt "$end" ]; do
    st="$(json "[j.get('samples_fused'), [s.get('stale') for s in j.get('sensors',[]) if s['sensor_id']=='$sensor']]")"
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
# run MODE FAULTS: MODE multicast|server, FAULTS none|all. Leaves the tile hashes
# in $WORK/tiles-$MODE-$FAULTS and the status in $WORK/status-$MODE-$FAULTS.json.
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
  run_on fu "$tag-fusion" "$TESSERA" fusion "${dds[@]}"
  run_on gw "$tag-gateway" "$TESSERA" gateway "${dds[@]}" --port 8080
  wait_for 20 grep -q "^http://" "$WORK/$tag-gateway.log" || { log "gateway did not start"; cat "$WORK/$tag-gateway.log"; return 1; }
  # A trace of fusion's counters once a second, for the log of a failed run.
  ( while sleep 1; do
      printf '%s %s\n' "$(( $(date +%s) - t_start ))" \
        "$(json '[j.get("samples_received"), j.get("samples_fused"), [(s["sensor_id"], s["samples_fused"], s.get("stale")) for s in j.get("sensors", [])]]')"
    done ) >"$WORK/trace-$tag.log" 2>&1 &
  local tracer=$!

  # Laser A on s1: with faults, 20% loss all along and the link down for 3 s.
  [ "$faults" = all ] && loss_on s1
  run_on s1 "$tag-laser-a" "$TESSERA" laser --source log --log "$WORK/a.log" --sensor-id laser-a \
    --replay recorded --max-scans "$SCANS" "${dds[@]}"
  if [ "$faults" = all ]; then
    wait_for 60 fused_at_least 6 || { log "laser A: nothing fused"; return 1; }
    log "run $tag: s1 link down for 3 s"
    link_down s1
    outage laser-a 3000
    link_up s1
    log "run $tag: s1 link up"
    stale_lag laser-a
    check "$tag: nothing from laser A reached fusion while s1's link was down" [ "$FUSED_FROZEN" -eq 1 ]
    if has_stale_field; then
      check "$tag: laser-a reported stale for its link-down (status up to 1 s late)" [ "$STALE_SEEN" -eq 1 ]
      check "$tag: laser-a reported recovered once its link was back" wait_for 15 sensor_fresh laser-a
    else
      log "note: /api/status has no per-sensor \"stale\" field yet: stale/recovered not checked"
    fi
  fi
  local pa; pa="$(cat "$WORK/$tag-laser-a.pid")"
  wait_for 90 exited "$pa" || { log "laser A did not finish"; return 1; }
  check "$tag: laser A exited with status 0" wait "$pa"
  if [ "$faults" = all ]; then
    local lost; lost="$(dropped s1 "inet tessera_loss")"
    check "$tag: the 20% loss rules dropped packets on s1 ($lost)" [ "$lost" -gt 0 ]
    loss_off s1
  fi
  check "$tag: laser A published $SCANS scans without a write timeout" \
    grep -q "published $SCANS, .*write timeouts 0)" "$WORK/$tag-laser-a.log"
  check "$tag: fusion fused laser A's $SCANS scans" wait_for 30 fused_at_least "$SCANS"

  # Laser B on s2: with faults, a partition that heals after 3 s.
  run_on s2 "$tag-laser-b" "$TESSERA" laser --source log --log "$WORK/b.log" --sensor-id laser-b \
    --replay recorded --max-scans "$SCANS" "${dds[@]}"
  if [ "$faults" = all ]; then
    wait_for 60 fused_at_least $((SCANS + 6)) || { log "laser B: nothing fused"; return 1; }
    log "run $tag: partition {s1,s2} | {fu,gw,ds} for 3 s"
    partition
    outage laser-b 3000
    local cut; cut="$(dropped sw "bridge tessera_partition")"  # a few ms: nft only
    heal
    log "run $tag: partition healed"
    stale_lag laser-b
    check "$tag: nothing from laser B crossed the partition ($cut frames dropped)" \
      test "$FUSED_FROZEN" -eq 1 -a "$cut" -gt 0
    if has_stale_field; then
      check "$tag: laser-b reported stale for the partition (status up to 1 s late)" [ "$STALE_SEEN" -eq 1 ]
      check "$tag: laser-b reported recovered once it healed" wait_for 15 sensor_fresh laser-b
    fi
  fi
  local pb; pb="$(cat "$WORK/$tag-laser-b.pid")"
  wait_for 90 exited "$pb" || { log "laser B did not finish"; return 1; }
  check "$tag: laser B exited with status 0" wait "$pb"
  check "$tag: laser B published $SCANS scans without a write timeout" \
    grep -q "published $SCANS, .*write timeouts 0)" "$WORK/$tag-laser-b.log"
  check "$tag: fusion fused all $((2 * SCANS)) scans" wait_for 30 fused_at_least $((2 * SCANS))

  # Settled: the last chunks go out at fusion's next publication (4 Hz); two equal
  # reads of every tile one second apart.
  local before after
  sleep 1
  for _ in $(seq 10); do
    before="$(tile_hashes)"; sleep 1; after="$(tile_hashes)"
    [ -n "$before" ] && [ "$before" = "$after" ] && break
  done
  echo "$after" >"$WORK/tiles-$tag"
  http_get /api/status >"$WORK/status-$tag.json" || true
  check "$tag: the map settled (every tile read twice, 1 s apart, the same)" test -n "$after" -a "$before" == "$after"
  check "$tag: fusion rejected nothing" [ "$(json 'j.get("samples_rejected")')" = 0 ]
  check "$tag: two sensors seen" [ "$(json 'j.get("sensors_seen")')" = 2 ]

  kill "$tracer" 2>/dev/null; wait "$tracer" 2>/dev/null || true
  for h in s1 s2 fu gw ds; do kill_host_processes "$h"; done
  check "$tag: fusion stopped cleanly" grep -q "tessera fusion: stopping" "$WORK/$tag-fusion.log"
  if [ "$mode" = server ]; then
    local mc; mc="$(dropped sw "bridge tessera_no_multicast")"
    log "run $tag: the switch dropped $mc multicast frames: discovery went through the server"
    ip netns exec "$(ns sw)" nft delete table bridge tessera_no_multicast
  fi
  log "run $tag: done in $(( $(date +%s) - t0 )) s"
}

same_map() {  # same_map TAG: its tiles equal the reference's
  if cmp -s "$WORK/tiles-multicast-none" "$WORK/tiles-$1"; then return 0; fi
  diff "$WORK/tiles-multicast-none" "$WORK/tiles-$1" | head -20
  return 1
}

setup_hosts
paced_log "$LOG_A" "$WORK/a.log"
paced_log "$LOG_B" "$WORK/b.log"
log "hosts up: $(ip netns list | grep -c "^$P-") namespaces; $SCANS scans per laser at $RATE_HZ Hz"

run multicast none
known_cells() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["map"]["known_cells"])' "$1"; }
check "the reference map is not empty (more than 20000 known cells; 40 + 40 scans make about 80000)" \
  test "$(known_cells "$WORK/status-multicast-none.json")" -gt 20000
run multicast all
check "multicast with faults: the map equals the fault-free one (every finest-zoom tile)" same_map multicast-all
run server all
check "discovery server with faults: the map equals the fault-free one (every finest-zoom tile)" same_map server-all

log "multihost: $PASS passed, $FAIL failed in $(( $(date +%s) - t_start )) s"
[ "$FAIL" -eq 0 ]
