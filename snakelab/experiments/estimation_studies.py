"""The eigen-feature and estimation chapters' studies (notebooks 05, 06): neighbours, gimbal lock, occlusion.

One job: the experiments chapters 05 and 06 show about the feature manifold and the RBF
inverse map, as functions returning plain numbers and dicts (angles in degrees):

* ``neighbour_disagreement`` -- how far apart the Euler angles of nearest neighbours in
  eigen-feature space are (the premise of Sec. III: nearby features, nearby angles),
  pooled or per axis; ``random_pair_disagreement`` gives the scale of "no information";
* ``errors_by_abs_beta`` -- the median error of each Euler angle in bins of ``|beta|``
  (alpha and gamma become ill-conditioned towards gimbal lock);
* ``hide_segment`` and ``occlusion_study`` -- a segment painted over in both images
  (``cv2.inpaint``), and what the pipeline then estimates for every segment;
* ``rbf_block_system`` and ``rbf_block_predict`` -- eq. 13's interpolation conditions
  written out as one dense block system, to be solved with ``numpy.linalg.solve`` (what
  ``scipy.interpolate.RBFInterpolator`` solves inside);
* ``label_noise_study`` -- the estimator trained on labels with a tracker's noise, scored
  against the exact and against the noisy labels;
* ``pca_control_study`` -- the PCA study's control: every level at every training share,
  with the spread between the splits.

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

from types import MappingProxyType

import numpy as np

from .. import kinematics, metrics
from .._checks import as_generator, check_positive_int

__all__ = ["BETA_BINS_DEG", "RBF_KERNELS", "errors_by_abs_beta", "hide_segment", "label_noise_study",
           "neighbour_disagreement", "occlusion_study", "pca_control_study", "random_pair_disagreement",
           "rbf_block_predict", "rbf_block_system"]

RBF_KERNELS = MappingProxyType({
    "thin_plate_spline": lambda r: np.where(r > 0, r**2 * np.log(np.where(r > 0, r, 1.0)), 0.0),
    "cubic": lambda r: r**3,
    "linear": lambda r: -r,
    "multiquadric": lambda r: -np.sqrt(1.0 + r**2),
    "gaussian": lambda r: np.exp(-(r**2)),
})
"""The kernels of eq. 12 as ``phi(epsilon * r)``, with SciPy's signs (``RBFInterpolator``)."""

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


def _check_kernel_degree(kernel, degree):
    if kernel not in RBF_KERNELS:
        raise ValueError(f"kernel must be one of {sorted(RBF_KERNELS)}, got {kernel!r}")
    if degree not in (0, 1):
        raise ValueError(f"degree must be 0 (a constant tail) or 1 (C_0 + C_1 x, eq. 13), got {degree!r}")


def _tail(X, degree):
    """The polynomial tail's columns: 1, then (degree 1) every coordinate."""
    return np.hstack([np.ones((len(X), 1)), X]) if degree == 1 else np.ones((len(X), 1))


