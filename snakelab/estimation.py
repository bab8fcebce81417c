"""Configuration estimation from stereo descriptors: PCA eigen-features, then an RBF inverse map.

One job: map per-segment stereo descriptors ``H`` (240-D at 120 bins per camera) to the
ZYX Euler angles ``e`` of that segment's end disk in the base frame (paper Sec. IV-C,
IV-D, V).

* ``ConfigurationEstimator`` -- the paper's method as a scikit-learn regressor: PCA
  eigen-features ``L = E^T (H - c)`` (eq. 11, ``sklearn.decomposition.PCA``, by variance
  fraction or component count), then ``scipy.interpolate.RBFInterpolator`` for the
  inverse map ``e = G^-1(L)`` (eqs. 12-15). Training pools every segment of every frame
  as one sample (Sec. V); ``per_segment=True`` fits one model per segment. Rows with a
  NaN descriptor (a segment not visible) are skipped in ``fit`` and give NaN in
  ``predict``. ``save``/``load`` write ``.npz`` + JSON through ``snakelab.persistence``.
* ``make_pca`` and ``fit_rbf`` -- the two stages with this module's checks and defaults,
  shared with the look-up-table predecessor (``snakelab.lookup_table``).
* ``pool_segments`` / ``unpool_segments`` turn ``(n_frames, n_seg, ...)`` arrays into
  samples and back.

Angles are radians everywhere; the error measures live in ``snakelab.metrics``.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> E = rng.uniform(-0.5, 0.5, (200, 3))
>>> H = np.tanh(E @ rng.normal(size=(3, 12)))
>>> est = ConfigurationEstimator(n_components=6).fit(H[:150], E[:150])
>>> bool(-est.score(H[150:], E[150:]) < 1.0)  # median error below 1 deg
True
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import RBFInterpolator
from scipy.spatial import cKDTree
from sklearn.base import BaseEstimator, RegressorMixin, TransformerMixin, clone
from sklearn.decomposition import PCA
from sklearn.model_selection import KFold
from sklearn.preprocessing import StandardScaler
from sklearn.utils.validation import check_array, check_consistent_length, check_is_fitted, validate_data

from . import kinematics
from . import legacy_persistence as persistence
from ._checks import as_float_array, check_positive_int
from ._registry import Registry
from .geometry import GEOMETRY_FIELDS, junction_features
from .metrics import median_angle_error_deg, wrap_angle
from .partitioned_rbf import PartitionedRBF

__all__ = ["CASCADE_VARIANCES", "CASCADE_WEIGHTS", "KERNELS", "PER_SEGMENT", "SCALE_INVARIANT_KERNELS",
           "SCALINGS", "TARGETS", "ESTIMATORS", "AngleRegressorMixin", "ConfigurationEstimator", "EstimatorEntry",
           "PooledRegressor", "SegmentModel", "as_frame_regressor", "estimator_entry", "estimator_names",
           "make_estimator", "register_estimator",
           "angles_to_rotations", "check_n_components", "check_partition", "check_rbf_params",
           "fit_rbf", "make_pca", "pool_segments", "resolve_target", "segment_groups",
           "unpool_segments"]

KERNELS = ("thin_plate_spline", "multiquadric", "inverse_multiquadric", "inverse_quadratic",
           "gaussian", "linear", "cubic", "quintic")
"""RBF kernels of ``scipy.interpolate.RBFInterpolator`` (the paper lists Gaussian,
multiquadric, linear, cubic and thin-plate splines)."""

SCALE_INVARIANT_KERNELS = ("thin_plate_spline", "linear", "cubic", "quintic")
"""Kernels that do not need the shape parameter ``epsilon``."""

TARGETS = ("euler", "sincos", "rotation")
"""What the RBF regresses: the angles (paper), their (cos, sin) pairs, or R's entries."""

SCALINGS = ("none", "standardize", "whiten")
"""Feature scaling: none (paper), z-score every descriptor bin before PCA
(``StandardScaler``), or whiten the eigen-features (``PCA(whiten=True)``)."""

_KIND = "ConfigurationEstimator"
_PROBE_ROWS = 4


# ====================================================================== angles and pooling

def pool_segments(H, E=None):
    """Pool per-frame arrays into samples, as the paper does: every segment of every frame.

    Parameters
    ----------
    H : array_like, shape (n_frames, n_seg, d)
        Descriptors per frame and segment.
    E : array_like, shape (n_frames, n_seg, k), optional
        Targets per frame and segment (e.g. ZYX Euler angles in rad).

    Returns
    -------
    H_pooled : numpy.ndarray, shape (n_frames * n_seg, d)
        Row ``i * n_seg + k`` is segment ``k`` of frame ``i``.
    E_pooled : numpy.ndarray, shape (n_frames * n_seg, k), or None
        The targets pooled the same way (row for row with ``H_pooled``); None when
        ``E`` is None.
    segments : numpy.ndarray of int, shape (n_frames * n_seg,)
        The segment index of each row.

    Raises
    ------
    ValueError
        ``H`` is not 3-D or ``E`` does not match it.

    Examples
    --------
    >>> Hp, Ep, seg = pool_segments(np.zeros((2, 3, 5)), np.zeros((2, 3, 3)))
    >>> Hp.shape, Ep.shape, seg.tolist()
    ((6, 5), (6, 3), [0, 1, 2, 0, 1, 2])
    """
    H = as_float_array(H, "H", finite=False)
    if H.ndim != 3:
        raise ValueError(f"H must have shape (n_frames, n_seg, d), got {H.shape}")
    n_frames, n_seg, d = H.shape
    segments = np.tile(np.arange(n_seg), n_frames)
    E_pooled = None
    if E is not None:
        E = as_float_array(E, "E", finite=False)
        if E.shape[:2] != (n_frames, n_seg) or E.ndim != 3:
            raise ValueError(f"E must have shape ({n_frames}, {n_seg}, k) to match H "
                             f"{H.shape}, got {E.shape}")
        E_pooled = E.reshape(n_frames * n_seg, E.shape[2])
    return H.reshape(n_frames * n_seg, d), E_pooled, segments


def unpool_segments(Y, n_segments: int):
    """Inverse of ``pool_segments``: pooled rows back to frames and segments.

    Parameters
    ----------
    Y : array_like, shape (n_frames * n_segments, k)
        Pooled rows, row ``i * n_segments + k`` being segment ``k`` of frame ``i`` (the
        order ``pool_segments`` makes).
    n_segments : int
        Segments per frame (``>= 1``).

    Returns
    -------
    numpy.ndarray, shape (n_frames, n_segments, k)
        The same values, a view of ``Y`` where possible, indexed by frame and segment.

    Raises
    ------
    ValueError
        ``Y`` is not 2-D or its rows are not a multiple of ``n_segments``.

    Examples
    --------
    >>> unpool_segments(np.zeros((6, 3)), 3).shape
    (2, 3, 3)
    """
    n_segments = check_positive_int(n_segments, "n_segments")
    Y = np.asarray(Y)
    if Y.ndim != 2 or Y.shape[0] % n_segments:
        raise ValueError(f"Y must have shape (n_frames * {n_segments}, k), got {Y.shape}")
    return Y.reshape(Y.shape[0] // n_segments, n_segments, Y.shape[1])


def _encode_targets(E: np.ndarray, target: str) -> np.ndarray:
    """Angles ``(n, k)`` -> the values the RBF interpolates."""
    if target == "euler":
        return E
    if target == "sincos":
        return np.stack([np.cos(E), np.sin(E)], axis=-1).reshape(E.shape[0], 2 * E.shape[1])
    R = kinematics.rotation_from_euler_zyx(E)
    return R.reshape(E.shape[0], 9)


def _nearest_rotation(M: np.ndarray) -> np.ndarray:
    """Closest rotation matrices (Frobenius norm) to ``M`` ``(n, 3, 3)``, via the SVD."""
    U, _, Vt = np.linalg.svd(M)
    det = np.linalg.det(U @ Vt)
    D = np.ones(M.shape[:-1])
    D[:, 2] = np.sign(det) + (det == 0)
    return (U * D[:, None, :]) @ Vt


def _decode_targets(Y: np.ndarray, target: str) -> np.ndarray:
    """The RBF's outputs -> angles ``(n, k)`` in ``(-pi, pi]`` (finite rows only)."""
    if target == "euler":
        return wrap_angle(Y)
    if target == "sincos":
        Y = Y.reshape(Y.shape[0], Y.shape[1] // 2, 2)
        return np.arctan2(Y[..., 1], Y[..., 0])
    R = _nearest_rotation(Y.reshape(Y.shape[0], 3, 3))
    return kinematics.euler_zyx(R)


# ====================================================================== the two stages

def check_n_components(n_components):
    """Validate a PCA size: a variance fraction in ``(0, 1]``, a count ``>= 1`` or None.

    Parameters
    ----------
    n_components : float, int or None
        A float is the fraction of the descriptor variance the PCA keeps, an int the
        number of components, None every component.

    Returns
    -------
    float, int or None
        The value (a float fraction, an int count, or None for all components).

    Raises
    ------
    TypeError
        Not a number (or a bool).
    ValueError
        A fraction outside ``(0, 1]`` or a count below 1.

    Examples
    --------
    >>> check_n_components(0.85), check_n_components(30)
    (0.85, 30)
    """
    if n_components is None:
        return None
    if isinstance(n_components, bool):
        raise TypeError("n_components must be a float in (0, 1] or an int >= 1, "
                        f"got {n_components!r}")
    if isinstance(n_components, (int, np.integer)):
        return check_positive_int(n_components, "n_components")
    if isinstance(n_components, (float, np.floating)):
        if not 0.0 < n_components <= 1.0:
            raise ValueError("n_components as a float is the variance fraction kept and must "
                             f"lie in (0, 1], got {n_components}")
        return float(n_components)
    raise TypeError(f"n_components must be a float in (0, 1] or an int >= 1, got {n_components!r}")


def make_pca(n_components, *, whiten: bool = False) -> PCA:
    """The unfitted PCA of eq. (11) for a checked ``n_components``.

    Parameters
    ----------
    n_components : float in (0, 1], int >= 1 or None
        Variance fraction kept (1.0 or None keep every component) or component count.
    whiten : bool, default False
        Scale the eigen-features to unit variance.

    Returns
    -------
    sklearn.decomposition.PCA
        With the exact ("full") SVD solver, so that results do not depend on a seed.

    Raises
    ------
    TypeError, ValueError
        As ``check_n_components``.

    Examples
    --------
    >>> make_pca(0.85).n_components, make_pca(1.0).n_components
    (0.85, None)
    """
    n_comp = check_n_components(n_components)
    if isinstance(n_comp, float) and n_comp == 1.0:
        n_comp = None
    return PCA(n_components=n_comp, whiten=bool(whiten), svd_solver="full")


def check_rbf_params(kernel, epsilon, smoothing, degree, neighbors, prefix: str = "") -> None:
    """Validate the RBF options of ``fit_rbf``.

    Parameters
    ----------
    kernel : str
        One of ``KERNELS``.
    epsilon : float > 0 or None
        Shape parameter of the kernel; None lets ``fit_rbf`` choose it.
    smoothing : float >= 0
        Smoothing of the fit; 0 interpolates exactly.
    degree : int >= -1 or None
        Degree of the polynomial tail (-1: none; None: SciPy's default for the kernel).
    neighbors : int >= 1 or None
        Interpolate locally over this many nearest nodes; None uses every node.
    prefix : str, default ""
        Prepended to the argument names in the messages.

    Raises
    ------
    ValueError, TypeError
        The first option outside its range, named.

    Examples
    --------
    >>> check_rbf_params("sinc", None, 0.0, 1, None)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: kernel must be one of ('thin_plate_spline', ..., 'quintic'), got 'sinc'
    """
    if kernel not in KERNELS:
        raise ValueError(f"{prefix}kernel must be one of {KERNELS}, got {kernel!r}")
    if epsilon is not None and (isinstance(epsilon, bool) or not np.isscalar(epsilon)
                                or not np.isreal(epsilon) or not np.isfinite(epsilon)
                                or epsilon <= 0):
        raise ValueError(f"{prefix}epsilon must be None or a positive float, got {epsilon!r}")
    if (isinstance(smoothing, bool) or not np.isscalar(smoothing) or not np.isreal(smoothing)
            or not np.isfinite(smoothing) or smoothing < 0):
        raise ValueError(f"{prefix}smoothing must be a float >= 0, got {smoothing!r}")
    if degree is not None:
        if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)) or degree < -1:
            raise ValueError(f"{prefix}degree must be None or an integer >= -1, got {degree!r}")
    if neighbors is not None:
        check_positive_int(neighbors, f"{prefix}neighbors")


def check_partition(cell_size, local_size, neighbors=None) -> None:
    """Validate the partition options of ``fit_rbf``.

    Parameters
    ----------
    cell_size : int >= 1 or None
        Nodes per k-means cell (None: one global interpolator).
    local_size : int >= 1
        Nodes per local model.
    neighbors : int or None
        SciPy's local interpolation, which excludes a partition.

    Raises
    ------
    ValueError, TypeError
        An option out of its range, or both ``cell_size`` and ``neighbors``.

    Examples
    --------
    >>> check_partition(1000, 500)
    Traceback (most recent call last):
    ...
    ValueError: local_size (500) must be >= cell_size (1000): each cell's model must hold at least its own nodes
    """
    if cell_size is None:
        return
    cell_size = check_positive_int(cell_size, "cell_size")
    local_size = check_positive_int(local_size, "local_size")
    if local_size < cell_size:
        raise ValueError(f"local_size ({local_size}) must be >= cell_size ({cell_size}): each "
                         "cell's model must hold at least its own nodes")
    if neighbors is not None:
        raise ValueError("neighbors (SciPy's per-query local RBF) and cell_size (a partitioned "
                         "RBF) are alternatives: set one of them to None")


def _default_epsilon(nodes: np.ndarray) -> float:
    """Shape parameter for scale-dependent kernels: ``1 / median nearest-node distance``."""
    if nodes.shape[0] < 2:
        return 1.0
    dist, _ = cKDTree(nodes).query(nodes, k=2)
    med = float(np.median(dist[:, 1]))
    return 1.0 / med if med > 0 else 1.0


def _first_occurrence(X: np.ndarray) -> np.ndarray:
    """For every row of finite ``X``, the index of the first row equal to it.

    Rows are compared by their bytes (``+ 0.0`` turns -0.0 into 0.0), which is several
    times faster than ``np.unique(X, axis=0)`` on long descriptors.
    """
    X = np.ascontiguousarray(X, dtype=np.float64) + 0.0
    seen: dict = {}
    return np.fromiter((seen.setdefault(row.tobytes(), i) for i, row in enumerate(X)),
                       dtype=np.intp, count=X.shape[0])


