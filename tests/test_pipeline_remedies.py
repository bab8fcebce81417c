"""Tests of the StereoPipeline remedies: the robust segmentation by default and the novelty check
(a descriptor unlike the training ones is NaN, not a confident number)."""

import numpy as np
import pytest

from snakelab.camera import StereoRig
from snakelab.dataset import sample_workspace
from snakelab.estimation import ConfigurationEstimator
from snakelab.input_checks import DEFAULT_MAX_NOVELTY, NOVELTY_NEIGHBORS, InputModel
from snakelab.pipeline import PAPER_SEGMENTATION, ROBUST_SEGMENTATION, StereoPipeline, SuspiciousInputWarning
from snakelab.render import Distractor, render_shape, render_stereo
from snakelab.robot import Robot

ROBOT = Robot()
RIG = StereoRig.default()


@pytest.fixture(scope="module")
def data():
    configs = sample_workspace(60, np.random.default_rng(4))
    frames = render_stereo(ROBOT, RIG, configs, rng=4, background="bench", noise_sigma=3.0)
    return frames, ROBOT.euler_targets(configs), configs


def _fit(data, **kw):
    frames, E, _ = data
    return StereoPipeline(estimator=ConfigurationEstimator.paper(n_components=5), **kw).fit(
        [f.left for f in frames[:50]], [f.right for f in frames[:50]], E[:50])


@pytest.fixture(scope="module")
def robust(data):
    return _fit(data)


@pytest.fixture(scope="module")
def paper(data):
    return _fit(data, segmenter_options=dict(PAPER_SEGMENTATION), max_novelty=None)


def test_the_default_segmentation_is_the_robust_one_and_can_be_switched_off(data, robust, paper):
    for key, value in ROBUST_SEGMENTATION.items():
        assert getattr(robust.segmenter_, key) == value
        assert getattr(paper.segmenter_, key) is None
    fitted = _fit(data, segmenter_options={"morphology": "open"})  # the given options win
    assert fitted.segmenter_.morphology == "open" and fitted.segmenter_.connected_gap == 0
    frames, E, _ = data
    with pytest.raises(TypeError, match="segmenter_options must be a dict or None"):
        StereoPipeline(segmenter_options=[1]).fit([f.left for f in frames[:5]], [f.right for f in frames[:5]], E[:5])
    assert robust.max_novelty == DEFAULT_MAX_NOVELTY and robust.input_model_.max_novelty == DEFAULT_MAX_NOVELTY


def test_a_marker_coloured_object_apart_from_the_robot_changes_nothing(data, robust, paper):
    _, _, configs = data
    cap = Distractor([-0.07, 0.25, 0.12], radius=0.005, height=0.014, color=(45, 195, 45))
    for c in configs[50:55]:
        shape = ROBOT.shape(c)
        clean = render_shape(ROBOT, RIG, shape, rng=8, background="bench", noise_sigma=3.0)
        cluttered = render_shape(ROBOT, RIG, shape, rng=8, background="bench", noise_sigma=3.0, clutter=[cap])
        np.testing.assert_array_equal(robust.predict(cluttered.left, cluttered.right),
                                      robust.predict(clean.left, clean.right))
        with pytest.warns(SuspiciousInputWarning, match="segment 2 touches the border of the image"):
            fooled = paper.predict(cluttered.left, cluttered.right)
        # the paper's labelling takes the cap for segment 2; the cap is cut by the image's top edge,
        # so the merged mask reaches the border and segment 2 is not estimated (not a wrong angle)
        assert np.isnan(fooled[1]).all()
        np.testing.assert_allclose(fooled[[0, 2]], paper.predict(clean.left, clean.right)[[0, 2]], atol=1e-9)


def test_a_novel_descriptor_is_not_trusted(data, robust):
    frames, _, _ = data
    f = frames[55]
    H = robust.descriptors(f.left, f.right)
    model = robust.input_model_
    assert not model.novel(H[None]).any()
    odd = H.copy()
    odd[1] = np.roll(odd[1], 40) * 3.0  # far from every training descriptor of segment 2
    assert model.novel(odd[None]).tolist() == [[False, True, False]]
    est = robust.estimator_.predict(np.where(model.novel(odd[None])[..., None], np.nan, odd[None]))[0]
    assert np.isnan(est[1]).all() and np.isfinite(est[[0, 2]]).all()
    # the training descriptors themselves are never novel (each is its own nearest neighbour)
    assert not model.novel(np.stack([r[:20] for r in model.references], axis=1)).any()


