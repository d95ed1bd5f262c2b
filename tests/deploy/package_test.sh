#!/usr/bin/env bash
# The Debian package as an operator meets it: `cpack` makes the .deb from this build;
# its control data is checked (dependencies computed by dpkg-shlibdeps, the
# configuration files marked, the version that `tessera --version` prints); then in
# a fresh Debian 12 container (the debootstrap base of deploy/containers, nothing
# else installed) `apt-get install ./tessera_*.deb` pulls what it needs from
# Debian, makes the service user, and the installed `tessera demo --duration 30`
# serves its status and a tile to the host (host networking: curl on 127.0.0.1).
# Then a second fresh container, with systemd as PID 1, runs the package's units
# (fusion, gateway, one simulated laser): they start as the service user, a killed
# fusion is restarted, the gateway stops cleanly and keeps its map in /var/lib/tessera.
#
# Needs root, podman, runc, curl, python3, dpkg-deb and debootstrap (or the cached
# base tarball); without them: SKIP and exit 77. The base tarball and the .deb files
# apt downloads are cached in ${TESSERA_CACHE_DIR:-/var/cache/tessera}.
#
#   bash tests/deploy/package_test.sh --build build --source .
set -euo pipefail
BUILD="" SOURCE=""
while [ $# -gt 0 ]; do
  case "$1" in
    --build) BUILD="$(cd "$2" && pwd)"; shift 2 ;;
    --source) SOURCE="$(cd "$2" && pwd)"; shift 2 ;;
    *) echo "package: unknown argument $1" >&2; exit 2 ;;
  esac
done
skip() { echo "SKIP: package: $*"; exit 77; }
[ -f "$BUILD/CPackConfig.cmake" ] || { echo "package: --build must name a configured build tree" >&2; exit 2; }
[ "$(id -u)" -eq 0 ] || skip "needs root (rootful podman without a daemon; run as root, e.g. in CI)"
for tool in podman runc curl python3 dpkg-deb cpack; do
  command -v "$tool" >/dev/null || skip "needs $tool (deploy/install-deps.sh installs it)"
done
CACHE="${TESSERA_CACHE_DIR:-/var/cache/tessera}"
[ -s "$CACHE/bookworm-minbase.tar" ] || command -v debootstrap >/dev/null ||
  skip "needs debootstrap or a cached base in $CACHE/bookworm-minbase.tar"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$here/claim_ids.sh"
source "$here/podman_env.sh"

D="$(mktemp -d /var/tmp/tessera-package-XXXXXX)"
source "$here/checks.sh"
teardown() {
  local rc=$?
  set +e
  podman_env_teardown "$D"
  if [ "$rc" -ne 0 ]; then
    rm -rf "$D/storage" "$D/run" "$D/tmp" "$D/libpod" "$D/volumes"
    log "logs kept in $D"
  else
    rm -rf "$D"
  fi
  exit "$rc"
}
podman_env_setup "$D"
trap teardown EXIT
trap 'exit 130' INT TERM

# ------------------------------------------------------------------ the .deb
(cd "$BUILD" && cpack --config CPackConfig.cmake -B "$D/pkg") >"$D/cpack.log" 2>&1 || { cat "$D/cpack.log"; exit 1; }
debs=("$D"/pkg/tessera_*.deb)
[ -f "${debs[0]}" ] || { cat "$D/cpack.log"; echo "package: cpack wrote no .deb" >&2; exit 1; }
DEB="${debs[0]}"
log "cpack: $(basename "$DEB"), $(( $(stat -c %s "$DEB") / 1024 )) KiB"
field() { dpkg-deb -f "$DEB" "$1"; }
build_version="$("$BUILD/app/tessera" --version)"   # tessera 0.1.0 (commit 1a2b3c4)
want_version="$(sed -E 's/^tessera ([^ ]+) \(commit ([^)]+)\)$/\1+g\2/; s/\+gunknown$//' <<<"$build_version")"
check "the package version is the binary's ($(field Version) from '$build_version')" test "$(field Version)" = "$want_version"
check "its dependencies are the libraries tessera links (Depends: $(field Depends))" \
  bash -c "deps='$(field Depends)'; for lib in libfastrtps libfastcdr libpng16 libopencv-core libc6 libstdc++6; do grep -q \"\$lib\" <<<\"\$deps\" || exit 1; done"
