"""Saving snakelab objects: one file, one format, no pickle.

One job: write any fitted snakelab object (an estimator, a pipeline, a tracker), a cache
of arrays or a study's result to one file, and read it back exactly or not at all.

A saved object is **one file** (suffix ``.skops``), written atomically (a temporary file
in the same folder, then ``os.replace``): two saves to one path at once leave one of the
two complete files, and a save that fails leaves the previous file as it was. The file is
a ``skops.io`` archive (``schema.json`` and ``.npy`` arrays; scikit-learn objects stored
by their public state, other objects by their ``__dict__`` or ``__getstate__``, SciPy's
``RBFInterpolator`` by SciPy's own state), so it holds no pickle and ``skops.io.load``
can read it too. Beside skops' members it holds ``snakelab.json``: the format name and
``FORMAT_VERSION``, the saved object's class (``kind``), the caller's ``manifest`` (the
parameters a cache was built from), the library versions that wrote it, and the SHA-256
of every other member and of the manifest, so an edited parameter or array is found.

Reading checks, in order: the file is a snakelab archive of this ``FORMAT_VERSION`` (a
model saved by an older snakelab, including the ``.npz`` + ``.json`` pairs of format 2,
is refused with a message that says so), the digest, the expected class, and that every
type in it is one snakelab loads (``TRUSTED_PREFIXES``). An object that defines
``_persistence_probe()`` is checked once more after loading: the probe names a method,
its inputs and the outputs it gave before saving, and the loaded object must give the
same outputs bit for bit (a library whose internals changed is an error, never a
different model).

Examples
--------
>>> import tempfile, pathlib
>>> from sklearn.decomposition import PCA
>>> X = np.random.default_rng(0).normal(size=(20, 4))
>>> path = save(PCA(2).fit(X), pathlib.Path(tempfile.mkdtemp()) / "pca")
>>> path.name
'pca.skops'
>>> back = load(path, kind=PCA)
>>> bool(np.array_equal(back.transform(X), PCA(2).fit(X).transform(X)))
True
>>> read_header(path)["kind"]
'sklearn.decomposition._pca.PCA'
"""

from __future__ import annotations

import importlib
import io
import json
import zipfile
from pathlib import Path

import numpy as np

from ._files import atomic_write, canonical_json, members_digest

__all__ = ["FORMAT", "FORMAT_VERSION", "HEADER", "SUFFIX", "TRUSTED_PREFIXES", "Saveable", "load", "model_path",
           "read_header", "save", "software_versions"]

FORMAT = "snakelab"
"""The ``format`` field of every file ``save`` writes."""

FORMAT_VERSION = 3
"""Version of the file layout: 3 is one ``.skops`` archive; 2 (a ``.npz`` + ``.json`` pair)
and 1 are read no more."""

SUFFIX = ".skops"
"""The suffix of a saved object (``model_path`` adds it)."""

HEADER = "snakelab.json"
"""The archive member holding the header (format, version, kind, manifest, digest)."""

TRUSTED_PREFIXES = ("snakelab.", "sklearn.", "scipy.interpolate.", "numpy.", "builtins.range",
                    "filterpy.")
"""Types beyond skops' own safe list that ``load`` rebuilds: snakelab's classes and those of the
libraries they hold (scikit-learn estimators and their trees, SciPy's RBF interpolator,
numpy dtypes and random generators, filterpy's filters); any other type in a file is refused
unless the caller names it (``load(..., kind=..., trusted=...)``)."""


def software_versions() -> dict:
    """Versions of the libraries whose objects a saved file holds.

    Returns
    -------
    dict
        ``{"snakelab", "numpy", "scipy", "scikit-learn", "skops"}`` -> version string.

    Examples
    --------
    >>> sorted(software_versions())
    ['numpy', 'scikit-learn', 'scipy', 'skops', 'snakelab']
    """
    import scipy
    import sklearn
    import skops

    from . import __version__

    return {"snakelab": __version__, "numpy": np.__version__, "scipy": scipy.__version__,
            "scikit-learn": sklearn.__version__, "skops": skops.__version__}


