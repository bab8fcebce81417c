"""Tests of snakelab.pipeline.StereoPipeline: images in, per-segment angles out."""

import warnings

import cv2
import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError

from snakelab import descriptors as D
from snakelab import features
from snakelab.estimation import ConfigurationEstimator
from snakelab.geometry import stereo_geometry
from snakelab.metrics import median_rotational_error_deg
from snakelab.pipeline import (
    PAPER_SEGMENTATION,
    ROBUST_SEGMENTATION,
    InputModel,
    StereoPipeline,
    SuspiciousInputWarning,
)
from snakelab.robot import DEFAULT_COLORS_BGR
from snakelab.segmentation import make_segmenter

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
                          estimator=ConfigurationEstimator.paper(n_components=0.9))
    return pipe.fit(lefts[:150], rights[:150], E[:150])


def test_beats_predict_the_mean_by_far_on_foreign_images(drawn_set, fitted):
    lefts, rights, E, _ = drawn_set
    P = fitted.predict_many(lefts[150:], rights[150:])
    # all estimated but for at most one segment the novelty check does not trust
    assert P.shape == (40, 3, 3) and np.isfinite(P).all(axis=2).sum() >= 119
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
    pipe = StereoPipeline(segment_colors=COLORS, estimator=ConfigurationEstimator.paper(n_components=5))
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
    with pytest.raises(TypeError, match="estimator must be a scikit-learn regressor"):
        StereoPipeline(estimator="rbf").fit(lefts[:10], rights[:10], E[:10])
    with pytest.raises(ValueError, match="must not set 'n_clusters'"):
        StereoPipeline(segmenter_options={"n_clusters": 4}).fit(lefts[:10], rights[:10], E[:10])
    with pytest.raises(TypeError, match="uint8"):
        StereoPipeline(segment_colors=COLORS).fit([x.astype(float) for x in lefts[:10]],
                                                  rights[:10], E[:10])


def test_from_fitted_matches_the_fitted_pipeline(drawn_set, fitted):
    lefts, rights, _, _ = drawn_set
    pipe = StereoPipeline.from_fitted(fitted.segmenter_, fitted.estimator_)
    np.testing.assert_array_equal(pipe.predict_many(lefts[150:155], rights[150:155]),
                                  fitted.predict_many(lefts[150:155], rights[150:155]))
    with pytest.raises(ValueError, match="the estimator expects 240 features, the 'radial' descriptor gives 120"):
        StereoPipeline.from_fitted(fitted.segmenter_, fitted.estimator_, descriptor_options={"n_bins": 60})
    with pytest.raises(TypeError, match="descriptor_options has an option the 'radial' descriptor does not take"):
        StereoPipeline.from_fitted(fitted.segmenter_, fitted.estimator_, descriptor_options={"bins": 60})
    with pytest.raises(TypeError, match="segmenter must be a fitted segmenter"):
        StereoPipeline.from_fitted(object(), fitted.estimator_)
    with pytest.raises(TypeError, match="estimator must be a fitted estimator that takes frames"):
        StereoPipeline.from_fitted(fitted.segmenter_, "rbf")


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


# ---------------------------------------------------------------- conventions
def test_init_does_no_work_and_fit_learns_underscore_attributes(rendered_set, rendered_pipeline):
    pipe = StereoPipeline(segment_colors=COLORS, roi="auto")
    assert vars(pipe) == pipe.get_params()
    learned = set(vars(rendered_pipeline)) - set(rendered_pipeline.get_params())
    assert learned and all(a.endswith("_") for a in learned)
    assert isinstance(rendered_pipeline.input_model_, InputModel)


