"""Tests of snakelab.pipeline.StereoPipeline: images in, per-segment angles out."""

import cv2
import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError

from snakelab.estimation import ConfigurationEstimator
from snakelab.metrics import median_rotational_error_deg
from snakelab.pipeline import StereoPipeline

COLORS = ((40, 40, 230), (40, 200, 40), (230, 110, 30))  # BGR red, green, blue


def draw_pair(angles, rng, hide=None, colors=COLORS):
    """A planar three-segment chain drawn with OpenCV (not snakelab's renderer).

    Segment k is a tapered quad of 70 px at the cumulative angle ``sum(angles[:k+1])``
    from the vertical; the right view squeezes x by cos(25 deg) about the base, as a
    second camera would. ``hide``: a segment index left out of both views.
    """
    def view(squeeze):
        img = rng.integers(95, 125, (240, 320, 3), dtype=np.uint8)  # grey, noisy
        img = cv2.GaussianBlur(img, (5, 5), 0)
        p = np.array([160.0, 220.0])
        phi = 0.0
        for k, a in enumerate(angles):
            phi += a
            d = np.array([np.sin(phi) * squeeze, -np.cos(phi)])
            n = np.array([-d[1], d[0]]) / np.hypot(*d)
            q = p + 70 * d
            poly = np.array([p + 9 * n, q + 5 * n, q - 5 * n, p - 9 * n])
            if k != hide:
                cv2.fillConvexPoly(img, np.round(poly * 16).astype(np.int32), colors[k],
                                   lineType=cv2.LINE_AA, shift=4)
            p = q
        return img

    return view(1.0), view(np.cos(np.radians(25)))


def targets(angles):
    """Per-segment 'Euler' targets (rad): smooth functions of the cumulative angle."""
    phi = np.cumsum(angles, axis=-1)
    return np.stack([phi, 0.5 * phi, -0.3 * phi], axis=-1)


@pytest.fixture(scope="module")
def drawn_set():
    rng = np.random.default_rng(0)
    angles = rng.uniform(-0.45, 0.45, (190, 3))
    pairs = [draw_pair(a, rng) for a in angles]
    lefts = [p[0] for p in pairs]
    rights = [p[1] for p in pairs]
    return lefts, rights, targets(angles), angles


@pytest.fixture(scope="module")
def fitted(drawn_set):
    lefts, rights, E, _ = drawn_set
    pipe = StereoPipeline(segment_colors=COLORS,
                          estimator=ConfigurationEstimator(n_components=0.9))
    return pipe.fit(lefts[:150], rights[:150], E[:150])


def test_beats_predict_the_mean_by_far_on_foreign_images(drawn_set, fitted):
    lefts, rights, E, _ = drawn_set
    P = fitted.predict_many(lefts[150:], rights[150:])
    assert P.shape == (40, 3, 3) and np.isfinite(P).all()
    err = median_rotational_error_deg(P, E[150:])
    mean = np.broadcast_to(E[:150].reshape(-1, 3).mean(0), E[150:].shape)
    baseline = median_rotational_error_deg(mean, E[150:])
    assert err < 0.25 * baseline, (err, baseline)
    assert fitted.n_segments_ == 3 and fitted.image_size_ == (320, 240)
    assert fitted.n_invisible_train_ == 0


def test_predict_matches_predict_many(drawn_set, fitted):
    lefts, rights, _, _ = drawn_set
    one = fitted.predict(lefts[160], rights[160])
    np.testing.assert_array_equal(one, fitted.predict_many(lefts[160:161], rights[160:161])[0])
    assert fitted.descriptors(lefts[160], rights[160]).shape == (3, 240)


def test_hidden_segment_gives_nan_only_for_that_segment(drawn_set, fitted):
    _, _, _, angles = drawn_set
    rng = np.random.default_rng(5)
    a = angles[170]
    full = fitted.predict(*draw_pair(a, rng))
    for hide in range(3):
        P = fitted.predict(*draw_pair(a, rng, hide=hide))
        assert np.isnan(P[hide]).all()
        others = [k for k in range(3) if k != hide]
        assert np.isfinite(P[others]).all()
        # the visible segments keep their estimates (descriptors are per segment)
        np.testing.assert_allclose(P[others], full[others], atol=np.radians(2.0))


