"""The shared argument checks, and complex input refused by every stage.

``as_float_array`` refuses complex input with an error naming the argument, rather than
dropping the imaginary part (numpy's cast, with only a ``ComplexWarning``). One call per
stage that uses it shows that the refusal reaches the user.
"""

import warnings

import numpy as np
import pytest

from snakelab import descriptors, experiments, kinematics, metrics, physics, render
from snakelab._checks import as_float_array
from snakelab.camera import StereoRig
from snakelab.estimation import ConfigurationEstimator, pool_segments
from snakelab.pipeline import StereoPipeline
from snakelab.robot import Robot


@pytest.mark.parametrize("x", [np.array([1.0 + 2.0j]), [1 + 0j, 2.0], np.complex64(3),
                               np.array([1.0, 2j], dtype=object)])
def test_complex_input_is_refused_by_name(x):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning either: an error, not a cast
        with pytest.raises(TypeError, match="theta must be real-valued, got complex values"):
            as_float_array(x, "theta")


def test_real_input_is_unchanged():
    a = np.arange(3.0)
    assert as_float_array(a, "a") is a
    np.testing.assert_array_equal(as_float_array([True, 2], "a"), [1.0, 2.0])
    with pytest.raises(TypeError, match="a must be numeric"):
        as_float_array(["x"], "a")
    with pytest.raises(ValueError, match="a must be finite"):
        as_float_array([np.nan], "a")


C = np.array([0.5 + 0.1j])


@pytest.mark.parametrize("stage, call, name", [
    ("kinematics", lambda: kinematics.segment_rotation(C + 1.0, np.zeros(1)), "theta_L"),
    ("robot", lambda: Robot().shape(np.tile([np.pi / 2, 0.0], (3, 1)), s=C), "s"),
    ("camera", lambda: StereoRig.default().left.project(np.array([[0, 0, 0.5 + 1j]])), "points"),
    ("render", lambda: render.check_render_options({"noise_sigma": 2.0 + 1j}), "noise_sigma"),
    ("physics", lambda: physics.SphereObstacle(center=(0.0, 0.0, 0.1j), radius=0.01), "obstacle center"),
    ("descriptors", lambda: descriptors.radial_histogram(np.ones((10, 2)) * (1 + 1j)), "points"),
    ("metrics", lambda: metrics.angle_errors(np.zeros((1, 3)) + 1j, np.zeros((1, 3))), "E_est"),
    ("estimation", lambda: pool_segments(np.zeros((2, 3, 4)) + 1j), "H"),
    ("experiments", lambda: experiments.training_size_study(np.zeros((4, 3, 2)) + 1j,
                                                            np.zeros((4, 3, 3))), "H"),
    ("pipeline", lambda: StereoPipeline().fit([np.zeros((8, 8, 3), np.uint8)] * 2,
                                              [np.zeros((8, 8, 3), np.uint8)] * 2,
                                              np.zeros((2, 3, 3)) + 1j), "E"),
])
def test_every_stage_refuses_complex_input(stage, call, name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(TypeError, match=f"{name} must be real-valued"):
            call()


def test_the_estimators_refuse_complex_input_as_scikit_learn_does():
    rng = np.random.default_rng(0)
    X, y = rng.normal(size=(20, 4)), rng.normal(size=(20, 3))
    with pytest.raises(ValueError, match="Complex data not supported"):
        ConfigurationEstimator().fit(X + 1j, y)
    with pytest.raises(ValueError, match="Complex data not supported"):
        ConfigurationEstimator().fit(X, y + 1j)
