"""Solutions of chapter 09's exercises (tracking): white against correlated error, the process noise, long gaps.

Rendering and describing sequences takes minutes, so these solutions feed the filter
synthetic per-frame estimates instead: the true angles of seeded random motions
(``snakelab.trajectories``) plus a seeded error whose size and frame-to-frame
correlation are chosen. The filter is the chapter's ``ConfigurationTracker``, its
measurement noise learned from held-out "frames" with the same error, its process noise
from training motions; everything is measured on other motions. Each runs in seconds.
"""

from __future__ import annotations

import numpy as np

from snakelab import trajectories as M
from snakelab.metrics import angle_errors
from snakelab.tracking import ConfigurationTracker, jitter_deg, tracking_errors

__all__ = ["exercise_1", "exercise_2", "exercise_3"]


def _ar1(rng, shape, rho: float, sd: float) -> np.ndarray:
    """An AR(1) error along axis 0 with lag-1 correlation ``rho`` and stationary sd ``sd``."""
    white = rng.normal(0.0, sd * np.sqrt(1.0 - rho ** 2), shape)
    out = np.empty(shape)
    out[0] = rng.normal(0.0, sd, shape[1:])
    for t in range(1, shape[0]):
        out[t] = rho * out[t - 1] + white[t]
    return out


def _motions(n: int, n_frames: int, seed: int, speed: float = 1.0) -> list:
    return [M.random_trajectory(n_frames, np.random.default_rng([seed, i]), max_speed=M.DEFAULT_MAX_SPEED * speed,
                                max_accel=M.DEFAULT_MAX_ACCEL * speed ** 2).targets() for i in range(n)]


def _tracker(sd: float, seed: int, n_frames: int, rho: float = 0.0, process_scale="ml",
             **kwargs) -> ConfigurationTracker:
    """The filter fitted on held-out samples with an error of sd ``sd`` and on training motions.

    The training motions are "measured" with the same error (lag-1 correlation ``rho``), so
    ``process_scale="ml"`` chooses the scale by maximum likelihood, as the chapter does.
    """
    rng = np.random.default_rng([seed, 1])
    held_true = np.concatenate(_motions(2, n_frames, seed + 1000))[::7]
    held = held_true + rng.normal(0.0, sd, held_true.shape)
    train = _motions(2, n_frames, seed + 2000)
    measured = [t + _ar1(rng, t.shape, rho, sd) for t in train]
    return ConfigurationTracker(model="euler", process_scale=process_scale, **kwargs).fit(held, held_true, train,
                                                                                          measured)


def _scores(E_est, E_true) -> dict:
    err = tracking_errors(E_est, E_true)
    return {"median_error_deg": float(err["median"]), "p95_error_deg": float(err["p95"]),
            "jitter_deg": float(jitter_deg(E_est, E_true))}


def exercise_1(rhos=(0.0, 0.5, 0.9, 0.98), sd_deg: float = 2.0, n_frames: int = 300, seed: int = 0) -> dict:
    """Median error and jitter, per-frame against filtered, for an error of growing frame-to-frame correlation.

    The error has the same size at every ``rho`` (sd ``sd_deg`` per axis); only its lag-1
    autocorrelation changes, and the filter's process noise is chosen by maximum likelihood
    for each. The filter cuts the jitter at every ``rho``, but the median error only where
    the error is white (about halved at ``rho = 0``): for an AR(1) error just the share
    ``1 - rho^2`` of its variance is new each frame, and the rest looks like a motion of the
    robot, which the filter follows. From ``rho`` about 0.9 filtering leaves the median where
    it was; compare the estimator's own ``rho`` per segment, which the chapter prints (cell
    "White and correlated error"), with the ``rhos`` here.

    Parameters
    ----------
    rhos : sequence of float
        Lag-1 autocorrelations of the error, in ``[0, 1)``.
    sd_deg : float
        Its standard deviation per axis [deg].
    n_frames : int
        Frames per motion.
    seed : int
        Seed of the motions and the errors.

    Returns
    -------
    dict
        rho -> ``per_frame`` and ``filtered`` scores (``median_error_deg``,
        ``p95_error_deg``, ``jitter_deg``) and ``median_ratio`` (filtered / per-frame).
    """
    sd = np.radians(sd_deg)
    truth = _motions(1, n_frames, seed + 3000)[0]
    out = {}
    for rho in rhos:
        tracker = _tracker(sd, seed, n_frames, rho=float(rho))
        measured = truth + _ar1(np.random.default_rng([seed, 2]), truth.shape, float(rho), sd)
        pf, fl = _scores(measured, truth), _scores(tracker.run(measured), truth)
        out[float(rho)] = {"per_frame": pf, "filtered": fl,
                           "median_ratio": fl["median_error_deg"] / pf["median_error_deg"]}
    return out


