"""The paper's studies (Sec. V, Figs. 5-7, Sec. V-D) and their direct variants, as tidy results.

One job: the side-by-side reproduction. Each function returns a plain dict of numbers and
lists (JSON-serialisable, degrees for errors): ``training_size_study`` (Fig. 5),
``pca_dimensionality_study`` (Fig. 6), ``stability_study`` (Fig. 7),
``descriptor_comparison`` (Sec. V-D, HoG), ``kernel_study`` (RBF kernels, eq. 12) and
``lookup_table_study`` (the predecessor of Sec. III).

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
from .._checks import as_generator, check_positive_int
from ..dataset import Dataset
from ..estimation import ConfigurationEstimator
from ..lookup_table import LookupTableEstimator
from .common import (
    DEFAULT_FRACTIONS,
    DEFAULT_KERNELS,
    DEFAULT_VARIANCES,
    check_fraction,
    check_study_data,
    cross_validate_frames,
    frame_splitter,
    mean_or_nan,
    progress_bar,
    segment_means,
    split_random_state,
)

__all__ = ["descriptor_comparison", "kernel_study", "lookup_table_study", "pca_dimensionality_study",
           "stability_study", "training_size_study"]


# ---------------------------------------------------------------- Fig. 5

def training_size_study(H, E, fractions=DEFAULT_FRACTIONS, n_permutations: int = 3, seed=0,
                        estimator=None, progress: bool = True) -> dict:
    """Fig. 5: overall median rotational error against the fraction of frames used to train.

    For each fraction, ``n_permutations`` random frame splits (``frame_splitter``, the
    same frame orders for every fraction) train a clone of ``estimator`` on that share
    of the frames and test it on the rest.

    Parameters
    ----------
    H : array_like, shape (n_frames, n_seg, D)
        Stereo descriptors.
    E : array_like, shape (n_frames, n_seg, 3)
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
        A ``tqdm.auto`` bar over the fractions.

    Returns
    -------
    dict
        Lists per fraction: ``median_error_deg`` (mean over splits),
        ``median_error_deg_std``, ``geodesic_error_deg``, ``per_segment_median_error_deg``
        (``[fraction][segment]``), ``n_train_frames``, ``n_train_samples``,
        ``n_components``, ``fit_s`` and ``per_permutation`` errors.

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
    H, E = check_study_data(H, E)
    fractions = [check_fraction(f, "fractions") for f in fractions]
    estimator = ConfigurationEstimator.paper() if estimator is None else estimator
    state = split_random_state(seed)
    runs = [cross_validate_frames(estimator, H, E, frame_splitter(f, n_permutations, state))
            for f in progress_bar(fractions, len(fractions), "training size", progress)]
    return {
        "study": "training_size",
        "fractions": fractions,
        "n_permutations": len(runs[0]),
        "n_frames": int(H.shape[0]),
        "n_train_frames": [row[0]["n_train_frames"] for row in runs],
        "n_train_samples": [mean_or_nan([r["n_train_samples"] for r in row]) for row in runs],
        "median_error_deg": [mean_or_nan([r["overall"] for r in row]) for row in runs],
        "median_error_deg_std": [float(np.std([r["overall"] for r in row])) for row in runs],
        "geodesic_error_deg": [mean_or_nan([r["geodesic"] for r in row]) for row in runs],
        "per_segment_median_error_deg": [segment_means(row) for row in runs],
        "n_components": [mean_or_nan([r["n_components"] for r in row]) for row in runs],
        "fit_s": [mean_or_nan([r["fit_s"] for r in row]) for row in runs],
        "per_permutation": [[r["overall"] for r in row] for row in runs],
    }


# ---------------------------------------------------------------- Fig. 6

