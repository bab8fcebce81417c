"""Read-outs of chapter 09: its goals checked against the tracking study, and its small speed run.

One job: keep chapter 09 thin. ``p95_drops`` and ``summary_checks`` turn the tracking study's
results into the percentage drops and the tagged goal lines the chapter prints;
``speed_run`` fits the default ``StereoPipeline()`` on a few benchmark frames and times it
stage by stage on a rendered motion with ``snakelab.stage_costs.stage_costs``, the function
``benchmarks/bench_predict_stages.py`` calls on a larger run.

Examples
--------
>>> p95_drops({"per_segment_p95_error_deg": [2.0, 4.0]}, {"per_segment_p95_error_deg": [1.0, 3.0]})
[50.0, 25.0]
"""

from __future__ import annotations

import warnings

import cv2
import numpy as np

from snakelab import trajectories
from snakelab.experiments import tracking as X
from snakelab.pipeline import StereoPipeline
from snakelab.stage_costs import stage_costs

__all__ = ["p95_drops", "speed_run", "summary_checks"]


def p95_drops(per_frame: dict, filtered: dict) -> list[float]:
    """Per segment, how much lower [%] the filtered 95th percentile error is than the per-frame one.

    Parameters
    ----------
    per_frame, filtered : dict
        The tracking study's ``methods`` entries (``per_segment_p95_error_deg``).

    Returns
    -------
    list of float
        ``100 * (1 - filtered / per_frame)`` per segment (negative: the filter raises it).
    """
    return [100 * (1 - b / a) for a, b in zip(per_frame["per_segment_p95_error_deg"],
                                              filtered["per_segment_p95_error_deg"], strict=True)]


def summary_checks(result: dict, heldout: dict) -> list[tuple[bool, str]]:
    """The chapter's goals for the filter (its Theory), each met or not, with the figure that decides it.

    Parameters
    ----------
    result : dict
        ``experiments.tracking.tracking_study``'s result.
    heldout : dict
        ``experiments.tracking.heldout_motions_study``'s result.

    Returns
    -------
    list of (bool, str)
        Whether the goal is met, and a line with the figures and the target.
    """
    pf, fl = result["methods"]["per_frame"], result["methods"]["filtered"]
    o, oe, t = result["occlusion"], result["occlusion_euler"], result["timing"]
    drop, ratio = p95_drops(pf, fl), pf["jitter_deg"] / fl["jitter_deg"]
    lags = [r["filtered"]["lag_frames"] for r in result["speed_sweep"] if np.isfinite(r["filtered"]["lag_frames"])]
    checks = [
        (ratio >= 3, f"jitter {pf['jitter_deg']:.2f} -> {fl['jitter_deg']:.2f} deg, {ratio:.1f}x lower (target: 3x)"),
        (fl["median_error_deg"] <= pf["median_error_deg"],
         f"median error {pf['median_error_deg']:.2f} -> {fl['median_error_deg']:.2f} deg (target: not worse)"),
        (min(drop) >= 30, "95th percentile per segment " + ", ".join(
            f"{a:.1f} -> {b:.1f} deg ({-d:+.0f} %)" for a, b, d in
            zip(pf["per_segment_p95_error_deg"], fl["per_segment_p95_error_deg"], drop, strict=True))
         + " (target: -30 % each)"),
        (o["median_error_deg"] <= 5, f"segment {o['segment']} hidden {o['stop'] - o['start']} frames: median error "
         f"{o['median_error_deg']:.2f} deg, {o['growth_deg_per_frame']:.2f} deg/frame (Euler-angle state "
         f"{oe['median_error_deg']:.2f} deg) (target: 5 deg)"),
        (o["recovery_frames"] <= 3, f"back within {o['recovery_threshold_deg']:.1f} deg (its 90th percentile away "
         f"from the occlusion) {o['recovery_frames']} frames after it reappears (target: 3 frames)"),
        (max(abs(v) for v in lags) <= 1, "lag where the motion is fast enough to measure it (speed sweep) "
         + ", ".join(f"{v:.2f}" for v in lags) + " frames (target: 1 frame)"),
        (t["filter_overhead_fraction"] <= 0.1, f"filter adds {100 * t['filter_overhead_fraction']:.1f} % to predict "
         "(target: 10 %; timed on a shared machine)"),
    ]
    h = X.heldout_summary(heldout)
    for key, name, target in (("median_error_deg", "median", 1.0), ("p95_error_deg", "p95", 0.8),
                              ("jitter_deg", "jitter", 0.33)):
        v = h["up_to_2x"][f"worst_{key}_ratio"]
        checks.append((v <= target, f"held-out motions up to 2x: worst {name} ratio {v:.2f}x (target {target}x)"))
    a = [h["above_2x"][f"worst_{k}_ratio"] for k in ("median_error_deg", "p95_error_deg")]
    checks.append((max(a) <= 1.05, f"held-out motions above 2x: worst median ratio {a[0]:.2f}x, p95 {a[1]:.2f}x "
                   "(target 1.05x)"))
    return checks


def speed_run(ds, n_train: int = 100, n_frames: int = 24, chunk: int = 8, seed: int = 3) -> dict:
    """The default ``StereoPipeline()`` fitted on benchmark frames, timed stage by stage on a rendered motion.

    The benchmark script's set-up at a small size: the pipeline is fitted on the first
    ``n_train`` frames of ``ds``; the timed frames are ``trajectories.random_trajectory(n_frames,
    seed)`` rendered with ``ds.robot`` (frame seed 0); ``stage_costs`` times them with OpenCV
    on one thread (the previous thread count is restored after).

    Parameters
    ----------
    ds : snakelab.dataset.Dataset
        The benchmark data set (``experiments.benchmark_dataset``), at least ``n_train`` frames.
    n_train : int
        Training frames.
    n_frames : int
        Frames of the timed motion (at least ``chunk``).
    chunk : int
        Frames per timed batch call, as for ``stage_costs.batch_times``.
    seed : int
        The motion's seed.

    Returns
    -------
    dict
        ``stage_costs.stage_costs``'s result, with ``n_train``.
    """
    frames = list(ds.frames(range(n_train)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pipe = StereoPipeline().fit([f.left for f in frames], [f.right for f in frames], ds.targets[:n_train])
    seq = trajectories.render_sequence(trajectories.random_trajectory(n_frames, seed), ds.robot, seed=0)
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        costs = stage_costs(pipe, [f.left for f in seq], [f.right for f in seq], chunk)
    finally:
        cv2.setNumThreads(threads)
    return {**costs, "n_train": n_train}
