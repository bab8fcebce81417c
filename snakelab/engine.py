"""Run a study's independent units through joblib, on local processes or a dask cluster, each one cached.

One job: the scale-out of ``snakelab.experiments``. A study is split into *units*:
independent, deterministic calls of a module-level function (a permutation x a
training size, a PCA level x a permutation, a kernel x a permutation, one stability
example, ...). ``Engine.run(units)`` runs them through ``joblib.Parallel``, so the
same code runs

* in this process (``n_jobs=1``),
* on local worker processes (``n_jobs=N``, joblib's loky backend), or
* on a dask.distributed cluster: inside ``parallel_backend(scheduler="tcp://host:8786")``
  joblib's dask backend sends the units to the cluster's workers (``python -m snakelab
  reproduce --scheduler ADDRESS``).

Results do not depend on the number of workers or on the order they finish in: a unit
gets everything it depends on (seed, permutation index, ...) as its arguments, runs
with one BLAS thread, its result is canonical JSON, and results come back in the order
of the units. Each unit's result is cached as ``<cache>/units/<label>-<key>.json``
under a key of its function, its arguments and the code that computes it
(``code_fingerprint``: the function's source, the same-module functions it calls and
every snakelab module it uses), so a warm rerun loads every unit and an edited study
recomputes only its own units. Identical units of different studies (the paper
estimator on the same split in four studies) are computed once.

Large inputs travel as references, never as arrays: a ``cache.CacheRef`` (one array of
a cache file, by the file's manifest key), a ``dataset.DatasetRef`` or, for arrays that
live only in memory (a notebook's), an ``ArrayRef``. A unit loads them where it runs
(``load(ref)``); a worker keeps the last few files it read, so with the cache folder on
a path that every machine of the cluster sees, the workers read the data sets and
descriptors from the cache by key.

The unit API (what a new study writes)
--------------------------------------
A unit function is module-level (workers import it by name), takes keyword arguments
(JSON values and references) and returns a JSON dict; timings in its result are named
``*_s`` or ``*_ms_per_sample`` (``without_timings`` drops them when results are
compared). A study is a *plan*: a generator that yields lists of units, receives their
results (in unit order) and finally returns the study's result, so a study whose second
step depends on the first (the PCA follow-up) still runs its steps on the engine, and
``Engine.run_plans`` runs the pending units of all studies together, longest first::

    from snakelab import engine

    def shift_unit(*, H, E, shift, seed):              # module level: picklable by name
        H, E = engine.load(H), engine.load(E)          # loaded where the unit runs
        rng = np.random.default_rng([seed, shift])     # seeded by the unit's own arguments
        ...
        return {"median_error_deg": err, "fit_s": t}   # JSON values; timings end in _s

    def shift_plan(H, E, shifts, seed):                # a study: yield units, get results
        units = [engine.Unit(shift_unit, {"H": H, "E": E, "shift": s, "seed": seed},
                             label="shift") for s in shifts]
        results = yield units
        return {"shifts": list(shifts), "errors": [r["median_error_deg"] for r in results]}

    eng = engine.Engine(cache_dir=ctx.cache_dir, n_jobs=ctx.n_jobs)      # or ctx.engine
    result = eng.run_plan(shift_plan(engine.ref(H), engine.ref(E), (0, 1, 2), seed=0))

Examples
--------
>>> def square(*, x):
...     return {"y": x * x}
>>> Engine().run([Unit(square, {"x": 3}), Unit(square, {"x": 4})])
[{'y': 9}, {'y': 16}]
>>> def plan():
...     first = yield [Unit(square, {"x": 2})]
...     second = yield [Unit(square, {"x": first[0]["y"]})]
...     return second[0]["y"]
>>> Engine().run_plan(plan())
16
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import inspect
import json
import re
import resource
import sys
import threading
import time
import types
import warnings
from collections.abc import Callable, Generator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed, parallel_config

from . import cache
from ._files import json_default

__all__ = ["CONNECT_TIMEOUT_S", "TIMING_KEYS", "ArrayRef", "Engine", "PeakMemory", "Unit",
           "check_scheduler", "code_fingerprint", "connect", "load", "parallel_backend", "ref", "without_timings"]

CONNECT_TIMEOUT_S = 10.0
"""Seconds ``connect`` waits for a dask scheduler before it gives up."""

TIMING_KEYS = ("seconds", "timings", "timing", "peak_rss_mb", "units", "filter_overhead_fraction", "peak_mib")
"""Result keys that hold timings or memory (besides names ending in ``_s`` or
``_ms_per_sample``): ``without_timings`` drops them (``timing`` and
``filter_overhead_fraction``: the tracking study's cost of a filter step, measured;
``peak_mib``: the beyond section's traced peak memory of a fit)."""

_TIMING_SUFFIXES = ("_s", "_ms_per_sample")
_PACKAGE = __name__.split(".")[0]


# ---------------------------------------------------------------- references

@dataclass(frozen=True, eq=False)
class ArrayRef:
    """An in-memory array given to units, keyed by its digest (for data that is in no cache file).

    Parameters
    ----------
    array : numpy.ndarray
        The array (sent to each worker with the unit: use ``cache.CacheRef`` for large
        data that sits in the cache).
    key : str
        ``cache.array_digest`` of the array (first 16 hex digits).

    Examples
    --------
    >>> r = ArrayRef.of(np.arange(3.0))
    >>> r.load().tolist(), len(r.manifest()["array"])
    ([0.0, 1.0, 2.0], 16)
    """

    array: np.ndarray
    key: str

    @classmethod
    def of(cls, array) -> ArrayRef:
        """The reference to ``array`` (converted with ``numpy.asarray``).

        Parameters
        ----------
        array : array_like
            Numbers (no Python objects).

        Returns
        -------
        ArrayRef
            The reference.

        Raises
        ------
        TypeError
            An array of Python objects.
        """
        arr = np.asarray(array)
        if arr.dtype.hasobject:
            raise TypeError("units take numeric arrays; got an array of Python objects")
        return cls(arr, cache.array_digest(arr)[:16])

    def load(self) -> np.ndarray:
        """The array itself.

        Returns
        -------
        numpy.ndarray
            ``array``.
        """
        return self.array

    def manifest(self) -> dict:
        """What identifies the array in a unit's key: its digest.

        Returns
        -------
        dict
            ``{"array": key}``.
        """
        return {"array": self.key}


def _is_ref(obj) -> bool:
    return callable(getattr(obj, "load", None)) and callable(getattr(obj, "manifest", None))


def ref(obj):
    """A reference for a unit's argument: ``obj`` itself if it is one, else an ``ArrayRef``.

    Parameters
    ----------
    obj : cache.CacheRef, dataset.DatasetRef, ArrayRef or array_like
        Data for units.

    Returns
    -------
    object
        A reference with ``load()`` and ``manifest()``.

    Examples
    --------
    >>> r = ref([1.0, 2.0])
    >>> ref(r) is r, type(r).__name__
    (True, 'ArrayRef')
    """
    return obj if _is_ref(obj) else ArrayRef.of(obj)


def load(obj):
    """What a reference names (loaded where the unit runs); anything else as it is.

    Parameters
    ----------
    obj : reference or object
        A unit's argument.

    Returns
    -------
    object
        ``obj.load()`` for a reference, else ``obj``.

    Examples
    --------
    >>> load(ref([1.0])).tolist(), load(5)
    ([1.0], 5)
    """
    return obj.load() if _is_ref(obj) else obj


# ---------------------------------------------------------------- code fingerprints

def _is_ours(module_name) -> bool:
    return isinstance(module_name, str) and (module_name == _PACKAGE or module_name.startswith(_PACKAGE + "."))


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:12]


