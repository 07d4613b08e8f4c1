"""House style: no import circles among the modules of ``intent/`` (read from their source)."""

from __future__ import annotations

import ast
from pathlib import Path

INTENT = Path(__file__).resolve().parents[2] / "intent"


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The intent modules ``path`` imports, at the top or inside a function."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("intent"):
            parts = node.module.split(".")
            names = [a.name for a in node.names] if len(parts) == 1 else [parts[1]]
            found |= set(names) & modules
        elif isinstance(node, ast.Import):
            found |= {a.name.split(".")[1] for a in node.names if a.name.startswith("intent.")}
    return found


def test_intent_has_no_import_circles():
    modules = {p.stem for p in INTENT.glob("*.py") if p.stem != "__init__"}
    graph = {m: _imports(INTENT / f"{m}.py", modules) - {m} for m in modules}
    assert graph["lwpr"] >= {"lwpr_bank", "lwpr_compiled"}  # the bank is shared, not circular
    assert "lwpr" not in graph["lwpr_compiled"]
    state: dict[str, str] = {}

    def visit(module: str, trail: list[str]) -> None:
        state[module] = "open"
        for dep in sorted(graph[module]):
            assert state.get(dep) != "open", f"import circle: {' -> '.join([*trail, dep])}"
            if dep not in state:
                visit(dep, [*trail, dep])
        state[module] = "done"

    for module in sorted(modules):
        if module not in state:
            visit(module, [module])
