#!/usr/bin/env bash
# Container-based integration test: Tessera's images built from deploy/containers/
# with no registry (a debootstrap base, `podman import`), the full deployment of
# deploy/containers/compose.yaml (four lasers, a depth camera, fusion, gateway)
# composed up with podman-compose on an internal network, checked through the
# gateway (/api/status and tiles), one laser container's network namespace
# faulted (20% loss, then its link down for 3 s) and recovered; then the map kept
# across `down` and `up` (the gateway alone restarts from its file on the named
# volume, with no fusion to send it anything), and the secured variant
# (compose.secure.yaml, a fresh test CA from deploy/security/make-test-ca.sh) up
# and fusing every sensor; and everything torn down: containers, network, images,
# storage, volumes, nft tables, shared memory.
#
# podman runs daemonless and rootful with private CONTAINERS_CONF and
# CONTAINERS_STORAGE_CONF files (runc, cgroupfs, nofile/nproc ulimits, storage
# in a folder of this test). The images get the tessera binary the build made
# (--tessera): compiling again inside the build stage would take most of CI's
# time on 2 cores (deploy/containers/build-images.sh without --binary does that).
# The debootstrap tarball is cached in ${TESSERA_CACHE_DIR:-/var/cache/tessera}
# and the .deb files apt downloads in its apt/ folder, so only the first run
# downloads anything.
#
# Needs root, podman, podman-compose, runc, nft, iptables (netavark's firewall),
# nsenter, curl, python3, openssl, debootstrap (or the cached tarball) and the TUM data.
# Without them: SKIP and exit 77 (CTest's SKIP_RETURN_CODE).
#
#   bash tests/deploy/container_test.sh --source . --tessera build/app/tessera --data ../shared/data [--keep-logs]
set -euo pipefail

SOURCE="" TESSERA="" DATA="" KEEP_LOGS=0
while [ $# -gt 0 ]; do
  case "$1" in
    --source) SOURCE="$2"; shift 2 ;;
    --tessera) TESSERA="$2"; shift 2 ;;
    --data) DATA="$2"; shift 2 ;;
    --keep-logs) KEEP_LOGS=1; shift ;;
    *) echo "containers: unknown argument $1" >&2; exit 2 ;;
  esac
done
skip() { echo "SKIP: containers: $*"; exit 77; }
[ -f "$SOURCE/deploy/containers/Containerfile" ] || { echo "containers: --source must name the repository" >&2; exit 2; }
[ -x "$TESSERA" ] || { echo "containers: --tessera must name the tessera binary" >&2; exit 2; }
[ "$(id -u)" -eq 0 ] || skip "needs root (rootful podman without a daemon; run as root, e.g. in CI)"
for tool in podman podman-compose runc nft iptables nsenter curl python3 openssl; do
  command -v "$tool" >/dev/null || skip "needs $tool (deploy/install-deps.sh installs it)"
done
CACHE="${TESSERA_CACHE_DIR:-/var/cache/tessera}"
[ -s "$CACHE/bookworm-minbase.tar" ] || command -v debootstrap >/dev/null ||
  skip "needs debootstrap or a cached base in $CACHE/bookworm-minbase.tar"
[ -d "$DATA/tum-rgbd-fr1-rpy" ] || skip "needs $DATA/tum-rgbd-fr1-rpy"
DATA="$(cd "$DATA" && pwd)"

P="tsr$$"
D="$(mktemp -d "/var/tmp/tessera-containers-$$-XXXX")"
NET="$P-internal"
PROJECT="$P"
DOMAIN=$((100 + $$ % 10))
COMPOSE=(podman-compose -p "$PROJECT" -f "$SOURCE/deploy/containers/compose.yaml"
         -f "$SOURCE/deploy/containers/compose.internal.yaml")
source "$(dirname "${BASH_SOURCE[0]}")/checks.sh"

# What the host had before: teardown removes only what this test added.
nft_tables_before="$(nft list tables 2>/dev/null || true)"
source "$(dirname "${BASH_SOURCE[0]}")/podman_env.sh"
podman_env_setup "$D"
# The gateway listens on its container's address, so it needs a bearer token.
TOKEN="$(head -c 16 /dev/urandom | od -An -tx1 | tr -d ' \n')"
export TESSERA_NETWORK="$NET" TESSERA_DOMAIN="$DOMAIN" TESSERA_DATA_DIR="$DATA" TESSERA_GATEWAY_TOKEN="$TOKEN"

