"""Dependencies' heavy modules loaded when first used rather than when imported.

PyG imports `torch._dynamo` (about a third of its own import time) only so that `is_torch_instance` can
recognise a `torch.compile`d module, and no command of this lab compiles a model; the devkit's `nuscenes`
package imports `sklearn.metrics` (and with it scikit-learn and scipy.stats) for one drawing method of its
map explorer that the lab never calls; PyG imports its ~100 benchmark datasets (`torch_geometric.datasets`,
a large share of a `cf run`'s start: benchmarks/startup_bench.py) and the lab uses none. The command line registers a finder (`defer_heavy_imports`) that
answers an import of these modules with a module whose code runs when an attribute it does not have is
first read. The attributes the import system sets (`__file__`, `__spec__`, `__path__`, ...) are there at
once, so tools that walk `sys.modules` (`inspect.getmodule`, which torch's custom-op registration calls)
do not load it, where importlib's own `LazyLoader` loads on any attribute; importing one of its
submodules runs the package's code first, as an ordinary import does. Not thread-safe on the first
access: the command line loads them, if at all, from its main thread.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys
import types
from collections.abc import Sequence
from importlib.machinery import ModuleSpec

DEFERRED_MODULES = frozenset({"torch._dynamo", "sklearn", "sklearn.metrics", "torch_geometric.datasets"})
_IMPORTED: set[str] = set()  # deferred modules whose import has finished (their code has not run)


class _DeferredModule(types.ModuleType):
    """A module whose code has not run yet; the first missing attribute runs it (then it is a module). While
    the import system sets the module up it probes dunders it has not set yet: those stay missing."""

    def __getattr__(self, name: str) -> object:
        if name.startswith("__") and name.endswith("__") and self.__name__ not in _IMPORTED:
            raise AttributeError(name)
        self._run()
        return getattr(self, name)

    def _run(self) -> None:
        """Run the module's code now, as the import would have (a failure removes it from sys.modules)."""
        spec = self.__spec__
        loader = spec.loader_state
        self.__class__ = types.ModuleType  # from here on a missing attribute is a plain AttributeError
        spec.loader, spec.loader_state = loader, None
        self.__loader__ = loader
        try:
            loader.exec_module(self)
        except BaseException as exc:
            sys.modules.pop(spec.name, None)
            raise ImportError(f"deferred import of {spec.name} failed: {exc}") from exc


class _DeferredLoader(importlib.abc.Loader):
    def create_module(self, spec: ModuleSpec) -> types.ModuleType:
        return _DeferredModule(spec.name)

    def exec_module(self, module: types.ModuleType) -> None:
        """Nothing yet: `_DeferredModule.__getattr__` runs the real loader."""
        _IMPORTED.add(module.__name__)


class _DeferredFinder(importlib.abc.MetaPathFinder):
    """The usual spec of a deferred module, with its loader kept aside until the module is used."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: types.ModuleType | None = None
    ) -> ModuleSpec | None:
        if fullname not in DEFERRED_MODULES:
            package = sys.modules.get(fullname.rpartition(".")[0])
            if isinstance(package, _DeferredModule):  # its package's code runs before it, as usual
                package._run()
            return None
        spec = importlib.machinery.PathFinder.find_spec(fullname, path, target)
        if spec is None or spec.loader is None or spec.loader_state is not None:
            return None
        spec.loader_state, spec.loader = spec.loader, _DeferredLoader()
        return spec


def defer_heavy_imports() -> None:
    """Register the finder (once; before the deferred modules are first imported, or it changes nothing)."""
    if not any(isinstance(finder, _DeferredFinder) for finder in sys.meta_path):
        sys.meta_path.insert(0, _DeferredFinder())
