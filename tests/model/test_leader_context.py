"""`model.decoder_sees_leaders`: the yielding decoder's trajectory network also sees each path's first agent
in the way. At nought it is the decoder as it was, bit for bit; learned, a path's own trajectory depends on
whether anyone is ahead, and still not on its batch."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch

from tests.model.batch_checks import assert_alone_as_in_a_batch
from tests.scene_builders import agent, focal, scene, straight_road
from xhgp.data.scene import LANE_FLAGS
from xhgp.graph import build_heterograph
from xhgp.graph_schema import LANE, PEDESTRIAN, VEHICLE
from xhgp.inference import predict_samples
from xhgp.model.checkpoint import load_checkpoint, resolve_checkpoint
from xhgp.model.in_the_way import PathLeaders, scene_geometry
from xhgp.model.leader_context import LEADER_CONTEXT_FEATURES, leader_context_features
from xhgp.model.path_geometry import PathPolylines, path_polylines
from xhgp.model.xhgp import XHGP

pytestmark = pytest.mark.kernel_sensitive  # .ci/run runs these again on the AVX2 kernel path


@pytest.fixture(scope="module")
def pair(demo_cache):
    """(the yielding decoder with predicted leader motion on xhgp-town's weights, the same seeing its
    leaders at nought), both in eval mode."""
    paper, _ = load_checkpoint(resolve_checkpoint("xhgp-town"))
    config = dataclasses.replace(
        paper.config,
        decoder="yielding",
        yielding_cap="leader_until_clear",
        follow="queue",
        leader_motion="predicted",
        samples_eval=200,
    )
    plain = XHGP(config)
    missing, unexpected = plain.load_state_dict(paper.state_dict(), strict=False)
    assert not unexpected and all(k.startswith("decoder.leader_motion.") for k in missing)
    seeing = XHGP(dataclasses.replace(config, decoder_sees_leaders=True))
    missing, unexpected = seeing.load_state_dict(plain.state_dict(), strict=False)
    assert not unexpected and sorted(missing) == [
        "decoder.leader_context.layer.bias",
        "decoder.leader_context.layer.weight",
    ]
    return plain.eval(), seeing.eval()


def car_ahead(distance: float, speed: float = 0.0):
    return scene(
        straight_road().lanes, [agent("ahead", 0.0, distance, speed=speed)], focal_agent=focal(speed=6.0)
    )


def free_road():
    return scene(straight_road().lanes, [agent("behind", 0.0, -20.0)], focal_agent=focal(speed=6.0))


def test_the_features_of_a_path_with_and_without_a_leader():
    t = torch.tensor
    leaders = PathLeaders(
        t([20.0, math.inf]), t([4.0, 0.0]), t([3, -1]), t([False, False]), acceleration=t([1.5, 0.0])
    )
    polylines = PathPolylines(None, None, None, None, offset=t([0.5, -0.5]), step_arc=None)
    features = leader_context_features(leaders, t([8.0, 8.0]), polylines)
    assert features.shape == (2, LEADER_CONTEXT_FEATURES)
    torch.testing.assert_close(features[0], t([1.0, 0.4, 0.4, 0.0, 0.8, 0.5 / 3.5, 0.5]))
    torch.testing.assert_close(features[1], t([0.0, 2.0, 0.0, 0.0, 0.8, -0.5 / 3.5, 0.0]))


def test_at_nought_the_decoder_is_as_it_was_bit_for_bit(pair):
    plain, seeing = pair
    for sc in (car_ahead(25.0), car_ahead(12.0, speed=4.0), free_road()):
        a, b = (predict_samples(m, [sc], seed=5)[0] for m in (plain, seeing))
        np.testing.assert_array_equal(a.modes, b.modes)
        np.testing.assert_array_equal(a.probabilities, b.probabilities)
        assert a.mode_leaders == b.mode_leaders


def test_learned_a_mode_s_own_trajectory_changes_with_its_leader_and_not_with_its_batch(pair):
    plain, seeing = pair
    layer = seeing.decoder.leader_context.layer
    start = {k: v.clone() for k, v in layer.state_dict().items()}
    try:
        with torch.no_grad():  # only "there is a leader" moves the first layer: a free road gives nought
            layer.weight[:, 0] = torch.linspace(-2.0, 2.0, layer.weight.shape[0])
        ahead = car_ahead(40.0, speed=6.0)  # far and driving on: the cap alone would not change the modes
        a, b = (predict_samples(m, [ahead], seed=5)[0] for m in (plain, seeing))
        assert np.abs(a.modes - b.modes).max() > 0.5
        a, b = (predict_samples(m, [free_road()], seed=5)[0] for m in (plain, seeing))
        np.testing.assert_array_equal(a.modes, b.modes)
        assert_alone_as_in_a_batch(seeing, [ahead, free_road(), car_ahead(15.0)])
    finally:
        layer.load_state_dict(start)


def flagged_road(node: int, poses: slice, flag: str):
    """straight_road's lanes with `flag` set on `poses` of lane node `node`."""
    lanes = list(straight_road().lanes)
    flags = lanes[node].flags.copy()
    flags[poses, LANE_FLAGS.index(flag)] = True
    lanes[node] = dataclasses.replace(lanes[node], flags=flags)
    return lanes


