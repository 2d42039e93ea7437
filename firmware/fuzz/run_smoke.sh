#!/usr/bin/env bash
# Build the libFuzzer targets with clang-14 (fuzzer + ASan + UBSan) and run each for a fixed
# number of executions from the seed corpus made of protocol/vectors. CI smoke: RUNS=20000.
# A long run: RUNS=10000000 bash firmware/fuzz/run_smoke.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
fw="$(dirname "$here")"
build="${BUILD_DIR:-$fw/build-fuzz}"
runs="${RUNS:-20000}"
cc="${CC_FUZZ:-clang-14}"

cmake -S "$fw" -B "$build" -DCMAKE_C_COMPILER="$cc" -DNS_FUZZ=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$build" -j2 >/dev/null
rm -rf "$build/corpus"
python3 "$here/make_corpus.py" "$fw/../protocol/vectors" "$build/corpus"
for target in decode merge auth_decode digest; do
  work="$build/work-$target"
  rm -rf "$work" && mkdir -p "$work"
  echo "fuzz: ${target}_fuzzer, $runs runs" >&2
  # -seed fixed: the smoke run is reproducible. Output goes to a log; its tail is printed.
  if ! "$build/${target}_fuzzer" -runs="$runs" -seed=1 -max_len=1470 \
        -artifact_prefix="$work/" "$work" "$build/corpus/$target" >"$work/log" 2>&1; then
    tail -40 "$work/log" >&2
    echo "fuzz: ${target}_fuzzer FAILED" >&2
    exit 1
  fi
  grep -E "^#[0-9]+ *DONE|Done [0-9]+ runs" "$work/log" | tail -2 >&2 || true
done
echo "fuzz: smoke passed" >&2
