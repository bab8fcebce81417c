"""Solutions of chapter 02's exercises (stereo views): depth-sorted occluders, visibility, projection.

Examples
--------
>>> r = exercise_3(n=2)
>>> r["max_difference_px"] < 1e-6
True
"""

from __future__ import annotations

import tempfile
from types import MappingProxyType

import numpy as np

from snakelab.camera import StereoRig
from snakelab.dataset import make_dataset, sample_workspace
from snakelab.render import Occluder, render_shape
from snakelab.robot import Robot

__all__ = ["RENDER", "exercise_1", "exercise_2", "exercise_3"]

_CONFIG = np.array([[np.pi / 2 - 0.35, 0.4], [np.pi / 2 - 0.6, 2.2], [np.pi / 2 - 0.5, -1.2]])
_CONFIG.setflags(write=False)
"""Configuration A of the chapter (the one the shaft crosses)."""


def exercise_1(offsets=(0.012, -0.012)) -> dict:
    """Segment 2's visible pixels with the shaft in front of it and behind it.

    The shaft is a 3D cylinder drawn in depth order with the robot (painter's algorithm).
    In front (positive ``offset``, towards the cameras) it hides part of segment 2; behind
    the robot it is painted first and the robot over it, so segment 2 keeps all its pixels.

    Parameters
    ----------
    offsets : sequence of float
        Shaft offsets from segment 2's middle disk towards the cameras [m].

    Returns
    -------
    dict
        ``offsets_m``, ``visible_without`` (no shaft) and ``visible_with`` (per offset):
        segment 2's pixels in the left camera.
    """
    robot, rig = Robot(), StereoRig.default()
    shape = robot.shape(_CONFIG)
    clear = render_shape(robot, rig, shape, rng=3).visible_pixels[0, 1]
    seen = []
    for offset in offsets:
        shaft = Occluder.across(rig, shape.disk_centers[1, 4], angle=np.deg2rad(25), offset=offset)
        seen.append(int(render_shape(robot, rig, shape, rng=3, occluder=shaft).visible_pixels[0, 1]))
    return {"offsets_m": [float(o) for o in offsets], "visible_without": int(clear), "visible_with": seen}


RENDER = MappingProxyType({"background": "bench", "noise_sigma": 2.0, "occluder": "random"})
"""The render options of the chapter's small data set (a random instrument shaft in every frame)."""


def exercise_2(n_frames: int = 300, seed: int = 0) -> dict:
    """Which segment's visible pixel count varies most over the chapter's small data set.

    The data set is the chapter's: the standard workspace on the bench with a random shaft
    in every frame (``RENDER``). Segment 1 barely moves (its base is fixed, its bend is at
    most the workspace limit), so its pixel count varies least; the distal segment swings
    furthest and is the most often foreshortened (seen end-on), so its count varies most.
    The shaft hides part of whichever segment it crosses; segments 1 and 2 vary by similar
    amounts, so a data set much smaller than the chapter's can swap them.

    Parameters
    ----------
    n_frames : int
        Frames of the data set (rendered masks only, in a temporary cache).
    seed : int
        Its seed.

    Returns
    -------
    dict
        ``std_px`` and ``mean_px`` per segment (left camera) and ``most_variable`` /
        ``least_variable`` (1-based segment numbers).
    """
    with tempfile.TemporaryDirectory() as tmp:
        ds = make_dataset(n_frames, seed=seed, workspace="standard", render_options=dict(RENDER), cache_dir=tmp,
                          n_jobs=1, progress=False)
    vis = ds.visibility[:, 0].astype(float)
    std = vis.std(axis=0)
    return {"std_px": std.tolist(), "mean_px": vis.mean(axis=0).tolist(),
            "most_variable": int(np.argmax(std)) + 1, "least_variable": int(np.argmin(std)) + 1}


def exercise_3(n: int = 5, seed: int = 1) -> dict:
    """Disk centres projected by hand with the pinhole model, against ``cv2.projectPoints``.

    ``X_c = R X + t``, ``u = fx x_c / z_c + cx``, ``v = fy y_c / z_c + cy``: without lens
    distortion (the default rig has none) this is exactly what OpenCV computes.

    Parameters
    ----------
    n : int
        Random configurations.
    seed : int
        Their seed.

    Returns
    -------
    dict
        ``n_points`` and ``max_difference_px`` between the two projections.
    """
    robot, rig = Robot(), StereoRig.default()
    points = robot.shape(sample_workspace(n, np.random.default_rng(seed))).disk_centers.reshape(-1, 3)
    cam = rig.left
    Xc = points @ cam.R.T + cam.t
    K = cam.K
    uv = np.c_[K[0, 0] * Xc[:, 0] / Xc[:, 2] + K[0, 2], K[1, 1] * Xc[:, 1] / Xc[:, 2] + K[1, 2]]
    return {"n_points": len(points), "max_difference_px": float(np.abs(uv - cam.project(points)).max())}
