#!/usr/bin/env bash
# Multi-host test of sharded fusion: three vehicles, fusion as two shards, two
# gateways, every process on a host of its own (network namespaces on one bridge,
# 10.77.0.0/24, as multihost_test.sh; helpers in multihost_lib.sh).
#
#   s1 10.77.0.11  laser A (Intel lab log)     f0 10.77.0.21  tessera fusion --shard 0/2
#   s2 10.77.0.12  laser B (Freiburg 079 log)  f1 10.77.0.22  tessera fusion --shard 1/2
#   s3 10.77.0.13  laser C (MIT CSAIL log)     g0 10.77.0.31, g1 10.77.0.32  gateways
#
# The three logs are three robots' paths from a shared world origin: 40 scans of
# each (the Intel and Freiburg logs from their start, MIT CSAIL's from its 186th)
# drive across super-tile borders (25.6 m, fusion/ShardPartition.h) between tiles
# of the two shards, and each shard has models that touch none of its chunks (about
# 13 of laser A's touch shard 0 only, about 10 of laser C's shard 1 only; laser
# B's all touch both), so a filter at the writers has something to stop at each.
#
# Three runs, each with fresh processes and a domain of its own; the lasers always
# publish at once, paced to RATE_HZ, lossless as in multihost_test.sh (back-pressure
# fusion, 16 models of writer history; "write timeouts 0" is checked):
#   ref      the references: each laser alone to its own unsharded fusion (f0) and
#            gateway (g0, ports 8081-8083), and, at the same time, the three again
#            (second processes on the same hosts, another domain) to one unsharded
#            fusion (f1) and gateway (g1): the map one unsharded fusion makes;
#   sharded  both shards, both gateways: every shard and gateway live, every laser's
#            models fused, nothing dropped; the merged map within the bound; each
#            shard's received and foreign counts; the two gateways' tiles;
#   restart  the same with shard 1 SIGKILLed mid-run and restarted (same --shard),
#            the lasers at half the rate (where they are paced, below).
#
# The bound. multihost_test.sh's header derives it for two sensors; nothing in it
# depends on their number: one arrival order turns into another by swapping adjacent
# models of different sensors, and with three sensors the pairs are those of any two
# of them. Sharding adds nothing to it: a cell belongs to one shard (its chunk's),
# which gets every model touching it, each sensor's in order, and warps it to the
# same value as an unsharded fusion does (tests/fusion/FusionServiceShardTest.cc:
# the union of the shards' grids is the unsharded grid bit for bit). So the
# comparison is map_compare's, with three references instead of two: the cells
# observed are those some laser alone observed; a cell one laser alone observed has
# that laser's index or one step beside it (the gateway's wavelet rounding); a cell
# several observed is observed (within 2c). It needs a laser's map alone, which a
# run of all three cannot tell apart, hence the three single-laser references; the
# map of the unsharded fusion of all three is held to the same rule, and the sharded
# maps' shared cells that differ from it are counted. Every fusion runs with
# eviction off (--evict-radius-m 0): a shard's eviction counts its own chunks
# (docs/fusion.md, "Limits"), so shards and one fusion could evict differently.
#
# The lease. A SIGKILLed shard's reader stays matched at every laser until its DDS
# participant lease expires, and each laser's reliable writer blocks every write
# meanwhile, to the live shard too (tests/integration/FusionShardsTest.cc,
# WriteShortLeaseProfile): with Fast DDS's 20 s the lasers would drop scans. Every
# process here uses lan.xml with a 2 s lease announced every 0.5 s (written into
# $WORK), so the 16 models of history (8 s at 2 Hz) outlast the stall.
#
# What a restart can honestly promise. The restarted shard starts from unknown in
# its chunks with a new session; sensor models are volatile, so the models
# published while it was down, and those it had fused but not yet published when it
# died, never reach its chunks; the gateways keep what they held and add the new
# session's deltas onto it (clamped). Shard 1's chunks can therefore lack cells
# that only lost models observed, and a cell's value is the held one plus what the
# new session saw, not the reference's. Required: shard 0's chunks (the shard that
# went on) within the full bound; in shard 1's chunks no cell observed that no
# laser observed (its missing and moved cells are counted); every cell the map had
# observed just after the kill still observed at the end, at both gateways.
#
# The gateways' tiles (checked in the sharded run; after the restart only printed,
# see the comment there). Each gateway applies the shards' deltas per session in
# sequence, but the two sessions interleave in whatever order they arrive, and the
# map is a wavelet tree of float coefficients that chunks of both shards share at
# its coarse levels (and that prune when a block saturates): another interleaving
# rounds differently, and a value on a palette step's edge lands one step over, as
# in multihost_test.sh's map comparison. Byte equality cannot be promised; the
# check is the same pyramid, the same tiles, every pixel unknown at both or known
# at both and at most one palette step apart, byte-identical tiles counted.
#
# Two checks hold only where the shards' content filter stops foreign models at the
# writers (docs/fusion.md, "Sharded fusion"; without it every shard receives every
# model and both fail): each shard's samples_foreign is 0, and each shard received
# fewer models than the lasers published.
#
# Needs root, ip netns, curl, python3 and the shared data; without them it prints
# SKIP and exits 77. Everything it made is removed on exit, failure included.
#
#   bash tests/deploy/multihost_shards_test.sh --tessera build/app/tessera \
#        --profiles deploy/profiles --data ../shared/data [--scans 40] [--keep-logs]
set -euo pipefail