def test_the_novelty_threshold_is_a_local_density_factor(data, robust):
    model = robust.input_model_
    ref, spread = model.references[0], model.reference_spread[0]
    assert spread.shape == (len(ref),) and np.all(spread > 0)
    # by hand for one training row: mean distance to its NOVELTY_NEIGHBORS nearest other rows
    d = np.sort(np.linalg.norm(ref - ref[7], axis=1))[1:NOVELTY_NEIGHBORS + 1]
    assert spread[7] == pytest.approx(d.mean())
    # a query at a training row plus a step: novel once the step beats max_novelty x the spread
    direction = np.random.default_rng(0).normal(size=ref.shape[1])
    direction /= np.linalg.norm(direction)
    H = np.full((2, 3, ref.shape[1]), np.nan)
    H[0, 0] = ref[7] + 0.1 * spread[7] * direction
    H[1, 0] = ref[7] + 10 * DEFAULT_MAX_NOVELTY * spread.max() * direction
    assert model.novel(H)[:, 0].tolist() == [False, True]


def test_no_novelty_check_when_off_and_max_novelty_is_validated(data, paper):
    assert paper.input_model_.reference_spread == () and not paper.input_model_.novel(
        np.full((1, 3, 240), 1e6)).any()
    assert not InputModel.off(3).novel(np.zeros((2, 3, 240))).any()
    frames, E, _ = data
    with pytest.raises(ValueError, match=r"max_novelty must be a real number in \(0, 1000\]"):
        StereoPipeline(max_novelty=0.0).fit([f.left for f in frames[:20]], [f.right for f in frames[:20]], E[:20])


def test_the_default_removes_a_segment_reduced_to_its_rim(data, robust):
    frames, _, _ = data
    frame = frames[56]
    left, right = frame.left.copy(), frame.right.copy()
    for image, masks in ((left, frame.masks_left), (right, frame.masks_right)):
        image[masks[2]] = image[~masks.any(axis=0)].mean(axis=0)  # segment 3 erased, its rim left
    rim = robust.segmenter_.segment_edges(left)
    assert rim.areas[2] < 20  # the opening took the one-pixel rim away
    P = robust.predict(left, right)
    assert np.isnan(P[2]).all() and np.isfinite(P[:2]).all()


def _stretched_in_one_view(frame, k, height=30):
    """The frame with a blob of segment k's colour stuck on top of it in the right view only."""
    right = frame.right.copy()
    mask = frame.masks_right[k]
    ys, xs = np.nonzero(mask)
    top = ys.min()
    x = int(xs[ys == top].mean())
    right[max(top - height, 0):top + 1, x - 7:x + 7] = np.median(frame.right[mask], axis=0)
    return frame.left, right


def test_the_stereo_row_check_flags_a_segment_stretched_in_one_view(data, robust):
    frames, _, _ = data
    model = robust.input_model_
    assert model.row_tolerance.shape == (3, 2) and np.isfinite(model.row_tolerance).all()
    clean = robust._run([f.left for f in frames[50:60]], [f.right for f in frames[50:60]], False)[-1]
    assert not model.row_mismatch(clean).any()  # held-out clean frames pass
    frame = frames[57]
    left, right = _stretched_in_one_view(frame, 2)
    d = robust._run([left], [right], False)[-1]
    assert model.row_mismatch(d).tolist() == [[False, False, True]]
    P = robust.predict(left, right)
    assert np.isnan(P[2]).all() and np.isfinite(P[:2]).all()
    off = _fit(data, stereo_check=False)
    assert np.isinf(off.input_model_.row_tolerance).all() and not off.input_model_.row_mismatch(d).any()
    with pytest.raises(TypeError, match="stereo_check must be True or False"):
        _fit(data, stereo_check="yes")
