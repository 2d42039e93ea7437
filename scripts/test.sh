#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh: apt packages, the locked .venv), then runs every check
# with the venv's interpreter: lint, types, spec drift, the firmware's host tests, sanitizer
# run, fuzz smoke and Xtensa size check, then the Python tests.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

# The venv first on PATH: firmware/test.sh's `python3` and any `netsim` a test starts are the
# locked ones too, not whatever the machine has.
export PATH="$PWD/.venv/bin:$PATH"
py=.venv/bin/python
export HYPOTHESIS_PROFILE=ci
"$py" -m ruff check .
# mypy cannot follow the editable install's import hook: give it the import name by a link.
mkdir -p build/typecheck && ln -sfn ../../protocol build/typecheck/netsim_protocol
MYPYPATH=build/typecheck "$py" -m mypy
"$py" -m netsim_protocol.gen --check
# The firmware first: its Xtensa cross-build is what `netsim budget`'s flash/RAM test reads.
bash firmware/test.sh

set +e
"$py" -m pytest
rc=$?
set -e
# pytest exits 5 when it collected no tests: that is a broken suite here, not a pass.
if [ "$rc" -eq 5 ]; then echo "test: pytest collected no tests" >&2; exit 1; fi
[ "$rc" -eq 0 ] || exit "$rc"

echo "test: all checks passed"
