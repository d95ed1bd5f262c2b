# Sourced by the shell tests: timestamped log lines and counted assertions.
#   log "text"              [ 12s] text  (seconds since this file was sourced)
#   check "what" CMD ARGS   runs CMD; counts it in PASS or FAIL and logs ok/FAILED
PASS=0 FAIL=0
t_start=$(date +%s)
log() { printf '[%3ds] %s\n' "$(( $(date +%s) - t_start ))" "$*"; }
check() {
  local what="$1"; shift
  if "$@"; then PASS=$((PASS + 1)); log "ok: $what"; else FAIL=$((FAIL + 1)); log "FAILED: $what"; fi
}
