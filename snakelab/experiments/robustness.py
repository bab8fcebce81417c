"""How the pipeline degrades when the images differ from the training ones, and what fixes it.

One job: the robustness study (``robustness_study``) and its study record for the reproduction (``STUDY``).
Pipelines are trained on clean frames of a data set (the reproduction's: the first ``n_train``
frames of ``experiments.STANDARD_BENCHMARK``, bench top, sensor noise 3; any other, e.g.
``experiments.beyond.heldout_dataset()``) and predict its last ``n_test`` frames under each shift
of ``SHIFTS`` at each strength, grouped in families (``FAMILIES``):

* the image (``snakelab.shifts``): more sensor noise, blur, brightness, white balance,
  JPEG, another camera resolution (rendered at that size, resized to the trained one);
* the scene (``snakelab.render``): another background (plain grey, a coloured fabric), clutter
  of other colours, objects of a colour near a marker at random places, an occluding shaft;
* distractors (``marker_distractors``, render's ``Distractor``): objects of a marker's colour
  beside the robot, swept one setting at a time around ``DISTRACTOR`` over their width in
  pixels, their gap to the robot (touching to 100 px), their colour's distance to the marker's
  (identical to clearly different), their count, and seen by one camera instead of both;
* the rig (``snakelab.camera``): both cameras moved or turned after training, the left camera
  alone turned, the focal length +-2 %, the principal point moved, and the robot pushed partly
  out of the frame (the principal point moved along its base-to-tip direction).

Every shifted frame has a *clean twin*: the same frame as the benchmark renders it, so a
shift's effect is told apart from the estimator's own error. Per frame (``frame_outcomes``)
a pipeline is *silently wrong* when some segment's estimate moved by more than
``WRONG_DEG`` (geodesic angle) from its estimate on the clean twin and is not NaN, and
*flagged* when a segment estimated on the clean twin is NaN (not visible, or not trusted).
The errors (overall, per segment, geodesic; ``snakelab.metrics``) are against the truth;
``family_summary`` gives each family's worst setting, the reproduction's rows.

The variants (``VARIANTS``): ``default`` is ``StereoPipeline()`` as a user gets it (the
cascade, the robust segmentation, every input check) and ``paper's preset`` is
``StereoPipeline(method="paper")``. The remedies' variants keep the paper's estimator and vary
the rest: ``before`` is the paper's whole-frame labelling without the novelty check;
``remedies`` the robust segmentation (``pipeline.ROBUST_SEGMENTATION``, the novelty check and the
stereo row check); ``remedies + white balance`` adds the grey-world chroma normalisation of the
segmenter; ``randomized`` is ``before`` trained with domain randomisation (``randomized_frame``:
random backgrounds, clutter, occluders, rig moves, resolutions and image shifts on the training
frames); ``all`` combines them. Each (shift, strength) is one ``snakelab.engine`` unit
(``shift_unit``: render the test frames under it, predict them with every pipeline), seeded
by the frame indices only and cached under the fitted pipelines' key, so the engine runs
them on local workers or a dask cluster.

Examples
--------
>>> wrong, flagged = frame_outcomes(np.zeros((2, 3, 3)), np.zeros((2, 3, 3)))
>>> wrong.tolist(), flagged.tolist()
([False, False], [False, False])
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from types import MappingProxyType

import cv2
import numpy as np
from joblib import Parallel, delayed

from .. import metrics, shifts
from .._checks import as_generator, check_int_range, check_number_range
from ..camera import PinholeCamera, StereoRig
from ..dataset import Dataset, frame_rng
from ..estimation import ConfigurationEstimator
from ..pipeline import PAPER_SEGMENTATION, StereoPipeline
from ..render import Clutter, Distractor, Occluder, render_shape
from ..robot import Robot
from ..studies import Study
from .common import STANDARD_BENCHMARK, progress_bar

__all__ = ["DISTRACTOR", "FAMILIES", "LEVELS", "SHIFTS", "STUDY", "TARGETS", "VARIANTS", "WRONG_DEG", "PipelinesRef",
           "check_targets", "family_summary", "frame_outcomes", "marker_distractors", "randomized_frame",
           "robustness_rows", "robustness_study", "robustness_summary", "shift_unit", "shifted_frame"]

WRONG_DEG = 10.0
"""A segment whose estimate moved more than this [deg] from its clean twin's is wrong."""

SHIFTS = MappingProxyType({
    "noise": ("added sensor noise sigma [grey levels]", (2.0, 4.0, 8.0)),
    "blur": ("blur sigma [px]", (0.5, 1.0, 1.5, 2.0)),
    "brightness": ("gain", (0.6, 0.7, 0.85, 1.15, 1.3, 1.4)),
    "white_balance": ("white-balance shift s, gains (1-s, 1, 1+s)", (0.05, 0.1, 0.2)),
    "jpeg": ("JPEG quality", (90, 70, 50, 30)),
    "resolution": ("camera resolution / trained resolution", (0.5, 0.75, 1.5)),
    "background": ("background (trained: bench)", ("plain", "fabric")),
    "clutter": ("objects of other colours", (2, 4, 8)),
    "near_marker": ("objects of a colour near a marker", (1, 2, 3)),
    "occlusion": ("occluding shaft radius [mm]", (2.0, 3.5, 5.0)),
    "distractor_size": ("a marker-coloured object's width [px], 20 px from the robot", (5, 10, 20, 40)),
    "distractor_gap": ("a marker-coloured object's gap to the robot [px], 10 px wide", (0, 5, 20, 50, 100)),
    "distractor_color": ("the object's colour: CIELAB (a, b) distance from a marker's", (0, 5, 10, 20, 40)),
    "distractor_count": ("marker-coloured objects, 10 px wide, 20 px from the robot", (1, 2, 3)),
    "distractor_one_camera": ("a marker-coloured object in the left image only: gap [px]", (0, 20, 100)),
    "rig_translation": ("rig moved after training [mm]", (1.0, 2.0, 5.0)),
    "rig_rotation": ("rig turned after training [deg]", (0.5, 1.0, 2.0)),
    "camera_rotation": ("the left camera alone turned after training [deg]", (0.5, 1.0, 2.0)),
    "focal_length": ("focal length / trained focal length", (0.98, 1.02)),
    "principal_point": ("principal point moved [px], both cameras", (2.0, 5.0, 10.0)),
    "out_of_frame": ("share of the robot's image extent pushed out of the frame", (0.1, 0.25)),
})
"""The study's shifts: ``name -> (what the strength is, strengths)``, read-only."""