def pca_dimensionality_study(H, E, variances=DEFAULT_VARIANCES, train_fraction: float = 0.5,
                             n_permutations: int = 3, followup_fraction: float = 0.9, seed=0,
                             estimator=None, progress: bool = True) -> dict:
    """Fig. 6: overall median error against the PCA variance kept (eq. 11), 50/50 split.

    Then the paper's follow-up: every setting with more dimensions than the best one is
    retrained on ``followup_fraction`` of the frames (tested on the rest) to see whether
    the over-fitting dip recovers with more data.

    Parameters
    ----------
    H : array_like, shape (n_frames, n_seg, D)
        Stereo descriptors.
    E : array_like, shape (n_frames, n_seg, 3)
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
        Show a ``tqdm.auto`` progress bar.

    Returns
    -------
    dict
        Per variance level ``dims`` (mean eigen-feature count), ``median_error_deg``,
        ``per_segment_median_error_deg``; the best level (``best_variance``,
        ``best_dims``, ``best_median_error_deg``) and ``followup`` (the levels retrained,
        their errors at ``train_fraction`` and at ``followup_fraction``).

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
    H, E = check_study_data(H, E)
    train_fraction = check_fraction(train_fraction)
    followup_fraction = check_fraction(followup_fraction, "followup_fraction")
    variances = [float(v) for v in variances]
    if any(not (0.0 < v <= 1.0) for v in variances):
        raise ValueError(f"variances must lie in (0, 1], got {variances!r}")
    base = ConfigurationEstimator.paper() if estimator is None else estimator
    state = split_random_state(seed)

    def run(levels, fraction, desc):
        cv = frame_splitter(fraction, n_permutations, state)
        return [cross_validate_frames(clone(base).set_params(n_components=v), H, E, cv)
                for v in progress_bar(levels, len(levels), desc, progress)]

    rows = run(variances, train_fraction, "PCA variance")
    errors = [mean_or_nan([r["overall"] for r in row]) for row in rows]
    dims = [mean_or_nan([r["n_components"] for r in row]) for row in rows]
    best = int(np.nanargmin(errors))
    higher = [i for i in range(len(variances)) if dims[i] > dims[best]]
    follow = {"variances": [variances[i] for i in higher], "dims": [dims[i] for i in higher],
              "median_error_deg_at_train_fraction": [errors[i] for i in higher],
              "median_error_deg": [], "dims_followup": [], "train_fraction": followup_fraction}
    if higher:
        frows = run([variances[i] for i in higher], followup_fraction, "PCA follow-up")
        follow["median_error_deg"] = [mean_or_nan([r["overall"] for r in row]) for row in frows]
        follow["dims_followup"] = [mean_or_nan([r["n_components"] for r in row]) for row in frows]
    return {
        "study": "pca_dimensionality",
        "variances": variances,
        "train_fraction": train_fraction,
        "n_permutations": len(rows[0]),
        "dims": dims,
        "median_error_deg": errors,
        "per_segment_median_error_deg": [segment_means(row) for row in rows],
        "best_variance": variances[best],
        "best_dims": dims[best],
        "best_median_error_deg": errors[best],
        "followup": follow,
    }


# ---------------------------------------------------------------- Sec. V-D and beyond

def descriptor_comparison(features: dict, E, train_fraction: float = 0.5, n_permutations: int = 3,
                          seed=0, estimator=None, progress: bool = True) -> dict:
    """Sec. V-D: the same estimator and the same frame splits on several descriptors.

    Parameters
    ----------
    features : dict of str to array_like
        Name (``"radial"``, ``"hog"``, ...) -> ``(n_frames, n_seg, D)`` descriptors.
    E : array_like, shape (n_frames, n_seg, 3)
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
        Show a ``tqdm.auto`` progress bar.

    Returns
    -------
    dict
        Lists per name: ``names``, ``dims`` (descriptor length), ``median_error_deg``,
        ``geodesic_error_deg`` and ``per_segment_median_error_deg``.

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
    if not isinstance(features, dict) or not features:
        raise TypeError("features must be a non-empty dict name -> (n_frames, n_seg, D) array")
    estimator = ConfigurationEstimator.paper() if estimator is None else estimator
    cv = frame_splitter(train_fraction, n_permutations, split_random_state(seed))
    out = {"study": "descriptor_comparison", "train_fraction": float(train_fraction),
           "n_permutations": int(n_permutations), "names": [], "dims": [],
           "median_error_deg": [], "per_segment_median_error_deg": [], "geodesic_error_deg": []}
    for name, H in progress_bar(features.items(), len(features), "descriptors", progress):
        runs = cross_validate_frames(estimator, H, E, cv)
        out["names"].append(name)
        out["dims"].append(int(np.shape(H)[2]))
        out["median_error_deg"].append(mean_or_nan([r["overall"] for r in runs]))
        out["geodesic_error_deg"].append(mean_or_nan([r["geodesic"] for r in runs]))
        out["per_segment_median_error_deg"].append(segment_means(runs))
    return out


