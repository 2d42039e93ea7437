"""Property checks of a merge rule with hypothesis: which lattice laws hold, with a minimal witness.

A rule is `merge(local: bytes, remote: bytes) -> bytes` on one 64-cell block (cell i = y*8 + x,
cell byte = occ << 4 | free; bottom = 64 zero bytes), as in `netsim_protocol.lattice.MERGES`. The
built-in `lww` baseline is versioned: its state is 65 bytes, a u8 version (RFC 1982 serial
order) followed by the 64 cells, and bottom is all zeros.

Laws checked (each with `hypothesis.find`, so a broken law comes with the shrunk minimal
counterexample; one fixed seed makes the output deterministic):

- idempotence: merge(a, a) == a
- commutativity: merge(a, b) == merge(b, a)
- associativity: merge(merge(a, b), c) == merge(a, merge(b, c))
- identity: merge(a, bottom) == a == merge(bottom, a)
- convergence: replicas that exchange states over a schedule with loss, duplication,
  reordering and a partition, then heal (clean all-to-all rounds), all end equal, and equal to
  what clean rounds alone give: the result does not depend on what the network did
- version wrap: for a versioned rule, a state newer in serial order (each step < 2^7) wins
  across the u8 wrap; for an unversioned rule, whose wire version is the rank (sum of all
  counters), merging never lowers the rank and it stays within the u16 version field, so the
  version can never wrap
"""

from __future__ import annotations

import importlib
import random
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from hypothesis import HealthCheck, Phase, find, settings
from hypothesis import strategies as st
from hypothesis.errors import NoSuchExample

from netsim import provenance
from netsim.errors import UsageError

BLOCK_CELLS = 64
MergeFn = Callable[[bytes, bytes], bytes]
LAWS = (
    "idempotence",
    "commutativity",
    "associativity",
    "identity",
    "convergence",
    "version_wrap",
)


@dataclass(frozen=True, slots=True)
class Rule:
    """A merge rule under test and the shape of its states."""

    name: str
    merge: MergeFn
    versioned: bool = False

    @property
    def state_bytes(self) -> int:
        """Bytes per state: 64 cells, plus a version byte for versioned rules."""
        return BLOCK_CELLS + (1 if self.versioned else 0)

    @property
    def bottom(self) -> bytes:
        """The identity state (no evidence, version 0)."""
        return bytes(self.state_bytes)


def serial_newer(a: int, b: int) -> bool:
    """RFC 1982 serial order on 8 bits: is `b` newer than `a`? (128 apart: undefined, False)."""
    return (a < b and b - a < 128) or (a > b and a - b > 128)


def lww_merge(local: bytes, remote: bytes) -> bytes:
    """Known-broken baseline: last writer wins on (u8 serial version, content).

    The newer version in RFC 1982 order wins; equal versions tie-break to the larger content
    (so equal versions commute); versions exactly 128 apart are undefined in RFC 1982 and the
    local state is kept. Serial order is cyclic, so across the wrap this is neither
    associative nor a join, and bottom (version 0) loses to nothing older than 128 steps.
    """
    if serial_newer(local[0], remote[0]):
        return remote
    if serial_newer(remote[0], local[0]):
        return local
    if local[0] == remote[0]:
        return max(local, remote)
    return local


def resolve_rule(spec: str) -> Rule:
    """Find a rule: `scc`, `mean` (netsim_protocol.lattice), `lww`, or `package.module:function`.

    Raises:
        UsageError: naming `--rule` when the name is unknown or the function cannot be loaded.
    """
    if spec == "lww":
        return Rule("lww", lww_merge, versioned=True)
    if ":" in spec:
        module_name, _, attr = spec.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise UsageError(f"--rule: cannot import module {module_name!r}: {exc}") from None
        fn = getattr(module, attr, None)
        if not callable(fn):
            raise UsageError(
                f"--rule: {module_name!r} has no function {attr!r}; allowed "
                "PACKAGE.MODULE:FUNCTION with merge(local: bytes, remote: bytes) -> bytes"
            )
        return Rule(spec, fn)
    from netsim_protocol.lattice import MERGES

    if spec in MERGES:
        return Rule(spec, MERGES[spec])
    raise UsageError(
        f"--rule: got {spec!r}; allowed {', '.join(sorted(MERGES))}, lww or PACKAGE.MODULE:FUNCTION"
    )


