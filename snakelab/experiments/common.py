"""What every study shares: the benchmarks' definitions, their data, the frame splits and scores.

One job: the common ground of ``snakelab.experiments``. ``PAPER`` holds the paper's
headline figures; ``STANDARD_BENCHMARK`` and ``PHYSICS_BENCHMARK`` define the two
synthetic benchmarks and ``benchmark_dataset`` / ``benchmark_features`` build (or load)
them; ``frame_splitter`` draws frame splits with ``sklearn.model_selection.ShuffleSplit``
and ``cross_validate_frames`` scores a clone of an estimator on each with the measures
of ``snakelab.metrics``.

Examples
--------
>>> [len(t) for _, t in frame_splitter(0.5, n_permutations=2, seed=0).split(range(10))]
[5, 5]
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from types import MappingProxyType

import numpy as np
from sklearn.model_selection import ShuffleSplit, cross_validate

from .. import features, metrics
from .._checks import as_float_array, check_positive_int
from ..dataset import Dataset, make_dataset

__all__ = ["DEFAULT_FRACTIONS", "DEFAULT_KERNELS", "DEFAULT_VARIANCES", "PAPER", "PHYSICS_BENCHMARK",
           "STANDARD_BENCHMARK", "benchmark_dataset", "benchmark_features", "check_fraction",
           "check_study_data", "cross_validate_frames", "frame_splitter", "mean_or_nan", "progress_bar",
           "segment_means", "split_random_state"]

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

def check_study_data(H, E):
    """Validated study inputs: descriptors ``(n_frames, n_seg, D)`` and matching targets.

    Parameters
    ----------
    H : array_like, shape (n_frames, n_seg, D)
        Stereo descriptors (NaN rows: segment not visible).
    E : array_like, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].

    Returns
    -------
    H, E : numpy.ndarray
        Float arrays.

    Raises
    ------
    ValueError
        On a shape that does not fit.
    """
    H = as_float_array(H, "H", finite=False)
    E = as_float_array(E, "E", finite=False)
    if H.ndim != 3:
        raise ValueError(f"H must have shape (n_frames, n_seg, D) (stereo descriptors), got {H.shape}")
    if E.shape != H.shape[:2] + (3,):
        raise ValueError(f"E must have shape {H.shape[:2] + (3,)} (ZYX Euler angles in rad) "
                         f"to match H {H.shape}, got {E.shape}")
    return H, E


def check_fraction(f, name="train_fraction"):
    """A fraction strictly between 0 and 1.

    Parameters
    ----------
    f : float
        The value to check.
    name : str
        Argument name for the message.

    Returns
    -------
    float
        ``f``.

    Raises
    ------
    ValueError
        ``f`` is not a number in ``(0, 1)``.
    """
    if isinstance(f, (bool, str)) or not np.isscalar(f) or not (0.0 < float(f) < 1.0):
        raise ValueError(f"{name} must lie strictly between 0 and 1, got {f!r}")
    return float(f)


def split_random_state(seed) -> int:
    """``ShuffleSplit``'s ``random_state`` from an integer seed or a ``numpy.random.Generator``.

    Parameters
    ----------
    seed : int or numpy.random.Generator
        An integer in ``[0, 2**32)`` is used as is; a generator draws one.

    Returns
    -------
    int
        The ``random_state``.

    Raises
    ------
    TypeError
        ``seed`` is neither.
    ValueError
        An integer outside ``[0, 2**32)``.
    """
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
                        train_size=check_fraction(train_fraction), test_size=None,
                        random_state=split_random_state(seed))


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
    >>> from snakelab.estimation import ConfigurationEstimator
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-1.0, 1.0, (40, 3, 3))
    >>> H = np.tanh(E @ rng.normal(size=(3, 10)))
    >>> runs = cross_validate_frames(ConfigurationEstimator(), H, E, frame_splitter(0.5, 2))
    >>> len(runs), runs[0]["n_train_frames"], len(runs[0]["per_segment"])
    (2, 20, 3)
    """
    H, E = check_study_data(H, E)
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


def mean_or_nan(values) -> float:
    """Mean of the finite values (NaN if there are none).

    Parameters
    ----------
    values : array_like
        Numbers, NaN allowed.

    Returns
    -------
    float
        The mean, or NaN.
    """
    v = np.asarray(values, dtype=float)
    return float(np.nanmean(v)) if np.any(np.isfinite(v)) else float("nan")


def segment_means(runs) -> list:
    """Per-segment mean over runs of ``cross_validate_frames``.

    Parameters
    ----------
    runs : list of dict
        Each with a ``"per_segment"`` list.

    Returns
    -------
    list of float
        One mean per segment.
    """
    return np.nanmean([r["per_segment"] for r in runs], axis=0).tolist()


def progress_bar(iterable, total, desc, progress):
    """``iterable`` wrapped in a ``tqdm.auto`` bar when ``progress`` is true.

    Parameters
    ----------
    iterable : iterable
        What to loop over.
    total : int
        Its length, for the bar.
    desc : str
        The bar's label.
    progress : bool
        Show the bar.

    Returns
    -------
    iterable
        ``iterable`` itself or the bar around it.
    """
    if not progress:
        return iterable
    from tqdm.auto import tqdm
    return tqdm(iterable, total=total, desc=desc, leave=False)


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