# Drops NETAVARK chains (and the rules jumping to them) from an nft table that existed before.
drop_netavark_chains() {
  local family="$1" table="$2" handle chain
  nft -a list table "$family" "$table" 2>/dev/null | awk '/^\tchain /{c=$2} /jump NETAVARK/{print c, $NF}' |
    while read -r chain handle; do nft delete rule "$family" "$table" "$chain" handle "$handle" || true; done
  for chain in $(nft list table "$family" "$table" 2>/dev/null | awk '/^\tchain NETAVARK/{print $2}'); do
    nft flush chain "$family" "$table" "$chain" 2>/dev/null || true
  done
  for chain in $(nft list table "$family" "$table" 2>/dev/null | awk '/^\tchain NETAVARK/{print $2}'); do
    nft delete chain "$family" "$table" "$chain" 2>/dev/null || true
  done
}

teardown() {
  local rc=$?
  set +e
  local t0; t0=$(date +%s)
  if [ -f "$D/containers.conf" ]; then
    if [ "$KEEP_LOGS" -eq 1 ] || [ "$rc" -ne 0 ]; then
      for c in $(podman ps -a --format '{{.Names}}' 2>/dev/null); do podman logs "$c" >"$D/log-$c.txt" 2>&1; done
    fi
    "${COMPOSE[@]}" down -t 3 >"$D/compose-down.log" 2>&1
    podman rm -a -f -t 1 >/dev/null 2>&1
    podman network rm -f "$NET" >/dev/null 2>&1
  fi
  podman_env_teardown "$D"
  # netavark's firewall tables (iptables-nft): gone if this test made them, emptied of NETAVARK chains if not.
  local t
  for t in "ip nat" "ip filter" "ip6 nat" "ip6 filter"; do
    nft list table $t >/dev/null 2>&1 || continue
    if grep -qx "table $t" <<<"$nft_tables_before"; then drop_netavark_chains $t; else nft delete table $t; fi
  done
  if [ "$KEEP_LOGS" -eq 1 ] || [ "$rc" -ne 0 ]; then
    rm -rf "$D/storage" "$D/run" "$D/tmp" "$D/libpod" "$D/volumes"
    log "logs kept in $D"
  else
    rm -rf "$D"
  fi
  log "teardown took $(( $(date +%s) - t0 )) s"
  exit "$rc"
}
trap teardown EXIT
trap 'exit 130' INT TERM

# ------------------------------------------------------------------ build
t0=$(date +%s)
TESSERA_CACHE_DIR="$CACHE" bash "$SOURCE/deploy/containers/make-base.sh" 2>"$D/make-base.log" ||
  { cat "$D/make-base.log"; exit 1; }
log "base image in $(( $(date +%s) - t0 )) s ($(tail -1 "$D/make-base.log"))"
t0=$(date +%s)
TESSERA_APT_CACHE="$CACHE/apt" bash "$SOURCE/deploy/containers/build-images.sh" --binary "$TESSERA" \
  >"$D/build.log" 2>&1 || { tail -30 "$D/build.log"; exit 1; }
log "four images in $(( $(date +%s) - t0 )) s"
check "one image per component" test "$(podman images --format '{{.Repository}}' | grep -c '^localhost/tessera-\(laser\|depth\|fusion\|gateway\)$')" -eq 4

# ------------------------------------------------------------------ up
podman network create --internal --disable-dns --subnet 10.77.64.0/24 "$NET" >/dev/null
t0=$(date +%s)
"${COMPOSE[@]}" up -d >"$D/compose-up.log" 2>&1 || { tail -30 "$D/compose-up.log"; exit 1; }
log "compose up in $(( $(date +%s) - t0 )) s: $(podman ps --format '{{.Names}}' | wc -l) containers on $NET"
check "seven containers running" test "$(podman ps --filter "label=io.podman.compose.project=$PROJECT" --format '{{.Names}}' | wc -l)" -eq 7

