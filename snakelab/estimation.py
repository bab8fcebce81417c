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
from pathlib import Path

import numpy as np
from scipy.interpolate import RBFInterpolator
from scipy.spatial import cKDTree
from sklearn.base import BaseEstimator, RegressorMixin, TransformerMixin, clone
from sklearn.decomposition import PCA
from sklearn.preprocessing import StandardScaler
from sklearn.utils.validation import check_array, check_consistent_length, check_is_fitted, validate_data

from . import kinematics, persistence
from ._checks import as_float_array, check_positive_int
from .metrics import median_angle_error_deg, wrap_angle

__all__ = ["KERNELS", "SCALE_INVARIANT_KERNELS", "SCALINGS", "TARGETS", "AngleRegressorMixin",
           "ConfigurationEstimator",
           "check_n_components", "check_rbf_params", "fit_rbf", "make_pca", "pool_segments",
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


def fit_rbf(nodes, values, *, kernel="thin_plate_spline", epsilon=None, smoothing=0.0,
            degree=1, neighbors=None) -> tuple[RBFInterpolator, float]:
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
        Local interpolation over this many nearest nodes.

    Returns
    -------
    rbf : scipy.interpolate.RBFInterpolator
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
            rbf = RBFInterpolator(nodes, values, kernel=kernel, epsilon=float(eps),
                                  smoothing=float(smoothing), degree=degree, neighbors=neighbors)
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


# ====================================================================== the paper's estimator

class ConfigurationEstimator(AngleRegressorMixin, RegressorMixin, TransformerMixin, BaseEstimator):
    """Stereo descriptors -> ZYX Euler angles: PCA eigen-features, then an RBF inverse map.

    A multi-output scikit-learn regressor (it passes ``check_estimator``), and a
    transformer whose ``transform`` gives the eigen-features. ``X`` is ``(n_samples, d)``
    or ``(n_frames, n_seg, d)`` (pooled here, as the paper does); ``y`` the matching
    angles in radians: ``(n_samples, 3)`` ZYX Euler angles, or any ``(n_samples, k)``
    / ``(n_samples,)`` angles for ``target="euler"`` and ``"sincos"``.

    Parameters
    ----------
    n_components : float in (0, 1], int >= 1 or None, default 0.85
        PCA (eq. 11): a float keeps the fewest components explaining that fraction of the
        training variance (1.0 or None keep all); an int keeps that many.
    kernel : str, default "thin_plate_spline"
        RBF ``phi(r)`` (eq. 12), one of ``KERNELS``.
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
        Use only this many nearest training nodes per query (less memory, local fit);
        None solves the global dense system (memory ~ N^2).
    per_segment : bool, default False
        False pools all segments into one model (the paper). True fits one model per
        segment index; ``fit``/``predict`` then need ``(n_frames, n_seg, d)`` input or
        ``segments=``.
    target : {"euler", "sincos", "rotation"}, default "euler"
        What the RBF regresses: the angles (paper), ``(cos, sin)`` of each angle
        (back with atan2: no jump at +-180 deg), or the nine entries of R (projected
        back to the nearest rotation, then ZYX Euler angles; needs ``k = 3``).
    scaling : {"none", "standardize", "whiten"}, default "none"
        Feature scaling for the Euclidean RBF: none (paper: the PCA projection as is),
        ``StandardScaler`` on each descriptor bin before PCA, or ``PCA(whiten=True)``.

    Attributes
    ----------
    n_features_in_ : int
        Descriptor length ``d``.
    n_outputs_ : int
        Angles per sample ``k``.
    outputs_2d_ : bool
        Whether ``y`` was 2-D in ``fit`` (``predict`` returns the same layout).
    scaler_ : sklearn.preprocessing.StandardScaler or None
        The "standardize" step.
    pca_ : sklearn.decomposition.PCA
        The eigen-space (eq. 11).
    mean_, components_, explained_variance_ratio_ : numpy.ndarray
        ``pca_``'s centre ``c``, rows of ``E^T`` ``(b, d)`` and variance fractions.
    n_components_ : int
        Eigen-features kept ``b`` (per-segment models: an int array, one per segment).
    rbf_ : scipy.interpolate.RBFInterpolator
        The inverse map.
    epsilon_ : float
        Shape parameter used.
    n_train_, n_skipped_ : int
        Samples used, and NaN rows skipped.
    segments_, estimators_ : numpy.ndarray, list of ConfigurationEstimator
        ``per_segment=True`` only: segment indices and one fitted pooled model each
        (the attributes above live in those).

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
    >>> est = ConfigurationEstimator(n_components=5).fit(H, E)
    >>> est.predict(H[:2]).shape, est.transform(H[:2]).shape, est.n_train_
    ((2, 3, 3), (2, 3, 5), 180)
    """

    def __init__(self, n_components=0.85, kernel="thin_plate_spline", epsilon=None,
                 smoothing=0.0, degree=1, neighbors=None, per_segment=False, target="euler",
                 scaling="none"):
        self.n_components = n_components
        self.kernel = kernel
        self.epsilon = epsilon
        self.smoothing = smoothing
        self.degree = degree
        self.neighbors = neighbors
        self.per_segment = per_segment
        self.target = target
        self.scaling = scaling

    @classmethod
    def paper(cls, **overrides) -> ConfigurationEstimator:
        """The paper-faithful estimator (Sec. IV-C, IV-D, V), by name.

        Pooled segments, PCA keeping 85 % of the variance (the paper's best 80-85 %),
        a global thin-plate RBF with a linear tail (eq. 13), Euler-angle targets, no
        feature scaling. The paper's figures use this preset whatever the default is.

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
        >>> ConfigurationEstimator.paper().get_params()["n_components"]
        0.85
        """
        params = {"n_components": 0.85, "kernel": "thin_plate_spline", "epsilon": None,
                  "smoothing": 0.0, "degree": 1, "neighbors": None, "per_segment": False,
                  "target": "euler", "scaling": "none"}
        unknown = set(overrides) - set(params)
        if unknown:
            raise TypeError(f"unknown ConfigurationEstimator parameters {sorted(unknown)} "
                            f"(accepted: {sorted(params)})")
        return cls(**{**params, **overrides})

    # ------------------------------------------------------------------ validation
    def _validate_params(self):
        check_n_components(self.n_components)
        check_rbf_params(self.kernel, self.epsilon, self.smoothing, self.degree, self.neighbors)
        if not isinstance(self.per_segment, (bool, np.bool_)):
            raise TypeError(f"per_segment must be True or False, got {self.per_segment!r}")
        if not isinstance(self.target, str) or self.target not in TARGETS:
            raise ValueError(f"target must be one of {TARGETS}, got {self.target!r}")
        if not isinstance(self.scaling, str) or self.scaling not in SCALINGS:
            raise ValueError(f"scaling must be one of {SCALINGS}, got {self.scaling!r}")

    def _fit_input(self, X, y, segments):
        """Validate ``fit``'s input (``self`` is untouched until the fit is committed)."""
        if _ndim(X) == 3:
            X, y, segments, _ = _pool_frames(X, y, segments, self)
        X, y, fitted = self._fit_arrays(X, y)
        if segments is not None:
            segments = _check_segments(segments, X.shape[0])
        if self.target == "rotation" and y.shape[1] != 3:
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
    def fit(self, X, y, segments=None):
        """Learn PCA and the RBF inverse map from descriptors ``X`` and angles ``y``.

        Parameters
        ----------
        X : array_like, shape (n_samples, d) or (n_frames, n_seg, d)
            Descriptors; rows with NaN (segments not visible) are skipped.
        y : array_like, shape (n_samples, k), (n_samples,) or (n_frames, n_seg, k)
            Angles [rad] (ZYX Euler angles: ``k = 3``); may be NaN where ``X`` is.
        segments : array_like of int, shape (n_samples,), optional
            Segment index per row, for ``per_segment=True`` with 2-D ``X``.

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
            origin = _first_occurrence(Xk)
            repeats = np.flatnonzero(origin != np.arange(n))
            conflicts = repeats[np.any(yk[repeats] != yk[origin[repeats]], axis=1)]
            if conflicts.size:
                rows = np.flatnonzero(ok)
                raise ValueError(_duplicates_message(
                    "X", conflicts.size, (rows[origin[conflicts[0]]], rows[conflicts[0]]), n,
                    " with different angles in y"))
            if repeats.size:
                Xk, yk = np.delete(Xk, repeats, axis=0), np.delete(yk, repeats, axis=0)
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
        rbf, eps = fit_rbf(pca.transform(Z), _encode_targets(yk, self.target), kernel=self.kernel,
                           epsilon=self.epsilon, smoothing=self.smoothing, degree=self.degree,
                           neighbors=self.neighbors)
        return {"scaler_": scaler, "pca_": pca, **self._pca_aliases(pca), "rbf_": rbf,
                "epsilon_": eps, "n_train_": int(n), "n_skipped_": int(X.shape[0] - n)}

    @staticmethod
    def _pca_aliases(pca: PCA) -> dict:
        return {"mean_": pca.mean_, "components_": pca.components_,
                "explained_variance_ratio_": pca.explained_variance_ratio_,
                "n_components_": int(pca.n_components_)}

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
        if self.per_segment:
            raise ValueError("transform is defined for per_segment=False only (each "
                             "per-segment model has its own eigen-space; use estimators_[k])")
        X, _, frame_shape = self._predict_input(X, segments)
        out = np.full((X.shape[0], self.n_components_), np.nan)
        ok = np.all(np.isfinite(X), axis=1)
        if np.any(ok):
            out[ok] = self._eigen(X[ok])
        return out if frame_shape is None else out.reshape(frame_shape + (-1,))

    def predict(self, X, segments=None):
        """Angles (rad, in ``(-pi, pi]``) for descriptors ``X``; NaN rows give NaN rows.

        Parameters
        ----------
        X : array_like, shape (n_samples, d) or (n_frames, n_seg, d)
            Descriptors, one row per segment sample or per frame and segment; rows with
            a NaN (segment not visible) give NaN angles.
        segments : array_like of int, shape (n_samples,), optional
            Segment index per row, for ``per_segment=True`` with 2-D ``X``.

        Returns
        -------
        numpy.ndarray
            ``(n_samples, k)`` or ``(n_frames, n_seg, k)`` (without the last axis if
            ``y`` was 1-D in ``fit``).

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
                out[ok] = _decode_targets(self._decision(X[ok]), self.target)
        return self._shape_output(out, frame_shape)

    def score(self, X, y, segments=None):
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
        return self._angle_score(self.predict(X, segments), y)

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
        rbf_meta, rbf_arrays = persistence.rbf_state(self.rbf_, f"{prefix}rbf.")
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
        rbf = persistence.rbf_restore(req(meta, "rbf", "dict", where), arrays, f"{where}.rbf")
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
        >>> est = ConfigurationEstimator(n_components=2).fit(rng.normal(size=(20, 4)),
        ...                                                  rng.normal(size=(20, 3)))
        >>> est.nbytes() > est.components_.nbytes + est.mean_.nbytes   # PCA and more
        True
        """
        check_is_fitted(self)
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
        check_is_fitted(self)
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
        return persistence.save_model(path, _KIND, {"params": self.get_params(), "fitted": fitted},
                                      arrays)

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
        where = manifest["json_path"]
        req = persistence.require
        params = req(manifest, "params", "dict", where)
        try:
            est = cls(**params)
        except TypeError as exc:
            raise ValueError(f"{where}: 'params' do not fit {cls.__name__} ({exc})") from None
        try:
            est._validate_params()
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{where}: a saved parameter fails validation: {exc}") from None
        fitted_meta = req(manifest, "fitted", "dict", where)
        fitted = {"n_features_in_": req(fitted_meta, "n_features_in_", "int", where),
                  "n_outputs_": req(fitted_meta, "n_outputs_", "int", where),
                  "outputs_2d_": req(fitted_meta, "outputs_2d_", "bool", where),
                  "n_train_": req(fitted_meta, "n_train_", "int", where),
                  "n_skipped_": req(fitted_meta, "n_skipped_", "int", where)}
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
                angles = _decode_targets(actual, sub.target)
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
