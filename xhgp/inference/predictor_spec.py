"""`load_predictor(SPEC)`: the predictor a `--predictor SPEC` names, checked on every call.

SPEC is one of:
- a checkpoint file, or the name of a shipped checkpoint (`xhgp-town`): XHGP;
- `physics:cv` or `physics:oracle`: the devkit's ConstantVelocityHeading / PhysicsOracle;
- `true-future`: the recorded (factual) or re-simulated (counterfactual) future as one mode, a reference that
  `cf run` and `cf search` fill in from their ground truth;
- `module:callable` (`examples.constant_acceleration:ConstantAcceleration`, the module found from the
  working directory as `python -m` finds it) or `path/to/file.py:callable`: a user's predictor, made by
  calling `callable()` (a class or a factory) with no arguments;
- the name of an entry point in the group `xhgp.predictors` (a package's
  `[project.entry-points."xhgp.predictors"]`), loaded and called the same way.

Whatever it names is wrapped in `CheckedPredictor`: a prediction with the wrong shape or dtype, more modes
than the devkit's metrics take, NaN or infinite modes, probabilities that are not a distribution, or another
sample's token is one `PredictorError` naming the predictor and the sample - before anything is written.
A user's predictor gets read-only copies of its inputs (it cannot change what another predictor sees),
anything it prints goes to stderr (never into `--format json` on stdout), each call has a time limit
(`XHGP_PREDICTOR_TIMEOUT_S`, default PREDICT_TIMEOUT_S), and whatever it raises - SystemExit included - is
one PredictorError; Ctrl-C still stops the run.
"""

from __future__ import annotations

import copy
import dataclasses
import importlib
import importlib.util
import os
import re
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, redirect_stdout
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
from xhgp.inference.true_future import TRUE_FUTURE_SPEC, TrueFuturePredictor
from xhgp.model.checkpoint import load_checkpoint, path_exists, resolve_checkpoint, shipped_checkpoints

ENTRY_POINT_GROUP = "xhgp.predictors"
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")  # matched in full (fullmatch)
PROBABILITY_TOLERANCE = 1e-3
MAX_MODES = 25  # the devkit's metrics refuse a prediction with more
PREDICT_TIMEOUT_S = 600.0  # one predict call of a user's predictor
TIMEOUT_VARIABLE = "XHGP_PREDICTOR_TIMEOUT_S"
MAX_IDENTITY = 256  # characters: a digest or a version, stored with every study row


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
    if spec == TRUE_FUTURE_SPEC:
        return CheckedPredictor(TrueFuturePredictor(), spec)
    if spec.startswith("physics:"):
        which = spec.split(":", 1)[1]
        if which not in PHYSICS_KINDS:
            raise PredictorError(
                f"--predictor {spec}: no such physics baseline; choose "
                f"{' or '.join('physics:' + k for k in PHYSICS_KINDS)}"
            )
        return CheckedPredictor(PhysicsPredictor(which), spec)
    if path_exists(Path(spec)) or spec in shipped_checkpoints() or spec.endswith((".pt", ".pth")):
        return CheckedPredictor(checkpoint_predictor(spec, samples, batch_size), spec)
    if ":" in spec:
        module_name, _, attr = spec.rpartition(":")
        try:
            with _user_code():
                module = _import(module_name)
        except (
            Exception,
            SystemExit,
        ) as exc:  # a user's module: ImportError, or whatever it raises on import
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
        f"physics:oracle, {TRUE_FUTURE_SPEC}, module:callable or an entry point of the group {ENTRY_POINT_GROUP}"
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
        with _user_code():
            predictor = factory()
    except (Exception, SystemExit) as exc:  # a user's constructor: whatever it raises, say so in one line
        raise PredictorError(f"--predictor {spec}: making the predictor raised {_described(exc)}") from None
    try:
        missing = [a for a in ("name", "capabilities", "identity", "predict") if not hasattr(predictor, a)]
    except (Exception, SystemExit) as exc:  # hasattr runs a property: whatever it raises
        raise PredictorError(f"--predictor {spec}: reading its attributes raised {_described(exc)}") from None
    if missing:
        raise PredictorError(
            f"--predictor {spec}: the object it made lacks {', '.join(missing)} "
            "(docs/predictors.md: the Predictor protocol)"
        )
    if not isinstance(predictor.name, str) or not NAME_PATTERN.fullmatch(predictor.name):
        raise PredictorError(
            f"--predictor {spec}: name {predictor.name!r} must be 1-64 letters, digits, '.', '-' "
            "or '_' (it names report folders and golden files)"
        )
    try:
        with _user_code():
            capabilities = frozenset(Capability(c) for c in predictor.capabilities)
    except ValueError as exc:
        raise PredictorError(
            f"--predictor {spec}: {exc}; capabilities are {', '.join(c.value for c in Capability)}"
        ) from None
    except (Exception, SystemExit) as exc:
        raise PredictorError(f"--predictor {spec}: its capabilities raised {_described(exc)}") from None
    try:
        with _user_code():
            identity = predictor.identity
            str(identity)
    except (Exception, SystemExit) as exc:
        raise PredictorError(f"--predictor {spec}: its identity raised {_described(exc)}") from None
    if not isinstance(identity, str) or not identity.strip() or len(identity) > MAX_IDENTITY:
        raise PredictorError(
            f"--predictor {spec}: identity {repr(identity)[:40]} must be a "
            f"non-empty string of at most {MAX_IDENTITY} characters that changes whenever its predictions "
            "may (a digest, a version): a study keys its stored rows by it"
        )
    if Capability.EXPLANATIONS in capabilities and not isinstance(predictor, XHGPPredictor):
        raise PredictorError(f"--predictor {spec}: only an XHGP model can be explained; drop 'explanations'")
    if Capability.TRUE_FUTURE in capabilities and not isinstance(predictor, TrueFuturePredictor):
        raise PredictorError(
            f"--predictor {spec}: only `{TRUE_FUTURE_SPEC}` is the true future; drop 'true_future'"
        )
    return predictor


