"""Tests of snakelab.descriptors: radial histogram, stereo/frame descriptors, HoG, stability."""

import types

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from skimage.feature import hog

from snakelab import descriptors as D
from snakelab.segmentation import SegmentEdges

N = D.DEFAULT_N_BINS


def ring(n_per_bin=3, radius=40.0, center=(320.0, 240.0), n_bins=N):
    """Points on a circle at every bin centre, ``n_per_bin`` per bin."""
    a = np.repeat(D.bin_centers(n_bins), n_per_bin)
    return np.c_[center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)]


def blob_edges(shape=(480, 640), center=(300, 220), axes=(60, 18), angle=25.0):
    """Integer edge pixels of a filled ellipse, via the Sobel operator (like the segmenter)."""
    mask = np.zeros(shape, np.uint8)
    cv2.ellipse(mask, center, axes, angle, 0, 360, 255, -1)
    gx = cv2.Sobel(mask, cv2.CV_16S, 1, 0)
    gy = cv2.Sobel(mask, cv2.CV_16S, 0, 1)
    ys, xs = np.nonzero((gx != 0) | (gy != 0))
    return np.c_[xs, ys].astype(float), mask.astype(bool)


def one_point_hist(angle, sigma=1.0, n_bins=N, **kw):
    return D.radial_histogram([[np.cos(angle), np.sin(angle)]], n_bins=n_bins, sigma=sigma,
                              center=[0.0, 0.0], **kw)


# ---------------------------------------------------------------- radial histogram

def test_circle_is_flat():
    pts = ring(n_per_bin=3)
    h = D.radial_histogram(pts)  # median centre of a symmetric ring = its centre
    np.testing.assert_allclose(h, 3.0, atol=1e-12)
    np.testing.assert_allclose(D.radial_histogram(pts, normalize=True), 1.0 / N, atol=1e-15)


def test_dense_pixel_circle_is_nearly_flat():
    t = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
    pts = np.c_[200 * np.cos(t), 200 * np.sin(t)]
    h = D.radial_histogram(pts, sigma=2.0)
    assert np.ptp(h) / h.mean() < 0.01


@pytest.mark.parametrize("angle_deg, expected_bin", [(0.0 + 1.5, 60), (90.0 + 1.5, 90),
                                                     (-90.0 + 1.5, 30), (180.0 - 1.5, 119),
                                                     (-180.0 + 1.5, 0)])
def test_angle_convention(angle_deg, expected_bin):
    """atan2 in image coordinates: 0 = right, +90 deg = down the image, bin 0 starts at -180."""
    h = one_point_hist(np.radians(angle_deg), sigma=0.0)
    assert np.argmax(h) == expected_bin and h.sum() == 1.0


def test_image_orientation_is_clockwise():
    # a point straight below the centre (larger y) has angle +pi/2
    a = D.point_angles([[10.0, 15.0]], [10.0, 5.0])
    assert a[0] == pytest.approx(np.pi / 2)


def test_single_point_gaussian_spread_with_wraparound():
    sigma = 1.0
    h = one_point_hist(D.bin_centers()[0], sigma=sigma)  # lands in bin 0
    d = np.arange(-3, 4)
    k = np.exp(-0.5 * d**2 / sigma**2)
    k /= k.sum()  # hand computation of the truncated, normalised kernel
    expected = np.zeros(N)
    expected[d % N] = k
    np.testing.assert_allclose(h, expected, atol=1e-15)
    # symmetric about bin 0 across the +-180 deg seam
    np.testing.assert_allclose(h[1:4], h[-1:-4:-1], atol=1e-15)
    assert h.sum() == pytest.approx(1.0)


@given(st.integers(0, N - 1), st.floats(0.2, 6.0))
def test_single_point_kernel_is_rolled(j, sigma):
    h0 = one_point_hist(D.bin_centers()[0], sigma=sigma)
    hj = one_point_hist(D.bin_centers()[j], sigma=sigma)
    np.testing.assert_allclose(hj, np.roll(h0, j), atol=1e-12)
    assert hj.sum() == pytest.approx(1.0)


