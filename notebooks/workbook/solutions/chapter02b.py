"""Solutions of chapter 02b's exercises (physics): stiffness, a straight robot, linearity in the load.

Examples
--------
>>> r = exercise_2()
>>> r["max_error_deg"] < 1e-6
True
"""

from __future__ import annotations

import numpy as np

from snakelab import kinematics as kin
from snakelab import physics
from snakelab.dataset import sample_workspace
from snakelab.robot import Robot

__all__ = ["exercise_1", "exercise_2", "exercise_3"]


def _model_error_deg(robot, configs, **options) -> np.ndarray:
    """Geodesic angle between commanded and settled end-disk rotations, (n, n_seg) [deg]."""
    return np.array([np.degrees(kin.rotation_angle(robot.end_rotations(c), physics.settle(robot, c, **options)
                                                   .end_rotations)) for c in configs])


def exercise_1(n: int = 20, tip_load: float = 0.1, seed: int = 0) -> dict:
    """The model error under a tip load for the default and a doubled bending stiffness.

    A joint bends by its moment divided by its stiffness, so for small deflections the
    error halves when ``EI`` doubles. Not exactly: the deflection changes the lever arms
    of the loads (the problem is geometrically nonlinear). A robot bent up and sagging
    under vertical loads swings its distal disks further out, so the soft robot deflects
    more than in proportion and the stiffer robot's error is a little *less* than half.

    Parameters
    ----------
    n : int
        Configurations of the standard workspace.
    tip_load : float
        Tip load [N] (with gravity).
    seed : int
        Seed of the configurations.

    Returns
    -------
    dict
        ``median_error_deg`` per segment for ``EI`` and ``2 EI``, and ``ratio`` (2 EI / EI)
        of the worst segment's median.
    """
    robot = Robot()
    configs = sample_workspace(n, np.random.default_rng(seed))
    EI = physics.DEFAULT_BENDING_STIFFNESS
    soft = np.median(_model_error_deg(robot, configs, tip_load=tip_load), axis=0)
    stiff = np.median(_model_error_deg(robot, configs, tip_load=tip_load, bending_stiffness=2 * EI), axis=0)
    return {"median_error_deg": {"EI": soft.tolist(), "2 EI": stiff.tolist()}, "ratio": float(stiff.max() / soft.max())}


def exercise_2() -> dict:
    """A straight robot under gravity alone keeps its commanded shape.

    Gravity acts along the straight backbone (the base z axis), so no disk's weight has a
    lever about any joint: the in-plane moments vanish and the settled shape is the
    commanded one (an ideal column; buckling would need a load far above the robot's weight).

    Returns
    -------
    dict
        ``error_deg`` per segment and ``max_error_deg``.
    """
    robot = Robot()
    straight = np.stack([np.full(robot.n_segments, np.pi / 2), np.zeros(robot.n_segments)], -1)
    err = _model_error_deg(robot, straight[None])[0]
    return {"error_deg": err.tolist(), "max_error_deg": float(err.max())}


def exercise_3(loads=(0.0, 0.05, 0.1), n: int = 20, seed: int = 0) -> dict:
    """Per-segment model error for growing tip loads: about linear in the load, on top of gravity.

    The gravity-only error (load 0) is an offset; what the tip load adds is close to linear
    (the added error at 0.1 N is about twice that at 0.05 N, a little more: as in exercise
    1, the sag lengthens the load's lever arm). The errors are geodesic angles, so the two
    parts add only approximately.

    Parameters
    ----------
    loads : sequence of float
        Tip loads [N], the first 0.
    n : int
        Configurations.
    seed : int
        Their seed.

    Returns
    -------
    dict
        ``loads_n``, ``median_error_deg`` (per load, per segment) and ``added_ratio`` (per
        segment: what the last load adds over gravity, divided by what the middle one adds).
    """
    robot = Robot()
    configs = sample_workspace(n, np.random.default_rng(seed))
    med = np.array([np.median(_model_error_deg(robot, configs, tip_load=f), axis=0) for f in loads])
    added = med[1:] - med[0]
    return {"loads_n": [float(f) for f in loads], "median_error_deg": med.tolist(),
            "added_ratio": (added[-1] / added[0]).tolist()}
