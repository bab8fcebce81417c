"""Tests of snakelab.render: images and masks agree, depth order and occlusion, options,
determinism (same seed, same bytes) and clear errors."""

import cv2
import numpy as np
import pytest

from snakelab.camera import PinholeCamera, StereoRig
from snakelab.render import (
    PLAIN_BACKGROUND,
    Occluder,
    StereoFrame,
    check_render_options,
    render_masks,
    render_shape,
    render_stereo,
)
from snakelab.robot import Robot, RobotShape

ROBOT = Robot()
RIG = StereoRig.default()


def _configs(n, seed=0, max_bend_deg=45):
    rng = np.random.default_rng(seed)
    phi = rng.uniform(0, np.deg2rad(max_bend_deg), (n, 3))
    return np.stack([np.pi / 2 - phi, rng.uniform(-np.pi, np.pi, (n, 3))], -1)


CONFIG = np.array([[np.pi / 2 - 0.4, 0.3], [np.pi / 2 - 0.5, 2.0], [np.pi / 2 - 0.3, -1.0]])


def _erode(mask, px=2):
    return cv2.erode(mask.astype(np.uint8), np.ones((2 * px + 1, 2 * px + 1), np.uint8)) > 0


def _dilate(mask, px=2):
    return cv2.dilate(mask.astype(np.uint8), np.ones((2 * px + 1, 2 * px + 1), np.uint8)) > 0


def test_frame_types_and_shapes():
    frame = render_stereo(ROBOT, RIG, CONFIG, rng=0)
    assert isinstance(frame, StereoFrame)
    for img in (frame.left, frame.right):
        assert img.shape == (480, 640, 3) and img.dtype == np.uint8 and img.flags.c_contiguous
    for m in (frame.masks_left, frame.masks_right):
        assert m.shape == (3, 480, 640) and m.dtype == bool
        assert m.sum(axis=0).max() <= 1  # a pixel shows at most one segment
        assert (m.sum(axis=(1, 2)) > 100).all()
    np.testing.assert_array_equal(frame.visible_pixels,
                                  [frame.masks_left.sum((1, 2)), frame.masks_right.sum((1, 2))])


def _unit_rows(x):
    return x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), 1e-9)


def test_masks_are_where_the_segment_colour_is():
    frame = render_stereo(ROBOT, RIG, CONFIG, rng=0)
    colors = _unit_rows(np.array(ROBOT.colors, float))
    for img, masks in ((frame.left, frame.masks_left), (frame.right, frame.masks_right)):
        pix = img.reshape(-1, 3).astype(float)
        cos = _unit_rows(pix) @ colors.T                       # (n_pix, n_seg)
        saturation = pix.max(1) - pix.min(1)
        for k in range(3):
            inner = _erode(masks[k]).ravel()
            # inside the mask: the segment's hue (shading only scales the colour)
            assert inner.sum() > 50
            assert cos[inner, k].min() > 0.995
            # wherever the segment's hue is, the mask is (up to anti-aliased edges)
            hue_k = (cos[:, k] > 0.995) & (saturation > 60)
            assert hue_k.sum() > 50
            assert _dilate(masks[k]).ravel()[hue_k].all()
        # background pixels away from everything keep the plain colour
        anything = _dilate(masks.any(0), 3).ravel()
        far = ~anything & (np.abs(pix - PLAIN_BACKGROUND).max(1) > 0)
        mount_like = saturation[far] < 12  # only the grey mount differs from the background
        assert mount_like.all()


