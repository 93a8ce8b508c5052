"""The diff on hand-made predictions: a known mode shift gives the known matching and numbers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from nuscenes.prediction import PredictHelper

from runner.diff import diff, identical, match_modes, scored, summarize
from tests import scene_builders as sb
from xhgp.inference import LayerAttention, Prediction, TypeWeights
from xhgp.metrics.accuracy import ACCURACY_METRICS, AccuracyScorer
from xhgp.metrics.prediction_measures import (
    manoeuvre,
    manoeuvre_shares,
    manoeuvres,
    mean_speed,
    mode_speeds,
    route_of,
    total_variation,
    traversal_distributions,
)

K = 3
ACCURACY = dict.fromkeys(
    ("minADE_5", "minADE_10", "MissRate_5", "MissRate_10", "minFDE_1", "OffRoadRate"), 0.0
)


def straight(speed: float, x: float = 0.0) -> np.ndarray:
    """[12, 2] a mode driving along +y at `speed` m/s, offset x metres sideways."""
    t = np.arange(1, 13) * 0.5
    return np.stack([np.full(12, x), speed * t], axis=1)


def prediction(modes, probabilities, traversals=(), token="focal_sample") -> Prediction:
    modes = np.asarray(modes, dtype=np.float32)
    attention = LayerAttention(
        {}, {"vehicle": TypeWeights(("focal",), ("self", "v2v", "p2v"), np.array([[1.0, 0, 0]]))}
    )
    return Prediction(
        token,
        0,
        modes,
        modes.astype(float),
        np.asarray(probabilities, dtype=np.float32),
        1000,
        tuple(traversals),
        (),
        {},
        {},
        (attention,),
        1.0,
    )


def test_speeds_and_manoeuvres_of_known_modes():
    modes = np.stack([straight(10.0), straight(0.0)])
    np.testing.assert_allclose(mode_speeds(modes), [[10.0] * 12, [0.0] * 12])
    np.testing.assert_allclose(mean_speed(modes, np.array([0.25, 0.75])), np.full(12, 2.5))
    assert manoeuvre(straight(10.0)) == "straight" and manoeuvre(straight(0.0)) == "stop"
    left = straight(8.0)
    left[-1] = left[-2] + [-3.0, 1.0]  # last step heads 72 deg to the left
    assert manoeuvre(left) == "left"
    left[-1] = left[-2] + [3.0, 1.0]
    assert manoeuvre(left) == "right"


def test_the_manoeuvres_of_many_modes_are_each_modes_own():
    g = np.random.default_rng(0)
    modes = np.cumsum(g.normal(0.0, 1.5, size=(40, 12, 2)), axis=1).astype(np.float32)
    modes[::5] *= 0.01  # stopped
    kinds = manoeuvres(modes)
    assert kinds == [manoeuvre(m) for m in modes] and set(kinds) == {"straight", "left", "right", "stop"}
    p = g.dirichlet(np.ones(40)).astype(np.float32)
    shares = manoeuvre_shares(modes, p)
    for kind in shares:
        assert shares[kind] == sum(float(q) for q, k in zip(p, kinds, strict=True) if k == kind)


def test_a_shifted_mode_is_matched_to_its_factual_mode_with_the_known_numbers():
    scene = sb.straight_road()
    factual = prediction([straight(10), straight(5), straight(0)], [0.5, 0.3, 0.2])
    # the counterfactual lists the same modes in another order, the 10 m/s one shifted 1 m sideways,
    # and moves 0.2 of probability from it to the stopped mode
    cf = prediction([straight(0), straight(10, x=1.0), straight(5)], [0.4, 0.3, 0.3])
    f, c = summarize(scene, factual, ACCURACY), summarize(scene, cf, ACCURACY)
    pairs = match_modes(f, c)
    assert [(p.factual, p.counterfactual) for p in pairs] == [(0, 1), (1, 2), (2, 0)]
    np.testing.assert_allclose([p.ade for p in pairs], [1.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose([p.fde for p in pairs], [1.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose([p.probability_change for p in pairs], [-0.2, 0.0, 0.2], atol=1e-6)
    d = diff(f, c, identical(factual, cf))
    assert abs(d.mass_moved - 0.2) < 1e-6
    # mean speed 0.5 x 10 + 0.3 x 5 = 6.5 -> 0.3 x 10 + 0.3 x 5 = 4.5; the shifted mode's first step also
    # covers the 1 m sideways: |(1, 5)| / 0.5 s
    expected = np.full(12, -2.0)
    expected[0] = 0.3 * np.hypot(1.0, 5.0) / 0.5 + 0.3 * 5.0 - 6.5
    np.testing.assert_allclose(d.mean_speed_change, expected, atol=1e-5)
    assert list(d.slower_modes) == [0] * 12  # every matched mode keeps its speed
    assert abs(d.manoeuvre_change["stop"] - 0.2) < 1e-6 and abs(d.manoeuvre_change["straight"] + 0.2) < 1e-6
    assert not d.identical


def test_identical_predictions_give_exactly_zero_difference():
    scene = sb.straight_road()
    p = prediction([straight(10), straight(5), straight(0)], [0.5, 0.3, 0.2], [(("a:0", "a:1", "b:0"), 1000)])
    q = prediction([straight(10), straight(5), straight(0)], [0.5, 0.3, 0.2], [(("a:0", "a:1", "b:0"), 1000)])
    d = diff(summarize(scene, p, ACCURACY), summarize(scene, q, ACCURACY), identical(p, q))
    assert d.identical and d.mass_moved == 0.0 and d.route_tv == 0.0
    assert np.all(d.mean_speed_change == 0.0) and all(v == 0.0 for v in d.accuracy_change.values())
    assert all(pair.ade == 0.0 and pair.probability_change == 0.0 for pair in d.pairs)


def test_routes_merge_pieces_of_one_lane_and_total_variation_is_known():
    assert route_of(("a:0", "a:1", "b:0", "b:1", "a:2")) == ("a", "b", "a")
    p = prediction([straight(1)] * K, [1 / 3] * K, [(("a:0", "a:1", "b:0"), 600), (("a:0", "c:0"), 400)])
    t = traversal_distributions(p)
    assert t.routes == {("a", "b"): 0.6, ("a", "c"): 0.4}
    assert t.end_lanes == {"b": 0.6, "c": 0.4}
    assert t.lane_visits == {"a": 1.0, "b": 0.6, "c": 0.4}
    assert t.node_visits["a:0"] == 1.0 and t.node_visits["a:1"] == 0.6
    assert abs(total_variation(t.routes, {("a", "b"): 0.1, ("a", "d"): 0.9}) - 0.9) < 1e-12


def test_scored_is_summarize_with_the_devkit_metrics(demo_nusc, demo_scenes):
    scene = demo_scenes[0]
    modes = np.stack([scene.focal.future, scene.focal.future + np.array([1.5, 0.0])])
    focal = scene.focal.instance_token
    attention = LayerAttention(
        {}, {"vehicle": TypeWeights((focal,), ("self", "v2v", "p2v"), np.array([[1.0, 0, 0]]))}
    )
    predicted = replace(
        prediction(modes, [0.6, 0.4], token=scene.token),
        modes_global=scene.to_global(modes),
        attention=(attention,),
    )
    scorer = AccuracyScorer(PredictHelper(demo_nusc))
    expected = summarize(scene, predicted, scorer.score(scene, predicted))
    got = scored(scene, predicted, scorer)
    assert got.accuracy == expected.accuracy and set(got.accuracy) >= {"minADE_5", "MissRate_10"}
    np.testing.assert_array_equal(got.modes, expected.modes)


def test_a_chosen_subset_of_the_accuracy_metrics_has_the_same_numbers(demo_nusc, demo_scenes):
    scene = demo_scenes[0]
    modes = np.stack([scene.focal.future + np.array([0.0, 3.0]), scene.focal.future + np.array([40.0, 0.0])])
    predicted = replace(prediction(modes, [0.6, 0.4], token=scene.token), modes_global=scene.to_global(modes))
    scorer = AccuracyScorer(PredictHelper(demo_nusc))
    shifted = scene.focal.future + np.array([0.5, 0.0])
    every = scorer.score(scene, predicted, shifted)
    assert tuple(every) == ACCURACY_METRICS
    assert every["OffRoadRate"] == 0.5  # the mode 40 m aside leaves the road
    some = scorer.score(scene, predicted, shifted, ("minADE_5", "MissRate_10"))
    assert some == {"minADE_5": every["minADE_5"], "MissRate_10": every["MissRate_10"]}
    with pytest.raises(ValueError, match="unknown accuracy metric"):
        scorer.score(scene, predicted, shifted, ("minADE_3",))
