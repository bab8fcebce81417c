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
)

D = np.radians
euler = st.tuples(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))


def test_finite_median_ignores_nan():
    assert finite_median([1.0, np.nan, 3.0]) == 2.0
    assert np.isnan(finite_median([np.nan]))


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


# ---------------------------------------------------------------- p95, positions

from snakelab.metrics import (  # noqa: E402
    end_positions,
    finite_percentile,
    position_errors,
)
from snakelab.robot import Robot  # noqa: E402

configs_3 = st.lists(st.tuples(st.floats(-1.5, 1.57), st.floats(-3.1, 3.1)), min_size=3, max_size=3)


def test_finite_percentile_hand_values_and_range():
    assert finite_percentile(np.arange(101.0), 95) == pytest.approx(95.0)
    assert finite_percentile([np.nan, 2.0], 95) == 2.0
    assert np.isnan(finite_percentile([np.nan], 50))
    with pytest.raises(ValueError, match=r"q must be a percentile in \[0, 100\]"):
        finite_percentile([1.0], 101)


def test_summary_has_the_geodesic_95th_percentile_per_segment():
    true = np.zeros((100, 2, 3))
    est = np.zeros((100, 2, 3))
    est[:, 0, 2] = D(np.arange(100.0) / 10)       # segment 1: 0.0 .. 9.9 deg about x
    est[:, 1, 0] = D(np.arange(100.0))            # segment 2: 0 .. 99 deg about z
    s = error_summary(est, true)
    np.testing.assert_allclose(s["per_segment_geodesic_p95"], [np.percentile(np.arange(100) / 10, 95),
                                                               np.percentile(np.arange(100.0), 95)])
    assert s["geodesic_p95"] == pytest.approx(np.percentile(np.r_[np.arange(100) / 10, np.arange(100.0)], 95))


@given(configs_3)
def test_end_positions_round_trip_the_robot(cfg):
    robot = Robot()
    cfg = np.array(cfg)
    E = robot.euler_targets(cfg)
    np.testing.assert_allclose(end_positions(E, robot), robot.shape(cfg).end_positions, atol=1e-9)


def test_exact_estimates_have_zero_position_error():
    robot = Robot()
    cfg = np.random.default_rng(0).uniform([0.8, -3.0], [1.57, 3.0], (20, 3, 2))
    E = robot.euler_targets(cfg)
    np.testing.assert_allclose(position_errors(E, E, robot), 0.0, atol=1e-15)


def test_a_distal_bend_gives_the_hand_computed_tip_distance():
    # straight robot; the estimate bends segment 3 by phi in the x-z plane (R_3 = Ry(phi)):
    # its end moves from (0, 0, L) above its base to L / phi (1 - cos phi, 0, sin phi)
    robot = Robot()
    L, phi = 0.03, 0.2
    est = np.zeros((1, 3, 3))
    est[0, 2, 1] = phi                              # ZYX [0, phi, 0] = Ry(phi)
    err = position_errors(est, np.zeros((1, 3, 3)), robot)
    expected = L / phi * np.hypot(1 - np.cos(phi), phi - np.sin(phi))
    np.testing.assert_allclose(err, [[0.0, 0.0, expected]], atol=1e-12)
    s = error_summary(est, np.zeros((1, 3, 3)), robot)
    assert s["tip_error_mm"] == pytest.approx(1e3 * expected)
    assert s["tip_error_pct_of_length"] == pytest.approx(100 * expected / 0.09)
    assert s["per_segment_position_mm"][:2] == [0.0, 0.0]


def test_a_proximal_error_moves_every_distal_end():
    robot = Robot()
    est = np.zeros((1, 3, 3))
    est[0, :, 1] = 0.1                              # segment 1 bent, 2 and 3 straight after it
    err = position_errors(est, np.zeros((1, 3, 3)), robot)[0]
    assert 0 < err[0] < err[1] < err[2]


def test_a_missing_segment_makes_itself_and_its_distal_ends_nan():
    robot = Robot()
    E = robot.euler_targets(np.tile([1.2, 0.4], (2, 3, 1)))
    est = E.copy()
    est[0, 1] = np.nan
    err = position_errors(est, E, robot)
    assert err[0, 0] == pytest.approx(0.0, abs=1e-15)
    assert np.isnan(err[0, 1:]).all() and np.all(err[1] < 1e-12)
    s = error_summary(est, E, robot)
    assert s["tip_error_mm"] == pytest.approx(0.0, abs=1e-9)   # the frame with a tip


def test_position_errors_check_their_input():
    robot = Robot()
    with pytest.raises(TypeError, match="robot must be a snakelab.robot.Robot"):
        position_errors(np.zeros((1, 3, 3)), np.zeros((1, 3, 3)), "robot")
    with pytest.raises(ValueError, match=r"E_est must have shape \(\.\.\., 3, 3\)"):
        position_errors(np.zeros((1, 2, 3)), np.zeros((1, 2, 3)), robot)
    with pytest.raises(ValueError, match="must have the same shape"):
        position_errors(np.zeros((1, 3, 3)), np.zeros((2, 3, 3)), robot)
