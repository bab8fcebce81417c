"""What every study shares: the benchmarks' definitions, their data, the frame splits and scores.

One job: the common ground of ``snakelab.experiments``. ``PAPER`` holds the paper's
headline figures; ``STANDARD_BENCHMARK`` and ``PHYSICS_BENCHMARK`` define the two
synthetic benchmarks and ``benchmark_dataset`` / ``benchmark_features`` build (or load)
them; ``frame_splitter`` draws frame splits with ``sklearn.model_selection.ShuffleSplit``
and ``cross_validate_frames`` scores a clone of an estimator on each with the measures
of ``snakelab.metrics``.

The studies' units (``snakelab.engine``): ``split_unit`` is one fit of an estimator on
one split (a training fraction x a permutation index, ``split_indices``) scored by
``score_split`` -- a thin wrapper of ``metrics.error_summary``, so every measure it
has flows into the studies -- and ``fit_unit`` builds that unit from references to the
descriptors and targets. ``mean_summary`` averages the summaries of several splits key
by key; ``run_plan`` runs a study's plan on an engine.

Examples
--------
>>> [len(t) for _, t in frame_splitter(0.5, n_permutations=2, seed=0).split(range(10))]
[5, 5]
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Mapping
from types import MappingProxyType

import numpy as np
from sklearn.base import clone
from sklearn.model_selection import ShuffleSplit

from .. import cache, features, metrics
from .._checks import as_float_array, check_positive_int
from ..dataset import Dataset, make_dataset
from ..engine import Engine, Unit
from ..engine import load as load_data
from ..engine import ref as data_ref
from ..studies import StudyContext

__all__ = ["DEFAULT_FRACTIONS", "DEFAULT_KERNELS", "DEFAULT_VARIANCES", "PAPER", "PHYSICS_BENCHMARK",
           "LEVELS", "STANDARD_BENCHMARK", "benchmark_context", "benchmark_dataset", "benchmark_features",
           "check_fraction", "check_level",
           "check_study_data", "cross_validate_frames", "estimator_spec", "fit_unit", "frame_splitter",
           "make_estimator", "mean_or_nan", "mean_summary", "progress_bar", "run_plan", "score_split",
           "segment_means", "split_indices", "split_random_state", "split_unit", "study_inputs",
           "summarize_runs"]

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
"""The paper's headline figures (Sec. V), read-only."""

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

LEVELS = MappingProxyType({
    "full": MappingProxyType({
        "n_frames": STANDARD_BENCHMARK["n_frames"], "n_permutations": 3,
        "fractions": DEFAULT_FRACTIONS, "variances": DEFAULT_VARIANCES,
        "kernels": DEFAULT_KERNELS, "stability_examples": 6, "stability_trials": 400,
        "physics_frames": PHYSICS_BENCHMARK["n_frames"], "lookup_grid_deg": 6.0,
    }),
    "quick": MappingProxyType({
        "n_frames": 600, "n_permutations": 1, "fractions": (0.1, 0.3, 0.5, 0.7, 0.9),
        "variances": (0.5, 0.7, 0.8, 0.85, 0.9, 0.95, 0.99),
        "kernels": DEFAULT_KERNELS, "stability_examples": 2, "stability_trials": 100,
        "physics_frames": 200, "lookup_grid_deg": 9.0,
    }),
})
"""The reproduction's benchmark size and the paper's study sizes per level (read-only):
``full`` is the paper's scale, ``quick`` a smoke run of the same code."""


def check_level(level: str) -> Mapping:
    """The sizes of a level of the reproduction.

    Parameters
    ----------
    level : str
        ``"full"`` or ``"quick"``.

    Returns
    -------
    Mapping
        ``LEVELS[level]`` (read-only).

    Raises
    ------
    ValueError
        An unknown level (the message names the levels).

    Examples
    --------
    >>> check_level("quick")["n_frames"]
    600
    """
    if level not in LEVELS:
        raise ValueError(f"level must be one of {tuple(LEVELS)}, got {level!r}")
    return LEVELS[level]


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


