"""Each edit on tiny hand-built Scenes, with exact expected results."""

from __future__ import annotations

import numpy as np
import pytest

from dsl.context import EditFailed
from dsl.placement import point_on_future
from tests import scene_builders as sb
from tests.dsl.helpers import run_edit
from xhgp.graph import build_heterograph
from xhgp.graph_schema import P2V, V2L, V2V


def _pairs(graph, et):
    return {tuple(e) for e in graph[et].edge_index.t().tolist()}


def test_insert_ten_metres_ahead_on_the_focal_lane_gets_the_paper_edges():
    s = run_edit(
        sb.straight_road(),
        "op: insert_agent\nid: parked\ncategory: vehicle.car\n"
        "placement: {ahead_of: {agent: focal, distance: 10 m, along: lane}}\n",
    )
    new = s.agents[-1]
    np.testing.assert_allclose(new.position, [0.0, 10.0], atol=1e-9)
    assert new.instance_token == "parked" and new.size == (1.9, 4.6, 1.6)
    assert np.all(new.history[:, 2:] == 0) and np.all(new.history[:, :2] == new.position)  # stopped
    g = build_heterograph(s)
    assert {(0, 1), (1, 0)} <= _pairs(g, V2V)
    assert {j for i, j in _pairs(g, V2L) if i == 1} == {0, 1}  # 1 m and 0 m away; lane 2 starts 20 m ahead
    assert "insert_agent" in s.provenance[-1]


def test_insert_with_constant_speed_has_consistent_kinematics():
    s = run_edit(
        sb.straight_road(),
        "op: insert_agent\ncategory: vehicle.bicycle\n"
        "placement: {at: {x: 3, y: 5, yaw: 0 deg}}\nmotion: {constant_speed: 18 km/h}\n",
    )
    a = s.agents[-1]
    np.testing.assert_allclose(a.history[:, 1], [-5.0, -2.5, 0.0, 2.5, 5.0])  # 5 m/s for 2 s, now at y = 5
    np.testing.assert_allclose(a.history[1:, 2], 5.0)
    np.testing.assert_allclose(a.history[:, 3], 0.0, atol=1e-9)
    assert a.size == (0.65, 1.8, 1.7)


def test_insert_in_the_agent_frame_and_global_frame():
    base = sb.scene([], [sb.agent("car", 10.0, 0.0, heading=np.pi / 2)])  # facing left (-x)
    s = run_edit(
        base, "op: insert_agent\ncategory: vehicle.car\nplacement: {at: {x: 0, y: 6, frame: 'agent:car'}}\n"
    )
    np.testing.assert_allclose(s.agents[-1].position, [4.0, 0.0], atol=1e-9)  # 6 m ahead of it
    g = np.asarray(base.to_global(np.array([2.0, 3.0])))
    s = run_edit(
        base,
        f"op: insert_agent\ncategory: vehicle.car\nplacement: {{at: {{x: {g[0]!r}, y: {g[1]!r}, frame: global}}}}\n",
    )
    np.testing.assert_allclose(s.agents[-1].position, [2.0, 3.0], atol=1e-9)


def test_removed_agent_leaves_no_node_and_no_edge():
    base = sb.scene([], [sb.agent("a1", 5, 0), sb.agent("p1", 0, 5, "human.pedestrian.adult")])
    s = run_edit(base, "op: remove_agents\nagents: {category: 'human.*'}\n")
    g = build_heterograph(s)
    assert g["pedestrian"].num_nodes == 0 and g[P2V].edge_index.shape[1] == 0
    assert [a.instance_token for a in s.agents] == ["a1"]


def test_cross_path_of_really_crosses_at_the_given_time():
    bike = sb.agent("bike", -15.0, 20.0, "vehicle.bicycle", speed=5.0, heading=-np.pi / 2)  # riding east
    moved = {}
    s = run_edit(
        sb.scene([], [bike]),
        "op: modify_trajectory\nagents: {category: vehicle.bicycle}\n"
        "cross_path_of: {agent: focal, at: 3 s}\n",
        moved=moved,
    )
    b = s.agents[0]
    vel = (b.history[-1, :2] - b.history[-2, :2]) / 0.5
    target, _ = point_on_future(s, 3.0)
    np.testing.assert_allclose(b.position + 3.0 * vel, target, atol=1e-9)
    np.testing.assert_allclose(vel, [5.0, 0.0], atol=1e-9)  # its speed and heading are kept
    np.testing.assert_array_equal(b.history[:, 2:], bike.history[:, 2:])  # a translation keeps the kinematics
    assert moved == {"bike": 0}


