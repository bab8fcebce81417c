"""Tests of snakelab.camera: pinhole projection against hand computation and OpenCV,
the default rig's view of the wide workspace, and clear errors on bad input."""

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from snakelab.camera import PinholeCamera, StereoRig
from snakelab.robot import Robot


def _camera(rotvec=(0.1, -0.2, 0.05), t=(0.01, -0.02, 0.3), dist=None):
    K = np.array([[850.0, 0.0, 320.0], [0.0, 840.0, 241.0], [0.0, 0.0, 1.0]])
    return PinholeCamera(K, dist, (640, 480), Rotation.from_rotvec(rotvec).as_matrix(), np.array(t))


points_in_front = st.lists(
    st.tuples(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-0.05, 0.05)),
    min_size=1, max_size=20).map(np.array)


@given(points_in_front)
def test_project_matches_hand_computed_pinhole(points):
    cam = _camera()
    Xc = points @ cam.R.T + cam.t
    u = cam.K[0, 0] * Xc[:, 0] / Xc[:, 2] + cam.K[0, 2]
    v = cam.K[1, 1] * Xc[:, 1] / Xc[:, 2] + cam.K[1, 2]
    np.testing.assert_allclose(cam.project(points), np.column_stack([u, v]), atol=1e-7)
    np.testing.assert_allclose(cam.depth(points), Xc[:, 2], atol=1e-12)


def test_project_matches_cv2_projectpoints_and_radial_distortion_by_hand():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-0.04, 0.04, (50, 3))
    cam = _camera()
    rvec, _ = cv2.Rodrigues(cam.R)
    ref, _ = cv2.projectPoints(pts, rvec, cam.t, cam.K, np.zeros(5))
    np.testing.assert_allclose(cam.project(pts), ref[:, 0], atol=1e-9)
    # radial distortion k1, k2 applied by hand to normalised coordinates
    k1, k2 = -0.2, 0.05
    dcam = _camera(dist=[k1, k2, 0, 0, 0])
    Xc = pts @ dcam.R.T + dcam.t
    x, y = Xc[:, 0] / Xc[:, 2], Xc[:, 1] / Xc[:, 2]
    r2 = x * x + y * y
    f = 1 + k1 * r2 + k2 * r2 * r2
    uv = np.column_stack([850 * x * f + 320, 840 * y * f + 241])
    np.testing.assert_allclose(dcam.project(pts), uv, atol=1e-6)


def test_project_keeps_batch_axes():
    cam = _camera()
    pts = np.random.default_rng(1).uniform(-0.02, 0.02, (4, 5, 3))
    uv = cam.project(pts)
    assert uv.shape == (4, 5, 2)
    np.testing.assert_allclose(uv[2, 3], cam.project(pts[2, 3]))
    assert cam.depth(pts).shape == (4, 5)


def test_point_behind_camera_is_a_clear_error():
    cam = _camera(rotvec=(0, 0, 0), t=(0, 0, 0.3))
    with pytest.raises(ValueError, match="in front of the camera.*1 of 2"):
        cam.project([[0.0, 0.0, 0.0], [0.0, 0.0, -0.4]])
    rig = StereoRig.default()
    behind = rig.left.center - 0.1 * rig.left.optical_axis
    with pytest.raises(ValueError, match="left camera"):
        rig.project(behind)


@pytest.mark.parametrize("size", [(0, 480), (640, 0), (640,), (640.0, 480), "640x480"])
def test_bad_image_size_is_rejected(size):
    with pytest.raises(ValueError, match="image_size"):
        PinholeCamera(np.diag([800.0, 800.0, 1.0]), None, size, np.eye(3), np.zeros(3))
    with pytest.raises(ValueError, match="image_size"):
        StereoRig.default(image_size=size)


def test_bad_intrinsics_extrinsics_and_distortion_are_rejected():
    good = dict(K=np.diag([800.0, 800.0, 1.0]), dist=None, image_size=(640, 480), R=np.eye(3),
                t=np.zeros(3))
    with pytest.raises(ValueError, match="K must be"):
        PinholeCamera(**{**good, "K": np.diag([-800.0, 800.0, 1.0])})
    with pytest.raises(ValueError, match="R must be a proper rotation"):
        PinholeCamera(**{**good, "R": np.diag([1.0, 1.0, -1.0])})
    with pytest.raises(ValueError, match="t must have shape"):
        PinholeCamera(**{**good, "t": np.zeros(2)})
    with pytest.raises(ValueError, match="dist must hold"):
        PinholeCamera(**{**good, "dist": np.zeros(3)})
    cam = PinholeCamera(**good)
    other = PinholeCamera(**{**good, "image_size": (320, 240)})
    with pytest.raises(ValueError, match="same image_size"):
        StereoRig(cam, other)
    with pytest.raises(TypeError, match="left must be a PinholeCamera"):
        StereoRig("camera", cam)