check "the /etc files are configuration files" \
  test "$(dpkg-deb --ctrl-tarfile "$DEB" | tar -xO ./conffiles | sort | tr '\n' ' ')" = "/etc/tessera/fusion.env /etc/tessera/gateway.env "
check "everything under /usr and /etc (nothing in /usr/local)" \
  bash -c "! dpkg-deb -c '$DEB' | awk '{print \$6}' | grep -v -E '^\./(usr/(bin|lib|share)|etc)(/|$)|^\./(usr/)?$'"

# ------------------------------------------------------------------ a fresh Debian 12
t0=$(date +%s)
TESSERA_CACHE_DIR="$CACHE" bash "$SOURCE/deploy/containers/make-base.sh" localhost/tessera-package-base:latest \
  2>"$D/make-base.log" || { cat "$D/make-base.log"; exit 1; }
log "base image in $(( $(date +%s) - t0 )) s"
claim_test_id DOMAIN domain 1 101
claim_test_id PORT port 20000 20000
mkdir -p "$CACHE/apt/partial"
# Inside: the README of docs/deploy.md's "Debian package" section, as root, then the
# demo as the service user would not run it (the demo is a one-host trial).
podman run -d --name tessera-package --network host --ipc private \
  -v "$D/pkg:/pkg:ro" -v "$CACHE/apt:/var/cache/apt/archives" \
  localhost/tessera-package-base:latest bash -c "
    set -e
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq /pkg/$(basename "$DEB") >/tmp/apt.log 2>&1 || { tail -30 /tmp/apt.log; exit 1; }
    echo INSTALLED
    getent passwd tessera
    dpkg-query -W -f 'package \${Version}\n' tessera
    tessera --version
    cd / && exec tessera demo --duration 30 --port $PORT --domain $DOMAIN" >"$D/container.id"
installed() { podman logs tessera-package 2>&1 | grep -q '^INSTALLED$'; }
running() { [ "$(podman inspect -f '{{.State.Running}}' tessera-package 2>/dev/null)" = true ]; }
wait_for() { local end=$(( $(date +%s) + $1 )); shift; while [ "$(date +%s)" -lt "$end" ]; do "$@" && return 0; running || return 1; sleep 0.5; done; return 1; }
t0=$(date +%s)
check "apt-get install ./$(basename "$DEB") in a fresh Debian 12 container" wait_for 600 installed
log "install took $(( $(date +%s) - t0 )) s"
status_ok() {
  curl -sf --max-time 2 "http://127.0.0.1:$PORT/api/status" -o "$D/status.json" &&
    python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); sys.exit(0 if j.get("sensors_seen") == 4 and j["map"]["known_cells"] > 10000 else 1)' "$D/status.json"
}
check "the installed demo fuses four sensors" wait_for 25 status_ok
check "and serves a PNG tile" bash -c "curl -sf --max-time 5 'http://127.0.0.1:$PORT/tiles/0/0/0.png' | head -c 4 | od -An -c | grep -q 'P   N   G'"
exit_code="$(podman wait tessera-package 2>/dev/null || echo none)"
podman logs tessera-package >"$D/container.log" 2>&1 || true
check "the demo ran its 30 s and exited cleanly (exit $exit_code)" \
  bash -c "[ '$exit_code' = 0 ] && grep -q 'all processes exited cleanly' '$D/container.log'"
check "postinst made the unprivileged service user" grep -q '^tessera:x:[0-9]*:[0-9]*:.*:/var/lib/tessera:/usr/sbin/nologin$' "$D/container.log"
check "dpkg and tessera --version agree" \
  bash -c "grep -q '^package $want_version\$' '$D/container.log' && grep -qx '$build_version' '$D/container.log'"
[ "$FAIL" -eq 0 ] || { echo "--- container log"; tail -30 "$D/container.log"; }

