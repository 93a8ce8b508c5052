"""Explanations: a planted dependency is found by every method, the masks reach the model, the model is left
as it was, the metrics compute what the docs define, and the same seed gives the same explanation."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from sklearn.metrics import roc_auc_score

from tests.explain.planted import WALKER, planted_scenes, train_planted_model
from xhgp.explain import METHODS, FrozenSample, Target, explain_frozen
from xhgp.explain.explanation import EdgeImportance, Explanation
from xhgp.explain.fidelity import SampleFidelity, changed, end_lane, fidelity, summarize, with_messages
from xhgp.explain.integrated_gradients import integrated_gradients_edges
from xhgp.graph import build_heterograph
from xhgp.graph_schema import EDGE_TYPES, FOCAL_INDEX, P2V
from xhgp.inference import InferenceInput, predict_samples

pytestmark = pytest.mark.kernel_sensitive  # .ci/run runs these again on the AVX2 kernel path


@pytest.fixture(scope="module")
def planted():
    """The tiny model trained on the planted scenes, and 12 unseen scenes with their frozen predictions."""
    torch.manual_seed(0)
    model = train_planted_model()
    scenes = planted_scenes(12, seed=99)
    return model, [FrozenSample.of(model, s, build_heterograph(s), seed=0) for s in scenes]


def walker_labels(e: Explanation) -> tuple[list[int], list[float]]:
    labels, values = [], []
    for relation, edges in e.edges.items():
        for s, d, v in zip(edges.sources, edges.destinations, edges.values, strict=True):
            labels.append(int(relation == "p2v" and s == WALKER and d == "focal"))
            values.append(float(v))
    return labels, values


def test_the_planted_model_depends_on_the_walker(planted):
    _, frozen = planted
    for f in frozen[:4]:
        future = f.scene.focal.future
        assert np.linalg.norm(f.modes[0].numpy() - future, axis=-1).mean() < 1.0  # it learned the swerve
        walker = f.scene.agents[[a.instance_token for a in f.scene.agents].index(WALKER)]
        assert np.sign(f.modes[0, -1, 0]) == -np.sign(walker.history[-1, 0])  # away from the walker


@pytest.mark.parametrize("method", sorted(METHODS))
def test_every_method_ranks_the_planted_p2v_edge_first(planted, method):
    _, frozen = planted
    aurocs, firsts = [], []
    for f in frozen:
        labels, values = walker_labels(explain_frozen(f, method, "best"))
        aurocs.append(roc_auc_score(labels, values))
        firsts.append(labels[int(np.argmax(values))])
    assert np.mean(aurocs) >= 0.95, (method, np.round(aurocs, 3))
    assert np.mean(firsts) >= 0.75, (method, firsts)  # the walker's edge is the single most important one


def test_removing_the_top_edges_changes_the_prediction_more_than_removing_random_ones(planted):
    model, frozen = planted
    rng = np.random.default_rng(0)
    top_change, random_change = [], []
    for f in frozen:
        e = explain_frozen(f, "gnnexplainer", "best")
        flat = [(r, i, v) for r, edges in e.edges.items() for i, v in enumerate(edges.values)]
        order = sorted(range(len(flat)), key=lambda k: -flat[k][2])

        def without(chosen, f=f, e=e, flat=flat):
            keep = {r: np.ones(edges.values.size, bool) for r, edges in e.edges.items()}
            for k in chosen:
                keep[flat[k][0]][flat[k][1]] = False
            return InferenceInput(f.scene, with_messages(f.graph, keep))

        inputs = [without(order[:2])] + [without(rng.choice(len(flat), 2, replace=False)) for _ in range(5)]
        preds = predict_samples(model, inputs, seed=0)
        moved = [float(np.linalg.norm(p.modes[0] - f.modes[0].numpy(), axis=-1).mean()) for p in preds]
        top_change.append(moved[0])
        random_change.append(float(np.mean(moved[1:])))
    assert np.mean(top_change) > 2 * np.mean(random_change), (top_change, random_change)


def test_weighing_one_relation_down_changes_the_modes(planted):
    _, frozen = planted
    f = frozen[0]
    with torch.no_grad():
        full = f.forward()[0]
        for et, n in f.edge_counts.items():
            if n == 0:
                continue
            weights = {t: torch.ones(c) for t, c in f.edge_counts.items()}
            weights[et] = torch.zeros(n)
            modes = f.forward(weights)[0]
            assert not torch.allclose(modes, full, atol=1e-4), et
        ones = {t: torch.ones(c) for t, c in f.edge_counts.items()}
        assert torch.equal(f.forward(ones)[0], full)  # weights of 1 are the model as it is


def test_the_frozen_sample_reproduces_the_prediction_and_its_one_mode_decode(planted):
    model, frozen = planted
    f = frozen[1]
    prediction = predict_samples(model, [f.scene], seed=0)[0]
    np.testing.assert_array_equal(f.modes.numpy(), prediction.modes)
    np.testing.assert_array_equal(f.prediction.modes, prediction.modes)  # the Prediction of the same forward
    assert f.prediction.traversals == prediction.traversals and f.prediction.bc_loss == prediction.bc_loss
    target = Target.parse("best", f)
    with torch.no_grad():
        one_mode = target.evaluate(f, target.replicate(f, 3))
    for row in one_mode:
        torch.testing.assert_close(row.view(12, 2), f.modes[target.mode], atol=1e-4, rtol=0)


def test_a_frozen_sample_is_one_forward_of_the_model(planted, monkeypatch):
    model, frozen = planted
    calls = []
    forward = type(model).forward

    def counted(self, *args, **kwargs):
        calls.append(1)
        return forward(self, *args, **kwargs)

    monkeypatch.setattr(type(model), "forward", counted)
    again = FrozenSample.of(model, frozen[0].scene, frozen[0].graph, frozen[0].seed)
    assert len(calls) == 1
    np.testing.assert_array_equal(again.modes.numpy(), frozen[0].modes.numpy())


def test_explaining_leaves_the_model_exactly_as_it_was(planted):
    model, frozen = planted
    f = frozen[2]
    before = predict_samples(model, [f.scene], seed=3)[0]
    state = {k: v.clone() for k, v in model.state_dict().items()}
    for method in METHODS:
        explain_frozen(f, method, "best")
        assert not model.training, method  # eval mode: the row-exact products of the prediction it explains
    explain_frozen(f, "ig", "best")  # IG after GNNExplainer: no mask left behind to cut its gradients
    after = predict_samples(model, [f.scene], seed=3)[0]
    np.testing.assert_array_equal(before.modes, after.modes)
    assert state.keys() == model.state_dict().keys()
    assert all(torch.equal(state[k], v) for k, v in model.state_dict().items())
    for module in model.modules():
        assert "_edge_mask" not in module._parameters and getattr(module, "_edge_mask", None) is None


def test_the_same_seed_gives_the_same_explanation(planted):
    _, frozen = planted
    f = frozen[3]
    for method in METHODS:
        a, b = explain_frozen(f, method, "best", seed=5), explain_frozen(f, method, "best", seed=5)
        for r in a.edges:
            np.testing.assert_array_equal(a.edges[r].values, b.edges[r].values)
    c = explain_frozen(f, "gnnexplainer", "best", seed=6)
    assert any(not np.array_equal(c.edges[r].values, a.edges[r].values) for r in a.edges)


def test_integrated_gradients_are_complete_for_trajectories_and_routes(planted, demo_scenes):
    from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint

    model, _ = load_checkpoint(resolve_checkpoint(None))
    scene = demo_scenes[0]
    f = FrozenSample.of(model, scene, build_heterograph(scene), seed=0)
    for name in ("best", "route"):
        attributions, details = integrated_gradients_edges(f, Target.parse(name, f))
        assert details["delta"] > 0
        assert details["completeness_gap"] < 0.05 * details["delta"] + 1e-3, (name, details)
        assert sum(v.size for v in attributions.values()) == sum(f.edge_counts.values())


def test_targets_pick_their_modes_and_refuse_what_does_not_exist(planted):
    _, frozen = planted
    f = frozen[0]
    assert Target.parse("best", f).mode == int(torch.argmax(f.probabilities))
    assert Target.parse("mode:1", f).mode == Target.parse("best", f).mode
    with pytest.raises(ValueError, match="there are 1 modes"):
        Target.parse("mode:2", f)
    with pytest.raises(ValueError, match="unknown target"):
        Target.parse("fastest", f)
    route = Target.parse("route", f)
    assert route.is_route and route.route.numel() >= 1
    with pytest.raises(ValueError, match="no sampled traversal"):
        Target.parse("route:nowhere", f)


# --- metrics on hand-made inputs -----------------------------------------------------------------------------
def straight(x_end: float) -> np.ndarray:
    t = np.arange(1, 13) / 12
    return np.stack([x_end * t, 2.5 * np.arange(1, 13)], axis=1)


def test_a_prediction_changes_beyond_2_m_or_on_another_end_lane():
    from tests import scene_builders as sb

    road, base = sb.straight_road(), straight(0.0)
    assert not changed(road, base, straight(1.9))  # the same end lane, 1.9 m at most
    assert changed(road, base, straight(2.1))
    scene = sb.t_junction()
    # 0.2 m apart at the end, but one ends on the right-turn connector (its last pose (8, 28)) and the other
    # on the eastbound road (its first pose (9, 28)): another end lane is a change
    right = base.copy()
    right[-1] = [8.4, 28.0]
    right_road = base.copy()
    right_road[-1] = [8.6, 28.0]
    assert (end_lane(scene, right), end_lane(scene, right_road)) == ("lane1", "lane2")
    assert changed(scene, right, right_road) and not changed(scene, right, right.copy())


def test_fidelity_summary_and_sparsity_are_the_documented_means():
    scores = [
        SampleFidelity(0.8, True, False, 3.0, 0.5, 2, 10),
        SampleFidelity(0.8, False, False, 1.0, 0.1, 3, 10),
        SampleFidelity(0.8, True, True, 5.0, 2.5, 5, 20),
        SampleFidelity(0.8, False, True, 0.0, 4.0, 0, 4),
    ]
    s = summarize(scores)
    assert s.samples == 4
    assert s.fid_plus == pytest.approx(0.5) and s.fid_minus == pytest.approx(0.5)
    assert s.sparsity == pytest.approx(np.mean([0.8, 0.7, 0.75, 1.0]))
    assert s.fid_plus_ade == pytest.approx(2.25) and s.fid_minus_ade == pytest.approx(1.775)
    with pytest.raises(ValueError, match="several thresholds"):
        summarize([*scores, SampleFidelity(0.5, True, True, 0, 0, 1, 2)])


def test_fidelity_removes_edges_and_the_attention_renormalises(planted):
    model, frozen = planted
    f = frozen[4]
    e = explain_frozen(f, "attention", "best")
    hand = {r: np.zeros(v.values.size) for r, v in e.edges.items()}
    walker_edge = next(
        i
        for i, (s, d) in enumerate(zip(e.edges["p2v"].sources, e.edges["p2v"].destinations, strict=True))
        if s == WALKER and d == "focal"
    )
    hand["p2v"][walker_edge] = 0.9
    only_walker = Explanation(
        e.token,
        "hand",
        "best",
        {r: EdgeImportance(e.edges[r].sources, e.edges[r].destinations, hand[r]) for r in hand},
        0.0,
    )
    total = sum(f.edge_counts.values())
    [score] = fidelity(model, f.scene, f.graph, only_walker, seed=0, thresholds=(0.8,))
    assert (score.kept, score.total) == (1, total) and score.sparsity == pytest.approx(1 - 1 / total)
    assert score.changed_without and score.ade_without > 1.0  # the swerve needs the walker
    # a removed edge is gone, not weighed 0: the focal agent's other p2v weights sum to 1 again
    keep = {r: np.ones(v.values.size, bool) for r, v in e.edges.items()}
    keep["p2v"][walker_edge] = False
    removed = predict_samples(model, [InferenceInput(f.scene, with_messages(f.graph, keep))], seed=0)[0]
    weights = removed.attention[0].edges["p2v"]
    into_focal = [d == "focal" for d in weights.destinations]
    assert weights.weights[walker_edge] == 0.0
    assert float(np.sum(weights.weights[into_focal])) == pytest.approx(1.0, abs=1e-5)
    assert f.graph[P2V].edge_index[1, walker_edge] == FOCAL_INDEX


def test_explanations_export_stable_ids_as_json(planted):
    _, frozen = planted
    e = explain_frozen(frozen[0], "attention", "best")
    data = json.loads(e.to_json())
    assert data["method"] == "attention" and set(data["edges"]) == {et[1] for et in EDGE_TYPES}
    ids = {x["source"] for x in data["edges"]["p2v"]}
    assert WALKER in ids and all(not s.isdigit() for s in ids)
    assert {x["destination"] for x in data["edges"]["succ"]} <= {n.key for n in frozen[0].scene.lanes}
    assert max(e.nodes.values()) == pytest.approx(1.0)


def test_the_random_control_removes_as_many_edges_seeded_by_the_sample(planted):
    from xhgp.explain.evaluation import random_like

    _, frozen = planted
    e = explain_frozen(frozen[5], "gnnexplainer", "best")
    a, b = random_like(e, 0), random_like(e, 0)
    count = sum(int(m.sum()) for m in e.important(0.8).values())
    assert sum(int(m.sum()) for m in a.important(0.8).values()) == count >= 1
    assert all(np.array_equal(a.edges[r].values, b.edges[r].values) for r in a.edges)
