"""The one-command reproduction: every study, the table "paper vs snakelab", figures, summary.

``reproduce(level="full")`` runs every study of ``snakelab.experiments`` and writes the
figures and ``results/summary.{md,json}``. It generates (or loads from the cache) the standard benchmark,
its radial and HoG descriptors and the physics frames, runs each study, caching every
study's result as JSON under ``<cache>/experiments/`` keyed by its manifest (the data
set's and features' keys, the study's parameters and the code digest) with a digest of
the result itself, so an interrupted run resumes, a second run with the same seed prints
the same table, and an edited result file is reported and recomputed.
``level="quick"`` is a small smoke run of the same code. ``python -m snakelab
reproduce`` and ``make reproduce`` call it.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from . import cache, experiments
from ._files import atomic_write_text, check_folder, code_digest, json_default
from .estimation import ConfigurationEstimator

__all__ = [
    "LEVELS",
    "SECTIONS",
    "SUMMARY_KEYS",
    "SectionContext",
    "cached_study",
    "format_table",
    "load_results",
    "paper_table",
    "reproduce",
    "run_studies",
    "summarize",
    "write_figures",
]

LEVELS = MappingProxyType({
    "full": MappingProxyType({
        "n_frames": experiments.STANDARD_BENCHMARK["n_frames"], "n_permutations": 3,
        "fractions": experiments.DEFAULT_FRACTIONS, "variances": experiments.DEFAULT_VARIANCES,
        "kernels": experiments.DEFAULT_KERNELS, "stability_examples": 6, "stability_trials": 400,
        "physics_frames": experiments.PHYSICS_BENCHMARK["n_frames"], "lookup_grid_deg": 6.0,
    }),
    "quick": MappingProxyType({
        "n_frames": 600, "n_permutations": 1, "fractions": (0.1, 0.3, 0.5, 0.7, 0.9),
        "variances": (0.5, 0.7, 0.8, 0.85, 0.9, 0.95, 0.99),
        "kernels": experiments.DEFAULT_KERNELS, "stability_examples": 2, "stability_trials": 100,
        "physics_frames": 200, "lookup_grid_deg": 9.0,
    }),
})
"""Study sizes per level (read-only): ``full`` is the paper's scale, ``quick`` a smoke run."""

_CODE_MODULES = ("experiments.common", "experiments.paper", "experiments.physics", "estimation", "lookup_table",
                 "metrics", "descriptors", "features", "segmentation")

SUMMARY_KEYS = ("median_error_deg_at_10pct", "median_error_deg_at_50pct", "best_median_error_deg",
                "best_training_fraction", "per_segment_median_error_deg", "best_pca_dims",
                "best_pca_variance", "stability_slope_pct_per_px", "stability_pd_pct_at_0_5px",
                "stability_pd_pct_at_2px", "hog_median_error_deg", "wall_time_s")

SECTIONS: tuple[str, ...] = ("tracking", "beyond")
"""Submodules of ``snakelab.experiments`` that add studies past the paper's to the reproduction.

Each such module provides four functions (the section protocol):

* ``reproduce_section(ctx: SectionContext) -> dict``: run (or load, through
  ``ctx.cached``) its studies at ``ctx.level``; returns ``{study name: result dict}``
  (JSON values), merged into what ``run_studies`` returns;
* ``reproduce_summary(results: dict) -> dict``: its headline figures for
  ``results/summary.json`` (read from the merged results);
* ``reproduce_table_rows(summary: dict) -> list[tuple[str, str, str]]``: its rows
  ``(quantity, paper, snakelab)`` of the side-by-side table (no timings);
* ``reproduce_figures(results: dict, out_dir: Path) -> list[Path]``: its PNG figures.
"""


@dataclass(frozen=True)
class SectionContext:
    """What a reproduce section gets: the level, the seed and the standard benchmark, loaded once.

    Parameters
    ----------
    level : str
        ``"full"`` or ``"quick"``; the section chooses its own sizes for each.
    seed : int
        The run's seed (>= 0).
    cache_dir : str, os.PathLike or None
        Cache folder of data, features and results.
    n_jobs : int
        Worker processes the section may use.
    progress : bool
        Show ``tqdm.auto`` bars.
    dataset : snakelab.dataset.Dataset
        The standard benchmark's data set at this level.
    H : numpy.ndarray
        Its radial stereo descriptors ``(n_frames, n_seg, 240)``.
    E : numpy.ndarray
        Its Euler targets ``(n_frames, n_seg, 3)`` [rad].
    cached : callable
        ``cached(name, manifest, run) -> dict``: ``cached_study`` bound to this run's cache,
        timings and the section module's code digest; ``manifest`` holds every parameter
        the result depends on besides the code (the benchmark's key is added).

    Examples
    --------
    >>> SectionContext.__dataclass_fields__["level"].type
    'str'
    """

    level: str
    seed: int
    cache_dir: object
    n_jobs: int
    progress: bool
    dataset: object
    H: np.ndarray
    E: np.ndarray
    cached: Callable