def _const_repr(value):
    """A repr of a plain constant that is the same in every process, or None."""
    if value is None or isinstance(value, (bool, int, float, str, bytes)):
        return repr(value)
    if isinstance(value, (tuple, list)):
        parts = [_const_repr(v) for v in value]
        return None if None in parts else f"{type(value).__name__}({', '.join(parts)})"
    if isinstance(value, (dict, types.MappingProxyType)):
        parts = [(_const_repr(k), _const_repr(v)) for k, v in value.items()]
        if any(p is None for kv in parts for p in kv):
            return None
        return "{" + ", ".join(f"{k}: {v}" for k, v in sorted(parts)) + "}"
    if isinstance(value, (set, frozenset)):
        parts = [_const_repr(v) for v in value]
        return None if None in parts else "{" + ", ".join(sorted(parts)) + "}"
    return None


def _code_objects(code: types.CodeType):
    yield code
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _code_objects(const)


def _bytecode(code: types.CodeType) -> bytes:
    """A function's bytecode without file names and line numbers (for code without a source file)."""
    parts = []
    for c in _code_objects(code):
        consts = [_const_repr(k) or type(k).__name__ for k in c.co_consts]
        parts.append(c.co_code + repr((c.co_names, c.co_varnames, consts)).encode())
    return b"".join(parts)