def test_sigma_zero_is_numpy_histogram():
    pts, _ = blob_edges()
    c = np.median(pts, axis=0)
    a = np.arctan2(pts[:, 1] - c[1], pts[:, 0] - c[0])
    a[a == np.pi] = -np.pi  # the same ray
    valid = np.any(pts != c, axis=1)
    ref, _ = np.histogram(a[valid], bins=D.bin_edges())
    np.testing.assert_array_equal(D.radial_histogram(pts, sigma=0), ref)


@pytest.mark.parametrize("n_bins, sigma", [(120, 0.0), (120, 1.0), (120, 2.7), (36, 0.5),
                                           (8, 5.0)])  # (8, 5): kernel longer than the histogram
def test_convolution_equals_scatter(n_bins, sigma):
    pts, _ = blob_edges()
    c = np.median(pts, axis=0)[None] + np.array([[0.0, 0.0], [0.3, -1.7], [-4.2, 2.5]])
    a = D._hist_convolve(pts, c, n_bins, sigma)
    b = D._hist_scatter(pts, c, n_bins, sigma)
    np.testing.assert_allclose(a, b, atol=1e-10)
    np.testing.assert_allclose(a.sum(axis=1), len(pts))


def test_sums_to_n_and_points_at_centre_dropped():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [-1.0, -1.0]])
    h = D.radial_histogram(pts, center=[0.0, 0.0])
    assert h.sum() == pytest.approx(3.0)
    pts2, _ = blob_edges()
    assert D.radial_histogram(pts2).sum() == pytest.approx(len(pts2) - np.sum(
        np.all(pts2 == np.median(pts2, axis=0), axis=1)))


@given(arrays(np.int64, st.tuples(st.integers(1, 60), st.just(2)), elements=st.integers(0, 300)),
       st.integers(-500, 500), st.integers(-500, 500))
def test_translation_invariance_with_median_centre(pts, dx, dy):
    pts = pts.astype(float)
    h = D.radial_histogram(pts)
    np.testing.assert_allclose(D.radial_histogram(pts + [dx, dy]), h, atol=1e-12)


def test_rotation_by_whole_bins_rolls_histogram():
    pts, _ = blob_edges()
    c = np.median(pts, axis=0)
    a = np.radians(3.0 * 10)  # 10 bins
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    rot = (pts - c) @ R.T + c
    h = D.radial_histogram(pts, center=c, subbin=True, sigma=1.5)
    h_rot = D.radial_histogram(rot, center=c, subbin=True, sigma=1.5)
    np.testing.assert_allclose(h_rot, np.roll(h, 10), atol=1e-9)


def test_batch_of_centres_matches_loop():
    pts, _ = blob_edges()
    centers = np.median(pts, axis=0) + np.random.default_rng(1).normal(0, 2, (2, 3, 2))
    for subbin in (False, True):
        h = D.radial_histogram(pts, center=centers, subbin=subbin)
        assert h.shape == (2, 3, N)
        for idx in np.ndindex(2, 3):
            np.testing.assert_allclose(h[idx], D.radial_histogram(pts, center=centers[idx],
                                                                  subbin=subbin))


def test_subbin_matches_bin_votes_at_bin_centres_and_is_continuous():
    for j in (0, 17, 119):
        a = D.bin_centers()[j]
        # the same Gaussian up to the taper that makes it reach zero at the cut-off
        np.testing.assert_allclose(one_point_hist(a, subbin=True), one_point_hist(a), atol=2e-3)
    # moving a vote across a bin boundary: sub-bin votes change by little, bin votes jump
    edge = D.bin_edges()[40]
    lo, hi = edge - 1e-6, edge + 1e-6
    assert np.abs(one_point_hist(lo, subbin=True) - one_point_hist(hi, subbin=True)).sum() < 1e-3
    assert np.abs(one_point_hist(lo) - one_point_hist(hi)).sum() > 0.5
    assert one_point_hist(0.123, subbin=True, sigma=2.0).sum() == pytest.approx(1.0)