def model_path(path) -> Path:
    """The file ``save`` writes for ``path``: ``path`` itself if it ends in ``.skops``, else with it added.

    Parameters
    ----------
    path : str or os.PathLike
        A file name, with or without the suffix.

    Returns
    -------
    pathlib.Path
        The file name with the ``.skops`` suffix.

    Raises
    ------
    ValueError
        An empty or blank name.

    Examples
    --------
    >>> model_path("models/paper").name, model_path("models/paper.skops").name
    ('paper.skops', 'paper.skops')
    """
    if not str(path).strip():
        raise ValueError(f"path must name a file, got {str(path)!r}")
    path = Path(path)
    return path if path.suffix == SUFFIX else path.with_name(path.name + SUFFIX)


def _kind(obj) -> str:
    cls = type(obj)
    return f"{cls.__module__}.{cls.__qualname__}"


def save(obj, path, *, manifest=None) -> Path:
    """Write ``obj`` to one ``.skops`` file, atomically.

    Parameters
    ----------
    obj : object
        A snakelab or scikit-learn object, or plain data (dicts, lists, arrays, numbers,
        strings). An object with ``_persistence_probe()`` has its probe stored with it.
    path : str or os.PathLike
        The file (``model_path`` adds the suffix); its folder is created.
    manifest : dict, optional
        JSON-serialisable parameters stored in the header (``read_header``), e.g. what a
        cache was built from; covered by the digest.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    TypeError
        ``obj`` holds something skops cannot store, or ``manifest`` is not JSON.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = save({"w": np.arange(3.0)}, pathlib.Path(tempfile.mkdtemp()) / "w", manifest={"n": 3})
    >>> load(p)["w"].tolist(), read_header(p)["manifest"]
    ([0.0, 1.0, 2.0], {'n': 3})
    """
    import skops.io as sio

    path = model_path(path)
    manifest_json = canonical_json({} if manifest is None else manifest)
    payload = {"object": obj}
    probe = getattr(obj, "_persistence_probe", None)
    if callable(probe):
        payload["probe"] = probe()
    try:
        data = sio.dumps(payload)
    except Exception as exc:  # skops raises TypeError for most, others for odd C types
        raise TypeError(f"cannot save a {type(obj).__name__}: {type(exc).__name__}: {exc}") from None
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        members = {name: z.read(name) for name in z.namelist()}
    header = {"format": FORMAT, "version": FORMAT_VERSION, "kind": _kind(obj),
              "manifest": json.loads(manifest_json), "software": software_versions(),
              "digest": members_digest(members, manifest_json)}
    buffer = io.BytesIO(data)
    with zipfile.ZipFile(buffer, "a") as z:
        z.writestr(HEADER, json.dumps(header, indent=1, sort_keys=True))
    blob = buffer.getvalue()
    return atomic_write(path, lambda fh: fh.write(blob))


def _older_pair(path: Path) -> str | None:
    """A message for a ``.npz`` + ``.json`` pair of format 2 at ``path`` (or None)."""
    stem = path.with_suffix("") if path.suffix in (SUFFIX, ".npz", ".json") else path
    js = stem.with_name(stem.name + ".json")
    if js.exists() and stem.with_name(stem.name + ".npz").exists():
        return (f"{js} and its .npz were saved by an older snakelab (a .npz + .json pair, format 2); "
                f"this snakelab reads format {FORMAT_VERSION} ({SUFFIX} files) only: fit the model "
                "again and save it")
    return None


