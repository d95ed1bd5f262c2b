#!/usr/bin/env bash
# The CPU a clean build takes, unity (the default) against one file a compile, with
# deploy/build.sh's flags: what CI pays three times (deploy/test.sh). Figures in
# docs/reliability.md, "Build cost".
#
#   bash deploy/bench/build_cost.sh [WORK_DIR]     (default /tmp/tessera-build-cost)
#
# Prints one line per mode: wall, user and system seconds of `ninja -j$(nproc)`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
work="${1:-/tmp/tessera-build-cost}"
command -v ninja >/dev/null || { echo "build_cost: needs ninja (deploy/install-deps.sh)" >&2; exit 2; }
mkdir -p "$work"
for mode in ON OFF; do
  dir="$work/unity-$mode"
  rm -rf "$dir"
  cmake -S "$root" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" \
    -DCMAKE_UNITY_BUILD="$mode" >/dev/null
  # bash's own `time`: the user and system seconds include ninja's children.
  TIMEFORMAT="unity=$mode: %R s wall, %U s user, %S s system"
  { time ninja -C "$dir" -j "$(nproc)" >"$work/build-$mode.log" 2>&1; } 2>&1
done
echo "commit $(git -C "$root" rev-parse --short HEAD), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
