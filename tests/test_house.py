"""The house drawn from the code: every module of every room and what it imports, read from the
source (import lines at the top, inside functions and under TYPE_CHECKING, and module names
handed to ``importlib.import_module`` or written out as a dotted string, e.g. a dispatch table).

Two rules hold: no import circle between files, and no arrow from a lower room to a higher one.
``intent/`` and ``vehicle/`` are the ground floor and never name each other; ``daemon/`` (the
service, what a drone runs) stands on them, and ``sim/`` beside it on them only; ``lab/`` stands
on the daemon and the sim; ``bench/`` is on top. The field path is checked as it runs, too: the
field commands import no module of the lab, the benchmarks or the sim.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: room -> the rooms it may import (besides itself)
MAY_IMPORT: dict[str, set[str]] = {
    "intent": set(),
    "vehicle": set(),
    "daemon": {"intent", "vehicle"},
    "sim": {"intent", "vehicle"},
    "lab": {"intent", "vehicle", "daemon", "sim"},
    "bench": {"intent", "vehicle", "daemon", "sim", "lab"},
}


def _modules() -> dict[str, Path]:
    """Every module of the house: dotted name -> file (a package is its ``__init__.py``)."""
    found = {}
    for room in MAY_IMPORT:
        for path in sorted((ROOT / room).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


MODULES = _modules()


def _resolve(name: str) -> str | None:
    """The house module ``name`` (or its longest prefix that is one) loads; None outside."""
    parts = name.split(".")
    while parts:
        if ".".join(parts) in MODULES:
            return ".".join(parts)
        parts.pop()
    return None


def _is_import_module(call: ast.Call) -> bool:
    func = call.func
    name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
    return name in ("import_module", "__import__")


def _names(module: str, path: Path) -> set[str]:
    """The dotted names ``module`` imports or hands to the import machinery as strings."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([base] if base else [])])
            # ``from pkg import sub`` loads the submodule; ``from mod import name``, the module
            subs = {f"{base}.{a.name}" for a in node.names}
            names |= {m if m in MODULES else base for m in subs}
        elif isinstance(node, ast.Call) and _is_import_module(node) and node.args:
            arg = node.args[0]
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                names.add(arg.value)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            if "." in node.value and node.value in MODULES:  # a module named by a string
                names.add(node.value)
    return names


def _graph() -> dict[str, set[str]]:
    """module -> the house modules it imports (itself left out)."""
    graph = {}
    for module, path in MODULES.items():
        targets = {_resolve(n) for n in _names(module, path)} - {None, module}
        graph[module] = {t for t in targets if t is not None}
    return graph


GRAPH = _graph()


def _room(module: str) -> str:
    return module.partition(".")[0]


def test_the_house_is_read_whole():
    """The graph sees every room, the string names of a dispatch table and the flight library."""
    assert {_room(m) for m in MODULES} == set(MAY_IMPORT)
    assert "lab.flight" in GRAPH["lab.commands.sim"]
    assert "lab.flight" in GRAPH["lab.commands.sim_ground"]
    assert "daemon.commands.run" in GRAPH["daemon.cli"]  # a string in the command table


def test_no_arrow_from_a_lower_room_to_a_higher_one():
    upward = sorted(
        f"{m} -> {t}"
        for m, targets in GRAPH.items()
        for t in targets
        if _room(t) != _room(m) and _room(t) not in MAY_IMPORT[_room(m)]
    )
    assert upward == []


def test_no_import_circle_between_files():
    state: dict[str, str] = {}
    circles: list[str] = []

    def visit(module: str, trail: list[str]) -> None:
        state[module] = "open"
        for dep in sorted(GRAPH[module]):
            if state.get(dep) == "open":
                circles.append(" -> ".join([*trail[trail.index(dep) :], dep]))
            elif dep not in state:
                visit(dep, [*trail, dep])
        state[module] = "done"

    for module in sorted(GRAPH):
        if module not in state:
            visit(module, [module])
    assert circles == []


@pytest.mark.parametrize(
    "argv",
    [["run", "--help"], ["check-config", "configs/default.yaml"], ["status", "--json"]],
    ids=["run --help", "check-config", "status"],
)
def test_the_field_path_imports_nothing_of_the_lab_the_benchmarks_or_the_sim(argv, tmp_path):
    """The field commands as a drone runs them, in a process of their own: afterwards no module
    of ``lab``, ``bench`` or ``sim`` is loaded."""
    code = (
        "import contextlib, io, sys\n"
        "from daemon.cli import main\n"
        "out = io.StringIO()\n"
        "with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):\n"
        "    try:\n"
        f"        rc = main({argv!r})\n"
        "    except SystemExit as exc:\n"
        "        rc = exc.code\n"
        "print('RC', rc)\n"
        "print('MODULES', ' '.join(sorted(sys.modules)))\n"
    )
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "RUNTIME_DIRECTORY": str(tmp_path)}
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120
    )
    lines = dict(line.split(" ", 1) for line in proc.stdout.splitlines() if " " in line)
    assert "MODULES" in lines, proc.stderr
    loaded = lines["MODULES"].split()
    assert "daemon.cli" in loaded and f"daemon.commands.{argv[0].replace('-', '_')}" in loaded
    assert [m for m in loaded if _room(m) in ("lab", "bench", "sim")] == []
