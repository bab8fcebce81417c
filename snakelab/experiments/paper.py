"""The paper's studies (Sec. V, Figs. 5-7, Sec. V-D) and their direct variants, as tidy results.

One job: the side-by-side reproduction. Each function returns a plain dict of numbers and
lists (JSON-serialisable, degrees for errors): ``training_size_study`` (Fig. 5),
``pca_dimensionality_study`` (Fig. 6), ``stability_study`` (Fig. 7),
``descriptor_comparison`` (Sec. V-D, HoG), ``kernel_study`` (RBF kernels, eq. 12) and
``lookup_table_study`` (the predecessor of Sec. III).

Each study is a *plan* of independent units (``snakelab.engine``; the ``*_plan``
functions): a training fraction x a permutation, a PCA level x a permutation, a kernel
x a permutation, a descriptor x a permutation (``common.fit_unit``), the look-up table
(``lookup_unit``), one stability example (``stability_unit``). The study functions
run their plan on ``engine`` (default: in this process); ``make reproduce`` runs every
plan on one engine, so identical units of several studies (the paper estimator on the
same 50/50 split appears in four of them) are computed once, on local workers or a
dask cluster, and cached one by one.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> E = rng.uniform(-1.0, 1.0, (60, 3, 3))
>>> H = np.tanh(E @ rng.normal(size=(3, 12)))
>>> r = training_size_study(H, E, fractions=(0.3, 0.8), n_permutations=1, progress=False)
>>> r["n_train_frames"], r["median_error_deg"][0] > r["median_error_deg"][1]
([18, 48], True)
"""

from __future__ import annotations

import time

import numpy as np
from sklearn.base import clone

from .. import descriptors, estimation, features, lookup_table, metrics
from .._checks import check_positive_int
from ..dataset import Dataset
from ..engine import Unit, load, ref
from ..estimation import ConfigurationEstimator
from ..lookup_table import LookupTableEstimator
from ..studies import Need, Study
from .common import (
    DEFAULT_FRACTIONS,
    DEFAULT_KERNELS,
    DEFAULT_VARIANCES,
    PAPER,
    check_fraction,
    check_level,
    estimator_spec,
    fit_unit,
    run_plan,
    split_indices,
    split_random_state,
    study_inputs,
    summarize_runs,
)

__all__ = ["DESCRIPTOR_DATA", "STUDIES", "descriptor_comparison", "descriptor_comparison_plan", "kernel_plan",
           "kernel_study", "labelled_descriptors", "lookup_table_plan", "lookup_table_study", "lookup_unit",
           "pca_dimensionality_plan", "pca_dimensionality_study", "stability_plan", "stability_study",
           "stability_unit", "training_size_plan", "training_size_study"]


def _rows(runs, n: int) -> list:
    """Consecutive groups of ``n`` unit results: one setting's permutations each."""
    return [runs[i:i + n] for i in range(0, len(runs), n)]


# ---------------------------------------------------------------- Fig. 5

def training_size_plan(H, E, fractions=DEFAULT_FRACTIONS, n_permutations: int = 3, seed=0, estimator=None):
    """The plan of ``training_size_study``: one unit per training fraction x permutation.

    Parameters
    ----------
    H : reference or array_like, shape (n_frames, n_seg, D)
        Stereo descriptors (a ``cache.CacheRef`` is loaded by the workers themselves).
    E : reference or array_like, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    fractions : sequence of float in (0, 1)
        Training fractions.
    n_permutations : int >= 1
        Random frame splits per fraction.
    seed : int in [0, 2**32) or numpy.random.Generator
        Seed of the frame splits.
    estimator : scikit-learn estimator or None
        None: ``ConfigurationEstimator.paper()``.

    Yields
    ------
    list of snakelab.engine.Unit
        The units (fractions outer, permutations inner); it is sent their results.

    Returns
    -------
    dict
        The result of ``training_size_study``.
    """
    h, e, H, _ = study_inputs(H, E)
    fractions = [check_fraction(f, "fractions") for f in fractions]
    n_perm = check_positive_int(n_permutations, "n_permutations")
    spec = estimator_spec(ConfigurationEstimator.paper() if estimator is None else estimator)
    state = split_random_state(seed)
    runs = yield [fit_unit(h, e, f, j, state, spec, shape=H.shape) for f in fractions for j in range(n_perm)]
    rows = [summarize_runs(row) for row in _rows(runs, n_perm)]
    return {
        "study": "training_size",
        "fractions": fractions,
        "n_permutations": n_perm,
        "n_frames": int(H.shape[0]),
        **{key: [row[key] for row in rows] for key in (
            "n_train_frames", "n_train_samples", "median_error_deg", "median_error_deg_std",
            "geodesic_error_deg", "per_segment_median_error_deg", "n_components", "fit_s",
            "per_permutation", "errors")},
    }


