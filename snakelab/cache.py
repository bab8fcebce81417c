"""On-disk cache shared by every stage: ``.npz`` arrays keyed by a JSON manifest, checked on load.

Rules:

* A cache file is an ``.npz`` (read with ``allow_pickle=False``) holding the arrays and,
  under ``__manifest__``, the JSON manifest of every parameter that made them, and under
  ``__digests__`` the SHA-256 of every array (dtype, shape and bytes); a readable copy of
  the manifest sits beside it as ``<name>.json``.
* Reading checks everything: the zip members' CRCs, the manifest, and every array
  against its digest, so an array edited (or damaged) behind an intact manifest is found.
  A file that fails any check raises ``CacheCorruptError``.
* Writes are atomic: a temporary file in the same folder, then ``os.replace``.
* ``load_or_build(path, manifest, build_fn)`` returns the cached arrays if the stored
  manifest equals ``manifest``, and otherwise calls ``build_fn()`` and writes its
  result. A file that fails a check is reported (``CacheCorruptWarning`` naming the
  file) and rebuilt.
* ``build_chunked(path, manifest, n_items, compute_chunk, ...)`` computes per-item
  arrays in chunks over ``n_jobs`` joblib workers with a ``tqdm.auto`` bar; each
  finished chunk is written at once (atomically) under ``<path>.chunks/``, so an
  interrupted build resumes where it stopped. ``load_or_build`` removes the chunk
  folder once the final file is written.
* ``CacheRef(path, key, name)`` names one array of a cache file by the file's manifest
  key: what a worker process (local or on a cluster, with the cache on a shared path)
  receives instead of the array, and loads with ``ref.load()`` (checked, memoised per
  process, a few files at most).
* ``save_result`` / ``load_result``: a JSON result (a study's, a unit's) with its
  manifest and the SHA-256 of the result, checked on load like the arrays.

One format of stored data: the manifests' canonical JSON, the digests
(``members_digest``) and the atomic writes are the helpers ``snakelab.persistence`` checks
its ``.skops`` archives with. Bulk arrays stay in ``.npz`` files rather than in
``.skops`` archives: every worker process loads them, and skops' import alone costs a
process seconds, its load several times numpy's.

The default cache folder is ``data/cache`` of the repository checkout the package runs
from (found from this package's location, not the working directory); an installed
package (a wheel, no checkout around it) uses ``$XDG_CACHE_HOME/snakelab`` (default
``~/.cache/snakelab``). The environment variable ``SNAKELAB_CACHE`` or an explicit
``cache_dir`` argument overrides both.
"""

from __future__ import annotations

import functools
import json
import logging
import os
import shutil
import warnings
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np
from joblib import Parallel, delayed
from tqdm.auto import tqdm

from ._checks import check_int_range
from ._files import atomic_write, atomic_write_text, canonical_json, check_folder, json_default, members_digest

__all__ = [
    "DIGEST_KEY",
    "ENV_VAR",
    "LIMITS",
    "MANIFEST_KEY",
    "CacheCorruptError",
    "CacheCorruptWarning",
    "CacheRef",
    "array_digest",
    "build_chunked",
    "canonical_manifest",
    "chunk_dir",
    "default_cache_dir",
    "load_arrays",
    "load_or_build",
    "load_result",
    "manifest_key",
    "read_manifest",
    "resolve_cache_dir",
    "result_digest",
    "save_arrays",
    "save_result",
]

log = logging.getLogger(__name__)

MANIFEST_KEY = "__manifest__"
"""Name of the ``.npz`` member holding the JSON manifest."""

DIGEST_KEY = "__digests__"
"""Name of the ``.npz`` member holding the JSON ``{array name: SHA-256}`` of every array."""

ENV_VAR = "SNAKELAB_CACHE"
"""Environment variable naming the cache folder."""

LIMITS = MappingProxyType({"n_items": (1, 10_000_000), "chunk_size": (1, 100_000), "n_jobs": (1, 64)})
"""Accepted ranges of ``build_chunked``'s sizes (``n_jobs`` may also be -1: every core)."""

_PACKAGE_DIR = Path(__file__).resolve().parent


class CacheCorruptWarning(UserWarning):
    """A cache file could not be read or failed a check; it is rebuilt.

    Examples
    --------
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     warnings.warn("cache x.npz is unreadable; rebuilding it", CacheCorruptWarning)
    >>> caught[0].category.__name__
    'CacheCorruptWarning'
    """


