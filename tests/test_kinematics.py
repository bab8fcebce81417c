"""snakelab.kinematics: rotations (eqs. 2-5), ZYX Euler angles (eqs. 6-9), backbone arcs,
joint space and Jacobians, checked against scipy, finite differences and geometry."""

import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from snakelab import kinematics as kin

HALF_PI = np.pi / 2
theta_Ls = st.floats(-HALF_PI, HALF_PI, allow_nan=False)
deltas = st.floats(-10.0, 10.0, allow_nan=False)
seeds = st.integers(0, 2**32 - 1)


def wrap(a):
    """Angle difference wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def random_configs(rng, shape, n_seg=3, max_bend=np.pi):
    theta = HALF_PI - rng.uniform(0.0, max_bend, shape + (n_seg,))
    delta = rng.uniform(-np.pi, np.pi, shape + (n_seg,))
    return np.stack([theta, delta], -1)


def vee(W):
    """Vector of a skew-symmetric matrix (batched)."""
    return np.stack([W[..., 2, 1], W[..., 0, 2], W[..., 1, 0]], -1)


# ------------------------------------------------------------ oracles: scipy Rotation

@pytest.mark.parametrize("fn, axis", [(kin.rot_x, 0), (kin.rot_y, 1), (kin.rot_z, 2)])
def test_elementary_rotations_match_scipy(fn, axis):
    a = np.random.default_rng(1).uniform(-4, 4, 50)
    rotvec = np.zeros((50, 3))
    rotvec[:, axis] = a
    np.testing.assert_allclose(fn(a), Rotation.from_rotvec(rotvec).as_matrix(), atol=1e-14)


def test_euler_zyx_matches_scipy_on_random_rotations():
    R = Rotation.random(2000, rng=np.random.default_rng(2))
    e = kin.euler_zyx(R.as_matrix())
    ref = R.as_euler("ZYX")
    assert e.shape == (2000, 3)
    np.testing.assert_allclose(wrap(e - ref), 0.0, atol=1e-12)
    np.testing.assert_allclose(e[:, 1], ref[:, 1], atol=1e-12)


def test_rotation_from_euler_matches_scipy():
    rng = np.random.default_rng(3)
    e = np.column_stack([rng.uniform(-np.pi, np.pi, 500), rng.uniform(-HALF_PI, HALF_PI, 500),
                         rng.uniform(-np.pi, np.pi, 500)])
    np.testing.assert_allclose(kin.rotation_from_euler_zyx(e),
                               Rotation.from_euler("ZYX", e).as_matrix(), atol=1e-14)


def test_segment_rotation_is_eq2_as_scipy_composition():
    rng = np.random.default_rng(4)
    theta, delta = HALF_PI - rng.uniform(0, np.pi, 300), rng.uniform(-np.pi, np.pi, 300)
    # Rz(-delta) Ry(theta0 - theta_L) Rz(-delta)^T as intrinsic Z-Y-Z angles
    ref = Rotation.from_euler("ZYZ", np.column_stack([-delta, HALF_PI - theta, delta]))
    np.testing.assert_allclose(kin.segment_rotation(theta, delta), ref.as_matrix(), atol=1e-14)


def test_segment_rotation_equals_companion_eq6():
    rng = np.random.default_rng(5)
    t, d = HALF_PI - rng.uniform(0, np.pi, 200), rng.uniform(-np.pi, np.pi, 200)
    ct, st_, cd, sd = np.cos(t), np.sin(t), np.cos(d), np.sin(d)
    # companion eq. (6); the extracted (2,1) entry lost its minus sign (R is symmetric
    # in its upper-left block for a pure bend: R12 = R21)
    eq6 = np.array([[cd**2 * st_ + sd**2, -cd * sd * st_ + sd * cd, cd * ct],
                    [-cd * sd * st_ + sd * cd, sd**2 * st_ + cd**2, -sd * ct],
                    [-cd * ct, sd * ct, st_]])
    np.testing.assert_allclose(kin.segment_rotation(t, d), np.moveaxis(eq6, -1, 0), atol=1e-14)


def test_chain_matches_products_of_scipy_rotations():
    rng = np.random.default_rng(6)
    configs = random_configs(rng, (40,), n_seg=4)
    out = kin.chain(configs)
    assert out.shape == (40, 4, 3, 3)
    for n in range(40):
        acc = Rotation.identity()
        for k in range(4):
            theta, delta = configs[n, k]
            local = Rotation.from_euler("ZYZ", [-delta, HALF_PI - theta, delta])
            acc = acc * local  # R^0_k = R^0_{k-1} R^{k-1}_k, eq. (5)
            np.testing.assert_allclose(out[n, k], acc.as_matrix(), atol=1e-13)


def test_chain_of_one_segment_is_the_segment_rotation():
    configs = random_configs(np.random.default_rng(7), (10,), n_seg=1)
    np.testing.assert_array_equal(kin.chain(configs)[:, 0],
                                  kin.segment_rotation(configs[:, 0, 0], configs[:, 0, 1]))


# ------------------------------------------------------------ round trips (hypothesis)

@given(theta_Ls, deltas)
def test_config_rotation_config_round_trip(theta_L, delta):
    R = kin.segment_rotation(theta_L, delta)
    t2, d2 = kin.segment_configuration(R)
    assert np.isfinite(t2) and np.isfinite(d2)
    assert -np.pi < d2 <= np.pi
    np.testing.assert_allclose(t2, theta_L, atol=1e-12)
    np.testing.assert_allclose(kin.segment_rotation(t2, d2), R, atol=1e-12)
    sin_phi = np.cos(theta_L)
    if sin_phi > 1e-6:  # a defined bending plane: delta back modulo 2 pi
        assert abs(wrap(d2 - delta)) < 1e-15 / sin_phi + 1e-12
    elif theta_L < 0:  # fully reversed: only delta modulo pi is defined
        assert abs(wrap(2 * (d2 - delta))) < 1e-8


@pytest.mark.parametrize("phi", [np.pi, np.pi - 1e-9, np.pi - 1e-7])
def test_fully_reversed_segment_rebuilds_its_rotation(phi):
    delta = np.linspace(-3.1, 3.1, 32)
    R = kin.segment_rotation(HALF_PI - phi, delta)
    t, d = kin.segment_configuration(R)
    np.testing.assert_allclose(kin.segment_rotation(t, d), R, atol=1e-13)
    np.testing.assert_allclose(wrap(2 * (d - delta)), 0.0, atol=1e-12)  # delta modulo pi


@given(deltas)
def test_delta_is_irrelevant_when_straight(delta):
    R = kin.segment_rotation(HALF_PI, delta)
    np.testing.assert_allclose(R, np.eye(3), atol=1e-15)
    t, d = kin.segment_configuration(R)
    assert t == HALF_PI and d == 0.0
    pos, frames = kin.backbone(HALF_PI, delta, np.linspace(0, 1, 5), 2.0)
    np.testing.assert_allclose(pos, [[0, 0, z] for z in np.linspace(0, 2, 5)], atol=1e-15)
    np.testing.assert_allclose(frames, np.broadcast_to(np.eye(3), (5, 3, 3)), atol=1e-15)


@given(seeds, st.integers(1, 50))
def test_config_round_trip_on_random_batches(seed, n):
    configs = random_configs(np.random.default_rng(seed), (n,), n_seg=1)[:, 0]
    R = kin.segment_rotation(configs[:, 0], configs[:, 1])
    t, d = kin.segment_configuration(R)
    np.testing.assert_allclose(t, configs[:, 0], atol=1e-12)
    np.testing.assert_allclose(kin.segment_rotation(t, d), R, atol=1e-12)


@given(seeds, st.integers(1, 50))
def test_rotation_euler_rotation_round_trip_on_random_batches(seed, n):
    R = Rotation.random(n, rng=np.random.default_rng(seed)).as_matrix()
    e = kin.euler_zyx(R)
    assert e.shape == (n, 3) and np.all(np.isfinite(e))
    np.testing.assert_allclose(kin.rotation_from_euler_zyx(e), R, atol=1e-12)


@given(st.floats(-np.pi, np.pi), st.floats(-HALF_PI, HALF_PI), st.floats(-np.pi, np.pi))
def test_euler_rotation_euler_round_trip(alpha, beta, gamma):
    R = kin.rotation_from_euler_zyx([alpha, beta, gamma])
    e = kin.euler_zyx(R)
    assert np.all(np.isfinite(e))
    np.testing.assert_allclose(kin.rotation_from_euler_zyx(e), R, atol=1e-12)
    if np.cos(beta) > 1e-6:  # away from gimbal lock the angles themselves come back
        np.testing.assert_allclose(e[1], beta, atol=1e-9)
        assert abs(wrap(e[0] - alpha)) < 1e-9 and abs(wrap(e[2] - gamma)) < 1e-9


# ------------------------------------------------------------ batching

def _one_at_a_time(fn, *args):
    return np.stack([fn(*(a[i] for a in args)) for i in range(len(args[0]))])


@pytest.mark.parametrize("fn", [
    kin.segment_rotation,
    lambda t, d: np.stack(kin.segment_configuration(kin.segment_rotation(t, d)), -1),
    lambda t, d: kin.tip_position(t, d, 0.03),
    lambda t, d: kin.backbone_lengths(t, d, 0.03, 0.003),
    lambda t, d: kin.jacobian_q_psi(t, d, 0.003),
    lambda t, d: kin.jacobian_x_psi(t, d, 0.03),
    lambda t, d: kin.backbone(t, d, np.linspace(0, 1, 7), 0.03)[0],
    lambda t, d: kin.backbone(t, d, np.linspace(0, 1, 7), 0.03)[1],
], ids=["rotation", "configuration", "tip", "lengths", "J_q", "J_x", "positions", "frames"])
def test_a_stack_gives_the_same_as_one_at_a_time(fn):
    configs = random_configs(np.random.default_rng(8), (12,), n_seg=1)[:, 0]
    configs[0, 0] = HALF_PI  # include the straight case
    stacked = fn(configs[:, 0], configs[:, 1])
    np.testing.assert_allclose(stacked, _one_at_a_time(fn, configs[:, 0], configs[:, 1]),
                               rtol=0, atol=1e-15)
    # and on two leading axes
    grid = fn(configs[:, 0].reshape(3, 4), configs[:, 1].reshape(3, 4))
    np.testing.assert_array_equal(grid.reshape(stacked.shape), stacked)


def test_chain_and_euler_batch_over_leading_axes():
    configs = random_configs(np.random.default_rng(9), (2, 5), n_seg=3)
    R = kin.chain(configs)
    assert R.shape == (2, 5, 3, 3, 3)
    for i in range(2):
        for j in range(5):
            np.testing.assert_allclose(R[i, j], kin.chain(configs[i, j]), atol=1e-15)
    e = kin.euler_zyx(R)
    assert e.shape == (2, 5, 3, 3)
    np.testing.assert_allclose(e[1, 3, 2], kin.euler_zyx(R[1, 3, 2]), atol=1e-15)


def test_configuration_broadcasts_scalar_against_array():
    R = kin.segment_rotation(0.3, np.linspace(-1, 1, 4))
    assert R.shape == (4, 3, 3)
    assert kin.segment_rotation(np.array([0.1, 0.2]), 0.5).shape == (2, 3, 3)


# ------------------------------------------------------------ Jacobians vs finite differences

def _fd_twist(theta, delta, length, h=1e-6):
    """Central finite differences of [p(1); omega] in theta_L and delta, (n, 6, 2)."""
    cols = []
    for dt, dd in ((h, 0.0), (0.0, h)):
        p_plus = kin.tip_position(theta + dt, delta + dd, length)
        p_minus = kin.tip_position(theta - dt, delta - dd, length)
        R_plus = kin.segment_rotation(theta + dt, delta + dd)
        R_minus = kin.segment_rotation(theta - dt, delta - dd)
        R = kin.segment_rotation(theta, delta)
        omega = vee((R_plus - R_minus) / (2 * h) @ np.swapaxes(R, -1, -2))
        cols.append(np.concatenate([(p_plus - p_minus) / (2 * h), omega], -1))
    return np.stack(cols, -1)


def test_jacobian_x_psi_matches_finite_differences():
    rng = np.random.default_rng(10)
    theta = HALF_PI - rng.uniform(1e-3, np.pi - 1e-3, 200)
    delta = rng.uniform(-np.pi, np.pi, 200)
    J = kin.jacobian_x_psi(theta, delta, 0.03)
    assert J.shape == (200, 6, 2)
    np.testing.assert_allclose(J, _fd_twist(theta, delta, 0.03), atol=1e-8)


def test_jacobian_x_psi_near_straight_matches_one_sided_differences():
    delta = np.linspace(-3, 3, 7)
    theta = np.full(7, HALF_PI)
    h = 1e-7
    J = kin.jacobian_x_psi(theta, delta, 1.0)
    fd = (kin.tip_position(theta - h, delta, 1.0) - kin.tip_position(theta, delta, 1.0)) / -h
    np.testing.assert_allclose(J[:, :3, 0], fd, atol=1e-6)


def test_jacobian_x_psi_straight_is_companion_eq9():
    delta = np.linspace(-np.pi, np.pi, 13)
    L = 0.03
    J = kin.jacobian_x_psi(HALF_PI, delta, L)
    c, s = np.cos(delta), np.sin(delta)
    eq9 = np.stack([np.stack([-L / 2 * c, L / 2 * s, 0 * c, -s, -c, 0 * c], -1),
                    np.zeros((13, 6))], -1)
    assert np.all(np.isfinite(J))
    np.testing.assert_allclose(J, eq9, atol=1e-15)


def test_jacobian_x_psi_equals_companion_eq8_away_from_straight():
    rng = np.random.default_rng(11)
    t, d, L = HALF_PI - rng.uniform(0.05, np.pi, 100), rng.uniform(-np.pi, np.pi, 100), 0.03
    Th, ct, st_, cd, sd = t - HALF_PI, np.cos(t), np.sin(t), np.cos(d), np.sin(d)
    eq8 = np.stack([
        np.stack([L * cd * (Th * ct - st_ + 1) / Th**2, -L * sd * (st_ - 1) / Th], -1),
        np.stack([-L * sd * (Th * ct - st_ + 1) / Th**2, -L * cd * (st_ - 1) / Th], -1),
        np.stack([L * (Th * st_ + ct) / Th**2, 0 * t], -1),
        np.stack([-sd, cd * ct], -1),
        np.stack([-cd, -sd * ct], -1),
        np.stack([0 * t, -1 + st_], -1),
    ], -2)
    np.testing.assert_allclose(kin.jacobian_x_psi(t, d, L), eq8, atol=1e-12)


def test_jacobian_q_psi_matches_finite_differences_of_backbone_lengths():
    rng = np.random.default_rng(12)
    theta = HALF_PI - rng.uniform(1e-3, np.pi - 1e-3, 100)
    delta = rng.uniform(-np.pi, np.pi, 100)
    L, r, h = 0.03, 0.0032, 1e-6
    J = kin.jacobian_q_psi(theta, delta, r)
    assert J.shape == (100, 3, 2)
    fd_t = (kin.backbone_lengths(theta + h, delta, L, r)
            - kin.backbone_lengths(theta - h, delta, L, r)) / (2 * h)
    fd_d = (kin.backbone_lengths(theta, delta + h, L, r)
            - kin.backbone_lengths(theta, delta - h, L, r)) / (2 * h)
    np.testing.assert_allclose(J, np.stack([fd_t, fd_d], -1), atol=1e-9)


def test_jacobian_q_psi_straight_is_finite_and_has_zero_delta_column():
    J = kin.jacobian_q_psi(HALF_PI, np.linspace(-3, 3, 5), 0.003)
    np.testing.assert_allclose(J[..., 1], 0.0, atol=0)
    np.testing.assert_allclose(J[..., 0], 0.003 * np.cos(np.linspace(-3, 3, 5)[:, None]
                                                         + np.arange(3) * kin.BETA))


# ------------------------------------------------------------ the backbone arc

def _reference_arc(phi, delta, s, L):
    """p(s) through numpy's sinc (exact at phi = 0): an independent form of the arc."""
    a = phi * s
    f = (a / 2) * np.sinc(a / (2 * np.pi)) ** 2      # (1 - cos a) / a
    g = np.sinc(a / np.pi)                           # sin(a) / a
    return np.stack([L * s * np.cos(delta) * f, -L * s * np.sin(delta) * f, L * s * g], -1)