def test_empty_points_give_zeros():
    for pts in (np.empty((0, 2)), []):
        h = D.radial_histogram(pts)
        assert h.shape == (N,) and not h.any()
    assert not D.radial_histogram([], normalize=True).any()


def test_deterministic():
    pts, _ = blob_edges()
    a = D.radial_histogram(pts, sigma=1.3)
    b = D.radial_histogram(pts.copy(), sigma=1.3)
    assert a.tobytes() == b.tobytes()


@pytest.mark.parametrize("kwargs, exc, match", [
    ({"points": np.zeros((4, 3))}, ValueError, r"points must have shape \(n, 2\)"),
    ({"points": [[0, np.nan]]}, ValueError, "points must be finite"),
    ({"points": "ab"}, TypeError, "points must be numeric"),
    ({"sigma": -1.0}, ValueError, r"sigma must be a finite number of bins in \[0, 60\]"),
    ({"sigma": 1e9}, ValueError, r"sigma must be a finite number of bins in \[0, 60\]"),
    ({"sigma": 3.0, "n_bins": 4}, ValueError, r"sigma must be .* in \[0, 2\]"),
    ({"sigma": 1j}, TypeError, "sigma must be a number"),
    ({"sigma": "x"}, TypeError, "sigma must be a number"),
    ({"n_bins": 1}, ValueError, r"n_bins must be an integer in \[2, 3600\]"),
    ({"n_bins": 10**9}, ValueError, r"n_bins must be an integer in \[2, 3600\]"),
    ({"normalize": "yes"}, TypeError, "normalize must be True or False"),
    ({"n_bins": 12.5}, TypeError, "n_bins must be an integer"),
    ({"center": [1.0, 2.0, 3.0]}, ValueError, r"center must have shape \(2,\)"),
])
def test_radial_histogram_errors(kwargs, exc, match):
    args = {"points": [[1.0, 2.0], [3.0, 4.0]], **kwargs}
    with pytest.raises(exc, match=match):
        D.radial_histogram(**args)


# ---------------------------------------------------------------- stereo / frame descriptors

def test_stereo_descriptor_concatenates_and_nan_when_invisible():
    pl, _ = blob_edges(center=(300, 220))
    pr, _ = blob_edges(center=(280, 230), angle=40)
    s = D.stereo_descriptor(pl, pr)
    assert s.shape == (2 * N,)
    np.testing.assert_array_equal(s[:N], D.radial_histogram(pl))
    np.testing.assert_array_equal(s[N:], D.radial_histogram(pr))
    assert np.isnan(D.stereo_descriptor(pl, np.empty((0, 2)))).all()
    assert np.isnan(D.stereo_descriptor([], pr)).all()
    assert np.isnan(D.stereo_descriptor(pl, pr[:4], min_points=5)).all()


def test_frame_descriptors_rows():
    pl, _ = blob_edges()
    pr, _ = blob_edges(angle=-10)
    F = D.frame_descriptors([pl, pl, np.empty((0, 2))], [pr, np.empty((0, 2)), pr], n_bins=60)
    assert F.shape == (3, 120)
    np.testing.assert_array_equal(F[0], D.stereo_descriptor(pl, pr, n_bins=60))
    assert np.isnan(F[1]).all() and np.isnan(F[2]).all()
    with pytest.raises(ValueError, match="same number of segments"):
        D.frame_descriptors([pl], [pr, pr])


class _FakeSegmenter:
    """Stands in for ColorSegmenter: segment_edges(image, region) -> SegmentEdges."""

    def __init__(self, per_image):
        self.per_image = per_image
        self.regions = []

    def segment_edges(self, image, region=None):
        self.regions.append(region)
        points = self.per_image[int(image[0, 0, 0])]
        return SegmentEdges(tuple(points), np.array([10 * len(p) for p in points]))