source "$(dirname "${BASH_SOURCE[0]}")/multihost_lib.sh"
multihost_args multihost_shards "$@"
for tool in ip curl python3 sha256sum; do
  command -v "$tool" >/dev/null || skip "needs $tool (deploy/install-deps.sh installs it)"
done
declare -A LOGS=([a]="$DATA/intel-lab/intel-corrected.log.gz" [b]="$DATA/fr079/freiburg-079-corrected.log.gz"
                 [c]="$DATA/mit-csail/csail-corrected.log.gz")
for f in "${LOGS[@]}"; do [ -f "$f" ] || skip "needs $f"; done
LASERS=(a b c)
declare -A SKIP=([a]=0 [b]=0 [c]=185)  # scans skipped at the log's start (the header)
declare -A LASER_HOST=([a]=s1 [b]=s2 [c]=s3)

P="tss$$"  # namespace names unique to this run
NS=(sw s1 s2 s3 f0 f1 g0 g1)
WORK="$(mktemp -d "/tmp/tessera-multihost-shards-$$-XXXX")"
DOMAIN=20
source "$(dirname "${BASH_SOURCE[0]}")/checks.sh"
trap teardown EXIT
trap 'exit 130' INT TERM

ip netns add "$(ns sw)" 2>/dev/null || skip "ip netns add failed (no CAP_SYS_ADMIN or no netns support)"

# lan.xml with the short lease the header explains.
PROFILE="$WORK/lan-short-lease.xml"
python3 - "$PROFILES/lan.xml" "$PROFILE" <<'EOF'
import sys
text = open(sys.argv[1]).read()
anchor = "<discoveryProtocol>SIMPLE</discoveryProtocol>"
assert text.count(anchor) == 1, "lan.xml: no single discoveryProtocol element"
open(sys.argv[2], "w").write(text.replace(anchor, anchor +
    "<leaseDuration><sec>2</sec><nanosec>0</nanosec></leaseDuration>"
    "<leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>"))
EOF