def _visit_module(name: str, out: dict) -> None:
    if not _is_ours(name) or name in out:
        return
    module = sys.modules.get(name)
    file = getattr(module, "__file__", None)
    if module is None or file is None:
        return
    out[name] = _sha(Path(file).read_bytes())
    for value in list(vars(module).values()):
        if isinstance(value, types.ModuleType):
            _visit_module(value.__name__, out)
        elif isinstance(value, (type, types.FunctionType)):
            _visit_module(getattr(value, "__module__", None), out)


def _function_name(fn: types.FunctionType) -> str:
    """``module:qualname``; a lambda's name also carries a digest of its bytecode (lambdas share a qualname)."""
    name = f"{fn.__module__}:{fn.__qualname__}"
    return f"{name}#{_sha(_bytecode(fn.__code__))[:6]}" if "<lambda>" in fn.__qualname__ else name


def _visit_function(fn: types.FunctionType, out: dict) -> None:
    name = _function_name(fn)
    if name in out:
        return
    try:
        text = inspect.getsource(fn).encode()
    except (OSError, TypeError):
        text = _bytecode(fn.__code__)
    out[name] = _sha(text)
    names = {n for c in _code_objects(fn.__code__) for n in c.co_names if not n.startswith("__")}
    referenced = sorted(names & set(fn.__globals__))
    named = [(n, fn.__globals__[n]) for n in referenced]
    named += [(f"<closure {i}>", c.cell_contents) for i, c in enumerate(fn.__closure__ or ()) if _cell_filled(c)]
    for var, value in named:
        value = inspect.unwrap(value) if callable(value) and hasattr(value, "__wrapped__") else value
        if isinstance(value, types.FunctionType):
            if _is_ours(value.__module__) or value.__module__ == fn.__module__:
                _visit_function(value, out)  # snakelab's own and the same module's functions
        elif isinstance(value, (types.ModuleType, partial, type)):
            _visit(value, out)
        else:
            text = _const_repr(value)
            if text is not None:  # a plain module-level constant the function reads
                out.setdefault(f"{fn.__module__}:{var}", _sha(text.encode()))


def _cell_filled(cell) -> bool:
    try:
        cell.cell_contents  # noqa: B018 -- an empty cell raises ValueError
    except ValueError:
        return False
    return True


def _visit(obj, out: dict) -> None:
    if isinstance(obj, types.ModuleType):
        _visit_module(obj.__name__, out)
    elif isinstance(obj, partial):
        _visit(obj.func, out)
    elif isinstance(obj, types.FunctionType):
        _visit_function(obj, out)
    elif isinstance(obj, type):
        _visit_module(obj.__module__, out)
    elif isinstance(obj, str):
        name = obj if _is_ours(obj) else f"{_PACKAGE}.{obj}"
        importlib.import_module(name)
        _visit_module(name, out)
    else:
        raise TypeError(f"code_fingerprint takes functions, classes, modules or module names, got "
                        f"{type(obj).__name__}")


def code_fingerprint(*objects) -> dict:
    """Digests of the snakelab code that objects depend on: what a cached result is keyed by.

    A function contributes its own source (bytecode if it has no source file), the
    same-module and other snakelab functions it names (recursively), the plain
    constants it reads, and the whole source of every snakelab module or class it uses
    (with the modules those import). A function wrapped by a decorator that keeps
    ``__wrapped__`` (``functools.lru_cache``) counts as the function it wraps; lambdas
    are told apart by their bytecode. A module name (``"estimation"`` or
    ``"snakelab.estimation"``), a module or a class contributes its module that way.
    Computed once per process for the same objects (the source does not change while
    it runs).

    Parameters
    ----------
    *objects : function, module, class or str
        What the result is computed by.

    Returns
    -------
    dict
        ``{"module:function" or "module": 12-hex digest}``, sorted by name.

    Examples
    --------
    >>> from snakelab.experiments import common
    >>> fp = code_fingerprint(common.split_indices)
    >>> "snakelab.experiments.common:split_indices" in fp, "snakelab.estimation" in fp
    (True, False)
    >>> "snakelab.estimation" in code_fingerprint("estimation")
    True
    """
    return dict(_fingerprint(*objects))


# ---------------------------------------------------------------- units

