"""netsim/ keeps its layers: the module import graph (found by AST) has no cycle, and no room
imports a room above it. The protocol stack (protocol/, imported as netsim_protocol) has no
import cycle either.

Every import counts, at module level or inside a function; only `if TYPE_CHECKING:` blocks are
left out (they never run). `from pkg import name` is an edge to the module `pkg.name` when
that is a module of netsim, else to `pkg`.
"""

import ast
from pathlib import Path

import networkx as nx

REPO = Path(__file__).resolve().parents[2]
ROOT = REPO / "netsim"

# Room -> the netsim rooms it may import (besides itself and the shared leaves below).
LEAVES = {"netsim.errors", "netsim._firmware"}
MAY_IMPORT = {
    "netsim.engine": set(),
    "netsim.world": {"netsim.engine"},
    "netsim.metrics": {"netsim.engine", "netsim.world"},
    "netsim.cstack": set(),
    "netsim.agents": {"netsim.world", "netsim.cstack"},
    # The top: the scenario file, reports, the run kinds, then the API and the commands. The
    # package itself ("netsim": `__version__`, `provenance`) is a leaf they may all read.
    "netsim.scenario": {"netsim.engine", "netsim.world", "netsim.cstack"},
    "netsim.reports": {"netsim", "netsim.engine", "netsim.world", "netsim.metrics",
                       "netsim.scenario"},
    "netsim.runs": {"netsim", "netsim.engine", "netsim.world", "netsim.metrics", "netsim.cstack",
                    "netsim.agents", "netsim.scenario", "netsim.reports"},
    "netsim.api": {"netsim", "netsim.engine", "netsim.world", "netsim.metrics", "netsim.cstack",
                   "netsim.agents", "netsim.scenario", "netsim.reports", "netsim.runs"},
    "netsim.commands": {"netsim", "netsim.engine", "netsim.world", "netsim.metrics",
                        "netsim.cstack", "netsim.agents", "netsim.scenario", "netsim.reports",
                        "netsim.runs", "netsim.api"},
}


def _module_name(path: Path, root: Path, package: str) -> str:
    rel = path.relative_to(root).with_suffix("")
    parts = [package, *rel.parts]
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules(root: Path = ROOT, package: str = "netsim") -> dict[str, Path]:
    return {_module_name(p, root, package): p for p in sorted(root.rglob("*.py"))}


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST, known: set[str], package: str = "netsim") -> set[str]:
    out: set[str] = set()
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(node.orelse)
            continue
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for a in node.names:
                sub = f"{node.module}.{a.name}"
                out.add(sub if sub in known else node.module)
        stack.extend(ast.iter_child_nodes(node))
    return {n for n in out if n == package or n.startswith(f"{package}.")}


def graph(sources: dict[str, str] | None = None, package: str = "netsim") -> nx.DiGraph:
    """The import graph of netsim/ (or of `sources`, module name -> code, for the self-test)."""
    if sources is None:
        sources = {name: path.read_text() for name, path in _modules().items()}
    known = set(sources)
    g = nx.DiGraph()
    g.add_nodes_from(known)
    for name, code in sources.items():
        for target in _imports(ast.parse(code), known, package):
            if target in known and target != name:
                g.add_edge(name, target)
    return g


def _room(module: str) -> str:
    return ".".join(module.split(".")[:2])


def test_netsim_has_no_import_cycle():
    cycles = sorted(sorted(c) for c in nx.simple_cycles(graph()))
    assert cycles == []


def test_the_protocol_stack_has_no_import_cycle():
    modules = _modules(REPO / "protocol", "netsim_protocol")
    assert "netsim_protocol.lattice" in modules  # the walk found the stack
    g = graph({name: path.read_text() for name, path in modules.items()}, "netsim_protocol")
    assert g.number_of_edges() > 10
    assert sorted(sorted(c) for c in nx.simple_cycles(g)) == []


def test_rooms_import_only_the_rooms_below_them():
    bad = []
    for a, b in graph().edges:
        room, target = _room(a), _room(b)
        if room in MAY_IMPORT and target != room and target not in LEAVES | MAY_IMPORT[room]:
            bad.append((a, b))
    assert bad == []


def test_the_checker_sees_function_level_imports_and_skips_type_checking():
    sources = {
        "netsim.a": "def f():\n    from netsim.b import x\n",
        "netsim.b": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import netsim.a\n",
        "netsim.c": "from netsim import a\n",
        "netsim.d": "import netsim.c\n",
        "netsim": "",
    }
    g = graph({**sources, "netsim.b": "import netsim.c\n", "netsim.c": "from netsim import a\n"})
    assert sorted(sorted(c) for c in nx.simple_cycles(g)) == [["netsim.a", "netsim.b",
                                                                "netsim.c"]]
    assert list(nx.simple_cycles(graph(sources))) == []
    assert ("netsim.c", "netsim.a") in graph(sources).edges  # `from pkg import module`
