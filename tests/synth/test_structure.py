"""Structure of the generated town: map topology and geometry, plausible motion, agents where they belong."""

from __future__ import annotations

import numpy as np
import shapely
from nuscenes.eval.common.utils import quaternion_yaw
from nuscenes.eval.prediction.splits import get_prediction_challenge_split
from pyquaternion import Quaternion
from shapely import ops

from xhgp.synth.agent_types import AGENT_TYPES

assert {t.category for t in AGENT_TYPES} == {
    "vehicle.car",
    "vehicle.truck",
    "vehicle.bus.rigid",
    "vehicle.motorcycle",
    "vehicle.bicycle",
    "human.pedestrian.adult",
}

MAX_ACCEL = {
    "vehicle.car": 10.0,
    "vehicle.truck": 8.0,
    "vehicle.bus.rigid": 8.0,
    "vehicle.motorcycle": 10.0,
    "vehicle.bicycle": 6.0,
    "human.pedestrian.adult": 5.0,
}  # m/s^2: about 1 g for motor vehicles
MAX_SPEED = {
    "vehicle.car": 20.0,
    "vehicle.truck": 16.0,
    "vehicle.bus.rigid": 16.0,
    "vehicle.motorcycle": 20.0,
    "vehicle.bicycle": 9.0,
    "human.pedestrian.adult": 3.0,
}  # m/s, physical limits in a 50 km/h town


def _centrelines(nusc_map):
    tokens = [r["token"] for r in nusc_map.lane + nusc_map.lane_connector]
    return tokens, nusc_map.discretize_lanes(tokens, 0.5)


def test_every_lane_and_connector_has_centreline_and_connectivity(small_map):
    tokens, lines = _centrelines(small_map)
    assert len(small_map.lane) > 20 and len(small_map.lane_connector) > 50
    for token in tokens:
        assert token in small_map.arcline_path_3 and token in small_map.connectivity
        assert len(lines[token]) >= 2
        for path in small_map.arcline_path_3[token]:
            assert path["radius"] > 0 and len(path["segment_length"]) == 3


def test_successor_lanes_join(small_map):
    tokens, lines = _centrelines(small_map)
    joins = 0
    for token in tokens:
        end = np.asarray(lines[token][-1][:2])
        for nxt in small_map.get_outgoing_lane_ids(token):
            start = np.asarray(lines[nxt][0][:2])
            assert np.hypot(*(end - start)) < 0.5, (token, nxt)
            assert token in small_map.get_incoming_lane_ids(nxt)
            joins += 1
    assert joins > len(tokens)  # connectors fan out at junctions


def test_every_map_polygon_is_valid(small_map):
    layers = [*small_map.non_geometric_polygon_layers, "lane_connector"]
    n = 0
    for layer in layers:
        for record in getattr(small_map, layer):
            for token in record.get("polygon_tokens", [record.get("polygon_token")]):
                assert small_map.extract_polygon(token).is_valid, (layer, record["token"])
                n += 1
    assert n > 300


def test_stop_lines_are_typed_and_linked(small_map):
    types = {s["stop_line_type"] for s in small_map.stop_line}
    assert {"TRAFFIC_LIGHT", "STOP_SIGN", "YIELD", "TURN_STOP", "PED_CROSSING"} <= types
    lights = {t["token"] for t in small_map.traffic_light}
    crossings = {c["token"] for c in small_map.ped_crossing}
    for s in small_map.stop_line:
        if s["stop_line_type"] == "TRAFFIC_LIGHT":
            assert s["traffic_light_tokens"] and set(s["traffic_light_tokens"]) <= lights
        if s["stop_line_type"] in ("TURN_STOP", "PED_CROSSING"):
            assert s["ped_crossing_tokens"] and set(s["ped_crossing_tokens"]) <= crossings
    assert any(r["is_intersection"] for r in small_map.road_segment)
    assert small_map.walkway and small_map.lane_divider and small_map.road_divider