def test_backbone_near_straight_is_continuous_and_finite():
    phis = np.concatenate([[0.0, 1e-300, 1e-16, 1e-12, 1e-8], 1e-4 * (1 + np.array([-1e-9, 0, 1e-9])),
                           np.logspace(-6, 0, 25)])
    theta = HALF_PI - phis
    phis = HALF_PI - theta  # the bending angles theta_L really represents (round-off)
    s = np.linspace(0, 1, 11)
    pos, frames = kin.backbone(theta, 0.7, s, 0.03)
    assert np.all(np.isfinite(pos)) and np.all(np.isfinite(frames))
    np.testing.assert_allclose(pos, _reference_arc(phis[:, None], 0.7, s, 0.03), rtol=1e-12,
                               atol=1e-18)
    ref_frames = kin.rot_z(-0.7) @ kin.rot_y(phis[:, None] * s) @ kin.rot_z(0.7)
    np.testing.assert_allclose(frames, ref_frames, atol=1e-15)
    # no jump where the arc terms switch to their Taylor series
    below, above = kin.jacobian_x_psi(HALF_PI - 1e-4 * (1 - 1e-9), 0.7), kin.jacobian_x_psi(
        HALF_PI - 1e-4 * (1 + 1e-9), 0.7)
    np.testing.assert_allclose(below, above, atol=1e-12)