FAMILIES = MappingProxyType({
    "the image": ("noise", "blur", "brightness", "white_balance", "jpeg", "resolution"),
    "the scene": ("background", "clutter", "near_marker", "occlusion"),
    "distractors": ("distractor_size", "distractor_gap", "distractor_color", "distractor_count",
                    "distractor_one_camera"),
    "the rig": ("rig_translation", "rig_rotation", "camera_rotation", "focal_length", "principal_point",
                "out_of_frame")})
"""The shift families: ``title -> shift names`` (read-only), one table row and one chart panel each."""

DISTRACTOR = MappingProxyType({"size": 10.0, "gap": 20.0, "color_distance": 0.0, "count": 1, "cameras": 2})
"""The distractor sweep's fixed settings (each ``distractor_*`` shift varies one): width and gap to
the robot [px in the left image], CIELAB (a, b) distance of its colour from a marker's, how many,
in how many cameras."""

LEVELS = MappingProxyType({
    "full": MappingProxyType({"n_train": 600, "n_test": 100, "strengths": None,
                              "variants": ("default", "paper's preset", "before", "all")}),
    "quick": MappingProxyType({"n_train": 60, "n_test": 10, "strengths": MappingProxyType({
        "blur": (1.5,), "brightness": (0.7, 1.3), "jpeg": (50,), "near_marker": (1,), "distractor_gap": (5,),
        "distractor_one_camera": (20,), "rig_rotation": (1.0,), "camera_rotation": (1.0,),
        "rig_translation": (2.0,), "focal_length": (1.02,), "out_of_frame": (0.25,)}),
        "variants": ("default", "paper's preset")}),
    "chapter": MappingProxyType({"n_train": 300, "n_test": 40, "strengths": MappingProxyType({
        "blur": (1.0, 2.0), "brightness": (0.7, 1.3), "jpeg": (90, 30), "background": ("fabric",),
        "near_marker": (1,), "occlusion": (3.5,), "distractor_size": (5, 40), "distractor_gap": (0, 100),
        "distractor_color": (0, 40), "distractor_count": (3,), "distractor_one_camera": (0,),
        "rig_translation": (2.0,), "rig_rotation": (1.0, 2.0), "camera_rotation": (1.0,),
        "focal_length": (1.02,), "principal_point": (5.0,), "out_of_frame": (0.25,)}),
        "variants": ("default", "paper's preset")}),
})
"""Sizes of the study: training and test frames, strengths (None: ``SHIFTS``) and variants (None:
``VARIANTS``). ``full`` and ``quick`` are the reproduction's (``full``: every setting, the default
and the paper's preset beside the remedies' two ends; ``quick``: one or two settings of each
family); ``chapter`` is chapter 10's run (the ends of every sweep)."""

VARIANTS = MappingProxyType({
    "default": MappingProxyType({"method": None, "segmentation": "robust", "white_balance": False,
                                 "randomized": False}),
    "paper's preset": MappingProxyType({"method": "paper", "segmentation": "robust", "white_balance": False,
                                        "randomized": False}),
    "before": MappingProxyType({"segmentation": "paper", "white_balance": False, "randomized": False}),
    "remedies": MappingProxyType({"segmentation": "robust", "white_balance": False, "randomized": False}),
    "remedies + white balance": MappingProxyType({"segmentation": "robust", "white_balance": True,
                                                  "randomized": False}),
    "randomized": MappingProxyType({"segmentation": "paper", "white_balance": False, "randomized": True}),
    "all": MappingProxyType({"segmentation": "robust", "white_balance": True, "randomized": True}),
})
"""The pipelines compared. ``default`` is ``StereoPipeline()`` as a user gets it (the cascade) and
``paper's preset`` is ``StereoPipeline(method="paper")``, both with the data set's marker colours.
The others keep the estimator given to the study (the paper's by default) and vary the rest:
segmentation (the paper's or ``pipeline.ROBUST_SEGMENTATION`` with the novelty check), grey-world
white balance, training with domain randomisation."""

TARGETS = MappingProxyType({"brightness": (0.7, 1.3), "rig_rotation": 1.0, "error_ratio": 1.3,
                            "near_marker": 1, "silently_wrong": 0.02})
"""What the remedies must reach: over brightness gains 0.7-1.3 and a 1 deg rig rotation, an error
within 1.3 x the clean error; with one distractor near a marker colour, at most 2 % of the
frames silently wrong."""

RANDOMIZATION = MappingProxyType({
    "background": (("bench", 0.5), ("plain", 0.25), ("fabric", 0.25)),
    "p_clutter": 0.5, "max_objects": 4, "p_near_marker": 0.3,
    "p_occluder": 0.2, "p_moved": 0.5, "max_translation_mm": 5.0, "max_rotation_deg": 2.0,
    "p_resolution": 0.2, "resolutions": (0.5, 0.75, 1.5),
})
"""How ``randomized_frame`` draws a training frame's conditions (the image shifts follow
``shifts.DEFAULT_RANDOMIZATION``)."""