def test_kinematics_are_plausible(small_nusc, small_helper):
    checked = 0
    vehicle_accels, lateral_accels = [], []
    for inst in small_nusc.instance:
        if inst["nbr_annotations"] < 3:
            continue
        ann = small_nusc.get("sample_annotation", inst["first_annotation_token"])
        category = ann["category_name"]
        while ann["next"]:
            ann = small_nusc.get("sample_annotation", ann["next"])
            v = small_helper.get_velocity_for_agent(inst["token"], ann["sample_token"])
            a = small_helper.get_acceleration_for_agent(inst["token"], ann["sample_token"])
            w = small_helper.get_heading_change_rate_for_agent(inst["token"], ann["sample_token"])
            assert v <= MAX_SPEED[category], (category, v)
            if np.isfinite(a):
                assert abs(a) <= MAX_ACCEL[category], (category, a)
                if category.startswith("vehicle."):
                    vehicle_accels.append(abs(a))
            if category.startswith("vehicle.") and v > 2.0:
                assert abs(w) < 2.0, (category, v, w)  # rad/s: a tight junction turn is well under this
                lateral_accels.append(abs(v * w))
            checked += 1
    assert checked > 1000
    assert np.percentile(vehicle_accels, 99) < 4.5  # emergency braking happens, but rarely
    # m/s^2: junction speeds are set for 3.5; measured from 0.5 s samples, turns peak a little higher.
    # 0.5 g is the upper end of ordinary urban driving.
    assert np.percentile(lateral_accels, 99) < 5.0
    # The rare peaks are cars entering a left-turn lane: SUMO opens it with a 3.2 m S-curve over 8 m.
    # Before the bodies followed their bumper's path, U-turns and lane-angle jumps reached 24-50 m/s^2.
    assert np.percentile(lateral_accels, 99.9) < 11.0
    assert max(lateral_accels) < 15.0


def _area(nusc_map, layer):
    polys = []
    for r in getattr(nusc_map, layer):
        polys += [nusc_map.extract_polygon(t) for t in r.get("polygon_tokens", [r.get("polygon_token")])]
    return ops.unary_union(polys)


def test_vehicles_on_drivable_area_pedestrians_on_roadway_only_at_crossings(small_nusc, small_map):
    drivable = _area(small_map, "drivable_area")
    # SUMO walks people in stripes across a crossing and over seams between walking areas and crossings:
    # on the roadway a pedestrian must be on or within 1.5 m of a crosswalk or walkway, never mid-road.
    crossings = _area(small_map, "ped_crossing").buffer(1.5)
    walkways = _area(small_map, "walkway").buffer(1.5)
    vehicles = np.array(
        [
            a["translation"][:2]
            for a in small_nusc.sample_annotation
            if a["category_name"].startswith("vehicle.")
        ]
    )
    people = np.array(
        [
            a["translation"][:2]
            for a in small_nusc.sample_annotation
            if a["category_name"].startswith("human.")
        ]
    )
    assert len(vehicles) > 1000 and len(people) > 200
    on_road = shapely.contains_xy(drivable, vehicles[:, 0], vehicles[:, 1])
    assert on_road.mean() >= 0.99
    ped_on_road = shapely.contains_xy(drivable, people[:, 0], people[:, 1])
    allowed = shapely.contains_xy(crossings, people[:, 0], people[:, 1]) | shapely.contains_xy(
        walkways, people[:, 0], people[:, 1]
    )
    assert (ped_on_road & ~allowed).mean() <= 0.01
    strictly_crossing = shapely.contains_xy(_area(small_map, "ped_crossing"), people[:, 0], people[:, 1])
    assert strictly_crossing.mean() > 0.01  # people really cross


def test_boxes_follow_the_devkit_conventions(small_nusc):
    for ann in small_nusc.sample_annotation[::50]:
        w, length, h = ann["size"]
        assert length >= w > 0 and h > 0  # size is [width, length, height]
        q = Quaternion(ann["rotation"])
        assert abs(q.norm - 1.0) < 1e-6 and -np.pi <= quaternion_yaw(q) <= np.pi
        assert "_" not in ann["token"] and "_" not in ann["instance_token"]


def test_every_split_token_has_two_seconds_past_and_six_seconds_future(small_town, small_helper):
    for split in ("train", "train_val", "val", "mini_train", "mini_val"):
        for token in get_prediction_challenge_split(split, dataroot=str(small_town)):
            instance, sample = token.split("_")
            assert len(small_helper.get_future_for_agent(instance, sample, 6, True)) == 12
            assert len(small_helper.get_past_for_agent(instance, sample, 2, True)) == 4
            assert small_helper.get_sample_annotation(instance, sample)["category_name"].startswith(
                "vehicle."
            )


def test_no_lane_change_teleports(small_nusc):
    """SUMO's default lane change is a 3.2 m sideways jump in one step; the town uses timed lane changes."""
    lateral = []
    for inst in small_nusc.instance:
        ann = small_nusc.get("sample_annotation", inst["first_annotation_token"])
        if not ann["category_name"].startswith("vehicle."):
            continue
        track = [ann]
        while ann["next"]:
            ann = small_nusc.get("sample_annotation", ann["next"])
            track.append(ann)
        if len(track) < 2:
            continue
        xy = np.array([a["translation"][:2] for a in track])
        yaw = np.unwrap([quaternion_yaw(Quaternion(a["rotation"])) for a in track])
        mid = (yaw[:-1] + yaw[1:]) / 2
        step = np.diff(xy, axis=0)
        lateral.append(np.abs(step[:, 0] * np.sin(mid) - step[:, 1] * np.cos(mid)))
    lateral = np.concatenate(lateral)
    assert np.percentile(lateral, 99.9) < 1.0
    assert lateral.max() < 3.0