def test_backbone_through_straight_is_smooth():
    """Crossing theta_L = pi/2 in a fixed bending plane: positions move linearly."""
    phi = np.linspace(0, 1e-3, 101)
    pos, _ = kin.backbone(HALF_PI - phi, 0.0, np.array([1.0]), 1.0)
    x = pos[:, 0, 0]
    np.testing.assert_allclose(np.diff(x, 2), 0.0, atol=1e-12)  # x ~ phi / 2 near 0
    np.testing.assert_allclose(x, phi / 2 - phi**3 / 24, atol=1e-16)


def test_end_of_backbone_is_the_segment_rotation_and_tip():
    rng = np.random.default_rng(13)
    theta, delta = HALF_PI - rng.uniform(0, np.pi, 50), rng.uniform(-np.pi, np.pi, 50)
    pos, frames = kin.backbone(theta, delta, np.linspace(0, 1, 9), 0.03)
    assert pos.shape == (50, 9, 3) and frames.shape == (50, 9, 3, 3)
    np.testing.assert_allclose(frames[:, -1], kin.segment_rotation(theta, delta), atol=1e-15)
    np.testing.assert_allclose(frames[:, 0], np.broadcast_to(np.eye(3), (50, 3, 3)), atol=1e-15)
    np.testing.assert_allclose(pos[:, -1], kin.tip_position(theta, delta, 0.03), atol=1e-17)
    np.testing.assert_allclose(pos[:, 0], 0.0, atol=0)