def _duplicates_message(what: str, n_dup: int, pair, n: int, detail: str = "") -> str:
    return (f"{what} has {n_dup} duplicate training sample(s) among {n} (identical rows{detail}, "
            f"e.g. rows {pair[0]} and {pair[1]}): an interpolating RBF (smoothing=0) must pass "
            "through every sample, so its linear system is singular. Use smoothing > 0 "
            "(e.g. smoothing=1e-6) or drop the duplicate rows")


def _distinct_samples(X: np.ndarray, y: np.ndarray, rows=None, what: str = "X") -> np.ndarray:
    """Indices of the first of each repeated (``X`` row, ``y`` row) pair, for an interpolating RBF.

    A repeated pair is one RBF node; equal ``X`` rows with different ``y`` cannot be
    interpolated and raise (naming the original rows ``rows[i]``).
    """
    origin = _first_occurrence(X)
    repeats = np.flatnonzero(origin != np.arange(X.shape[0]))
    conflicts = repeats[np.any(y[repeats] != y[origin[repeats]], axis=1)]
    if conflicts.size:
        rows = np.arange(X.shape[0]) if rows is None else rows
        raise ValueError(_duplicates_message(
            what, conflicts.size, (rows[origin[conflicts[0]]], rows[conflicts[0]]), X.shape[0],
            " with different angles in y"))
    return np.setdiff1d(np.arange(X.shape[0]), repeats)


def fit_rbf(nodes, values, *, kernel="thin_plate_spline", epsilon=None, smoothing=0.0,
            degree=1, neighbors=None, cell_size=None, local_size=2000,
            random_state=0) -> tuple[RBFInterpolator | PartitionedRBF, float]:
    """``scipy.interpolate.RBFInterpolator`` with this module's defaults and clear errors.

    Parameters
    ----------
    nodes : array_like, shape (n, b)
        Where the function is known (eigen-features, or configurations for the
        look-up table's forward map).
    values : array_like, shape (n, m)
        Its values there.
    kernel : str, default "thin_plate_spline"
        One of ``KERNELS``.
    epsilon : float > 0 or None, default None
        Shape parameter; None: 1 for the scale-invariant kernels, else
        ``1 / (median distance from a node to its nearest neighbour)``.
    smoothing : float >= 0, default 0.0
        0 interpolates exactly (eq. 13).
    degree : int >= -1 or None, default 1
        Polynomial tail (1: ``C0 + C1 x``); a degree below the kernel's minimum is a
        deliberate choice here and not warned about.
    neighbors : int >= 1 or None, default None
        Local interpolation over this many nearest nodes (SciPy's; one small system per
        query).
    cell_size : int >= 1 or None, default None
        None: one global interpolator. An int: a ``PartitionedRBF`` of k-means cells of
        about this many nodes, each with a local model on its ``local_size`` nearest
        nodes (cost linear in the number of nodes; exclusive with ``neighbors``).
    local_size : int >= 1, default 2000
        Nodes per local model of a partitioned interpolator.
    random_state : int, default 0
        Seed of the partition's k-means.

    Returns
    -------
    rbf : scipy.interpolate.RBFInterpolator or snakelab.partitioned_rbf.PartitionedRBF
        The fitted interpolator, mapping ``(q, b)`` points to ``(q, m)`` values.
    epsilon : float
        The shape parameter used.

    Raises
    ------
    ValueError
        Bad options; duplicate nodes with ``smoothing=0``; a singular system (nodes
        that coincide, or that lie in a lower-dimensional subspace than the polynomial
        tail needs); fewer nodes than the tail's terms.

    Examples
    --------
    >>> rbf, eps = fit_rbf(np.arange(5.0)[:, None], np.arange(5.0)[:, None] ** 2)
    >>> float(rbf([[2.0]])[0, 0]), eps
    (4.0, 1.0)
    >>> fit_rbf(np.zeros((4, 1)), np.arange(4.0)[:, None])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: nodes has 3 duplicate training sample(s) among 4 ... Use smoothing > 0 ...
    """
    check_rbf_params(kernel, epsilon, smoothing, degree, neighbors)
    check_partition(cell_size, local_size, neighbors)
    nodes = as_float_array(nodes, "nodes")
    values = as_float_array(values, "values")
    if nodes.ndim != 2 or values.ndim != 2 or values.shape[0] != nodes.shape[0]:
        raise ValueError(f"nodes must have shape (n, b) and values (n, m), got {nodes.shape} "
                         f"and {values.shape}")
    if smoothing == 0:
        origin = _first_occurrence(nodes)
        repeats = np.flatnonzero(origin != np.arange(nodes.shape[0]))
        if repeats.size:
            raise ValueError(_duplicates_message("nodes", repeats.size,
                                                 (origin[repeats[0]], repeats[0]), nodes.shape[0]))
    eps = epsilon
    if eps is None:
        eps = 1.0 if kernel in SCALE_INVARIANT_KERNELS else _default_epsilon(nodes)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*degree.*should not be below.*")
            if cell_size is None:
                rbf = RBFInterpolator(nodes, values, kernel=kernel, epsilon=float(eps),
                                      smoothing=float(smoothing), degree=degree, neighbors=neighbors)
            else:
                rbf = PartitionedRBF(nodes, values, cell_size=cell_size, local_size=local_size,
                                     kernel=kernel, epsilon=float(eps), smoothing=float(smoothing),
                                     degree=degree, random_state=random_state)
    except np.linalg.LinAlgError as exc:
        n_unique = np.unique(nodes, axis=0).shape[0]
        raise ValueError(
            f"the RBF system is singular ({exc}): the {nodes.shape[0]} training samples have "
            f"{n_unique} distinct eigen-feature vectors and may coincide or lie on a "
            f"lower-dimensional subspace than the degree-{degree} polynomial tail needs "
            "(constant or duplicate descriptors). Drop duplicate samples, use smoothing > 0, "
            "fewer components or a lower degree") from None
    return rbf, float(eps)


# ====================================================================== input checks

def _ndim(X):
    """Number of axes of array-like ``X`` without validating it (None if it has none)."""
    ndim = getattr(X, "ndim", None)
    if ndim is None:
        try:
            ndim = np.asarray(X).ndim
        except (TypeError, ValueError):
            return None
    return ndim


def _check_segments(segments, n: int) -> np.ndarray:
    segments = np.asarray(segments)
    if segments.shape != (n,) or not np.issubdtype(segments.dtype, np.integer):
        raise ValueError(f"segments must be {n} integer segment indices, got shape "
                         f"{segments.shape} dtype {segments.dtype}")
    return segments


def _pool_frames(X, y, segments, estimator):
    """3-D ``(n_frames, n_seg, d)`` input -> pooled rows, segment indices and frame shape.

    The rows come back as a float64 array without infinities: ``validate_data`` only has
    to check their count of features (the per-frame ``predict`` of the pipeline is hot).
    """
    if segments is not None:
        raise ValueError("segments must be None when X is (n_frames, n_seg, d): the segment "
                         "is X's second axis")
    X = as_float_array(X, "X", finite=False)
    if np.isinf(X).any():
        raise ValueError("Input X contains infinity or a value too large for dtype('float64'); "
                         "use NaN for a segment that is not visible")
    n_frames, n_seg, d = X.shape
    if min(X.shape) == 0:
        raise ValueError(f"X of shape {X.shape} holds no descriptors")
    if y is not None:
        y = check_array(y, allow_nd=True, ensure_2d=False, dtype=np.float64,
                        ensure_all_finite="allow-nan", input_name="y", estimator=estimator)
        if y.ndim != 3 or y.shape[:2] != (n_frames, n_seg):
            raise ValueError(f"y must have shape ({n_frames}, {n_seg}, k) (angles in rad per "
                             f"frame and segment) to match X {X.shape}, got {y.shape}")
        y = y.reshape(n_frames * n_seg, y.shape[2])
    return X.reshape(n_frames * n_seg, d), y, np.tile(np.arange(n_seg), n_frames), (n_frames, n_seg)


# ====================================================================== shared by the estimators

class AngleRegressorMixin:
    """What snakelab's angle regressors share (this one and ``lookup_table``'s).

    Multi-output regressor tags with NaN rows allowed (a segment not seen), the
    validation of ``fit``'s ``X`` and ``y`` on a scratch copy, the commit of a finished
    fit in one step (a fit that raises never gets there, so the old model stays), and
    ``score`` as the negative median wrapped angle error in degrees. Put it first among
    the bases: ``class Est(AngleRegressorMixin, RegressorMixin, BaseEstimator)``.

    Examples
    --------
    >>> from sklearn.utils import get_tags
    >>> tags = get_tags(ConfigurationEstimator())
    >>> tags.target_tags.multi_output, tags.input_tags.allow_nan
    (True, True)
    """

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True  # a NaN descriptor row is a segment not seen
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        return tags

    def _fit_arrays(self, X, y, what: str = "angles"):
        """``X`` (n, d) and ``y`` (n, k) as float64 (``y`` finite wherever ``X`` is), and the
        fitted attributes of the input (``n_features_in_``, ``outputs_2d_``, ...)."""
        scratch = clone(self)
        X, y = validate_data(scratch, X, y, validate_separately=(
            {"dtype": np.float64, "ensure_all_finite": "allow-nan"},
            {"dtype": np.float64, "ensure_2d": False, "ensure_all_finite": "allow-nan"}))
        check_consistent_length(X, y)
        fitted = {k: v for k, v in vars(scratch).items() if k in ("n_features_in_", "feature_names_in_")}
        fitted["outputs_2d_"] = bool(y.ndim == 2)
        y = y if y.ndim == 2 else y[:, None]
        if not np.all(np.isfinite(y[np.all(np.isfinite(X), axis=1)])):
            raise ValueError("Input y contains NaN or infinity in rows whose descriptor is "
                             f"finite: y must be finite ({what} in rad) wherever X is")
        return X, y, fitted

    def _commit(self, fitted: dict) -> None:
        """Replace every fitted attribute at once."""
        for name in [k for k in vars(self) if k.endswith("_") and not k.startswith("_")]:
            delattr(self, name)
        for name, value in fitted.items():
            setattr(self, name, value)

    @staticmethod
    def _angle_score(pred: np.ndarray, y) -> float:
        y = as_float_array(y, "y", finite=False)
        if y.shape != pred.shape:
            raise ValueError(f"y must have shape {pred.shape} to match the predictions, got {y.shape}")
        return -median_angle_error_deg(pred, y)


# ====================================================================== the cascade (issue 15)

CASCADE_VARIANCES = (0.9, 0.95, 0.98)
"""PCA variance fractions the cross-validation of ``n_components="cv"`` chooses from."""

CASCADE_WEIGHTS = (0.15, 0.3, 0.6)
"""Context weights (in units of the first eigen-feature's spread) that ``"cv"`` chooses from."""

PER_SEGMENT = (False, True, "distal")
"""Which segments share a model: all (paper), none, or all but the proximal one."""

_PARENT_VARIANCE = 0.999  # of the parent rotation's nine entries (a 3-D manifold in 9-D)
_CV_MIN_FRAMES = 4        # fewer frames per fold than this: no cross-validation


def resolve_target(target: str, n_outputs: int) -> str:
    """The target encoding an estimator uses for ``n_outputs`` angles.

    Parameters
    ----------
    target : str
        One of ``TARGETS`` or ``"auto"``: the rotation matrix for three angles (ZYX Euler
        angles), ``(cos, sin)`` pairs for any other number.
    n_outputs : int
        Angles per sample.

    Returns
    -------
    str
        One of ``TARGETS``.

    Examples
    --------
    >>> resolve_target("auto", 3), resolve_target("auto", 1), resolve_target("euler", 3)
    ('rotation', 'sincos', 'euler')
    """
    if target == "auto":
        return "rotation" if n_outputs == 3 else "sincos"
    return target


def angles_to_rotations(E: np.ndarray) -> np.ndarray:
    """ZYX Euler angles ``(..., 3)`` -> rotations ``(..., 3, 3)``, NaN rows NaN.

    Parameters
    ----------
    E : numpy.ndarray, shape (..., 3)
        Angles [rad]; NaN marks a missing estimate.

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
        ``kinematics.rotation_from_euler_zyx`` where the row is finite, else NaN.

    Examples
    --------
    >>> angles_to_rotations(np.array([[0.0, 0.0, 0.0], [np.nan] * 3]))[:, 0, 0].tolist()
    [1.0, nan]
    """
    out = np.full(E.shape[:-1] + (3, 3), np.nan)
    ok = np.all(np.isfinite(E), axis=-1)
    if np.any(ok):
        out[ok] = kinematics.rotation_from_euler_zyx(E[ok])
    return out


class _Standardizer:
    """z-scores of a context block, rotated onto its principal directions (rank-deficient ones dropped).

    The rotation is orthogonal, so Euclidean distances (all an RBF sees) stay those of the
    z-scores; only directions without variance go, which a polynomial tail could not fit.
    """

    def __init__(self, Z: np.ndarray):
        mean, sd = Z.mean(axis=0), Z.std(axis=0)
        scale = max(1.0, float(np.max(np.abs(mean)))) if Z.size else 1.0
        self.keep = np.flatnonzero(sd > 1e-12 * scale)
        self.mean, self.sd = mean[self.keep], sd[self.keep]
        S = (Z[:, self.keep] - self.mean) / self.sd
        if S.shape[1]:
            _, sv, Vt = np.linalg.svd(S, full_matrices=False)
            self.rotation = np.ascontiguousarray(Vt[sv > 1e-9 * sv[0]].T)
        else:
            self.rotation = np.zeros((0, 0))

    @property
    def size(self) -> int:
        return int(self.rotation.shape[1])

    def __call__(self, Z: np.ndarray) -> np.ndarray:
        return ((Z[:, self.keep] - self.mean) / self.sd) @ self.rotation

    def state(self, prefix: str) -> tuple[dict, dict]:
        names = ("keep", "mean", "sd", "rotation")
        return ({n: f"{prefix}{n}" for n in names}, {f"{prefix}{n}": getattr(self, n) for n in names})

    @classmethod
    def from_state(cls, meta, arrays, where):
        self = cls.__new__(cls)
        for name, ndim in (("keep", 1), ("mean", 1), ("sd", 1), ("rotation", 2)):
            key = persistence.require(meta, name, "str", where)
            setattr(self, name, persistence.require_array(arrays, key, where, ndim=ndim))
        if not (self.keep.shape == self.mean.shape == self.sd.shape
                and self.rotation.shape[0] == self.keep.size):
            raise ValueError(f"{where}: the standardiser's arrays do not fit together")
        return self