def rbf_block_system(X, y, kernel: str = "thin_plate_spline", epsilon: float = 1.0, degree: int = 1):
    """Eq. 13's interpolation conditions as one block system ``A @ [lambda; c] = [y; 0]``.

    With ``Phi[i, j] = phi(epsilon * ||x_i - x_j||)`` (n x n) and the tail ``P`` (row i:
    ``1, x_i``, so ``P @ c`` is ``C_0 + C_1 x``; n x (b + 1) for degree 1)::

        [ Phi   P ] [lambda]   [y]
        [ P^T   0 ] [  c   ] = [0]

    The first block row makes ``f`` pass through every node; the second keeps the kernel
    part orthogonal to the polynomials, which fixes the ``b + 1`` extra unknowns and
    makes the system solvable for the conditionally positive definite kernels (thin-plate
    spline, cubic, linear, multiquadric). No smoothing.

    Parameters
    ----------
    X : array_like, shape (n, b)
        The nodes (e.g. eigen-features).
    y : array_like, shape (n,) or (n, m)
        The values at the nodes (one column per output).
    kernel : str
        A key of ``RBF_KERNELS``.
    epsilon : float > 0
        The shape parameter (scales ``r``).
    degree : {0, 1}
        The polynomial tail: a constant, or constant plus linear (eq. 13).

    Returns
    -------
    A : numpy.ndarray, shape (n + q, n + q)
        The block matrix (``q`` tail columns).
    rhs : numpy.ndarray, shape (n + q, m)
        ``[y; 0]``.

    Raises
    ------
    ValueError
        An unknown kernel or degree, a non-positive ``epsilon``, or ``y`` with another
        number of rows than ``X``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X, y = rng.normal(size=(20, 2)), rng.normal(size=20)
    >>> A, rhs = rbf_block_system(X, y)
    >>> A.shape, bool(np.allclose(A, A.T))
    ((23, 23), True)
    >>> coef = np.linalg.solve(A, rhs)
    >>> bool(np.allclose(rbf_block_predict(X, coef, X), y[:, None]))
    True
    """
    _check_kernel_degree(kernel, degree)
    if not np.isfinite(epsilon) or epsilon <= 0:
        raise ValueError(f"epsilon must be a positive number, got {epsilon!r}")
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float)
    y = y[:, None] if y.ndim == 1 else y
    if X.ndim != 2 or len(y) != len(X):
        raise ValueError(f"X must be (n, b) and y (n,) or (n, m) with the same n, got {X.shape} and {y.shape}")
    r = np.linalg.norm(X[:, None, :] - X[None, :, :], axis=-1)
    P = _tail(X, degree)
    q = P.shape[1]
    A = np.block([[RBF_KERNELS[kernel](epsilon * r), P], [P.T, np.zeros((q, q))]])
    return A, np.vstack([y, np.zeros((q, y.shape[1]))])


def rbf_block_predict(X, coef, X_new, kernel: str = "thin_plate_spline", epsilon: float = 1.0,
                      degree: int = 1) -> np.ndarray:
    """Evaluate eq. 13, ``f(x) = P(x) c + sum_i lambda_i phi(epsilon ||x - x_i||)``, from solved coefficients.

    Parameters
    ----------
    X : array_like, shape (n, b)
        The nodes the system was built on.
    coef : array_like, shape (n + q, m)
        ``numpy.linalg.solve(*rbf_block_system(X, y, ...))``: the ``lambda`` first, then ``c``.
    X_new : array_like, shape (k, b)
        Where to evaluate.
    kernel, epsilon, degree
        As for ``rbf_block_system``.

    Returns
    -------
    numpy.ndarray, shape (k, m)
        ``f`` at every row of ``X_new``, one column per output.

    Raises
    ------
    ValueError
        An unknown kernel or degree, or ``coef`` of another length than ``n + q``.

    Examples
    --------
    >>> X = np.array([[0.0], [1.0], [2.0]])
    >>> coef = np.linalg.solve(*rbf_block_system(X, [1.0, 3.0, 5.0], kernel="cubic"))
    >>> rbf_block_predict(X, coef, [[0.5]], kernel="cubic").round(6).tolist()   # a line stays a line
    [[2.0]]
    """
    _check_kernel_degree(kernel, degree)
    X, X_new, coef = (np.asarray(a, dtype=float) for a in (X, X_new, coef))
    P_new = _tail(X_new, degree)
    if len(coef) != len(X) + P_new.shape[1]:
        raise ValueError(f"coef must have {len(X) + P_new.shape[1]} rows (the nodes, then the tail), got {len(coef)}")
    r = np.linalg.norm(X_new[:, None, :] - X[None, :, :], axis=-1)
    return RBF_KERNELS[kernel](epsilon * r) @ coef[:len(X)] + P_new @ coef[len(X):]


