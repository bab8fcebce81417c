"""Tests of StereoPipeline.save/load and the persistence protocol of a model inside another:
.npz + JSON, no pickle, versioned; a tampered or foreign file is a clear error; the loaded
pipeline predicts bit-identically."""

import json
import zipfile

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

from snakelab import legacy_persistence as persistence
from snakelab.camera import StereoRig
from snakelab.dataset import sample_workspace
from snakelab.estimation import ConfigurationEstimator
from snakelab.pipeline import InputModel, StereoPipeline
from snakelab.render import Clutter, render_shape, render_stereo
from snakelab.robot import Robot

ROBOT = Robot()
RIG = StereoRig.default()


@pytest.fixture(scope="module")
def data():
    configs = sample_workspace(50, np.random.default_rng(2))
    frames = render_stereo(ROBOT, RIG, configs, rng=2, background="bench", noise_sigma=3.0)
    test = [render_shape(ROBOT, RIG, ROBOT.shape(c), rng=9, clutter=Clutter(n_objects=2, n_near_marker=1),
                         occluder="random") for c in configs[40:]]
    return frames, ROBOT.euler_targets(configs), test


@pytest.fixture(scope="module")
def pipe(data):
    frames, E, _ = data
    return StereoPipeline(estimator=ConfigurationEstimator(n_components=5), roi="auto").fit(
        [f.left for f in frames[:40]], [f.right for f in frames[:40]], E[:40])


@pytest.fixture(scope="module")
def saved(pipe, tmp_path_factory):
    return pipe.save(tmp_path_factory.mktemp("model") / "pipeline")


def _pairs(frames):
    return [f.left for f in frames], [f.right for f in frames]


def test_the_loaded_pipeline_predicts_bit_identically(pipe, saved, data):
    frames, _, test = data
    back = StereoPipeline.load(saved[0])
    for batch in (frames[40:], test):
        L, R = _pairs(batch)
        a, b = pipe.predict_many(L, R), back.predict_many(L, R)
        np.testing.assert_array_equal(a, b)  # NaN rows (hidden, not trusted) included
        np.testing.assert_array_equal(pipe.descriptors_many(L, R), back.descriptors_many(L, R))
    np.testing.assert_array_equal(back.predict(test[0].left, test[0].right), pipe.predict(test[0].left, test[0].right))
    assert np.isnan(pipe.predict_many(*_pairs(test))).any()  # the test frames do exercise the NaN path


def test_everything_fitted_round_trips(pipe, saved):
    back = StereoPipeline.load(saved[1])  # either file names the pair
    assert back.image_size_ == pipe.image_size_ and back.roi_ == pipe.roi_
    assert back.n_segments_ == 3 and back.n_train_frames_ == 40
    assert back.n_invisible_train_ == pipe.n_invisible_train_
    for name in ("label_lut_", "cluster_lut_", "cluster_centers_", "cluster_segment_", "channel_means_"):
        np.testing.assert_array_equal(getattr(back.segmenter_, name), getattr(pipe.segmenter_, name))
    a, b = pipe.input_model_, back.input_model_
    for name in ("min_area", "base_point", "base_tolerance", "adjacent", "gap_tolerance", "disparity_sign"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name))
    for x, y in zip(a.references + a.reference_spread, b.references + b.reference_spread, strict=True):
        np.testing.assert_array_equal(x, y)
    assert (b.n_frames, b.order_test, b.max_novelty) == (a.n_frames, a.order_test, a.max_novelty)
    params = {k: v for k, v in pipe.get_params().items() if not k.startswith("estimator")}
    got = {k: v for k, v in back.get_params().items() if not k.startswith("estimator")}
    assert got == params
    assert isinstance(back.estimator, ConfigurationEstimator) and back.estimator.get_params() == \
        pipe.estimator.get_params()
    assert not hasattr(back.estimator, "pca_")  # the parameter is an unfitted copy


