"""benchmarks/residual_corrections.py: the cosine and size of a correction against the servo's action (pure)."""

from __future__ import annotations

import math

import numpy as np
import pytest


@pytest.fixture(scope="module")
def bench(load_benchmark):
    return load_benchmark("residual_corrections")


def test_an_opposing_correction_has_cosine_minus_one_and_its_scaled_size(bench):
    servo = np.array([[1.0, 0.0, 0.0, 0.0, 0.2, 0.0, 1.0], [0.0, 0.5, 0.0, 0.0, 0.0, -0.1, -1.0]])
    correction = np.array([[-1.0, 0.0, 0.0, 0.0, -0.5, 0.0], [0.0, -0.5, 0.0, 0.0, 0.0, 1.0]])
    stats = bench.correction_stats(servo, correction, 0.3)
    assert stats["translation"]["cosine"] == pytest.approx(-1.0)
    assert stats["translation"]["size"] == pytest.approx(0.3 * 0.75)
    assert stats["rotation"]["cosine"] == pytest.approx(-1.0)
    assert stats["rotation"]["size"] == pytest.approx(0.3 * 0.75)


def test_steps_where_either_is_zero_are_left_out_of_the_cosine(bench):
    servo = np.array([[1.0, 0, 0, 0, 0, 0, 1], [0, 0, 0, 0, 0, 0, 1]])
    correction = np.array([[0, 1.0, 0, 0, 0, 0], [1.0, 0, 0, 0, 0, 0]])
    stats = bench.correction_stats(servo, correction, 0.5)
    assert stats["translation"]["cosine"] == pytest.approx(0.0)  # only the first step counts
    assert math.isnan(stats["rotation"]["cosine"])
    assert stats["rotation"]["size"] == 0.0


def test_the_opposing_correction_points_against_each_servo_input_with_size_k(bench):
    servo = np.array([0.0, 3.0, -4.0, 0.0, 0.0, 0.0, 1.0])
    c = bench.opposing_correction(servo, 0.5)
    assert np.allclose(c[:3], [0.0, -0.3, 0.4]) and np.array_equal(c[3:], np.zeros(3))
    stats = bench.correction_stats(servo[None], c[None], 1.0)
    assert stats["translation"]["cosine"] == pytest.approx(-1.0) and math.isnan(stats["rotation"]["cosine"])
