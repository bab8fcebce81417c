"""The two stages of snakelab's estimators: PCA eigen-features, then an RBF map.

One job: the PCA of eq. (11) (``make_pca``, by variance fraction or component count) and
``scipy.interpolate.RBFInterpolator`` (``fit_rbf``, eqs. 12-15, or a ``PartitionedRBF``
of local systems), with the checks and defaults every estimator shares: the paper's
method and the cascade for the inverse map ``e = G^-1(L)``, the look-up table for the
forward map ``L = G(e)``.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> H = rng.normal(size=(50, 6))
>>> pca = make_pca(0.9).fit(H)
>>> rbf, eps = fit_rbf(pca.transform(H), H[:, :2], kernel="cubic")
>>> bool(np.allclose(rbf(pca.transform(H[:3])), H[:3, :2]))
True
"""

from __future__ import annotations

import re
import warnings

import numpy as np
from scipy.interpolate import RBFInterpolator
from scipy.spatial import cKDTree
from sklearn.decomposition import PCA

from ._checks import as_float_array, check_positive_int
from .partitioned_rbf import PartitionedRBF

__all__ = ["KERNELS", "SCALE_INVARIANT_KERNELS", "check_n_components", "check_partition", "check_rbf_params",
           "TooFewSamplesError", "distinct_samples", "fit_rbf", "make_pca"]

KERNELS = ("thin_plate_spline", "multiquadric", "inverse_multiquadric", "inverse_quadratic",
           "gaussian", "linear", "cubic", "quintic")
"""RBF kernels of ``scipy.interpolate.RBFInterpolator`` (the paper lists Gaussian,
multiquadric, linear, cubic and thin-plate splines)."""

SCALE_INVARIANT_KERNELS = ("thin_plate_spline", "linear", "cubic", "quintic")
"""Kernels that do not need the shape parameter ``epsilon``."""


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


def distinct_samples(X: np.ndarray, y: np.ndarray, rows=None, what: str = "X") -> np.ndarray:
    """Indices of the first of each repeated (``X`` row, ``y`` row) pair, for an interpolating RBF.

    A repeated pair is one RBF node; equal ``X`` rows with different ``y`` cannot be
    interpolated and raise (naming the original rows ``rows[i]``).

    Parameters
    ----------
    X : numpy.ndarray, shape (n, b)
        Finite inputs.
    y : numpy.ndarray, shape (n, m)
        Their targets.
    rows : numpy.ndarray of int, optional
        The original row number of each row, for the message (default ``0..n-1``).
    what : str, default "X"
        What ``X`` is, for the message.

    Returns
    -------
    numpy.ndarray of int
        The rows to keep, ascending.

    Raises
    ------
    ValueError
        Equal ``X`` rows with different ``y``.

    Examples
    --------
    >>> distinct_samples(np.array([[0.0], [1.0], [0.0]]), np.array([[1.0], [2.0], [1.0]])).tolist()
    [0, 1]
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


class TooFewSamplesError(ValueError):
    """Fewer RBF nodes than the polynomial tail has terms (SciPy's "degree" error, explained).

    Parameters
    ----------
    needed, got : int
        Nodes the tail needs, nodes given.
    degree : int or None
        Degree of the tail.
    dims : int
        Dimensions of the nodes (eigen-features kept).

    Examples
    --------
    >>> str(TooFewSamplesError(9, 4, 1, 8))  # doctest: +ELLIPSIS
    'the RBF needs at least 9 training samples, got 4 (its degree-1 polynomial tail in 8 ...'
    """

    def __init__(self, needed: int, got: int, degree, dims: int):
        self.needed, self.got = needed, got
        super().__init__(f"the RBF needs at least {needed} training samples, got {got} (its degree-{degree} "
                         f"polynomial tail in {dims} dimensions has {needed} terms): fit on more frames, "
                         "or use fewer components (n_components) or a lower degree")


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
        tail needs); fewer nodes than the tail's terms (``TooFewSamplesError``, saying
        how many are needed).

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
    except ValueError as exc:
        needed = re.match(r"At least (\d+) data points are required", str(exc))
        if needed is None:
            raise
        raise TooFewSamplesError(int(needed.group(1)), nodes.shape[0], degree, nodes.shape[1]) from None
    return rbf, float(eps)
