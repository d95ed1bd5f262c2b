#!/usr/bin/env bash
# Installs the dependencies (deploy/install-deps.sh), configures and builds Tessera
# into build/ (or $TESSERA_BUILD_DIR). Idempotent; used by demo.sh and test.sh.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${TESSERA_BUILD_DIR:-$root/build}"
if [ "$(id -u)" -eq 0 ]; then
  bash "$root/deploy/install-deps.sh"
else
  echo "build: not root, skipping package installation (run deploy/install-deps.sh as root once)"
fi
generator=()
command -v ninja >/dev/null && [ ! -f "$build/CMakeCache.txt" ] && generator=(-G Ninja)
# -g1 (line tables: perf and backtraces still name file:line) instead of -g: cheaper
# to compile, and CI builds three times (deploy/test.sh). Same code as -O2 -g.
cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" >/dev/null
cmake --build "$build" -j "$(nproc)"