def frame_outcomes(estimates, clean_estimates, wrong_deg: float = WRONG_DEG):
    """Per frame: silently wrong, and flagged, against the same pipeline's clean-twin estimates.

    Parameters
    ----------
    estimates, clean_estimates : array_like, shape (n, n_seg, 3)
        ZYX Euler angles [rad] on the shifted frames and on their clean twins (NaN rows:
        not visible or not trusted).
    wrong_deg : float
        Geodesic change [deg] beyond which an estimate is wrong.

    Returns
    -------
    wrong : numpy.ndarray, shape (n,), bool
        Some segment has a finite estimate that moved by more than ``wrong_deg``.
    flagged : numpy.ndarray, shape (n,), bool
        Some segment estimated on the clean twin is NaN here.

    Raises
    ------
    ValueError
        Arrays of different shapes.

    Examples
    --------
    >>> a = np.zeros((2, 1, 3)); b = a.copy(); b[0, 0, 0] = np.radians(20); b[1] = np.nan
    >>> [x.tolist() for x in frame_outcomes(b, a)]
    [[True, False], [False, True]]
    """
    est = np.asarray(estimates, dtype=float)
    ref = np.asarray(clean_estimates, dtype=float)
    if est.shape != ref.shape or est.ndim != 3:
        raise ValueError(f"estimates and clean_estimates must have one shape (n, n_seg, 3), got "
                         f"{est.shape} and {ref.shape}")
    moved = np.degrees(metrics.geodesic_errors(est, ref))
    wrong = np.any(np.nan_to_num(moved, nan=0.0) > wrong_deg, axis=1)
    missing = ~np.all(np.isfinite(est), axis=2) & np.all(np.isfinite(ref), axis=2)
    return wrong, missing.any(axis=1)


def _scaled_rig(rig: StereoRig, scale: float) -> StereoRig:
    """The rig with cameras of ``scale`` times the resolution (same field of view)."""
    cams = []
    for cam in rig.cameras:
        w, h = cam.image_size
        size = (int(round(w * scale)), int(round(h * scale)))
        sx, sy = size[0] / w, size[1] / h
        K = np.array(cam.K, dtype=float)
        K[0] *= sx
        K[1] *= sy
        K[0, 2] = (cam.K[0, 2] + 0.5) * sx - 0.5   # pixel centres, not corners, scale
        K[1, 2] = (cam.K[1, 2] + 0.5) * sy - 0.5
        cams.append(PinholeCamera(K, cam.dist, size, cam.R, cam.t))
    return StereoRig(*cams)


def _unit_vector(rng: np.random.Generator) -> np.ndarray:
    v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


def shifted_frame(shift: str, strength, robot: Robot, rig: StereoRig, shape, seed: int, index: int,
                  render_options: dict) -> tuple[np.ndarray, np.ndarray]:
    """One frame of the benchmark under a shift: its stereo pair, at the trained image size.

    The frame is rendered as the benchmark renders it (``render_options`` and
    ``dataset.frame_rng(seed, index)``), with the scene-level shift added; image-level
    shifts are applied to the finished pair. ``shift="none"`` is the clean twin.

    Parameters
    ----------
    shift : str
        ``"none"`` or a key of ``SHIFTS``.
    strength : float or str
        The shift's strength (see ``SHIFTS``).
    robot : snakelab.robot.Robot
        The robot.
    rig : snakelab.camera.StereoRig
        The trained rig.
    shape : snakelab.robot.RobotShape
        The frame's shape.
    seed : int
        The data set's seed.
    index : int
        The frame's index (seeds everything the shift draws).
    render_options : dict
        The data set's render options.

    Returns
    -------
    tuple of numpy.ndarray
        ``(left, right)``, BGR uint8 of ``rig.image_size``.

    Raises
    ------
    ValueError
        An unknown shift or a bad strength.

    Examples
    --------
    >>> from snakelab.robot import Robot
    >>> robot, rig = Robot(), StereoRig.default()
    >>> shape = robot.shape(np.array([[np.pi / 2 - 0.4, 0.3]] * 3))
    >>> left, right = shifted_frame("resolution", 0.5, robot, rig, shape, 0, 5, {})
    >>> left.shape
    (480, 640, 3)
    """
    rng = np.random.default_rng([seed, index, 11])  # what the shift draws, apart from the frame's
    if shift != "none" and shift not in SHIFTS and shift not in shifts.SHIFTS:
        raise ValueError(f"shift must be 'none' or one of {sorted(SHIFTS)}, got {shift!r}")
    view, opts = _scene(shift, strength, robot, rig, shape, rng, dict(render_options))
    frame = render_shape(robot, view, shape, frame_rng(seed, index), **opts)
    left, right = frame.left, frame.right
    if shift == "distractor_one_camera":  # the object hides from the right camera: its clean view
        right = render_shape(robot, view, shape, frame_rng(seed, index), **render_options).right
    if shift == "resolution":
        left, right = shifts.resize(left, rig.image_size), shifts.resize(right, rig.image_size)
    elif shift in shifts.SHIFTS:
        left = shifts.apply_shift(shift, left, strength, rng)
        right = shifts.apply_shift(shift, right, strength, rng)
    return left, right


