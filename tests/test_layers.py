"""The import graph of the package: no cycle, and every arrow points down the design's layers.

Every ``import`` of an optgrasp module counts, the function-local ones too, so a cycle
cannot hide inside a function.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "optgrasp"

#: the layers of the design, lowest first; a unit imports only from lower layers, or from
#: its own layer where that layer's units build on each other (``SIBLINGS_MAY_IMPORT``)
LAYERS = {
    "errors": 1, "poses": 1, "outcome": 1, "protocols": 1, "parallel": 1,
    "profile": 2, "dh": 2, "chain": 2, "robot": 2, "workspace": 2,
    "perception": 3, "ik": 3, "hardware": 3,
    "collision": 4,
    "grasp": 5, "motion": 5,
    "pipeline": 6, "clear": 6,
    "viz": 7, "sim": 7, "problems": 7, "tuning": 7, "commands": 7, "cli": 7,
    "workspace_plot": 7, "__main__": 7,
}
SIBLINGS_MAY_IMPORT = {1, 2, 6, 7}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in SRC.rglob("*.py")}


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The optgrasp modules ``name`` imports, anywhere in its code."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("optgrasp"))
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([node.module] if node.module else []))
            if not base.startswith("optgrasp"):
                continue
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                out.add(sub if sub in modules else base)
    return {m for m in out if m in modules and m != name}


def _unit(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "optgrasp"


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def test_every_unit_has_a_layer(graph):
    units = {_unit(m) for m in graph} - {"optgrasp"}
    assert units <= set(LAYERS), f"units without a layer: {sorted(units - set(LAYERS))}"


def test_imports_point_down_the_layers(graph):
    wrong = []
    for a, targets in graph.items():
        ua = _unit(a)
        for b in targets:
            ub = _unit(b)
            if "optgrasp" in (ua, ub) or ua == ub:
                continue
            la, lb = LAYERS[ua], LAYERS[ub]
            if lb > la or (lb == la and la not in SIBLINGS_MAY_IMPORT):
                wrong.append(f"{a} (layer {la}) imports {b} (layer {lb})")
    assert not wrong, "\n".join(sorted(wrong))


def test_the_module_graph_has_no_cycle(graph):
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                return stack[stack.index(n):] + [n]
            if n not in state and (cycle := visit(n)):
                return cycle
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (cycle := visit(m)):
            pytest.fail("import cycle: " + " -> ".join(cycle))


def test_the_checks_see_function_local_imports(tmp_path):
    mod = tmp_path / "m.py"
    mod.write_text("def f():\n    from optgrasp.grasp import planner\n")
    fake = {"optgrasp.m": mod, "optgrasp.grasp": SRC / "grasp" / "__init__.py",
            "optgrasp.grasp.planner": SRC / "grasp" / "planner.py"}
    assert _imports("optgrasp.m", mod, fake) == {"optgrasp.grasp.planner"}
