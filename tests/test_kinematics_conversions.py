"""The conversions between configurations, bend vectors and end-disk Euler angles, against SciPy's rotations.

SciPy builds every segment's rotation (eq. 2 as ``Rz(-delta) Ry(phi) Rz(delta)``), the
chain (eq. 5) and the ZYX Euler angles on its own; snakelab's converters must agree.
"""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from snakelab import kinematics as K

# bends away from straight (delta undefined) and from full reversal (eqs. 3-4 lose delta)
segments = st.lists(st.tuples(st.floats(0.05, 2.8), st.floats(-3.1, 3.1)), min_size=1, max_size=4)
bend_vecs = st.lists(st.tuples(st.floats(-1.9, 1.9), st.floats(-1.9, 1.9)), min_size=1, max_size=4)


def configs_of(segs):
    return np.array([[np.pi / 2 - phi, delta] for phi, delta in segs])


def scipy_segment(theta_L, delta):
    """Eq. (2) by SciPy: ``Rz(-delta) Ry(theta0 - theta_L) Rz(delta)``."""
    z = Rotation.from_rotvec
    return z([0.0, 0.0, -delta]) * z([0.0, np.pi / 2 - theta_L, 0.0]) * z([0.0, 0.0, delta])


def scipy_chain(rotations):
    out = [rotations[0]]
    for r in rotations[1:]:
        out.append(out[-1] * r)
    return out


def scipy_euler(configs):
    return np.array([r.as_euler("ZYX") for r in scipy_chain([scipy_segment(*c) for c in configs])])


def same_angles(a, b, atol):
    np.testing.assert_allclose(K.wrap_angle(np.asarray(a) - np.asarray(b)), 0.0, atol=atol)


@given(segments)
def test_configurations_from_euler_undo_scipys_chain(segs):
    cfg = configs_of(segs)
    back = K.configurations_from_euler(scipy_euler(cfg))
    np.testing.assert_allclose(back[:, 0], cfg[:, 0], atol=1e-7)
    same_angles(back[:, 1], cfg[:, 1], 1e-6)


@given(segments, st.integers(0, 3))
def test_configurations_from_euler_is_nan_from_a_missing_segment_on(segs, missing):
    cfg = configs_of(segs)
    E = scipy_euler(cfg)
    k = min(missing, len(cfg) - 1)
    E[k, missing % 3] = np.nan
    back = K.configurations_from_euler(np.stack([scipy_euler(cfg), E]))  # a batch: one frame whole
    assert np.isnan(back[1, k:]).all() and np.isfinite(back[1, :k]).all()
    np.testing.assert_array_equal(back[1, :k], back[0, :k])
    np.testing.assert_array_equal(back[0], K.configurations_from_euler(scipy_euler(cfg)))


def test_configurations_from_euler_refuses_a_wrong_shape():
    with pytest.raises(ValueError, match="E"):
        K.configurations_from_euler(np.zeros((3, 2)))


@given(segments)
def test_bend_vectors_are_scipys_rotation_vectors(segs):
    cfg = configs_of(segs)
    b = K.bend_vectors(cfg)
    rotvec = np.array([scipy_segment(*c).as_rotvec() for c in cfg])  # about (sin delta, cos delta, 0)
    np.testing.assert_allclose(b[:, ::-1], rotvec[:, :2], atol=1e-9)
    np.testing.assert_allclose(rotvec[:, 2], 0.0, atol=1e-9)
    np.testing.assert_allclose(np.hypot(b[:, 0], b[:, 1]), [phi for phi, _ in segs], atol=1e-12)


@given(bend_vecs)
def test_configurations_from_bend_inverts_bend_vectors_and_match_scipy(b):
    b = np.array(b)
    cfg = K.configurations_from_bend(b)
    np.testing.assert_allclose(K.bend_vectors(cfg), b, atol=1e-12)
    rotvec = np.c_[b[:, 1], b[:, 0], np.zeros(len(b))]
    same_angles(K.euler_from_bend(b), scipy_euler(cfg), 1e-9)
    same_angles(K.euler_from_bend(b), [r.as_euler("ZYX") for r in scipy_chain(list(Rotation.from_rotvec(rotvec)))],
                1e-9)


@given(bend_vecs)
def test_bend_from_euler_inverts_euler_from_bend(b):
    b = np.array(b)
    np.testing.assert_allclose(K.bend_from_euler(K.euler_from_bend(b)), b, atol=1e-7)


def test_configurations_from_bend_refuses_a_bend_past_reversal():
    with pytest.raises(ValueError, match="at most pi rad long"):
        K.configurations_from_bend([[4.0, 0.0]])


def test_wrap_angle_hand_values():
    np.testing.assert_allclose(K.wrap_angle([0, np.pi, -np.pi, 3 * np.pi / 2, -3 * np.pi / 2]),
                               [0, np.pi, np.pi, -np.pi / 2, np.pi / 2])
    assert np.isnan(K.wrap_angle(np.nan)) and np.isnan(K.wrap_angle(np.nan, residual=True))


@given(st.floats(-50, 50, allow_nan=False))
def test_wrap_angle_keeps_the_direction(a):
    for w, low_closed in ((K.wrap_angle(a), False), (K.wrap_angle(a, residual=True), True)):
        assert (-np.pi <= w if low_closed else -np.pi < w) and w <= np.pi
        np.testing.assert_allclose([np.cos(w), np.sin(w)], [np.cos(a), np.sin(a)], atol=1e-9)


@given(st.floats(-3.14, 3.14, allow_nan=False))
def test_wrap_angle_as_a_residual_keeps_a_small_angle_to_the_last_bit(a):
    assert K.wrap_angle(a, residual=True) == a
    assert abs(K.wrap_angle(a) - a) <= 4 * np.spacing(np.pi)  # the default rounds through a + pi
