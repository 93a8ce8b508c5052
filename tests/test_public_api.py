"""Each package's public surface (`__all__`, loaded on first use: xhgp.public_api): every name resolves to a
documented class or function, none shadows a submodule of the same name, the modules that define them
document their public API (pydocstyle), and importing a package stays as cheap as before (nothing heavy is
imported until a name is used)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGES = (
    "dsl",
    "runner",
    "runner.single",
    "runner.studies",
    "runner.search",
    "dsl.edits",
    "xhgp.cli",
    "xhgp.data",
    "xhgp.metrics",
    "xhgp.model",
    "xhgp.training",
    "xhgp.synth",
    "xhgp.resim",
    "xhgp.viz",
    "xhgp.explain",
    "xhgp.inference",
)


@pytest.mark.parametrize("name", PACKAGES)
def test_every_public_name_resolves_to_a_documented_object(name):
    package = importlib.import_module(name)
    submodules = {m.name for m in pkgutil.iter_modules(package.__path__)}
    for public in package.__all__:
        assert public not in submodules, f"{name}.{public} would be shadowed by the submodule of that name"
        value = getattr(package, public)
        if inspect.isclass(value) or inspect.isfunction(value):
            assert inspect.getdoc(value), f"{name}.{public} has no docstring"
        assert public in dir(package)
    with pytest.raises(AttributeError):
        package.no_such_name  # noqa: B018


def test_importing_the_packages_imports_nothing_heavy():
    code = "import sys, dsl, runner, runner.studies, xhgp.data, xhgp.model, xhgp.metrics; print('torch' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"


def test_the_modules_behind_the_public_names_document_every_public_class_function_and_method():
    """ruff's pydocstyle rules D101-D103 on each module that defines a public name: its public classes,
    functions and methods say what they are (magic methods and __init__ are documented by their class)."""
    files = set()
    for name in PACKAGES:
        package = importlib.import_module(name)
        for public in package.__all__:
            module = inspect.getmodule(getattr(package, public))
            if module is not None and module.__file__:
                files.add(module.__file__)
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    assert ruff, "ruff is a dev dependency: pip install -e '.[dev]'"
    done = subprocess.run(
        [
            ruff,
            "check",
            "--select",
            "D101,D102,D103",
            "--output-format",
            "concise",
            "--no-cache",
            *sorted(files),
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stdout
    assert len(files) >= 30  # the check ran on the library's public modules, not on an empty list
