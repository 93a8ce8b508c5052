"""The median and the trimmed mean of a devkit metric: what they compute, and that the devkit's own
`compute_metrics` reports them beside its mean when `xhgp eval` asks for them."""

from __future__ import annotations

import numpy as np
import pytest
from nuscenes.eval.prediction.compute_metrics import compute_metrics
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from nuscenes.prediction import PredictHelper
from nuscenes.prediction.models.physics import ConstantVelocityHeading

from xhgp.metrics.measures import BY_NAME, ROBUST_METRICS
from xhgp.metrics.offroad import light_prediction_config
from xhgp.metrics.robust_aggregators import ROBUST_AGGREGATORS, RowMeanWithoutWorst, RowMedian


def test_the_median_and_the_trimmed_mean_of_each_column():
    errors = np.array([[1.0, 10.0], [2.0, 20.0], [3.0, 30.0], [100.0, 0.0]])
    assert RowMedian()(errors) == [2.5, 15.0]
    assert RowMeanWithoutWorst(0.25)(errors) == [2.0, 10.0]  # each column drops its own largest value
    assert RowMeanWithoutWorst(0.0)(errors) == errors.mean(0).tolist()
    assert RowMeanWithoutWorst(0.01)(errors[:1]) == [1.0, 10.0]  # one sample: nothing left to drop
    hundred = np.arange(1.0, 101.0)[:, None]
    assert RowMeanWithoutWorst(0.01)(hundred) == [50.0]  # 1..99
    assert RowMeanWithoutWorst(0.015)(hundred) == [49.5]  # ceil: two dropped, 1..98
    with pytest.raises(ValueError, match="fraction"):
        RowMeanWithoutWorst(1.0)


def test_each_robust_measure_names_an_aggregator_the_evaluation_has():
    assert set(ROBUST_METRICS) == {"minADE_5_median", "minADE_5_trimmed"}
    for name in ROBUST_METRICS:
        assert BY_NAME[name].aggregator in ROBUST_AGGREGATORS


def test_the_devkit_reports_them_beside_its_mean(demo_root, demo_nusc):
    helper = PredictHelper(demo_nusc)
    tokens = get_prediction_challenge_split("mini_val", dataroot=str(demo_root))[::4]
    predictions = [ConstantVelocityHeading(6, helper)(t).serialize() for t in tokens]
    config = light_prediction_config(helper, displacement_aggregators=list(ROBUST_AGGREGATORS.values()))
    found = compute_metrics(predictions, helper, config)
    plain = compute_metrics(predictions, helper, light_prediction_config(helper))
    assert set(found["MinADEK"]) == {"RowMean", "RowMedian", "RowMeanWithoutWorst0.01"}
    assert set(found["MissRateTopK_2"]) == {"RowMean"}  # a rate has no tail to trim
    assert found["MinADEK"]["RowMean"] == plain["MinADEK"]["RowMean"]
    per_sample = np.array(
        [
            config.metrics[1](helper.get_future_for_agent(*t.split("_"), 6, False), p)
            for t, p in zip(tokens, map(_deserialize, predictions), strict=True)
        ]
    )
    np.testing.assert_allclose(
        found["MinADEK"]["RowMedian"], np.median(per_sample.reshape(len(tokens), -1), 0)
    )
    assert found["MinADEK"]["RowMeanWithoutWorst0.01"][1] < found["MinADEK"]["RowMean"][1]


def _deserialize(serialized):
    from nuscenes.eval.prediction.data_classes import Prediction

    return Prediction.deserialize(serialized)