# ---- strategies -------------------------------------------------------------------------------
def _cells() -> st.SearchStrategy[bytes]:
    # A block as a fill value plus sparse exceptions: equal cells and nibble ties come up often
    # (the hard cases), any block is reachable in principle, and shrinking drops whole
    # exceptions instead of zeroing 64 cells one by one.
    cell = st.one_of(st.integers(0, 3), st.integers(0, 255))

    def build(fill: int, exceptions: dict[int, int]) -> bytes:
        block = bytearray([fill]) * BLOCK_CELLS
        for i, c in exceptions.items():
            block[i] = c
        return bytes(block)

    return st.builds(
        build, cell, st.dictionaries(st.integers(0, BLOCK_CELLS - 1), cell, max_size=16)
    )


_NEAR_WRAP = (0, 1, 2, 126, 127, 128, 129, 254, 255)


def _states(rule: Rule) -> st.SearchStrategy[bytes]:
    if not rule.versioned:
        return _cells()
    version = st.one_of(st.sampled_from(_NEAR_WRAP), st.integers(0, 255))
    return st.builds(lambda v, c: bytes([v]) + c, version, _cells())


_HARD_OFFSETS = (0, 1, 127, 128, 129, 255)


def _related(rule: Rule, k: int) -> st.SearchStrategy[tuple[bytes, ...]]:
    """Draw k states, versions related for versioned rules.

    Versions are offsets of one base version that favour the hard cases: equal, adjacent,
    and 127/128/129 apart (the serial-order edge).
    """
    if not rule.versioned:
        return st.tuples(*[_cells() for _ in range(k)])
    offset = st.one_of(st.just(128), st.sampled_from(_HARD_OFFSETS), st.integers(0, 255))

    def build(v0: int, offs: list[int], contents: list[bytes]) -> tuple[bytes, ...]:
        out, v = [], v0
        for off, c in zip(offs, contents, strict=True):
            v = (v + off) % 256
            out.append(bytes([v]) + c)
        return tuple(out)

    return st.builds(
        build,
        st.sampled_from(_NEAR_WRAP) | st.integers(0, 255),
        st.lists(offset, min_size=k, max_size=k),
        st.lists(_cells(), min_size=k, max_size=k),
    )


def _fmt_state(rule: Rule, s: bytes) -> str:
    head = f"v{s[0]} " if rule.versioned else ""
    cells = s[1:] if rule.versioned else s
    # name the block by its most common value and the cells that differ from it
    fill = max(set(cells), key=lambda v: (cells.count(v), -v))
    rest = {i: c for i, c in enumerate(cells) if c != fill}
    base = "bottom" if fill == 0 else f"all 0x{fill:02x}"
    if rest:
        base = (
            ("" if fill == 0 else base + " except ")
            + "{"
            + ", ".join(f"{i}: 0x{c:02x}" for i, c in rest.items())
            + "}"
        )
    return head + ("cells " + base if head else base)


def _call(rule: Rule, a: bytes, b: bytes) -> bytes:
    out = rule.merge(a, b)
    if not isinstance(out, (bytes, bytearray)) or len(out) != rule.state_bytes:
        raise TypeError(
            f"merge returned {type(out).__name__} of length "
            f"{len(out) if hasattr(out, '__len__') else '?'}; expected {rule.state_bytes} bytes"
        )
    return bytes(out)


def _rank(cells: bytes) -> int:
    return sum((c >> 4) + (c & 15) for c in cells)


# ---- the laws: each returns None when it holds for the example, else what went wrong --------
Check = Callable[[Rule, Any], str | None]


def _idem(rule: Rule, a: bytes) -> str | None:
    r = _call(rule, a, a)
    return None if r == a else f"merge(a, a) = {_fmt_state(rule, r)} != a"


def _comm(rule: Rule, ab: tuple[bytes, bytes]) -> str | None:
    a, b = ab
    x, y = _call(rule, a, b), _call(rule, b, a)
    return (
        None
        if x == y
        else f"merge(a, b) = {_fmt_state(rule, x)} != merge(b, a) = {_fmt_state(rule, y)}"
    )


def _assoc(rule: Rule, abc: tuple[bytes, bytes, bytes]) -> str | None:
    a, b, c = abc
    x = _call(rule, _call(rule, a, b), c)
    y = _call(rule, a, _call(rule, b, c))
    if x == y:
        return None
    return (
        f"merge(merge(a, b), c) = {_fmt_state(rule, x)} "
        f"!= merge(a, merge(b, c)) = {_fmt_state(rule, y)}"
    )


def _ident(rule: Rule, a: bytes) -> str | None:
    x, y = _call(rule, a, rule.bottom), _call(rule, rule.bottom, a)
    if x != a:
        return f"merge(a, bottom) = {_fmt_state(rule, x)} != a"
    if y != a:
        return f"merge(bottom, a) = {_fmt_state(rule, y)} != a"
    return None


