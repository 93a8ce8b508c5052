"""Unit tests of the exporter's geometry: arcline paths through the devkit, bodies along paths, smoothing."""

from __future__ import annotations

import itertools
import math

import numpy as np
from nuscenes.map_expansion.arcline_path_utils import discretize_lane

from xhgp.synth.map_records import arcline_paths
from xhgp.synth.simulate import body_along_path, smooth_jumps
from xhgp.synth.tables import quaternion_from_yaw


def test_polyline_round_trips_through_the_devkit_discretisation():
    polyline = [(0.0, 0.0), (10.0, 0.0), (10.0, 5.0), (13.0, 9.0)]
    poses = np.asarray(discretize_lane(arcline_paths(polyline), resolution_meters=0.5))
    assert np.allclose(poses[0, :2], polyline[0]) and np.allclose(poses[-1, :2], polyline[-1], atol=1e-3)
    # every pose lies on one of the polyline's segments, with that segment's heading
    for x, y, yaw in poses:
        on = []
        for (x0, y0), (x1, y1) in itertools.pairwise(polyline):
            d = np.array([x1 - x0, y1 - y0])
            t = np.clip(np.dot([x - x0, y - y0], d) / d.dot(d), 0, 1)
            dist = np.hypot(*(np.array([x0, y0]) + t * d - [x, y]))
            on.append(dist < 1e-3 and abs(math.atan2(d[1], d[0]) - yaw) < 1e-6)
        assert any(on)


def test_zero_length_pieces_are_skipped():
    assert len(arcline_paths([(0, 0), (0, 0), (1, 0)])) == 1


def test_body_follows_the_bumper_path_round_a_corner():
    # The bumper drives east 10 m, then north 10 m (a sharp corner at (10, 0)), at 1 m per frame.
    front = np.array([[x, 0.0] for x in range(11)] + [[10.0, y] for y in range(1, 11)], dtype=float)
    centre, yaw = body_along_path(front, 0.0, 4.0)
    assert np.allclose(centre[0], [-2.0, 0.0]) and yaw[0] == 0.0  # straight back along the start heading
    assert np.allclose(yaw[-1], math.pi / 2)  # the whole body is round the corner
    assert np.all(np.abs(np.diff(yaw)) <= math.pi / 4 + 1e-9)  # it turns over frames, never in one jump
    assert np.all(
        np.linalg.norm(np.diff(centre, axis=0), axis=1) <= 1.0 + 1e-9
    )  # never faster than the bumper


def test_smooth_jumps_spreads_a_sideways_jump():
    xy = np.array([[i * 0.6, 0.0] for i in range(12)])
    xy[6:, 1] += 3.0  # a 3 m stripe switch between frames 5 and 6
    out = smooth_jumps(xy, max_step=1.1)
    assert np.all(np.linalg.norm(np.diff(out, axis=0), axis=1) <= 1.1 + 1e-9)
    assert np.allclose(out[:2], xy[:2]) and np.allclose(out[-2:], xy[-2:])


def test_quaternion_is_a_rotation_about_z():
    for yaw in (-3.0, -1.0, 0.0, 0.7, 3.1):
        w, x, y, z = quaternion_from_yaw(yaw)
        assert x == 0.0 and y == 0.0
        assert math.isclose(2 * math.atan2(z, w), yaw, abs_tol=1e-7)