def split_indices(n_frames: int, train_fraction: float, permutation: int, seed) -> tuple[np.ndarray, np.ndarray]:
    """The ``permutation``-th split of ``frame_splitter(train_fraction, ..., seed)`` over ``n_frames`` frames.

    ``ShuffleSplit`` draws its splits one after the other from one seeded generator, so
    split ``j`` does not depend on how many splits are drawn: a unit asks for its own.

    Parameters
    ----------
    n_frames : int >= 2
        Frames to split.
    train_fraction : float in (0, 1)
        Share of the frames used for training.
    permutation : int >= 0
        Which split (0 is the first).
    seed : int in [0, 2**32) or numpy.random.Generator
        As for ``frame_splitter``.

    Returns
    -------
    train, test : numpy.ndarray of int
        Frame indices.

    Raises
    ------
    ValueError, TypeError
        As ``frame_splitter``; a negative permutation.

    Examples
    --------
    >>> X = np.zeros((20, 3, 4))
    >>> splits = list(frame_splitter(0.5, 3, seed=1).split(X))
    >>> train, test = split_indices(20, 0.5, 2, seed=1)
    >>> bool(np.array_equal(train, splits[2][0]) and np.array_equal(test, splits[2][1]))
    True
    """
    j = check_positive_int(permutation, "permutation", minimum=0)
    n = check_positive_int(n_frames, "n_frames", minimum=2)
    *_, last = frame_splitter(train_fraction, j + 1, seed).split(np.zeros((n, 1)))
    return last


def estimator_spec(estimator) -> dict:
    """An estimator as JSON: its class and constructor parameters (what a unit's key holds).

    Parameters
    ----------
    estimator : scikit-learn estimator
        E.g. ``ConfigurationEstimator.paper()``; its ``get_params(deep=False)`` must be
        JSON values or estimators (a wrapped regressor), which are given as specs in turn.

    Returns
    -------
    dict
        ``{"class": "module.Name", "params": {...}}``; ``make_estimator`` rebuilds it.

    Raises
    ------
    TypeError
        Not an estimator, or parameters that are not JSON values.

    Examples
    --------
    >>> from snakelab.estimation import ConfigurationEstimator
    >>> spec = estimator_spec(ConfigurationEstimator.paper(kernel="cubic"))
    >>> spec["class"], spec["params"]["kernel"]
    ('snakelab.paper_estimator.PaperEstimator', 'cubic')
    """
    if not hasattr(estimator, "get_params") or not hasattr(estimator, "fit"):
        raise TypeError(f"estimator must be a scikit-learn estimator, got {type(estimator).__name__}")
    cls = type(estimator)
    params = {k: estimator_spec(v) if hasattr(v, "get_params") and hasattr(v, "fit") else v
              for k, v in estimator.get_params(deep=False).items()}
    try:
        params = cache.canonical_manifest(params)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"the studies run {cls.__name__} in worker processes from its parameters, which "
                        f"must be JSON values (numbers, strings, lists): {exc}") from exc
    return {"class": f"{cls.__module__}.{cls.__qualname__}", "params": params}


def make_estimator(spec: Mapping):
    """The unfitted estimator an ``estimator_spec`` describes.

    Parameters
    ----------
    spec : Mapping
        ``{"class": "module.Name", "params": {...}}``; a parameter that is such a spec
        itself becomes its estimator.

    Returns
    -------
    scikit-learn estimator
        ``Name(**params)``.

    Raises
    ------
    ValueError
        A spec that names no importable class.

    Examples
    --------
    >>> make_estimator({"class": "snakelab.estimation.ConfigurationEstimator",
    ...                 "params": {"n_components": 5}}).n_components
    5
    """
    module, _, name = str(spec.get("class", "")).rpartition(".")
    try:
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise ValueError(f"estimator spec names no importable class: {spec.get('class')!r}") from exc
    params = {k: make_estimator(v) if isinstance(v, Mapping) and set(v) == {"class", "params"} else v
              for k, v in dict(spec.get("params", {})).items()}
    return cls(**params)


