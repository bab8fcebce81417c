"""The saving code of format 2 (.npz + .json pairs), kept until every class saves through ``persistence``.

One job: the file plumbing every saved snakelab model shares (today
``ConfigurationEstimator.save/load``; written so that ``StereoPipeline.save/load`` can
reuse it). A saved model is two files side by side:

* ``<path>.npz`` -- plain numeric arrays only, read with ``allow_pickle=False``;
* ``<path>.json`` -- the manifest: ``format`` (which class), ``version``
  (``FORMAT_VERSION``), a random ``id`` that is also stored in the ``.npz``, the
  SHA-256 ``arrays_digest`` of every array, the library versions that wrote it, and
  the caller's payload (constructor parameters, fitted scalars, where each array is).

``save_model`` prepares both files in memory first, then replaces each atomically;
``load_model`` refuses a pair that does not belong together (another save's ``.npz``,
an interrupted save, an edited array), another format or version, and unreadable or
mistyped JSON, always with a ``ValueError`` that says which file and what is wrong.
The ``require_*`` helpers read typed fields from the manifest with the same clear errors.

Fitted library objects are stored by their *public* state:

* scikit-learn estimators (``sklearn_state`` / ``sklearn_restore``): constructor
  parameters plus the public fitted attributes (names ending in ``_``), rebuilt only
  for the classes the caller allows;
* ``scipy.interpolate.RBFInterpolator`` (``rbf_state`` / ``rbf_restore``): SciPy's own
  state protocol (``__getstate__`` / ``__setstate__``, what pickling uses), encoded
  as arrays and JSON; ``rbf_restore`` checks that the restored interpolator reports the
  same state back, so a SciPy whose state layout changed is an error, not a different
  model. ``check_restored`` compares a loaded model's outputs on stored probe inputs.

The persistence protocol: a model inside another
------------------------------------------------
A fitted model class can be saved *inside* another saved model (an estimator inside a
``StereoPipeline``) when it implements one of two pairs of hooks:

* the state hooks (preferred): ``model.state() -> (payload, arrays)``, a JSON-serialisable
  payload and plain arrays, and the class method ``Class.from_state(payload, arrays,
  where) -> model``, which checks what it is given and rebuilds the model exactly (or
  raises ``ValueError`` naming ``where``);
* the file hooks: ``model.save(path) -> (npz_path, json_path)``, writing through
  ``save_model``, and the class method ``Class.load(path) -> model``, reading through
  ``load_model``.

``embed_model(model, prefix)`` returns the model's payload (or its own manifest, written
by ``save`` into a temporary folder) and its arrays renamed ``prefix + name``, for the
container's own ``save_model``; the container's manifest keeps the class
(``module.qualname``, a module of this package) beside them. ``restore_model(meta, arrays,
prefix, where)`` rebuilds the model with its class's ``from_state`` (or writes the pair back
to a temporary folder, unchanged, and calls its ``load``), so every check of that class runs.
A new estimator class plugs in by implementing either pair; nothing here or in the container
names it. The container's arrays digest covers the embedded model's arrays, so a tampered
embedded model fails the container's own load first.

Examples
--------
>>> import tempfile, pathlib
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> paths = save_model(folder / "m", "Demo", {"params": {"a": 1}}, {"w": np.arange(3.0)})
>>> [p.name for p in paths]
['m.npz', 'm.json']
>>> manifest, arrays = load_model(folder / "m", "Demo")
>>> manifest["params"], arrays["w"].tolist()
({'a': 1}, [0.0, 1.0, 2.0])
"""

from __future__ import annotations

import hashlib
import importlib
import io
import json
import re
import tempfile
import uuid
import zipfile
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np
from scipy.interpolate import RBFInterpolator
from scipy.spatial import KDTree, cKDTree

from ._files import atomic_write, atomic_write_text, json_default

__all__ = ["FORMAT_VERSION", "arrays_digest", "check_restored", "embed_model", "load_model", "model_paths",
           "rbf_restore", "rbf_state", "require", "require_array", "require_arrays", "restore_model", "save_model",
           "sklearn_restore", "sklearn_state", "software_versions"]

FORMAT_VERSION = 2
"""Version of the saved-model layout (1: snakelab <= 0.1.0 estimators, read no more)."""

_ID_KEY = "__snakelab_id__"
_RESERVED = ("format", "version", "id", "arrays_digest", "software")
_ATTRIBUTE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*_$")
_KINDS = MappingProxyType({
    "int": "an integer", "float": "a number", "str": "a string", "bool": "true or false",
    "dict": "a JSON object", "list": "a JSON list", "int_or_none": "an integer or null",
    "float_or_none": "a number or null", "str_or_none": "a string or null",
    "dict_or_none": "a JSON object or null",
})


