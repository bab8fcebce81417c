"""Tests of the physics studies of snakelab.experiments: the constant-curvature model's error
as gravity, a tip load or a pressing sphere grows (``model_error_sweep``,
``model_error_vs_contact``), against ``physics.settle`` called directly."""

import numpy as np
import pytest

from snakelab import experiments, kinematics, physics
from snakelab.robot import Robot

ROBOT = Robot()


def config(bends_deg, deltas_deg):
    """A configuration from bending angles ``theta0 - theta_L`` and planes, in degrees."""
    return np.stack([kinematics.THETA0 - np.radians(bends_deg), np.radians(deltas_deg)], -1)


BENT = config([35, 25, 40], [20, 140, -60])
COPLANAR = config([30, 20, 35], [0, 0, 0])


def test_the_studies_live_in_experiments_not_in_physics():
    # physics settles one shape; the loops over loads are studies (module boundaries)
    assert not hasattr(physics, "model_error_sweep") and not hasattr(physics, "model_error_vs_contact")


def test_sweep_is_the_geodesic_error_of_each_settled_shape():
    configs = np.stack([BENT, COPLANAR])
    err = experiments.model_error_sweep(ROBOT, configs, "tip_load", [0.0, 0.1], progress=False,
                                        disk_mass=0.0)
    assert err.shape == (2, 2, 3)
    for i, load in enumerate([0.0, 0.1]):
        for n, cfg in enumerate(configs):
            shape = physics.settle(ROBOT, cfg, tip_load=load, disk_mass=0.0)
            expected = kinematics.rotation_angle(ROBOT.end_rotations(cfg), shape.end_rotations)
            np.testing.assert_allclose(err[i, n], expected, atol=1e-12)
    assert np.max(err[0]) < 1e-9  # massless and unloaded: exactly the model


def test_deviation_grows_monotonically_with_tip_load():
    loads = [0.0, 0.02, 0.05, 0.1, 0.2]
    err = np.degrees(experiments.model_error_sweep(ROBOT, BENT[None], "tip_load", loads, progress=False))
    err = err[:, 0, :]  # (load, segment)
    assert np.all(np.diff(err, axis=0) > 0), err
    assert err[-1, -1] > 5 * err[0, -1]


def test_deviation_grows_with_gravity_and_gravity_scales_the_given_vector():
    scales = [0.0, 0.5, 1.0, 2.0]
    err = np.degrees(experiments.model_error_sweep(ROBOT, BENT[None], "gravity", scales, progress=False))
    assert np.all(np.diff(err[:, 0, -1]) > 0)
    assert err[0].max() < 1e-6
    sideways = experiments.model_error_sweep(ROBOT, BENT[None], "gravity", [2.0], progress=False,
                                             gravity=(4.9, 0.0, 0.0))
    direct = physics.settle(ROBOT, BENT, gravity=(9.8, 0.0, 0.0))
    np.testing.assert_allclose(sideways[0, 0], kinematics.rotation_angle(ROBOT.end_rotations(BENT),
                                                                          direct.end_rotations))


def test_contact_sweep_grows_with_depth():
    err = experiments.model_error_vs_contact(ROBOT, COPLANAR[None], [0.0, 0.001, 0.002], progress=False)
    assert np.all(np.diff(err[:, 0, -1]) > 0)


def test_sweeps_reject_bad_input():
    with pytest.raises(ValueError, match="stack"):
        experiments.model_error_sweep(ROBOT, BENT, "tip_load", [0.0], progress=False)
    with pytest.raises(ValueError, match="stack"):
        experiments.model_error_vs_contact(ROBOT, BENT, [0.0], progress=False)
    with pytest.raises(TypeError, match="robot must be"):
        experiments.model_error_sweep("robot", BENT[None], "tip_load", [0.0], progress=False)
    with pytest.raises(ValueError, match="tip_load must be >= 0 and <= 10 N"):
        experiments.model_error_sweep(ROBOT, BENT[None], "tip_load", [1e3], progress=False)
    with pytest.raises(ValueError, match="depth must lie in"):
        experiments.model_error_vs_contact(ROBOT, BENT[None], [0.5], progress=False)