# ------------------------------------------------------------------ the services under systemd
# A second fresh container, with systemd added, booted with systemd as PID 1: the
# package's units run the three roles (one simulated laser), with their hardening.
claim_test_id PORT2 port 20000 20000
podman run --name tessera-units-prep --network host -v "$D/pkg:/pkg:ro" -v "$CACHE/apt:/var/cache/apt/archives" \
  localhost/tessera-package-base:latest bash -c "
    set -e
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq systemd /pkg/$(basename "$DEB") >/tmp/apt.log 2>&1 || { tail -30 /tmp/apt.log; exit 1; }
    echo 'TESSERA_FUSION_ARGS=--domain $DOMAIN' >/etc/tessera/fusion.env
    echo 'TESSERA_GATEWAY_ARGS=--domain $DOMAIN --port $PORT2' >/etc/tessera/gateway.env
    sed 's/^TESSERA_LASER_ARGS=.*/TESSERA_LASER_ARGS=--source sim --corner 0 --domain $DOMAIN/' \
      /usr/share/tessera/systemd/laser.env.example >/etc/tessera/laser/front.env
    systemctl enable tessera-fusion.service tessera-gateway.service tessera-laser@front.service" \
  >"$D/units-prep.log" 2>&1 || { tail -30 "$D/units-prep.log"; exit 1; }
podman commit -q tessera-units-prep localhost/tessera-package-units:latest >/dev/null
podman run -d --name tessera-units --network host --systemd=always localhost/tessera-package-units:latest \
  /lib/systemd/systemd >/dev/null
in_units() { podman exec tessera-units "$@"; }
unit_prop() { in_units systemctl show -p "$2" --value "$1" 2>/dev/null; }
all_active() {
  for u in tessera-fusion tessera-gateway tessera-laser@front; do [ "$(unit_prop "$u" ActiveState)" = active ] || return 1; done
}
front_fused() {
  curl -sf --max-time 2 "http://127.0.0.1:$PORT2/api/status" -o "$D/units-status.json" &&
    python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); s=[x for x in j.get("sensors",[]) if x["sensor_id"]=="front"]; sys.exit(0 if s and s[0]["samples_fused"] >= 20 else 1)' "$D/units-status.json"
}
running() { [ "$(podman inspect -f '{{.State.Running}}' tessera-units 2>/dev/null)" = true ]; }
check "systemd runs tessera-fusion, tessera-gateway and tessera-laser@front" wait_for 60 all_active
shared_dropin() {
  local u got
  for u in tessera-fusion tessera-gateway tessera-laser@front; do
    got="$(in_units systemctl show -p User -p Restart -p ProtectSystem -p NoNewPrivileges "$u" | sort | tr '\n' ' ')"
    [ "$got" = "NoNewPrivileges=yes ProtectSystem=strict Restart=on-failure User=tessera " ] || { echo "$u: $got"; return 1; }
  done
}
check "every unit has the shared drop-in: user, restart policy, hardening" shared_dropin
check "the gateway's map has the laser's models (as the service user: $(unit_prop tessera-gateway User))" wait_for 60 front_fused
check "and serves a PNG tile" bash -c "curl -sf --max-time 5 'http://127.0.0.1:$PORT2/tiles/0/0/0.png' | head -c 4 | od -An -c | grep -q 'P   N   G'"
in_units systemctl kill -s KILL tessera-fusion.service
restarted() { [ "$(unit_prop tessera-fusion NRestarts)" = 1 ] && [ "$(unit_prop tessera-fusion ActiveState)" = active ]; }
check "a killed fusion is restarted (Restart=on-failure)" wait_for 20 restarted
log "fusion: NRestarts=$(unit_prop tessera-fusion NRestarts), $(unit_prop tessera-fusion ActiveState)"
in_units systemctl stop tessera-gateway.service
check "the gateway stops cleanly on SIGTERM (Result=$(unit_prop tessera-gateway Result))" \
  test "$(unit_prop tessera-gateway Result)" = success
map_owner="$(in_units stat -c '%U %a' /var/lib/tessera /var/lib/tessera/world.twmf 2>&1 | tr '\n' ' ')"
check "and its map file is the service user's, in /var/lib/tessera (owner and mode: $map_owner)" \
  test "$map_owner" = "tessera 750 tessera 640 "
exposure="$(in_units systemd-analyze security --no-pager tessera-fusion.service tessera-gateway.service tessera-laser@front.service 2>/dev/null | awk '/Overall exposure level for/ {print $6, $7, $8}' | tr '\n' ' ')"
log "systemd-analyze security (exposure, 0 safe to 10 unsafe): $exposure"
if [ "$FAIL" -ne 0 ]; then
  in_units journalctl --no-pager -u 'tessera-*' >"$D/units-journal.log" 2>&1 || true
  echo "--- journal"; tail -30 "$D/units-journal.log"
fi
log "package: $PASS passed, $FAIL failed"
[ "$FAIL" -eq 0 ]