def kernel_study(H, E, kernels=DEFAULT_KERNELS, train_fraction: float = 0.5, n_permutations: int = 3,
                 seed=0, estimator=None, progress: bool = True) -> dict:
    """RBF kernels (eq. 12) side by side on the same frame splits: error, fit and predict time.

    Parameters
    ----------
    H : array_like, shape (n_frames, n_seg, D)
        Stereo descriptors.
    E : array_like, shape (n_frames, n_seg, 3)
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
        Show a ``tqdm.auto`` progress bar.

    Returns
    -------
    dict
        Lists per kernel: ``median_error_deg``, ``geodesic_error_deg``,
        ``per_segment_median_error_deg``, ``fit_s`` and ``predict_ms_per_sample``.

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
    H, E = check_study_data(H, E)
    base = ConfigurationEstimator.paper() if estimator is None else estimator
    cv = frame_splitter(train_fraction, n_permutations, split_random_state(seed))
    out = {"study": "kernels", "kernels": list(kernels), "train_fraction": float(train_fraction),
           "n_permutations": int(n_permutations), "median_error_deg": [], "geodesic_error_deg": [],
           "per_segment_median_error_deg": [], "fit_s": [], "predict_ms_per_sample": []}
    for kernel in progress_bar(list(kernels), len(kernels), "kernels", progress):
        runs = cross_validate_frames(clone(base).set_params(kernel=kernel), H, E, cv)
        out["median_error_deg"].append(mean_or_nan([r["overall"] for r in runs]))
        out["geodesic_error_deg"].append(mean_or_nan([r["geodesic"] for r in runs]))
        out["per_segment_median_error_deg"].append(segment_means(runs))
        out["fit_s"].append(mean_or_nan([r["fit_s"] for r in runs]))
        out["predict_ms_per_sample"].append(mean_or_nan(
            [1e3 * r["predict_s"] / ((H.shape[0] - r["n_train_frames"]) * H.shape[1]) for r in runs]))
    return out


def lookup_table_study(H, E, train_fraction: float = 0.5, seed=0, grid_step_deg: float = 6.0,
                       n_components=0.85, max_dof: int = 6, span_deg: float = 90.0) -> dict:
    """The predecessor's look-up table (Sec. III) against the RBF inverse map.

    Both are trained on the same frames (pooled segments; the table is built over the
    three Euler angles, the configuration coordinates of the pooled problem) and tested
    on the rest: median error, fit and predict time, model memory (the table's bytes
    against the RBF's nodes and coefficients).

    Parameters
    ----------
    H : array_like, shape (n_frames, n_seg, D)
        Stereo descriptors.
    E : array_like, shape (n_frames, n_seg, 3)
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
    H, E = check_study_data(H, E)
    train, test = next(frame_splitter(train_fraction, 1, seed).split(H))
    Htr, Etr, _ = estimation.pool_segments(H[train], E[train])
    Hte, Ete, _ = estimation.pool_segments(H[test], E[test])
    step = float(np.radians(grid_step_deg))
    rows = {}
    for name, model in (("rbf", ConfigurationEstimator.paper(n_components=n_components)),
                        ("lookup_table", LookupTableEstimator(n_components=n_components, grid_step=step))):
        t0 = time.perf_counter()
        model.fit(Htr, Etr)
        t1 = time.perf_counter()
        E_hat = model.predict(Hte)
        t2 = time.perf_counter()
        nbytes = int(model.nbytes() if name == "rbf" else model.table_bytes_)
        rows[name] = {"median_error_deg": metrics.median_rotational_error_deg(E_hat, Ete),
                      "geodesic_error_deg": metrics.median_geodesic_error_deg(E_hat, Ete),
                      "fit_s": t1 - t0, "predict_ms_per_sample": 1e3 * (t2 - t1) / max(len(Hte), 1),
                      "model_bytes": nbytes}
    n_feat = int(model.n_components_)
    dof = list(range(1, check_positive_int(max_dof, "max_dof") + 1))
    mem = [lookup_table.lookup_table_bytes(d, step, np.radians(span_deg), n_feat) for d in dof]
    return {"study": "lookup_table", "train_fraction": float(train_fraction),
            "grid_step_deg": float(grid_step_deg), "n_components": n_feat,
            "table_entries": int(model.table_configs_.shape[0]), "rbf": rows["rbf"],
            "lookup_table": rows["lookup_table"],
            "memory_vs_dof": {"dof": dof, "bytes": mem, "span_deg": float(span_deg)}}

# ---------------------------------------------------------------- Fig. 7

def stability_study(dataset: Dataset, n_examples: int = 6, noise_levels=descriptors.DEFAULT_NOISE_LEVELS,
                    n_trials: int = 400, seed=0, **stability_options) -> dict:
    """Fig. 7: the descriptor's percent difference (eqs. 18-19) against centre noise [px].

    The paper measures one segment in one camera; we take the left-camera K-means edge
    points of every segment of the first frames until ``n_examples`` segment views are
    collected, run ``descriptors.descriptor_stability`` (``n_trials`` noisy centres per
    level) on each and average the curves.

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
        Seed of the centre noise (``numpy.random.Generator``); the same seed, the same curves.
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
    n_examples = check_positive_int(n_examples, "n_examples")
    segmenter = features.fit_segmenter(dataset)
    rng = as_generator(seed)
    results, where = [], []
    for i in range(len(dataset)):
        edges = segmenter.edge_points(dataset.frame(i).left)
        for k, pts in enumerate(edges):
            if len(pts) >= 20 and len(results) < n_examples:
                results.append(descriptors.descriptor_stability(
                    pts, rng=rng, noise_levels=noise_levels, n_trials=n_trials, **stability_options))
                where.append((i, k))
        if len(results) >= n_examples:
            break
    if not results:
        raise ValueError("dataset has no visible segment to run the stability study on")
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