def _manifest_params(value):
    """A unit's arguments with every reference replaced by its manifest (JSON values only)."""
    if _is_ref(value):
        return value.manifest()
    if isinstance(value, Mapping):
        return {str(k): _manifest_params(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_manifest_params(v) for v in value]
    return value


@dataclass(frozen=True, eq=False)
class Unit:
    """One independent, deterministic piece of a study: ``fn(**params)`` -> JSON dict.

    Parameters
    ----------
    fn : callable
        A module-level function (workers import it by name) whose result depends only
        on its arguments and the code.
    params : Mapping
        Its keyword arguments: JSON values and references (``ref``, ``cache.CacheRef``,
        ``dataset.DatasetRef``), which enter the key by their manifests.
    label : str or None
        Short name of the kind of unit, the cache file's prefix (default ``fn``'s name).
    cost : float
        Relative cost; the engine starts the most expensive pending units first.
    code : tuple
        Further code the result depends on besides ``fn`` (modules, module names,
        classes, functions; e.g. the estimator class a unit builds from its name).

    Examples
    --------
    >>> def add(*, a, b):
    ...     return {"sum": a + b}
    >>> u = Unit(add, {"a": 1, "b": 2}, label="add")
    >>> u.key() == Unit(add, {"b": 2, "a": 1}).key(), u()
    (True, {'sum': 3})
    """

    fn: Callable
    params: Mapping = field(default_factory=dict)
    label: str | None = None
    cost: float = 1.0
    code: tuple = ()

    def __post_init__(self):
        if not callable(self.fn):
            raise TypeError(f"Unit fn must be a function, got {type(self.fn).__name__}")
        if not isinstance(self.params, Mapping):
            raise TypeError(f"Unit params must be a dict of keyword arguments, got {type(self.params).__name__}")
        if isinstance(self.cost, bool) or not isinstance(self.cost, (int, float)) or not np.isfinite(self.cost):
            raise ValueError(f"Unit cost must be a finite number, got {self.cost!r}")

    @property
    def name(self) -> str:
        """The label, safe for a file name.

        Returns
        -------
        str
            ``label`` or the function's name, other characters than letters, digits,
            ``-`` and ``_`` replaced by ``_``.
        """
        raw = self.label or getattr(self.fn, "__name__", "unit")
        return re.sub(r"[^A-Za-z0-9_-]", "_", raw)[:60]

    def manifest(self) -> dict:
        """What the unit's result depends on: the function, the arguments and the code.

        Returns
        -------
        dict
            Canonical JSON: ``unit`` (module and name of ``fn``), ``params`` (references
            as their manifests), ``code`` (``code_fingerprint`` of ``fn`` and ``code``)
            and ``libraries`` (the versions of numpy, SciPy, scikit-learn, OpenCV,
            scikit-image and pymunk).

        Raises
        ------
        TypeError
            An argument that is neither JSON nor a reference.
        """
        try:
            cached = self.__dict__["_manifest"]
        except KeyError:
            fn_name = f"{getattr(self.fn, '__module__', '?')}.{getattr(self.fn, '__qualname__', repr(self.fn))}"
            try:
                params = cache.canonical_manifest(_manifest_params(self.params))
            except (TypeError, ValueError) as exc:
                raise TypeError(f"unit {fn_name}: arguments must be JSON values or references "
                                f"(engine.ref, cache.CacheRef): {exc}") from exc
            cached = {"unit": fn_name, "params": params, "code": _fingerprint(self.fn, *self.code),
                      "libraries": _library_versions()}
            object.__setattr__(self, "_manifest", cached)
        return cached

    def key(self) -> str:
        """The cache key: ``cache.manifest_key`` of ``manifest()``.

        Returns
        -------
        str
            16 hex digits.
        """
        return cache.manifest_key(self.manifest())

    def __call__(self) -> dict:
        """Run the unit here (no cache, no worker).

        Returns
        -------
        dict
            ``fn(**params)``.
        """
        return self.fn(**self.params)


_LIBRARIES = ("numpy", "scipy", "scikit-learn", "opencv-python-headless", "scikit-image", "pymunk")
"""The libraries whose versions enter every unit's key (a pin bump recomputes the units)."""


@functools.lru_cache(maxsize=1)
def _library_versions() -> dict:
    from importlib import metadata

    out = {}
    for name in _LIBRARIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


@functools.cache
def _fingerprint(*objects) -> dict:
    """``code_fingerprint`` memoised per process (the source does not change while it runs)."""
    out: dict = {}
    for obj in objects:
        _visit(obj, out)
    return dict(sorted(out.items()))


def _peak_rss_mb() -> float:
    """This process's peak resident memory [MB] (``getrusage``)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 2**10


def _execute(index: int, fn, params: dict):
    """Run one unit in a worker: one BLAS thread, canonical JSON out, seconds and peak memory."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        t0 = time.perf_counter()
        out = fn(**params)
        seconds = time.perf_counter() - t0
    if not isinstance(out, Mapping):
        raise TypeError(f"unit {getattr(fn, '__qualname__', fn)} must return a dict, got {type(out).__name__}")
    return index, json.loads(json.dumps(out, default=json_default)), seconds, _peak_rss_mb()


# ---------------------------------------------------------------- the engine

class Engine:
    """Runs units (and plans of units) through ``joblib.Parallel``, each result cached by its key.

    Parameters
    ----------
    cache_dir : str, os.PathLike or None
        Folder whose ``units/`` subfolder caches every unit's result (on a shared path
        when the workers are on other machines); None caches in this engine's memory
        only.
    n_jobs : int
        joblib workers (1: in this process; -1: every core, or every core of the
        cluster under ``parallel_backend(scheduler)``, where joblib's dask backend
        ignores the number).
    progress : bool
        A ``tqdm.auto`` bar over the units of each run.

    Attributes
    ----------
    records : list of dict
        One per unit asked for: ``study``, ``label``, ``key``, ``seconds`` (compute time,
        also of a cached unit), ``computed`` (in this engine's run), ``shared`` (another
        request for the same key came first: computed once, counted there).
    worker_peak_rss_mb : float
        The largest peak resident memory a worker reported after a unit [MB].

    Examples
    --------
    >>> def cube(*, x):
    ...     return {"y": x ** 3}
    >>> eng = Engine()
    >>> eng.run([Unit(cube, {"x": 2}), Unit(cube, {"x": 2})], studies=["a", "b"])
    [{'y': 8}, {'y': 8}]
    >>> [(r["study"], r["computed"], r["shared"]) for r in eng.records]
    [('a', True, False), ('b', False, True)]
    """

    def __init__(self, cache_dir=None, n_jobs: int = 1, progress: bool = False):
        self.cache_dir = None if cache_dir is None else cache.resolve_cache_dir(cache_dir)
        self.n_jobs = _check_n_jobs(n_jobs)
        self.progress = bool(progress)
        self.records: list[dict] = []
        self.worker_peak_rss_mb = 0.0
        self._memo: dict = {}

    def _path(self, unit: Unit, key: str) -> Path | None:
        return None if self.cache_dir is None else self.cache_dir / "units" / f"{unit.name}-{key}.json"

    def _lookup(self, unit: Unit, key: str):
        """``(result, seconds)`` of a unit from this engine's memory or the cache, or None."""
        if key in self._memo:
            return self._memo[key]
        path = self._path(unit, key)
        if path is None:
            return None
        found = cache.load_result(path, unit.manifest(), what="unit", with_meta=True)
        if found is None:
            return None
        result, stored = found
        self._memo[key] = (result, float(stored.get("seconds", 0.0)))
        return self._memo[key]

    def run(self, units, studies=None, desc: str = "units") -> list[dict]:
        """Run (or load) units; their results in the order of ``units``.

        Identical units (equal keys) run once. The pending ones run longest first
        (``Unit.cost``) on joblib's active backend; each result is written to the cache
        as soon as it arrives, so an interrupted run keeps what finished.

        Parameters
        ----------
        units : iterable of Unit
            The units.
        studies : sequence of str or None
            The study each unit belongs to (for ``records``); default ``"units"``.
        desc : str
            The progress bar's label.

        Returns
        -------
        list of dict
            One result per unit (JSON values as read back from JSON).

        Raises
        ------
        TypeError
            Something that is not a ``Unit``, or a unit with arguments that are not JSON.
        """
        units = list(units)
        for u in units:
            if not isinstance(u, Unit):
                raise TypeError(f"units must be engine.Unit objects, got {type(u).__name__}")
        studies = ["units"] * len(units) if studies is None else list(studies)
        if len(studies) != len(units):
            raise ValueError(f"studies must name one study per unit ({len(units)}), got {len(studies)}")
        keys = [u.key() for u in units]
        first: dict = {}
        for i, k in enumerate(keys):
            first.setdefault(k, i)
        done: dict = {}
        todo = []
        for k, i in first.items():
            found = self._lookup(units[i], k)
            if found is None:
                todo.append(i)
            else:
                done[k] = found
        todo.sort(key=lambda i: -units[i].cost)  # longest first: the shortest tail
        computed = set()
        if todo:
            computed = self._compute(units, keys, todo, desc)
            done.update({keys[i]: self._memo[keys[i]] for i in todo})
        for i, (u, k) in enumerate(zip(units, keys, strict=True)):
            self.records.append({"study": studies[i], "label": u.name, "key": k, "seconds": done[k][1],
                                 "computed": i in computed, "shared": first[k] != i})
        return [done[k][0] for k in keys]

    def _compute(self, units, keys, todo, desc) -> set:
        from tqdm.auto import tqdm

        tasks = (delayed(_execute)(i, units[i].fn, dict(units[i].params)) for i in todo)
        parallel = Parallel(n_jobs=self.n_jobs, batch_size=1, return_as="generator_unordered")
        computed = set()
        with tqdm(total=len(todo), desc=desc, disable=not self.progress, leave=False, unit="unit") as bar, \
                warnings.catch_warnings():
            # loky replaces a worker whose memory stays high after a large RBF fit; the unit it
            # ran is finished and its result kept, so its notice is no news to the user
            warnings.filterwarnings("ignore", message="A worker stopped while some jobs were given",
                                    category=UserWarning)
            for i, result, seconds, rss in parallel(tasks):
                self._memo[keys[i]] = (result, seconds)
                self.worker_peak_rss_mb = max(self.worker_peak_rss_mb, rss)
                path = self._path(units[i], keys[i])
                if path is not None:
                    cache.save_result(path, units[i].manifest(), result, seconds=seconds)
                computed.add(i)
                bar.update()
        return computed

    def run_plan(self, plan: Generator, name: str = "study"):
        """Drive one plan (a generator of unit lists) to its result.

        Parameters
        ----------
        plan : generator
            Yields lists of ``Unit``, receives their results, returns the study's result.
        name : str
            The study's name in ``records``.

        Returns
        -------
        object
            What the plan returns.
        """
        return self.run_plans({name: plan})[name]

    def run_plans(self, plans: Mapping[str, Generator], desc: str = "units") -> dict:
        """Drive several plans together: each round runs the pending units of every plan at once.

        Parameters
        ----------
        plans : Mapping of str to generator
            ``{study name: plan}``; a plan yields lists of ``Unit``, is sent their results
            (a list in the same order) and returns its result.
        desc : str
            The progress bars' label.

        Returns
        -------
        dict
            ``{study name: the plan's result}``, in the order of ``plans``.

        Raises
        ------
        TypeError
            A plan that is not a generator, or that yields something else than units.
        """
        results: dict = {}
        pending: dict = {}
        for name, plan in plans.items():
            if not isinstance(plan, Generator):
                raise TypeError(f"plan {name!r} must be a generator that yields lists of units, "
                                f"got {type(plan).__name__}")
            _advance(plan, name, None, pending, results)
        while pending:
            names = [n for n, us in pending.items() for _ in us]
            flat = self.run([u for us in pending.values() for u in us], studies=names, desc=desc)
            step, pending, at = pending, {}, 0
            for name, us in step.items():
                _advance(plans[name], name, flat[at:at + len(us)], pending, results)
                at += len(us)
        return {name: results[name] for name in plans}

    def study_times(self) -> dict:
        """Per study: units asked for, computed, shared with an earlier study, and their seconds.

        Returns
        -------
        dict
            ``{study: {"units", "computed", "shared", "unit_s", "longest_unit_s"}}``:
            ``unit_s`` sums the compute time of the study's units (shared ones count in
            the study that asked first; cached ones with the time they took when computed).
        """
        out: dict = {}
        for r in self.records:
            s = out.setdefault(r["study"], {"units": 0, "computed": 0, "shared": 0, "unit_s": 0.0,
                                            "longest_unit_s": 0.0})
            s["units"] += 1
            s["computed"] += int(r["computed"])
            s["shared"] += int(r["shared"])
            if not r["shared"]:
                s["unit_s"] += r["seconds"]
                s["longest_unit_s"] = max(s["longest_unit_s"], r["seconds"])
        return out


def _advance(plan, name, sent, pending: dict, results: dict) -> None:
    try:
        batch = plan.send(sent) if sent is not None else next(plan)
    except StopIteration as stop:
        results[name] = stop.value
        return
    batch = list(batch)
    if not batch or not all(isinstance(u, Unit) for u in batch):
        raise TypeError(f"plan {name!r} must yield non-empty lists of engine.Unit")
    pending[name] = batch


def _check_n_jobs(n_jobs) -> int:
    lo, hi = cache.LIMITS["n_jobs"]
    if not (n_jobs == -1 or (isinstance(n_jobs, int) and not isinstance(n_jobs, bool) and lo <= n_jobs <= hi)):
        raise ValueError(f"n_jobs must be an integer in [{lo}, {hi}] (or -1 for all cores), got {n_jobs!r}")
    return int(n_jobs)


# ---------------------------------------------------------------- backends

_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ucx|ws|wss)://)?[^\s/:]+(?::\d{1,5})?(?:/\S*)?$")
_ACCEPTED = ("scheduler must be a dask scheduler address like tcp://host:8786 (also tls://, ucx://, ws://, "
             "wss:// or host:8786); an in-process scheduler (inproc://) is passed as its cluster object "
             "(distributed.LocalCluster(processes=False)), not as an address")


