# Sourced by the shell tests: claims a DDS domain or a TCP port as
# tests/support/TestIds.h does (an exclusive flock on
# /tmp/tessera-test-ids/KIND-ID.lock, held by a descriptor this shell keeps open,
# and inherited by the tessera processes it starts), so that shell and C++ tests
# running side by side never share one.
#
#   claim_test_id VAR KIND FIRST COUNT   # e.g. claim_test_id DOMAIN domain 1 101
claim_test_id() {
  local var="$1" kind="$2" first="$3" count="$4" dir=/tmp/tessera-test-ids id fd
  mkdir -p -m 1777 "$dir"
  # The id claimed longest ago first (never claimed counts as oldest), as TestIds.h
  # does: a deployment killed on a domain can leave shared-memory ports behind.
  # One find for the lock files there are: a stat per id would take seconds for
  # the port range.
  local -A claimed=()
  local t f order=()
  while read -r t f; do
    id="${f#"$kind"-}"; id="${id%.lock}"
    [[ "$id" =~ ^[0-9]+$ ]] && [ "$id" -ge "$first" ] && [ "$id" -lt $((first + count)) ] && claimed[$id]="$t"
  done < <(find "$dir" -maxdepth 1 -name "$kind-*.lock" -printf '%T@ %f\n' 2>/dev/null)
  for ((id = first; id < first + count && ${#order[@]} < 64; ++id)); do
    [ -n "${claimed[$id]:-}" ] || order+=("$id")
  done
  mapfile -t -O "${#order[@]}" order < <(for id in "${!claimed[@]}"; do printf '%s %s\n' "${claimed[$id]}" "$id"; done |
    sort -n | awk '{print $2}')
  for id in "${order[@]}"; do
    exec {fd}<>"$dir/$kind-$id.lock" || continue
    if flock -n "$fd"; then
      touch "$dir/$kind-$id.lock"
      printf -v "$var" '%s' "$id"
      return 0
    fi
    exec {fd}<&-
  done
  echo "claim_test_id: every $kind id in [$first, $((first + count))) is taken" >&2
  return 1
}