def test_backbone_points_stay_on_the_unit_speed_arc():
    """Arc length between samples: chord = 2 (L/phi) sin(phi ds / 2) (constant curvature)."""
    theta, delta, L = HALF_PI - 1.9, 2.2, 0.03
    s = np.linspace(0, 1, 21)
    pos, _ = kin.backbone(theta, delta, s, L)
    chords = np.linalg.norm(np.diff(pos, axis=0), axis=-1)
    np.testing.assert_allclose(chords, 2 * (L / 1.9) * np.sin(1.9 / 20 / 2), rtol=1e-12)


@given(theta_Ls, deltas)
def test_tangent_is_the_third_column_of_the_frame(theta_L, delta):
    """dp/ds == L * R(s)[:, 2]: the position is the integral of the rotation's z axis."""
    L, h = 0.03, 1e-6
    s = np.array([h, 0.3 - h, 0.3, 0.3 + h, 1 - h, 1.0])
    pos, frames = kin.backbone(theta_L, delta, s, L)
    dp_mid = (pos[3] - pos[1]) / (2 * h)
    np.testing.assert_allclose(dp_mid, L * frames[2, :, 2], atol=1e-10)
    dp_end = (pos[5] - pos[4]) / h  # one-sided at s = 1, O(h) error
    np.testing.assert_allclose(dp_end, L * kin.segment_rotation(theta_L, delta)[:, 2],
                               atol=L * h * np.pi**2)
    np.testing.assert_allclose(pos[0] / h, L * frames[0, :, 2], atol=L * h * np.pi**2)


