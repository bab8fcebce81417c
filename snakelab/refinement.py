"""Analysis by synthesis: the learned estimate refined until the robot model fits both images.

With a calibrated rig (``snakelab.camera.StereoRig.from_opencv``) every edge pixel of every
segment, in both views, constrains the configuration. The robot model (``snakelab.robot.Robot``:
segment lengths, disk radius and thickness) of a configuration is projected through the rig,
and the configuration of the whole chain is adjusted jointly (``scipy.optimize.least_squares``,
robust ``soft_l1`` loss) until its outline lies on each segment's edges in each camera.

The model's outline (``outline_points``): for each disk, the two points of its side wall
that project furthest to either side of the segment's image (on the disk's mid-plane, the
rim point whose image moves furthest along the image normal of the backbone, to first
order of the perspective at the disk's centre), and for the last segment the end disk's
rim point furthest along the backbone (on the face turned that way). Each is compared with the distance transform
(``cv2.distanceTransform``) of that segment's Sobel edge pixels in that camera
(``EdgeMaps``): the residual of a point is its signed distance [px] to the outline of its
own segment's mask. Only the model's points look into the images, so pixels far from the model (a
distractor's, another object's) do not pull it; an occluded part of the outline costs at
most linearly (the robust loss).

Parameters are the segments' bend vectors (``kinematics.bend_vectors``), smooth through the
straight configuration. What the outline does not see is left to a prior on the start
(``prior_sigma``): a narrow rig sees a disk's depth only through the disparity of its
outline (the workbook's 70 mm at 30 cm: about 0.7 px per mm), so bending towards or away
from the cameras is weakly seen, and the outline alone settles up to a few degrees off the
truth there; a wide rig (200 mm) recovers the configuration from the outline alone.

The residual of a segment (median distance of its outline points to its outline in both
cameras, px) is its confidence: a refinement that does not converge, or
ends with a segment's residual above ``Refiner.max_residual_`` (learned from the training
frames), gives NaN for it and a ``RefinementWarning``.

A calibration gives the cameras relative to each other, not the robot's base:
``estimate_base_pose`` finds the base's pose in the rig's frame from labelled frames (a
rigid fit of the segments' triangulated outlines to the model, then the same outline
residual over the pose), and reports its residuals. ``Refiner`` holds the rig, the robot,
the base pose and the residual scale; ``StereoPipeline(rig=..., refine=True)`` fits one.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from . import kinematics
from .camera import StereoRig
from .robot import Robot

__all__ = ["BasePose", "EdgeMaps", "RefinementResult", "RefinementWarning", "Refiner", "estimate_base_pose",
           "fit_pipeline_refiner", "held_out_estimates", "learned_prior", "outline_points", "refine_descriptions",
           "refine_configuration", "segment_residuals"]

_EPS_DIR = 1e-3  # [m] along the backbone, for the image direction of a disk's axis
_PAD = 16  # [px] around a segment's edges in its distance map (beyond it: plus the distance to the box)
_BEND_BOUND = 2.2  # [rad] on each bend-vector component: the bend stays below pi (2.2 sqrt 2 = 3.11)


class RefinementWarning(UserWarning):
    """A refinement that did not converge or ended with a poor fit: its segments are NaN.

    Examples
    --------
    >>> issubclass(RefinementWarning, UserWarning)
    True
    """


# ---------------------------------------------------------------- the model's outline

def _rim(c, n, g, r, half_h):
    """The rim point of disks (centres ``c``, normals ``n``) furthest along world directions ``g``."""
    gn = np.sum(g * n, axis=-1, keepdims=True)
    gp = g - gn * n
    gp /= np.maximum(np.linalg.norm(gp, axis=-1, keepdims=True), 1e-12)
    return c + r * gp + half_h * np.sign(gn) * n


def outline_points(robot: Robot, rig: StereoRig, configs) -> tuple[np.ndarray, np.ndarray]:
    """The model's outline points of configurations, in pixels of both cameras.

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The geometry (lengths, disk radius and thickness, disks per segment).
    rig : snakelab.camera.StereoRig
        The rig, its world frame the robot's base frame (``StereoRig.placed``).
    configs : array_like, shape (..., n_seg, 2)
        ``[theta_L, delta]`` rows [rad].

    Returns
    -------
    uv_left, uv_right : numpy.ndarray, shape (..., n_seg, 2 n_disks + 1, 2)
        Per segment: the two side points of each disk, then the tip point (the end disk's
        rim furthest along the backbone; NaN for all but the last segment, whose end is
        not covered by a following segment).

    Raises
    ------
    ValueError
        Malformed configurations, or a point behind a camera.

    Examples
    --------
    >>> uv_l, uv_r = outline_points(Robot(), StereoRig.default(), np.tile([np.pi / 2, 0.0], (3, 1)))
    >>> uv_l.shape, bool(np.isnan(uv_l[0, -1]).all()), bool(np.isfinite(uv_l[2]).all())
    ((3, 17, 2), True, True)
    """
    shape = robot.shape(configs)
    c = shape.disk_centers
    n = shape.disk_frames[..., :, 2]
    out = []
    for cam in rig.cameras:
        both = cam.project(np.stack([c, c + _EPS_DIR * n]))
        d = both[1] - both[0]
        d /= np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
        m = np.stack([-d[..., 1], d[..., 0]], axis=-1)
        xc = cam.to_camera(c)

        def world_direction(v, xc, R=cam.R):  # gradient of v . pi(X) at disk centres xc (camera frame)
            z = xc[..., 2:3]
            gc = np.concatenate([v / z, -np.sum(v * xc[..., :2], axis=-1, keepdims=True) / z ** 2], axis=-1)
            return gc @ R

        r, half_h = robot.disk_radius, robot.disk_thickness / 2
        # the side wall's extreme line is parallel to the axis (g . n = m . J n = 0): its middle, on the mid-plane
        side = [_rim(c, n, world_direction(s * m, xc), r, 0.0) for s in (1, -1)]
        tip = _rim(c[..., -1:, :], n[..., -1:, :], world_direction(d[..., -1:, :], xc[..., -1:, :]), r, half_h)
        pts = np.concatenate([np.stack(side, axis=-2).reshape(c.shape[:-2] + (-1, 3)), tip], axis=-2)
        uv = cam.project(pts)
        uv[..., :-1, -1, :] = np.nan
        out.append(uv)
    return out[0], out[1]


# ---------------------------------------------------------------- the images' edges

@dataclass(frozen=True, eq=False)
class EdgeMaps:
    """Distance transforms of each segment's edge pixels in each camera, each in a box around them.

    Parameters
    ----------
    maps : tuple of tuple of (numpy.ndarray or None)
        ``maps[camera][segment]``: float32 signed distances [px] to that segment's outline in
        that camera (negative inside), over the box; None for a segment without edges. The
        outline is the middle of the Sobel band (``segmentation.sobel_edge_points``: one pixel
        inside, one outside); inside is what the region outside the band, flood-filled from
        the box's corner, does not reach.
    origins : numpy.ndarray, shape (2, n_seg, 2)
        The boxes' top-left pixels ``(x0, y0)``.

    Examples
    --------
    >>> from snakelab.segmentation import sobel_edge_points
    >>> mask = np.zeros((40, 40), bool)
    >>> mask[10:30, 10:30] = True  # its outline runs along x = 9.5 and x = 29.5
    >>> maps = EdgeMaps.from_points([[sobel_edge_points(mask)], [sobel_edge_points(mask)]])
    >>> maps.sample(0, 0, np.array([[9.5, 20.0], [5.5, 20.0], [12.5, 20.0], [29.5, 15.0]])).tolist()
    [0.0, 4.0, -3.0, 0.0]
    """

    maps: tuple
    origins: np.ndarray

    @classmethod
    def from_points(cls, points) -> EdgeMaps:
        """The maps of edge pixels.

        Parameters
        ----------
        points : sequence of 2 sequences of numpy.ndarray
            ``points[camera][segment]``: ``(n, 2)`` edge pixels ``(x, y)`` (e.g.
            ``SegmentEdges.points`` of each camera).

        Returns
        -------
        EdgeMaps
            The maps.

        Raises
        ------
        ValueError
            Not two cameras of the same segment count.
        """
        if len(points) != 2 or len(points[0]) != len(points[1]):
            raise ValueError("points must hold the edge pixels of every segment in each of two cameras, "
                             f"got {len(points)} camera(s)")
        maps, origins = [], np.zeros((2, len(points[0]), 2))
        for i, cam in enumerate(points):
            row = []
            for k, p in enumerate(cam):
                p = np.asarray(p, dtype=float).reshape(-1, 2)
                if len(p) == 0:
                    row.append(None)
                    continue
                lo = np.floor(p.min(axis=0)).astype(int) - _PAD
                ij = np.rint(p - lo).astype(int)
                w, h = ij.max(axis=0) + _PAD + 1
                band = np.zeros((h + 2, w + 2), np.uint8)
                band[ij[:, 1] + 1, ij[:, 0] + 1] = 1
                outside = np.zeros((h + 4, w + 4), np.uint8)  # floodFill's mask: the band, and what it reaches
                outside[1:-1, 1:-1] = band
                cv2.floodFill(band, outside, (0, 0), 2, flags=4 | (255 << 8) | cv2.FLOODFILL_MASK_ONLY)
                out = outside[2:-2, 2:-2] == 255
                d_out, d_in = _exact_distances(out), _exact_distances(~out)
                # the outline runs between the band's two pixels: 1.5 px inside the region outside it
                row.append((d_out - d_in + np.where(out, 0.5, 1.5)).astype(np.float32))
                origins[i, k] = lo
            maps.append(tuple(row))
        return cls(tuple(maps), origins)

    def sample(self, camera: int, segment: int, uv: np.ndarray) -> np.ndarray:
        """Distances [px] at pixel positions, bilinear; beyond the box, plus the distance to it.

        Parameters
        ----------
        camera, segment : int
            Which map (0 left, 1 right; segment from 0).
        uv : numpy.ndarray, shape (n, 2)
            Pixel positions ``(x, y)``; NaN rows give NaN.

        Returns
        -------
        numpy.ndarray, shape (n,)
            Distances; NaN where ``uv`` is NaN or the segment has no edges.
        """
        dt = self.maps[camera][segment]
        if dt is None:
            return np.full(len(uv), np.nan)
        q = uv - self.origins[camera, segment]
        h, w = dt.shape
        inside = np.clip(np.nan_to_num(q, nan=0.0), 0, [w - 1.001, h - 1.001])
        outside = np.linalg.norm(q - inside, axis=-1)
        i0 = inside.astype(int)
        f = inside - i0
        x, y = i0[:, 0], i0[:, 1]
        v = (dt[y, x] * (1 - f[:, 0]) * (1 - f[:, 1]) + dt[y, x + 1] * f[:, 0] * (1 - f[:, 1])
             + dt[y + 1, x] * (1 - f[:, 0]) * f[:, 1] + dt[y + 1, x + 1] * f[:, 0] * f[:, 1])
        return v + outside


def _exact_distances(region: np.ndarray) -> np.ndarray:
    """Euclidean distances [px] of a boolean region's pixels to the nearest pixel outside it, bit-reproducible.

    ``cv2.distanceTransform`` (``DIST_MASK_PRECISE``: exact squared distances, which are
    integers) returns float32 square roots whose last bit depends on the buffers' alignment;
    the squares rounded back to integers and rooted in float64 do not.
    """
    d = cv2.distanceTransform(region.view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return np.sqrt(np.rint(np.square(d, dtype=np.float64)))


def _distances(maps: EdgeMaps, uv_pair) -> np.ndarray:
    """``(..., n_seg, 2 cameras, n_points)`` distances of outline points to their own segment's edges."""
    uv_l = uv_pair[0]
    n_seg, n_pts = uv_l.shape[-3], uv_l.shape[-2]
    out = np.empty(uv_l.shape[:-3] + (n_seg, 2, n_pts))
    for cam in range(2):
        uv = uv_pair[cam]
        for k in range(n_seg):
            out[..., k, cam, :] = maps.sample(cam, k, uv[..., k, :, :].reshape(-1, 2)).reshape(uv.shape[:-3] + (n_pts,))
    return out


