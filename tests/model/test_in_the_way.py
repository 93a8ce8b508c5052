"""The first agent in the way of a sampled path, case by case, on hand-built scenes."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch

from tests.scene_builders import agent, lane, scene, straight_road, t_junction
from xhgp.graph import build_heterograph
from xhgp.graph_schema import FOCAL_INDEX, LANE, PEDESTRIAN, VEHICLE
from xhgp.model.in_the_way import (
    CAR_LENGTH_M,
    PEDESTRIAN_BAND_M,
    PEDESTRIAN_CLEARANCE_M,
    QUEUE_JAM_GAP_M,
    WhoLeads,
    first_in_the_way,
    scene_geometry,
)
from xhgp.model.path_geometry import path_polylines

PEDESTRIAN_CATEGORY = "human.pedestrian.adult"
WEST = math.pi / 2  # heading of an agent moving towards -x (Scene yaw: 0 along +y, positive to the left)


def leaders_of(
    sc, paths: list[list[int]], binding: bool = False, queue: bool = False, who: WhoLeads | None = None
):
    """The leader of each path (lists of lane node ids, -1 = none) of one Scene's graph, and the others `who`
    asks for (default: the binding agent and the queue's end as `binding` and `queue` say)."""
    g = build_heterograph(sc)
    agents = [
        (g[nt].x, g[nt].mask, torch.zeros(g[nt].num_nodes, dtype=torch.long)) for nt in (VEHICLE, PEDESTRIAN)
    ]
    lane_graph = torch.zeros(g[LANE].num_nodes, dtype=torch.long)
    geometry = scene_geometry(g[LANE].x, g[LANE].mask, lane_graph, agents, torch.tensor([FOCAL_INDEX]))
    width = max(len(p) for p in paths)
    seq = torch.full((len(paths), width), -1, dtype=torch.long)
    for i, p in enumerate(paths):
        seq[i, : len(p)] = torch.tensor(p)
    polylines = path_polylines(geometry.lane_poses, geometry.lane_mask, seq, 400.0)
    graph_of_path = torch.zeros(len(paths), dtype=torch.long)
    return first_in_the_way(geometry, seq, graph_of_path, polylines, who or WhoLeads(binding or queue, queue))


def with_agents(base, *agents):
    return scene(base.lanes, agents)


def test_a_car_stopped_in_the_same_lane_is_the_leader_with_its_bumper_gap():
    leaders = leaders_of(with_agents(straight_road(), agent("stopped", 0.0, 30.0)), [[0, 1, 2]])
    assert leaders.agent.tolist() == [1]  # vehicle 0 is the focal agent
    assert leaders.gap.item() == pytest.approx(30.0 - CAR_LENGTH_M, abs=1e-4)
    assert leaders.speed.item() == 0.0
    assert not leaders.is_pedestrian.item()


def test_the_nearest_of_two_cars_ahead_leads_and_its_speed_along_the_path_is_kept():
    sc = with_agents(straight_road(), agent("far", 0.0, 40.0), agent("near", 0.3, 20.0, speed=6.0))
    leaders = leaders_of(sc, [[0, 1, 2]])
    assert leaders.agent.tolist() == [2]
    assert leaders.gap.item() == pytest.approx(20.0 - CAR_LENGTH_M, abs=1e-4)
    assert leaders.speed.item() == pytest.approx(6.0, abs=1e-4)


def test_a_stopped_car_behind_a_faster_bicycle_binds_and_the_bicycle_stays_the_first():
    bicycle = agent("bicycle", 0.0, 12.0, speed=5.0, category="vehicle.bicycle")
    leaders = leaders_of(
        with_agents(straight_road(), bicycle, agent("stopped", 0.0, 30.0)), [[0, 1, 2]], True
    )
    assert leaders.agent.tolist() == [1]  # the first in the way: the bicycle
    assert leaders.binding.agent.tolist() == [2]  # 25.5 m of room against the bicycle's 7.5 + 5 x 6
    assert leaders.binding.gap.item() == pytest.approx(30.0 - CAR_LENGTH_M, abs=1e-4)
    assert leaders.binding.speed.item() == 0.0
    assert leaders_of(with_agents(straight_road(), bicycle), [[0, 1, 2]]).binding is None  # not asked for


def test_the_first_agent_binds_when_nobody_further_leaves_less_room():
    sc = with_agents(straight_road(), agent("slow", 0.0, 20.0, speed=1.0), agent("stopped", 0.0, 60.0))
    leaders = leaders_of(sc, [[0, 1, 2], [0]], True)
    assert leaders.binding.agent.tolist() == leaders.agent.tolist()
    assert torch.equal(leaders.binding.gap, leaders.gap)


def test_a_car_in_the_adjacent_lane_is_in_nobodys_way():
    leaders = leaders_of(with_agents(straight_road(), agent("beside", 3.5, 30.0)), [[0, 1, 2]])
    assert leaders.agent.tolist() == [-1]
    assert math.isinf(leaders.gap.item())


def test_a_car_behind_the_focal_agent_is_not_in_its_way():
    leaders = leaders_of(with_agents(straight_road(), agent("behind", 0.0, -8.0, speed=5.0)), [[0, 1, 2]])
    assert leaders.agent.tolist() == [-1]


def test_a_car_straight_across_the_junction_is_not_in_the_way_of_a_right_turn_but_one_on_the_turn_is():
    across = with_agents(t_junction(), agent("across", 0.0, 40.0))
    assert leaders_of(across, [[0, 1, 2], [0, 3, 4]]).agent.tolist() == [-1, -1]
    on_turn = with_agents(t_junction(), agent("turning", 4.0, 24.0))
    leaders = leaders_of(on_turn, [[0, 1, 2], [0, 3, 4]])
    assert leaders.agent.tolist() == [1, -1]
    along_the_turn = 20.0 + math.hypot(4.0, 4.0)  # the approach, then half the connector
    assert leaders.gap[0].item() == pytest.approx(along_the_turn - CAR_LENGTH_M, abs=0.6)


def crossing_road() -> tuple:
    """The straight road with a pedestrian crossing on node 1 between y = 24 and y = 28."""
    base = straight_road()
    node = base.lanes[1]
    flags = np.zeros_like(node.flags)
    on_crossing = (node.poses[:, 1] >= 24.0) & (node.poses[:, 1] <= 28.0)
    flags[on_crossing, 2] = True  # ped_crossing
    crossing = dataclasses.replace(node, flags=flags)
    return (base.lanes[0], crossing, base.lanes[2])


def test_a_pedestrian_on_the_crossing_is_in_the_way():
    sc = scene(crossing_road(), [agent("walker", 1.0, 26.0, category=PEDESTRIAN_CATEGORY)])
    leaders = leaders_of(sc, [[0, 1, 2]])
    assert leaders.agent.tolist() == [1]  # vehicles (the focal agent) first, then the pedestrian
    assert leaders.is_pedestrian.item()
    assert leaders.gap.item() == pytest.approx(26.0 - PEDESTRIAN_CLEARANCE_M, abs=1e-4)
    assert leaders.speed.item() == 0.0


def test_a_pedestrian_standing_on_the_sidewalk_is_not_but_one_walking_onto_the_crossing_is():
    standing = scene(crossing_road(), [agent("standing", 5.0, 26.0, category=PEDESTRIAN_CATEGORY)])
    assert leaders_of(standing, [[0, 1, 2]]).agent.tolist() == [-1]
    walking = agent("walking", 5.0, 26.0, category=PEDESTRIAN_CATEGORY, speed=1.4, heading=WEST)
    assert leaders_of(scene(crossing_road(), [walking]), [[0, 1, 2]]).agent.tolist() == [1]


def test_a_pedestrian_beside_the_road_away_from_any_crossing_is_not_in_the_way():
    sc = scene(crossing_road(), [agent("walker", 1.0, 40.0, category=PEDESTRIAN_CATEGORY)])
    assert leaders_of(sc, [[0, 1, 2]]).agent.tolist() == [-1]


def test_an_agent_the_perception_lost_is_in_nobodys_way():
    lost = dataclasses.replace(agent("stopped", 0.0, 30.0), history_mask=np.zeros(5, bool))
    assert leaders_of(with_agents(straight_road(), lost), [[0, 1, 2]]).agent.tolist() == [-1]


def test_a_car_past_a_paths_last_node_is_in_the_way_of_the_straight_run_beyond_it():
    sc = with_agents(straight_road(), agent("stopped", 0.0, 40.0), agent("aside", 4.0, 45.0))
    leaders = leaders_of(sc, [[0], [0, 1], [0, 1, 2]])
    assert leaders.agent.tolist() == [1, 1, 1]
    assert leaders.gap.tolist() == pytest.approx([40.0 - CAR_LENGTH_M] * 3, abs=1e-3)


def test_leaders_do_not_depend_on_the_other_paths_or_the_lane_order():
    sc = with_agents(straight_road(), agent("stopped", 0.0, 30.0), agent("beside", 3.5, 12.0))
    one = leaders_of(sc, [[0, 1, 2]])
    many = leaders_of(sc, [[0], [0, 1], [0, 1, 2], [1, 2]])
    assert one.gap[0].item() == many.gap[2].item()
    assert one.agent[0].item() == many.agent[2].item()


def test_lane_change_nodes_carry_an_adjacent_leader():
    lanes = [
        lane(0, (0, -10), (0, 9), successors=(1,), proximal=(2,)),
        lane(1, (0, 10), (0, 29)),
        lane(2, (3.5, -10), (3.5, 9), successors=(3,), proximal=(0,)),
        lane(3, (3.5, 10), (3.5, 29)),
    ]
    sc = scene(lanes, [agent("beside", 3.5, 20.0)])
    leaders = leaders_of(sc, [[0, 1], [0, 2, 3]])
    assert leaders.agent.tolist() == [-1, 1]


def test_a_pedestrian_walking_across_clears_the_way_when_it_has_walked_out_of_the_band_and_others_never():
    across = agent("across", 1.0, 26.0, category=PEDESTRIAN_CATEGORY, speed=1.4, heading=WEST)
    onto = agent("onto", 5.0, 26.0, category=PEDESTRIAN_CATEGORY, speed=1.4, heading=WEST)
    standing = agent("standing", 1.0, 26.0, category=PEDESTRIAN_CATEGORY)
    car = agent("car", 0.0, 26.0)
    expected = {
        "across": (1.0 + PEDESTRIAN_BAND_M) / 1.4,  # from x = 1 to x = -2.5 at 1.4 m/s
        "onto": (5.0 + PEDESTRIAN_BAND_M) / 1.4,
        "standing": math.inf,
        "car": math.inf,
    }
    for who in (across, onto, standing, car):
        leaders = leaders_of(scene(crossing_road(), [who]), [[0, 1, 2]])
        assert leaders.agent.tolist() == [1], who.instance_token
        assert leaders.clear_s.item() == pytest.approx(expected[who.instance_token], rel=1e-5)
    nobody = leaders_of(scene(crossing_road(), []), [[0, 1, 2]])
    assert math.isinf(nobody.clear_s.item())


def test_a_car_standing_beyond_the_first_agent_ends_its_queue_and_leaves_room_for_the_first():
    queue = (agent("crawling", 0.0, 9.0, speed=0.3), agent("stopped", 0.0, 30.0))
    leaders = leaders_of(with_agents(straight_road(), *queue), [[0, 1, 2]], queue=True)
    assert leaders.agent.tolist() == [1] and leaders.queue.agent.tolist() == [2]  # the first: the crawler
    assert leaders.queue.gap.item() == pytest.approx(30.0 - CAR_LENGTH_M, abs=1e-4)
    assert leaders.queue.room_offset.item() == pytest.approx(CAR_LENGTH_M + QUEUE_JAM_GAP_M)
    assert [c.agent.item() for c in leaders.each()] == [1, leaders.binding.agent.item(), 2]
    assert leaders_of(with_agents(straight_road(), *queue), [[0, 1, 2]], True).queue is None  # not asked for


def test_a_moving_car_or_a_pedestrian_beyond_the_first_agent_ends_no_queue():
    ahead = agent("ahead", 0.0, 9.0, speed=0.3)
    moving = leaders_of(
        with_agents(straight_road(), ahead, agent("driving", 0.0, 30.0, speed=8.0)), [[0, 1, 2]], queue=True
    )
    assert math.isinf(moving.queue.gap.item()) and moving.queue.room_offset.item() == 0.0
    alone = leaders_of(with_agents(straight_road(), ahead), [[0, 1, 2]], queue=True)
    assert alone.queue.agent.tolist() == [-1]  # the first agent is not its own queue's end


def walkers_of(sc, paths: list[list[int]], past_the_end: bool = False, beyond_walker: bool = False):
    """`leaders_of` with the queue's end and the walker beyond each leader (walkers crossing the straight run
    past a path's end too, with `past_the_end`; any vehicle beyond a walker leading as the queue's end, with
    `beyond_walker`)."""
    return leaders_of(sc, paths, who=WhoLeads(True, True, True, past_the_end, beyond_walker))


def test_a_walker_crossing_beyond_the_car_ahead_is_what_that_car_waits_for():
    walker = agent("walker", 1.0, 26.0, category=PEDESTRIAN_CATEGORY, speed=1.4, heading=WEST)
    leaders = walkers_of(scene(crossing_road(), [agent("car", 0.0, 12.0), walker]), [[0, 1, 2]])
    assert leaders.agent.tolist() == [1]  # the car leads; the walker (index 2) is beyond it
    assert leaders.walker_gap.item() == pytest.approx(26.0 - 12.0 - PEDESTRIAN_CLEARANCE_M, abs=1e-4)
    assert leaders.walker_clear_s.item() == pytest.approx((1.0 + PEDESTRIAN_BAND_M) / 1.4, rel=1e-5)
    assert leaders.binding.agent.tolist() == [1] and torch.isfinite(leaders.binding.walker_gap).all()
    assert math.isinf(leaders.queue.walker_gap.item())  # nobody stands beyond the car: no queue's end
    asked_not = leaders_of(scene(crossing_road(), [agent("car", 0.0, 12.0), walker]), [[0, 1, 2]], queue=True)
    assert asked_not.walker_gap is None


def test_a_standing_walker_a_walker_behind_the_leader_or_the_walker_leading_is_beyond_nobody():
    car, far_car = agent("car", 0.0, 12.0), agent("far", 0.0, 40.0)
    standing = agent("standing", 1.0, 26.0, category=PEDESTRIAN_CATEGORY)
    walking = agent("walking", 1.0, 26.0, category=PEDESTRIAN_CATEGORY, speed=1.4, heading=WEST)
    for agents in ((car, standing), (walking, far_car), (car,)):
        leaders = walkers_of(scene(crossing_road(), list(agents)), [[0, 1, 2]])
        assert math.isinf(leaders.walker_gap.item()), [a.instance_token for a in agents]
        assert math.isinf(leaders.walker_clear_s.item())
    walker_first = walkers_of(scene(crossing_road(), [walking, far_car]), [[0, 1, 2]])
    assert walker_first.is_pedestrian.item()  # it leads, and nobody walks beyond it
    nobody = walkers_of(scene(crossing_road(), []), [[0, 1, 2]])
    assert nobody.agent.tolist() == [-1] and math.isinf(nobody.walker_gap.item())


def test_the_walker_beyond_is_per_path():
    walker = agent("walker", 1.0, 26.0, category=PEDESTRIAN_CATEGORY, speed=1.4, heading=WEST)
    sc = scene(crossing_road(), [agent("car", 0.0, 12.0), walker])
    both = walkers_of(sc, [[0, 1, 2], [0, -1, -1]])
    assert both.agent.tolist() == [1, 1]  # the car on node 0 leads both paths
    assert math.isfinite(both.walker_gap[0].item()) and math.isinf(both.walker_gap[1].item())  # node 1 only


def test_the_car_beyond_a_walker_that_leads_ends_its_queue_at_any_speed_when_asked():
    walker = agent("walker", 1.0, 26.0, category=PEDESTRIAN_CATEGORY, speed=1.4, heading=WEST)
    driving = agent("driving", 0.0, 40.0, speed=8.0)
    sc = scene(crossing_road(), [walker, driving])
    plain = walkers_of(sc, [[0, 1, 2]])
    assert plain.is_pedestrian.item() and plain.queue.agent.tolist() == [-1]  # a moving car ends no queue
    asked = walkers_of(sc, [[0, 1, 2]], beyond_walker=True)
    # the focal car is vehicle 0, the driving car vehicle 1: the queue's end
    assert asked.is_pedestrian.item() and asked.queue.agent.tolist() == [1]
    assert asked.queue.gap.item() == pytest.approx(40.0 - CAR_LENGTH_M, abs=1e-3)
    assert asked.queue.speed.item() == pytest.approx(8.0) and asked.queue.room_offset.item() == 0.0
    car_first = walkers_of(
        scene(crossing_road(), [agent("car", 0.0, 12.0, speed=3.0), driving]), [[0, 1, 2]], beyond_walker=True
    )
    assert car_first.queue.agent.tolist() == [-1]  # a vehicle first: a moving one beyond still ends no queue


def test_a_walker_crossing_past_a_short_paths_end_is_in_its_way_when_asked_and_one_walking_along_never():
    car = agent("car", 0.0, 12.0)
    crossing = agent("walker", 1.0, 26.0, category=PEDESTRIAN_CATEGORY, speed=1.4, heading=WEST)
    short = [[0, -1, -1]]  # node 0 ends at y = 20, before the crossing on node 1
    assert math.isinf(walkers_of(scene(crossing_road(), [car, crossing]), short).walker_gap.item())
    past = walkers_of(scene(crossing_road(), [car, crossing]), short, past_the_end=True)
    assert past.agent.tolist() == [1]  # the car leads, the walker beyond it as on the crossing node
    assert past.walker_gap.item() == pytest.approx(26.0 - 12.0 - PEDESTRIAN_CLEARANCE_M, abs=1e-3)
    assert past.walker_clear_s.item() == pytest.approx((1.0 + PEDESTRIAN_BAND_M) / 1.4, rel=1e-4)
    alone = walkers_of(scene(crossing_road(), [crossing]), short, past_the_end=True)
    assert alone.agent.tolist() == [1] and alone.is_pedestrian.item()  # nobody before it: it leads
    assert alone.speed.item() == 0.0 and alone.clear_s.item() == pytest.approx(past.walker_clear_s.item())
    along = agent("along", 1.0, 26.0, category=PEDESTRIAN_CATEGORY, speed=1.4)  # walking up the road
    standing = agent("standing", 1.0, 26.0, category=PEDESTRIAN_CATEGORY)
    aside = agent("aside", 6.0, 26.0, category=PEDESTRIAN_CATEGORY, speed=1.4, heading=-WEST)  # walking off
    for walker in (along, standing, aside):
        leaders = walkers_of(scene(crossing_road(), [car, walker]), short, past_the_end=True)
        assert leaders.agent.tolist() == [1] and math.isinf(leaders.walker_gap.item()), walker.instance_token


def _dense_agents_on_nodes(g):
    """The definition, every (node, agent) pair measured against every pose of the node: the reference the
    pair-filtered `_agents_on_nodes` must match."""
    from xhgp.model.in_the_way import (
        ALONG_TOLERANCE_M,
        PEDESTRIAN_LOOKAHEAD_S,
        VEHICLE_BAND_M,
        _clearing_time,
        _pose_arcs,
        _pose_tangents,
        _slot_table,
    )
    from xhgp.model.path_geometry import lateral_normal

    slots = _slot_table(g.agent_graph, g.agent_present, g.num_graphs)
    n, k = g.lane_mask.shape[0], slots.shape[1]
    agent = slots[g.lane_graph]
    a = agent.clamp(min=0)
    pos = g.agent_position[a]
    d = pos.unsqueeze(2) - g.lane_poses.unsqueeze(1)
    j = d.norm(dim=-1).masked_fill(~g.lane_mask.unsqueeze(1), float("inf")).argmin(2)
    rows = torch.arange(n).unsqueeze(1).expand(-1, k)
    tan = _pose_tangents(g.lane_poses, g.lane_mask)[rows, j]
    rel = pos - g.lane_poses[rows, j]
    along, lateral = (rel * tan).sum(-1), (rel * lateral_normal(tan)).sum(-1)
    is_ped = g.agent_is_pedestrian[a]
    velocity = g.agent_velocity[a]
    lateral_later = ((rel + PEDESTRIAN_LOOKAHEAD_S * velocity) * lateral_normal(tan)).sum(-1)
    ped_hit = is_ped & g.lane_crossing[rows, j]
    ped_hit &= (lateral.abs() < PEDESTRIAN_BAND_M) | (lateral_later.abs() < PEDESTRIAN_BAND_M)
    hit = (agent >= 0) & (along.abs() <= ALONG_TOLERANCE_M) & g.lane_mask.any(1, keepdim=True)
    hit &= (~is_ped & (lateral.abs() < VEHICLE_BAND_M)) | ped_hit
    arc = torch.where(hit, _pose_arcs(g.lane_poses, g.lane_mask)[rows, j] + along, float("inf"))
    moving = velocity.norm(dim=-1) > 0
    speed = torch.where(moving, (velocity * tan).sum(-1), g.agent_speed[a]).clamp(min=0)
    speed = torch.where(is_ped, 0.0, speed)
    return arc, speed, _clearing_time(lateral, (velocity * lateral_normal(tan)).sum(-1), is_ped)


def test_measuring_only_the_nearby_pairs_finds_every_agent_in_the_way_the_definition_does(demo_scenes):
    from torch_geometric.data import Batch

    from xhgp.graph_batch import node_graphs
    from xhgp.model.in_the_way import _agents_on_nodes

    batch = Batch.from_data_list([build_heterograph(sc) for sc in demo_scenes])
    agents = [(batch[nt].x, batch[nt].mask, node_graphs(batch[nt])) for nt in (VEHICLE, PEDESTRIAN)]
    focal = batch[VEHICLE].ptr[:-1] + FOCAL_INDEX
    g = scene_geometry(batch[LANE].x, batch[LANE].mask, batch[LANE].batch, agents, focal)
    arc, speed, seconds, _ = _agents_on_nodes(g)
    want_arc, want_speed, want_seconds = _dense_agents_on_nodes(g)
    found = torch.isfinite(want_arc)
    assert found.sum() > 50  # the demo's batch has agents in the way of many nodes
    torch.testing.assert_close(arc, want_arc, rtol=0, atol=0)  # the same pairs, bit for bit
    torch.testing.assert_close(speed[found], want_speed[found], rtol=0, atol=0)
    torch.testing.assert_close(seconds[found], want_seconds[found], rtol=0, atol=0)


def _random_geometry(seed: int, graphs: int = 3, nodes: int = 6, agents: int = 40):
    """Straight lane nodes of random direction, length and pose count, and agents put near their poses (most
    near an end, along and across the edges of the bands), pedestrians walking at up to 2.5 m/s."""
    from xhgp.model.in_the_way import SceneGeometry

    rng = np.random.default_rng(seed)
    n = graphs * nodes
    poses, mask = np.zeros((n, 20, 2)), np.zeros((n, 20), bool)
    for i in range(n):
        count = int(rng.integers(1, 21))
        heading = rng.uniform(0, 2 * np.pi)
        steps = (
            np.arange(count)[:, None] * rng.uniform(0.5, 1.5) * np.array([np.cos(heading), np.sin(heading)])
        )
        poses[i, :count] = rng.uniform(-30, 30, 2) + steps
        mask[i, :count] = True
    lane_graph = np.repeat(np.arange(graphs), nodes)
    agent_graph = rng.integers(0, graphs, agents)
    position = np.zeros((agents, 2))
    for a in range(agents):
        node = int(rng.choice(np.flatnonzero(lane_graph == agent_graph[a])))
        last = int(mask[node].sum()) - 1
        j = int(rng.choice([0, last, int(rng.integers(0, last + 1))]))
        tangent = poses[node, min(j + 1, last)] - poses[node, max(j - 1, 0)] if last else np.array([0.0, 1.0])
        tangent = tangent / max(np.linalg.norm(tangent), 1e-9)
        normal = np.array([-tangent[1], tangent[0]])
        position[a] = poses[node, j] + rng.uniform(-1.1, 1.1) * tangent + rng.uniform(-8, 8) * normal
    is_ped = rng.random(agents) < 0.5
    velocity = np.where(
        is_ped[:, None], rng.uniform(-2.5, 2.5, (agents, 2)), rng.uniform(-10, 10, (agents, 2))
    )
    f = torch.float32
    return SceneGeometry(
        torch.tensor(poses, dtype=f),
        torch.tensor(mask),
        torch.tensor(rng.random((n, 20)) < 0.5) & torch.tensor(mask),
        torch.tensor(lane_graph),
        torch.tensor(position, dtype=f),
        torch.tensor(velocity, dtype=f),
        torch.tensor(np.linalg.norm(velocity, axis=1), dtype=f),
        torch.tensor(agent_graph),
        torch.tensor(is_ped),
        torch.tensor(rng.random(agents) < 0.9),
        torch.zeros(graphs),
        graphs,
    )


@pytest.mark.parametrize("seed", range(6))
def test_no_agent_at_the_edge_of_a_band_or_walking_in_from_afar_is_left_out(seed):
    from xhgp.model.in_the_way import _agents_on_nodes

    g = _random_geometry(seed)
    arc, speed, seconds, _ = _agents_on_nodes(g)
    want_arc, want_speed, want_seconds = _dense_agents_on_nodes(g)
    found = torch.isfinite(want_arc)
    assert found.any()
    torch.testing.assert_close(arc, want_arc, rtol=0, atol=0)
    torch.testing.assert_close(speed[found], want_speed[found], rtol=0, atol=0)
    torch.testing.assert_close(seconds[found], want_seconds[found], rtol=0, atol=0)