def test_cross_path_of_with_retime_stays_on_the_agents_own_path():
    # a bike riding east along y = 20 towards the focal path (x = 0), 15 m away at 5 m/s: it would cross at 3 s
    lanes = [
        *sb.straight_road().lanes,
        sb.lane(3, (-30, 20), (-11, 20), successors=(4,)),
        sb.lane(4, (-10, 20), (9, 20)),
    ]
    bike = sb.agent("bike", -15.0, 20.0, "vehicle.bicycle", speed=5.0, heading=-np.pi / 2)
    s = run_edit(
        sb.scene(lanes, [bike]),
        "op: modify_trajectory\nagents: {token: bike}\n"
        "cross_path_of: {agent: focal, at: 2 s, method: retime}\n",
    )
    b = s.agents[0]
    np.testing.assert_allclose(b.position, bike.position)  # where it is now is kept
    np.testing.assert_allclose(b.history[:, 1], 20.0, atol=1e-9)  # on its own lane, not moved sideways
    np.testing.assert_allclose(b.history[1:, 2], 7.5, atol=1e-9)  # 15 m to the crossing in 2 s
    np.testing.assert_allclose(b.history[:, 0], -15.0 + 7.5 * np.arange(-4, 1) * 0.5, atol=1e-9)
    assert "retimed along its own path to 7.5 m/s" in s.provenance[-1]


def test_cross_path_of_with_retime_needs_a_path_that_crosses():
    lanes = [*sb.straight_road().lanes, sb.lane(3, (-30, 20), (-11, 20))]  # ends before the focal path
    bike = sb.agent("bike", -25.0, 20.0, "vehicle.bicycle", speed=5.0, heading=np.pi / 2)  # riding west, away
    with pytest.raises(EditFailed):
        run_edit(
            sb.scene(lanes, [bike]),
            "op: modify_trajectory\nagents: {token: bike}\n"
            "cross_path_of: {agent: focal, at: 2 s, method: retime}\n",
        )


def test_identity_changes_keep_the_agent_object_and_do_not_mark_it_moved():
    base = sb.scene(sb.straight_road().lanes, [sb.agent("car", 3.0, 10.0, speed=4.0)])
    moved = {}
    s = run_edit(
        base,
        "op: modify_trajectory\nagents: {token: car}\nshift: {x: 0 m, y: 0 m}\nrotate: 0 deg\n"
        "scale_speed: 1\nshift_time: 0 s\n",
        moved=moved,
    )
    assert s.agents[0] is base.agents[0] and moved == {}


def test_placement_distances_are_measured_from_the_agent():
    focal = sb.agent("focal", 0.4, 0.3)  # not on a lane pose: 0.4 m to the side, between two poses
    base = sb.scene(sb.straight_road().lanes, [], sb.focal())
    base = type(base)(
        **{**base.__dict__, "focal": type(base.focal)(**{**base.focal.__dict__, "history": focal.history})}
    )
    for key, sign in (("ahead_of", 1), ("behind", -1)):
        s = run_edit(
            base,
            f"op: insert_agent\nid: c\ncategory: vehicle.car\nplacement: {{{key}: {{agent: focal, distance: 8 m}}}}\n",
        )
        # along the lane (x = 0) from the agent's projection onto it (y = 0.3)
        np.testing.assert_allclose(s.agents[-1].position, [0.0, 0.3 + sign * 8.0], atol=1e-9)


def test_cross_path_of_a_standing_agent_is_an_error():
    with pytest.raises(EditFailed):
        run_edit(
            sb.scene([], [sb.agent("bike", -15, 20, "vehicle.bicycle")]),
            "op: modify_trajectory\nagents: {token: bike}\ncross_path_of: {agent: focal, at: 3 s}\n",
        )