def score_split(estimator, H, E, train, test, extra_train=None) -> dict:
    """Fit a clone of ``estimator`` on the training frames, score it on the test frames.

    The score is ``metrics.error_summary`` of the test predictions, whole: every measure
    it has (overall, per axis, per segment, geodesic, ...) is in ``errors``.

    Parameters
    ----------
    estimator : scikit-learn estimator
        Cloned, then fitted on ``(n_frames, n_seg, D)`` descriptors and ``(n_frames, n_seg, 3)``
        angles, as ``ConfigurationEstimator`` is.
    H : numpy.ndarray, shape (n_frames, n_seg, D)
        Stereo descriptors.
    E : numpy.ndarray, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    train, test : array_like of int
        Frame indices.
    extra_train : tuple of numpy.ndarray or None
        ``(H_extra, E_extra)`` put before the training frames (e.g. frames of another data set).

    Returns
    -------
    dict
        ``errors`` (``error_summary`` [deg]), ``fit_s``, ``predict_s``, ``n_train_frames``,
        ``n_test_frames``, ``n_train_samples``, ``n_components`` (mean if per segment) and
        ``model_bytes`` (None if the model cannot tell).

    Raises
    ------
    ValueError
        The estimator's own errors (a failed fit raises, it is never a NaN score).

    Examples
    --------
    >>> from snakelab.estimation import ConfigurationEstimator
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-1.0, 1.0, (40, 3, 3))
    >>> H = np.tanh(E @ rng.normal(size=(3, 10)))
    >>> r = score_split(ConfigurationEstimator(), H, E, np.arange(30), np.arange(30, 40))
    >>> r["n_train_frames"], r["n_test_frames"], len(r["errors"]["per_segment"])
    (30, 10, 3)
    """
    train, test = np.asarray(train), np.asarray(test)
    H_fit, E_fit = H[train], E[train]
    n_extra = 0
    if extra_train is not None:
        H_x, E_x = extra_train
        n_extra = int(np.shape(H_x)[0])
        H_fit, E_fit = np.concatenate([H_x, H_fit]), np.concatenate([E_x, E_fit])
    model = clone(estimator)
    t0 = time.perf_counter()
    model.fit(H_fit, E_fit)
    t1 = time.perf_counter()
    P = model.predict(H[test])
    t2 = time.perf_counter()
    nbytes = getattr(model, "nbytes", None)
    return {"errors": metrics.error_summary(P, E[test]), "fit_s": t1 - t0, "predict_s": t2 - t1,
            "n_train_frames": int(len(train)), "n_test_frames": int(len(test)), "n_extra_train_frames": n_extra,
            "n_train_samples": float(getattr(model, "n_train_", np.nan)),
            "n_components": float(np.mean(getattr(model, "n_components_", 0))),
            "model_bytes": int(nbytes()) if callable(nbytes) else None}


def split_unit(*, H, E, train_fraction: float, permutation: int, seed: int, estimator: Mapping,
               extra_train=None) -> dict:
    """The unit of the fitting studies: one estimator on one frame split, scored (``score_split``).

    Parameters
    ----------
    H, E : reference or numpy.ndarray
        Descriptors ``(n_frames, n_seg, D)`` and angles ``(n_frames, n_seg, 3)`` [rad],
        loaded with ``engine.load`` where the unit runs.
    train_fraction : float in (0, 1)
        Share of the frames in training.
    permutation : int >= 0
        Which split of ``frame_splitter(train_fraction, ..., seed)`` (``split_indices``).
    seed : int
        The splits' seed.
    estimator : Mapping
        An ``estimator_spec``.
    extra_train : list of two references or None
        Extra training data ``[H_extra, E_extra]`` (``score_split``).

    Returns
    -------
    dict
        As ``score_split``.

    Examples
    --------
    >>> from snakelab.estimation import ConfigurationEstimator
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-1.0, 1.0, (40, 3, 3))
    >>> H = np.tanh(E @ rng.normal(size=(3, 10)))
    >>> r = split_unit(H=H, E=E, train_fraction=0.5, permutation=0, seed=0,
    ...                estimator=estimator_spec(ConfigurationEstimator()))
    >>> r["n_train_frames"]
    20
    """
    H, E = load_data(H), load_data(E)
    extra = None if extra_train is None else (load_data(extra_train[0]), load_data(extra_train[1]))
    train, test = split_indices(H.shape[0], train_fraction, permutation, seed)
    return score_split(make_estimator(estimator), H, E, train, test, extra_train=extra)