class CacheCorruptError(OSError):
    """Raised by ``load_arrays`` for a cache file that cannot be read or fails a check.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> bad = pathlib.Path(tempfile.mkdtemp()) / "bad.npz"
    >>> _ = bad.write_bytes(b"not a zip file")
    >>> try:
    ...     load_arrays(bad)
    ... except CacheCorruptError as exc:
    ...     print("unreadable" in str(exc))
    True
    """


# ---------------------------------------------------------------- locations and manifests

def default_cache_dir() -> Path:
    """The cache folder used when none is given.

    Returns
    -------
    pathlib.Path
        ``$SNAKELAB_CACHE`` if set; else ``<repository>/data/cache`` when the package runs
        from a checkout (a ``pyproject.toml`` and a ``data/`` folder beside it); else
        ``$XDG_CACHE_HOME/snakelab`` (default ``~/.cache/snakelab``), never a folder
        inside an installed package.
    """
    env = os.environ.get(ENV_VAR)
    if env:
        return Path(env).expanduser()
    root = _PACKAGE_DIR.parent
    if (root / "pyproject.toml").is_file() and (root / "data").is_dir():
        return root / "data" / "cache"
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "snakelab"


def resolve_cache_dir(cache_dir=None) -> Path:
    """The cache folder a ``cache_dir`` argument means.

    Parameters
    ----------
    cache_dir : str, os.PathLike or None
        A folder, or ``None`` for ``default_cache_dir()``.

    Returns
    -------
    pathlib.Path
        The folder (``~`` expanded); it need not exist yet.

    Raises
    ------
    TypeError
        Not a path.
    ValueError
        An empty string (it would silently mean the current directory).
    NotADirectoryError
        An existing file.

    Examples
    --------
    >>> resolve_cache_dir("/tmp/snakelab-cache")
    PosixPath('/tmp/snakelab-cache')
    """
    if cache_dir is None:
        return default_cache_dir()
    return check_folder(cache_dir, "cache_dir")


def canonical_manifest(manifest: Mapping) -> dict:
    """A manifest in plain JSON types, the form that is stored and compared.

    Parameters
    ----------
    manifest : Mapping
        Parameters (numbers, strings, lists, tuples, dicts, numpy scalars and arrays, paths).

    Returns
    -------
    dict
        Tuples as lists, numpy values as numbers and lists.

    Raises
    ------
    TypeError
        Not a mapping, or a value JSON cannot hold.
    ValueError
        NaN or infinity (not valid JSON).

    Examples
    --------
    >>> canonical_manifest({"range": (0.5, 2.0), "n": np.int64(3)})
    {'n': 3, 'range': [0.5, 2.0]}
    """
    if not isinstance(manifest, Mapping):
        raise TypeError(f"manifest must be a dict, got {type(manifest).__name__}")
    return json.loads(_dumps(manifest))


def _dumps(manifest) -> str:
    return canonical_json(manifest)


def manifest_key(manifest: Mapping, length: int = 16) -> str:
    """A short hex digest (SHA-256) of the canonical manifest: equal manifests, equal keys.

    Parameters
    ----------
    manifest : Mapping
        As for ``canonical_manifest``.
    length : int
        Hex digits kept.

    Returns
    -------
    str
        The key, e.g. a cache file's name.

    Examples
    --------
    >>> manifest_key({"a": (1, 2)}) == manifest_key({"a": [1, 2]})
    True
    """
    return members_digest({}, _dumps(canonical_manifest(manifest)))[:length]


def chunk_dir(path) -> Path:
    """The folder holding the finished chunks of a chunked build.

    Parameters
    ----------
    path : str or os.PathLike
        The final cache file.

    Returns
    -------
    pathlib.Path
        ``<path>.chunks`` beside it.

    Examples
    --------
    >>> chunk_dir("/tmp/cache/dataset-ab12.npz")
    PosixPath('/tmp/cache/dataset-ab12.npz.chunks')
    """
    path = Path(path)
    return path.with_name(path.name + ".chunks")


# ---------------------------------------------------------------- digests, atomic writes and reads

def array_digest(array) -> str:
    """SHA-256 of an array's dtype, shape and bytes (C order), as hex (``members_digest``).

    Parameters
    ----------
    array : array_like
        Any array without Python objects.

    Returns
    -------
    str
        64 hex digits; equal for arrays equal in dtype, shape and every element's bytes.

    Examples
    --------
    >>> array_digest(np.arange(3)) == array_digest(np.array([0, 1, 2]))
    True
    >>> array_digest(np.arange(3)) == array_digest(np.arange(3.0))  # another dtype
    False
    """
    arr = np.ascontiguousarray(array)
    return members_digest({f"{arr.dtype.str}{arr.shape}": arr.view(np.uint8).reshape(-1) if arr.size else b""})


