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
- monotonicity (inflation): merge(a, b) >= a and merge(a, b) >= b in the rule's order: for a
  block rule, every cell's occupied and free counters are at least both inputs' (a merge never
  forgets evidence); for a versioned rule, the result is not older than either input (RFC 1982
  order, equal versions compared by content)
- convergence: replicas that exchange states over a schedule with loss, duplication,
  reordering and a partition, then heal (clean all-to-all rounds), all end equal, and equal to
  what clean rounds alone give: the result does not depend on what the network did
- version wrap: for a versioned rule, a state newer in serial order (each step < 2^7) wins
  across the u8 wrap; for an unversioned rule, whose wire version is the rank (sum of all
  counters), merging never lowers the rank and it stays within the u16 version field, so the
  version can never wrap

Verdicts are honest about what a search can show: a law is either "broken" (with a
counterexample that is checked again before it is printed) or has "no counterexample" in the
examples tried, never "proven". Before hypothesis searches, every law is tried on a fixed list of
small examples in a canonical order (`_small_examples`, capped): its first failure is the
counterexample whatever the seed. When only hypothesis finds one, its shrunk example is
minimised further by a deterministic greedy pass (`_minimise`, capped). Decision 0847.
"""

from __future__ import annotations

import contextlib
import importlib
import itertools
import json
import os
import random
import shlex
import sys
import tempfile
from collections.abc import Callable, Iterator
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
    "monotonicity",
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


def import_user_module(module_name: str, what: str) -> Any:
    """Import a user's module from `sys.path` or, failing that, the current folder.

    The `netsim` console script does not put the current folder on `sys.path` (`python -m`
    does), so a `mymodule.py` beside the user would not be found; it is searched last, so it
    never shadows an installed module of the same name.

    Raises:
        UsageError: naming `what` when the module cannot be imported.
    """
    cwd = os.getcwd()
    added = cwd not in sys.path and "" not in sys.path
    if added:
        sys.path.append(cwd)
    # no __pycache__/ left beside the user's module either
    bytecode = sys.dont_write_bytecode
    sys.dont_write_bytecode = True
    try:
        return importlib.import_module(module_name)
    except ImportError as exc:
        raise UsageError(
            f"{what}: cannot import module {module_name!r} from PYTHONPATH or the current "
            f"folder: {exc}"
        ) from None
    finally:
        sys.dont_write_bytecode = bytecode
        if added:
            sys.path.remove(cwd)


def resolve_rule(spec: str) -> Rule:
    """Find a rule: `scc`, `mean` (netsim_protocol.lattice), `lww`, or `package.module:function`.

    Raises:
        UsageError: naming `--rule` when the name is unknown or the function cannot be loaded.
    """
    if spec == "lww":
        return Rule("lww", lww_merge, versioned=True)
    if ":" in spec:
        module_name, _, attr = spec.partition(":")
        module = import_user_module(module_name, "--rule")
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


def _not_below(rule: Rule, x: bytes, r: bytes) -> str | None:
    """Why `r` is not >= `x` in the rule's order (None when it is)."""
    if rule.versioned:
        if r == x or serial_newer(x[0], r[0]) or (x[0] == r[0] and r >= x):
            return None
        if x[0] == r[0]:
            return f"has the same version {r[0]} but smaller content"
        return f"has version {r[0]}, not newer than {x[0]}"
    for i, (cx, cr) in enumerate(zip(x, r, strict=True)):
        for name, shift in (("occupied", 4), ("free", 0)):
            ex, er = (cx >> shift) & 15, (cr >> shift) & 15
            if er < ex:
                return f"lowers cell {i}'s {name} evidence from {ex} to {er}"
    return None


def _mono(rule: Rule, ab: tuple[bytes, bytes]) -> str | None:
    a, b = ab
    r = _call(rule, a, b)
    for name, x in (("a", a), ("b", b)):
        why = _not_below(rule, x, r)
        if why is not None:
            return f"merge(a, b) = {_fmt_state(rule, r)} is not >= {name}: it {why}"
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
        "monotonicity": (_related(rule, 2), _mono),
        "convergence": (_schedules(rule), _converge),
        "version_wrap": (_wrap_strategy(rule), _wrap),
    }


