"""Tests of the segmentation remedies (colour gate, the robot's own blob, grey-world white
balance), the segmenter saved and loaded, and marker colours proposed from a frame."""

import cv2
import numpy as np
import pytest

from snakelab import persistence, shifts
from snakelab.camera import StereoRig
from snakelab.dataset import sample_workspace
from snakelab.render import Distractor, render_shape, render_stereo
from snakelab.robot import Robot
from snakelab.segmentation import (
    ColorSegmenter,
    make_segmenter,
    preview_segmentation,
    propose_marker_colors,
)

COLORS = ((40, 40, 230), (40, 200, 40), (230, 110, 30))
ROBOT = Robot()
RIG = StereoRig.default()


def _scene(extra=()):
    """A grey, noisy image with three marker bars touching end to end, and extra rectangles."""
    rng = np.random.default_rng(0)
    image = rng.integers(115, 135, (120, 160, 3)).astype(np.uint8)
    for k, color in enumerate(COLORS):
        cv2.rectangle(image, (70, 90 - 30 * k), (85, 119 - 30 * k), color, -1)
    for (x0, y0, x1, y1), color in extra:
        cv2.rectangle(image, (x0, y0), (x1, y1), color, -1)
    return image


@pytest.fixture(scope="module")
def frames():
    configs = sample_workspace(12, np.random.default_rng(5))
    return render_stereo(ROBOT, RIG, configs, rng=5, background="bench", noise_sigma=3.0)


def test_the_colour_gate_keeps_colours_of_other_hues_out_of_the_segments():
    yellow = ((10, 10, 40, 30), (0, 200, 230))  # far from red, green and blue
    image = _scene([yellow])
    paper = ColorSegmenter(segment_colors=COLORS, n_clusters=6).fit(_scene())
    gated = ColorSegmenter(segment_colors=COLORS, n_clusters=6, max_pixel_distance=30).fit(_scene())
    patch = (slice(12, 29), slice(12, 39))
    assert np.all(paper.predict(image)[patch] > 0)   # the paper's Voronoi labelling takes it for a segment
    assert np.all(gated.predict(image)[patch] == 0)   # the gate does not
    bars = paper.predict(_scene()) > 0
    np.testing.assert_array_equal(gated.predict(_scene()) > 0, bars)


def test_the_colour_gate_keeps_a_marker_in_shadow_and_in_brighter_light():
    seg = ColorSegmenter(segment_colors=COLORS, n_clusters=6, max_pixel_distance=30).fit(_scene())
    bars = seg.predict(_scene())
    for gain in (0.6, 1.2):
        lit = shifts.brightness(_scene(), gain)
        np.testing.assert_array_equal(seg.predict(lit)[20:120, 72:84], bars[20:120, 72:84])


def test_the_robots_own_blob_drops_a_marker_coloured_object_apart_from_it():
    far = ((5, 5, 20, 15), COLORS[1])          # green, far from the bars
    near = ((89, 50, 95, 58), COLORS[1])        # green, 3 px right of the green bar
    image = _scene([far, near])
    seg = ColorSegmenter(segment_colors=COLORS, n_clusters=6, connected_gap=0).fit(_scene())
    gap4 = ColorSegmenter(segment_colors=COLORS, n_clusters=6, connected_gap=4).fit(_scene())  # 3 px: kept
    paper = ColorSegmenter(segment_colors=COLORS, n_clusters=6).fit(_scene())
    assert np.all(paper.predict(image)[6:15, 6:20] == 2)
    assert np.all(seg.predict(image)[6:15, 6:20] == 0) and np.all(seg.predict(image)[51:58, 90:95] == 0)
    assert np.all(gap4.predict(image)[51:58, 90:95] == 2)  # within the gap: kept
    np.testing.assert_array_equal(seg.predict(_scene()), paper.predict(_scene()))  # the robot alone: unchanged


def test_a_piece_showing_a_segment_the_main_blob_does_not_is_kept():
    image = _scene()
    image[25:60, 65:90] = 125  # hide segment 3 (the top bar)
    cv2.rectangle(image, (120, 5), (135, 25), COLORS[2], -1)      # a blue piece elsewhere: segment 3
    cv2.rectangle(image, (120, 60), (135, 70), COLORS[0], -1)     # a red piece: segment 1 is in the blob
    seg = ColorSegmenter(segment_colors=COLORS, n_clusters=6, connected_gap=0).fit(_scene())
    labels = seg.predict(image)
    assert np.all(labels[6:25, 121:135] == 3)
    assert np.all(labels[61:70, 121:135] == 0)


def test_grey_world_white_balance_undoes_a_colour_cast(frames):
    image = frames[1].left
    cast = shifts.white_balance(image, 0.25)
    plain = make_segmenter(3).fit(frames[0].left)
    balanced = make_segmenter(3, segmenter_options={"white_balance": True}).fit(frames[0].left)
    truth = frames[1].masks_left

    def iou(seg):
        m = seg.masks(cast)
        return [np.sum(m[k] & truth[k]) / np.sum(m[k] | truth[k]) for k in range(3)]

    assert min(iou(balanced)) > 0.9 and min(iou(balanced)) > min(iou(plain)) + 0.05
    np.testing.assert_allclose(balanced.channel_means_, cv2.mean(frames[0].left)[:3])
    with pytest.raises(TypeError, match="white_balance must be True or False"):
        make_segmenter(3, segmenter_options={"white_balance": "yes"}).fit(frames[0].left)


