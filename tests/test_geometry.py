"""Tests of snakelab.geometry: hand values, invariances, and the one image -> geometry path."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from snakelab import descriptors as D
from snakelab import features
from snakelab.dataset import make_dataset
from snakelab.descriptors import StereoDescription
from snakelab.geometry import (
    GEOMETRY_FIELDS,
    JUNCTION_FEATURES,
    edge_geometry,
    junction_features,
    stereo_geometry,
)
from snakelab.segmentation import SegmentEdges


def test_edge_geometry_hand_values_and_an_unseen_segment():
    pts = np.array([[0.0, 0.0], [0.0, 4.0], [3.0, 0.0], [3.0, 4.0], [9.0, 2.0]])
    g = edge_geometry(SegmentEdges((pts, np.empty((0, 2))), np.array([5, 0])))
    mean = pts.mean(axis=0)
    rms = np.sqrt(np.mean(np.sum((pts - mean) ** 2, axis=1)))
    np.testing.assert_allclose(g[0, :5], [3.0, 2.0, mean[0], mean[1], rms])
    assert np.isnan(g[:, 5:]).all()                    # the base's position: the pipeline's to fill
    assert np.isnan(g[1]).all() and g.shape == (2, len(GEOMETRY_FIELDS))
    with pytest.raises(TypeError, match="edges must be a snakelab.segmentation.SegmentEdges"):
        edge_geometry(pts)


def test_stereo_geometry_is_nan_where_the_descriptor_is():
    e = SegmentEdges((np.array([[1.0, 1.0], [3.0, 1.0]]), np.array([[5.0, 5.0]])), np.array([2, 1]))
    desc = np.zeros((2, 8))
    desc[1] = np.nan                                   # segment 2 not visible
    g = stereo_geometry(StereoDescription(desc, e, e))
    assert g.shape == (2, 2, 7) and np.isfinite(g[0, :, :5]).all() and np.isnan(g[1]).all()
    with pytest.raises(TypeError, match="StereoDescription"):
        stereo_geometry(desc)


def _chain_geometry(rng, n_seg=3):
    g = np.empty((n_seg, 2, 7))
    g[:, :, :2] = np.cumsum(rng.normal(0, 30, (n_seg, 2, 2)), axis=0) + 300
    g[:, :, 2:4] = g[:, :, :2] + rng.normal(0, 3, (n_seg, 2, 2))
    g[:, :, 4] = rng.uniform(10, 40, (n_seg, 2))
    g[:, :, 5:7] = g[:, :, :2] - rng.normal(20, 5, (n_seg, 2, 2))
    g[-1, :, 5:7] = np.nan
    return g


def test_junction_features_hand_values():
    g = _chain_geometry(np.random.default_rng(0))
    base = np.array([[300.0, 290.0], [310.0, 295.0]])
    J = junction_features(g, base)
    assert J.shape == (3, len(JUNCTION_FEATURES))
    k, c = 1, 1                                        # segment 2, right camera
    np.testing.assert_allclose(J[k, 2:4], (g[k, c, :2] - g[k - 1, c, :2]) / g[k, c, 4])
    np.testing.assert_allclose(J[0, 0:2], (g[0, 0, :2] - base[0]) / g[0, 0, 4])
    np.testing.assert_allclose(J[k, 6:8], (g[k, c, :2] - g[k, c, 2:4]) / g[k, c, 4])
    own = junction_features(g)                         # the base found in the frame: segment 1's far end
    np.testing.assert_allclose(own[0, 2:4], (g[0, 1, :2] - g[0, 1, 5:7]) / g[0, 1, 4])
    np.testing.assert_array_equal(own[1:], J[1:])


@given(st.floats(0.3, 4.0), st.floats(-500, 500), st.floats(-500, 500))
def test_junction_features_do_not_change_with_image_scale_and_shift(s, tx, ty):
    g = _chain_geometry(np.random.default_rng(1))
    base = np.array([[300.0, 290.0], [310.0, 295.0]])
    t = np.array([tx, ty])
    moved = g.copy()
    moved[..., :4] = s * g[..., :4] + np.tile(t, 2)
    moved[..., 4] = s * g[..., 4]
    moved[..., 5:7] = s * g[..., 5:7] + t
    np.testing.assert_allclose(junction_features(moved, s * base + t), junction_features(g, base),
                               atol=1e-9)
    # with the base found in the frame, nothing needs to be told about the move
    np.testing.assert_allclose(junction_features(moved), junction_features(g), atol=1e-9)


def test_junction_features_nan_where_a_segment_or_its_parent_is_not_seen():
    g = _chain_geometry(np.random.default_rng(2))
    g[1] = np.nan
    J = junction_features(g[None], np.zeros((2, 2)))[0]
    assert np.isfinite(J[0]).all() and np.isnan(J[1]).all()
    assert np.isnan(J[2, :4]).all() and np.isfinite(J[2, 4:]).all()   # own skew still known
    with pytest.raises(ValueError, match=r"base must have shape \(2, 2\)"):
        junction_features(g, np.zeros(2))
    with pytest.raises(ValueError, match="geometry"):
        junction_features(np.zeros((3, 2, 5)), np.zeros((2, 2)))
    g[0, :, 5:] = np.nan                               # segment 2 not seen: no base in the frame
    assert np.isnan(junction_features(g[None])[0, 0, :4]).all()


def test_dataset_geometry_is_the_one_path_and_is_cached(tmp_path):
    ds = make_dataset(4, 0, cache_dir=tmp_path, n_jobs=1, progress=False)
    G = features.dataset_geometry(ds, n_jobs=1, progress=False)
    seg = features.fit_segmenter(ds)
    f = ds.frame(2)
    np.testing.assert_array_equal(G[2], stereo_geometry(D.describe_stereo(f.left, f.right, seg)))
    # the visibility of the geometry is the descriptors' (same segmenter, same options)
    H = features.dataset_descriptors(ds, n_jobs=1, progress=False)
    np.testing.assert_array_equal(np.isfinite(G[..., :5]).all(axis=(2, 3)), np.isfinite(H).all(axis=2))
    files = sorted(p.name for p in tmp_path.glob("geometry-*.npz"))
    assert len(files) == 1
    np.testing.assert_array_equal(features.dataset_geometry(ds, n_jobs=1, progress=False), G)   # from the cache
    assert sorted(p.name for p in tmp_path.glob("geometry-*.npz")) == files