def training_size_study(H, E, fractions=DEFAULT_FRACTIONS, n_permutations: int = 3, seed=0,
                        estimator=None, progress: bool = True, engine=None) -> dict:
    """Fig. 5: overall median rotational error against the fraction of frames used to train.

    For each fraction, ``n_permutations`` random frame splits (``frame_splitter``, the
    same frame orders for every fraction) train a clone of ``estimator`` on that share
    of the frames and test it on the rest; each (fraction, split) is one unit.

    Parameters
    ----------
    H : array_like or reference, shape (n_frames, n_seg, D)
        Stereo descriptors.
    E : array_like or reference, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    fractions : sequence of float in (0, 1), default ``DEFAULT_FRACTIONS``
        Training fractions tried (the x axis of Fig. 5).
    n_permutations : int >= 1, default 3
        Random frame splits averaged per fraction (the paper's 3).
    seed : int in [0, 2**32) or numpy.random.Generator, default 0
        Seed of the frame splits (``frame_splitter``); the same frame orders for every fraction.
    estimator : ConfigurationEstimator or None
        None: ``ConfigurationEstimator.paper()``.
    progress : bool, default True
        A ``tqdm.auto`` bar over the units (when ``engine`` is None).
    engine : snakelab.engine.Engine or None
        Where the units run (None: in this process).

    Returns
    -------
    dict
        Lists per fraction: ``median_error_deg`` (mean over splits),
        ``median_error_deg_std``, ``geodesic_error_deg``, ``per_segment_median_error_deg``
        (``[fraction][segment]``), ``n_train_frames``, ``n_train_samples``,
        ``n_components``, ``fit_s``, ``per_permutation`` errors and ``errors`` (the mean
        ``metrics.error_summary`` of each fraction).

    Raises
    ------
    ValueError
        Badly shaped arrays or a fraction outside ``(0, 1)``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-1.0, 1.0, (60, 3, 3))
    >>> H = np.tanh(E @ rng.normal(size=(3, 12)))
    >>> r = training_size_study(H, E, fractions=(0.5,), n_permutations=2, progress=False)
    >>> r["n_train_frames"], len(r["per_permutation"][0])
    ([30], 2)
    """
    return run_plan(training_size_plan(H, E, fractions, n_permutations, seed, estimator), engine,
                    "training_size", progress)


# ---------------------------------------------------------------- Fig. 6

def pca_dimensionality_plan(H, E, variances=DEFAULT_VARIANCES, train_fraction: float = 0.5,
                            n_permutations: int = 3, followup_fraction: float = 0.9, seed=0, estimator=None):
    """The plan of ``pca_dimensionality_study``: a PCA level x a permutation, then the follow-up.

    Parameters
    ----------
    H : reference or array_like, shape (n_frames, n_seg, D)
        Stereo descriptors.
    E : reference or array_like, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    variances : sequence of float in (0, 1]
        The ``n_components`` variance fractions tried.
    train_fraction : float in (0, 1)
        Training share of the first step.
    n_permutations : int >= 1
        Random frame splits per level.
    followup_fraction : float in (0, 1)
        Training share of the follow-up (the levels with more dimensions than the best).
    seed : int in [0, 2**32) or numpy.random.Generator
        Seed of the frame splits.
    estimator : ConfigurationEstimator or None
        None: ``ConfigurationEstimator.paper()``; its ``n_components`` is varied.

    Yields
    ------
    list of snakelab.engine.Unit
        First the levels' units, then (if any level has more dimensions than the best)
        the follow-up's.

    Returns
    -------
    dict
        The result of ``pca_dimensionality_study``.
    """
    h, e, H, _ = study_inputs(H, E)
    train_fraction = check_fraction(train_fraction)
    followup_fraction = check_fraction(followup_fraction, "followup_fraction")
    variances = [float(v) for v in variances]
    if any(not (0.0 < v <= 1.0) for v in variances):
        raise ValueError(f"variances must lie in (0, 1], got {variances!r}")
    n_perm = check_positive_int(n_permutations, "n_permutations")
    base = ConfigurationEstimator.paper() if estimator is None else estimator
    state = split_random_state(seed)

    def units(levels, fraction):
        return [fit_unit(h, e, fraction, j, state, estimator_spec(clone(base).set_params(n_components=v)),
                         shape=H.shape) for v in levels for j in range(n_perm)]

    rows = [summarize_runs(r) for r in _rows((yield units(variances, train_fraction)), n_perm)]
    errors = [row["median_error_deg"] for row in rows]
    dims = [row["n_components"] for row in rows]
    best = int(np.nanargmin(errors))
    higher = [i for i in range(len(variances)) if dims[i] > dims[best]]
    follow = {"variances": [variances[i] for i in higher], "dims": [dims[i] for i in higher],
              "median_error_deg_at_train_fraction": [errors[i] for i in higher],
              "median_error_deg": [], "dims_followup": [], "train_fraction": followup_fraction}
    if higher:
        frows = [summarize_runs(r) for r in
                 _rows((yield units([variances[i] for i in higher], followup_fraction)), n_perm)]
        follow["median_error_deg"] = [row["median_error_deg"] for row in frows]
        follow["dims_followup"] = [row["n_components"] for row in frows]
        follow["errors"] = [row["errors"] for row in frows]
    return {
        "study": "pca_dimensionality",
        "variances": variances,
        "train_fraction": train_fraction,
        "n_permutations": n_perm,
        "dims": dims,
        "median_error_deg": errors,
        "per_segment_median_error_deg": [row["per_segment_median_error_deg"] for row in rows],
        "errors": [row["errors"] for row in rows],
        "best_variance": variances[best],
        "best_dims": dims[best],
        "best_median_error_deg": errors[best],
        "followup": follow,
    }


