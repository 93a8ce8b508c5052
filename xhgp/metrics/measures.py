"""The lab's one table of measures: every figure a report, a study, an evaluation or a training log gives, by
its one spelling.

Each `Measure` says its unit, what it needs from a predictor (`modes`: trajectories and probabilities, any
predictor; `traversals`: the lane-graph policy's sampled traversals, XHGP), whether it compares two
predictions (a factual and its counterfactual) or scores one, whether it reads the true future, how it is
computed, and - for the devkit's metrics - where nuscenes-devkit's `compute_metrics` row holds it. The name
is the key in every report, table, study store and log (`val_` + name in a training log); the spellings the
lab used before are refused in files with a "did you mean" (`one_spelling`).

Readers: `xhgp.metrics.accuracy` (one prediction against a future), `xhgp.training.evaluate` (`xhgp eval`),
`xhgp.training.train` (validation and the log), `dsl.study_file` (a study's aggregates), the study schema's
enums (tests/metrics/test_measures.py holds them equal), the runner's truth metrics and the faithfulness
tables.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

MODES, TRAVERSALS = "modes", "traversals"


@dataclass(frozen=True)
class Measure:
    """One measure. `devkit`: (metric of the devkit's prediction config, index in its per-sample row) for the
    ones nuscenes-devkit computes, over the samples by `aggregator` (the devkit's `RowMean`, or
    `xhgp.metrics.robust_aggregators`); `reported`: in `xhgp eval`'s table and the default accuracy set;
    `study`: aggregated by a study (`aggregates:`); `old_spellings`: names files used before, answered with
    this one."""

    name: str
    unit: str
    needs: str
    compares: bool
    reads_truth: bool
    how: str
    devkit: tuple[str, int] | None = None
    aggregator: str = "RowMean"
    reported: bool = False
    study: bool = False
    old_spellings: tuple[str, ...] = ()


def _displacement(kind: str, k: int, reported: bool, study: bool) -> Measure:
    devkit_metric, unit, how = {
        "minADE": (
            "MinADEK",
            "m",
            f"the smallest mean distance to the true future over the {k} most probable modes",
        ),
        "minFDE": (
            "MinFDEK",
            "m",
            f"the smallest final-point distance to the true future over the {k} most probable modes",
        ),
        "MissRate": (
            "MissRateTopK_2",
            "fraction",
            f"the share of samples whose {k} most probable modes all leave the true future by 2 m or more",
        ),
    }[kind]
    index = {1: 0, 5: 1, 10: 2}[k]
    old = {"minADE": "min_ade", "minFDE": "min_fde", "MissRate": "miss_rate"}[kind]
    return Measure(
        f"{kind}_{k}",
        unit,
        MODES,
        compares=False,
        reads_truth=True,
        how=how,
        devkit=(devkit_metric, index),
        reported=reported,
        study=study,
        old_spellings=(f"{old}_{k}", f"val_{old}_{k}"),
    )


def _robust_min_ade_5(suffix: str, aggregator: str, how: str) -> Measure:
    """minADE_5 over the samples by another aggregator than the mean (`xhgp.metrics.robust_aggregators`)."""
    return Measure(f"minADE_5_{suffix}", "m", MODES, False, True, how, ("MinADEK", 1), aggregator)


MEASURES: tuple[Measure, ...] = (
    _displacement("minADE", 1, False, False),
    _displacement("minADE", 5, True, True),
    _displacement("minADE", 10, True, True),
    _displacement("MissRate", 1, False, False),
    _displacement("MissRate", 5, True, True),
    _displacement("MissRate", 10, True, True),
    _displacement("minFDE", 1, True, True),
    _displacement("minFDE", 5, False, False),
    _displacement("minFDE", 10, False, False),
    _robust_min_ade_5(
        "median", "RowMedian", "the median over the samples of minADE_5 (whatever the tail does)"
    ),
    _robust_min_ade_5(
        "trimmed",
        "RowMeanWithoutWorst0.01",
        "the mean minADE_5 without the worst 1 % of the samples (a few flipped routes do not move it)",
    ),
    Measure(
        "OffRoadRate",
        "fraction",
        MODES,
        compares=False,
        reads_truth=False,
        how="the share of mode points off the drivable area (the devkit's OffRoadRate, rasterised lightly)",
        devkit=("OffRoadRate", 0),
        reported=True,
        study=True,
        old_spellings=("off_road_rate", "offroad_rate"),
    ),
    Measure(
        "bc_loss",
        "nats",
        TRAVERSALS,
        compares=False,
        reads_truth=True,
        how="-log-likelihood of the recorded traversal (edges and goal) under the policy",
        study=True,
        old_spellings=("bc", "val_bc", "BC"),
    ),
    Measure(
        "mean_speed_3s",
        "m/s",
        MODES,
        compares=False,
        reads_truth=False,
        how="the probability-weighted speed of the modes at 3 s",
        study=True,
    ),
    Measure(
        "mean_speed_6s",
        "m/s",
        MODES,
        compares=False,
        reads_truth=False,
        how="the probability-weighted speed of the modes at 6 s",
        study=True,
        old_spellings=("mean_speed",),
    ),
    Measure(
        "route_change",
        "fraction",
        TRAVERSALS,
        compares=True,
        reads_truth=False,
        how="the total-variation distance between the two predictions' route distributions",
        study=True,
    ),
    Measure(
        "end_lane_change",
        "fraction",
        TRAVERSALS,
        compares=True,
        reads_truth=False,
        how="the total-variation distance between the two predictions' distributions of end lanes",
        study=True,
    ),
    Measure(
        "mass_moved",
        "fraction",
        MODES,
        compares=True,
        reads_truth=False,
        how="the probability moved between the modes, matched one to one (Hungarian assignment on ADE)",
        study=True,
    ),
    Measure(
        "stop",
        "fraction",
        MODES,
        compares=False,
        reads_truth=False,
        how="the probability of the modes classified as stopping",
        study=True,
    ),
    Measure(
        "stop_probability",
        "fraction",
        MODES,
        compares=False,
        reads_truth=True,
        how="on samples whose true car drives faster than 5 m/s at 6 s, the probability of modes slower than 1 m/s",
    ),
    Measure(
        "top_mode_stops",
        "fraction",
        MODES,
        compares=False,
        reads_truth=True,
        how="on those samples, the share whose most likely mode is slower than 1 m/s at 6 s",
    ),
    Measure(
        "top_speed_error",
        "m/s",
        MODES,
        compares=False,
        reads_truth=True,
        how="on those samples, the most likely mode's speed at 6 s minus the true speed (negative: too slow)",
    ),
    Measure(
        "stopping_predicted",
        "fraction",
        MODES,
        compares=False,
        reads_truth=False,
        how="on every sample, the probability of the modes slower than 1 m/s at 6 s",
    ),
    Measure(
        "stopping_recorded",
        "fraction",
        MODES,
        compares=False,
        reads_truth=True,
        how="the share of samples whose true car is slower than 1 m/s at 6 s",
    ),
    Measure(
        "stopping_brier",
        "fraction",
        MODES,
        compares=False,
        reads_truth=True,
        how="the mean squared difference of the probability on stopping and the true car's stop (1 or 0)",
    ),
)

BY_NAME: dict[str, Measure] = {m.name: m for m in MEASURES}
DEVKIT = tuple(m for m in MEASURES if m.devkit is not None and m.aggregator == "RowMean")  # per sample too
ROBUST_METRICS = tuple(m.name for m in MEASURES if m.devkit is not None and m.aggregator != "RowMean")
ACCURACY_METRICS = tuple(m.name for m in MEASURES if m.reported)  # xhgp eval's table, in order
TRUTH_METRICS = tuple(m.name for m in MEASURES if m.reported and m.reads_truth)  # scored against a truth
STUDY_METRICS = tuple(m.name for m in MEASURES if m.study)  # a study's aggregates, in order
FALSE_STOP_METRICS = ("stop_probability", "top_mode_stops", "top_speed_error")  # xhgp.metrics.false_stops
STOPPING_METRICS = ("stopping_predicted", "stopping_recorded", "stopping_brier")  # ... StoppingCalibration
OLD_SPELLINGS: dict[str, str] = {old: m.name for m in MEASURES for old in m.old_spellings}


def measure(name: str) -> Measure:
    """The measure `name` (its one spelling); a KeyError naming the measure meant by an old spelling."""
    if name in BY_NAME:
        return BY_NAME[name]
    meant = one_spelling(name, tuple(BY_NAME))
    raise KeyError(f"no measure {name!r}" + (f"; did you mean {meant!r}?" if meant else ""))


def one_spelling(text: str, allowed: tuple[str, ...]) -> str | None:
    """The measure among `allowed` that `text` names in an old spelling (`val_min_ade_5`, `bc`), else None."""
    meant = OLD_SPELLINGS.get(text) or OLD_SPELLINGS.get(text.lower())
    return meant if meant in allowed else None


def devkit_values(rows: dict[str, object], names: tuple[str, ...]) -> dict[str, float]:
    """{name: value} of devkit measures from the devkit's {metric name: row} (one sample's row, or a
    `RowMean`), for `names` in order."""
    return {name: _devkit_value(rows[BY_NAME[name].devkit[0]], name) for name in names}


def devkit_aggregates(metrics: dict[str, dict], names: tuple[str, ...]) -> dict[str, float]:
    """{name: value} of devkit measures from `compute_metrics`' {metric name: {aggregator name: row}}, each
    measure read through its own `aggregator`, for `names` in order."""
    return {
        name: _devkit_value(metrics[BY_NAME[name].devkit[0]][BY_NAME[name].aggregator], name)
        for name in names
    }


def _devkit_value(row: Sequence[float], name: str) -> float:
    return float(row[BY_NAME[name].devkit[1]])