def _section(name: str):
    return importlib.import_module(f"snakelab.experiments.{name}")


def _run_sections(sections, base: dict, timings: dict, **context) -> dict:
    """Every section's studies: ``{study name: result}``, each cached with its module's code."""
    out = {}
    for section in sections:
        module = f"experiments.{section}"

        def cached(name, manifest, run, _module=module):
            return cached_study(name, {**base, **manifest}, run, context["cache_dir"], timings,
                                extra_code=(_module,))
        results = _section(section).reproduce_section(SectionContext(cached=cached, **context))
        clash = set(results) & set(out)
        if clash:
            raise ValueError(f"section {section!r} returns studies {sorted(clash)} that another section "
                             "already returned: study names must be unique")
        out.update(results)
    return out


def _check_level(level: str):
    if level not in LEVELS:
        raise ValueError(f"level must be one of {tuple(LEVELS)}, got {level!r}")
    return LEVELS[level]


def _result_digest(result) -> str:
    """SHA-256 of a study result in canonical JSON (sorted keys)."""
    text = json.dumps(result, sort_keys=True, default=json_default, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _stored_result(path: Path, manifest: dict):
    """The stored result of ``path`` if it was made with ``manifest`` and is intact, else None.

    An unreadable file, or one whose result does not match its stored digest (edited or
    damaged), is reported with a ``CacheCorruptWarning``.
    """
    try:
        stored = json.loads(path.read_text())
        if not isinstance(stored, dict) or stored.get("manifest") != manifest:
            return None
        if stored.get("digest") != _result_digest(stored["result"]):
            raise ValueError("its result does not match the digest stored with it (edited, "
                             "damaged or written by an older snakelab)")
        return stored["result"]
    except (OSError, ValueError, KeyError) as exc:
        warnings.warn(f"cached study {path} is unreadable: {exc}; recomputing",
                      cache.CacheCorruptWarning, stacklevel=3)
        return None


def cached_study(name: str, manifest: dict, run, cache_dir=None, timings: dict | None = None,
                 extra_code: tuple[str, ...] = ()) -> dict:
    """A study's result, cached as JSON under ``<cache>/experiments/<name>-<key>.json``.

    A stored result is used only when its manifest equals ``manifest`` and the result
    matches the digest stored with it; an unreadable or edited file is reported
    (``CacheCorruptWarning``) and recomputed; the write is atomic (temporary file, then
    rename).

    Parameters
    ----------
    name : str
        Name of the study (the file name's prefix).
    manifest : dict
        Every parameter the result depends on (JSON values); the code digest of the
        study modules is added.
    run : callable
        ``run()`` computes the result, a JSON-serialisable dict.
    cache_dir : str, os.PathLike or None
        Cache folder (``None``: ``cache.default_cache_dir()``).
    timings : dict or None
        If given, ``timings[name]`` receives the seconds spent in ``run()`` when the study
        was computed (nothing when it was loaded).
    extra_code : tuple of str
        Further snakelab modules (e.g. ``"experiments.beyond"``) whose source the result
        depends on, added to the code digest.

    Returns
    -------
    dict
        The result, as read back from its JSON (numpy values become plain numbers).

    Raises
    ------
    OSError
        The cache folder cannot be written.

    Examples
    --------
    >>> import tempfile
    >>> folder = tempfile.mkdtemp()
    >>> spent = {}
    >>> cached_study("demo", {"p": 1}, lambda: {"x": np.float64(1.5)}, folder, spent)
    {'x': 1.5}
    >>> cached_study("demo", {"p": 1}, lambda: {"x": 99.0}, folder)  # from the cache
    {'x': 1.5}
    >>> list(spent)
    ['demo']
    """
    code = code_digest(_CODE_MODULES + tuple(m for m in extra_code if m not in _CODE_MODULES))
    manifest = cache.canonical_manifest({"study": name, "code": code, **manifest})
    folder = cache.resolve_cache_dir(cache_dir) / "experiments"
    path = folder / f"{name}-{cache.manifest_key(manifest)}.json"
    if path.exists():
        stored = _stored_result(path, manifest)
        if stored is not None:
            return stored
    t0 = time.perf_counter()
    result = json.loads(json.dumps(run(), default=json_default))
    if timings is not None:
        timings[name] = time.perf_counter() - t0
    text = json.dumps({"manifest": manifest, "result": result, "digest": _result_digest(result)},
                      default=json_default, indent=1)
    atomic_write_text(path, text)
    return result


def run_studies(level: str = "full", seed: int = 0, cache_dir=None, progress: bool = True,
                n_jobs: int = 2) -> dict:
    """Run (or load) every study of a level.

    Parameters
    ----------
    level : {'full', 'quick'}
        Study sizes (``LEVELS``).
    seed : int
        Seed of the benchmark and of the splits (>= 0).
    cache_dir : str, os.PathLike or None
        Cache folder of the data, the features and the results.
    progress : bool
        Show ``tqdm.auto`` bars.
    n_jobs : int
        Worker processes for generating data and descriptors.

    Returns
    -------
    dict
        ``{study name: result dict}`` and ``"_meta"``: level, seed, sizes and ``seconds``,
        the time of each step computed in this run.

    Raises
    ------
    ValueError
        An unknown level or a bad seed.
    """
    cfg = _check_level(level)
    timings: dict = {}
    t0 = time.perf_counter()
    ds = experiments.benchmark_dataset(cfg["n_frames"], seed, cache_dir=cache_dir, n_jobs=n_jobs,
                                       progress=progress)
    H = experiments.benchmark_features(ds, "radial", n_jobs=n_jobs, progress=progress, cache_dir=cache_dir)
    E = ds.targets
    timings["benchmark data and radial descriptors"] = time.perf_counter() - t0
    base = {"dataset": ds.key, "seed": seed, "level": level}
    nperm = cfg["n_permutations"]
    out = {}
    out["training_size"] = cached_study(
        "training_size", {**base, "fractions": cfg["fractions"], "n_permutations": nperm},
        lambda: experiments.training_size_study(H, E, cfg["fractions"], nperm, seed, progress=progress),
        cache_dir, timings)
    out["pca_dimensionality"] = cached_study(
        "pca_dimensionality", {**base, "variances": cfg["variances"], "n_permutations": nperm},
        lambda: experiments.pca_dimensionality_study(H, E, cfg["variances"], n_permutations=nperm,
                                                     seed=seed, progress=progress), cache_dir, timings)
    out["stability"] = cached_study(
        "stability", {**base, "examples": cfg["stability_examples"], "trials": cfg["stability_trials"]},
        lambda: experiments.stability_study(ds, cfg["stability_examples"], n_trials=cfg["stability_trials"],
                                            seed=seed), cache_dir, timings)

    def hog():
        H_hog = experiments.benchmark_features(ds, "hog", n_jobs=n_jobs, progress=progress, cache_dir=cache_dir)
        return experiments.descriptor_comparison({"radial histogram": H, "HoG": H_hog}, E,
                                                 n_permutations=nperm, seed=seed, progress=progress)
    out["descriptors"] = cached_study("descriptors", {**base, "n_permutations": nperm}, hog, cache_dir,
                                      timings)
    out["kernels"] = cached_study(
        "kernels", {**base, "kernels": cfg["kernels"], "n_permutations": nperm},
        lambda: experiments.kernel_study(H, E, cfg["kernels"], n_permutations=nperm, seed=seed,
                                         progress=progress), cache_dir, timings)
    out["lookup_table"] = cached_study(
        "lookup_table", {**base, "grid_deg": cfg["lookup_grid_deg"]},
        lambda: experiments.lookup_table_study(H, E, seed=seed, grid_step_deg=cfg["lookup_grid_deg"]),
        cache_dir, timings)

    def physics():
        phys = experiments.PHYSICS_BENCHMARK
        ds_p = experiments.benchmark_dataset(cfg["physics_frames"], phys["seed"] + seed, shapes="physics",
                                             physics_options=phys["physics_options"], cache_dir=cache_dir,
                                             n_jobs=n_jobs, progress=progress)
        H_p = experiments.benchmark_features(ds_p, "radial", n_jobs=n_jobs, progress=progress,
                                             cache_dir=cache_dir)
        return experiments.physics_study(ds_p, H_p, n_permutations=nperm, seed=seed, extra_train=(H, E),
                                         progress=progress)
    out["physics"] = cached_study("physics", {**base, "frames": cfg["physics_frames"],
                                              "physics": experiments.PHYSICS_BENCHMARK}, physics, cache_dir,
                                  timings)
    out.update(_run_sections(SECTIONS, base, timings, level=level, seed=seed, cache_dir=cache_dir,
                             n_jobs=n_jobs, progress=progress, dataset=ds, H=H, E=E))
    out["_meta"] = {"level": level, "seed": seed, "n_frames": len(ds), "descriptor_dim": int(H.shape[2]),
                    "n_samples": int(np.sum(np.all(np.isfinite(H), axis=2))),
                    "seconds": timings}
    return out


def summarize(results: dict, wall_time_s: float) -> dict:
    """The headline figures (``SUMMARY_KEYS`` and a few more) from the studies' results.

    Parameters
    ----------
    results : dict
        As returned by ``run_studies``.
    wall_time_s : float
        Wall time of the run [s], reported as ``wall_time_s``.

    Returns
    -------
    dict
        Plain numbers and lists: errors in degrees, PCA dimensions, stability figures,
        the physics study's errors, sizes and the wall time.
    """
    ts, pca, st = results["training_size"], results["pca_dimensionality"], results["stability"]
    fr = np.asarray(ts["fractions"])
    err = np.asarray(ts["median_error_deg"])
    i10, i50 = int(np.argmin(np.abs(fr - 0.1))), int(np.argmin(np.abs(fr - 0.5)))
    best = int(np.nanargmin(err))
    desc = results["descriptors"]
    hog = desc["median_error_deg"][desc["names"].index("HoG")]
    phys = results["physics"]
    out = {
        "level": results["_meta"]["level"], "seed": results["_meta"]["seed"],
        "n_frames": results["_meta"]["n_frames"], "descriptor_dim": results["_meta"]["descriptor_dim"],
        "n_train_frames_at_10pct": int(ts["n_train_frames"][i10]),
        "median_error_deg_at_10pct": float(err[i10]),
        "median_error_deg_at_50pct": float(err[i50]),
        "best_median_error_deg": float(err[best]),
        "best_training_fraction": float(fr[best]),
        "default_pca_variance": float(ConfigurationEstimator.paper().n_components),
        "best_median_error_deg_any_setting": float(np.nanmin(
            [err[best], pca["best_median_error_deg"], *pca["followup"]["median_error_deg"]])),
        "per_segment_median_error_deg": list(map(float, ts["per_segment_median_error_deg"][i50])),
        "best_pca_dims": float(pca["best_dims"]),
        "best_pca_variance": float(pca["best_variance"]),
        "pca_best_median_error_deg": float(pca["best_median_error_deg"]),
        "stability_slope_pct_per_px": float(st["slope"]),
        "stability_pd_pct_at_0_5px": float(st["pd_0.5px"]),
        "stability_pd_pct_at_2px": float(st["pd_2px"]),
        "hog_median_error_deg": float(hog),
        "physics_model_error_deg": float(phys["model_median_error_deg"]),
        "physics_vision_error_deg": float(phys["vision_median_error_deg"]),
        "physics_vision_extra_error_deg": float(phys["vision_extra_median_error_deg"]),
        "physics_model_error_deg_per_segment": list(map(float, phys["model_error_deg_per_segment"])),
        "physics_vision_error_deg_per_segment": list(map(float, phys["vision_error_deg_per_segment"])),
        "physics_vision_extra_error_deg_per_segment": list(map(float, phys["vision_extra_error_deg_per_segment"])),
        "n_permutations": int(ts["n_permutations"]),
        "wall_time_s": float(wall_time_s),
    }
    for section in SECTIONS:
        out.update(_section(section).reproduce_summary(results))
    return out


def paper_table(summary: dict) -> list[tuple[str, str, str]]:
    """Rows ``(quantity, paper, snakelab)`` of the side-by-side table.

    The rows hold no timings, so a second run with the same seed gives the same table.

    Parameters
    ----------
    summary : dict
        As returned by ``summarize``.

    Returns
    -------
    list of tuple of str
        One ``(quantity, paper's figure, snakelab's figure)`` per row.
    """
    s, paper = summary, experiments.PAPER
    seg = ", ".join(f"{e:.2f}" for e in s["per_segment_median_error_deg"])
    rows = [
        ("samples (frames)", f"{paper['n_samples']}", f"{s['n_frames']}"),
        ("stereo descriptor dimension", f"{paper['descriptor_dim']}", f"{s['descriptor_dim']}"),
        ("random permutations per setting", f"{paper['n_permutations']}", f"{s['n_permutations']}"),
        ("median error, 10 % training [deg]", f"{paper['median_error_deg_at_10pct']:.2f} (348 frames)",
         f"{s['median_error_deg_at_10pct']:.2f} ({s['n_train_frames_at_10pct']} frames)"),
        ("median error, 50 % training [deg]", "-", f"{s['median_error_deg_at_50pct']:.2f}"),
        ("median error per segment, 50 % [deg]", "- (pooled only)", seg),
        (f"best median error, training sizes, PCA {100 * s['default_pca_variance']:.0f} % [deg]",
         f"~{paper['best_median_error_deg']:.2f} (most data)",
         f"{s['best_median_error_deg']:.2f} ({100 * s['best_training_fraction']:.0f} % training)"),
        ("best median error, any study setting [deg]", f"~{paper['best_median_error_deg']:.2f}",
         f"{s['best_median_error_deg_any_setting']:.2f}"),
        ("best PCA dimensions (variance)", "~30 (80-85 %)",
         f"{s['best_pca_dims']:.0f} ({100 * s['best_pca_variance']:.0f} %)"),
        ("stability PD at 0.5 px [%]", f"{paper['stability_pd_pct_at_0_5px']}",
         f"{s['stability_pd_pct_at_0_5px']:.1f}"),
        ("stability PD at 2 px [%]", f"{paper['stability_pd_pct_at_2px']}", f"{s['stability_pd_pct_at_2px']:.1f}"),
        ("stability slope [%/px]", f"~{paper['stability_slope_pct_per_px']}", f"{s['stability_slope_pct_per_px']:.1f}"),
        ("HoG median error [deg]", "~100 and more", f"{s['hog_median_error_deg']:.1f}"),
        ("physics, median per-axis error: model / vision / vision + benchmark frames [deg]",
         "- (motivation only)",
         f"{s['physics_model_error_deg']:.2f} / {s['physics_vision_error_deg']:.2f} / "
         f"{s['physics_vision_extra_error_deg']:.2f}"),
        ("physics, median geodesic error per segment: model/vision/vision + benchmark [deg]", "-",
         ", ".join(f"{a:.1f}/{b:.1f}/{c:.1f}" for a, b, c in zip(
             s["physics_model_error_deg_per_segment"], s["physics_vision_error_deg_per_segment"],
             s["physics_vision_extra_error_deg_per_segment"], strict=True))),
    ]
    for section in SECTIONS:
        rows += list(_section(section).reproduce_table_rows(summary))
    return rows


def format_table(rows, markdown: bool = False) -> str:
    """The side-by-side table as aligned text or as a markdown table.

    Parameters
    ----------
    rows : list of tuple of str
        Rows ``(quantity, paper, snakelab)``, e.g. from ``paper_table``.
    markdown : bool
        A markdown table instead of aligned columns.

    Returns
    -------
    str
        The table, with a header row.

    Examples
    --------
    >>> print(format_table([("median error [deg]", "2.77", "2.50")]))
    quantity            paper  snakelab
    ------------------  -----  --------
    median error [deg]  2.77   2.50
    >>> print(format_table([("a", "1", "2")], markdown=True))
    | quantity | paper | snakelab |
    |---|---|---|
    | a | 1 | 2 |
    """
    head = ("quantity", "paper", "snakelab")
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|---|---|---|"]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines)
    w = [max(len(r[i]) for r in [head, *rows]) for i in range(3)]
    fmt = "  ".join(f"{{:<{x}}}" for x in w)
    return "\n".join([fmt.format(*head), fmt.format(*("-" * x for x in w))] + [fmt.format(*r) for r in rows])


def write_figures(results: dict, out_dir: Path) -> list[Path]:
    """Write every study's figure as a PNG file.

    Parameters
    ----------
    results : dict
        As returned by ``run_studies``.
    out_dir : pathlib.Path
        An existing folder.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    import matplotlib.pyplot as plt

    from .plotting import experiments as P
    from .style import use_style
    use_style()
    jobs = [("fig5-training-size.png", P.plot_training_size, results["training_size"]),
            ("fig6-pca-dimensionality.png", P.plot_pca_dimensionality, results["pca_dimensionality"]),
            ("fig7-stability.png", P.plot_stability, results["stability"]),
            ("hog-vs-radial.png", P.plot_descriptor_comparison, results["descriptors"]),
            ("rbf-kernels.png", P.plot_kernels, results["kernels"]),
            ("lookup-table.png", P.plot_lookup_table, results["lookup_table"]),
            ("physics-model-vs-vision.png", P.plot_physics, results["physics"])]
    paths = []
    for name, fn, res in jobs:
        ax = fn(res)
        fig = (ax[0] if isinstance(ax, (list, tuple, np.ndarray)) else ax).figure
        fig.savefig(out_dir / name)
        plt.close(fig)
        paths.append(out_dir / name)
    for section in SECTIONS:
        paths += list(_section(section).reproduce_figures(results, out_dir))
    return paths


def load_results(out_dir="results") -> dict | None:
    """What ``run_studies`` returned for the last ``reproduce`` into ``out_dir``, or None.

    ``reproduce`` writes every study's result and the run's ``_meta`` (level, seed, sizes)
    into ``<out_dir>/summary.json``; a notebook reads them back to show the full-scale
    figures without recomputing them.

    Parameters
    ----------
    out_dir : str or os.PathLike
        The results folder of ``reproduce``.

    Returns
    -------
    dict or None
        ``{study name: result, "_meta": {...}}`` as ``run_studies`` returns it; None when
        the folder holds no readable ``summary.json`` with the studies and their ``meta``.

    Examples
    --------
    >>> load_results("/nonexistent/folder") is None
    True
    """
    try:
        stored = json.loads((Path(out_dir) / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(stored, dict) or not isinstance(stored.get("studies"), dict) or "meta" not in stored:
        return None
    return {**stored["studies"], "_meta": stored["meta"]}


def reproduce(level: str = "full", seed: int = 0, out_dir="results", cache_dir=None,
              progress: bool = True, figures: bool = True, echo: bool = True, n_jobs: int = 2) -> dict:
    """Run every study, print the table "paper vs snakelab" and write the results folder.

    Parameters
    ----------
    level : {'full', 'quick'}
        Study sizes (``LEVELS``): the paper's scale or a smoke run.
    seed : int
        Seed of the benchmark and of the splits (>= 0).
    out_dir : str or os.PathLike
        Folder of the figures and ``summary.md`` / ``summary.json``; created if missing
        (before any study runs, so a folder that cannot be made fails at once).
    cache_dir : str, os.PathLike or None
        Cache folder (``None``: ``cache.default_cache_dir()``).
    progress : bool
        Show ``tqdm.auto`` bars.
    figures : bool
        Write the figures.
    echo : bool
        Print the table and the time spent.
    n_jobs : int
        Worker processes for generating data and descriptors.

    Returns
    -------
    dict
        The summary (``summarize``) with the final wall time.

    Raises
    ------
    ValueError
        An unknown level, a bad seed or an empty ``out_dir``.
    OSError
        ``out_dir`` or the cache cannot be written.
    """
    _check_level(level)
    out = check_folder(out_dir, "out_dir")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results = run_studies(level, seed, cache_dir, progress, n_jobs)
    summary = summarize(results, time.perf_counter() - t0)
    if figures:
        write_figures(results, out)
    summary["wall_time_s"] = time.perf_counter() - t0
    rows = paper_table(summary)
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    md = (f"# snakelab: paper vs snakelab\n\nlevel `{level}`, seed {seed}, {stamp}, "
          f"{os.cpu_count()} cores, wall time {summary['wall_time_s']:.0f} s\n\n"
          + format_table(rows, markdown=True) + "\n")
    atomic_write_text(out / "summary.md", md)
    studies = {k: v for k, v in results.items() if not k.startswith("_")}
    atomic_write_text(out / "summary.json", json.dumps({**summary, "studies": studies, "meta": results["_meta"]},
                                                       indent=1, default=json_default))
    if echo:
        print(format_table(rows))
        spent = results["_meta"]["seconds"]
        print("\ncomputed this run: " + (", ".join(f"{k} {v:.0f} s" for k, v in spent.items()) or "nothing"))
        print(f"wall time {summary['wall_time_s']:.1f} s; results in {out}/")
    return summary