def pca_dimensionality_study(H, E, variances=DEFAULT_VARIANCES, train_fraction: float = 0.5,
                             n_permutations: int = 3, followup_fraction: float = 0.9, seed=0,
                             estimator=None, progress: bool = True, engine=None) -> dict:
    """Fig. 6: overall median error against the PCA variance kept (eq. 11), 50/50 split.

    Then the paper's follow-up: every setting with more dimensions than the best one is
    retrained on ``followup_fraction`` of the frames (tested on the rest) to see whether
    the over-fitting dip recovers with more data.

    Parameters
    ----------
    H : array_like or reference, shape (n_frames, n_seg, D)
        Stereo descriptors.
    E : array_like or reference, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    variances : sequence of float in (0, 1], default ``DEFAULT_VARIANCES``
        The ``n_components`` variance fractions tried.
    train_fraction : float in (0, 1), default 0.5
        Share of the frames each split trains on; the rest are tested.
    n_permutations : int >= 1, default 3
        Random frame splits averaged per variance level (the paper's 3).
    followup_fraction : float in (0, 1), default 0.9
        Training share of the follow-up, which retrains the settings with more
        dimensions than the best one.
    seed : int in [0, 2**32) or numpy.random.Generator, default 0
        Seed of the frame splits (``frame_splitter``); the same seed, the same splits.
    estimator : ConfigurationEstimator or None
        None: ``ConfigurationEstimator.paper()``; its ``n_components`` is varied.
    progress : bool, default True
        A ``tqdm.auto`` bar over the units (when ``engine`` is None).
    engine : snakelab.engine.Engine or None
        Where the units run (None: in this process).

    Returns
    -------
    dict
        Per variance level ``dims`` (mean eigen-feature count), ``median_error_deg``,
        ``per_segment_median_error_deg``, ``errors`` (mean ``error_summary``); the best
        level (``best_variance``, ``best_dims``, ``best_median_error_deg``) and
        ``followup`` (the levels retrained, their errors at ``train_fraction`` and at
        ``followup_fraction``).

    Raises
    ------
    ValueError
        Badly shaped arrays, a fraction outside ``(0, 1)`` or a variance outside ``(0, 1]``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-1.0, 1.0, (60, 3, 3))
    >>> H = np.tanh(E @ rng.normal(size=(3, 12)))
    >>> r = pca_dimensionality_study(H, E, variances=(0.3, 0.99), n_permutations=1,
    ...                              progress=False)
    >>> r["dims"][0] < r["dims"][1], r["best_variance"]
    (True, 0.99)
    """
    plan = pca_dimensionality_plan(H, E, variances, train_fraction, n_permutations, followup_fraction, seed,
                                   estimator)
    return run_plan(plan, engine, "pca_dimensionality", progress)


# ---------------------------------------------------------------- Sec. V-D and beyond

def descriptor_comparison_plan(features: dict, E, train_fraction: float = 0.5, n_permutations: int = 3,
                               seed=0, estimator=None):
    """The plan of ``descriptor_comparison``: one unit per descriptor x permutation.

    Parameters
    ----------
    features : dict of str to reference or array_like
        Name -> ``(n_frames, n_seg, D)`` descriptors.
    E : reference or array_like, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    train_fraction : float in (0, 1)
        Training share of every split.
    n_permutations : int >= 1
        Random frame splits.
    seed : int in [0, 2**32) or numpy.random.Generator
        Seed of the frame splits (the same for every descriptor).
    estimator : ConfigurationEstimator or None
        None: ``ConfigurationEstimator.paper()``.

    Yields
    ------
    list of snakelab.engine.Unit
        The units (descriptors outer, permutations inner).

    Returns
    -------
    dict
        The result of ``descriptor_comparison``.

    Raises
    ------
    TypeError
        ``features`` is not a non-empty dict.
    """
    if not isinstance(features, dict) or not features:
        raise TypeError("features must be a non-empty dict name -> (n_frames, n_seg, D) array")
    train_fraction = check_fraction(train_fraction)
    n_perm = check_positive_int(n_permutations, "n_permutations")
    spec = estimator_spec(ConfigurationEstimator.paper() if estimator is None else estimator)
    state = split_random_state(seed)
    units, dims = [], []
    for H in features.values():
        h, e, H_arr, _ = study_inputs(H, E)
        dims.append(int(H_arr.shape[2]))
        units += [fit_unit(h, e, train_fraction, j, state, spec, shape=H_arr.shape) for j in range(n_perm)]
    rows = [summarize_runs(row) for row in _rows((yield units), n_perm)]
    return {"study": "descriptor_comparison", "train_fraction": train_fraction, "n_permutations": n_perm,
            "names": list(features), "dims": dims,
            "median_error_deg": [row["median_error_deg"] for row in rows],
            "per_segment_median_error_deg": [row["per_segment_median_error_deg"] for row in rows],
            "geodesic_error_deg": [row["geodesic_error_deg"] for row in rows],
            "errors": [row["errors"] for row in rows]}


def descriptor_comparison(features: dict, E, train_fraction: float = 0.5, n_permutations: int = 3,
                          seed=0, estimator=None, progress: bool = True, engine=None) -> dict:
    """Sec. V-D: the same estimator and the same frame splits on several descriptors.

    Parameters
    ----------
    features : dict of str to array_like or reference
        Name (``"radial"``, ``"hog"``, ...) -> ``(n_frames, n_seg, D)`` descriptors.
    E : array_like or reference, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    train_fraction : float in (0, 1), default 0.5
        Share of the frames each split trains on; the rest are tested.
    n_permutations : int >= 1, default 3
        Random frame splits averaged (the paper's 3).
    seed : int in [0, 2**32) or numpy.random.Generator, default 0
        Seed of the frame splits (``frame_splitter``); every descriptor is tested on the same splits.
    estimator : ConfigurationEstimator or None
        None: ``ConfigurationEstimator.paper()``.
    progress : bool, default True
        A ``tqdm.auto`` bar over the units (when ``engine`` is None).
    engine : snakelab.engine.Engine or None
        Where the units run (None: in this process).

    Returns
    -------
    dict
        Lists per name: ``names``, ``dims`` (descriptor length), ``median_error_deg``,
        ``geodesic_error_deg``, ``per_segment_median_error_deg`` and ``errors``.

    Raises
    ------
    TypeError
        ``features`` is not a non-empty dict.
    ValueError
        Badly shaped arrays.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-1.0, 1.0, (60, 3, 3))
    >>> smooth, noise = np.tanh(E @ rng.normal(size=(3, 12))), rng.normal(size=(60, 3, 12))
    >>> r = descriptor_comparison({"smooth": smooth, "noise": noise}, E, n_permutations=1,
    ...                           progress=False)
    >>> r["names"], r["median_error_deg"][0] < r["median_error_deg"][1]
    (['smooth', 'noise'], True)
    """
    plan = descriptor_comparison_plan(features, E, train_fraction, n_permutations, seed, estimator)
    return run_plan(plan, engine, "descriptors", progress)


