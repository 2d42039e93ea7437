#!/usr/bin/env bash
# Firmware CI: host build + ctest (gcc, -Werror; the build also compiles port/esp_idf and its
# example against the stand-in IDF headers, decision 0895), the same tests under ASan+UBSan
# (clang-14), the libFuzzer smoke run (20000 executions per target), the Xtensa size check
# (the protocol core, the robot apps and the whole stack with its per-part allocation) and the
# check that the TFC links without floating-point helpers.
# Build trees go to firmware/build-*/ (ignored by git); set NS_BUILD_ROOT to put them elsewhere.
#
# Usage: bash firmware/test.sh [PART...], PART one of host, asan, fuzz, xtensa; no PART runs
# all four in that order. The parts share no build tree, so scripts/test.sh runs `xtensa` (what
# the Python tests read) before pytest and `host asan fuzz` beside lint and pytest (decision 0988).
set -euo pipefail
fw="$(cd "$(dirname "$0")" && pwd)"
root="${NS_BUILD_ROOT:-$fw}"
jobs="${NS_JOBS:-2}"

step() { echo "firmware: $*" >&2; }

parts=("$@")
[ ${#parts[@]} -gt 0 ] || parts=(host asan fuzz xtensa)
for p in "${parts[@]}"; do
  case "$p" in
    host|asan|fuzz|xtensa) ;;
    *) echo "firmware/test.sh: unknown part '$p' (expected host, asan, fuzz or xtensa)" >&2
       exit 2 ;;
  esac
done
want() { local p; for p in "${parts[@]}"; do [ "$p" = "$1" ] && return 0; done; return 1; }

host() {
step "host build + ctest (gcc)"
cmake -S "$fw" -B "$root/build-host" -DCMAKE_C_COMPILER="${CC:-gcc}" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$root/build-host" -j"$jobs" >/dev/null
ctest --test-dir "$root/build-host" --output-on-failure
}

asan() {
step "ctest under ASan + UBSan (clang-14)"
cmake -S "$fw" -B "$root/build-asan" -DCMAKE_C_COMPILER=clang-14 -DNS_SANITIZE=ON -DCMAKE_BUILD_TYPE=Debug >/dev/null
cmake --build "$root/build-asan" -j"$jobs" >/dev/null
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
  ctest --test-dir "$root/build-asan" --output-on-failure
}

fuzz() {
step "fuzz smoke"
BUILD_DIR="$root/build-fuzz" RUNS="${NS_FUZZ_RUNS:-20000}" bash "$fw/fuzz/run_smoke.sh"
}

xtensa() {
step "Xtensa size check"
mkdir -p "$root/build-xtensa"
python3 "$fw/tools/size_check.py" --build-dir "$root/build-xtensa" >"$root/build-xtensa/size.json" || {
  cat "$root/build-xtensa/size.json"; exit 1; }
python3 - "$root/build-xtensa/size.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
print(f"firmware: xtensa core .text linked {r['core_text_bytes']} B (limit {r['limits']['text_bytes']}), "
      f"static RAM {r['image']['static_ram_bytes']} B (limit {r['limits']['static_ram_bytes']})",
      file=sys.stderr)
a = r["robot_apps"]
print(f"firmware: robot apps ({', '.join(a['modules'])}) .text linked {a['text_bytes']} B, "
      f"static RAM {a['image']['static_ram_bytes']} B (reported, no limit: decision 0311)",
      file=sys.stderr)
s = r["stack"]
print(f"firmware: whole stack ({s['elf']}: core, apps, port, example app; "
      f"{' '.join(s['defines'])}) .text {s['text']} B (limit {s['limits']['text_bytes']}), "
      f"static RAM {s['static_ram_bytes']} B + {s['keyed_app_auth_config_bytes']} B keyed = "
      f"{s['static_ram_worst_bytes']} B (limit {s['limits']['static_ram_bytes']})",
      file=sys.stderr)
for part, b in s["allocation"].items():
    print(f"firmware:   {b:7d} B  {part}", file=sys.stderr)
t = s["task_stack"]
print(f"firmware: protocol task stack {t['bytes']} B: the core's deepest path "
      f"{t['core_deepest_bytes']} B (lx106 frames; {' > '.join(t['core_deepest_path'])}) "
      f"+ {t['reserve_bytes']} B reserve for ESP-IDF's callees and the hooks", file=sys.stderr)
PY
step "Xtensa TFC link: no floating-point helper (decision 0890)"
python3 "$fw/tools/tfc_float_check.py" --build-dir "$root/build-xtensa" >"$root/build-xtensa/tfc_float.json" || {
  cat "$root/build-xtensa/tfc_float.json"; exit 1; }
}

for p in host asan fuzz xtensa; do
  if want "$p"; then "$p"; fi
done
step "all firmware checks passed (${parts[*]})"
