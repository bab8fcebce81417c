"""Tests of snakelab.features: dataset descriptors, their cache (round trip, keys, resume)."""

import json
import types

import numpy as np
import pytest

from snakelab import cache
from snakelab import descriptors as D
from snakelab import features as F
from snakelab.dataset import make_dataset
from snakelab.segmentation import sobel_edge_points

RENDER = {"background": "bench", "noise_sigma": 3.0}


@pytest.fixture(scope="module")
def ds(tmp_path_factory):
    folder = tmp_path_factory.mktemp("features-cache")
    return make_dataset(5, 11, render_options=RENDER, cache_dir=folder, n_jobs=1, progress=False)


def test_round_trip_and_equals_direct_computation(ds, monkeypatch):
    H = F.dataset_descriptors(ds, n_jobs=1, progress=False, chunk_size=2)
    assert H.shape == (5, 3, 240) and H.dtype == np.float64
    manifest = F.features_manifest(ds)
    path = F.features_path(ds, manifest)
    assert path.parent == ds.path.parent and path.exists()
    assert cache.read_manifest(path) == manifest
    assert manifest["dataset_key"] == ds.key and manifest["descriptor"]["sigma"] == D.DEFAULT_SIGMA
    assert not cache.chunk_dir(path).exists()
    # the same numbers as segmenting and describing each frame by hand
    seg = F.fit_segmenter(ds)
    for i in (0, 3):
        f = ds.frame(i)
        direct = D.frame_descriptors(seg.edge_points(f.left), seg.edge_points(f.right))
        np.testing.assert_array_equal(H[i], direct)
    # a second call loads the cache: nothing is rendered
    monkeypatch.setattr(F, "_features_chunk", lambda *a, **k: pytest.fail("recomputed"))
    np.testing.assert_array_equal(F.dataset_descriptors(ds, progress=False), H)


def test_parallel_chunks_equal_serial(ds, tmp_path):
    a = F.dataset_descriptors(ds, n_jobs=2, chunk_size=2, progress=False, cache_dir=tmp_path / "a")
    b = F.dataset_descriptors(ds, n_jobs=1, progress=False, cache_dir=tmp_path / "b")
    assert a.tobytes() == b.tobytes()


def test_manifest_keys_follow_parameters(ds):
    base = F.features_path(ds, F.features_manifest(ds))
    assert F.features_path(ds, F.features_manifest(ds, sigma=1.0, n_bins=120)) == base
    others = [F.features_manifest(ds, sigma=2.0), F.features_manifest(ds, subbin=True),
              F.features_manifest(ds, segmentation="ground_truth"),
              F.features_manifest(ds, method="hog"),
              F.features_manifest(ds, segmenter_options={"morphology": "open"}),
              F.features_manifest(ds, fit_frame=1)]
    paths = {F.features_path(ds, m) for m in others}
    assert base not in paths and len(paths) == len(others)


def test_ground_truth_segmentation(ds, tmp_path):
    G = F.dataset_descriptors(ds, segmentation="ground_truth", n_jobs=1, progress=False,
                              cache_dir=tmp_path)
    f = ds.frame(2)
    direct = D.frame_descriptors([sobel_edge_points(m) for m in f.masks_left],
                                 [sobel_edge_points(m) for m in f.masks_right])
    np.testing.assert_array_equal(G[2], direct)
    K = F.dataset_descriptors(ds, n_jobs=1, progress=False, cache_dir=tmp_path)
    assert not np.array_equal(G, K, equal_nan=True)  # K-means masks are not the renderer's


def test_hog_features(ds, tmp_path):
    H = F.dataset_descriptors(ds, method="hog", n_jobs=1, progress=False, cache_dir=tmp_path)
    assert H.shape == (5, 3, 2 * D.hog_length())
    Hs = F.dataset_descriptors(ds, method="hog", window=32, pixels_per_cell=8,
                               segmentation="ground_truth", n_jobs=1, progress=False,
                               cache_dir=tmp_path)
    assert Hs.shape == (5, 3, 2 * D.hog_length(32, 9, 8, 2))


