"""The wheel check: sdist -> wheel -> a clean venv -> the installed `netsim` works anywhere.

As a new user would: `python -m build` makes the sdist and, from the sdist alone, the wheel
(so a file missing from MANIFEST.in fails here); a fresh venv gets the locked dependencies and
then the wheel with --no-deps; every command runs from a temp folder outside the repository
that holds a `protocol.py` of its own, on PYTHONPATH, which must not shadow the stack.

Slow (about 2-3 minutes: a venv, the locked dependencies, a C build) but never skipped in CI;
it skips only when the machine cannot build at all (no C compiler, no venv module).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pyarrow.parquet as pq
import pytest

REPO = Path(__file__).resolve().parents[1]
LOCK = REPO / "requirements" / "lock.txt"
VERSION = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]
TIMEOUT_S = 600  # per step: generous, so only a hang fails on time

# A module named like the stack's source folder: before the import name `netsim_protocol`,
# a user's own protocol.py in the working directory replaced the whole stack.
SHADOW = 'raise ImportError("the user\'s own protocol.py was imported instead of the stack")\n'


def _why_cannot_build() -> str | None:
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        return "no C compiler (cc/gcc) to build netsim._firmware"
    try:
        import ensurepip  # noqa: F401
        import venv  # noqa: F401
    except ImportError:
        return "this Python has no venv/ensurepip module to make a clean environment"
    return None


def _run(cmd: list[str | Path], cwd: Path, env: dict[str, str] | None = None
         ) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=TIMEOUT_S, check=False)


def _ok(proc: subprocess.CompletedProcess[str], what: str) -> None:
    assert proc.returncode == 0, (
        f"{what}: exit {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """Build, install into a clean venv; return the venv's bin folder, a work folder, env."""
    reason = _why_cannot_build()
    if reason:
        pytest.skip(reason)
    tmp = tmp_path_factory.mktemp("wheel")
    venv_dir = tmp / "venv"
    _ok(_run([sys.executable, "-m", "venv", venv_dir], tmp), "python -m venv")
    bin_dir = venv_dir / "bin"
    # --no-compile: byte-compiling every dependency costs about half the install time
    pip = [bin_dir / "python", "-m", "pip", "install", "-q", "--disable-pip-version-check",
           "--no-compile"]
    # The lock holds the runtime dependencies, the dev tools and the build requirements
    # (setuptools, wheel, cffi, build), all pinned with hashes.
    _ok(_run([*pip, "--require-hashes", "-r", LOCK], tmp), "pip install -r lock.txt")
    dist = tmp / "dist"
    # Without arguments `build` makes the sdist, then the wheel from the unpacked sdist.
    # --no-isolation: build with the venv's (locked) setuptools/cffi, no second download.
    _ok(_run([bin_dir / "python", "-m", "build", "--no-isolation", "--outdir", dist, REPO], tmp),
        "python -m build")
    wheels = sorted(dist.glob("*.whl"))
    sdists = sorted(dist.glob("*.tar.gz"))
    assert len(wheels) == 1 and len(sdists) == 1, sorted(p.name for p in dist.iterdir())
    _ok(_run([*pip, "--no-deps", wheels[0]], tmp), "pip install the wheel")
    work = tmp / "work"
    work.mkdir()
    (work / "protocol.py").write_text(SHADOW)
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["PYTHONPATH"] = str(work)  # the user's protocol.py is importable by every command
    env["MPLBACKEND"] = "Agg"
    return {"bin": bin_dir, "work": work, "env": env, "wheel": wheels[0], "sdist": sdists[0],
            "venv": venv_dir}


def _netsim(inst: dict[str, object], *args: str) -> subprocess.CompletedProcess[str]:
    bin_dir, work, env = inst["bin"], inst["work"], inst["env"]
    assert isinstance(bin_dir, Path) and isinstance(work, Path) and isinstance(env, dict)
    return _run([bin_dir / "netsim", *args], work, env)


