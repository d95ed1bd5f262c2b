#!/usr/bin/env bash
# Prints the Debian packages that hold the shared libraries a binary needs
# (readelf NEEDED, resolved by ldd, owned per dpkg -S), one per line: what the
# runtime image installs, so it follows the binary as the project grows.
#
#   bash deploy/containers/runtime-packages.sh build/app/tessera
set -euo pipefail
bin="$1"
declare -A path
while read -r name _ resolved _; do
  [ -n "${resolved:-}" ] && [ "${resolved:0:1}" = / ] && path[$name]="$resolved"
done < <(ldd "$bin")
missing=0 pkgs=()
for lib in $(readelf -d "$bin" | awk '/NEEDED/ { gsub(/[\[\]]/, "", $5); print $5 }'); do
  p="${path[$lib]:-}"
  [ -n "$p" ] || { echo "runtime-packages: $lib not found by ldd" >&2; missing=1; continue; }
  # usrmerge: dpkg knows each file under the path its package ships it at.
  owner="$(dpkg -S "$p" 2>/dev/null || dpkg -S "${p#/usr}" 2>/dev/null || dpkg -S "/usr$p" 2>/dev/null || true)"
  [ -n "$owner" ] || { echo "runtime-packages: no package owns $p" >&2; missing=1; continue; }
  pkgs+=("${owner%%:*}")
done
printf '%s\n' "${pkgs[@]}" | sort -u
exit "$missing"
