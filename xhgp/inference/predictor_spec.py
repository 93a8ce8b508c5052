"""`load_predictor(SPEC)`: the predictor a `--predictor SPEC` names, checked on every call.

SPEC is one of:
- a checkpoint file, or the name of a shipped checkpoint (`xhgp-town`): XHGP;
- `physics:cv` or `physics:oracle`: the devkit's ConstantVelocityHeading / PhysicsOracle;
- `module:callable` (`examples.constant_acceleration:ConstantAcceleration`, the module found from the
  working directory as `python -m` finds it) or `path/to/file.py:callable`: a user's predictor, made by
  calling `callable()` (a class or a factory) with no arguments;
- the name of an entry point in the group `xhgp.predictors` (a package's
  `[project.entry-points."xhgp.predictors"]`), loaded and called the same way.

Whatever it names is wrapped in `CheckedPredictor`: a prediction with the wrong shape, NaN or infinite
modes, probabilities that are not a distribution, or another sample's token is one `PredictorError` naming
the predictor and the sample - before anything is written.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import re
import sys
from collections.abc import Sequence
from importlib.metadata import entry_points
from pathlib import Path

import numpy as np

from xhgp.constants import FUTURE_FRAMES
from xhgp.data.demo import file_digest
from xhgp.errors import UserError
from xhgp.inference.physics import PHYSICS_KINDS, PhysicsPredictor
from xhgp.inference.predict import InferenceInput
from xhgp.inference.prediction import Prediction
from xhgp.inference.predictor import Capability, Predictor, XHGPPredictor
from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint, shipped_checkpoints

ENTRY_POINT_GROUP = "xhgp.predictors"
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
PROBABILITY_TOLERANCE = 1e-3


class PredictorError(UserError):
    """A predictor that cannot be loaded, or that returned a prediction the lab cannot use."""


def check_distinct_names(predictors: Sequence[Predictor]) -> None:
    """One UserError when two predictors share a name (their reports, goldens and rows would collide)."""
    names = [p.name for p in predictors]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise PredictorError(
            f"predictor name {', '.join(twice)} given twice: each predictor needs its own name "
            "(two checkpoints with the same file name: copy one under another name)"
        )


def checkpoint_predictor(
    checkpoint: Path | str | None = None,
    samples: int | None = None,
    batch_size: int = 32,
    name: str | None = None,
) -> XHGPPredictor:
    """An XHGP checkpoint (a file, a shipped name, or the default shipped one when None) as a predictor."""
    path = resolve_checkpoint(checkpoint)
    model = load_checkpoint(path)[0]
    return XHGPPredictor(model, path, file_digest(path), name, samples, batch_size)


def load_predictor(spec: str, samples: int | None = None, batch_size: int = 32) -> CheckedPredictor:
    """The checked predictor `spec` names (see the module docstring); one PredictorError if it cannot be
    loaded. `samples` and `batch_size` apply to XHGP checkpoints."""
    spec = str(spec).strip()
    if spec.startswith("physics:"):
        which = spec.split(":", 1)[1]
        if which not in PHYSICS_KINDS:
            raise PredictorError(
                f"--predictor {spec}: no such physics baseline; choose "
                f"{' or '.join('physics:' + k for k in PHYSICS_KINDS)}"
            )
        return CheckedPredictor(PhysicsPredictor(which), spec)
    if Path(spec).exists() or spec in shipped_checkpoints() or spec.endswith((".pt", ".pth")):
        return CheckedPredictor(checkpoint_predictor(spec, samples, batch_size), spec)
    if ":" in spec:
        module_name, _, attr = spec.rpartition(":")
        try:
            module = _import(module_name)
        except Exception as exc:  # a user's module: ImportError, or whatever its own code raises on import
            raise PredictorError(
                f"--predictor {spec}: cannot import {module_name!r} ({type(exc).__name__}: {exc}); "
                "is it on PYTHONPATH or installed, and does it import cleanly?"
            ) from None
        target = module
        for part in attr.split("."):
            if not hasattr(target, part):
                raise PredictorError(f"--predictor {spec}: module {module_name!r} has no {attr!r}")
            target = getattr(target, part)
        return CheckedPredictor(_made(spec, target), spec)
    found = [e for e in entry_points(group=ENTRY_POINT_GROUP) if e.name == spec]
    if found:
        return CheckedPredictor(_made(spec, found[0].load()), spec)
    shipped = ", ".join(shipped_checkpoints()) or "none"
    raise PredictorError(
        f"--predictor {spec}: not a checkpoint file, a shipped checkpoint ({shipped}), physics:cv, "
        f"physics:oracle, module:callable or an entry point of the group {ENTRY_POINT_GROUP}"
    )


def _import(module_name: str):
    """A module by dotted name (the working directory first on the path, as `python -m` has it) or by the
    path of a .py file."""
    if module_name.endswith(".py"):
        path = Path(module_name)
        if not path.is_file():
            raise ImportError(f"no file {path}")
        spec = importlib.util.spec_from_file_location(f"xhgp_user_predictor_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    return importlib.import_module(module_name)


def _made(spec: str, factory: object) -> Predictor:
    """The predictor `factory()` makes, checked against the protocol."""
    if not callable(factory):
        raise PredictorError(
            f"--predictor {spec}: {factory!r} is not callable; name a class or a function "
            "that returns a predictor"
        )
    try:
        predictor = factory()
    except Exception as exc:  # a user's constructor: whatever it raises, say so in one line
        raise PredictorError(
            f"--predictor {spec}: making the predictor raised {type(exc).__name__}: {exc}"
        ) from None
    missing = [a for a in ("name", "capabilities", "identity", "predict") if not hasattr(predictor, a)]
    if missing:
        raise PredictorError(
            f"--predictor {spec}: the object it made lacks {', '.join(missing)} "
            "(docs/predictors.md: the Predictor protocol)"
        )
    if not isinstance(predictor.name, str) or not NAME_PATTERN.match(predictor.name):
        raise PredictorError(
            f"--predictor {spec}: name {predictor.name!r} must be 1-64 letters, digits, '.', '-' "
            "or '_' (it names report folders and golden files)"
        )
    try:
        capabilities = frozenset(Capability(c) for c in predictor.capabilities)
    except ValueError as exc:
        raise PredictorError(
            f"--predictor {spec}: {exc}; capabilities are {', '.join(c.value for c in Capability)}"
        ) from None
    if Capability.EXPLANATIONS in capabilities and not isinstance(predictor, XHGPPredictor):
        raise PredictorError(f"--predictor {spec}: only an XHGP model can be explained; drop 'explanations'")
    return predictor


class CheckedPredictor:
    """A predictor whose every prediction is checked (shapes, finite values, a distribution, the token)."""

    def __init__(self, inner: Predictor, spec: str) -> None:
        self.inner = inner
        self.spec = spec
        self.name = inner.name
        self.kind = getattr(inner, "kind", "user")
        self.identity = str(inner.identity)
        self.capabilities = frozenset(Capability(c) for c in inner.capabilities)

    @property
    def samples_per_prediction(self) -> int | None:
        return getattr(self.inner, "samples_per_prediction", None)

    def predict(self, inputs: Sequence[InferenceInput], seed: int) -> list[Prediction]:
        try:
            out = self.inner.predict(inputs, seed)
        except UserError:
            raise
        except Exception as exc:
            raise PredictorError(
                f"predictor {self.name} ({self.spec}) raised {type(exc).__name__}: {exc}"
            ) from None
        out = list(out) if out is not None else []
        if len(out) != len(inputs):
            raise PredictorError(
                f"predictor {self.name} ({self.spec}): {len(out)} predictions for {len(inputs)} inputs"
            )
        for item, p in zip(inputs, out, strict=True):
            self._check(item, p)
        return out

    def _check(self, item: InferenceInput, p: Prediction) -> None:
        where = f"predictor {self.name} ({self.spec}), sample {item.scene.token}"
        if not isinstance(p, Prediction):
            raise PredictorError(
                f"{where}: returned {type(p).__name__}, not a Prediction "
                "(make one with Prediction.of_modes; docs/predictors.md)"
            )
        modes, probs = np.asarray(p.modes), np.asarray(p.probabilities)
        if modes.ndim != 3 or modes.shape[0] < 1 or modes.shape[1:] != (FUTURE_FRAMES, 2):
            raise PredictorError(
                f"{where}: modes have shape {list(modes.shape)}; expected [K, {FUTURE_FRAMES}, 2] "
                "(K >= 1 modes, 6 s at 2 Hz, metres in the agent frame)"
            )
        if np.asarray(p.modes_global).shape != modes.shape:
            raise PredictorError(
                f"{where}: modes_global has shape {list(np.shape(p.modes_global))}, modes {list(modes.shape)}"
            )
        if probs.shape != (modes.shape[0],):
            raise PredictorError(f"{where}: {probs.size} probabilities for {modes.shape[0]} modes")
        if not (np.isfinite(modes).all() and np.isfinite(p.modes_global).all()):
            raise PredictorError(f"{where}: the modes hold NaN or infinite values")
        if (
            not np.isfinite(probs).all()
            or (probs < 0).any()
            or abs(float(probs.sum()) - 1) > PROBABILITY_TOLERANCE
        ):
            raise PredictorError(
                f"{where}: the probabilities {np.round(probs, 4).tolist()} are not a distribution "
                f"(non-negative, summing to 1 within {PROBABILITY_TOLERANCE})"
            )
        if p.token != item.scene.token:
            raise PredictorError(
                f"{where}: the prediction is for sample {p.token!r}; predictions come in input order"
            )
