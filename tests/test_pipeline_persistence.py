"""StereoPipeline.save/load through snakelab.persistence: one .skops file, every part in it; the
loaded pipeline predicts bit-identically (NaN rows included); an older, tampered or foreign file is
refused with a message that says so; a loaded pipeline that no longer reproduces its outputs is refused."""

import json
import os
import threading
import zipfile

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError
from sklearn.neighbors import KNeighborsRegressor

from snakelab import descriptors, estimation, persistence, segmentation
from snakelab.camera import StereoRig
from snakelab.dataset import sample_workspace
from snakelab.estimation import ConfigurationEstimator, PooledRegressor
from snakelab.input_checks import InputModel
from snakelab.pipeline import StereoPipeline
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


def _pairs(frames):
    return [f.left for f in frames], [f.right for f in frames]


@pytest.fixture(scope="module")
def pipe(data):
    """The default pipeline (the cascade, the robust segmentation, every check on)."""
    frames, E, _ = data
    return StereoPipeline(roi="auto").fit(*_pairs(frames[:40]), E[:40])


@pytest.fixture(scope="module")
def saved(pipe, tmp_path_factory):
    return pipe.save(tmp_path_factory.mktemp("model") / "pipeline")


def _assert_same_predictions(a, b, batches):
    for batch in batches:
        L, R = _pairs(batch)
        np.testing.assert_array_equal(a.predict_many(L, R), b.predict_many(L, R))  # NaN rows included
        np.testing.assert_array_equal(a.descriptors_many(L, R), b.descriptors_many(L, R))
        for left, right in zip(L[:3], R[:3], strict=True):
            np.testing.assert_array_equal(a.predict(left, right), b.predict(left, right))


def test_the_loaded_default_pipeline_predicts_bit_identically(pipe, saved, data):
    frames, _, test = data
    back = StereoPipeline.load(saved)
    _assert_same_predictions(pipe, back, (frames[40:], test))
    assert np.isnan(pipe.predict_many(*_pairs(test))).any()  # the test frames do exercise the NaN path
    assert np.isfinite(pipe.predict_many(*_pairs(frames[40:]))).any()


def test_one_file_with_every_part_and_a_header(pipe, saved):
    assert saved.suffix == ".skops" and sorted(p.name for p in saved.parent.iterdir()) == ["pipeline.skops"]
    header = persistence.read_header(saved)
    assert header["kind"] == "snakelab.pipeline.StereoPipeline"
    assert header["manifest"] == {"n_segments": 3, "image_size": [640, 480], "descriptor": "radial",
                                  "estimator": "snakelab.cascade.CascadeEstimator"}
    with zipfile.ZipFile(saved) as z:
        assert not [n for n in z.namelist() if n.endswith((".pkl", ".pickle"))]
    back = StereoPipeline.load(str(saved)[:-len(".skops")])  # the suffix may be left out
    assert back.get_params().keys() == pipe.get_params().keys()
    assert back.image_size_ == pipe.image_size_ and back.roi_ == pipe.roi_ and back.n_train_frames_ == 40
    for name in ("label_lut_", "cluster_lut_", "cluster_centers_", "channel_means_"):
        np.testing.assert_array_equal(getattr(back.segmenter_, name), getattr(pipe.segmenter_, name))
    a, b = pipe.input_model_, back.input_model_
    assert isinstance(b, InputModel) and (b.n_frames, b.order_test, b.max_novelty) == (a.n_frames, a.order_test,
                                                                                       a.max_novelty)
    for x, y in zip(a.references + a.reference_spread, b.references + b.reference_spread, strict=True):
        np.testing.assert_array_equal(x, y)
    assert back.estimator_.get_params() == pipe.estimator_.get_params()


def test_a_plain_regressor_by_name_or_given_round_trips(data, tmp_path):
    frames, E, test = data
    estimation.register_estimator("knn_persist", lambda: KNeighborsRegressor(3))
    try:
        pipes = {"method": StereoPipeline(method="knn_persist").fit(*_pairs(frames[:30]), E[:30]),
                 "estimator": StereoPipeline(estimator=KNeighborsRegressor(3)).fit(*_pairs(frames[:30]), E[:30])}
        for name, pipe in pipes.items():
            assert isinstance(pipe.estimator_, PooledRegressor)
            back = StereoPipeline.load(pipe.save(tmp_path / name))
            assert back.method == pipe.method and isinstance(back.estimator_.regressor_, KNeighborsRegressor)
            _assert_same_predictions(pipe, back, (frames[40:], test))
    finally:
        estimation.ESTIMATORS.remove("knn_persist")


def test_a_pipeline_saved_in_format_2_is_refused_as_older(tmp_path):
    np.savez(tmp_path / "old.npz", x=np.zeros(3))
    (tmp_path / "old.json").write_text(json.dumps({"format": "snakelab.StereoPipeline", "version": 2}))
    for name in ("old", "old.npz", "old.json"):
        with pytest.raises(ValueError, match=r"saved by an older snakelab \(a .npz \+ .json pair, format 2\)"):
            StereoPipeline.load(tmp_path / name)