def _describe_example(rule: Rule, law: str, x: Any) -> str:
    if law in ("idempotence", "identity"):
        return f"a = {_fmt_state(rule, x)}"
    if law in ("commutativity", "associativity", "monotonicity"):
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


# ---- small examples first, then a deterministic minimisation --------------------------------
#: Cell values of the small examples, simplest first: bottom, one unit of free or occupied
#: evidence, both, then two units.
_SMALL_CELLS = (0x00, 0x01, 0x10, 0x11, 0x02, 0x20)
_SMALL_VERSIONS = (0, 1, 127, 128, 129, 255)
#: How many small examples each law tries before hypothesis searches (deterministic cap).
SMALL_EXAMPLES_CAP = 6000


def _small_blocks(positions: int, values: tuple[int, ...]) -> list[bytes]:
    blocks = []
    for cells in itertools.product(values, repeat=positions):
        # the last position varies slowest, so {0: x} comes before {1: x}
        blocks.append(bytes(reversed(cells)) + bytes(BLOCK_CELLS - positions))
    return sorted(blocks, key=lambda b: (_size(b), b[::-1]))


def _size(x: Any) -> tuple[int, int, int]:
    """Measure an example: non-bottom cells, evidence, number of states."""
    states: list[bytes] = []
    if isinstance(x, Schedule):
        states = list(x.states)
    elif isinstance(x, bytes):
        states = [x]
    else:
        states = [v for v in x if isinstance(v, bytes)]
    nonzero = sum(1 for st_ in states for c in st_ if c)
    return (nonzero, sum(sum(st_) for st_ in states), len(states))


def _small_states(rule: Rule, arity: int) -> list[bytes]:
    # the richer set for one or two states, a smaller one for three (the product grows fast)
    if rule.versioned:
        blocks = _small_blocks(1, _SMALL_CELLS[:3])
        return [bytes([v]) + b for v in _SMALL_VERSIONS for b in blocks]
    blocks = _small_blocks(2, _SMALL_CELLS)
    # three states: the 16 simplest blocks (bottom, every single cell, five pairs), 4096 triples
    return blocks if arity <= 2 else blocks[:16]


def _small_examples(rule: Rule, law: str) -> list[Any]:
    """List the law's small examples in canonical order (`_size`, then generation order)."""
    out: list[Any]
    if law in ("idempotence", "identity"):
        out = _small_states(rule, 1)
    elif law in ("commutativity", "monotonicity"):
        out = list(itertools.product(_small_states(rule, 2), repeat=2))
    elif law == "associativity":
        out = list(itertools.product(_small_states(rule, 3), repeat=3))
    elif law == "convergence":
        sends = ((), ((0, 1, 0, 1),), ((1, 0, 0, 1),), ((0, 1, 0, 1), (1, 0, 0, 1)))
        out = [
            Schedule((a, b), snd, (False, False), 0)
            for a, b in itertools.product(_small_states(rule, 2), repeat=2)
            for snd in sends
        ]
    elif rule.versioned:  # version_wrap: (v0, step 1, step 2, cells of a, b, c)
        cells = _small_blocks(1, _SMALL_CELLS[:3])
        out = [
            (v0, d1, d2, ca, cb, cc)
            for v0 in (0, 1, 127, 128, 255)
            for d1 in (1, 2, 127)
            for d2 in (1, 2, 127)
            for ca, cb, cc in itertools.product(cells, repeat=3)
        ]
    else:
        out = list(itertools.product(_small_states(rule, 2), repeat=2))
    keyed = sorted(enumerate(out), key=lambda ix: (_size(ix[1]), ix[0]))
    return [x for _, x in keyed[:SMALL_EXAMPLES_CAP]]


def _fails(rule: Rule, check: Check, x: Any) -> bool:
    try:
        return check(rule, x) is not None
    except Exception:  # a user's rule may raise on some input: that breaks the law
        return True


