#!/usr/bin/env bash
# Installs everything Tessera's build and tests need on a fresh Debian 12 (bookworm)
# machine, as root. Idempotent: packages already present are skipped by apt.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  # The Debian package (cpack, deploy/package/): CPackDeb runs file(1) to find what
  # dpkg-shlibdeps must read.
  file
  # DDS: Fast DDS 2.9 (XCDR1), its code generator and tools (discovery server).
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  # Pure core and image I/O.
  libeigen3-dev libpng-dev zlib1g-dev
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev
  # Boost: polygon clipping for the exact overlay (Geometry), the gateway's HTTP and
  # WebSocket server (Beast on Asio), headers only. OctoMap as the benchmark comparator.
  libboost-dev liboctomap-dev
  # Headless GL: EGL + OpenGL with Mesa's llvmpipe as the software device.
  # libopengl-dev: libOpenGL.so, which find_package(OpenGL COMPONENTS OpenGL) needs and
  # libgl-dev does not pull in.
  libegl-dev libgl-dev libopengl-dev libgles-dev libegl-mesa0 libgl1-mesa-dri
  # Adapters and tooling.
  # The gateway's HTTP server is Boost.Beast on Asio (libboost-dev, above).
  nlohmann-json3-dev libcli11-dev
  # Tests.
  libgtest-dev libgmock-dev curl python3
  # The install test (tests/deploy/install_test.sh): systemd-analyze verify for the
  # units (which runs man for their Documentation=man:tessera(1)), groff for the man
  # page. dpkg-shlibdeps (the package's dependencies) is in dpkg-dev, which
  # build-essential brings.
  systemd man-db groff-base
  # Tile server load benchmark (deploy/bench/tiles_wrk.sh, docs/gateway.md).
  wrk
  # DDS Security test PKI (deploy/security/make-test-ca.sh, tests/security/).
  openssl
  # Fuzzing (tests/fuzz/fuzz_smoke.sh): clang with libFuzzer and the sanitizer runtimes.
  # llvm: llvm-symbolizer, without which sanitizer reports carry no function names and
  # the suppressions (tests/sanitizers/*.supp), which match function names, match nothing.
  clang libclang-rt-14-dev llvm
  # The viewer (gateway/web/, docs/viewer.md): npm fetches Leaflet at build time.
  nodejs
)
# npm: Debian's package, unless the installed nodejs brings its own (NodeSource's
# does, and conflicts with Debian's npm).
command -v npm >/dev/null || PACKAGES+=(npm)
# The viewer's end-to-end test drives chromium (tests/integration/viewer_test.mjs);
# the image build stage, which only builds, leaves it out with the tests below.
[ "${TESSERA_DEPLOY_TESTS:-yes}" != no ] && PACKAGES+=(chromium)

# --- Deployment tests (tests/deploy/, CTest labels multihost and containers) ---
# Hosts as network namespaces with nftables faults; rootful daemonless podman
# (runc, netavark, whose firewall needs iptables) with podman-compose; debootstrap
# for the base image. TESSERA_DEPLOY_TESTS=no leaves them out (the image build
# stage of deploy/containers/Containerfile does).
if [ "${TESSERA_DEPLOY_TESTS:-yes}" != no ]; then
  PACKAGES+=(iproute2 nftables util-linux podman podman-compose runc netavark aardvark-dns iptables debootstrap)
fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
