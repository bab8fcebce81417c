"""What snakelab's angle estimators share: pooling, NaN rows, target encodings, scoring, parameters.

One job: the common ground of the paper's method (``snakelab.paper_estimator``), the
cascade (``snakelab.cascade``), the look-up table and ``estimation.PooledRegressor``.

* ``pool_segments`` / ``unpool_segments`` turn ``(n_frames, n_seg, ...)`` arrays into
  samples and back (every segment of every frame is one sample, as in the paper, Sec. V).
* ``encode_targets`` / ``decode_targets`` -- what an RBF regresses for the angles: the
  angles themselves, their ``(cos, sin)`` pairs or the entries of the rotation matrix
  (``TARGETS``; ``resolve_target`` picks one for ``"auto"``).
* ``AngleRegressorMixin`` -- scikit-learn tags (multi-output, NaN rows allowed), the
  checks of ``fit``'s input, the commit of a finished fit in one step, frames in and out,
  and ``score`` as the negative median angle error in degrees.
* ``RBFEstimator`` -- the base of the two PCA + RBF estimators: the parameters they share,
  declared for scikit-learn's validation (``_parameter_constraints``) and explained once
  in its docstring, and the probe that ``snakelab.persistence`` checks after a load.

Angles are radians; the error measures live in ``snakelab.metrics``.

Examples
--------
>>> Hp, _, seg = pool_segments(np.zeros((2, 3, 5)))
>>> Hp.shape, seg.tolist(), unpool_segments(Hp, 3).shape
((6, 5), [0, 1, 2, 0, 1, 2], (2, 3, 5))
"""

from __future__ import annotations

from numbers import Integral, Real
from types import MappingProxyType

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, TransformerMixin, clone
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_array, check_consistent_length, validate_data

from . import kinematics
from ._checks import as_float_array, check_angles_rad, check_positive_int, check_spread
from .eigen_rbf import KERNELS, check_partition
from .kinematics import wrap_angle
from .metrics import median_angle_error_deg

__all__ = ["SCALINGS", "TARGETS", "AngleRegressorMixin", "RBFEstimator", "angles_to_rotations",
           "decode_targets", "encode_targets", "nearest_rotation", "pool_segments", "resolve_target",
           "unpool_segments"]

TARGETS = ("euler", "sincos", "rotation")
"""What the RBF regresses: the angles (paper), their (cos, sin) pairs, or R's entries."""

SCALINGS = ("none", "standardize", "whiten")
"""Feature scaling: none (paper), z-score every descriptor bin before PCA
(``StandardScaler``), or whiten the eigen-features (``PCA(whiten=True)``)."""
PROBE_ROWS = 4
"""Rows (or frames) of the inputs a saved estimator is checked on after loading."""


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


def encode_targets(E: np.ndarray, target: str) -> np.ndarray:
    """Angles -> the values an RBF interpolates.

    Parameters
    ----------
    E : numpy.ndarray, shape (n, k)
        Angles [rad] (``k = 3`` ZYX Euler angles for ``"rotation"``).
    target : {"euler", "sincos", "rotation"}
        The encoding (``TARGETS``).

    Returns
    -------
    numpy.ndarray, shape (n, k), (n, 2 k) or (n, 9)
        The angles, their ``(cos, sin)`` pairs, or the entries of ``R(E)``.

    Examples
    --------
    >>> encode_targets(np.zeros((1, 3)), "rotation").tolist()
    [[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]]
    """
    if target == "euler":
        return E
    if target == "sincos":
        return np.stack([np.cos(E), np.sin(E)], axis=-1).reshape(E.shape[0], 2 * E.shape[1])
    R = kinematics.rotation_from_euler_zyx(E)
    return R.reshape(E.shape[0], 9)


