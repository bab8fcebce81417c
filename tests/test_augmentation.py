"""Tests of snakelab.augmentation: perturbed training copies with their labels, and the rotation warp."""

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from snakelab import persistence
from snakelab.augmentation import Augmentation, pinhole_matrix, rotation_homography, turn_camera
from snakelab.camera import StereoRig
from snakelab.dataset import sample_workspace
from snakelab.pipeline import StereoPipeline
from snakelab.render import render_stereo
from snakelab.robot import Robot

K = pinhole_matrix((640, 480), 800.0)


def _image(seed=0):
    rng = np.random.default_rng(seed)
    blocks = rng.integers(0, 256, (30, 40, 3), dtype=np.uint8)
    return np.ascontiguousarray(np.repeat(np.repeat(blocks, 16, axis=0), 16, axis=1))


@given(st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3), st.floats(0.9, 1.1))
@settings(max_examples=30, deadline=None)
def test_the_homography_maps_pixels_as_cv2_projects_points_for_the_turned_camera(rotvec, scale):
    rng = np.random.default_rng(1)
    X = rng.uniform([-0.1, -0.1, 0.2], [0.1, 0.1, 0.5], (20, 3))  # points in front of the camera
    rvec0, t0 = np.array([0.1, -0.2, 0.05]), np.array([0.01, -0.02, 0.03])
    R0 = cv2.Rodrigues(rvec0)[0]
    R = Rotation.from_rotvec(rotvec).as_matrix()  # the turn, in the camera's coordinates, about its centre
    Ks = K.copy()
    Ks[:2, :2] *= scale
    before = cv2.projectPoints(X, rvec0, t0, K, None)[0].reshape(-1, 2)
    after = cv2.projectPoints(X, cv2.Rodrigues(R @ R0)[0], R @ t0, Ks, None)[0].reshape(-1, 2)
    H = rotation_homography(K, R, scale)
    mapped = cv2.perspectiveTransform(before[None], H)[0]
    np.testing.assert_allclose(mapped, after, atol=1e-6)


def test_turn_camera_moves_a_dot_where_the_homography_says():
    image = np.zeros((480, 640, 3), np.uint8)
    cv2.circle(image, (300, 200), 4, (255, 255, 255), -1)
    R = Rotation.from_rotvec([0.0, np.radians(1.0), np.radians(0.5)]).as_matrix()
    out = turn_camera(image, K, R)
    m = cv2.moments(out[..., 0])
    found = np.array([m["m10"] / m["m00"], m["m01"] / m["m00"]])
    expected = cv2.perspectiveTransform(np.array([[[300.0, 200.0]]]), rotation_homography(K, R))[0, 0]
    assert np.linalg.norm(expected - [300, 200]) > 10  # a 1 deg turn moves it by about 14 px
    np.testing.assert_allclose(found, expected, atol=0.3)
    np.testing.assert_array_equal(turn_camera(image, K, np.eye(3)), image)


