"""Wall-time measurements shared by the scripts of ``benchmarks/`` and the notebooks' speed cells.

One job: measure, the same way everywhere, so a chapter's quick look and the benchmark of
record differ only in size. Timings on a shared machine are noisy: every function returns
figures measured side by side in one run, and ratios between them (say, against one
``cv2.cvtColor``) are what compares between machines.

* ``best_time(fn, number, repeat)``: the best of ``repeat`` timeit runs, per call;
* ``median_time(fn, repeat)``: one warm-up call, then the median of ``repeat`` calls;
* ``side_by_side(ops, inputs, rounds, number)``: several operations on the same inputs in
  alternating rounds (best of a few timeit runs per round, median over rounds, mean over
  inputs) -- the segmentation benchmark's method;
* ``per_item_time(fn, items, warmup)``: the mean time per item of one pass over a list;
* ``render_frames(configs, options, seed, start, stop)``: render frames exactly as
  ``Dataset.frame(i)`` does (a module-level function, so joblib workers can run it);
* ``settle_times(robot, configs, repeat, options_of)``: the wall time of every
  ``physics.settle`` call and the mean number of simulation steps.

Examples
--------
>>> t = best_time(lambda: sum(range(100)), number=10, repeat=2)
>>> 0.0 < t < 1.0
True
>>> times = side_by_side({"sum": sum, "max": max}, [list(range(50))], rounds=2, number=5)
>>> sorted(times)
['max', 'sum']
"""

from __future__ import annotations

import time
import timeit
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from ._checks import check_positive_int

__all__ = ["best_time", "median_time", "per_item_time", "render_frames", "settle_times", "side_by_side"]


def best_time(fn: Callable, number: int = 20, repeat: int = 3) -> float:
    """The best of ``repeat`` timeit runs of ``number`` calls of ``fn()``, per call.

    Parameters
    ----------
    fn : callable
        Called without arguments.
    number : int
        Calls per run (>= 1).
    repeat : int
        Runs (>= 1); the fastest counts (the others met more interference).

    Returns
    -------
    float
        Seconds per call.

    Raises
    ------
    ValueError
        ``number`` or ``repeat`` below 1.

    Examples
    --------
    >>> best_time(lambda: None, number=3, repeat=2) >= 0.0
    True
    """
    number = check_positive_int(number, "number")
    repeat = check_positive_int(repeat, "repeat")
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def median_time(fn: Callable, repeat: int = 5) -> float:
    """One warm-up call of ``fn()``, then the median wall time of ``repeat`` calls.

    Parameters
    ----------
    fn : callable
        Called without arguments (e.g. a whole batch of work).
    repeat : int
        Timed calls (>= 1).

    Returns
    -------
    float
        Seconds per call.

    Raises
    ------
    ValueError
        ``repeat`` below 1.

    Examples
    --------
    >>> median_time(lambda: None, repeat=3) >= 0.0
    True
    """
    repeat = check_positive_int(repeat, "repeat")
    fn()  # warm up (caches, lazy imports)
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def side_by_side(ops: Mapping[str, Callable], inputs: Sequence, rounds: int = 5, number: int = 20,
                 repeat: int = 3) -> dict[str, float]:
    """Several operations timed on the same inputs in alternating rounds.

    In every round each input is passed to every operation in turn (so a slow spell of
    the machine hits all of them); each measurement is ``best_time`` of ``number`` calls;
    the median over rounds is taken per input, then the mean over inputs.

    Parameters
    ----------
    ops : mapping of str to callable
        Name -> ``op(input)``.
    inputs : sequence
        The inputs (e.g. images), at least one.
    rounds : int
        Alternating rounds (>= 1).
    number : int
        Calls per timeit run (>= 1).
    repeat : int
        Timeit runs per measurement (>= 1).

    Returns
    -------
    dict of str to float
        Seconds per call of each operation, in the order of ``ops``.

    Raises
    ------
    ValueError
        No operations, no inputs, or a count below 1.

    Examples
    --------
    >>> t = side_by_side({"len": len}, ["abc", "de"], rounds=1, number=2, repeat=1)
    >>> list(t), t["len"] >= 0.0
    (['len'], True)
    """
    rounds = check_positive_int(rounds, "rounds")
    if not ops:
        raise ValueError("ops must name at least one operation")
    inputs = list(inputs)
    if not inputs:
        raise ValueError("inputs must hold at least one input")
    times = {name: np.empty((len(inputs), rounds)) for name in ops}
    for r in range(rounds):
        for i, x in enumerate(inputs):
            for name, op in ops.items():
                times[name][i, r] = best_time(lambda op=op, x=x: op(x), number, repeat)
    return {name: float(np.mean(np.median(t, axis=1))) for name, t in times.items()}