def test_companion_eq5_has_the_opposite_z_sign():
    """Documented discrepancy: companion eq. (5) x, y agree with us, z is mirrored."""
    rng = np.random.default_rng(14)
    t, d, L = HALF_PI - rng.uniform(0.1, np.pi, 50), rng.uniform(-np.pi, np.pi, 50), 0.03
    Th = t - HALF_PI
    eq5 = (L / Th)[:, None] * np.stack([np.cos(d) * (np.sin(t) - 1),
                                        -np.sin(d) * (np.sin(t) - 1), np.cos(t)], -1)
    p = kin.tip_position(t, d, L)
    np.testing.assert_allclose(p[:, :2], eq5[:, :2], atol=1e-15)
    np.testing.assert_allclose(p[:, 2], -eq5[:, 2], atol=1e-15)
    assert np.all(p[:, 2][np.cos(t) > 0.2] > 0)  # ours: the tip is ahead of a slight bend


# ------------------------------------------------------------ joint space

def test_secondary_backbone_lengths_match_integrated_curves():
    """Geometric oracle: length of p(s) + R(s) r [cos((i-1) beta), sin((i-1) beta), 0]."""
    rng = np.random.default_rng(15)
    L, r = 0.03, 0.0032
    configs = random_configs(rng, (8,), n_seg=1)[:, 0]
    configs[0] = [HALF_PI, 0.4]
    s = np.linspace(0, 1, 4001)
    pos, frames = kin.backbone(configs[:, 0], configs[:, 1], s, L)  # (8, n_s, 3[, 3])
    angles = np.arange(3) * kin.BETA
    offsets = r * np.stack([np.cos(angles), np.sin(angles), np.zeros(3)], -1)  # (3, 3)
    curves = pos[:, :, None, :] + np.einsum("nsij,bj->nsbi", frames, offsets)
    lengths = np.linalg.norm(np.diff(curves, axis=1), axis=-1).sum(axis=1)  # chord sum
    expected = kin.backbone_lengths(configs[:, 0], configs[:, 1], L, r)
    # each offset curve is a circular arc too: a chord spanning the turn dphi = phi / n
    # is shorter than its arc by the factor sinc, about dphi^2 / 24
    bound = (np.pi / (len(s) - 1)) ** 2 / 24
    assert np.all(lengths <= expected * (1 + 1e-14))
    np.testing.assert_allclose(lengths, expected, rtol=bound)


