"""`xhgp eval`: the nuScenes prediction metrics of a checkpoint, by nuscenes-devkit's own `compute_metrics`.

Predictions go to global coordinates (the devkit's ground truth is global), are scored with the devkit's
`predict_2020_icra` metrics (minADE_k, minFDE_k, MissRateTopK_2, OffRoadRate through the memory-light
`LightOffRoadRate`), with the median and the trimmed mean of minADE_5 beside its mean (the devkit's
per-sample values, `xhgp.metrics.robust_aggregators`), next to the devkit's `ConstantVelocityHeading` and
`PhysicsOracle` baselines on the same tokens in the same run. `--submission` writes the serialised devkit `Prediction`s (the challenge format).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from nuscenes.eval.prediction.compute_metrics import compute_metrics
from nuscenes.eval.prediction.data_classes import Prediction
from nuscenes.prediction import PredictHelper
from nuscenes.prediction.models.physics import ConstantVelocityHeading, PhysicsOracle

from xhgp.data.cache import load_scenes
from xhgp.inference import predict_samples
from xhgp.metrics.false_stops import MOVING_MPS, STOPPED_MPS, FalseStops, false_stops, stopping_calibration
from xhgp.metrics.measures import (
    ACCURACY_METRICS,
    BY_NAME,
    FALSE_STOP_METRICS,
    ROBUST_METRICS,
    STOPPING_METRICS,
    devkit_aggregates,
)
from xhgp.metrics.offroad import light_prediction_config
from xhgp.metrics.robust_aggregators import ROBUST_AGGREGATORS
from xhgp.model.xhgp import XHGP

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from nuscenes import NuScenes

    from xhgp.data.scene import Scene

COLUMNS = ACCURACY_METRICS
ROBUST_COLUMNS = ROBUST_METRICS
FALSE_STOP_COLUMNS = FALSE_STOP_METRICS
STOPPING_COLUMNS = STOPPING_METRICS


def _table_row(metrics: dict) -> dict[str, float]:
    """The table's columns and the robust figures from the devkit's `compute_metrics` output (each measure's
    metric, by its aggregator: `xhgp.metrics.measures`)."""
    return devkit_aggregates(metrics, COLUMNS + ROBUST_COLUMNS)


def model_predictions(
    model: XHGP,
    scenes: Sequence[Scene],
    seed: int = 0,
    samples: int | None = None,
    batch_size: int = 32,
    progress: bool = True,
) -> tuple[list[Prediction], float]:
    """Devkit Predictions in global coordinates for `scenes`, and the mean BC loss (the one inference path:
    each sample's random stream comes from (seed, its token), so the batch size changes no number)."""
    ours = predict_samples(model, scenes, seed, samples, batch_size, progress=progress)
    preds = [
        Prediction(s.instance_token, s.sample_token, p.modes_global, p.probabilities)
        for s, p in zip(scenes, ours, strict=True)
    ]
    return preds, float(np.mean([p.bc_loss for p in ours])) if ours else 0.0


def evaluate(
    model: XHGP,
    nusc: NuScenes,
    split: str,
    limit: int | None = None,
    seed: int = 0,
    samples: int | None = None,
    submission: Path | None = None,
    progress: bool = True,
) -> dict:
    """{'model': row, 'ConstantVelocityHeading': row, 'PhysicsOracle': row, 'tokens': n} on `split`."""
    scenes = load_scenes(nusc, split, limit=limit, progress=progress)
    helper = PredictHelper(nusc)
    robust = [ROBUST_AGGREGATORS[BY_NAME[name].aggregator] for name in ROBUST_COLUMNS]
    config = light_prediction_config(helper, displacement_aggregators=robust)
    preds, bc = model_predictions(model, scenes, seed, samples, progress=progress)
    table = {
        "tokens": len(scenes),
        "model": {**_table_row(compute_metrics([p.serialize() for p in preds], helper, config)), "BC": bc},
    }
    tokens = [s.token for s in scenes]
    futures = np.stack([s.to_global(s.focal.future) for s in scenes]) if scenes else np.zeros((0, 12, 2))
    table["model"].update(_false_stop_row(preds, futures))
    for baseline in (ConstantVelocityHeading(6, helper), PhysicsOracle(6, helper)):
        theirs = [baseline(t) for t in tokens]
        table[type(baseline).__name__] = {
            **_table_row(compute_metrics([p.serialize() for p in theirs], helper, config)),
            **_false_stop_row(theirs, futures),
        }
    if submission is not None:
        submission.parent.mkdir(parents=True, exist_ok=True)
        submission.write_text(json.dumps([p.serialize() for p in preds]))
    return table


def _false_stop_row(preds: list[Prediction], futures: np.ndarray) -> dict[str, float]:
    """The false-stop and stopping-calibration figures (`xhgp.metrics.false_stops`) of devkit Predictions
    against global futures."""
    modes, probabilities = [p.prediction for p in preds], [p.probabilities for p in preds]
    found: FalseStops = false_stops(modes, probabilities, futures)
    calibration = stopping_calibration(modes, probabilities, futures)
    return {
        "moving_samples": found.samples,
        **{c: getattr(found, c) for c in FALSE_STOP_COLUMNS},
        **{c: getattr(calibration, c) for c in STOPPING_COLUMNS},
    }


METHODS = ("model", "ConstantVelocityHeading", "PhysicsOracle")  # a table's rows, in order


def _method_rows(
    table: dict, columns: tuple[str, ...], tail: Callable[[dict], str] = lambda row: ""
) -> list[str]:
    """One Markdown row per method of `table`: its `columns` to 3 decimals, then `tail(row)`."""
    return [
        f"| {'XHGP' if name == 'model' else name} | "
        + " | ".join(f"{table[name][c]:.3f}" for c in columns)
        + f" |{tail(table[name])}"
        for name in METHODS
    ]


def table_markdown(table: dict) -> str:
    """`xhgp eval`'s tables: accuracy, false stops on moving cars, stopping on every sample."""
    lines = [
        f"| method ({table['tokens']} samples) | " + " | ".join(COLUMNS) + " | BC |",
        "|---|" + "---|" * (len(COLUMNS) + 1),
        *_method_rows(table, COLUMNS, lambda row: f" {row['BC']:.2f} |" if "BC" in row else " - |"),
        "",
        "minADE_5 over the samples, by the bulk and without the tail (a few flipped routes move the mean):",
        "",
        "| method | mean | median | mean without the worst 1 % |",
        "|---|---|---|---|",
        *_method_rows(table, ("minADE_5", *ROBUST_COLUMNS)),
        "",
        f"False stops, on the {table['model']['moving_samples']} samples whose recorded car drives faster than "
        f"{MOVING_MPS:g} m/s at 6 s:",
        "",
        f"| method | probability on modes slower than {STOPPED_MPS:g} m/s at 6 s | most likely mode stops | "
        "its speed at 6 s - recorded (m/s) |",
        "|---|---|---|---|",
        *_method_rows(table, FALSE_STOP_COLUMNS),
        "",
        f"Stopping, on all {table['tokens']} samples (a model that slows everywhere predicts more than is "
        "recorded):",
        "",
        f"| method | probability on modes slower than {STOPPED_MPS:g} m/s at 6 s | recorded share slower | "
        "Brier score |",
        "|---|---|---|---|",
        *_method_rows(table, STOPPING_COLUMNS),
    ]
    return "\n".join(lines) + "\n"
