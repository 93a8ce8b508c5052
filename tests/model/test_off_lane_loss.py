"""The off-lane term: sampled trajectories that leave the lanes are penalised by how far beyond the margin they
go, the gradient pulls them back, and the lanes that count are those before perception augmentation."""

from __future__ import annotations

import pytest
import torch
from torch_geometric.data import Batch

from tests.scene_builders import straight_road, t_junction
from xhgp.graph import build_heterograph
from xhgp.graph_schema import LANE
from xhgp.model.config import ModelConfig
from xhgp.model.off_lane import POSE_STRIDE, SCORED_SAMPLES, off_lane_distance, off_lane_loss, road_reference
from xhgp.model.xhgp import XHGP, training_loss
from xhgp.training.augment import PerceptionAugmentation, augment_perception


def _straight_samples(offsets_x: list[float]) -> torch.Tensor:
    """[1, S, 12, 2]: along +y at 4 m/s (level with the kept lane poses, 2 m apart), each sample shifted
    sideways by its offset (m)."""
    y = torch.arange(1, 13) * 2.0
    return torch.stack([torch.stack([torch.full((12,), dx), y], -1) for dx in offsets_x])[None]


def test_on_the_lane_costs_nothing_and_beyond_the_margin_costs_the_excess():
    road = road_reference(Batch.from_data_list([build_heterograph(straight_road())]))
    distance = off_lane_distance(_straight_samples([0.0, 1.9, 5.0, -3.5]), road, margin_m=2.0)
    assert distance[0, 0].abs().max().item() == 0.0
    assert distance[0, 1].abs().max().item() == 0.0  # inside the margin
    assert distance[0, 2].numpy() == pytest.approx([3.0] * 12, abs=1e-5)
    assert distance[0, 3].numpy() == pytest.approx([1.5] * 12, abs=1e-5)
    whole = off_lane_loss(_straight_samples([0.0, 5.0]), road, margin_m=2.0)
    assert whole.item() == pytest.approx(1.5, abs=1e-5)  # the mean over samples: 0 and 3 m


def test_the_term_reads_the_first_scored_samples_only():
    road = road_reference(Batch.from_data_list([build_heterograph(straight_road())]))
    on_lane_then_far = _straight_samples([0.0] * SCORED_SAMPLES + [8.0] * 4)
    assert off_lane_loss(on_lane_then_far, road).item() == 0.0
    assert off_lane_loss(on_lane_then_far, road, samples=SCORED_SAMPLES + 4).item() > 0.0


def test_a_turn_connector_is_road():
    graph = build_heterograph(t_junction())
    road = road_reference(Batch.from_data_list([graph]))
    corner = torch.tensor([[[[4.0, 24.0]] * 12]])  # on the right-turn connector (0, 20) -> (8, 28)
    assert off_lane_loss(corner, road).item() == pytest.approx(0.0, abs=1e-6)
    field = torch.tensor([[[[15.0, 10.0]] * 12]])  # between the approach and the eastbound road
    assert off_lane_loss(field, road).item() > 5.0


def test_the_gradient_pulls_the_samples_back_towards_the_lane():
    road = road_reference(Batch.from_data_list([build_heterograph(straight_road())]))
    traj = _straight_samples([5.0, 0.5]).requires_grad_(True)
    off_lane_loss(traj, road).backward()
    assert (traj.grad[0, 0, :, 0] > 0).all()  # descending moves x from 5 towards 0
    assert traj.grad[0, 1].abs().sum() == 0  # the sample on the lane gets no push


def test_a_batch_term_is_the_mean_of_its_graphs_and_padding_is_not_road():
    straight = build_heterograph(straight_road())
    junction = build_heterograph(t_junction())
    batch = Batch.from_data_list([straight, junction])
    road = road_reference(batch)
    assert road.points.shape[0] == 2
    kept = [int(g[LANE].mask[:, ::POSE_STRIDE].sum()) for g in (straight, junction)]
    assert road.valid.sum(1).tolist() == kept
    far = _straight_samples([6.0])
    alone = [
        off_lane_loss(far, road_reference(Batch.from_data_list([g]))).item() for g in (straight, junction)
    ]
    together = off_lane_loss(torch.cat([far, far]), road).item()
    assert together == pytest.approx(sum(alone) / 2, rel=1e-5)


def test_lanes_hidden_by_perception_augmentation_still_count_as_road():
    batch = Batch.from_data_list([build_heterograph(straight_road())])
    road = road_reference(batch)
    blind = augment_perception(
        batch, PerceptionAugmentation(lane_dropout=1.0, lane_recall_min=0.0), torch.Generator().manual_seed(3)
    )
    assert blind[LANE].num_nodes < batch[LANE].num_nodes
    along_the_road = torch.stack([torch.zeros(12), torch.linspace(-10.0, 49.0, 12)], -1)[None, None]
    assert off_lane_loss(along_the_road, road).item() == 0.0
    assert off_lane_loss(along_the_road, road_reference(blind)).item() > 1.0  # what the model saw


def test_training_loss_adds_the_weighted_term_and_needs_the_reference():
    batch = Batch.from_data_list([build_heterograph(straight_road())])
    model = XHGP(ModelConfig(samples_train=40, samples_eval=60))
    out = model(batch, torch.Generator().manual_seed(0))
    road = road_reference(batch)
    plain, parts = training_loss(out, batch)
    weighted, parts_on = training_loss(out, batch, off_lane_weight=2.0, road=road)
    assert "off_lane" not in parts
    assert weighted.item() == pytest.approx(plain.item() + 2.0 * parts_on["off_lane"], rel=1e-5)
    with pytest.raises(ValueError, match="road reference"):
        training_loss(out, batch, off_lane_weight=2.0)