def _read(path) -> tuple[Path, dict, bytes]:
    """The file's path, checked header (format, version, digest) and bytes."""
    path = Path(path)
    if not path.exists():
        candidate = model_path(path)
        if candidate.exists():
            path = candidate
        else:
            older = _older_pair(path)
            if older:
                raise ValueError(older)
            raise FileNotFoundError(f"no saved snakelab file at {candidate}")
    try:
        data = path.read_bytes()
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            members = {name: z.read(name) for name in z.namelist()}
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
        older = _older_pair(path) if path.suffix != SUFFIX else None
        raise ValueError(older or f"{path} is not a readable snakelab file ({exc}); it is damaged "
                         "or of another kind") from None
    if HEADER not in members:
        raise ValueError(_older_pair(path) or f"{path} is not a file snakelab saved (it has no {HEADER})")
    try:
        header = json.loads(members.pop(HEADER))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: its header is not valid JSON ({exc}); the file is damaged") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise ValueError(f"{path} is not a file snakelab saved (format {header.get('format')!r})"
                         if isinstance(header, dict) else f"{path}: its header is not a JSON object")
    version = header.get("version")
    if version != FORMAT_VERSION:
        when = "an older" if isinstance(version, int) and version < FORMAT_VERSION else "another"
        raise ValueError(f"{path} was saved by {when} snakelab (format version {version!r}); this "
                         f"snakelab reads version {FORMAT_VERSION} only: fit the model again and save it")
    manifest = header.get("manifest")
    if not isinstance(header.get("digest"), str) or not isinstance(manifest, dict):
        raise ValueError(f"{path}: the header lacks its digest or manifest; the file is damaged")
    if members_digest(members, canonical_json(manifest)) != header["digest"]:
        raise ValueError(f"{path} was modified after it was saved (its content does not match its "
                         "digest): save it again from the fitted object")
    return path, header, data


def read_header(path) -> dict:
    """The checked header of a saved file, without loading the object.

    Parameters
    ----------
    path : str or os.PathLike
        A file ``save`` wrote (the suffix may be left out).

    Returns
    -------
    dict
        ``format``, ``version``, ``kind`` (module and class of the object), ``manifest``,
        ``software`` and ``digest``.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Not a snakelab file, another format version, or modified since it was saved.

    Examples
    --------
    >>> read_header("/nonexistent/model")
    Traceback (most recent call last):
    ...
    FileNotFoundError: no saved snakelab file at /nonexistent/model.skops
    """
    return _read(path)[1]


def _type_names(kind) -> list[str]:
    classes = () if kind is None else kind if isinstance(kind, tuple) else (kind,)
    return [f"{c.__module__}.{c.__qualname__}" for c in classes]


def _untrusted(data: bytes, path: Path, trusted: tuple) -> list[str]:
    import skops.io as sio

    types = sio.get_untrusted_types(data=data)
    refused = [t for t in types if not (t.startswith(TRUSTED_PREFIXES) or t in trusted)]
    if refused:
        raise ValueError(f"{path} holds objects of types snakelab does not load: {refused}")
    return types


def _saved_class(name: str):
    """The class a header names, if it is one of snakelab's own (never imports a foreign module)."""
    module, _, qualname = name.rpartition(".")
    if not module.startswith("snakelab"):
        return None
    try:
        obj = importlib.import_module(module)
        for part in qualname.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError):
        return None
    return obj if isinstance(obj, type) else None


def _check_kind(header: dict, kind, path: Path) -> tuple:
    """Refuse a file that does not hold a ``kind`` (or a subclass); return the saved class's name."""
    names = _type_names(kind)
    if not names or header["kind"] in names:
        return ()
    saved = _saved_class(header["kind"])
    classes = kind if isinstance(kind, tuple) else (kind,)
    if saved is None or not issubclass(saved, classes):
        raise ValueError(f"{path} holds a {header['kind']}, not a {' or '.join(names)}")
    return (header["kind"],)


def _check_probe(obj, probe, path: Path, header: dict) -> None:
    try:
        method = getattr(obj, probe["method"])
        actual = np.asarray(method(*probe.get("args", ()), **probe.get("kwargs", {})))
    except Exception as exc:  # a state that does not even evaluate is "not restored"
        raise ValueError(f"{path}: the loaded object cannot run its probe ({type(exc).__name__}: {exc}); "
                         f"it was saved with {header.get('software')}") from None
    expected = np.asarray(probe["expected"])
    if actual.shape != expected.shape or not np.array_equal(actual, expected, equal_nan=True):
        raise ValueError(f"{path}: the loaded object does not reproduce the outputs it gave when saved "
                         f"(saved with {header.get('software')}, running {software_versions()}): "
                         "fit it again with this software")


