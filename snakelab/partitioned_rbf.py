"""RBF interpolation whose cost grows linearly with the number of nodes: one local model per cell.

One job: a drop-in for ``scipy.interpolate.RBFInterpolator`` on many nodes. A global RBF
solves one dense ``N x N`` system (memory ~ N^2, time ~ N^3: about 1.9 GB and 160 s at
14 000 nodes); ``PartitionedRBF`` splits the nodes into ``ceil(N / cell_size)`` cells by
k-means (``sklearn.cluster.KMeans``), fits one ``RBFInterpolator`` per cell on the
``local_size`` nodes nearest its centre (so neighbouring cells overlap and a query near
a cell's border still has nodes on every side), and answers a query with the model of
its nearest centre. Fit time and memory grow as ``N * local_size^2`` and
``local_size^2``; predicting one point costs one local evaluation.

With ``N <= local_size`` there is a single cell holding every node: exactly the global
interpolator. A fitted interpolator (centres and each cell's SciPy state) saves through
``snakelab.persistence.save`` like the estimators that hold it.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> X = rng.uniform(-1, 1, (1200, 2))
>>> f = lambda x: np.sin(3 * x[:, :1]) * np.cos(2 * x[:, 1:])
>>> rbf = PartitionedRBF(X, f(X), cell_size=200, local_size=400, kernel="cubic")
>>> rbf.n_cells, bool(np.abs(rbf(X[:50]) - f(X[:50])).max() < 1e-9)  # interpolates its nodes
(6, True)
>>> Q = rng.uniform(-0.9, 0.9, (200, 2))
>>> bool(np.median(np.abs(rbf(Q) - f(Q))) < 1e-3)
True
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import RBFInterpolator
from sklearn.cluster import KMeans

from ._checks import as_float_array, check_positive_int

__all__ = ["PartitionedRBF", "rbf_nbytes"]

_CHUNK = 4096  # query rows per block when finding the nearest centre


class PartitionedRBF:
    """Cells of nodes, one ``RBFInterpolator`` each; a query uses its nearest cell's model.

    Parameters
    ----------
    nodes : array_like, shape (n, b)
        Where the function is known.
    values : array_like, shape (n, m) or (n,)
        Its values there.
    cell_size : int >= 1, default 1000
        About this many nodes per k-means cell: ``ceil(n / cell_size)`` cells.
    local_size : int >= 1, default 2000
        Nodes of each cell's local model: the ``local_size`` nodes nearest the cell's
        centre (every node when ``n <= local_size``, which is the global interpolator).
        At least ``cell_size`` is sensible, so that each cell's model holds its own nodes
        and a margin of its neighbours'.
    kernel : str, default "thin_plate_spline"
        As ``scipy.interpolate.RBFInterpolator``.
    epsilon : float, default 1.0
        Shape parameter (SciPy requires it for the scale-dependent kernels); the same
        value serves every cell.
    smoothing : float, default 0.0
        As ``scipy.interpolate.RBFInterpolator`` (0 interpolates).
    degree : int or None, default None
        Degree of the polynomial tail (None: SciPy's default for the kernel).
    random_state : int, default 0
        Seed of the k-means partition (same seed, same cells).

    Attributes
    ----------
    centers : numpy.ndarray, shape (n_cells, b)
        The k-means centres (one row: the mean of the nodes).
    models : list of scipy.interpolate.RBFInterpolator
        One fitted interpolator per cell.
    n_cells : int
        ``len(models)``.
    n_nodes : int
        Nodes given.

    Raises
    ------
    ValueError
        Shapes that do not fit, non-finite input, bad sizes, and SciPy's errors of the
        local systems (e.g. ``numpy.linalg.LinAlgError`` for a singular one).

    Examples
    --------
    >>> rbf = PartitionedRBF(np.arange(5.0)[:, None], np.arange(5.0) ** 2, local_size=10)
    >>> rbf.n_cells, round(float(rbf([[2.0]])[0]), 9)
    (1, 4.0)
    """

    def __init__(self, nodes, values, *, cell_size: int = 1000, local_size: int = 2000,
                 kernel: str = "thin_plate_spline", epsilon: float = 1.0,
                 smoothing: float = 0.0, degree: int | None = None, random_state: int = 0):
        nodes = as_float_array(nodes, "nodes")
        values = as_float_array(values, "values")
        if nodes.ndim != 2 or values.ndim not in (1, 2) or values.shape[0] != nodes.shape[0]:
            raise ValueError(f"nodes must have shape (n, b) and values (n, m) or (n,), got "
                             f"{nodes.shape} and {values.shape}")
        cell_size = check_positive_int(cell_size, "cell_size")
        local_size = check_positive_int(local_size, "local_size")
        n = nodes.shape[0]
        opts = {"kernel": kernel, "epsilon": epsilon, "smoothing": smoothing, "degree": degree}
        if n <= local_size or n <= cell_size:
            self.centers = nodes.mean(axis=0, keepdims=True)
            self.models = [RBFInterpolator(nodes, values, **opts)]
        else:
            n_cells = int(np.ceil(n / cell_size))
            km = KMeans(n_clusters=n_cells, n_init=1, random_state=random_state).fit(nodes)
            self.centers = np.ascontiguousarray(km.cluster_centers_)
            d2 = _squared_distances(self.centers, nodes)
            local = np.argpartition(d2, local_size - 1, axis=1)[:, :local_size]
            self.models = [RBFInterpolator(nodes[np.sort(rows)], values[np.sort(rows)], **opts)
                           for rows in local]
        self.n_nodes = int(n)

    @property
    def n_cells(self) -> int:
        """Number of cells (int)."""
        return len(self.models)

    def cell_of(self, x) -> np.ndarray:
        """The cell answering each query: the index of its nearest centre.

        Parameters
        ----------
        x : array_like, shape (q, b)
            Query points.

        Returns
        -------
        numpy.ndarray of int, shape (q,)
            Cell indices in ``[0, n_cells)``.

        Examples
        --------
        >>> rbf = PartitionedRBF(np.arange(5.0)[:, None], np.arange(5.0), local_size=10)
        >>> rbf.cell_of([[0.5], [3.0]]).tolist()
        [0, 0]
        """
        x = np.atleast_2d(np.asarray(x, dtype=float))
        out = np.zeros(x.shape[0], dtype=np.intp)
        if self.n_cells > 1:
            for i in range(0, x.shape[0], _CHUNK):
                out[i:i + _CHUNK] = np.argmin(_squared_distances(x[i:i + _CHUNK], self.centers), axis=1)
        return out

    def __call__(self, x) -> np.ndarray:
        """Interpolated values at ``x``.

        Parameters
        ----------
        x : array_like, shape (q, b)
            Query points.

        Returns
        -------
        numpy.ndarray, shape (q, m) or (q,)
            The value of the nearest cell's model at each point (shaped like ``values``).

        Examples
        --------
        >>> rbf = PartitionedRBF(np.arange(5.0)[:, None], 2 * np.arange(5.0)[:, None])
        >>> rbf([[1.0], [2.0]]).round(9).tolist()
        [[2.0], [4.0]]
        """
        x = np.atleast_2d(np.asarray(x, dtype=float))
        if self.n_cells == 1:
            return self.models[0](x)
        cells = self.cell_of(x)
        out = np.empty((x.shape[0],) + tuple(self.models[0].d_shape))
        for j in np.unique(cells):
            rows = cells == j
            out[rows] = self.models[j](x[rows])
        return out

    @property
    def nbytes(self) -> int:
        """Bytes of the learned arrays (centres, each cell's nodes, values and coefficients)."""
        return int(self.centers.nbytes + sum(rbf_nbytes(m) for m in self.models))


def _squared_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``|a_i - b_j|^2`` for rows of ``a`` (q, d) and ``b`` (p, d), without a (q, p, d) array."""
    d2 = (np.einsum("ij,ij->i", a, a)[:, None] + np.einsum("ij,ij->i", b, b)[None, :]
          - 2.0 * a @ b.T)
    return np.maximum(d2, 0.0)


def _state_nbytes(obj) -> int:
    if isinstance(obj, np.ndarray):
        return int(obj.nbytes)
    if isinstance(obj, (tuple, list)):
        return sum(_state_nbytes(v) for v in obj)
    if isinstance(obj, dict):
        return sum(_state_nbytes(v) for v in obj.values())
    return 0


def rbf_nbytes(rbf) -> int:
    """Bytes of an interpolator's learned arrays: SciPy's state (nodes, values, coefficients), every cell's.

    Parameters
    ----------
    rbf : scipy.interpolate.RBFInterpolator or PartitionedRBF
        A fitted interpolator.

    Returns
    -------
    int
        The total ``nbytes`` of the arrays in SciPy's ``__getstate__`` (and a partition's
        centres).

    Examples
    --------
    >>> rbf = RBFInterpolator(np.arange(5.0)[:, None], np.arange(5.0))
    >>> rbf_nbytes(rbf) == rbf_nbytes(PartitionedRBF(np.arange(5.0)[:, None], np.arange(5.0))) - 8
    True
    """
    if isinstance(rbf, PartitionedRBF):
        return rbf.nbytes
    return _state_nbytes(rbf.__getstate__())