def test_a_modified_file_is_refused(saved, tmp_path):
    copy = tmp_path / "copy.skops"
    with zipfile.ZipFile(saved) as src, zipfile.ZipFile(copy, "w") as dst:
        for name in src.namelist():
            data = src.read(name)
            dst.writestr(name, data[:-1] + bytes([data[-1] ^ 1]) if name.endswith(".npy") else data)
    with pytest.raises(ValueError, match="was modified after it was saved"):
        StereoPipeline.load(copy)


@pytest.mark.parametrize("part", ["descriptor", "segmentation"])
def test_a_pipeline_that_no_longer_reproduces_its_outputs_is_refused(saved, monkeypatch, part):
    """The probe runs the one path (segmenter, descriptor, checks, estimator): a changed part is an error."""
    if part == "descriptor":
        original = descriptors.frame_descriptors
        monkeypatch.setattr(descriptors, "frame_descriptors", lambda *a, **k: original(*a, **k) * (1 + 1e-9))
    else:
        original = segmentation.sobel_edge_points
        monkeypatch.setattr(segmentation, "sobel_edge_points", lambda m: original(m)[1:])
    with pytest.raises(ValueError, match="does not reproduce the outputs it gave when saved"):
        StereoPipeline.load(saved)


def test_saving_needs_a_fitted_pipeline_and_loading_a_saved_pipeline(tmp_path):
    with pytest.raises(NotFittedError):
        StereoPipeline().save(tmp_path / "p")
    with pytest.raises(FileNotFoundError, match="no saved snakelab file at"):
        StereoPipeline.load(tmp_path / "p")
    rng = np.random.default_rng(0)
    est = ConfigurationEstimator.paper(n_components=2).fit(rng.normal(size=(20, 4)), rng.normal(size=(20, 3)))
    persistence.save(est, tmp_path / "est")
    with pytest.raises(ValueError, match="holds a snakelab.paper_estimator.PaperEstimator, not a "
                                         "snakelab.pipeline.StereoPipeline"):
        StereoPipeline.load(tmp_path / "est")


def test_the_papers_method_and_a_pipeline_from_fitted_parts_round_trip(data, tmp_path):
    frames, E, _ = data
    paper = StereoPipeline(method="paper", max_novelty=None).fit(*_pairs(frames[:30]), E[:30])
    back = StereoPipeline.load(paper.save(tmp_path / "paper"))
    assert back.method == "paper" and back.estimator is None and back.input_model_.reference_spread == ()
    _assert_same_predictions(paper, back, (frames[40:],))
    parts = StereoPipeline.from_fitted(paper.segmenter_, paper.estimator_)
    again = StereoPipeline.load(parts.save(tmp_path / "parts"))
    assert not hasattr(again, "n_train_frames_")
    _assert_same_predictions(parts, again, (frames[40:],))


def _rewritten(path, out, edit):
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(out, "w") as dst:
        for name in src.namelist():
            dst.writestr(name, edit(name, src.read(name)))
    return out


@pytest.mark.parametrize("where", ["parameter", "manifest"])
def test_an_edited_setting_or_manifest_of_a_saved_pipeline_is_refused(saved, tmp_path, where):
    """A changed ``max_novelty`` (a setting that changes predictions) is found, in the object or its header."""
    def edit(name, data):
        if where == "parameter" and name == "schema.json":
            schema = json.loads(data)
            text = json.dumps(schema)
            assert '"max_novelty"' in text  # the setting is stored in the archive's schema
            return text.replace('"max_novelty"', '"max_novelty_"', 1).encode()
        if where == "manifest" and name == persistence.HEADER:
            header = json.loads(data)
            header["manifest"]["n_segments"] = 2
            return json.dumps(header).encode()
        return data
    copy = _rewritten(saved, tmp_path / "edited.skops", edit)
    with pytest.raises(ValueError, match="was modified after it was saved"):
        StereoPipeline.load(copy)


def test_a_full_disk_while_saving_leaves_the_previous_pipeline_loadable(pipe, data, tmp_path, monkeypatch):
    path = pipe.save(tmp_path / "pipeline")
    before = path.read_bytes()

    def full_disk(fd):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(os, "fsync", full_disk)
    with pytest.raises(OSError, match="No space left"):
        pipe.save(path)
    monkeypatch.undo()
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["pipeline.skops"]
    frames, _, _ = data
    L, R = _pairs(frames[40:43])
    np.testing.assert_array_equal(StereoPipeline.load(path).predict_many(L, R), pipe.predict_many(L, R))


def test_two_saves_of_pipelines_to_one_path_at_once_leave_one_whole_model(pipe, data, tmp_path):
    frames, E, _ = data
    other = StereoPipeline(method="paper", descriptor_options={"n_bins": 60}).fit(*_pairs(frames[:30]), E[:30])
    path = tmp_path / "model.skops"
    L, R = _pairs(frames[40:43])
    expected = {type(p.estimator_).__name__: p.predict_many(L, R) for p in (pipe, other)}
    for _ in range(4):
        threads = [threading.Thread(target=p.save, args=(path,)) for p in (pipe, other)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        back = StereoPipeline.load(path)
        np.testing.assert_array_equal(back.predict_many(L, R), expected[type(back.estimator_).__name__])