def control_gaps(lanes, paths: list[list[int]]) -> torch.Tensor:
    """[U] m: each path's (lane node ids) distance to its first stop line or light, through the graph."""
    g = build_heterograph(scene(lanes, [], focal_agent=focal(speed=6.0)))
    agents = [
        (g[nt].x, g[nt].mask, torch.zeros(g[nt].num_nodes, dtype=torch.long)) for nt in (VEHICLE, PEDESTRIAN)
    ]
    lane_graph = torch.zeros(g[LANE].num_nodes, dtype=torch.long)
    geometry = scene_geometry(g[LANE].x, g[LANE].mask, lane_graph, agents, torch.tensor([0]))
    seq = torch.full((len(paths), max(len(p) for p in paths)), -1, dtype=torch.long)
    for i, p in enumerate(paths):
        seq[i, : len(p)] = torch.tensor(p)
    return path_polylines(
        geometry.lane_poses, geometry.lane_mask, seq, 400.0, geometry.lane_control
    ).control_gap


def test_the_first_stop_line_or_light_ahead_on_each_path_and_none_behind_or_off_it():
    line = flagged_road(1, slice(-2, None), "stop_line")  # poses at y = 28, 29 m; the focal car at y = 0
    gaps = control_gaps(line, [[0, 1, 2], [0], [0, 1]])
    torch.testing.assert_close(gaps[0], torch.tensor(28.0), atol=0.05, rtol=0)
    assert torch.isinf(gaps[1])  # its path ends before the line
    torch.testing.assert_close(gaps[2], torch.tensor(28.0), atol=0.05, rtol=0)
    light = flagged_road(2, slice(0, 1), "traffic_light")  # y = 30 m
    torch.testing.assert_close(control_gaps(light, [[0, 1, 2]])[0], torch.tensor(30.0), atol=0.05, rtol=0)
    behind = flagged_road(0, slice(0, 3), "stop_line")  # y = -10 ... -8 m: behind the car
    assert torch.isinf(control_gaps(behind, [[0, 1, 2]])[0])
    crossing = flagged_road(1, slice(0, 3), "ped_crossing")  # a crosswalk is no stop line
    assert torch.isinf(control_gaps(crossing, [[0, 1, 2]])[0])


def test_seeing_leaders_needs_the_yielding_decoder():
    from xhgp.model.config import ModelConfig

    with pytest.raises(ValueError, match="decoder_sees_leaders needs decoder: yielding"):
        ModelConfig(decoder="car_following", decoder_sees_leaders=True)
    assert XHGP(ModelConfig(decoder="yielding")).decoder.leader_context is None
    with pytest.raises(ValueError, match="decoder_sees_controls needs decoder_sees_leaders: true"):
        ModelConfig(decoder="yielding", decoder_sees_controls=True)


def test_at_nought_the_control_layer_changes_nothing_and_learned_it_moves_only_paths_with_a_line(pair):
    plain, seeing = pair
    config = dataclasses.replace(seeing.config, decoder_sees_controls=True)
    controls = XHGP(config)
    missing, unexpected = controls.load_state_dict(seeing.state_dict(), strict=False)
    assert not unexpected and all(k.startswith("decoder.control_context.") for k in missing)
    controls.eval()
    line = scene(flagged_road(1, slice(-2, None), "stop_line"), [], focal_agent=focal(speed=6.0))
    for sc in (line, free_road()):
        a, b = (predict_samples(m, [sc], seed=5)[0] for m in (plain, controls))
        np.testing.assert_array_equal(a.modes, b.modes)
    with torch.no_grad():  # only "a line is ahead" moves the first layer
        controls.decoder.control_context.layer.weight[:, 0] = torch.linspace(-2.0, 2.0, 128)
    a, b = (predict_samples(m, [line], seed=5)[0] for m in (plain, controls))
    assert np.abs(a.modes - b.modes).max() > 0.5
    a, b = (predict_samples(m, [free_road()], seed=5)[0] for m in (plain, controls))
    np.testing.assert_array_equal(a.modes, b.modes)
    assert_alone_as_in_a_batch(controls, [line, free_road(), car_ahead(15.0)])