def _described(exc: BaseException) -> str:
    """`Type: message` of what a user's code raised (SystemExit says its exit status)."""
    if isinstance(exc, SystemExit):
        return f"SystemExit({exc.code!r}): a predictor must raise an exception, not exit"
    return f"{type(exc).__name__}: {exc}"


@contextmanager
def _user_code() -> Iterator[None]:
    """Run a user's code with its prints on stderr: stdout carries reports (`--format json`)."""
    with redirect_stdout(sys.stderr):
        yield


@contextmanager
def _time_limit(seconds: float, what: str) -> Iterator[None]:
    """A PredictorError when the block runs longer than `seconds` (on the main thread; elsewhere no limit)."""
    if seconds <= 0 or threading.current_thread() is not threading.main_thread():
        yield
        return

    def expired(signum: int, frame: object) -> None:
        raise PredictorError(
            f"{what} did not return within {seconds:g} s; set {TIMEOUT_VARIABLE} to allow longer"
        )

    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def predict_timeout_s() -> float:
    """The time limit of one predict call of a user's predictor (s; 0 = none)."""
    raw = os.environ.get(TIMEOUT_VARIABLE, "")
    try:
        value = float(raw) if raw else PREDICT_TIMEOUT_S
    except ValueError:
        raise UserError(f"{TIMEOUT_VARIABLE}={raw!r}: give a number of seconds (0: no limit)") from None
    if not value >= 0:
        raise UserError(f"{TIMEOUT_VARIABLE}={raw!r}: give a number of seconds >= 0 (0: no limit)")
    return value


def _read_only(value: object) -> object:
    """A deep copy of `value` whose numpy arrays are read-only: a user's predictor cannot change its inputs
    for the predictors after it."""
    copied = copy.deepcopy(value)
    seen: set[int] = set()

    def freeze(x: object) -> None:
        if id(x) in seen:
            return
        seen.add(id(x))
        if isinstance(x, np.ndarray):
            x.flags.writeable = False
        elif dataclasses.is_dataclass(x) and not isinstance(x, type):
            for f in dataclasses.fields(x):
                freeze(getattr(x, f.name))
        elif isinstance(x, (list, tuple)):
            for item in x:
                freeze(item)
        elif isinstance(x, dict):
            for item in x.values():
                freeze(item)

    freeze(copied)
    return copied