def fit_unit(H, E, train_fraction: float, permutation: int, seed: int, estimator, *, shape,
             extra_train=None, label: str = "fit") -> Unit:
    """The ``engine.Unit`` of one ``split_unit``: an estimator on one split, by reference.

    Parameters
    ----------
    H, E : reference
        The descriptors and angles (``engine.ref``, ``cache.CacheRef``).
    train_fraction : float in (0, 1)
        Share of the frames in training.
    permutation : int >= 0
        Which split.
    seed : int
        The splits' seed.
    estimator : scikit-learn estimator or Mapping
        The estimator, or its ``estimator_spec``.
    shape : tuple of int
        ``H``'s shape ``(n_frames, n_seg, D)``, for the cost estimate (the dense RBF's
        solve grows with the cube of the training samples).
    extra_train : tuple or None
        Extra training data ``(H_extra, E_extra, n_extra_frames)``: two references and
        the frame count (for the cost estimate).
    label : str
        The unit's label (its cache file's prefix).

    Returns
    -------
    snakelab.engine.Unit
        The unit; identical units (same data, split and estimator) share one key.

    Examples
    --------
    >>> from snakelab.estimation import ConfigurationEstimator
    >>> H, E = data_ref(np.zeros((10, 3, 4))), data_ref(np.zeros((10, 3, 3)))
    >>> u = fit_unit(H, E, 0.5, 0, 0, ConfigurationEstimator.paper(), shape=(10, 3, 4))
    >>> u.key() == fit_unit(H, E, 0.5, 0, 0, ConfigurationEstimator.paper(), shape=(10, 3, 4)).key()
    True
    """
    spec = dict(estimator) if isinstance(estimator, Mapping) else estimator_spec(estimator)
    n_frames, n_seg = int(shape[0]), int(shape[1])
    n_train = int(np.floor(train_fraction * n_frames))
    n_test = n_frames - n_train
    params = {"H": H, "E": E, "train_fraction": float(train_fraction), "permutation": int(permutation),
              "seed": int(seed), "estimator": spec}
    if extra_train is not None:
        H_x, E_x, n_x = extra_train
        params["extra_train"] = [H_x, E_x]
        n_train += int(n_x)
    n_train, n_test = n_train * n_seg, n_test * n_seg
    cost = (n_train / 1000.0) ** 3 + n_train * n_test / 1e7  # the solve, then the predictions
    return Unit(split_unit, params, label=label, cost=cost, code=(type(make_estimator(spec)),))


def mean_summary(summaries):
    """Key-by-key mean of several ``error_summary`` dicts (numbers, lists of numbers, nested dicts).

    Numbers and equally long lists of numbers are averaged over the finite values (NaN
    where none); nested dicts recursively; anything else is kept if it is the same in
    every summary, else listed. New measures of ``error_summary`` flow through unchanged.

    Parameters
    ----------
    summaries : sequence of dict
        One per split.

    Returns
    -------
    dict
        The means.

    Examples
    --------
    >>> mean_summary([{"overall": 1.0, "per_segment": [1.0, 2.0], "n": 4},
    ...               {"overall": 3.0, "per_segment": [3.0, float("nan")], "n": 6}])
    {'overall': 2.0, 'per_segment': [2.0, 2.0], 'n': 5.0}
    """
    summaries = list(summaries)
    out = {}
    for key in summaries[0]:
        values = [s.get(key) for s in summaries]
        out[key] = _mean_values(values)
    return out


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.number)) and not isinstance(v, bool)