def _scene(shift: str, strength, robot: Robot, rig: StereoRig, shape, rng, opts: dict):
    """``(rig, render options)`` of a scene-level shift (the trained ones for an image-level one)."""
    if shift == "background":
        opts["background"] = str(strength)
    elif shift in ("clutter", "near_marker"):
        n = int(strength)
        opts["clutter"] = Clutter(n_objects=n, n_near_marker=n if shift == "near_marker" else 0)
    elif shift.startswith("distractor_"):
        setting = dict(DISTRACTOR)
        key = {"distractor_size": "size", "distractor_gap": "gap", "distractor_color": "color_distance",
               "distractor_count": "count", "distractor_one_camera": "gap"}[shift]
        setting[key] = float(strength)
        opts["clutter"] = marker_distractors(rng, robot, rig, shape, size=setting["size"], gap=setting["gap"],
                                             color_distance=setting["color_distance"], count=int(setting["count"]))
    elif shift == "occlusion":
        r = float(strength) / 1000.0
        opts["occluder"] = Occluder.random(rng, rig, shape, disk_radius=robot.disk_radius, radius=(r, r))
    elif shift == "rig_translation":
        rig = rig.moved(translation=_unit_vector(rng) * float(strength) / 1000.0)
    elif shift == "rig_rotation":
        rig = rig.moved(rotation=_unit_vector(rng) * np.radians(float(strength)))
    elif shift == "camera_rotation":
        rig = _turned_left_camera(rig, _unit_vector(rng) * np.radians(float(strength)))
    elif shift == "focal_length":
        rig = _intrinsics_changed(rig, focal=float(strength))
    elif shift == "principal_point":
        angle = rng.uniform(0, 2 * np.pi)
        rig = _intrinsics_changed(rig, shift=float(strength) * np.array([np.cos(angle), np.sin(angle)]))
    elif shift == "out_of_frame":
        rig = _intrinsics_changed(rig, shift=_out_of_frame_shift(rig, shape, float(strength)))
    elif shift == "resolution":
        rig = _scaled_rig(rig, float(strength))
    return rig, opts


def _intrinsics_changed(rig: StereoRig, focal: float = 1.0, shift=(0.0, 0.0)) -> StereoRig:
    """Both cameras with ``focal`` times the focal length and the principal point moved by ``shift`` [px]."""
    cams = []
    for cam in rig.cameras:
        K = np.array(cam.K, dtype=float)
        K[0, 0] *= focal
        K[1, 1] *= focal
        K[:2, 2] += np.asarray(shift, dtype=float)
        cams.append(PinholeCamera(K, cam.dist, cam.image_size, cam.R, cam.t))
    return StereoRig(*cams)


def _turned_left_camera(rig: StereoRig, rotation) -> StereoRig:
    """The rig with its left camera alone turned about its optical centre by a world-frame rotation vector."""
    cam = rig.left
    Q = cv2.Rodrigues(np.asarray(rotation, dtype=float).reshape(3, 1))[0]
    R = np.asarray(cam.R, dtype=float) @ Q.T
    return StereoRig(PinholeCamera(cam.K, cam.dist, cam.image_size, R, -R @ cam.center), rig.right)


def _out_of_frame_shift(rig: StereoRig, shape, fraction: float) -> np.ndarray:
    """The principal-point shift [px] that pushes ``fraction`` of the robot's extent in the left image,
    along its base-to-tip direction, past the image border on the tip's side."""
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"out_of_frame strength must lie in (0, 1), got {fraction!r}")
    pts = np.asarray(shape.disk_centers, dtype=float).reshape(-1, 3)
    uv = rig.left.project(pts)
    direction = uv[-1] - rig.left.project(np.asarray(shape.base_position, dtype=float))
    axis = int(np.argmax(np.abs(direction)))
    lo, hi = uv[:, axis].min(), uv[:, axis].max()
    border = rig.image_size[axis] - 0.5
    out = np.zeros(2)
    out[axis] = (border - (hi - fraction * (hi - lo))) if direction[axis] >= 0 else (-0.5 - (lo + fraction * (hi - lo)))
    return out


def marker_distractors(rng, robot: Robot, rig: StereoRig, shape, *, size: float = 10.0, gap: float = 20.0,
                       color_distance: float = 0.0, count: int = 1) -> list:
    """Upright cylinders of a marker's colour beside the robot, placed in pixels of the left image.

    Each object takes a random segment's marker colour, moved by ``color_distance`` in a random
    direction of CIELAB's (a, b) plane, and stands beside a random disk of the robot (of any
    segment, drawn apart from the colour): at that
    disk's depth, across the robot's image direction there, with ``gap`` pixels between the
    disk's rim and its own, ``size`` pixels wide and high (both measured in the left image).

    Parameters
    ----------
    rng : numpy.random.Generator or int
        Draws the disks, sides and colour directions.
    robot : snakelab.robot.Robot
        The robot (its marker colours and disk radius).
    rig : snakelab.camera.StereoRig
        The rig the frame is rendered with.
    shape : snakelab.robot.RobotShape
        The frame's shape.
    size : float
        Width and height [px], in ``[1, 200]``.
    gap : float
        Gap to the robot's rim [px], in ``[0, 400]`` (0: touching).
    color_distance : float
        (a, b) distance of the colour from the marker's, in ``[0, 100]``.
    count : int
        How many objects, in ``[1, 16]``.

    Returns
    -------
    list of snakelab.render.Distractor
        The objects, for ``render_shape(..., clutter=...)``.

    Raises
    ------
    ValueError
        A setting out of range (named in the message).

    Examples
    --------
    >>> from snakelab.robot import Robot
    >>> robot, rig = Robot(), StereoRig.default()
    >>> shape = robot.shape(np.array([[np.pi / 2 - 0.4, 0.3]] * 3))
    >>> [type(d).__name__ for d in marker_distractors(0, robot, rig, shape, count=2)]
    ['Distractor', 'Distractor']
    """
    size = check_number_range(size, "size", 1.0, 200.0, "px")
    gap = check_number_range(gap, "gap", 0.0, 400.0, "px")
    color_distance = check_number_range(color_distance, "color_distance", 0.0, 100.0, "CIELAB units")
    count = check_int_range(count, "count", 1, 16)
    rng = as_generator(rng)
    cam = rig.left
    centers = np.asarray(shape.disk_centers, dtype=float)          # (n_seg, n_disks, 3)
    n_seg, n_disks = centers.shape[:2]
    axes = np.asarray(cam.R, dtype=float)[:2]                         # camera x, y in world coordinates
    focal = float(np.asarray(cam.K, dtype=float)[0, 0])
    out = []
    for _ in range(count):
        seg, at, k = int(rng.integers(n_seg)), int(rng.integers(n_seg)), int(rng.integers(n_disks))
        p = centers[at, k]
        along = centers[at, min(k + 1, n_disks - 1)] - centers[at, max(k - 1, 0)]
        t = axes @ along
        t = t / np.linalg.norm(t) if np.linalg.norm(t) > 0 else np.array([1.0, 0.0])
        side = np.array([-t[1], t[0]]) * rng.choice([-1.0, 1.0])
        m_per_px = float(cam.depth(p)) / focal
        radius = 0.5 * size * m_per_px
        center = p + (side @ axes) * (robot.disk_radius + gap * m_per_px + radius)
        out.append(Distractor(center, radius=radius, height=size * m_per_px,
                              color=_moved_color(robot.colors[seg], color_distance, rng.uniform(0, 2 * np.pi))))
    return out