def test_the_three_paths_to_descriptors_agree(rendered_set, rendered_pipeline):
    """pipeline.descriptors, descriptors.image_descriptors and features.frame_features are
    one path: the same numbers for the same images and segmenter."""
    frames, _ = rendered_set
    f = frames[150]
    pipe = rendered_pipeline
    d_pipe = pipe.descriptors(f.left, f.right)
    d_desc = D.image_descriptors(f.left, f.right, pipe.segmenter_,
                                 min_area=pipe.input_model_.min_area)
    d_feat = features.frame_features(f, "radial", pipe.segmenter_,
                                     min_area=pipe.input_model_.min_area)
    np.testing.assert_array_equal(d_pipe, d_desc)
    np.testing.assert_array_equal(d_pipe, d_feat)
    np.testing.assert_array_equal(pipe.descriptors_many([f.left], [f.right])[0], d_pipe)
    # and the estimator sees exactly these (and the segments' image geometry from the same
    # edge pixels): predict == estimator_.predict(descriptors, geometry=...)
    described = D.describe_stereo(f.left, f.right, pipe.segmenter_, min_area=pipe.input_model_.min_area)
    np.testing.assert_array_equal(described.descriptors, d_pipe)
    np.testing.assert_array_equal(
        pipe.predict(f.left, f.right),
        pipe.estimator_.predict(d_pipe[None], geometry=stereo_geometry(described)[None])[0])


def test_one_segmenter_factory(rendered_set, rendered_pipeline):
    """The pipeline's segmenter is make_segmenter's, fitted on the fit frame."""
    frames, _ = rendered_set
    ref = make_segmenter(3, segmenter_options=dict(ROBUST_SEGMENTATION)).fit(frames[0].left)
    np.testing.assert_array_equal(rendered_pipeline.segmenter_.label_lut_, ref.label_lut_)
    assert rendered_pipeline.segmenter_.get_params() == ref.get_params()


# ---------------------------------------------------------------- a failed refit changes nothing
class FailingEstimator(ConfigurationEstimator):
    """A ConfigurationEstimator whose fit fails (the last step of StereoPipeline.fit)."""

    def fit(self, *args, **kwargs):
        raise RuntimeError("the estimator step fails")


def test_failed_refit_keeps_the_old_pipeline(rendered_set):
    """Item 1: the refit fails at the estimator step, after a new segmenter (here with the
    marker colours in another order) and a new image size would have been set; the old
    pipeline must still predict exactly as before, never with a mix."""
    frames, E = rendered_set
    lefts, rights = [f.left for f in frames[:60]], [f.right for f in frames[:60]]
    pipe = StereoPipeline(estimator=ConfigurationEstimator.paper(n_components=5)).fit(lefts, rights,
                                                                                E[:60])
    before = pipe.predict_many(lefts[50:], rights[50:])
    state = dict(vars(pipe))
    small_l = [np.ascontiguousarray(x[::2, ::2]) for x in lefts]
    small_r = [np.ascontiguousarray(x[::2, ::2]) for x in rights]
    pipe.set_params(segment_colors=COLORS[::-1], on_suspicious_input="ignore",
                    estimator=FailingEstimator())
    with pytest.raises(RuntimeError, match="the estimator step fails"):
        pipe.fit(small_l, small_r, E[:60])
    for key in ("segmenter_", "estimator_", "input_model_", "image_size_", "roi_"):
        assert getattr(pipe, key) is state[key], key
    pipe.set_params(segment_colors=None)
    np.testing.assert_array_equal(pipe.predict_many(lefts[50:], rights[50:]), before)


# ---------------------------------------------------------------- fragments are not visible
def erase_segment_keep_rim(frame, k):
    """Segment k painted over with the background inside its (hard) mask only: what is left
    is its anti-aliased rim, the partly covered pixels along the outline."""
    out = []
    for image, masks in ((frame.left, frame.masks_left), (frame.right, frame.masks_right)):
        image = image.copy()
        image[masks[k]] = (182, 182, 182)
        out.append(image)
    return out


def test_a_segment_reduced_to_its_rim_is_not_visible(rendered_set):
    """Item 3: the rim keeps hundreds of edge points but a few dozen pixels of area; it must
    give a NaN row, not a confident estimate, while the other segments keep theirs."""
    frames, E = rendered_set
    # the paper's labelling keeps the rim (the default's opening removes it: a NaN row too)
    pipe = StereoPipeline(segmenter_options=dict(PAPER_SEGMENTATION)).fit(
        [f.left for f in frames[:140]], [f.right for f in frames[:140]], E[:140])
    frame = frames[150]
    full = pipe.predict(frame.left, frame.right)
    for k in range(3):
        left, right = erase_segment_keep_rim(frame, k)
        rim = pipe.segmenter_.segment_edges(left)
        assert 20 < rim.areas[k] < 200 and rim.counts[k] > 200  # a fragment, many edge points
        P = pipe.predict(left, right)
        assert np.isnan(P[k]).all(), k
        others = [j for j in range(3) if j != k]
        assert np.isfinite(P[others]).all()
    # the threshold is learned: a fraction of each segment's median training area
    areas = np.array([[pipe.segmenter_.segment_edges(img).areas for img in (f.left, f.right)]
                      for f in frames[:140]])
    np.testing.assert_allclose(pipe.input_model_.min_area,
                               np.ceil(0.2 * np.median(areas, axis=0)), atol=0)
    np.testing.assert_array_equal(full, pipe.predict(frame.left, frame.right))


