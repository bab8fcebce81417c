"""Configuration estimation from stereo descriptors (paper Sec. III, IV-C, IV-D, V).

One job: map per-segment stereo descriptors ``H`` (240-D at 120 bins per camera) to the
ZYX Euler angles ``e`` of that segment's end disk in the base frame, and score the result.

* ``ConfigurationEstimator`` -- the paper's method, a scikit-learn regressor: PCA
  eigen-features ``L = E^T (H - c)`` (eq. 11, by variance fraction or component count),
  then ``scipy.interpolate.RBFInterpolator`` for the inverse map ``e = G^-1(L)``
  (eqs. 12-15), one set of coefficients per output. Training pools every segment of
  every frame as one sample (Sec. V); ``per_segment=True`` fits one model per segment.
  Rows with a NaN descriptor (a segment not visible) are skipped in ``fit`` and give NaN
  in ``predict``. ``target`` chooses what the RBF regresses: the three angles as the paper
  does (``"euler"``), their ``(cos, sin)`` pairs (``"sincos"``, no jump at +-180 deg) or the
  nine rotation-matrix entries projected back onto SO(3) (``"rotation"``). ``scaling``
  chooses the feature scaling seen by the (Euclidean-only) RBF; the default ``"none"``
  is the paper's plain PCA projection. ``save``/``load`` use ``.npz`` + JSON, no pickle.
* ``LookupTableEstimator`` -- the predecessor ([20], Sec. III): an RBF *forward* map
  ``G: configuration -> eigen-features`` tabulated on a configuration grid, estimates by
  the distance-weighted (circular) mean of the nearest table entries;
  ``lookup_table_bytes`` gives its memory as the number of degrees of freedom grows.
* ``pool_segments`` / ``unpool_segments`` turn ``(n_frames, n_seg, ...)`` arrays into
  samples and back.

Angles are radians everywhere; the error measures live in ``snakelab.metrics``.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
from scipy.interpolate import RBFInterpolator
from scipy.spatial import cKDTree
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.decomposition import PCA
from sklearn.neighbors import NearestNeighbors
from sklearn.utils.validation import check_is_fitted

from . import kinematics
from ._checks import as_float_array, check_positive_int
from ._files import atomic_write, atomic_write_text, json_default
from .metrics import finite_median, median_rotational_error_deg, wrap_angle

KERNELS = ("thin_plate_spline", "multiquadric", "inverse_multiquadric", "inverse_quadratic",
           "gaussian", "linear", "cubic", "quintic")
"""RBF kernels of ``scipy.interpolate.RBFInterpolator`` (the paper lists Gaussian,
multiquadric, linear, cubic and thin-plate splines)."""

SCALE_INVARIANT_KERNELS = ("thin_plate_spline", "linear", "cubic", "quintic")
"""Kernels that do not need the shape parameter ``epsilon``."""

TARGETS = ("euler", "sincos", "rotation")
"""What the RBF regresses: the angles (paper), their (cos, sin) pairs, or R's entries."""

SCALINGS = ("none", "standardize", "whiten")
"""Feature scaling: none (paper), z-score every descriptor bin before PCA, or whiten
the eigen-features (unit variance per component)."""

_FORMAT_VERSION = 1

DEFAULT_GRID_STEP = float(np.radians(3.0))
"""Default look-up-table grid spacing: 3 deg [rad]."""


# ====================================================================== angles and pooling