def exercise_2(factors=(0.01, 0.1, 1.0, 10.0, 100.0), speed: float = 1.0, sd_deg: float = 2.0, n_frames: int = 300,
               seed: int = 0) -> dict:
    """Jitter and errors of the filter for process noise a factor off its maximum-likelihood scale.

    The process noise says how much the motion may accelerate between frames. Too little
    (a small scale) and the filter trusts its constant-velocity prediction over the
    measurements: the jitter is lowest, but the estimate falls behind every change of
    speed and the median error rises. Too much and it trusts every measurement: the
    estimate follows the per-frame error and the jitter comes back towards the per-frame
    one. The maximum-likelihood scale (factor 1), which the chapter uses, gives the lowest
    median and 95th percentile of the sweep.

    Parameters
    ----------
    factors : sequence of float
        Multiples of the maximum-likelihood scale of the process noise.
    speed : float
        Speed factor of the test motion (speed x ``speed``, acceleration x ``speed**2``).
    sd_deg : float
        Standard deviation of the (white) per-frame error per axis [deg].
    n_frames : int
        Frames per motion.
    seed : int
        Seed of the motions and the errors.

    Returns
    -------
    dict
        ``ml_scale``: the maximum-likelihood scale; ``per_frame``: its scores;
        ``filtered``: factor -> scores (``median_error_deg``,
        ``p95_error_deg``, ``jitter_deg``).
    """
    sd = np.radians(sd_deg)
    truth = _motions(1, n_frames, seed + 3000, speed)[0]
    measured = truth + np.random.default_rng([seed, 2]).normal(0.0, sd, truth.shape)
    ml = _tracker(sd, seed, n_frames).process_scale_
    filtered = {float(f): _scores(_tracker(sd, seed, n_frames, process_scale=float(f * ml)).run(measured), truth)
                for f in factors}
    return {"ml_scale": float(ml), "per_frame": _scores(measured, truth), "filtered": filtered}


def exercise_3(gaps=(5, 15, 30, 60), segment: int = 2, max_coast: int = 30, sd_deg: float = 2.0, n_frames: int = 300,
               seed: int = 0) -> dict:
    """The hidden segment's error while its measurements are missing for gaps of growing length.

    Without measurements the filter coasts on the segment's last rate: a gap of a few frames
    costs little more than the per-frame error, a longer one much more, as the motion
    turns away from the coasted line. After ``max_coast`` frames without a measurement the
    tracker stops guessing and reports the segment as NaN (silent wrong is the worst
    outcome), so a gap longer than that has frames without an estimate.

    Parameters
    ----------
    gaps : sequence of int
        Frames without a measurement of ``segment``, centred in the motion.
    segment : int
        The hidden segment (1 = proximal).
    max_coast : int
        The tracker's ``max_coast``.
    sd_deg : float
        Standard deviation of the (white) per-frame error per axis [deg].
    n_frames : int
        Frames per motion.
    seed : int
        Seed of the motions and the errors.

    Returns
    -------
    dict
        gap -> ``median_error_deg`` and ``max_error_deg`` of the hidden segment over the
        frames it has an estimate, and ``nan_frames`` (hidden frames without one).
    """
    sd = np.radians(sd_deg)
    tracker = _tracker(sd, seed, n_frames, max_coast=max_coast)
    truth = _motions(1, n_frames, seed + 3000)[0]
    clean = truth + np.random.default_rng([seed, 2]).normal(0.0, sd, truth.shape)
    out = {}
    for gap in gaps:
        start = n_frames // 2 - int(gap) // 2
        hidden = slice(start, start + int(gap))
        measured = clean.copy()
        measured[hidden, segment - 1] = np.nan
        err = np.degrees(angle_errors(tracker.run(measured)[hidden, segment - 1], truth[hidden, segment - 1]))
        err = err.max(axis=-1)
        finite = np.isfinite(err)
        out[int(gap)] = {"median_error_deg": float(np.median(err[finite])) if finite.any() else float("nan"),
                         "max_error_deg": float(err[finite].max()) if finite.any() else float("nan"),
                         "nan_frames": int((~finite).sum())}
    return out
