#!/usr/bin/env bash
# The Debian bookworm base image for deploy/containers/Containerfile, with no
# registry: `debootstrap --variant=minbase bookworm`, then `podman import`.
# Root only (debootstrap). The root file system is cached as a tarball in
# ${TESSERA_CACHE_DIR:-/var/cache/tessera}/bookworm-minbase.tar (made again when
# older than 30 days), so that later runs only import it (its size and how long each
# step takes: docs/deploy.md, "Containers" and "Tests").
#
#   bash deploy/containers/make-base.sh [IMAGE]   # default localhost/tessera-bookworm-min:latest
#
# TESSERA_CONTAINER_ENGINE=docker imports into Docker instead of podman;
# TESSERA_DEBIAN_MIRROR picks another mirror (default http://deb.debian.org/debian).
set -euo pipefail
image="${1:-localhost/tessera-bookworm-min:latest}"
engine="${TESSERA_CONTAINER_ENGINE:-podman}"
cache="${TESSERA_CACHE_DIR:-/var/cache/tessera}"
mirror="${TESSERA_DEBIAN_MIRROR:-http://deb.debian.org/debian}"
tarball="$cache/bookworm-minbase.tar"

if [ ! -s "$tarball" ] || [ -n "$(find "$tarball" -mtime +30 2>/dev/null)" ]; then
  command -v debootstrap >/dev/null || { echo "make-base: needs debootstrap (apt-get install debootstrap)" >&2; exit 1; }
  mkdir -p "$cache"
  root="$(mktemp -d "$cache/rootfs.XXXXXX")"
  trap 'rm -rf "$root" "$tarball.partial"' EXIT
  echo "make-base: debootstrap --variant=minbase bookworm from $mirror (cached afterwards in $tarball)" >&2
  debootstrap --variant=minbase bookworm "$root" "$mirror" >"$root.log" 2>&1 ||
    { tail -20 "$root.log" >&2; rm -f "$root.log"; exit 1; }
  rm -f "$root.log"
  cat >"$root/etc/apt/sources.list" <<SOURCES
deb $mirror bookworm main
deb $mirror bookworm-updates main
deb http://deb.debian.org/debian-security bookworm-security main
SOURCES
  # Images install what they need with apt-get; they need no lists or caches from here.
  rm -rf "$root"/var/lib/apt/lists/* "$root"/var/cache/apt/*.bin "$root"/var/cache/apt/archives/*.deb
  tar --numeric-owner -C "$root" -cf "$tarball.partial" .
  mv "$tarball.partial" "$tarball"
fi
"$engine" import --change 'CMD ["/bin/bash"]' "$tarball" "$image" >/dev/null
echo "make-base: $image from $tarball" >&2