_RESERVED = (MANIFEST_KEY, DIGEST_KEY)


def _check_arrays(arrays: Mapping) -> dict:
    if not isinstance(arrays, Mapping):
        raise TypeError(f"arrays must be a dict of numpy arrays, got {type(arrays).__name__}")
    out = {}
    for name, value in arrays.items():
        if not isinstance(name, str) or not name.isidentifier() or name in _RESERVED:
            raise ValueError(f"array names must be identifiers other than {_RESERVED}, got {name!r}")
        arr = np.asarray(value)
        if arr.dtype.hasobject:
            raise TypeError(f"array {name!r} has dtype object, which cannot be stored without pickle")
        out[name] = arr
    return out


def save_arrays(path, arrays: Mapping, manifest: Mapping, *, sidecar: bool = True) -> Path:
    """Write arrays, their digests and their manifest to an ``.npz`` file, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.npz`` file; its folder is created if missing.
    arrays : Mapping of str to array_like
        The arrays; names must be identifiers other than the reserved ``MANIFEST_KEY`` and
        ``DIGEST_KEY``; no object dtype.
    manifest : Mapping
        The parameters that made the arrays (JSON values).
    sidecar : bool
        Also write a readable copy of the manifest to ``<name>.json`` (for people; the
        copy inside the ``.npz`` is the one that is checked).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    TypeError, ValueError
        Bad names, object arrays, or a manifest that is not JSON.
    OSError
        The file cannot be written (an existing file keeps its old content).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "a.npz"
    >>> _ = save_arrays(path, {"x": np.arange(3.0)}, {"n": 3})
    >>> load_arrays(path, {"n": 3})["x"]
    array([0., 1., 2.])
    """
    path = Path(path)
    arrays = _check_arrays(arrays)
    text = _dumps(canonical_manifest(manifest))
    digests = canonical_json({name: array_digest(arr) for name, arr in arrays.items()})
    payload = {**arrays, MANIFEST_KEY: np.array(text), DIGEST_KEY: np.array(digests)}
    atomic_write(path, lambda f: np.savez(f, **payload))
    if sidecar:
        pretty = json.dumps(json.loads(text), indent=1, sort_keys=True).encode()
        atomic_write(path.with_suffix(".json"), lambda f: f.write(pretty))
    return path


def read_manifest(path) -> dict:
    """The manifest stored in a cache file.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.npz`` file.

    Returns
    -------
    dict
        The canonical manifest it was written with.

    Raises
    ------
    CacheCorruptError
        The file cannot be read or fails a check.
    """
    return _read(Path(path))[1]


def _read(path: Path) -> tuple[dict, dict]:
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {name: z[name] for name in z.files}  # reading checks every member's CRC
        stored = json.loads(str(data.pop(MANIFEST_KEY)))
        if DIGEST_KEY not in data:
            raise ValueError("it holds no array digests (written by an older snakelab)")
        digests = json.loads(str(data.pop(DIGEST_KEY)))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise CacheCorruptError(f"cache file {path} is unreadable: {type(exc).__name__}: {exc}") from exc
    if not isinstance(digests, dict) or set(digests) != set(data):
        raise CacheCorruptError(f"cache file {path} does not hold the arrays its digests list "
                                f"(arrays {sorted(data)}, digests of {sorted(digests)})")
    edited = sorted(name for name, arr in data.items() if array_digest(arr) != digests[name])
    if edited:
        raise CacheCorruptError(f"cache file {path}: array(s) {edited} do not match their stored "
                                "digests (edited or damaged)")
    return data, stored


def load_arrays(path, manifest: Mapping | None = None) -> dict | None:
    """The arrays of a cache file, if it exists and was made with a given manifest.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.npz`` file.
    manifest : Mapping or None
        The expected manifest; ``None`` skips the comparison.

    Returns
    -------
    dict or None
        ``{name: array}``; ``None`` if the file does not exist or its manifest differs.

    Raises
    ------
    CacheCorruptError
        The file exists but cannot be read, or an array does not match its digest.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "a.npz"
    >>> _ = save_arrays(path, {"x": np.zeros(2)}, {"n": 2})
    >>> load_arrays(path, {"n": 3}) is None  # made with other parameters
    True
    """
    path = Path(path)
    if not path.exists():
        return None
    data, stored = _read(path)
    if manifest is not None and stored != canonical_manifest(manifest):
        log.info("cache %s was made with other parameters; rebuilding", path)
        return None
    return data


