"""The paper's studies (Sec. V, Figs. 5-7) and the ones that go beyond it, as tidy results.

One job: run each study and return a plain dict of numbers and lists (JSON-serialisable,
degrees for errors), so the notebooks and ``make reproduce`` show the same computation.
Every function takes arrays (stereo descriptors ``H`` ``(n_frames, n_seg, D)`` and Euler
targets ``E`` ``(n_frames, n_seg, 3)``, radians) or a dataset. Splits are by *frame*
(the three segments of a frame are either all in training or all in testing), drawn by
``sklearn.model_selection.ShuffleSplit`` (``frame_splitter``): every setting is averaged
over ``n_permutations`` random splits (the paper uses 3) and scored by
``sklearn.model_selection.cross_validate`` with the error measures of ``snakelab.metrics``.

* ``training_size_study`` -- Fig. 5: median error against the training fraction.
* ``pca_dimensionality_study`` -- Fig. 6: median error against the PCA variance kept,
  then the high-dimensional settings retrained with more data.
* ``stability_study`` -- Fig. 7: descriptor percent difference against centre noise.
* ``descriptor_comparison`` -- Sec. V-D: the same pipeline on HoG descriptors.
* ``kernel_study`` -- RBF kernels side by side (accuracy and time).
* ``lookup_table_study`` -- the predecessor's look-up table against the RBF inverse map.
* ``physics_study`` -- the constant-curvature model's error beside the vision estimator's.

``PAPER`` holds the paper's headline figures for the side-by-side tables.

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
from collections.abc import Mapping
from types import MappingProxyType

import numpy as np
from sklearn.base import clone
from sklearn.model_selection import ShuffleSplit, cross_validate

from . import descriptors, estimation, features, lookup_table, metrics
from ._checks import as_float_array, as_generator, check_positive_int
from .dataset import Dataset, make_dataset
from .estimation import ConfigurationEstimator
from .kinematics import rotation_angle
from .lookup_table import LookupTableEstimator

__all__ = ["DEFAULT_FRACTIONS", "DEFAULT_KERNELS", "DEFAULT_VARIANCES", "PAPER", "PHYSICS_BENCHMARK",
           "STANDARD_BENCHMARK", "benchmark_dataset", "benchmark_features", "cross_validate_frames",
           "descriptor_comparison", "frame_splitter", "kernel_study", "lookup_table_study",
           "model_error_sweep", "model_error_vs_contact", "pca_dimensionality_study", "physics_study",
           "stability_study", "training_size_study"]

PAPER = MappingProxyType({
    "n_samples": 3483,
    "n_bins": 120,
    "descriptor_dim": 240,
    "median_error_deg_at_10pct": 2.77,
    "n_train_at_10pct": 348,
    "best_median_error_deg": 1.43,
    "best_pca_dims": 30,
    "best_pca_variance": (0.80, 0.85),
    "stability_pd_pct_at_0_5px": 4.3,
    "stability_pd_pct_at_2px": 12.8,
    "stability_slope_pct_per_px": 5.2,
    "stability_trials": 400,
    "hog_median_error_deg": 100.0,
    "n_permutations": 3,
})
"""The paper's headline figures (Sec. V; see DESIGN.md "Reading the paper"), read-only."""

STANDARD_BENCHMARK = MappingProxyType({
    "n_frames": 3483, "seed": 0, "workspace": "standard",
    "render_options": MappingProxyType({"background": "bench", "noise_sigma": 3.0}),
})
"""The standard benchmark: the paper's 3483 frames, standard workspace (every segment bent
by up to 45 deg), seed 0, textured bench background with sensor noise. Read-only, nested
options included (``dict(...)`` gives an editable copy)."""

PHYSICS_BENCHMARK = MappingProxyType({
    "n_frames": 1000, "seed": 1,
    "physics_options": MappingProxyType({"tip_load": 0.1}),
})
"""Physics-perturbed frames: gravity (default) plus a 0.1 N tip load, rendered like the
standard benchmark (``make_dataset(..., shapes="physics")``). Read-only, like
``STANDARD_BENCHMARK``."""

DEFAULT_FRACTIONS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
"""Training fractions of Fig. 5."""
DEFAULT_VARIANCES = (0.5, 0.6, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 0.97, 0.99)
"""PCA variance fractions of Fig. 6."""
DEFAULT_KERNELS = ("thin_plate_spline", "multiquadric", "gaussian", "linear", "cubic")
"""RBF kernels compared by ``kernel_study`` (those the paper lists)."""