def nearest_rotation(M: np.ndarray) -> np.ndarray:
    """Closest rotation matrices (Frobenius norm) to ``M``, via the SVD.

    Parameters
    ----------
    M : numpy.ndarray, shape (n, 3, 3)
        Any matrices (e.g. an RBF's nine outputs).

    Returns
    -------
    numpy.ndarray, shape (n, 3, 3)
        Proper rotations (determinant +1).

    Examples
    --------
    >>> nearest_rotation(2 * np.eye(3)[None]).round(6).tolist() == [np.eye(3).tolist()]
    True
    """
    U, _, Vt = np.linalg.svd(M)
    det = np.linalg.det(U @ Vt)
    D = np.ones(M.shape[:-1])
    D[:, 2] = np.sign(det) + (det == 0)
    return (U * D[:, None, :]) @ Vt


def decode_targets(Y: np.ndarray, target: str) -> np.ndarray:
    """Inverse of ``encode_targets``: an RBF's outputs -> angles in ``(-pi, pi]``.

    Parameters
    ----------
    Y : numpy.ndarray, shape (n, m)
        Finite encoded rows.
    target : {"euler", "sincos", "rotation"}
        The encoding they are in.

    Returns
    -------
    numpy.ndarray, shape (n, k)
        Wrapped angles; the (cos, sin) pairs through ``arctan2``, the nine entries
        through the nearest rotation and its ZYX Euler angles.

    Examples
    --------
    >>> E = np.array([[0.1, -0.2, 3.0]])
    >>> bool(np.allclose(decode_targets(encode_targets(E, "sincos"), "sincos"), E))
    True
    """
    if target == "euler":
        return wrap_angle(Y)
    if target == "sincos":
        Y = Y.reshape(Y.shape[0], Y.shape[1] // 2, 2)
        return np.arctan2(Y[..., 1], Y[..., 0])
    R = nearest_rotation(Y.reshape(Y.shape[0], 3, 3))
    return kinematics.euler_zyx(R)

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

class AngleRegressorMixin:
    """What snakelab's angle regressors share (this one and ``lookup_table``'s).

    Multi-output regressor tags with NaN rows allowed (a segment not seen), the
    validation of ``fit``'s ``X`` and ``y`` on a scratch copy (``y`` must be radians and
    vary: ``_checks.check_angles_rad``, ``_checks.check_spread``), the commit of a finished
    fit in one step (a fit that raises never gets there, so the old model stays), frames
    ``(n_frames, n_seg, d)`` pooled into rows and predictions shaped back, and ``score``
    as the negative median wrapped angle error in degrees. Put it first among
    the bases: ``class Est(AngleRegressorMixin, RegressorMixin, BaseEstimator)``.

    Examples
    --------
    >>> from sklearn.utils import get_tags
    >>> from snakelab.cascade import CascadeEstimator
    >>> tags = get_tags(CascadeEstimator())
    >>> tags.target_tags.multi_output, tags.input_tags.allow_nan
    (True, True)
    """

    _y_in_radians = True
    """``fit`` refuses ``y`` beyond +-4 pi (``_checks.check_angles_rad``): degrees, or no angle."""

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
        if self._y_in_radians:
            check_angles_rad(y, "y", what)
        check_spread(y, "y")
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

    def _frame_rows(self, X, y=None):
        """``X`` (and ``y``) as rows: 3-D frames pooled (checked), 2-D as given; and the frame shape."""
        if _ndim(X) == 3:
            Xp, yp, _, frame_shape = _pool_frames(X, y, None, self)
            return Xp, yp, frame_shape
        return X, y, None

    def _shape_output(self, out: np.ndarray, frame_shape) -> np.ndarray:
        """Predicted rows ``(n, k)`` in the layout of ``fit``'s ``y`` and of ``X`` (frames or rows)."""
        if not self.outputs_2d_:
            out = out[:, 0]
        return out if frame_shape is None else out.reshape(frame_shape + out.shape[1:])


_POSITIVE_INT = Interval(Integral, 1, None, closed="left")

RBF_PARAMETER_CONSTRAINTS = MappingProxyType({
    "kernel": [StrOptions(set(KERNELS))],
    "epsilon": [Interval(Real, 0, None, closed="neither"), None],
    "smoothing": [Interval(Real, 0, None, closed="left")],
    "degree": [Interval(Integral, -1, None, closed="left"), None],
    "neighbors": [_POSITIVE_INT, None],
    "target": [StrOptions({"auto", *TARGETS})],
    "scaling": [StrOptions(set(SCALINGS))],
    "cell_size": [_POSITIVE_INT, None],
    "local_size": [_POSITIVE_INT],
    "random_state": [Interval(Integral, 0, None, closed="left")],
})
"""The parameters every ``RBFEstimator`` has, as scikit-learn's validation reads them (read-only:
an estimator's ``_parameter_constraints`` is a ``dict`` made from it)."""


class RBFEstimator(AngleRegressorMixin, RegressorMixin, TransformerMixin, BaseEstimator):
    """Base of the PCA + RBF estimators: descriptors -> angles, frames in and out.

    A multi-output scikit-learn regressor, and a transformer whose ``transform`` gives the
    eigen-features. ``X`` is ``(n_frames, n_seg, d)`` descriptors by frame and segment or
    ``(n_samples, d)`` rows; ``y`` the matching angles in radians: ZYX Euler angles
    ``(..., 3)`` of every segment's end disk in the base frame, or any ``(n_samples, k)`` /
    ``(n_samples,)`` angles. A row with a NaN descriptor (a segment not visible) is
    skipped in ``fit`` and NaN in ``predict``. Parameters are checked in ``fit`` (by
    ``_parameter_constraints``, then the rules between them), never in the constructor.

    The parameters below are those every subclass takes and passes on to this
    constructor (keyword-only and without defaults: each subclass has its own defaults
    and documents them, referring here for the meaning; constraints in
    ``RBF_PARAMETER_CONSTRAINTS``).

    Parameters
    ----------
    n_components : float in (0, 1], int >= 1 or None
        PCA (eq. 11): a float keeps the fewest components explaining that fraction of the
        training variance (1.0 or None keep all); an int keeps that many.
    kernel : str
        RBF ``phi(r)`` (eq. 12), one of ``eigen_rbf.KERNELS`` (the paper: thin-plate spline).
    epsilon : float > 0 or None
        RBF shape parameter. None: 1 for the scale-invariant kernels; for the others
        ``1 / (median distance from a training node to its nearest neighbour)``.
    smoothing : float >= 0
        RBF smoothing (0 interpolates the training samples exactly, as in eq. 13: a
        repeated (descriptor, angles) pair is one node, equal descriptors with different
        angles are an error).
    degree : int >= -1 or None
        Degree of the polynomial tail; 1 is eq. (13)'s ``C0 + C1 x``. None: SciPy's default.
    neighbors : int >= 1 or None
        SciPy's local RBF: only this many nearest training nodes per query (excludes
        ``cell_size``; such a model cannot be saved, SciPy's KD-tree has no safe format);
        None solves a dense system per model or cell.
    target : {"auto", "euler", "sincos", "rotation"}
        What the RBF regresses: the angles (paper), ``(cos, sin)`` of each angle, or the
        nine entries of R (projected back to the nearest rotation; needs ``k = 3``);
        "auto": the rotation for three angles, ``(cos, sin)`` otherwise.
    scaling : {"none", "standardize", "whiten"}
        Feature scaling for the Euclidean RBF: none (paper: the PCA projection as is),
        ``StandardScaler`` on each descriptor bin before PCA, or ``PCA(whiten=True)``.
    cell_size : int >= 1 or None
        RBF cells of about this many training samples, each solved on its ``local_size``
        nearest (``partitioned_rbf.PartitionedRBF``); None: one global system (memory
        ~ N^2, the paper's).
    local_size : int >= cell_size
        Samples per local RBF system.
    random_state : int >= 0
        Seed of the RBF partition (and of the cascade's folds).

    Notes
    -----
    ``predict`` returns angles in ``(-pi, pi]``; ``score`` is the *negative* median
    absolute wrapped angle error in degrees, all outputs pooled (for Euler angles the
    paper's overall median rotational error; higher is better, as scikit-learn's model
    selection expects). A ``fit`` that fails leaves a fitted estimator as it was. A
    fitted estimator saves through ``snakelab.persistence.save``; ``load`` then checks
    that it predicts what it predicted before saving (``_persistence_probe``).

    Examples
    --------
    Frames in, frames out, a segment not visible skipped in ``fit`` and NaN in ``predict``:

    >>> from snakelab.paper_estimator import PaperEstimator
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-0.5, 0.5, (40, 2, 3))         # 40 frames, 2 segments
    >>> H = np.tanh(E @ rng.normal(size=(3, 8)))        # their descriptors
    >>> H[0, 1] = np.nan                                # segment 2 of frame 0 not seen
    >>> est = PaperEstimator(n_components=3).fit(H, E)
    >>> est.predict(H[:2]).shape, est.n_skipped_, bool(np.isnan(est.predict(H[:1])[0, 1]).all())
    ((2, 2, 3), 1, True)

    Parameters are checked when fitting (scikit-learn's ``InvalidParameterError``, a ``ValueError``):

    >>> unfitted = PaperEstimator(cell_size=0)
    >>> try:
    ...     unfitted.fit(H, E)
    ... except ValueError as error:
    ...     print(error)
    The 'cell_size' parameter of PaperEstimator must be an int in the range [1, inf) or None. Got 0 instead.
    """

    takes_frames = True
    """Takes descriptors by frame and segment, ``(n_frames, n_seg, d)``, NaN rows allowed (the
    frame protocol: see ``estimation.as_frame_regressor``)."""

    _parameter_constraints: dict = dict(RBF_PARAMETER_CONSTRAINTS)

    def __init__(self, *, n_components, kernel, epsilon, smoothing, degree, neighbors, target, scaling,
                 cell_size, local_size, random_state):
        self.n_components = n_components
        self.kernel = kernel
        self.epsilon = epsilon
        self.smoothing = smoothing
        self.degree = degree
        self.neighbors = neighbors
        self.target = target
        self.scaling = scaling
        self.cell_size = cell_size
        self.local_size = local_size
        self.random_state = random_state

    def _check_params(self) -> None:
        """``_parameter_constraints``, then the rule between the RBF's size options."""
        self._validate_params()
        check_partition(self.cell_size, self.local_size, self.neighbors)

    def _rbf_options(self) -> dict:
        """The ``eigen_rbf.fit_rbf`` keyword arguments of this estimator."""
        return {"kernel": self.kernel, "epsilon": self.epsilon, "smoothing": self.smoothing,
                "degree": self.degree, "neighbors": self.neighbors, "cell_size": self.cell_size,
                "local_size": self.local_size, "random_state": self.random_state}

    def _probe_call(self) -> tuple[tuple, dict]:
        """Fixed inputs near the training data: ``predict``'s positional and keyword arguments."""
        raise NotImplementedError

    def _persistence_probe(self) -> dict:
        """What ``snakelab.persistence`` checks after a load: predictions on fixed inputs.

        Returns
        -------
        dict
            ``method`` ("predict"), ``args``, ``kwargs`` and the ``expected`` outputs.
        """
        args, kwargs = self._probe_call()
        return {"method": "predict", "args": list(args), "kwargs": kwargs,
                "expected": self.predict(*args, **kwargs)}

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
        >>> from snakelab.paper_estimator import PaperEstimator
        >>> rng = np.random.default_rng(0)
        >>> X, y = rng.normal(size=(30, 4)), rng.uniform(-1, 1, (30, 3))
        >>> est = PaperEstimator(n_components=3).fit(X, y)
        >>> abs(est.score(X, y)) < 1e-6   # exact at the training samples
        True
        """
        return self._angle_score(self.predict(X, segments, geometry), y)