def kernel_plan(H, E, kernels=DEFAULT_KERNELS, train_fraction: float = 0.5, n_permutations: int = 3, seed=0,
                estimator=None):
    """The plan of ``kernel_study``: one unit per kernel x permutation.

    Parameters
    ----------
    H : reference or array_like, shape (n_frames, n_seg, D)
        Stereo descriptors.
    E : reference or array_like, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    kernels : sequence of str
        Names from ``estimation.KERNELS``.
    train_fraction : float in (0, 1)
        Training share of every split.
    n_permutations : int >= 1
        Random frame splits.
    seed : int in [0, 2**32) or numpy.random.Generator
        Seed of the frame splits (the same for every kernel).
    estimator : ConfigurationEstimator or None
        None: ``ConfigurationEstimator.paper()``; its ``kernel`` is varied.

    Yields
    ------
    list of snakelab.engine.Unit
        The units (kernels outer, permutations inner).

    Returns
    -------
    dict
        The result of ``kernel_study``.

    Raises
    ------
    ValueError
        An unknown kernel.
    """
    h, e, H, _ = study_inputs(H, E)
    kernels = list(kernels)
    for kernel in kernels:
        estimation.check_rbf_params(kernel, None, 0.0, None, None)
    train_fraction = check_fraction(train_fraction)
    n_perm = check_positive_int(n_permutations, "n_permutations")
    base = ConfigurationEstimator.paper() if estimator is None else estimator
    state = split_random_state(seed)
    units = [fit_unit(h, e, train_fraction, j, state, estimator_spec(clone(base).set_params(kernel=k)), shape=H.shape)
             for k in kernels for j in range(n_perm)]
    rows = [summarize_runs(r) for r in _rows((yield units), n_perm)]
    n_test = (H.shape[0] - rows[0]["n_train_frames"]) * H.shape[1]
    return {"study": "kernels", "kernels": kernels, "train_fraction": train_fraction, "n_permutations": n_perm,
            "median_error_deg": [row["median_error_deg"] for row in rows],
            "geodesic_error_deg": [row["geodesic_error_deg"] for row in rows],
            "per_segment_median_error_deg": [row["per_segment_median_error_deg"] for row in rows],
            "errors": [row["errors"] for row in rows], "fit_s": [row["fit_s"] for row in rows],
            "predict_ms_per_sample": [1e3 * row["predict_s"] / n_test for row in rows]}


def kernel_study(H, E, kernels=DEFAULT_KERNELS, train_fraction: float = 0.5, n_permutations: int = 3,
                 seed=0, estimator=None, progress: bool = True, engine=None) -> dict:
    """RBF kernels (eq. 12) side by side on the same frame splits: error, fit and predict time.

    Parameters
    ----------
    H : array_like or reference, shape (n_frames, n_seg, D)
        Stereo descriptors.
    E : array_like or reference, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    kernels : sequence of str, default ``DEFAULT_KERNELS``
        Names from ``estimation.KERNELS``.
    train_fraction : float in (0, 1), default 0.5
        Share of the frames each split trains on; the rest are tested.
    n_permutations : int >= 1, default 3
        Random frame splits averaged (the paper's 3).
    seed : int in [0, 2**32) or numpy.random.Generator, default 0
        Seed of the frame splits (``frame_splitter``); every kernel is tested on the same splits.
    estimator : ConfigurationEstimator or None
        None: ``ConfigurationEstimator.paper()``; its ``kernel`` is varied.
    progress : bool, default True
        A ``tqdm.auto`` bar over the units (when ``engine`` is None).
    engine : snakelab.engine.Engine or None
        Where the units run (None: in this process).

    Returns
    -------
    dict
        Lists per kernel: ``median_error_deg``, ``geodesic_error_deg``,
        ``per_segment_median_error_deg``, ``errors``, ``fit_s`` and ``predict_ms_per_sample``.

    Raises
    ------
    ValueError
        Badly shaped arrays or an unknown kernel.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-1.0, 1.0, (60, 3, 3))
    >>> H = np.tanh(E @ rng.normal(size=(3, 12)))
    >>> r = kernel_study(H, E, kernels=("linear", "cubic"), n_permutations=1, progress=False)
    >>> len(r["median_error_deg"]), all(t > 0 for t in r["predict_ms_per_sample"])
    (2, True)
    """
    plan = kernel_plan(H, E, kernels, train_fraction, n_permutations, seed, estimator)
    return run_plan(plan, engine, "kernels", progress)