def software_versions() -> dict:
    """Versions of the libraries whose objects a saved model holds.

    Returns
    -------
    dict
        ``{"snakelab", "numpy", "scipy", "scikit-learn"}`` -> version string.

    Examples
    --------
    >>> sorted(software_versions())
    ['numpy', 'scikit-learn', 'scipy', 'snakelab']
    """
    import scipy
    import sklearn

    from . import __version__

    return {"snakelab": __version__, "numpy": np.__version__, "scipy": scipy.__version__,
            "scikit-learn": sklearn.__version__}


def model_paths(path) -> tuple[Path, Path]:
    """The ``.npz`` and ``.json`` paths of a saved model.

    Parameters
    ----------
    path : str or os.PathLike
        With or without a ``.npz`` / ``.json`` suffix.

    Returns
    -------
    tuple of pathlib.Path
        ``(<stem>.npz, <stem>.json)``.

    Examples
    --------
    >>> [p.name for p in model_paths("models/paper.npz")]
    ['paper.npz', 'paper.json']
    """
    path = Path(path)
    stem = path.with_suffix("") if path.suffix in (".npz", ".json") else path
    return stem.with_name(stem.name + ".npz"), stem.with_name(stem.name + ".json")


def arrays_digest(arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 over every array's name, dtype, shape and bytes (sorted by name).

    Parameters
    ----------
    arrays : mapping of str to numpy.ndarray
        The arrays of a model, by name (the contents of its ``.npz``).

    Returns
    -------
    str
        64 hex digits; any change of a value, dtype, shape or name changes it.

    Examples
    --------
    >>> a = arrays_digest({"x": np.zeros(2)})
    >>> a == arrays_digest({"x": np.zeros(2)}), a == arrays_digest({"x": np.ones(2)})
    (True, False)
    """
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(json.dumps([name, a.dtype.str, list(a.shape)]).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save_model(path, kind: str, payload: dict, arrays: Mapping[str, np.ndarray]) -> tuple[Path, Path]:
    """Write ``<path>.npz`` (arrays) and ``<path>.json`` (manifest) as one unit.

    Both files are prepared in memory first (a payload that is not JSON-serialisable
    fails before anything is written), then each is written atomically (temporary file
    + rename). The shared random ``id`` and the arrays' digest make a pair from two
    different saves, or a save interrupted between the two renames, fail to load.

    Parameters
    ----------
    path : str or os.PathLike
        Where to write, with or without a suffix; the folder is created.
    kind : str
        The model's class name, stored as ``format = "snakelab.<kind>"``.
    payload : dict
        JSON-serialisable content of the manifest (numpy scalars and arrays are
        converted); must not use the keys ``format``, ``version``, ``id``,
        ``arrays_digest`` or ``software``.
    arrays : mapping of str to numpy.ndarray
        Numeric (or fixed-width string) arrays; names must not start with ``__``.

    Returns
    -------
    tuple of pathlib.Path
        ``(npz_path, json_path)``.

    Raises
    ------
    ValueError
        A reserved payload key, a reserved or object array.
    TypeError
        A payload value that JSON cannot hold.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "m"
    >>> _ = save_model(p, "Demo", {"n": 3}, {"w": np.ones(2)})
    >>> json.loads(p.with_suffix(".json").read_text())["format"]
    'snakelab.Demo'
    """
    clash = set(payload) & set(_RESERVED)
    if clash:
        raise ValueError(f"payload must not use the reserved keys {sorted(clash)}")
    arrays = {str(k): np.asarray(v) for k, v in arrays.items()}
    for name, a in arrays.items():
        if name.startswith("__"):
            raise ValueError(f"array names must not start with '__', got {name!r}")
        if a.dtype.hasobject:
            raise ValueError(f"array {name!r} holds Python objects; only numeric arrays are saved")
    uid = uuid.uuid4().hex
    manifest = {"format": f"snakelab.{kind}", "version": FORMAT_VERSION, "id": uid,
                "arrays_digest": arrays_digest(arrays), "software": software_versions(),
                **payload}
    text = json.dumps(manifest, indent=1, default=json_default, allow_nan=False)
    buffer = io.BytesIO()
    np.savez(buffer, **{_ID_KEY: np.array(uid)}, **arrays)
    data = buffer.getvalue()
    npz_path, json_path = model_paths(path)
    atomic_write(npz_path, lambda fh: fh.write(data))
    atomic_write_text(json_path, text)
    return npz_path, json_path


def load_model(path, kind: str) -> tuple[dict, dict]:
    """Read a model written by ``save_model`` and check that its two files belong together.

    Parameters
    ----------
    path : str or os.PathLike
        As given to ``save_model`` (with or without a suffix).
    kind : str
        The class name the caller expects.

    Returns
    -------
    manifest : dict
        The parsed JSON (reserved keys and the payload); ``manifest["json_path"]`` is
        added for error messages.
    arrays : dict of str to numpy.ndarray
        The arrays of the ``.npz``, by name, read into memory; their digest matches the
        manifest's ``arrays_digest``.

    Raises
    ------
    FileNotFoundError
        The manifest or the arrays file is missing.
    ValueError
        Unreadable JSON or ``.npz``, another ``format`` or ``version``, an ``id`` that
        differs between the two files, or arrays whose digest differs from the manifest's.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "m"
    >>> _ = save_model(p, "Demo", {}, {"w": np.ones(2)})
    >>> load_model(p, "Other")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: ...m.json is not a saved Other (its format is 'snakelab.Demo')
    """
    npz_path, json_path = model_paths(path)
    try:
        text = json_path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"no {kind} manifest at {json_path}") from None
    try:
        manifest = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{json_path} is not valid JSON ({exc}); the file is damaged") from None
    if not isinstance(manifest, dict):
        raise ValueError(f"{json_path} must hold a JSON object, got {type(manifest).__name__}")
    fmt = manifest.get("format")
    if fmt != f"snakelab.{kind}":
        raise ValueError(f"{json_path} is not a saved {kind} (its format is {fmt!r})")
    version = manifest.get("version")
    if version != FORMAT_VERSION:
        raise ValueError(f"{json_path} has format version {version!r}; this snakelab reads "
                         f"version {FORMAT_VERSION} only: refit the {kind} and save it again")
    where = str(json_path)
    uid = require(manifest, "id", "str", where)
    digest = require(manifest, "arrays_digest", "str", where)
    try:
        with np.load(npz_path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise FileNotFoundError(f"{json_path} has no arrays file {npz_path}") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ValueError(f"{npz_path} is not a readable .npz of plain arrays ({exc})") from None
    stored_id = arrays.pop(_ID_KEY, None)
    if stored_id is None or stored_id.shape != () or str(stored_id) != uid:
        raise ValueError(f"{npz_path} and {json_path} do not belong together (they come from "
                         "different saves, or a save was interrupted): save the model again")
    if arrays_digest(arrays) != digest:
        raise ValueError(f"the arrays in {npz_path} differ from those {json_path} was saved "
                         "with (the file was modified): save the model again")
    manifest["json_path"] = where
    return manifest, arrays


def require(mapping, key: str, kind: str, where: str):
    """A typed field of a manifest, or a ``ValueError`` that names it.

    Parameters
    ----------
    mapping : dict
        The JSON object holding the field.
    key : str
        The field's name.
    kind : str
        One of ``"int"``, ``"float"`` (an int is accepted and converted), ``"str"``,
        ``"bool"``, ``"dict"``, ``"list"``, ``"int_or_none"``, ``"float_or_none"``,
        ``"str_or_none"``, ``"dict_or_none"``.
    where : str
        Where the mapping is (file and path inside it), for the message.

    Returns
    -------
    object
        The value (a float for ``"float"``).

    Raises
    ------
    ValueError
        ``mapping`` is not a dict, the key is missing or the value has another type.

    Examples
    --------
    >>> require({"n": 3}, "n", "int", "model.json")
    3
    >>> require({"n": "3"}, "n", "int", "model.json")
    Traceback (most recent call last):
    ...
    ValueError: model.json: 'n' must be an integer, got '3'
    """
    if kind not in _KINDS:
        raise ValueError(f"kind must be one of {sorted(_KINDS)}, got {kind!r}")
    if not isinstance(mapping, dict):
        raise ValueError(f"{where} must be a JSON object, got {type(mapping).__name__}")
    if key not in mapping:
        raise ValueError(f"{where}: '{key}' is missing")
    value = mapping[key]
    base = kind.removesuffix("_or_none")
    if value is None and kind.endswith("_or_none"):
        return None
    ok = {"int": isinstance(value, int) and not isinstance(value, bool),
          "float": isinstance(value, (int, float)) and not isinstance(value, bool),
          "str": isinstance(value, str), "bool": isinstance(value, bool),
          "dict": isinstance(value, dict), "list": isinstance(value, list)}[base]
    if not ok:
        raise ValueError(f"{where}: '{key}' must be {_KINDS[kind]}, got {value!r}")
    return float(value) if base == "float" else value


def require_array(arrays: Mapping[str, np.ndarray], key: str, where: str, *,
                  ndim: int | None = None) -> np.ndarray:
    """An array of a loaded model, or a ``ValueError`` that names it.

    Parameters
    ----------
    arrays : mapping of str to numpy.ndarray
        The loaded arrays, by name (``load_model``'s second result).
    key : str
        The array's name.
    where : str
        The file, for the message.
    ndim : int or None, default None
        Required number of axes.

    Returns
    -------
    numpy.ndarray
        ``arrays[key]``, itself (not a copy).

    Raises
    ------
    ValueError
        The array is missing or has another number of axes.

    Examples
    --------
    >>> require_array({"w": np.ones((2, 3))}, "w", "m.npz", ndim=2).shape
    (2, 3)
    """
    if not isinstance(key, str) or key not in arrays:
        raise ValueError(f"{where}: array {key!r} is missing")
    a = arrays[key]
    if ndim is not None and a.ndim != ndim:
        raise ValueError(f"{where}: array {key!r} must have {ndim} axes, got shape {a.shape}")
    return a


def require_arrays(arrays: Mapping[str, np.ndarray], layout: Mapping[str, tuple], where: str,
                   prefix: str = "") -> dict:
    """Copies of several arrays of a loaded model, each of a required shape and dtype kind.

    Parameters
    ----------
    arrays : mapping of str to numpy.ndarray
        The loaded arrays (``prefix + name``).
    layout : mapping of str to (tuple of int, str)
        ``name -> (shape, kind)``, ``kind`` a ``numpy.dtype.kind`` (``"f"``, ``"i"``,
        ``"u"``, ``"b"``).
    where : str
        The file, for the message.
    prefix : str
        Prepended to each name.

    Returns
    -------
    dict of str to numpy.ndarray
        ``name -> copy`` (without the prefix).

    Raises
    ------
    ValueError
        An array missing or of another shape or kind.

    Examples
    --------
    >>> require_arrays({"m/w": np.ones((2, 3))}, {"w": ((2, 3), "f")}, "m.npz", "m/")["w"].shape
    (2, 3)
    >>> require_arrays({"w": np.ones(2)}, {"w": ((3,), "f")}, "m.npz")
    Traceback (most recent call last):
    ...
    ValueError: m.npz: w must be f-typed of shape (3,), got float64 (2,)
    """
    out = {}
    for name, (shape, kind) in layout.items():
        a = require_array(arrays, prefix + name, where)
        if a.shape != tuple(shape) or a.dtype.kind != kind:
            raise ValueError(f"{where}: {name} must be {kind}-typed of shape {tuple(shape)}, got {a.dtype} {a.shape}")
        out[name] = a.copy()
    return out


# ---------------------------------------------------------------- scikit-learn objects

def _encode_value(value, key: str, arrays: dict, where: str):
    if isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            raise ValueError(f"{where} holds an object array; it cannot be saved without pickle")
        arrays[key] = value
        return {"array": key}
    if isinstance(value, np.generic):
        value = value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return {"value": value}
    raise ValueError(f"{where} is a {type(value).__name__}; only arrays and scalars are saved")


def _decode_value(spec, arrays: Mapping, where: str):
    if isinstance(spec, dict) and set(spec) == {"array"}:
        return require_array(arrays, spec["array"], where)
    if isinstance(spec, dict) and set(spec) == {"value"}:
        value = spec["value"]
        if value is None or isinstance(value, (bool, int, float, str)):
            return value
    raise ValueError(f"{where} must be {{'array': name}} or {{'value': scalar}}, got {spec!r}")


def sklearn_state(estimator, prefix: str) -> tuple[dict, dict]:
    """Public state of a fitted scikit-learn estimator: parameters and fitted attributes.

    Parameters
    ----------
    estimator : sklearn.base.BaseEstimator
        Fitted; its parameters must be JSON scalars (no nested estimators).
    prefix : str
        Prepended to the names of its arrays.

    Returns
    -------
    meta : dict
        ``{"class", "params", "fitted"}``, JSON-serialisable.
    arrays : dict of str to numpy.ndarray
        The estimator's fitted arrays, named ``prefix + attribute`` (what ``meta``
        refers to).

    Raises
    ------
    ValueError
        A parameter or fitted attribute that is neither an array nor a scalar.

    Examples
    --------
    >>> from sklearn.preprocessing import StandardScaler
    >>> meta, arrays = sklearn_state(StandardScaler().fit([[1.0], [3.0]]), "scaler.")
    >>> meta["class"], sorted(arrays)
    ('StandardScaler', ['scaler.mean_', 'scaler.scale_', 'scaler.var_'])
    """
    name = type(estimator).__name__
    params = {}
    for k, v in estimator.get_params(deep=False).items():
        if isinstance(v, np.generic):
            v = v.item()
        if not (v is None or isinstance(v, (bool, int, float, str))):
            raise ValueError(f"{name} parameter {k}={v!r} is not a JSON scalar; cannot be saved")
        params[k] = v
    arrays: dict = {}
    fitted = {k: _encode_value(v, prefix + k, arrays, f"{name}.{k}")
              for k, v in sorted(vars(estimator).items()) if _ATTRIBUTE.match(k)}
    return {"class": name, "params": params, "fitted": fitted}, arrays


def sklearn_restore(meta, arrays: Mapping, classes: Mapping[str, type], where: str):
    """Rebuild an estimator saved by ``sklearn_state``, for the allowed classes only.

    Parameters
    ----------
    meta : dict
        ``sklearn_state``'s first result, as read from the manifest.
    arrays : mapping of str to numpy.ndarray
        The loaded arrays, by name; those ``meta`` refers to must be present.
    classes : mapping of str to type
        Class name -> class that may be rebuilt (e.g. ``{"PCA": PCA}``).
    where : str
        Where ``meta`` is, for error messages.

    Returns
    -------
    sklearn.base.BaseEstimator
        Constructed from the saved parameters, with the saved fitted attributes.

    Raises
    ------
    ValueError
        Another class, parameters the class does not take, a fitted attribute whose
        name does not end in ``_``, or a missing array.

    Examples
    --------
    >>> from sklearn.preprocessing import StandardScaler
    >>> meta, arrays = sklearn_state(StandardScaler().fit([[1.0], [3.0]]), "")
    >>> back = sklearn_restore(meta, arrays, {"StandardScaler": StandardScaler}, "demo")
    >>> back.transform([[5.0]]).tolist()
    [[3.0]]
    """
    name = require(meta, "class", "str", where)
    if name not in classes:
        raise ValueError(f"{where}: class {name!r} cannot be restored here (allowed: "
                         f"{sorted(classes)})")
    params = require(meta, "params", "dict", where)
    try:
        estimator = classes[name](**params)
    except TypeError as exc:
        raise ValueError(f"{where}: parameters {sorted(params)} do not fit {name} ({exc})") from None
    fitted = require(meta, "fitted", "dict", where)
    if not fitted:
        raise ValueError(f"{where}: no fitted attributes for {name}")
    for k, spec in fitted.items():
        if not isinstance(k, str) or not _ATTRIBUTE.match(k):
            raise ValueError(f"{where}: {k!r} is not a fitted attribute name (word ending in '_')")
        setattr(estimator, k, _decode_value(spec, arrays, f"{where}.{k}"))
    return estimator


# ---------------------------------------------------------------- RBFInterpolator

_TREES = MappingProxyType({"KDTree": KDTree, "cKDTree": cKDTree})


def _encode_state(obj, key: str, arrays: dict):
    """One component of ``RBFInterpolator.__getstate__()`` as JSON, its arrays into ``arrays``."""
    if isinstance(obj, np.ndarray):
        if obj.dtype.hasobject:
            raise ValueError(f"RBFInterpolator state {key} is an object array")
        arrays[key] = obj
        return {"array": key}
    if isinstance(obj, type) and issubclass(obj, np.generic):
        return {"scalar_type": np.dtype(obj).str}
    if isinstance(obj, np.dtype):
        return {"dtype": obj.str}
    if isinstance(obj, np.generic):
        return {"scalar": obj.item(), "dtype": obj.dtype.str}
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return {"value": obj}
    if isinstance(obj, tuple):
        return {"tuple": [_encode_state(v, f"{key}.{i}", arrays) for i, v in enumerate(obj)]}
    if type(obj).__name__ in _TREES and isinstance(obj, _TREES[type(obj).__name__]):
        arrays[f"{key}.data"] = np.asarray(obj.data)
        arrays[f"{key}.indices"] = np.asarray(obj.indices)
        return {"tree": type(obj).__name__, "key": key, "leafsize": int(obj.leafsize)}
    raise ValueError(f"RBFInterpolator state {key} is a {type(obj).__name__}, which this "
                     "snakelab cannot save without pickle")


def _decode_state(spec, arrays: Mapping, where: str):
    if not isinstance(spec, dict) or len(spec) == 0:
        raise ValueError(f"{where}: bad RBF state entry {spec!r}")
    if set(spec) == {"array"}:
        return require_array(arrays, spec["array"], where)
    if set(spec) == {"scalar_type"}:
        return np.dtype(require(spec, "scalar_type", "str", where)).type
    if set(spec) == {"dtype"}:
        return np.dtype(require(spec, "dtype", "str", where))
    if set(spec) == {"scalar", "dtype"}:
        return np.dtype(require(spec, "dtype", "str", where)).type(spec["scalar"])
    if set(spec) == {"value"}:
        value = spec["value"]
        if value is None or isinstance(value, (bool, int, float, str)):
            return value
    if set(spec) == {"tuple"}:
        items = require(spec, "tuple", "list", where)
        return tuple(_decode_state(v, arrays, f"{where}[{i}]") for i, v in enumerate(items))
    if set(spec) == {"tree", "key", "leafsize"}:
        cls = _TREES.get(spec["tree"])
        key = require(spec, "key", "str", where)
        if cls is None:
            raise ValueError(f"{where}: unknown tree class {spec['tree']!r}")
        data = require_array(arrays, f"{key}.data", where, ndim=2)
        tree = cls(data, leafsize=require(spec, "leafsize", "int", where))
        if not np.array_equal(tree.indices, require_array(arrays, f"{key}.indices", where)):
            raise ValueError(f"{where}: the rebuilt {cls.__name__} differs from the saved one")
        return tree
    raise ValueError(f"{where}: bad RBF state entry {spec!r}")


def _same_state(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.dtype == b.dtype
                and a.shape == b.shape and np.array_equal(a, b, equal_nan=True))
    if isinstance(a, tuple) or isinstance(b, tuple):
        return (isinstance(a, tuple) and isinstance(b, tuple) and len(a) == len(b)
                and all(_same_state(x, y) for x, y in zip(a, b, strict=True)))
    if isinstance(a, (KDTree, cKDTree)) or isinstance(b, (KDTree, cKDTree)):
        return (type(a) is type(b) and np.array_equal(a.data, b.data)
                and np.array_equal(a.indices, b.indices))
    return type(a) is type(b) and a == b


def rbf_state(rbf: RBFInterpolator, prefix: str) -> tuple[dict, dict]:
    """SciPy's public state of a fitted ``RBFInterpolator`` as JSON and arrays.

    The state is what ``rbf.__getstate__()`` returns (pickling's protocol): nodes,
    values, kernel, shape parameter, smoothing, polynomial powers and the solved
    coefficients (or the KD-tree for ``neighbors=``), so nothing is re-solved on load.

    Parameters
    ----------
    rbf : scipy.interpolate.RBFInterpolator
        Fitted.
    prefix : str
        Prepended to the names of its arrays.

    Returns
    -------
    meta : dict
        ``{"state": ...}``, JSON-serialisable.
    arrays : dict of str to numpy.ndarray
        The state's arrays (nodes, values, coefficients, KD-tree data), named
        ``prefix + "state." + position``.

    Raises
    ------
    ValueError
        The state holds something other than arrays, scalars, dtypes, tuples and KD-trees.

    Examples
    --------
    >>> rbf = RBFInterpolator(np.arange(4.0)[:, None], np.arange(4.0) ** 2)
    >>> meta, arrays = rbf_state(rbf, "rbf.")
    >>> back = rbf_restore(meta, arrays, "demo")
    >>> bool(np.array_equal(back([[1.5]]), rbf([[1.5]])))
    True
    """
    arrays: dict = {}
    return {"state": _encode_state(rbf.__getstate__(), f"{prefix}state", arrays)}, arrays


def rbf_restore(meta, arrays: Mapping, where: str) -> RBFInterpolator:
    """Rebuild an ``RBFInterpolator`` saved by ``rbf_state``, exactly or not at all.

    The decoded state goes through ``RBFInterpolator.__setstate__``; the interpolator
    must then report the same state back through ``__getstate__``. A SciPy whose state
    layout differs from the one that saved the model fails here with a ``ValueError``
    instead of returning an interpolator that predicts something else.

    Parameters
    ----------
    meta : dict
        ``rbf_state``'s first result, as read from the manifest.
    arrays : mapping of str to numpy.ndarray
        The loaded arrays, by name; those ``meta`` refers to must be present.
    where : str
        Where ``meta`` is, for error messages.

    Returns
    -------
    scipy.interpolate.RBFInterpolator
        The fitted interpolator, in the saved state (its coefficients are not re-solved).

    Raises
    ------
    ValueError
        A malformed entry, a state this SciPy does not accept, or one it does not
        report back unchanged.

    Examples
    --------
    >>> rbf_restore({"state": {"value": 1}}, {}, "demo")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: demo: this SciPy cannot restore the saved RBFInterpolator state (...); refit ...
    """
    state = _decode_state(require(meta, "state", "dict", where), arrays, where)
    rbf = RBFInterpolator.__new__(RBFInterpolator)
    try:
        rbf.__setstate__(state)
        back = rbf.__getstate__()
    except Exception as exc:  # any failure of SciPy's protocol is "cannot restore"
        raise ValueError(f"{where}: this SciPy cannot restore the saved RBFInterpolator state "
                         f"({type(exc).__name__}: {exc}); refit the model or use the SciPy "
                         "that saved it") from None
    if not _same_state(back, state):
        raise ValueError(f"{where}: this SciPy restores the saved RBFInterpolator state "
                         "differently; refit the model or use the SciPy that saved it")
    return rbf


def check_restored(actual, expected, what: str, rtol: float = 1e-9) -> None:
    """Require a loaded model's outputs on stored probe inputs to match the saved ones.

    Parameters
    ----------
    actual : array_like
        The loaded model's outputs.
    expected : array_like
        The outputs stored when the model was saved.
    what : str
        The model and file, for the message.
    rtol : float, default 1e-9
        Allowed difference relative to ``1 + max |expected|`` (round-off of another
        BLAS; a different model differs by far more).

    Raises
    ------
    ValueError
        Different shapes or values.

    Examples
    --------
    >>> check_restored(np.ones(3), np.ones(3), "demo")
    >>> check_restored(np.ones(3), np.zeros(3), "demo")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: demo predicts differently after loading (largest difference 1); ...
    """
    actual = np.asarray(actual, dtype=float)
    expected = np.asarray(expected, dtype=float)
    if actual.shape != expected.shape:
        raise ValueError(f"{what} gives outputs of shape {actual.shape} after loading, "
                         f"{expected.shape} when saved; the model cannot be restored exactly")
    scale = 1.0 + (float(np.nanmax(np.abs(expected))) if np.any(np.isfinite(expected)) else 0.0)
    if not np.allclose(actual, expected, rtol=0.0, atol=rtol * scale, equal_nan=True):
        diff = float(np.nanmax(np.abs(actual - expected))) if np.any(np.isfinite(actual)) else np.nan
        raise ValueError(f"{what} predicts differently after loading (largest difference "
                         f"{diff:.3g}); the saved model cannot be restored exactly with this "
                         "software: refit it")


# ---------------------------------------------------------------- a model inside another

_CLASS_PATH = re.compile(r"^snakelab(\.[A-Za-z_][A-Za-z0-9_]*)+$")


def _class_path(model) -> str:
    cls = type(model)
    return f"{cls.__module__}.{cls.__qualname__}"


def _hooks(cls) -> str | None:
    """Which persistence hooks a model class has: "state", "file" or None."""
    if callable(getattr(cls, "state", None)) and callable(getattr(cls, "from_state", None)):
        return "state"
    if callable(getattr(cls, "save", None)) and callable(getattr(cls, "load", None)):
        return "file"
    return None


def embed_model(model, prefix: str) -> tuple[dict, dict]:
    """A fitted model's own saved form, to store inside another model's files.

    Parameters
    ----------
    model : object
        A fitted model whose class implements the persistence protocol (``state`` /
        ``from_state``, or ``save`` / ``load``; see the module docstring), defined in a
        module of this package.
    prefix : str
        Prepended to the names of its arrays (e.g. ``"estimator/"``).

    Returns
    -------
    meta : dict
        ``{"class": "snakelab.<module>.<Class>", "payload": {...}}`` (state hooks) or
        ``{"class": ..., "manifest": {...}}`` (the manifest ``save`` wrote),
        JSON-serialisable.
    arrays : dict of str to numpy.ndarray
        Its arrays, named ``prefix + name``.

    Raises
    ------
    TypeError
        A model without the protocol, or of a class outside this package.

    Examples
    --------
    >>> from snakelab.estimation import ConfigurationEstimator
    >>> rng = np.random.default_rng(0)
    >>> est = ConfigurationEstimator(n_components=2).fit(rng.normal(size=(20, 4)),
    ...                                                  rng.normal(size=(20, 3)))
    >>> meta, arrays = embed_model(est, "estimator/")
    >>> meta["class"], all(k.startswith("estimator/") for k in arrays)
    ('snakelab.estimation.ConfigurationEstimator', True)
    >>> back = restore_model(meta, arrays, "estimator/", "demo")
    >>> bool(np.array_equal(back.predict(np.ones((1, 4))), est.predict(np.ones((1, 4)))))
    True
    """
    path = _class_path(model)
    hooks = _hooks(type(model))
    if hooks is None:
        raise TypeError(f"{type(model).__name__} cannot be saved inside another model: it needs "
                        "state() and a class method from_state(payload, arrays, where), or save(path) "
                        "and a class method load(path) (snakelab.persistence protocol)")
    if not _CLASS_PATH.match(path):
        raise TypeError(f"only models of snakelab's own classes can be saved inside another model, got {path}")
    if hooks == "state":
        payload, own = model.state()
        return {"class": path, "payload": payload}, {prefix + k: np.asarray(v) for k, v in own.items()}
    with tempfile.TemporaryDirectory(prefix="snakelab-embed-") as tmp:
        npz_path, json_path = model_paths(model.save(Path(tmp) / "model")[0])
        manifest = json.loads(json_path.read_text(encoding="utf-8"))
        with np.load(npz_path, allow_pickle=False) as data:
            arrays = {prefix + k: data[k] for k in data.files if k != _ID_KEY}  # the id: in the manifest
    return {"class": path, "manifest": manifest}, arrays


def restore_model(meta, arrays: Mapping, prefix: str, where: str):
    """Rebuild a model stored by ``embed_model`` with its own class's ``load``.

    Parameters
    ----------
    meta : dict
        ``embed_model``'s first result, as read from the container's manifest.
    arrays : mapping of str to numpy.ndarray
        The container's arrays; those named ``prefix + ...`` are the model's.
    prefix : str
        As given to ``embed_model``.
    where : str
        Where ``meta`` is, for error messages.

    Returns
    -------
    object
        The model, as its class's ``load`` returns it (every check of that class passed).

    Raises
    ------
    ValueError
        A class path outside this package, a class that does not exist or lacks
        ``load``, a malformed manifest, or whatever the class's ``load`` refuses.

    Examples
    --------
    >>> restore_model({"class": "os.system", "manifest": {}}, {}, "", "demo")
    Traceback (most recent call last):
    ...
    ValueError: demo: 'os.system' is not a class of snakelab; refusing to load it
    """
    path = require(meta, "class", "str", where)
    if not _CLASS_PATH.match(path):
        raise ValueError(f"{where}: {path!r} is not a class of snakelab; refusing to load it")
    module_name, _, name = path.rpartition(".")
    try:
        cls = getattr(importlib.import_module(module_name), name)
    except (ImportError, AttributeError):
        raise ValueError(f"{where}: this snakelab has no class {path} (saved by another version?)") from None
    hooks = _hooks(cls) if isinstance(cls, type) else None
    own = {k[len(prefix):]: np.asarray(v) for k, v in arrays.items() if k.startswith(prefix)}
    if "payload" in meta:
        if hooks != "state":
            raise ValueError(f"{where}: {path} has no from_state(payload, arrays, where) to rebuild it with")
        try:
            return cls.from_state(require(meta, "payload", "dict", where), own, "its state")
        except ValueError as exc:
            raise ValueError(f"{where}: the embedded {name} cannot be restored: {exc}") from None
    manifest = require(meta, "manifest", "dict", where)
    if hooks is None or not callable(getattr(cls, "load", None)):
        raise ValueError(f"{where}: {path} is not a model class with load(path)")
    uid = require(manifest, "id", "str", where)
    buffer = io.BytesIO()
    np.savez(buffer, **{_ID_KEY: np.array(uid)}, **own)
    text = json.dumps(manifest, indent=1, allow_nan=False)
    with tempfile.TemporaryDirectory(prefix="snakelab-embed-") as tmp:
        npz_path, json_path = model_paths(Path(tmp) / "model")
        npz_path.write_bytes(buffer.getvalue())
        json_path.write_text(text, encoding="utf-8")
        try:
            return cls.load(npz_path)
        except (ValueError, FileNotFoundError) as exc:
            message = str(exc).replace(str(json_path), "its manifest").replace(str(npz_path), "its arrays")
            raise ValueError(f"{where}: the embedded {name} cannot be restored: {message}") from None