# ---------------------------------------------------------------- shared plumbing

def _check_data(H, E):
    H = as_float_array(H, "H", finite=False)
    E = as_float_array(E, "E", finite=False)
    if H.ndim != 3:
        raise ValueError(f"H must have shape (n_frames, n_seg, D) (stereo descriptors), got {H.shape}")
    if E.shape != H.shape[:2] + (3,):
        raise ValueError(f"E must have shape {H.shape[:2] + (3,)} (ZYX Euler angles in rad) "
                         f"to match H {H.shape}, got {E.shape}")
    return H, E


def _check_fraction(f, name="train_fraction"):
    if isinstance(f, (bool, str)) or not np.isscalar(f) or not (0.0 < float(f) < 1.0):
        raise ValueError(f"{name} must lie strictly between 0 and 1, got {f!r}")
    return float(f)


def _random_state(seed) -> int:
    """``ShuffleSplit``'s ``random_state`` from an integer seed or a ``numpy.random.Generator``."""
    if isinstance(seed, np.random.Generator):
        return int(seed.integers(2**32 - 1))
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        if not 0 <= seed < 2**32:
            raise ValueError(f"seed must be an integer in [0, 2**32), got {seed}")
        return int(seed)
    raise TypeError(f"seed must be a numpy.random.Generator or an integer seed, got {type(seed).__name__}")


def frame_splitter(train_fraction: float, n_permutations: int = 3, seed=0) -> ShuffleSplit:
    """Random splits of the frames: ``floor(train_fraction * n)`` train, the rest test.

    Applied to ``(n_frames, n_seg, D)`` arrays the splits are by frame. With an integer
    ``seed`` the same seed gives the same frame orders for every fraction, so the
    training sets of larger fractions contain those of smaller ones.

    Parameters
    ----------
    train_fraction : float in (0, 1)
        Share of the frames used for training.
    n_permutations : int >= 1, default 3
        Random splits (the paper averages 3).
    seed : int in [0, 2**32) or numpy.random.Generator, default 0
        An integer is ``ShuffleSplit``'s ``random_state``; a generator draws one.

    Returns
    -------
    sklearn.model_selection.ShuffleSplit
        ``n_permutations`` splits; ``split(X)`` yields ``(train, test)`` index arrays over
        the first axis of ``X`` (the frames).

    Raises
    ------
    ValueError
        A fraction outside ``(0, 1)`` or a negative seed.
    TypeError
        A seed that is neither an integer nor a generator.

    Examples
    --------
    >>> train, test = next(frame_splitter(0.3, seed=4).split(np.zeros((50, 3, 8))))
    >>> len(train), len(test), len(set(train) | set(test))
    (15, 35, 50)
    """
    return ShuffleSplit(n_splits=check_positive_int(n_permutations, "n_permutations"),
                        train_size=_check_fraction(train_fraction), test_size=None,
                        random_state=_random_state(seed))


def _study_scores(estimator, X, y) -> dict:
    """The scorer of ``cross_validate_frames``: every measure a study reports, one dict."""
    t0 = time.perf_counter()
    P = estimator.predict(X)
    predict_s = time.perf_counter() - t0
    s = metrics.error_summary(P, y)
    out = {"overall": s["overall"], "geodesic": s["geodesic"], "predict_s": predict_s,
           "n_train_samples": float(getattr(estimator, "n_train_", np.nan)),
           "n_components": float(np.mean(getattr(estimator, "n_components_", 0)))}
    out.update({f"segment_{k}": v for k, v in enumerate(s["per_segment"])})
    out.update({f"axis_{a}": v for a, v in enumerate(s["per_axis"])})
    return out


