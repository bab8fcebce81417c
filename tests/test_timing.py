"""snakelab.timing: the measuring functions the benchmarks and the notebooks' speed cells share."""

import numpy as np
import pytest

from snakelab import timing
from snakelab.camera import StereoRig
from snakelab.dataset import config_rng, frame_rng, sample_workspace
from snakelab.render import render_stereo
from snakelab.robot import Robot


def _counter():
    calls = []
    return calls, lambda *args: calls.append(args)


def test_side_by_side_runs_every_op_on_every_input_in_every_round():
    calls_a, a = _counter()
    calls_b, b = _counter()
    out = timing.side_by_side({"a": a, "b": b}, ["x", "y"], rounds=3, number=2, repeat=2)
    assert list(out) == ["a", "b"] and all(v >= 0 for v in out.values())
    # rounds x inputs x repeat x number calls, each with its own input
    assert len(calls_a) == len(calls_b) == 3 * 2 * 2 * 2
    assert sorted({c[0] for c in calls_a}) == ["x", "y"]


def test_side_by_side_refuses_empty_arguments():
    with pytest.raises(ValueError, match="ops"):
        timing.side_by_side({}, [1])
    with pytest.raises(ValueError, match="inputs"):
        timing.side_by_side({"len": len}, [])
    with pytest.raises(ValueError, match="rounds"):
        timing.side_by_side({"len": len}, [1], rounds=0)


def test_per_item_time_warms_up_then_times_one_pass():
    calls, f = _counter()
    assert timing.per_item_time(f, [1, 2, 3, 4], warmup=2) >= 0
    assert [c[0] for c in calls] == [1, 2, 1, 2, 3, 4]
    with pytest.raises(ValueError, match="warmup"):
        timing.per_item_time(f, [1], warmup=-1)
    with pytest.raises(ValueError, match="items"):
        timing.per_item_time(f, [])


def test_median_and_best_time_call_as_often_as_told():
    calls, f = _counter()
    timing.median_time(f, repeat=4)
    assert len(calls) == 5  # one warm-up
    calls.clear()
    timing.best_time(f, number=3, repeat=2)
    assert len(calls) == 6
    with pytest.raises(ValueError, match="number"):
        timing.best_time(f, number=0)


def test_render_frames_renders_exactly_what_the_dataset_renders():
    configs = sample_workspace(3, config_rng(0))
    options = {"background": "bench", "noise_sigma": 3.0}
    robot, rig = Robot(), StereoRig.default()
    expected = 0
    for i in (1, 2):
        f = render_stereo(robot, rig, configs[i], frame_rng(7, i), **options)
        expected += int(f.left[::64, ::64].sum() + f.right[::64, ::64].sum())
    assert timing.render_frames(configs, options, seed=7, start=1) == expected
    assert timing.render_frames(configs, options, seed=7, start=1, stop=1) == 0


def test_settle_times_time_every_call_and_count_steps():
    configs = sample_workspace(2, np.random.default_rng(0))
    times, steps = timing.settle_times(Robot(), configs, repeat=2)
    assert times.shape == (4,) and np.all(times > 0) and steps > 0
    with pytest.raises(ValueError, match="configs"):
        timing.settle_times(Robot(), configs[:0])