def lookup_unit(*, H, E, train_fraction: float, seed: int, grid_step_deg: float, n_components) -> dict:
    """The look-up table's unit: fit the table on one split's pooled samples, test it on the rest.

    Parameters
    ----------
    H, E : reference or numpy.ndarray
        Descriptors ``(n_frames, n_seg, D)`` and angles ``(n_frames, n_seg, 3)`` [rad].
    train_fraction : float in (0, 1)
        Training share of the split (the first split of ``frame_splitter``).
    seed : int
        The split's seed.
    grid_step_deg : float
        The table's grid step [deg].
    n_components : float, int or None
        PCA size.

    Returns
    -------
    dict
        ``lookup_table`` (``median_error_deg``, ``geodesic_error_deg``, ``fit_s``,
        ``predict_ms_per_sample``, ``model_bytes``), ``table_entries`` and ``n_components``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-0.5, 0.5, (60, 3, 3))
    >>> H = np.tanh(E @ rng.normal(size=(3, 12)))
    >>> r = lookup_unit(H=H, E=E, train_fraction=0.5, seed=0, grid_step_deg=12.0, n_components=0.85)
    >>> r["table_entries"] > 0
    True
    """
    H, E = load(H), load(E)
    train, test = split_indices(H.shape[0], train_fraction, 0, seed)
    Htr, Etr, _ = estimation.pool_segments(H[train], E[train])
    Hte, Ete, _ = estimation.pool_segments(H[test], E[test])
    model = LookupTableEstimator(n_components=n_components, grid_step=float(np.radians(grid_step_deg)))
    t0 = time.perf_counter()
    model.fit(Htr, Etr)
    t1 = time.perf_counter()
    E_hat = model.predict(Hte)
    t2 = time.perf_counter()
    row = {"median_error_deg": metrics.median_rotational_error_deg(E_hat, Ete),
           "geodesic_error_deg": metrics.median_geodesic_error_deg(E_hat, Ete),
           "fit_s": t1 - t0, "predict_ms_per_sample": 1e3 * (t2 - t1) / max(len(Hte), 1),
           "model_bytes": int(model.table_bytes_)}
    return {"lookup_table": row, "table_entries": int(model.table_configs_.shape[0]),
            "n_components": int(model.n_components_)}


def lookup_table_plan(H, E, train_fraction: float = 0.5, seed=0, grid_step_deg: float = 6.0,
                      n_components=0.85, max_dof: int = 6, span_deg: float = 90.0):
    """The plan of ``lookup_table_study``: the table's unit and the RBF's (shared with the other studies).

    Parameters
    ----------
    H : reference or array_like, shape (n_frames, n_seg, D)
        Stereo descriptors.
    E : reference or array_like, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    train_fraction : float in (0, 1)
        Training share of the one split.
    seed : int in [0, 2**32) or numpy.random.Generator
        Seed of the split.
    grid_step_deg : float
        The table's grid step [deg].
    n_components : float, int or None
        PCA size of both models.
    max_dof : int
        ``memory_vs_dof`` up to this many degrees of freedom.
    span_deg : float
        Range of every configuration coordinate [deg] in ``memory_vs_dof``.

    Yields
    ------
    list of snakelab.engine.Unit
        The RBF's unit and the table's.

    Returns
    -------
    dict
        The result of ``lookup_table_study``.
    """
    h, e, H, _ = study_inputs(H, E)
    train_fraction = check_fraction(train_fraction)
    dof = list(range(1, check_positive_int(max_dof, "max_dof") + 1))
    state = split_random_state(seed)
    rbf_unit = fit_unit(h, e, train_fraction, 0, state, ConfigurationEstimator.paper(n_components=n_components),
                        shape=H.shape)
    n_train = int(np.floor(train_fraction * H.shape[0])) * H.shape[1]
    table_unit = Unit(lookup_unit, {"H": h, "E": e, "train_fraction": train_fraction, "seed": state,
                                    "grid_step_deg": float(grid_step_deg), "n_components": n_components},
                      label="lookup_table", cost=(n_train / 1000.0) ** 3)
    rbf, table = yield [rbf_unit, table_unit]
    n_test = rbf["n_test_frames"] * H.shape[1]
    rbf_row = {"median_error_deg": rbf["errors"]["overall"], "geodesic_error_deg": rbf["errors"]["geodesic"],
               "fit_s": rbf["fit_s"], "predict_ms_per_sample": 1e3 * rbf["predict_s"] / max(n_test, 1),
               "model_bytes": rbf["model_bytes"]}
    step = float(np.radians(grid_step_deg))
    n_feat = table["n_components"]
    mem = [lookup_table.lookup_table_bytes(d, step, np.radians(span_deg), n_feat) for d in dof]
    return {"study": "lookup_table", "train_fraction": train_fraction, "grid_step_deg": float(grid_step_deg),
            "n_components": n_feat, "table_entries": table["table_entries"], "rbf": rbf_row,
            "lookup_table": table["lookup_table"],
            "memory_vs_dof": {"dof": dof, "bytes": mem, "span_deg": float(span_deg)}}


