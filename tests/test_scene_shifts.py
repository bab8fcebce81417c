"""Tests of the scene-level shifts: clutter and the fabric background (snakelab.render), a moved
rig (snakelab.camera.StereoRig.moved). Frames rendered without them keep their bytes."""

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from snakelab.camera import StereoRig
from snakelab.render import (
    FABRIC_CHROMA,
    LABEL_DISTRACTOR,
    Clutter,
    Distractor,
    check_render_options,
    render_shape,
)
from snakelab.robot import Robot
from snakelab.segmentation import bgr_to_ab

ROBOT = Robot()
RIG = StereoRig.default()
SHAPE = ROBOT.shape(np.array([[np.pi / 2 - 0.4, 0.3], [np.pi / 2 - 0.5, 2.0], [np.pi / 2 - 0.3, -1.0]]))


def test_frames_without_clutter_are_unchanged_by_the_option():
    a = render_shape(ROBOT, RIG, SHAPE, rng=3, noise_sigma=2.0, background="bench", occluder="random")
    b = render_shape(ROBOT, RIG, SHAPE, rng=3, noise_sigma=2.0, background="bench", occluder="random",
                     clutter=None)
    np.testing.assert_array_equal(a.left, b.left)
    np.testing.assert_array_equal(a.masks_right, b.masks_right)
    assert "clutter" not in check_render_options({"noise_sigma": 1.0})  # manifests stay as they were


def test_clutter_adds_objects_behind_the_robot_and_keeps_the_rest_of_the_frame():
    clean = render_shape(ROBOT, RIG, SHAPE, rng=4)
    cluttered = render_shape(ROBOT, RIG, SHAPE, rng=4, clutter=Clutter(n_objects=3))
    np.testing.assert_array_equal(cluttered.masks_left, clean.masks_left)  # behind the robot: nothing hidden
    changed = np.any(cluttered.left != clean.left, axis=2)
    assert changed.sum() > 200
    robot = clean.masks_left.any(axis=0).view(np.uint8)
    interior = cv2.erode(robot, np.ones((3, 3), np.uint8)) > 0  # not the anti-aliased rim
    assert not np.any(changed & interior)
    again = render_shape(ROBOT, RIG, SHAPE, rng=4, clutter=Clutter(n_objects=3))
    np.testing.assert_array_equal(again.left, cluttered.left)  # same rng, same bytes


def test_clutter_colours_near_and_far_from_the_markers():
    markers_ab = bgr_to_ab(np.array(ROBOT.colors))
    objs = Clutter(n_objects=12, n_near_marker=4, marker_offset=10).draw(7, RIG, ROBOT.colors)
    near = bgr_to_ab(np.array([o.color for o in objs[:4]]))
    assert np.all(np.min(np.linalg.norm(near[:, None] - markers_ab[None], axis=2), axis=1) < 15)
    far = np.array([o.color for o in objs[4:]])
    v = markers_ab - 128.0
    for ab in bgr_to_ab(far) - 128.0:  # away from every marker's line of shades
        t = np.clip(v @ ab / np.sum(v * v, axis=1), 0.0, 2.0)
        assert np.min(np.linalg.norm(ab - t[:, None] * v, axis=1)) >= 45 - 1.5  # 8-bit rounding
    for o in objs:  # every object seen by both cameras
        l, r = RIG.project(o.center)
        assert RIG.left.in_image(l) and RIG.right.in_image(r)


def test_fixed_distractors_are_drawn_where_they_are():
    cap = Distractor([0.03, 0.15, 0.05], radius=0.004, height=0.012, color=(40, 200, 40))
    frame = render_shape(ROBOT, RIG, SHAPE, rng=0, clutter=[cap.to_dict()])
    u, v = np.rint(RIG.left.project(cap.center)).astype(int)
    np.testing.assert_allclose(frame.left[v, u], (40, 200, 40), atol=60)  # shaded, same hue
    hsv = cv2.cvtColor(frame.left[v:v + 1, u:u + 1], cv2.COLOR_BGR2HSV)[0, 0]
    assert 50 <= hsv[0] <= 70  # green
    assert LABEL_DISTRACTOR == 253


@pytest.mark.parametrize("kwargs, message", [
    ({"radius": 0.0}, "Distractor radius must be > 0"),
    ({"height": 1.0}, "Distractor height must be > 0 and <= 0.2 m"),
    ({"color": (1, 2)}, "BGR triple"),
])
def test_distractor_validation(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Distractor([0.0, 0.1, 0.0], **kwargs)


@pytest.mark.parametrize("kwargs, message", [
    ({"n_objects": 99}, r"n_objects must be an integer in \[0, 64\]"),
    ({"n_objects": 2, "n_near_marker": 3}, r"n_near_marker must be an integer in \[0, 2\]"),
    ({"depth": (0.2, 0.1)}, "depth must be a"),
    ({"radius": (0.0, 0.01)}, "radius must be positive"),
    ({"marker_offset": -1}, "marker_offset must lie in"),
])
def test_clutter_validation(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Clutter(**kwargs)


def test_clutter_in_render_options_is_plain_json():
    spec = Clutter(n_objects=2)
    opts = check_render_options({"clutter": spec})
    assert opts["clutter"] == spec.to_dict() and Clutter.from_dict(opts["clutter"]) == spec
    fixed = check_render_options({"clutter": [Distractor([0, 0.1, 0.0])]})
    assert fixed["clutter"][0]["radius"] == 0.004
    with pytest.raises(ValueError, match="clutter must be None, a Clutter"):
        check_render_options({"clutter": "lots"})


def test_the_fabric_background_is_coloured_but_below_the_markers_chroma():
    frame = render_shape(ROBOT, RIG, SHAPE, rng=0, background="fabric")
    ab = cv2.cvtColor(frame.left, cv2.COLOR_BGR2LAB)[..., 1:].astype(float) - 128
    chroma = np.hypot(*np.moveaxis(ab, -1, 0))[~frame.masks_left.any(axis=0)]
    assert np.quantile(chroma, 0.99) <= FABRIC_CHROMA + 3 and np.quantile(chroma, 0.9) > 8


# ---------------------------------------------------------------- a moved rig

@given(st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3), st.lists(st.floats(-0.01, 0.01), min_size=3,
                                                                          max_size=3))
def test_a_moved_rig_sees_a_point_as_the_rig_sees_the_point_moved_back(rotvec, shift):
    moved = RIG.moved(rotation=rotvec, translation=shift)
    centre = (RIG.left.center + RIG.right.center) / 2
    R = Rotation.from_rotvec(rotvec).as_matrix()  # scipy as the oracle of the rotation
    X = np.array([[0.01, 0.02, 0.04], [-0.02, 0.0, 0.07]])
    back = (R.T @ (X - centre - np.asarray(shift)).T).T + centre  # the inverse motion of the points
    for a, b in zip(moved.project(X), RIG.project(back), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-7)
    assert abs(moved.baseline - RIG.baseline) < 1e-12


def test_a_turned_rig_shifts_the_image_by_about_f_times_the_angle():
    turned = RIG.moved(rotation=[0.0, 0.0, np.radians(1.0)])  # a pan about the vertical
    shift = turned.left.project([0.0, 0.0, 0.03]) - RIG.left.project([0.0, 0.0, 0.03])
    assert 12 < abs(shift[0]) < 18  # 860 px * 0.0175 rad ~ 15 px
    with pytest.raises(ValueError, match="rotation"):
        RIG.moved(rotation=[1.0, 2.0])