def _moved_color(bgr, distance: float, angle: float) -> tuple:
    """A BGR colour moved by ``distance`` along ``angle`` in CIELAB's (a, b) plane (lightness kept)."""
    if distance == 0:
        return tuple(int(c) for c in bgr)   # the marker's own (a round trip through 8-bit Lab is not exact)
    lab = cv2.cvtColor(np.uint8([[bgr]]), cv2.COLOR_BGR2LAB).astype(float)
    lab[0, 0, 1:] += distance * np.array([np.cos(angle), np.sin(angle)])
    moved = cv2.cvtColor(np.clip(np.rint(lab), 0, 255).astype(np.uint8), cv2.COLOR_LAB2BGR)
    return tuple(int(c) for c in moved[0, 0])


def randomized_frame(robot: Robot, rig: StereoRig, shape, seed: int, index: int,
                     render_options: dict) -> tuple[np.ndarray, np.ndarray]:
    """A training frame under random conditions (domain randomisation, ``RANDOMIZATION``).

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The robot.
    rig : snakelab.camera.StereoRig
        The trained rig.
    shape : snakelab.robot.RobotShape
        The frame's shape.
    seed : int
        The data set's seed.
    index : int
        The frame's index (seeds the conditions).
    render_options : dict
        The data set's render options (the background is drawn anew).

    Returns
    -------
    tuple of numpy.ndarray
        ``(left, right)``, BGR uint8 of ``rig.image_size``.

    Examples
    --------
    >>> from snakelab.robot import Robot
    >>> robot, rig = Robot(), StereoRig.default()
    >>> shape = robot.shape(np.array([[np.pi / 2 - 0.4, 0.3]] * 3))
    >>> a = randomized_frame(robot, rig, shape, 0, 3, {})
    >>> bool(np.array_equal(a[0], randomized_frame(robot, rig, shape, 0, 3, {})[0]))
    True
    """
    R = RANDOMIZATION
    rng = np.random.default_rng([seed, index, 23])
    opts = dict(render_options)
    kinds, weights = zip(*R["background"], strict=True)
    opts["background"] = str(rng.choice(kinds, p=np.array(weights) / sum(weights)))
    if rng.random() < R["p_clutter"]:
        n = int(rng.integers(1, R["max_objects"] + 1))
        opts["clutter"] = Clutter(n_objects=n, n_near_marker=int(rng.random() < R["p_near_marker"]))
    if rng.random() < R["p_occluder"]:
        opts["occluder"] = Occluder.random(rng, rig, shape, disk_radius=robot.disk_radius)
    view = rig
    if rng.random() < R["p_moved"]:
        view = view.moved(rotation=_unit_vector(rng) * np.radians(R["max_rotation_deg"]) * rng.random(),
                          translation=_unit_vector(rng) * R["max_translation_mm"] / 1000 * rng.random())
    scale = 1.0
    if rng.random() < R["p_resolution"]:
        scale = float(rng.choice(R["resolutions"]))
        view = _scaled_rig(view, scale)
    frame = render_shape(robot, view, shape, frame_rng(seed, index), **opts)
    left, right = frame.left, frame.right
    if scale != 1.0:
        left, right = shifts.resize(left, rig.image_size), shifts.resize(right, rig.image_size)
    return shifts.randomize_pair(left, right, rng)


def _pipeline(spec, estimator, colors=None) -> StereoPipeline:
    if "method" in spec:  # as a user builds it (method None: the default's), its own estimator
        method = {} if spec["method"] is None else {"method": spec["method"]}
        return StereoPipeline(segment_colors=colors, on_suspicious_input="ignore", **method)
    seg = {"white_balance": True} if spec["white_balance"] else {}
    if spec["segmentation"] == "paper":
        return StereoPipeline(segment_colors=colors, segmenter_options={**PAPER_SEGMENTATION, **seg},
                              max_novelty=None, stereo_check=False, estimator=estimator,
                              on_suspicious_input="ignore")
    return StereoPipeline(segment_colors=colors, segmenter_options=seg or None, estimator=estimator,
                          on_suspicious_input="ignore")


