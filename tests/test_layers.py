"""Imports point one way: data -> graph -> model -> inference -> explain -> dsl -> runner -> cli.

Each module of the project gets the rank of its layer (the longest matching prefix below); it may import
modules of its own or a lower rank only. Figures (`xhgp.viz`) import data and the graph schema, never the
model, the DSL or the runner; only the command line chooses a matplotlib backend.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RANKS = {
    "xhgp": 0,
    "xhgp.constants": 0,
    "xhgp.names": 0,
    "xhgp.errors": 0,
    "xhgp.data": 0,
    "xhgp.synth": 0,
    "xhgp.metrics": 0,
    "xhgp.graph_schema": 1,
    "xhgp.graph": 1,
    "xhgp.augment": 1,
    "xhgp.data.cache": 1,
    "xhgp.viz": 1,
    "xhgp.model": 2,
    "xhgp.checkpoint": 2,
    "xhgp.train": 2,
    "xhgp.train_config": 2,
    "xhgp.inference": 3,
    "xhgp.evaluate": 3,
    "xhgp.explain": 4,
    "xhgp.viz.explanation_view": 4,  # figures of explanations draw on that layer
    "dsl": 5,
    "runner": 6,
    "xhgp.cli": 7,
}


def rank(module: str) -> int | None:
    matches = [p for p in RANKS if module == p or (p != "xhgp" and module.startswith(p + "."))]
    return RANKS[max(matches, key=len)] if matches else None


def project_modules():
    for package in ("xhgp", "dsl", "runner"):
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            yield ".".join(p for p in parts if p != "__init__"), path


def imports_of(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
    return out


def test_every_module_has_a_layer():
    missing = [m for m, _ in project_modules() if rank(m) is None]
    assert missing == []


def test_imports_point_downwards():
    upward = []
    for module, path in project_modules():
        mine = rank(module)
        for imported in imports_of(path):
            theirs = rank(imported)
            if theirs is not None and theirs > mine:
                upward.append(f"{module} (layer {mine}) imports {imported} (layer {theirs})")
    assert upward == []


def _chooses_a_backend(node: ast.AST) -> bool:
    """`matplotlib.use(...)`, or `...["MPLBACKEND"] = ...` (the variable matplotlib reads when imported)."""
    func = node.func if isinstance(node, ast.Call) else None
    if (
        isinstance(func, ast.Attribute)
        and func.attr == "use"
        and getattr(func.value, "id", "") == "matplotlib"
    ):
        return True
    targets = node.targets if isinstance(node, ast.Assign) else []
    return any(
        isinstance(t, ast.Subscript) and isinstance(t.slice, ast.Constant) and t.slice.value == "MPLBACKEND"
        for t in targets
    )


def test_only_the_command_line_chooses_a_matplotlib_backend():
    callers = []
    for module, path in project_modules():
        callers += [module for node in ast.walk(ast.parse(path.read_text())) if _chooses_a_backend(node)]
    assert callers == ["xhgp.cli"]  # a notebook importing the library keeps its inline figures


def test_the_architecture_page_lists_the_enforced_layers():
    text = (ROOT / "docs" / "architecture.md").read_text()
    table = text[text.index("| layer | modules |") :].split("\n\n")[0].splitlines()[2:]
    cells = [
        (int(row.split("|")[1]), m.strip().split(" ")[0].strip("`"))
        for row in table
        for m in row.split("|")[2].split(",")
    ]
    documented = {module: layer for layer, module in cells}
    assert documented == RANKS