def test_min_area_fraction_zero_keeps_fragments_and_is_validated(rendered_set):
    frames, E = rendered_set
    lefts, rights = [f.left for f in frames[:40]], [f.right for f in frames[:40]]
    pipe = StereoPipeline(min_area_fraction=0.0, segmenter_options=dict(PAPER_SEGMENTATION),
                          estimator=ConfigurationEstimator.paper(n_components=5)).fit(lefts, rights,
                                                                                E[:40])
    left, right = erase_segment_keep_rim(frames[150], 1)
    with pytest.warns(SuspiciousInputWarning, match="segment 2 does not adjoin segment 1"):
        P = pipe.predict(left, right)  # the rim is kept (on request), but it does not look right
    assert np.isfinite(P).all()
    with pytest.raises(ValueError, match=r"min_area_fraction must be a real number in \[0, 1\]"):
        StereoPipeline(min_area_fraction=2.0).fit(lefts, rights, E[:40])


# ---------------------------------------------------------------- suspicious input
def test_correct_input_raises_no_suspicion(rendered_set, rendered_pipeline):
    frames, E = rendered_set
    with warnings.catch_warnings():
        warnings.simplefilter("error", SuspiciousInputWarning)
        rendered_pipeline.predict_many([f.left for f in frames[140:]],
                                       [f.right for f in frames[140:]])
        for f in frames[140:150]:
            rendered_pipeline.predict(f.left, f.right)
        StereoPipeline(estimator=ConfigurationEstimator.paper(n_components=5)).fit(
            [f.left for f in frames[:40]], [f.right for f in frames[:40]], E[:40])


def test_rgb_images_at_fit_are_detected(rendered_set):
    frames, E = rendered_set
    lefts = [f.left[..., ::-1] for f in frames[:40]]
    rights = [f.right[..., ::-1] for f in frames[:40]]
    with pytest.warns(SuspiciousInputWarning, match="RGB order"):
        StereoPipeline(estimator=ConfigurationEstimator.paper(n_components=5)).fit(lefts, rights,
                                                                             E[:40])
    with pytest.raises(ValueError, match="suspicious input in the fit frame: .* RGB order"):
        StereoPipeline(on_suspicious_input="raise").fit(lefts, rights, E[:40])


def test_rgb_images_at_predict_are_detected(rendered_set, rendered_pipeline):
    frames, _ = rendered_set
    f = frames[150]
    with pytest.warns(SuspiciousInputWarning, match="segment 1's outline is .* px from its base"):
        rendered_pipeline.predict(f.left[..., ::-1], f.right[..., ::-1])
    with pytest.warns(SuspiciousInputWarning, match=r"in 10 stereo pairs: frame\(s\) \[0, 1"):
        rendered_pipeline.predict_many([g.left[..., ::-1] for g in frames[140:150]],
                                       [g.right[..., ::-1] for g in frames[140:150]])


@pytest.mark.parametrize("order, match", [
    ((1, 0, 2), "segment 3 does not adjoin segment 2"),
    ((0, 2, 1), "segment 2 does not adjoin segment 1"),
    ((2, 1, 0), "segment 1's base end does not stay put"),
])
def test_marker_colours_in_the_wrong_order_at_fit_are_detected(rendered_set, order, match):
    frames, E = rendered_set
    colors = [DEFAULT_COLORS_BGR[k] for k in order]
    with pytest.warns(SuspiciousInputWarning, match=match):
        StereoPipeline(segment_colors=colors,
                       estimator=ConfigurationEstimator.paper(n_components=5)).fit(
            [f.left for f in frames[:40]], [f.right for f in frames[:40]], E[:40])


