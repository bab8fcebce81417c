"""``StereoPipeline.track`` labels each frame only around the robot of the frame before.

The box must give the descriptions (and so the estimates) of the whole image, and the whole
window must be labelled again where the box does not hold the robot (it moved too far, a
segment left the box, or no robot was seen in the frame before).
"""

import numpy as np
import pytest

from snakelab import pipeline as P
from snakelab import trajectories as M
from snakelab.camera import StereoRig
from snakelab.dataset import sample_workspace
from snakelab.render import render_stereo
from snakelab.robot import Robot


@pytest.fixture(scope="module")
def fitted():
    robot, rig = Robot(), StereoRig.default()
    configs = sample_workspace(60, np.random.default_rng(5))
    frames = render_stereo(robot, rig, configs, rng=1)
    pipe = P.StereoPipeline().fit([f.left for f in frames], [f.right for f in frames], robot.euler_targets(configs))
    seq = M.render_sequence(M.random_trajectory(24, 3), robot, rig, seed=0)
    return pipe, frames, [f.left for f in seq], [f.right for f in seq]


def _same(a, b) -> bool:
    """Two descriptions with the same descriptors, edge points and areas, bit for bit."""
    return (np.array_equal(a.descriptors, b.descriptors, equal_nan=True)
            and all(np.array_equal(x.areas, y.areas) and len(x.points) == len(y.points)
                    and all(np.array_equal(p, q) for p, q in zip(x.points, y.points, strict=True))
                    for x, y in ((a.left, b.left), (a.right, b.right))))


def test_a_smooth_motion_is_labelled_in_the_box_and_described_as_in_the_whole_image(fitted):
    pipe, _, lefts, rights = fitted
    stage = P._stage(pipe)
    whole_image = stage.pairs(lefts, rights, False)
    followed, whole = stage.follow(lefts, rights, False)
    assert whole[0] and not whole[1:].any()  # only the first frame needs the whole image
    assert all(_same(a, b) for a, b in zip(whole_image, followed, strict=True))
    box = P._follow_box(whole_image[0], pipe.roi_, P._FOLLOW_MARGIN_PX)
    assert (box[2] - box[0]) * (box[3] - box[1]) < 0.5 * pipe.image_size_[0] * pipe.image_size_[1]
    assert box[0] % 2 == 0 and box[1] % 2 == 0


def test_track_gives_the_per_frame_estimates_of_predict_many(fitted):
    pipe, _, lefts, rights = fitted
    np.testing.assert_array_equal(pipe.track(lefts, rights), pipe.tracker_.run(pipe.predict_many(lefts, rights)))


def test_the_whole_window_again_when_the_robot_jumps_or_is_lost(fitted):
    pipe, frames, lefts, rights = fitted
    stage = P._stage(pipe)
    guard, window = P._guard(pipe.segmenter_), pipe.roi_
    box = P._follow_box(stage.pairs(lefts[3:4], rights[3:4], False)[0], window, P._FOLLOW_MARGIN_PX)
    training = stage.pairs([f.left for f in frames], [f.right for f in frames], False)
    jump = next(j for j, d in enumerate(training) if not P._held(d, d, box, window, guard))  # out of the box
    empty = np.full_like(lefts[0], 128)  # no robot: the next frame has no box
    seq_l = lefts[:4] + [frames[jump].left] + lefts[4:6] + [empty] + lefts[6:9]
    seq_r = rights[:4] + [frames[jump].right] + rights[4:6] + [empty] + rights[6:9]
    followed, whole = stage.follow(seq_l, seq_r, False)
    # frame 4 jumps out of the box, 5 jumps back, 7 shows no robot, 8 follows it
    assert whole[[0, 4, 5, 7, 8]].all() and not whole[[1, 2, 3, 6, 9, 10]].any()
    assert all(_same(a, b) for a, b in zip(stage.pairs(seq_l, seq_r, False), followed, strict=True))


def test_held_refuses_a_robot_near_a_side_of_the_box_and_a_segment_that_left_it(fitted):
    pipe, _, lefts, rights = fitted
    stage = P._stage(pipe)
    d = stage.pairs(lefts[:1], rights[:1], False)[0]
    window, guard = pipe.roi_, P._guard(pipe.segmenter_)
    (lx, ly), (hx, hy) = P._extent(d)
    lx, ly, hx, hy = int(lx), int(ly), int(hx), int(hy)
    assert P._held(d, d, (lx - guard, ly - guard, hx + guard + 1, hy + guard + 1), window, guard)
    assert not P._held(d, d, (lx - guard + 1, ly - guard, hx + guard + 1, hy + guard + 1), window, guard)
    assert not P._held(d, d, (lx - guard, ly - guard, hx + guard, hy + guard + 1), window, guard)
    gone = stage.pairs([np.full_like(lefts[0], 128)], [np.full_like(rights[0], 128)], False)[0]
    assert not P._held(gone, d, window, window, guard)  # every segment left
    assert P._follow_box(gone, window, 32) is None