def test_inside_backbone_shortens():
    # delta = 0 bends towards +x_b, where backbone 1 sits: it is on the inside
    lengths = kin.backbone_lengths(HALF_PI - 0.8, 0.0, 0.03, 0.003)
    assert lengths[0] < 0.03 < lengths[1] and np.isclose(lengths[1], lengths[2])
    np.testing.assert_allclose(lengths.sum(), 3 * 0.03, rtol=1e-15)  # cosines sum to zero
    np.testing.assert_allclose(kin.backbone_lengths(HALF_PI, 1.0, 0.03, 0.003), 0.03)


# ------------------------------------------------------------ Euler angles: lock and the arcsin form

@pytest.mark.parametrize("beta", [HALF_PI, -HALF_PI])
def test_gimbal_lock_gives_no_nan_and_rebuilds_exactly(beta):
    rng = np.random.default_rng(16)
    e = np.column_stack([rng.uniform(-np.pi, np.pi, 100), np.full(100, beta),
                         rng.uniform(-np.pi, np.pi, 100)])
    R = kin.rotation_from_euler_zyx(e)
    for method in ("atan2", "paper"):
        out = kin.euler_zyx(R, method=method)
        assert np.all(np.isfinite(out))
        np.testing.assert_allclose(out[:, 1], beta, atol=1e-7)
        np.testing.assert_array_equal(out[:, 2], 0.0)
    out = kin.euler_zyx(R)
    np.testing.assert_allclose(kin.rotation_from_euler_zyx(out), R, atol=1e-14)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # scipy warns about the lock
        ref = Rotation.from_matrix(R).as_euler("ZYX")
    np.testing.assert_allclose(kin.rotation_from_euler_zyx(ref), R, atol=1e-12)


