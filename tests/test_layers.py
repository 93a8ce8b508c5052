"""Imports point one way: data -> synth -> resim -> graph -> packed graphs -> model -> inference -> metrics ->
explain -> viz -> training -> dsl -> runner -> cli, each package a layer of its own above the shared
foundation modules (layer 0).

Each module of the project gets the rank of its layer (the longest matching prefix below, no exceptions);
it may import modules of its own or a lower rank only. Relative imports are resolved and checked like the
others. DESIGN's specific rules on top of the ranks: nothing in `xhgp` but the command line imports `dsl` or
`runner`; `dsl` never imports the model, the explainers, the figures or training; figures (`xhgp.viz`)
import data and result types only; only the command line chooses a matplotlib backend.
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
    "xhgp.seeds": 0,
    "xhgp.deferred_imports": 0,
    "xhgp.allocator": 0,
    "xhgp.process_exit": 0,
    "xhgp.problems": 0,
    "xhgp.yaml_source": 0,
    "xhgp.atomic_files": 0,
    "xhgp.finite_json": 0,
    "xhgp.public_api": 0,
    "xhgp.data": 1,
    "xhgp.synth": 2,
    "xhgp.resim": 3,
    "xhgp.graph_schema": 4,
    "xhgp.graph": 4,
    "xhgp.graph_digest": 4,
    "xhgp.graph_batch": 4,
    "xhgp.packed_graphs": 5,
    "xhgp.packed_batches": 5,
    "xhgp.model": 6,
    "xhgp.inference": 7,
    "xhgp.metrics": 8,
    "xhgp.explain": 9,
    "xhgp.viz": 10,
    "xhgp.training": 11,
    "dsl": 12,
    "runner": 13,
    "xhgp.cli": 14,
}


def rank(module: str) -> int | None:
    matches = [p for p in RANKS if module == p or (p != "xhgp" and module.startswith(p + "."))]
    return RANKS[max(matches, key=len)] if matches else None


def project_modules():
    for package in ("xhgp", "dsl", "runner"):
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            yield ".".join(p for p in parts if p != "__init__"), path


def imports_of(path: Path, module: str) -> set[str]:
    """Every project or library module `path` imports, at module level or inside functions; a relative
    import is resolved against `module` (a package's `__init__` is the package itself)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join([*anchor, *([base] if base else [])])
            out |= {f"{base}.{a.name}" for a in node.names} if not node.module else {base}
    return out


def test_relative_imports_are_resolved(tmp_path):
    """`from . import x` inside `runner.studies` is `runner.studies.x`, so it cannot hide an upward import."""
    probe = tmp_path / "probe.py"
    probe.write_text("from . import worker\nfrom ..single.report import write\nfrom xhgp.data import scene\n")
    resolved = imports_of(probe, "runner.studies.probe")
    assert resolved == {"runner.studies.worker", "runner.single.report", "xhgp.data"}


def test_every_module_has_a_layer():
    missing = [m for m, _ in project_modules() if rank(m) is None]
    assert missing == []


def test_imports_point_downwards():
    upward = []
    for module, path in project_modules():
        mine = rank(module)
        for imported in imports_of(path, module):
            theirs = rank(imported)
            if theirs is not None and theirs > mine:
                upward.append(f"{module} (layer {mine}) imports {imported} (layer {theirs})")
    assert upward == []


FORBIDDEN = (
    # (importer prefix, imported prefix, why) - DESIGN's rules beyond the ranks
    ("xhgp", "dsl", "nothing in xhgp but the command line imports the DSL"),
    ("xhgp", "runner", "nothing in xhgp but the command line imports the runner"),
    ("dsl", "xhgp.model", "the DSL never imports the model"),
    ("dsl", "xhgp.inference", "the DSL never runs a predictor"),
    ("dsl", "xhgp.explain", "the DSL never imports the explainers"),
    ("dsl", "xhgp.viz", "the DSL never imports the figures"),
    ("dsl", "xhgp.training", "the DSL never imports training"),
)
FIGURES_MAY_IMPORT = (
    # data and result types: what a figure draws, never what computes it
    "xhgp.constants",
    "xhgp.errors",
    "xhgp.public_api",  # the package's lazy public surface (its __init__), nothing it computes
    "xhgp.data.scene",
    "xhgp.data.geometry",
    "xhgp.graph_schema",
    "xhgp.inference.prediction",
    "xhgp.explain.explanation",
    "xhgp.viz",
)


def _within(module: str, prefix: str) -> bool:
    return module == prefix or module.startswith(prefix + ".")


def test_designs_specific_rules_hold():
    broken = []
    for module, path in project_modules():
        for imported in imports_of(path, module):
            for importer, target, why in FORBIDDEN:
                if (
                    _within(module, importer)
                    and not _within(module, "xhgp.cli")
                    and _within(imported, target)
                ):
                    broken.append(f"{module} imports {imported}: {why}")
            figure_reaching_out = _within(module, "xhgp.viz") and rank(imported) is not None
            if figure_reaching_out and not any(_within(imported, ok) for ok in FIGURES_MAY_IMPORT):
                broken.append(f"{module} imports {imported}: figures import data and result types only")
    assert broken == []


def test_the_rules_catch_what_they_forbid():
    """The checks above can fail: an upward import, a DSL module importing the model, a figure importing
    the inference code are each reported."""
    assert rank("xhgp.data.cache") < rank("xhgp.graph")
    assert rank("xhgp.training.train") > rank("xhgp.inference.predict")
    assert _within("dsl.compiler", "dsl") and _within("xhgp.model.xhgp", "xhgp.model")
    assert not any(_within("xhgp.inference.predict", allowed) for allowed in FIGURES_MAY_IMPORT)
    assert any(_within("xhgp.inference.prediction", allowed) for allowed in FIGURES_MAY_IMPORT)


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


def test_every_package_has_a_layer_of_its_own():
    """Two packages share a layer only as the foundation's modules (layer 0) or the graph's four modules."""
    by_layer: dict[int, set[str]] = {}
    for module, layer in RANKS.items():
        by_layer.setdefault(layer, set()).add(module)
    shared = {layer: modules for layer, modules in by_layer.items() if len(modules) > 1}
    assert set(shared) == {0, 4, 5}
    assert shared[4] == {"xhgp.graph_schema", "xhgp.graph", "xhgp.graph_batch", "xhgp.graph_digest"}
    assert shared[5] == {"xhgp.packed_graphs", "xhgp.packed_batches"}
    assert all((ROOT / m.replace(".", "/")).with_suffix(".py").is_file() for m in shared[0] - {"xhgp"})


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def _package(module: str) -> str:
    """The unit a cycle is looked for between: xhgp's subpackages and top modules (`xhgp.synth`,
    `xhgp.graph`), and the subpackages of dsl and runner (`runner.studies`; their top modules: `dsl`)."""
    parts = module.split(".")
    if parts[0] == "xhgp":
        return ".".join(parts[:2])
    return ".".join(parts[:2]) if len(parts) > 2 else parts[0]


def test_no_import_cycles_between_modules_or_packages():
    modules = dict(project_modules())
    between_modules: dict[str, set[str]] = {}
    between_packages: dict[str, set[str]] = {}
    for module, path in modules.items():
        for imported in imports_of(path, module):
            if imported in modules and imported != module:
                between_modules.setdefault(module, set()).add(imported)
            a, b = _package(module), _package(imported)
            if imported.split(".")[0] in ("xhgp", "dsl", "runner") and a != b and not b.startswith(a + "."):
                between_packages.setdefault(a, set()).add(b)  # a package may use its own subpackages
    assert _cycles(between_modules) == []
    assert _cycles(between_packages) == []
