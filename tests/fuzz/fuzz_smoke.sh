#!/usr/bin/env bash
# The fuzz smoke run of CI (CTest label "fuzz"): builds every libFuzzer target with
# clang, ASan and UBSan into the sanitizer step's address folder, then runs each for a short
# time on its corpus. A crash, a sanitizer report, a leak or a timeout of one input
# fails the run and leaves the reproducer in the work folder (printed).
#
#   bash tests/fuzz/fuzz_smoke.sh --source . --build build/fuzz [--seconds 60] [--jobs 2]
#
# --seconds is each target's time, divided by its TIME_DIVISOR where tests/fuzz/CMakeLists.txt
# gives one (small parsers whose coverage stops growing in a fraction of the time).
#
# The repository's corpus (tests/fuzz/corpus/<what>/) is read, never written: new
# inputs libFuzzer finds go to a scratch folder first in its corpus list. The longer
# run (docs/reliability.md) is the same command with --seconds 3600.
set -euo pipefail

SOURCE="" BUILD="" SECONDS_EACH=60 JOBS=2
while [ $# -gt 0 ]; do
  case "$1" in
    --source) SOURCE="$2"; shift 2 ;;
    --build) BUILD="$2"; shift 2 ;;
    --seconds) SECONDS_EACH="$2"; shift 2 ;;
    --jobs) JOBS="$2"; shift 2 ;;
    *) echo "fuzz_smoke: unknown argument $1" >&2; exit 2 ;;
  esac
done
[ -f "$SOURCE/tests/fuzz/CMakeLists.txt" ] || { echo "fuzz_smoke: --source must name the repository" >&2; exit 2; }
[ -n "$BUILD" ] || { echo "fuzz_smoke: --build is required" >&2; exit 2; }
command -v clang++ >/dev/null || { echo "SKIP: fuzz_smoke needs clang++ (deploy/install-deps.sh installs clang)"; exit 77; }

SOURCE="$(cd "$SOURCE" && pwd)"
# The address-sanitizer folder of the sanitizer step (tests/sanitizers/configure.sh: with
# clang it holds the fuzz targets too), so that CI builds these libraries once for both.
echo "fuzz_smoke: configuring $BUILD (clang, ASan+UBSan, -DTESSERA_FUZZ=ON)"
bash "$SOURCE/tests/sanitizers/configure.sh" --kind address --source "$SOURCE" --build "$BUILD"
# Every fuzz target tests/fuzz/CMakeLists.txt defines (one per parser/decoder).
mapfile -t targets < <(sed -n 's/^tessera_fuzz_target(\(fuzz_[a-z0-9_]*\).*/\1/p' "$SOURCE/tests/fuzz/CMakeLists.txt")
[ ${#targets[@]} -gt 0 ] || { echo "fuzz_smoke: no fuzz targets found" >&2; exit 1; }
echo "fuzz_smoke: building ${targets[*]}"
cmake --build "$BUILD" -j "$(nproc)" --target "${targets[@]}"

work="$(mktemp -d "${TMPDIR:-/tmp}/tessera-fuzz-XXXX")"
echo "fuzz_smoke: ${#targets[@]} targets, ${SECONDS_EACH} s each (or less, TIME_DIVISOR), $JOBS at a time; work folder $work"
run_one() {
  local t="$1" what="${1#fuzz_}"
  local divisor; divisor="$(sed -n "s/^tessera_fuzz_target($t .*TIME_DIVISOR \([0-9]*\).*/\1/p" "$SOURCE/tests/fuzz/CMakeLists.txt")"
  local seconds=$(( SECONDS_EACH / ${divisor:-1} ))
  [ "$seconds" -ge 1 ] || seconds=1
  local exe; exe="$(find "$BUILD" -type f -name "$t" -perm -u+x | head -n1)"
  [ -n "$exe" ] || { echo "$t: executable not found" > "$work/$t.result"; return 1; }
  mkdir -p "$work/$t/new" "$work/$t/artifacts"
  local corpus=("$work/$t/new")
  [ -d "$SOURCE/tests/fuzz/corpus/$what" ] && corpus+=("$SOURCE/tests/fuzz/corpus/$what")
  # detect_leaks stays on: a leak in a parser is a finding. -rss_limit_mb bounds memory.
  if ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
     "$exe" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
       -artifact_prefix="$work/$t/artifacts/" "${corpus[@]}" > "$work/$t.log" 2>&1; then
    echo "$t: ok (${seconds} s, $(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/$t.log" | grep -o '[0-9]*$') runs," \
         "corpus $(find "${corpus[@]}" -type f | wc -l) files)" > "$work/$t.result"
  else
    echo "$t: FAILED, log $work/$t.log, reproducer(s): $(ls "$work/$t/artifacts" | tr '\n' ' ')" > "$work/$t.result"
    return 1
  fi
}
export -f run_one
export BUILD SOURCE SECONDS_EACH work
status=0
printf '%s\n' "${targets[@]}" | xargs -P "$JOBS" -I{} bash -c 'run_one "$1"' _ {} || status=1
cat "$work"/*.result
if [ $status -ne 0 ]; then
  for t in "${targets[@]}"; do
    grep -q FAILED "$work/$t.result" 2>/dev/null && { echo "--- $t (last lines) ---"; tail -n 40 "$work/$t.log"; }
  done
  echo "fuzz_smoke: FAILED (work folder kept: $work)"
  exit 1
fi
rm -rf "$work"
echo "fuzz_smoke: all ${#targets[@]} targets ran clean (${SECONDS_EACH} s each, or less by TIME_DIVISOR)"
