"""False stops: probability on stopping, and the most likely mode's speed, where the true car drives on."""

from __future__ import annotations

import math

import numpy as np
import pytest

from xhgp.metrics.false_stops import false_stops, speed_at_end, stopping_calibration


def straight(speed: float, decelerate_to: float | None = None) -> np.ndarray:
    """[12, 2] along +y at `speed` m/s (slowing linearly to `decelerate_to` by 6 s when given)."""
    v = np.full(12, speed) if decelerate_to is None else np.linspace(speed, decelerate_to, 12)
    return np.stack([np.zeros(12), np.cumsum(v * 0.5)], 1)


def test_speed_at_end_reads_the_last_step_in_any_frame():
    assert speed_at_end(straight(8.0)) == pytest.approx(8.0)
    shifted = straight(8.0) + np.array([100.0, -50.0])
    assert speed_at_end(shifted) == pytest.approx(8.0)


def test_only_moving_cars_count_and_each_figure_is_what_it_says():
    modes = np.stack([straight(10.0), straight(10.0, 0.0), straight(10.0, 0.5)])
    futures = np.stack([straight(10.0), straight(10.0), straight(2.0)])  # the third car is slow: left out
    p_top_moving = np.array([0.6, 0.3, 0.1])
    p_top_stopped = np.array([0.2, 0.7, 0.1])
    found = false_stops([modes, modes, modes], [p_top_moving, p_top_stopped, p_top_moving], futures)
    assert found.samples == 2
    assert found.stop_probability == pytest.approx(((0.3 + 0.1) + (0.7 + 0.1)) / 2)
    assert found.top_mode_stops == pytest.approx(0.5)
    assert found.top_speed_error == pytest.approx((0.0 + (0.0 - 10.0)) / 2)


def test_without_a_moving_car_the_figures_are_undefined():
    found = false_stops([straight(1.0)[None]], [np.ones(1)], straight(1.0)[None])
    assert found.samples == 0 and math.isnan(found.stop_probability)


def test_stopping_calibration_weighs_every_sample_against_whether_its_true_car_stopped():
    modes = np.stack([straight(10.0), straight(10.0, 0.0)])  # one driving mode, one stopping mode
    futures = np.stack([straight(10.0), straight(10.0, 0.0), straight(3.0)])
    probabilities = [np.array([0.8, 0.2]), np.array([0.4, 0.6]), np.array([1.0, 0.0])]
    found = stopping_calibration([modes] * 3, probabilities, futures)
    assert found.samples == 3
    assert found.stopping_predicted == pytest.approx((0.2 + 0.6 + 0.0) / 3)
    assert found.stopping_recorded == pytest.approx(1 / 3)
    assert found.stopping_brier == pytest.approx((0.2**2 + 0.4**2 + 0.0) / 3)


def test_a_model_that_slows_everywhere_predicts_more_stopping_than_is_recorded():
    modes = np.stack([straight(10.0), straight(10.0, 0.0)])
    futures = np.stack([straight(10.0)] * 3 + [straight(10.0, 0.0)])
    hedging = stopping_calibration([modes] * 4, [np.array([0.75, 0.25])] * 4, futures)
    slowing = stopping_calibration([modes] * 4, [np.array([0.4, 0.6])] * 4, futures)
    assert hedging.stopping_predicted == pytest.approx(hedging.stopping_recorded)
    assert slowing.stopping_predicted > slowing.stopping_recorded + 0.3
    assert slowing.stopping_brier > hedging.stopping_brier


def test_stopping_calibration_without_samples_is_undefined():
    found = stopping_calibration([], [], np.zeros((0, 12, 2)))
    assert found.samples == 0 and math.isnan(found.stopping_brier)