def test_image_descriptors_uses_segmenter_edge_points():
    pl, _ = blob_edges()
    pr, _ = blob_edges(angle=70)
    left = np.zeros((4, 4, 3), np.uint8)
    right = np.ones((4, 4, 3), np.uint8)
    seg = _FakeSegmenter({0: [pl, pr], 1: [pr, np.empty((0, 2))]})
    F = D.image_descriptors(left, right, seg)
    np.testing.assert_array_equal(F[0], D.stereo_descriptor(pl, pr))
    assert np.isnan(F[1]).all()
    d = D.describe_stereo(left, right, seg, region=(0, 0, 2, 2))
    np.testing.assert_array_equal(d.descriptors, F)
    assert seg.regions[-2:] == [(0, 0, 2, 2)] * 2
    assert d.visible.tolist() == [True, False] and d.left.areas.tolist() == [10 * len(pl),
                                                                            10 * len(pr)]


def test_min_area_makes_a_fragment_invisible():
    pl, _ = blob_edges()
    pr, _ = blob_edges(angle=70)
    seg = _FakeSegmenter({0: [pl, pr], 1: [pr, pl]})
    left, right = np.zeros((4, 4, 3), np.uint8), np.ones((4, 4, 3), np.uint8)
    full = D.image_descriptors(left, right, seg)
    assert np.isfinite(full).all()
    # segment 2's left mask is 10 * len(pr) px: a threshold just above hides it only
    area = np.array([[0, 10 * len(pr) + 1], [0, 0]])
    H = D.image_descriptors(left, right, seg, min_area=area)
    assert np.isnan(H[1]).all()
    np.testing.assert_array_equal(H[0], full[0])
    assert np.isnan(D.image_descriptors(left, right, seg, min_area=10**9)).all()
    with pytest.raises(ValueError, match=r"min_area must be .* \(2, 2\)"):
        D.image_descriptors(left, right, seg, min_area=[1, 2, 3])
    with pytest.raises(ValueError, match="min_area must be >= 0"):
        D.image_descriptors(left, right, seg, min_area=-1)


def test_describe_stereo_on_a_fitted_segmenter_matches_frame_descriptors():
    img, _ = _image_with_blob()
    from snakelab.segmentation import ColorSegmenter

    rng = np.random.default_rng(1)
    img = np.clip(img.astype(int) + rng.integers(-8, 9, img.shape), 0, 255).astype(np.uint8)
    seg = ColorSegmenter(segment_colors=[(40, 40, 230)]).fit(img)
    d = D.describe_stereo(img, img, seg, n_bins=60, sigma=2.0)
    e = seg.edge_points(img)
    np.testing.assert_array_equal(d.descriptors, D.frame_descriptors(e, e, n_bins=60, sigma=2.0))


# ---------------------------------------------------------------- HoG

def _image_with_blob(**kw):
    _, mask = blob_edges(**kw)
    img = np.full(mask.shape + (3,), 90, np.uint8)
    img[mask] = (40, 40, 230)
    return img, mask


@pytest.mark.parametrize("axes", [(60, 18), (20, 6), (150, 40)])
def test_hog_fixed_length(axes):
    img, mask = _image_with_blob(axes=axes)
    h = D.hog_descriptor(img, mask)
    assert h.shape == (D.hog_length(),) == (324,)
    assert np.isfinite(h).all() and h.max() > 0


def test_hog_matches_skimage_on_window():
    img, mask = _image_with_blob()
    patch = D.segment_window(img, mask)
    assert patch.shape == (64, 64) and patch.dtype == np.uint8
    ref = hog(patch, orientations=9, pixels_per_cell=(16, 16), cells_per_block=(2, 2),
              block_norm="L2-Hys")
    np.testing.assert_allclose(D.hog_descriptor(img, mask), ref)