def _mean_values(values):
    if all(_is_number(v) or v is None for v in values):
        return mean_or_nan([np.nan if v is None else v for v in values])
    if all(isinstance(v, Mapping) for v in values):
        return mean_summary(values)
    if all(isinstance(v, (list, tuple)) for v in values) and len({len(v) for v in values}) == 1:
        return [_mean_values(column) for column in zip(*values, strict=True)]
    return values[0] if all(v == values[0] for v in values) else list(values)


def summarize_runs(runs) -> dict:
    """The figures a study reports for one setting from its splits' ``score_split`` results.

    Parameters
    ----------
    runs : sequence of dict
        ``score_split`` results of the setting's splits.

    Returns
    -------
    dict
        Means over the splits: ``median_error_deg`` (overall), its spread
        ``median_error_deg_std``, ``geodesic_error_deg``, ``per_segment_median_error_deg``,
        ``n_train_samples``, ``n_components``, ``fit_s``, ``predict_s``; ``n_train_frames``
        of the first split, ``per_permutation`` overall errors, and ``errors`` (the mean
        ``error_summary``, ``mean_summary``).

    Examples
    --------
    >>> run = {"errors": {"overall": 2.0, "geodesic": 3.0, "per_segment": [1.0, 3.0]},
    ...        "n_train_frames": 5, "n_train_samples": 15.0, "n_components": 4.0,
    ...        "fit_s": 0.1, "predict_s": 0.01}
    >>> summarize_runs([run, run])["per_segment_median_error_deg"]
    [1.0, 3.0]
    """
    runs = list(runs)
    overall = [r["errors"]["overall"] for r in runs]
    return {"median_error_deg": mean_or_nan(overall), "median_error_deg_std": float(np.std(overall)),
            "geodesic_error_deg": mean_or_nan([r["errors"]["geodesic"] for r in runs]),
            "per_segment_median_error_deg": segment_means([{"per_segment": r["errors"]["per_segment"]}
                                                           for r in runs]),
            "n_train_frames": runs[0]["n_train_frames"],
            "n_train_samples": mean_or_nan([r["n_train_samples"] for r in runs]),
            "n_components": mean_or_nan([r["n_components"] for r in runs]),
            "fit_s": mean_or_nan([r["fit_s"] for r in runs]),
            "predict_s": mean_or_nan([r["predict_s"] for r in runs]),
            "per_permutation": overall, "errors": mean_summary([r["errors"] for r in runs])}


def study_inputs(H, E):
    """A study's data as references for its units and as checked arrays for the plan.

    Parameters
    ----------
    H : reference or array_like, shape (n_frames, n_seg, D)
        Stereo descriptors (a ``cache.CacheRef`` is kept: workers load it by key).
    E : reference or array_like, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].

    Returns
    -------
    H_ref, E_ref : reference
        For the units (``engine.ref`` of the checked arrays when arrays were given).
    H, E : numpy.ndarray
        The checked float arrays.

    Raises
    ------
    ValueError
        Shapes that do not fit (``check_study_data``).

    Examples
    --------
    >>> h, e, H, E = study_inputs(np.zeros((4, 3, 5)), np.zeros((4, 3, 3)))
    >>> type(h).__name__, H.shape
    ('ArrayRef', (4, 3, 5))
    """
    H_in, E_in = load_data(H), load_data(E)
    H_arr, E_arr = check_study_data(H_in, E_in)
    # a reference is kept when it loads the checked array itself (workers load it by key)
    h = H if H is not H_in and H_in is H_arr else data_ref(H_arr)
    e = E if E is not E_in and E_in is E_arr else data_ref(E_arr)
    return h, e, H_arr, E_arr


