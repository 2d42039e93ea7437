#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh: apt packages, the locked .venv), then runs every check
# with the venv's interpreter: lint, types, spec drift, the firmware's host tests, sanitizer
# run, fuzz smoke and Xtensa size check, then the Python tests.
#
# Two lanes on the machine's two cores (decision 0988): the firmware's host, sanitizer and fuzz
# builds and runs (firmware/test.sh host asan fuzz: only C, nothing the Python tests read) run
# in the background, their output kept in build/ci/firmware.log and printed when they end, while
# lint, types, spec drift, the Xtensa size check and pytest run in the foreground. Every check
# still runs and any failure fails the script; only the order of the output changes.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

# The venv first on PATH: firmware/test.sh's `python3` and any `netsim` a test starts are the
# locked ones too, not whatever the machine has.
export PATH="$PWD/.venv/bin:$PATH"
py=.venv/bin/python
export HYPOTHESIS_PROFILE=ci

mkdir -p build/ci
fw_log=build/ci/firmware.log
# Started under job control (set -m) the lane gets a process group of its own, so a failure in
# the foreground stops its compilers and fuzzers too (kill -- -PID), not only its shell.
set -m
bash firmware/test.sh host asan fuzz >"$fw_log" 2>&1 &
fw_pid=$!
set +m
fw_done=0
stop_firmware_lane() {
  if [ "$fw_done" -eq 0 ]; then
    kill -- -"$fw_pid" 2>/dev/null || true
    wait "$fw_pid" 2>/dev/null || true
    echo "test: stopped the firmware lane (a foreground check failed); its log so far:" >&2
    cat "$fw_log" >&2 || true
  fi
}
trap stop_firmware_lane EXIT

"$py" -m ruff check .
# mypy cannot follow the editable install's import hook: give it the import name by a link.
mkdir -p build/typecheck && ln -sfn ../../protocol build/typecheck/netsim_protocol
MYPYPATH=build/typecheck "$py" -m mypy
"$py" -m netsim_protocol.gen --check
# The Xtensa cross-build before pytest: it is what `netsim budget`'s flash/RAM test reads.
bash firmware/test.sh xtensa

set +e
"$py" -m pytest
rc=$?
set -e
# pytest exits 5 when it collected no tests: that is a broken suite here, not a pass.
if [ "$rc" -eq 5 ]; then echo "test: pytest collected no tests" >&2; rc=1; fi

# The firmware lane is waited for even when pytest failed: both verdicts get reported.
set +e
wait "$fw_pid"
fw_rc=$?
set -e
fw_done=1
cat "$fw_log" >&2
if [ "$fw_rc" -ne 0 ]; then echo "test: firmware checks failed (exit $fw_rc)" >&2; fi
[ "$rc" -eq 0 ] || exit "$rc"
[ "$fw_rc" -eq 0 ] || exit "$fw_rc"

echo "test: all checks passed"