def segment_residuals(d: np.ndarray) -> np.ndarray:
    """Median absolute distance [px] of each segment's outline points to its outline, both cameras pooled.

    Parameters
    ----------
    d : numpy.ndarray, shape (..., n_seg, 2, n_points)
        Signed distances per segment, camera and outline point (NaN: no edges or no point).

    Returns
    -------
    numpy.ndarray, shape (..., n_seg)
        The residuals; NaN for a segment without any distance.

    Examples
    --------
    >>> segment_residuals(np.array([[[0.5, -1.0], [2.0, np.nan]]])).tolist()
    [1.0]
    """
    flat = np.sort(np.abs(d.reshape(d.shape[:-2] + (-1,))), axis=-1)  # NaN sorts last
    n = np.sum(np.isfinite(flat), axis=-1, keepdims=True)
    lo = np.take_along_axis(flat, np.maximum((n - 1) // 2, 0), axis=-1)
    hi = np.take_along_axis(flat, np.minimum(n // 2, flat.shape[-1] - 1), axis=-1)
    return np.where(n > 0, (lo + hi) / 2, np.nan)[..., 0]


# ---------------------------------------------------------------- refinement of one frame

@dataclass(frozen=True)
class RefinementResult:
    """What ``refine_configuration`` found.

    Parameters
    ----------
    configs : numpy.ndarray, shape (n_seg, 2)
        The refined ``[theta_L, delta]`` rows [rad].
    residuals : numpy.ndarray, shape (n_seg,)
        Each segment's median outline distance [px] at the end.
    start_residuals : numpy.ndarray, shape (n_seg,)
        The same at the start.
    converged : bool
        ``least_squares`` stopped by a tolerance (not by ``max_nfev``).
    n_evaluations : int
        Residual evaluations used.

    Examples
    --------
    >>> r = RefinementResult(np.zeros((1, 2)), np.array([0.4]), np.array([1.2]), True, 12)
    >>> bool(r.residuals[0] < r.start_residuals[0])
    True
    """

    configs: np.ndarray
    residuals: np.ndarray
    start_residuals: np.ndarray
    converged: bool
    n_evaluations: int


def refine_configuration(robot: Robot, rig: StereoRig, maps: EdgeMaps, configs, *, f_scale: float = 1.5,
                         max_nfev: int = 100, prior_sigma=None) -> RefinementResult:
    """Adjust a configuration until the model's outline lies on both images' edges.

    The whole chain jointly: ``least_squares`` over the segments' bend vectors with the
    ``soft_l1`` loss (``f_scale`` px), the residuals the outline points' distances
    (``EdgeMaps``); a point the image has no edges for (NaN) contributes nothing.

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The geometry.
    rig : snakelab.camera.StereoRig
        World frame the robot's base.
    maps : EdgeMaps
        The frame's edges.
    configs : array_like, shape (n_seg, 2)
        The start ``[theta_L, delta]`` [rad] (e.g. ``kinematics.configurations_from_euler``
        of a learned estimate); finite.
    f_scale : float
        The robust loss's scale [px]: distances well beyond it count linearly.
    max_nfev : int
        Most residual evaluations; reaching it is ``converged=False``.
    prior_sigma : float, array_like of shape (n_seg,), or None
        The start as a prior: each segment's bend vector off the start by its
        ``prior_sigma`` [rad] costs as much as one outline point ``f_scale`` off. None: no prior.

    Returns
    -------
    RefinementResult
        Refined configuration, residuals, convergence.

    Raises
    ------
    ValueError
        Non-finite or malformed ``configs``.

    Examples
    --------
    A wide rig (200 mm baseline) sees the depth of every disk; from a start 1-3 deg off:

    >>> from snakelab.render import render_stereo
    >>> from snakelab.segmentation import sobel_edge_points
    >>> robot, rig = Robot(), StereoRig.default(baseline=0.2)
    >>> truth = np.array([[1.2, 0.4], [1.1, -2.0], [1.0, 2.5]])
    >>> f = render_stereo(robot, rig, truth, rng=0)
    >>> maps = EdgeMaps.from_points([[sobel_edge_points(m) for m in f.masks_left],
    ...                              [sobel_edge_points(m) for m in f.masks_right]])
    >>> start = kinematics.configurations_from_bend(kinematics.bend_vectors(truth) + 0.02)
    >>> res = refine_configuration(robot, rig, maps, start)
    >>> error = np.rad2deg(kinematics.rotation_angle(kinematics.chain(res.configs), kinematics.chain(truth)))
    >>> res.converged, bool(error.max() < 0.4)
    (True, True)
    """
    configs = robot.check_configs(configs)
    if prior_sigma is not None and not np.all(np.asarray(prior_sigma, dtype=float) > 0):
        raise ValueError(f"prior_sigma must be positive angles [rad] (one, or one per segment) or None, "
                         f"got {prior_sigma!r}")
    if configs.ndim != 2 or not np.all(np.isfinite(configs)):
        raise ValueError(f"configs must be one finite ({robot.n_segments}, 2) configuration, got shape "
                         f"{configs.shape}")
    n_seg = robot.n_segments
    b0 = np.clip(kinematics.bend_vectors(configs).ravel(), -_BEND_BOUND, _BEND_BOUND)
    prior = (np.zeros(b0.size) if prior_sigma is None else
             f_scale / np.repeat(np.broadcast_to(np.asarray(prior_sigma, dtype=float), (n_seg,)), 2))
    packed = _Packed(maps, n_seg)
    b, nfev, start = b0.copy(), 0, None
    for _ in range(_MAX_LINEARISATIONS):
        at = b.copy()
        uv, J_uv = _linearised_outline(robot, rig, at, n_seg)
        if start is None:
            start = segment_residuals(packed.distances(uv)[0].reshape(n_seg, 2, -1))

        def linear(x, uv=uv, J_uv=J_uv, at=at):  # distances and their Jacobian on the linearised outline
            d, grad = packed.distances(uv + np.tensordot(x - at, J_uv, axes=(0, 0)))
            return d, np.einsum("nc,knc->nk", np.nan_to_num(grad), J_uv)

        b, d, used, small = _solve_linearised(linear, b, b0, prior, f_scale, max_nfev - nfev)
        nfev += used
        if not small or np.max(np.abs(b - at)) < _RELINEARISE:
            break
    final = kinematics.configurations_from_bend(b.reshape(n_seg, 2))
    if not np.max(np.abs(b - at)) < _RELINEARISE:  # beyond the linear range: the outline of the end itself
        d = packed.distances(np.stack(outline_points(robot, rig, final), axis=1).reshape(-1, 2))[0]
    return RefinementResult(final, segment_residuals(d.reshape(n_seg, 2, -1)), start, bool(small), int(nfev))


def _solve_linearised(linear, b, b0, prior, f_scale, max_nfev):
    """``scipy.optimize.least_squares`` (``trf``, ``soft_l1``) on the linearised outline from ``b``, a prior on ``b0``.

    The residuals are the outline points' distances (a point without edges, NaN, counts 0 with
    no gradient) and the prior's ``prior * (x - b0)``. Returns the end, its distances, the
    evaluations used and whether a tolerance (not ``max_nfev``) stopped it.
    """
    memo = {}

    def evaluate(x):
        key = x.tobytes()
        if key not in memo:
            memo.clear()
            d, J = linear(x)
            ok = np.isfinite(d)
            memo[key] = (d, np.concatenate([np.where(ok, d, 0.0), prior * (x - b0)]),
                         np.vstack([np.where(ok[:, None], J, 0.0), np.diag(prior)]))
        return memo[key]

    sol = least_squares(lambda x: evaluate(x)[1], b, jac=lambda x: evaluate(x)[2], bounds=(-_BEND_BOUND, _BEND_BOUND),
                        method="trf", loss="soft_l1", f_scale=f_scale, max_nfev=max(int(max_nfev), 1),
                        ftol=_COST_TOL, xtol=_STEP_TOL, gtol=1e-10, x_scale=1.0)
    return sol.x, evaluate(sol.x)[0], int(sol.nfev), bool(sol.status > 0)


_STEP = 1e-3  # [rad] of bend for the outline's forward differences: about 0.1 px at the tip
_MAX_LINEARISATIONS = 4  # outline re-projections per refinement
_RELINEARISE = 5e-3  # [rad]: a move below it is within the outline's linear range
_STEP_TOL = 1e-4  # least_squares' xtol: a step below it (relative to the bends, about 0.006 deg) has converged
_COST_TOL = 1e-3  # relative decrease of the cost below which it has converged


def _linearised_outline(robot, rig, b, n_seg):
    """Outline points ``(n, 2)`` (both cameras, all segments) at bend vectors ``b``, their derivatives ``(k, n, 2)``."""
    probes = b + _STEP * np.concatenate([np.zeros((1, b.size)), np.eye(b.size)])
    uv = outline_points(robot, rig, kinematics.configurations_from_bend(probes.reshape(-1, n_seg, 2)))
    flat = np.stack([uv[0], uv[1]], axis=2).reshape(len(probes), -1, 2)  # (segment, camera, point) order
    return flat[0], (flat[1:] - flat[0]) / _STEP


class _Packed:
    """The maps of a frame in one buffer, sampled (bilinear, with the gradient) in one call per evaluation."""

    def __init__(self, maps: EdgeMaps, n_seg: int):
        parts, meta, at = [], [], 0
        for k in range(n_seg):
            for cam in range(2):
                dt = maps.maps[cam][k]
                h, w = (1, 1) if dt is None else dt.shape
                parts.append(np.full(1, np.nan, np.float32) if dt is None else dt.ravel())
                meta.append((at, w, h, *maps.origins[cam, k]))
                at += h * w
        self.buf = np.concatenate(parts).astype(np.float64)
        self.meta = np.array(meta, dtype=float)  # per (segment, camera): offset, width, height, x0, y0

    def distances(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distances ``(n,)`` and gradients ``(n, 2)`` of points ``(n, 2)`` in (segment, camera, point) order."""
        per = len(uv) // len(self.meta)
        m = np.repeat(self.meta, per, axis=0)
        q = uv - m[:, 3:5]
        hi = np.stack([m[:, 1], m[:, 2]], axis=1) - 1.001
        inside = np.clip(np.nan_to_num(q, nan=0.0), 0.0, np.maximum(hi, 0.0))
        out_vec = q - inside
        outside = np.linalg.norm(out_vec, axis=-1)
        i0 = inside.astype(int)
        f = inside - i0
        wi = m[:, 1].astype(int)
        base = m[:, 0].astype(int) + i0[:, 1] * wi + i0[:, 0]
        v00, v01 = self.buf[base], self.buf[np.minimum(base + 1, len(self.buf) - 1)]
        v10 = self.buf[np.minimum(base + wi, len(self.buf) - 1)]
        v11 = self.buf[np.minimum(base + wi + 1, len(self.buf) - 1)]
        fx, fy = f[:, 0], f[:, 1]
        v = v00 * (1 - fx) * (1 - fy) + v01 * fx * (1 - fy) + v10 * (1 - fx) * fy + v11 * fx * fy
        gx = (v01 - v00) * (1 - fy) + (v11 - v10) * fy
        gy = (v10 - v00) * (1 - fx) + (v11 - v01) * fx
        grad = np.stack([gx, gy], axis=1) + out_vec / np.maximum(outside, 1e-12)[:, None] * (outside > 0)[:, None]
        return v + outside, grad


# ---------------------------------------------------------------- the robot's base in the rig's frame

@dataclass(frozen=True)
class BasePose:
    """The robot's base in a calibrated rig's frame, as ``estimate_base_pose`` found it.

    Parameters
    ----------
    rotation : numpy.ndarray, shape (3, 3)
        The base frame's rotation in the rig's frame (``X_rig = rotation X_base + translation``).
    translation : numpy.ndarray, shape (3,)
        The base's origin [m] in the rig's frame.
    centroid_rms : float
        RMS distance [m] of the segments' triangulated outline centroids to the model's
        (the rigid fit the pose starts from); NaN when the pose was given.
    outline_residual : float
        Median distance [px] of the labelled frames' model outlines to their edges with this pose.
    n_frames : int
        Labelled frames used.

    Examples
    --------
    >>> pose = BasePose(np.eye(3), np.array([0.0, 0.03, 0.3]), 4e-4, 0.4, 20)
    >>> calibrated = StereoRig.from_opencv(**StereoRig.default().to_opencv())  # the left camera's frame
    >>> calibrated.placed(pose.rotation, pose.translation).left.t.tolist()
    [0.0, 0.03, 0.3]
    """

    rotation: np.ndarray
    translation: np.ndarray
    centroid_rms: float
    outline_residual: float
    n_frames: int


def _centroids_3d(rig: StereoRig, edges) -> np.ndarray:
    """Triangulated centroids [m] (rig frame) of each frame's segments' edge pixels, NaN where unseen."""
    out = np.full((len(edges), len(edges[0][0]), 3), np.nan)
    P = [np.hstack([c.R, c.t[:, None]]) for c in rig.cameras]
    for i, (left, right) in enumerate(edges):
        for k, (pl, pr) in enumerate(zip(left, right, strict=True)):
            if len(pl) < 3 or len(pr) < 3:
                continue
            xs = [cv2.undistortPoints(np.mean(p, axis=0).reshape(1, 1, 2), c.K, c.dist).reshape(2, 1)
                  for p, c in zip((pl, pr), rig.cameras, strict=True)]
            X = cv2.triangulatePoints(P[0], P[1], xs[0], xs[1]).ravel()
            out[i, k] = X[:3] / X[3]
    return out


def _outline_distances(robot, rig, maps_list, configs) -> np.ndarray:
    uv = outline_points(robot, rig, configs)
    return np.stack([_distances(m, (uv[0][i], uv[1][i])) for i, m in enumerate(maps_list)])


def estimate_base_pose(rig: StereoRig, robot: Robot, configs, edges, *, max_frames: int = 20) -> BasePose:
    """The robot's base pose in a calibrated rig's frame, from frames of known configuration.

    A rigid fit (``scipy.spatial.transform.Rotation.align_vectors``) of each segment's
    triangulated edge-pixel centroid (both cameras, ``cv2.undistortPoints`` and
    ``cv2.triangulatePoints``) to the centroid of its model disks, then ``least_squares``
    over the six pose parameters of the model outlines' distances to the edges
    (``soft_l1``), every frame at its known configuration.

    Parameters
    ----------
    rig : snakelab.camera.StereoRig
        The calibrated rig in its own frame (e.g. ``StereoRig.from_opencv``).
    robot : snakelab.robot.Robot
        The geometry.
    configs : array_like, shape (n, n_seg, 2)
        The frames' ``[theta_L, delta]`` [rad] (e.g. ``kinematics.configurations_from_euler``
        of their labels).
    edges : sequence of (left, right)
        Per frame, each camera's edge pixels of every segment (``SegmentEdges.points``).
    max_frames : int
        At most this many frames (evenly spread) enter the outline fit.

    Returns
    -------
    BasePose
        The pose and its residuals.

    Raises
    ------
    ValueError
        Mismatched lengths, or fewer than three segments seen in both cameras.
    """
    configs = robot.check_configs(configs)
    if configs.ndim != 3 or len(configs) != len(edges) or len(edges) == 0:
        raise ValueError(f"configs must be (n, {robot.n_segments}, 2) with one row per frame of edges, got "
                         f"{configs.shape} and {len(edges)} frame(s)")
    X = _centroids_3d(rig, edges).reshape(-1, 3)
    M = robot.shape(configs).disk_centers.mean(axis=-2).reshape(-1, 3)
    ok = np.all(np.isfinite(X), axis=1) & np.all(np.isfinite(M), axis=1)
    if ok.sum() < 3:
        raise ValueError(f"the base pose needs at least 3 segments seen in both cameras, got {int(ok.sum())}")
    cx, cm = X[ok].mean(axis=0), M[ok].mean(axis=0)
    rot, _ = Rotation.align_vectors(X[ok] - cx, M[ok] - cm)
    t = cx - rot.apply(cm)
    rms = float(np.sqrt(np.mean(np.sum((rot.apply(M[ok]) + t - X[ok]) ** 2, axis=1))))
    pick = np.unique(np.linspace(0, len(edges) - 1, min(max_frames, len(edges))).round().astype(int))
    maps = [EdgeMaps.from_points(edges[i]) for i in pick]

    def fun(p):
        placed = rig.placed(Rotation.from_rotvec(p[:3]).as_matrix(), p[3:])
        return np.nan_to_num(_outline_distances(robot, placed, maps, configs[pick]).ravel())

    sol = least_squares(fun, np.concatenate([rot.as_rotvec(), t]), loss="soft_l1", f_scale=1.5,
                        x_scale=np.r_[np.full(3, 0.01), np.full(3, 0.001)], diff_step=1e-4)
    R = Rotation.from_rotvec(sol.x[:3]).as_matrix()
    d = _outline_distances(robot, rig.placed(R, sol.x[3:]), maps, configs[pick])
    return BasePose(R, sol.x[3:].copy(), rms, float(np.nanmedian(np.abs(d))), len(pick))


# ---------------------------------------------------------------- the refiner the pipeline holds

def _frames_text(frames) -> str:
    frames = list(frames)
    return ", ".join(map(str, frames[:10])) + (f" and {len(frames) - 10} more" if len(frames) > 10 else "")


class Refiner:
    """Learned estimates refined against both images of a calibrated rig (analysis by synthesis).

    ``fit`` places the robot's base in the rig's frame (``estimate_base_pose`` on labelled
    frames, unless ``base_pose`` is given) and learns the residual scale of a good fit
    (each segment's outline residual at its label on those frames); ``refine_many`` runs
    ``refine_configuration`` from each estimate.

    Parameters
    ----------
    rig : snakelab.camera.StereoRig
        The calibrated rig, in its own frame (``StereoRig.from_opencv``,
        ``calibration_files.read_calibration``), of the images the segmenter sees.
    robot : snakelab.robot.Robot or None
        The geometry; None: ``Robot()`` with as many segments as ``fit``'s labels.
    base_pose : tuple of (array_like (3, 3), array_like (3,)) or None
        The base's rotation and origin [m] in the rig's frame, if known; None: estimated.
    prior_sigma : float, sequence of float, "learned" or None
        ``refine_configuration``'s prior on the learned estimate [rad] (one, or one per
        segment); None: none; ``"learned"``: each segment's spread of the learned estimator's
        own errors (``learned_prior``, from ``fit``'s ``estimates``). The default, 0.01 rad,
        is about the learned estimate's error on the workbook's benchmark: the outline moves
        what it sees, the rest stays.
    f_scale : float
        The robust loss's scale [px].
    max_nfev : int
        Most residual evaluations per frame.
    residual_factor : float
        A segment whose residual exceeds ``residual_factor`` times the 95th percentile of the
        training residuals is a poor fit (NaN).

    Attributes
    ----------
    robot_ : Robot
        The geometry used.
    base_pose_ : BasePose
        The base's pose in the rig's frame and its residuals.
    rig_ : StereoRig
        The rig with its world frame at the robot's base.
    max_residual_ : float
        The poor-fit threshold [px].
    label_fit_ : float
        The labelled frames' median outline residual refined from their labels over the one at
        the labels: well below 1 (under 0.85: a ``RefinementWarning`` at ``fit``) says the
        calibration does not fit the images (the outline at the labels is off).
    prior_sigma_ : float, numpy.ndarray of shape (n_seg,) or None
        The prior used [rad].

    Examples
    --------
    >>> from snakelab.render import render_stereo
    >>> from snakelab.segmentation import sobel_edge_points
    >>> rig = StereoRig.default()
    >>> calibrated = StereoRig.from_opencv(**rig.to_opencv())  # what a calibration knows
    >>> truth = np.array([[[1.2, 0.4], [1.1, -2.0], [1.0, 2.5]], [[1.4, 1.0], [1.3, 0.5], [1.25, -1.0]],
    ...                   [[1.1, -0.5], [1.35, 2.0], [1.2, 1.0]]])
    >>> frames = render_stereo(Robot(), rig, truth, rng=0)
    >>> edges = [([sobel_edge_points(m) for m in f.masks_left], [sobel_edge_points(m) for m in f.masks_right])
    ...          for f in frames]
    >>> refiner = Refiner(calibrated).fit(edges, Robot().euler_targets(truth))
    >>> bool(np.allclose(refiner.rig_.left.t, rig.left.t, atol=5e-4))  # the base found within 0.5 mm
    True
    """

    def __init__(self, rig, robot=None, base_pose=None, prior_sigma=0.01, f_scale=1.5, max_nfev=60,
                 residual_factor=2.0):
        self.rig = rig
        self.robot = robot
        self.base_pose = base_pose
        self.prior_sigma = prior_sigma
        self.f_scale = f_scale
        self.max_nfev = max_nfev
        self.residual_factor = residual_factor

    def fit(self, edges, E, estimates=None, estimates_true=None) -> Refiner:
        """Place the base and learn the residual scale from labelled frames; return ``self``.

        Parameters
        ----------
        edges : sequence of (left, right)
            Per frame, each camera's edge pixels of every segment (``SegmentEdges.points``).
        E : array_like, shape (n, n_seg, 3)
            The frames' ZYX Euler angles [rad].
        estimates : array_like, shape (m, n_seg, 3), or None
            With ``prior_sigma="learned"``: the learned estimator's estimates of labelled
            frames it was not fitted on (cross-validated) ...
        estimates_true : array_like, shape (m, n_seg, 3), or None
            ... and those frames' true angles [rad] (None: ``E``, the estimates being of the
            same frames).

        Returns
        -------
        Refiner
            ``self``.

        Raises
        ------
        TypeError, ValueError
            ``rig`` not a ``StereoRig``, ``robot`` not a ``Robot`` of the labels' segments,
            a malformed ``base_pose``, too few segments seen, or ``prior_sigma="learned"``
            without ``estimates``.
        """
        if not isinstance(self.rig, StereoRig):
            raise TypeError(f"rig must be a snakelab.camera.StereoRig, got {type(self.rig).__name__}")
        E = np.asarray(E, dtype=float)
        robot = Robot(n_segments=E.shape[1]) if self.robot is None else self.robot
        if not isinstance(robot, Robot) or robot.n_segments != E.shape[1]:
            raise TypeError(f"robot must be a snakelab.robot.Robot of {E.shape[1]} segments (the labels'), "
                            f"got {robot!r}")
        self.prior_sigma_ = self.prior_sigma
        if isinstance(self.prior_sigma, str):
            if self.prior_sigma != "learned" or estimates is None:
                raise ValueError(f"prior_sigma={self.prior_sigma!r} needs fit(..., estimates=) (the learned "
                                 "estimator's cross-validated estimates); prior_sigma is a float, per-segment "
                                 "floats, 'learned' or None")
            self.prior_sigma_ = learned_prior(estimates, E if estimates_true is None else estimates_true)
        configs = kinematics.configurations_from_euler(E)
        keep = np.all(np.isfinite(configs), axis=(1, 2))
        configs, edges = configs[keep], [e for e, k in zip(edges, keep, strict=True) if k]
        if self.base_pose is None:
            pose = estimate_base_pose(self.rig, robot, configs, edges)
        else:
            try:
                R, t = self.base_pose
                rig_b = self.rig.placed(R, t)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"base_pose must be (rotation (3, 3), translation (3,)) of the base in the rig's "
                                 f"frame, or None: {exc}") from None
            pick = np.unique(np.linspace(0, len(edges) - 1, min(20, len(edges))).round().astype(int))
            d = _outline_distances(robot, rig_b, [EdgeMaps.from_points(edges[i]) for i in pick], configs[pick])
            pose = BasePose(np.asarray(R, float), np.asarray(t, float).ravel(), np.nan,
                            float(np.nanmedian(np.abs(d))), len(pick))
        self.robot_, self.base_pose_ = robot, pose
        self.rig_ = self.rig.placed(pose.rotation, pose.translation)
        pick = np.unique(np.linspace(0, len(edges) - 1, min(40, len(edges))).round().astype(int))
        maps = [EdgeMaps.from_points(edges[i]) for i in pick]
        self.train_residuals_ = segment_residuals(_outline_distances(robot, self.rig_, maps, configs[pick]))
        self.max_residual_ = float(self.residual_factor * np.nanpercentile(self.train_residuals_, 95))
        self.label_fit_ = _label_fit(self, maps, configs[pick])
        return self

    def refine_many(self, E, edges, first_frame: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Refined angles of frames, from their learned estimates and edges.

        A frame whose estimate has a NaN segment is kept as it is (residuals NaN); a
        refinement that does not converge gives NaN for every segment, a segment whose
        residual exceeds ``max_residual_`` NaN for it; either is named in one
        ``RefinementWarning``.

        Parameters
        ----------
        E : array_like, shape (n, n_seg, 3)
            Learned ZYX Euler angles [rad].
        edges : sequence of (left, right)
            Per frame, each camera's edge pixels of every segment.
        first_frame : int
            Index of the first frame in the warning.

        Returns
        -------
        E_refined : numpy.ndarray, shape (n, n_seg, 3)
            Refined angles [rad].
        residuals : numpy.ndarray, shape (n, n_seg)
            Each segment's outline residual [px] after refinement (its confidence).
        """
        E = np.asarray(E, dtype=float)
        out, res = E.copy(), np.full(E.shape[:2], np.nan)
        configs = kinematics.configurations_from_euler(E)
        failed, poor = [], []
        prior = getattr(self, "prior_sigma_", self.prior_sigma)  # a refiner saved before it learned its prior
        for i, (cfg, edge) in enumerate(zip(configs, edges, strict=True)):
            if not np.all(np.isfinite(cfg)):
                continue
            r = refine_configuration(self.robot_, self.rig_, EdgeMaps.from_points(edge), cfg, f_scale=self.f_scale,
                                     max_nfev=self.max_nfev, prior_sigma=prior)
            out[i], res[i] = self.robot_.euler_targets(r.configs), r.residuals
            bad = ~(r.residuals <= self.max_residual_)
            if not r.converged:
                out[i] = np.nan
                failed.append(first_frame + i)
            elif bad.any():
                out[i, bad] = np.nan
                poor.append(first_frame + i)
        if failed or poor:
            parts = ([f"did not converge in frame(s) {_frames_text(failed)}"] if failed else []) + \
                    ([f"ended with a segment's outline residual above {self.max_residual_:.2f} px in frame(s) "
                      f"{_frames_text(poor)}"] if poor else [])
            warnings.warn(f"the refinement {' and '.join(parts)}: those estimates are NaN (a calibration that "
                          "no longer fits, a shape the model does not have, or a bad segmentation)",
                          RefinementWarning, stacklevel=2)
        return out, res


def learned_prior(estimates, E) -> np.ndarray:
    """Each segment's spread [rad] of a learned estimator's errors, as a prior for the refinement.

    The errors' bend vectors (``kinematics.bend_vectors``) scattered as a 2-D Gaussian of
    standard deviation sigma per component have a Rayleigh-distributed length of median
    ``sigma sqrt(2 ln 2)``: sigma is the median error length over that (robust to a few
    failed estimates).

    Parameters
    ----------
    estimates, E : array_like, shape (n, n_seg, 3)
        Estimates of frames the estimator was not fitted on (cross-validated) and their true
        ZYX Euler angles [rad]; non-finite rows are left out.

    Returns
    -------
    numpy.ndarray, shape (n_seg,)
        sigma per segment [rad], at least 1e-4.

    Raises
    ------
    ValueError
        Mismatched shapes, or a segment without a finite estimate.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> E = np.tile([0.3, 0.2, 0.1], (2000, 1, 1))
    >>> cfg = kinematics.configurations_from_euler(E)
    >>> off = kinematics.configurations_from_bend(kinematics.bend_vectors(cfg) + rng.normal(0, 0.02, (2000, 1, 2)))
    >>> bool(abs(learned_prior(Robot(n_segments=1).euler_targets(off), E)[0] - 0.02) < 0.002)
    True
    """
    estimates, E = np.asarray(estimates, dtype=float), np.asarray(E, dtype=float)
    if estimates.shape != E.shape or estimates.ndim != 3:
        raise ValueError(f"estimates and E must be (n, n_seg, 3) alike, got {estimates.shape} and {E.shape}")
    db = np.linalg.norm(kinematics.bend_vectors(kinematics.configurations_from_euler(estimates))
                        - kinematics.bend_vectors(kinematics.configurations_from_euler(E)), axis=-1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        sigma = np.nanmedian(db, axis=0) / np.sqrt(2 * np.log(2))
    if not np.all(np.isfinite(sigma)):
        raise ValueError(f"estimates must hold a finite estimate of every segment, got none for segment(s) "
                         f"{np.flatnonzero(~np.isfinite(sigma)).tolist()}")
    return np.maximum(sigma, 1e-4)


def _label_fit(refiner: Refiner, maps, configs) -> float:
    """The labelled frames' outline residual refined from their labels, over it at the labels; warns below 0.85.

    Through a calibration that fits, the labels are as good a fit as the images allow (up to the
    segmentation's noise), so refining from them barely lowers the residual (a few %); through
    one that does not, the outline at the labels is off and a refinement moves it onto the edges
    by bending the configuration wrongly (0.5 deg and 1 % focal off: about 25 % lower).
    """
    prior = 0.01 if refiner.prior_sigma_ is None else refiner.prior_sigma_
    refined = [refine_configuration(refiner.robot_, refiner.rig_, m, c, f_scale=refiner.f_scale,
                                    max_nfev=refiner.max_nfev, prior_sigma=prior).residuals
               for m, c in zip(maps, configs, strict=True)]
    at_labels, after = np.nanmedian(refiner.train_residuals_), np.nanmedian(refined)
    ratio = float(after / at_labels)
    if ratio < _LABEL_FIT:
        warnings.warn(f"the calibration no longer fits the images: refined from their labels, the labelled frames' "
                      f"median outline residual drops from {at_labels:.2f} to {after:.2f} px ({100 * (1 - ratio):.0f} "
                      f"% lower; a calibration that fits leaves it within {100 * (1 - _LABEL_FIT):.0f} %): "
                      "recalibrate the rig, or check the labels", RefinementWarning, stacklevel=3)
    return ratio


_LABEL_FIT = 0.85  # the least ratio of refined to labelled residuals a fitting calibration shows


# ---------------------------------------------------------------- the pipeline's use of it

def _edges(descriptions) -> list:
    return [(d.left.points, d.right.points) for d in descriptions]


def fit_pipeline_refiner(rig, refine: bool, descriptions, E, fit_predict=None):
    """The fitted ``Refiner`` of a ``StereoPipeline(rig=..., refine=...)``, or None without a rig.

    Parameters
    ----------
    rig : StereoRig, Refiner or None
        The calibrated rig (its own frame), or an unfitted ``Refiner`` to clone (to give the
        robot, the base pose, the prior); None: no calibration.
    refine : bool
        Whether estimates are refined (needs ``rig``).
    descriptions : sequence of snakelab.descriptors.StereoDescription
        The training frames' descriptions (their edge pixels).
    E : numpy.ndarray, shape (n, n_seg, 3)
        The training frames' angles [rad].
    fit_predict : callable or None
        ``fit_predict(train, test)``: the estimator refitted on training frames ``train``, its
        estimates of frames ``test`` (as for ``tracking.default_tracker``). Given, a rig's
        refiner takes its prior from the estimator's errors (``prior_sigma="learned"``,
        ``held_out_estimates``); None: 0.01 rad.

    Returns
    -------
    Refiner or None
        Fitted on the training frames.

    Raises
    ------
    TypeError, ValueError
        ``rig`` of another type, or ``refine=True`` without a rig.
    """
    if rig is None:
        if refine:
            raise ValueError("refine=True needs a calibrated rig: give rig=StereoRig.from_opencv(K1, D1, K2, D2, R, "
                             "T, image_size) (or calibration_files.read_calibration(path))")
        return None
    if isinstance(rig, Refiner):
        params = dict(vars(rig))
        params = {k: v for k, v in params.items() if not k.endswith("_")}
        refiner = Refiner(**params)
    elif isinstance(rig, StereoRig):
        refiner = Refiner(rig, prior_sigma="learned" if fit_predict is not None else 0.01)
    else:
        raise TypeError(f"rig must be a snakelab.camera.StereoRig, a snakelab.refinement.Refiner or None, "
                        f"got {type(rig).__name__}")
    if refiner.prior_sigma != "learned" or fit_predict is None:
        return refiner.fit(_edges(descriptions), E)
    sample, estimates = held_out_estimates(fit_predict, len(E))
    return refiner.fit(_edges(descriptions), E, estimates=estimates, estimates_true=E[sample])


def held_out_estimates(fit_predict, n: int, max_frames: int = 300, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Estimates of a sample of training frames by the estimator refitted on the others (for ``learned_prior``).

    Parameters
    ----------
    fit_predict : callable
        ``fit_predict(train, test)``: the estimator refitted on frames ``train`` (an index
        array), its estimates ``(len(test), n_seg, 3)`` [rad] of frames ``test``.
    n : int
        Training frames (at least 5).
    max_frames : int
        The sample: ``min(max_frames, n // 5)`` frames drawn with ``seed``, so that the
        refitted estimator sees at least 80 % of the training set.
    seed : int
        The sample's seed.

    Returns
    -------
    sample : numpy.ndarray of int
        The held-out frames, sorted.
    estimates : numpy.ndarray, shape (len(sample), n_seg, 3)
        Their estimates [rad].

    Raises
    ------
    ValueError
        Fewer than 5 frames.

    Examples
    --------
    >>> sample, est = held_out_estimates(lambda train, test: np.zeros((len(test), 1, 3)), 50)
    >>> len(sample), est.shape
    (10, (10, 1, 3))
    """
    if n < 5:
        raise ValueError(f"n must be at least 5 training frames to hold some out, got {n}")
    sample = np.sort(np.random.default_rng(seed).choice(n, max(1, min(max_frames, n // 5)), replace=False))
    rest = np.setdiff1d(np.arange(n), sample)
    return sample, np.asarray(fit_predict(rest, sample), dtype=float)


def refine_descriptions(refiner, E, descriptions, first_frame: int = 0) -> np.ndarray:
    """``Refiner.refine_many`` of estimates and the descriptions they were made from (the pipeline's step).

    Parameters
    ----------
    refiner : Refiner
        Fitted.
    E : numpy.ndarray, shape (n, n_seg, 3)
        Estimates [rad] (learned, or a tracker's filtered ones) of the described frames.
    descriptions : sequence of snakelab.descriptors.StereoDescription
        The frames' descriptions (``StereoPipeline._run``'s third output), in order.
    first_frame : int
        Index of the first frame in warnings.

    Returns
    -------
    numpy.ndarray, shape (n, n_seg, 3)
        Refined angles [rad] (NaN where the refinement failed).
    """
    return refiner.refine_many(E, _edges(descriptions), first_frame)[0]