def test_wheel_is_abi3_and_built_from_a_complete_sdist(installed):
    wheel = installed["wheel"]
    assert isinstance(wheel, Path)
    assert wheel.name == f"netsim-{VERSION}-cp311-abi3-linux_x86_64.whl" or (
        sys.platform != "linux" and "-cp311-abi3-" in wheel.name)
    # the wheel was built from the sdist, so it carries the compiled binding and the data
    import zipfile

    names = set(zipfile.ZipFile(wheel).namelist())
    assert "netsim/_firmware.abi3.so" in names
    assert "netsim/_meter.abi3.so" in names  # the update meter's compiled part (0966)
    assert "netsim/_world.abi3.so" in names  # the world's ray casts (0995)
    assert "netsim/_medium.abi3.so" in names  # the medium's compiled part (0990)
    shipped = {p.name for p in (REPO / "scenarios").glob("*.toml")}
    assert shipped and {f"netsim/scenarios/{n}" for n in shipped} <= names
    assert "netsim_protocol/spec/protocol.toml" in names


def test_installed_modules_come_from_the_venv_not_the_repo(installed):
    venv_dir, work, env = installed["venv"], installed["work"], installed["env"]
    assert isinstance(venv_dir, Path) and isinstance(work, Path) and isinstance(env, dict)
    probe = ("import json, netsim, netsim_protocol, netsim._firmware as fw, netsim.scenarios as s;"
             "import netsim._meter as me, netsim._world as wo;"
             "print(json.dumps([netsim.__file__, netsim_protocol.__file__, fw.__file__,"
             " me.__file__, wo.__file__, s.__file__, netsim.__version__]))")
    # `python -c` puts the working directory (with its protocol.py) first on sys.path
    proc = _run([venv_dir / "bin" / "python", "-c", probe], work, env)
    _ok(proc, "import probe")
    *files, version = json.loads(proc.stdout)
    assert version == VERSION
    for f in files:
        assert Path(f).resolve().is_relative_to(venv_dir.resolve()), f


def test_version(installed):
    proc = _netsim(installed, "--version")
    _ok(proc, "netsim --version")
    assert proc.stdout == f"netsim {VERSION}\n"


def test_scenarios_lists_the_built_ins(installed):
    proc = _netsim(installed, "scenarios", "--json")
    _ok(proc, "netsim scenarios --json")
    rep = json.loads(proc.stdout)
    assert sorted(s["name"] for s in rep["scenarios"]) == sorted(
        p.stem for p in (REPO / "scenarios").glob("*.toml"))
    assert rep["sweeps"] == sorted(p.stem for p in (REPO / "scenarios" / "sweeps").glob("*.toml"))
    assert rep["netsim_version"] == VERSION
    text = _netsim(installed, "scenarios")
    _ok(text, "netsim scenarios")
    assert "randomized_clutter" in text.stdout


def test_run_on_the_firmware_stack(installed):
    work = installed["work"]
    assert isinstance(work, Path)
    proc = _netsim(installed, "run", "--stack", "firmware", "--duration", "5", "--json",
                   "--no-progress", "--no-gif", "--out", str(work / "run"))
    _ok(proc, "netsim run --stack firmware")
    rep = json.loads(proc.stdout)
    assert rep["stack"] == "firmware" and rep["netsim_version"] == VERSION
    s = rep["summary"]
    assert s["stack"] == "firmware" and s["netsim_version"] == VERSION
    assert s["sim_s"] == 5.0 and s["packets_sent"] > 0
    summary_file = json.loads((work / "run" / "summary.json").read_text())
    assert summary_file["netsim_version"] == VERSION and summary_file["stack"] == "firmware"
    for name in ("timeseries.parquet", "packets.parquet"):
        meta = pq.read_schema(work / "run" / name).metadata
        assert meta[b"netsim_version"] == VERSION.encode() and meta[b"stack"] == b"firmware"


def test_budget(installed):
    proc = _netsim(installed, "budget", "--radio", "espnow-v1", "--json")
    assert proc.returncode in (0, 1), proc.stderr
    rep = json.loads(proc.stdout)
    assert rep["radio"] == "espnow-v1" and rep["netsim_version"] == VERSION
    assert rep["fits"] == (proc.returncode == 0)


def test_fuzz_merge(installed):
    proc = _netsim(installed, "fuzz-merge", "--examples", "200")
    _ok(proc, "netsim fuzz-merge")
    # the verdict is a search's, never a proof (decision 0847)
    assert proc.stdout.rstrip().endswith(
        "no law broken in the examples tried (a search, not a proof)")