def check_scheduler(scheduler):
    """A scheduler argument, checked before anything connects or runs.

    Parameters
    ----------
    scheduler : str, distributed cluster or None
        An address (``tcp://host:8786``, ``host:8786``; also ``tls://``, ``ucx://``,
        ``ws://``, ``wss://``), a cluster object with a ``scheduler_address``
        (``distributed.LocalCluster``; the only way to an in-process scheduler, whose
        ``inproc://`` address means nothing outside its process), or None (local processes).

    Returns
    -------
    str, cluster or None
        The address stripped of blanks, the cluster, or None.

    Raises
    ------
    ValueError
        A string that is not a scheduler address.
    TypeError
        Neither an address nor a cluster.

    Examples
    --------
    >>> check_scheduler(" tcp://10.0.0.5:8786 ")
    'tcp://10.0.0.5:8786'
    >>> check_scheduler("not an address")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: scheduler must be a dask scheduler address like tcp://host:8786 ... got 'not an address'
    """
    if scheduler is None or hasattr(scheduler, "scheduler_address"):
        return scheduler
    if not isinstance(scheduler, str):
        raise TypeError(f"scheduler must be an address or a dask cluster, got {type(scheduler).__name__}")
    if not _ADDRESS.match(scheduler.strip()):
        raise ValueError(f"{_ACCEPTED}, got {scheduler!r}")
    return scheduler.strip()