def pool_segments(H, E=None):
    """Pool ``(n_frames, n_seg, d)`` descriptors (and ``(n_frames, n_seg, 3)`` targets)
    into samples, as the paper does: every segment of every frame is one sample.

    Returns ``(H_pooled (n_frames*n_seg, d), E_pooled (n_frames*n_seg, 3) or None,
    segments (n_frames*n_seg,) int)``; row ``i * n_seg + k`` is segment ``k`` of frame
    ``i``. ``unpool_segments`` inverts it.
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
    """Inverse of ``pool_segments``: ``(n_frames*n_seg, k)`` rows -> ``(n_frames, n_seg, k)``."""
    n_segments = check_positive_int(n_segments, "n_segments")
    Y = np.asarray(Y)
    if Y.ndim != 2 or Y.shape[0] % n_segments:
        raise ValueError(f"Y must have shape (n_frames * {n_segments}, k), got {Y.shape}")
    return Y.reshape(Y.shape[0] // n_segments, n_segments, Y.shape[1])


def _encode_targets(E: np.ndarray, target: str) -> np.ndarray:
    """Euler angles ``(n, 3)`` -> the values the RBF interpolates."""
    if target == "euler":
        return E
    if target == "sincos":
        return np.stack([np.cos(E), np.sin(E)], axis=-1).reshape(E.shape[0], 6)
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
    """The RBF's outputs -> Euler angles ``(n, 3)`` in ``(-pi, pi]`` (finite rows only)."""
    if target == "euler":
        return wrap_angle(Y)
    if target == "sincos":
        Y = Y.reshape(Y.shape[0], 3, 2)
        return np.arctan2(Y[..., 1], Y[..., 0])
    R = _nearest_rotation(Y.reshape(Y.shape[0], 3, 3))
    return kinematics.euler_zyx(R)


# ====================================================================== shared checks

def _check_n_components(n_components):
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


def _pca_n_components(n_comp):
    """sklearn's PCA argument: a variance fraction of 1.0 (or None) keeps every component."""
    if n_comp is None or (isinstance(n_comp, float) and n_comp == 1.0):
        return None
    return n_comp


def _check_rbf_params(kernel, epsilon, smoothing, degree, neighbors, prefix=""):
    if kernel not in KERNELS:
        raise ValueError(f"{prefix}kernel must be one of {KERNELS}, got {kernel!r}")
    if epsilon is not None and (not np.isscalar(epsilon) or not np.isfinite(epsilon)
                                or epsilon <= 0):
        raise ValueError(f"{prefix}epsilon must be None or a positive float, got {epsilon!r}")
    if not np.isscalar(smoothing) or not np.isfinite(smoothing) or smoothing < 0:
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


def _fit_rbf(nodes, values, kernel, epsilon, smoothing, degree, neighbors):
    """``RBFInterpolator`` with this module's defaults; returns ``(rbf, epsilon_used)``."""
    eps = epsilon
    if eps is None:
        eps = 1.0 if kernel in SCALE_INVARIANT_KERNELS else _default_epsilon(nodes)
    with warnings.catch_warnings():
        # degree below the kernel's minimum is a documented, deliberate choice here
        warnings.filterwarnings("ignore", message=".*degree.*should not be below.*")
        rbf = RBFInterpolator(nodes, values, kernel=kernel, epsilon=float(eps),
                              smoothing=float(smoothing), degree=degree, neighbors=neighbors)
    return rbf, float(eps)


def _rbf_state(rbf: RBFInterpolator, prefix: str) -> tuple[dict, dict]:
    """Arrays and JSON-able scalars that rebuild ``rbf`` exactly (see ``_rbf_restore``)."""
    arrays = {f"{prefix}y": rbf.y, f"{prefix}d": rbf.d, f"{prefix}smoothing": rbf.smoothing,
              f"{prefix}powers": rbf.powers}
    meta = {"kernel": rbf.kernel, "epsilon": float(rbf.epsilon),
            "neighbors": None if rbf.neighbors is None else int(rbf.neighbors),
            "d_shape": list(rbf.d_shape)}
    if rbf.neighbors is None:
        arrays[f"{prefix}shift"] = rbf._shift
        arrays[f"{prefix}scale"] = rbf._scale
        arrays[f"{prefix}coeffs"] = rbf._coeffs
    return arrays, meta