def run_plan(plan, engine=None, name: str = "study", progress: bool = False):
    """Run a study's plan on an engine (by default in this process, cached in memory only).

    Parameters
    ----------
    plan : generator
        A plan (yields lists of ``engine.Unit``, returns the study's result).
    engine : snakelab.engine.Engine or None
        The engine; None: ``Engine(progress=progress)``, in this process.
    name : str
        The study's name in the engine's records.
    progress : bool
        A progress bar (default engine only).

    Returns
    -------
    object
        The plan's result.

    Examples
    --------
    >>> def plan():
    ...     yield from ()
    ...     return {"done": True}
    >>> run_plan(plan())
    {'done': True}
    """
    from ..engine import Engine

    runner = Engine(progress=progress) if engine is None else engine
    return runner.run_plan(plan, name)


def cross_validate_frames(estimator, H, E, cv) -> list[dict]:
    """Fit a clone of ``estimator`` on each training split of ``cv``, score it on the rest.

    Each split is scored by ``score_split`` (``metrics.error_summary``; a failed fit
    raises, it is never a NaN score).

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
        errors [deg], ``errors`` (the whole ``error_summary``), ``fit_s``, ``predict_s``
        [s], ``n_train_frames``, ``n_train_samples`` and ``n_components`` (the fitted
        model's).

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
    splits = cv.split(H) if hasattr(cv, "split") else cv
    runs = []
    for train, test in splits:
        r = score_split(estimator, H, E, train, test)
        s = r["errors"]
        runs.append({"overall": s["overall"], "geodesic": s["geodesic"], "per_segment": s["per_segment"],
                     "per_axis": s["per_axis"], "errors": s, "fit_s": r["fit_s"], "predict_s": r["predict_s"],
                     "n_train_frames": r["n_train_frames"], "n_train_samples": r["n_train_samples"],
                     "n_components": r["n_components"]})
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


def benchmark_context(level: str, seed: int = 0, *, cache_dir=None, n_jobs: int = 2, progress: bool = True,
                      engine: Engine | None = None, timings: dict | None = None):
    """The standard benchmark at a level, loaded (or made) once, as the studies' context.

    Parameters
    ----------
    level : {"full", "quick"}
        The benchmark's size (``LEVELS``).
    seed : int
        Seed of the benchmark and of the splits (>= 0).
    cache_dir : str, os.PathLike or None
        Cache folder (None: the default one).
    n_jobs : int
        Worker processes for the frames and descriptors missing from the cache.
    progress : bool
        Show ``tqdm.auto`` bars.
    engine : snakelab.engine.Engine or None
        Where the studies' units run; None: ``Engine(cache_dir, n_jobs, progress)``.
    timings : dict or None
        Receives ``"benchmark data and radial descriptors"``: the seconds this took.

    Returns
    -------
    snakelab.studies.StudyContext
        The data set, its radial descriptors and targets (arrays and references), the
        engine and the run's settings.

    Raises
    ------
    ValueError
        An unknown level or a bad seed.
    """
    cfg = check_level(level)
    t0 = time.perf_counter()
    ds = benchmark_dataset(cfg["n_frames"], seed, cache_dir=cache_dir, n_jobs=n_jobs, progress=progress)
    H = benchmark_features(ds, "radial", n_jobs=n_jobs, progress=progress, cache_dir=cache_dir)
    if timings is not None:
        timings["benchmark data and radial descriptors"] = time.perf_counter() - t0
    runner = Engine(cache.resolve_cache_dir(cache_dir), n_jobs, progress) if engine is None else engine
    return StudyContext(level=level, seed=seed, cache_dir=cache_dir, n_jobs=n_jobs, progress=progress,
                        dataset=ds, H=H, E=ds.targets, H_ref=features.descriptors_ref(ds, "radial",
                                                                                     cache_dir=cache_dir),
                        E_ref=ds.array_ref("targets"), engine=runner)
