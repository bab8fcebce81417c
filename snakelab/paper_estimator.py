"""The paper's estimator: PCA eigen-features, then one RBF inverse map (Sec. IV-C, IV-D, V).

One job: ``PaperEstimator`` maps stereo descriptors to ZYX Euler angles as the paper does.
Every segment of every frame is one sample (Sec. V; ``per_segment=True`` fits one model
per segment instead), the eigen-features ``L = E^T (H - c)`` (eq. 11) come from
``sklearn.decomposition.PCA``, and ``scipy.interpolate.RBFInterpolator`` is the inverse
map ``e = G^-1(L)`` (eqs. 12-15). The shared parameters and conventions are those of
``estimator_base.RBFEstimator``.

Examples
--------
>>> rng = np.random.default_rng(1)
>>> E = rng.uniform(-0.5, 0.5, (60, 3, 3))            # 60 frames, 3 segments
>>> H = np.tanh(E @ rng.normal(size=(3, 10)))          # (60, 3, 10) descriptors
>>> paper = PaperEstimator(n_components=5).fit(H, E)
>>> paper.transform(H[:2]).shape, paper.n_train_, paper.predict(H[:2]).shape
((2, 3, 5), 180, (2, 3, 3))
"""

from __future__ import annotations

from numbers import Integral

import numpy as np
from sklearn.base import clone
from sklearn.decomposition import PCA
from sklearn.preprocessing import StandardScaler
from sklearn.utils._param_validation import Interval, RealNotInt
from sklearn.utils.validation import check_is_fitted, validate_data

from .eigen_rbf import TooFewSamplesError, check_n_components, distinct_samples, fit_rbf, make_pca
from .estimator_base import (
    PROBE_ROWS,
    RBFEstimator,
    decode_targets,
    encode_targets,
    resolve_target,
)
from .partitioned_rbf import rbf_nbytes

__all__ = ["PaperEstimator"]


