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
interpolator. The state (centres and each cell's SciPy state) saves without pickle
(``state`` / ``from_state``, through ``snakelab.persistence``).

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

from collections.abc import Mapping

import numpy as np
from scipy.interpolate import RBFInterpolator
from sklearn.cluster import KMeans

from . import legacy_persistence as persistence
from ._checks import as_float_array, check_positive_int

__all__ = ["PartitionedRBF"]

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

    # ------------------------------------------------------------------ persistence
    def state(self, prefix: str) -> tuple[dict, dict]:
        """The fitted state as JSON and arrays (no pickle): centres and each cell's SciPy state.

        Parameters
        ----------
        prefix : str
            Prepended to the names of the arrays.

        Returns
        -------
        meta : dict
            ``{"kind": "PartitionedRBF", "n_nodes", "cells": [...]}``, JSON-serialisable.
        arrays : dict of str to numpy.ndarray
            ``prefix + "centers"`` and the cells' arrays (``persistence.rbf_state``).

        Examples
        --------
        >>> rbf = PartitionedRBF(np.arange(5.0)[:, None], np.arange(5.0))
        >>> meta, arrays = rbf.state("m.")
        >>> back = PartitionedRBF.from_state(meta, arrays, "demo")
        >>> bool(np.array_equal(back([[1.5]]), rbf([[1.5]])))
        True
        """
        arrays = {f"{prefix}centers": self.centers}
        cells = []
        for j, model in enumerate(self.models):
            meta, cell_arrays = persistence.rbf_state(model, f"{prefix}cell{j}.")
            arrays.update(cell_arrays)
            cells.append(meta)
        return {"kind": "PartitionedRBF", "n_nodes": self.n_nodes, "cells": cells,
                "centers": f"{prefix}centers"}, arrays

    @classmethod
    def from_state(cls, meta, arrays: Mapping, where: str) -> PartitionedRBF:
        """Rebuild an interpolator saved by ``state``, exactly or not at all.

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
        PartitionedRBF
            The saved interpolator (nothing is re-solved).

        Raises
        ------
        ValueError
            A malformed entry, a missing array, centres that do not match the cells, or
            a cell state this SciPy cannot restore exactly.

        Examples
        --------
        >>> PartitionedRBF.from_state({"kind": "RBF"}, {}, "demo")
        Traceback (most recent call last):
        ...
        ValueError: demo: not a saved PartitionedRBF (kind 'RBF')
        """
        req = persistence.require
        if not isinstance(meta, dict) or meta.get("kind") != "PartitionedRBF":
            kind = meta.get("kind") if isinstance(meta, dict) else meta
            raise ValueError(f"{where}: not a saved PartitionedRBF (kind {kind!r})")
        cells = req(meta, "cells", "list", where)
        centers = persistence.require_array(arrays, req(meta, "centers", "str", where), where, ndim=2)
        if len(cells) == 0 or centers.shape[0] != len(cells):
            raise ValueError(f"{where}: {centers.shape[0]} centres for {len(cells)} cells")
        self = cls.__new__(cls)
        self.centers = np.ascontiguousarray(centers)
        self.models = [persistence.rbf_restore(c, arrays, f"{where}.cells[{j}]")
                       for j, c in enumerate(cells)]
        self.n_nodes = req(meta, "n_nodes", "int", where)
        return self

    @property
    def nbytes(self) -> int:
        """Bytes of the learned arrays (centres, each cell's nodes, values and coefficients)."""
        return int(self.centers.nbytes + sum(a.nbytes for m in self.models
                                             for a in persistence.rbf_state(m, "")[1].values()))


def _squared_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``|a_i - b_j|^2`` for rows of ``a`` (q, d) and ``b`` (p, d), without a (q, p, d) array."""
    d2 = (np.einsum("ij,ij->i", a, a)[:, None] + np.einsum("ij,ij->i", b, b)[None, :]
          - 2.0 * a @ b.T)
    return np.maximum(d2, 0.0)