def test_hog_nan_when_invisible_and_stereo():
    img, mask = _image_with_blob()
    empty = np.zeros_like(mask)
    assert np.isnan(D.hog_descriptor(img, empty)).all()
    s = D.hog_stereo_descriptor(img, img, mask, mask)
    assert s.shape == (648,) and np.isfinite(s).all()
    assert np.isnan(D.hog_stereo_descriptor(img, img, mask, empty)).all()
    F = D.frame_hog_descriptors(img, img, np.stack([mask, empty]), np.stack([mask, mask]))
    assert F.shape == (2, 648)
    np.testing.assert_allclose(F[0], s)
    assert np.isnan(F[1]).all()


def test_hog_window_at_image_border():
    img, mask = _image_with_blob(center=(5, 470), axes=(40, 12))
    patch = D.segment_window(img, mask, window=32)
    assert patch.shape == (32, 32)
    assert D.hog_descriptor(img, mask, window=32, pixels_per_cell=8).shape == (D.hog_length(32, 9, 8, 2),)


def test_hog_deterministic_and_errors():
    img, mask = _image_with_blob()
    assert D.hog_descriptor(img, mask).tobytes() == D.hog_descriptor(img.copy(), mask).tobytes()
    with pytest.raises(TypeError, match="image must be a uint8 image"):
        D.hog_descriptor(img.astype(float), mask)
    with pytest.raises(ValueError, match="mask must have the image's shape"):
        D.hog_descriptor(img, mask[:-1])
    with pytest.raises(ValueError, match="window .* must hold at least"):
        D.hog_length(window=16, pixels_per_cell=16, cells_per_block=2)
    with pytest.raises(ValueError, match="masks_left and masks_right must both have shape"):
        D.frame_hog_descriptors(img, img, mask, mask)
    # size-like options are bounded: a huge window or margin is refused, not allocated
    with pytest.raises(ValueError, match=r"window must be an integer in \[8, 512\]"):
        D.hog_descriptor(img, mask, window=10**6)
    with pytest.raises(ValueError, match=r"margin must be a real number in \[0, 10\]"):
        D.segment_window(img, mask, margin=1e9)
    with pytest.raises(ValueError, match=r"orientations must be an integer in \[1, 180\]"):
        D.hog_length(orientations=10**7)


def test_check_hog_options():
    assert D.check_hog_options() == {**D.HOG_DEFAULTS, "masked": False}
    with pytest.raises(ValueError, match="unknown"):
        D.check_hog_options({"cell": 3})
    with pytest.raises(TypeError, match="hog_options must be a dict"):
        D.check_hog_options("big")
    with pytest.raises(TypeError, match="masked must be True or False"):
        D.check_hog_options({"masked": 1})


def test_module_tables_are_read_only_and_still_usable():
    for table in (D.PAPER_STABILITY, D.HOG_DEFAULTS, D.HOG_LIMITS):
        with pytest.raises(TypeError, match="does not support item assignment"):
            table["window"] = 1
    # the read-only defaults (any mapping) are accepted back as options; the checked
    # options are a fresh plain dict, so editing them leaves the defaults alone
    opts = D.check_hog_options(D.HOG_DEFAULTS)
    assert type(opts) is dict and opts == {**D.HOG_DEFAULTS, "masked": False}
    opts["window"] = 8
    assert D.HOG_DEFAULTS["window"] == 64 and D.check_hog_options()["window"] == 64
    assert D.check_hog_options(types.MappingProxyType({"window": 32}))["window"] == 32
    assert D.hog_length() == D.hog_length(**{k: D.HOG_DEFAULTS[k] for k in
                                              ("window", "orientations", "pixels_per_cell",
                                               "cells_per_block")}) == 324


# ---------------------------------------------------------------- stability

