#!/usr/bin/env bash
# Sets up everything netsim needs on a fresh Debian machine: the C toolchains and libraries
# from apt, then the project's virtual environment .venv (repo root) holding exactly the
# hash-checked packages of requirements/lock.txt and netsim itself, editable. Safe to run
# again: it reuses .venv, and rebuilds it only when the lock or the chosen interpreter changed.
#
# The interpreter is NETSIM_PYTHON if set, else the first of python3, python3.11, python3.12,
# python3.13 on PATH that is CPython >= 3.11 (decision 0804).
set -euo pipefail
cd "$(dirname "$0")/.."

LOCK=requirements/lock.txt
VENV=.venv
# Written into the venv after a complete install: the lock's hash, then "VERSION INTERPRETER".
STAMP="$VENV/netsim-setup.stamp"

say() { echo "setup: $*" >&2; }
as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }
apt_updated=0
apt_install() {
  if ! command -v apt-get >/dev/null; then
    say "needs the Debian packages $* but apt-get is not here: install their equivalents"; exit 1
  fi
  say "installing Debian packages: $*"
  if [ "$apt_updated" -eq 0 ]; then as_root apt-get update -qq; apt_updated=1; fi
  as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
}

# --- Debian packages: the firmware toolchains (host, sanitizers, fuzzing, Xtensa size check),
# and tshark, which runs the generated Wireshark dissector in its test (decision 0850).
DEBS=(gcc make cmake clang-14 libclang-rt-14-dev libcmocka-dev gcc-xtensa-lx106
      binutils-xtensa-lx106 valgrind tshark)
missing=()
for p in "${DEBS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] || apt_install "${missing[@]}"

# --- The interpreter.
# Prints "VERSION BASE_EXECUTABLE" for CPython >= 3.11, fails otherwise.
probe() {
  local out
  out="$("$1" -c 'import os, sys
print("%d.%d" % sys.version_info[:2], os.path.realpath(sys.executable))
ok = sys.implementation.name == "cpython" and sys.version_info >= (3, 11)
sys.exit(0 if ok else 3)' 2>/dev/null)"
  local rc=$?
  echo "$out"
  [ "$rc" -eq 0 ] && [[ "$out" =~ ^3\.[0-9]+\ / ]]
}
pick_python() {
  if [ -n "${NETSIM_PYTHON:-}" ]; then
    if ! command -v "$NETSIM_PYTHON" >/dev/null; then
      say "NETSIM_PYTHON=$NETSIM_PYTHON: no such interpreter"; exit 2
    fi
    local got
    if ! got="$(probe "$NETSIM_PYTHON")"; then
      say "NETSIM_PYTHON=$NETSIM_PYTHON: need CPython >= 3.11," \
          "got ${got:-something that is not Python}"
      exit 2
    fi
    echo "$NETSIM_PYTHON"; return
  fi
  for c in python3 python3.11 python3.12 python3.13; do
    if command -v "$c" >/dev/null && probe "$c" >/dev/null; then echo "$c"; return; fi
  done
  say "no CPython >= 3.11 on PATH (tried python3, python3.11-3.13); set NETSIM_PYTHON"; exit 1
}
# Without NETSIM_PYTHON a working .venv keeps the interpreter that made it, whatever python3
# is now; NETSIM_PYTHON names the one the venv must be made with.
have_lock="" have_py=""
if [ -f "$STAMP" ]; then { read -r have_lock; read -r have_py; } <"$STAMP" || true; fi
PY=""
if [ -z "${NETSIM_PYTHON:-}" ] && [ -n "$have_py" ] && "$VENV/bin/python" -c '' 2>/dev/null; then
  PY="${have_py#* }"
  probe "$PY" >/dev/null || PY=""
fi
[ -n "$PY" ] || PY="$(pick_python)"
read -r PY_VER PY_EXE < <(probe "$PY")
want_lock="$(sha256sum "$LOCK" | cut -d' ' -f1)"
want_py="$PY_VER $PY_EXE"

if [ "$have_lock" != "$want_lock" ] || [ "$have_py" != "$want_py" ] \
    || ! "$VENV/bin/python" -c '' 2>/dev/null; then
  # Debian splits venv/ensurepip (python3-venv) and the C headers the binding compiles
  # against (python3-dev) out of its interpreter.
  deb="python$PY_VER"
  [ "$PY_EXE" != "$(realpath /usr/bin/python3 2>/dev/null)" ] || deb="python3"
  "$PY" -c 'import ensurepip, venv' 2>/dev/null || apt_install "$deb-venv"
  "$PY" -c 'import os, sys, sysconfig
sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")))' \
    || apt_install "$deb-dev"

  if [ -e "$VENV" ]; then say "rebuilding $VENV (the lock or the interpreter changed)"; fi
  say "creating $VENV with $PY ($PY_VER) and installing $LOCK"
  rm -f "$STAMP"
  "$PY" -m venv --clear "$VENV"
  # Wheels only: every file is one the lock names by hash, nothing is built on the way.
  "$VENV/bin/python" -m pip install -q --require-hashes --only-binary :all: -r "$LOCK"
  printf '%s\n%s\n' "$want_lock" "$want_py" >"$STAMP"
fi

# The project itself, every time: the editable install recompiles the firmware binding
# (netsim._firmware) from the current C sources, so a changed .c file is never tested stale.
# Its build requirements come from the lock (no build isolation, no download).
"$VENV/bin/python" -m pip install -q --no-deps --no-build-isolation -e .
# netsim's own dependency ranges must hold for the locked versions.
"$VENV/bin/python" -m pip check >/dev/null || { "$VENV/bin/python" -m pip check >&2; exit 1; }
