"""The eigen-feature and estimation chapters' studies (notebooks 05, 06): neighbours, gimbal lock, occlusion.

One job: the experiments chapters 05 and 06 show about the feature manifold and the RBF
inverse map, as functions returning plain numbers and dicts (angles in degrees):

* ``neighbour_disagreement`` -- how far apart the Euler angles of nearest neighbours in
  eigen-feature space are (the premise of Sec. III: nearby features, nearby angles),
  pooled or per axis; ``random_pair_disagreement`` gives the scale of "no information";
* ``errors_by_abs_beta`` -- the median error of each Euler angle in bins of ``|beta|``
  (alpha and gamma become ill-conditioned towards gimbal lock);
* ``hide_segment`` and ``occlusion_study`` -- a segment painted over in both images
  (``cv2.inpaint``), and what the pipeline then estimates for every segment.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> E = rng.uniform(-1, 1, (200, 3))
>>> X = E[:, :2] * 10                      # features that know alpha and beta, not gamma
>>> d = neighbour_disagreement(X, E, np.arange(200), per_axis=True)
>>> bool(d[0] < d[2] and d[1] < d[2])
True
"""

from __future__ import annotations

import numpy as np

from .. import metrics
from .._checks import as_generator, check_positive_int

__all__ = ["BETA_BINS_DEG", "errors_by_abs_beta", "hide_segment", "neighbour_disagreement",
           "occlusion_study", "random_pair_disagreement"]

BETA_BINS_DEG = (0.0, 30.0, 50.0, 70.0, 90.0)
"""Edges of the ``|beta|`` bins [deg] of ``errors_by_abs_beta``."""


def neighbour_disagreement(X, E, groups, *, per_axis: bool = False, n_neighbors: int = 4):
    """Median angle difference between each sample and its nearest neighbour from another group.

    Parameters
    ----------
    X : array_like, shape (n, b)
        Features (e.g. the first ``b`` eigen-features).
    E : array_like, shape (n, 3)
        The samples' ZYX Euler angles [rad].
    groups : array_like, shape (n,)
        Group of each sample (its frame): a neighbour must come from another group, so a
        frame's own segments are never neighbours.
    per_axis : bool
        One median per Euler angle instead of the three pooled.
    n_neighbors : int
        Neighbours searched (the nearest from another group among them is used; >= 2).

    Returns
    -------
    float or list of float
        Median wrapped absolute difference [deg], pooled or per axis.

    Raises
    ------
    ValueError
        Mismatched lengths, or ``n_neighbors`` below 2.

    Examples
    --------
    >>> E = np.radians([[0.0, 0, 0], [1, 1, 1], [10, 10, 10], [11, 11, 11]])
    >>> float(neighbour_disagreement(E, E, [0, 1, 2, 3]))
    1.0
    """
    from sklearn.neighbors import NearestNeighbors

    X, E, groups = np.asarray(X, dtype=float), np.asarray(E, dtype=float), np.asarray(groups)
    if X.ndim != 2 or E.shape != (len(X), 3) or groups.shape != (len(X),):
        raise ValueError(f"X (n, b), E (n, 3) and groups (n,) must describe the same samples, got "
                         f"{X.shape}, {E.shape} and {groups.shape}")
    n_neighbors = check_positive_int(n_neighbors, "n_neighbors", minimum=2)
    _, idx = NearestNeighbors(n_neighbors=min(n_neighbors, len(X))).fit(X).kneighbors(X)
    other = groups[idx] != groups[:, None]
    other[:, 0] = False  # the sample itself
    first = np.argmax(other, axis=1)
    found = other[np.arange(len(X)), first]
    j = idx[np.arange(len(X)), first]
    err = np.degrees(metrics.angle_errors(E[j[found]], E[found]))
    return [float(v) for v in np.median(err, axis=0)] if per_axis else float(np.median(err))


def random_pair_disagreement(E, rng=0, *, per_axis: bool = False):
    """Median angle difference between each sample and a random other one: no information.

    Parameters
    ----------
    E : array_like, shape (n, 3)
        ZYX Euler angles [rad].
    rng : numpy.random.Generator or int
        The pairing.
    per_axis : bool
        One median per Euler angle.

    Returns
    -------
    float or list of float
        Median wrapped absolute difference [deg].

    Examples
    --------
    >>> E = np.radians(np.random.default_rng(1).uniform(-90, 90, (500, 3)))
    >>> 40 < random_pair_disagreement(E) < 80
    True
    """
    E = np.asarray(E, dtype=float)
    err = np.degrees(metrics.angle_errors(E[as_generator(rng).permutation(len(E))], E))
    return [float(v) for v in np.median(err, axis=0)] if per_axis else float(np.median(err))


