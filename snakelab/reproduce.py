"""The one-command reproduction: every study, the table "paper vs snakelab", figures, summary.

``reproduce(level="full")`` runs every registered study (``snakelab.studies.STUDIES``:
the paper's and the ones past it, registered by ``snakelab.experiments``) and writes the
figures and ``results/summary.{md,json}``: each study's record gives its summary keys,
its rows of the table and its figures. It generates (or loads from the cache) the
standard benchmark and its radial descriptors, then what the studies not in the cache
need (the other registered descriptors, the physics frames, ...), then runs the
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

import json
import os
import time
from pathlib import Path

import numpy as np

from . import cache, engine, experiments, studies
from ._files import atomic_write_text, check_folder, json_default
from .experiments.common import LEVELS, check_level

__all__ = [
    "LEVELS",
    "SUMMARY_KEYS",
    "TIME_TABLE_HEAD",
    "format_table",
    "load_full_results",
    "load_results",
    "paper_table",
    "reproduce",
    "run_studies",
    "study_time_table",
    "summarize",
    "write_figures",
]

TIME_TABLE_HEAD = ("study", "units", "computed / shared", "unit seconds", "longest unit [s]")
"""The header of ``study_time_table``'s rows."""

SUMMARY_KEYS = ("median_error_deg_at_10pct", "median_error_deg_at_50pct", "best_median_error_deg",
                "best_training_fraction", "per_segment_median_error_deg", "best_pca_dims",
                "best_pca_variance", "stability_slope_pct_per_px", "stability_pd_pct_at_0_5px",
                "stability_pd_pct_at_2px", "hog_median_error_deg", "wall_time_s")


def run_studies(level: str = "full", seed: int = 0, cache_dir=None, progress: bool = True,
                n_jobs: int = 2, engine: engine.Engine | None = None) -> dict:
    """Run (or load) every registered study of a level (``snakelab.studies.STUDIES``).

    The benchmark and its radial descriptors come first; then every study not in the
    cache has its data prepared (``Study.needs``: the other descriptors, the physics
    frames, ...), the plans of those studies run together on ``engine`` and the others in
    turn, and each result is cached (``studies.run``).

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
        (the time of each step computed in this run; a plan study's entry sums its units'
        compute time) and ``units`` (``study_time_table``).

    Raises
    ------
    ValueError
        An unknown level or a bad seed.
    """
    check_level(level)
    timings: dict = {}
    ctx = experiments.benchmark_context(level, seed, cache_dir=cache_dir, n_jobs=n_jobs, progress=progress,
                                        engine=engine, timings=timings)
    chosen = [studies.get_study(name) for name in studies.study_names()]
    out, units = studies.run(chosen, ctx, timings)
    H = ctx.H
    out["_meta"] = {"level": level, "seed": seed, "n_frames": len(ctx.dataset), "descriptor_dim": int(H.shape[2]),
                    "n_samples": int(np.sum(np.all(np.isfinite(H), axis=2))), "seconds": timings,
                    "units": {name: times for name, times in units.items() if times}}  # the studies run as units
    return out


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
    """The headline figures of every study (``Study.summary``) and the run's wall time.

    Parameters
    ----------
    results : dict
        As returned by ``run_studies``.
    wall_time_s : float
        Wall time of the run [s], reported as ``wall_time_s``.

    Returns
    -------
    dict
        Plain numbers and lists (``SUMMARY_KEYS`` among them): errors in degrees, PCA
        dimensions, stability figures, each further study's figures, sizes and the wall time.
    """
    return {**studies.summarize(results), "wall_time_s": float(wall_time_s)}


def paper_table(summary: dict) -> list[tuple[str, str, str]]:
    """Rows ``(quantity, paper, snakelab)`` of the side-by-side table (every study's ``Study.rows``).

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
    return studies.table_rows(summary)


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


def _figure_of(drawn):
    """The matplotlib figure behind what a plotting function returned (a figure, an axes or axes)."""
    from matplotlib.figure import Figure

    if isinstance(drawn, (list, tuple, np.ndarray)):
        drawn = np.ravel(drawn)[0]
    return drawn if isinstance(drawn, Figure) else drawn.figure


def write_figures(results: dict, out_dir: Path, chosen=None) -> list[Path]:
    """Draw every figure of every study in ``results`` (``Study.figures``) as a PNG file.

    Parameters
    ----------
    results : dict
        As returned by ``run_studies``.
    out_dir : pathlib.Path
        An existing folder.
    chosen : iterable of snakelab.studies.Study or None
        The studies (default: every registered one that has a result).

    Returns
    -------
    list of pathlib.Path
        The files written, in order.
    """
    import importlib

    import matplotlib.pyplot as plt

    from .style import use_style

    use_style()
    paths = []
    for study in studies.present(results, chosen):
        for name, target, *options in study.figures:
            module, function = target.split(":")
            plot = getattr(importlib.import_module(f"snakelab.plotting.{module}"), function)
            fig = _figure_of(plot(results[study.name], **dict(*options)))
            fig.savefig(Path(out_dir) / name)
            plt.close(fig)
            paths.append(Path(out_dir) / name)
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


def load_full_results(out_dir="results", committed=None) -> tuple[dict | None, str]:
    """The full-scale results a chapter shows: a local ``make reproduce``'s, else a committed copy.

    A clone has no ``results/`` (it is not committed), so a chapter that shows the paper-scale
    studies reads ``<out_dir>/summary.json`` when a full run left it there and otherwise the
    copy of such a file committed with the repository (``committed``: the same
    ``summary.json`` as ``reproduce`` writes it); the returned sentence says which.

    Parameters
    ----------
    out_dir : str or os.PathLike
        The results folder of ``reproduce``.
    committed : str, os.PathLike or None
        A committed ``summary.json`` of a full run (None: none).

    Returns
    -------
    results : dict or None
        As ``load_results`` returns them, of the level ``"full"``; None when neither file
        holds full-level results.
    source : str
        Which file the results come from (or that there are none), for the chapter to print.

    Examples
    --------
    >>> load_full_results("/nonexistent/folder")
    (None, 'no full-scale results: run `make reproduce`')
    """
    local = load_results(out_dir)
    if local is not None and local["_meta"].get("level") == "full":
        return local, f"the full-scale results of `make reproduce` ({Path(out_dir).name}/summary.json, this machine)"
    if committed is not None:
        try:
            data = json.loads(Path(committed).read_text())
            stored = {**data["studies"], "_meta": dict(data["meta"])}
        except (OSError, ValueError, KeyError, TypeError):
            stored = None
        if stored is not None and stored["_meta"].get("level") == "full":
            return stored, (f"the full-scale results of `make reproduce` committed as {Path(committed).name} "
                            "(no local results/; notebooks/data/README.md says how it was made)")
    return None, "no full-scale results: run `make reproduce`"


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
    check_level(level)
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