class SegmentModel:
    """One model of the cascade: a segment's eigen-features and context -> its (relative) rotation.

    The input of the RBF is ``[L, w_p s0 P, w_j s0 J]``: the PCA eigen-features ``L`` of
    the segment's descriptor (eq. 11, after the chosen scaling), the parent's rotation
    ``P`` (its nine entries reduced by PCA to their few directions, then z-scored), and
    the junction features ``J`` (``geometry.junction_features``, z-scored), each context
    block weighted in units ``s0`` of the first eigen-feature's spread, so a weight means
    the same whatever the descriptors' scale. A block is left out when its weight is 0
    or it is not given at ``fit``. The RBF maps this to the encoded target angles.

    Made and used by ``ConfigurationEstimator`` with ``cascade=True``; public so that
    its state can be saved (``state``/``from_state``) and inspected.

    Parameters
    ----------
    n_components : float in (0, 1], int >= 1 or None
        PCA of the descriptors (as ``make_pca``).
    scaling : {"none", "standardize", "whiten"}
        As ``ConfigurationEstimator``.
    parent_weight, junction_weight : float >= 0
        Weights of the context blocks.
    target : {"euler", "sincos", "rotation"}
        Encoding of the target angles.
    rbf_options : dict
        ``fit_rbf`` keyword arguments (kernel, epsilon, smoothing, degree, neighbors,
        cell_size, local_size, random_state).
    chained : int >= 0, default 0
        The "chained descriptors" variant: also the first ``chained`` eigen-features of
        the parent's descriptor (in this model's eigen-space), weighted like the parent's
        rotation.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-0.5, 0.5, (80, 3))
    >>> H = np.tanh(E @ rng.normal(size=(3, 12)))
    >>> m = SegmentModel(6, "none", 0.3, 0.3, "rotation", {"kernel": "cubic"}).fit(H, E)
    >>> m.predict(H[:2]).shape, m.n_components_
    ((2, 3), 6)
    """

    def __init__(self, n_components, scaling: str, parent_weight: float, junction_weight: float,
                 target: str, rbf_options: dict, chained: int = 0):
        self.n_components = n_components
        self.chained = int(chained)
        self.scaling = scaling
        self.parent_weight = float(parent_weight)
        self.junction_weight = float(junction_weight)
        self.target = target
        self.rbf_options = dict(rbf_options)

    # ------------------------------------------------------------------ features
    def _eigen(self, H: np.ndarray) -> np.ndarray:
        """Eq. (11) after the scaling: the projection itself, without sklearn's per-call
        input checks (the rows are validated once, and one stereo frame is predicted at a
        time, where those checks cost more than the projection)."""
        if self.scaler_ is not None:
            H = (H - self.scaler_.mean_) / self.scaler_.scale_
        L = (H - self.pca_.mean_) @ self.pca_.components_.T
        if self.pca_.whiten:
            L /= np.sqrt(self.pca_.explained_variance_)
        return L

    def features(self, H, parents=None, junction=None, parent_H=None) -> np.ndarray:
        """The RBF's input for finite descriptor rows ``H`` and their context.

        Parameters
        ----------
        H : numpy.ndarray, shape (m, d)
            Descriptors (finite).
        parents : numpy.ndarray, shape (m, 3, 3), optional
            The parent segments' rotations (needed when the model uses them).
        junction : numpy.ndarray, shape (m, 8), optional
            ``geometry.junction_features`` rows (needed when the model uses them).
        parent_H : numpy.ndarray, shape (m, d), optional
            The parent segments' descriptors (needed with ``chained > 0``).

        Returns
        -------
        numpy.ndarray, shape (m, n_features_)
            Eigen-features, then the weighted context blocks.
        """
        parts = [self._eigen(H)]
        if self.parent_block_ is not None:
            P = (parents.reshape(len(H), 9) - self.parent_pca_.mean_) @ self.parent_pca_.components_.T
            parts.append(self.parent_block_(P) * (self.parent_weight * self.s0_))
        if self.junction_block_ is not None:
            parts.append(self.junction_block_(junction) * (self.junction_weight * self.s0_))
        if self.chain_block_ is not None:
            parts.append(self.chain_block_(self._eigen(parent_H)[:, :self.chained])
                         * (self.parent_weight * self.s0_))
        return np.concatenate(parts, axis=1)

    # ------------------------------------------------------------------ fit / predict
    def fit(self, H, E, parents=None, junction=None, parent_H=None) -> SegmentModel:
        """Fit on finite rows: descriptors, target angles and the context given.

        Parameters
        ----------
        H : numpy.ndarray, shape (m, d)
            Descriptors (finite).
        E : numpy.ndarray, shape (m, k)
            Target angles [rad] (the segment's relative or absolute ZYX Euler angles).
        parents : numpy.ndarray, shape (m, 3, 3), optional
            Parent rotations; used when given and ``parent_weight > 0``.
        junction : numpy.ndarray, shape (m, 8), optional
            Junction features; used when given and ``junction_weight > 0``.
        parent_H : numpy.ndarray, shape (m, d), optional
            Parent descriptors; used when given, ``chained > 0`` and ``parent_weight > 0``.

        Returns
        -------
        SegmentModel
            ``self``.

        Raises
        ------
        ValueError
            Too few samples, constant descriptors, a singular RBF system (``fit_rbf``).
        """
        n, d = H.shape
        n_comp = check_n_components(self.n_components)
        need = max(3, (n_comp if isinstance(n_comp, int) else 1) + 2)
        if n < need:
            raise ValueError(f"fit needs at least {need} samples with finite descriptors, got n_samples={n}")
        if n >= 2 and np.all(H == H[0]):
            raise ValueError(f"X is constant: all {n} training descriptors are identical, so "
                             "they carry no information about the angles")
        if isinstance(n_comp, int) and n_comp > min(n, d):
            raise ValueError(f"n_components={n_comp} must be <= min(n_samples, n_features) = "
                             f"{min(n, d)}")
        self.scaler_ = StandardScaler().fit(H) if self.scaling == "standardize" else None
        Z = H if self.scaler_ is None else self.scaler_.transform(H)
        self.pca_ = make_pca(n_comp, whiten=self.scaling == "whiten").fit(Z)
        L = self.pca_.transform(Z)
        self.s0_ = float(np.std(L[:, 0])) or 1.0
        self.parent_pca_ = self.parent_block_ = self.junction_block_ = self.chain_block_ = None
        if parents is not None and self.parent_weight > 0:
            self.parent_pca_ = PCA(n_components=_PARENT_VARIANCE, svd_solver="full").fit(
                parents.reshape(n, 9))
            block = _Standardizer(self.parent_pca_.transform(parents.reshape(n, 9)))
            self.parent_block_ = block if block.size else None
        if junction is not None and self.junction_weight > 0:
            block = _Standardizer(junction)
            self.junction_block_ = block if block.size else None
        if parent_H is not None and self.chained > 0 and self.parent_weight > 0:
            block = _Standardizer(self._eigen(parent_H)[:, :self.chained])
            self.chain_block_ = block if block.size else None
        X = self.features(H, parents, junction, parent_H)
        if self.rbf_options.get("smoothing", 0.0) == 0:  # a repeated sample is one RBF node
            keep = _distinct_samples(X, E, what="the inputs (descriptor and context)")
            X, E = X[keep], E[keep]
        self.rbf_, self.epsilon_ = fit_rbf(X, _encode_targets(E, self.target), **self.rbf_options)
        self.n_components_ = int(self.pca_.n_components_)
        self.n_features_ = int(X.shape[1])
        self.n_train_ = int(n)
        self.n_outputs_ = int(E.shape[1])
        return self

    def predict(self, H, parents=None, junction=None, parent_H=None) -> np.ndarray:
        """Target angles [rad] for finite rows (rows whose context is not finite give NaN).

        Parameters
        ----------
        H : numpy.ndarray, shape (m, d)
            Descriptors (finite).
        parents : numpy.ndarray, shape (m, 3, 3), optional
            The parent segments' rotations (needed when the model uses them).
        junction : numpy.ndarray, shape (m, 8), optional
            ``geometry.junction_features`` rows (needed when the model uses them).
        parent_H : numpy.ndarray, shape (m, d), optional
            The parent segments' descriptors (needed with ``chained > 0``).

        Returns
        -------
        numpy.ndarray, shape (m, k)
            Decoded angles in ``(-pi, pi]``.
        """
        X = self.features(H, parents, junction, parent_H)
        ok = np.all(np.isfinite(X), axis=1)
        out = np.full((X.shape[0], self.n_outputs_), np.nan)
        if np.any(ok):
            out[ok] = _decode_targets(self.rbf_(X[ok]), self.target)
        return out

    def predict_rotation(self, H, parents=None, junction=None, parent_H=None) -> np.ndarray:
        """The target as rotation matrices; NaN rows where the context is not finite.

        For three ZYX Euler angles per row. For the rotation target this projects the RBF's nine outputs to the nearest
        rotation directly (no Euler angles in between).

        Parameters
        ----------
        H : numpy.ndarray, shape (m, d)
            Descriptors (finite).
        parents : numpy.ndarray, shape (m, 3, 3), optional
            The parent segments' rotations (needed when the model uses them).
        junction : numpy.ndarray, shape (m, 8), optional
            ``geometry.junction_features`` rows (needed when the model uses them).
        parent_H : numpy.ndarray, shape (m, d), optional
            The parent segments' descriptors (needed with ``chained > 0``).

        Returns
        -------
        numpy.ndarray, shape (m, 3, 3)
            Rotations.
        """
        X = self.features(H, parents, junction, parent_H)
        ok = np.all(np.isfinite(X), axis=1)
        out = np.full((X.shape[0], 3, 3), np.nan)
        if np.any(ok):
            Y = self.rbf_(X[ok])
            out[ok] = (_nearest_rotation(Y.reshape(-1, 3, 3)) if self.target == "rotation"
                       else kinematics.rotation_from_euler_zyx(_decode_targets(Y, self.target)))
        return out

    @property
    def uses_parent(self) -> bool:
        """Whether the parent's rotation is an input."""
        return self.parent_block_ is not None

    @property
    def uses_junction(self) -> bool:
        """Whether the junction features are an input."""
        return self.junction_block_ is not None

    @property
    def uses_parent_descriptor(self) -> bool:
        """Whether the parent's descriptor is an input (chained descriptors)."""
        return self.chain_block_ is not None

    # ------------------------------------------------------------------ persistence
    def state(self, prefix: str) -> tuple[dict, dict]:
        """JSON metadata and arrays of the fitted model (no pickle).

        Parameters
        ----------
        prefix : str
            Prepended to the names of the arrays.

        Returns
        -------
        meta : dict
            JSON-serialisable.
        arrays : dict of str to numpy.ndarray
            Named with ``prefix``.
        """
        arrays: dict = {}
        pca_meta, a = persistence.sklearn_state(self.pca_, f"{prefix}pca.")
        arrays.update(a)
        meta = {"n_components": self.n_components, "scaling": self.scaling,
                "parent_weight": self.parent_weight, "junction_weight": self.junction_weight,
                "target": self.target, "rbf_options": self.rbf_options, "pca": pca_meta,
                "s0_": self.s0_, "epsilon_": self.epsilon_, "n_train_": self.n_train_,
                "n_outputs_": self.n_outputs_, "scaler": None, "parent_pca": None,
                "parent_block": None, "junction_block": None, "chained": self.chained,
                "chain_block": None}
        if self.scaler_ is not None:
            meta["scaler"], a = persistence.sklearn_state(self.scaler_, f"{prefix}scaler.")
            arrays.update(a)
        if self.parent_block_ is not None:
            meta["parent_pca"], a = persistence.sklearn_state(self.parent_pca_, f"{prefix}parent_pca.")
            arrays.update(a)
            meta["parent_block"], a = self.parent_block_.state(f"{prefix}parent_block.")
            arrays.update(a)
        if self.junction_block_ is not None:
            meta["junction_block"], a = self.junction_block_.state(f"{prefix}junction_block.")
            arrays.update(a)
        if self.chain_block_ is not None:
            meta["chain_block"], a = self.chain_block_.state(f"{prefix}chain_block.")
            arrays.update(a)
        if isinstance(self.rbf_, PartitionedRBF):
            meta["rbf"], a = self.rbf_.state(f"{prefix}rbf.")
        else:
            meta["rbf"], a = persistence.rbf_state(self.rbf_, f"{prefix}rbf.")
        arrays.update(a)
        return meta, arrays

    @classmethod
    def from_state(cls, meta, arrays, where: str) -> SegmentModel:
        """Rebuild a model written by ``state``.

        Parameters
        ----------
        meta : dict
            ``state``'s first result, as read from a manifest.
        arrays : mapping of str to numpy.ndarray
            The loaded arrays.
        where : str
            Where ``meta`` is, for error messages.

        Returns
        -------
        SegmentModel
            Fitted.

        Raises
        ------
        ValueError
            A missing or mistyped entry, or a part that cannot be restored exactly.
        """
        req = persistence.require
        self = cls(meta.get("n_components") if isinstance(meta, dict) else None,
                   req(meta, "scaling", "str", where), req(meta, "parent_weight", "float", where),
                   req(meta, "junction_weight", "float", where), req(meta, "target", "str", where),
                   req(meta, "rbf_options", "dict", where), req(meta, "chained", "int", where))
        if self.target not in TARGETS or self.scaling not in SCALINGS:
            raise ValueError(f"{where}: unknown target {self.target!r} or scaling {self.scaling!r}")
        self.pca_ = persistence.sklearn_restore(req(meta, "pca", "dict", where), arrays, {"PCA": PCA},
                                                f"{where}.pca")
        scaler = req(meta, "scaler", "dict_or_none", where)
        self.scaler_ = None if scaler is None else persistence.sklearn_restore(
            scaler, arrays, {"StandardScaler": StandardScaler}, f"{where}.scaler")
        parent = req(meta, "parent_block", "dict_or_none", where)
        self.parent_pca_ = self.parent_block_ = None
        if parent is not None:
            self.parent_pca_ = persistence.sklearn_restore(req(meta, "parent_pca", "dict", where),
                                                           arrays, {"PCA": PCA}, f"{where}.parent_pca")
            self.parent_block_ = _Standardizer.from_state(parent, arrays, f"{where}.parent_block")
        junction = req(meta, "junction_block", "dict_or_none", where)
        self.junction_block_ = (None if junction is None else
                                _Standardizer.from_state(junction, arrays, f"{where}.junction_block"))
        chain = req(meta, "chain_block", "dict_or_none", where)
        self.chain_block_ = (None if chain is None else
                             _Standardizer.from_state(chain, arrays, f"{where}.chain_block"))
        rbf = req(meta, "rbf", "dict", where)
        self.rbf_ = (PartitionedRBF.from_state(rbf, arrays, f"{where}.rbf")
                     if rbf.get("kind") == "PartitionedRBF"
                     else persistence.rbf_restore(rbf, arrays, f"{where}.rbf"))
        self.s0_ = req(meta, "s0_", "float", where)
        self.epsilon_ = req(meta, "epsilon_", "float", where)
        self.n_train_ = req(meta, "n_train_", "int", where)
        self.n_outputs_ = req(meta, "n_outputs_", "int", where)
        self.n_components_ = int(self.pca_.n_components_)
        self.n_features_ = int(self.n_components_
                               + (0 if self.parent_block_ is None else self.parent_block_.size)
                               + (0 if self.junction_block_ is None else self.junction_block_.size)
                               + (0 if self.chain_block_ is None else self.chain_block_.size))
        return self

    def nbytes(self) -> int:
        """Bytes of the learned arrays.

        Returns
        -------
        int
            Total ``nbytes`` of what ``state`` saves.
        """
        return int(sum(a.nbytes for a in self.state("")[1].values()))