def test_look_at_puts_the_target_on_the_principal_point():
    cam = PinholeCamera.look_at([0.1, -0.3, 0.1], [0.0, 0.0, 0.03], focal_px=900, image_size=(640, 480))
    np.testing.assert_allclose(cam.project([0.0, 0.0, 0.03]), [319.5, 239.5], atol=1e-9)
    np.testing.assert_allclose(cam.center, [0.1, -0.3, 0.1], atol=1e-12)
    # z up in the world is up in the image (smaller v)
    assert cam.project([0.0, 0.0, 0.05])[1] < cam.project([0.0, 0.0, 0.01])[1]


def test_default_rig_is_a_realistic_verged_side_view():
    rig = StereoRig.default()
    assert rig.image_size == (640, 480)
    assert 800 <= rig.left.K[0, 0] <= 900
    assert 0.04 <= rig.baseline <= 0.12
    assert np.deg2rad(5) <= rig.vergence <= np.deg2rad(20)
    # both look mostly horizontally at the robot (from the -y side), the left one on the left
    for cam in rig.cameras:
        assert cam.optical_axis[1] > 0.9
        assert abs(cam.optical_axis[2]) < np.sin(np.deg2rad(25))
    assert rig.left.center[0] < rig.right.center[0]
    # the robot's base projects into both images, its right-hand side to the right
    uv_l, uv_r = rig.project(np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]]))
    assert uv_l[1, 0] > uv_l[0, 0] and uv_r[1, 0] > uv_r[0, 0]


def test_default_rig_sees_every_disk_of_the_wide_workspace():
    robot = Robot()
    rig = StereoRig.default()
    rng = np.random.default_rng(7)
    n = 3000
    phi = rng.uniform(0, np.deg2rad(70), (n, 3))
    phi[: n // 3] = np.deg2rad(70)  # fully bent segments reach farthest
    delta = rng.uniform(-np.pi, np.pi, (n, 3))
    shape = robot.shape(np.stack([np.pi / 2 - phi, delta], -1))
    ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    F = shape.disk_frames
    rim = shape.disk_centers[..., None, :] + robot.disk_radius * (
        np.cos(ang)[:, None] * F[..., None, :, 0] + np.sin(ang)[:, None] * F[..., None, :, 1])
    assert rig.in_both_images(rim, margin=20).all()


def test_in_image_and_frustum():
    rig = StereoRig.default()
    cam = rig.left
    assert cam.in_image(np.array([[0.0, 0.0], [639.0, 479.0]])).all()
    assert not cam.in_image(np.array([[-1.0, 10.0], [10.0, 480.0]])).any()
    corners = cam.frustum(0.3)
    assert corners.shape == (5, 3)
    np.testing.assert_allclose(cam.depth(corners[1:]), 0.3, atol=1e-12)
    np.testing.assert_allclose(cam.project(corners[1:]),
                               [[-0.5, -0.5], [639.5, -0.5], [639.5, 479.5], [-0.5, 479.5]], atol=1e-9)


def test_dict_round_trip_is_exact():
    rig = StereoRig.default()
    back = StereoRig.from_dict(rig.to_dict())
    pts = np.random.default_rng(2).uniform(-0.03, 0.03, (10, 3))
    for a, b in zip(rig.project(pts), back.project(pts), strict=True):
        np.testing.assert_array_equal(a, b)
    assert back.to_dict() == rig.to_dict()


@pytest.mark.parametrize("kwargs, match", [
    ({"image_size": (100_000, 480)}, r"image_size must be two integers in \[16, 8192\]"),
    ({"image_size": (8, 8)}, r"image_size must be two integers in \[16, 8192\]"),
    ({"focal_px": 1e9}, r"focal_px must be a real number in \[1, 100000\] px"),
    ({"focal_px": 0.0}, r"focal_px must be a real number in \[1, 100000\] px"),
    ({"distance": 1e6}, r"distance must be a real number in \[0.01, 10\] m"),
    ({"baseline": 50.0}, r"baseline must be a real number in \[0.0001, 1\] m"),
    ({"baseline": float("nan")}, r"baseline must be a real number"),
])
def test_size_like_rig_options_are_bounded(kwargs, match):
    with pytest.raises(ValueError, match=match):
        StereoRig.default(**kwargs)


def test_camera_sizes_are_bounded():
    with pytest.raises(ValueError, match=r"focal_px must be a real number in \[1, 100000\] px"):
        PinholeCamera.look_at([0.1, -0.3, 0.1], [0.0, 0.0, 0.03], focal_px=1e7)
    with pytest.raises(ValueError, match=r"fx, fy in \[1, 100000\] px"):
        PinholeCamera(np.diag([1e8, 800.0, 1.0]), None, (640, 480), np.eye(3), np.zeros(3))
    with pytest.raises(ValueError, match=r"image_size must be two integers in \[16, 8192\]"):
        PinholeCamera(np.diag([800.0, 800.0, 1.0]), None, (10**6, 10**6), np.eye(3), np.zeros(3))
