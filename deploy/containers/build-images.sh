#!/usr/bin/env bash
# Builds Tessera's images from deploy/containers/Containerfile, one per component:
# localhost/tessera-laser, -depth, -fusion and -gateway (tag latest, or --tag).
# The base image comes from make-base.sh (made first when missing).
#
#   bash deploy/containers/build-images.sh                      # compile inside (build stage)
#   bash deploy/containers/build-images.sh --binary build/app/tessera   # a binary built on Debian 12
#
# TESSERA_CONTAINER_ENGINE=docker uses Docker instead of podman. With podman,
# TESSERA_APT_CACHE=DIR keeps the .deb files apt downloads in DIR between builds.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
engine="${TESSERA_CONTAINER_ENGINE:-podman}"
base="localhost/tessera-bookworm-min:latest"
binary="" tag="latest"
while [ $# -gt 0 ]; do
  case "$1" in
    --binary) binary="$2"; shift 2 ;;
    --tag) tag="$2"; shift 2 ;;
    --base) base="$2"; shift 2 ;;
    *) echo "build-images: unknown argument $1" >&2; exit 2 ;;
  esac
done

if ! "$engine" image inspect "$base" >/dev/null 2>&1; then
  TESSERA_CONTAINER_ENGINE="$engine" bash "$here/make-base.sh" "$base"
fi

ctx="$(mktemp -d /tmp/tessera-image-context.XXXXXX)"
trap 'rm -rf "$ctx"' EXIT
mkdir -p "$ctx/source/deploy" "$ctx/prebuilt" "$ctx/profiles"
cp "$repo"/deploy/profiles/*.xml "$ctx/profiles/"
if [ -n "$binary" ]; then
  install -m 0755 "$binary" "$ctx/prebuilt/tessera"
  bash "$here/runtime-packages.sh" "$binary" >"$ctx/prebuilt/runtime-packages"
  cp "$repo/deploy/install-deps.sh" "$ctx/source/deploy/"  # unused, keeps the Containerfile's COPY valid
  kind=prebuilt
else
  # The tracked files only: build folders and data stay out of the context.
  if git -C "$repo" rev-parse --git-dir >/dev/null 2>&1; then
    git -C "$repo" ls-files -z --cached --others --exclude-standard | (cd "$repo" && tar --null -T - -cf -) |
      tar -C "$ctx/source" -xf -
  else
    tar -C "$repo" --exclude='./build*' --exclude='./.git' -cf - . | tar -C "$ctx/source" -xf -
  fi
  kind=source
fi

volumes=()
if [ "$engine" = podman ] && [ -n "${TESSERA_APT_CACHE:-}" ]; then
  mkdir -p "$TESSERA_APT_CACHE/partial"
  volumes=(-v "$TESSERA_APT_CACHE:/var/cache/apt/archives")
fi
for target in laser depth fusion gateway; do
  start=$(date +%s)
  "$engine" build -q -f "$here/Containerfile" --target "$target" \
    --build-arg "BASE_IMAGE=$base" --build-arg "TESSERA_BINARY=$kind" "${volumes[@]}" \
    -t "localhost/tessera-$target:$tag" "$ctx" >/dev/null
  echo "build-images: localhost/tessera-$target:$tag ($kind binary) in $(( $(date +%s) - start )) s" >&2
done
