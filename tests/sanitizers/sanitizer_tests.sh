#!/usr/bin/env bash
# The sanitizer step of CI (deploy/test.sh; docs/reliability.md, "Sanitizers"): builds
# the whole project with one sanitizer into a build folder of its own and runs the
# CTest suite in it, the integration tests spawning the instrumented `tessera`.
#
#   bash tests/sanitizers/sanitizer_tests.sh --kind address|thread --source . --build build/asan
#        [--build-only] [--costs FILE] [ctest args...]
#
# --build-only configures and builds, and runs nothing (deploy/test.sh builds one
# sanitizer's tree in the background while another suite runs). --costs seeds the
# build's CTest cost data (Testing/Temporary/CTestCostData.txt) from FILE, the plain
# suite's, when the build has none yet: CTest then starts the longest tests first, so
# that they do not trail the run on their own.
#
# address = ASan + UBSan (+ LeakSanitizer), thread = TSan. Every sanitizer report of
# every process (tests and the `tessera` children they start, whose stderr the tests
# keep in temporary folders) goes to a file under <build>/sanitizer-logs/ (log_path),
# so a report in a child fails this step even when the test that started it passed.
# Excluded, each for its reason (docs/reliability.md): the labels multihost and
# containers (they deploy the binary into network namespaces / podman images; a
# sanitizer runtime there tests the deployment, not our code, and the plain suite runs
# them) and fuzz (fuzz_smoke is itself an ASan+UBSan clang build).
set -euo pipefail

KIND="" SOURCE="" BUILD="" BUILD_ONLY=0 COSTS=""
while [ $# -gt 0 ]; do
  case "$1" in
    --kind) KIND="$2"; shift 2 ;;
    --source) SOURCE="$2"; shift 2 ;;
    --build) BUILD="$2"; shift 2 ;;
    --build-only) BUILD_ONLY=1; shift ;;
    --costs) COSTS="$2"; shift 2 ;;
    --) shift; break ;;
    *) break ;;
  esac
done
case "$KIND" in address|thread) ;; *) echo "sanitizer_tests: --kind must be address or thread" >&2; exit 2 ;; esac
[ -f "$SOURCE/tests/sanitizers/sanitizer_tests.sh" ] || { echo "sanitizer_tests: --source must name the repository" >&2; exit 2; }
[ -n "$BUILD" ] || { echo "sanitizer_tests: --build is required" >&2; exit 2; }
SOURCE="$(cd "$SOURCE" && pwd)"
# Absolute: the tests run in subfolders, and log_path is resolved from each process's cwd.
mkdir -p "$BUILD"
BUILD="$(cd "$BUILD" && pwd)"
supp="$SOURCE/tests/sanitizers"

# The suppressions name functions and libraries; without a symbolizer the reports hold
# bare addresses, nothing matches, and third-party leaks fail the step with no hint why.
symbolizer="$(command -v llvm-symbolizer || true)"
if [ -z "$symbolizer" ]; then
  echo "sanitizer_tests[$KIND]: llvm-symbolizer not found on PATH: sanitizer reports would not be" >&2
  echo "  symbolized and tests/sanitizers/*.supp would match nothing; install the llvm package" >&2
  echo "  (deploy/install-deps.sh does)" >&2
  exit 2
fi

start=$(date +%s)
echo "sanitizer_tests[$KIND]: configuring and building $BUILD"
bash "$SOURCE/tests/sanitizers/configure.sh" --kind "$KIND" --source "$SOURCE" --build "$BUILD"
cmake --build "$BUILD" -j "$(nproc)"
built=$(date +%s)
if [ "$BUILD_ONLY" = 1 ]; then
  echo "sanitizer_tests[$KIND]: built in $((built - start)) s (--build-only)"
  exit 0
fi
costs_here="$BUILD/Testing/Temporary/CTestCostData.txt"
if [ -n "$COSTS" ] && [ -f "$COSTS" ] && [ ! -f "$costs_here" ]; then
  mkdir -p "$(dirname "$costs_here")"
  cp "$COSTS" "$costs_here"
fi

# Tests that leave out a scenario too heavy for two cores when instrumented read this.
export TESSERA_SANITIZER="$KIND"
logs="$BUILD/sanitizer-logs"
rm -rf "$logs"
mkdir -p "$logs"
common="halt_on_error=1:log_path=$logs/report:print_suppressions=0"
run=()
if [ "$KIND" = address ]; then
  # new_delete_type_mismatch=0: Fast DDS 2.9 (Debian's libfastrtps.so.2.9) deletes its own
  # endpoints with a sized delete of the wrong type in ~RTPSReader/~RTPSWriter, inside
  # the library, on every participant teardown; ASan cannot suppress that by frame.
  export ASAN_OPTIONS="$common:external_symbolizer_path=$symbolizer:detect_leaks=1:abort_on_error=0:detect_stack_use_after_return=1:check_initialization_order=1:new_delete_type_mismatch=0"
  export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
  export UBSAN_OPTIONS="$common:print_stacktrace=1"
else
  export TSAN_OPTIONS="$common:external_symbolizer_path=$symbolizer:second_deadlock_stack=1:suppressions=$supp/tsan.supp"
  # TSan's shadow layout needs the classic address space; setarch -R (no ASLR, inherited
  # by every child) keeps it working on kernels with large mmap_rnd_bits.
  run=(setarch "$(uname -m)" -R)
fi

status=0
(cd "$BUILD" && "${run[@]}" ctest --output-on-failure -j "$(nproc)" --timeout 1200 \
  -LE '^(multihost|containers|fuzz)$' "$@") || status=1
done_at=$(date +%s)

mapfile -t reports < <(find "$logs" -type f -size +0 | sort)
if [ ${#reports[@]} -gt 0 ]; then
  for r in "${reports[@]}"; do echo "--- $r ---"; head -n 80 "$r"; done
  echo "sanitizer_tests[$KIND]: ${#reports[@]} sanitizer report(s) above (files in $logs)"
  status=1
fi
echo "sanitizer_tests[$KIND]: build $((built - start)) s, tests $((done_at - built)) s"
[ $status -eq 0 ] && echo "sanitizer_tests[$KIND]: clean" || echo "sanitizer_tests[$KIND]: FAILED"
exit $status