def per_item_time(fn: Callable, items: Sequence, warmup: int = 3) -> float:
    """Mean wall time of ``fn(item)`` over one pass through ``items``, after a warm-up.

    Parameters
    ----------
    fn : callable
        Called with one item.
    items : sequence
        The items (e.g. stereo frames), at least one.
    warmup : int
        Untimed calls on the first items first (>= 0).

    Returns
    -------
    float
        Seconds per item.

    Raises
    ------
    ValueError
        No items or a negative ``warmup``.
    TypeError
        ``warmup`` is not an integer.

    Examples
    --------
    >>> per_item_time(len, ["a", "bb"], warmup=1) >= 0.0
    True
    """
    items = list(items)
    if not items:
        raise ValueError("items must hold at least one item")
    for item in items[:check_positive_int(warmup, "warmup", minimum=0)]:
        fn(item)
    t = time.perf_counter()
    for item in items:
        fn(item)
    return (time.perf_counter() - t) / len(items)


def render_frames(configs, options: Mapping | None = None, seed: int = 0, start: int = 0,
                  stop: int | None = None, masks_only: bool = False) -> int:
    """Render frames ``start:stop`` of ``configs`` as ``Dataset.frame(i)`` does.

    Frame ``i`` is rendered by the default robot and rig with ``dataset.frame_rng(seed,
    i)``; a module-level function, so joblib workers can run a range each.

    Parameters
    ----------
    configs : array_like, shape (n, n_seg, 2)
        Configurations [rad].
    options : mapping or None
        Render options (``render.render_stereo`` keywords).
    seed : int
        The data set's seed.
    start, stop : int
        The range of frames (``stop=None``: to the end).
    masks_only : bool
        Render the ground-truth masks only (what ``make_dataset`` stores).

    Returns
    -------
    int
        A checksum of the rendered pixels (so nothing is optimised away).

    Examples
    --------
    >>> from snakelab.dataset import config_rng, sample_workspace
    >>> render_frames(sample_workspace(2, config_rng(0)), stop=1) > 0
    True
    """
    from .camera import StereoRig
    from .dataset import frame_rng
    from .render import render_masks, render_stereo
    from .robot import Robot

    robot, rig = Robot(), StereoRig.default()
    configs = np.asarray(configs, dtype=float)
    options = dict(options or {})
    checksum = 0
    for i in range(start, len(configs) if stop is None else stop):
        rng = frame_rng(seed, i)
        if masks_only:
            ml, mr = render_masks(robot, rig, robot.shape(configs[i]), rng, **options)
            checksum += int(ml.sum() + mr.sum())
        else:
            f = render_stereo(robot, rig, configs[i], rng, **options)
            checksum += int(f.left[::64, ::64].sum() + f.right[::64, ::64].sum())
    return checksum


def settle_times(robot, configs, repeat: int = 1, options_of: Callable | None = None):
    """Wall time of every ``physics.settle`` call (after one warm-up) and the mean step count.

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The robot.
    configs : array_like, shape (n, n_seg, 2)
        Configurations [rad], at least one.
    repeat : int
        Timed passes over the configurations (>= 1).
    options_of : callable or None
        ``options_of(config) -> dict`` of ``settle`` keywords (default: gravity only).

    Returns
    -------
    times_ms : numpy.ndarray, shape (repeat * n,)
        Milliseconds per call.
    mean_steps : float
        Mean simulation steps per settle (counted outside the timed calls).

    Raises
    ------
    ValueError
        No configurations or ``repeat`` below 1.

    Examples
    --------
    >>> from snakelab.dataset import sample_workspace
    >>> from snakelab.robot import Robot
    >>> times, steps = settle_times(Robot(), sample_workspace(2, np.random.default_rng(0)))
    >>> times.shape, steps > 0
    ((2,), True)
    """
    from . import physics

    repeat = check_positive_int(repeat, "repeat")
    configs = np.asarray(configs, dtype=float)
    if configs.ndim != 3 or len(configs) == 0:
        raise ValueError(f"configs must be (n >= 1, n_seg, 2) configurations, got shape {configs.shape}")
    options_of = options_of or (lambda config: {})
    physics.settle(robot, configs[0], **options_of(configs[0]))
    times = []
    for _ in range(repeat):
        for config in configs:
            options = options_of(config)
            t0 = time.perf_counter()
            physics.settle(robot, config, **options)
            times.append(1e3 * (time.perf_counter() - t0))
    steps = [physics.settle_detailed(robot, c, **options_of(c)).steps for c in configs]
    return np.array(times), float(np.mean(steps))