# ---------------------------------------------------------------- processes
# laser TAG ID DOMAIN [NAME [FUSIONS [PACE]]]: laser ID on its host, replaying its log
# paced at RATE_HZ (PACE "slow": at SLOW_RATE_HZ), publishing once FUSIONS fusion
# processes (default 1) matched.
laser() {
  local tag="$1" id="$2" domain="$3" name="${4:-laser-$2}" fusions="${5:-1}" pace="${6:-}"
  run_on "${LASER_HOST[$id]}" "$tag-$name" "$TESSERA" laser --source log --log "$WORK/$id$pace.carmen" \
    --sensor-id "laser-$id" --replay recorded --max-scans "$SCANS" --domain "$domain" --profile "$PROFILE" \
    --wait-match-count "$fusions"
}
# fusion HOST TAG NAME DOMAIN ARGS...: lossless, no eviction (the header); counters at exit in $WORK/TAG-NAME.json.
fusion() {
  local h="$1" tag="$2" name="$3" domain="$4"; shift 4
  run_on "$h" "$tag-$name" "$TESSERA" fusion --overflow back-pressure --evict-radius-m 0 --domain "$domain" \
    --profile "$PROFILE" --stats-json "$WORK/$tag-$name.json" "$@"
}
gateway() {  # gateway HOST TAG NAME DOMAIN PORT
  run_on "$1" "$2-$3" "$TESSERA" gateway --domain "$4" --profile "$PROFILE" --port "$5"
  wait_for 20 grep -qs "^http://" "$WORK/$2-$3.log" || { log "gateway $2-$3 did not start"; return 1; }
}
# laser_done TAG NAME: the laser exited 0 and published every scan without a write timeout.
laser_done() {
  local pid; pid="$(cat "$WORK/$1-$2.pid")"
  wait_for 90 exited "$pid" || { log "$1: $2 did not finish"; return 1; }
  check "$1: $2 exited with status 0" wait "$pid"
  check "$1: $2 published $SCANS scans without a write timeout" \
    grep -q "published $SCANS, .*write timeouts 0)" "$WORK/$1-$2.log"
}
at() { GW_HOST="$1" GW_PORT="$2"; }  # at HOST PORT: the gateway json and http_get read

# The shard entries of the gateway's /api/status (docs/gateway.md).
shard_field() { json "[s['$2'] for s in j.get('fusion_shards',[]) if s['shard']==$1 and s['count']==2]"; }
shards_live() { [ "$(json "sorted((s['shard'], s['live']) for s in j.get('fusion_shards',[]))")" = '[[0, true], [1, true]]' ]; }
shard_live_is() { [ "$(shard_field "$1" live)" = "[$2]" ]; }
shard_fused_at_least() { local n; n="$(shard_field "$1" samples_fused)"; n="${n#[}"; n="${n%]}"; [ -n "$n" ] && [ "$n" -ge "$2" ]; }
shard_new_session_live() {  # shard_new_session_live I OLD_SESSION
  [ "$(json "[s['live'] and s['session_id']!='$2' and s['samples_fused']>0 and s['map_caught_up'] for s in j.get('fusion_shards',[]) if s['shard']==$1]")" = "[true]" ]
}
# Fusion idle and the map caught up: every live shard accounted for all it received
# (fused or foreign) and the map holds each one's deltas.
shards_done() {
  [ "$(json "all(s['map_caught_up'] and s['samples_fused']+s['samples_foreign']==s['samples_received'] for s in j.get('fusion_shards',[]) if s['live']) and j['map_caught_up']")" = true ]
}
fused_dropped_are() {  # fused_dropped_are FUSED DROPPED: fusion's totals (an unsharded fusion's)
  [ "$(json "[j.get('samples_fused'), j.get('samples_dropped')]")" = "[$1, $2]" ]
}
# counter FILE EXPR: EXPR on fusion's --stats-json object j.
counter() { python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))' "$1" "$2"; }