def segment_groups(n_segments: int, per_segment) -> list[list[int]]:
    """Which segments share a model, proximal first.

    Parameters
    ----------
    n_segments : int
        Segments per frame.
    per_segment : {False, True, "distal"}
        False: one model for all; True: one per segment; "distal": segment 1 alone
        (its parent is the fixed base) and segments 2..n together (each relative to its
        parent, the same function of the image).

    Returns
    -------
    list of list of int
        Segment indices (0-based) of each model.

    Examples
    --------
    >>> segment_groups(3, "distal"), segment_groups(3, True), segment_groups(1, "distal")
    ([[0], [1, 2]], [[0], [1], [2]], [[0]])
    """
    if per_segment is True:
        return [[k] for k in range(n_segments)]
    if per_segment == "distal" and n_segments > 1:
        return [[0], list(range(1, n_segments))]
    return [list(range(n_segments))]


class _Frames:
    """Validated cascade input: descriptors, targets and geometry by frame and segment."""

    def __init__(self, X, y, geometry, frame_shape, outputs_2d):
        self.X, self.y, self.geometry = X, y, geometry
        self.frame_shape, self.outputs_2d = frame_shape, outputs_2d

    @property
    def n_frames(self) -> int:
        return self.X.shape[0]

    @property
    def n_segments(self) -> int:
        return self.X.shape[1]

    def subset(self, rows) -> _Frames:
        return _Frames(self.X[rows], None if self.y is None else self.y[rows],
                       None if self.geometry is None else self.geometry[rows],
                       self.frame_shape, self.outputs_2d)


def _check_geometry(geometry, shape: tuple) -> np.ndarray | None:
    if geometry is None:
        return None
    g = as_float_array(geometry, "geometry", finite=False)
    expected = shape + (2, len(GEOMETRY_FIELDS))
    if g.shape != expected:
        raise ValueError(f"geometry must have shape {expected} (geometry.stereo_geometry per frame "
                         f"and segment: camera, [median x, y, mean x, y, extent]), got {g.shape}")
    return g


def _params_key(params: dict) -> tuple:
    return tuple(sorted(params.items()))


def _relative_angles(R_parent: np.ndarray, E: np.ndarray) -> np.ndarray:
    """ZYX Euler angles of ``R_parent^T R(E)`` (the segment relative to its parent)."""
    return kinematics.euler_zyx(np.swapaxes(R_parent, -1, -2) @ kinematics.rotation_from_euler_zyx(E))


class _CascadePlan:
    """Everything a cascade fit or prediction needs besides the models (resolved options)."""

    def __init__(self, groups, target: str, relative: bool, n_outputs: int, base):
        self.groups = groups
        self.group_of = {k: g for g, segs in enumerate(groups) for k in segs}
        self.target = target
        self.relative = relative
        self.n_outputs = n_outputs
        self.base = base

    @property
    def rotations(self) -> bool:
        """Whether segment rotations are composed (three ZYX Euler angles per segment)."""
        return self.n_outputs == 3

    def junction(self, frames: _Frames):
        if self.base is None or frames.geometry is None:
            return None
        return junction_features(frames.geometry, self.base)

    def training_rows(self, frames: _Frames, segs, R_true, J, use_parent: bool, chained: bool = False):
        """Descriptors, targets, parents, junction rows and parent descriptors of a group's
        segments (finite rows only)."""
        Hs, Es, Ps, Js, PHs = [], [], [], [], []
        chained = chained and use_parent and all(k > 0 for k in segs)
        for k in segs:
            ok = np.all(np.isfinite(frames.X[:, k]), axis=1) & np.all(np.isfinite(frames.y[:, k]), axis=1)
            if chained:
                ok &= np.all(np.isfinite(frames.X[:, k - 1]), axis=1)
            if self.rotations and k > 0 and (self.relative or use_parent):
                parent = R_true[:, k - 1]
                ok &= np.all(np.isfinite(parent), axis=(1, 2))
            elif self.rotations:
                parent = np.broadcast_to(np.eye(3), (frames.n_frames, 3, 3))
            if J is not None:
                ok &= np.all(np.isfinite(J[:, k]), axis=1)
            Hs.append(frames.X[ok, k])
            if self.rotations and self.relative and k > 0:
                Es.append(_relative_angles(parent[ok], frames.y[ok, k]))
            else:
                Es.append(frames.y[ok, k])
            if self.rotations:
                Ps.append(parent[ok])
            if J is not None:
                Js.append(J[ok, k])
            if chained:
                PHs.append(frames.X[ok, k - 1])
        cat = np.concatenate
        parents = cat(Ps) if (Ps and use_parent and any(k > 0 for k in segs)) else None
        return (cat(Hs), cat(Es), parents, (cat(Js) if J is not None else None),
                cat(PHs) if chained else None)


def _predict_cascade(models, fallbacks, plan: _CascadePlan, frames: _Frames, n_segments: int):
    """Angles ``(n_frames, n_segments, k)`` of the first ``n_segments`` segments, proximal first."""
    n = frames.n_frames
    out = np.full((n, n_segments, plan.n_outputs), np.nan)
    R = np.full((n, n_segments, 3, 3), np.nan) if plan.rotations else None
    J = plan.junction(frames)
    eye = np.broadcast_to(np.eye(3), (n, 3, 3))
    for k in range(n_segments):
        g = plan.group_of[k]
        model, fallback = models[g], fallbacks[g]
        seen = np.all(np.isfinite(frames.X[:, k]), axis=1)
        parent = eye if (k == 0 or not plan.rotations) else R[:, k - 1]
        needs_parent = plan.rotations and k > 0 and (plan.relative or model.uses_parent)
        ok = seen.copy()
        if needs_parent:
            ok &= np.all(np.isfinite(parent), axis=(1, 2))
        if model.uses_junction:
            ok &= np.all(np.isfinite(J[:, k]), axis=1)
        if model.uses_parent_descriptor:
            ok &= np.all(np.isfinite(frames.X[:, k - 1]), axis=1)
        context = (frames.X[ok, k], parent[ok] if model.uses_parent else None,
                   J[ok, k] if model.uses_junction else None,
                   frames.X[ok, k - 1] if model.uses_parent_descriptor else None)
        rest = seen & ~ok
        if not plan.rotations:  # any angles, one segment per frame: no composition
            if np.any(ok):
                out[ok, k] = model.predict(*context)
            if fallback is not None and np.any(rest):
                out[rest, k] = fallback.predict(frames.X[rest, k])
            continue
        if np.any(ok):
            S = model.predict_rotation(*context)
            R[ok, k] = parent[ok] @ S if (plan.relative and k > 0) else S
        if fallback is not None and np.any(rest):  # parent not seen: the segment's own view alone
            R[rest, k] = fallback.predict_rotation(frames.X[rest, k])
    if plan.rotations:  # every segment's Euler angles at once (one stereo frame is hot)
        good = np.all(np.isfinite(R), axis=(2, 3))
        if np.any(good):
            out[good] = kinematics.euler_zyx(R[good])
    return out


# ====================================================================== the paper's estimator