def test_near_gimbal_lock_rebuilds():
    e = np.array([[0.4, HALF_PI - eps, -1.1] for eps in (1e-6, 1e-9, 1e-12, 1e-15)])
    R = kin.rotation_from_euler_zyx(e)
    out = kin.euler_zyx(R)
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(kin.rotation_from_euler_zyx(out), R, atol=1e-12)


def test_paper_arcsin_form_agrees_inside_and_folds_outside():
    rng = np.random.default_rng(17)
    n = 400
    beta = rng.uniform(-1.4, 1.4, n)
    inside = np.column_stack([rng.uniform(-1.5, 1.5, n), beta, rng.uniform(-1.5, 1.5, n)])
    R_in = kin.rotation_from_euler_zyx(inside)
    np.testing.assert_allclose(kin.euler_zyx(R_in, method="paper"), kin.euler_zyx(R_in),
                               atol=1e-9)
    np.testing.assert_allclose(kin.euler_zyx(R_in, method="paper"), inside, atol=1e-9)

    alpha = rng.choice([-1, 1], n) * rng.uniform(HALF_PI + 0.05, np.pi, n)
    outside = np.column_stack([alpha, beta, rng.uniform(-1.5, 1.5, n)])
    R_out = kin.rotation_from_euler_zyx(outside)
    paper = kin.euler_zyx(R_out, method="paper")
    np.testing.assert_allclose(paper[:, 0], np.sign(alpha) * np.pi - alpha, atol=1e-9)  # folded
    np.testing.assert_allclose(paper[:, 1:], outside[:, 1:], atol=1e-9)  # beta, gamma fine
    np.testing.assert_allclose(kin.euler_zyx(R_out), outside, atol=1e-9)  # atan2 is not folded
    err = np.abs(kin.rotation_from_euler_zyx(paper) - R_out).max(axis=(-2, -1))
    assert np.all(err > 1e-3)  # folded angles do not rebuild the rotation

    gamma = rng.choice([-1, 1], n) * rng.uniform(HALF_PI + 0.05, np.pi, n)
    paper_g = kin.euler_zyx(kin.rotation_from_euler_zyx(
        np.column_stack([inside[:, 0], beta, gamma])), method="paper")
    np.testing.assert_allclose(paper_g[:, 2], np.sign(gamma) * np.pi - gamma, atol=1e-9)


# ------------------------------------------------------------ bad input