# ---------------------------------------------------------------- runs
# ref: three single-laser references (map-ref-{a,b,c}) and the three together in one
# unsharded fusion (map-unsharded), at the same time on four domains.
reference_run() {
  local tag=ref t0 id d; t0=$(date +%s)
  local da=$((DOMAIN + 1)) dall=$((DOMAIN + 4))
  log "run $tag: each laser alone (domains $da-$((da + 2))) and all three to one unsharded fusion (domain $dall)"
  d=$da
  for id in "${LASERS[@]}"; do
    fusion f0 "$tag" "fusion-$id" "$d"
    gateway g0 "$tag" "gateway-$id" "$d" $((8081 + d - da))
    d=$((d + 1))
  done
  fusion f1 "$tag" fusion-all "$dall"
  gateway g1 "$tag" gateway-all "$dall" 8080
  d=$da
  for id in "${LASERS[@]}"; do
    laser "$tag" "$id" "$d" "laser-$id-alone"
    laser "$tag" "$id" "$dall" "laser-$id-all"
    d=$((d + 1))
  done
  for id in "${LASERS[@]}"; do laser_done "$tag" "laser-$id-alone"; laser_done "$tag" "laser-$id-all"; done
  d=0
  for id in "${LASERS[@]}"; do
    at g0 $((8081 + d)); d=$((d + 1))
    check "$tag: laser $id alone: fusion fused all $SCANS scans, dropped none" wait_for 30 fused_dropped_are "$SCANS" 0
    check "$tag: laser $id alone: the map settled" settle_map "$WORK/map-ref-$id.png"
  done
  at g1 8080
  check "$tag: unsharded fusion fused all $((3 * SCANS)) scans, dropped none" wait_for 30 fused_dropped_are $((3 * SCANS)) 0
  check "$tag: the unsharded map settled" settle_map "$WORK/map-unsharded.png"
  for h in s1 s2 s3 f0 f1 g0 g1; do kill_host_processes "$h"; done
  DOMAIN=$((DOMAIN + 4))
  log "run $tag: done in $(( $(date +%s) - t0 )) s"
}

# sharded_start TAG [PACE]: both shards, both gateways, both shards live at both; then
# the lasers (PACE: laser's).
sharded_start() {
  local tag="$1" pace="${2:-}" g
  DOMAIN=$((DOMAIN + 1))
  fusion f0 "$tag" shard0 "$DOMAIN" --shard 0/2
  fusion f1 "$tag" shard1 "$DOMAIN" --shard 1/2
  gateway g0 "$tag" gateway0 "$DOMAIN" 8080
  gateway g1 "$tag" gateway1 "$DOMAIN" 8080
  for g in g0 g1; do
    at "$g" 8080
    check "$tag: both shards live at gateway $g before the lasers start" wait_for 20 shards_live
  done
  # Each laser publishes once both shards' readers matched its writer: a reader
  # matched after the first write misses it (volatile).
  for id in "${LASERS[@]}"; do laser "$tag" "$id" "$DOMAIN" "laser-$id" 2 "$pace"; done
  for id in "${LASERS[@]}"; do
    check "$tag: laser $id matched both shards before publishing" \
      wait_for 30 grep -q "2 fusion processes matched; publishing" "$WORK/$tag-laser-$id.log"
  done
}

# sharded_finish TAG: lasers done, maps settled at both gateways, tiles fetched, then
# everything stopped (the shards write their counters at exit).
sharded_finish() {
  local tag="$1" g id
  for id in "${LASERS[@]}"; do laser_done "$tag" "laser-$id"; done
  for g in g0 g1; do
    at "$g" 8080
    check "$tag: gateway $g: every live shard idle and the map caught up" wait_for 30 shards_done
    check "$tag: gateway $g: the map settled" settle_map "$WORK/map-$tag-$g.png"
    http_get /api/status >"$WORK/status-$tag-$g.json"
    check "$tag: gateway $g: no sequence gap, no update rejected" test \
      "$(json "[j['map']['sequence_gaps'], j['map']['updates_rejected']]")" = "[0, 0]"
  done
  for g in g0 g1; do
    ip netns exec "$(ns "$g")" python3 "$MULTIHOST_DIR/multihost_maps.py" fetch-tiles 8080 "$WORK/tiles-$tag-$g" \
      >"$WORK/tiles-$tag-$g.txt" || { log "$tag: tiles from $g: $(cat "$WORK/tiles-$tag-$g.txt")"; return 1; }
  done
  log "$tag: tiles: $(cat "$WORK/tiles-$tag-g0.txt") at each gateway"
  for h in s1 s2 s3 f0 f1 g0 g1; do kill_host_processes "$h"; done
}

