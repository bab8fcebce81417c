"""snakelab.persistence: one file per saved object, atomic, checked, refused when it cannot be right."""

import json
import os
import threading
import zipfile
from types import MappingProxyType

import numpy as np
import pytest
from sklearn.decomposition import PCA
from sklearn.neighbors import KNeighborsRegressor

from snakelab import persistence


class Doubler:
    """A tiny model with a probe: ``predict`` doubles its input times ``gain``."""

    def __init__(self, gain=2.0):
        self.gain = gain

    def predict(self, X):
        return np.asarray(X) * self.gain

    def _persistence_probe(self):
        X = np.arange(4.0)
        return {"method": "predict", "args": (X,), "expected": self.predict(X)}


def _rewrite(path, edit):
    """Rewrite the archive at ``path`` with ``edit(name, bytes) -> bytes`` applied to each member."""
    with zipfile.ZipFile(path) as z:
        members = {n: z.read(n) for n in z.namelist()}
    with zipfile.ZipFile(path, "w") as z:
        for name, data in members.items():
            z.writestr(name, edit(name, data))


def test_round_trip_of_a_fitted_scikit_learn_model_is_bit_identical(tmp_path):
    rng = np.random.default_rng(0)
    X, y = rng.normal(size=(50, 4)), rng.normal(size=(50, 3))
    for model in (PCA(3).fit(X), KNeighborsRegressor(3).fit(X, y)):
        path = persistence.save(model, tmp_path / type(model).__name__)
        back = persistence.load(path, kind=type(model))
        out = back.transform(X) if isinstance(model, PCA) else back.predict(X)
        ref = model.transform(X) if isinstance(model, PCA) else model.predict(X)
        np.testing.assert_array_equal(out, ref)
        assert back.get_params() == model.get_params()


def test_one_file_with_the_suffix_and_a_readable_header(tmp_path):
    path = persistence.save({"a": np.arange(3)}, tmp_path / "sub" / "x", manifest={"n": 3, "name": "demo"})
    assert path == tmp_path / "sub" / "x.skops"
    assert sorted(p.name for p in path.parent.iterdir()) == ["x.skops"]
    header = persistence.read_header(path)
    assert header["format"] == "snakelab" and header["version"] == persistence.FORMAT_VERSION
    assert header["manifest"] == {"n": 3, "name": "demo"}
    assert header["kind"] == "builtins.dict"
    assert set(header["software"]) >= {"snakelab", "numpy", "scipy", "scikit-learn", "skops"}
    # the archive is a skops file: skops itself can read it
    import skops.io as sio
    assert sio.load(path, trusted=[])["object"]["a"].tolist() == [0, 1, 2]


def test_the_probe_is_stored_and_replayed_on_load(tmp_path):
    import skops.io as sio

    path = persistence.save(Doubler(3.0), tmp_path / "d")
    raw = sio.load(path, trusted=sio.get_untrusted_types(file=path))
    assert raw["probe"]["method"] == "predict"
    np.testing.assert_array_equal(raw["probe"]["expected"], [0.0, 3.0, 6.0, 9.0])
    assert persistence.load(path, kind=Doubler).gain == 3.0


def test_a_model_that_no_longer_reproduces_its_probe_is_refused(tmp_path, monkeypatch):
    path = persistence.save(Doubler(3.0), tmp_path / "d")
    monkeypatch.setattr(Doubler, "predict", lambda self, X: np.asarray(X) * self.gain + 1e-12)
    with pytest.raises(ValueError, match="does not reproduce the outputs it gave when saved"):
        persistence.load(path, kind=Doubler)
    monkeypatch.setattr(Doubler, "predict", lambda self, X: 1 / 0)
    with pytest.raises(ValueError, match="cannot run its probe"):
        persistence.load(path, trusted=["test_persistence.Doubler"])


@pytest.mark.parametrize("member", ["schema.json", "npy"])
def test_an_edited_parameter_or_array_is_found_by_the_digest(tmp_path, member):
    path = persistence.save({"sigma": 1.0, "w": np.arange(5.0)}, tmp_path / "m")

    def edit(name, data):
        if member == "schema.json" and name == "schema.json":
            return data.replace(b"1.0", b"2.0")
        if member == "npy" and name.endswith(".npy"):
            return data[:-8] + np.float64(99.0).tobytes()
        return data
    _rewrite(path, edit)
    with pytest.raises(ValueError, match="was modified after it was saved"):
        persistence.load(path)


def test_an_edited_manifest_is_found_by_the_digest(tmp_path):
    path = persistence.save({"w": 1}, tmp_path / "m", manifest={"max_novelty": 2.0})

    def edit(name, data):
        if name == persistence.HEADER:
            header = json.loads(data)
            header["manifest"]["max_novelty"] = 1000.0
            return json.dumps(header).encode()
        return data
    _rewrite(path, edit)
    with pytest.raises(ValueError, match="was modified after it was saved"):
        persistence.read_header(path)


