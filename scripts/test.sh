#!/usr/bin/env bash
# Sets everything up, then runs every check: lint, types, spec drift, the Python tests, and the
# firmware's host tests, sanitizer run, fuzz smoke and Xtensa size check.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

export HYPOTHESIS_PROFILE=ci
python3 -m ruff check .
# mypy cannot follow the editable install's import hook: give it the import name by a link.
mkdir -p build/typecheck && ln -sfn ../../protocol build/typecheck/netsim_protocol
MYPYPATH=build/typecheck python3 -m mypy
python3 -m netsim_protocol.gen --check
# The firmware first: its Xtensa cross-build is what `netsim budget`'s flash/RAM test reads.
bash firmware/test.sh

set +e
python3 -m pytest
rc=$?
set -e
# pytest exits 5 when it collected no tests: that is a broken suite here, not a pass.
if [ "$rc" -eq 5 ]; then echo "test: pytest collected no tests" >&2; exit 1; fi
[ "$rc" -eq 0 ] || exit "$rc"

echo "test: all checks passed"