# shard_counts TAG NAME: fusion's counters at exit, checked and printed.
shard_counts() {
  local tag="$1" name="$2" f="$WORK/$1-$2.json"
  check "$tag: $name wrote its counters at exit" test -s "$f"
  [ -s "$f" ] || return 0
  log "$tag: $name: $(counter "$f" "'received %d, fused %d, foreign %d, dropped %d, rejected %d; per laser (received/fused/foreign): %s' % (j['received'], j['fused'], j['received_foreign'], j['dropped'], j['rejected'], ', '.join('%s %d/%d/%d' % (k, v['received'], v['fused'], v['foreign']) for k, v in sorted(j['sensors'].items())))")"
  check "$tag: $name dropped and rejected nothing" test "$(counter "$f" "[j['dropped'], j['rejected']]")" = "[0, 0]"
  check "$tag: $name fused or skipped as foreign every model it received, laser by laser" test \
    "$(counter "$f" "all(v['fused'] + v['foreign'] == v['received'] for v in j['sensors'].values())")" = True
}

sharded_run() {
  local tag=sharded t0 id; t0=$(date +%s)
  log "run $tag: shards 0/2 and 1/2, two gateways, three lasers"
  sharded_start "$tag"
  sharded_finish "$tag"
  shard_counts "$tag" shard0
  shard_counts "$tag" shard1
  local s0="$WORK/$tag-shard0.json" s1="$WORK/$tag-shard1.json"
  for id in "${LASERS[@]}"; do
    check "$tag: every model of laser $id fused by some shard (shard 0 + shard 1 fused >= $SCANS)" test \
      "$(( $(counter "$s0" "j['sensors'].get('laser-$id', {}).get('fused', 0)") + $(counter "$s1" "j['sensors'].get('laser-$id', {}).get('fused', 0)") ))" -ge "$SCANS"
  done
  # The two checks that need the writers' content filter (the header).
  for s in 0 1; do
    local f="$WORK/$tag-shard$s.json" rec foreign
    rec="$(counter "$f" "j['received']")" foreign="$(counter "$f" "j['received_foreign']")"
    check "$tag: shard $s received no foreign model (samples_foreign $foreign)" test "$foreign" -eq 0
    check "$tag: shard $s received fewer models than the lasers published ($rec of $((3 * SCANS)))" \
      test "$rec" -lt $((3 * SCANS))
  done
  log "run $tag: done in $(( $(date +%s) - t0 )) s"
}

restart_run() {
  local tag=restart t0 g old; t0=$(date +%s)
  log "run $tag: shards 0/2 and 1/2, shard 1 SIGKILLed mid-run and restarted (lasers at $SLOW_RATE_HZ Hz)"
  sharded_start "$tag" -slow
  at g0 8080
  check "$tag: shard 1 fused 10 models before the kill" wait_for 30 shard_fused_at_least 1 10
  old="$(shard_field 1 session_id)"; old="${old#[\"}"; old="${old%\"]}"
  local fused0; fused0="$(shard_field 0 samples_fused)"; fused0="${fused0#[}"; fused0="${fused0%]}"
  local pid; pid="$(cat "$WORK/$tag-shard1.pid")"
  kill -9 "$pid"
  wait "$pid" 2>/dev/null || true  # reaped here, so that the shell reports no "Killed"
  log "$tag: shard 1 (session $old) SIGKILLed; shard 0 had fused $fused0"
  save_map "$WORK/map-$tag-at-kill.png"
  for g in g0 g1; do
    at "$g" 8080
    check "$tag: gateway $g shows shard 1 not live" wait_for 10 shard_live_is 1 false
    check "$tag: gateway $g shows shard 0 live" shard_live_is 0 true
  done
  at g0 8080
  check "$tag: shard 0 fused on after the kill (5 more than its $fused0)" wait_for 15 shard_fused_at_least 0 $((fused0 + 5))
  log "$tag: shard 1 restarted, $(( $(date +%s) - t0 )) s into the run"
  fusion f1 "$tag" shard1-restarted "$DOMAIN" --shard 1/2
  for g in g0 g1; do
    at "$g" 8080
    check "$tag: gateway $g shows shard 1 live again with a new session, fusing" wait_for 20 shard_new_session_live 1 "$old"
  done
  sharded_finish "$tag"
  shard_counts "$tag" shard0
  shard_counts "$tag" shard1-restarted
  for g in g0 g1; do
    check "$tag: gateway $g: three sessions (shard 0, the killed shard 1, the restarted one)" test \
      "$(python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["map"]["sessions"]))' "$WORK/status-$tag-$g.json")" = 3
  done
  log "run $tag: done in $(( $(date +%s) - t0 )) s"
}

