"""Saving and loading: exact round trips, pairs that belong together, clear errors (issue 10)."""

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import RBFInterpolator
from sklearn.exceptions import NotFittedError

from snakelab import legacy_persistence as persistence
from snakelab.estimation import ConfigurationEstimator


def smooth_problem(n, d=24, seed=0):
    rng = np.random.default_rng(seed)
    E = rng.uniform(-0.8, 0.8, (n, 3))
    A = np.random.default_rng(99).normal(size=(3, d))
    return np.tanh(E @ A), E


def frames(n_frames=80, seed=0):
    H, E = smooth_problem(3 * n_frames, seed=seed)
    H3, E3 = H.reshape(n_frames, 3, -1), E.reshape(n_frames, 3, 3)
    H3[3, 2] = np.nan
    return H3, E3


@pytest.fixture
def saved(tmp_path):
    H3, E3 = frames()
    est = ConfigurationEstimator.paper(n_components=6).fit(H3, E3)
    npz, js = est.save(tmp_path / "model")
    return est, npz, js


def rewrite_json(js: Path, edit):
    manifest = json.loads(js.read_text())
    edit(manifest)
    js.write_text(json.dumps(manifest))


# ---------------------------------------------------------------- round trips

@pytest.mark.parametrize("params", [
    {},
    {"n_components": 5, "kernel": "gaussian", "smoothing": 1e-3, "target": "sincos"},
    {"n_components": 0.9, "target": "rotation", "scaling": "standardize"},
    {"n_components": 6, "scaling": "whiten", "neighbors": 30},
    {"n_components": 6, "per_segment": True},
])
def test_save_load_gives_bit_identical_predictions(tmp_path, params):
    H3, E3 = frames()
    est = ConfigurationEstimator.paper(**params).fit(H3, E3)
    npz, js = est.save(tmp_path / "model")
    assert npz.suffix == ".npz" and js.suffix == ".json"
    manifest = json.loads(js.read_text())
    assert manifest["params"] == est.get_params()
    assert manifest["version"] == persistence.FORMAT_VERSION
    with np.load(npz, allow_pickle=False) as data:  # plain arrays, no pickled objects
        assert all(data[k].dtype != object for k in data.files)
        model_bytes = sum(data[k].nbytes for k in data.files
                          if "probe." not in k and not k.startswith("__"))
    assert est.nbytes() == model_bytes
    back = ConfigurationEstimator.load(tmp_path / "model.npz")
    assert back.get_params() == est.get_params()
    Hq = smooth_problem(3 * 30, seed=7)[0].reshape(30, 3, -1)
    Hq[0, 0] = np.nan
    np.testing.assert_array_equal(back.predict(Hq), est.predict(Hq))
    if not est.per_segment:
        np.testing.assert_array_equal(back.transform(Hq), est.transform(Hq))


def test_one_angle_models_round_trip(tmp_path):
    H, E = smooth_problem(120)
    est = ConfigurationEstimator.paper(n_components=5).fit(H, E[:, 0])
    back = ConfigurationEstimator.load(est.save(tmp_path / "one")[0])
    assert back.predict(H[:3]).shape == (3,)
    np.testing.assert_array_equal(back.predict(H), est.predict(H))


def test_the_rbf_is_saved_through_scipys_public_state():
    # issue 10: no private attributes of RBFInterpolator (_shift, _scale, _coeffs) are read
    root = Path(__file__).resolve().parents[1] / "snakelab"
    for name in ("estimation.py", "persistence.py", "lookup_table.py"):
        source = (root / name).read_text()
        assert not re.search(r"\._(shift|scale|coeffs|tree)\b", source), name
    rbf = RBFInterpolator(np.random.default_rng(0).normal(size=(30, 2)), np.arange(30.0))
    meta, arrays = persistence.rbf_state(rbf, "r.")
    back = persistence.rbf_restore(json.loads(json.dumps(meta)), arrays, "test")
    q = np.random.default_rng(1).normal(size=(10, 2))
    np.testing.assert_array_equal(back(q), rbf(q))


def test_load_refuses_a_scipy_that_restores_the_state_differently(saved, monkeypatch):
    est, npz, js = saved
    original = RBFInterpolator.__getstate__

    def reordered(self):  # a "new SciPy" whose state lists the coefficients first
        head, tail = original(self)
        return head, tail[::-1]

    monkeypatch.setattr(RBFInterpolator, "__getstate__", reordered)
    with pytest.raises(ValueError, match="restores the saved RBFInterpolator state differently"):
        ConfigurationEstimator.load(npz)


def test_load_refuses_a_scipy_that_rejects_the_state(saved, monkeypatch):
    _, npz, _ = saved

    def reject(self, state):
        raise TypeError("unexpected state layout")

    monkeypatch.setattr(RBFInterpolator, "__setstate__", reject)
    with pytest.raises(ValueError, match="cannot restore the saved RBFInterpolator state"):
        ConfigurationEstimator.load(npz)


def test_load_refuses_a_model_that_predicts_differently(saved, monkeypatch):
    _, npz, _ = saved
    original = RBFInterpolator.__call__
    monkeypatch.setattr(RBFInterpolator, "__call__", lambda self, x: original(self, x) + 1e-3)
    with pytest.raises(ValueError, match="predicts differently after loading"):
        ConfigurationEstimator.load(npz)


# ---------------------------------------------------------------- the two files as one unit