def test_percent_difference_hand_computed():
    ref = np.array([2.0, 0.0, 4.0])
    h = np.array([[3.0, 1.0, 4.0], [2.0, 0.0, 4.0]])
    np.testing.assert_allclose(D.percent_difference(h, ref, empty="floor", floor=1.0), [50.0, 0.0])
    np.testing.assert_allclose(D.percent_difference(h, ref, empty="exclude", floor=0.0), [25.0, 0.0])
    np.testing.assert_allclose(D.percent_difference(h, ref, empty="exclude", floor=3.0), [0.0, 0.0])
    with pytest.raises(ValueError, match="empty must be 'floor' or 'exclude'"):
        D.percent_difference(h, ref, empty="none")
    with pytest.raises(ValueError, match="floor must be > 0"):
        D.percent_difference(h, ref, empty="floor", floor=0.0)
    with pytest.raises(ValueError, match="matching h_ref"):
        D.percent_difference(h[:, :2], ref)


@pytest.mark.parametrize("subbin", [False, True])
def test_stability_slope_positive_and_roughly_linear(subbin):
    pts, _ = blob_edges()
    r = D.descriptor_stability(pts, rng=0, n_trials=60, subbin=subbin)
    assert r["slope"] > 0 and r["slope_origin"] > 0
    assert r["r2"] > 0.9
    assert r["mean_pd"][-1] > r["mean_pd"][0]
    lv = list(r["noise_levels"])
    assert r["mean_pd"][lv.index(0.5)] < r["mean_pd"][lv.index(2.0)] < r["mean_pd"][lv.index(8.0)]
    assert r["pd_2px"] > r["pd_0.5px"] > 0
    assert r["n_trials"] == 60 and r["n_points"] == len(pts)


def test_stability_deterministic_and_seeded():
    pts, _ = blob_edges()
    a = D.descriptor_stability(pts, rng=3, n_trials=20)
    b = D.descriptor_stability(pts, rng=np.random.default_rng(3), n_trials=20)
    c = D.descriptor_stability(pts, rng=4, n_trials=20)
    np.testing.assert_array_equal(a["mean_pd"], b["mean_pd"])
    assert not np.array_equal(a["mean_pd"], c["mean_pd"])


def test_stability_errors():
    pts, _ = blob_edges()
    with pytest.raises(TypeError, match="rng must be"):
        D.descriptor_stability(pts, rng=None)
    with pytest.raises(ValueError, match="noise_levels must hold at least two positive"):
        D.descriptor_stability(pts, rng=0, noise_levels=[0.0, 1.0])
    with pytest.raises(ValueError, match="at least one edge point"):
        D.descriptor_stability(np.empty((0, 2)), rng=0)
    with pytest.raises(ValueError, match="empty must be"):
        D.descriptor_stability(pts, rng=0, empty="zero")
    with pytest.raises(ValueError, match=r"n_trials must be an integer in \[1, 100000\]"):
        D.descriptor_stability(pts, rng=0, n_trials=10**9)
    with pytest.raises(ValueError, match="at most 1000 levels"):
        D.descriptor_stability(pts, rng=0, noise_levels=np.arange(1, 2000))


def test_stability_in_batches_equals_one_batch(monkeypatch):
    pts, _ = blob_edges()
    whole = D.descriptor_stability(pts, rng=3, n_trials=50)
    monkeypatch.setattr(D, "_STABILITY_CHUNK", 7 * len(pts))  # batches of 7 centres
    np.testing.assert_allclose(D.descriptor_stability(pts, rng=3, n_trials=50)["mean_pd"],
                               whole["mean_pd"], rtol=1e-12)


def test_relative_change():
    ref = np.array([3.0, 4.0])
    np.testing.assert_allclose(D.relative_change([[3.0, 4.0], [0.0, 4.0]], ref), [0.0, 0.6])
    assert np.isnan(D.relative_change([np.nan, 1.0], ref))
    with pytest.raises(ValueError, match="matching h_ref"):
        D.relative_change([1.0, 2.0, 3.0], ref)