def _load_or_report(path: Path, manifest) -> dict | None:
    try:
        return load_arrays(path, manifest)
    except CacheCorruptError as exc:
        warnings.warn(f"{exc}; rebuilding it", CacheCorruptWarning, stacklevel=3)
        return None


def load_or_build(path, manifest: Mapping, build_fn: Callable[[], Mapping]) -> dict:
    """Cached arrays of a file if made with a manifest, else ``build_fn()`` written there.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.npz`` file.
    manifest : Mapping
        Every parameter the arrays depend on.
    build_fn : callable
        ``build_fn()`` returns the arrays (a dict) when the cache cannot be used.

    Returns
    -------
    dict
        ``{name: array}``, loaded or built.

    Warns
    -----
    CacheCorruptWarning
        The file could not be read or failed a check; it is rebuilt.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "a.npz"
    >>> calls = []
    >>> def build():
    ...     calls.append(1)
    ...     return {"x": np.arange(4)}
    >>> a = load_or_build(path, {"n": 4}, build)
    >>> b = load_or_build(path, {"n": 4}, build)  # from the file
    >>> len(calls), b["x"].tolist()
    (1, [0, 1, 2, 3])
    """
    path = Path(path)
    manifest = canonical_manifest(manifest)
    data = _load_or_report(path, manifest)
    if data is not None:
        log.info("loaded cache %s", path)
        return data
    arrays = _check_arrays(build_fn())
    save_arrays(path, arrays, manifest)
    shutil.rmtree(chunk_dir(path), ignore_errors=True)
    log.info("wrote cache %s", path)
    return arrays


# ---------------------------------------------------------------- chunked, resumable builds

def _chunk_manifest(manifest: dict, start: int, stop: int) -> dict:
    return {"parent": manifest, "chunk": [start, stop]}


def _check_chunk(arrays, start: int, stop: int) -> dict:
    arrays = _check_arrays(arrays)
    for name, arr in arrays.items():
        if arr.ndim == 0 or arr.shape[0] != stop - start:
            raise ValueError(f"compute_chunk({start}, {stop}) must return arrays with leading axis "
                             f"{stop - start}; {name!r} has shape {arr.shape}")
    return arrays


def _run_chunk(compute_chunk, start: int, stop: int, file: Path, manifest: dict) -> dict:
    arrays = _check_chunk(compute_chunk(start, stop), start, stop)
    save_arrays(file, arrays, manifest, sidecar=False)
    return arrays


