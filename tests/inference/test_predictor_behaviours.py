"""A user's predictor cannot change what another predictor sees, print into the report channel, run for
ever, or escape as a traceback, whatever it does."""

from __future__ import annotations

import os
import textwrap

import numpy as np
import pytest

from tests.scene_builders import agent, scene, straight_road
from xhgp.errors import UserError
from xhgp.inference import InferenceInput
from xhgp.inference.predictor_spec import TIMEOUT_VARIABLE, PredictorError, load_predictor

BEHAVIOURS = textwrap.dedent("""
    import sys
    import time
    import numpy as np
    from xhgp.inference import Prediction

    def straight(scene, seed, k=1):
        m = np.zeros((k, 12, 2))
        m[..., 1] = np.arange(1, 13)
        return Prediction.of_modes(scene.token, seed, m, scene.to_global(m), np.full(k, 1.0 / k))

    class Base:
        capabilities = frozenset()
        identity = "test"
        name = "base"
        def predict(self, inputs, seed):
            return [straight(i.scene, seed) for i in inputs]

    class Mutator(Base):
        name = "mutator"
        def predict(self, inputs, seed):
            for i in inputs:
                i.scene.focal.future[:] += 100.0
            return super().predict(inputs, seed)

    class Printer(Base):
        name = "printer"
        def predict(self, inputs, seed):
            print("hello from the predictor")
            return super().predict(inputs, seed)

    class ObjectModes(Base):
        name = "object-modes"
        def predict(self, inputs, seed):
            out = super().predict(inputs, seed)
            for p in out:
                object.__setattr__(p, "modes", p.modes.astype(object))
            return out

    class ComplexModes(Base):
        name = "complex-modes"
        def predict(self, inputs, seed):
            out = super().predict(inputs, seed)
            for p in out:
                object.__setattr__(p, "modes", p.modes + 1j)
            return out

    class TooManyModes(Base):
        name = "too-many"
        def predict(self, inputs, seed):
            return [straight(i.scene, seed, k=26) for i in inputs]

    class RaisingGenerator(Base):
        name = "raising-generator"
        def predict(self, inputs, seed):
            yield straight(inputs[0].scene, seed)
            raise RuntimeError("half way")

    class Exits(Base):
        name = "exits"
        def predict(self, inputs, seed):
            sys.exit(3)

    class ExitsWhenMade(Base):
        name = "exits-made"
        def __init__(self):
            raise SystemExit(7)

    class BadCapabilities(Base):
        name = "bad-capabilities"
        @property
        def capabilities(self):
            raise RuntimeError("no capabilities")

    class BadIdentity(Base):
        name = "bad-identity"
        class _Identity:
            def __str__(self):
                raise RuntimeError("no identity")
        identity = _Identity()

    class Sleeper(Base):
        name = "sleeper"
        def predict(self, inputs, seed):
            time.sleep(30)
            return super().predict(inputs, seed)

    class TrailingNewline(Base):
        name = "x\\n"

    class NoIdentity(Base):
        name = "no-identity"
        identity = None
""")


@pytest.fixture
def behaviours(tmp_path, monkeypatch):
    (tmp_path / "behaviours.py").write_text(BEHAVIOURS)
    (tmp_path / "exits_on_import.py").write_text("raise SystemExit(9)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


@pytest.fixture
def inputs():
    return [InferenceInput(scene(straight_road().lanes, [agent("other", 0.0, 20.0)]))]


def test_a_predictor_that_changes_its_inputs_changes_nothing_another_sees(behaviours, inputs):
    before = inputs[0].scene.focal.future.copy()
    with pytest.raises(PredictorError, match=r"predictor mutator .* raised ValueError: .*read-only"):
        load_predictor("behaviours:Mutator").predict(inputs, seed=0)
    np.testing.assert_array_equal(inputs[0].scene.focal.future, before)
    (cv,) = load_predictor("physics:cv").predict(inputs, seed=0)
    assert np.isfinite(cv.modes).all()


def test_what_a_predictor_prints_goes_to_stderr(behaviours, inputs, capsys):
    load_predictor("behaviours:Printer").predict(inputs, seed=0)
    captured = capsys.readouterr()
    assert captured.out == "" and "hello from the predictor" in captured.err


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("behaviours:ObjectModes", "modes have dtype object; expected real numbers"),
        ("behaviours:ComplexModes", "modes have dtype complex64; expected real numbers"),
        ("behaviours:TooManyModes", "26 modes; the devkit's metrics take at most 25"),
        ("behaviours:RaisingGenerator", "raised RuntimeError: half way"),
        ("behaviours:Exits", r"raised SystemExit\(3\): a predictor must raise an exception, not exit"),
    ],
)
def test_a_prediction_the_lab_cannot_use_is_one_error_naming_the_predictor(behaviours, inputs, spec, message):
    with pytest.raises(PredictorError, match=message):
        load_predictor(spec).predict(inputs, seed=0)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("behaviours:ExitsWhenMade", r"making the predictor raised SystemExit\(7\)"),
        ("exits_on_import:Model", r"cannot import 'exits_on_import' \(SystemExit: 9\)"),
        ("behaviours:BadCapabilities", "raised RuntimeError: no capabilities"),
        ("behaviours:BadIdentity", "its identity raised RuntimeError: no identity"),
        ("behaviours:TrailingNewline", r"name 'x\\n' must be 1-64 letters"),
        (
            "behaviours:NoIdentity",
            "identity None must be a non-empty string .* a study keys its stored rows by it",
        ),
    ],
)
def test_a_predictor_that_cannot_be_made_is_one_error(behaviours, spec, message):
    with pytest.raises(PredictorError, match=message):
        load_predictor(spec)


def test_a_predictor_that_runs_too_long_is_stopped_with_a_clear_error(behaviours, inputs, monkeypatch):
    monkeypatch.setenv(TIMEOUT_VARIABLE, "0.5")
    with pytest.raises(PredictorError, match=rf"did not return within 0.5 s; set {TIMEOUT_VARIABLE}"):
        load_predictor("behaviours:Sleeper").predict(inputs, seed=0)
    monkeypatch.setenv(TIMEOUT_VARIABLE, "soon")
    with pytest.raises(UserError, match="give a number of seconds"):
        load_predictor("behaviours:Sleeper").predict(inputs, seed=0)


def test_a_spec_naming_a_pipe_a_folder_or_a_device_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "model.pt"
    os.mkfifo(fifo)
    with pytest.raises(UserError, match="not a regular file"):
        load_predictor(str(fifo))
    with pytest.raises(UserError, match="is a folder"):
        load_predictor(str(tmp_path))
    with pytest.raises(UserError, match="not a regular file"):
        load_predictor("/dev/zero")
    with pytest.raises(UserError, match="File name too long"):
        load_predictor("x" * 300 + ".pt")


def test_seeded_predictor_fuzzing_finds_no_escape(tmp_path, inputs):
    from tests.inference.predictor_fuzzing import (
        PredictorFuzzStats,
        check_predictor_case,
        make_predictor_cases,
    )

    stats = PredictorFuzzStats()
    for case in make_predictor_cases(120, seed=0):
        check_predictor_case(case, tmp_path, inputs, stats)
    assert stats.cases == 120 and stats.predicted > 0 and stats.refused > 0
    assert stats.escaped == [], stats.escaped[:5]
