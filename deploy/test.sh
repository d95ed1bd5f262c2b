#!/usr/bin/env bash
# The README's second command: set up, build, and run every test with CTest.
# Tests that need ../shared/data report themselves skipped (naming the path) when it is absent.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${TESSERA_BUILD_DIR:-$root/build}"
bash "$root/deploy/build.sh"
cd "$build"
ctest --output-on-failure -j "$(nproc)" --timeout 600 "$@"