def _key(x: Any) -> tuple[Any, ...]:
    """Order examples totally, simplest first.

    Fewer non-bottom cells, less evidence, fewer sends, then cells at lower positions (states
    compared back to front).
    """
    if isinstance(x, Schedule):
        extra: tuple[Any, ...] = (len(x.sends), sum(d + c for _, _, d, c in x.sends),
                                  x.heal_step, sum(x.side), x.sends)
        states: tuple[Any, ...] = x.states
    elif isinstance(x, bytes):
        extra, states = (), (x,)
    else:
        extra = tuple(v for v in x if isinstance(v, int))
        states = tuple(v for v in x if isinstance(v, bytes))
    return (_size(x), extra, tuple(v[::-1] for v in states))


def _simpler_states(s: bytes, first: int = 0) -> Iterator[bytes]:
    """Yield candidates simpler than `s`.

    Whole groups of cells zeroed or lowered at once (so a filled block shrinks in a few
    steps), then one cell zeroed, lowered, folded into a lower cell or moved lower.
    """
    nonzero = [i for i in range(first, len(s)) if s[i]]
    head = s[:first]
    if nonzero:
        yield head + bytes(len(s) - first)
    for part in (nonzero[: len(nonzero) // 2], nonzero[len(nonzero) // 2:]):
        if part and len(part) < len(nonzero):
            keep = set(part)
            yield head + bytes(s[i] if i in keep else 0 for i in range(first, len(s)))
    for v in sorted(set(s[first:]) - {0}):
        for w in [0, *(u for u in _SMALL_CELLS if _cell_key(u) < _cell_key(v))]:
            yield head + bytes(w if c == v else c for c in s[first:])
    for i in range(first, len(s)):
        c = s[i]
        if not c:
            continue
        lowered = [v for v in _SMALL_CELLS if _cell_key(v) < _cell_key(c)]
        if c >> 4:
            lowered.append(c - 0x10)
        if c & 15:
            lowered.append(c - 1)
        lowered += [c & 0xF0, c & 0x0F]
        for v in dict.fromkeys(lowered):
            if v != c:
                yield s[:i] + bytes([v]) + s[i + 1:]
        low = next((j for j in range(first, i) if s[j]), None)
        if low is not None:  # fold its evidence into the first non-bottom cell before it
            t = bytearray(s)
            t[low] = min(15, (s[low] >> 4) + (c >> 4)) << 4 | min(15, (s[low] & 15) + (c & 15))
            t[i] = 0
            yield bytes(t)
        for j in range(first, i):
            if not s[j]:
                t = bytearray(s)
                t[j], t[i] = c, 0
                yield bytes(t)


def _cell_key(c: int) -> tuple[int, int]:
    return ((c >> 4) + (c & 15), c)


def _simpler(rule: Rule, x: Any) -> Iterator[Any]:
    """Candidates simpler than the example `x` (`_minimise` keeps only smaller keys)."""
    cells_from = 1 if rule.versioned else 0
    if isinstance(x, bytes):
        yield from _simpler_states(x, cells_from)
        return
    if isinstance(x, Schedule):
        for k in range(len(x.sends)):
            yield Schedule(x.states, x.sends[:k] + x.sends[k + 1:], x.side,
                           min(x.heal_step, len(x.sends) - 1))
        for k, (src, dst, delay, copies) in enumerate(x.sends):
            for d, c in ((0, copies), (delay, 1), (delay - 1, copies), (delay, copies - 1)):
                if (d, c) != (delay, copies) and d >= 0 and c >= 0:
                    sends = x.sends[:k] + ((src, dst, d, c),) + x.sends[k + 1:]
                    yield Schedule(x.states, sends, x.side, x.heal_step)
        if x.heal_step:
            yield Schedule(x.states, x.sends, x.side, 0)
        if any(x.side):
            yield Schedule(x.states, x.sends, tuple(False for _ in x.side), x.heal_step)
        for k, s in enumerate(x.states):
            for t in _simpler_states(s, cells_from):
                yield Schedule(x.states[:k] + (t,) + x.states[k + 1:], x.sends, x.side,
                               x.heal_step)
        return
    parts: list[Any] = list(x)
    for k, v in enumerate(parts):
        if isinstance(v, bytes):
            # the versioned wrap law draws bare cells; every other tuple holds states
            first = cells_from if len(v) == rule.state_bytes else 0
            for t in _simpler_states(v, first):
                yield tuple(parts[:k] + [t] + parts[k + 1:])
        elif isinstance(v, int):
            low = 1 if k in (1, 2) else 0  # wrap steps are >= 1
            for n in dict.fromkeys((low, v // 2, v - 1)):
                if low <= n < v:
                    yield tuple(parts[:k] + [n] + parts[k + 1:])


def _minimise(rule: Rule, check: Check, x: Any, cap: int) -> Any:
    """Deterministic greedy minimisation after hypothesis's shrink.

    Each round sorts the simpler candidates by `_key` and moves to the first that still breaks
    the law (bulk steps such as "all cells zero" come first, so filled blocks shrink fast).
    Keys strictly fall, so it ends; `cap` bounds the candidates tried.
    """
    tries = 0
    while tries < cap:
        here = _key(x)
        cands = sorted(
            {id(c): (k, c) for c in _simpler(rule, x) if (k := _key(c)) < here}.values(),
            key=lambda kc: kc[0],
        )
        for _, cand in cands:
            tries += 1
            if _fails(rule, check, cand):
                x = cand
                break
            if tries >= cap:
                return x
        else:
            return x
    return x


# ---- counterexamples as data: hex bytes and a replay ------------------------------------------
def example_json(rule: Rule, law: str, x: Any) -> dict[str, Any]:
    """Return a counterexample as JSON data: states as hex bytes (what `--replay` reads)."""
    if law in ("idempotence", "identity"):
        return {"law": law, "a": x.hex()}
    if law == "convergence":
        return {
            "law": law,
            "states": [v.hex() for v in x.states],
            "sends": [list(m) for m in x.sends],
            "side": [int(v) for v in x.side],
            "heal_step": x.heal_step,
        }
    if law == "version_wrap" and rule.versioned:
        v0, d1, d2, ca, cb, cc = x
        return {"law": law, "v0": v0, "d1": d1, "d2": d2,
                "a": ca.hex(), "b": cb.hex(), "c": cc.hex()}
    return {"law": law, **{n: v.hex() for n, v in zip("abc", x, strict=False)}}


def example_from_json(rule: Rule, data: Any) -> tuple[str, Any]:
    """Parse `example_json`'s output back (the `--replay` argument).

    Raises:
        UsageError: naming `--replay` and the field that is wrong.
    """
    if not isinstance(data, dict) or data.get("law") not in LAWS:
        raise UsageError(f"--replay: got {data!r}; allowed a JSON object with \"law\" one of "
                         f"{', '.join(LAWS)}, as printed by --json")
    law = data["law"]

    def state(key: str, n: int | None = None) -> bytes:
        n = rule.state_bytes if n is None else n
        try:
            v = bytes.fromhex(data[key])
        except (KeyError, TypeError, ValueError):
            raise UsageError(f"--replay: field {key!r}: got {data.get(key)!r}; allowed "
                             f"{n} bytes as hex") from None
        if len(v) != n:
            raise UsageError(f"--replay: field {key!r}: got {len(v)} bytes; allowed {n}")
        return v

    def integer(key: str, lo: int, hi: int) -> int:
        v = data.get(key)
        if not isinstance(v, int) or not lo <= v <= hi:
            raise UsageError(f"--replay: field {key!r}: got {v!r}; allowed {lo}..{hi}")
        return v

    if law in ("idempotence", "identity"):
        return law, state("a")
    if law == "convergence":
        states = data.get("states")
        if not isinstance(states, list) or not 2 <= len(states) <= 8:
            raise UsageError(f"--replay: field 'states': got {states!r}; allowed 2-8 hex states")
        try:
            reps = tuple(bytes.fromhex(v) for v in states)
        except (TypeError, ValueError):
            reps = ()
        if len(reps) != len(states) or any(len(v) != rule.state_bytes for v in reps):
            raise UsageError(f"--replay: field 'states': got {states!r}; allowed "
                             f"{rule.state_bytes} bytes as hex each")
        n = len(reps)
        try:
            sends = tuple((int(a), int(b), int(c), int(d)) for a, b, c, d in data["sends"])
            side = tuple(bool(v) for v in data["side"])
        except (KeyError, TypeError, ValueError):
            raise UsageError("--replay: fields 'sends' (lists [src, dst, delay, copies]) and "
                             "'side' (0/1 per replica) are required") from None
        if len(side) != n or any(not (0 <= a < n and 0 <= b < n) for a, b, _, _ in sends):
            raise UsageError(f"--replay: 'sends' and 'side' must name replicas 0..{n - 1}")
        return law, Schedule(reps, sends, side, integer("heal_step", 0, len(sends)))
    if law == "version_wrap" and rule.versioned:
        return law, (integer("v0", 0, 255), integer("d1", 1, 127), integer("d2", 1, 127),
                     state("a", BLOCK_CELLS), state("b", BLOCK_CELLS), state("c", BLOCK_CELLS))
    if law == "associativity":
        return law, (state("a"), state("b"), state("c"))
    return law, (state("a"), state("b"))


def replay_command(rule: Rule, example: dict[str, Any]) -> str:
    """Return the one-line shell command that checks this counterexample again."""
    blob = json.dumps(example, separators=(",", ":"))
    return f"netsim fuzz-merge --rule {shlex.quote(rule.name)} --replay {shlex.quote(blob)}"


def replay(rule: Rule, data: Any) -> dict[str, Any]:
    """Check one law on one given example (the `--replay` of a printed counterexample)."""
    law, x = example_from_json(rule, data)
    check = dict(_law_table(rule))[law][1]
    try:
        violation = check(rule, x)
    except Exception as exc:
        violation = f"merge raised {type(exc).__name__}: {exc}"
    return {
        "rule": rule.name,
        "law": law,
        "example": _describe_example(rule, law, x),
        "broken": violation is not None,
        "violation": violation,
        **provenance("python"),
    }


class _ShrinkBudget(Exception):
    """Raised inside the search to stop shrinking after `shrink_calls` tries."""


def check_rule(
    rule: Rule,
    examples: int = 200,
    seed: int = 0,
    shrink_calls: int = 2000,
    laws: tuple[str, ...] = LAWS,
) -> dict[str, Any]:
    """Check every law of `LAWS` on `rule`; deterministic for a given `seed`.

    Each law is first tried on its small examples in canonical order (the first failure is
    the counterexample, the same for every seed), then searched by hypothesis; a hypothesis
    counterexample is shrunk by hypothesis and then by `_minimise`.

    Args:
        rule: the rule under test (see `resolve_rule`).
        examples: hypothesis examples per law (>= 1).
        seed: seed of hypothesis's search.
        shrink_calls: how many candidate examples the final minimisation may try per broken
            law; hypothesis's own shrink gets a quarter of it.
        laws: the laws to check (default all, in `LAWS` order).

    Returns:
        {"rule", "examples", "seed", "all_hold", "laws": [{"law", "holds", "verdict",
        "examples_run", "small_examples", "found_by", "counterexample", "counterexample_data",
        "replay", "violation"}], "netsim_version", "stack"}; "holds" means no counterexample was
        found, not a proof; a merge that raises counts as breaking the law, with its error.
    """
    results = []
    with _hypothesis_home():
        for law, (strategy, check) in _law_table(rule).items():
            if law not in laws:
                continue
            results.append(_check_law(rule, law, strategy, check, examples, seed, shrink_calls))
    return {
        "rule": rule.name,
        "examples": examples,
        "seed": seed,
        "all_hold": all(r["holds"] for r in results),
        "laws": results,
        # the rules run as Python functions (netsim_protocol.lattice or the user's)
        **provenance("python"),
    }


def _check_law(
    rule: Rule,
    law: str,
    strategy: st.SearchStrategy[Any],
    check: Check,
    examples: int,
    seed: int,
    shrink_calls: int,
) -> dict[str, Any]:
    small = _small_examples(rule, law)
    example = next((x for x in small if _fails(rule, check, x)), None)
    found_by = "small examples" if example is not None else None
    runs = [0]
    if example is None:
        found: list[Any] = []  # failing examples in the order seen; shrinking only improves
        calls = [0]  # tries since the first failure

        # hypothesis's shrink gets a share of the budget: `_minimise` finishes the job
        hypothesis_shrink_calls = max(1, shrink_calls // 4)

        def broken(x: Any) -> bool:
            if found and calls[0] >= hypothesis_shrink_calls:
                raise _ShrinkBudget
            if found:
                calls[0] += 1
            else:
                runs[0] += 1
            bad = _fails(rule, check, x)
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
            example = None
        except _ShrinkBudget:
            # Shrinking is cut after a fixed number of tries (deterministic, unlike a clock):
            # the last failing example seen is the smallest found so far.
            example = found[-1]
        if example is not None:
            found_by = f"hypothesis (seed {seed}), then minimised"
            example = _minimise(rule, check, example, shrink_calls)
    base = {"law": law, "examples_run": runs[0], "small_examples": len(small)}
    if example is None:
        return {
            **base,
            "holds": True,
            "verdict": f"no counterexample in {len(small)} small examples and {runs[0]} "
                       f"hypothesis examples (seed {seed})",
            "found_by": None,
            "counterexample": None,
            "counterexample_data": None,
            "replay": None,
            "violation": None,
        }
    try:
        violation = check(rule, example)
    except Exception as exc:
        violation = f"merge raised {type(exc).__name__}: {exc}"
    data = example_json(rule, law, example)
    return {
        **base,
        "holds": False,
        "verdict": "broken",
        "found_by": found_by,
        "counterexample": _describe_example(rule, law, example),
        "counterexample_data": data,
        "replay": replay_command(rule, data),
        "violation": violation,
    }


@contextlib.contextmanager
def _hypothesis_home() -> Iterator[None]:
    """Keep hypothesis's files out of the user's folder: a private temporary home.

    With `database=None` nothing is stored, but hypothesis still makes its home directory
    (`.hypothesis/` in the current folder) on first use; it is pointed at a temporary
    directory for the duration of the search and restored afterwards.
    """
    from hypothesis import configuration

    # the module's own setting (None: not chosen yet), so it is restored exactly
    old = getattr(configuration, "__hypothesis_home_directory", None)
    with tempfile.TemporaryDirectory(prefix="netsim-hypothesis-") as tmp:
        configuration.set_hypothesis_home_dir(tmp)
        try:
            yield
        finally:
            configuration.set_hypothesis_home_dir(old)


def format_text(rep: dict[str, Any]) -> str:
    """Human-readable law report: one verdict per law, witnesses indented below broken ones."""
    lines = [
        f"fuzz-merge: rule {rep['rule']}, each law tried on its small examples, then up to "
        f"{rep['examples']} hypothesis examples (seed {rep['seed']})"
    ]
    for r in rep["laws"]:
        if r["holds"]:
            lines.append(f"  {r['law']:<14} {r['verdict']}")
            continue
        lines.append(f"  {r['law']:<14} BROKEN (found by {r['found_by']})")
        lines.append(f"      counterexample: {r['counterexample']}")
        lines.append(f"      violation:      {r['violation']}")
        lines.append(f"      replay:         {r['replay']}")
    lines.append(
        "no law broken in the examples tried (a search, not a proof)"
        if rep["all_hold"]
        else "broken: " + ", ".join(r["law"] for r in rep["laws"] if not r["holds"])
    )
    return "\n".join(lines)


def format_replay(rep: dict[str, Any]) -> str:
    """Human-readable result of `--replay`."""
    head = f"fuzz-merge --replay: rule {rep['rule']}, law {rep['law']}, {rep['example']}"
    if rep["broken"]:
        return f"{head}\n  BROKEN: {rep['violation']}"
    return f"{head}\n  the law holds on this example"