def test_the_files_hold_no_pickle_and_a_format_version(saved):
    npz, js = saved
    manifest = json.loads(js.read_text())
    assert manifest["format"] == "snakelab.StereoPipeline" and manifest["version"] == persistence.FORMAT_VERSION
    assert manifest["estimator"]["class"] == "snakelab.estimation.ConfigurationEstimator"
    embedded = manifest["estimator"]
    if hasattr(ConfigurationEstimator, "from_state"):  # saved by its state hooks
        assert embedded["payload"]["params"] == ConfigurationEstimator(n_components=5).get_params()
    else:  # saved by its own save()
        assert embedded["manifest"]["format"] == "snakelab.ConfigurationEstimator"
    with np.load(npz, allow_pickle=False) as data:  # plain arrays only
        names = data.files
        assert all(data[k].dtype != object for k in names)
    assert any(k.startswith("estimator/") for k in names) and "segmenter/label_lut_" in names


def _copy(saved, tmp_path):
    npz, js = saved
    a, b = tmp_path / "copy.npz", tmp_path / "copy.json"
    a.write_bytes(npz.read_bytes())
    b.write_text(js.read_text())
    return a, b


def test_another_version_is_a_clear_error(saved, tmp_path):
    npz, js = _copy(saved, tmp_path)
    manifest = json.loads(js.read_text())
    js.write_text(json.dumps({**manifest, "version": 99}))
    with pytest.raises(ValueError, match="has format version 99; this snakelab reads version 2 only"):
        StereoPipeline.load(npz)


def test_a_tampered_array_file_is_a_clear_error(saved, tmp_path):
    npz, js = _copy(saved, tmp_path)
    with np.load(npz, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["segmenter/label_lut_"] = np.zeros_like(arrays["segmenter/label_lut_"])
    np.savez(npz, **arrays)
    with pytest.raises(ValueError, match="differ from those .* was saved with"):
        StereoPipeline.load(npz)
    npz.write_bytes(b"garbage")
    with pytest.raises(ValueError, match="is not a readable .npz"):
        StereoPipeline.load(npz)


def _embedded(manifest):
    """The embedded estimator's own JSON: its state payload, or the manifest its save() wrote."""
    est = manifest["estimator"]
    return est["payload"] if "payload" in est else est["manifest"]


@pytest.mark.parametrize("edit, message", [
    (lambda m: m["params"].update(n_bins=0), "saved parameters fail validation"),
    (lambda m: m["params"].update(nonsense=1), "saved parameters fail validation"),
    (lambda m: m["fitted"].update(image_size_=[320, 240]), "disagree on the number of segments or the image size"),
    (lambda m: m["estimator"].update({"class": "os.path.join"}), "is not a class of snakelab"),
    (lambda m: m["estimator"].update({"class": "snakelab.estimation.Nothing"}), "has no class"),
    (lambda m: _embedded(m).update(fitted={}), "embedded ConfigurationEstimator cannot be restored"),
    (lambda m: m.pop("input_model"), "'input_model' is missing"),
])
def test_an_edited_manifest_is_a_clear_error(saved, tmp_path, edit, message):
    npz, js = _copy(saved, tmp_path)
    manifest = json.loads(js.read_text())
    edit(manifest)
    js.write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match=message):
        StereoPipeline.load(npz)


def test_a_tampered_embedded_estimator_fails_its_own_checks():
    rng = np.random.default_rng(0)
    est = ConfigurationEstimator(n_components=2).fit(rng.normal(size=(20, 4)), rng.normal(size=(20, 3)))
    meta, arrays = persistence.embed_model(est, "e/")
    key = next(k for k in arrays if k.endswith("probe.Y"))  # the outputs it must reproduce
    arrays[key] = arrays[key] + 1.0
    with pytest.raises(ValueError, match="embedded ConfigurationEstimator cannot be restored"):
        persistence.restore_model(meta, arrays, "e/", "container.json")


def test_the_protocol_refuses_models_without_it():
    with pytest.raises(TypeError, match=r"needs state\(\) and a class method from_state.*or save\(path\)"):
        persistence.embed_model(object(), "x/")

    class Foreign:
        def save(self, path):
            raise AssertionError("never called")

        @classmethod
        def load(cls, path):
            raise AssertionError("never called")

    with pytest.raises(TypeError, match="only models of snakelab's own classes"):
        persistence.embed_model(Foreign(), "x/")


