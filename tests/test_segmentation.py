"""Segmentation: K-means in CIELAB (a, b), the look-up table, masks, Sobel edges, errors."""

import warnings

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from sklearn.base import clone
from sklearn.exceptions import NotFittedError

from snakelab.camera import StereoRig
from snakelab.dataset import sample_workspace
from snakelab.render import render_stereo
from snakelab.robot import DEFAULT_COLORS_BGR, Robot
from snakelab.segmentation import (
    ColorSegmenter,
    SuspiciousInputWarning,
    _ab_index,
    bgr_to_ab,
    boundary_error_profile,
    image_ab,
    make_segmenter,
    mask_iou,
    shading_distance,
    sobel_edge_points,
    stereo_iou,
)

COLORS = DEFAULT_COLORS_BGR[:3]


def draw_scene(rng, size=(320, 240), colors=COLORS, noise=4.0, n_vertices=6):
    """A grey textured background with one filled convex polygon per colour, drawn by cv2.

    Returns the BGR image and the true masks (later polygons occlude earlier ones).
    """
    W, H = size
    tex = cv2.resize(rng.normal(0.0, 1.0, (H // 8, W // 8)).astype(np.float32), (W, H),
                     interpolation=cv2.INTER_CUBIC)
    grey = np.clip(125.0 + 30.0 * tex, 0, 255)
    img = np.repeat(grey[..., None], 3, axis=2)
    truth = np.zeros((len(colors), H, W), dtype=bool)
    for k, color in enumerate(colors):
        center = rng.uniform([40, 40], [W - 40, H - 40])
        pts = np.rint(center + rng.normal(0.0, 22.0, (n_vertices, 2))).astype(np.int32)
        poly = np.zeros((H, W), np.uint8)
        cv2.fillPoly(poly, [cv2.convexHull(pts)], 1)
        inside = poly.astype(bool)
        truth[:k, inside] = False
        truth[k] = inside
        img[inside] = color
    img = np.clip(img + rng.normal(0.0, noise, img.shape), 0, 255).astype(np.uint8)
    return img, truth


@pytest.fixture(scope="module")
def scene():
    return draw_scene(np.random.default_rng(3))


@pytest.fixture(scope="module")
def fitted(scene):
    return ColorSegmenter(segment_colors=COLORS).fit(scene[0])


# ---------------------------------------------------------------- colour conversion
def test_bgr_to_ab_matches_cvtcolor_and_grey_is_neutral():
    colors = np.array([[128, 128, 128], [0, 0, 0], [255, 255, 255], [40, 40, 230]])
    ab = bgr_to_ab(colors)
    lab = cv2.cvtColor(colors.astype(np.uint8)[None], cv2.COLOR_BGR2LAB)[0]
    np.testing.assert_array_equal(ab, lab[:, 1:])
    np.testing.assert_array_equal(ab[:3], 128)
    assert ab[3, 0] > 170  # red: large a


def test_ab_index_is_a_plus_256_b(scene):
    img = scene[0]
    lab = cv2.cvtColor(img, cv2.COLOR_BGR2LAB)
    expected = lab[..., 1].astype(np.int64) + 256 * lab[..., 2].astype(np.int64)
    np.testing.assert_array_equal(_ab_index(lab), expected.ravel())
    np.testing.assert_array_equal(image_ab(img), lab[..., 1:])


# ---------------------------------------------------------------- fitting / matching
def test_kmeans_recovers_marker_colours_and_assigns_segments(fitted):
    seg = fitted
    marker_ab = bgr_to_ab(COLORS)
    for k in range(3):
        (idx,) = np.nonzero(seg.cluster_segment_ == k)
        assert idx.size >= 1
        d = np.linalg.norm(seg.cluster_centers_[idx] - marker_ab[k], axis=1)
        assert d.min() < 3.0  # noise is symmetric: the cluster centre sits on the marker
    # the most neutral cluster (index 0 by the chroma ordering) is background
    assert seg.cluster_segment_[0] == -1
    chroma = np.hypot(*(seg.cluster_centers_ - 128).T)
    assert np.all(np.diff(chroma) >= 0)
    assert seg.n_clusters_ == 5 and seg.image_size_ == (320, 240)


def test_masks_match_truth_on_fit_frame_and_on_a_new_frame(fitted, scene):
    np.testing.assert_array_less(0.99, mask_iou(fitted.masks(scene[0]), scene[1]))
    img2, truth2 = draw_scene(np.random.default_rng(11))
    np.testing.assert_array_less(0.99, mask_iou(fitted.masks(img2), truth2))


def test_predict_labels_and_masks_agree(fitted, scene):
    labels = fitted.predict(scene[0])
    assert labels.shape == (240, 320) and labels.dtype == np.uint8
    assert set(np.unique(labels)) <= {0, 1, 2, 3}
    masks = fitted.masks(scene[0])
    assert masks.shape == (3, 240, 320) and masks.dtype == np.bool_
    for k in range(3):
        np.testing.assert_array_equal(masks[k], labels == k + 1)


def test_lookup_table_equals_kmeans_predict_per_pixel(fitted, scene):
    """Oracle: per-pixel KMeans.predict on (a, b), mapped through the cluster->segment map."""
    seg = fitted
    ab = image_ab(scene[0]).reshape(-1, 2).astype(np.float64)
    km_cluster = seg.kmeans_.predict(ab)
    order = np.argsort(np.hypot(*(seg.kmeans_.cluster_centers_ - 128).T), kind="stable")
    rank = np.argsort(order)
    expected = (seg.cluster_segment_[rank[km_cluster]] + 1).reshape(240, 320)
    np.testing.assert_array_equal(seg.predict(scene[0]), expected)
    np.testing.assert_array_equal(seg.label_lut_[ab[:, 0].astype(int), ab[:, 1].astype(int)],
                                  expected.ravel())


def test_manual_cluster_choice_equals_automatic_matching(fitted, scene):
    manual = [np.flatnonzero(fitted.cluster_segment_ == k).tolist() for k in range(3)]
    seg = ColorSegmenter(segment_clusters=manual, n_clusters=fitted.n_clusters_).fit(scene[0])
    np.testing.assert_array_equal(seg.cluster_segment_, fitted.cluster_segment_)
    np.testing.assert_array_equal(seg.predict(scene[0]), fitted.predict(scene[0]))
    assert np.all(np.isnan(seg.segment_ab_))
    single = ColorSegmenter(segment_clusters=[m[0] for m in manual], n_clusters=5).fit(scene[0])
    assert single.n_segments_ == 3


def test_fit_is_deterministic(scene):
    a = ColorSegmenter(segment_colors=COLORS, random_state=7).fit(scene[0])
    b = ColorSegmenter(segment_colors=COLORS, random_state=7).fit(scene[0])
    np.testing.assert_array_equal(a.cluster_centers_, b.cluster_centers_)
    np.testing.assert_array_equal(a.label_lut_, b.label_lut_)


def test_constructor_stores_parameters_untouched():
    colors = [[1, 2, 3]]
    seg = ColorSegmenter(colors, n_clusters=4, morphology="open", random_state=5)
    assert seg.segment_colors is colors and seg.n_clusters == 4 and seg.morphology == "open"
    assert not hasattr(seg, "label_lut_")
    assert seg.get_params()["max_color_distance"] == 15.0
    copy = clone(seg.set_params(kernel_size=5))
    assert copy.kernel_size == 5 and copy.segment_colors == colors


def test_non_contiguous_views_are_accepted(fitted, scene):
    flipped = scene[0][:, ::-1]
    np.testing.assert_array_equal(fitted.predict(flipped), fitted.predict(scene[0])[:, ::-1])


def test_far_cluster_is_never_a_segment_and_unseen_segment_is_empty():
    """Two markers drawn, three given; an extra brown patch must stay background."""
    rng = np.random.default_rng(5)
    brown = (30, 80, 140)  # 20 from red's shading line in (a, b), more from green and blue
    img, truth = draw_scene(rng, colors=(COLORS[0], COLORS[1], brown))
    with pytest.warns(RuntimeWarning, match=r"segment\(s\) \[3\]"):
        seg = ColorSegmenter(segment_colors=COLORS, n_clusters=6).fit(img)
    masks = seg.masks(img)
    np.testing.assert_array_less(0.99, mask_iou(masks[:2], truth[:2]))
    assert not masks[2].any()
    assert not np.any(seg.predict(img)[truth[2]] > 0)  # the brown patch is background
    edges = seg.edge_points(img)
    assert edges[2].shape == (0, 2) and edges[2].dtype == np.float64
    assert edges[0].shape[0] > 0


def test_max_color_distance_rejects_a_cluster_off_the_marker(scene):
    shifted = np.clip(np.asarray(COLORS) + [[0, 0, 0], [0, 0, 0], [0, 90, 0]], 0, 255)
    with pytest.warns(RuntimeWarning, match="max_color_distance"):
        seg = ColorSegmenter(segment_colors=shifted, max_color_distance=10.0).fit(scene[0])
    assert not seg.masks(scene[0])[2].any()


def test_shading_distance_by_hand():
    marker = np.array([[188.0, 208.0]])  # v = (60, 80), |v| = 100
    pts = np.array([[188.0, 208.0],     # the marker: 0
                    [158.0, 168.0],     # half chroma, on the line: 0
                    [158.0 + 8, 168.0 - 6],  # 10 off the line, perpendicular
                    [248.0, 288.0],     # twice the chroma: 100 past the marker
                    [131.0, 132.0],     # t = 0.05 < 0.3: too grey
                    [68.0, 48.0]])      # opposite hue
    d = shading_distance(pts, marker, 0.3)[:, 0]
    np.testing.assert_allclose(d[:4], [0.0, 0.0, 10.0, 100.0], atol=1e-12)
    assert np.isinf(d[4]) and np.isinf(d[5])
    # t = 0.2 is accepted with min_chroma_fraction 0.1
    assert shading_distance([[140.0, 144.0]], marker, 0.1)[0, 0] == pytest.approx(0.0)


def test_a_segment_in_shadow_is_still_matched():
    """A marker drawn at 45 % brightness: far from the marker in (a, b), on its shading line."""
    dark = tuple(int(0.45 * c) for c in COLORS[1])
    img, truth = draw_scene(np.random.default_rng(8), colors=(COLORS[0], dark, COLORS[2]))
    assert np.linalg.norm(bgr_to_ab([dark])[0] - bgr_to_ab([COLORS[1]])[0]) > 30
    seg = ColorSegmenter(segment_colors=COLORS).fit(img)
    np.testing.assert_array_less(0.99, mask_iou(seg.masks(img), truth))


# ---------------------------------------------------------------- morphology
def test_morphology_open_removes_specks_and_close_fills_holes(scene):
    img, truth = scene[0].copy(), scene[1]
    rng = np.random.default_rng(9)
    bg = np.argwhere(~truth.any(0))
    specks = bg[rng.choice(len(bg), 40, replace=False)]
    img[specks[:, 0], specks[:, 1]] = COLORS[0]
    inner = np.argwhere(cv2.erode(truth[1].view(np.uint8), np.ones((7, 7), np.uint8)) > 0)
    hole = inner[len(inner) // 2]
    img[hole[0], hole[1]] = (128, 128, 128)

    raw = ColorSegmenter(segment_colors=COLORS).fit(scene[0])
    m_raw = raw.masks(img)
    assert m_raw[0][specks[:, 0], specks[:, 1]].all() and not m_raw[1][tuple(hole)]

    opened = ColorSegmenter(segment_colors=COLORS, morphology="open").fit(scene[0])
    m_open = opened.masks(img)
    assert not m_open[0][specks[:, 0], specks[:, 1]].any()
    np.testing.assert_array_less(0.95, mask_iou(m_open, truth))

    closed = ColorSegmenter(segment_colors=COLORS, morphology="close").fit(scene[0])
    assert closed.masks(img)[1][tuple(hole)]

    both = ColorSegmenter(segment_colors=COLORS, morphology="open-close", kernel_size=5)
    both.fit(scene[0])
    m_both, e_both = both.masks_and_edges(img)
    labels = both.predict(img)
    for k in range(3):
        np.testing.assert_array_equal(labels == k + 1, m_both[k] & ~m_both[:k].any(0))
        np.testing.assert_array_equal(e_both[k], sobel_edge_points(m_both[k]))


def test_morphology_on_the_bounding_box_equals_whole_image(scene):
    seg = ColorSegmenter(segment_colors=COLORS, morphology="open-close", kernel_size=5)
    seg.fit(scene[0])
    labels = seg._raw_labels(scene[0])
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    for k, mask in enumerate(seg.masks(scene[0])):
        m = (labels == k + 1).view(np.uint8)
        full = cv2.morphologyEx(cv2.morphologyEx(m, cv2.MORPH_OPEN, kernel), cv2.MORPH_CLOSE,
                                kernel)
        np.testing.assert_array_equal(mask, full.astype(bool))


# ---------------------------------------------------------------- edges
def _full_sobel_points(mask):
    m = mask.astype(np.uint8)
    gx = cv2.Sobel(m, cv2.CV_16S, 1, 0, ksize=3)
    gy = cv2.Sobel(m, cv2.CV_16S, 0, 1, ksize=3)
    y, x = np.nonzero(np.hypot(gx.astype(float), gy.astype(float)) > 0)
    return np.column_stack([x, y]).astype(float)


def test_edges_of_a_rectangle_by_hand():
    mask = np.zeros((20, 30), bool)
    mask[5:10, 8:20] = True  # 5 rows x 12 columns
    pts = sobel_edge_points(mask)
    # the nonzero-gradient band: the 7 x 14 ring around the outline minus the 3 x 10 core
    # (the diagonal neighbour makes even the ring's outer corners nonzero)
    assert len(pts) == 7 * 14 - 3 * 10
    assert pts[:, 0].min() == 7 and pts[:, 0].max() == 20
    assert pts[:, 1].min() == 4 and pts[:, 1].max() == 10
    np.testing.assert_array_equal(pts, _full_sobel_points(mask))


@given(st.integers(0, 2**32 - 1), st.integers(1, 6), st.booleans())
def test_edges_on_bounding_box_equal_whole_image_sobel(seed, n_shapes, at_border):
    rng = np.random.default_rng(seed)
    H, W = 40, 50
    mask = np.zeros((H, W), np.uint8)
    for _ in range(n_shapes):
        c = rng.integers([0, 0], [W, H])
        cv2.circle(mask, (int(c[0]), int(c[1])), int(rng.integers(1, 8)), 1, -1)
    if at_border:
        mask[:, :3] = 1
    pts = sobel_edge_points(mask.astype(bool))
    np.testing.assert_array_equal(pts, _full_sobel_points(mask))
    np.testing.assert_array_equal(sobel_edge_points(mask * 255), pts)
    # every edge pixel has an 8-neighbour (or is itself) on the other side of the outline
    x, y = pts.T.astype(int)
    dil = cv2.dilate(mask, np.ones((3, 3), np.uint8))
    ero = cv2.erode(mask, np.ones((3, 3), np.uint8))
    assert np.all(dil[y, x] == 1) and np.all(ero[y, x] == 0)


def test_empty_mask_gives_empty_points_and_method_delegates(fitted):
    empty = np.zeros((10, 12), bool)
    for pts in (sobel_edge_points(empty), fitted.edges(empty)):
        assert pts.shape == (0, 2) and pts.dtype == np.float64


def test_edge_points_of_every_segment(fitted, scene):
    pts = fitted.edge_points(scene[0])
    masks, pts2 = fitted.masks_and_edges(scene[0])
    assert len(pts) == 3
    for k in range(3):
        np.testing.assert_array_equal(pts[k], _full_sobel_points(masks[k]))
        np.testing.assert_array_equal(pts[k], pts2[k])


def test_bgr_table_gives_exactly_the_lab_labels(fitted, scene):
    """The 24-bit BGR -> label table is cvtColor(BGR2LAB) + the (a, b) table, pixel for pixel."""
    rng = np.random.default_rng(11)
    noise = rng.integers(0, 256, size=(64, 96, 3), dtype=np.uint8)
    for image in (scene[0], noise, scene[0][5:60, 7:90]):  # also a non-contiguous crop
        lab = cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_BGR2LAB)
        expected = fitted.label_lut_[lab[..., 1], lab[..., 2]]
        np.testing.assert_array_equal(fitted._raw_labels(np.ascontiguousarray(image)), expected)


def test_edge_points_in_a_region_equal_the_whole_image(fitted, scene):
    image, truth = scene
    ys, xs = np.nonzero(truth.any(axis=0))
    region = (int(xs.min()) - 3, int(ys.min()) - 3, int(xs.max()) + 4, int(ys.max()) + 4)
    whole = fitted.edge_points(image)
    part = fitted.edge_points(image, region=region)
    for a, b in zip(whole, part, strict=True):
        np.testing.assert_array_equal(a, b)
    # a region missing a segment sees none of it, the others unchanged
    x_split = int(np.nonzero(truth[0])[1].max()) + 3
    left_part = fitted.edge_points(image, region=(0, 0, x_split, image.shape[0]))
    inside = [k for k in range(3) if np.nonzero(truth[k])[1].max() < x_split - 3]
    for k in inside:
        np.testing.assert_array_equal(left_part[k], whole[k])


@pytest.mark.parametrize("region", [(0, 0, 10_000, 10), (5, 5, 5, 10), (0.5, 0, 10, 10), "all"])
def test_bad_region_is_named(fitted, scene, region):
    with pytest.raises(ValueError, match="region must be integer pixels"):
        fitted.edge_points(scene[0], region=region)


# ---------------------------------------------------------------- IoU
def test_mask_iou_by_hand():
    a = np.zeros((2, 4, 4), bool)
    b = np.zeros((2, 4, 4), bool)
    a[0, :2, :2] = True  # 4 px
    b[0, :2, 1:3] = True  # 4 px, 2 shared -> 2 / 6
    assert mask_iou(a, b)[0] == pytest.approx(1 / 3)
    assert mask_iou(a, b)[1] == 1.0  # both empty
    with pytest.raises(ValueError, match="pred and truth"):
        mask_iou(a, b[0])


def test_boundary_error_profile_by_hand():
    truth = np.zeros((20, 20), bool)
    truth[5:15, 5:15] = True
    pred = np.zeros_like(truth)
    pred[5:15, 6:16] = True  # shifted right by one pixel: a 1-px FP and FN column
    pred[1, 1] = True        # a speck 4 + 4 px (city block) from the square
    fp, fn = boundary_error_profile(pred, truth, max_distance=3)
    np.testing.assert_array_equal(fp, [10, 0, 0, 1])
    np.testing.assert_array_equal(fn, [10, 0, 0, 0])
    with pytest.raises(ValueError, match="pred and truth"):
        boundary_error_profile(pred, truth[:5])


# ---------------------------------------------------------------- errors
def test_predict_before_fit_raises(scene):
    with pytest.raises(NotFittedError, match="fit"):
        ColorSegmenter(segment_colors=COLORS).predict(scene[0])


@pytest.mark.parametrize("bad, exc, match", [
    (np.zeros((8, 8, 3), np.float32), TypeError, r"image must have dtype uint8"),
    (np.zeros((8, 8), np.uint8), ValueError, r"image must have shape \(H, W, 3\)"),
    (np.zeros((8, 8, 4), np.uint8), ValueError, r"3-channel"),
    ([[1, 2, 3]], TypeError, r"image must be a numpy array"),
])
def test_bad_images_are_rejected(fitted, bad, exc, match):
    with pytest.raises(exc, match=match):
        fitted.predict(bad)
    with pytest.raises(exc, match=match):
        ColorSegmenter(segment_colors=COLORS).fit(bad)


def test_image_of_another_size_is_rejected(fitted, scene):
    with pytest.raises(ValueError, match=r"fitted size \(width, height\) = \(320, 240\)"):
        fitted.masks(scene[0][:200])
    with pytest.raises(ValueError, match="fitted size"):
        fitted.edge_points(np.ascontiguousarray(scene[0].transpose(1, 0, 2)))


@pytest.mark.parametrize("kwargs, exc, match", [
    ({}, ValueError, "give segment_colors"),
    ({"segment_colors": [[1, 2]]}, ValueError, r"segment_colors must have shape \(n_seg, 3\)"),
    ({"segment_colors": [[1, 2, 300]]}, ValueError, "0..255"),
    ({"segment_colors": COLORS, "n_clusters": 3}, ValueError,
     r"n_clusters must be an integer in \[4, 255\]"),
    ({"segment_colors": COLORS, "n_clusters": 10**6}, ValueError,
     r"n_clusters must be an integer in \[4, 255\]"),
    ({"segment_colors": COLORS, "n_clusters": 4.5}, TypeError, "n_clusters"),
    ({"segment_clusters": [1, 7], "n_clusters": 5}, ValueError, r"indices in 0\.\.4"),
    ({"segment_clusters": [1, [2, 1]], "n_clusters": 5}, ValueError, "two segments"),
    ({"segment_clusters": 3}, TypeError, "segment_clusters must be a sequence"),
    ({"segment_clusters": [1, []]}, TypeError, r"segment_clusters\[1\]"),
    ({"segment_clusters": [1, 2], "segment_colors": COLORS}, ValueError, "3 colours"),
    ({"segment_colors": COLORS, "morphology": "erode"}, ValueError, "morphology must be one of"),
    ({"segment_colors": COLORS, "morphology": "open", "kernel_size": 4}, ValueError, "odd"),
    ({"segment_colors": COLORS, "max_color_distance": -1}, ValueError, "max_color_distance"),
    ({"segment_colors": COLORS, "min_chroma_fraction": 1.5}, ValueError, r"min_chroma_fraction"),
    ({"segment_colors": COLORS, "n_init": 0}, ValueError, "n_init"),
    # size-like options are bounded to what means something, with the range named
    ({"segment_colors": COLORS, "morphology": "open", "kernel_size": 10**6}, ValueError,
     r"kernel_size must be an integer in \[1, 51\]"),
    ({"segment_colors": COLORS, "n_init": 10**6}, ValueError,
     r"n_init must be an integer in \[1, 100\]"),
    ({"segment_colors": COLORS, "max_color_distance": 1e9}, ValueError,
     r"max_color_distance must be a real number in \(0, 360.6\]"),
    ({"segment_colors": COLORS, "max_color_distance": np.nan}, ValueError, "max_color_distance"),
])
def test_bad_parameters_are_rejected_at_fit(scene, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        ColorSegmenter(**kwargs).fit(scene[0])


def test_flat_image_has_too_few_colours():
    with pytest.raises(ValueError, match="distinct"):
        ColorSegmenter(segment_colors=COLORS).fit(np.full((10, 10, 3), 128, np.uint8))


def test_bad_masks_are_rejected():
    with pytest.raises(ValueError, match=r"mask must be a 2-D"):
        sobel_edge_points(np.zeros((2, 3, 3), bool))
    with pytest.raises(TypeError, match="mask must have dtype bool or uint8"):
        sobel_edge_points(np.zeros((3, 3), np.float64))


def test_no_warning_when_all_segments_are_seen(scene):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ColorSegmenter(segment_colors=COLORS).fit(scene[0])


# ---------------------------------------------------------------- rendered frames
@pytest.fixture(scope="module")
def rendered():
    """20 stereo frames of the standard workspace, textured bench, sensor noise on."""
    robot = Robot()
    configs = sample_workspace(20, np.random.default_rng(2012))
    frames = render_stereo(robot, StereoRig.default(), configs, rng=5, background="bench",
                           noise_sigma=4.0)
    return robot, frames, ColorSegmenter(segment_colors=robot.colors).fit(frames[0].left)


def test_kmeans_recovers_marker_colours_on_a_rendered_frame(rendered):
    robot, frames, seg = rendered
    marker_ab = bgr_to_ab(robot.colors)
    for k in range(robot.n_segments):
        centres = seg.cluster_centers_[seg.cluster_segment_ == k]
        assert len(centres) >= 1
        # the shaded sleeve keeps the marker's hue: centres sit on its shading line
        assert shading_distance(centres, marker_ab[k:k + 1]).max() < 3.0
        hue = np.degrees(np.arctan2(*(centres - 128).T[::-1]))
        marker_hue = np.degrees(np.arctan2(*(marker_ab[k] - 128)[::-1]))
        np.testing.assert_allclose(hue, marker_hue, atol=3.0)


def test_automatic_assignment_matches_the_rendered_segments(rendered):
    """Oracle: each cluster's pixels in the fit frame mostly belong to its assigned segment."""
    robot, frames, seg = rendered
    img, truth = frames[0].left, frames[0].masks_left
    gt_label = np.zeros(img.shape[:2], np.intp)
    for k in range(robot.n_segments):
        gt_label[truth[k]] = k + 1
    ab = image_ab(img).reshape(-1, 2)
    cluster = seg.cluster_lut_[ab[:, 0], ab[:, 1]]
    for c in range(seg.n_clusters_):
        votes = np.bincount(gt_label.ravel()[cluster == c], minlength=robot.n_segments + 1)
        assert np.argmax(votes) - 1 == seg.cluster_segment_[c]
    assert sorted(set(seg.cluster_segment_.tolist()) - {-1}) == [0, 1, 2]


def test_iou_against_rendered_masks_is_at_least_0_9(rendered):
    robot, frames, seg = rendered
    iou = stereo_iou(seg, frames)  # (20 frames, 2 cameras, 3 segments)
    assert iou.shape == (20, 2, 3)
    np.testing.assert_array_equal(iou[4, 1], mask_iou(seg.masks(frames[4].right),
                                                      frames[4].masks_right))
    assert np.all(iou.mean(axis=(0, 1)) >= 0.9)
    assert np.all(iou >= 0.85)


def test_rendered_edges_hug_the_true_outline(rendered):
    robot, frames, seg = rendered
    f = frames[3]
    for k, pts in enumerate(seg.edge_points(f.right)):
        truth = f.masks_right[k].view(np.uint8)
        outline = cv2.morphologyEx(truth, cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8))
        dist = cv2.distanceTransform(1 - outline, cv2.DIST_L2, 3)
        x, y = pts.T.astype(int)
        assert len(pts) > 100 and np.median(dist[y, x]) <= 1.0


# ---------------------------------------------------------------- conventions and new API
def test_init_stores_only_parameters_and_fit_learns_underscore_attributes(scene):
    seg = ColorSegmenter(segment_colors=COLORS, morphology="open")
    assert vars(seg) == seg.get_params()  # no work in __init__
    fitted = seg.fit(scene[0])
    assert fitted is seg
    seg.predict(scene[0])  # builds the BGR table cache
    learned = set(vars(seg)) - set(seg.get_params())
    assert learned - {"_bgr_cache"} and all(a.endswith("_") for a in learned - {"_bgr_cache"})


def test_refit_that_fails_keeps_the_fitted_state(fitted, scene):
    seg = clone(fitted).fit(scene[0])
    before = seg.predict(scene[0])
    with pytest.raises(ValueError, match="distinct"):
        seg.fit(np.full((10, 10, 3), 128, np.uint8))
    assert seg.image_size_ == (320, 240)
    np.testing.assert_array_equal(seg.predict(scene[0]), before)


def test_bgr_table_cache_follows_a_refit():
    rng = np.random.default_rng(8)
    a, _ = draw_scene(rng)
    b, truth_b = draw_scene(rng, colors=(COLORS[2], COLORS[0], COLORS[1]))
    seg = ColorSegmenter(segment_colors=COLORS).fit(a)
    seg.predict(a)
    seg.set_params(segment_colors=(COLORS[2], COLORS[0], COLORS[1])).fit(b)
    fresh = ColorSegmenter(segment_colors=(COLORS[2], COLORS[0], COLORS[1])).fit(b)
    np.testing.assert_array_equal(seg.predict(b), fresh.predict(b))


def test_pickle_drops_the_table_cache_and_still_labels(fitted, scene):
    import pickle

    fitted.predict(scene[0])
    blob = pickle.dumps(fitted)
    assert len(blob) < 2**20  # not the 16 MB BGR table
    np.testing.assert_array_equal(pickle.loads(blob).predict(scene[0]), fitted.predict(scene[0]))
    assert "_bgr_cache" in vars(fitted)  # pickling did not drop the live object's cache


def test_segment_edges_areas_and_points(fitted, scene):
    image, _ = scene
    e = fitted.segment_edges(image)
    masks = fitted.masks(image)
    np.testing.assert_array_equal(e.areas, masks.sum(axis=(1, 2)))
    for p, q in zip(e.points, fitted.edge_points(image), strict=True):
        np.testing.assert_array_equal(p, q)
    np.testing.assert_array_equal(e.counts, [len(p) for p in e.points])
    with pytest.raises(ValueError, match="one pixel count per segment"):
        type(e)(e.points, e.areas[:2])


def test_rgb_image_at_fit_is_detected(rendered):
    robot, frames, _ = rendered
    with pytest.warns(SuspiciousInputWarning, match="RGB order"):
        ColorSegmenter(segment_colors=robot.colors).fit(frames[0].left[..., ::-1])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ColorSegmenter(segment_colors=robot.colors).fit(frames[0].left)


def test_make_segmenter_is_the_one_factory():
    seg = make_segmenter(3)
    assert seg.segment_colors == DEFAULT_COLORS_BGR[:3] and seg.n_clusters is None
    seg = make_segmenter(2, COLORS[:2], 5, {"morphology": "open"})
    assert (seg.segment_colors, seg.n_clusters, seg.morphology) == (COLORS[:2], 5, "open")
    manual = make_segmenter(3, segmenter_options={"segment_clusters": [1, 2, 3]})
    assert manual.segment_colors is None and manual.segment_clusters == [1, 2, 3]
    with pytest.raises(ValueError, match=r"segment_colors must have shape \(3, 3\)"):
        make_segmenter(3, COLORS[:2])
    with pytest.raises(ValueError, match="must not set 'n_clusters'"):
        make_segmenter(3, None, 5, {"n_clusters": 5})
    with pytest.raises(ValueError, match="must not set 'segment_colors'"):
        make_segmenter(3, segmenter_options={"segment_colors": COLORS})
    with pytest.raises(TypeError, match="unknown keys"):
        make_segmenter(3, segmenter_options={"kernel": 3})
    with pytest.raises(TypeError, match="segmenter_options must be a dict"):
        make_segmenter(3, segmenter_options="open")
    with pytest.raises(ValueError, match="give segment_colors for more than 6"):
        make_segmenter(7)
    with pytest.raises(ValueError, match=r"n_segments must be an integer in \[1, 253\]"):
        make_segmenter(10**6)
    with pytest.raises(ValueError, match="segment_clusters must list 3 segments"):
        make_segmenter(3, segmenter_options={"segment_clusters": [1, 2]})


def test_boundary_profile_bounds_its_bins():
    m = np.zeros((4, 4), bool)
    with pytest.raises(ValueError, match=r"max_distance must be an integer in \[0, 1000\]"):
        boundary_error_profile(m, m, max_distance=10**9)
