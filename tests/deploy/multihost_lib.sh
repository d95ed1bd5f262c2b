# Sourced by the multi-host tests (multihost_test.sh, multihost_shards_test.sh): hosts
# as network namespaces on one bridge, processes on them, the gateway's HTTP API and
# map, and teardown. The caller sets, before sourcing:
#   P         prefix of this run's namespace names (unique per run)
#   NS        every host's short name, the bridge's namespace "sw" first
#   WORK      this run's folder (logs, derived logs, maps, the hosts' /dev/shm)
#   KEEP_LOGS 1: keep $WORK also when the test passes
#   SCANS RATE_HZ   what paced_log writes
# and sources checks.sh (log, check). Maps are compared by multihost_maps.py (its
# docstring), with the rule multihost_test.sh's header derives.
MULTIHOST_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"

# multihost_args NAME "$@": the options both tests take (--tessera, --profiles, --data,
# --scans, --keep-logs) into TESSERA PROFILES DATA SCANS KEEP_LOGS (and RATE_HZ 2),
# then what every run needs: the binary, the profiles and root. skip and the errors
# name NAME.
multihost_args() {
  MULTIHOST_NAME="$1"
  shift
  TESSERA="" PROFILES="" DATA="" SCANS=40 RATE_HZ=2 KEEP_LOGS=0
  while [ $# -gt 0 ]; do
    case "$1" in
      --tessera) TESSERA="$2"; shift 2 ;;
      --profiles) PROFILES="$2"; shift 2 ;;
      --data) DATA="$2"; shift 2 ;;
      --scans) SCANS="$2"; shift 2 ;;
      --keep-logs) KEEP_LOGS=1; shift ;;
      *) echo "$MULTIHOST_NAME: unknown argument $1" >&2; exit 2 ;;
    esac
  done
  [ -x "$TESSERA" ] || { echo "$MULTIHOST_NAME: --tessera must name the tessera binary" >&2; exit 2; }
  [ -f "$PROFILES/lan.xml" ] || { echo "$MULTIHOST_NAME: --profiles must name deploy/profiles" >&2; exit 2; }
  [ "$(id -u)" -eq 0 ] || skip "needs root for network namespaces (run as root, e.g. in CI)"
}
skip() { echo "SKIP: $MULTIHOST_NAME: $*"; exit 77; }

ns() { echo "$P-$1"; }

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

TRACER=""  # the running run's status tracer, if any
teardown() {  # trap teardown EXIT
  local rc=$?
  set +e
  [ -n "$TRACER" ] && kill "$TRACER" 2>/dev/null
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

# setup_hosts HOST:ADDRESS...: each host a namespace with eth0 on the bridge br0 of
# the namespace sw (which the caller made: its `ip netns add` is the probe that
# namespaces work here at all), a multicast route, and a /dev/shm of its own.
setup_hosts() {
  local sw; sw="$(ns sw)"
  ip -n "$sw" link set lo up
  ip -n "$sw" link add br0 type bridge
  ip -n "$sw" link set br0 up
  local h addr spec
  for spec in "$@"; do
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

# The gateway http_get and json read: HTTP on GW_HOST's loopback, port GW_PORT.
GW_HOST=gw GW_PORT=8080
http_get() {  # http_get PATH
  ip netns exec "$(ns "$GW_HOST")" curl -sf --max-time 5 "http://127.0.0.1:$GW_PORT$1"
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

# paced_log SRC DST [SKIP]: $SCANS scans of a CARMEN log, after its first SKIP
# (default 0), with their stamps
# rewritten to $RATE_HZ, so that `--replay recorded` publishes at a steady rate
# whatever the log's own stamps (the Intel log keeps one scan every ~3 s). Derived
# data, in $WORK only. A recorded-rate laser is a live sensor: it drops a scan it
# cannot write within its writer history (the callers' headers say why their rate
# loses none).
paced_log() {
  python3 - "$1" "$2" "$SCANS" "$RATE_HZ" "${3:-0}" <<'EOF'
import gzip, sys
src, dst, scans, rate, skip = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5])
n = 0
with gzip.open(src, "rt", errors="replace") as f, open(dst, "w") as out:
    for line in f:
        if not line.startswith("FLASER"):
            continue
        if skip > 0:
            skip -= 1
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

# save_map FILE: the whole map as one palette PNG (one index per cell, row 0 north)
# in FILE and its map.yaml (origin) in FILE.yaml. Fails when the gateway has none.
save_map() {
  http_get /map.png >"$1" && http_get /map.yaml >"$1.yaml" && [ -s "$1" ]
}
# settle_map FILE: waits until two reads of the map 1 s apart are equal (the last
# chunks go out at fusion's next publication, 4 Hz), leaves the last read in FILE.
settle_map() {
  local before="" after=""
  sleep 1
  for _ in $(seq 10); do
    save_map "$1" && before="$(sha256sum <"$1")"
    sleep 1
    save_map "$1" && after="$(sha256sum <"$1")"
    [ -n "$before" ] && [ "$before" = "$after" ] && return 0
  done
  return 1
}

# map_compare [--base FILE] [--shard I/N] [--subset] RUN REF...: RUN's map against
# the references, each one sensor alone (multihost_maps.py compare). Prints one
# line of counts; fails on any cell outside the bound.
map_compare() { python3 "$MULTIHOST_DIR/multihost_maps.py" compare "$@"; }
