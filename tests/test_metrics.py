"""Tests of snakelab.metrics: hand values, NaN handling, SciPy oracles, symmetry."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from snakelab.metrics import (
    angle_errors,
    error_summary,
    finite_median,
    geodesic_errors,
    median_error_per_axis_deg,
    median_error_per_segment_deg,
    median_geodesic_error_deg,
    median_rotational_error_deg,
    wrap_angle,
)

D = np.radians
euler = st.tuples(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))


def test_finite_median_ignores_nan():
    assert finite_median([1.0, np.nan, 3.0]) == 2.0
    assert np.isnan(finite_median([np.nan]))


def test_wrap_angle_hand_values():
    np.testing.assert_allclose(wrap_angle([0, np.pi, -np.pi, 3 * np.pi / 2, -3 * np.pi / 2]),
                               [0, np.pi, np.pi, -np.pi / 2, np.pi / 2])
    assert np.isnan(wrap_angle(np.nan))


@given(st.floats(-50, 50, allow_nan=False))
def test_wrap_angle_keeps_the_direction(a):
    w = wrap_angle(a)
    assert -np.pi < w <= np.pi
    np.testing.assert_allclose([np.cos(w), np.sin(w)], [np.cos(a), np.sin(a)], atol=1e-9)


def test_angle_errors_wrap_around():
    est = D([[179.0, 10.0, -170.0]])
    true = D([[-179.0, 30.0, 175.0]])
    np.testing.assert_allclose(np.degrees(angle_errors(est, true)), [[2.0, 20.0, 15.0]])
    # the error of a 180-degree flip is 180, the largest possible
    np.testing.assert_allclose(np.degrees(angle_errors(D([[90.0, 0, 0]]), D([[-90.0, 0, 0]]))),
                               [[180.0, 0, 0]])


def test_median_errors_hand_computed():
    true = np.zeros((2, 2, 3))
    est = D(np.array([[[1, 2, 3], [4, 5, 6]], [[7, 8, 9], [10, 11, 360 - 12]]], float))
    # pooled: |errors| 1..12 -> median 6.5
    assert median_rotational_error_deg(est, true) == pytest.approx(6.5)
    # per axis: alpha {1,4,7,10} -> 5.5, beta {2,5,8,11} -> 6.5, gamma {3,6,9,12} -> 7.5
    np.testing.assert_allclose(median_error_per_axis_deg(est, true), [5.5, 6.5, 7.5])
    # per segment: seg0 {1,2,3,7,8,9} -> 5, seg1 {4,5,6,10,11,12} -> 8
    np.testing.assert_allclose(median_error_per_segment_deg(est, true), [5.0, 8.0])


def test_metrics_skip_nan_rows():
    true = np.zeros((3, 3))
    est = D(np.array([[1.0, 1.0, 1.0], [np.nan] * 3, [3.0, 3.0, 3.0]]))
    assert median_rotational_error_deg(est, true) == pytest.approx(2.0)
    assert np.isnan(geodesic_errors(est, true)[1])
    s = error_summary(est, true)
    assert s["n_missing"] == 1 and s["n_estimated"] == 2
    assert np.isnan(median_rotational_error_deg(np.full((2, 3), np.nan), true[:2]))


def test_geodesic_error_matches_scipy():
    rng = np.random.default_rng(3)
    a = Rotation.random(200, random_state=rng).as_euler("ZYX")
    b = Rotation.random(200, random_state=rng).as_euler("ZYX")
    ref = (Rotation.from_euler("ZYX", a).inv() * Rotation.from_euler("ZYX", b)).magnitude()
    np.testing.assert_allclose(geodesic_errors(a, b), ref, atol=1e-9)
    # a pure rotation about z by 7 deg, wrapped across +-180 in alpha
    assert median_geodesic_error_deg(D([[177.0, 0, 0]]), D([[-176.0, 0, 0]])) == pytest.approx(7.0)


def test_metrics_reject_bad_shapes():
    with pytest.raises(ValueError, match="E_est must have shape"):
        angle_errors(np.zeros((4, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="same shape"):
        angle_errors(np.zeros((4, 3)), np.zeros((5, 3)))
    with pytest.raises(ValueError, match="n_seg"):
        median_error_per_segment_deg(np.zeros(3), np.zeros(3))



@given(euler, euler)
def test_error_metrics_are_symmetric_and_bounded(a, b):
    a, b = np.array([a]), np.array([b])
    ea, eb = angle_errors(a, b), angle_errors(b, a)
    np.testing.assert_allclose(ea, eb, atol=1e-12)
    assert np.all(ea >= 0) and np.all(ea <= np.pi)
    g = geodesic_errors(a, b)
    np.testing.assert_allclose(g, geodesic_errors(b, a), atol=1e-9)
    assert 0 <= g[0] <= np.pi + 1e-12
    assert geodesic_errors(a, a)[0] == pytest.approx(0, abs=1e-7)
