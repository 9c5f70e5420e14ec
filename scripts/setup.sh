#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Installs every Debian package Takens needs. Idempotent; run as root (or with sudo) on Debian 12.
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config git ccache
  libeigen3-dev libhdf5-dev libcli11-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev googletest libbenchmark-dev
  libserialport-dev libhidapi-dev libusb-1.0-0-dev umockdev libumockdev-dev
  libhidapi-hidraw0 libhidapi-libusb0  # both dlopened at run time (drivers/src/io/hid_device.cpp)
  gnuplot-nox python3 python3-numpy python3-h5py
  # the Python module (python/): built offline by CMake under setuptools, with Debian's pybind11, tested with pytest
  python3-dev python3-venv python3-setuptools python3-pybind11 pybind11-dev python3-pytest python3-matplotlib
  python3-build  # the wheel: python3 -m build --wheel --no-isolation python
  python3-dask python3-distributed  # training a prior on a cluster (python/examples/train_dask.py, its test)
  clang clang-format
  nlohmann-json3-dev liblo-dev  # takens::sinks: the live view's JSON, OSC
  libmicrohttpd-dev             # takens::sinks: the live view's HTTP server and its events
  help2man                      # the man pages, made from `takens ... --help` at build time
  chromium liblo-tools          # its tests: the page in a headless browser; oscdump
  python3-liblo                 # the OSC bundles decoded by an independent reader (tests/sinks)
)
if [ "${TAKENS_FIRMWARE:-0}" = 1 ]; then
  packages+=(gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm)
fi
# The libFuzzer targets (drivers/fuzz/run.sh): clang is above; libFuzzer and the sanitizer
# runtimes (libclang-rt-14-dev) are only recommended by clang-14's packages, and setup installs
# without recommends.
if [ "${TAKENS_FUZZ:-0}" = 1 ]; then
  packages+=(libclang-rt-14-dev)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO=sudo
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
echo "setup: all ${#packages[@]} packages present"