@pytest.mark.parametrize("options", [{}, {"max_pixel_distance": 30.0, "connected_gap": 0,
                                          "morphology": "open-close", "white_balance": True}])
def test_a_saved_and_loaded_segmenter_labels_every_frame_alike(frames, options, tmp_path):
    seg = make_segmenter(3, segmenter_options=options).fit(frames[0].left)
    seg.predict(frames[0].left)  # builds the 16 MB BGR table cache, which is not saved
    path = persistence.save(seg, tmp_path / "seg")
    assert path.stat().st_size < 1_000_000
    back = persistence.load(path, kind=ColorSegmenter)
    assert "_bgr_cache" not in vars(back) and back.get_params() == seg.get_params()
    for f in frames[1:4]:
        np.testing.assert_array_equal(back.predict(f.right), seg.predict(f.right))
        for a, b in zip(back.edge_points(f.left), seg.edge_points(f.left), strict=True):
            np.testing.assert_array_equal(a, b)


def test_marker_colours_are_proposed_from_the_first_frame_proximal_first(frames):
    colors = propose_marker_colors([f.left for f in frames], 3)
    from snakelab.segmentation import bgr_to_ab
    got, want = bgr_to_ab(colors), bgr_to_ab(np.array(COLORS))
    v = want - 128
    # the same hue as each marker, in order (the shaded bench frame has less chroma than the marker)
    cos = np.sum((got - 128) * v, axis=1) / np.linalg.norm(got - 128, axis=1) / np.linalg.norm(v, axis=1)
    assert np.all(cos > 0.97), cos
    with pytest.raises(ValueError, match="fewer than the 4 segments"):
        propose_marker_colors([f.left for f in frames], 4)


def test_the_preview_outlines_the_segments_with_a_legend(frames):
    seg = make_segmenter(3).fit(frames[0].left)
    out = preview_segmentation(frames[0].left, seg)
    assert out.shape == (480 + 72, 640, 3) and out.dtype == np.uint8
    np.testing.assert_array_equal(out[480 + 8, 10], COLORS[0])  # segment 1's swatch
    background = ~frames[0].masks_left.any(axis=0)
    assert out[:480][background].mean() < 0.6 * frames[0].left[background].mean()  # dimmed


def test_a_distractor_on_a_real_frame_is_removed_by_the_blob_filter():
    shape = ROBOT.shape(np.array([[np.pi / 2 - 0.4, 0.3]] * 3))
    clean = render_shape(ROBOT, RIG, shape, rng=1)
    cap = Distractor([0.06, 0.2, 0.1], radius=0.005, height=0.015, color=(45, 195, 45))
    other = render_shape(ROBOT, RIG, shape, rng=1, clutter=[cap])
    paper = make_segmenter(3).fit(clean.left)
    robust = make_segmenter(3, segmenter_options={"max_pixel_distance": 30.0, "connected_gap": 0}).fit(clean.left)
    assert np.sum(paper.predict(other.left) != paper.predict(clean.left)) > 100
    np.testing.assert_array_equal(robust.predict(other.left), robust.predict(clean.left))


def test_a_marker_coloured_object_touching_another_segment_is_not_on_the_chain():
    # green (segment 2's colour) touching the blue bar (segment 3) on its side, 15 px from the green bar
    stray = ((86, 35, 95, 45), COLORS[1])
    image = _scene([stray])
    seg = ColorSegmenter(segment_colors=COLORS, n_clusters=6, connected_gap=0).fit(_scene())
    labels = seg.predict(image)
    assert np.all(labels[35:46, 86:96] == 0)            # off the chain: background
    np.testing.assert_array_equal(labels, seg.predict(_scene()))
    # the same object touching its own colour's bar is part of that segment's piece: kept
    own = ((86, 65, 95, 75), COLORS[1])
    assert np.all(seg.predict(_scene([own]))[65:76, 86:96] == 2)
    # the paper's labelling and the robot's blob alone (no chain) keep the stray object
    paper = ColorSegmenter(segment_colors=COLORS, n_clusters=6).fit(_scene())
    assert np.all(paper.predict(image)[35:46, 86:96] == 2)


def test_a_rendered_distractor_touching_the_robot_off_its_colours_segment_is_dropped():
    shape = ROBOT.shape(np.array([[np.pi / 2 - 0.4, 0.3]] * 3))
    clean = render_shape(ROBOT, RIG, shape, rng=1)
    robust = make_segmenter(3, segmenter_options={"max_pixel_distance": 30.0, "connected_gap": 0}).fit(clean.left)
    # an object of segment 1's colour touching the middle of segment 3, across its image direction
    cam = RIG.left
    p, q = shape.disk_centers[2, 4], shape.disk_centers[2, 6]
    t = cam.R[:2] @ (q - p)
    side = cam.R[:2].T @ (np.array([-t[1], t[0]]) / np.linalg.norm(t))
    radius = 0.004
    cap = Distractor(p + side * (ROBOT.disk_radius + radius), radius=radius, height=0.008,
                     color=tuple(int(c) for c in ROBOT.colors[0]))
    other = render_shape(ROBOT, RIG, shape, rng=1, clutter=[cap])
    changed = np.any(other.left != clean.left, axis=2)
    assert changed.sum() > 100                      # the object is in view, beside segment 3
    labels, before = robust.predict(other.left), robust.predict(clean.left)
    assert np.sum((labels == 1) & (before != 1)) == 0      # none of it joins segment 1
    # only where the object hides the robot do the labels differ
    assert np.all(changed[labels != before])