def connect(scheduler, timeout: float | None = None):
    """A ``distributed.Client`` of the dask scheduler at ``scheduler``.

    Parameters
    ----------
    scheduler : str or distributed cluster
        An address (``tcp://host:8786``, ``host:8786``) or a cluster object such as
        ``distributed.LocalCluster``.
    timeout : float or None
        Seconds to wait for the scheduler (default ``CONNECT_TIMEOUT_S``).

    Returns
    -------
    distributed.Client
        Connected; the caller closes it.

    Raises
    ------
    ValueError
        Something that is not a scheduler address.
    OSError
        No scheduler answered at the address in time.

    Examples
    --------
    >>> connect("not an address")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: scheduler must be a dask scheduler address like tcp://host:8786 ... got 'not an address'
    """
    scheduler = check_scheduler(scheduler)
    if scheduler is None:
        raise TypeError("scheduler must be an address or a dask cluster, got None")
    from distributed import Client

    wait = CONNECT_TIMEOUT_S if timeout is None else float(timeout)
    try:
        return Client(scheduler, timeout=f"{wait}s", set_as_default=True)
    except OSError as exc:
        raise OSError(f"no dask scheduler answered at {scheduler!r} within {wait:.0f} s ({exc})") from None
    except (ValueError, TypeError) as exc:  # an address dask cannot parse: say which ones it can
        raise ValueError(f"{_ACCEPTED}, got {scheduler!r} ({exc})") from None