def build_chunked(path, manifest: Mapping, n_items: int, compute_chunk: Callable[[int, int], Mapping],
                  *, chunk_size: int = 64, n_jobs: int = 2, progress: bool = True,
                  desc: str | None = None) -> dict:
    """Compute per-item arrays for items ``0 .. n_items - 1`` in resumable chunks.

    Each finished chunk is written atomically to ``chunk_dir(path)`` with its manifest;
    chunks already there with the same manifest are reused, unreadable or edited ones
    are reported (``CacheCorruptWarning``) and recomputed.

    Parameters
    ----------
    path : str or os.PathLike
        The final cache file (its chunks go to ``chunk_dir(path)``).
    manifest : Mapping
        Every parameter the arrays depend on.
    n_items : int
        Number of items, in ``LIMITS["n_items"]``.
    compute_chunk : callable
        ``compute_chunk(start, stop)`` returns a dict of arrays whose leading axis has
        length ``stop - start``; it runs in joblib worker processes when ``n_jobs > 1``,
        so it must be picklable (a module-level function or ``functools.partial``).
    chunk_size : int
        Items per chunk, in ``LIMITS["chunk_size"]``.
    n_jobs : int
        Worker processes, in ``LIMITS["n_jobs"]``, or -1 for every core.
    progress : bool
        Show a ``tqdm.auto`` bar.
    desc : str or None
        The bar's label.

    Returns
    -------
    dict
        ``{name: array}``, the chunks concatenated along axis 0.

    Raises
    ------
    TypeError, ValueError
        Bad sizes, or chunks of the wrong length or with different keys.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "squares.npz"
    >>> def squares(start, stop):
    ...     return {"y": np.arange(start, stop) ** 2}
    >>> build_chunked(path, {"kind": "squares"}, 5, squares, chunk_size=2, n_jobs=1,
    ...               progress=False)["y"].tolist()
    [0, 1, 4, 9, 16]
    """
    path = Path(path)
    manifest = canonical_manifest(manifest)
    n_items = check_int_range(n_items, "n_items", *LIMITS["n_items"])
    chunk_size = check_int_range(chunk_size, "chunk_size", *LIMITS["chunk_size"])
    lo, hi = LIMITS["n_jobs"]
    if not (n_jobs == -1 or (isinstance(n_jobs, int) and not isinstance(n_jobs, bool) and lo <= n_jobs <= hi)):
        raise ValueError(f"n_jobs must be an integer in [{lo}, {hi}] (or -1 for all cores), got {n_jobs!r}")
    folder = chunk_dir(path)
    bounds = [(a, min(a + chunk_size, n_items)) for a in range(0, n_items, chunk_size)]
    files = [folder / f"chunk-{a:08d}-{b:08d}.npz" for a, b in bounds]
    done: dict[int, dict] = {}
    for i, ((a, b), file) in enumerate(zip(bounds, files, strict=True)):
        arrays = _load_or_report(file, _chunk_manifest(manifest, a, b))
        if arrays is not None:
            try:
                done[i] = _check_chunk(arrays, a, b)
            except ValueError:
                pass
    todo = [i for i in range(len(bounds)) if i not in done]
    jobs = [(compute_chunk, *bounds[i], files[i], _chunk_manifest(manifest, *bounds[i])) for i in todo]
    with tqdm(total=n_items, initial=sum(b - a for i, (a, b) in enumerate(bounds) if i in done),
              desc=desc, disable=not progress, unit="item") as bar:
        if n_jobs == 1 or len(todo) <= 1:
            results = ((i, _run_chunk(*job)) for i, job in zip(todo, jobs, strict=True))
            for i, arrays in results:
                done[i] = arrays
                bar.update(bounds[i][1] - bounds[i][0])
        else:
            run = Parallel(n_jobs=n_jobs, return_as="generator_unordered")
            tagged = run(delayed(_tagged)(i, job) for i, job in zip(todo, jobs, strict=True))
            for i, arrays in tagged:
                done[i] = arrays
                bar.update(bounds[i][1] - bounds[i][0])
    names = list(done[0])
    for i in range(1, len(bounds)):
        if list(done[i]) != names:
            raise ValueError(f"compute_chunk returned keys {sorted(done[i])} for chunk {bounds[i]} "
                             f"but {sorted(names)} for the first chunk")
    return {name: np.concatenate([done[i][name] for i in range(len(bounds))]) for name in names}


def _tagged(i: int, job: tuple) -> tuple[int, dict]:
    return i, _run_chunk(*job)


# ---------------------------------------------------------------- references to cached arrays

_MEMO_FILES = 4
"""Cache files a process keeps loaded for ``CacheRef.load`` (least recently used dropped)."""


@functools.lru_cache(maxsize=_MEMO_FILES)
def _load_keyed(path: str, key: str) -> tuple[dict, dict]:
    """The arrays and manifest of ``path`` if the manifest has key ``key`` (memoised per process).

    The arrays are made read-only: the memo shares them with every caller.
    """
    data, stored = _read(Path(path))
    if manifest_key(stored) != key:
        raise CacheCorruptError(f"cache file {path} holds data of manifest key {manifest_key(stored)}, "
                                f"not {key} (rebuilt with other parameters since the reference was made)")
    for arr in data.values():
        arr.setflags(write=False)
    return data, stored