def test_a_mismatched_pair_is_refused(tmp_path):
    H3, E3 = frames()
    a = ConfigurationEstimator.paper(n_components=6).fit(H3, E3)
    b = ConfigurationEstimator.paper(n_components=6).fit(H3, -E3)
    a.save(tmp_path / "a")
    b.save(tmp_path / "b")
    shutil.copy(tmp_path / "a.npz", tmp_path / "b.npz")  # b's manifest, a's arrays
    with pytest.raises(ValueError, match="do not belong together"):
        ConfigurationEstimator.load(tmp_path / "b")


def test_edited_arrays_are_refused(saved):
    _, npz, _ = saved
    with np.load(npz, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    key = next(k for k in arrays if k.startswith("rbf.") and arrays[k].dtype == float)
    arrays[key] = arrays[key] * 1.01
    np.savez(npz, **arrays)  # same id, other numbers
    with pytest.raises(ValueError, match="was modified"):
        ConfigurationEstimator.load(npz)


def test_an_interrupted_save_never_loads_as_a_mix(saved, monkeypatch):
    est, npz, js = saved
    other = ConfigurationEstimator.paper(n_components=4).fit(*frames(seed=5))

    def disk_full(path, text):
        raise OSError("no space left on device")

    monkeypatch.setattr(persistence, "atomic_write_text", disk_full)
    with pytest.raises(OSError, match="no space"):
        other.save(npz)  # the new .npz is written, the manifest is not
    monkeypatch.undo()
    with pytest.raises(ValueError, match="do not belong together"):
        ConfigurationEstimator.load(npz)
    assert not [p for p in npz.parent.iterdir() if ".tmp" in p.name]


def test_a_payload_json_cannot_hold_writes_nothing(tmp_path):
    with pytest.raises(TypeError, match="JSON-serialisable"):
        persistence.save_model(tmp_path / "m", "Demo", {"x": object()}, {"a": np.ones(2)})
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------- tampered or mistyped manifests

@pytest.mark.parametrize("edit, match", [
    (lambda m: m["fitted"].__setitem__("n_train_", "120"), r"'n_train_' must be an integer, got '120'"),
    (lambda m: m["fitted"].pop("model"), r"'model' is missing"),
    (lambda m: m.pop("fitted"), r"'fitted' is missing"),
    (lambda m: m.__setitem__("params", [1, 2]), r"'params' must be a JSON object"),
    (lambda m: m["fitted"]["model"].__setitem__("rbf", None), r"'rbf' must be a JSON object"),
    (lambda m: m["fitted"]["model"]["pca"].__setitem__("class", "KMeans"), "class 'KMeans' cannot be restored"),
    (lambda m: m["fitted"]["model"]["pca"]["fitted"].__setitem__("__class__", {"value": 1}),
     "not a fitted attribute name"),
    (lambda m: m["fitted"]["model"]["pca"]["fitted"]["components_"].__setitem__("array", "nope"),
     "array 'nope' is missing"),
    (lambda m: m["params"].__setitem__("smoothing", -1.0), "a saved parameter fails validation: smoothing"),
    (lambda m: m["params"].__setitem__("kernel", "sinc"), "a saved parameter fails validation: kernel"),
    (lambda m: m["params"].__setitem__("colour", "red"), r"'params' do not fit ConfigurationEstimator"),
    (lambda m: m["params"].__setitem__("target", "sincos"), "cannot predict"),
    (lambda m: m["params"].__setitem__("target", "rotation"), "cannot predict"),
    (lambda m: m["params"].__setitem__("scaling", "standardize"), "'scaler' must be a JSON object"),
    (lambda m: m["fitted"].__setitem__("n_outputs_", 2), "n_outputs_=3 differs"),
    (lambda m: m.__setitem__("version", 1), "format version 1; this snakelab reads version 2"),
    (lambda m: m.__setitem__("format", "snakelab.StereoPipeline"), "is not a saved ConfigurationEstimator"),
    (lambda m: m.__setitem__("id", 7), r"'id' must be a string"),
])
def test_a_tampered_manifest_is_a_clear_value_error(saved, edit, match):
    _, npz, js = saved
    rewrite_json(js, edit)
    with pytest.raises(ValueError, match=match):
        ConfigurationEstimator.load(npz)


def test_damaged_files_are_clear_errors(saved, tmp_path):
    _, npz, js = saved
    with pytest.raises(FileNotFoundError, match="manifest"):
        ConfigurationEstimator.load(tmp_path / "missing")
    text = js.read_text()
    js.write_text(text[: len(text) // 2])
    with pytest.raises(ValueError, match="is not valid JSON"):
        ConfigurationEstimator.load(npz)
    js.write_text("[1, 2]")
    with pytest.raises(ValueError, match="must hold a JSON object"):
        ConfigurationEstimator.load(npz)
    js.write_text(text)
    npz.write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match="not a readable .npz"):
        ConfigurationEstimator.load(npz)
    npz.unlink()
    with pytest.raises(FileNotFoundError, match="has no arrays file"):
        ConfigurationEstimator.load(js)
    with pytest.raises(NotFittedError):
        ConfigurationEstimator.paper().save(tmp_path / "y")


def test_require_names_the_field():
    assert persistence.require({"a": 2}, "a", "float", "f.json") == 2.0
    assert persistence.require({"a": None}, "a", "int_or_none", "f.json") is None
    with pytest.raises(ValueError, match="'a' must be an integer, got True"):
        persistence.require({"a": True}, "a", "int", "f.json")
    with pytest.raises(ValueError, match="f.json must be a JSON object"):
        persistence.require([1], "a", "int", "f.json")