def lookup_table_study(H, E, train_fraction: float = 0.5, seed=0, grid_step_deg: float = 6.0,
                       n_components=0.85, max_dof: int = 6, span_deg: float = 90.0, engine=None) -> dict:
    """The predecessor's look-up table (Sec. III) against the RBF inverse map.

    Both are trained on the same frames (pooled segments; the table is built over the
    three Euler angles, the configuration coordinates of the pooled problem) and tested
    on the rest: median error, fit and predict time, model memory (the table's bytes
    against the RBF's nodes and coefficients).

    Parameters
    ----------
    H : array_like or reference, shape (n_frames, n_seg, D)
        Stereo descriptors.
    E : array_like or reference, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    train_fraction : float in (0, 1), default 0.5
        Share of the frames both models train on; the rest are tested.
    seed : int in [0, 2**32) or numpy.random.Generator, default 0
        Seed of the one ``frame_splitter`` split.
    grid_step_deg : float, default 6.0
        The table's grid step [deg].
    n_components : float, int or None, default 0.85
        PCA size of both models.
    max_dof : int, default 6
        ``memory_vs_dof`` gives the full table's bytes for 1..``max_dof`` degrees of
        freedom at the same grid step over ``span_deg`` per coordinate (the paper's
        argument: fine with 2 DOF, not with more).
    span_deg : float, default 90.0
        Range of every configuration coordinate [deg] in ``memory_vs_dof``.
    engine : snakelab.engine.Engine or None
        Where the two units run (None: in this process).

    Returns
    -------
    dict
        ``rbf`` and ``lookup_table`` (each ``median_error_deg``, ``geodesic_error_deg``,
        ``fit_s``, ``predict_ms_per_sample``, ``model_bytes``), ``table_entries``,
        ``n_components`` and ``memory_vs_dof``.

    Raises
    ------
    ValueError
        Badly shaped arrays, a bad fraction, or a table above the estimator's
        ``max_entries``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-0.5, 0.5, (60, 3, 3))
    >>> H = np.tanh(E @ rng.normal(size=(3, 12)))
    >>> r = lookup_table_study(H, E, grid_step_deg=12.0, max_dof=3)
    >>> r["memory_vs_dof"]["dof"], r["rbf"]["model_bytes"] > 0
    ([1, 2, 3], True)
    """
    plan = lookup_table_plan(H, E, train_fraction, seed, grid_step_deg, n_components, max_dof, span_deg)
    return run_plan(plan, engine, "lookup_table")


# ---------------------------------------------------------------- Fig. 7

def stability_unit(*, points, seed: int, example: int, noise_levels, n_trials: int, options: dict) -> dict:
    """One example of the stability study: ``descriptors.descriptor_stability`` of one segment view.

    Parameters
    ----------
    points : reference or array_like, shape (n, 2)
        The segment's edge points in one camera [px].
    seed : int
        The study's seed; the example's noise is drawn from
        ``SeedSequence(seed, spawn_key=(example,))``, whatever runs before or beside it.
    example : int >= 0
        The example's index.
    noise_levels : sequence of float
        Centre noise [px].
    n_trials : int
        Noisy centres per level.
    options : dict
        Further arguments of ``descriptor_stability``.

    Returns
    -------
    dict
        ``descriptor_stability``'s result.

    Examples
    --------
    >>> a = np.linspace(0, 2 * np.pi, 100, endpoint=False)
    >>> pts = np.c_[30 * np.cos(a), 10 * np.sin(a)] + 80
    >>> r = stability_unit(points=pts, seed=0, example=0, noise_levels=[0.5, 2.0], n_trials=20, options={})
    >>> bool(r["pd_2px"] > r["pd_0.5px"])
    True
    """
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(example),)))
    return descriptors.descriptor_stability(load(points), rng=rng, noise_levels=noise_levels,
                                            n_trials=n_trials, **options)


def stability_plan(dataset: Dataset, n_examples: int = 6, noise_levels=descriptors.DEFAULT_NOISE_LEVELS,
                   n_trials: int = 400, seed=0, **stability_options):
    """The plan of ``stability_study``: the examples are found here, each one is a unit.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        The frames whose left-camera views are measured, first frames first.
    n_examples : int
        Segment views measured.
    noise_levels : sequence of float
        Centre noise [px].
    n_trials : int
        Noisy centres per level.
    seed : int or numpy.random.Generator
        Seed of the centre noise.
    **stability_options
        Further arguments of ``descriptors.descriptor_stability``.

    Yields
    ------
    list of snakelab.engine.Unit
        One unit per example.

    Returns
    -------
    dict
        The result of ``stability_study``.

    Raises
    ------
    ValueError
        No visible segment in the data set.
    """
    n_examples = check_positive_int(n_examples, "n_examples")
    state = split_random_state(seed)
    segmenter = features.fit_segmenter(dataset)
    found, where = [], []
    for i in range(len(dataset)):
        edges = segmenter.edge_points(dataset.frame(i).left)
        for k, pts in enumerate(edges):
            if len(pts) >= 20 and len(found) < n_examples:
                found.append(np.asarray(pts, dtype=float))
                where.append((i, k))
        if len(found) >= n_examples:
            break
    if not found:
        raise ValueError("dataset has no visible segment to run the stability study on")
    levels = [float(v) for v in np.ravel(noise_levels)]
    units = [Unit(stability_unit, {"points": ref(pts), "seed": state, "example": j, "noise_levels": levels,
                                   "n_trials": int(n_trials), "options": dict(stability_options)},
                  label="stability", cost=0.05) for j, pts in enumerate(found)]
    results = yield units
    levels = np.asarray(results[0]["noise_levels"], dtype=float)
    curves = np.array([r["mean_pd"] for r in results])
    mean = curves.mean(axis=0)
    slope0 = float(np.sum(levels * mean) / np.sum(levels * levels))
    A = np.stack([levels, np.ones_like(levels)], 1)
    (slope, intercept), *_ = np.linalg.lstsq(A, mean, rcond=None)
    return {
        "study": "stability", "noise_levels": levels.tolist(), "n_trials": int(n_trials),
        "n_examples": len(results), "examples": [{"frame": i, "segment": k} for i, k in where],
        "mean_pd": mean.tolist(), "std_pd": curves.std(axis=0).tolist(), "per_example": curves.tolist(),
        "slope": float(slope), "intercept": float(intercept), "slope_origin": slope0,
        "slopes_per_example": [float(r["slope_origin"]) for r in results],
        "pd_0.5px": float(np.mean([r["pd_0.5px"] for r in results])),
        "pd_2px": float(np.mean([r["pd_2px"] for r in results])),
        "empty": results[0]["empty"], "floor": results[0]["floor"], "sigma": results[0]["sigma"],
    }