def load(path, *, kind=None, trusted=()):
    """Read an object ``save`` wrote, checked; exactly the saved object or an error.

    Parameters
    ----------
    path : str or os.PathLike
        The file (the suffix may be left out).
    kind : type or tuple of type, optional
        The class(es) the caller expects; a file holding another class is an error, unless
        that class is one of snakelab's own and a subclass (real or registered) of ``kind``,
        so ``kind=ConfigurationEstimator`` loads either estimator it makes. These classes are
        trusted too (e.g. a user's own regressor class).
    trusted : sequence of str, optional
        Further ``module.qualname`` type names to rebuild besides ``TRUSTED_PREFIXES``.

    Returns
    -------
    object
        The saved object; if it has a probe, its outputs equal the saved ones bit for bit.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Not a snakelab file, another format version (an older model: fit and save it
        again), modified since it was saved, another class than ``kind``, a type
        snakelab does not load, or a loaded model that does not reproduce its probe.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = save([1, 2.5, "a"], pathlib.Path(tempfile.mkdtemp()) / "x")
    >>> load(p)
    [1, 2.5, 'a']
    >>> load(p, kind=dict)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: ...x.skops holds a builtins.list, not a builtins.dict
    """
    import skops.io as sio

    path, header, data = _read(path)  # skops reads its own members and ignores the header
    subclass = _check_kind(header, kind, path)
    try:
        payload = sio.loads(data, trusted=_untrusted(data, path, (*_type_names(kind), *subclass, *trusted)))
    except ValueError:
        raise
    except Exception as exc:
        raise ValueError(f"{path}: cannot rebuild the saved {header['kind']} with this software "
                         f"({type(exc).__name__}: {exc})") from None
    obj = payload["object"]
    if "probe" in payload:
        _check_probe(obj, payload["probe"], path, header)
    return obj


class Saveable:
    """Mixin giving a fitted snakelab object ``save(path)`` and ``cls.load(path)`` through this module.

    A class names what its file's header should say in ``_persistence_manifest()`` (called by
    ``save``; raise ``NotFittedError`` there for an unfitted object) and may define
    ``_persistence_probe()`` (see ``save``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> class Note(Saveable):
    ...     def __init__(self, text): self.text = text
    ...     def _persistence_manifest(self): return {"length": len(self.text)}
    >>> path = Note("hello").save(pathlib.Path(tempfile.mkdtemp()) / "note")
    >>> path.suffix, read_header(path)["manifest"]
    ('.skops', {'length': 5})
    >>> Note.load("/nonexistent/note")
    Traceback (most recent call last):
    ...
    FileNotFoundError: no saved snakelab file at /nonexistent/note.skops
    """

    def _persistence_manifest(self) -> dict:
        return {}

    def save(self, path) -> Path:
        """Write this object to one ``.skops`` file (``snakelab.persistence.save``).

        Parameters
        ----------
        path : str or os.PathLike
            The file, with or without the ``.skops`` suffix; folders are created.

        Returns
        -------
        pathlib.Path
            The file written.

        Raises
        ------
        sklearn.exceptions.NotFittedError, TypeError
            Before ``fit`` (where the class says so); a part this module cannot store.
        """
        return save(self, path, manifest=self._persistence_manifest())

    @classmethod
    def load(cls, path, trusted=()):
        """Read an object of this class (or a subclass) that ``save`` wrote, checked.

        Parameters
        ----------
        path : str or os.PathLike
            As given to ``save`` (with or without the suffix).
        trusted : sequence of str
            Further ``module.qualname`` types to rebuild (a regressor or segmenter class of
            your own), besides those ``TRUSTED_PREFIXES`` names.

        Returns
        -------
        object
            The saved object; it reproduces the outputs of its probe exactly.

        Raises
        ------
        FileNotFoundError, ValueError
            No such file; not a saved object of this class, saved by an older snakelab (such
            as a ``.npz`` + ``.json`` pair), modified, holding a type snakelab does not load,
            or not reproducing the outputs it gave when saved.
        """
        return load(path, kind=cls, trusted=tuple(trusted))
