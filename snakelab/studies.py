"""A study as one record, one registry of them, and the one loop that runs and caches them.

A ``Study`` says everything the reproduction needs about one study: its name (the key of
its result), the function that computes it (a *plan* of ``engine.Unit`` to run on the
engine, or the result itself), the parameters its result depends on, the data it needs
prepared first (``Need``), its headline figures for ``results/summary.json``, its rows of
the side-by-side table and its figures. The paper's studies and the ones past them are
records of the same kind, registered in ``STUDIES`` (``register_study``); importing
``snakelab.experiments`` registers the standard ones (this module sits below it and knows
none of them).

The cache rule is one for every study: a result is stored with ``cache.save_result``
under ``<cache>/experiments/<name>-<key>.json``, keyed by its manifest -- the study's
name, the benchmark's key, the seed and level, the study's parameters and the code
fingerprint (``engine.code_fingerprint``) of the function that computes it -- and a digest
of the result itself; the engine caches the units inside a plan the same way under
``<cache>/units/``.

Figures are named by ``"module:function"`` in ``snakelab.plotting``: the study modules
never import the plotting layer; ``snakelab.reproduce.write_figures`` (the one figure
loop) imports and draws them.

Examples
--------
>>> study = Study("demo", lambda ctx: {"x": 1.0}, plan=False,
...               summary=lambda results: {"demo_x": results["demo"]["x"]})
>>> study.summary({"demo": {"x": 1.0}})
{'demo_x': 1.0}
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import cache, engine
from ._files import json_default
from ._registry import Registry

__all__ = ["STUDIES", "Need", "Study", "StudyContext", "get_study", "present", "register_study", "run",
           "study_manifest", "study_names", "summarize", "table_rows"]


@dataclass(frozen=True)
class Need:
    """Data a study needs prepared before it runs, prepared once for every study that needs it.

    Parameters
    ----------
    name : str
        The key the prepared data go under in ``StudyContext.data``.
    label : str
        Its entry in the run's ``seconds`` (e.g. ``"HoG descriptors"``).
    prepare : callable
        ``prepare(ctx) -> object``: the data (references or arrays), from the benchmark in
        ``ctx``.

    Examples
    --------
    >>> need = Need("double", "the doubled descriptors", lambda ctx: 2 * ctx.H)
    >>> need.label
    'the doubled descriptors'
    """

    name: str
    label: str
    prepare: Callable


@dataclass(frozen=True)
class StudyContext:
    """What a study's functions get: the run's level and seed, the benchmark, workers and cache.

    Parameters
    ----------
    level : str
        ``"full"`` or ``"quick"``; each study reads its own sizes for it.
    seed : int
        The run's seed (>= 0).
    cache_dir : str, os.PathLike or None
        Cache folder of data, features, units and results.
    n_jobs : int
        Worker processes for data steps.
    progress : bool
        Show ``tqdm.auto`` bars.
    dataset : snakelab.dataset.Dataset
        The standard benchmark at this level.
    H, E : numpy.ndarray
        Its radial stereo descriptors ``(n_frames, n_seg, 240)`` and Euler targets
        ``(n_frames, n_seg, 3)`` [rad].
    H_ref, E_ref : snakelab.cache.CacheRef
        References to ``H`` and ``E`` for units (workers load them by key).
    engine : snakelab.engine.Engine
        Where plans run, unit by unit, cached one by one.
    data : dict
        What the studies' ``Need`` prepared, by ``Need.name``.

    Examples
    --------
    >>> ctx = StudyContext("quick", 0, None, 1, False, dataset=None, H=np.ones((2, 3, 4)),
    ...                    E=np.zeros((2, 3, 3)), H_ref=None, E_ref=None, engine=None)
    >>> ctx.data, ctx.H.shape
    ({}, (2, 3, 4))
    """

    level: str
    seed: int
    cache_dir: object
    n_jobs: int
    progress: bool
    dataset: object
    H: np.ndarray
    E: np.ndarray
    H_ref: object
    E_ref: object
    engine: object
    data: dict = field(default_factory=dict)


def _no_params(ctx) -> dict:
    """The parameters of a study that has none besides its code and the benchmark.

    Parameters
    ----------
    ctx : StudyContext
        The run (not read).

    Returns
    -------
    dict
        Empty.
    """
    return {}


@dataclass(frozen=True)
class Study:
    """One study of the reproduction: how it is computed, keyed, summarised, tabulated and drawn.

    Parameters
    ----------
    name : str
        Its result's key (an identifier, unique in the registry).
    compute : callable
        ``compute(ctx: StudyContext)``: with ``plan=True`` a generator of ``engine.Unit``
        lists (a plan, run together with the other studies' plans on ``ctx.engine``),
        else the result, a JSON-serialisable dict. Its code fingerprint keys the result.
    params : callable
        ``params(ctx) -> dict``: every parameter the result depends on besides the code
        and the benchmark (JSON values).
    plan : bool
        Whether ``compute`` returns a plan.
    needs : tuple of Need
        Data prepared before ``compute`` runs.
    summary : callable or None
        ``summary(results) -> dict``: its keys of ``results/summary.json``, read from every
        study's results (``results["_meta"]`` holds the run's level, seed and sizes).
    rows : callable or None
        ``rows(summary) -> list of (quantity, paper, snakelab)``: its rows of the table
        "paper vs snakelab", from the merged summary (no timings).
    figures : tuple
        ``(file name, "module:function")`` or ``(file name, "module:function", options)``:
        ``snakelab.plotting.<module>.<function>(result, **options)`` draws the PNG file
        (it returns a figure, an axes or an array of axes).

    Examples
    --------
    >>> s = Study("demo", lambda ctx: {"x": 1.0}, plan=False, rows=lambda summary: [("x", "-", "1.0")])
    >>> s.plan, s.params(None), s.rows({})
    (False, {}, [('x', '-', '1.0')])
    """

    name: str
    compute: Callable
    params: Callable = _no_params
    plan: bool = True
    needs: tuple = ()
    summary: Callable | None = None
    rows: Callable | None = None
    figures: tuple = ()


STUDIES = Registry("study", "study")
"""The registered studies, in the order of the table (``register_study``, ``get_study``, ``study_names``)."""


def register_study(study: Study, *, replace: bool = False) -> Study:
    """Add a study to the reproduction.

    Parameters
    ----------
    study : Study
        Its ``name`` becomes the key.
    replace : bool
        Allow replacing a registered study of the same name.

    Returns
    -------
    Study
        ``study``.

    Raises
    ------
    TypeError
        Not a ``Study``.
    ValueError
        The name is taken (and ``replace`` is False) or not an identifier.
    """
    if not isinstance(study, Study):
        raise TypeError(f"study must be a snakelab.studies.Study, got {type(study).__name__}")
    return STUDIES.add(study.name, study, replace=replace)


def get_study(name: str) -> Study:
    """The registered study of that name.

    Parameters
    ----------
    name : str
        One of ``study_names()``.

    Returns
    -------
    Study
        Its record.

    Raises
    ------
    ValueError
        No study of that name (the message lists the registered ones).
    """
    return STUDIES.get(name)


def study_names() -> tuple[str, ...]:
    """Names of the registered studies.

    Returns
    -------
    tuple of str
        In registration order, which is the order of the table and of the results.
    """
    return STUDIES.names()


# ---------------------------------------------------------------- the one cache rule

def study_manifest(study: Study, ctx: StudyContext) -> dict:
    """The manifest that keys a study's cached result.

    Parameters
    ----------
    study : Study
        The study.
    ctx : StudyContext
        The run (its benchmark's key, seed and level).

    Returns
    -------
    dict
        ``study``, ``code`` (``engine.code_fingerprint(study.compute)``), ``dataset``,
        ``seed``, ``level`` and the study's ``params(ctx)``, canonical JSON values.
    """
    return cache.canonical_manifest({"study": study.name, "code": engine.code_fingerprint(study.compute),
                                     "dataset": ctx.dataset.key, "seed": ctx.seed, "level": ctx.level,
                                     **study.params(ctx)})


def _path(name: str, manifest: dict, cache_dir) -> Path:
    return cache.resolve_cache_dir(cache_dir) / "experiments" / f"{name}-{cache.manifest_key(manifest)}.json"


def _prepare(todo, ctx: StudyContext, timings: dict) -> None:
    for need in {n.name: n for study, _ in todo for n in study.needs}.values():
        if need.name not in ctx.data:
            t0 = time.perf_counter()
            ctx.data[need.name] = need.prepare(ctx)
            timings[need.label] = time.perf_counter() - t0


def _compute(todo, ctx: StudyContext, timings: dict) -> tuple[dict, dict]:
    """Every pending study's result and unit times: the plans together, then the others in turn."""
    plans = [study for study, _ in todo if study.plan]
    results: dict = {}
    if plans:
        t0, before = time.perf_counter(), len(ctx.engine.records)
        results = ctx.engine.run_plans({s.name: s.compute(ctx) for s in plans}, desc="study units")
        timings[f"studies ({len(ctx.engine.records) - before} units)"] = time.perf_counter() - t0
    times = ctx.engine.study_times()
    for study in plans:
        timings[study.name] = times.get(study.name, {}).get("unit_s", 0.0)
    for study, _ in todo:
        if not study.plan:
            t0 = time.perf_counter()
            results[study.name] = study.compute(ctx)
            timings[study.name] = time.perf_counter() - t0
    return results, ctx.engine.study_times()


def run(chosen, ctx: StudyContext, timings: dict) -> tuple[dict, dict]:
    """Run (or load from the cache) studies on one benchmark.

    Parameters
    ----------
    chosen : iterable of Study
        The studies, in the order of the result.
    ctx : StudyContext
        The benchmark, the engine and the cache.
    timings : dict
        Receives the seconds of each step computed in this run (data needs, the plans'
        units, each study).

    Returns
    -------
    results : dict
        ``{study name: result}`` (JSON values as read back from JSON).
    units : dict
        ``{study name: Engine.study_times entry}`` (of the run that computed it).
    """
    chosen = list(chosen)
    results, units, todo = {}, {}, []
    for study in chosen:
        manifest = study_manifest(study, ctx)
        found = cache.load_result(_path(study.name, manifest, ctx.cache_dir), manifest, what="study",
                                  with_meta=True)
        if found is None:
            todo.append((study, manifest))
        else:
            results[study.name], stored = found
            units[study.name] = stored.get("units", {})
    _prepare(todo, ctx, timings)
    computed, times = _compute(todo, ctx, timings)
    for study, manifest in todo:
        result = json.loads(json.dumps(computed[study.name], default=json_default))
        units[study.name] = times.get(study.name, {})
        cache.save_result(_path(study.name, manifest, ctx.cache_dir), manifest, result, units=units[study.name])
        results[study.name] = result
    return {s.name: results[s.name] for s in chosen}, {s.name: units[s.name] for s in chosen}


# ---------------------------------------------------------------- summary, table, figures

def present(results: Mapping, chosen=None) -> list[Study]:
    """The studies that have a result.

    Parameters
    ----------
    results : Mapping
        ``{study name: result}``.
    chosen : iterable of Study or None
        The studies to look for (None: every registered one).

    Returns
    -------
    list of Study
        Those of ``chosen`` with a result in ``results``, in their order.
    """
    chosen = [get_study(n) for n in study_names()] if chosen is None else list(chosen)
    return [s for s in chosen if s.name in results]


def summarize(results: Mapping, chosen=None) -> dict:
    """The headline figures of every study that has a result.

    Parameters
    ----------
    results : Mapping
        ``{study name: result}`` and ``"_meta"`` (the run's level, seed and sizes).
    chosen : iterable of Study or None
        The studies (None: every registered one).

    Returns
    -------
    dict
        Every present study's ``Study.summary(results)``, merged.
    """
    out: dict = {}
    for study in present(results, chosen):
        if study.summary is not None:
            out.update(study.summary(results))
    return out


def table_rows(summary: Mapping, chosen=None) -> list[tuple[str, str, str]]:
    """The rows of the table "paper vs snakelab".

    Parameters
    ----------
    summary : Mapping
        The merged summary (``summarize``) the rows read.
    chosen : iterable of Study or None
        The studies (None: every registered one, in registration order).

    Returns
    -------
    list of tuple of str
        Every study's ``Study.rows(summary)``, one ``(quantity, paper, snakelab)`` each.
    """
    rows: list = []
    for study in [get_study(n) for n in study_names()] if chosen is None else chosen:
        if study.rows is not None:
            rows += list(study.rows(summary))
    return rows