def stability_study(dataset: Dataset, n_examples: int = 6, noise_levels=descriptors.DEFAULT_NOISE_LEVELS,
                    n_trials: int = 400, seed=0, engine=None, **stability_options) -> dict:
    """Fig. 7: the descriptor's percent difference (eqs. 18-19) against centre noise [px].

    The paper measures one segment in one camera; we take the left-camera K-means edge
    points of every segment of the first frames until ``n_examples`` segment views are
    collected, run ``descriptors.descriptor_stability`` (``n_trials`` noisy centres per
    level) on each, one unit per example with its own noise stream, and average the curves.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        The frames whose left-camera views are measured, first frames first.
    n_examples : int, default 6
        Segment views measured.
    noise_levels : sequence of float, default ``descriptors.DEFAULT_NOISE_LEVELS``
        Centre noise [px].
    n_trials : int, default 400
        Noisy centres per level (the paper's 400).
    seed : int or numpy.random.Generator, default 0
        Seed of the centre noise: example ``j`` draws from ``SeedSequence(seed,
        spawn_key=(j,))``; the same seed, the same curves, in any order on any worker.
    engine : snakelab.engine.Engine or None
        Where the units run (None: in this process).
    **stability_options
        Further arguments of ``descriptors.descriptor_stability``.

    Returns
    -------
    dict
        ``noise_levels``, ``mean_pd`` (mean over examples), ``std_pd`` (spread over
        examples), ``per_example`` curves, the best-fit line of the mean curve (``slope``
        [%/px] and ``intercept`` [%]; also ``slope_origin`` through the origin),
        ``pd_0.5px``/``pd_2px`` (mean over examples) and the examples' own slopes.

    Raises
    ------
    ValueError
        No visible segment in the data set, or bad options.

    Examples
    --------
    >>> r = stability_study(benchmark_dataset(8, progress=False), n_examples=2)  # doctest: +SKIP
    >>> r["slope"] > 0  # doctest: +SKIP
    True
    """
    plan = stability_plan(dataset, n_examples, noise_levels, n_trials, seed, **stability_options)
    return run_plan(plan, engine, "stability")


# ---------------------------------------------------------------- the study records

def _descriptor_data(ctx) -> dict:
    """Every registered descriptor of the benchmark, by name (references; computed once, cached)."""
    from .common import benchmark_features

    out = {}
    for name in descriptors.descriptor_names():
        if name != "radial":
            benchmark_features(ctx.dataset, name, n_jobs=ctx.n_jobs, progress=ctx.progress, cache_dir=ctx.cache_dir)
        out[name] = features.descriptors_ref(ctx.dataset, name, cache_dir=ctx.cache_dir)
    return out


DESCRIPTOR_DATA = Need("descriptors", "descriptors of the descriptor study", _descriptor_data)
"""The benchmark described by every registered descriptor (``descriptors.DESCRIPTORS``)."""


def labelled_descriptors(by_name) -> dict:
    """``{label: descriptors}`` of the registered descriptors, in registration order.

    Parameters
    ----------
    by_name : Mapping
        Descriptors (arrays or references) by registered name (``descriptors.descriptor_names``).

    Returns
    -------
    dict
        The same values keyed by each descriptor's ``label`` (``"radial histogram"``, ``"HoG"``, ...).
    """
    return {descriptors.get_descriptor(n).label: by_name[n] for n in descriptors.descriptor_names()}


def _sizes(ctx):
    return check_level(ctx.level)


def _training_size(ctx):
    c = _sizes(ctx)
    return training_size_plan(ctx.H_ref, ctx.E_ref, c["fractions"], c["n_permutations"], ctx.seed)


def _pca_dimensionality(ctx):
    c = _sizes(ctx)
    return pca_dimensionality_plan(ctx.H_ref, ctx.E_ref, c["variances"], n_permutations=c["n_permutations"],
                                   seed=ctx.seed)


def _stability(ctx):
    c = _sizes(ctx)
    return stability_plan(ctx.dataset, c["stability_examples"], n_trials=c["stability_trials"], seed=ctx.seed)


def _descriptors(ctx):
    return descriptor_comparison_plan(labelled_descriptors(ctx.data["descriptors"]), ctx.E_ref,
                                      n_permutations=_sizes(ctx)["n_permutations"], seed=ctx.seed)


def _kernels(ctx):
    c = _sizes(ctx)
    return kernel_plan(ctx.H_ref, ctx.E_ref, c["kernels"], n_permutations=c["n_permutations"], seed=ctx.seed)


def _lookup_table(ctx):
    return lookup_table_plan(ctx.H_ref, ctx.E_ref, seed=ctx.seed, grid_step_deg=_sizes(ctx)["lookup_grid_deg"])


def _training_size_summary(results: dict) -> dict:
    ts, pca, meta = results["training_size"], results["pca_dimensionality"], results["_meta"]
    fr, err = np.asarray(ts["fractions"]), np.asarray(ts["median_error_deg"])
    i10, i50 = int(np.argmin(np.abs(fr - 0.1))), int(np.argmin(np.abs(fr - 0.5)))
    best = int(np.nanargmin(err))
    return {
        "level": meta["level"], "seed": meta["seed"], "n_frames": meta["n_frames"],
        "descriptor_dim": meta["descriptor_dim"], "n_permutations": int(ts["n_permutations"]),
        "n_train_frames_at_10pct": int(ts["n_train_frames"][i10]),
        "median_error_deg_at_10pct": float(err[i10]), "median_error_deg_at_50pct": float(err[i50]),
        "best_median_error_deg": float(err[best]), "best_training_fraction": float(fr[best]),
        "default_pca_variance": float(ConfigurationEstimator.paper().n_components),
        "best_median_error_deg_any_setting": float(np.nanmin(
            [err[best], pca["best_median_error_deg"], *pca["followup"]["median_error_deg"]])),
        "per_segment_median_error_deg": list(map(float, ts["per_segment_median_error_deg"][i50])),
    }


