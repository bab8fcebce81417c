"""StereoPipeline(rig=..., refine=True): a calibrated rig, placed at fit, refining every estimate."""

import warnings

import numpy as np
import pytest

from snakelab import kinematics
from snakelab.camera import StereoRig
from snakelab.dataset import sample_workspace
from snakelab.pipeline import StereoPipeline
from snakelab.refinement import Refiner
from snakelab.render import render_stereo
from snakelab.robot import Robot

ROBOT = Robot()
RIG = StereoRig.default()


@pytest.fixture(scope="module")
def data():
    configs = sample_workspace(46, np.random.default_rng(3))
    frames = render_stereo(ROBOT, RIG, configs, rng=0)
    lefts, rights = [f.left for f in frames], [f.right for f in frames]
    return lefts, rights, ROBOT.euler_targets(configs)


@pytest.fixture(scope="module")
def fitted(data):
    lefts, rights, E = data
    calibrated = StereoRig.from_opencv(**RIG.to_opencv())  # the world frame is the left camera's
    pipe = StereoPipeline(method="paper", descriptor_options={"n_bins": 60}, rig=calibrated, refine=True)
    return pipe.fit(lefts[:40], rights[:40], E[:40])


def test_fit_places_the_base_in_the_calibrated_rig(fitted):
    pose = fitted.refiner_.base_pose_
    assert np.rad2deg(kinematics.rotation_angle(pose.rotation, RIG.left.R)) < 0.5
    assert np.linalg.norm(pose.translation - RIG.left.t) < 1e-3
    assert fitted.refiner_.max_residual_ > 0


def test_refined_predictions_differ_from_the_learned_ones_and_are_saved(fitted, data, tmp_path):
    lefts, rights, E = data
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a poor fit is NaN and a warning: tested in test_refinement
        refined = fitted.predict_many(lefts[40:], rights[40:])
        fitted.refine = False
        learned = fitted.predict_many(lefts[40:], rights[40:])
        fitted.refine = True
    assert refined.shape == learned.shape == (6, 3, 3)
    both = np.isfinite(refined) & np.isfinite(learned)
    assert both.any() and not np.allclose(refined[both], learned[both])
    back = StereoPipeline.load(fitted.save(tmp_path / "pipe"))
    assert back.refine and isinstance(back.refiner_, Refiner)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        again = back.predict_many(lefts[40:], rights[40:])
    np.testing.assert_array_equal(again, refined)  # bit for bit: the same maps, start and optimiser path
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        np.testing.assert_array_equal(fitted.predict_many(lefts[40:], rights[40:]), refined)  # and run again


def test_track_refines_each_filtered_estimate(fitted, data):
    lefts, rights, E = data
    assert fitted.tracker_ is not None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tracked = fitted.track(lefts[40:], rights[40:])
        per_frame = fitted.predict_many(lefts[40:], rights[40:])  # refined: what the tracker filters
        filtered = fitted.tracker_.run(per_frame)
        edges = [(d.left.points, d.right.points) for d in fitted._run(lefts[40:], rights[40:], False)[2]]
        expected, _ = fitted.refiner_.refine_many(filtered, edges)
    np.testing.assert_array_equal(tracked, expected)
    both = np.isfinite(tracked) & np.isfinite(filtered)
    assert both.any() and not np.allclose(tracked[both], filtered[both])  # the filter's output was moved


def test_refine_needs_a_rig(data):
    lefts, rights, E = data
    with pytest.raises(ValueError, match="refine=True needs a calibrated rig"):
        StereoPipeline(method="paper", refine=True).fit(lefts[:20], rights[:20], E[:20])
    with pytest.raises(TypeError, match="rig must be a snakelab.camera.StereoRig"):
        StereoPipeline(method="paper", rig="stereo.yml").fit(lefts[:20], rights[:20], E[:20])
    with pytest.raises(TypeError, match="refine must be True or False"):
        StereoPipeline(method="paper", refine="yes").fit(lefts[:20], rights[:20], E[:20])
