#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh: apt packages, the locked .venv), then runs every check
# with the venv's interpreter: lint, types, spec drift, the firmware's host tests, sanitizer
# run, fuzz smoke and Xtensa size check, then the Python tests.
#
# Two lanes on the machine's two cores (decision 0988). In the background: the firmware's host,
# sanitizer and fuzz builds and runs (firmware/test.sh host asan fuzz: only C, nothing the Python
# tests read), then the Python tests of LANE_B_TESTS; its output is kept in build/ci/lane-b.log
# and printed when it ends. In the foreground: lint, types, spec drift, the Xtensa size check and
# pytest on every other test. Every check still runs and any failure fails the script; only the
# order of the output changes.
set -euo pipefail
cd "$(dirname "$0")/.."
t0=$SECONDS
bash scripts/setup.sh
echo "test: setup took $((SECONDS - t0)) s" >&2

# The venv first on PATH: firmware/test.sh's `python3` and any `netsim` a test starts are the
# locked ones too, not whatever the machine has.
export PATH="$PWD/.venv/bin:$PATH"
py=.venv/bin/python
export HYPOTHESIS_PROFILE=ci

# The Python tests the background lane runs once the firmware's are done (the rest, by
# --ignore of exactly these paths, in the foreground): chosen by measured time so that the
# lanes end about together (decision 0988). None of them reads a firmware build tree.
LANE_B_TESTS=(tests/firmware tests/test_wheel.py tests/protocol)

# pytest exits 5 when it collected no tests: that is a broken suite here, not a pass.
run_pytest() {
  local rc=0
  "$py" -m pytest "$@" || rc=$?
  if [ "$rc" -eq 5 ]; then echo "test: pytest $* collected no tests" >&2; rc=1; fi
  return "$rc"
}
lane_b() {
  local rc=0 prc=0 t0=$SECONDS
  bash firmware/test.sh host asan fuzz || rc=$?
  if [ "$rc" -ne 0 ]; then echo "test: firmware checks failed (exit $rc)" >&2; fi
  echo "test: background lane: firmware checks took $((SECONDS - t0)) s" >&2
  t0=$SECONDS
  run_pytest "${LANE_B_TESTS[@]}" || prc=$?
  echo "test: background lane: pytest ${LANE_B_TESTS[*]} took $((SECONDS - t0)) s" >&2
  [ "$rc" -eq 0 ] || return "$rc"
  return "$prc"
}

mkdir -p build/ci
# The lanes' times are printed so that LANE_B_TESTS can be rebalanced from a real CI log.
lanes_t0=$SECONDS
lane_log=build/ci/lane-b.log
# Started under job control (set -m) the lane gets a process group of its own, so a failure in
# the foreground stops its compilers, fuzzers and tests too (kill -- -PID), not only its shell.
set -m
lane_b >"$lane_log" 2>&1 &
lane_pid=$!
set +m
lane_done=0
stop_lane_b() {
  if [ "$lane_done" -eq 0 ]; then
    kill -- -"$lane_pid" 2>/dev/null || true
    wait "$lane_pid" 2>/dev/null || true
    echo "test: stopped the background lane (the foreground failed or was stopped); its log so far:" >&2
    cat "$lane_log" >&2 || true
  fi
}
trap stop_lane_b EXIT
# Ctrl-C or a CI timeout stops the lane too: the lane's own process group gets no terminal
# signal, so the signal becomes an exit, which runs the EXIT trap.
trap 'exit 130' INT
trap 'exit 143' TERM

"$py" -m ruff check .
# mypy cannot follow the editable install's import hook: give it the import name by a link.
mkdir -p build/typecheck && ln -sfn ../../protocol build/typecheck/netsim_protocol
MYPYPATH=build/typecheck "$py" -m mypy
"$py" -m netsim_protocol.gen --check
# The Xtensa cross-build before pytest: it is what `netsim budget`'s flash/RAM test reads.
bash firmware/test.sh xtensa

ignores=()
for t in "${LANE_B_TESTS[@]}"; do ignores+=("--ignore=$t"); done
echo "test: foreground: lint, types, spec drift, Xtensa took $((SECONDS - lanes_t0)) s" >&2
t0=$SECONDS
rc=0
run_pytest "${ignores[@]}" || rc=$?
echo "test: foreground: pytest took $((SECONDS - t0)) s (lanes started $((SECONDS - lanes_t0)) s ago)" >&2

# The background lane is waited for even when pytest failed: both verdicts get reported.
lane_rc=0
wait "$lane_pid" || lane_rc=$?
lane_done=1
echo "test: both lanes done $((SECONDS - lanes_t0)) s after they started" >&2
echo "test: --- the background lane (firmware/test.sh host asan fuzz; pytest ${LANE_B_TESTS[*]}) ---" >&2
cat "$lane_log" >&2
if [ "$lane_rc" -ne 0 ]; then echo "test: the background lane failed (exit $lane_rc)" >&2; fi
[ "$rc" -eq 0 ] || exit "$rc"
[ "$lane_rc" -eq 0 ] || exit "$lane_rc"

echo "test: all checks passed"
