#!/usr/bin/env bash
# Runs a heavy test only when its variable is set to 1; otherwise reports a skip
# (exit 77, CTest's SKIP_RETURN_CODE) naming the variable. Usage:
#   run_if_enabled.sh VAR "what it costs" command args...
var="$1"; cost="$2"; shift 2
if [ "${!var:-0}" != 1 ]; then
  echo "SKIP: set $var=1 to run this test ($cost)"
  exit 77
fi
exec "$@"
