#!/usr/bin/env bash
# Installs the Debian 12 packages solar needs to build, test and cross-compile.
# Idempotent: quiet and quick when everything is present; runs `apt-get update` only
# when a package is missing. Needs root (or sudo) only when something must be installed.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  clang-format clang-tidy
  clang libclang-rt-14-dev
  libeigen3-dev
  libopencv-dev libopencv-contrib-dev
  libcli11-dev nlohmann-json3-dev libfmt-dev libtomlplusplus-dev
  googletest libgtest-dev libgmock-dev libbenchmark-dev
  crossbuild-essential-arm64 qemu-user
  qemu-system-arm cpio
  gcc-arm-none-eabi libstdc++-arm-none-eabi-newlib libnewlib-arm-none-eabi
  valgrind
  libtorch-dev
)

sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
export DEBIAN_FRONTEND=noninteractive

# The emulated car computer (tests/target) boots Debian's arm64 kernel and busybox, downloaded
# (not installed) as arm64 packages: apt must know the architecture.
if ! dpkg --print-foreign-architectures | grep -qx arm64; then
  echo "setup-deps: adding the arm64 architecture (for tests/target's kernel and busybox)"
  $sudo dpkg --add-architecture arm64
  $sudo apt-get update -qq
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q '^install ok installed$'; then
    missing+=("$p")
  fi
done

[ ${#missing[@]} -eq 0 ] && exit 0

echo "setup-deps: installing ${missing[*]}"
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup-deps: done"
