"""Each package's public surface (`__all__`, loaded on first use: xhgp.public_api): every name resolves to a
documented class or function, none shadows a submodule of the same name, and importing a package stays as
cheap as before (nothing heavy is imported until a name is used)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import subprocess
import sys

import pytest

PACKAGES = (
    "dsl",
    "runner",
    "runner.single",
    "runner.studies",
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
