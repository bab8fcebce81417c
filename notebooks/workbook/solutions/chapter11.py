"""Solutions of chapter 11's exercises (calibrated refinement): the prior's width, the rig's baseline.

Each function renders a few frames of the standard workspace (``dataset.sample_workspace``)
with the workbook's robot, starts the refinement from the true configuration perturbed the
way a learned estimate errs (more for distal segments) and returns its errors.
"""

from __future__ import annotations

import numpy as np

from snakelab import kinematics
from snakelab.camera import StereoRig
from snakelab.dataset import sample_workspace
from snakelab.metrics import geodesic_errors
from snakelab.refinement import EdgeMaps, refine_configuration
from snakelab.render import render_stereo
from snakelab.robot import Robot
from snakelab.segmentation import sobel_edge_points

__all__ = ["exercise_1", "exercise_2"]

START_ERROR = (0.002, 0.008, 0.015)
"""Standard deviation [rad] of each segment's bend-vector error at the start (about a learned estimate's)."""


def _errors(rig, n_frames: int, seed: int, prior_sigma) -> tuple[np.ndarray, np.ndarray]:
    """Per-segment geodesic errors [deg] of the starts and of the refined configurations."""
    robot = Robot()
    configs = sample_workspace(n_frames, np.random.default_rng(seed))
    frames = render_stereo(robot, rig, configs, rng=seed)
    noise = np.random.default_rng(seed + 1).normal(size=configs.shape) * np.array(START_ERROR)[:, None]
    starts = kinematics.configurations_from_bend(kinematics.bend_vectors(configs) + noise)
    refined = []
    for f, start in zip(frames, starts, strict=True):
        maps = EdgeMaps.from_points(([sobel_edge_points(m) for m in f.masks_left],
                                     [sobel_edge_points(m) for m in f.masks_right]))
        refined.append(refine_configuration(robot, rig, maps, start, prior_sigma=prior_sigma).configs)
    E = robot.euler_targets(configs)
    return (np.rad2deg(geodesic_errors(robot.euler_targets(starts), E)),
            np.rad2deg(geodesic_errors(robot.euler_targets(np.array(refined)), E)))


def exercise_1(prior_sigmas=(None, 0.003, 0.01, 0.03), n_frames: int = 12, seed: int = 0) -> dict:
    """The prior's width: how far the refinement may move from the learned estimate.

    On the workbook's rig (70 mm baseline) the outline fixes what moves in the image plane
    and barely sees bending towards the cameras. Without a prior (None) the refinement
    follows the outline into that blind direction and ends further from the truth than it
    started; a very tight prior keeps the start; in between (about 0.01 rad) it corrects
    what the images see and keeps the rest, and the middle and distal segments improve.

    Parameters
    ----------
    prior_sigmas : sequence of (float or None)
        Prior widths [rad] to try.
    n_frames : int
        Frames rendered.
    seed : int
        Their seed.

    Returns
    -------
    dict
        ``start_deg`` (per-segment median error of the starts), ``refined_deg`` (one row
        per prior width), ``prior_sigmas``.
    """
    rig = StereoRig.default()
    rows, start = [], None
    for sigma in prior_sigmas:
        start, refined = _errors(rig, n_frames, seed, sigma)
        rows.append(np.median(refined, axis=0).tolist())
    return {"prior_sigmas": list(prior_sigmas), "start_deg": np.median(start, axis=0).tolist(), "refined_deg": rows}


def exercise_2(baselines=(0.07, 0.14, 0.2), n_frames: int = 12, seed: int = 0) -> dict:
    """The baseline: a wider rig sees each disk's depth, and the outline alone then suffices.

    The outline's disparity between the two images is all a rig sees of a disk's depth: at
    30 cm, 0.7 px per mm with the 70 mm baseline, about three times that with 200 mm. The
    outline-only refinement (no prior) ends closer to the truth on the wide rig, for every
    segment in the median; what is left there is occlusion and the pixel grid.

    Parameters
    ----------
    baselines : sequence of float
        Rig baselines [m].
    n_frames : int
        Frames rendered for each.
    seed : int
        Their seed.

    Returns
    -------
    dict
        ``baselines`` and ``refined_deg`` (per-segment median error of the outline-only
        refinement, one row per baseline).
    """
    rows = []
    for b in baselines:
        _, refined = _errors(StereoRig.default(baseline=b), n_frames, seed, None)
        rows.append(np.median(refined, axis=0).tolist())
    return {"baselines": list(baselines), "refined_deg": rows}
