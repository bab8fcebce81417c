"""Solutions of chapter 07's exercises (the paper's experiments): the error floor, fewer extra frames, the spread.

The functions take the studies' results as ``run_studies`` returns them (``results``);
without them they read the full-scale results of ``make reproduce`` from ``results/`` or its
committed copy (``reproduce.load_full_results``) or, failing both, run (or load from the
cache) the quick level.
"""

from __future__ import annotations

import numpy as np

from snakelab import experiments, reproduce

from ..chapters import COMMITTED_SUMMARY, REPO_ROOT

__all__ = ["exercise_1", "exercise_2", "exercise_3"]


def _results(results):
    if results is not None:
        return results
    stored, _ = reproduce.load_full_results(REPO_ROOT / "results", COMMITTED_SUMMARY)
    return stored if stored is not None else reproduce.run_studies("quick", seed=0, progress=False)


def exercise_1(results=None) -> dict:
    """A power law ``e(n) = a n^-p + c`` fitted to the training-size curve: the error floor ``c``.

    More data helps with diminishing returns; the floor is what the descriptor's own noise
    (segmentation rim, centre jitter) leaves when the manifold is densely sampled. On the
    synthetic benchmark the floor lies below the paper's most-data error (about 1.43 deg),
    which is scored against tracker labels (chapter 07's section A measures what tracker
    noise adds; at 0.5 deg per axis, about a tenth of a degree).

    Parameters
    ----------
    results : dict or None
        As returned by ``reproduce.run_studies`` (needs ``training_size``).

    Returns
    -------
    dict
        ``a``, ``p`` and ``floor_deg`` of the fit, ``paper_best_deg``, and ``largest_residual_deg``.
    """
    from scipy.optimize import curve_fit

    ts = _results(results)["training_size"]
    n = np.asarray(ts["n_train_frames"], dtype=float)
    e = np.asarray(ts["median_error_deg"], dtype=float)

    def law(x, a, p, c):
        return a * x ** -p + c

    (a, p, c), _ = curve_fit(law, n, e, p0=(e[0] * n[0] ** 0.5, 0.5, 0.5 * e[-1]), maxfev=20000)
    return {"a": float(a), "p": float(p), "floor_deg": float(c),
            "paper_best_deg": float(experiments.PAPER["best_median_error_deg"]),
            "largest_residual_deg": float(np.abs(law(n, a, p, c) - e).max())}


def exercise_2(share: float = 0.25, level: str = "quick", seed: int = 0, cache_dir=None, n_frames=None,
               physics_frames=None) -> dict:
    """Vision on physics frames, with all and with a ``share`` of the benchmark frames added.

    The ideal-shape benchmark frames fill the image-to-rotation manifold that the physics
    frames sample sparsely: segment 1's error with a quarter of them lies between the two
    others, and the improvement grows about in proportion to the frames added (a quarter of
    them buys roughly a third of it) -- the map has not saturated, more data still helps.

    Parameters
    ----------
    share : float
        Share of the benchmark frames added, in (0, 1].
    level : {"quick", "full"}
        Which level's data (the quick one is small and cached).
    seed : int
        Seed of the splits.
    cache_dir : str, os.PathLike or None
        Cache folder.
    n_frames, physics_frames : int or None
        Sizes of the benchmark and of the physics data set (default: the level's).

    Returns
    -------
    dict
        ``none``, ``share`` and ``all``: vision's median geodesic error per segment [deg].
    """
    cfg = reproduce.LEVELS[level]
    ds = experiments.benchmark_dataset(n_frames or cfg["n_frames"], seed, cache_dir=cache_dir, progress=False)
    H, E = experiments.benchmark_features(ds, "radial", progress=False, cache_dir=cache_dir), ds.targets
    phys = experiments.PHYSICS_BENCHMARK
    ds_p = experiments.benchmark_dataset(physics_frames or cfg["physics_frames"], phys["seed"] + seed, shapes="physics",
                                         physics_options=phys["physics_options"], cache_dir=cache_dir, progress=False)
    H_p = experiments.benchmark_features(ds_p, "radial", progress=False, cache_dir=cache_dir)
    k = max(1, int(round(share * len(H))))
    out = {}
    for name, extra in (("none", None), ("share", (H[:k], E[:k])), ("all", (H, E))):
        r = experiments.physics_study(ds_p, H_p, n_permutations=1, seed=seed, extra_train=extra, progress=False)
        out[name] = r["vision_extra_error_deg_per_segment" if extra is not None else "vision_error_deg_per_segment"]
    return out


def exercise_3(results=None) -> dict:
    """The spread between the random permutations of the 10 % training setting.

    Each permutation trains on other frames; the spread of their errors (about a tenth of a
    degree at full scale) is small against the distance between our 10 % error and the
    paper's 2.77 deg (several spreads), so a single permutation would already have told them
    apart -- the paper's averaging matters more for the close calls (e.g. neighbouring PCA
    sizes). The quick level runs one permutation, so it has no spread to show.

    Parameters
    ----------
    results : dict or None
        As returned by ``reproduce.run_studies`` (needs ``training_size``).

    Returns
    -------
    dict
        ``per_permutation_deg`` at 10 %, their ``std_deg``, ``mean_deg``, ``paper_deg`` and
        ``distance_in_stds`` (|mean - paper| / std; infinite with one permutation).
    """
    ts = _results(results)["training_size"]
    i = int(np.argmin(np.abs(np.asarray(ts["fractions"]) - 0.1)))
    runs = np.asarray(ts["per_permutation"][i], dtype=float)
    std = float(runs.std()) if len(runs) > 1 else 0.0
    paper = float(experiments.PAPER["median_error_deg_at_10pct"])
    mean = float(runs.mean())
    return {"per_permutation_deg": runs.tolist(), "std_deg": std, "mean_deg": mean, "paper_deg": paper,
            "distance_in_stds": abs(mean - paper) / std if std > 0 else float("inf")}
