"""The re-simulation of a file's variants runs beside its predictions: the ground truths are asked for
before the predictors run and read after them. No timing: each side waits until the other has started,
which ends at once when they run side by side and only by the timeout when one runs after the other."""

from __future__ import annotations

import threading
from pathlib import Path

import runner.single.run as run_module

STOPPED_CAR = Path(__file__).resolve().parents[3] / "scenarios" / "paper" / "stopped_vehicle_ahead.yaml"
PATIENCE_S = 60.0  # only bounds a failing run


def test_ground_truths_are_simulated_while_the_predictors_run(shipped_runner, monkeypatch):
    predicting, simulating = threading.Event(), threading.Event()
    saw_the_other = []
    truths_of, predict = shipped_runner._ground_truths_by_variant, run_module.predict_factual_and_variants

    def ground_truths(ready):
        simulating.set()
        saw_the_other.append(("predictors running", predicting.wait(PATIENCE_S)))
        return truths_of(ready)

    def predictions(*args, **kwargs):
        predicting.set()
        saw_the_other.append(("re-simulation running", simulating.wait(PATIENCE_S)))
        return predict(*args, **kwargs)

    monkeypatch.setattr(shipped_runner, "_ground_truths_by_variant", ground_truths)
    monkeypatch.setattr(run_module, "predict_factual_and_variants", predictions)
    result = shipped_runner.run(STOPPED_CAR)
    assert sorted(saw_the_other) == [("predictors running", True), ("re-simulation running", True)]
    truth = result.variants[0].ground_truth.truth
    assert truth.source == "simulated" and truth.future is not None