tiles_agree() {  # tiles_agree TAG: the gateways' tiles (multihost_maps.py compare-tiles)
  local out rc=0
  out="$(python3 "$MULTIHOST_DIR/multihost_maps.py" compare-tiles "$WORK/tiles-$1-g0" "$WORK/tiles-$1-g1")" || rc=$?
  log "$1: gateways g0 and g1: $out"
  return "$rc"
}
# compared WHAT ARGS...: map_compare's line logged, its status returned.
compared() {
  local what="$1" out rc=0; shift
  out="$(map_compare "$@")" || rc=$?
  log "$what: $out"
  return "$rc"
}

setup_hosts s1:10.77.0.11 s2:10.77.0.12 s3:10.77.0.13 f0:10.77.0.21 f1:10.77.0.22 g0:10.77.0.31 g1:10.77.0.32
# The restart run's lasers go at half the rate: the kill, the lease running out and
# the restart take a fixed time, and the restarted shard must still find the lasers
# publishing (on a loaded machine, 2 Hz left it a few seconds); their 16 models of
# history then cover 16 s of a stall.
SLOW_RATE_HZ="$(python3 -c "print($RATE_HZ / 2)")"
for id in "${LASERS[@]}"; do
  paced_log "${LOGS[$id]}" "$WORK/$id.carmen" "${SKIP[$id]}"
  RATE_HZ="$SLOW_RATE_HZ" paced_log "${LOGS[$id]}" "$WORK/$id-slow.carmen" "${SKIP[$id]}"
done
log "hosts up: $(ip netns list | grep -c "^$P-") namespaces; $SCANS scans per laser at $RATE_HZ Hz, three at once"
REFS=("$WORK/map-ref-a.png" "$WORK/map-ref-b.png" "$WORK/map-ref-c.png")

reference_run
check "ref: the unsharded map of the three lasers is within the bound of the single-laser references" \
  compared "unsharded" "$WORK/map-unsharded.png" "${REFS[@]}"

sharded_run
for g in g0 g1; do
  check "sharded: gateway $g's merged map is within the bound of the references" \
    compared "sharded $g" --base "$WORK/map-unsharded.png" "$WORK/map-sharded-$g.png" "${REFS[@]}"
done
check "sharded: the two gateways serve the same tiles (byte for byte, or one palette step apart)" tiles_agree sharded

restart_run
check "restart: shard 0's chunks (the shard that went on) within the full bound of the references" \
  compared "restart g0, shard 0" --shard 0/2 "$WORK/map-restart-g0.png" "${REFS[@]}"
for g in g0 g1; do
  check "restart: gateway $g: no cell of shard 1's chunks observed that no laser observed" \
    compared "restart $g, shard 1" --shard 1/2 --subset "$WORK/map-restart-$g.png" "${REFS[@]}"
  check "restart: gateway $g: every cell observed just after the kill still observed" \
    compared "restart $g, kill-time map against the final one" --subset "$WORK/map-restart-at-kill.png" \
    "$WORK/map-restart-$g.png"
done
# After the restart too: the restarted shard's status ends seeding at both gateways
# before its first absolute chunk (tessera/grid, which names no session) can be taken
# and then added to by its first delta (gateway/WorldMap.h, "Seeding").
check "restart: the two gateways serve the same tiles (byte for byte, or one palette step apart)" tiles_agree restart

log "multihost_shards: $PASS passed, $FAIL failed in $(( $(date +%s) - t_start )) s"
[ "$FAIL" -eq 0 ]