class ConfigurationEstimator(AngleRegressorMixin, RegressorMixin, TransformerMixin, BaseEstimator):
    """Stereo descriptors -> ZYX Euler angles: PCA eigen-features, then RBF inverse maps.

    A multi-output scikit-learn regressor (it passes ``check_estimator``), and a
    transformer whose ``transform`` gives the eigen-features. ``X`` is ``(n_frames, n_seg,
    d)`` descriptors by frame and segment or ``(n_samples, d)``; ``y`` the matching angles
    in radians: ZYX Euler angles ``(..., 3)`` of every segment's end disk in the base
    frame, or any ``(n_samples, k)`` / ``(n_samples,)`` angles.

    Two methods, one class:

    * ``cascade=True`` (the default, past the paper, issue 15): the segments are estimated
      in order, proximal first. Segment k's model regresses its rotation relative to its
      parent, ``S_k = R_{k-1}^T R_k`` (``relative=True``), from its own eigen-features plus
      context: the parent's estimated rotation fed forward (``parent_weight``) and the
      junction features of ``geometry.junction_features`` (``junction_weight``; only when
      ``geometry=`` is given, from the same edge pixels as the descriptors: no camera
      calibration); then ``R_k = R_{k-1} S_k``. Segment 1 (whose parent is the fixed base)
      has its own model and segments 2..n share one (``per_segment="distal"``: the same
      function of the image, with twice the samples). A segment whose parent is not
      visible is estimated from its own view alone (a fallback model). The PCA level and
      both weights are chosen by ``cv``-fold cross-validation over the training frames
      (``"cv"``, coordinate-wise over ``CASCADE_VARIANCES`` and ``CASCADE_WEIGHTS``,
      validation frames going through the whole cascade with estimated parents), and
      each RBF is partitioned (``cell_size``) so that the fit grows linearly with the
      number of frames. 2-D ``X`` is one segment per frame.
    * ``cascade=False`` (``ConfigurationEstimator.paper()``): the paper's method (Sec.
      IV-C, IV-D, V): every segment of every frame pooled as one sample (or one model per
      segment, ``per_segment=True``), absolute targets, no context.

    Parameters
    ----------
    n_components : "cv", float in (0, 1], int >= 1 or None, default "cv"
        PCA (eq. 11): a float keeps the fewest components explaining that fraction of the
        training variance (1.0 or None keep all); an int keeps that many; "cv" (cascade
        only) chooses among ``CASCADE_VARIANCES`` by cross-validation.
    kernel : str, default "cubic"
        RBF ``phi(r)`` (eq. 12), one of ``KERNELS`` (the paper: thin-plate spline).
    epsilon : float or None, default None
        RBF shape parameter. None: 1 for the scale-invariant kernels; for the others
        ``1 / (median distance from a training node to its nearest neighbour)``.
    smoothing : float >= 0, default 0.0
        RBF smoothing (0 interpolates the training samples exactly, as in eq. 13: a
        repeated (descriptor, angles) pair is one node, equal descriptors with different
        angles are an error).
    degree : int >= -1 or None, default 1
        Degree of the polynomial tail; 1 is eq. (13)'s ``C0 + C1 x``. None: SciPy's default.
    neighbors : int or None, default None
        SciPy's local RBF: only this many nearest training nodes per query (excludes
        ``cell_size``); None solves a dense system per model or cell.
    per_segment : {False, True, "distal"}, default "distal"
        Which segments share a model: False all (the paper's pooling), True none,
        "distal" all but segment 1 (cascade only).
    target : {"auto", "euler", "sincos", "rotation"}, default "auto"
        What the RBF regresses: the angles (paper), ``(cos, sin)`` of each angle, or the
        nine entries of R (projected back to the nearest rotation; needs ``k = 3``);
        "auto": the rotation for three angles, ``(cos, sin)`` otherwise.
    scaling : {"none", "standardize", "whiten"}, default "none"
        Feature scaling for the Euclidean RBF: none (paper: the PCA projection as is),
        ``StandardScaler`` on each descriptor bin before PCA, or ``PCA(whiten=True)``.
    cascade : bool, default True
        The cascade above, or the paper's independent samples.
    relative : bool, default True
        Cascade: regress ``R_{k-1}^T R_k`` and compose, or the absolute ``R_k``.
    parent_weight : "cv" or float >= 0, default "cv"
        Cascade: weight of the parent's rotation among the inputs, in units of the first
        eigen-feature's spread (0: not an input).
    junction_weight : "cv" or float >= 0, default "cv"
        Cascade: weight of the junction features (0, or no ``geometry=`` in ``fit``: not
        used).
    chained : int >= 0, default 0
        Cascade, the "chained descriptors" variant: also the first ``chained``
        eigen-features of the parent's descriptor among the inputs (weighted like the
        parent's rotation); 0: not used.
    cell_size : int >= 1 or None, default 500
        Cascade and paper: RBF cells of about this many training samples, each solved
        on its ``local_size`` nearest (``partitioned_rbf.PartitionedRBF``); None: one
        global system (memory ~ N^2, the paper's).
    local_size : int >= cell_size, default 1000
        Samples per local RBF system.
    cv : int >= 2, default 2
        Folds of the cross-validation of the ``"cv"`` parameters (``KFold`` over frames;
        with fewer than ``4 cv`` frames the middle of each grid is taken). Two folds
        keep the fit at 1741 frames within 10 s; three double the cost for the same
        choices on the standard benchmark.
    cv_frames : int >= 10 or None, default 3000
        Cross-validate on at most this many training frames (a random subset, seeded by
        ``random_state``), so that choosing the hyperparameters costs the same beyond it
        and the fit grows with the final models only; None: every training frame.
    random_state : int >= 0, default 0
        Seed of the folds and of the RBF partition.

    Attributes
    ----------
    n_features_in_ : int
        Descriptor length ``d``.
    n_outputs_ : int
        Angles per sample ``k``.
    outputs_2d_ : bool
        Whether ``y`` was 2-D in ``fit`` (``predict`` returns the same layout).
    n_components_ : int or numpy.ndarray
        Eigen-features kept ``b`` (an array, one per model, for several models).
    n_train_, n_skipped_ : int
        Samples used, and NaN rows skipped.
    groups_, models_, fallbacks_ : list
        Cascade: the segments of each model, the fitted ``SegmentModel`` of each, and the
        own-view fallback of each (None where not needed).
    base_ : numpy.ndarray, shape (2, 2), or None
        Cascade: the base's image position per camera, learned from ``geometry``.
    junction_used_ : bool
        Cascade: whether the models use the junction features (``predict`` then needs
        ``geometry=``).
    best_params_, cv_results_ : list of dict
        Cascade: the chosen ``n_components`` and weights of each model, and every
        candidate tried with its cross-validated median error [deg].
    scaler_, pca_, mean_, components_, explained_variance_ratio_, rbf_, epsilon_
        Paper method, pooled: the scaling, the eigen-space (eq. 11) and its aliases, the
        inverse map and its shape parameter.
    segments_, estimators_ : numpy.ndarray, list of ConfigurationEstimator
        Paper method, ``per_segment=True``: segment indices and one fitted pooled model
        each.

    Notes
    -----
    ``predict`` returns angles in ``(-pi, pi]``; ``score`` is the *negative* median
    absolute wrapped angle error in degrees, all outputs pooled (for Euler angles the
    paper's overall median rotational error; higher is better, as scikit-learn's model
    selection expects). A ``fit`` that fails leaves a fitted estimator as it was.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> E = rng.uniform(-0.5, 0.5, (60, 3, 3))            # 60 frames, 3 segments
    >>> H = np.tanh(E @ rng.normal(size=(3, 10)))          # (60, 3, 10) descriptors
    >>> est = ConfigurationEstimator().fit(H, E)           # the cascade, tuned by 3-fold CV
    >>> est.predict(H[:2]).shape, est.groups_, len(est.best_params_)
    ((2, 3, 3), [[0], [1, 2]], 2)
    >>> paper = ConfigurationEstimator.paper(n_components=5).fit(H, E)
    >>> paper.transform(H[:2]).shape, paper.n_train_
    ((2, 3, 5), 180)
    """

    takes_frames = True
    """Takes descriptors by frame and segment, ``(n_frames, n_seg, d)``, NaN rows allowed (the
    frame protocol: see ``as_frame_regressor``)."""

    def __init__(self, n_components="cv", kernel="cubic", epsilon=None, smoothing=0.0, degree=1,
                 neighbors=None, per_segment="distal", target="auto", scaling="none",
                 cascade=True, relative=True, parent_weight="cv", junction_weight="cv",
                 chained=0, cell_size=500, local_size=1000, cv=2, cv_frames=3000, random_state=0):
        self.n_components = n_components
        self.kernel = kernel
        self.epsilon = epsilon
        self.smoothing = smoothing
        self.degree = degree
        self.neighbors = neighbors
        self.per_segment = per_segment
        self.target = target
        self.scaling = scaling
        self.cascade = cascade
        self.relative = relative
        self.parent_weight = parent_weight
        self.junction_weight = junction_weight
        self.chained = chained
        self.cell_size = cell_size
        self.local_size = local_size
        self.cv = cv
        self.cv_frames = cv_frames
        self.random_state = random_state

    @classmethod
    def paper(cls, **overrides) -> ConfigurationEstimator:
        """The paper-faithful estimator (Sec. IV-C, IV-D, V), by name.

        Pooled segments, PCA keeping 85 % of the variance (the paper's best 80-85 %),
        a global thin-plate RBF with a linear tail (eq. 13), Euler-angle targets, no
        feature scaling, no cascade. The paper's figures use this preset whatever the
        default is.

        Parameters
        ----------
        **overrides
            Constructor arguments that replace the preset's (e.g. ``n_components=30``).

        Returns
        -------
        ConfigurationEstimator
            Unfitted.

        Raises
        ------
        TypeError
            An argument the constructor does not take.

        Examples
        --------
        >>> p = ConfigurationEstimator.paper().get_params()
        >>> p["n_components"], p["kernel"], p["cascade"], p["cell_size"]
        (0.85, 'thin_plate_spline', False, None)
        """
        params = {"n_components": 0.85, "kernel": "thin_plate_spline", "epsilon": None,
                  "smoothing": 0.0, "degree": 1, "neighbors": None, "per_segment": False,
                  "target": "euler", "scaling": "none", "cascade": False, "relative": False,
                  "parent_weight": 0.0, "junction_weight": 0.0, "chained": 0, "cell_size": None,
                  "local_size": 1000, "cv": 2, "cv_frames": 3000, "random_state": 0}
        unknown = set(overrides) - set(params)
        if unknown:
            raise TypeError(f"unknown ConfigurationEstimator parameters {sorted(unknown)} "
                            f"(accepted: {sorted(params)})")
        return cls(**{**params, **overrides})

    # ------------------------------------------------------------------ validation
    def _validate_params(self):
        for name in ("cascade", "relative"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise TypeError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if self.cascade:
            self._cascade_options()
        else:
            if isinstance(self.n_components, str) and self.n_components == "cv":
                raise ValueError("n_components='cv' is for the cascade (cascade=True); give the "
                                 "paper's method a variance fraction or a component count")
            check_n_components(self.n_components)
            for name in ("parent_weight", "junction_weight"):
                if self._weight_value(name) not in (0.0,):
                    raise ValueError(f"{name} is a cascade option: it must be 0 with cascade=False, "
                                     f"got {getattr(self, name)!r}")
            if self.relative:
                raise ValueError("relative=True is a cascade option (cascade=True)")
        check_rbf_params(self.kernel, self.epsilon, self.smoothing, self.degree, self.neighbors)
        check_partition(self.cell_size, self.local_size, self.neighbors)
        if not (isinstance(self.per_segment, (bool, np.bool_))
                or (isinstance(self.per_segment, str) and self.per_segment == "distal")):
            raise TypeError(f"per_segment must be True, False or 'distal', got {self.per_segment!r}")
        if self.per_segment == "distal" and not self.cascade:
            raise ValueError("per_segment='distal' is a cascade option (cascade=True); the paper's "
                             "method pools all segments (False) or fits one model each (True)")
        if not isinstance(self.target, str) or self.target not in TARGETS + ("auto",):
            raise ValueError(f"target must be one of {TARGETS + ('auto',)}, got {self.target!r}")
        if not isinstance(self.scaling, str) or self.scaling not in SCALINGS:
            raise ValueError(f"scaling must be one of {SCALINGS}, got {self.scaling!r}")
        check_positive_int(self.cv, "cv", minimum=2)
        if self.cv_frames is not None:
            check_positive_int(self.cv_frames, "cv_frames", minimum=10)
        check_positive_int(self.chained, "chained", minimum=0)
        if self.chained and not self.cascade:
            raise ValueError("chained is a cascade option (cascade=True)")
        if (isinstance(self.random_state, bool) or not isinstance(self.random_state, (int, np.integer))
                or self.random_state < 0):
            raise ValueError(f"random_state must be an integer >= 0, got {self.random_state!r}")

    def _fit_input(self, X, y, segments):
        """Validate ``fit``'s input (``self`` is untouched until the fit is committed)."""
        if _ndim(X) == 3:
            X, y, segments, _ = _pool_frames(X, y, segments, self)
        X, y, fitted = self._fit_arrays(X, y)
        if segments is not None:
            segments = _check_segments(segments, X.shape[0])
        if resolve_target(self.target, y.shape[1]) == "rotation" and y.shape[1] != 3:
            raise ValueError(f"target='rotation' needs y with 3 columns (ZYX Euler angles "
                             f"[alpha, beta, gamma] in rad), got {y.shape[1]}")
        fitted["n_outputs_"] = int(y.shape[1])
        return X, y, segments, fitted

    def _predict_input(self, X, segments):
        check_is_fitted(self)
        if _ndim(X) == 3:
            X, _, segments, frame_shape = _pool_frames(X, None, segments, self)
            X = validate_data(self, X, reset=False, skip_check_array=True)
        else:
            frame_shape = None
            X = validate_data(self, X, reset=False, dtype=np.float64, ensure_all_finite="allow-nan")
        if segments is not None:
            segments = _check_segments(segments, X.shape[0])
        return X, segments, frame_shape

    # ------------------------------------------------------------------ fitting
    def fit(self, X, y, segments=None, geometry=None):
        """Learn the eigen-spaces and RBF inverse maps from descriptors ``X`` and angles ``y``.

        Parameters
        ----------
        X : array_like, shape (n_samples, d) or (n_frames, n_seg, d)
            Descriptors; rows with NaN (segments not visible) are skipped.
        y : array_like, shape (n_samples, k), (n_samples,) or (n_frames, n_seg, k)
            Angles [rad] (ZYX Euler angles: ``k = 3``); may be NaN where ``X`` is.
        segments : array_like of int, shape (n_samples,), optional
            Segment index per row, for the paper's ``per_segment=True`` with 2-D ``X``.
        geometry : array_like, shape (n_frames, n_seg, 2, 5) or (n_samples, 2, 5), optional
            ``geometry.stereo_geometry`` of every frame (cascade: the junction features;
            the paper's method does not use it).

        Returns
        -------
        ConfigurationEstimator
            ``self``, fitted. If ``fit`` raises, the estimator keeps its previous fit.

        Raises
        ------
        ValueError
            Bad parameters or shapes, ``y`` None, complex or infinite input, NaN in ``y``
            where ``X`` is finite, too few samples, equal training descriptors with
            different angles and ``smoothing=0``, constant descriptors.
        TypeError
            Bad parameter types.

        Examples
        --------
        >>> ConfigurationEstimator().fit(np.zeros((5, 2)), None)
        Traceback (most recent call last):
        ...
        ValueError: This ConfigurationEstimator estimator requires y to be passed, but the target y is None.
        """
        self._validate_params()
        if self.cascade:
            if segments is not None:
                raise ValueError("segments= is for the paper's method (cascade=False); the cascade "
                                 "takes X by frame and segment, (n_frames, n_seg, d)")
            self._commit(self._fit_cascade(X, y, geometry))
            return self
        X, y, segments, fitted = self._fit_input(X, y, segments)
        if self.per_segment:
            if segments is None:
                raise ValueError("per_segment=True needs X of shape (n_frames, n_seg, d) or "
                                 "segments= (one segment index per row)")
            segs = np.unique(segments)
            subs = []
            for k in segs:
                sub = clone(self).set_params(per_segment=False)
                try:
                    sub.fit(X[segments == k], y[segments == k])
                except ValueError as exc:
                    raise ValueError(f"segment index {k}: {exc}") from exc
                subs.append(sub)
            fitted.update(segments_=segs, estimators_=subs,
                          n_components_=np.array([e.n_components_ for e in subs]),
                          n_train_=int(sum(e.n_train_ for e in subs)),
                          n_skipped_=int(sum(e.n_skipped_ for e in subs)))
        else:
            fitted.update(self._fit_pooled(X, y))
        self._commit(fitted)
        return self

    def _fit_pooled(self, X: np.ndarray, y: np.ndarray) -> dict:
        ok = np.all(np.isfinite(X), axis=1)
        Xk, yk = X[ok], y[ok]
        n, d = Xk.shape
        n_comp = check_n_components(self.n_components)
        if n >= 2 and np.all(Xk == Xk[0]):
            raise ValueError(f"X is constant: all {n} training descriptors are identical, so "
                             "they carry no information about the angles")
        if self.smoothing == 0:  # a repeated (descriptor, angles) pair is one RBF node
            keep = _distinct_samples(Xk, yk, np.flatnonzero(ok))
            Xk, yk = Xk[keep], yk[keep]
        m = Xk.shape[0]
        need = max(3, (n_comp if isinstance(n_comp, int) else 1) + 2)
        if m < need:
            distinct = f", {m} distinct" if m < n else ""
            raise ValueError(f"fit needs at least {need} samples with finite descriptors, got "
                             f"n_samples={n}{distinct} (of {X.shape[0]} rows)")
        if isinstance(n_comp, int) and n_comp > min(m, d):
            raise ValueError(f"n_components={n_comp} must be <= min(n_samples, n_features) = "
                             f"{min(m, d)}")
        scaler = StandardScaler().fit(Xk) if self.scaling == "standardize" else None
        Z = Xk if scaler is None else scaler.transform(Xk)
        pca = make_pca(n_comp, whiten=self.scaling == "whiten").fit(Z)
        rbf, eps = fit_rbf(pca.transform(Z), _encode_targets(yk, resolve_target(self.target, y.shape[1])),
                           **self._rbf_options())
        return {"scaler_": scaler, "pca_": pca, **self._pca_aliases(pca), "rbf_": rbf,
                "epsilon_": eps, "n_train_": int(n), "n_skipped_": int(X.shape[0] - n)}

    @staticmethod
    def _pca_aliases(pca: PCA) -> dict:
        return {"mean_": pca.mean_, "components_": pca.components_,
                "explained_variance_ratio_": pca.explained_variance_ratio_,
                "n_components_": int(pca.n_components_)}

    # ------------------------------------------------------------------ the cascade
    def _weight_value(self, name: str):
        value = getattr(self, name)
        if isinstance(value, str) and value == "cv":
            return "cv"
        if (isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating))
                or not np.isfinite(value) or value < 0):
            raise ValueError(f"{name} must be 'cv' or a float >= 0, got {value!r}")
        return float(value)

    def _cascade_input(self, X, y, geometry, *, fit: bool):
        """Validated frames: 3-D ``X`` is by frame and segment, 2-D ``X`` one segment per frame."""
        if _ndim(X) == 3:
            Xp, yp, _, frame_shape = _pool_frames(X, y, None, self)
        else:
            Xp, yp, frame_shape = X, y, None
        if fit:
            Xp, yp, fitted = self._fit_arrays(Xp, yp)
        else:
            check_is_fitted(self)
            Xp = (validate_data(self, Xp, reset=False, skip_check_array=True) if frame_shape
                  else validate_data(self, Xp, reset=False, dtype=np.float64,
                                     ensure_all_finite="allow-nan"))
            fitted = None
        n_frames, n_seg = frame_shape if frame_shape else (Xp.shape[0], 1)
        Xf = Xp.reshape(n_frames, n_seg, -1)
        yf = None if yp is None else yp.reshape(n_frames, n_seg, -1)
        g = _check_geometry(geometry, (n_frames, n_seg))
        return _Frames(Xf, yf, g, frame_shape, None), fitted

    def _cascade_options(self):
        """Resolved, checked options of the cascade (the ``"cv"`` ones stay ``"cv"``)."""
        n_comp = self.n_components
        if not (isinstance(n_comp, str) and n_comp == "cv"):
            n_comp = check_n_components(n_comp)
        return {"n_components": n_comp, "parent_weight": self._weight_value("parent_weight"),
                "junction_weight": self._weight_value("junction_weight")}

    def _rbf_options(self) -> dict:
        return {"kernel": self.kernel, "epsilon": self.epsilon, "smoothing": self.smoothing,
                "degree": self.degree, "neighbors": self.neighbors, "cell_size": self.cell_size,
                "local_size": self.local_size, "random_state": self.random_state}

    def _group_model(self, params: dict, target: str) -> SegmentModel:
        return SegmentModel(params["n_components"], self.scaling, params["parent_weight"],
                            params["junction_weight"], target, self._rbf_options(), self.chained)

    def _fit_group(self, frames, segs, params, plan, R_true, J) -> SegmentModel:
        use_parent = plan.rotations and params["parent_weight"] > 0
        H, E, parents, junction, parent_H = plan.training_rows(frames, segs, R_true, J, use_parent,
                                                               self.chained > 0)
        model = self._group_model(params, plan.target)
        try:
            return model.fit(H, E, parents, junction if params["junction_weight"] > 0 else None,
                             parent_H)
        except ValueError as exc:
            names = ", ".join(str(k + 1) for k in segs)
            raise ValueError(f"segment(s) {names}: {exc}") from exc

    def _fit_fallback(self, frames, segs, params, plan) -> SegmentModel | None:
        """An absolute model on the segments' own eigen-features, for frames without the parent."""
        if not plan.rotations or segs == [0] or not (plan.relative or params["parent_weight"] > 0):
            return None
        own = {**params, "parent_weight": 0.0, "junction_weight": 0.0}
        absolute = _CascadePlan(plan.groups, plan.target, False, plan.n_outputs, None)
        H, E, _, _, _ = absolute.training_rows(frames, segs, None, None, False)
        return self._group_model(own, plan.target).fit(H, E)

    @staticmethod
    def _learn_base(frames: _Frames):
        """The base's image position per camera: the mean edge median of segment 1 in training."""
        if frames.geometry is None:
            return None
        med = frames.geometry[:, 0, :, :2]
        ok = np.all(np.isfinite(med), axis=(1, 2))
        return med[ok].mean(axis=0) if np.any(ok) else None

    @staticmethod
    def _candidates(names: tuple, start: dict) -> list[dict]:
        """The other grid values of one coordinate (``names`` set together) around ``start``."""
        grid = CASCADE_VARIANCES if names == ("n_components",) else CASCADE_WEIGHTS
        return [{**start, **dict.fromkeys(names, v)} for v in grid if v != start[names[0]]]

    def _select_group(self, frames, g, plan, options, folds):
        """Cross-validated parameters of group ``g``: coordinate-wise over the ``"cv"`` ones.

        The coordinates are the PCA level, then the context weights (both weights together
        when both are ``"cv"``: one shared scale of the context); each starts in the middle
        of its grid and moves to the grid value with the lowest mean validation error.
        """
        start = {k: (v if v != "cv" else (CASCADE_VARIANCES[1] if k == "n_components"
                                          else CASCADE_WEIGHTS[1]))
                 for k, v in options.items()}
        segs = plan.groups[g]
        free = [k for k in ("junction_weight", "parent_weight") if options[k] == "cv"]
        if plan.base is None:
            free = [k for k in free if k != "junction_weight"]
        if segs == [0] or plan.n_outputs != 3:
            free = [k for k in free if k != "parent_weight"]
        coords = ([("n_components",)] if options["n_components"] == "cv" else []) + \
            ([tuple(free)] if free else [])
        log = {"params": [], "score": [], "fold_models": {}}
        if not coords or folds is None:
            return start, log
        searched = [name for c in coords for name in c]

        def score(params):
            errs, fitted = [], []
            for fold in folds:
                try:
                    model = self._fit_group(fold["train"], segs, params, fold["plan"], fold["R"], fold["J"])
                except ValueError:  # e.g. too few frames in a fold for this many components
                    errs.append(np.inf)
                    break
                fitted.append(model)
                models = fold["models"] + [model]
                P = _predict_cascade(models, [None] * len(models), fold["plan"], fold["val"],
                                     max(segs) + 1)
                errs.append(median_angle_error_deg(P[:, segs], fold["val"].y[:, segs]))
            value = float(np.mean(errs)) if np.all(np.isfinite(errs)) else np.inf
            log["params"].append({k: params[k] for k in searched})
            log["score"].append(value)
            if np.isfinite(value):
                log["fold_models"][_params_key(params)] = fitted
            return value

        best, best_score = start, score(start)
        for names in coords:
            for cand in self._candidates(names, best):
                value = score(cand)
                if value < best_score:
                    best, best_score = cand, value
        return best, log

    def _fit_cascade(self, X, y, geometry) -> dict:
        options = self._cascade_options()
        frames, fitted = self._cascade_input(X, y, geometry, fit=True)
        k_out = frames.y.shape[2]
        target = resolve_target(self.target, k_out)
        if target == "rotation" and k_out != 3:
            raise ValueError(f"target='rotation' needs y with 3 columns (ZYX Euler angles "
                             f"[alpha, beta, gamma] in rad), got {k_out}")
        uses_chain = bool(self.relative) or options["parent_weight"] != 0
        if frames.n_segments > 1 and uses_chain and k_out != 3:
            raise ValueError("the cascade composes segment rotations: y must hold the 3 ZYX Euler "
                             f"angles of every segment, got {k_out} angles (set relative=False and "
                             "parent_weight=0 for other angles)")
        wants_junction = options["junction_weight"] != 0
        base = self._learn_base(frames) if wants_junction else None
        plan = _CascadePlan(segment_groups(frames.n_segments, self.per_segment), target,
                            bool(self.relative), k_out, base)
        R_true = angles_to_rotations(frames.y) if plan.rotations else None
        J = plan.junction(frames)
        folds = self._cv_folds(frames, options, target, wants_junction)
        chosen, models, fallbacks, logs = [], [], [], []
        for g, segs in enumerate(plan.groups):
            params, log = self._select_group(frames, g, plan, options, folds)
            chosen.append(params)
            logs.append(log)
            models.append(self._fit_group(frames, segs, params, plan, R_true, J))
            fallbacks.append(self._fit_fallback(frames, segs, params, plan))
            fold_models = log.pop("fold_models", {}).get(_params_key(params))
            if folds is not None and g + 1 < len(plan.groups):
                try:  # the chosen model of this group, in every fold, feeds the next group's folds
                    fold_models = fold_models or [self._fit_group(f["train"], segs, params, f["plan"],
                                                                  f["R"], f["J"]) for f in folds]
                except ValueError:  # a fold too small for the chosen model: no CV further on
                    folds = None
                else:
                    for fold, model in zip(folds, fold_models, strict=True):
                        fold["models"].append(model)
        n_train = sum(m.n_train_ for m in models)
        n_rows = int(np.sum(np.all(np.isfinite(frames.X), axis=2)))
        fitted.update(n_outputs_=int(k_out), groups_=[list(s) for s in plan.groups], models_=models,
                      fallbacks_=fallbacks, base_=base, junction_used_=any(m.uses_junction for m in models),
                      target_=target, n_segments_=int(frames.n_segments),
                      n_components_=np.array([m.n_components_ for m in models]),
                      best_params_=chosen, cv_results_=logs, n_train_=int(n_train),
                      n_skipped_=int(frames.n_frames * frames.n_segments - n_rows))
        return fitted

    def _cv_folds(self, frames, options, target, wants_junction):
        """Per fold: training and validation frames, their plan and truth (None: no CV needed)."""
        if not any(v == "cv" for v in options.values()):
            return None
        n_splits = check_positive_int(self.cv, "cv", minimum=2)
        if frames.n_frames < n_splits * _CV_MIN_FRAMES:
            return None
        rows = np.arange(frames.n_frames)
        if self.cv_frames is not None and frames.n_frames > self.cv_frames:
            rows = np.sort(np.random.default_rng(self.random_state).choice(rows, self.cv_frames, replace=False))
        folds = []
        splitter = KFold(n_splits=n_splits, shuffle=True, random_state=self.random_state)
        for train, val in splitter.split(rows):
            train, val = rows[train], rows[val]
            tr, va = frames.subset(train), frames.subset(val)
            base = self._learn_base(tr) if wants_junction else None
            plan = _CascadePlan(segment_groups(frames.n_segments, self.per_segment), target,
                                bool(self.relative), frames.y.shape[2], base)
            folds.append({"train": tr, "val": va, "plan": plan, "models": [],
                          "R": angles_to_rotations(tr.y) if plan.rotations else None,
                          "J": plan.junction(tr)})
        return folds

    def _cascade_plan_fitted(self) -> _CascadePlan:
        return _CascadePlan(self.groups_, self.target_, bool(self.relative), self.n_outputs_, self.base_)

    def _cascade_predict(self, X, geometry):
        frames, _ = self._cascade_input(X, None, geometry, fit=False)
        if frames.n_segments != self.n_segments_:
            raise ValueError(f"X has {frames.n_segments} segments per frame, the estimator was "
                             f"fitted on {self.n_segments_}")
        if self.junction_used_ and frames.geometry is None:
            raise ValueError("this estimator was fitted with geometry= (junction features): give "
                             "geometry= for these frames too (geometry.stereo_geometry of each)")
        out = _predict_cascade(self.models_, self.fallbacks_, self._cascade_plan_fitted(), frames,
                               frames.n_segments)
        if frames.frame_shape is None:
            out = out[:, 0]
            return out if self.outputs_2d_ else out[:, 0]
        return out if self.outputs_2d_ else out[..., 0]

    def _cascade_probe(self) -> tuple[np.ndarray, np.ndarray | None]:
        """Fixed frames near the training data (descriptors and geometry), for checking a load."""
        rng = np.random.default_rng(0)
        X = np.empty((_PROBE_ROWS, self.n_segments_, self.n_features_in_))
        for k in range(self.n_segments_):
            model = self.models_[self._cascade_plan_fitted().group_of[k]]
            sd = np.sqrt(model.pca_.explained_variance_)
            Z = model.pca_.inverse_transform(rng.standard_normal((_PROBE_ROWS, sd.size)) * sd)
            X[:, k] = Z if model.scaler_ is None else model.scaler_.inverse_transform(Z)
        G = None
        if self.junction_used_:
            G = np.empty((_PROBE_ROWS, self.n_segments_, 2, len(GEOMETRY_FIELDS)))
            steps = rng.normal(0.0, 20.0, (_PROBE_ROWS, self.n_segments_, 2, 2))
            G[..., :2] = self.base_ + np.cumsum(steps, axis=1)
            G[..., 2:4] = G[..., :2] + rng.normal(0.0, 2.0, G[..., :2].shape)
            G[..., 4] = 20.0
        return X, G

    def _cascade_state(self) -> tuple[dict, dict]:
        arrays, metas, fallbacks = {}, [], []
        for g, (model, fallback) in enumerate(zip(self.models_, self.fallbacks_, strict=True)):
            meta, a = model.state(f"g{g}/")
            arrays.update(a)
            metas.append(meta)
            if fallback is None:
                fallbacks.append(None)
            else:
                meta, a = fallback.state(f"fallback{g}/")
                arrays.update(a)
                fallbacks.append(meta)
        X, G = self._cascade_probe()
        arrays["probe.X"] = X
        if G is not None:
            arrays["probe.geometry"] = G
        arrays["probe.Y"] = self._cascade_predict(X, G)
        if self.base_ is not None:
            arrays["base_"] = self.base_
        logs = [{"params": log["params"],
                 "score": [v if np.isfinite(v) else None for v in log["score"]]}
                for log in self.cv_results_]
        fitted = {"n_features_in_": self.n_features_in_, "n_outputs_": self.n_outputs_,
                  "outputs_2d_": self.outputs_2d_, "n_train_": self.n_train_,
                  "n_skipped_": self.n_skipped_, "groups_": self.groups_, "target_": self.target_,
                  "n_segments_": self.n_segments_, "junction_used_": self.junction_used_,
                  "best_params_": self.best_params_, "cv_results_": logs, "models": metas,
                  "fallbacks": fallbacks}
        if hasattr(self, "feature_names_in_"):
            arrays["feature_names_in_"] = np.asarray(self.feature_names_in_, dtype=str)
        return {"params": self.get_params(), "fitted": fitted}, arrays

    def _cascade_restore(self, fitted: dict, meta: dict, arrays, where: str) -> ConfigurationEstimator:
        req = persistence.require
        groups = req(meta, "groups_", "list", where)
        metas = req(meta, "models", "list", where)
        fallback_metas = req(meta, "fallbacks", "list", where)
        if not (len(groups) == len(metas) == len(fallback_metas) >= 1):
            raise ValueError(f"{where}: 'groups_', 'models' and 'fallbacks' must have one entry per model")
        n_seg = req(meta, "n_segments_", "int", where)
        if sorted(k for g in groups for k in g) != list(range(n_seg)):
            raise ValueError(f"{where}: 'groups_' must hold every segment 0..{n_seg - 1} once")
        models = [SegmentModel.from_state(m, arrays, f"{where}.models[{g}]") for g, m in enumerate(metas)]
        fallbacks = [None if m is None else SegmentModel.from_state(m, arrays, f"{where}.fallbacks[{g}]")
                     for g, m in enumerate(fallback_metas)]
        logs = [{"params": log["params"], "score": [np.inf if v is None else float(v) for v in log["score"]]}
                for log in req(meta, "cv_results_", "list", where)]
        fitted.update(groups_=[list(g) for g in groups], models_=models, fallbacks_=fallbacks,
                      base_=arrays.get("base_"), junction_used_=req(meta, "junction_used_", "bool", where),
                      target_=req(meta, "target_", "str", where), n_segments_=n_seg,
                      n_components_=np.array([m.n_components_ for m in models]),
                      best_params_=req(meta, "best_params_", "list", where), cv_results_=logs)
        if fitted["junction_used_"] and fitted["base_"] is None:
            raise ValueError(f"{where}: a cascade that uses junction features needs the array 'base_'")
        self._commit(fitted)
        probe = persistence.require_array(arrays, "probe.X", where, ndim=3)
        expected = persistence.require_array(arrays, "probe.Y", where)
        try:
            actual = self._cascade_predict(probe, arrays.get("probe.geometry"))
        except Exception as exc:  # a state that does not even evaluate is "not restored"
            raise ValueError(f"{where}: the restored model cannot predict ({type(exc).__name__}: "
                             f"{exc}); the saved model cannot be restored with this software, or "
                             "its manifest was edited") from None
        persistence.check_restored(actual, expected, where)
        return self

    # ------------------------------------------------------------------ inference
    def _eigen(self, X: np.ndarray) -> np.ndarray:
        """Eigen-features of finite rows (eq. 11) after the chosen scaling."""
        return self.pca_.transform(X if self.scaler_ is None else self.scaler_.transform(X))

    def _decision(self, X: np.ndarray) -> np.ndarray:
        """The RBF's raw outputs (encoded targets) for finite rows."""
        return self.rbf_(self._eigen(X))

    def _shape_output(self, out: np.ndarray, frame_shape) -> np.ndarray:
        if not self.outputs_2d_:
            out = out[:, 0]
        return out if frame_shape is None else out.reshape(frame_shape + out.shape[1:])

    def transform(self, X, segments=None):
        """Eigen-features of ``X`` (eq. 11); NaN rows stay NaN. Pooled models only.

        Parameters
        ----------
        X : array_like, shape (n_samples, d) or (n_frames, n_seg, d)
            Descriptors, one row per segment sample or per frame and segment; rows with
            a NaN (segment not visible) give NaN eigen-features.
        segments : None
            Accepted for symmetry with ``predict``; not used.

        Returns
        -------
        numpy.ndarray, shape (n_samples, b) or (n_frames, n_seg, b)
            The ``b = n_components_`` eigen-features of each row, shaped like ``X``
            except for the last axis.

        Raises
        ------
        ValueError
            ``per_segment=True`` (each segment has its own eigen-space: use
            ``estimators_[k]``), or a feature count other than ``n_features_in_``.
        sklearn.exceptions.NotFittedError
            Before ``fit``.

        Examples
        --------
        >>> rng = np.random.default_rng(0)
        >>> est = ConfigurationEstimator(n_components=2).fit(rng.normal(size=(20, 4)),
        ...                                                  rng.normal(size=(20, 3)))
        >>> est.transform(np.full((1, 4), np.nan)).tolist()
        [[nan, nan]]
        """
        if self.cascade:
            check_is_fitted(self)
            if len(self.models_) != 1:
                raise ValueError("transform needs a single eigen-space: this cascade has one per "
                                 "model (use models_[g].features)")
            frames, _ = self._cascade_input(X, None, None, fit=False)
            Xr = frames.X.reshape(-1, frames.X.shape[2])
            out = np.full((Xr.shape[0], self.models_[0].n_components_), np.nan)
            ok = np.all(np.isfinite(Xr), axis=1)
            if np.any(ok):
                out[ok] = self.models_[0]._eigen(Xr[ok])
            return out if frames.frame_shape is None else out.reshape(frames.frame_shape + (-1,))
        if self.per_segment:
            raise ValueError("transform is defined for per_segment=False only (each "
                             "per-segment model has its own eigen-space; use estimators_[k])")
        X, _, frame_shape = self._predict_input(X, segments)
        out = np.full((X.shape[0], self.n_components_), np.nan)
        ok = np.all(np.isfinite(X), axis=1)
        if np.any(ok):
            out[ok] = self._eigen(X[ok])
        return out if frame_shape is None else out.reshape(frame_shape + (-1,))

    def predict(self, X, segments=None, geometry=None):
        """Angles (rad, in ``(-pi, pi]``) for descriptors ``X``; NaN rows give NaN rows.

        Parameters
        ----------
        X : array_like, shape (n_samples, d) or (n_frames, n_seg, d)
            Descriptors, one row per segment sample or per frame and segment; rows with
            a NaN (segment not visible) give NaN angles.
        segments : array_like of int, shape (n_samples,), optional
            Segment index per row, for the paper's ``per_segment=True`` with 2-D ``X``.
        geometry : array_like, optional
            ``geometry.stereo_geometry`` of the frames, shaped as in ``fit``; needed when
            the fitted cascade uses the junction features (``junction_used_``).

        Returns
        -------
        numpy.ndarray
            ``(n_samples, k)`` or ``(n_frames, n_seg, k)`` (without the last axis if
            ``y`` was 1-D in ``fit``). Cascade: a segment is NaN when it is not visible.

        Raises
        ------
        ValueError
            A feature count other than ``n_features_in_``, infinite or complex input,
            segments missing or not seen in ``fit``.
        sklearn.exceptions.NotFittedError
            Before ``fit``.

        Examples
        --------
        >>> rng = np.random.default_rng(0)
        >>> est = ConfigurationEstimator(n_components=3).fit(rng.normal(size=(30, 4)),
        ...                                                  rng.uniform(-1, 1, (30, 3)))
        >>> est.predict(rng.normal(size=(2, 4))).shape
        (2, 3)
        """
        if self.cascade:
            if segments is not None:
                raise ValueError("segments= is for the paper's method (cascade=False); the cascade "
                                 "takes X by frame and segment, (n_frames, n_seg, d)")
            return self._cascade_predict(X, geometry)
        X, segments, frame_shape = self._predict_input(X, segments)
        out = np.full((X.shape[0], self.n_outputs_), np.nan)
        if self.per_segment:
            if segments is None:
                raise ValueError("per_segment=True needs X of shape (n_frames, n_seg, d) or "
                                 "segments= (one segment index per row)")
            unknown = np.setdiff1d(np.unique(segments), self.segments_)
            if unknown.size:
                raise ValueError(f"segments {unknown.tolist()} were not seen in fit "
                                 f"(fitted: {self.segments_.tolist()})")
            for k, est in zip(self.segments_, self.estimators_, strict=True):
                rows = segments == k
                if np.any(rows):
                    out[rows] = est.predict(X[rows])
        else:
            ok = np.all(np.isfinite(X), axis=1)
            if np.any(ok):
                out[ok] = _decode_targets(self._decision(X[ok]),
                                          resolve_target(self.target, self.n_outputs_))
        return self._shape_output(out, frame_shape)

    def score(self, X, y, segments=None, geometry=None):
        """Negative median absolute angle error in degrees, all outputs pooled.

        For ZYX Euler angles this is minus the paper's overall median rotational
        error (``metrics.median_rotational_error_deg``); higher is better.

        Parameters
        ----------
        X : array_like, shape (n_samples, d) or (n_frames, n_seg, d)
            Descriptors, as for ``predict``.
        y : array_like
            True angles [rad], shaped like ``predict(X)``.
        segments : array_like of int, optional
            As in ``predict``.
        geometry : array_like, optional
            As in ``predict``.

        Returns
        -------
        float
            Degrees, <= 0; NaN if nothing was estimated.

        Raises
        ------
        ValueError
            ``y`` not shaped like the predictions, or ``predict``'s errors.

        Examples
        --------
        >>> rng = np.random.default_rng(0)
        >>> X, y = rng.normal(size=(30, 4)), rng.uniform(-1, 1, (30, 3))
        >>> est = ConfigurationEstimator(n_components=3).fit(X, y)
        >>> abs(est.score(X, y)) < 1e-6   # exact at the training samples
        True
        """
        return self._angle_score(self.predict(X, segments, geometry), y)

    # ------------------------------------------------------------------ persistence
    def _probe_inputs(self) -> np.ndarray:
        """Fixed descriptors near the training data, for checking a loaded model."""
        sd = np.sqrt(self.pca_.explained_variance_)
        L = np.random.default_rng(0).standard_normal((_PROBE_ROWS, sd.size)) * sd
        Z = self.pca_.inverse_transform(L)
        return Z if self.scaler_ is None else self.scaler_.inverse_transform(Z)

    def _model_state(self, prefix: str) -> tuple[dict, dict]:
        """JSON-able metadata and arrays of a pooled model (``prefix`` names its arrays)."""
        pca_meta, arrays = persistence.sklearn_state(self.pca_, f"{prefix}pca.")
        rbf_meta, rbf_arrays = (self.rbf_.state(f"{prefix}rbf.") if isinstance(self.rbf_, PartitionedRBF)
                                else persistence.rbf_state(self.rbf_, f"{prefix}rbf."))
        arrays.update(rbf_arrays)
        scaler_meta = None
        if self.scaler_ is not None:
            scaler_meta, scaler_arrays = persistence.sklearn_state(self.scaler_, f"{prefix}scaler.")
            arrays.update(scaler_arrays)
        meta = {"epsilon_": self.epsilon_, "n_train_": self.n_train_, "n_skipped_": self.n_skipped_,
                "n_features_in_": self.n_features_in_, "n_outputs_": self.n_outputs_,
                "outputs_2d_": self.outputs_2d_, "pca": pca_meta, "scaler": scaler_meta,
                "rbf": rbf_meta}
        return meta, arrays

    def _restore_model(self, meta, arrays, prefix: str, where: str) -> dict:
        """The fitted attributes of a pooled model from ``_model_state`` output, checked."""
        req = persistence.require
        fitted = {"epsilon_": req(meta, "epsilon_", "float", where),
                  "n_train_": req(meta, "n_train_", "int", where),
                  "n_skipped_": req(meta, "n_skipped_", "int", where),
                  "n_features_in_": req(meta, "n_features_in_", "int", where),
                  "n_outputs_": req(meta, "n_outputs_", "int", where),
                  "outputs_2d_": req(meta, "outputs_2d_", "bool", where)}
        pca = persistence.sklearn_restore(req(meta, "pca", "dict", where), arrays, {"PCA": PCA},
                                          f"{where}.pca")
        if pca.whiten != (self.scaling == "whiten"):
            raise ValueError(f"{where}.pca: whiten={pca.whiten} contradicts scaling={self.scaling!r}")
        scaler = None
        if self.scaling == "standardize":
            scaler = persistence.sklearn_restore(req(meta, "scaler", "dict", where), arrays,
                                                 {"StandardScaler": StandardScaler}, f"{where}.scaler")
        elif req(meta, "scaler", "dict_or_none", where) is not None:
            raise ValueError(f"{where}: a saved scaler contradicts scaling={self.scaling!r}")
        rbf_meta = req(meta, "rbf", "dict", where)
        rbf = (PartitionedRBF.from_state(rbf_meta, arrays, f"{where}.rbf")
               if rbf_meta.get("kind") == "PartitionedRBF"
               else persistence.rbf_restore(rbf_meta, arrays, f"{where}.rbf"))
        fitted.update(scaler_=scaler, pca_=pca, rbf_=rbf)
        try:
            fitted.update(self._pca_aliases(pca))
        except (AttributeError, TypeError) as exc:
            raise ValueError(f"{where}.pca: incomplete PCA state ({exc})") from None
        return fitted

    def nbytes(self) -> int:
        """Bytes of the learned arrays (scaling, PCA, RBF nodes, values and coefficients).

        What ``save`` writes besides a few probe rows: the estimator's memory beside a
        look-up table's.

        Returns
        -------
        int
            The total ``nbytes`` of those arrays (of every per-segment model when
            ``per_segment=True``).

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.

        Examples
        --------
        >>> rng = np.random.default_rng(0)
        >>> est = ConfigurationEstimator.paper(n_components=2).fit(rng.normal(size=(20, 4)),
        ...                                                        rng.normal(size=(20, 3)))
        >>> est.nbytes() > est.components_.nbytes + est.mean_.nbytes   # PCA and more
        True
        """
        check_is_fitted(self)
        if self.cascade:
            return int(sum(m.nbytes() for m in self.models_ + self.fallbacks_ if m is not None))
        models = self.estimators_ if self.per_segment else [self]
        return int(sum(a.nbytes for m in models for a in m._model_state("")[1].values()))

    def save(self, path) -> tuple[Path, Path]:
        """Write the fitted estimator as ``<path>.npz`` (arrays) + ``<path>.json`` (manifest).

        No pickle: the scaler's and PCA's public fitted attributes and the RBF's SciPy
        state (nodes, values, coefficients) are plain arrays; a few probe descriptors and
        the model's outputs on them are stored too, so that ``load`` can prove it rebuilt
        the same model. Both files are written as one unit (``persistence.save_model``).

        Parameters
        ----------
        path : str or os.PathLike
            With or without the ``.npz`` / ``.json`` suffix; folders are created.

        Returns
        -------
        tuple of pathlib.Path
            ``(npz_path, json_path)``.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> rng = np.random.default_rng(0)
        >>> X, y = rng.normal(size=(20, 4)), rng.uniform(-1, 1, (20, 3))
        >>> est = ConfigurationEstimator(n_components=3).fit(X, y)
        >>> npz, js = est.save(pathlib.Path(tempfile.mkdtemp()) / "model")
        >>> back = ConfigurationEstimator.load(npz)
        >>> bool(np.array_equal(back.predict(X), est.predict(X)))
        True
        """
        return persistence.save_model(path, _KIND, *self.state())

    def state(self) -> tuple[dict, dict]:
        """The fitted estimator as a JSON payload and plain arrays: the hook ``save`` writes.

        ``StereoPipeline`` (and anything else that stores an estimator inside its own
        file) saves this and rebuilds the estimator with ``from_state``. No pickle: the
        scaler's and PCA's public fitted attributes, the RBFs' SciPy state (one per cell
        of a partitioned RBF), the cascade's context standardisation; plus a few probe
        inputs and the model's outputs on them, so that ``from_state`` proves it rebuilt
        the same model.

        Returns
        -------
        payload : dict
            ``{"params": get_params(), "fitted": {...}}``, JSON-serialisable.
        arrays : dict of str to numpy.ndarray
            Every learned array, by name.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.

        Examples
        --------
        >>> rng = np.random.default_rng(0)
        >>> X, y = rng.normal(size=(20, 4)), rng.uniform(-1, 1, (20, 3))
        >>> est = ConfigurationEstimator.paper(n_components=3).fit(X, y)
        >>> payload, arrays = est.state()
        >>> back = ConfigurationEstimator.from_state(payload, arrays, "demo")
        >>> bool(np.array_equal(back.predict(X), est.predict(X)))
        True
        """
        check_is_fitted(self)
        if self.cascade:
            return self._cascade_state()
        models = (list(zip(self.segments_.tolist(), self.estimators_, strict=True))
                  if self.per_segment else [(None, self)])
        arrays, metas = {}, []
        for k, est in models:
            prefix = "" if k is None else f"seg{int(k)}/"
            meta, model_arrays = est._model_state(prefix)
            probe = est._probe_inputs()
            model_arrays[f"{prefix}probe.X"] = probe
            model_arrays[f"{prefix}probe.Y"] = est._decision(probe)
            arrays.update(model_arrays)
            metas.append(meta)
        fitted = {"n_features_in_": self.n_features_in_, "n_outputs_": self.n_outputs_,
                  "outputs_2d_": self.outputs_2d_, "n_train_": self.n_train_,
                  "n_skipped_": self.n_skipped_}
        if self.per_segment:
            fitted.update(segments=[int(k) for k, _ in models], models=metas)
        else:
            fitted.update(model=metas[0])
        if hasattr(self, "feature_names_in_"):
            arrays["feature_names_in_"] = np.asarray(self.feature_names_in_, dtype=str)
        return {"params": self.get_params(), "fitted": fitted}, arrays

    @classmethod
    def load(cls, path) -> ConfigurationEstimator:
        """Rebuild an estimator written by ``save``; its predictions equal the saved model's.

        Parameters
        ----------
        path : str or os.PathLike
            As given to ``save`` (with or without the suffix).

        Returns
        -------
        ConfigurationEstimator
            Fitted.

        Raises
        ------
        FileNotFoundError
            No manifest or arrays file.
        ValueError
            The two files do not belong together or were modified, another format
            version, a manifest field missing or of the wrong type, a saved parameter
            that fails validation, or a model this software cannot restore exactly.

        Examples
        --------
        >>> ConfigurationEstimator.load("/nonexistent/model")
        Traceback (most recent call last):
        ...
        FileNotFoundError: no ConfigurationEstimator manifest at /nonexistent/model.json
        """
        manifest, arrays = persistence.load_model(path, _KIND)
        return cls.from_state(manifest, arrays, manifest["json_path"])

    @classmethod
    def from_state(cls, payload, arrays, where: str) -> ConfigurationEstimator:
        """Rebuild an estimator from ``state``'s payload and arrays, exactly or not at all.

        A payload saved before the cascade existed (no ``cascade`` parameter) is the
        paper's method: its missing parameters take the ``paper()`` values.

        Parameters
        ----------
        payload : dict
            ``state``'s first result, as read from a JSON manifest.
        arrays : mapping of str to numpy.ndarray
            Its arrays.
        where : str
            Where the payload is (a file), for error messages.

        Returns
        -------
        ConfigurationEstimator
            Fitted; its predictions on the stored probe inputs equal the saved ones.

        Raises
        ------
        ValueError
            A field missing or of the wrong type, a saved parameter that fails
            validation, or a model this software cannot restore exactly.

        Examples
        --------
        >>> ConfigurationEstimator.from_state({"params": {}}, {}, "demo")
        Traceback (most recent call last):
        ...
        ValueError: demo: 'fitted' is missing
        """
        req = persistence.require
        req(payload, "fitted", "dict", where)
        params = dict(req(payload, "params", "dict", where))
        if "cascade" not in params:  # saved by the paper-only snakelab: the paper's defaults
            defaults = cls.paper().get_params()
            params = {**{k: defaults[k] for k in set(defaults) - set(params)}, **params}
        try:
            est = cls(**params)
        except TypeError as exc:
            raise ValueError(f"{where}: 'params' do not fit {cls.__name__} ({exc})") from None
        try:
            est._validate_params()
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{where}: a saved parameter fails validation: {exc}") from None
        fitted_meta = req(payload, "fitted", "dict", where)
        fitted = {"n_features_in_": req(fitted_meta, "n_features_in_", "int", where),
                  "n_outputs_": req(fitted_meta, "n_outputs_", "int", where),
                  "outputs_2d_": req(fitted_meta, "outputs_2d_", "bool", where),
                  "n_train_": req(fitted_meta, "n_train_", "int", where),
                  "n_skipped_": req(fitted_meta, "n_skipped_", "int", where)}
        if "feature_names_in_" in arrays:
            fitted["feature_names_in_"] = arrays["feature_names_in_"].astype(object)
        if est.cascade:
            return est._cascade_restore(fitted, fitted_meta, arrays, where)
        if "feature_names_in_" in arrays:
            fitted["feature_names_in_"] = arrays["feature_names_in_"].astype(object)
        if est.per_segment:
            segs = req(fitted_meta, "segments", "list", where)
            metas = req(fitted_meta, "models", "list", where)
            if len(segs) != len(metas) or not all(isinstance(k, int) and not isinstance(k, bool)
                                                  for k in segs):
                raise ValueError(f"{where}: 'segments' must be one integer per entry of 'models'")
            models = [(k, cls(**{**params, "per_segment": False}), m, f"seg{k}/")
                      for k, m in zip(segs, metas, strict=True)]
        else:
            models = [(None, est, req(fitted_meta, "model", "dict", where), "")]
        subs = []
        for k, sub, meta, prefix in models:
            label = where if k is None else f"{where} (segment index {k})"
            sub_fitted = sub._restore_model(meta, arrays, prefix, label)
            for name in ("n_features_in_", "n_outputs_"):
                if sub_fitted[name] != fitted[name]:
                    raise ValueError(f"{label}: {name}={sub_fitted[name]} differs from the "
                                     f"estimator's {fitted[name]}")
            sub._commit({**sub_fitted, **fitted} if k is None else sub_fitted)
            probe = persistence.require_array(arrays, f"{prefix}probe.X", label, ndim=2)
            expected = persistence.require_array(arrays, f"{prefix}probe.Y", label, ndim=2)
            try:
                actual = sub._decision(probe)
                angles = _decode_targets(actual, resolve_target(sub.target, fitted["n_outputs_"]))
                if angles.shape != (probe.shape[0], fitted["n_outputs_"]):
                    raise ValueError(f"{angles.shape[1]} angles per sample, not n_outputs_="
                                     f"{fitted['n_outputs_']}")
            except Exception as exc:  # a state that does not even evaluate is "not restored"
                raise ValueError(f"{label}: the restored model cannot predict ({type(exc).__name__}: "
                                 f"{exc}); the saved model cannot be restored with this "
                                 "software, or its manifest was edited") from None
            persistence.check_restored(actual, expected, label)
            subs.append(sub)
        if est.per_segment:
            fitted.update(segments_=np.array(segs, dtype=np.int64), estimators_=subs,
                          n_components_=np.array([s.n_components_ for s in subs]))
            est._commit(fitted)
        return est