def test_the_state_hooks_are_preferred_when_the_class_has_them(monkeypatch):
    calls = []

    def state(self):
        calls.append("state")
        return {"n": 1}, {"w": np.arange(3.0)}

    def from_state(cls, payload, arrays, where):
        calls.append(("from_state", payload, sorted(arrays)))
        if arrays["w"][0] != 0.0:
            raise ValueError(f"{where}: w was changed")
        return "rebuilt"

    monkeypatch.setattr(ConfigurationEstimator, "state", state, raising=False)
    monkeypatch.setattr(ConfigurationEstimator, "from_state", classmethod(from_state), raising=False)
    meta, arrays = persistence.embed_model(ConfigurationEstimator(), "estimator/")
    assert meta == {"class": "snakelab.estimation.ConfigurationEstimator", "payload": {"n": 1}}
    assert list(arrays) == ["estimator/w"]
    assert persistence.restore_model(meta, arrays, "estimator/", "demo") == "rebuilt"
    assert calls == ["state", ("from_state", {"n": 1}, ["w"])]
    arrays["estimator/w"] = arrays["estimator/w"] + 1
    with pytest.raises(ValueError, match="demo: the embedded ConfigurationEstimator cannot be restored: its state: w"):
        persistence.restore_model(meta, arrays, "estimator/", "demo")


def test_saving_needs_a_fitted_pipeline_and_loading_an_existing_file(tmp_path):
    with pytest.raises(NotFittedError):
        StereoPipeline().save(tmp_path / "p")
    with pytest.raises(FileNotFoundError, match="no StereoPipeline manifest"):
        StereoPipeline.load(tmp_path / "p")
    rng = np.random.default_rng(0)
    est = ConfigurationEstimator(n_components=2).fit(rng.normal(size=(20, 4)), rng.normal(size=(20, 3)))
    est.save(tmp_path / "est")
    with pytest.raises(ValueError, match="is not a saved StereoPipeline"):
        StereoPipeline.load(tmp_path / "est")


def test_a_pipeline_with_the_default_estimator_keeps_none(data, tmp_path):
    frames, E, _ = data
    pipe = StereoPipeline(max_novelty=None).fit(*_pairs(frames[:30]), E[:30])
    npz, js = pipe.save(tmp_path / "p")
    back = StereoPipeline.load(npz)
    assert back.estimator is None and back.max_novelty is None and back.input_model_.reference_spread == ()
    np.testing.assert_array_equal(back.predict_many(*_pairs(frames[40:])), pipe.predict_many(*_pairs(frames[40:])))
    # the default estimator (issue 15's cascade) travels through its own state hooks
    assert "payload" in json.loads(js.read_text())["estimator"] and back.estimator_.get_params() == \
        pipe.estimator_.get_params()
    paper = StereoPipeline(method="paper").fit(*_pairs(frames[:30]), E[:30])
    again = StereoPipeline.load(paper.save(tmp_path / "q")[0])
    assert again.method == "paper"
    np.testing.assert_array_equal(again.predict_many(*_pairs(frames[40:])), paper.predict_many(*_pairs(frames[40:])))


def test_a_pipeline_from_fitted_parts_saves_too(data, tmp_path):
    frames, E, _ = data
    fitted = StereoPipeline(estimator=ConfigurationEstimator(n_components=5)).fit(*_pairs(frames[:30]), E[:30])
    pipe = StereoPipeline.from_fitted(fitted.segmenter_, fitted.estimator_)
    back = StereoPipeline.load(pipe.save(tmp_path / "p")[0])
    assert not hasattr(back, "n_train_frames_")
    np.testing.assert_array_equal(back.predict_many(*_pairs(frames[40:])), pipe.predict_many(*_pairs(frames[40:])))


def test_input_model_state_is_checked():
    meta, arrays = InputModel.off(3).state()
    with pytest.raises(ValueError, match=r"min_area must be f-typed of shape \(2, 3\)"):
        InputModel.from_state(meta, {**arrays, "min_area": np.zeros((2, 2))}, "m.json")
    with pytest.raises(ValueError, match="n_segments 3 / n_spread 2"):
        InputModel.from_state({**meta, "n_spread": 2}, arrays, "m.json")
    with pytest.raises(ValueError, match="array 'references/1' is missing"):
        InputModel.from_state(meta, {k: v for k, v in arrays.items() if k != "references/1"}, "m.json")


def test_a_truncated_npz_is_reported(saved, tmp_path):
    npz, js = _copy(saved, tmp_path)
    with zipfile.ZipFile(npz) as z:
        assert len(z.namelist()) > 10
    npz.write_bytes(npz.read_bytes()[:1000])
    with pytest.raises(ValueError, match="is not a readable .npz"):
        StereoPipeline.load(js)
