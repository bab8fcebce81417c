"""The predecessor's estimator ([20], paper Sec. III): a tabulated forward map, looked up.

One job: the baseline the paper replaces. ``LookupTableEstimator`` learns the forward
map ``G: configuration -> eigen-features`` (eq. 10) with an RBF, evaluates it on a grid
over the configuration coordinates and stores that table; an estimate is the
distance-weighted (circular) mean of the table entries nearest to a descriptor's
eigen-features. ``lookup_table_bytes`` gives the table's memory as the number of degrees
of freedom grows: the paper's argument against it.

Examples
--------
>>> import numpy as np
>>> lookup_table_bytes(2, np.radians(3.0), np.radians(90.0), n_features=10)  # 31 x 31 nodes
92256
"""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
from scipy.spatial import cKDTree
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.neighbors import NearestNeighbors
from sklearn.utils._param_validation import Interval, RealNotInt
from sklearn.utils.validation import check_is_fitted, validate_data

from ._checks import check_positive_int
from .eigen_rbf import fit_rbf, make_pca
from .estimator_base import PROBE_ROWS, RBF_PARAMETER_CONSTRAINTS, AngleRegressorMixin

__all__ = ["DEFAULT_GRID_STEP", "LookupTableEstimator", "lookup_table_bytes"]

DEFAULT_GRID_STEP = float(np.radians(3.0))
"""Default look-up-table grid spacing: 3 deg [rad]."""

_CHUNK = 20_000


def _check_step(grid_step, name="grid_step"):
    if (isinstance(grid_step, bool) or not np.isscalar(grid_step) or not np.isreal(grid_step)
            or not np.isfinite(grid_step) or grid_step <= 0):
        raise ValueError(f"{name} must be a positive angle in rad, got {grid_step!r}")
    return float(grid_step)


def lookup_table_bytes(n_dof: int, grid_step, span, n_features: int, itemsize: int = 8) -> int:
    """Bytes of a full look-up table over ``n_dof`` configuration coordinates.

    A grid with step ``grid_step`` over a range ``span`` has ``floor(span / step) + 1``
    nodes per axis; each entry stores ``n_features`` eigen-features and its ``n_dof``
    coordinates. The table grows as ``(span / step) ** n_dof`` (Sec. III).

    Parameters
    ----------
    n_dof : int >= 1
        Configuration coordinates tabulated.
    grid_step : float > 0
        Grid spacing [rad].
    span : float >= 0 or sequence of n_dof floats
        Range of every coordinate [rad] (one value for all, or one per coordinate).
    n_features : int >= 1
        Eigen-features stored per entry.
    itemsize : int, default 8
        Bytes per stored number (float64).

    Returns
    -------
    int
        Bytes (a Python int: no overflow however large).

    Raises
    ------
    ValueError
        A non-positive step, a negative or wrongly sized span.
    TypeError
        Non-integer counts.

    Examples
    --------
    >>> step = np.radians(3.0)
    >>> lookup_table_bytes(1, step, np.radians(90.0), 10)   # 31 nodes x 11 numbers x 8 bytes
    2728
    >>> lookup_table_bytes(6, step, np.radians(90.0), 30) // 2 ** 30   # GiB for 6 DOF
    238
    """
    n_dof = check_positive_int(n_dof, "n_dof")
    n_features = check_positive_int(n_features, "n_features")
    itemsize = check_positive_int(itemsize, "itemsize")
    grid_step = _check_step(grid_step)
    spans = np.broadcast_to(np.asarray(span, dtype=float), (n_dof,)) if np.ndim(span) == 0 \
        else np.asarray(span, dtype=float)
    if spans.shape != (n_dof,) or not np.all(np.isfinite(spans)) or np.any(spans < 0):
        raise ValueError(f"span must be a non-negative angle in rad or {n_dof} of them, "
                         f"got {span!r}")
    per_axis = np.floor(spans / grid_step + 1e-9).astype(np.int64) + 1
    return int(np.prod(per_axis, dtype=object) * (n_features + n_dof) * itemsize)