def cross_validate_frames(estimator, H, E, cv) -> list[dict]:
    """Fit a clone of ``estimator`` on each training split of ``cv``, score it on the rest.

    ``sklearn.model_selection.cross_validate`` with the error measures of
    ``snakelab.metrics`` (a failed fit raises, it is never a NaN score).

    Parameters
    ----------
    estimator : ConfigurationEstimator or scikit-learn regressor
        Cloned and fitted on each training split; it must take ``(n_frames, n_seg, D)``
        descriptors and ``(n_frames, n_seg, 3)`` angles, as ``ConfigurationEstimator`` does.
    H : array_like, shape (n_frames, n_seg, D)
        Stereo descriptors.
    E : array_like, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    cv : cross-validation splitter or iterable of (train, test) frame indices
        E.g. ``frame_splitter(0.5)``.

    Returns
    -------
    list of dict
        One per split: ``overall``, ``geodesic``, ``per_segment`` and ``per_axis`` median
        errors [deg], ``fit_s``, ``predict_s`` [s], ``n_train_frames``,
        ``n_train_samples`` and ``n_components`` (the fitted model's).

    Raises
    ------
    ValueError
        Badly shaped ``H``/``E``, or the estimator's own errors.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-1.0, 1.0, (40, 3, 3))
    >>> H = np.tanh(E @ rng.normal(size=(3, 10)))
    >>> runs = cross_validate_frames(ConfigurationEstimator(), H, E, frame_splitter(0.5, 2))
    >>> len(runs), runs[0]["n_train_frames"], len(runs[0]["per_segment"])
    (2, 20, 3)
    """
    H, E = _check_data(H, E)
    res = cross_validate(estimator, H, E, cv=cv, scoring=_study_scores, error_score="raise",
                         return_indices=True)
    runs = []
    for j in range(len(res["fit_time"])):
        def get(key, j=j):
            return float(res[f"test_{key}"][j])
        runs.append({"overall": get("overall"), "geodesic": get("geodesic"),
                     "per_segment": [get(f"segment_{k}") for k in range(H.shape[1])],
                     "per_axis": [get(f"axis_{a}") for a in range(3)],
                     "fit_s": float(res["fit_time"][j]), "predict_s": get("predict_s"),
                     "n_train_frames": int(len(res["indices"]["train"][j])),
                     "n_train_samples": get("n_train_samples"), "n_components": get("n_components")})
    return runs


def _mean(values) -> float:
    v = np.asarray(values, dtype=float)
    return float(np.nanmean(v)) if np.any(np.isfinite(v)) else float("nan")


def _segment_means(runs) -> list:
    return np.nanmean([r["per_segment"] for r in runs], axis=0).tolist()


