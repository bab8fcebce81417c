"""On-disk cache shared by every stage: ``.npz`` arrays keyed by a JSON manifest.

Rules (DESIGN.md, "Conventions"):

* A cache file is an ``.npz`` (read with ``allow_pickle=False``) holding the arrays and,
  under ``__manifest__``, the JSON manifest of every parameter that made them; a
  readable copy of the manifest sits beside it as ``<name>.json``.
* Writes are atomic: a temporary file in the same folder, then ``os.replace``.
* ``load_or_build(path, manifest, build_fn)`` returns the cached arrays if the stored
  manifest equals ``manifest``, and otherwise calls ``build_fn()`` and writes its
  result. A file that cannot be read is reported (``CacheCorruptWarning`` naming the
  file) and rebuilt.
* ``build_chunked(path, manifest, n_items, compute_chunk, ...)`` computes per-item
  arrays in chunks over ``n_jobs`` joblib workers with a ``tqdm.auto`` bar; each
  finished chunk is written at once (atomically) under ``<path>.chunks/``, so an
  interrupted build resumes where it stopped. ``load_or_build`` removes the chunk
  folder once the final file is written.

The default cache folder is ``data/cache`` at the repository root (found from this
package's location, not the working directory); the environment variable
``SNAKELAB_CACHE`` or an explicit ``cache_dir`` argument overrides it.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import shutil
import warnings
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed
from tqdm.auto import tqdm

from ._checks import check_positive_int
from ._files import atomic_write, json_default

log = logging.getLogger(__name__)

MANIFEST_KEY = "__manifest__"
ENV_VAR = "SNAKELAB_CACHE"


class CacheCorruptWarning(UserWarning):
    """A cache file could not be read; it is rebuilt."""


class CacheCorruptError(OSError):
    """Raised by ``load_arrays`` for a cache file that cannot be read."""


# ---------------------------------------------------------------- locations and manifests

def default_cache_dir() -> Path:
    """``$SNAKELAB_CACHE`` if set, else ``<repository root>/data/cache``."""
    env = os.environ.get(ENV_VAR)
    if env:
        return Path(env).expanduser()
    return Path(__file__).resolve().parent.parent / "data" / "cache"


def resolve_cache_dir(cache_dir=None) -> Path:
    """``cache_dir`` as a ``Path`` (``None``: ``default_cache_dir()``)."""
    if cache_dir is None:
        return default_cache_dir()
    if not isinstance(cache_dir, (str, os.PathLike)):
        raise TypeError(f"cache_dir must be a path (str or os.PathLike) or None, got "
                        f"{type(cache_dir).__name__}")
    return Path(cache_dir).expanduser()


def canonical_manifest(manifest: Mapping) -> dict:
    """``manifest`` as plain JSON types (tuples -> lists, numpy scalars -> numbers)."""
    if not isinstance(manifest, Mapping):
        raise TypeError(f"manifest must be a dict, got {type(manifest).__name__}")
    return json.loads(_dumps(manifest))


def _dumps(manifest) -> str:
    return json.dumps(manifest, sort_keys=True, default=json_default, allow_nan=False)


def manifest_key(manifest: Mapping, length: int = 16) -> str:
    """A short hex digest (SHA-256) of the canonical manifest: equal manifests, equal keys."""
    return hashlib.sha256(_dumps(canonical_manifest(manifest)).encode()).hexdigest()[:length]


def chunk_dir(path) -> Path:
    """The folder holding the finished chunks of a chunked build of ``path``."""
    path = Path(path)
    return path.with_name(path.name + ".chunks")


# ---------------------------------------------------------------- atomic writes and reads

def _check_arrays(arrays: Mapping) -> dict:
    if not isinstance(arrays, Mapping):
        raise TypeError(f"arrays must be a dict of numpy arrays, got {type(arrays).__name__}")
    out = {}
    for name, value in arrays.items():
        if not isinstance(name, str) or not name.isidentifier() or name == MANIFEST_KEY:
            raise ValueError(f"array names must be identifiers other than {MANIFEST_KEY!r}, got {name!r}")
        arr = np.asarray(value)
        if arr.dtype.hasobject:
            raise TypeError(f"array {name!r} has dtype object, which cannot be stored without pickle")
        out[name] = arr
    return out


def save_arrays(path, arrays: Mapping, manifest: Mapping, *, sidecar: bool = True) -> Path:
    """Write ``arrays`` and ``manifest`` to ``path`` (.npz) atomically.

    With ``sidecar`` a readable copy of the manifest is written to ``<name>.json`` too
    (for people; the copy inside the ``.npz`` is the one that is checked).
    """
    path = Path(path)
    arrays = _check_arrays(arrays)
    text = _dumps(canonical_manifest(manifest))
    payload = {**arrays, MANIFEST_KEY: np.array(text)}
    atomic_write(path, lambda f: np.savez(f, **payload))
    if sidecar:
        pretty = json.dumps(json.loads(text), indent=1, sort_keys=True).encode()
        atomic_write(path.with_suffix(".json"), lambda f: f.write(pretty))
    return path


def read_manifest(path) -> dict:
    """The manifest stored in a cache file (raises ``CacheCorruptError`` if unreadable)."""
    return _read(Path(path))[1]


def _read(path: Path) -> tuple[dict, dict]:
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {name: z[name] for name in z.files}  # reading checks every member's CRC
        stored = json.loads(str(data.pop(MANIFEST_KEY)))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise CacheCorruptError(f"cache file {path} is unreadable: {type(exc).__name__}: {exc}") from exc
    return data, stored


def load_arrays(path, manifest: Mapping | None = None) -> dict | None:
    """The arrays of ``path``, or ``None`` if it does not exist or its manifest differs.

    ``manifest=None`` skips the comparison. Raises ``CacheCorruptError`` if the file
    exists but cannot be read.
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
    """Cached arrays of ``path`` if made with ``manifest``, else ``build_fn()`` written there.

    A corrupt file is reported with a ``CacheCorruptWarning`` and rebuilt. After a
    build, the chunk folder of a chunked build (``chunk_dir(path)``) is removed.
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

    ``compute_chunk(start, stop)`` returns a dict of arrays whose leading axis has
    length ``stop - start`` (it runs in joblib worker processes when ``n_jobs > 1``, so
    it must be picklable, e.g. a module-level function or ``functools.partial``).
    Each finished chunk is written atomically to ``chunk_dir(path)`` with its manifest;
    chunks already there with the same manifest are reused, unreadable ones are
    reported and recomputed. Returns the chunks concatenated along axis 0.
    """
    path = Path(path)
    manifest = canonical_manifest(manifest)
    n_items = check_positive_int(n_items, "n_items")
    chunk_size = check_positive_int(chunk_size, "chunk_size")
    if not (n_jobs == -1 or (isinstance(n_jobs, int) and not isinstance(n_jobs, bool) and n_jobs >= 1)):
        raise ValueError(f"n_jobs must be an integer >= 1 (or -1 for all cores), got {n_jobs!r}")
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