@dataclass(frozen=True, slots=True)
class Schedule:
    """A network history: initial states, sends with loss/duplication/delay, a partition."""

    states: tuple[bytes, ...]
    # (sender, receiver, delay_steps, copies); 0 copies = lost, 2+ = duplicated
    sends: tuple[tuple[int, int, int, int], ...]
    side: tuple[bool, ...]  # partition side per replica
    heal_step: int


def _schedules(rule: Rule) -> st.SearchStrategy[Schedule]:
    @st.composite
    def build(draw: st.DrawFn) -> Schedule:
        n = draw(st.integers(2, 4))
        states = draw(_related(rule, n))
        send = st.tuples(
            st.integers(0, n - 1), st.integers(0, n - 1), st.integers(0, 6), st.integers(0, 3)
        )
        sends = tuple(draw(st.lists(send, max_size=16)))
        side = tuple(draw(st.lists(st.booleans(), min_size=n, max_size=n)))
        heal = draw(st.integers(0, len(sends)))
        return Schedule(states, sends, side, heal)

    return build()


def _clean_rounds(rule: Rule, reps: list[bytes]) -> list[bytes]:
    n = len(reps)
    # Two rounds of everyone to everyone in id order: one already spreads a join to all.
    for _ in range(2):
        for i in range(n):
            for j in range(n):
                if i != j:
                    reps[j] = _call(rule, reps[j], reps[i])
    return reps


def _converge(rule: Rule, s: Schedule) -> str | None:
    reps = list(s.states)
    in_flight: list[tuple[int, int, int, bytes]] = []  # (due step, order, receiver, state)
    order = 0
    for step, (src, dst, delay, copies) in enumerate(s.sends):
        if src != dst and not (step < s.heal_step and s.side[src] != s.side[dst]):
            for _ in range(copies):
                in_flight.append((step + delay, order, dst, reps[src]))
                order += 1
        due = sorted(m for m in in_flight if m[0] <= step)
        in_flight = [m for m in in_flight if m[0] > step]
        for _, _, dst_i, state in due:
            reps[dst_i] = _call(rule, reps[dst_i], state)
    for _, _, dst_i, state in sorted(in_flight):  # the rest arrives, late
        reps[dst_i] = _call(rule, reps[dst_i], state)
    messy = _clean_rounds(rule, reps)
    clean = _clean_rounds(rule, list(s.states))
    if len(set(messy)) != 1:
        distinct = sorted(set(messy))
        return (
            f"after healing the {len(messy)} replicas still hold {len(distinct)} different "
            f"states, e.g. {_fmt_state(rule, distinct[0])} and {_fmt_state(rule, distinct[-1])}"
        )
    if messy[0] != clean[0]:
        return (
            f"replicas agree on {_fmt_state(rule, messy[0])} but clean delivery gives "
            f"{_fmt_state(rule, clean[0])}: the result depends on loss/order"
        )
    return None


def _wrap_strategy(rule: Rule) -> st.SearchStrategy[Any]:
    if not rule.versioned:
        return st.tuples(_cells(), _cells())
    return st.tuples(
        st.integers(0, 255),
        st.integers(1, 127),
        st.integers(1, 127),
        _cells(),
        _cells(),
        _cells(),
    )


def _wrap(rule: Rule, x: Any) -> str | None:
    if not rule.versioned:
        a, b = x
        r = _call(rule, a, b)
        lo = max(_rank(a), _rank(b))
        if _rank(r) < lo:
            return (
                f"merge lowered the rank (the wire version) from {lo} to {_rank(r)}: "
                f"a = {_fmt_state(rule, a)}, b = {_fmt_state(rule, b)}"
            )
        if _rank(r) > 0xFFFF:
            return f"rank {_rank(r)} overflows the u16 version"
        return None
    v0, d1, d2, ca, cb, cc = x
    a = bytes([v0]) + ca
    b = bytes([(v0 + d1) % 256]) + cb
    c = bytes([(v0 + d1 + d2) % 256]) + cc
    # each state is newer than the one before by < 128 steps: the newest writer must win
    r = _call(rule, _call(rule, a, b), c)
    if r != c:
        return (
            f"versions {a[0]} -> {b[0]} -> {c[0]} (steps {d1}, {d2}): merging all three gives "
            f"{_fmt_state(rule, r)}, not the newest {_fmt_state(rule, c)}"
        )
    r2 = _call(rule, a, c)
    if r2 != c:
        return (
            f"versions {a[0]} -> {c[0]} ({d1 + d2} steps, across the wrap): merge(a, c) keeps "
            f"{_fmt_state(rule, r2)}, the newer state c is lost"
        )
    return None


def _law_table(rule: Rule) -> dict[str, tuple[st.SearchStrategy[Any], Check]]:
    s = _states(rule)
    return {
        "idempotence": (s, _idem),
        "commutativity": (_related(rule, 2), _comm),
        "associativity": (_related(rule, 3), _assoc),
        "identity": (s, _ident),
        "convergence": (_schedules(rule), _converge),
        "version_wrap": (_wrap_strategy(rule), _wrap),
    }


