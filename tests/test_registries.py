"""The descriptor and estimator registries, and any scikit-learn regressor as a frame regressor."""

import cv2
import numpy as np
import pytest
from sklearn.linear_model import Ridge
from sklearn.neighbors import KNeighborsRegressor

from snakelab import descriptors as D
from snakelab import estimation, persistence
from snakelab.segmentation import ColorSegmenter


@pytest.fixture
def toy_descriptor():
    """A registered toy descriptor: per camera, the edge points' count and mean x; removed afterwards."""
    def describe(seg, opts):
        out = np.full((seg.n_segments, 4), np.nan)
        for k, (pl, pr) in enumerate(zip(seg.points_left, seg.points_right, strict=True)):
            if len(pl) and len(pr):
                out[k] = [len(pl) * opts["scale"], pl[:, 0].mean(), len(pr) * opts["scale"], pr[:, 0].mean()]
        return out

    def check(scale=1.0):
        if not scale > 0:
            raise ValueError(f"scale must be > 0, got {scale!r}")
        return {"scale": float(scale)}
    entry = D.register_descriptor(D.Descriptor("toy", "toy counts", check, lambda o: 4, describe))
    yield entry
    D.DESCRIPTORS.remove("toy")


def _image():
    image = np.random.default_rng(0).integers(110, 130, (60, 80, 3)).astype(np.uint8)
    cv2.rectangle(image, (10, 10), (29, 49), (40, 40, 230), -1)
    return image


def test_a_registered_descriptor_runs_through_the_one_describe_path(toy_descriptor):
    image = _image()
    seg = ColorSegmenter(segment_colors=[(40, 40, 230)]).fit(image)
    d = D.describe_stereo(image, image, seg, descriptor="toy", scale=2.0)
    assert d.descriptors.shape == (1, 4)
    n_edge = len(seg.segment_edges(image).points[0])
    assert d.descriptors[0, 0] == 2 * n_edge
    assert "toy" in D.descriptor_names()
    with pytest.raises(ValueError, match="scale must be > 0"):
        D.describe_stereo(image, image, seg, descriptor="toy", scale=-1)
    # hidden by the area test: the toy descriptor sees no points and gives NaN
    assert np.isnan(D.describe_stereo(image, image, seg, descriptor="toy", min_area=10**6).descriptors).all()


def test_radial_through_the_registry_equals_the_direct_call():
    image = _image()
    seg = ColorSegmenter(segment_colors=[(40, 40, 230)]).fit(image)
    pts = seg.segment_edges(image).points
    direct = D.frame_descriptors(pts, pts, n_bins=60)
    np.testing.assert_array_equal(D.describe_stereo(image, image, seg, n_bins=60).descriptors, direct)


def test_unknown_and_duplicate_descriptors_are_refused():
    with pytest.raises(ValueError, match=r"descriptor must be one of \('radial', 'hog'.*got 'sift'"):
        D.get_descriptor("sift")
    with pytest.raises(ValueError, match="registered already"):
        D.register_descriptor(D.get_descriptor("hog"))
    with pytest.raises(TypeError, match="must be a snakelab.descriptors.Descriptor"):
        D.register_descriptor("radial")


def _frames(seed=0, n=60):
    rng = np.random.default_rng(seed)
    E = rng.uniform(-0.6, 0.6, (n, 3, 3))
    H = np.tanh(E.reshape(n, 3, 3) @ rng.normal(size=(3, 10)))
    return H, E


def test_pooled_regressor_skips_nan_rows_and_predicts_nan_for_them():
    H, E = _frames()
    H[3, 1] = np.nan
    est = estimation.PooledRegressor(KNeighborsRegressor(1)).fit(H, E)
    assert est.n_train_ == 60 * 3 - 1 and est.n_skipped_ == 1
    P = est.predict(H)
    assert P.shape == E.shape
    assert np.isnan(P[3, 1]).all() and np.isfinite(np.delete(P.reshape(-1, 3), 3 * 3 + 1, axis=0)).all()
    np.testing.assert_allclose(P[0], E[0])  # 1-NN at a training sample is exact
    assert est.score(H[:10], E[:10]) == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ValueError, match="needs at least one sample with a finite descriptor"):
        estimation.PooledRegressor(Ridge()).fit(np.full((2, 3, 10), np.nan), E[:2])


def test_pooled_regressor_wraps_the_angles_it_predicts():
    H, E = _frames()
    E_shifted = E + 2 * np.pi  # the same angles, unwrapped
    P = estimation.PooledRegressor(KNeighborsRegressor(1)).fit(H, E_shifted).predict(H)
    np.testing.assert_allclose(P, E, atol=1e-12)


def test_as_frame_regressor_keeps_frame_estimators_and_wraps_the_rest():
    est = estimation.ConfigurationEstimator()
    assert estimation.as_frame_regressor(est) is est
    wrapped = estimation.as_frame_regressor(Ridge())
    assert isinstance(wrapped, estimation.PooledRegressor) and isinstance(wrapped.regressor, Ridge)
    with pytest.raises(TypeError, match="must be a scikit-learn regressor"):
        estimation.as_frame_regressor("ridge")


def test_a_registered_regressor_is_made_by_name_and_saved_and_loaded(tmp_path):
    estimation.register_estimator("knn_test", lambda: KNeighborsRegressor(3), label="3-NN")
    try:
        est = estimation.make_estimator("knn_test")
        assert isinstance(est, estimation.PooledRegressor)
        assert estimation.estimator_entry("knn_test").label == "3-NN"
        H, E = _frames()
        est.fit(H, E)
        back = persistence.load(persistence.save(est, tmp_path / "knn"))
        np.testing.assert_array_equal(back.predict(H), est.predict(H))
        with pytest.raises(ValueError, match="registered already"):
            estimation.register_estimator("knn_test", Ridge)
    finally:
        estimation.ESTIMATORS.remove("knn_test")
    with pytest.raises(ValueError, match=r"method must be one of \('cascade', 'paper'.*got 'knn_test'"):
        estimation.make_estimator("knn_test")
    with pytest.raises(TypeError, match="factory must be callable"):
        estimation.register_estimator("x", 3)