def test_shift_rotate_scale_and_retime():
    car = sb.agent("car", 0.0, 10.0, speed=4.0)
    s = run_edit(
        sb.scene([], [car]), "op: modify_trajectory\nagents: {token: car}\nshift: {x: 2 m, y: -1 m}\n"
    )
    np.testing.assert_allclose(s.agents[0].history[:, :2], car.history[:, :2] + [2.0, -1.0])
    s = run_edit(sb.scene([], [car]), "op: modify_trajectory\nagents: {token: car}\nrotate: 90 deg\n")
    np.testing.assert_allclose(
        s.agents[0].history[0, :2], [8.0, 10.0], atol=1e-9
    )  # 8 m behind becomes 8 m right
    np.testing.assert_allclose(s.agents[0].history[-1, 2], 4.0)
    s = run_edit(sb.scene([], [car]), "op: modify_trajectory\nagents: {token: car}\nscale_speed: 0.5\n")
    np.testing.assert_allclose(s.agents[0].history[1:, 2], 2.0)
    s = run_edit(sb.scene([], [car]), "op: modify_trajectory\nagents: {token: car}\nshift_time: 1 s\n")
    np.testing.assert_allclose(s.agents[0].position, [0.0, 6.0], atol=1e-9)  # 1 s late: where it was 1 s ago
    s = run_edit(sb.scene([], [car]), "op: modify_trajectory\nagents: {token: car}\nshift_time: -1 s\n")
    np.testing.assert_allclose(s.agents[0].position, [0.0, 14.0], atol=1e-9)  # 1 s early, at its 4 m/s


def test_drop_lanes_by_id_radius_and_on_the_focal_path():
    road = sb.straight_road()
    s = run_edit(road, "op: drop_lanes\nids: [1]\n")
    assert [n.node_id for n in s.lanes] == [0, 1] and s.lanes[0].successors == ()
    s = run_edit(road, "op: drop_lanes\nradius: {distance: 5 m}\n")
    assert len(s.lanes) == 2  # node 0 passes the focal agent
    labelled = sb.scene(road.lanes, traversal=sb.Traversal((0,), (0, 1, 2), ((0, 1), (1, 2))))
    s = run_edit(labelled, "op: drop_lanes\non_focal_path: {first: 2}\n")
    assert len(s.lanes) == 1 and s.lanes[0].poses[0, 1] == pytest.approx(30.0)
    assert run_edit(labelled, "op: drop_lanes\non_focal_path: all\n").lanes == ()
    with pytest.raises(EditFailed):
        run_edit(road, "op: drop_lanes\nids: [7]\n")


def _many_lanes(n=200):
    return sb.scene([sb.lane(i, (i * 4.0, 0), (i * 4.0, 10)) for i in range(n)])


def test_lane_recall_removes_the_expected_fraction_and_is_reproducible():
    scene = _many_lanes()
    kept = [len(run_edit(scene, "op: lane_recall\nrecall: 80 %\n", variant=f"v{k}").lanes) for k in range(20)]
    assert abs(np.mean(kept) / 200 - 0.8) < 0.02
    a = run_edit(scene, "op: lane_recall\nrecall: 0.8\n", seed=5)
    b = run_edit(scene, "op: lane_recall\nrecall: 0.8\n", seed=5)
    c = run_edit(scene, "op: lane_recall\nrecall: 0.8\n", seed=6)
    assert [n.source_token for n in a.lanes] == [n.source_token for n in b.lanes]
    assert [n.source_token for n in a.lanes] != [n.source_token for n in c.lanes]
    assert len(run_edit(scene, "op: lane_recall\nrecall: 0\n").lanes) == 0
    assert len(run_edit(scene, "op: lane_recall\nrecall: 1\n").lanes) == 200