container() { podman ps --filter "label=io.podman.compose.project=$PROJECT" --filter "label=com.docker.compose.service=$1" --format '{{.Names}}' | head -1; }
netns_pid() { podman inspect -f '{{.State.Pid}}' "$(container "$1")"; }
GW_PID="$(netns_pid gateway)"
AUTH="Authorization: Bearer $TOKEN"
http_get() { nsenter -t "$GW_PID" -n curl -sf --max-time 5 -H "$AUTH" "http://127.0.0.1:8080$1"; }
json() {
  local body; body="$(http_get /api/status 2>/dev/null)" || return 0
  python3 -c 'import json,sys; j=json.loads(sys.argv[1]); v=eval(sys.argv[2]); print(json.dumps(v) if isinstance(v,(dict,list,bool)) else v)' \
    "$body" "$1" 2>/dev/null || true
}
wait_for() { local end=$(( $(date +%s) + $1 )); shift; while [ "$(date +%s)" -lt "$end" ]; do "$@" && return 0; sleep 0.5; done; return 1; }
all_sensors_fused() { [ "$(json 'sum(1 for s in j.get("sensors",[]) if s["samples_fused"] >= 20)')" = 5 ]; }
sensor_fused() { json "[s['samples_fused'] for s in j.get('sensors',[]) if s['sensor_id']=='$1'][0]"; }
sensor_stale() { [ "$(json "[s.get('stale') for s in j.get('sensors',[]) if s['sensor_id']=='$1']")" = "[true]" ]; }
sensor_fresh() { [ "$(json "[s.get('stale') for s in j.get('sensors',[]) if s['sensor_id']=='$1']")" = "[false]" ]; }
has_stale_field() { [ "$(json 'any("stale" in s for s in j.get("sensors",[]))')" = "true" ]; }

SENSOR_IDS='["sensor-front-left", "sensor-front-right", "sensor-rear-left", "sensor-rear-right", "sensor2-kinect"]'
check "all five sensors fused through the gateway's /api/status (20 models each)" wait_for 90 all_sensors_fused
check "the four lasers and the depth camera are known by name" \
  test "$(json 'sorted(s["sensor_id"] for s in j["sensors"])')" = "$SENSOR_IDS"
check "fusion rejected nothing" test "$(json 'j.get("samples_rejected")')" = 0

