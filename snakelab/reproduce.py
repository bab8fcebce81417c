"""The one-command reproduction: every study, the table "paper vs snakelab", figures, summary.

``reproduce(level="full")`` runs every study of ``snakelab.experiments`` and writes the
figures and ``results/summary.{md,json}``. It generates (or loads from the cache) the
standard benchmark, its radial and HoG descriptors and the physics frames, then runs the
studies' plans together on one ``engine.Engine``: their independent units (a training
fraction x a permutation, a PCA level x a permutation, ...) go to ``n_jobs`` local
worker processes, or to a dask.distributed cluster with ``scheduler=`` (``python -m
snakelab reproduce --scheduler ADDRESS``), longest first; identical units of several
studies run once. Every unit's result is cached under ``<cache>/units/`` and every
study's under ``<cache>/experiments/``, each keyed by its manifest (the data's keys, the
parameters and a fingerprint of the code that computes it) with a digest of the result
itself, so an interrupted run resumes, a second run with the same seed prints the same
table in seconds, an edited study recomputes only itself, and an edited result file is
reported and recomputed. The report gives the time each study's units took and the
peak resident memory of this process and of its workers.
``level="quick"`` is a small smoke run of the same code. ``python -m snakelab
reproduce`` and ``make reproduce`` call it.
"""

from __future__ import annotations

import importlib
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from . import cache, engine, experiments, features
from ._files import atomic_write_text, check_folder, code_digest, json_default
from .estimation import ConfigurationEstimator
from .experiments import paper
from .experiments import physics as physics_studies

