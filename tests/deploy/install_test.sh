#!/usr/bin/env bash
# `cmake --install` as a user runs it: into an empty prefix, every file a deployment
# needs in its place, and the installed tessera run from an empty directory. As
# root the source and build trees are hidden for that run (an empty tmpfs over each,
# in a private mount namespace), so a path into either baked into the binary fails
# the test; the demo then serves its status and a tile. The systemd units are
# checked with `systemd-analyze verify` (no warning allowed), the man page with groff.
#
#   bash tests/deploy/install_test.sh --build build --source .
set -euo pipefail
BUILD="" SOURCE=""
while [ $# -gt 0 ]; do
  case "$1" in
    --build) BUILD="$(cd "$2" && pwd)"; shift 2 ;;
    --source) SOURCE="$(cd "$2" && pwd)"; shift 2 ;;
    *) echo "install: unknown argument $1" >&2; exit 2 ;;
  esac
done
[ -f "$BUILD/CMakeCache.txt" ] || { echo "install: --build must name a configured build tree" >&2; exit 2; }
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$here/claim_ids.sh"

T="$(mktemp -d /tmp/tessera-install-XXXXXX)"
demo_pid=""
cleanup() {
  local rc=$?
  [ -n "$demo_pid" ] && kill -TERM "$demo_pid" 2>/dev/null && wait "$demo_pid" 2>/dev/null
  [ "$rc" -eq 0 ] && rm -rf "$T" || echo "install: files kept in $T"
  exit "$rc"
}
trap cleanup EXIT
source "$here/checks.sh"

P="$T/prefix"
cmake --install "$BUILD" --prefix "$P" >"$T/install.log" || { cat "$T/install.log"; exit 1; }
expected=(
  bin/tessera share/man/man1/tessera.1
  share/tessera/profiles/lan.xml share/tessera/profiles/discovery-server.xml share/tessera/profiles/locked-down.xml
  share/tessera/security/governance.xml share/tessera/security/make-test-ca.sh
  share/tessera/systemd/laser.env.example share/tessera/systemd/depth.env.example
  share/tessera/grafana/tessera-dashboard.json
  share/doc/tessera/README.md share/doc/tessera/deploy.md share/doc/tessera/SECURITY.md
  lib/systemd/system/tessera-fusion.service lib/systemd/system/tessera-gateway.service
  lib/systemd/system/tessera-laser@.service lib/systemd/system/tessera-depth@.service
  lib/systemd/system/tessera-.service.d/tessera.conf
  lib/sysusers.d/tessera.conf etc/tessera/fusion.env etc/tessera/gateway.env
)
missing=()
for f in "${expected[@]}"; do [ -f "$P/$f" ] || missing+=("$f"); done
check "every file in the prefix (missing: ${missing[*]:-none})" test "${#missing[@]}" -eq 0
check "tessera and make-test-ca.sh are executable" test -x "$P/bin/tessera" -a -x "$P/share/tessera/security/make-test-ca.sh"
check "the per-sensor folders exist" test -d "$P/etc/tessera/laser" -a -d "$P/etc/tessera/depth"
# The units name the installed binary and configuration, not the build's.
check "the units name $P/bin/tessera and $P/etc/tessera" \
  bash -c "grep -q '^ExecStart=$P/bin/tessera fusion ' '$P/lib/systemd/system/tessera-fusion.service' &&
           grep -q '^EnvironmentFile=$P/etc/tessera/laser/%i.env' '$P/lib/systemd/system/tessera-laser@.service'"
check "nothing installed names the build tree" bash -c "! grep -rlI -- '$BUILD' '$P'"
check "no RUNPATH into the build tree" bash -c "! readelf -d '$P/bin/tessera' | grep -E 'R(UN)?PATH' | grep -q -- '$BUILD'"
build_version="$("$BUILD/app/tessera" --version)"

