"""The model on tiny graphs: shapes and masks, attention normalisation, determinism, a BC overfit."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch
from torch_geometric.loader import DataLoader

from tests import scene_builders as sb
from xhgp.data.nuscenes import DEFAULT_SETTINGS
from xhgp.data.traversal import ground_truth_traversal
from xhgp.graph import build_heterograph
from xhgp.graph_schema import EDGE_TYPES, P2V, V2V
from xhgp.model.config import ModelConfig
from xhgp.model.kmeans import cluster_modes, kmeans
from xhgp.model.xhgp import XHGP, training_loss

SMALL = ModelConfig(samples_train=40, samples_eval=60)


def _labelled(scene):
    traversal = ground_truth_traversal(scene.lanes, scene.focal.future, DEFAULT_SETTINGS.extent)
    return sb.scene(scene.lanes, scene.agents, scene.focal, traversal)


def _batch(*scenes):
    return next(iter(DataLoader([build_heterograph(_labelled(s)) for s in scenes], batch_size=len(scenes))))


SCENES = {
    "road with agents": sb.scene(
        sb.straight_road().lanes,
        [sb.agent("a", 3, 10, speed=4), sb.agent("p", -3, 5, "human.pedestrian.adult")],
    ),
    "no pedestrians": sb.t_junction(),
    "one lane": sb.scene([sb.lane(0, (0, -5), (0, 14))]),
    "isolated agent, no lanes": sb.scene([], [sb.agent("far", 40, 70)]),
}


@pytest.mark.parametrize("residual", [False, True])
def test_shapes_on_tiny_graphs(residual):
    model = XHGP(replace(SMALL, residual=residual))
    out = model(_batch(*SCENES.values()), torch.Generator().manual_seed(0))
    assert out.modes.shape == (4, 10, 12, 2) and out.probabilities.shape == (4, 10)
    torch.testing.assert_close(out.probabilities.sum(1), torch.ones(4))
    assert out.traversals.shape == (4, 40, SMALL.max_steps)
    assert torch.all(out.traversals[3] == -1)  # no lane nodes: no traversal
    assert torch.isfinite(out.modes).all()


def test_attention_sums_to_one_per_destination_and_over_types():
    batch = _batch(*SCENES.values())
    model = XHGP(SMALL)
    out = model(batch, torch.Generator().manual_seed(0))
    assert len(out.attention) == SMALL.layers
    for layer in out.attention:
        for et in EDGE_TYPES:
            alpha, dst = layer["object"][et], batch[et].edge_index[1]
            if dst.numel():
                sums = torch.zeros(batch[et[2]].num_nodes).index_add_(0, dst, alpha)
                torch.testing.assert_close(sums[torch.unique(dst)], torch.ones(len(torch.unique(dst))))
        for weights in layer["type"].values():
            torch.testing.assert_close(weights.sum(1), torch.ones(weights.shape[0]))
    # a vehicle without v2v or p2v neighbours gives those relations no weight (columns: self, v2v, p2v)
    veh_type = out.attention[0]["type"]["vehicle"]
    receivers = set(batch[V2V].edge_index[1].tolist()) | set(batch[P2V].edge_index[1].tolist())
    isolated = [i for i in range(batch["vehicle"].num_nodes) if i not in receivers]
    assert isolated and receivers
    for i in isolated:
        torch.testing.assert_close(veh_type[i], torch.tensor([1.0, 0.0, 0.0]))


def test_same_seed_same_output_different_seed_different_samples():
    model = XHGP(SMALL).eval()
    batch = _batch(SCENES["road with agents"], SCENES["no pedestrians"])
    with torch.no_grad():
        a = model(batch, torch.Generator().manual_seed(3))
        b = model(batch, torch.Generator().manual_seed(3))
        c = model(batch, torch.Generator().manual_seed(4))
    torch.testing.assert_close(a.modes, b.modes, rtol=0, atol=0)
    assert torch.equal(a.traversals, b.traversals)
    assert not torch.allclose(a.modes, c.modes)


def test_bc_loss_is_finite_and_decreases_on_a_tiny_overfit():
    torch.manual_seed(0)
    model = XHGP(SMALL)
    batch = _batch(SCENES["no pedestrians"], SCENES["road with agents"])
    optimiser = torch.optim.AdamW(model.parameters(), lr=3e-3)
    history = []
    for step in range(25):
        out = model(batch, torch.Generator().manual_seed(step))
        loss, parts = training_loss(out, batch)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        history.append(parts)
    assert all(torch.isfinite(torch.tensor(h["bc"])) for h in history)
    assert history[-1]["bc"] < 0.5 * history[0]["bc"]
    assert history[-1]["min_ade"] < history[0]["min_ade"]


def test_batched_kmeans_separates_clusters_and_counts_fractions():
    g = torch.Generator().manual_seed(0)
    centres = torch.tensor([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])
    pts = (centres[torch.arange(90) % 3] + 0.1 * torch.randn(90, 2, generator=g)).expand(2, 90, 2)
    assign, found = kmeans(pts, 3, 10, torch.rand(2, 3, generator=g))
    for b in range(2):
        assert len(torch.unique(assign[b])) == 3
        assert torch.cdist(found[b], centres).min(1).values.max() < 0.2
    traj = torch.zeros(1, 30, 12, 2)
    traj[0, :20, :, 1] = torch.linspace(1, 12, 12)  # 20 samples straight ahead
    traj[0, 20:, :, 0] = torch.linspace(1, 12, 12)  # 10 to the right
    modes, probs = cluster_modes(traj, 2, 10, torch.rand(1, 2, generator=g))
    torch.testing.assert_close(probs[0].sort().values, torch.tensor([10 / 30, 20 / 30]))  # float32
    ends = sorted(modes[0, :, -1].tolist())
    assert ends == [[0.0, 12.0], [12.0, 0.0]]  # each mode is the mean of its cluster's trajectories


def test_kmeans_stopping_at_a_fixed_point_is_every_step_run(monkeypatch):
    """A row's Lloyd steps stop once its assignment no longer changes: the same assignment and centres as
    running every step, alone or batched with a row that converges at another step."""
    import xhgp.model.kmeans as kmeans_module

    steps = []
    counted = kmeans_module.cluster_means
    monkeypatch.setattr(kmeans_module, "cluster_means", lambda *a: steps.append(1) or counted(*a))
    g = torch.Generator().manual_seed(1)
    easy = torch.tensor([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])[torch.arange(300) % 3]
    points = torch.stack(
        [easy + 0.1 * torch.randn(300, 2, generator=g), 3.0 * torch.randn(300, 2, generator=g)]
    )
    u = torch.rand(2, 5, generator=g)
    early, centres = kmeans(points, 5, 40, u)
    early_steps = len(steps)
    assert early_steps < 40  # it did stop early
    full, full_centres = kmeans(points, 5, 40, u, stop_at_fixed_points=False)
    monkeypatch.undo()
    assert len(steps) - early_steps == 40  # every step run
    assert torch.equal(early, full) and torch.equal(centres, full_centres)
    for row in range(2):
        alone, alone_centres = kmeans(points[row : row + 1], 5, 40, u[row : row + 1])
        assert torch.equal(alone[0], full[row]) and torch.equal(alone_centres[0], full_centres[row])


def test_typed_prediction_per_sample_in_stable_ids():
    from xhgp.inference import predict_samples

    scenes = [
        replace(_labelled(SCENES["no pedestrians"]), instance_token="first"),
        replace(_labelled(SCENES["road with agents"]), instance_token="second"),
    ]
    model = XHGP(SMALL)
    preds = predict_samples(model, scenes, seed=1)
    again = predict_samples(model, scenes, seed=1)
    for p, q, scene in zip(preds, again, scenes, strict=True):
        assert p.token == scene.token and p.modes.shape == (10, 12, 2)
        np.testing.assert_allclose(p.modes_global, scene.to_global(p.modes), atol=1e-4)
        np.testing.assert_array_equal(p.modes, q.modes)
        assert abs(p.probabilities.sum() - 1) < 1e-5
        assert sum(c for _, c in p.traversals) == SMALL.samples_eval  # every sample took one traversal
        keys = {n.key for n in scene.lanes}
        assert all(set(seq) <= keys for seq, _ in p.traversals)
        for node in scene.lanes:  # the policy's options at each node sum to one
            total = (
                sum(v for (s, _), v in p.edge_probabilities.items() if s == node.key)
                + p.goal_probabilities[node.key]
            )
            assert abs(total - 1) < 1e-4
        assert len(p.attention) == SMALL.layers
        vehicles = p.attention[0].types["vehicle"]
        assert vehicles.nodes == (scene.focal.instance_token, *(a.instance_token for a in scene.vehicles()))
        assert vehicles.columns == ("self", "v2v", "p2v")
        assert p.attention[0].types["lane"].nodes == tuple(n.key for n in scene.lanes)
        np.testing.assert_allclose(vehicles.weights.sum(1), 1.0, atol=1e-6)
        assert np.isfinite(p.bc_loss) and p.bc_loss > 0


def test_the_lloyd_steps_centres_are_the_cluster_means_of_cluster_sums():
    """The Lloyd steps sum along a transposed view with the counts among the sums (faster); the centres
    are those of `cluster_sums`, and an empty cluster keeps its previous centre."""
    from xhgp.model.kmeans import cluster_means, cluster_sums, with_counts

    g = torch.Generator().manual_seed(3)
    for b, s, f, k in ((1, 1000, 8, 10), (32, 1000, 8, 10), (5, 37, 3, 4)):
        x = torch.randn(b, s, f, generator=g) * 7
        assign = torch.randint(0, k, (b, s), generator=g)
        assign[0] = 0  # clusters without points
        previous = torch.randn(b, k, f, generator=g)
        centres = cluster_means(with_counts(x), assign, torch.arange(b)[:, None] * k, previous)
        sums, counts = cluster_sums(x, assign, k)
        expected = torch.where(counts.unsqueeze(-1) > 0, sums / counts.clamp_min(1).unsqueeze(-1), previous)
        assert torch.equal(centres, expected)
        assert torch.equal(centres[0, 1:], previous[0, 1:])


def test_kmeans_seeding_and_steps_match_a_plain_per_row_reference():
    """k-means++ from the row's uniforms, then Lloyd steps until the assignment repeats: written plainly,
    one row at a time, with the generic `categorical`; the batched kmeans gives the same numbers."""
    from xhgp.model.kmeans import cluster_sums, distances
    from xhgp.model.streams import categorical

    def reference(points: torch.Tensor, k: int, iterations: int, u: torch.Tensor):
        s = points.shape[0]
        centres = [points[min(int(u[0] * s), s - 1)]]
        nearest = distances(points[None], centres[0][None, None])[0, :, 0]
        for j in range(1, k):
            pick = int(categorical((nearest**2 + 1e-12)[None], u[j : j + 1])[0])
            centres.append(points[pick])
            nearest = torch.minimum(nearest, distances(points[None], points[pick][None, None])[0, :, 0])
        c = torch.stack(centres)[None]
        previous = None
        for _ in range(iterations):
            assign = distances(points[None], c).argmin(-1)
            if previous is not None and torch.equal(assign, previous):
                return assign[0], c[0]
            sums, counts = cluster_sums(points[None], assign, k)
            c = torch.where(counts.unsqueeze(-1) > 0, sums / counts.clamp_min(1).unsqueeze(-1), c)
            previous = assign
        return distances(points[None], c).argmin(-1)[0], c[0]

    g = torch.Generator().manual_seed(4)
    points = torch.randn(6, 400, 8, generator=g) * 4
    points[2] = points[2].round()  # repeated points: ties in the seeding and the steps
    u = torch.rand(6, 10, generator=g)
    assignment, centres = kmeans(points, 10, 15, u)
    for row in range(6):
        expected_assignment, expected_centres = reference(points[row], 10, 15, u[row])
        assert torch.equal(assignment[row], expected_assignment)
        assert torch.equal(centres[row], expected_centres)