# ====================================================================== any regressor, and the registry

class PooledRegressor(AngleRegressorMixin, RegressorMixin, BaseEstimator):
    """Any scikit-learn regressor as a frame regressor: segments pooled, NaN rows skipped.

    The frame protocol (what ``StereoPipeline`` gives its estimator): ``fit(X, y)`` and
    ``predict(X)`` take descriptors by frame and segment, ``X`` of shape ``(n_frames, n_seg, d)``
    with a NaN row for a segment not visible, and angles ``y`` of shape ``(n_frames, n_seg, k)``
    [rad]. This wrapper pools every visible segment of every frame as one sample (as the
    paper does), fits a clone of ``regressor`` on them, and predicts NaN for a row whose
    descriptor is not finite; the angles it returns are wrapped to ``(-pi, pi]``. 2-D ``X``
    ``(n_samples, d)`` is one sample per row.

    Parameters
    ----------
    regressor : scikit-learn regressor or None
        Any estimator with ``fit(X, y)`` / ``predict(X)`` for 2-D ``X`` and multi-output
        ``y``; None: ``KNeighborsRegressor()``.

    Attributes
    ----------
    regressor_ : estimator
        The fitted clone.
    n_features_in_, n_outputs_ : int
        Descriptor length and angles per sample.
    n_train_, n_skipped_ : int
        Samples used, and NaN rows skipped.

    Examples
    --------
    >>> from sklearn.neighbors import KNeighborsRegressor
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-0.5, 0.5, (40, 3, 3))
    >>> H = np.tanh(E @ rng.normal(size=(3, 8)))
    >>> H[0, 2] = np.nan
    >>> est = PooledRegressor(KNeighborsRegressor(3)).fit(H, E)
    >>> est.predict(H[:2]).shape, bool(np.isnan(est.predict(H[:1])[0, 2]).all()), est.n_skipped_
    ((2, 3, 3), True, 1)
    """

    takes_frames = True
    """Takes descriptors by frame and segment (the frame protocol)."""

    def __init__(self, regressor=None):
        self.regressor = regressor

    def _rows(self, X, y=None):
        if _ndim(X) == 3:
            Xp, yp, _, frame_shape = _pool_frames(X, y, None, self)
            return Xp, yp, frame_shape
        return X, y, None

    def fit(self, X, y):
        """Fit a clone of ``regressor`` on every finite row.

        Parameters
        ----------
        X : array_like, shape (n_frames, n_seg, d) or (n_samples, d)
            Descriptors; NaN rows are skipped.
        y : array_like, shape (n_frames, n_seg, k) or (n_samples, k)
            Angles [rad], finite wherever ``X`` is.

        Returns
        -------
        PooledRegressor
            ``self``.

        Raises
        ------
        ValueError
            Shapes that do not match, or no finite row.
        """
        from sklearn.neighbors import KNeighborsRegressor

        Xp, yp, _ = self._rows(X, y)
        Xp, yp, fitted = self._fit_arrays(Xp, yp)
        ok = np.all(np.isfinite(Xp), axis=1)
        if not np.any(ok):
            raise ValueError("fit needs at least one sample with a finite descriptor, got none")
        model = clone(KNeighborsRegressor() if self.regressor is None else self.regressor)
        model.fit(Xp[ok], yp[ok])
        fitted.update(regressor_=model, n_outputs_=int(yp.shape[1]), n_train_=int(ok.sum()),
                      n_skipped_=int((~ok).sum()))
        self._commit(fitted)
        return self

    def predict(self, X):
        """Angles [rad] in ``(-pi, pi]``; NaN rows where the descriptor is not finite.

        Parameters
        ----------
        X : array_like, shape (n_frames, n_seg, d) or (n_samples, d)
            Descriptors.

        Returns
        -------
        numpy.ndarray
            ``(n_frames, n_seg, k)`` or ``(n_samples, k)`` (without the last axis if ``y``
            was 1-D in ``fit``).

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        """
        check_is_fitted(self, "regressor_")
        Xp, _, frame_shape = self._rows(X)
        Xp = validate_data(self, Xp, reset=False, dtype=np.float64, ensure_all_finite="allow-nan")
        out = np.full((Xp.shape[0], self.n_outputs_), np.nan)
        ok = np.all(np.isfinite(Xp), axis=1)
        if np.any(ok):
            out[ok] = wrap_angle(np.asarray(self.regressor_.predict(Xp[ok])).reshape(int(ok.sum()), -1))
        if not self.outputs_2d_:
            out = out[:, 0]
        return out if frame_shape is None else out.reshape(frame_shape + out.shape[1:])

    def score(self, X, y):
        """Negative median absolute angle error in degrees (higher is better).

        Parameters
        ----------
        X : array_like
            Descriptors, as for ``predict``.
        y : array_like
            True angles [rad], shaped like ``predict(X)``.

        Returns
        -------
        float
            Degrees, <= 0.
        """
        return self._angle_score(self.predict(X), y)


