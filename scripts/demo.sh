#!/usr/bin/env bash
# Sets everything up, then runs the main job: the default scenario (randomized_clutter),
# writing its summary, traces and figures into out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
netsim run --out out/demo "$@"
