"""One seed root: every stream of a run comes from `netsim.engine.rng.Streams`.

Two checks: no module of netsim/ or protocol/ but netsim/engine/rng.py builds a SeedSequence
or a generator of its own (a source scan, proven to catch a planted use), and the streams a
small run asks for are pairwise distinct (the collision this replaced: robot 0's task stream
was the arena stream draw for draw).
"""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from netsim.engine import rng as rngmod
from netsim.engine.rng import CATEGORIES, Streams, as_streams
from netsim.runs.engine_run import run_simulation
from netsim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[3]
SCANNED = ("netsim", "protocol")
ALLOWED = {Path("netsim/engine/rng.py")}
# Names that make a seed root or a bit generator; only rng.py may use them.
FORBIDDEN = {"SeedSequence", "default_rng", "PCG64", "PCG64DXSM", "Philox", "SFC64",
             "MT19937", "RandomState", "BitGenerator"}


def forbidden_uses(source: str) -> list[tuple[int, str]]:
    """Return (line, name) of every forbidden name used as an attribute, name or import."""
    found = []
    for node in ast.walk(ast.parse(source)):
        name = None
        if isinstance(node, ast.Attribute):
            name = node.attr
        elif isinstance(node, ast.Name):
            name = node.id
        elif isinstance(node, ast.alias):
            name = node.name.rsplit(".", 1)[-1]
        if name in FORBIDDEN:
            found.append((getattr(node, "lineno", 0), name))
        # `np.random.seed(...)` seeds numpy's hidden global state: a root by another name.
        if (isinstance(node, ast.Attribute) and node.attr == "seed"
                and isinstance(node.value, ast.Attribute) and node.value.attr == "random"):
            found.append((node.lineno, "random.seed"))
    return found


def test_no_seed_root_outside_rng_module():
    bad = []
    files = 0
    for top in SCANNED:
        for path in sorted((ROOT / top).rglob("*.py")):
            rel = path.relative_to(ROOT)
            if rel in ALLOWED or "build" in rel.parts:
                continue
            files += 1
            bad += [f"{rel}:{line}: {name}" for line, name in forbidden_uses(path.read_text())]
    assert files > 40  # the scan really walked the packages
    assert bad == []


@pytest.mark.parametrize("planted", [
    "import numpy as np\nrng = np.random.default_rng(3)\n",
    "from numpy.random import default_rng\n",
    "import numpy\nss = numpy.random.SeedSequence([1, 2]).spawn(2)\n",
    "import numpy as np\ng = np.random.Generator(np.random.PCG64(1))\n",
    "import numpy as np\nnp.random.seed(0)\n",
    "from numpy.random import SeedSequence as S\n",
])
def test_the_scan_catches_a_planted_root(planted):
    assert forbidden_uses(planted)


def test_the_scan_passes_annotations_and_streams():
    ok = ("import numpy as np\nfrom netsim.engine.rng import Streams\n"
          "def f(g: np.random.Generator) -> float:\n    return float(g.random())\n"
          "x = Streams(1).generator(7).random()\n")
    assert forbidden_uses(ok) == []


def test_category_numbers_are_distinct_and_named_in_the_module():
    numbers = list(CATEGORIES.values())
    assert len(set(numbers)) == len(numbers)
    for name, number in CATEGORIES.items():
        assert getattr(rngmod, name) == number
        assert f"{number:<7} {name}" in rngmod.__doc__  # the documented table matches


def _first(gen: np.random.Generator) -> tuple[int, ...]:
    return tuple(gen.integers(0, 2**63, 4).tolist())


def test_table_streams_are_pairwise_distinct():
    s = Streams(0)
    keys = [(c,) for c in CATEGORIES.values()]
    keys += [(c, i) for c in CATEGORIES.values() for i in range(4)]
    keys += [(c, i, j) for c in CATEGORIES.values() for i in range(3) for j in range(3)]
    firsts = {_first(s.generator(*k)) for k in keys}
    assert len(firsts) == len(keys)


def test_the_old_collision_is_gone():
    # Before: arena = SeedSequence(seed).spawn(2)[0].spawn(3)[0], spawn key (0, 0), the very
    # key of robot 0's task stream; placement (0, 1) was robot 1's.
    for seed in (0, 1, 7):
        s = Streams(seed)
        robots = {_first(s.generator(rngmod.ROBOT, i)) for i in range(3)}
        assert _first(s.generator(rngmod.ARENA)) not in robots
        assert _first(s.generator(rngmod.PLACEMENT)) not in robots


def test_as_streams_keeps_a_run_root_and_wraps_an_int():
    s = Streams(5)
    assert as_streams(s) is s
    assert as_streams(5).seed == 5
    assert _first(as_streams(5).generator(rngmod.IR, 2)) == _first(s.generator(rngmod.IR, 2))


def test_a_run_asks_each_stream_once_and_all_differ(monkeypatch):
    asked: list[tuple[int, tuple[int, ...]]] = []
    seeds: set[int] = set()
    real = Streams.generator

    def spy(self, category, *ids):
        asked.append((category, ids))
        seeds.add(self.seed)
        return real(self, category, *ids)

    monkeypatch.setattr(Streams, "generator", spy)
    cfg = load_scenario(None, robots=4, duration=1.0, seed=11)
    cfg = dataclasses.replace(cfg, radio=dataclasses.replace(
        cfg.radio, loss="gilbert_elliott", loss_p_good_bad=0.1, loss_p_bad_good=0.5))
    run_simulation(cfg)
    assert seeds == {11}  # one root
    cats = {c for c, _ in asked}
    r = rngmod
    assert {r.ARENA, r.PLACEMENT, r.ODOMETRY, r.GYRO, r.IR, r.ROBOT, r.MAC, r.SHADOWING,
            r.PER, r.LINK_GE} <= cats
    assert len(set(asked)) == len(asked)  # nobody asks twice for the same stream
    firsts = [_first(real(Streams(11), c, *ids)) for c, ids in asked]
    assert len(set(firsts)) == len(firsts)