class LookupTableEstimator(AngleRegressorMixin, RegressorMixin, BaseEstimator):
    """The predecessor ([20]): tabulated forward map, nearest-neighbour look-up.

    ``fit(X, y)`` projects descriptors ``X`` to eigen-features ``L`` (PCA as in
    ``paper_estimator.PaperEstimator``), learns the forward map ``G: y -> L`` (eq. 10) with an
    RBF, evaluates ``G`` on a grid over the configuration coordinates ``y``
    (``(n, q)`` or ``(n,)``, rad: the three Euler angles for the paper's pooled problem,
    or ``[theta_L, delta]`` for the predecessor's single 2-DOF segment) and stores the
    table. ``predict(X)`` finds the ``n_neighbors`` table entries nearest to ``L`` and
    returns the inverse-distance-weighted mean of their configurations (a circular
    mean, so angles average across +-pi). A multi-output scikit-learn regressor.

    Parameters
    ----------
    n_components : float in (0, 1], int >= 1 or None, default 0.85
        PCA size, as in ``estimator_base.RBFEstimator``.
    grid_step : float > 0, default radians(3)
        Grid spacing in every coordinate [rad].
    n_neighbors : int >= 1, default 4
        Table entries averaged per estimate.
    max_distance : float > 0 or None, default 1.5
        Keep only grid nodes within ``max_distance * grid_step`` of a training
        configuration (the forward map is not trusted far from the data); None keeps
        the whole bounding box.
    kernel : str, default "thin_plate_spline"
        The forward RBF's ``phi(r)``, one of ``eigen_rbf.KERNELS``.
    epsilon : float > 0 or None, default None
        The forward RBF's shape parameter; None: 1 for the scale-invariant kernels, else
        ``1 / (median distance from a node to its nearest neighbour)``.
    smoothing : float >= 0, default 0.0
        The forward RBF's smoothing. The default interpolates the training samples
        exactly, which on the standard benchmark was also more accurate than smoothing.
        Training samples with the same configuration are one node of the forward map,
        at the mean of their eigen-features.
    degree : int >= -1 or None, default 1
        Degree of the forward RBF's polynomial tail (None: SciPy's default).
    neighbors : int >= 1 or None, default None
        Fit the forward RBF locally over this many nearest nodes; None solves the
        global dense system.
    max_entries : int >= 1, default 2_000_000
        Refuse to build a table with more grid nodes than this (memory guard).

    Attributes
    ----------
    n_features_in_ : int
        Descriptor length.
    outputs_2d_ : bool
        Whether ``y`` was 2-D in ``fit``.
    pca_ : sklearn.decomposition.PCA
        The eigen-space; ``mean_``, ``components_`` and ``n_components_`` are its.
    forward_ : scipy.interpolate.RBFInterpolator
        ``G``, configurations -> eigen-features.
    epsilon_ : float
        The forward RBF's shape parameter.
    grid_axes_ : list of numpy.ndarray
        The grid of each coordinate.
    table_configs_, table_features_ : numpy.ndarray, shapes (m, q) and (m, b)
        The table.
    table_bytes_ : int
        Its memory.
    full_table_entries_ : int
        Nodes of the unpruned grid box.
    nn_ : sklearn.neighbors.NearestNeighbors
        Index over ``table_features_``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> C = rng.uniform(-0.5, 0.5, (300, 2))                  # two configuration angles
    >>> H = np.tanh(C @ rng.normal(size=(2, 8)))              # their descriptors
    >>> lut = LookupTableEstimator(n_components=None, grid_step=np.radians(1.0)).fit(H, C)
    >>> bool(-lut.score(H[:50], C[:50]) < 1.0)                # median error below 1 deg
    True
    """

    takes_frames = True
    """Takes descriptors by frame and segment (the frame protocol of ``estimation.as_frame_regressor``)."""

    _parameter_constraints: dict = {
        **{k: RBF_PARAMETER_CONSTRAINTS[k] for k in ("kernel", "epsilon", "smoothing", "degree", "neighbors")},
        "n_components": [Interval(RealNotInt, 0, 1, closed="right"), Interval(Integral, 1, None, closed="left"),
                         None],
        "grid_step": [Interval(Real, 0, None, closed="neither")],
        "n_neighbors": [Interval(Integral, 1, None, closed="left")],
        "max_distance": [Interval(Real, 0, None, closed="neither"), None],
        "max_entries": [Interval(Integral, 1, None, closed="left")],
    }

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

    def fit(self, X, y):
        """Fit PCA and the forward map, then tabulate ``G`` on the grid.

        Parameters
        ----------
        X : array_like, shape (n_samples, d)
            Descriptors; rows with NaN are skipped.
        y : array_like, shape (n_samples, q) or (n_samples,)
            Configuration coordinates [rad]; may be NaN where ``X`` is.

        Returns
        -------
        LookupTableEstimator
            ``self``, fitted. If ``fit`` raises, the estimator keeps its previous fit.

        Raises
        ------
        ValueError
            Bad parameters or shapes, ``y`` None, complex or infinite input, NaN in ``y``
            where ``X`` is finite, ``y`` beyond +-4 pi (not radians) or without spread, fewer
            than 4 samples, a table above ``max_entries``.

        Examples
        --------
        >>> LookupTableEstimator().fit(np.zeros((5, 2)), None)
        Traceback (most recent call last):
        ...
        ValueError: This LookupTableEstimator estimator requires y to be passed, but the target y is None.
        """
        self._validate_params()
        X, C, fitted = self._fit_arrays(X, y, "configurations")
        ok = np.all(np.isfinite(X), axis=1)
        Xk, Ck = X[ok], C[ok]
        if Xk.shape[0] < 4:
            raise ValueError("fit needs at least 4 samples with finite descriptors, got "
                             f"n_samples={Xk.shape[0]}")
        pca = make_pca(self.n_components).fit(Xk)
        L = pca.transform(Xk)
        q = Ck.shape[1]
        step = float(self.grid_step)
        lo, hi = Ck.min(axis=0), Ck.max(axis=0)
        axes = [np.arange(lo[j], hi[j] + step / 2, step) for j in range(q)]
        full = int(np.prod([len(a) for a in axes], dtype=float))
        if full > self.max_entries:
            raise ValueError(
                f"the look-up table would have {full} grid nodes over {q} DOF at "
                f"grid_step={step:.4g} rad (> max_entries={self.max_entries}); increase "
                "grid_step or max_entries -- this growth is why the paper drops the table")
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, q)
        if self.max_distance is not None:
            dist, _ = cKDTree(Ck).query(grid, k=1)
            grid = grid[dist <= self.max_distance * step]
        nodes, values = Ck, L
        unique, inverse = np.unique(Ck, axis=0, return_inverse=True)
        if unique.shape[0] < Ck.shape[0]:  # one configuration, one node: the mean descriptor
            inverse = inverse.reshape(-1)
            nodes, values = unique, np.zeros((unique.shape[0], L.shape[1]))
            np.add.at(values, inverse, L)
            values /= np.bincount(inverse)[:, None]
        forward, eps = fit_rbf(nodes, values, kernel=self.kernel, epsilon=self.epsilon,
                               smoothing=self.smoothing, degree=self.degree, neighbors=self.neighbors)
        feats = np.empty((grid.shape[0], L.shape[1]))
        for i in range(0, grid.shape[0], _CHUNK):
            feats[i:i + _CHUNK] = forward(grid[i:i + _CHUNK])
        nn = NearestNeighbors(n_neighbors=min(self.n_neighbors, grid.shape[0])).fit(feats)
        fitted.update(pca_=pca, mean_=pca.mean_, components_=pca.components_,
                      n_components_=int(pca.n_components_), forward_=forward, epsilon_=eps,
                      grid_axes_=axes, full_table_entries_=full, table_configs_=grid,
                      table_features_=feats, table_bytes_=int(grid.nbytes + feats.nbytes), nn_=nn)
        self._commit(fitted)
        return self

    def predict(self, X):
        """Configurations (rad, in ``(-pi, pi]``) for descriptors ``X``; NaN rows give NaN.

        Parameters
        ----------
        X : array_like, shape (n_samples, d)
            Descriptors; rows with a NaN (segment not visible) give NaN rows.

        Returns
        -------
        numpy.ndarray, shape (n_samples, q), or (n_samples,) if ``y`` was 1-D in ``fit``
            The inverse-distance-weighted circular mean of the configurations of the
            ``n_neighbors`` table entries nearest to each row's eigen-features.

        Raises
        ------
        ValueError
            A feature count other than ``n_features_in_``, infinite or complex input.
        sklearn.exceptions.NotFittedError
            Before ``fit``.

        Examples
        --------
        >>> rng = np.random.default_rng(0)
        >>> C = rng.uniform(-0.5, 0.5, (100, 1))
        >>> lut = LookupTableEstimator(n_components=1).fit(np.hstack([C, C ** 2]), C[:, 0])
        >>> lut.predict([[0.1, 0.01], [np.nan, 0.0]]).round(2).tolist()
        [0.1, nan]
        """
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=np.float64, ensure_all_finite="allow-nan")
        q = self.table_configs_.shape[1]
        out = np.full((X.shape[0], q), np.nan)
        ok = np.all(np.isfinite(X), axis=1)
        if np.any(ok):
            dist, idx = self.nn_.kneighbors(self.pca_.transform(X[ok]))
            w = 1.0 / (dist + 1e-12)
            w /= w.sum(axis=1, keepdims=True)
            conf = self.table_configs_[idx]  # (m, k, q)
            s = np.einsum("mk,mkq->mq", w, np.sin(conf))
            c = np.einsum("mk,mkq->mq", w, np.cos(conf))
            out[ok] = np.arctan2(s, c)
        return out if self.outputs_2d_ else out[:, 0]

    def score(self, X, y):
        """Negative median absolute wrapped error in degrees, all coordinates pooled.

        Parameters
        ----------
        X : array_like, shape (n_samples, d)
            Descriptors, as for ``predict``.
        y : array_like
            True configurations [rad], shaped like ``predict(X)``.

        Returns
        -------
        float
            Degrees, <= 0 (higher is better).

        Raises
        ------
        ValueError
            ``y`` not shaped like the predictions, or ``predict``'s errors.

        Examples
        --------
        >>> rng = np.random.default_rng(0)
        >>> C = rng.uniform(-0.5, 0.5, (100, 1))
        >>> lut = LookupTableEstimator(n_components=1).fit(np.hstack([C, C ** 2]), C)
        >>> bool(-lut.score(np.hstack([C, C ** 2]), C) < 1.0)
        True
        """
        return self._angle_score(self.predict(X), y)

    def _persistence_probe(self) -> dict:
        """What ``snakelab.persistence`` checks after a load: predictions on fixed descriptors.

        Returns
        -------
        dict
            ``method`` ("predict"), ``args`` (descriptors drawn in the eigen-space, seeded)
            and the ``expected`` outputs.
        """
        check_is_fitted(self)
        sd = np.sqrt(self.pca_.explained_variance_)
        X = self.pca_.inverse_transform(np.random.default_rng(0).standard_normal((PROBE_ROWS, sd.size)) * sd)
        return {"method": "predict", "args": [X], "expected": self.predict(X)}
