#!/usr/bin/env bash
# Runs a heavy test unless its variable is set to 0; then it reports a skip
# (exit 77, CTest's SKIP_RETURN_CODE) naming the variable. Usage:
#   run_if_enabled.sh VAR "what it costs" command args...
var="$1"; cost="$2"; shift 2
if [ "${!var:-1}" = 0 ]; then
  echo "SKIP: $var=0 skips this test ($cost); unset it to run"
  exit 77
fi
exec "$@"