@contextmanager
def parallel_backend(scheduler=None, n_jobs: int = 2):
    """joblib's backend for every unit and data chunk inside: a dask cluster, or local processes.

    Parameters
    ----------
    scheduler : str, distributed cluster or None
        None: joblib's default (loky) processes, ``n_jobs`` of them. Else the dask
        scheduler to connect to (``connect``); inside, ``joblib.parallel_config(backend=
        "dask")`` sends every ``joblib.Parallel`` call to the cluster's workers, and the
        client is closed on the way out (also on Ctrl-C).
    n_jobs : int
        Local workers (in ``cache.LIMITS["n_jobs"]`` or -1); ignored with a scheduler.

    Yields
    ------
    int
        The ``n_jobs`` to pass on: ``n_jobs`` locally, -1 on a cluster (all its cores).

    Raises
    ------
    ValueError, TypeError, OSError
        A bad ``n_jobs`` or scheduler, or no scheduler at the address.

    Examples
    --------
    >>> with parallel_backend(None, n_jobs=2) as jobs:
    ...     jobs
    2
    """
    if scheduler is None:
        yield _check_n_jobs(n_jobs)
        return
    client = connect(scheduler)
    try:
        with parallel_config(backend="dask"):
            yield -1
    finally:
        try:
            client.close(timeout=5)
        except Exception:  # noqa: BLE001 -- the run's own outcome matters more than a slow close
            pass


