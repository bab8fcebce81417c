"""File plumbing shared by every module that writes to disk: one copy of each helper.

* ``atomic_write(path, write)`` / ``atomic_write_text(path, text)``: write through a
  temporary file in the target's folder, ``fsync`` it, then ``os.replace`` it onto
  ``path``; on any failure the temporary file is removed and ``path`` is untouched.
* ``json_default(obj)``: the ``default=`` hook of ``json.dumps`` for numpy scalars and
  arrays, paths and read-only mappings (``types.MappingProxyType``, the form of the
  package's module-level constants); anything else is a ``TypeError`` naming the type.
* ``canonical_json(value)``: the one JSON text of a value that is stored, compared and
  digested (sorted keys, compact separators, ``json_default``).
* ``members_digest(members, text)``: the one SHA-256 every stored file is checked with
  (the cache's arrays and JSON results, the ``.skops`` archives of ``persistence``).
* ``check_folder(path, name)``: a folder argument as a ``Path``; an empty string (which
  would silently mean the current directory) or an existing file is refused.

Private to the package (the leading underscore): the public modules import these
names; users never need them.
"""

from __future__ import annotations

import hashlib
import json
import os
import uuid
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

__all__ = ["atomic_write", "atomic_write_text", "canonical_json", "check_folder", "json_default",
           "members_digest"]

def atomic_write(path, write: Callable) -> Path:
    """Write ``path`` atomically: ``write(binary_file)`` fills a temporary file first.

    Parameters
    ----------
    path : str or os.PathLike
        Destination; its folder is created if missing.
    write : callable
        Called once with a file object opened for binary writing.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    Exception
        Whatever ``write`` or the file system raises; the temporary file is removed
        and an existing ``path`` keeps its old content.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> atomic_write(d / "a.bin", lambda f: f.write(b"abc")).read_bytes()
    b'abc'
    >>> sorted(p.name for p in d.iterdir())
    ['a.bin']
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}-{uuid.uuid4().hex[:8]}")
    try:
        with open(tmp, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def atomic_write_text(path, text: str) -> Path:
    """``atomic_write`` of a UTF-8 text.

    Parameters
    ----------
    path : str or os.PathLike
        Destination; its folder is created if missing.
    text : str
        The whole content, written encoded as UTF-8.

    Returns
    -------
    pathlib.Path
        ``path``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "m.json"
    >>> atomic_write_text(p, '{"a": 1}').read_text()
    '{"a": 1}'
    """
    data = text.encode("utf-8")
    return atomic_write(path, lambda fh: fh.write(data))


def json_default(obj):
    """``json.dumps(..., default=json_default)``: numpy values, paths and mappings as JSON.

    ``json`` calls it for each value it cannot encode itself and encodes what it returns
    (with the same options, ``sort_keys`` included), so nested values are handled too.

    Parameters
    ----------
    obj : object
        The value ``json`` could not encode.

    Returns
    -------
    object
        A numpy scalar as the Python number (``item()``), an array as nested lists, a path
        as its string, and a ``Mapping`` that is not a ``dict`` (such as a read-only
        ``types.MappingProxyType``) as a ``dict`` copy, so it is written exactly like the
        ``dict`` with the same items.

    Raises
    ------
    TypeError
        For any other type (named in the message).

    Examples
    --------
    >>> import json
    >>> from types import MappingProxyType
    >>> json.dumps({"n": np.int64(3), "x": np.arange(2.0)}, default=json_default)
    '{"n": 3, "x": [0.0, 1.0]}'
    >>> json.dumps(MappingProxyType({"b": 1, "a": MappingProxyType({"c": 2})}),
    ...            default=json_default, sort_keys=True)
    '{"a": {"c": 2}, "b": 1}'
    """
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, Mapping):
        return dict(obj)
    raise TypeError(f"values stored as JSON must be JSON-serialisable, got {type(obj).__name__}: {obj!r}")


def canonical_json(value, *, allow_nan: bool = False) -> str:
    """The canonical JSON text of a value: what is stored, compared and digested.

    Parameters
    ----------
    value : object
        JSON values; numpy values, paths and read-only mappings as ``json_default`` turns them.
    allow_nan : bool
        Write NaN and infinity (as JavaScript does; results may hold them) instead of refusing them
        (manifests must not: a NaN is not equal to itself, so it could never match).

    Returns
    -------
    str
        Keys sorted at every level, no spaces: equal values give equal texts.

    Raises
    ------
    TypeError
        A value JSON cannot hold (named by ``json_default``).
    ValueError
        NaN or infinity without ``allow_nan``.

    Examples
    --------
    >>> canonical_json({"b": (1, 2), "a": np.float64(0.5)})
    '{"a":0.5,"b":[1,2]}'
    """
    return json.dumps(value, sort_keys=True, default=json_default, allow_nan=allow_nan, separators=(",", ":"))


def members_digest(members: Mapping[str, bytes], text: str = "") -> str:
    """SHA-256 of named byte strings and a text: the check every stored file carries.

    Each member contributes its name, a zero byte, its length (8 bytes, little-endian)
    and its bytes, in the order of the names; then the text (a canonical manifest). The
    lengths keep the parts apart: moving bytes from one member to the next changes the digest.

    Parameters
    ----------
    members : Mapping of str to bytes-like
        The named contents (an archive's members, an array's header and data).
    text : str
        Appended last, UTF-8 encoded (e.g. ``canonical_json(manifest)``).

    Returns
    -------
    str
        64 hex digits.

    Examples
    --------
    >>> members_digest({"a": b"xy", "b": b""}) == members_digest({"b": b"", "a": b"xy"})
    True
    >>> members_digest({"a": b"xy", "b": b""}) == members_digest({"a": b"x", "b": b"y"})
    False
    """
    h = hashlib.sha256()
    for name in sorted(members):
        data = memoryview(members[name]).cast("B")
        h.update(name.encode() + b"\0" + len(data).to_bytes(8, "little"))
        h.update(data)
    h.update(text.encode())
    return h.hexdigest()


def check_folder(path, name: str) -> Path:
    """A folder argument as a ``Path`` (``~`` expanded); refuse what cannot be meant.

    Parameters
    ----------
    path : str or os.PathLike
        The folder; it need not exist yet.
    name : str
        The argument's name, for the messages.

    Returns
    -------
    pathlib.Path
        The folder.

    Raises
    ------
    TypeError
        ``path`` is not a str or os.PathLike of str.
    ValueError
        An empty (or blank) string: ``Path("")`` is the current directory, never what a
        user who typed ``--cache-dir ""`` meant.
    NotADirectoryError
        ``path`` exists and is not a folder.

    Examples
    --------
    >>> check_folder("results", "out_dir")
    PosixPath('results')
    >>> check_folder("", "cache_dir")
    Traceback (most recent call last):
    ...
    ValueError: cache_dir must be a folder path, got an empty string (which would mean the current directory)
    """
    text = os.fspath(path) if isinstance(path, (str, os.PathLike)) else None
    if not isinstance(text, str):
        raise TypeError(f"{name} must be a folder path (str or os.PathLike), got {type(path).__name__}")
    if not text.strip():
        raise ValueError(f"{name} must be a folder path, got an empty string (which would mean the "
                         "current directory)")
    folder = Path(text).expanduser()
    if folder.exists() and not folder.is_dir():
        raise NotADirectoryError(f"{name} {str(folder)!r} is a file, not a folder")
    return folder
