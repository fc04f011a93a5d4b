#!/usr/bin/env bash
# The one list of Debian (bookworm) packages the project needs to build, test and run.
# Idempotent: safe to run again. `--build-only` installs just what the build needs (the
# Dockerfile's builder stage); the default adds what the tests need (manifest checks, the
# container test); `--fuzz` adds clang and libFuzzer too (scripts/fuzz.sh).
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config ccache
  libegl-dev libgl-dev libopengl-dev libegl-mesa0 libgl1-mesa-dri
  libglm-dev libdraco-dev draco libspdlog-dev libfmt-dev libgtest-dev libgmock-dev
  libgrpc++-dev libprotobuf-dev protobuf-compiler protobuf-compiler-grpc libssl-dev
  zlib1g-dev libpng-dev libassimp-dev prometheus-cpp-dev libcli11-dev nlohmann-json3-dev
  libopenvdb-dev libboost-dev libzip-dev  # .vdb (OpenVDB's headers need Boost's) and .npz
  libisal-dev  # ISA-L: the wire's crc32, several times zlib's speed
)
if [ "${1:-}" != --build-only ]; then
  packages+=(
    python3 python3-yaml yamllint  # deploy/ manifest checks
    python3-grpcio python3-protobuf  # tests/python: the Python client (and python3-numpy below)
    podman runc debootstrap        # deploy/container-test.sh
    openssl                        # certificates for the TLS tests
    python3-numpy python3-openvdb  # independent readers of the .npy/.npz/.vdb outputs
    teem-apps                      # unu: an independent reader of the .nrrd output
    util-linux                     # prlimit: the server under a low open-file limit
    procps                         # pkill: the soak test's clean-up
  )
  # Any kubectl renders the manifests; Debian's would clash with one installed otherwise
  # (e.g. google-cloud-sdk's kubectl package owns /usr/bin/kubectl too).
  command -v kubectl > /dev/null || packages+=(kubernetes-client)
fi
if [ "${1:-}" = --fuzz ]; then
  packages+=(clang-14 libclang-rt-14-dev)
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update
$SUDO apt-get install -y --no-install-recommends "${missing[@]}"