# A tile with the map in it: 256x256 8-bit palette PNG with free, occupied and unknown cells.
tile_summary() {  # stdin: a PNG; prints "w h colour_type free occupied unknown"
  python3 -c '
import struct, sys, zlib
png = sys.stdin.buffer.read()
assert png[:8] == b"\x89PNG\r\n\x1a\n"
pos, idat, ihdr = 8, b"", None
while pos < len(png):
    n, kind = struct.unpack(">I4s", png[pos:pos + 8]); body = png[pos + 8:pos + 8 + n]; pos += 12 + n
    if kind == b"IHDR": ihdr = struct.unpack(">IIBBBBB", body)
    elif kind == b"IDAT": idat += body
w, h, depth, colour = ihdr[:4]
raw, rows, prev = zlib.decompress(idat), [], bytearray(w)
for y in range(h):  # PNG filters, 1 byte per pixel
    f, line = raw[y * (w + 1)], bytearray(raw[y * (w + 1) + 1:(y + 1) * (w + 1)])
    for x in range(w):
        a = line[x - 1] if x else 0; b = prev[x]; c = prev[x - 1] if x else 0
        if f == 1: line[x] = (line[x] + a) & 255
        elif f == 2: line[x] = (line[x] + b) & 255
        elif f == 3: line[x] = (line[x] + (a + b) // 2) & 255
        elif f == 4:
            p = a + b - c; pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
            line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
    rows.append(line); prev = line
px = [v for r in rows for v in r]
# docs/tiles.md: 0 free ... 249 occupied, 250 never observed
print(w, h, colour, sum(v < 50 for v in px), sum(200 <= v < 250 for v in px), sum(v == 250 for v in px))'
}
sleep 2  # the map publication after the last check (4 Hz)
summary="$(http_get /tiles/0/0/0.png | tile_summary || echo "no tile")"
log "tile 0/0/0: $summary (w h colour free occupied unknown)"
read -r tw th tc tfree tocc tunk <<<"$summary" || true
check "tile 0/0/0 is a 256x256 palette PNG" test "$tw $th $tc" = "256 256 3"
check "tile 0/0/0 shows free, occupied and unknown cells" test "${tfree:-0}" -gt 100 -a "${tocc:-0}" -gt 10 -a "${tunk:-0}" -gt 100
z="$(json 'j["pyramid"]["max_zoom"]')"
check "a finest-zoom tile (z $z) is served" sh -c "nsenter -t $GW_PID -n curl -sf -o /dev/null -H '$AUTH' http://127.0.0.1:8080/tiles/$z/0/0.png"
check "a request without the token is refused (401)" \
  test "$(nsenter -t "$GW_PID" -n curl -s -o /dev/null -w '%{http_code}' "http://127.0.0.1:8080/api/status")" = 401
check "a tile outside the pyramid is a 404" \
  test "$(nsenter -t "$GW_PID" -n curl -s -o /dev/null -w '%{http_code}' -H "$AUTH" "http://127.0.0.1:8080/tiles/$((z + 1))/0/0.png")" = 404

# ------------------------------------------------------------------ fault
VICTIM=laser-front-left SENSOR=sensor-front-left
VPID="$(netns_pid "$VICTIM")"
log "fault: 20% loss on $VICTIM's eth0 for 5 s"
nsenter -t "$VPID" -n nft -f - <<'EOF'
table inet tessera_loss {
  chain out { type filter hook output priority 0; oifname "eth0" numgen random mod 100 < 20 counter drop; }
  chain in { type filter hook input priority 0; iifname "eth0" numgen random mod 100 < 20 counter drop; }
}
EOF
f0="$(sensor_fused "$SENSOR")"
sleep 5
f1="$(sensor_fused "$SENSOR")"
lost="$(nsenter -t "$VPID" -n nft list table inet tessera_loss | awk '/counter packets/{for(i=1;i<NF;i++) if($i=="packets") n+=$(i+1)} END{print n+0}')"
nsenter -t "$VPID" -n nft delete table inet tessera_loss
check "with 20% loss ($lost packets dropped) $SENSOR still got through ($f0 -> $f1 models)" test "${f1:-0}" -gt "${f0:-0}" -a "$lost" -gt 0
log "fault: $VICTIM's link down for 3 s"
nsenter -t "$VPID" -n ip link set eth0 down
sleep 1
g0="$(sensor_fused "$SENSOR")" stale_seen=0
end=$(( $(date +%s) + 2 ))
while [ "$(date +%s)" -lt "$end" ]; do sensor_stale "$SENSOR" && stale_seen=1; sleep 0.3; done
g1="$(sensor_fused "$SENSOR")"
other0="$(sensor_fused sensor-rear-right)"
nsenter -t "$VPID" -n ip link set eth0 up
# /api/status describes fusion as it was up to 1 s ago (status at 1 Hz): a stale
# flag raised near the end of the outage shows just after it.
end=$(( $(date +%s) + 2 ))
while [ "$stale_seen" -eq 0 ] && [ "$(date +%s)" -lt "$end" ]; do sensor_stale "$SENSOR" && stale_seen=1; sleep 0.2; done
check "nothing from $SENSOR while its link was down ($g0 -> $g1)" test -n "$g0" -a "$g0" = "$g1"
recovered() { local n; n="$(sensor_fused "$SENSOR")"; [ -n "$n" ] && [ "$n" -ge $((g1 + 10)) ]; }
check "$SENSOR recovered: 10 more models fused within 20 s" wait_for 20 recovered
check "the other sensors went on meanwhile (sensor-rear-right: $other0 -> more)" \
  test "$(sensor_fused sensor-rear-right)" -gt "${other0:-0}"
if has_stale_field; then
  check "$SENSOR reported stale for its link-down (status up to 1 s late)" test "$stale_seen" -eq 1
  check "$SENSOR reported recovered" wait_for 15 sensor_fresh "$SENSOR"
else
  log "note: /api/status has no per-sensor \"stale\" field yet: stale/recovered not checked"
fi
check "every container still running" test "$(podman ps --filter "label=io.podman.compose.project=$PROJECT" --format '{{.Names}}' | wc -l)" -eq 7

# ------------------------------------------------------------------ the map is kept
# The sensors and fusion stop first, so that the map the gateway holds is final;
# then `down` (the gateway saves at exit) and `up` of the gateway alone: what it
# serves then can only come from its file on the named volume.
map_state() { json '[j["map"].get("known_cells"), j["map"].get("bounds_m")]'; }
"${COMPOSE[@]}" stop -t 5 laser-front-left laser-rear-left laser-rear-right laser-front-right depth-kinect fusion \
  >"$D/compose-stop.log" 2>&1
sleep 2  # the gateway applies the last deltas (fusion publishes at 4 Hz)
kept="$(map_state)"
log "map before down: $kept (known cells, bounds in m)"
check "the map before down is not empty" test "$(json 'j["map"].get("known_cells", 0)')" -gt 1000
t0=$(date +%s)
"${COMPOSE[@]}" down -t 5 >"$D/compose-down.log" 2>&1
log "compose down in $(( $(date +%s) - t0 )) s"
check "no container left" test "$(podman ps -a --format '{{.Names}}' | wc -l)" -eq 0
check "the map's volume is kept" podman volume exists "${PROJECT}_map"
"${COMPOSE[@]}" up -d gateway >"$D/compose-up-gateway.log" 2>&1 || { tail -30 "$D/compose-up-gateway.log"; exit 1; }
GW_PID="$(netns_pid gateway)"
map_back() { [ "$(map_state)" = "$kept" ]; }
check "the gateway alone, restarted, serves the map it had ($kept)" wait_for 30 map_back
check "no fusion status reached it (nothing new was fused)" test "$(json 'j.get("samples_fused", 0)')" = 0
check "the gateway says it loaded its file" sh -c "podman logs '$(container gateway)' 2>&1 | grep -q 'loaded /var/lib/tessera/world.twmf'"
"${COMPOSE[@]}" down -t 5 >>"$D/compose-down.log" 2>&1

# ------------------------------------------------------------------ secured
# compose.secure.yaml over the same files: a fresh test CA, its public files and
# the four identities' keys (never the CA's key) readable by the images' user.
bash "$SOURCE/deploy/security/make-test-ca.sh" "$D/ca" >"$D/make-test-ca.log" 2>&1 || { cat "$D/make-test-ca.log"; exit 1; }
install -d -m 0700 "$D/pki"
cp "$D"/ca/{identity_ca,permissions_ca}.pem "$D"/ca/{governance,permissions}.p7s \
  "$D"/ca/{sensor,sensor2,fusion,gateway}.{cert,key}.pem "$D/pki/"
chown -R 10001 "$D/pki"
export TESSERA_PKI_DIR="$D/pki"
SECURE=("${COMPOSE[@]}" -f "$SOURCE/deploy/containers/compose.secure.yaml")
t0=$(date +%s)
"${SECURE[@]}" up -d >"$D/compose-up-secure.log" 2>&1 || { tail -30 "$D/compose-up-secure.log"; exit 1; }
log "secured compose up in $(( $(date +%s) - t0 )) s"
GW_PID="$(netns_pid gateway)"
check "secured: seven containers running" test "$(podman ps --filter "label=io.podman.compose.project=$PROJECT" --format '{{.Names}}' | wc -l)" -eq 7
secured_entrypoints() {  # every container runs tessera with --security-name
  local c
  for c in $(podman ps --filter "label=io.podman.compose.project=$PROJECT" --format '{{.Names}}'); do
    podman inspect -f '{{.Config.Entrypoint}}' "$c" | grep -q -- '--security-name' || return 1
  done
}
check "secured: every container runs with a DDS Security identity" secured_entrypoints
check "secured: all five sensors fused (20 models each)" wait_for 120 all_sensors_fused
check "secured: the same sensors by name" test "$(json 'sorted(s["sensor_id"] for s in j["sensors"])')" = "$SENSOR_IDS"
check "secured: fusion rejected nothing" test "$(json 'j.get("samples_rejected")')" = 0
check "secured: the gateway started from the kept map (it loaded its file)" \
  sh -c "podman logs '$(container gateway)' 2>&1 | grep -q 'loaded /var/lib/tessera/world.twmf'"
t0=$(date +%s)
"${SECURE[@]}" down -t 5 >>"$D/compose-down.log" 2>&1
log "secured compose down in $(( $(date +%s) - t0 )) s"
check "no container left" test "$(podman ps -a --format '{{.Names}}' | wc -l)" -eq 0

log "containers: $PASS passed, $FAIL failed in $(( $(date +%s) - t_start )) s (teardown follows)"
[ "$FAIL" -eq 0 ]