class CheckedPredictor:
    """A predictor whose every prediction is checked (shapes, dtypes, finite values, a distribution, the
    token); a user's one gets read-only copies of its inputs, a time limit and its prints on stderr."""

    def __init__(self, inner: Predictor, spec: str) -> None:
        self.inner = inner
        self.spec = spec
        self.name = inner.name
        self.kind = getattr(inner, "kind", "user")
        self.identity = str(inner.identity)
        self.capabilities = frozenset(Capability(c) for c in inner.capabilities)
        self.trusted = isinstance(inner, (XHGPPredictor, PhysicsPredictor))

    @property
    def samples_per_prediction(self) -> int | None:
        return getattr(self.inner, "samples_per_prediction", None)

    def predict(self, inputs: Sequence[InferenceInput], seed: int) -> list[Prediction]:
        out = self._predict_trusted(inputs, seed) if self.trusted else self._predict_user(inputs, seed)
        if len(out) != len(inputs):
            raise PredictorError(
                f"predictor {self.name} ({self.spec}): {len(out)} predictions for {len(inputs)} inputs"
            )
        for item, p in zip(inputs, out, strict=True):
            self._check(item, p)
        return out

    def _predict_trusted(self, inputs: Sequence[InferenceInput], seed: int) -> list:
        """The lab's own predictors (XHGP, physics): what they raise beyond a UserError is a PredictorError."""
        try:
            return list(self.inner.predict(inputs, seed))
        except UserError:
            raise
        except Exception as exc:
            raise PredictorError(
                f"predictor {self.name} ({self.spec}) raised {type(exc).__name__}: {exc}"
            ) from None

    def _predict_user(self, inputs: Sequence[InferenceInput], seed: int) -> list:
        """A user's predictions, its failures (SystemExit included) one PredictorError; Ctrl-C passes."""
        what = f"predictor {self.name} ({self.spec})"
        given = _read_only(list(inputs))
        try:
            with _user_code(), _time_limit(predict_timeout_s(), what):
                out = self.inner.predict(given, seed)
                return list(out) if out is not None else []  # a generator runs here, inside the limits
        except UserError:
            raise
        except (Exception, SystemExit) as exc:
            raise PredictorError(f"{what} raised {_described(exc)}") from None

    def _check(self, item: InferenceInput, p: Prediction) -> None:
        where = f"predictor {self.name} ({self.spec}), sample {item.scene.token}"
        if not isinstance(p, Prediction):
            raise PredictorError(
                f"{where}: returned {type(p).__name__}, not a Prediction "
                "(make one with Prediction.of_modes; docs/predictors.md)"
            )
        try:
            modes, probs = np.asarray(p.modes), np.asarray(p.probabilities)
            modes_global = np.asarray(p.modes_global)
        except (Exception, SystemExit) as exc:
            raise PredictorError(f"{where}: its modes cannot be read as arrays ({_described(exc)})") from None
        for label, array in (("modes", modes), ("modes_global", modes_global), ("probabilities", probs)):
            if not (np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)):
                raise PredictorError(
                    f"{where}: {label} have dtype {array.dtype}; expected real numbers (float32 or float64)"
                )
        if modes.ndim != 3 or modes.shape[0] < 1 or modes.shape[1:] != (FUTURE_FRAMES, 2):
            raise PredictorError(
                f"{where}: modes have shape {list(modes.shape)}; expected [K, {FUTURE_FRAMES}, 2] "
                "(K >= 1 modes, 6 s at 2 Hz, metres in the agent frame)"
            )
        if modes.shape[0] > MAX_MODES:
            raise PredictorError(
                f"{where}: {modes.shape[0]} modes; the devkit's metrics take at most {MAX_MODES}"
            )
        if modes_global.shape != modes.shape:
            raise PredictorError(
                f"{where}: modes_global has shape {list(modes_global.shape)}, modes {list(modes.shape)}"
            )
        if probs.shape != (modes.shape[0],):
            raise PredictorError(f"{where}: {probs.size} probabilities for {modes.shape[0]} modes")
        if not (np.isfinite(modes).all() and np.isfinite(modes_global).all()):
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