def _training_size_rows(s: dict) -> list:
    seg = ", ".join(f"{e:.2f}" for e in s["per_segment_median_error_deg"])
    return [
        ("samples (frames)", f"{PAPER['n_samples']}", f"{s['n_frames']}"),
        ("stereo descriptor dimension", f"{PAPER['descriptor_dim']}", f"{s['descriptor_dim']}"),
        ("random permutations per setting", f"{PAPER['n_permutations']}", f"{s['n_permutations']}"),
        ("median error, 10 % training [deg]", f"{PAPER['median_error_deg_at_10pct']:.2f} (348 frames)",
         f"{s['median_error_deg_at_10pct']:.2f} ({s['n_train_frames_at_10pct']} frames)"),
        ("median error, 50 % training [deg]", "-", f"{s['median_error_deg_at_50pct']:.2f}"),
        ("median error per segment, 50 % [deg]", "- (pooled only)", seg),
        (f"best median error, training sizes, PCA {100 * s['default_pca_variance']:.0f} % [deg]",
         f"~{PAPER['best_median_error_deg']:.2f} (most data)",
         f"{s['best_median_error_deg']:.2f} ({100 * s['best_training_fraction']:.0f} % training)"),
        ("best median error, any study setting [deg]", f"~{PAPER['best_median_error_deg']:.2f}",
         f"{s['best_median_error_deg_any_setting']:.2f}"),
    ]


def _pca_summary(results: dict) -> dict:
    pca = results["pca_dimensionality"]
    return {"best_pca_dims": float(pca["best_dims"]), "best_pca_variance": float(pca["best_variance"]),
            "pca_best_median_error_deg": float(pca["best_median_error_deg"])}


def _pca_rows(s: dict) -> list:
    return [("best PCA dimensions (variance)", "~30 (80-85 %)",
             f"{s['best_pca_dims']:.0f} ({100 * s['best_pca_variance']:.0f} %)")]


def _stability_summary(results: dict) -> dict:
    st = results["stability"]
    return {"stability_slope_pct_per_px": float(st["slope"]), "stability_pd_pct_at_0_5px": float(st["pd_0.5px"]),
            "stability_pd_pct_at_2px": float(st["pd_2px"])}


def _stability_rows(s: dict) -> list:
    return [("stability PD at 0.5 px [%]", f"{PAPER['stability_pd_pct_at_0_5px']}",
             f"{s['stability_pd_pct_at_0_5px']:.1f}"),
            ("stability PD at 2 px [%]", f"{PAPER['stability_pd_pct_at_2px']}", f"{s['stability_pd_pct_at_2px']:.1f}"),
            ("stability slope [%/px]", f"~{PAPER['stability_slope_pct_per_px']}",
             f"{s['stability_slope_pct_per_px']:.1f}")]


def _descriptor_summary(results: dict) -> dict:
    desc = results["descriptors"]
    errors = dict(zip(desc["names"], map(float, desc["median_error_deg"]), strict=True))
    return {"hog_median_error_deg": errors[descriptors.get_descriptor("hog").label]}


def _descriptor_rows(s: dict) -> list:
    return [("HoG median error [deg]", "~100 and more", f"{s['hog_median_error_deg']:.1f}")]


STUDIES = (
    Study("training_size", _training_size, lambda ctx: {"fractions": _sizes(ctx)["fractions"],
                                                        "n_permutations": _sizes(ctx)["n_permutations"]},
          summary=_training_size_summary, rows=_training_size_rows,
          figures=(("fig5-training-size.png", "experiments:plot_training_size"),)),
    Study("pca_dimensionality", _pca_dimensionality, lambda ctx: {"variances": _sizes(ctx)["variances"],
                                                                  "n_permutations": _sizes(ctx)["n_permutations"]},
          summary=_pca_summary, rows=_pca_rows,
          figures=(("fig6-pca-dimensionality.png", "experiments:plot_pca_dimensionality"),)),
    Study("stability", _stability, lambda ctx: {"examples": _sizes(ctx)["stability_examples"],
                                                "trials": _sizes(ctx)["stability_trials"]},
          summary=_stability_summary, rows=_stability_rows,
          figures=(("fig7-stability.png", "experiments:plot_stability"),)),
    Study("descriptors", _descriptors, lambda ctx: {"n_permutations": _sizes(ctx)["n_permutations"],
                                                    "descriptors": list(descriptors.descriptor_names())},
          needs=(DESCRIPTOR_DATA,), summary=_descriptor_summary, rows=_descriptor_rows,
          figures=(("hog-vs-radial.png", "experiments:plot_descriptor_comparison"),)),
    Study("kernels", _kernels, lambda ctx: {"kernels": _sizes(ctx)["kernels"],
                                            "n_permutations": _sizes(ctx)["n_permutations"]},
          figures=(("rbf-kernels.png", "experiments:plot_kernels"),)),
    Study("lookup_table", _lookup_table, lambda ctx: {"grid_deg": _sizes(ctx)["lookup_grid_deg"]},
          figures=(("lookup-table.png", "experiments:plot_lookup_table"),)),
)
"""The paper's studies (Figs. 5-7, Sec. V-D, the kernels and the look-up table) as study records."""
