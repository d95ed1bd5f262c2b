#!/usr/bin/env bash
# The README's second command: set up, build, and run every test with CTest.
# Tests that need ../shared/data report themselves skipped (naming the path) when it is absent.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${TESSERA_BUILD_DIR:-$root/build}"
bash "$root/deploy/build.sh"
cd "$build"
ctest --output-on-failure -j "$(nproc)" --timeout 600 "$@"
# Then the same suite under ASan+UBSan and under TSan, each its own build folder in $build
# (docs/reliability.md, "Sanitizers"; the address folder is the one fuzz_smoke built its
# fuzz targets in). TESSERA_SANITIZER_TESTS: 1 (the default) = both, "address" or
# "thread" = one, 0 = none (for a quick local run; CI runs both).
kinds="${TESSERA_SANITIZER_TESTS:-1}"
[ "$kinds" = 1 ] && kinds="address thread"
if [ "$kinds" = 0 ]; then
  echo "SKIP: sanitizer suites (TESSERA_SANITIZER_TESTS=0)"
else
  for kind in $kinds; do
    bash "$root/tests/sanitizers/sanitizer_tests.sh" --kind "$kind" --source "$root" --build "$build/sanitize-$kind" "$@"
  done
fi
