"""protocol/ is sans-IO: it imports nothing of the project, no simulator, no clock, no RNG."""

import ast
from pathlib import Path

PROTOCOL = Path(__file__).resolve().parents[2] / "protocol"

# Modules that would give the stack its own clock, randomness, I/O or simulator.
FORBIDDEN_ROOTS = {
    "simpy", "netsim", "time", "datetime", "random", "secrets", "socket", "asyncio",
    "threading", "numpy.random", "os", "sys", "subprocess",
}


def _imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.extend(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
            names.extend(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def _offending(names: list[str]) -> list[str]:
    bad = []
    for name in names:
        parts = name.split(".")
        prefixes = {".".join(parts[: i + 1]) for i in range(len(parts))}
        if prefixes & FORBIDDEN_ROOTS:
            bad.append(name)
    return bad


def test_protocol_imports_no_clock_rng_or_simulator():
    # The generator is a build tool, not part of the robot's stack: it may read files.
    files = [p for p in sorted(PROTOCOL.rglob("*.py")) if p.name != "gen.py"]
    assert files, "protocol/ has no Python files to check"
    offenders = {str(p.relative_to(PROTOCOL)): _offending(_imports(p)) for p in files}
    offenders = {k: v for k, v in offenders.items() if v}
    assert offenders == {}


def test_the_checker_catches_a_forbidden_import():
    assert _offending(["simpy", "time", "numpy.random", "os.path"]) == [
        "simpy", "time", "numpy.random", "os.path"]
    assert _offending(["numpy", "dataclasses", "tomllib"]) == []


def test_the_robot_twin_is_among_the_checked_modules():
    # protocol/robot.py, the sans-IO robot (the twin of ns_robot.c), owns the on-board loop the
    # simulator's agent used to run: it must stay under the rule above, with no world either.
    robot = PROTOCOL / "robot.py"
    assert robot in sorted(PROTOCOL.rglob("*.py"))
    names = _imports(robot)
    assert _offending(names) == []
    assert not [n for n in names if n.split(".")[0] not in {"__future__", "collections",
                                                            "dataclasses", "typing",
                                                            "netsim_protocol"}]