@dataclass(frozen=True, eq=False)
class PipelinesRef:
    """The study's fitted pipelines given to its units (an ``engine`` reference), named by ``key``.

    Parameters
    ----------
    pipelines : dict of str to StereoPipeline
        Fitted, by variant.
    key : str
        What they were fitted from (data set, sizes, variants, estimator, code).

    Examples
    --------
    >>> PipelinesRef({}, "ab12").manifest()
    {'robustness_pipelines': 'ab12'}
    """

    pipelines: dict
    key: str

    def load(self) -> dict:
        """The pipelines.

        Returns
        -------
        dict of str to StereoPipeline
            As given.
        """
        return self.pipelines

    def manifest(self) -> dict:
        """What names the pipelines in a unit's key.

        Returns
        -------
        dict
            ``{"robustness_pipelines": key}``.
        """
        return {"robustness_pipelines": self.key}


_UNIT_CODE = ("snakelab.shifts", "snakelab.render", "snakelab.camera", "snakelab.pipeline",
              "snakelab.segmentation")
"""Modules whose code the shift units run besides this one's (in their cache keys)."""


def shift_unit(*, pipelines, dataset, shift: str, strength, indices) -> dict:
    """Every pipeline's estimates on the test frames under one (shift, strength): one engine unit.

    Parameters
    ----------
    pipelines : PipelinesRef
        The fitted pipelines.
    dataset : snakelab.dataset.DatasetRef
        The benchmark.
    shift : str
        ``"none"`` (the clean twins) or a key of ``SHIFTS``.
    strength : float, str or None
        The shift's strength.
    indices : list of int
        The test frames.

    Returns
    -------
    dict
        Per variant, the estimates ``(n, n_seg, 3)`` [rad] as lists (NaN: not estimated).
    """
    from .. import engine

    pipes, ds = engine.load(pipelines), engine.load(dataset)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # segments missing from a fit frame, etc.
        pairs = [shifted_frame(shift, strength, ds.robot, ds.rig, ds.shape(i), ds.seed, int(i), ds.render_options)
                 for i in indices]
        L, R = [p[0] for p in pairs], [p[1] for p in pairs]
        return {name: pipe.predict_many(L, R, progress=False).tolist() for name, pipe in pipes.items()}


def _train(dataset: Dataset, indices, randomized: bool, n_jobs: int):
    """The training pairs: the benchmark's frames, or the same shapes under random conditions
    (frame ``indices[0]`` is left clean: the segmenter is fitted on it)."""
    if not randomized:
        frames = [dataset.frame(int(i)) for i in indices]
        return [f.left for f in frames], [f.right for f in frames]
    pairs = Parallel(n_jobs=n_jobs)(
        delayed(randomized_frame)(dataset.robot, dataset.rig, dataset.shape(int(i)), dataset.seed, int(i),
                                  dataset.render_options) for i in indices[1:])
    first = dataset.frame(int(indices[0]))
    return [first.left] + [p[0] for p in pairs], [first.right] + [p[1] for p in pairs]


def _summary(est, clean, truth) -> dict:
    wrong, flagged = frame_outcomes(est, clean)
    s = metrics.error_summary(est, truth)
    absolute = np.degrees(metrics.geodesic_errors(est, truth))
    return {"overall": s["overall"], "per_segment": s["per_segment"], "geodesic": s["geodesic"],
            "per_segment_geodesic": s["per_segment_geodesic"],
            "silently_wrong": float(wrong.mean()), "flagged": float(flagged.mean()),
            "wrong_vs_truth": float(np.mean(np.any(np.nan_to_num(absolute) > WRONG_DEG, axis=1)))}