def as_frame_regressor(estimator):
    """``estimator`` itself if it follows the frame protocol, else it wrapped in ``PooledRegressor``.

    Parameters
    ----------
    estimator : scikit-learn regressor
        snakelab's estimators (``takes_frames = True``) take ``(n_frames, n_seg, d)``
        descriptors themselves; any other regressor is pooled.

    Returns
    -------
    estimator
        An unfitted or fitted estimator that takes frames (not a copy when it already does).

    Raises
    ------
    TypeError
        ``estimator`` has no ``fit`` and ``predict``.

    Examples
    --------
    >>> from sklearn.linear_model import Ridge
    >>> type(as_frame_regressor(Ridge())).__name__, type(as_frame_regressor(ConfigurationEstimator())).__name__
    ('PooledRegressor', 'ConfigurationEstimator')
    """
    if not (hasattr(estimator, "fit") and hasattr(estimator, "predict")):
        raise TypeError(f"estimator must be a scikit-learn regressor (fit and predict), got "
                        f"{type(estimator).__name__}")
    return estimator if getattr(estimator, "takes_frames", False) else PooledRegressor(estimator)


@dataclass(frozen=True)
class EstimatorEntry:
    """A registered estimator: ``StereoPipeline(method=name)`` and the reproduce table use it.

    Parameters
    ----------
    name : str
        The registry key.
    factory : callable
        ``factory() -> estimator``, a new unfitted scikit-learn regressor each call.
    label : str
        Its name in tables and figures.

    Examples
    --------
    >>> estimator_entry("paper").label
    "the paper's method"
    """

    name: str
    factory: Callable
    label: str


