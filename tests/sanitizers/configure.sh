#!/usr/bin/env bash
# Configures one sanitizer build folder; shared by tests/sanitizers/sanitizer_tests.sh and
# tests/fuzz/fuzz_smoke.sh so that both configure the address folder identically (a
# different cache value would rebuild everything):
#
#   bash tests/sanitizers/configure.sh --kind address|thread --source . --build DIR
#
# address: ASan + UBSan. With clang (deploy/install-deps.sh installs it) the folder also
#   holds the libFuzzer targets (-DTESSERA_FUZZ=ON: libraries get -fsanitize=fuzzer-no-link
#   too), so the fuzz smoke run and the ASan suite share one build; without clang it is
#   a GCC build without fuzz targets.
# thread: TSan, with the default compiler (GCC).
# Both at -O1 -g1: cheaper to compile and link than RelWithDebInfo's -O2 -g
# (docs/reliability.md, "Sanitizers"), and -g1 keeps the line tables, so every report
# still names file:line.
set -euo pipefail

KIND="" SOURCE="" BUILD=""
while [ $# -gt 0 ]; do
  case "$1" in
    --kind) KIND="$2"; shift 2 ;;
    --source) SOURCE="$2"; shift 2 ;;
    --build) BUILD="$2"; shift 2 ;;
    *) echo "configure: unknown argument $1" >&2; exit 2 ;;
  esac
done
case "$KIND" in address|thread) ;; *) echo "configure: --kind must be address or thread" >&2; exit 2 ;; esac
[ -f "$SOURCE/CMakeLists.txt" ] || { echo "configure: --source must name the repository" >&2; exit 2; }
[ -n "$BUILD" ] || { echo "configure: --build is required" >&2; exit 2; }

flags="-O1 -g1 -DNDEBUG"
args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo -DTESSERA_SANITIZE="$KIND"
      -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$flags" -DCMAKE_C_FLAGS_RELWITHDEBINFO="$flags")
if [ "$KIND" = address ] && command -v clang++ >/dev/null && command -v clang >/dev/null; then
  args+=(-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DTESSERA_FUZZ=ON)
fi
generator=()
command -v ninja >/dev/null && [ ! -f "$BUILD/CMakeCache.txt" ] && generator=(-G Ninja)
cmake -S "$SOURCE" -B "$BUILD" "${generator[@]}" "${args[@]}" >/dev/null