def robustness_study(dataset: Dataset, n_train: int = 600, n_test: int = 100, *, strengths=None,
                     variants=None, estimator=None, n_jobs: int = 2, progress: bool = True, cache_dir=None,
                     engine=None) -> dict:
    """Train on clean frames, test under every shift and strength, with and without the remedies.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        The benchmark (e.g. ``experiments.benchmark_dataset()``); its first ``n_train``
        frames train, its last ``n_test`` frames test.
    n_train : int
        Training frames, at least 20.
    n_test : int
        Test frames per (shift, strength), at least 1.
    strengths : mapping of str to sequence or None
        ``{shift: strengths}`` to run (None: every shift of ``SHIFTS`` at its strengths).
    variants : sequence of str or None
        Names from ``VARIANTS`` (None: all).
    estimator : ConfigurationEstimator or None
        The estimator of the variants that do not name a method (cloned); None:
        ``ConfigurationEstimator.paper()``, so that they do not move when the pipeline's default
        estimator does. ``default`` and ``paper's preset`` use their method's own.
    n_jobs : int
        joblib workers over the (shift, strength) units (without ``engine``).
    progress : bool
        A ``tqdm.auto`` bar over the units.
    cache_dir : str, os.PathLike or None
        Where the units' results are cached (without ``engine``; None: in memory only).
    engine : snakelab.engine.Engine or None
        Runs the units (``shift_unit``, one per shift and strength, keyed by the fitted
        pipelines and the frames), cached one by one; None: a local one.

    Returns
    -------
    dict
        ``variants``, ``n_train``, ``n_test``, ``wrong_deg``; ``clean``: per variant the
        summary on the clean test frames; ``shifts``: per shift its ``unit``,
        ``strengths`` and per variant lists over the strengths of ``overall``,
        ``per_segment`` (per strength a list per segment), ``geodesic``,
        ``per_segment_geodesic``, ``silently_wrong``, ``flagged``, ``wrong_vs_truth``
        (fractions of frames); ``targets``: ``TARGETS`` checked (``check_targets``).

    Raises
    ------
    ValueError
        Too few frames, an unknown shift or variant.

    Examples
    --------
    >>> from snakelab.experiments import benchmark_dataset
    >>> r = robustness_study(benchmark_dataset(40, progress=False), 30, 4,  # doctest: +SKIP
    ...                      strengths={"blur": (1.0,)}, variants=["before"], progress=False)
    >>> r["shifts"]["blur"]["before"]["overall"]  # doctest: +SKIP
    [...]
    """
    n = len(dataset)
    if not (isinstance(n_train, (int, np.integer)) and isinstance(n_test, (int, np.integer))):
        raise TypeError(f"n_train and n_test must be integers, got {n_train!r} and {n_test!r}")
    if n_train < 20 or n_test < 1 or n_train + n_test > n:
        raise ValueError(f"n_train (>= 20) + n_test (>= 1) must fit the data set's {n} frames, got "
                         f"{n_train} + {n_test}")
    chosen = {k: tuple(v) for k, (_, v) in SHIFTS.items()} if strengths is None else {
        k: tuple(v) for k, v in dict(strengths).items()}
    unknown = sorted(set(chosen) - set(SHIFTS))
    if unknown:
        raise ValueError(f"unknown shifts {unknown} (known: {sorted(SHIFTS)})")
    names = list(VARIANTS) if variants is None else list(variants)
    if not names or set(names) - set(VARIANTS):
        raise ValueError(f"variants must be names from {list(VARIANTS)}, got {variants!r}")
    est = ConfigurationEstimator.paper() if estimator is None else estimator
    train_idx = np.arange(n_train)
    test_idx = np.arange(n - n_test, n)
    E_train, E_test = dataset.targets[:n_train], dataset.targets[test_idx]
    pipelines, colors = {}, dataset.robot.colors
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for randomized in progress_bar((False, True), 2, "robustness: training", progress):
            group = [v for v in names if VARIANTS[v]["randomized"] == randomized]
            if group:  # one set of training images in memory at a time
                L, R = _train(dataset, train_idx, randomized, n_jobs)
                for name in group:
                    pipelines[name] = _pipeline(VARIANTS[name], est, colors).fit(L, R, E_train)
                del L, R
    pipelines = {v: pipelines[v] for v in names}
    from .. import cache
    from .. import engine as _engine

    units = [("none", None)] + [(k, s) for k, vals in chosen.items() for s in vals]
    key = cache.manifest_key({"dataset": dataset.key, "n_train": int(n_train), "variants": names,
                              "estimator": repr(est),
                              "code": _engine.code_fingerprint(_train, _pipeline, *_UNIT_CODE, "snakelab.estimation")})
    refs = {"pipelines": PipelinesRef(pipelines, key), "dataset": dataset.ref(), "indices": test_idx.tolist()}
    jobs = [_engine.Unit(shift_unit, {**refs, "shift": k, "strength": s}, label="robustness-shift",
                         cost=2.0 if k in ("resolution", "background", "clutter", "near_marker") else 1.0,
                         code=_UNIT_CODE) for k, s in units]
    runner = _engine.Engine(cache_dir, n_jobs, progress) if engine is None else engine
    runs = [{v: np.asarray(r[v], dtype=float) for v in names}
            for r in runner.run(jobs, studies=["robustness"] * len(jobs), desc="robustness: shifts")]
    clean = runs[0]
    out = {"variants": names, "n_train": int(n_train), "n_test": int(n_test), "wrong_deg": WRONG_DEG,
           "clean": {v: _summary(clean[v], clean[v], E_test) for v in names}, "shifts": {}}
    for (k, s), run in zip(units[1:], runs[1:], strict=True):
        entry = out["shifts"].setdefault(k, {"unit": SHIFTS[k][0], "strengths": [],
                                             **{v: {} for v in names}})
        entry["strengths"].append(s)
        for v in names:
            for key, value in _summary(run[v], clean[v], E_test).items():
                entry[v].setdefault(key, []).append(value)
    out["targets"] = check_targets(out)
    return out


def check_targets(result: dict) -> dict:
    """Whether each variant of a study result meets the targets (``TARGETS``).

    Parameters
    ----------
    result : dict
        As returned by ``robustness_study``.

    Returns
    -------
    dict
        Per variant: ``brightness_error_ratio`` (the largest overall error over the
        brightness strengths in the target's range, over the clean error),
        ``rotation_error_ratio`` (at the target's rotation), ``near_marker_silently_wrong``
        (fraction of frames, one distractor); NaN where the study did not run that
        setting; and ``met`` (all three within the targets, where measured).

    Examples
    --------
    >>> check_targets({"variants": [], "shifts": {}, "clean": {}})
    {}
    """
    T = TARGETS
    out = {}
    for v in result["variants"]:
        clean = result["clean"][v]["overall"]
        row = {"brightness_error_ratio": np.nan, "rotation_error_ratio": np.nan,
               "near_marker_silently_wrong": np.nan}
        sh = result["shifts"]
        if "brightness" in sh:
            lo, hi = T["brightness"]
            vals = [e for s, e in zip(sh["brightness"]["strengths"], sh["brightness"][v]["overall"], strict=True)
                    if lo - 1e-9 <= s <= hi + 1e-9]
            if vals:
                row["brightness_error_ratio"] = float(np.max(vals) / clean)
        for key, name, field in (("rig_rotation", "rotation_error_ratio", "overall"),
                                 ("near_marker", "near_marker_silently_wrong", "silently_wrong")):
            if key in sh and T[key] in sh[key]["strengths"]:
                value = sh[key][v][field][sh[key]["strengths"].index(T[key])]
                row[name] = float(value / clean) if field == "overall" else float(value)
        checks = [row["brightness_error_ratio"] <= T["error_ratio"], row["rotation_error_ratio"] <= T["error_ratio"],
                  row["near_marker_silently_wrong"] <= T["silently_wrong"]]
        measured = [np.isfinite(x) for x in (row["brightness_error_ratio"], row["rotation_error_ratio"],
                                             row["near_marker_silently_wrong"])]
        row["met"] = bool(all(c for c, m in zip(checks, measured, strict=True) if m) and any(measured))
        out[v] = row
    return out