ESTIMATORS = Registry("estimator", "method")
"""The registered estimators (``register_estimator``, ``estimator_entry``, ``estimator_names``)."""


def register_estimator(name: str, factory, *, label: str | None = None, replace: bool = False) -> EstimatorEntry:
    """Register an estimator by name, for ``StereoPipeline(method=name)`` and the studies.

    Parameters
    ----------
    name : str
        An identifier.
    factory : callable
        ``factory() -> estimator``: a new unfitted regressor (a class, a ``functools.partial``,
        a function); any scikit-learn regressor works (``as_frame_regressor``).
    label : str, optional
        Its name in tables (default: ``name``).
    replace : bool
        Allow replacing an entry of the same name.

    Returns
    -------
    EstimatorEntry
        The new entry.

    Raises
    ------
    ValueError
        The name is taken or not an identifier.
    TypeError
        ``factory`` is not callable.

    Examples
    --------
    >>> register_estimator("paper", ConfigurationEstimator.paper)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: an estimator named 'paper' is registered already ...
    """
    if not callable(factory):
        raise TypeError(f"factory must be callable (it makes a new estimator), got {type(factory).__name__}")
    return ESTIMATORS.add(name, EstimatorEntry(name, factory, name if label is None else str(label)),
                          replace=replace)


def estimator_entry(name: str) -> EstimatorEntry:
    """The registered estimator of that name.

    Parameters
    ----------
    name : str
        One of ``estimator_names()``.

    Returns
    -------
    EstimatorEntry
        Its factory and label.

    Raises
    ------
    ValueError
        No such name (the message lists the registered ones).

    Examples
    --------
    >>> estimator_entry("cascade").label
    'cascade (default)'
    """
    return ESTIMATORS.get(name)


def estimator_names() -> tuple[str, ...]:
    """Names of the registered estimators, in registration order.

    Returns
    -------
    tuple of str
        The names ``make_estimator`` and ``StereoPipeline(method=...)`` accept.

    Examples
    --------
    >>> estimator_names()[:2]
    ('cascade', 'paper')
    """
    return ESTIMATORS.names()


def make_estimator(name: str):
    """A new unfitted estimator of a registered name, following the frame protocol.

    Parameters
    ----------
    name : str
        One of ``estimator_names()``.

    Returns
    -------
    estimator
        ``as_frame_regressor(factory())``.

    Raises
    ------
    ValueError
        No such name.

    Examples
    --------
    >>> make_estimator("paper").cascade
    False
    """
    return as_frame_regressor(estimator_entry(name).factory())


register_estimator("cascade", ConfigurationEstimator, label="cascade (default)")
register_estimator("paper", ConfigurationEstimator.paper, label="the paper's method")