def test_segment_missing_in_one_camera_is_nan(drawn_set, fitted):
    _, _, _, angles = drawn_set
    rng = np.random.default_rng(6)
    left, _ = draw_pair(angles[171], rng)
    _, right = draw_pair(angles[171], rng, hide=0)
    P = fitted.predict(left, right)
    assert np.isnan(P[0]).all() and np.isfinite(P[1:]).all()


def test_evaluate_and_score(drawn_set, fitted):
    lefts, rights, E, _ = drawn_set
    summary = fitted.evaluate(lefts[150:160], rights[150:160], E[150:160])
    assert set(summary) >= {"overall", "per_axis", "per_segment", "geodesic"}
    assert fitted.score(lefts[150:160], rights[150:160], E[150:160]) == -summary["overall"]


def test_array_input_and_clone(drawn_set):
    lefts, rights, E, _ = drawn_set
    pipe = StereoPipeline(segment_colors=COLORS, estimator=ConfigurationEstimator(n_components=5))
    c = clone(pipe)
    assert c.get_params()["segment_colors"] == COLORS
    c.fit(np.stack(lefts[:40]), np.stack(rights[:40]), E[:40])
    assert c.estimator_.n_components_ == 5
    assert pipe.estimator.__dict__.get("rbf_") is None  # the given estimator is not fitted


def test_bad_input(drawn_set):
    lefts, rights, E, _ = drawn_set
    pipe = StereoPipeline(segment_colors=COLORS)
    with pytest.raises(NotFittedError):
        pipe.predict(lefts[0], rights[0])
    with pytest.raises(ValueError, match="same number of frames"):
        pipe.fit(lefts[:10], rights[:9], E[:10])
    with pytest.raises(ValueError, match=r"E must have shape \(n_frames, n_seg, 3\)"):
        pipe.fit(lefts[:10], rights[:10], E[:10, :, :2])
    with pytest.raises(ValueError, match="single image"):
        pipe.fit(lefts[0], rights[0], E[:1])
    with pytest.raises(ValueError, match=r"segment_colors must have shape \(3, 3\)"):
        StereoPipeline(segment_colors=COLORS[:2]).fit(lefts[:10], rights[:10], E[:10])
    with pytest.raises(ValueError, match="fit_frame must index"):
        StereoPipeline(segment_colors=COLORS, fit_frame=20).fit(lefts[:10], rights[:10], E[:10])
    with pytest.raises(TypeError, match="estimator must be a ConfigurationEstimator"):
        StereoPipeline(estimator="rbf").fit(lefts[:10], rights[:10], E[:10])
    with pytest.raises(ValueError, match="must not repeat"):
        StereoPipeline(segmenter_options={"n_clusters": 4}).fit(lefts[:10], rights[:10], E[:10])
    with pytest.raises(TypeError, match="uint8"):
        StereoPipeline(segment_colors=COLORS).fit([x.astype(float) for x in lefts[:10]],
                                                  rights[:10], E[:10])


def test_from_fitted_matches_the_fitted_pipeline(drawn_set, fitted):
    lefts, rights, _, _ = drawn_set
    pipe = StereoPipeline.from_fitted(fitted.segmenter_, fitted.estimator_)
    np.testing.assert_array_equal(pipe.predict_many(lefts[150:155], rights[150:155]),
                                  fitted.predict_many(lefts[150:155], rights[150:155]))
    with pytest.raises(ValueError, match="2 \\* n_bins"):
        StereoPipeline.from_fitted(fitted.segmenter_, fitted.estimator_, n_bins=60)
    with pytest.raises(TypeError, match="unknown descriptor options"):
        StereoPipeline.from_fitted(fitted.segmenter_, fitted.estimator_, bins=60)
    with pytest.raises(TypeError, match="fitted snakelab.segmentation.ColorSegmenter"):
        StereoPipeline.from_fitted(object(), fitted.estimator_)


# ---------------------------------------------------------------- on snakelab's own renderings

@pytest.fixture(scope="module")
def rendered_set():
    from snakelab.camera import StereoRig
    from snakelab.dataset import sample_workspace
    from snakelab.render import render_stereo
    from snakelab.robot import Robot

    robot, rig = Robot(), StereoRig.default()
    configs = sample_workspace(170, np.random.default_rng(11))
    frames = render_stereo(robot, rig, configs, rng=3, noise_sigma=2.0)
    return frames, robot.euler_targets(configs)


