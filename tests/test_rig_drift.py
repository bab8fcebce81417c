"""Tests of snakelab.rig_drift: the base registered in each frame, the moved-rig warning, re-anchoring."""

import warnings

import numpy as np
import pytest

from snakelab.dataset import frame_rng, make_dataset
from snakelab.descriptors import StereoDescription
from snakelab.pipeline import StereoPipeline, SuspiciousInputWarning
from snakelab.render import render_shape
from snakelab.rig_drift import DRIFT_PX, BaseAnchor, moved_box
from snakelab.segmentation import SegmentEdges


def _pair(shift, rng=None, n=60):
    """Segment 1: a fixed elliptical cap (the base) and a side that moves with the 'bend'."""
    u = np.linspace(0.0, np.pi, 50)
    cap = np.stack([100 + 12 * np.cos(u), 200 + 6 * np.sin(u)], axis=1)
    side = np.stack([np.full(n, 88.0), np.linspace(200, 160, n)], axis=1)
    if rng is not None:
        side[:, 0] += rng.uniform(-3, 3)               # the part of segment 1 that moves
    first = np.concatenate([cap, side]) + shift
    second = np.stack([np.full(30, 95.0), np.linspace(150, 120, 30)], axis=1) + shift
    e = SegmentEdges((first, second), np.array([len(first), len(second)]))
    return StereoDescription(np.zeros((2, 4)), e, e)


@pytest.fixture(scope="module")
def anchor():
    rng = np.random.default_rng(0)
    return BaseAnchor.learn([_pair(np.zeros(2), rng) for _ in range(20)])


def test_the_template_is_the_fixed_base_and_its_shift_is_recovered(anchor):
    assert anchor.active and all(len(t) >= 25 for t in anchor.templates)
    assert np.all(anchor.spread < 0.5)
    s = anchor.shifts([_pair(np.array([4.0, -2.5]), np.random.default_rng(1))])
    np.testing.assert_allclose(s[0], [[4.0, -2.5], [4.0, -2.5]], atol=0.2)
    np.testing.assert_allclose(anchor.base_positions(s)[0], anchor.reference + [4.0, -2.5], atol=0.2)


def test_no_base_found_is_nan_and_too_few_frames_give_no_anchor(anchor):
    far = _pair(np.array([300.0, 0.0]))
    e = SegmentEdges((far.left.points[0][50:] - [300.0, 0.0] + [0.0, -100.0], far.left.points[1]),
                     np.array([60, 30]))                 # only the moving side, far above the base
    assert np.isnan(anchor.shifts([StereoDescription(np.zeros((2, 4)), e, e)])).all()
    assert not BaseAnchor.learn([_pair(np.zeros(2))] * 5).active
    assert np.isnan(BaseAnchor.off().shifts([_pair(np.zeros(2))])).all()


def test_a_batch_of_a_moved_rig_reads_as_drift_and_a_still_one_does_not(anchor):
    rng = np.random.default_rng(2)
    still = anchor.shifts([_pair(np.zeros(2), rng) for _ in range(8)])
    moved = anchor.shifts([_pair(np.array([6.0, 3.0]), rng) for _ in range(8)])
    assert anchor.drift(still) is None and anchor.drift_problem(still) is None
    np.testing.assert_allclose(anchor.drift(moved), [[6.0, 3.0], [6.0, 3.0]], atol=0.2)
    text = anchor.drift_problem(moved)
    assert text.startswith("the cameras seem to have moved since fit") and "(+6.0, +3.0) px" in text
    assert "reanchor(lefts, rights)" in text and "median of 8 frame(s)" in text
    small = anchor.shifts([_pair(np.array([DRIFT_PX / 2, 0.0]), rng)])
    assert anchor.drift(small) is None
    again = anchor.moved(anchor.drift(moved))           # re-anchored on the moved rig: no drift left
    assert again.drift(again.shifts([_pair(np.array([6.0, 3.0]), rng)])) is None
    with pytest.raises(ValueError, match=r"shift must be a finite \(2, 2\) array"):
        anchor.moved([1.0, 2.0])


def test_moved_box_keeps_its_size_inside_the_image():
    assert moved_box((0, 0, 640, 480), [[7.0, 7.0]] * 2, (640, 480)) == (0, 0, 640, 480)
    assert moved_box((20, 30, 120, 130), [[-30.0, 4.0]] * 2, (640, 480)) == (0, 34, 100, 134)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    ds = make_dataset(60, 3, cache_dir=tmp_path_factory.mktemp("drift"), n_jobs=1, progress=False)
    frames = [ds.frame(i) for i in range(40)]
    pipe = StereoPipeline().fit([f.left for f in frames], [f.right for f in frames], ds.targets[:40])
    return ds, pipe


def _frames(ds, rig, indices):
    pairs = [render_shape(ds.robot, rig, ds.shape(i), frame_rng(ds.seed, i), **ds.render_options) for i in indices]
    return [p.left for p in pairs], [p.right for p in pairs]


def _messages(pipe, lefts, rights):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        E = pipe.predict_many(lefts, rights)
    return E, [str(w.message) for w in caught if issubclass(w.category, SuspiciousInputWarning)]


def test_a_pipeline_warns_that_the_cameras_moved_and_reanchor_takes_the_new_pose(rendered):
    ds, pipe = rendered
    assert pipe.input_model_.base_anchor.active
    clean = _frames(ds, ds.rig, range(40, 50))
    _, msgs = _messages(pipe, *clean)
    assert not any("moved since fit" in m for m in msgs)
    moved_rig = ds.rig.moved(rotation=[0.0, np.radians(2.0), 0.0])
    moved = _frames(ds, moved_rig, range(40, 50))
    E_moved, msgs = _messages(pipe, *moved)
    assert any("the cameras seem to have moved since fit" in m for m in msgs)
    assert not any("from its base end" in m for m in msgs)   # not blamed on the colours
    # the estimates follow the base: the moved rig's error stays near the clean error
    err = np.degrees(np.nanmedian(np.abs(E_moved - ds.targets[40:50])))
    err_clean = np.degrees(np.nanmedian(np.abs(pipe.predict_many(*clean) - ds.targets[40:50])))
    assert err < 3 * err_clean + 0.5
    shift = pipe.reanchor(*_frames(ds, moved_rig, range(50, 55)))
    assert shift.shape == (2, 2) and np.all(np.hypot(shift[:, 0], shift[:, 1]) > DRIFT_PX)
    _, msgs = _messages(pipe, *moved)
    assert not any("moved since fit" in m for m in msgs)
    with pytest.raises(ValueError, match="found in none of the"):
        pipe.reanchor([np.zeros_like(moved[0][0])] * 2, [np.zeros_like(moved[1][0])] * 2)