# ---------------------------------------------------------------- memory

def _vm_hwm_mb(pid: int) -> float | None:
    """A process's peak resident memory [MB] from /proc (Linux), or None."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


class PeakMemory:
    """Peak resident memory of this process, of its child processes and of the units' workers.

    A context manager: while it is open a thread samples the memory of this process and
    of every descendant (``psutil``) every ``interval`` seconds; a child's own peak
    (``VmHWM`` on Linux) is read at each sample, so a short peak between samples is
    still seen. Workers elsewhere (a cluster's) report their peak with each unit
    (``Engine.worker_peak_rss_mb``, passed to ``report``).

    Parameters
    ----------
    interval : float
        Seconds between samples.

    Examples
    --------
    >>> with PeakMemory() as mem:
    ...     block = np.ones(10_000_000)
    >>> mem.report()["main_mb"] > 70
    True
    """

    def __init__(self, interval: float = 0.25):
        self.interval = float(interval)
        self._stop = threading.Event()
        self._thread = None
        self._children: dict = {}
        self._tree = 0.0

    def _sample(self) -> None:
        import psutil

        me = psutil.Process()
        try:
            total = me.memory_info().rss / 2**20
            for child in me.children(recursive=True):
                try:
                    rss = child.memory_info().rss / 2**20
                except psutil.Error:
                    continue
                total += rss
                peak = _vm_hwm_mb(child.pid) or rss
                self._children[child.pid] = max(self._children.get(child.pid, 0.0), peak)
        except psutil.Error:
            return
        self._tree = max(self._tree, total)

    def _loop(self) -> None:
        while not self._stop.wait(self.interval):
            self._sample()

    def __enter__(self) -> PeakMemory:
        self._sample()
        self._thread = threading.Thread(target=self._loop, name="snakelab-peak-memory", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._sample()
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2 * self.interval + 1.0)

    def report(self, worker_peak_mb: float = 0.0) -> dict:
        """The peaks seen so far [MB].

        Parameters
        ----------
        worker_peak_mb : float
            The largest peak the units' workers reported (``Engine.worker_peak_rss_mb``).

        Returns
        -------
        dict
            ``main_mb`` (this process), ``largest_worker_mb`` (the largest child process,
            or unit worker elsewhere), ``all_processes_mb`` (this process and its
            children together, sampled).
        """
        waited = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        waited = waited / 2**20 if sys.platform == "darwin" else waited / 2**10
        main = _peak_rss_mb()
        child = max([waited, float(worker_peak_mb), *self._children.values()])
        return {"main_mb": round(main, 1), "largest_worker_mb": round(child, 1),
                "all_processes_mb": round(max(self._tree, main), 1)}


# ---------------------------------------------------------------- comparing results

def without_timings(obj):
    """A copy of a result without its timings and memory figures (for comparing runs).

    Drops every dict key ending in ``_s`` or ``_ms_per_sample`` and the keys in
    ``TIMING_KEYS``, at any depth.

    Parameters
    ----------
    obj : object
        JSON values.

    Returns
    -------
    object
        The same values less the timings.

    Examples
    --------
    >>> without_timings({"median_error_deg": 2.5, "fit_s": [0.1], "rbf": {"predict_ms_per_sample": 3}})
    {'median_error_deg': 2.5, 'rbf': {}}
    """
    if isinstance(obj, Mapping):
        return {k: without_timings(v) for k, v in obj.items()
                if not (isinstance(k, str) and (k.endswith(_TIMING_SUFFIXES) or k in TIMING_KEYS))}
    if isinstance(obj, (list, tuple)):
        return [without_timings(v) for v in obj]
    return obj
