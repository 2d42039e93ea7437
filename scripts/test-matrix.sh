#!/usr/bin/env bash
# Runs the Python checks (ruff, mypy, spec drift, pytest) on every supported interpreter found,
# each in its own throwaway venv and copy of the tree, two ways:
#   lock    the hash-checked requirements/lock.txt, as scripts/setup.sh installs it;
#   newest  no lock: the newest releases pip resolves today for pyproject.toml's ranges.
# Prints one verdict line per combination (logs and `pip freeze` in out/test-matrix/) and exits
# 1 if any ran and failed. Not run by CI (it needs several interpreters, and the newest releases
# change daily): run it after refreshing the lock, and now and then to see a new release break
# us before a refresh does (decision 0804).
# The C checks (firmware/test.sh) do not depend on the interpreter and are left to test.sh.
#
#   bash scripts/test-matrix.sh [--python 3.12] [--mode lock|newest] [-- PYTEST_ARGS...]
# --python and --mode may repeat; the default is 3.11 3.12 3.13 and both modes.
# Interpreters are found with pyenv when it is installed, else as python3.X on PATH.
set -euo pipefail
cd "$(dirname "$0")/.."
root="$PWD"

usage() {
  echo "test-matrix: $1 (usage: [--python 3.X]... [--mode lock|newest]... [-- PYTEST_ARGS])" >&2
  exit 2
}
pythons=() modes=() pytest_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --python) [ $# -ge 2 ] || usage "--python needs a version"
              [[ "$2" =~ ^3\.(11|12|13)$ ]] || usage "--python $2: supported are 3.11, 3.12, 3.13"
              pythons+=("$2"); shift 2;;
    --mode) [ $# -ge 2 ] || usage "--mode needs lock or newest"
            [[ "$2" =~ ^(lock|newest)$ ]] || usage "--mode $2: allowed are lock, newest"
            modes+=("$2"); shift 2;;
    --) shift; pytest_args=("$@"); break;;
    *) usage "unknown argument $1";;
  esac
done
[ ${#pythons[@]} -gt 0 ] || pythons=(3.11 3.12 3.13)
[ ${#modes[@]} -gt 0 ] || modes=(lock newest)

# Prints the newest interpreter of version $1 (3.X), or nothing.
find_python() {
  local v="$1" c=""
  if command -v pyenv >/dev/null; then
    local latest
    latest="$(pyenv versions --bare --skip-aliases 2>/dev/null | grep -E "^${v//./\\.}\.[0-9]+$" \
              | sort -t. -k3,3n | tail -1 || true)"
    [ -z "$latest" ] || c="$(pyenv root)/versions/$latest/bin/python$v"
  fi
  [ -n "$c" ] && [ -x "$c" ] || c="$(command -v "python$v" || true)"
  [ -n "$c" ] || return 0
  "$c" -c "import sys; sys.exit('%d.%d' % sys.version_info[:2] != '$v')" 2>/dev/null && echo "$c"
}

# install_env PYTHON MODE DIR: a venv in DIR/venv for the tree copy in DIR/src. Every step
# says `|| return`: it runs as a condition, where bash ignores set -e.
install_env() {
  local py="$1" m="$2" dir="$3" vpy="$3/venv/bin/python"
  cd "$dir/src" || return
  "$py" -m venv "$dir/venv" || return
  if [ "$m" = lock ]; then
    "$vpy" -m pip install -q --require-hashes --only-binary :all: -r requirements/lock.txt \
      || return
    "$vpy" -m pip install -q --no-deps --no-build-isolation -e . || return
  else
    "$vpy" -m pip install -q --upgrade pip setuptools wheel cffi || return
    "$vpy" -m pip install -q --upgrade --upgrade-strategy eager -e ".[dev]" || return
  fi
  "$vpy" -m pip freeze --exclude-editable >"$dir.freeze" || return
  mkdir -p build/typecheck && ln -sfn ../../protocol build/typecheck/netsim_protocol
}
# in_tree DIR CMD...: CMD in the tree copy, with its venv first on PATH (as test.sh does).
in_tree() {
  local dir="$1"; shift
  (cd "$dir/src" && PATH="$dir/venv/bin:$PATH" HYPOTHESIS_PROFILE=ci "$@")
}

work="$(mktemp -d "${TMPDIR:-/tmp}/netsim-matrix.XXXXXX")"
trap 'rm -rf "$work"' EXIT
verdicts=() failed=0
for v in "${pythons[@]}"; do
  py="$(find_python "$v" || true)"
  for m in "${modes[@]}"; do
    if [ -z "$py" ]; then verdicts+=("SKIP  $v $m: no CPython $v found"); continue; fi
    dir="$work/$v-$m"
    log="$dir.log"
    echo "test-matrix: $v $m: running (log $log)" >&2
    start=$SECONDS
    # A copy of the tree as git sees it (tracked and new files, not ignored ones): the
    # editable install builds the binding inside it, never in the real tree.
    mkdir -p "$dir/src"
    (git ls-files -z -co --exclude-standard | xargs -0 cp --parents -t "$dir/src") 2>/dev/null
    # Every check runs even when one before it failed; the verdict names the failing ones.
    fails=()
    check() {
      local name="$1"; shift
      ("$@") >>"$log" 2>&1 && return
      fails+=("$name"); return 1
    }
    : >"$log"
    if check install install_env "$py" "$m" "$dir"; then
      vpy="$dir/venv/bin/python"
      check ruff in_tree "$dir" "$vpy" -m ruff check . || true
      check mypy in_tree "$dir" env MYPYPATH=build/typecheck "$vpy" -m mypy || true
      check gen in_tree "$dir" "$vpy" -m netsim_protocol.gen --check || true
      check pytest in_tree "$dir" "$vpy" -m pytest -p no:cacheprovider "${pytest_args[@]}" || true
    fi
    verdict="PASS"
    [ ${#fails[@]} -eq 0 ] || { verdict="FAIL (${fails[*]})"; failed=1; }
    # pytest's closing line (or the last line of whatever stopped first) says what happened.
    last="$(grep -E '[0-9]+ (passed|failed|errors?)|no tests ran' "$log" | tail -1 || true)"
    [ -n "$last" ] || last="$(tail -1 "$log")"
    verdicts+=("$verdict  $v $m ($("$py" -V 2>&1), $((SECONDS - start)) s): $last")
    # Keep the evidence: the log and the versions it ran with outlive the throwaway venv.
    mkdir -p "$root/out/test-matrix"
    cp "$log" "$root/out/test-matrix/$v-$m.log"
    [ ! -f "$dir.freeze" ] || cp "$dir.freeze" "$root/out/test-matrix/$v-$m.freeze.txt"
    rm -rf "$dir"
  done
done
printf 'test-matrix: %s\n' "${verdicts[@]}"
[ "$failed" -eq 0 ] && [ ${#verdicts[@]} -gt 0 ]