@pytest.mark.parametrize("order, match", [
    ((1, 0, 2), "segment 1's outline is .* px from its base end"),
    ((0, 2, 1), "segment 2 does not adjoin segment 1"),
])
def test_marker_colours_in_another_order_at_predict_are_detected(rendered_pipeline, order, match):
    from snakelab.camera import StereoRig
    from snakelab.dataset import sample_workspace
    from snakelab.render import render_stereo
    from snakelab.robot import Robot

    robot = Robot(colors=tuple(DEFAULT_COLORS_BGR[k] for k in order))
    configs = sample_workspace(6, np.random.default_rng(4))
    frames = render_stereo(robot, StereoRig.default(), configs, rng=4, noise_sigma=2.0)
    with pytest.warns(SuspiciousInputWarning, match=match):
        rendered_pipeline.predict_many([f.left for f in frames], [f.right for f in frames])


def test_swapped_cameras_are_detected_on_the_verged_rig(rendered_set, rendered_pipeline):
    """The default rig is verged: the disparity of the segment medians has both signs, so
    the left/right test is which order the training descriptors support."""
    frames, _ = rendered_set
    assert not rendered_pipeline.input_model_.disparity_sign.any()
    with pytest.warns(SuspiciousInputWarning, match="better with left and right swapped"):
        rendered_pipeline.predict_many([f.right for f in frames[140:]],
                                       [f.left for f in frames[140:]])
    d = rendered_pipeline._run([f.left for f in frames[140:]], [f.right for f in frames[140:]], False)[-1]
    ev = rendered_pipeline.input_model_.order_evidence(d)
    assert np.median(ev) > 0.2  # the given order is preferred on correct input
    # the vectorised evidence is the per-frame definition, computed by hand
    m = rendered_pipeline.input_model_
    h = d[0].descriptors
    by_hand = sum(np.log(np.min(np.linalg.norm(m.references[k] - np.r_[h[k, 120:], h[k, :120]],
                                               axis=1))
                         / np.min(np.linalg.norm(m.references[k] - h[k], axis=1)))
                  for k in range(3))
    assert ev[0] == pytest.approx(by_hand, rel=1e-6)


@pytest.fixture(scope="module")
def parallel_rig_set():
    """A rig with parallel optical axes: every point has x_left > x_right."""
    from snakelab.camera import PinholeCamera, StereoRig
    from snakelab.dataset import sample_workspace
    from snakelab.render import render_stereo
    from snakelab.robot import Robot

    verged = StereoRig.default()
    mid = (verged.left.center + verged.right.center) / 2
    side, half, target = np.array([1.0, 0.0, 0.0]), 0.035, np.array([0.0, 0.0, 0.032])
    rig = StereoRig(PinholeCamera.look_at(mid - half * side, target - half * side),
                    PinholeCamera.look_at(mid + half * side, target + half * side))
    robot = Robot()
    configs = sample_workspace(56, np.random.default_rng(12))
    frames = render_stereo(robot, rig, configs, rng=5, noise_sigma=2.0)
    E = robot.euler_targets(configs)
    pipe = StereoPipeline(estimator=ConfigurationEstimator.paper(n_components=5)).fit(
        [f.left for f in frames[:50]], [f.right for f in frames[:50]], E[:50])
    return frames, pipe


def test_swapped_cameras_contradict_the_learned_disparity_sign(parallel_rig_set):
    frames, pipe = parallel_rig_set
    assert pipe.input_model_.disparity_sign.tolist() == [1, 1, 1]
    f = frames[52]
    with warnings.catch_warnings():
        warnings.simplefilter("error", SuspiciousInputWarning)
        pipe.predict(f.left, f.right)
    with pytest.warns(SuspiciousInputWarning) as record:
        pipe.predict(f.right, f.left)
    message = str(record[0].message)
    assert "opposite sign to every training frame" in message
    assert "where the other camera saw it" in message