def test_render_stereo_is_render_shape_of_the_model_shape():
    a = render_stereo(ROBOT, RIG, CONFIG, rng=5, noise_sigma=2.0, background="bench")
    b = render_shape(ROBOT, RIG, ROBOT.shape(CONFIG), rng=5, noise_sigma=2.0, background="bench")
    for name in ("left", "right", "masks_left", "masks_right"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_same_seed_identical_bytes_other_seed_differs():
    opts = dict(background="bench", noise_sigma=(1.0, 4.0), blur_sigma=(0.3, 1.0),
                brightness=(0.8, 1.2), occluder="random")
    a = render_stereo(ROBOT, RIG, CONFIG, rng=11, **opts)
    b = render_stereo(ROBOT, RIG, CONFIG, rng=np.random.default_rng(11), **opts)
    c = render_stereo(ROBOT, RIG, CONFIG, rng=12, **opts)
    assert a.left.tobytes() == b.left.tobytes() and a.right.tobytes() == b.right.tobytes()
    assert a.masks_left.tobytes() == b.masks_left.tobytes()
    assert a.left.tobytes() != c.left.tobytes()
    # rng=None is seed 0: deterministic too
    assert render_stereo(ROBOT, RIG, CONFIG).left.tobytes() == \
        render_stereo(ROBOT, RIG, CONFIG, rng=0).left.tobytes()


def test_frames_are_identical_in_worker_processes():
    # the noise / bench banks come from a constant seed: every process draws the same bytes
    from joblib import Parallel, delayed

    def one(seed):
        f = render_stereo(Robot(), StereoRig.default(), CONFIG, rng=seed, background="bench",
                          noise_sigma=3.0)
        return f.left.tobytes() + f.right.tobytes()

    remote = Parallel(n_jobs=2)(delayed(one)(s) for s in (1, 2))
    assert remote == [one(1), one(2)]


def test_batch_renders_one_frame_per_spawned_generator():
    configs = _configs(3, seed=1)
    frames = render_stereo(ROBOT, RIG, configs, rng=4, noise_sigma=3.0)
    assert isinstance(frames, list) and len(frames) == 3
    children = np.random.default_rng(4).spawn(3)
    for f, cfg, child in zip(frames, configs, children, strict=True):
        g = render_stereo(ROBOT, RIG, cfg, rng=child, noise_sigma=3.0)
        assert f.left.tobytes() == g.left.tobytes()


def test_render_masks_match_the_full_render():
    shape = ROBOT.shape(CONFIG)
    full = render_shape(ROBOT, RIG, shape, rng=9, occluder="random", noise_sigma=3.0)
    ml, mr = render_masks(ROBOT, RIG, shape, rng=9, occluder="random", noise_sigma=3.0)
    np.testing.assert_array_equal(ml, full.masks_left)
    np.testing.assert_array_equal(mr, full.masks_right)


def test_occluder_in_front_shrinks_a_mask_behind_it_does_not():
    shape = ROBOT.shape(CONFIG)
    clear = render_shape(ROBOT, RIG, shape)
    point = shape.disk_centers[1, 4]  # the middle of segment 2
    front = Occluder.across(RIG, point, angle=0.3, offset=0.012, radius=0.003)
    hidden = render_shape(ROBOT, RIG, shape, occluder=front)
    for m0, m1, img in ((clear.masks_left, hidden.masks_left, hidden.left),
                        (clear.masks_right, hidden.masks_right, hidden.right)):
        assert m1[1].sum() < 0.8 * m0[1].sum()
        assert not (m1 & ~m0).any()  # an occluder never adds robot pixels
        gone = m0[1] & ~m1[1]
        inner = _erode(gone, 1)
        grey = img[inner].astype(int)
        assert inner.sum() > 20 and (grey.max(1) - grey.min(1) < 8).all()  # the grey shaft
    behind = Occluder.across(RIG, point, angle=0.3, offset=-0.015, radius=0.003)
    back = render_shape(ROBOT, RIG, shape, occluder=behind)
    np.testing.assert_array_equal(back.masks_left, clear.masks_left)
    np.testing.assert_array_equal(back.masks_right, clear.masks_right)
    assert (back.left != clear.left).any()  # ... but it is drawn (behind the robot)


def _two_columns(y_second):
    """Segment 1 a vertical column at y = 0, segment 2 a column at y = y_second (same x, z)."""
    robot = Robot(n_segments=2)
    z = np.linspace(0.004, 0.03, robot.n_disks)
    c1 = np.column_stack([np.zeros_like(z), np.zeros_like(z), z])
    c2 = np.column_stack([np.zeros_like(z), np.full_like(z, y_second), z])
    frames = np.broadcast_to(np.eye(3), (2, robot.n_disks, 3, 3)).copy()
    shape = RobotShape(np.stack([c1, c2]), frames, frames[:, -1], np.stack([c1[-1], c2[-1]]))
    return robot, shape


def test_nearer_segment_hides_the_farther_one():
    # the cameras sit on the -y side: a smaller y is nearer
    robot, near2 = _two_columns(-0.02)
    _, far2 = _two_columns(+0.02)
    a = render_shape(robot, RIG, near2)
    b = render_shape(robot, RIG, far2)
    for m in (a.masks_left, a.masks_right):
        assert m[1].sum() > 2 * m[0].sum()     # segment 2 in front covers segment 1
    for m in (b.masks_left, b.masks_right):
        assert m[0].sum() > 2 * m[1].sum()     # and the other way round


def test_wide_workspace_frames_show_every_segment_inside_the_image():
    for cfg in _configs(6, seed=3, max_bend_deg=70):
        frame = render_stereo(ROBOT, RIG, cfg)
        for m in (frame.masks_left, frame.masks_right):
            assert (m.sum(axis=(1, 2)) > 0).all()
            border = m[:, [0, -1], :].any() or m[:, :, [0, -1]].any()
            assert not border


def test_noise_brightness_and_blur_do_what_they_say():
    clean = render_stereo(ROBOT, RIG, CONFIG)
    bg = ~_dilate(clean.masks_left.any(0), 40)
    noisy = render_stereo(ROBOT, RIG, CONFIG, rng=1, noise_sigma=5.0)
    diff = noisy.left[bg].astype(float) - clean.left[bg]
    assert abs(diff.mean()) < 0.3 and 4.5 < diff.std() < 5.5
    assert (noisy.masks_left == clean.masks_left).all()
    dim = render_stereo(ROBOT, RIG, CONFIG, brightness=0.5)
    np.testing.assert_allclose(dim.left[bg].mean(0), np.array(PLAIN_BACKGROUND) * 0.5, atol=1)
    blurred = render_stereo(ROBOT, RIG, CONFIG, blur_sigma=2.0)
    grad = [np.abs(np.diff(x.left.astype(int), axis=1)).max() for x in (clean, blurred)]
    assert grad[1] < 0.6 * grad[0]


@pytest.mark.parametrize("sigma", [0.5, 1.3, 3.0])
def test_blur_equals_a_full_frame_gaussian_blur(sigma):
    # on the plain background only the robot's box is blurred: exactly the full-frame result
    occ = Occluder.across(RIG, [0.0, 0.0, 0.04], angle=0.2, length=0.05)
    for kw in ({}, {"occluder": occ}):
        sharp = render_stereo(ROBOT, RIG, CONFIG, **kw)
        soft = render_stereo(ROBOT, RIG, CONFIG, blur_sigma=sigma, **kw)
        for a, b in ((sharp.left, soft.left), (sharp.right, soft.right)):
            np.testing.assert_array_equal(b, cv2.GaussianBlur(a, (0, 0), sigma))


def test_bench_background_is_textured_and_unsaturated():
    bench = render_stereo(ROBOT, RIG, CONFIG, rng=2, background="bench")
    plain = render_stereo(ROBOT, RIG, CONFIG, rng=2)
    np.testing.assert_array_equal(bench.masks_left, plain.masks_left)
    bg = ~_dilate(bench.masks_left.any(0), 40)
    lab = cv2.cvtColor(bench.left, cv2.COLOR_BGR2LAB).astype(float)[bg]
    chroma = np.hypot(lab[:, 1] - 128, lab[:, 2] - 128)
    assert np.percentile(chroma, 99) < 15
    assert lab[:, 0].std() > 4
    other = render_stereo(ROBOT, RIG, CONFIG, rng=3, background="bench")
    assert (other.left[bg] != bench.left[bg]).any()  # the bench moves with the seed


def test_bad_input_gets_clear_errors():
    with pytest.raises(ValueError, match=r"configs must have shape \(\.\.\., 3, 2\)"):
        render_stereo(ROBOT, RIG, CONFIG[:2])
    with pytest.raises(ValueError, match="configs must have shape"):
        render_stereo(ROBOT, RIG, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="theta_L"):
        render_stereo(ROBOT, RIG, CONFIG + [[5.0, 0.0]])
    with pytest.raises(ValueError, match="configs must have shape"):
        render_stereo(ROBOT, RIG, np.zeros((2, 2, 3, 2)) + np.pi / 2)
    with pytest.raises(ValueError, match="background must be one of"):
        render_stereo(ROBOT, RIG, CONFIG, background="sky")
    with pytest.raises(ValueError, match=r"noise_sigma must lie in \[0, 64\] grey levels"):
        render_stereo(ROBOT, RIG, CONFIG, noise_sigma=-1)
    with pytest.raises(ValueError, match=r"brightness must lie in \(0, 4\]"):
        render_stereo(ROBOT, RIG, CONFIG, brightness=(0.0, 1.0))
    with pytest.raises(ValueError, match="blur_sigma"):
        render_stereo(ROBOT, RIG, CONFIG, blur_sigma=(2.0, 1.0))
    with pytest.raises(ValueError, match="occluder must be"):
        render_stereo(ROBOT, RIG, CONFIG, occluder="shaft")
    with pytest.raises(TypeError, match="rng must be"):
        render_stereo(ROBOT, RIG, CONFIG, rng="seed")
    with pytest.raises(TypeError, match="rig must be"):
        render_stereo(ROBOT, "rig", CONFIG)
    with pytest.raises(TypeError, match="robot must be"):
        render_stereo("robot", RIG, CONFIG)
    with pytest.raises(ValueError, match="shape.disk_centers must be"):
        render_shape(ROBOT, RIG, ROBOT.shape(_configs(2)))   # a batch, not one shape
    with pytest.raises(ValueError, match="shape.disk_centers must be"):
        render_shape(Robot(n_segments=2), RIG, ROBOT.shape(CONFIG))
    with pytest.raises(TypeError, match="shape must be a RobotShape"):
        render_shape(ROBOT, RIG, CONFIG)
    # a camera placed inside the scene: part of the robot is behind it
    inside = PinholeCamera.look_at([0.0, 0.0, 0.05], [0.0, 0.1, 0.05])
    with pytest.raises(ValueError, match="in front of the left camera"):
        render_stereo(ROBOT, StereoRig(inside, RIG.right), CONFIG)


@pytest.mark.parametrize("option, value, match", [
    ("blur_sigma", 1e4, r"blur_sigma must lie in \[0, 20\] px"),   # a kernel this wide would stall the renderer
    ("blur_sigma", (1.0, 50.0), r"blur_sigma must lie in \[0, 20\] px"),
    ("noise_sigma", 1e6, r"noise_sigma must lie in \[0, 64\] grey levels"),
    ("brightness", 1e3, r"brightness must lie in \(0, 4\]"),
    ("blur_sigma", np.inf, "blur_sigma must be finite"),
])
def test_size_like_options_are_bounded(option, value, match):
    with pytest.raises(ValueError, match=match):
        check_render_options({option: value})
    with pytest.raises(ValueError, match=match):
        render_stereo(ROBOT, RIG, CONFIG, **{option: value})


def test_occluder_and_robot_sizes_are_bounded():
    with pytest.raises(ValueError, match="radius must be > 0 and <= 0.05 m"):
        Occluder([0, 0, 0], [0, 0, 0.1], radius=3.0)
    with pytest.raises(ValueError, match="at most 2 m apart"):
        Occluder([0, 0, 0], [0, 0, 100.0])
    with pytest.raises(ValueError, match=r"n_pieces must be an integer in \[1, 256\]"):
        Occluder([0, 0, 0], [0, 0, 0.1], n_pieces=10**6)
    with pytest.raises(ValueError, match=r"offset must lie in \[-1, 1\] m"):
        Occluder.across(RIG, [0.0, 0.0, 0.03], angle=0.0, offset=50.0)
    with pytest.raises(ValueError, match=r"max_gap must lie in \[0, 1\] m"):
        Occluder.random(0, RIG, ROBOT.shape(CONFIG), max_gap=5.0)
    big = Robot(n_segments=11, n_disks=200, colors=[(40, 40, 230)] * 11)  # 2200 disks in all
    with pytest.raises(ValueError, match="at most 2000 disks in all to render"):
        render_shape(big, RIG, big.shape(np.tile([[np.pi / 2, 0.0]], (11, 1))))


def test_drawing_box_is_half_open_integer_pixels_clipped_to_the_image():
    from snakelab import render

    uv = np.array([[10.2, 20.7], [30.5, 40.0]])
    assert render._drawing_box(uv, (640, 480)) == (9, 19, 33, 42)  # with the anti-aliasing fringe
    assert render._drawing_box(uv - 15.0, (640, 480)) == (0, 4, 18, 27)
    assert render._drawing_box(uv + 1000.0, (640, 480)) is None
    # on the plain background the drawing box holds every pixel that differs from it, tightly
    frame = render_stereo(ROBOT, RIG, CONFIG)
    ys, xs = np.nonzero(np.any(frame.left != np.array(PLAIN_BACKGROUND, np.uint8), axis=2))
    scene = render._build_scene(ROBOT, ROBOT.shape(CONFIG), None)
    x0, y0, x1, y1 = render._project_scene(scene, RIG.left, "left camera")[2]
    assert x0 <= xs.min() and xs.max() < x1 and y0 <= ys.min() and ys.max() < y1
    assert x1 - x0 <= xs.max() - xs.min() + 4 and y1 - y0 <= ys.max() - ys.min() + 4


def test_occluder_validation_and_round_trip():
    occ = Occluder([0, -0.02, 0.0], [0, -0.02, 0.1], radius=0.002, color=(100, 110, 120))
    back = Occluder.from_dict(occ.to_dict())
    assert back.to_dict() == occ.to_dict()
    with pytest.raises(ValueError, match="different points"):
        Occluder([0, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match="radius"):
        Occluder([0, 0, 0], [0, 0, 1], radius=0)
    with pytest.raises(ValueError, match="color"):
        Occluder([0, 0, 0], [0, 0, 1], color=(0, 0, 300))
    with pytest.raises(ValueError, match="start must have shape"):
        Occluder([0, 0], [0, 0, 1])
    # a dict occluder renders like the object
    a = render_stereo(ROBOT, RIG, CONFIG, occluder=occ)
    b = render_stereo(ROBOT, RIG, CONFIG, occluder=occ.to_dict())
    np.testing.assert_array_equal(a.left, b.left)


def test_check_render_options_normalises_to_json():
    occ = Occluder([0, -0.02, 0.0], [0, -0.02, 0.1])
    out = check_render_options({"noise_sigma": (2, 3), "brightness": 1, "occluder": occ})
    assert out == {"background": "plain", "noise_sigma": [2.0, 3.0], "blur_sigma": 0.0,
                   "brightness": 1.0, "occluder": occ.to_dict()}
    assert check_render_options(None)["occluder"] is None
    with pytest.raises(ValueError, match="unknown render option"):
        check_render_options({"noise": 1.0})
    with pytest.raises(TypeError, match="render_options must be a dict"):
        check_render_options([("noise_sigma", 1.0)])