def _describe_example(rule: Rule, law: str, x: Any) -> str:
    if law in ("idempotence", "identity"):
        return f"a = {_fmt_state(rule, x)}"
    if law in ("commutativity", "associativity"):
        return ", ".join(f"{n} = {_fmt_state(rule, v)}" for n, v in zip("abc", x, strict=False))
    if law == "convergence":
        states = "; ".join(f"r{i} = {_fmt_state(rule, v)}" for i, v in enumerate(x.states))
        return (
            f"{len(x.states)} replicas ({states}); sends (src, dst, delay, copies) = "
            f"{list(x.sends)}; partition sides {list(map(int, x.side))} until step {x.heal_step}"
        )
    if rule.versioned:
        v0, d1, d2, ca, cb, cc = x
        return (
            f"a = {_fmt_state(rule, bytes([v0]) + ca)}, "
            f"b = {_fmt_state(rule, bytes([(v0 + d1) % 256]) + cb)}, "
            f"c = {_fmt_state(rule, bytes([(v0 + d1 + d2) % 256]) + cc)}"
        )
    return f"a = {_fmt_state(rule, x[0])}, b = {_fmt_state(rule, x[1])}"


class _ShrinkBudget(Exception):
    """Raised inside the search to stop shrinking after `shrink_calls` tries."""


def check_rule(
    rule: Rule, examples: int = 200, seed: int = 0, shrink_calls: int = 2000
) -> dict[str, Any]:
    """Check every law of `LAWS` on `rule`; deterministic for a given `seed`.

    Args:
        rule: the rule under test (see `resolve_rule`).
        examples: hypothesis examples per law (>= 1).
        seed: seed of hypothesis's search.
        shrink_calls: how many candidate examples shrinking may try per broken law.

    Returns:
        {"rule", "examples", "seed", "all_hold", "laws": [{"law", "holds", "counterexample",
        "violation"}], "netsim_version", "stack"}; a merge that raises counts as breaking the
        law, with its error.
    """
    results = []
    for law, (strategy, check) in _law_table(rule).items():
        found: list[Any] = []  # failing examples in the order seen; shrinking only improves
        calls = [0]  # tries since the first failure

        def broken(
            x: Any, check: Check = check, found: list[Any] = found, calls: list[int] = calls
        ) -> bool:
            if found and calls[0] >= shrink_calls:
                raise _ShrinkBudget
            if found:
                calls[0] += 1
            try:
                bad = check(rule, x) is not None
            except Exception:  # a user's rule may raise on some input: that breaks the law
                bad = True
            if bad:
                found.append(x)
            return bad

        try:
            example = find(
                strategy,
                broken,
                settings=settings(
                    max_examples=examples,
                    database=None,
                    deadline=None,
                    derandomize=False,
                    # no "explain" phase: it costs more than the shrinking and prints nothing
                    phases=[Phase.generate, Phase.shrink],
                    suppress_health_check=list(HealthCheck),
                ),
                random=random.Random(seed),
            )
        except NoSuchExample:
            results.append({"law": law, "holds": True, "counterexample": None, "violation": None})
            continue
        except _ShrinkBudget:
            # Shrinking is cut after a fixed number of tries (deterministic, unlike a clock):
            # the last failing example seen is the smallest found so far.
            example = found[-1]
        try:
            violation = check(rule, example)
        except Exception as exc:
            violation = f"merge raised {type(exc).__name__}: {exc}"
        results.append(
            {
                "law": law,
                "holds": False,
                "counterexample": _describe_example(rule, law, example),
                "violation": violation,
            }
        )
    return {
        "rule": rule.name,
        "examples": examples,
        "seed": seed,
        "all_hold": all(r["holds"] for r in results),
        "laws": results,
        # the rules run as Python functions (netsim_protocol.lattice or the user's)
        **provenance("python"),
    }


def format_text(rep: dict[str, Any]) -> str:
    """Human-readable law report: one line per law, witnesses indented below broken ones."""
    lines = [
        f"fuzz-merge: rule {rep['rule']}, {rep['examples']} examples per law, seed {rep['seed']}"
    ]
    for r in rep["laws"]:
        lines.append(f"  {r['law']:<14} {'held' if r['holds'] else 'BROKEN'}")
        if not r["holds"]:
            lines.append(f"      counterexample: {r['counterexample']}")
            lines.append(f"      violation:      {r['violation']}")
    lines.append("all laws hold" if rep["all_hold"] else "some laws are broken")
    return "\n".join(lines)