class PaperEstimator(RBFEstimator):
    """Stereo descriptors -> ZYX Euler angles, the paper's way: pooled samples, PCA, one RBF.

    The parameters listed without a description, the input layouts and the conventions
    of ``predict`` and ``score`` are those of ``estimator_base.RBFEstimator``.

    Parameters
    ----------
    n_components : float in (0, 1], int >= 1 or None, default 0.85
        PCA size (the paper's best: 80-85 % of the variance).
    kernel : str, default "thin_plate_spline"
    epsilon : float > 0 or None, default None
    smoothing : float >= 0, default 0.0
    degree : int >= -1 or None, default 1
    neighbors : int >= 1 or None, default None
    per_segment : bool, default False
        False pools every segment of every frame (the paper); True fits one model per
        segment (by ``X``'s second axis, or ``segments=`` for 2-D ``X``).
    target : {"auto", "euler", "sincos", "rotation"}, default "euler"
    scaling : {"none", "standardize", "whiten"}, default "none"
    cell_size : int >= 1 or None, default None
    local_size : int >= cell_size, default 1000
    random_state : int >= 0, default 0

    Attributes
    ----------
    n_features_in_ : int
        Descriptor length ``d``.
    n_outputs_ : int
        Angles per sample ``k``.
    outputs_2d_ : bool
        Whether ``y`` was 2-D in ``fit`` (``predict`` returns the same layout).
    n_components_ : int or numpy.ndarray
        Eigen-features kept ``b`` (one per model with ``per_segment=True``).
    n_train_, n_skipped_ : int
        Samples used, and NaN rows skipped.
    scaler_, pca_, mean_, components_, explained_variance_ratio_, rbf_, epsilon_
        Pooled: the scaling, the eigen-space (eq. 11) and its aliases, the inverse map
        and its shape parameter.
    segments_, estimators_ : numpy.ndarray, list of PaperEstimator
        ``per_segment=True``: segment indices and one fitted pooled model each.

    Examples
    --------
    >>> p = PaperEstimator().get_params()
    >>> p["n_components"], p["kernel"], p["cell_size"]
    (0.85, 'thin_plate_spline', None)
    """

    cascade = False
    """Which of snakelab's two RBF estimators this is (the cascade's is True)."""

    _parameter_constraints: dict = {
        **RBFEstimator._parameter_constraints,
        "n_components": [Interval(RealNotInt, 0, 1, closed="right"), Interval(Integral, 1, None, closed="left"),
                         None],
        "per_segment": ["boolean"],
    }

    def __init__(self, n_components=0.85, kernel="thin_plate_spline", epsilon=None, smoothing=0.0, degree=1,
                 neighbors=None, per_segment=False, target="euler", scaling="none", cell_size=None,
                 local_size=1000, random_state=0):
        super().__init__(n_components=n_components, kernel=kernel, epsilon=epsilon, smoothing=smoothing,
                         degree=degree, neighbors=neighbors, target=target, scaling=scaling,
                         cell_size=cell_size, local_size=local_size, random_state=random_state)
        self.per_segment = per_segment

    # ------------------------------------------------------------------ input
    def _rows(self, X, segments, *, y=None, fit: bool = False):
        """``X`` (and ``y``) as checked rows, the segment of each row, and the frame shape."""
        Xp, yp, frame_shape = self._frame_rows(X, y)
        if frame_shape is not None:
            if segments is not None:
                raise ValueError("segments must be None when X is (n_frames, n_seg, d): the segment "
                                 "is X's second axis")
            segments = np.tile(np.arange(frame_shape[1]), frame_shape[0])
        fitted = None
        if fit:
            Xp, yp, fitted = self._fit_arrays(Xp, yp)
            if resolve_target(self.target, yp.shape[1]) == "rotation" and yp.shape[1] != 3:
                raise ValueError(f"target='rotation' needs y with 3 columns (ZYX Euler angles "
                                 f"[alpha, beta, gamma] in rad), got {yp.shape[1]}")
            fitted["n_outputs_"] = int(yp.shape[1])
        else:
            check_is_fitted(self)
            Xp = (validate_data(self, Xp, reset=False, skip_check_array=True) if frame_shape
                  else validate_data(self, Xp, reset=False, dtype=np.float64, ensure_all_finite="allow-nan"))
        if segments is not None:
            segments = np.asarray(segments)
            if segments.shape != (Xp.shape[0],) or not np.issubdtype(segments.dtype, np.integer):
                raise ValueError(f"segments must be {Xp.shape[0]} integer segment indices, got shape "
                                 f"{segments.shape} dtype {segments.dtype}")
        if self.per_segment and segments is None:
            raise ValueError("per_segment=True needs X of shape (n_frames, n_seg, d) or "
                             "segments= (one segment index per row)")
        return Xp, yp, segments, frame_shape, fitted

    # ------------------------------------------------------------------ fitting
    def fit(self, X, y, segments=None, geometry=None):
        """Learn the eigen-space(s) and RBF inverse map(s) from descriptors ``X`` and angles ``y``.

        Parameters
        ----------
        X : array_like, shape (n_samples, d) or (n_frames, n_seg, d)
            Descriptors; rows with NaN (segments not visible) are skipped.
        y : array_like, shape (n_samples, k), (n_samples,) or (n_frames, n_seg, k)
            Angles [rad] (ZYX Euler angles: ``k = 3``); may be NaN where ``X`` is.
        segments : array_like of int, shape (n_samples,), optional
            Segment index per row, for ``per_segment=True`` with 2-D ``X``.
        geometry : array_like, optional
            Accepted and not used (the cascade's image geometry), so that both
            estimators take the same arguments.

        Returns
        -------
        PaperEstimator
            ``self``, fitted. If ``fit`` raises, the estimator keeps its previous fit.

        Raises
        ------
        ValueError
            Bad parameters or shapes, ``y`` None, complex or infinite input, NaN in ``y``
            where ``X`` is finite, ``y`` not in radians or without spread, too few samples,
            equal training descriptors with different angles and ``smoothing=0``, constant
            descriptors.

        Examples
        --------
        >>> PaperEstimator().fit(np.zeros((5, 2)), None)
        Traceback (most recent call last):
        ...
        ValueError: This PaperEstimator estimator requires y to be passed, but the target y is None.
        """
        self._check_params()
        X, y, segments, frame_shape, fitted = self._rows(X, segments, y=y, fit=True)
        if not self.per_segment:
            try:
                fitted.update(self._fit_pooled(X, y))
            except TooFewSamplesError as exc:  # a sample per frame and segment
                n_frames, per_frame = frame_shape if frame_shape else (X.shape[0], 1)
                raise ValueError(f"fit needs at least {-(-exc.needed // per_frame)} training frames, got "
                                 f"{n_frames} ({exc})") from exc
            self._commit(fitted)
            return self
        segs = np.unique(segments)
        subs = []
        for k in segs:
            sub = clone(self).set_params(per_segment=False)
            try:
                sub.fit(X[segments == k], y[segments == k])
            except ValueError as exc:
                raise ValueError(f"segment index {k}: {exc}") from exc
            subs.append(sub)
        fitted.update(segments_=segs, estimators_=subs, n_components_=np.array([e.n_components_ for e in subs]),
                      n_train_=int(sum(e.n_train_ for e in subs)), n_skipped_=int(sum(e.n_skipped_ for e in subs)))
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
            keep = distinct_samples(Xk, yk, np.flatnonzero(ok))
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
        rbf, eps = fit_rbf(pca.transform(Z), encode_targets(yk, resolve_target(self.target, y.shape[1])),
                           **self._rbf_options())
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
        >>> est = PaperEstimator(n_components=2).fit(rng.normal(size=(20, 4)), rng.normal(size=(20, 3)))
        >>> est.transform(np.full((1, 4), np.nan)).tolist()
        [[nan, nan]]
        """
        if self.per_segment:
            raise ValueError("transform is defined for per_segment=False only (each "
                             "per-segment model has its own eigen-space; use estimators_[k])")
        X, _, _, frame_shape, _ = self._rows(X, segments)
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
            Descriptors; rows with a NaN (segment not visible) give NaN angles.
        segments : array_like of int, shape (n_samples,), optional
            Segment index per row, for ``per_segment=True`` with 2-D ``X``.
        geometry : array_like, optional
            Accepted and not used (as in ``fit``).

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
        >>> est = PaperEstimator(n_components=3).fit(rng.normal(size=(30, 4)), rng.uniform(-1, 1, (30, 3)))
        >>> est.predict(rng.normal(size=(2, 4))).shape
        (2, 3)
        """
        X, _, segments, frame_shape, _ = self._rows(X, segments)
        out = np.full((X.shape[0], self.n_outputs_), np.nan)
        if self.per_segment:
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
                out[ok] = decode_targets(self.rbf_(self._eigen(X[ok])), resolve_target(self.target, self.n_outputs_))
        return self._shape_output(out, frame_shape)

    # ------------------------------------------------------------------ size and saving
    def nbytes(self) -> int:
        """Bytes of the learned arrays (scaling, PCA, RBF nodes, values and coefficients).

        The estimator's memory beside a look-up table's.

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
        >>> est = PaperEstimator(n_components=2).fit(rng.normal(size=(20, 4)), rng.normal(size=(20, 3)))
        >>> est.nbytes() > est.components_.nbytes + est.mean_.nbytes   # PCA and more
        True
        """
        check_is_fitted(self)
        if self.per_segment:
            return int(sum(e.nbytes() for e in self.estimators_))
        arrays = [v for v in vars(self.pca_).values() if isinstance(v, np.ndarray)]
        if self.scaler_ is not None:
            arrays += [v for v in vars(self.scaler_).values() if isinstance(v, np.ndarray)]
        return int(sum(a.nbytes for a in arrays) + rbf_nbytes(self.rbf_))

    def _probe_rows(self) -> np.ndarray:
        """Fixed descriptors near the training data (drawn in the eigen-space)."""
        sd = np.sqrt(self.pca_.explained_variance_)
        Z = self.pca_.inverse_transform(np.random.default_rng(0).standard_normal((PROBE_ROWS, sd.size)) * sd)
        return Z if self.scaler_ is None else self.scaler_.inverse_transform(Z)

    def _probe_call(self) -> tuple[tuple, dict]:
        if not self.per_segment:
            return (self._probe_rows(),), {}
        rows = [e._probe_rows() for e in self.estimators_]
        segments = np.repeat(self.segments_, [len(r) for r in rows])
        return (np.concatenate(rows),), {"segments": segments}