def test_older_and_other_versions_are_refused_with_what_to_do(tmp_path):
    (tmp_path / "old.json").write_text(json.dumps({"format": "snakelab.StereoPipeline", "version": 2}))
    np.savez(tmp_path / "old.npz", w=np.ones(2))
    for name in ("old", "old.json", "old.npz", "old.skops"):
        with pytest.raises(ValueError, match=r"older snakelab \(a \.npz \+ \.json pair, format 2\).*fit the model"):
            persistence.load(tmp_path / name)
    path = persistence.save([1], tmp_path / "v")

    def older(name, data):
        if name == persistence.HEADER:
            header = json.loads(data)
            header["version"] = persistence.FORMAT_VERSION - 1
            return json.dumps(header).encode()
        return data
    _rewrite(path, older)
    with pytest.raises(ValueError, match="saved by an older snakelab .*fit the model again and save it"):
        persistence.load(path)


def test_not_a_snakelab_file(tmp_path):
    (tmp_path / "a.skops").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="is not a readable snakelab file"):
        persistence.load(tmp_path / "a.skops")
    with zipfile.ZipFile(tmp_path / "b.skops", "w") as z:
        z.writestr("schema.json", "{}")
    with pytest.raises(ValueError, match="has no snakelab.json"):
        persistence.load(tmp_path / "b")
    with pytest.raises(FileNotFoundError, match="no saved snakelab file at .*c.skops"):
        persistence.load(tmp_path / "c")


def test_another_class_than_expected_is_refused(tmp_path):
    path = persistence.save(PCA(), tmp_path / "p")
    with pytest.raises(ValueError, match=r"holds a sklearn.decomposition._pca.PCA, not a .*KNeighborsRegressor"):
        persistence.load(path, kind=KNeighborsRegressor)
    assert isinstance(persistence.load(path, kind=(KNeighborsRegressor, PCA)), PCA)


def test_a_type_snakelab_does_not_load_is_refused(tmp_path):
    path = persistence.save({"f": os.getcwd}, tmp_path / "f")
    with pytest.raises(ValueError, match=r"types snakelab does not load: \['posix.getcwd'\]"):
        persistence.load(path)
    assert persistence.load(path, trusted=["posix.getcwd"])["f"] is os.getcwd


def test_an_object_skops_cannot_store_is_a_type_error_and_writes_nothing(tmp_path):
    with pytest.raises(TypeError, match="cannot save a dict: .*mappingproxy"):
        persistence.save({"options": MappingProxyType({"a": 1})}, tmp_path / "x")
    assert not list(tmp_path.iterdir())
    with pytest.raises(TypeError):
        persistence.save([1], tmp_path / "y", manifest={"bad": object()})
    assert not list(tmp_path.iterdir())


def test_a_failed_save_leaves_the_previous_file_loadable(tmp_path, monkeypatch):
    path = persistence.save({"v": 1}, tmp_path / "m")

    def full_disk(fd):  # the disk fills up: the data cannot be flushed to it
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(os, "fsync", full_disk)
    with pytest.raises(OSError, match="No space left"):
        persistence.save({"v": 2}, path)
    monkeypatch.undo()
    assert persistence.load(path) == {"v": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.skops"]  # no temporary file left


def test_concurrent_saves_to_one_path_always_leave_a_loadable_file(tmp_path):
    path = tmp_path / "m.skops"
    rng = np.random.default_rng(0)
    models = [{"w": rng.normal(size=2000), "i": i} for i in range(2)]
    for _ in range(15):
        threads = [threading.Thread(target=persistence.save, args=(m, path)) for m in models]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        back = persistence.load(path)
        assert back["i"] in (0, 1)
        np.testing.assert_array_equal(back["w"], models[back["i"]]["w"])


def test_model_path_refuses_a_blank_name():
    with pytest.raises(ValueError, match="path must name a file"):
        persistence.model_path(" ")


def test_a_base_class_loads_snakelab_subclasses_but_not_foreign_ones(tmp_path):
    from snakelab.estimation import ConfigurationEstimator, PooledRegressor
    from snakelab.lookup_table import LookupTableEstimator

    rng = np.random.default_rng(0)
    H, E = rng.normal(size=(30, 1, 4)), rng.normal(scale=0.3, size=(30, 1, 3))
    paper = ConfigurationEstimator.paper(n_components=3).fit(H, E)
    path = persistence.save(paper, tmp_path / "paper")
    back = persistence.load(path, kind=ConfigurationEstimator)  # a registered virtual subclass
    assert type(back) is type(paper)
    np.testing.assert_array_equal(back.predict(H), paper.predict(H))
    with pytest.raises(ValueError, match="not a snakelab.lookup_table.LookupTableEstimator"):
        persistence.load(path, kind=LookupTableEstimator)
    knn = PooledRegressor(KNeighborsRegressor(n_neighbors=3)).fit(H, E)
    path = persistence.save(knn.regressor_, tmp_path / "knn")  # a foreign class is matched exactly
    with pytest.raises(ValueError, match="holds a sklearn.neighbors"):
        persistence.load(path, kind=PCA)