@dataclass(frozen=True)
class CacheRef:
    """One array of a cache file, named by the file and its manifest key (not by its bytes).

    A unit of work receives a ``CacheRef`` instead of a large array and loads it where it
    runs: in the same process, a local worker, or a cluster worker that sees the cache
    folder on a shared path (the same path on every machine). Loading checks the file
    (``load_arrays``) and that its manifest still has ``key``; each process keeps the
    last few files it loaded, so the units of one worker load a data set once.

    Parameters
    ----------
    path : str
        The ``.npz`` cache file (absolute, so that every worker finds it).
    key : str
        ``manifest_key`` of the manifest the file was written with.
    name : str
        The array in the file.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "a.npz"
    >>> _ = save_arrays(path, {"x": np.arange(3.0)}, {"n": 3})
    >>> ref = CacheRef.of(path, {"n": 3}, "x")
    >>> ref.load()
    array([0., 1., 2.])
    >>> ref.manifest() == {"cache_ref": manifest_key({"n": 3}), "name": "x"}
    True
    """

    path: str
    key: str
    name: str

    @classmethod
    def of(cls, path, manifest: Mapping, name: str) -> CacheRef:
        """The reference to array ``name`` of the file ``path`` written with ``manifest``.

        Parameters
        ----------
        path : str or os.PathLike
            The cache file (made absolute).
        manifest : Mapping
            Its manifest.
        name : str
            The array.

        Returns
        -------
        CacheRef
            The reference (nothing is read).
        """
        return cls(os.fspath(Path(path).resolve()), manifest_key(manifest), str(name))

    def load(self) -> np.ndarray:
        """The array, read from the cache file (or from this process's memo of it).

        Returns
        -------
        numpy.ndarray
            The stored array, read-only (this process's memo shares it).

        Raises
        ------
        CacheCorruptError
            The file is unreadable, fails a check, or now holds other data.
        KeyError
            The file holds no array ``name``.
        """
        data = _load_keyed(self.path, self.key)[0]
        if self.name not in data:
            raise KeyError(f"cache file {self.path} holds no array {self.name!r} (it has {sorted(data)})")
        return data[self.name]

    def file_manifest(self) -> dict:
        """The manifest stored in the file (read, checked and memoised like the arrays).

        Returns
        -------
        dict
            The canonical manifest the file was written with.

        Raises
        ------
        CacheCorruptError
            As ``load``.
        """
        return _load_keyed(self.path, self.key)[1]

    def manifest(self) -> dict:
        """What identifies the data in a manifest: the key and the array, not the path.

        Returns
        -------
        dict
            ``{"cache_ref": key, "name": name}``: a cache moved elsewhere keys the same.
        """
        return {"cache_ref": self.key, "name": self.name}


# ---------------------------------------------------------------- JSON results

def result_digest(result) -> str:
    """SHA-256 (``members_digest``) of a JSON result in canonical form (sorted keys, NaN allowed).

    Parameters
    ----------
    result : object
        JSON values (numpy values allowed).

    Returns
    -------
    str
        64 hex digits.

    Examples
    --------
    >>> result_digest({"a": 1, "b": [2.0]}) == result_digest({"b": [2.0], "a": 1})
    True
    """
    return members_digest({"result": canonical_json(result, allow_nan=True).encode()})


def save_result(path, manifest: Mapping, result, **meta) -> Path:
    """Write a JSON result with its manifest and digest, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.json`` file (its folder is created).
    manifest : Mapping
        The canonical manifest the result was made with.
    result : object
        JSON values (numpy values become plain numbers).
    **meta
        Further JSON values stored beside the result and not part of its digest (the
        seconds it took, ...).

    Returns
    -------
    pathlib.Path
        ``path``.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "r.json"
    >>> _ = save_result(path, {"p": 1}, {"x": np.float64(1.5)}, seconds=0.1)
    >>> load_result(path, {"p": 1})
    {'x': 1.5}
    """
    text = json.dumps({"manifest": manifest, "result": result, "digest": result_digest(result), **meta},
                      default=json_default, indent=1)
    return atomic_write_text(Path(path), text)


def load_result(path, manifest: Mapping, what: str = "result", with_meta: bool = False):
    """A stored JSON result if it was made with ``manifest`` and is intact, else None.

    A file that cannot be read, or whose result does not match the digest stored with
    it (edited, damaged, or written by an older snakelab), is reported with a
    ``CacheCorruptWarning`` and treated as missing.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.json`` file.
    manifest : Mapping
        The expected (canonical) manifest.
    what : str
        What the file holds, for the warning ("study", "unit").
    with_meta : bool
        Return ``(result, stored)`` with the whole stored dict (its meta values).

    Returns
    -------
    object or None
        The result, ``(result, stored)`` with ``with_meta``, or None.

    Warns
    -----
    CacheCorruptWarning
        The file is unreadable or edited.
    """
    path = Path(path)
    if not path.exists():
        return None
    try:
        stored = json.loads(path.read_text())
        if not isinstance(stored, dict) or stored.get("manifest") != manifest:
            return None
        if stored.get("digest") != result_digest(stored["result"]):
            raise ValueError("its result does not match the digest stored with it (edited, "
                             "damaged or written by an older snakelab)")
    except (OSError, ValueError, KeyError) as exc:
        warnings.warn(f"cached {what} {path} is unreadable: {exc}; recomputing", CacheCorruptWarning,
                      stacklevel=2)
        return None
    return (stored["result"], stored) if with_meta else stored["result"]