def _rbf_restore(arrays: dict, meta: dict, prefix: str) -> RBFInterpolator:
    """Rebuild a fitted ``RBFInterpolator`` from ``_rbf_state`` output.

    Uses the interpolator's own state protocol (``__setstate__``, what pickling uses) fed
    with the stored coefficients, so predictions are bit-identical and nothing is
    re-solved; if this SciPy's state layout differs, the interpolator is refitted from the
    stored nodes (same nodes, values and parameters, hence the same interpolant).
    """
    y, d = arrays[f"{prefix}y"], arrays[f"{prefix}d"]
    smoothing, powers = arrays[f"{prefix}smoothing"], arrays[f"{prefix}powers"]
    neighbors = meta["neighbors"]
    try:
        rbf = RBFInterpolator.__new__(RBFInterpolator)
        head = (y, d, tuple(meta["d_shape"]), np.dtype(np.float64), neighbors, smoothing,
                meta["kernel"], float(meta["epsilon"]), powers)
        tail = ((arrays[f"{prefix}shift"], arrays[f"{prefix}scale"], arrays[f"{prefix}coeffs"])
                if neighbors is None else (cKDTree(y),))
        rbf.__setstate__((head, tail))
        rbf(y[:1])  # smoke-evaluate: raises if the layout is not what this SciPy expects
        return rbf
    except (TypeError, ValueError, AttributeError, KeyError):
        degree = int(powers.sum(axis=1).max()) if powers.size else -1
        return RBFInterpolator(y, d.reshape((d.shape[0],) + tuple(meta["d_shape"])),
                               kernel=meta["kernel"], epsilon=float(meta["epsilon"]),
                               smoothing=smoothing, degree=degree, neighbors=neighbors)


def _paths(path) -> tuple[Path, Path]:
    path = Path(path)
    stem = path.with_suffix("") if path.suffix in (".npz", ".json") else path
    return stem.with_name(stem.name + ".npz"), stem.with_name(stem.name + ".json")


# ====================================================================== the paper's estimator