def blank_segment(frame, k, side="both"):
    """Copies of the frame's images with segment k painted over by the plain background."""
    out = []
    for image, masks, name in ((frame.left, frame.masks_left, "left"),
                               (frame.right, frame.masks_right, "right")):
        image = image.copy()
        if side in ("both", name):
            grown = cv2.dilate(masks[k].astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
            image[grown] = (182, 182, 182)
        out.append(image)
    return out


@pytest.fixture(scope="module")
def rendered_pipeline(rendered_set):
    frames, E = rendered_set
    pipe = StereoPipeline()  # the robot's default marker colours
    return pipe.fit([f.left for f in frames[:140]], [f.right for f in frames[:140]], E[:140])


def test_rendered_set_beats_predict_the_mean_by_far(rendered_set, rendered_pipeline):
    frames, E = rendered_set
    P = rendered_pipeline.predict_many([f.left for f in frames[140:]],
                                       [f.right for f in frames[140:]])
    err = median_rotational_error_deg(P, E[140:])
    mean = np.broadcast_to(E[:140].reshape(-1, 3).mean(0), E[140:].shape)
    baseline = median_rotational_error_deg(mean, E[140:])
    assert err < 0.35 * baseline, (err, baseline)


def test_rendered_blanked_segment_is_nan_only_there(rendered_set, rendered_pipeline):
    frames, _ = rendered_set
    frame = frames[150]
    full = rendered_pipeline.predict(frame.left, frame.right)
    assert np.isfinite(full).all()
    for k in range(3):
        P = rendered_pipeline.predict(*blank_segment(frame, k))
        others = [j for j in range(3) if j != k]
        assert np.isnan(P[k]).all(), k
        assert np.isfinite(P[others]).all(), k
    # hidden in one camera only: still not estimable (the descriptor needs both views)
    P = rendered_pipeline.predict(*blank_segment(frame, 2, side="right"))
    assert np.isnan(P[2]).all() and np.isfinite(P[:2]).all()


def test_auto_region_covers_the_robot_and_keeps_the_estimates(rendered_set, rendered_pipeline):
    frames, E = rendered_set
    lefts, rights = [f.left for f in frames[:140]], [f.right for f in frames[:140]]
    pipe = StereoPipeline(roi="auto", roi_margin=8).fit(lefts, rights, E[:140])
    x0, y0, x1, y1 = pipe.roi_
    W, H = pipe.image_size_
    assert (x1 - x0) * (y1 - y0) < 0.8 * W * H
    assert pipe.segmenter_.image_size_ == (W, H)  # fitted on the whole frame, applied to the region
    for f in frames[:140]:  # every training pixel of the robot lies inside the region
        for masks in (f.masks_left, f.masks_right):
            ys, xs = np.nonzero(masks.any(axis=0))
            assert xs.min() >= x0 and xs.max() < x1 and ys.min() >= y0 and ys.max() < y1
    P = pipe.predict_many([f.left for f in frames[140:]], [f.right for f in frames[140:]])
    ref = rendered_pipeline.predict_many([f.left for f in frames[140:]],
                                         [f.right for f in frames[140:]])
    # labelling is per pixel and the robot lies inside the region: the very same estimates
    # (the estimator is refitted on the same descriptors, so equal up to round-off)
    np.testing.assert_allclose(P, ref, atol=1e-9)
    assert median_rotational_error_deg(P, ref) < 1e-6
    # the same region given explicitly, and through from_fitted
    again = StereoPipeline.from_fitted(pipe.segmenter_, pipe.estimator_, roi=pipe.roi_)
    np.testing.assert_array_equal(again.predict(frames[150].left, frames[150].right),
                                  pipe.predict(frames[150].left, frames[150].right))
    with pytest.raises(ValueError, match="fitted size"):
        pipe.predict(frames[150].left[:200], frames[150].right[:200])
    with pytest.raises(ValueError, match="roi must be None"):
        StereoPipeline.from_fitted(pipe.segmenter_, pipe.estimator_, roi=(0, 0, 10_000, 100))


@pytest.mark.parametrize("roi", ["all", (0, 0, 700, 100), (10, 10, 5, 50), (0.5, 0, 10, 10)])
def test_bad_region(drawn_set, roi):
    lefts, rights, E, _ = drawn_set
    with pytest.raises(ValueError, match="roi must be None, 'auto' or integer pixels"):
        StereoPipeline(segment_colors=COLORS, roi=roi).fit(lefts[:10], rights[:10], E[:10])