def test_agent_recall_masks_the_expected_fraction_of_interacting_agents():
    agents = [sb.agent(f"a{i}", (i % 10) - 5.0, i // 10 - 5.0) for i in range(100)] + [
        sb.agent("far", 40, 40)
    ]
    scene = sb.scene([], agents)
    fractions = []
    for k in range(10):
        s = run_edit(scene, "op: agent_recall\nrecall: 0.6\n", variant=f"v{k}")
        frames = sum(int(a.history_mask.sum()) for a in s.agents if a.instance_token != "far")
        fractions.append(frames / 500)
        assert next(a for a in s.agents if a.instance_token == "far").history_mask.all()  # not interacting
    assert abs(np.mean(fractions) - 0.6) < 0.03
    s1 = run_edit(scene, "op: agent_recall\nrecall: 0.6\n", seed=2)
    s2 = run_edit(scene, "op: agent_recall\nrecall: 0.6\n", seed=2)
    assert all(
        np.array_equal(a.history_mask, b.history_mask) for a, b in zip(s1.agents, s2.agents, strict=True)
    )


def test_history_noise_is_seeded_gaussian():
    scene = sb.scene([], [sb.agent(f"a{i}", i, 30.0) for i in range(200)])
    s = run_edit(scene, "op: history_noise\nstd: 30 cm\n", seed=1)
    d = np.concatenate(
        [b.history[:, :2] - a.history[:, :2] for a, b in zip(scene.agents, s.agents, strict=True)]
    )
    assert abs(d.std() - 0.3) < 0.02 and abs(d.mean()) < 0.02
    again = run_edit(scene, "op: history_noise\nstd: 30 cm\n", seed=1)
    assert all(np.array_equal(a.history, b.history) for a, b in zip(s.agents, again.agents, strict=True))
    np.testing.assert_array_equal(s.focal.history, scene.focal.history)  # the focal agent is left alone


def test_drop_edges_acts_on_the_graph():
    scene = sb.scene(
        [], [sb.agent("p", 0, 5, "human.pedestrian.adult"), sb.agent("q", 0, 6, "human.pedestrian.adult")]
    )
    graph, line = run_edit(build_heterograph(scene), "op: drop_edges\nrelation: p2v\n")
    assert graph[P2V].edge_index.shape[1] == 0 and "dropped 2 of 2 p2v" in line


def _with_crosswalk(y0: float, y1: float):
    """The straight road with its poses between y0 and y1 flagged ped_crossing."""
    from dataclasses import replace

    s = sb.straight_road()
    lanes = []
    for node in s.lanes:
        flags = node.flags.copy()
        flags[:, 2] = (node.poses[:, 1] >= y0) & (node.poses[:, 1] <= y1)
        lanes.append(replace(node, flags=flags))
    return replace(s, lanes=tuple(lanes))


def test_on_crosswalk_puts_a_walker_where_the_lane_ahead_crosses_it_facing_across():
    scene = _with_crosswalk(22.0, 25.0)
    edit = "op: insert_agent\nid: walker\ncategory: human.pedestrian.adult\nplacement: {on_crosswalk: {agent: focal%s}}\n"
    right = run_edit(scene, edit % "").agents[-1]
    np.testing.assert_allclose(
        right.position, [0.0, 22.0], atol=1e-9
    )  # the first flagged pose along the lane
    assert right.current_heading == pytest.approx(np.pi / 2)  # from the right (+x), facing left (-x)
    left = run_edit(scene, edit % ", from: left").agents[-1]
    assert left.current_heading == pytest.approx(-np.pi / 2)
    with pytest.raises(EditFailed):
        run_edit(scene, edit % ", within: 15 m")  # the crosswalk is 22 m ahead
    with pytest.raises(EditFailed):
        run_edit(sb.straight_road(), edit % "")  # no crosswalk at all


def test_drop_lanes_at_random_away_from_the_recorded_path():
    from dsl.edits.lane_nodes import distance_to_recorded_path

    junction = sb.t_junction()  # the focal agent drives straight up x = 0 to y = 30
    np.testing.assert_allclose(
        distance_to_recorded_path(np.array([[3.0, 10.0], [0.0, 40.0], [0.0, -4.0]]), junction),
        [3.0, 10.0, 4.0],
    )
    far = {2, 4}  # the two roads beyond the connectors: 9 m and more from the path; 0, 1 and 3 touch it
    drawn = set()
    for seed in range(12):
        s = run_edit(junction, "op: drop_lanes\nrandom: {count: 1, farther_than: 5 m}\n", seed=seed)
        [gone] = {n.source_token for n in junction.lanes} - {n.source_token for n in s.lanes}
        drawn.add(next(n.node_id for n in junction.lanes if n.source_token == gone))
        again = run_edit(junction, "op: drop_lanes\nrandom: {count: 1, farther_than: 5 m}\n", seed=seed)
        assert [n.source_token for n in again.lanes] == [n.source_token for n in s.lanes]  # seeded
    assert drawn == far  # each far node drawn on some seed, no other ever
    both = run_edit(junction, "op: drop_lanes\nrandom: {count: 2, farther_than: 5 m}\n")
    assert len(both.lanes) == 3
    with pytest.raises(EditFailed, match="0 lane nodes lie farther than 10 m"):
        run_edit(junction, "op: drop_lanes\nrandom: {count: 1, farther_than: 10 m}\n")


def test_the_nodes_of_the_one_lane_node_scenario_are_far_from_the_recorded_path(demo_extractor):
    from dsl.edits.lane_nodes import distance_to_recorded_path

    scene = demo_extractor.scene("ea9a9914e4e0efb8c1271f6f34121266_04f4487d336a5b846613d8458dc5e9f5")
    for node in (8, 22, 42, 56):  # scenarios/robustness/one_lane_node_dropped.yaml: "more than 15 m"
        assert distance_to_recorded_path(scene.lanes[node].poses[:, :2], scene).min() > 15.0, node