def test_on_suspicious_input_raise_and_ignore(rendered_set, rendered_pipeline):
    frames, _ = rendered_set
    f = frames[150]
    strict = clone(rendered_pipeline).set_params(on_suspicious_input="raise")
    for key, value in vars(rendered_pipeline).items():  # the same fitted state
        if key.endswith("_"):
            setattr(strict, key, value)
    with pytest.raises(ValueError, match="suspicious input in this stereo pair"):
        strict.predict(f.left[..., ::-1], f.right[..., ::-1])
    quiet = clone(strict).set_params(on_suspicious_input="ignore")
    for key, value in vars(rendered_pipeline).items():
        if key.endswith("_"):
            setattr(quiet, key, value)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SuspiciousInputWarning)
        quiet.predict(f.left[..., ::-1], f.right[..., ::-1])
    bad = clone(strict).set_params(on_suspicious_input="shout")
    with pytest.raises(ValueError, match="on_suspicious_input must be one of"):
        bad.fit([f.left], [f.right], np.zeros((1, 3, 3)))


def test_from_fitted_learns_the_input_model_from_training_images(rendered_set,
                                                                 rendered_pipeline):
    frames, _ = rendered_set
    lefts, rights = [f.left for f in frames[:140]], [f.right for f in frames[:140]]
    pipe = StereoPipeline.from_fitted(rendered_pipeline.segmenter_, rendered_pipeline.estimator_,
                                      lefts=lefts, rights=rights)
    np.testing.assert_array_equal(pipe.input_model_.min_area,
                                  rendered_pipeline.input_model_.min_area)
    left, right = erase_segment_keep_rim(frames[150], 0)
    assert np.isnan(pipe.predict(left, right)[0]).all()
    bare = StereoPipeline.from_fitted(rendered_pipeline.segmenter_, rendered_pipeline.estimator_)
    assert not bare.input_model_.min_area.any()  # without images: nothing learned, no checks
    with pytest.raises(TypeError, match="give both lefts and rights"):
        StereoPipeline.from_fitted(rendered_pipeline.segmenter_, rendered_pipeline.estimator_,
                                   lefts=lefts)


@pytest.mark.parametrize("kwargs, exc, match", [
    ({"descriptor_options": {"n_bins": 10**9}}, ValueError, r"n_bins must be an integer in \[2, 3600\]"),
    ({"descriptor_options": {"sigma": 1e9}}, ValueError, r"sigma must be a finite number of bins in \[0, 60\]"),
    ({"descriptor": "sift"}, ValueError, r"descriptor must be one of \('radial', 'hog'"),
    ({"descriptor_options": [60]}, TypeError, "descriptor_options must be a dict or None"),
    ({"roi": "auto", "roi_margin": 10**9}, ValueError,
     r"roi_margin must be an integer in \[0, 10000\]"),
    ({"n_clusters": 10**6}, ValueError, r"n_clusters must be an integer in \[4, 255\]"),
    ({"segmenter_options": {"morphology": "open", "kernel_size": 999}}, ValueError,
     r"kernel_size must be an integer in \[1, 51\]"),
    ({"fit_frame": 1.5}, TypeError, "fit_frame must be an integer"),
])
def test_size_like_options_are_bounded(drawn_set, kwargs, exc, match):
    lefts, rights, E, _ = drawn_set
    with pytest.raises(exc, match=match):
        StereoPipeline(segment_colors=COLORS, **kwargs).fit(lefts[:10], rights[:10], E[:10])


def test_fit_leaves_no_tracker_only_where_the_training_folds_are_too_small():
    from snakelab import pipeline as P
    from snakelab.eigen_rbf import TooFewSamplesError
    E = np.zeros((30, 2, 3))

    def too_small(train, test):  # as the cascade raises it: a ValueError from the RBF's own error
        try:
            raise TooFewSamplesError(16, len(train), 1, 15)
        except TooFewSamplesError as exc:
            raise ValueError(f"segment(s) 1: fit needs at least 16 training frames, got {len(train)}") from exc

    def broken(train, test):
        raise ValueError("a bug in the refit")
    assert P._own_tracker(too_small, E) is None
    assert P._own_tracker(lambda train, test: E[test], E[:4]) is None  # fewer frames than 2 n_splits
    with pytest.raises(ValueError, match="a bug in the refit"):
        P._own_tracker(broken, E)
    assert P._own_tracker(lambda train, test: E[test] + 0.01 * np.cos(np.arange(test.size))[:, None, None],
                          E).measurement_sd_deg_.shape == (2, 3)
