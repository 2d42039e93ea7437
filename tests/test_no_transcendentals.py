"""The determinism rule as a lint: no libm/numpy transcendental, no unordered float sum.

docs/decisions/0801-determinism-rule.md: on any path that feeds a decision or a recorded value,
the elementary functions are the project's (netsim_protocol.detmath, firmware ns_detmath.c),
never ``math.*``, ``numpy.*`` or libm's, whose last bits depend on the CPU and the C library;
and no float is summed by builtin ``sum()`` (compensated since CPython 3.12).

What is flagged:

- Python: any reference (call or not: ``staticmethod(math.sin)`` counts) to one of
  ``FORBIDDEN`` through a module bound to math, cmath, numpy or scipy (``import numpy as
  np``; ``np.lib.scimath.log``), and ``from math import sin``;
- Python ``a ** b`` unless both operands are int literals (``10**9``) or the line carries
  ``# int pow``: CPython's float ``**`` calls libm's ``pow`` even for ``x ** 2`` (measured:
  glibc's ``pow(x, 2.0)`` differs from ``x * x`` for about 1 in 1,200 doubles);
- Python builtin ``sum(...)`` unless its line carries the marker ``# int sum`` (the writer's
  statement that the terms are ints, which sum exactly in any order);
- C: a call, declaration or ``#define`` alias of a ``FORBIDDEN`` name with or without the
  ``f``/``l`` suffix, outside comments and strings.

The definition modules (``DEFINITIONS``) are not scanned. ``ALLOWED`` lists each genuine
exception as (path, enclosing function, name, reason); add a root to ``ROOTS`` (one line) to
bring another tree under the rule.
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

#: Trees under the rule: Python packages and C source directories, repo-relative.
ROOTS = ["protocol", "firmware/src", "netsim"]

#: The functions themselves (their own implementation is the exception by definition).
DEFINITIONS = {"protocol/detmath.py", "firmware/src/ns_detmath.c"}

FORBIDDEN = frozenset({
    "log", "log2", "log10", "log1p", "exp", "exp2", "expm1", "sin", "cos", "tan", "asin",
    "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh", "hypot", "pow",
    "cbrt", "erf", "erfc", "gamma", "lgamma", "tgamma",
    # numpy's spellings of the same kernels.
    "arcsin", "arccos", "arctan", "arctan2", "arcsinh", "arccosh", "arctanh", "power",
    "float_power", "logaddexp", "logaddexp2", "sinc", "deg2rad", "rad2deg",
})
MODULES = frozenset({"math", "cmath", "numpy", "scipy"})
SUM_MARKER = "# int sum"
POW_MARKER = "# int pow"


@dataclass(frozen=True)
class Allowed:
    """One genuine exception: a forbidden name in one function of one file, and why."""

    path: str
    function: str  # dotted Python qualname, C function name, or "<file scope>"
    name: str
    reason: str


ALLOWED: list[Allowed] = [
    # netsim/ files outside the det-world helper's brief: each sum is over Python ints
    # (exact in any order); the float uses are in reports, not on a run's path.
    Allowed("netsim/reports/budget.py", "_quantiles", "sum()",
            "packet sizes are ints; the mean is a report figure of `netsim budget`"),
    Allowed("netsim/reports/budget.py", "analyse", "sum()", "a count of ints (frames over MTU)"),
    Allowed("netsim/reports/compare.py", "summarise", "sum()", "a count of booleans"),
    Allowed("netsim/reports/compare.py", "summarise_standing", "sum()", "a count of booleans"),
    Allowed("netsim/reports/merge_laws.py", "_rank", "sum()", "cell counters: ints"),
    Allowed("netsim/reports/merge_laws.py", "_size", "sum()", "cell bytes and counts: ints"),
    Allowed("netsim/reports/merge_laws.py", "_key", "sum()", "delays, copies, sides: ints"),
]


@dataclass(frozen=True)
class Offence:
    """One flagged use."""

    path: str
    line: int
    function: str
    name: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.name} in {self.function}"


# ---- Python ---------------------------------------------------------------------------------

def _int_literal(node: ast.expr) -> bool:
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        node = node.operand
    return isinstance(node, ast.Constant) and type(node.value) is int


class _PyScan(ast.NodeVisitor):
    def __init__(self, path: str, lines: list[str]) -> None:
        self.path = path
        self.lines = lines
        self.scope: list[str] = []
        self.modules: set[str] = set()  # local names bound to a math-like module
        self.found: list[Offence] = []

    def _flag(self, node: ast.AST, name: str) -> None:
        fn = ".".join(self.scope) or "<module>"
        self.found.append(Offence(self.path, node.lineno, fn, name))  # type: ignore[attr-defined]

    def _line_has(self, node: ast.AST, marker: str) -> bool:
        return marker in self.lines[node.lineno - 1]  # type: ignore[attr-defined]

    def _scoped(self, node: ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef) -> None:
        self.scope.append(node.name)
        self.generic_visit(node)
        self.scope.pop()

    visit_FunctionDef = visit_AsyncFunctionDef = visit_ClassDef = _scoped

    def visit_Import(self, node: ast.Import) -> None:
        for a in node.names:
            if a.name.split(".")[0] in MODULES:
                self.modules.add(a.asname or a.name.split(".")[0])

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        if node.module and node.module.split(".")[0] in MODULES:
            for a in node.names:
                if a.name in FORBIDDEN:
                    self._flag(node, f"{node.module}.{a.name}")
                else:  # maybe a submodule (from numpy import lib): follow its attributes
                    self.modules.add(a.asname or a.name)

    def visit_Attribute(self, node: ast.Attribute) -> None:
        root: ast.expr = node
        while isinstance(root, ast.Attribute):
            root = root.value
        if node.attr in FORBIDDEN and isinstance(root, ast.Name) and root.id in self.modules:
            self._flag(node, ast.unparse(node))
        self.generic_visit(node)

    def visit_BinOp(self, node: ast.BinOp) -> None:
        if (isinstance(node.op, ast.Pow)
                and not (_int_literal(node.left) and _int_literal(node.right))
                and not self._line_has(node, POW_MARKER)):
            self._flag(node, f"** ({ast.unparse(node)})")
        self.generic_visit(node)

    def visit_Call(self, node: ast.Call) -> None:
        if (isinstance(node.func, ast.Name) and node.func.id == "sum"
                and not self._line_has(node, SUM_MARKER)):
            self._flag(node, "sum()")
        self.generic_visit(node)


def scan_python(path: str, source: str) -> list[Offence]:
    """Return the offences in one Python source."""
    scan = _PyScan(path, source.splitlines())
    scan.visit(ast.parse(source, filename=path))
    return scan.found


# ---- C --------------------------------------------------------------------------------------

_C_COMMENT_OR_STRING = re.compile(r"/\*.*?\*/|//[^\n]*|\"(?:\\.|[^\"\\\n])*\"|'(?:\\.|[^'\\\n])*'",
                                  re.S)
_C_NAMES = "|".join(sorted(FORBIDDEN, key=len, reverse=True))
_C_USE = re.compile(rf"\b(?:{_C_NAMES})[fl]?\b(?=\s*\()")
_C_ALIAS = re.compile(rf"#\s*define\s+\w+\s+((?:{_C_NAMES})[fl]?)\b")
_C_FUNC_HEAD = re.compile(r"(\w+)\s*\([^;{}]*\)\s*$", re.S)


def _blank(m: re.Match[str]) -> str:
    return re.sub(r"[^\n]", " ", m.group(0))  # keep offsets and line numbers


def scan_c(path: str, source: str) -> list[Offence]:
    """Return the offences in one C source (comments and strings ignored)."""
    text = _C_COMMENT_OR_STRING.sub(_blank, source)
    # The function each offset lies in: at brace depth 0, '{' after "name(...)" opens it.
    owner: list[tuple[int, int, str]] = []
    depth, start, name = 0, 0, ""
    for i, ch in enumerate(text):
        if ch == "{":
            if depth == 0:
                head = _C_FUNC_HEAD.search(text, max(0, i - 400), i)
                name, start = (head.group(1) if head else "<file scope>"), i
            depth += 1
        elif ch == "}":
            depth -= 1
            if depth == 0:
                owner.append((start, i, name))

    def function_at(pos: int) -> str:
        for lo, hi, fn in owner:
            if lo <= pos <= hi:
                return fn
        return "<file scope>"

    found = []
    for rx, group in ((_C_USE, 0), (_C_ALIAS, 1)):
        for m in rx.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            found.append(Offence(path, line, function_at(m.start()), m.group(group)))
    return found


# ---- the rule -------------------------------------------------------------------------------

def _bare(name: str) -> str:
    """The called name of an offence ("np.sin" -> "sin")."""
    return name.rsplit(".", 1)[-1]


def offences(root: str) -> list[Offence]:
    """Every unlisted offence under one root."""
    base = REPO / root
    assert base.is_dir(), f"root {root!r} does not exist"
    found: list[Offence] = []
    for p in sorted(base.rglob("*")):
        rel = p.relative_to(REPO).as_posix()
        if rel in DEFINITIONS or not p.is_file():
            continue
        if p.suffix == ".py":
            found += scan_python(rel, p.read_text(encoding="utf-8"))
        elif p.suffix in (".c", ".h"):
            found += scan_c(rel, p.read_text(encoding="utf-8"))
    allowed = {(a.path, a.function, a.name) for a in ALLOWED}
    return [o for o in found if (o.path, o.function, _bare(o.name)) not in allowed]


@pytest.mark.parametrize("root", ROOTS)
def test_no_transcendental_or_unordered_sum(root):
    bad = offences(root)
    assert not bad, "determinism rule (decision 0801):\n" + "\n".join(map(str, bad))


def test_every_allowance_is_still_needed():
    # A stale entry would silently allow a future use: each must match a real occurrence.
    for a in ALLOWED:
        assert a.reason
        src = (REPO / a.path).read_text(encoding="utf-8")
        scan = scan_c if a.path.endswith((".c", ".h")) else scan_python
        hits = [o for o in scan(a.path, src) if (o.function, _bare(o.name)) == (a.function, a.name)]
        assert hits, f"unused allowance {a}"


# ---- the checker catches planted offenders -------------------------------------------------

PLANTED_PY = '''
import math
import numpy as np
from math import atan2
from numpy import lib as L

def ok(xs, n):
    return sum(xs)  # int sum

def bad(xs, x):
    a = math.sin(x) + np.exp(x) + L.scimath.log(x)
    f = staticmethod(math.cos)
    b = sum(xs)
    c = x ** 0.5 + x ** 2 + 10 ** 9 + x ** 3  # int pow
    return a, f, b, c
'''

PLANTED_C = '''
/* sin(x) in a comment is fine, and "cos(x)" in a string too */
double cos(double x);
#define MY_ATAN2 atan2f
static double f(double x) { return sqrt(x) + hypot(x, x) + exp (x); }
static int g(int expected) { return expected; }
'''


def test_checker_catches_planted_python():
    got = {(o.function, o.name, o.line) for o in scan_python("planted.py", PLANTED_PY)}
    # Line 8's sum() and line 14's powers carry their markers.
    assert got == {
        ("<module>", "math.atan2", 4),
        ("bad", "math.sin", 11),
        ("bad", "np.exp", 11),
        ("bad", "L.scimath.log", 11),
        ("bad", "math.cos", 12),
        ("bad", "sum()", 13),
    }


def test_checker_catches_planted_pow_without_marker():
    got = [o.name for o in scan_python("p.py", "def f(x):\n    return x ** 2 + 2 ** 8\n")]
    assert got == ["** (x ** 2)"]


def test_checker_catches_planted_c():
    got = {(o.function, o.name, o.line) for o in scan_c("planted.c", PLANTED_C)}
    assert got == {
        ("<file scope>", "cos", 3),
        ("<file scope>", "atan2f", 4),
        ("f", "hypot", 5),
        ("f", "exp", 5),
    }


def test_allow_list_is_per_function():
    # An allowance for one function does not cover the same name elsewhere in the file.
    src = ("static void tfc_sincos(float a, float *s) { *s = sinf(a); }\n"
           "static float other(float x) { return sinf(x); }\n")
    found = scan_c("firmware/src/ns_tfc.c", src)
    # A planted allowance (the real list holds none for C since the TFC went Q16.16, 0890).
    allowed = {("firmware/src/ns_tfc.c", "tfc_sincos", "sinf")}
    left = [o for o in found if (o.path, o.function, _bare(o.name)) not in allowed]
    assert [(o.function, o.name) for o in found] == [("tfc_sincos", "sinf"), ("other", "sinf")]
    assert [(o.function, o.name) for o in left] == [("other", "sinf")]