def label_noise_study(estimator, H, E, train, test, noise_deg: float = 0.5, seed=0) -> dict:
    """The estimator trained on labels with a tracker's noise, scored against exact and noisy labels.

    The paper's ground truth comes from magnetic trackers (about ``noise_deg`` of error);
    ours is exact. Every label ``R`` becomes ``R @ Rotation.from_rotvec(w)`` with each
    component of ``w`` drawn from ``N(0, noise_deg)`` (a random small rotation), converted
    back to ZYX angles; the estimator is fitted on the exact and on the noisy training
    labels and each is scored on the test frames against both the exact and the noisy
    test labels (the paper can only do the latter).

    Parameters
    ----------
    estimator : estimator
        An unfitted scikit-learn style estimator on ``(frames, segments, d)`` descriptors
        (cloned for each fit).
    H : numpy.ndarray, shape (n_frames, n_seg, d)
        Descriptors.
    E : numpy.ndarray, shape (n_frames, n_seg, 3)
        Exact ZYX Euler angles [rad].
    train, test : array_like of int
        Frame indices.
    noise_deg : float >= 0
        Standard deviation of each rotation-vector component [deg].
    seed : int or numpy.random.Generator
        Seed of the noise.

    Returns
    -------
    dict
        ``noise_deg``, ``label_noise_deg`` (the median pooled per-axis difference between
        noisy and exact test labels), and the overall median error [deg] for every
        combination: ``{"exact", "noisy"}`` training labels x ``{"exact", "noisy"}`` test
        labels, as ``errors[train_labels][test_labels]``.

    Raises
    ------
    ValueError
        A negative or non-finite ``noise_deg``.
    """
    from scipy.spatial.transform import Rotation
    from sklearn.base import clone

    if not np.isfinite(noise_deg) or noise_deg < 0:
        raise ValueError(f"noise_deg must be a non-negative number of degrees, got {noise_deg!r}")
    rng = as_generator(seed)
    E = np.asarray(E, dtype=float)
    R = kinematics.rotation_from_euler_zyx(E.reshape(-1, 3))
    w = rng.normal(0.0, np.radians(noise_deg), size=(len(R), 3))
    noisy = kinematics.euler_zyx(R @ Rotation.from_rotvec(w).as_matrix()).reshape(E.shape)
    labels = {"exact": E, "noisy": noisy}
    errors = {}
    for name, target in labels.items():
        P = clone(estimator).fit(H[train], target[train]).predict(H[test])
        errors[name] = {t: metrics.median_rotational_error_deg(P, truth[test]) for t, truth in labels.items()}
    return {"noise_deg": float(noise_deg), "label_noise_deg": metrics.median_rotational_error_deg(noisy[test], E[test]),
            "errors": errors}


def pca_control_study(H, E, variances=(0.95, 0.97, 0.99), fractions=(0.5, 0.9), n_permutations: int = 3,
                      seed=0, engine=None, progress: bool = False) -> dict:
    """The PCA study's control: every level at every training share, with the spread between splits.

    ``pca_dimensionality_study`` retrains only the levels with more dimensions than its best
    one at the larger share, so "they recover with more data" has no control: every level
    improves with more data. Here every level of ``variances`` runs at every share of
    ``fractions`` on the same random splits as the studies (``training_size_study`` with
    ``ConfigurationEstimator.paper(n_components=v)``), so a difference can be set against
    the split-to-split spread.

    Parameters
    ----------
    H : array_like, shape (n_frames, n_seg, D)
        Stereo descriptors.
    E : array_like, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    variances : sequence of float in (0, 1]
        PCA levels (variance fractions).
    fractions : sequence of float in (0, 1)
        Training shares.
    n_permutations : int >= 1
        Random frame splits per level and share.
    seed : int
        Seed of the splits (the studies' seed gives the studies' splits).
    engine : snakelab.engine.Engine or None
        Where the fits run (None: in this process).
    progress : bool
        A ``tqdm.auto`` bar over the fits.

    Returns
    -------
    dict
        ``variances``, ``fractions``, ``n_permutations`` and per level (outer) and share
        (inner): ``dims`` (mean eigen-feature count), ``median_error_deg`` (mean over the
        splits), ``median_error_deg_std`` and ``per_permutation`` [deg].
    """
    from ..estimation import ConfigurationEstimator
    from .paper import training_size_study

    out = {"study": "pca_control", "variances": [float(v) for v in variances],
           "fractions": [float(f) for f in fractions],
           "n_permutations": int(n_permutations), "dims": [], "median_error_deg": [], "median_error_deg_std": [],
           "per_permutation": []}
    for v in variances:
        r = training_size_study(H, E, fractions=fractions, n_permutations=n_permutations, seed=seed,
                                estimator=ConfigurationEstimator.paper(n_components=float(v)), engine=engine,
                                progress=progress)
        for key, src in (("dims", "n_components"), ("median_error_deg", "median_error_deg"),
                         ("median_error_deg_std", "median_error_deg_std"), ("per_permutation", "per_permutation")):
            out[key].append(r[src])
    return out
