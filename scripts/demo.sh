#!/usr/bin/env bash
# Sets everything up (scripts/setup.sh: apt packages, the locked .venv), then runs the main
# job with the venv's netsim: the default scenario (randomized_clutter), writing its summary,
# traces and figures into out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/netsim run --out out/demo "$@"
