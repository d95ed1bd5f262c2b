#!/usr/bin/env bash
# The README's second command: set up, build, and run every test with CTest.
# Tests that need ../shared/data report themselves skipped (naming the path) when it is absent.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${TESSERA_BUILD_DIR:-$root/build}"
bash "$root/deploy/build.sh"

# Then the same suite under TSan and under ASan+UBSan, each its own build folder in $build
# (docs/reliability.md, "Sanitizers"; the address folder is the one fuzz_smoke builds its
# fuzz targets in). TESSERA_SANITIZER_TESTS: 1 (the default) = both, "address" or
# "thread" = one, 0 = none (for a quick local run; CI runs both).
kinds="${TESSERA_SANITIZER_TESTS:-1}"
[ "$kinds" = 1 ] && kinds="thread address"
[ "$kinds" = 0 ] && kinds=""
read -r -a kinds <<< "$kinds"

# Much of a suite's time is waiting (processes discovering each other, replays at
# their rate, containers), so the next sanitizer tree is built meanwhile, in the
# background at the lowest priority, where the suite's tests always come first. The
# thread tree is built beside the plain suite; the address tree, which fuzz_smoke in
# the plain suite also builds into, only once that suite is done.
background=""
log_of() { echo "$build/sanitize-$1-build.log"; }
prebuild() {
  echo "test: building the $1 sanitizer tree in the background (nice 19; log $(log_of "$1"))"
  mkdir -p "$build"
  setsid nice -n 19 bash "$root/tests/sanitizers/sanitizer_tests.sh" --kind "$1" --source "$root" \
    --build "$build/sanitize-$1" --build-only > "$(log_of "$1")" 2>&1 &
  background=$!
}
await_prebuild() {
  [ -n "$background" ] || return 0
  # Its failure is not fatal here: the foreground step builds again and shows the error.
  wait "$background" || echo "test: the background build of the $1 tree failed; building it again ($(log_of "$1"))"
  background=""
}
trap '[ -z "$background" ] || kill -- "-$background" 2>/dev/null || true' EXIT

[ "${kinds[0]:-}" = thread ] && prebuild thread
# On a failure, what the failed tests said is printed again at the end
# (deploy/ctest-digest.py), where a log's tail shows it.
digest() { python3 "$root/deploy/ctest-digest.py" "$1" || true; }
rc=0
(cd "$build" && ctest --output-on-failure -j "$(nproc)" --timeout 600 "$@") || rc=$?
[ "$rc" -eq 0 ] || { digest "$build"; exit "$rc"; }

[ ${#kinds[@]} -eq 0 ] && echo "SKIP: sanitizer suites (TESSERA_SANITIZER_TESTS=0)"
for i in "${!kinds[@]}"; do
  kind="${kinds[$i]}"
  await_prebuild "$kind"
  next="${kinds[$((i + 1))]:-}"
  [ -n "$next" ] && prebuild "$next"
  bash "$root/tests/sanitizers/sanitizer_tests.sh" --kind "$kind" --source "$root" --build "$build/sanitize-$kind" \
    --costs "$build/Testing/Temporary/CTestCostData.txt" "$@" || rc=$?
  [ "$rc" -eq 0 ] || { digest "$build/sanitize-$kind"; exit "$rc"; }
done