# --- The installed binary from an empty directory, source and build trees hidden.
mkdir -p "$T/empty"
claim_test_id DOMAIN domain 1 101
claim_test_id PORT port 20000 20000
run_installed=(env -C "$T/empty" "$P/bin/tessera")
if [ "$(id -u)" -eq 0 ] && command -v unshare >/dev/null; then
  # The build tree first: it may lie inside the source tree, which then hides it.
  hide=""
  for d in "$BUILD" "$SOURCE"; do [ -n "$d" ] && hide+="mount -t tmpfs none '$d' || exit 1; "; done
  # exec: the signals the test sends reach tessera itself.
  run_hidden=(unshare --mount --propagation private bash -c "$hide"'cd "$0" || exit 1; exec "$@"' "$T/empty" "$P/bin/tessera")
  hidden="source and build trees hidden"
else
  run_hidden=("${run_installed[@]}")
  hidden="trees not hidden: not root"
fi
check "the installed tessera --version is the build's ($build_version; $hidden)" \
  test "$("${run_hidden[@]}" --version)" = "$build_version"
"${run_hidden[@]}" demo --duration 60 --port "$PORT" --domain "$DOMAIN" >"$T/demo.out" 2>"$T/demo.err" &
demo_pid=$!
status_ok() {
  curl -sf --max-time 2 "http://127.0.0.1:$PORT/api/status" -o "$T/status.json" &&
    python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); sys.exit(0 if j.get("sensors_seen") == 4 and j["map"]["known_cells"] > 10000 else 1)' "$T/status.json"
}
ok=1
for _ in $(seq 1 300); do status_ok && { ok=0; break; }; kill -0 "$demo_pid" 2>/dev/null || break; sleep 0.2; done
check "the installed demo fuses four sensors into the map ($hidden)" test "$ok" -eq 0
check "and serves a PNG tile" bash -c "curl -sf --max-time 5 'http://127.0.0.1:$PORT/tiles/0/0/0.png' | head -c 4 | od -An -c | grep -q 'P   N   G'"
kill -TERM "$demo_pid"
demo_rc=0; wait "$demo_pid" || demo_rc=$?
demo_pid=""
check "the installed demo exits cleanly on SIGTERM (rc $demo_rc)" \
  bash -c "[ $demo_rc -eq 0 ] && grep -q 'all processes exited cleanly' '$T/demo.err'"
[ "$FAIL" -eq 0 ] || { echo "--- demo stderr"; tail -20 "$T/demo.err"; }

# --- The units and the man page.
if command -v systemd-analyze >/dev/null && command -v man >/dev/null; then
  units=("$P"/lib/systemd/system/tessera-*.service)
  # verify runs man for Documentation=man:tessera(1): the installed page. The unit
  # path makes it load the shared drop-in (tessera-.service.d/) as systemd would.
  out="$(cd "$P/lib/systemd/system" && MANPATH="$P/share/man" SYSTEMD_UNIT_PATH="$P/lib/systemd/system:" \
    systemd-analyze verify "${units[@]}" 2>&1)" && rc=0 || rc=$?
  check "systemd-analyze verify: ${#units[@]} units, no warning (rc $rc${out:+: $out})" test "$rc" -eq 0 -a -z "$out"
else
  check "systemd-analyze and man are here to verify the units (deploy/install-deps.sh installs systemd and man-db)" false
fi
if ! command -v groff >/dev/null; then
  check "groff is here to check the man page (deploy/install-deps.sh installs groff-base)" false
else
  out="$(groff -man -ww -z "$P/share/man/man1/tessera.1" 2>&1)"
  check "the man page renders with no groff warning${out:+: $out}" test -z "$out"
  check "the man page has every command's options" bash -c "
    for c in demo laser fusion gateway depth model 'bench warp' 'bench fusion'; do
      grep -q \"^\\.S[HS] \\\"tessera \$c\\\"\" '$P/share/man/man1/tessera.1' || { echo \"no section for \$c\"; exit 1; }
    done"
fi

echo "install: $PASS passed, $FAIL failed"
[ "$FAIL" -eq 0 ]
