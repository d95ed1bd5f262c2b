#!/usr/bin/env bash
# The rough cost of DDS Security end to end (docs/deploy.md, "DDS Security"): the
# same CARMEN replay (laser --replay fast, paced by fusion) through laser -> fusion
# -> gateway, once plain and once with authentication, access control and AES-GCM
# encryption, on one host over UDP loopback. Prints one line per run: time from
# the laser's start to its first match with fusion (discovery, plus the handshake
# when secured), the replay's wall time and rate, and the CPU seconds of each process.
#
#   bash deploy/security/bench-security.sh --tessera build/app/tessera \
#        --log ../shared/data/intel-lab/intel-corrected.log.gz [--scans 500] [--domain 77] [--runs 3]
set -euo pipefail

TESSERA= LOG= SCANS=500 DOMAIN=77 RUNS=3
while [ $# -gt 0 ]; do
  case $1 in
    --tessera) TESSERA=$2; shift 2 ;;
    --log) LOG=$2; shift 2 ;;
    --scans) SCANS=$2; shift 2 ;;
    --domain) DOMAIN=$2; shift 2 ;;
    --runs) RUNS=$2; shift 2 ;;
    *) echo "usage: $0 --tessera BIN --log LOG [--scans N] [--domain D] [--runs R]" >&2; exit 64 ;;
  esac
done
[ -x "$TESSERA" ] && [ -f "$LOG" ] || { echo "$0: needs --tessera BIN and --log LOG" >&2; exit 64; }
HERE=$(cd "$(dirname "$0")" && pwd)
WORK=$(mktemp -d /tmp/tessera-bench-security.XXXXXX)
PIDS=()
cleanup() {
  local p
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$WORK"
}
trap cleanup EXIT
bash "$HERE/make-test-ca.sh" "$WORK/pki" >/dev/null

now_ms() { date +%s%3N; }
# SIGTERM to the process that /usr/bin/time PID runs, so that time reports its CPU.
stop_timed() {
  local p c
  for p in "$@"; do
    for c in $(cat "/proc/$p/task/$p/children" 2>/dev/null); do kill "$c" 2>/dev/null || true; done
  done
  wait "$@" 2>/dev/null || true
}
cpu_s() { awk '{printf "%.2f", $1 + $2}' "$1"; }  # user + sys from /usr/bin/time -f '%U %S'

run() {
  local mode=$1 r=$2 sec_f=() sec_g=() sec_l=()
  if [ "$mode" = secure ]; then
    sec_f=(--security-dir "$WORK/pki" --security-name fusion)
    sec_g=(--security-dir "$WORK/pki" --security-name gateway)
    sec_l=(--security-dir "$WORK/pki" --security-name sensor)  # may write the ids sensor and sensor-* only
  fi
  local d="$WORK/$mode-$r"
  mkdir -p "$d"
  /usr/bin/time -f '%U %S' -o "$d/fusion.time" "$TESSERA" fusion --domain "$DOMAIN" "${sec_f[@]}" >"$d/fusion.out" 2>"$d/fusion.err" &
  local fusion=$!
  PIDS+=("$fusion")
  /usr/bin/time -f '%U %S' -o "$d/gateway.time" "$TESSERA" gateway --domain "$DOMAIN" --port 0 "${sec_g[@]}" >"$d/gateway.out" 2>"$d/gateway.err" &
  local gateway=$!
  PIDS+=("$gateway")
  sleep 2
  local t0 t1
  t0=$(now_ms)
  /usr/bin/time -f '%U %S' -o "$d/laser.time" "$TESSERA" laser --source log --log "$LOG" --sensor-id sensor-bench \
    --replay fast --max-scans "$SCANS" --domain "$DOMAIN" "${sec_l[@]}" >"$d/laser.out" 2>"$d/laser.err"
  t1=$(now_ms)
  # The first line the laser prints after matching (its replay start) is not
  # timestamped; the match time is measured apart, below, with a 1-scan replay.
  stop_timed "$gateway" "$fusion"
  local t2 t3
  "$TESSERA" fusion --domain "$DOMAIN" "${sec_f[@]}" >/dev/null 2>&1 &
  fusion=$!
  PIDS+=("$fusion")
  sleep 2
  t2=$(now_ms)
  "$TESSERA" laser --source log --log "$LOG" --sensor-id sensor-bench-match --replay fast --max-scans 1 \
    --domain "$DOMAIN" "${sec_l[@]}" >/dev/null 2>&1
  t3=$(now_ms)
  kill "$fusion"
  wait "$fusion" 2>/dev/null || true
  awk -v m="$mode" -v r="$r" -v n="$SCANS" -v ms=$((t1 - t0)) -v one=$((t3 - t2)) \
      -v lc="$(cpu_s "$d/laser.time")" -v fc="$(cpu_s "$d/fusion.time")" -v gc="$(cpu_s "$d/gateway.time")" \
    'BEGIN { printf "%-6s run %d: %d scans in %.2f s = %.0f scans/s; 1-scan laser run (start, match, send, ack) %.2f s; CPU s laser %s fusion %s gateway %s\n", m, r, n, ms / 1000, n * 1000 / ms, one / 1000, lc, fc, gc }'
}

for r in $(seq 1 "$RUNS"); do
  run plain "$r"
  run secure "$r"
done