def test_hog_manifest_from_the_read_only_defaults(ds):
    """The options of ``descriptors.HOG_DEFAULTS`` (a read-only mapping) give the default manifest,
    stored as plain JSON."""
    manifest = F.features_manifest(ds, method="hog", **D.HOG_DEFAULTS)
    assert manifest == F.features_manifest(ds, method="hog")
    assert json.loads(json.dumps(manifest))["descriptor"] == {**D.HOG_DEFAULTS, "masked": False}


def test_frame_features_nan_for_invisible_segment(ds):
    f = ds.frame(0)
    ml = f.masks_left.copy()
    ml[1] = False  # segment 2 hidden in the left camera
    fake = types.SimpleNamespace(left=f.left, right=f.right, masks_left=ml,
                                 masks_right=f.masks_right)
    R = F.frame_features(fake, "radial")
    Hg = F.frame_features(fake, "hog")
    assert np.isnan(R[1]).all() and np.isfinite(R[[0, 2]]).all()
    assert np.isnan(Hg[1]).all() and np.isfinite(Hg[[0, 2]]).all()


def test_interrupted_build_resumes(ds, tmp_path, monkeypatch):
    calls = []
    real = F._features_chunk

    def flaky(start, stop, **kw):
        calls.append(start)
        if start == 2 and len(calls) == 2:
            raise KeyboardInterrupt
        return real(start, stop, **kw)

    monkeypatch.setattr(F, "_features_chunk", flaky)
    with pytest.raises(KeyboardInterrupt):
        F.dataset_descriptors(ds, n_jobs=1, chunk_size=2, progress=False, cache_dir=tmp_path)
    path = F.features_path(ds, F.features_manifest(ds), tmp_path)
    assert not path.exists() and len(list(cache.chunk_dir(path).glob("*.npz"))) == 1
    H = F.dataset_descriptors(ds, n_jobs=1, chunk_size=2, progress=False, cache_dir=tmp_path)
    assert calls == [0, 2, 2, 4]  # chunk 0 was not recomputed
    np.testing.assert_array_equal(H, F.dataset_descriptors(ds, progress=False))


@pytest.mark.parametrize("kwargs, exc, match", [
    ({"method": "sift"}, ValueError, "method must be one of"),
    ({"segmentation": "manual"}, ValueError, "segmentation must be one of"),
    ({"segmenter_options": {"segment_colors": [[0, 0, 255]] * 3}}, ValueError,
     "must not set 'segment_colors'"),
    ({"segmenter_options": {"kernel": 3}}, TypeError, "unknown keys"),
    ({"segmentation": "ground_truth", "segmenter_options": {"morphology": "open"}}, ValueError,
     "only used with segmentation='kmeans'"),
    ({"fit_frame": 5}, ValueError, r"fit_frame must be an integer in \[0, 4\]"),
    ({"sigma": -1}, ValueError, "sigma must be"),
    ({"sigma": 1e9}, ValueError, r"sigma must be a finite number of bins in \[0, 60\]"),
    ({"n_bins": 10**9}, ValueError, r"n_bins must be an integer in \[2, 3600\]"),
    ({"chunk_size": 10**9}, ValueError, r"chunk_size must be an integer in \[1, 100000\]"),
    ({"method": "hog", "window": 10**5}, ValueError,
     r"window must be an integer in \[8, 512\]"),
    ({"method": "hog", "cell": 3}, ValueError, "unknown"),
    ({"window": 32}, TypeError, "window"),  # a HoG option given to the radial histogram
    ({"segmenter_options": "open"}, TypeError, "segmenter_options must be a dict"),
])
def test_errors(ds, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        F.dataset_descriptors(ds, progress=False, **kwargs)


def test_rejects_non_dataset():
    with pytest.raises(TypeError, match="dataset must be a snakelab.dataset.Dataset"):
        F.dataset_descriptors([1, 2, 3])
