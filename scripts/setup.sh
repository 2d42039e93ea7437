#!/usr/bin/env bash
# Sets up everything netsim needs on a fresh Debian machine: the C toolchains and libraries
# from apt, then the Python package (with its dev tools) from PyPI. Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."

DEBS=(cmake clang-14 libclang-rt-14-dev libcmocka-dev gcc-xtensa-lx106 binutils-xtensa-lx106 valgrind)
missing=()
for p in "${DEBS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  echo "setup: installing Debian packages: ${missing[*]}" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi

python3 -m pip install -q --upgrade pip >/dev/null
# Editable install: also builds the firmware binding (cffi) used by --stack firmware.
python3 -m pip install -q -e ".[dev]"