class ConfigurationEstimator(RegressorMixin, BaseEstimator):
    """Stereo descriptors -> ZYX Euler angles: PCA eigen-features, then an RBF inverse map.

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
        RBF smoothing (0 interpolates the training samples exactly, as in eq. 13).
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
        What the RBF regresses: the three angles (paper), ``(cos, sin)`` of each angle
        (6 outputs, back with atan2: no jump at +-180 deg), or the nine entries of R
        (projected back to the nearest rotation, then ZYX Euler angles).
    scaling : {"none", "standardize", "whiten"}, default "none"
        Feature scaling for the Euclidean RBF: none (paper: the PCA projection as is),
        z-score each descriptor bin before PCA, or whiten the eigen-features.

    Attributes (after ``fit``)
    --------------------------
    n_features_in_, n_components_ (kept eigen-features), explained_variance_ratio_,
    mean_ (PCA centre c), components_ (b x d, the rows of E^T), feature_mean_ and
    feature_scale_ (the standardize step), component_scale_ (whitening), rbf_
    (the fitted ``RBFInterpolator``), epsilon_ (shape parameter used), n_train_ (samples
    used), n_skipped_ (NaN rows skipped); with ``per_segment=True``: segments_ (segment
    indices), estimators_ (one fitted pooled estimator per segment, holding the
    attributes above) and n_components_ (an int array, one per segment).

    ``predict`` returns angles in ``(-pi, pi]``; ``score`` is the *negative* overall median
    rotational error in degrees (higher is better, as scikit-learn's model selection expects).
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

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True
        tags.target_tags.multi_output = True
        return tags

    # ------------------------------------------------------------------ validation
    def _validate_params(self):
        _check_n_components(self.n_components)
        _check_rbf_params(self.kernel, self.epsilon, self.smoothing, self.degree, self.neighbors)
        if not isinstance(self.per_segment, (bool, np.bool_)):
            raise TypeError(f"per_segment must be True or False, got {self.per_segment!r}")
        if self.target not in TARGETS:
            raise ValueError(f"target must be one of {TARGETS}, got {self.target!r}")
        if self.scaling not in SCALINGS:
            raise ValueError(f"scaling must be one of {SCALINGS}, got {self.scaling!r}")

    @staticmethod
    def _as_samples(H, E=None, segments=None):
        """Accept ``(n, d)`` or ``(n_frames, n_seg, d)``; return pooled 2-D arrays."""
        H = as_float_array(H, "H", finite=False)
        if np.any(np.isinf(H)):
            raise ValueError("H must not contain inf (use NaN for a missing segment)")
        if H.ndim == 3:
            if segments is not None:
                raise ValueError("segments must be None when H is (n_frames, n_seg, d): "
                                 "the segment is H's second axis")
            if E is not None:
                E = as_float_array(E, "E", finite=False)
                if E.shape != H.shape[:2] + (3,):
                    raise ValueError(f"E must have shape {H.shape[:2] + (3,)} to match H "
                                     f"{H.shape}, got {E.shape}")
            Hp, Ep, seg = pool_segments(H, E)
            return Hp, Ep, seg, H.shape[:2]
        if H.ndim != 2:
            raise ValueError("H must have shape (n_samples, d) or (n_frames, n_seg, d), "
                             f"got {H.shape}")
        if E is not None:
            E = as_float_array(E, "E", finite=False)
            if E.shape != (H.shape[0], 3):
                raise ValueError(f"E must have shape ({H.shape[0]}, 3) (ZYX Euler angles in "
                                 f"rad) to match H {H.shape}, got {E.shape}")
        if segments is not None:
            segments = np.asarray(segments)
            if segments.shape != (H.shape[0],) or not np.issubdtype(segments.dtype, np.integer):
                raise ValueError(f"segments must be {H.shape[0]} integer segment indices, "
                                 f"got shape {segments.shape} dtype {segments.dtype}")
        return H, E, segments, None

    # ------------------------------------------------------------------ fitting
    def fit(self, H, E, segments=None):
        """Learn PCA and the RBF inverse map from descriptors ``H`` and Euler targets ``E``.

        ``H``: ``(n, d)`` samples or ``(n_frames, n_seg, d)`` (pooled here); ``E``: the
        matching ``(n, 3)`` or ``(n_frames, n_seg, 3)`` angles in radians. Rows of ``H``
        with NaN are skipped. ``segments`` (``(n,)`` ints) is needed only for
        ``per_segment=True`` with 2-D input. Returns ``self``.
        """
        self._validate_params()
        H, E, segments, _ = self._as_samples(H, E, segments)
        self.n_features_in_ = H.shape[1]
        if self.per_segment:
            if segments is None:
                raise ValueError("per_segment=True needs H of shape (n_frames, n_seg, d) or "
                                 "segments= (one segment index per row)")
            self.segments_ = np.unique(segments)
            self.estimators_ = []
            for k in self.segments_:
                sub = clone(self).set_params(per_segment=False)
                try:
                    sub.fit(H[segments == k], E[segments == k])
                except ValueError as exc:
                    raise ValueError(f"segment {k}: {exc}") from exc
                self.estimators_.append(sub)
            self.n_components_ = np.array([e.n_components_ for e in self.estimators_])
            self.n_train_ = int(sum(e.n_train_ for e in self.estimators_))
            self.n_skipped_ = int(sum(e.n_skipped_ for e in self.estimators_))
            return self
        self._fit_pooled(H, E)
        return self

    def _fit_pooled(self, H, E):
        ok = np.all(np.isfinite(H), axis=1)
        if not np.all(np.isfinite(E[ok])):
            raise ValueError("E must be finite (ZYX Euler angles in rad) for every row whose "
                             "descriptor is finite")
        Hk, Ek = H[ok], E[ok]
        n, d = Hk.shape
        n_comp = _check_n_components(self.n_components)
        need = max(3, (n_comp if isinstance(n_comp, int) else 1) + 2)
        if n < need:
            raise ValueError(f"fit needs at least {need} samples with finite descriptors, "
                             f"got {n} (of {H.shape[0]})")
        if isinstance(n_comp, int) and n_comp > min(n, d):
            raise ValueError(f"n_components={n_comp} must be <= min(n_samples, n_features) = "
                             f"{min(n, d)}")
        if self.scaling == "standardize":
            self.feature_mean_ = Hk.mean(axis=0)
            std = Hk.std(axis=0)
            self.feature_scale_ = np.where(std > 1e-12 * max(1.0, float(std.max())), std, 1.0)
        else:
            self.feature_mean_ = np.zeros(d)
            self.feature_scale_ = np.ones(d)
        X = (Hk - self.feature_mean_) / self.feature_scale_
        pca = PCA(n_components=_pca_n_components(n_comp), svd_solver="full").fit(X)
        self.mean_ = pca.mean_
        self.components_ = pca.components_
        self.explained_variance_ratio_ = pca.explained_variance_ratio_
        self.n_components_ = int(pca.n_components_)
        if self.scaling == "whiten":
            sd = np.sqrt(pca.explained_variance_)
            self.component_scale_ = np.where(sd > 0, sd, 1.0)
        else:
            self.component_scale_ = np.ones(self.n_components_)
        L = self._project(Hk)
        self.rbf_, self.epsilon_ = _fit_rbf(L, _encode_targets(Ek, self.target), self.kernel,
                                            self.epsilon, self.smoothing, self.degree,
                                            self.neighbors)
        self.n_train_ = int(n)
        self.n_skipped_ = int(H.shape[0] - n)

    def _project(self, H):
        """Eigen-features ``E^T (H - c)`` (eq. 11) of finite rows, after the chosen scaling."""
        X = (H - self.feature_mean_) / self.feature_scale_
        return ((X - self.mean_) @ self.components_.T) / self.component_scale_

    # ------------------------------------------------------------------ inference
    def _check_predict_input(self, H, segments):
        check_is_fitted(self, "n_features_in_")
        H, _, segments, frame_shape = self._as_samples(H, None, segments)
        if H.shape[1] != self.n_features_in_:
            raise ValueError(f"H has {H.shape[1]} features per sample, the estimator was "
                             f"fitted with {self.n_features_in_}")
        return H, segments, frame_shape

    def transform(self, H, segments=None):
        """Eigen-features of ``H`` (``(n, d)`` -> ``(n, b)``, or per frame for 3-D input);
        NaN rows stay NaN. Pooled models only (per-segment models differ in ``b``)."""
        if self.per_segment:
            raise ValueError("transform is defined for per_segment=False only (each "
                             "per-segment model has its own eigen-space; use estimators_[k])")
        H, _, frame_shape = self._check_predict_input(H, segments)
        out = np.full((H.shape[0], self.n_components_), np.nan)
        ok = np.all(np.isfinite(H), axis=1)
        if np.any(ok):
            out[ok] = self._project(H[ok])
        return out if frame_shape is None else out.reshape(frame_shape + (-1,))

    def predict(self, H, segments=None):
        """ZYX Euler angles (rad, in ``(-pi, pi]``) for descriptors ``H``.

        ``(n, d)`` -> ``(n, 3)``; ``(n_frames, n_seg, d)`` -> ``(n_frames, n_seg, 3)``.
        Rows with NaN descriptors give NaN rows.
        """
        H, segments, frame_shape = self._check_predict_input(H, segments)
        out = np.full((H.shape[0], 3), np.nan)
        if self.per_segment:
            if segments is None:
                raise ValueError("per_segment=True needs H of shape (n_frames, n_seg, d) or "
                                 "segments= (one segment index per row)")
            unknown = np.setdiff1d(np.unique(segments), self.segments_)
            if unknown.size:
                raise ValueError(f"segments {unknown.tolist()} were not seen in fit "
                                 f"(fitted: {self.segments_.tolist()})")
            for k, est in zip(self.segments_, self.estimators_, strict=True):
                rows = segments == k
                if np.any(rows):
                    out[rows] = est.predict(H[rows])
        else:
            ok = np.all(np.isfinite(H), axis=1)
            if np.any(ok):
                out[ok] = _decode_targets(self.rbf_(self._project(H[ok])), self.target)
        return out if frame_shape is None else out.reshape(frame_shape + (3,))

    def score(self, H, E, segments=None):
        """Negative overall median rotational error in degrees (higher is better)."""
        E = as_float_array(E, "E", finite=False)
        return -median_rotational_error_deg(self.predict(H, segments), E)

    # ------------------------------------------------------------------ persistence
    def _state(self, prefix=""):
        arrays = {f"{prefix}{name}": getattr(self, name) for name in
                  ("feature_mean_", "feature_scale_", "mean_", "components_",
                   "explained_variance_ratio_", "component_scale_")}
        rbf_arrays, rbf_meta = _rbf_state(self.rbf_, f"{prefix}rbf_")
        arrays.update(rbf_arrays)
        meta = {"n_components_": self.n_components_, "epsilon_": self.epsilon_,
                "n_train_": self.n_train_, "n_skipped_": self.n_skipped_, "rbf": rbf_meta}
        return arrays, meta

    def _set_state(self, arrays, meta, prefix=""):
        for name in ("feature_mean_", "feature_scale_", "mean_", "components_",
                     "explained_variance_ratio_", "component_scale_"):
            setattr(self, name, arrays[f"{prefix}{name}"])
        self.n_features_in_ = int(self.components_.shape[1])
        self.n_components_ = int(meta["n_components_"])
        self.epsilon_ = float(meta["epsilon_"])
        self.n_train_ = int(meta["n_train_"])
        self.n_skipped_ = int(meta["n_skipped_"])
        self.rbf_ = _rbf_restore(arrays, meta["rbf"], f"{prefix}rbf_")

    def nbytes(self) -> int:
        """Bytes of the learned arrays (PCA, scaling, RBF nodes, values and coefficients):
        what ``save`` writes, the estimator's memory beside a look-up table's."""
        check_is_fitted(self, "n_features_in_")
        models = self.estimators_ if self.per_segment else [self]
        return int(sum(a.nbytes for m in models for a in m._state()[0].values()))

    def save(self, path) -> tuple[Path, Path]:
        """Write the fitted estimator as ``<path>.npz`` (arrays) + ``<path>.json`` (params).

        No pickle: PCA centre/components, scaling and the RBF's nodes, values and
        coefficients are plain arrays; ``load`` rebuilds an estimator whose predictions
        are identical. Writes are atomic. Returns the two paths.
        """
        check_is_fitted(self, "n_features_in_")
        npz_path, json_path = _paths(path)
        npz_path.parent.mkdir(parents=True, exist_ok=True)
        if self.per_segment:
            arrays, metas = {"segments_": self.segments_}, []
            for k, est in zip(self.segments_, self.estimators_, strict=True):
                a, m = est._state(prefix=f"seg{int(k)}/")
                arrays.update(a)
                metas.append(m)
            fitted = {"segments": [int(k) for k in self.segments_], "models": metas,
                      "n_train_": self.n_train_, "n_skipped_": self.n_skipped_}
        else:
            arrays, fitted = self._state()
        manifest = {"format": "snakelab.ConfigurationEstimator", "version": _FORMAT_VERSION,
                    "params": self.get_params(), "fitted": fitted}
        atomic_write(npz_path, lambda fh: np.savez(fh, **arrays))
        atomic_write_text(json_path, json.dumps(manifest, indent=1, default=json_default))
        return npz_path, json_path

    @classmethod
    def load(cls, path) -> ConfigurationEstimator:
        """Rebuild an estimator written by ``save`` (path with or without the suffix)."""
        npz_path, json_path = _paths(path)
        try:
            manifest = json.loads(json_path.read_text())
        except FileNotFoundError:
            raise FileNotFoundError(f"no estimator manifest at {json_path}") from None
        if manifest.get("format") != "snakelab.ConfigurationEstimator":
            raise ValueError(f"{json_path} is not a saved ConfigurationEstimator")
        if manifest.get("version") != _FORMAT_VERSION:
            raise ValueError(f"{json_path} has format version {manifest.get('version')}, "
                             f"this snakelab reads version {_FORMAT_VERSION}")
        with np.load(npz_path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        est = cls(**manifest["params"])
        fitted = manifest["fitted"]
        if est.per_segment:
            est.segments_ = arrays["segments_"]
            est.estimators_ = []
            for k, m in zip(fitted["segments"], fitted["models"], strict=True):
                sub = cls(**{**manifest["params"], "per_segment": False})
                sub._set_state(arrays, m, prefix=f"seg{k}/")
                est.estimators_.append(sub)
            est.n_features_in_ = est.estimators_[0].n_features_in_
            est.n_components_ = np.array([e.n_components_ for e in est.estimators_])
            est.n_train_, est.n_skipped_ = int(fitted["n_train_"]), int(fitted["n_skipped_"])
        else:
            est._set_state(arrays, fitted)
        return est


# ====================================================================== the predecessor

def lookup_table_bytes(n_dof: int, grid_step, span, n_features: int,
                       itemsize: int = 8) -> int:
    """Bytes of a full look-up table over ``n_dof`` configuration coordinates.

    A grid with step ``grid_step`` (rad) over a range ``span`` (rad; a scalar for every
    coordinate or one value per coordinate) has ``floor(span / step) + 1`` nodes per axis;
    each entry stores ``n_features`` eigen-features and its ``n_dof`` coordinates as
    ``itemsize``-byte floats. This is the paper's argument against the table (Sec. III):
    it grows as ``(span/step)^n_dof``.
    """
    n_dof = check_positive_int(n_dof, "n_dof")
    n_features = check_positive_int(n_features, "n_features")
    if not np.isscalar(grid_step) or not np.isfinite(grid_step) or grid_step <= 0:
        raise ValueError(f"grid_step must be a positive angle in rad, got {grid_step!r}")
    spans = np.broadcast_to(np.asarray(span, dtype=float), (n_dof,)) if np.ndim(span) == 0 \
        else np.asarray(span, dtype=float)
    if spans.shape != (n_dof,) or not np.all(np.isfinite(spans)) or np.any(spans < 0):
        raise ValueError(f"span must be a non-negative angle in rad or {n_dof} of them, "
                         f"got {span!r}")
    per_axis = np.floor(spans / grid_step + 1e-9).astype(np.int64) + 1
    return int(np.prod(per_axis, dtype=object) * (n_features + n_dof) * itemsize)


class LookupTableEstimator(BaseEstimator):
    """The predecessor ([20]): tabulated forward map, nearest-neighbour look-up.

    ``fit(H, C)`` projects descriptors to eigen-features ``L`` (PCA as in
    ``ConfigurationEstimator``), learns the forward map ``G: C -> L`` (eq. 10) with an RBF,
    evaluates ``G`` on a grid over the configuration coordinates ``C`` (``(n, q)``, rad;
    the three Euler angles for the paper's pooled problem, or ``[theta_L, delta]`` for the
    predecessor's single 2-DOF segment) and stores the table. ``predict(H)`` finds the
    ``n_neighbors`` table entries nearest to ``L`` and returns the inverse-distance-weighted
    mean of their configurations (circular mean, so angles average across +-pi).

    Parameters
    ----------
    n_components : PCA size, as in ``ConfigurationEstimator`` (default 0.85).
    grid_step : float, default radians(3)
        Grid spacing in every coordinate [rad].
    n_neighbors : int, default 4
        Table entries averaged per estimate.
    max_distance : float or None, default 1.5
        Keep only grid nodes within ``max_distance * grid_step`` of a training
        configuration (the forward map is not trusted far from the data); None keeps
        the whole bounding box.
    kernel, epsilon, smoothing, degree, neighbors :
        The forward RBF (see ``ConfigurationEstimator``); the default interpolates the
        training samples exactly (``smoothing=0``), which on the standard benchmark was
        also more accurate than smoothing.
    max_entries : int, default 2_000_000
        Refuse to build a table with more grid nodes than this (memory guard).

    Attributes: n_features_in_, mean_, components_, n_components_, grid_axes_ (list of
    per-coordinate grids), table_configs_ (m, q), table_features_ (m, b), table_bytes_,
    full_table_entries_ (nodes of the unpruned box), forward_ (RBF of G).
    """

    def __init__(self, n_components=0.85, grid_step=DEFAULT_GRID_STEP, n_neighbors=4,
                 max_distance=1.5, kernel="thin_plate_spline", epsilon=None, smoothing=0.0,
                 degree=1, neighbors=None, max_entries=2_000_000):
        self.n_components = n_components
        self.grid_step = grid_step
        self.n_neighbors = n_neighbors
        self.max_distance = max_distance
        self.kernel = kernel
        self.epsilon = epsilon
        self.smoothing = smoothing
        self.degree = degree
        self.neighbors = neighbors
        self.max_entries = max_entries

    def _validate_params(self):
        _check_n_components(self.n_components)
        _check_rbf_params(self.kernel, self.epsilon, self.smoothing, self.degree, self.neighbors)
        step = self.grid_step
        if not np.isscalar(step) or not np.isfinite(step) or step <= 0:
            raise ValueError(f"grid_step must be a positive angle in rad, got {self.grid_step!r}")
        check_positive_int(self.n_neighbors, "n_neighbors")
        check_positive_int(self.max_entries, "max_entries")
        if self.max_distance is not None and (not np.isscalar(self.max_distance)
                                              or not self.max_distance > 0):
            raise ValueError(f"max_distance must be None or > 0 (grid steps), got "
                             f"{self.max_distance!r}")

    def fit(self, H, C):
        """Fit PCA and the forward map on descriptors ``H`` ``(n, d)`` and configurations
        ``C`` ``(n, q)`` (rad), then tabulate ``G`` on the grid. Returns ``self``."""
        self._validate_params()
        H = as_float_array(H, "H", finite=False)
        C = as_float_array(C, "C", finite=False)
        if H.ndim != 2:
            raise ValueError(f"H must have shape (n_samples, d), got {H.shape}")
        if C.ndim == 1:
            C = C[:, None]
        if C.ndim != 2 or C.shape[0] != H.shape[0]:
            raise ValueError(f"C must have shape ({H.shape[0]}, q) (configuration coordinates "
                             f"in rad), got {C.shape}")
        ok = np.all(np.isfinite(H), axis=1)
        if not np.all(np.isfinite(C[ok])):
            raise ValueError("C must be finite for every row whose descriptor is finite")
        Hk, Ck = H[ok], C[ok]
        if Hk.shape[0] < 4:
            raise ValueError("fit needs at least 4 samples with finite descriptors, "
                             f"got {Hk.shape[0]}")
        self.n_features_in_ = H.shape[1]
        n_comp = _check_n_components(self.n_components)
        pca = PCA(n_components=_pca_n_components(n_comp), svd_solver="full").fit(Hk)
        self.mean_, self.components_ = pca.mean_, pca.components_
        self.n_components_ = int(pca.n_components_)
        L = (Hk - self.mean_) @ self.components_.T
        q = Ck.shape[1]
        step = float(self.grid_step)
        lo, hi = Ck.min(axis=0), Ck.max(axis=0)
        self.grid_axes_ = [np.arange(lo[j], hi[j] + step / 2, step) for j in range(q)]
        self.full_table_entries_ = int(np.prod([len(a) for a in self.grid_axes_], dtype=float))
        if self.full_table_entries_ > self.max_entries:
            raise ValueError(
                f"the look-up table would have {self.full_table_entries_} grid nodes over "
                f"{q} DOF at grid_step={step:.4g} rad (> max_entries={self.max_entries}); "
                "increase grid_step or max_entries -- this growth is why the paper drops the table")
        grid = np.stack(np.meshgrid(*self.grid_axes_, indexing="ij"), -1).reshape(-1, q)
        if self.max_distance is not None:
            dist, _ = cKDTree(Ck).query(grid, k=1)
            grid = grid[dist <= self.max_distance * step]
        self.forward_, self.epsilon_ = _fit_rbf(Ck, L, self.kernel, self.epsilon,
                                                self.smoothing, self.degree, self.neighbors)
        feats = np.empty((grid.shape[0], self.n_components_))
        for i in range(0, grid.shape[0], 20_000):
            feats[i:i + 20_000] = self.forward_(grid[i:i + 20_000])
        self.table_configs_ = grid
        self.table_features_ = feats
        self.table_bytes_ = int(grid.nbytes + feats.nbytes)
        k = min(self.n_neighbors, grid.shape[0])
        self.nn_ = NearestNeighbors(n_neighbors=k).fit(feats)
        return self

    def predict(self, H):
        """Configurations ``(n, q)`` (rad) for descriptors ``H`` ``(n, d)``; NaN rows -> NaN."""
        check_is_fitted(self, "table_features_")
        H = as_float_array(H, "H", finite=False)
        if H.ndim != 2 or H.shape[1] != self.n_features_in_:
            raise ValueError(f"H must have shape (n, {self.n_features_in_}), got {H.shape}")
        q = self.table_configs_.shape[1]
        out = np.full((H.shape[0], q), np.nan)
        ok = np.all(np.isfinite(H), axis=1)
        if np.any(ok):
            L = (H[ok] - self.mean_) @ self.components_.T
            dist, idx = self.nn_.kneighbors(L)
            w = 1.0 / (dist + 1e-12)
            w /= w.sum(axis=1, keepdims=True)
            conf = self.table_configs_[idx]  # (m, k, q)
            s = np.einsum("mk,mkq->mq", w, np.sin(conf))
            c = np.einsum("mk,mkq->mq", w, np.cos(conf))
            out[ok] = np.arctan2(s, c)
        return out

    def score(self, H, C):
        """Negative overall median wrapped absolute error in degrees (all coordinates)."""
        C = as_float_array(C, "C", finite=False)
        C = C[:, None] if C.ndim == 1 else C
        err = np.abs(wrap_angle(self.predict(H) - C))
        return -float(np.degrees(finite_median(err)))
