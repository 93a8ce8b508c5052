"""A package's public surface without its import cost: `lazy_exports` gives a package `__all__` and a module
`__getattr__` (PEP 562) that imports each public name from the module that defines it on first use, so
`import dsl` stays as cheap as before (the command line's start-up depends on it) while `dsl.compile_file`
and `from dsl import compile_file` work."""

from __future__ import annotations

import importlib
from collections.abc import Callable


def lazy_exports(
    package: str, names: dict[str, str]
) -> tuple[list[str], Callable[[str], object], Callable[[], list[str]]]:
    """(`__all__`, `__getattr__`, `__dir__`) of `package`, whose public `names` map to their modules
    (absolute, under the package)."""

    def __getattr__(name: str) -> object:
        if name not in names:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(names[name]), name)
        globals_of_package = importlib.import_module(package).__dict__
        globals_of_package[name] = value  # later reads skip this function
        return value

    def __dir__() -> list[str]:
        return sorted(set(importlib.import_module(package).__dict__) | set(names))

    return sorted(names), __getattr__, __dir__
