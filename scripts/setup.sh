#!/usr/bin/env bash
# Installs what tether-hil needs from Debian's packages. Idempotent: it asks apt only for
# packages that are missing, and runs `apt-get update` only when it has something to install.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config clang libclang-rt-14-dev
  libeigen3-dev libspdlog-dev libfmt-dev libgtest-dev libgmock-dev googletest libbenchmark-dev
  libboost-dev libcli11-dev libtomlplusplus-dev nlohmann-json3-dev libssl-dev python3-pytest
  can-utils iproute2 rt-tests
  python3 python3-numpy python3-scipy python3-matplotlib
  qemu-system-x86 busybox-static cpio xz-utils util-linux
  slurm-wlm munge
  libnlopt-dev
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "setup: all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "setup: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then
  command -v sudo >/dev/null || { echo "setup: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup: done"