@pytest.mark.parametrize("call, exc, match", [
    (lambda: kin.segment_rotation(2.0, 0.0), ValueError, r"theta_L must lie in \[-1.5708, 1.5708\]"),
    (lambda: kin.segment_rotation(-1.6, 0.0), ValueError, r"theta_L .*bending angle"),
    (lambda: kin.segment_rotation(np.nan, 0.0), ValueError, "theta_L must be finite"),
    (lambda: kin.segment_rotation(0.1, np.inf), ValueError, "delta must be finite"),
    (lambda: kin.segment_rotation("a", 0.0), TypeError, "theta_L must be numeric"),
    (lambda: kin.segment_rotation(np.zeros(3), np.zeros(2)), ValueError, "theta_L .* and delta"),
    (lambda: kin.segment_configuration(np.eye(2)), ValueError, r"R must have shape \(\.\.\., 3, 3\)"),
    (lambda: kin.segment_configuration(np.full((3, 3), np.nan)), ValueError, "R must be finite"),
    (lambda: kin.euler_zyx(np.zeros((4, 3))), ValueError, r"R must have shape \(\.\.\., 3, 3\)"),
    (lambda: kin.euler_zyx(np.eye(3), method="xyz"), ValueError, "method must be 'atan2' or 'paper'"),
    (lambda: kin.rotation_from_euler_zyx([0.1, 0.2]), ValueError, r"e must have shape \(\.\.\., 3\)"),
    (lambda: kin.rotation_from_euler_zyx([0.1, np.nan, 0]), ValueError, "e must be finite"),
    (lambda: kin.chain(np.zeros(2)), ValueError, r"configs must have shape \(\.\.\., n, 2\)"),
    (lambda: kin.chain(np.zeros((3, 3))), ValueError, r"configs must have shape"),
    (lambda: kin.chain(np.zeros((0, 2))), ValueError, "configs must hold at least one segment"),
    (lambda: kin.chain([[3.0, 0.0]]), ValueError, r"configs\[\.\.\., 0\] \(theta_L\) must lie in"),
    (lambda: kin.chain([[np.nan, 0.0]]), ValueError, "configs must be finite"),
    (lambda: kin.backbone(0.1, 0.0, [0.0, 1.5]), ValueError, r"s must lie in \[0, 1\]"),
    (lambda: kin.backbone(0.1, 0.0, [[0.5]]), ValueError, "s must be a 1-D array"),
    (lambda: kin.backbone(0.1, 0.0, [0.5], length=0.0), ValueError, "length must be > 0"),
    (lambda: kin.backbone(np.zeros(3), 0.0, [0.5], length=np.ones(2)), ValueError,
     "length .* must broadcast"),
    (lambda: kin.tip_position(0.1, 0.0, -1.0), ValueError, "length must be > 0"),
    (lambda: kin.backbone_lengths(0.1, 0.0, 0.03, -0.1), ValueError, "pitch_radius must be > 0"),
    (lambda: kin.backbone_lengths(0.1, 0.0, 0.0), ValueError, "length must be > 0"),
    (lambda: kin.jacobian_q_psi(0.1, 0.0, 0.0), ValueError, "pitch_radius must be > 0"),
    (lambda: kin.jacobian_x_psi(0.1, 0.0, np.nan), ValueError, "length must be finite"),
    (lambda: kin.jacobian_x_psi(1.7, 0.0), ValueError, "theta_L must lie in"),
])
def test_bad_input_is_rejected_with_the_argument_named(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


@given(st.floats(-3.1, 3.1), st.floats(-np.pi, np.pi), st.floats(0.0, np.pi / 2))
def test_rotation_angle_of_a_known_relative_turn(angle, delta, theta):
    R = kin.segment_rotation(np.pi / 2 - theta, delta)
    axis_turn = Rotation.from_rotvec(angle * np.array([0.6, 0.0, 0.8])).as_matrix()
    assert np.isclose(kin.rotation_angle(R, R @ axis_turn), abs(angle), atol=1e-9)
    assert kin.rotation_angle(R, R) == pytest.approx(0.0, abs=1e-12)