def test_copies_are_deterministic_from_the_seed_and_keep_the_labels():
    lefts, rights = [_image(0), _image(1)], [_image(2), _image(3)]
    E = np.random.default_rng(0).uniform(-1, 1, (2, 3, 3))
    aug = Augmentation(copies=2, seed=5)
    L1, R1, E1 = aug.pairs(lefts, rights, E)
    L2, R2, _ = aug.pairs(lefts, rights, E)
    assert len(L1) == len(R1) == len(E1) == 6
    np.testing.assert_array_equal(E1, np.concatenate([E, E, E]))  # copy c of pair i is labelled E[i]
    for a, b in zip(L1 + R1, L2 + R2, strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(L1[:2] + R1[:2], lefts + rights, strict=True):
        assert a is b  # the originals first, untouched
    assert not np.array_equal(L1[2], lefts[0]) and not np.array_equal(L1[2], L1[4])
    other = Augmentation(copies=2, seed=6).pairs(lefts, rights, E)[0]
    assert not np.array_equal(other[2], L1[2])
    # a copy depends on its pair's index, not on the rest of the batch
    np.testing.assert_array_equal(aug.copy_pair(lefts[1], rights[1], 1, 0)[0], L1[3])
    np.testing.assert_array_equal(lefts[0], _image(0))  # inputs untouched


def test_copies_without_a_turn_are_the_photometric_shifts_alone():
    image = np.full((48, 64, 3), 128, np.uint8)
    aug = Augmentation(shifts={"brightness": (0.5, 0.5)}, rotation_deg=0.0, focal_change=0.0)
    left, right = aug.copy_pair(image, image, 0, 0)
    assert left[0, 0].tolist() == [64, 64, 64] and np.array_equal(left, right)


def test_a_turn_is_no_larger_than_rotation_deg():
    aug = Augmentation(rotation_deg=2.0, focal_change=0.05)
    for seed in range(50):
        R, scale = aug.draw_turn(np.random.default_rng(seed))
        assert np.degrees(Rotation.from_matrix(R).magnitude()) <= 2.0 + 1e-9 and abs(scale - 1) <= 0.05


@pytest.mark.parametrize("kwargs, match", [
    ({"copies": 0}, "copies"), ({"copies": 1.5}, "copies"), ({"rotation_deg": 20.0}, "rotation_deg"),
    ({"focal_change": -0.1}, "focal_change"), ({"focal_px": 0.0}, "focal_px"), ({"seed": -1}, "seed"),
    ({"shifts": {"fog": (0, 1)}}, "unknown shifts"), ({"shifts": {"blur": (0.0, 50.0)}}, r"shifts\['blur'\]"),
    ({"shifts": 3}, "shifts must be"),
])
def test_bad_parameters_are_named(kwargs, match):
    with pytest.raises((TypeError, ValueError), match=match):
        Augmentation(**kwargs)


def test_bad_arguments_of_the_warp_are_named():
    with pytest.raises(ValueError, match="R must be a 3 x 3 rotation"):
        rotation_homography(K, np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="K must be an invertible"):
        rotation_homography(np.zeros((3, 3)), np.eye(3))
    with pytest.raises(ValueError, match="scale"):
        rotation_homography(K, np.eye(3), 3.0)
    with pytest.raises(ValueError, match="the same number of frames"):
        Augmentation().pairs([_image()], [], np.zeros((1, 3, 3)))
    with pytest.raises(TypeError, match="augment must be"):
        StereoPipeline(augment={"copies": 1}).fit([_image()] * 2, [_image()] * 2, np.zeros((2, 3, 3)))


@pytest.fixture(scope="module")
def rendered():
    robot = Robot()
    configs = sample_workspace(40, np.random.default_rng(3))
    frames = render_stereo(robot, StereoRig.default(), configs, rng=3)
    return [f.left for f in frames], [f.right for f in frames], robot.euler_targets(configs)


def test_an_augmented_pipeline_fits_on_the_copies_too_and_saves(rendered, tmp_path):
    lefts, rights, E = rendered
    kw = {"method": "paper", "descriptor_options": {"n_bins": 60}}
    plain = StereoPipeline(**kw).fit(lefts[:30], rights[:30], E[:30])
    aug = StereoPipeline(augment=Augmentation(seed=1), **kw).fit(lefts[:30], rights[:30], E[:30])
    # the estimator saw the 30 originals and their 30 copies; the checks learned from the originals
    assert aug.n_train_frames_ == 30 and len(aug.input_model_.references[0]) == len(plain.input_model_.references[0])
    assert 1.8 * plain.estimator_.n_train_ <= aug.estimator_.n_train_ <= 2 * plain.estimator_.n_train_
    P = aug.predict_many(lefts[30:], rights[30:])
    assert np.isfinite(P).all() and not np.array_equal(P, plain.predict_many(lefts[30:], rights[30:]))
    back = StereoPipeline.load(aug.save(tmp_path / "augmented"))
    np.testing.assert_array_equal(back.predict_many(lefts[30:], rights[30:]), P)
    assert back.augment == aug.augment
    blurred = [cv2.GaussianBlur(x, (0, 0), 1.2) for x in lefts[30:]], [cv2.GaussianBlur(x, (0, 0), 1.2)
                                                                       for x in rights[30:]]
    assert np.isfinite(aug.predict_many(*blurred)).mean() >= np.isfinite(plain.predict_many(*blurred)).mean()
    assert persistence.load(aug.save(tmp_path / "again"), kind=StereoPipeline).augment.seed == 1