__all__ = [
    "LEVELS",
    "SECTIONS",
    "SUMMARY_KEYS",
    "TIME_TABLE_HEAD",
    "SectionContext",
    "cached_study",
    "format_table",
    "load_results",
    "paper_table",
    "reproduce",
    "run_studies",
    "study_time_table",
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

_CODE_MODULES = ("experiments.common", "experiments.paper", "experiments.physics", "estimation", "estimator_base",
                 "eigen_rbf", "paper_estimator", "cascade", "model_selection", "partitioned_rbf", "geometry",
                 "lookup_table", "metrics", "descriptors", "features", "segmentation")

TIME_TABLE_HEAD = ("study", "units", "computed / shared", "unit seconds", "longest unit [s]")
"""The header of ``study_time_table``'s rows."""

SUMMARY_KEYS = ("median_error_deg_at_10pct", "median_error_deg_at_50pct", "best_median_error_deg",
                "best_training_fraction", "per_segment_median_error_deg", "best_pca_dims",
                "best_pca_variance", "stability_slope_pct_per_px", "stability_pd_pct_at_0_5px",
                "stability_pd_pct_at_2px", "hog_median_error_deg", "wall_time_s")

SECTIONS: tuple[str, ...] = ("tracking", "robustness", "beyond")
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

A section's studies run on the run's workers (or cluster) and are cached unit by unit
when they are plans of ``engine.Unit`` run with ``ctx.engine.run_plan(plan, name)``
(see ``snakelab.engine`` for the unit API); ``ctx.H_ref`` / ``ctx.E_ref`` name the
benchmark's descriptors and targets for units without sending the arrays.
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
    engine : snakelab.engine.Engine or None
        The run's engine: ``engine.run_plan(plan, name)`` runs a study's units on the
        run's workers (or cluster), cached one by one (see ``snakelab.engine``).
    H_ref, E_ref : snakelab.cache.CacheRef or None
        References to ``H`` and ``E`` for units (workers load them by key).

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
    engine: object = None
    H_ref: object = None
    E_ref: object = None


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
    path = _study_path(name, manifest, cache_dir)
    stored = cache.load_result(path, manifest, what="study")
    if stored is not None:
        return stored
    t0 = time.perf_counter()
    result = json.loads(json.dumps(run(), default=json_default))
    if timings is not None:
        timings[name] = time.perf_counter() - t0
    cache.save_result(path, manifest, result)
    return result


def _study_path(name: str, manifest: dict, cache_dir) -> Path:
    return cache.resolve_cache_dir(cache_dir) / "experiments" / f"{name}-{cache.manifest_key(manifest)}.json"


@dataclass(frozen=True)
class _Study:
    """One of the paper's studies: its parameters, the plan that computes it, the data it needs."""

    name: str
    params: dict
    plan: Callable  # plan(data) -> generator; data: what ``needs`` prepared
    code: Callable  # the plan function (its code fingerprint keys the result)
    needs: tuple = ()


def _paper_studies(cfg: dict, seed: int, H, E) -> list[_Study]:
    nperm = cfg["n_permutations"]
    return [
        _Study("training_size", {"fractions": cfg["fractions"], "n_permutations": nperm},
               lambda d: paper.training_size_plan(H, E, cfg["fractions"], nperm, seed), paper.training_size_plan),
        _Study("pca_dimensionality", {"variances": cfg["variances"], "n_permutations": nperm},
               lambda d: paper.pca_dimensionality_plan(H, E, cfg["variances"], n_permutations=nperm, seed=seed),
               paper.pca_dimensionality_plan),
        _Study("stability", {"examples": cfg["stability_examples"], "trials": cfg["stability_trials"]},
               lambda d: paper.stability_plan(d["dataset"], cfg["stability_examples"],
                                              n_trials=cfg["stability_trials"], seed=seed),
               paper.stability_plan),
        _Study("descriptors", {"n_permutations": nperm},
               lambda d: paper.descriptor_comparison_plan({"radial histogram": H, "HoG": d["hog"]}, E,
                                                          n_permutations=nperm, seed=seed),
               paper.descriptor_comparison_plan, needs=("hog",)),
        _Study("kernels", {"kernels": cfg["kernels"], "n_permutations": nperm},
               lambda d: paper.kernel_plan(H, E, cfg["kernels"], n_permutations=nperm, seed=seed), paper.kernel_plan),
        _Study("lookup_table", {"grid_deg": cfg["lookup_grid_deg"]},
               lambda d: paper.lookup_table_plan(H, E, seed=seed, grid_step_deg=cfg["lookup_grid_deg"]),
               paper.lookup_table_plan),
        _Study("physics", {"frames": cfg["physics_frames"], "physics": experiments.PHYSICS_BENCHMARK},
               lambda d: physics_studies.physics_plan(d["physics_dataset"], d["physics_H"], n_permutations=nperm,
                                                      seed=seed, extra_train=(H, E)),
               physics_studies.physics_plan, needs=("physics",)),
    ]


def run_studies(level: str = "full", seed: int = 0, cache_dir=None, progress: bool = True,
                n_jobs: int = 2, engine: engine.Engine | None = None) -> dict:
    """Run (or load) every study of a level.

    The data come first (the benchmark, its descriptors, and, for studies not in the
    cache, the HoG descriptors and the physics frames); then the plans of every study
    not in the cache run together on ``engine``, and each result is cached.

    Parameters
    ----------
    level : {'full', 'quick'}
        Study sizes (``LEVELS``).
    seed : int
        Seed of the benchmark and of the splits (>= 0).
    cache_dir : str, os.PathLike or None
        Cache folder of the data, the features, the units and the results.
    progress : bool
        Show ``tqdm.auto`` bars.
    n_jobs : int
        Worker processes for the data and (without ``engine``) the units; -1 under a
        dask ``engine.parallel_backend``.
    engine : snakelab.engine.Engine or None
        Where the units run; None: ``Engine(cache_dir, n_jobs, progress)``.

    Returns
    -------
    dict
        ``{study name: result dict}`` and ``"_meta"``: level, seed, sizes, ``seconds``
        (the time of each step computed in this run; a study's entry sums its units'
        compute time) and ``units`` (``study_time_table``).

    Raises
    ------
    ValueError
        An unknown level or a bad seed.
    """
    from .engine import Engine

    cfg = _check_level(level)
    folder = cache.resolve_cache_dir(cache_dir)
    runner = Engine(folder, n_jobs, progress) if engine is None else engine
    timings: dict = {}
    t0 = time.perf_counter()
    ds = experiments.benchmark_dataset(cfg["n_frames"], seed, cache_dir=cache_dir, n_jobs=n_jobs,
                                       progress=progress)
    H = experiments.benchmark_features(ds, "radial", n_jobs=n_jobs, progress=progress, cache_dir=cache_dir)
    E = ds.targets
    H_ref = features.descriptors_ref(ds, "radial", cache_dir=cache_dir)
    E_ref = ds.array_ref("targets")
    timings["benchmark data and radial descriptors"] = time.perf_counter() - t0
    base = {"dataset": ds.key, "seed": seed, "level": level}
    out, made, todo = {}, {}, []
    for study in _paper_studies(cfg, seed, H_ref, E_ref):
        manifest = cache.canonical_manifest({"study": study.name, "code": _study_code(study.code), **base,
                                             **study.params})
        found = cache.load_result(_study_path(study.name, manifest, folder), manifest, what="study",
                                  with_meta=True)
        if found is None:
            todo.append((study, manifest))
        else:
            out[study.name], stored = found
            made[study.name] = stored.get("units", {})
    data = {"dataset": ds}
    needs = {n for study, _ in todo for n in study.needs}
    if "hog" in needs:
        t1 = time.perf_counter()
        experiments.benchmark_features(ds, "hog", n_jobs=n_jobs, progress=progress, cache_dir=cache_dir)
        data["hog"] = features.descriptors_ref(ds, "hog", cache_dir=cache_dir)
        timings["HoG descriptors"] = time.perf_counter() - t1
    if "physics" in needs:
        t1 = time.perf_counter()
        phys = experiments.PHYSICS_BENCHMARK
        ds_p = experiments.benchmark_dataset(cfg["physics_frames"], phys["seed"] + seed, shapes="physics",
                                             physics_options=phys["physics_options"], cache_dir=cache_dir,
                                             n_jobs=n_jobs, progress=progress)
        experiments.benchmark_features(ds_p, "radial", n_jobs=n_jobs, progress=progress, cache_dir=cache_dir)
        data["physics_dataset"] = ds_p
        data["physics_H"] = features.descriptors_ref(ds_p, "radial", cache_dir=cache_dir)
        timings["physics data and descriptors"] = time.perf_counter() - t1
    if todo:
        t1 = time.perf_counter()
        before = len(runner.records)
        results = runner.run_plans({study.name: study.plan(data) for study, _ in todo}, desc="study units")
        timings[f"studies ({len(runner.records) - before} units)"] = time.perf_counter() - t1
        times = runner.study_times()
        for study, manifest in todo:
            result = json.loads(json.dumps(results[study.name], default=json_default))
            made[study.name] = times.get(study.name, {})
            cache.save_result(_study_path(study.name, manifest, folder), manifest, result, units=made[study.name])
            out[study.name] = result
            timings[study.name] = made[study.name].get("unit_s", 0.0)
    order = [study.name for study in _paper_studies(cfg, seed, H_ref, E_ref)]
    out = {name: out[name] for name in order}
    out.update(_run_sections(SECTIONS, base, timings, level=level, seed=seed, cache_dir=cache_dir,
                             n_jobs=n_jobs, progress=progress, dataset=ds, H=H, E=E, engine=runner,
                             H_ref=H_ref, E_ref=E_ref))
    section_times = {k: v for k, v in runner.study_times().items() if k not in made}
    out["_meta"] = {"level": level, "seed": seed, "n_frames": len(ds), "descriptor_dim": int(H.shape[2]),
                    "n_samples": int(np.sum(np.all(np.isfinite(H), axis=2))),
                    "seconds": timings, "units": {**made, **section_times}}
    return out


def _study_code(plan) -> dict:
    """The code fingerprint that keys a study's cached result: the plan, its units, what they use."""
    return engine.code_fingerprint(plan)


def study_time_table(units: dict) -> list[tuple[str, str, str, str, str]]:
    """Rows ``(study, units, computed / shared, unit seconds, longest unit)`` of the time table.

    Parameters
    ----------
    units : dict
        ``results["_meta"]["units"]``: per study the ``Engine.study_times`` entry (of
        the run that computed it, for a study loaded from the cache).

    Returns
    -------
    list of tuple of str
        One row per study; ``unit seconds`` is the compute time of the study's own units
        (summed over workers; a unit shared with an earlier study counts there).

    Examples
    --------
    >>> study_time_table({"kernels": {"units": 15, "computed": 12, "shared": 3, "unit_s": 40.0,
    ...                               "longest_unit_s": 3.1}})
    [('kernels', '15', '12 / 3', '40.0', '3.1')]
    """
    rows = []
    for name, t in units.items():
        if not t:
            rows.append((name, "-", "-", "-", "-"))
            continue
        rows.append((name, f"{t['units']}", f"{t['computed']} / {t['shared']}", f"{t['unit_s']:.1f}",
                     f"{t['longest_unit_s']:.1f}"))
    return rows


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


def format_table(rows, markdown: bool = False, head=("quantity", "paper", "snakelab")) -> str:
    """The side-by-side table (or any table of strings) as aligned text or as a markdown table.

    Parameters
    ----------
    rows : list of tuple of str
        Rows ``(quantity, paper, snakelab)``, e.g. from ``paper_table`` (or rows as long
        as ``head``).
    markdown : bool
        A markdown table instead of aligned columns.
    head : tuple of str
        The header row.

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
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines)
    w = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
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
              progress: bool = True, figures: bool = True, echo: bool = True, n_jobs: int = 2,
              scheduler=None) -> dict:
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
        Cache folder (``None``: ``cache.default_cache_dir()``); with ``scheduler``, a
        folder every worker sees at the same path.
    progress : bool
        Show ``tqdm.auto`` bars.
    figures : bool
        Write the figures.
    echo : bool
        Print the table, the time spent per study and the peak memory.
    n_jobs : int
        Local worker processes for the data and the studies' units (ignored with
        ``scheduler``).
    scheduler : str, dask cluster or None
        A dask.distributed scheduler (``tcp://host:8786``, or a ``LocalCluster``): the data
        chunks and the units run on its workers through joblib's dask backend.

    Returns
    -------
    dict
        The summary (``summarize``) with the final wall time, ``peak_rss_mb`` and
        ``units`` (the per-study time table's figures).

    Raises
    ------
    ValueError
        An unknown level, a bad seed, an empty ``out_dir`` or a bad scheduler address.
    OSError
        ``out_dir`` or the cache cannot be written, or no scheduler at the address.
    """
    _check_level(level)
    out = check_folder(out_dir, "out_dir")
    cache_folder = cache.resolve_cache_dir(cache_dir)
    scheduler = engine.check_scheduler(scheduler)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with engine.PeakMemory() as memory:
        with engine.parallel_backend(scheduler, n_jobs) as jobs:
            runner = engine.Engine(cache_folder, jobs, progress)
            results = run_studies(level, seed, cache_dir, progress, jobs, engine=runner)
        summary = summarize(results, time.perf_counter() - t0)
        if figures:
            write_figures(results, out)
    summary["wall_time_s"] = time.perf_counter() - t0
    summary["peak_rss_mb"] = memory.report(runner.worker_peak_rss_mb)
    summary["units"] = results["_meta"]["units"]
    summary["seconds"] = results["_meta"]["seconds"]
    rows = paper_table(summary)
    peak = summary["peak_rss_mb"]
    peak_line = (f"peak resident memory: this process {peak['main_mb']:.0f} MB, largest worker "
                 f"{peak['largest_worker_mb']:.0f} MB, all processes together {peak['all_processes_mb']:.0f} MB")
    address = getattr(scheduler, "scheduler_address", scheduler)
    where = f"dask scheduler {address}" if scheduler is not None else f"{jobs} local worker(s)"
    times = study_time_table(summary["units"])
    head = TIME_TABLE_HEAD
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    md = (f"# snakelab: paper vs snakelab\n\nlevel `{level}`, seed {seed}, {stamp}, "
          f"{os.cpu_count()} cores, {where}, wall time {summary['wall_time_s']:.0f} s; {peak_line}\n\n"
          + format_table(rows, markdown=True) + "\n\n## Time per study\n\n"
          + format_table(times, markdown=True, head=head) + "\n")
    atomic_write_text(out / "summary.md", md)
    studies = {k: v for k, v in results.items() if not k.startswith("_")}
    atomic_write_text(out / "summary.json", json.dumps({**summary, "studies": studies, "meta": results["_meta"]},
                                                       indent=1, default=json_default))
    if echo:
        print(format_table(rows))
        spent = results["_meta"]["seconds"]
        print("\ncomputed this run: " + (", ".join(f"{k} {v:.0f} s" for k, v in spent.items()) or "nothing"))
        print("\n" + format_table(times, head=head))
        print(f"\n{peak_line}")
        print(f"wall time {summary['wall_time_s']:.1f} s on {where}; results in {out}/")
    return summary