# ---------------------------------------------------------------- the study record

def _level_settings(level: str) -> tuple:
    """``(n_train, n_test, strengths or None, variants)`` of a level (``LEVELS``)."""
    cfg = LEVELS[level]
    strengths = None if cfg["strengths"] is None else {k: tuple(v) for k, v in cfg["strengths"].items()}
    variants = list(VARIANTS) if cfg["variants"] is None else list(cfg["variants"])
    return cfg["n_train"], cfg["n_test"], strengths, variants


def _params(ctx) -> dict:
    n_train, n_test, strengths, variants = _level_settings(ctx.level)
    return {"n_train": n_train, "n_test": n_test,
            "strengths": strengths or {k: list(v) for k, (_, v) in SHIFTS.items()},
            "variants": variants, "benchmark": dict(STANDARD_BENCHMARK["render_options"])}


def _robustness(ctx) -> dict:
    n_train, n_test, strengths, variants = _level_settings(ctx.level)
    return robustness_study(ctx.dataset, n_train, n_test, strengths=strengths, variants=variants,
                            n_jobs=ctx.n_jobs, progress=ctx.progress, cache_dir=ctx.cache_dir, engine=ctx.engine)


def family_summary(result: dict) -> dict:
    """Per variant and shift family: the worst setting's error ratio, silently wrong and flagged frames.

    Parameters
    ----------
    result : dict
        As returned by ``robustness_study``.

    Returns
    -------
    dict
        ``{variant: {family: {...}}}`` over the families of ``FAMILIES`` the study ran, each with
        ``error_ratio`` (the largest overall error over the clean one) and its ``setting``
        (``"shift strength"``), ``silently_wrong`` and ``flagged`` (the largest counts of frames
        of one setting) with theirs, and ``n`` (test frames per setting).

    Examples
    --------
    >>> family_summary({"variants": [], "shifts": {}, "clean": {}, "n_test": 4})
    {}
    """
    n = int(result["n_test"])
    out = {}
    for v in result["variants"]:
        clean = result["clean"][v]["overall"]
        rows = {}
        for family, names in FAMILIES.items():
            settings = [(k, i, s) for k in names if k in result["shifts"]
                        for i, s in enumerate(result["shifts"][k]["strengths"])]
            if not settings:
                continue
            row = {"n": n}
            for field, scale in (("error_ratio", 1.0 / clean), ("silently_wrong", n), ("flagged", n)):
                key = "overall" if field == "error_ratio" else field
                values = [float(result["shifts"][k][v][key][i]) * scale for k, i, _ in settings]
                j = int(np.nanargmax(values)) if np.any(np.isfinite(values)) else 0
                row[field] = float(values[j]) if field == "error_ratio" else int(round(values[j]))
                row[field.replace("error_ratio", "ratio") + "_setting"] = f"{settings[j][0]} {settings[j][2]}"
            rows[family] = row
        out[v] = rows
    return out


def robustness_summary(results: dict) -> dict:
    """Headline figures of the study for ``results/summary.json``.

    Parameters
    ----------
    results : dict
        The merged study results (``results["robustness"]``).

    Returns
    -------
    dict
        ``robustness_clean_error_deg`` (per variant), ``robustness_brightness_ratio``,
        ``robustness_rotation_ratio``, ``robustness_near_marker_wrong``,
        ``robustness_targets_met`` (per variant) and ``robustness_families``
        (``family_summary``).
    """
    r = results["robustness"]
    t = r["targets"]
    return {"robustness_clean_error_deg": {v: r["clean"][v]["overall"] for v in r["variants"]},
            "robustness_brightness_ratio": {v: t[v]["brightness_error_ratio"] for v in r["variants"]},
            "robustness_rotation_ratio": {v: t[v]["rotation_error_ratio"] for v in r["variants"]},
            "robustness_near_marker_wrong": {v: t[v]["near_marker_silently_wrong"] for v in r["variants"]},
            "robustness_targets_met": {v: t[v]["met"] for v in r["variants"]},
            "robustness_families": family_summary(r)}


def robustness_rows(summary: dict) -> list[tuple[str, str, str]]:
    """Rows of the side-by-side table: per variant the clean error, then per shift family its worst setting.

    Parameters
    ----------
    summary : dict
        With the keys of ``robustness_summary``.

    Returns
    -------
    list of tuple of str
        ``(quantity, paper, snakelab)``: for the default, the paper's preset and the remedies'
        variants the study ran, the clean error, and per family the largest error ratio (its
        setting), the most frames silently wrong (> ``WRONG_DEG`` from the clean twin) of one
        setting (its setting) and the most flagged.
    """
    s = summary
    rows = []
    for v in ("default", "paper's preset", "before", "remedies", "all"):
        if v not in s["robustness_clean_error_deg"]:
            continue
        rows.append((f"robustness [{v}]: clean error", "-", f"{s['robustness_clean_error_deg'][v]:.2f} deg"))
        for family, f in s["robustness_families"][v].items():
            rows.append((f"robustness [{v}], {family}: worst error ratio; frames silently wrong, flagged",
                         "- (<= 1.3 x; <= 2 %)",
                         f"{f['error_ratio']:.2f} x ({f['ratio_setting']}); {f['silently_wrong']} of {f['n']} "
                         f"({f['silently_wrong_setting']}), {f['flagged']}"))
    return rows


STUDY = Study("robustness", _robustness, _params, plan=False, summary=robustness_summary, rows=robustness_rows,
              figures=(("robustness-error.png", "robustness:plot_robustness", {"metric": "overall"}),
                       ("robustness-wrong.png", "robustness:plot_robustness", {"metric": "silently_wrong"})))
"""The robustness study at the reproduction's levels, as a study record."""