def errors_by_abs_beta(E_est, E_true, edges_deg=BETA_BINS_DEG) -> dict:
    """Median error of each Euler angle in bins of the true ``|beta|``.

    Parameters
    ----------
    E_est, E_true : array_like, shape (..., 3)
        Estimated and true ZYX Euler angles [rad] (NaN estimates are left out).
    edges_deg : sequence of float
        Bin edges of ``|beta|`` [deg], increasing.

    Returns
    -------
    dict
        ``edges_deg``, ``samples`` per bin and ``median_error_deg`` per bin
        ``[alpha, beta, gamma]`` (NaN for an empty bin).

    Examples
    --------
    >>> E_true = np.radians([[0, 10, 0], [0, 60, 0]])
    >>> r = errors_by_abs_beta(E_true + np.radians([1, 2, 3]), E_true, (0, 30, 90))
    >>> r["samples"], np.round(r["median_error_deg"], 6).tolist()
    ([1, 1], [[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]])
    """
    err = np.degrees(metrics.angle_errors(E_est, E_true)).reshape(-1, 3)
    abs_beta = np.degrees(np.abs(np.asarray(E_true, dtype=float)[..., 1])).reshape(-1)
    edges = [float(e) for e in edges_deg]
    samples, medians = [], []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        m = (abs_beta >= lo) & (abs_beta < hi) & np.isfinite(err).all(axis=1)
        samples.append(int(m.sum()))
        medians.append([float(v) for v in np.median(err[m], axis=0)] if m.any() else [float("nan")] * 3)
    return {"edges_deg": edges, "samples": samples, "median_error_deg": medians}


def hide_segment(frame, segment: int, *, grow_px: int = 7, inpaint_radius: int = 9):
    """Both images of a frame with one segment painted over from its surroundings.

    The segment's ground-truth mask, grown by ``grow_px`` (a square structuring element),
    is filled by ``cv2.inpaint`` (Telea), as if an instrument hid it.

    Parameters
    ----------
    frame : snakelab.render.StereoFrame
        A rendered frame (images and masks).
    segment : int
        Index of the segment to hide (0-based, as in the masks array).
    grow_px : int
        Side of the square that grows the mask (>= 1).
    inpaint_radius : int
        ``cv2.inpaint`` radius [px] (>= 1).

    Returns
    -------
    left, right : numpy.ndarray
        New BGR images.

    Examples
    --------
    >>> from snakelab.camera import StereoRig
    >>> from snakelab.render import render_stereo
    >>> from snakelab.robot import Robot
    >>> frame = render_stereo(Robot(), StereoRig.default(), np.tile([1.2, 0.0], (3, 1)), 0)
    >>> left, right = hide_segment(frame, 1)
    >>> bool((left != frame.left).any()), left.shape == frame.left.shape
    (True, True)
    """
    import cv2

    grow_px = check_positive_int(grow_px, "grow_px")
    inpaint_radius = check_positive_int(inpaint_radius, "inpaint_radius")
    kernel = np.ones((grow_px, grow_px), np.uint8)
    out = []
    for image, masks in ((frame.left, frame.masks_left), (frame.right, frame.masks_right)):
        grown = cv2.dilate(np.asarray(masks[segment]).astype(np.uint8), kernel)
        out.append(cv2.inpaint(np.ascontiguousarray(image), grown, inpaint_radius, cv2.INPAINT_TELEA))
    return out[0], out[1]


def occlusion_study(pipeline, frame, segment: int, **hide_options) -> dict:
    """What a fitted pipeline estimates for a frame as it is and with one segment hidden.

    Parameters
    ----------
    pipeline : snakelab.pipeline.StereoPipeline
        A fitted pipeline.
    frame : snakelab.render.StereoFrame
        A rendered frame.
    segment : int
        Index of the hidden segment (0-based).
    **hide_options
        Passed to ``hide_segment``.

    Returns
    -------
    dict
        ``hidden_segment`` (1-based), ``estimated_deg`` and ``hidden_deg`` (per segment
        ``[alpha, beta, gamma]``, NaN where not seen), ``shift_deg`` (per visible segment,
        the largest change of one of its angles), ``largest_shift_deg``, and the two
        hidden images ``left`` and ``right``.
    """
    left, right = hide_segment(frame, segment, **hide_options)
    est = np.degrees(pipeline.predict(frame.left, frame.right))
    hid = np.degrees(pipeline.predict(left, right))
    visible = [k for k in range(len(est)) if k != segment]
    shift = np.abs(metrics.wrap_angle(np.radians(hid[visible] - est[visible])))
    shift = np.degrees(shift).max(axis=1)
    return {"hidden_segment": int(segment) + 1, "estimated_deg": est.tolist(), "hidden_deg": hid.tolist(),
            "shift_deg": {k + 1: float(s) for k, s in zip(visible, shift, strict=True)},
            "largest_shift_deg": float(np.nanmax(shift)), "left": left, "right": right}
