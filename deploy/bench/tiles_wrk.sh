#!/bin/sh
# Load benchmark of the tile server with a live update stream (docs/gateway.md).
#   deploy/bench/tiles_wrk.sh [BUILD_DIR] [DURATION_S] [CONNECTIONS] [CACHE_MB]
# Starts tessera_tile_bench (an HttpServer over the gateway's wavelet world map,
# 2048 x 2048 cells, fed map updates at 10 Hz), runs wrk over random tiles of every
# zoom, prints tiles/s and p99.
set -eu
BUILD=${1:-build}
DURATION=${2:-10}
CONNS=${3:-16}
CACHE_MB=${4:-64}
PORT=${PORT:-18090}
BIN="$BUILD/gateway/tessera_tile_bench"
HERE=$(cd "$(dirname "$0")" && pwd)
command -v wrk >/dev/null || { echo "wrk not installed (deploy/install-deps.sh)" >&2; exit 1; }
[ -x "$BIN" ] || { echo "build $BIN first: cmake --build $BUILD --target tessera_tile_bench" >&2; exit 1; }
LOG=$(mktemp)
"$BIN" --port "$PORT" --side-cells 2048 --update-hz 10 --cache-mb "$CACHE_MB" >"$LOG" 2>&1 &
PID=$!
trap 'kill $PID 2>/dev/null || true; rm -f "$LOG"' EXIT
for _ in $(seq 1 100); do grep -q '^listening' "$LOG" && break; sleep 0.1; done
grep -q '^listening' "$LOG" || { cat "$LOG" >&2; exit 1; }
Z=$(sed -n 's/^listening port=[0-9]* max_zoom=\([0-9]*\)$/\1/p' "$LOG")
echo "server: $(head -1 "$LOG"), cache ${CACHE_MB} MiB, updates 10 Hz; wrk -t2 -c$CONNS -d${DURATION}s"
# Server CPU time (user + system, clock ticks) around the run: CPU per tile is less
# sensitive than tiles/s to other load on the machine.
ticks() { awk '{print $14 + $15}' "/proc/$PID/stat"; }
T0=$(ticks)
MAX_ZOOM=$Z wrk -t2 -c"$CONNS" -d"${DURATION}s" --latency -s "$HERE/tiles.lua" "http://127.0.0.1:$PORT/"
T1=$(ticks)
kill -INT $PID
wait $PID || true
tail -1 "$LOG"
TILES=$(sed -n 's/^served tiles=\([0-9]*\).*/\1/p' "$LOG")
HZ=$(getconf CLK_TCK)
awk -v t="$((T1 - T0))" -v hz="$HZ" -v n="$TILES" \
  'BEGIN { printf "server cpu %.2f s, %.3f ms per tile (updates included)\n", t / hz, (n > 0 ? 1000 * t / hz / n : 0) }'