def _progress(iterable, total, desc, progress):
    if not progress:
        return iterable
    from tqdm.auto import tqdm
    return tqdm(iterable, total=total, desc=desc, leave=False)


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
    H, E = _check_data(H, E)
    fractions = [_check_fraction(f, "fractions") for f in fractions]
    estimator = ConfigurationEstimator.paper() if estimator is None else estimator
    state = _random_state(seed)
    runs = [cross_validate_frames(estimator, H, E, frame_splitter(f, n_permutations, state))
            for f in _progress(fractions, len(fractions), "training size", progress)]
    return {
        "study": "training_size",
        "fractions": fractions,
        "n_permutations": len(runs[0]),
        "n_frames": int(H.shape[0]),
        "n_train_frames": [row[0]["n_train_frames"] for row in runs],
        "n_train_samples": [_mean([r["n_train_samples"] for r in row]) for row in runs],
        "median_error_deg": [_mean([r["overall"] for r in row]) for row in runs],
        "median_error_deg_std": [float(np.std([r["overall"] for r in row])) for row in runs],
        "geodesic_error_deg": [_mean([r["geodesic"] for r in row]) for row in runs],
        "per_segment_median_error_deg": [_segment_means(row) for row in runs],
        "n_components": [_mean([r["n_components"] for r in row]) for row in runs],
        "fit_s": [_mean([r["fit_s"] for r in row]) for row in runs],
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
    H, E = _check_data(H, E)
    train_fraction = _check_fraction(train_fraction)
    followup_fraction = _check_fraction(followup_fraction, "followup_fraction")
    variances = [float(v) for v in variances]
    if any(not (0.0 < v <= 1.0) for v in variances):
        raise ValueError(f"variances must lie in (0, 1], got {variances!r}")
    base = ConfigurationEstimator.paper() if estimator is None else estimator
    state = _random_state(seed)

    def run(levels, fraction, desc):
        cv = frame_splitter(fraction, n_permutations, state)
        return [cross_validate_frames(clone(base).set_params(n_components=v), H, E, cv)
                for v in _progress(levels, len(levels), desc, progress)]

    rows = run(variances, train_fraction, "PCA variance")
    errors = [_mean([r["overall"] for r in row]) for row in rows]
    dims = [_mean([r["n_components"] for r in row]) for row in rows]
    best = int(np.nanargmin(errors))
    higher = [i for i in range(len(variances)) if dims[i] > dims[best]]
    follow = {"variances": [variances[i] for i in higher], "dims": [dims[i] for i in higher],
              "median_error_deg_at_train_fraction": [errors[i] for i in higher],
              "median_error_deg": [], "dims_followup": [], "train_fraction": followup_fraction}
    if higher:
        frows = run([variances[i] for i in higher], followup_fraction, "PCA follow-up")
        follow["median_error_deg"] = [_mean([r["overall"] for r in row]) for row in frows]
        follow["dims_followup"] = [_mean([r["n_components"] for r in row]) for row in frows]
    return {
        "study": "pca_dimensionality",
        "variances": variances,
        "train_fraction": train_fraction,
        "n_permutations": len(rows[0]),
        "dims": dims,
        "median_error_deg": errors,
        "per_segment_median_error_deg": [_segment_means(row) for row in rows],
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
    cv = frame_splitter(train_fraction, n_permutations, _random_state(seed))
    out = {"study": "descriptor_comparison", "train_fraction": float(train_fraction),
           "n_permutations": int(n_permutations), "names": [], "dims": [],
           "median_error_deg": [], "per_segment_median_error_deg": [], "geodesic_error_deg": []}
    for name, H in _progress(features.items(), len(features), "descriptors", progress):
        runs = cross_validate_frames(estimator, H, E, cv)
        out["names"].append(name)
        out["dims"].append(int(np.shape(H)[2]))
        out["median_error_deg"].append(_mean([r["overall"] for r in runs]))
        out["geodesic_error_deg"].append(_mean([r["geodesic"] for r in runs]))
        out["per_segment_median_error_deg"].append(_segment_means(runs))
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
    H, E = _check_data(H, E)
    base = ConfigurationEstimator.paper() if estimator is None else estimator
    cv = frame_splitter(train_fraction, n_permutations, _random_state(seed))
    out = {"study": "kernels", "kernels": list(kernels), "train_fraction": float(train_fraction),
           "n_permutations": int(n_permutations), "median_error_deg": [], "geodesic_error_deg": [],
           "per_segment_median_error_deg": [], "fit_s": [], "predict_ms_per_sample": []}
    for kernel in _progress(list(kernels), len(kernels), "kernels", progress):
        runs = cross_validate_frames(clone(base).set_params(kernel=kernel), H, E, cv)
        out["median_error_deg"].append(_mean([r["overall"] for r in runs]))
        out["geodesic_error_deg"].append(_mean([r["geodesic"] for r in runs]))
        out["per_segment_median_error_deg"].append(_segment_means(runs))
        out["fit_s"].append(_mean([r["fit_s"] for r in runs]))
        out["predict_ms_per_sample"].append(_mean(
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
    H, E = _check_data(H, E)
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

# ---------------------------------------------------------------- data

def benchmark_dataset(n_frames: int | None = None, seed: int | None = None, *, shapes: str = "model",
                      physics_options: Mapping | None = None, cache_dir=None, n_jobs: int = 2,
                      progress: bool = True) -> Dataset:
    """The standard benchmark's data set (``STANDARD_BENCHMARK``), cached.

    Parameters
    ----------
    n_frames : int or None
        Frames (None: the paper's 3483); a smaller set is a prefix of the full one.
    seed : int or None
        None: the benchmark's seed 0.
    shapes : {"model", "physics"}, default "model"
        Constant-curvature shapes, or pymunk-perturbed ones (``physics_options``).
    physics_options : Mapping or None
        For ``shapes="physics"`` (e.g. ``PHYSICS_BENCHMARK["physics_options"]``); passed
        on to ``make_dataset`` as a plain ``dict``.
    cache_dir : path or None
        None: the default cache (``snakelab.cache``).
    n_jobs : int, default 2
        Worker processes that render the frames missing from the cache.
    progress : bool, default True
        Show a ``tqdm.auto`` progress bar while rendering.

    Returns
    -------
    snakelab.dataset.Dataset
        The frames (loaded from the cache when it holds them): configurations, Euler
        targets and the render settings to re-render any frame.

    Raises
    ------
    ValueError
        Bad sizes or options (from ``dataset.make_dataset``).

    Examples
    --------
    >>> ds = benchmark_dataset(8, progress=False)  # doctest: +SKIP
    >>> ds.targets.shape  # doctest: +SKIP
    (8, 3, 3)
    """
    n = STANDARD_BENCHMARK["n_frames"] if n_frames is None else n_frames
    sd = STANDARD_BENCHMARK["seed"] if seed is None else seed
    if isinstance(physics_options, Mapping):  # read-only mappings too; make_dataset takes dicts
        physics_options = dict(physics_options)
    kw = {"physics_options": physics_options} if shapes == "physics" else {}
    return make_dataset(n, sd, STANDARD_BENCHMARK["workspace"],
                        render_options=dict(STANDARD_BENCHMARK["render_options"]), shapes=shapes,
                        cache_dir=cache_dir, n_jobs=n_jobs, progress=progress, **kw)


def benchmark_features(dataset: Dataset, method: str = "radial", *, n_jobs: int = 2,
                       progress: bool = True, **options) -> np.ndarray:
    """Descriptors of ``dataset`` (K-means segmentation), cached next to it.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        The frames, e.g. from ``benchmark_dataset``; the descriptors are cached next to
        it unless ``cache_dir=`` is given in ``options``.
    method : {"radial", "hog"}, default "radial"
        The paper's radial angle histogram, or HoG (Sec. V-D).
    n_jobs : int, default 2
        joblib workers that compute the descriptors missing from the cache.
    progress : bool, default True
        Show a ``tqdm.auto`` progress bar.
    **options
        Further arguments of ``features.dataset_descriptors``.

    Returns
    -------
    numpy.ndarray, shape (n_frames, n_seg, D)
        NaN rows for segments not visible.

    Raises
    ------
    ValueError, TypeError
        Bad options (from ``features.dataset_descriptors``).

    Examples
    --------
    >>> H = benchmark_features(benchmark_dataset(8, progress=False), progress=False)  # doctest: +SKIP
    >>> H.shape  # doctest: +SKIP
    (8, 3, 240)
    """
    return features.dataset_descriptors(dataset, method, n_jobs=n_jobs, progress=progress, **options)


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


# ---------------------------------------------------------------- physics

def physics_study(dataset: Dataset, H, train_fraction: float = 0.5, n_permutations: int = 3, seed=0,
                  estimator=None, extra_train=None, progress: bool = True) -> dict:
    """The constant-curvature model's error beside the vision estimator's, on physics frames.

    The model's error of a frame is the geodesic angle between the commanded
    (constant-curvature) and the true end-disk rotations; the vision estimator is
    trained on the true targets of ``train_fraction`` of the frames and tested on the
    rest (``frame_splitter`` splits, as elsewhere). Both are reported on the *same test
    frames*, per segment, in degrees.

    ``extra_train`` (optional ``(H_extra, E_extra)``, e.g. the standard benchmark's
    constant-curvature frames): a second vision estimator is trained on these *plus* the
    physics training frames. The image-to-rotation map does not depend on what bent the
    robot, so frames of ideal shapes are valid training data for perturbed ones; this
    shows how much of the vision error is just a lack of training frames.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        Made with ``shapes="physics"`` (true, settled end rotations).
    H : array_like, shape (n_frames, n_seg, D)
        Its descriptors.
    train_fraction : float in (0, 1), default 0.5
        Share of the frames each split trains on; the rest are tested.
    n_permutations : int >= 1, default 3
        Random frame splits averaged (the paper's 3).
    seed : int in [0, 2**32) or numpy.random.Generator, default 0
        Seed of the frame splits (``frame_splitter``); the same seed, the same splits.
    estimator : ConfigurationEstimator or None
        None: ``ConfigurationEstimator.paper()``.
    extra_train : tuple of array_like or None
        ``(H_extra, E_extra)`` shaped like ``(H, E)``.
    progress : bool, default True
        Show a ``tqdm.auto`` progress bar over the splits.

    Returns
    -------
    dict
        ``model_error_deg_per_segment``, ``vision_error_deg_per_segment`` (geodesic,
        median over test frames, mean over splits), ``model_median_error_deg``,
        ``vision_median_error_deg`` (overall median rotational errors),
        ``model_error_deg_all_frames`` and, with ``extra_train``, the extra estimator's.

    Raises
    ------
    ValueError
        A data set without physics shapes, badly shaped arrays.

    Examples
    --------
    >>> ds = benchmark_dataset(16, shapes="physics", progress=False)  # doctest: +SKIP
    >>> physics_study(ds, benchmark_features(ds), n_permutations=1)["model_median_error_deg"]  # doctest: +SKIP
    """
    if dataset.shapes != "physics":
        raise ValueError(f"dataset must be made with shapes='physics', got shapes={dataset.shapes!r}")
    H, E = _check_data(H, dataset.targets)
    estimator = ConfigurationEstimator.paper() if estimator is None else estimator
    commanded_R = dataset.robot.end_rotations(dataset.configs)
    model_err = np.degrees(rotation_angle(commanded_R, dataset.end_rotations))  # (n, n_seg)
    splits = list(frame_splitter(train_fraction, n_permutations, seed).split(H))
    if extra_train is not None:
        H_x, E_x = _check_data(*extra_train)
        if H_x.shape[1:] != H.shape[1:]:
            raise ValueError(f"extra_train descriptors must have shape (n, {H.shape[1]}, {H.shape[2]}) "
                             f"like H, got {H_x.shape}")
    model_rows, vision_rows, vision_overall, model_overall = [], [], [], []
    extra_rows, extra_overall = [], []
    for train, test in _progress(splits, len(splits), "physics", progress):
        model = clone(estimator).fit(H[train], E[train])
        E_hat = model.predict(H[test])
        vis = np.degrees(metrics.geodesic_errors(E_hat, E[test]))
        vision_rows.append(np.nanmedian(vis, axis=0))
        model_rows.append(np.median(model_err[test], axis=0))
        vision_overall.append(metrics.median_rotational_error_deg(E_hat, E[test]))
        cmd_E = dataset.commanded_targets[test]
        model_overall.append(metrics.median_rotational_error_deg(cmd_E, E[test]))
        if extra_train is not None:
            big = clone(estimator).fit(np.concatenate([H_x, H[train]]), np.concatenate([E_x, E[train]]))
            E_big = big.predict(H[test])
            extra_rows.append(np.nanmedian(np.degrees(metrics.geodesic_errors(E_big, E[test])), axis=0))
            extra_overall.append(metrics.median_rotational_error_deg(E_big, E[test]))
    extra = {}
    if extra_train is not None:
        extra = {"n_extra_train_frames": int(H_x.shape[0]),
                 "vision_extra_error_deg_per_segment": np.mean(extra_rows, axis=0).tolist(),
                 "vision_extra_median_error_deg": _mean(extra_overall)}
    return {
        "study": "physics", "n_frames": len(dataset), "physics_options": dataset.manifest.get("physics_options"),
        "train_fraction": float(train_fraction), "n_permutations": len(splits),
        "model_error_deg_per_segment": np.mean(model_rows, axis=0).tolist(),
        "vision_error_deg_per_segment": np.mean(vision_rows, axis=0).tolist(),
        "model_median_error_deg": _mean(model_overall),
        "vision_median_error_deg": _mean(vision_overall),
        "model_error_deg_all_frames": np.median(model_err, axis=0).tolist(),
        **extra,
    }



# ---------------------------------------------------------------- physics: the model's error as a load grows
# (moved here from snakelab.physics, which settles ONE shape; these loops are studies of it)

def _settle_study(robot, configs, n_settings: int, desc: str, progress: bool, settle_one):
    """``(n_settings, n, n_seg)`` geodesic angles [rad] between commanded and settled end disks.

    ``settle_one(i, config)`` settles ``config`` at setting ``i`` and returns the shape.
    """
    from tqdm.auto import tqdm

    from .kinematics import rotation_angle as geodesic
    from .robot import Robot

    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a snakelab.robot.Robot, got {type(robot).__name__}")
    configs = robot.check_configs(configs)
    if configs.ndim != 3:
        raise ValueError(f"configs must be a stack (n, {robot.n_segments}, 2), got {configs.shape}")
    commanded = robot.end_rotations(configs)
    out = np.empty((n_settings, configs.shape[0], robot.n_segments))
    with tqdm(total=out.shape[0] * out.shape[1], desc=desc, disable=not progress) as bar:
        for i in range(n_settings):
            for n, config in enumerate(configs):
                out[i, n] = geodesic(commanded[n], settle_one(i, config).end_rotations)
                bar.update()
    return out


def model_error_sweep(robot, configs, name: str, values, *, progress: bool = True,
                      **options) -> np.ndarray:
    """Constant-curvature model error as one physics option of ``physics.settle`` grows.

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The robot.
    configs : array_like of float, shape (n, n_seg, 2)
        Commanded configurations [rad].
    name : str
        The option that grows: ``"gravity"`` (then each value scales the ``gravity``
        vector of ``options``, default ``physics.GRAVITY``) or any keyword of
        ``physics.settle`` (``"tip_load"``, ``"disk_mass"``, ...).
    values : iterable
        The values of the option.
    progress : bool
        Show a ``tqdm.auto`` bar.
    **options
        Further keywords of ``physics.settle``, the same for every value.

    Returns
    -------
    numpy.ndarray of float, shape (len(values), n, n_seg)
        Geodesic angle [rad] between the commanded and the true end-disk rotations.

    Raises
    ------
    ValueError
        ``configs`` is not a stack, or ``physics.settle`` rejects an option.

    Examples
    --------
    >>> import numpy as np
    >>> from snakelab.robot import Robot
    >>> configs = np.array([[[np.pi / 2 - 0.6, 0.3], [np.pi / 2 - 0.4, 2.4], [np.pi / 2 - 0.7, -1.0]]])
    >>> err = model_error_sweep(Robot(), configs, "tip_load", [0.0, 0.1], progress=False)
    >>> err.shape, bool(np.all(err[1] > err[0]))  # a tip load bends every segment further
    ((2, 1, 3), True)
    """
    from . import physics

    values = list(values)
    base_gravity = np.asarray(options.pop("gravity", physics.GRAVITY), dtype=float)

    def settle_one(i, config):
        opts = dict(options, gravity=base_gravity)
        if name == "gravity":
            opts["gravity"] = base_gravity * float(values[i])
        else:
            opts[name] = values[i]
        return physics.settle(robot, config, **opts)

    return _settle_study(robot, configs, len(values), f"settle ({name})", progress, settle_one)


def model_error_vs_contact(robot, configs, depths, *, segment: int = -1, disk: int | None = None,
                           radius: float = 0.008, side: int = 1, progress: bool = True,
                           **options) -> np.ndarray:
    """Constant-curvature model error as a sphere presses deeper into the robot.

    For every configuration and depth the obstacle is ``physics.sphere_against(robot,
    config, segment, disk, radius, depth, side)``.

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The robot.
    configs : array_like of float, shape (n, n_seg, 2)
        Commanded configurations [rad].
    depths : iterable of float
        How far [m] the sphere reaches into the commanded disk's rim.
    segment : int
        Segment the sphere presses on (0-based; negative counts from the tip).
    disk : int or None
        Disk of that segment; ``None`` is the middle one.
    radius : float
        Radius of the sphere [m].
    side : {1, -1}
        Inside (``1``) or outside (``-1``) of the bend.
    progress : bool
        Show a ``tqdm.auto`` bar.
    **options
        Further keywords of ``physics.settle`` (gravity, tip load, ...).

    Returns
    -------
    numpy.ndarray of float, shape (len(depths), n, n_seg)
        Geodesic angle [rad] between the commanded and the true end-disk rotations.

    Raises
    ------
    ValueError
        ``configs`` is not a stack, or an argument of ``sphere_against``/``settle`` is bad.

    Examples
    --------
    >>> import numpy as np
    >>> from snakelab.robot import Robot
    >>> configs = np.array([[[np.pi / 2 - 0.5, 0.0], [np.pi / 2 - 0.35, 0.0], [np.pi / 2 - 0.6, 0.0]]])
    >>> err = model_error_vs_contact(Robot(), configs, [0.0, 0.002], progress=False)
    >>> bool(err[1, 0, -1] > err[0, 0, -1])  # pressed deeper, the tip turns further
    True
    """
    from . import physics

    depths = [float(d) for d in depths]

    def settle_one(i, config):
        obstacle = physics.sphere_against(robot, config, segment, disk, radius, depths[i], side)
        return physics.settle(robot, config, obstacle=obstacle.to_dict(), **options)

    return _settle_study(robot, configs, len(depths), "settle (contact)", progress, settle_one)
