"""Tests of snakelab.tracking: the filter's angle handling, missing and gated measurements,
noise learned from data, what filtering removes, candidates, the error measures, determinism."""

import hashlib
import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.exceptions import NotFittedError

from snakelab import kinematics as K
from snakelab import tracking as T
from snakelab import trajectories as M
from snakelab.kinematics import wrap_angle
from snakelab.metrics import angle_errors
from snakelab.robot import Robot

FPS = 30.0


def smooth_signal(n=300, n_seg=1, seed=0):
    """A known smooth motion of every angle (sum of two sines per component)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FPS
    amp = rng.uniform(0.2, 0.4, (n_seg, 3))
    freq = rng.uniform(0.1, 0.3, (n_seg, 3))  # accelerations up to ~40 deg/s^2, like the workspace's
    phase = rng.uniform(0, 2 * np.pi, (n_seg, 3))
    return amp * np.sin(2 * np.pi * freq * t[:, None, None] + phase)


def noisy(E, sd_deg=2.0, seed=1):
    return wrap_angle(E + np.random.default_rng(seed).normal(0.0, np.radians(sd_deg), E.shape))


def euler_tracker(E_true, sd_deg=2.0, **params):
    """A tracker whose noises are learned from data of known size: residuals of held-out
    frames and the motion's accelerations (a fixed scale keeps the tests fast)."""
    params.setdefault("model", "euler")
    params.setdefault("process_scale", 20.0)
    return T.ConfigurationTracker(**params).fit(noisy(E_true, sd_deg, seed=8), E_true, [E_true])


def false_alarms(run, bad=()):
    """Share of good measurements the gate rejected (about 1 - gate by design)."""
    good = ~run.missing
    good[list(bad), 0] = False
    return run.rejected[good].mean()


def err_deg(E_est, E_true):
    return np.degrees(angle_errors(E_est, E_true))


# ---------------------------------------------------------------- what filtering removes

def test_white_jitter_on_a_known_signal_is_removed_without_lag():
    E = smooth_signal(300, 2)
    Z = noisy(E, 2.0)
    tracker = euler_tracker(E)
    F = tracker.run(Z)
    assert T.jitter_deg(F, E) < T.jitter_deg(Z, E) / 3
    assert T.tracking_errors(F, E)["median"] < 0.7 * T.tracking_errors(Z, E)["median"]
    assert abs(T.lag_frames(F, E)) <= 1.0


def test_the_rts_smoother_beats_the_causal_filter_offline():
    E = smooth_signal(300, 1)
    Z = noisy(E, 2.0)
    tracker = euler_tracker(E)
    causal, smoothed = tracker.run(Z), tracker.smooth(Z)
    assert T.tracking_errors(smoothed, E)["median"] < T.tracking_errors(causal, E)["median"]
    assert T.jitter_deg(smoothed, E) < T.jitter_deg(causal, E)


def test_run_is_causal_and_equals_step_by_step():
    E = smooth_signal(120, 2)
    Z = noisy(E)
    tracker = euler_tracker(E)
    full = tracker.run(Z)
    assert np.array_equal(tracker.run(Z[:60]), full[:60])  # the future does not change the past
    live = tracker.start()
    stepped = np.stack([live.step(z) for z in Z])
    assert np.array_equal(stepped, full)
    assert live.n_frames == len(Z)


def test_same_input_same_bytes():
    E = smooth_signal(150, 3)
    Z = noisy(E)
    a = euler_tracker(E, model="constant_curvature")
    b = euler_tracker(E, model="constant_curvature")
    assert a.R_.tobytes() == b.R_.tobytes()
    assert a.run(Z).tobytes() == b.run(Z).tobytes() == a.run(Z).tobytes()


# ---------------------------------------------------------------- a fitted model, runs apart from it

def fitted_state(tracker):
    """Everything a tracker holds, as bytes where it is an array (a run must change none of it)."""
    return {k: (v.tobytes(), v.shape) if isinstance(v, np.ndarray) else v for k, v in vars(tracker).items()}


@pytest.mark.parametrize("model", T.MODELS)
def test_running_changes_nothing_in_the_fitted_tracker(model):
    E = smooth_signal(80, 2)
    Z = noisy(E)
    tracker = euler_tracker(E, model=model)
    before = fitted_state(tracker)
    tracker.run(Z)
    tracker.run_detailed(Z)
    tracker.smooth(Z)
    live = tracker.start(record=True)
    for z in Z[:10]:
        live.step(z)
    assert fitted_state(tracker) == before
    assert not [k for k in vars(tracker) if k.startswith("_")]  # no run state kept on the model


def test_two_sequences_run_at_once_on_one_tracker_as_if_alone():
    E1, E2 = smooth_signal(90, 2, seed=0), smooth_signal(90, 2, seed=3)
    Z1, Z2 = noisy(E1, seed=1), noisy(E2, seed=2)
    Z2[30:40, 1] = np.nan
    tracker = euler_tracker(E1, model="constant_curvature")
    a, b = tracker.start(record=True), tracker.start(record=True)
    both = [(a.step(z1), b.step(z2)) for z1, z2 in zip(Z1, Z2, strict=True)]  # interleaved frame by frame
    assert np.array_equal(np.stack([x for x, _ in both]), tracker.run(Z1))
    assert np.array_equal(np.stack([y for _, y in both]), tracker.run(Z2), equal_nan=True)
    assert np.array_equal(b.smoothed(), tracker.smooth(Z2), equal_nan=True)
    assert a.record().n_rejected == a.n_rejected and b.record().missing[30:40, 1].all()
    assert a.n_frames == b.n_frames == 90


def test_a_run_without_a_record_says_how_to_get_one():
    E = smooth_signal(20, 1)
    live = euler_tracker(E).start()
    live.step(E[0])
    assert live.last_step.chosen.tolist() == [-1] and not live.last_step.missing.any()
    with pytest.raises(ValueError, match="start it with ConfigurationTracker.start\\(record=True\\)"):
        live.smoothed()


@pytest.mark.parametrize("model", T.MODELS)
def test_a_saved_tracker_loads_and_runs_bit_identically(model, tmp_path):
    from snakelab import persistence

    fit, params, Z, C = pinned_case(model)
    tracker = T.ConfigurationTracker(**params, process_scale="ml").fit(*fit)
    tracker.run(Z)  # a run before saving leaves nothing in the file
    path = persistence.save(tracker, tmp_path / "tracker")
    back = persistence.load(path, kind=T.ConfigurationTracker)
    assert back.get_params() == tracker.get_params() and fitted_state(back) == fitted_state(tracker)
    assert np.array_equal(back.run(Z), tracker.run(Z), equal_nan=True)
    a, b = back.run_detailed(Z, C), tracker.run_detailed(Z, C)
    for field in ("estimates", "rejected", "mahalanobis2", "chosen", "states", "covariances"):
        assert np.array_equal(getattr(a, field), getattr(b, field), equal_nan=True), field
    assert np.array_equal(back.smooth(Z), tracker.smooth(Z), equal_nan=True)


def test_saved_neighbour_candidates_load_and_give_the_same_candidates(tmp_path):
    from snakelab import persistence

    rng = np.random.default_rng(0)
    E = rng.uniform(-1.0, 1.0, (150, 3, 3))
    H = np.tanh(E @ rng.normal(size=(3, 16)))
    H[7, 2] = np.nan
    cand = T.NeighbourCandidates(n_neighbors=5).fit(H, E)
    back = persistence.load(persistence.save(cand, tmp_path / "candidates"), kind=T.NeighbourCandidates)
    assert np.array_equal(back.candidates(H), cand.candidates(H), equal_nan=True)
    assert persistence.read_header(tmp_path / "candidates")["kind"] == "snakelab.tracking.NeighbourCandidates"


# ---------------------------------------------------------------- knowing when the motion model fits

def slow_fast_slow(n=100, speedup=8.0, seed=0):
    """A slow motion, the same motion ``speedup`` times faster, the slow one again (frames
    ``n:2n`` fast), continuous in angle."""
    rng = np.random.default_rng(seed)
    amp, freq = rng.uniform(0.2, 0.3, (1, 3)), rng.uniform(0.1, 0.2, (1, 3))
    rate = np.concatenate([np.ones(n), np.full(n, speedup), np.ones(n)])  # phase speed per frame
    phase = np.cumsum(rate)[:, None, None] / FPS
    return amp * np.sin(2 * np.pi * freq * phase)


def test_a_consistent_motion_model_neither_adapts_much_nor_falls_back():
    E = smooth_signal(300, 2)
    Z = noisy(E, 2.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", T.MotionModelWarning)
        rec = euler_tracker(E).run_detailed(Z)
    assert rec.n_fallback == 0
    assert np.median(rec.process_scale) < 1.1 and rec.process_scale.max() < 3.0
    assert T.jitter_deg(rec.estimates, E) < T.jitter_deg(Z, E) / 3


def test_a_motion_faster_than_trained_falls_back_to_the_per_frame_estimate_and_says_so():
    slow = slow_fast_slow(speedup=1.0)
    E = slow_fast_slow()
    Z = noisy(E, 1.0)
    tracker = euler_tracker(slow, sd_deg=1.0)
    with pytest.warns(T.MotionModelWarning, match="does not fit segment.* from frame 1[0-9][0-9] on"):
        rec = tracker.run_detailed(Z)
    flagged = np.flatnonzero(rec.fallback[:, 0])
    assert len(flagged) and flagged.min() >= 100                    # only once the motion is fast
    np.testing.assert_array_equal(rec.estimates[rec.fallback], Z[rec.fallback])  # the per-frame estimate itself
    assert rec.process_scale[100:200].max() > 10.0                  # the process noise rose ...
    assert rec.process_scale[-1, 0] < 1.5 and not rec.fallback[-30:].any()  # ... and came back
    fixed = tracker.set_params(adaptive=False, fallback=1.0).run(Z)
    fast = slice(100, 200)
    per_frame, old, new = (T.tracking_errors(x[fast], E[fast])["median"] for x in (Z, fixed, rec.estimates))
    assert old > 2 * per_frame and new <= 1.05 * per_frame
    assert T.jitter_deg(rec.estimates[200:], E[200:]) < T.jitter_deg(Z[200:], E[200:]) / 2  # filtering again


def test_the_default_tracker_beats_the_per_frame_estimate_on_point_to_point_moves_of_known_noise():
    # minimum-jerk moves with pauses (a generator the motion prior knows nothing of), white noise of 2 deg
    robot = Robot()
    E = M.scripted_motion("moves", 300, 5).targets(robot)
    train = M.scripted_motion("moves", 300, 6).targets(robot)[::3]   # frames of another motion, no order used
    Z = noisy(E, 2.0, 3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", T.MotionModelWarning)
        rec = T.ConfigurationTracker().fit(noisy(train, 2.0, 4), train).run_detailed(Z)
    per_frame, filtered = T.tracking_errors(Z, E), T.tracking_errors(rec.estimates, E)
    assert filtered["median"] < 0.5 * per_frame["median"] and filtered["p95"] < 0.6 * per_frame["p95"]
    assert T.jitter_deg(rec.estimates, E) < T.jitter_deg(Z, E) / 3
    assert rec.fallback.mean() < 0.05     # the motion model fits: it seldom hands back the estimate


def hidden_middle_segment(jump_deg=0.0):
    """A three-segment motion with segment 2 hidden in frames 50-64 (its bend plane turning by
    ``jump_deg`` from frame 58, unseen), the tracker's fitting frames and the measurements."""
    t = np.arange(120) / FPS
    bend = np.radians([25.0, 30.0, 35.0])[None] * (1 + 0.3 * np.sin(2 * np.pi * 0.4 * t))[:, None]
    delta = np.array([0.3, -1.0, 2.0])[None] + 0.8 * np.sin(2 * np.pi * 0.2 * t)[:, None]
    delta[58:, 1] += np.radians(jump_deg)

    def targets(b, d):
        return Robot().euler_targets(np.stack([np.pi / 2 - b, np.arctan2(np.sin(d), np.cos(d))], axis=-1))
    E, train = targets(bend, delta), targets(bend[::-1], delta[::-1] + 0.5)[::2]
    Z = noisy(E, 1.5, 5)
    Z[50:65, 1] = np.nan
    return E, (noisy(train, 1.5, 6), train), Z


def test_a_hidden_segment_is_not_pulled_by_a_biased_neighbour_and_is_reacquired_at_once():
    E, fit, Z = hidden_middle_segment()
    biased = Z.copy()
    biased[50:65, 2] = wrap_angle(Z[50:65, 2] + np.radians([4.0, -3.0, 3.0]))  # an occluder biases segment 3
    new = T.ConfigurationTracker().fit(*fit)
    old = T.ConfigurationTracker(adaptive=False, fallback=1.0).fit(*fit)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", T.MotionModelWarning)
        (a_new, b_new), (a_old, b_old) = ((t.run(Z), t.run(biased)) for t in (new, old))
    hidden = slice(50, 65)
    # while segment 2 is out of sight, it and segment 1 below it do not take segment 3's estimates (only
    # through the noise adaptation's covariances, a trace)
    assert np.abs(wrap_angle(b_new[hidden, :2] - a_new[hidden, :2])).max() < np.radians(0.1)
    assert np.abs(wrap_angle(b_old[hidden, :2] - a_old[hidden, :2])).max() > np.radians(0.5)  # the old filter's do
    err = err_deg(b_new, E)[hidden, 1].max(axis=-1)
    assert np.all(np.isfinite(err)) and np.median(err) < 5.0
    # the segment turned while unseen: the adaptive filter takes it back on its first frame in sight
    E, fit, Z = hidden_middle_segment(jump_deg=40.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", T.MotionModelWarning)
        rec_new, rec_old = (t.run_detailed(Z) for t in (new, old))
    back_new, back_old = (err_deg(r.estimates, E)[65:70, 1].max(axis=-1) for r in (rec_new, rec_old))
    assert not rec_new.rejected[65:70, 1].any() and np.all(back_new < 5.0)
    assert rec_old.rejected[65:70, 1].all() and np.all(back_old > 10.0)   # the old filter gates it out


def test_the_motion_watch_is_part_of_the_parameters():
    E = smooth_signal(60)
    with pytest.raises(ValueError, match="window"):
        T.ConfigurationTracker(window=4).fit(E, E, [E])
    with pytest.raises(ValueError, match="adaptive"):
        T.ConfigurationTracker(adaptive="yes").fit(E, E, [E])
    with pytest.raises(ValueError, match="fallback"):
        T.ConfigurationTracker(fallback=0.0).fit(E, E, [E])


# ---------------------------------------------------------------- angles wrap

def test_euler_state_angles_wrap_across_180_deg_without_a_jump():
    E = smooth_signal(240, 1)
    E[:, 0, 0] = wrap_angle(np.pi - 0.6 + 1.2 * np.arange(240) / 240)  # alpha crosses +-180 deg
    Z = noisy(E, 1.0)
    tracker = euler_tracker(E, sd_deg=1.0)
    F = tracker.run(Z)
    assert np.max(err_deg(F, E)) < 3.0
    step = np.degrees(np.abs(wrap_angle(np.diff(F, axis=0) - np.diff(E, axis=0))))
    assert step.max() < 1.5  # the filtered change follows the true change across the wrap
    assert false_alarms(tracker.run_detailed(Z)) < 0.03


def test_constant_curvature_state_follows_euler_angles_across_180_deg():
    # three segments bent about x: gamma of the tip passes 180 deg as segment 3 sweeps
    base = np.tile([np.pi / 2 - np.radians(60.0), np.pi / 2], (3, 1))
    traj = M.bend_sweep(200, segment=3, bend=np.radians(80.0), delta=np.pi / 2, base=base)
    E = traj.targets(Robot())
    assert np.max(np.abs(np.diff(E[:, 2, 2]))) > np.pi  # the truth itself wraps
    Z = noisy(E, 1.0)
    tracker = T.ConfigurationTracker(model="constant_curvature", process_scale=30.0).fit(
        noisy(E, 1.0, seed=9), E, [E])
    F = tracker.run(Z)
    assert np.all(np.isfinite(F)) and np.max(err_deg(F, E)) < 4.0
    step = np.degrees(np.abs(wrap_angle(np.diff(F, axis=0) - np.diff(E, axis=0))))
    assert step.max() < 2.0
    assert false_alarms(tracker.run_detailed(Z)) < 0.03


# ---------------------------------------------------------------- missing and gated measurements

def test_a_missing_segment_is_predicted_then_nan_after_max_coast():
    E = smooth_signal(200, 2)
    Z = noisy(E, 1.0)
    Z[80:95, 1] = np.nan  # segment 2 hidden for 15 frames
    tracker = euler_tracker(E, sd_deg=1.0)
    run = tracker.run_detailed(Z)
    F = run.estimates
    assert run.missing[80:95, 1].all() and not run.missing[:80].any()
    assert np.all(np.isfinite(F[80:95, 1]))
    gap = err_deg(F[80:95, 1], E[80:95, 1])
    assert np.median(gap) < 5.0
    assert err_deg(F[98:100, 1], E[98:100, 1]).max() < 3.0  # recovered within 3 frames
    short = euler_tracker(E, sd_deg=1.0, max_coast=5).run(Z)
    assert np.isfinite(short[80:85, 1]).all() and np.isnan(short[86:95, 1]).all()
    assert np.isfinite(short[86:95, 0]).all()  # the other segment goes on


def test_a_segment_never_seen_is_nan_and_an_empty_start_waits():
    E = smooth_signal(60, 2)
    Z = noisy(E)
    Z[:10] = np.nan
    Z[:, 1] = np.nan
    F = euler_tracker(E).run(Z)
    assert np.isnan(F[:10]).all() and np.isnan(F[:, 1]).all()
    assert np.isfinite(F[10:, 0]).all()


def test_outliers_beyond_the_gate_are_rejected_and_counted():
    E = smooth_signal(200, 2)
    Z = noisy(E, 1.0)
    bad = [50, 90, 91, 130]
    Z[bad, 0, 2] += np.radians(40.0)  # jumps to a wrong solution
    tracker = euler_tracker(E, sd_deg=1.0)
    run = tracker.run_detailed(Z)
    assert run.rejected[bad, 0].all()
    live = tracker.start()
    for z in Z:
        live.step(z)
    assert run.n_rejected == live.n_rejected and false_alarms(run, bad) < 0.03
    assert err_deg(run.estimates[bad, 0], E[bad, 0]).max() < 4.0
    ungated = euler_tracker(E, sd_deg=1.0, gate=1.0).run_detailed(Z)
    assert ungated.n_rejected == 0
    assert err_deg(ungated.estimates[bad, 0], E[bad, 0]).max() > 8.0


def test_a_lost_filter_reopens_after_reset_after_rejections():
    E = smooth_signal(120, 1)
    Z = noisy(E, 1.0)
    Z[60:] = wrap_angle(Z[60:] + np.radians(30.0))  # the truth moved (e.g. a re-grasp)
    tracker = euler_tracker(E, sd_deg=1.0, reset_after=3)  # the default waits 15 frames
    run = tracker.run_detailed(Z)
    assert run.rejected[60:62, 0].all() and not run.rejected[62:65, 0].any()
    assert false_alarms(run, range(60, 62)) < 0.03
    assert err_deg(run.estimates[75:], Z[75:]).max() < 5.0


# ---------------------------------------------------------------- noise from data

def test_measurement_noise_is_recovered_from_residuals_with_known_covariance():
    rng = np.random.default_rng(3)
    n, n_seg = 1500, 2
    E_true = rng.uniform(-1.0, 1.0, (n, n_seg, 3))
    sd = np.radians([[0.5, 1.0, 2.0], [3.0, 1.5, 4.0]])
    corr = np.array([[1.0, 0.5, 0.0], [0.5, 1.0, 0.3], [0.0, 0.3, 1.0]])
    cov = sd[:, :, None] * corr * sd[:, None, :]
    res = np.stack([rng.multivariate_normal(np.zeros(3), cov[k], n) for k in range(n_seg)], axis=1)
    outliers = rng.random((n, n_seg)) < 0.1
    res[outliers] += rng.choice([-1, 1], (outliers.sum(), 3)) * np.radians(30.0)
    E_meas = wrap_angle(E_true + res)
    E_meas[:50, 1] = np.nan  # not visible
    tracker = T.ConfigurationTracker(model="euler").fit(E_meas, E_true, [smooth_signal(50, n_seg)])
    np.testing.assert_allclose(tracker.measurement_sd_deg_, np.degrees(sd), rtol=0.12)
    np.testing.assert_allclose(tracker.R_[0, 0, 1] / np.sqrt(tracker.R_[0, 0, 0] * tracker.R_[0, 1, 1]), 0.5,
                               atol=0.08)
    np.testing.assert_allclose(tracker.outlier_fraction_, 0.1 + 0.01 * 0.9, atol=0.03)


def test_process_noise_is_the_trajectories_mean_squared_acceleration():
    t = np.arange(600) / FPS
    A, w = 0.4, 2 * np.pi * 0.5
    E = np.zeros((600, 1, 3))
    E[:, 0, 0] = A * np.sin(w * t)
    held = noisy(E, 1.0)
    tracker = T.ConfigurationTracker(model="euler", process_scale=1.0).fit(held, E, [E])
    # mean of (A w^2 sin)^2 over whole periods: A^2 w^4 / 2 (finite differences: within 1 %)
    assert tracker.acceleration_var_[0] == pytest.approx(A ** 2 * w ** 4 / 2, rel=0.01)
    assert tracker.process_scale_ == 1.0


def test_maximum_likelihood_scales_the_process_noise_up_for_faster_measured_motions():
    slow = smooth_signal(150, 1, seed=0)
    fast = smooth_signal(450, 1, seed=0)[::3] * 2.0  # the same motion, 3 x faster and 2 x larger
    tracker = T.ConfigurationTracker(model="euler").fit(noisy(slow, 1.0), slow, [slow], [noisy(fast, 1.0)])
    assert tracker.process_scale_ > 5.0
    same = T.ConfigurationTracker(model="euler").fit(noisy(slow, 1.0), slow, [slow], [noisy(slow, 1.0, 4)])
    assert same.process_scale_ < tracker.process_scale_


# ---------------------------------------------------------------- candidates

def test_a_candidate_consistent_with_the_motion_replaces_a_wrong_estimate():
    E = smooth_signal(150, 1)
    Z = noisy(E, 1.0)
    C = np.full((150, 1, 2, 3), np.nan)
    C[:, 0, 0] = E[:, 0] + np.radians(25.0)            # a wrong candidate
    C[:, 0, 1] = noisy(E, 1.0, seed=11)[:, 0]          # and a good one
    Z[100:110, 0, 1] += np.radians(35.0)               # the estimate jumps for 10 frames
    tracker = euler_tracker(E, sd_deg=1.0)
    with_c = tracker.run_detailed(Z, C)
    assert (with_c.chosen[100:110, 0] == 2).all() and (with_c.chosen[:100, 0] == 0).mean() > 0.95
    assert err_deg(with_c.estimates[100:110], E[100:110]).max() < 4.0
    assert false_alarms(with_c) < 0.03


def test_neighbour_candidates_return_the_training_angles():
    rng = np.random.default_rng(0)
    E = rng.uniform(-1.0, 1.0, (120, 2, 3))
    H = np.tanh(E @ rng.normal(size=(3, 10)))
    H[5, 1] = np.nan
    cand = T.NeighbourCandidates(n_neighbors=3).fit(H, E)
    C = cand.candidates(H[:10])
    assert C.shape == (10, 2, 3, 3)
    np.testing.assert_allclose(C[:, 0, 0], E[:10, 0])  # a training sample's nearest is itself
    assert np.isnan(C[5, 1]).all()
    with pytest.raises(ValueError, match="fewer than n_neighbors=200"):
        T.NeighbourCandidates(n_neighbors=200).fit(H, E)


# ---------------------------------------------------------------- kinematics helpers (oracles)

bends = st.lists(st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2)), min_size=1, max_size=4)


@given(bends)
@settings(max_examples=60, deadline=None)
def test_the_chain_of_bend_vectors_matches_the_robots_kinematics(b):
    b = np.array(b)
    E = Robot(n_segments=len(b)).euler_targets(K.configurations_from_bend(b))
    np.testing.assert_allclose(wrap_angle(K.euler_from_bend(b) - E), 0.0, atol=1e-9)  # -pi is pi
    np.testing.assert_allclose(K.bend_vectors(K.configurations_from_bend(b)), b, atol=1e-12)
    np.testing.assert_allclose(K.bend_from_euler(E), b, atol=1e-7)
    back = K.configurations_from_euler(E)
    np.testing.assert_allclose(K.bend_vectors(back), b, atol=1e-7)


def test_configurations_from_bend_refuses_a_bend_past_reversal():
    with pytest.raises(ValueError, match="at most pi rad long"):
        K.configurations_from_bend([[4.0, 0.0]])


def test_configurations_from_euler_is_nan_from_a_missing_segment_on():
    cfg = np.array([[[1.2, 0.4], [1.0, -2.0], [0.9, 3.0]]] * 2)
    E = Robot().euler_targets(cfg)
    E[1, 1, 2] = np.nan  # the second frame's middle segment is missing
    back = K.configurations_from_euler(E)
    np.testing.assert_allclose(back[0], cfg[0], atol=1e-9)
    np.testing.assert_allclose(back[1, 0], cfg[1, 0], atol=1e-9)
    assert np.isnan(back[1, 1:]).all()


# ---------------------------------------------------------------- error measures

def test_lag_of_a_delayed_copy_is_found_to_a_tenth_of_a_frame():
    E = smooth_signal(300, 2)
    late = np.concatenate([E[:3], E[:-3]])
    assert T.lag_frames(late[20:], E[20:]) == pytest.approx(3.0, abs=0.1)
    assert T.lag_frames(E, E) == pytest.approx(0.0, abs=0.05)
    assert T.lag_frames([late[20:], late[20:]], [E[20:], E[20:]]) == pytest.approx(3.0, abs=0.1)
    assert np.isnan(T.lag_frames(E[:10], E[:10]))
    gappy = E.copy()
    gappy[100:115] = np.nan  # a reference with a gap (a segment not visible)
    assert T.lag_frames(late[20:], gappy[20:]) == pytest.approx(3.0, abs=0.1)


def test_a_delay_free_estimate_has_no_lag_however_biased_and_a_known_delay_is_found():
    E = smooth_signal(300, 2)
    systematic = 0.15 * np.sin(3 * E)  # a smooth function of the configuration
    per_frame = noisy(E + systematic, 0.3)
    assert T.lag_frames(per_frame, E) == pytest.approx(0.0, abs=0.5)
    late = np.concatenate([per_frame[:2], per_frame[:-2]])  # the same estimate two frames later
    assert T.lag_frames(late, E) == pytest.approx(2.0, abs=0.5)
    assert T.lag_frames(E, np.concatenate([E[:2], E[:-2]])) == pytest.approx(-2.0, abs=0.5)  # earlier: < 0


def test_the_lag_is_nan_where_the_noise_hides_the_motion():
    E = smooth_signal(300, 2) * 0.05  # the motion moves a twentieth as far
    assert np.isnan(T.lag_frames(noisy(E, 2.0), E))


def test_a_causal_filter_lags_a_little_and_its_smoother_does_not():
    E = smooth_signal(300, 2)
    Z = noisy(E, 2.0)
    tracker = euler_tracker(E)
    assert 0.0 < T.lag_frames(tracker.run(Z), E) < 2.0
    assert abs(T.lag_frames(tracker.smooth(Z), E)) < 0.5


def test_jitter_counts_only_the_change_beyond_the_true_change():
    E = smooth_signal(100, 1)
    assert T.jitter_deg(E, E) == 0.0
    shifted = wrap_angle(E + 0.3)  # a constant offset: wrong, but no jitter
    assert T.jitter_deg(shifted, E) == pytest.approx(0.0, abs=1e-9)


def test_autocorrelation_separates_white_from_correlated_error():
    rng = np.random.default_rng(0)
    E = np.zeros((5000, 2, 3))
    ar = np.zeros((5000, 3))
    for t in range(1, 5000):
        ar[t] = 0.9 * ar[t - 1] + rng.normal(0, 0.01, 3)
    est = E.copy()
    est[:, 0] += rng.normal(0, 0.01, (5000, 3))
    est[:, 1] += ar
    rho = T.error_autocorrelation(est, E)
    assert rho[0] == pytest.approx(0.0, abs=0.05) and rho[1] == pytest.approx(0.9, abs=0.03)


def test_tracking_errors_pool_and_split_by_segment():
    E = np.zeros((10, 2, 3))
    est = E.copy()
    est[:, 1] += np.radians(4.0)
    est[0, 0] = np.nan
    r = T.tracking_errors(est, E)
    assert r["per_segment_median"] == [0.0, pytest.approx(4.0)] and r["n_missing"] == 1


# ---------------------------------------------------------------- bad input

def test_bad_parameters_and_shapes_are_refused_with_clear_messages():
    E = smooth_signal(60, 2)
    with pytest.raises(ValueError, match="'model' parameter of ConfigurationTracker must be a str among"):
        T.ConfigurationTracker(model="kalman").fit(E, E, [E])
    with pytest.raises(ValueError, match=r"'gate' parameter of ConfigurationTracker must be a float in the range "
                                         r"\(0.0, 1.0\]\. Got 0.0"):
        T.ConfigurationTracker(gate=0.0).fit(E, E, [E])
    with pytest.raises(ValueError, match="'process_scale' parameter"):
        T.ConfigurationTracker(process_scale="max").fit(E, E, [E])
    with pytest.raises(ValueError, match="'n_neighbors' parameter of NeighbourCandidates"):
        T.NeighbourCandidates(n_neighbors=0).fit(E, E)
    with pytest.raises(ValueError, match="must have the same shape"):
        T.ConfigurationTracker().fit(E, E[:, :1], [E])
    with pytest.raises(ValueError, match="at least 10 are needed"):
        T.ConfigurationTracker().fit(E[:5], E[:5], [E])
    with pytest.raises(ValueError, match="needs measured_sequences"):
        T.ConfigurationTracker(process_scale="ml").fit(E, E, [E])
    with pytest.raises(NotFittedError):
        T.ConfigurationTracker().run(E)
    tracker = euler_tracker(E)
    with pytest.raises(ValueError, match=r"e_measured must have shape \(2, 3\)"):
        tracker.start().step(np.zeros(3))
    with pytest.raises(ValueError, match="E_measured must have 2 segments"):
        tracker.run(E[:, :1])
    with pytest.raises(ValueError, match="candidates must have shape"):
        tracker.run(E, np.zeros((60, 2, 3)))
    tracker.set_params(max_coast=-1)  # parameters set after fit are checked when a run starts
    with pytest.raises(ValueError, match="'max_coast' parameter"):
        tracker.run(E)


# ---------------------------------------------------------------- StereoPipeline.track

@pytest.fixture(scope="module")
def small_pipeline():
    from snakelab.camera import StereoRig
    from snakelab.dataset import sample_workspace
    from snakelab.pipeline import StereoPipeline
    from snakelab.render import render_stereo

    robot, rig = Robot(), StereoRig.default()
    configs = sample_workspace(60, np.random.default_rng(5))
    frames = render_stereo(robot, rig, configs, rng=1)
    E = robot.euler_targets(configs)
    pipe = StereoPipeline().fit([f.left for f in frames], [f.right for f in frames], E)
    motion = M.bend_sweep(12, segment=2, bend=np.radians(30.0))
    seq = M.render_sequence(motion, robot, rig, seed=0, events=[M.Occlusion(2, 5, 8, ramp=0)])
    return pipe, frames, E, seq, motion.targets(robot)


def test_track_is_the_tracker_run_over_predict_many(small_pipeline):
    pipe, frames, E, seq, E_seq = small_pipeline
    lefts, rights = [f.left for f in seq], [f.right for f in seq]
    tracker = T.ConfigurationTracker().fit(pipe.predict_many([f.left for f in frames], [f.right for f in frames]),
                                           E, [E_seq])
    P = pipe.predict_many(lefts, rights)
    assert np.isnan(P[5:8, 1]).all()  # the occluded segment is not visible
    F = pipe.track(lefts, rights, tracker)
    assert F.shape == (12, 3, 3) and np.isfinite(F).all()  # predicted through the gap
    assert np.array_equal(F, tracker.run(P))
    H = pipe.descriptors_many([f.left for f in frames], [f.right for f in frames])
    cand = T.NeighbourCandidates(n_neighbors=3).fit(H, E)
    Fc = pipe.track(lefts, rights, tracker, candidates=cand)
    assert np.array_equal(Fc, tracker.run(P, cand.candidates(pipe.descriptors_many(lefts, rights))))
    assert pipe.track(lefts[:0], rights[:0], tracker).shape == (0, 3, 3)


def test_track_needs_nothing_but_the_images_and_its_tracker_is_saved_with_the_pipeline(small_pipeline, tmp_path):
    from snakelab.pipeline import StereoPipeline

    pipe, frames, E, seq, E_seq = small_pipeline
    lefts, rights = [f.left for f in seq], [f.right for f in seq]
    own = pipe.tracker_
    assert isinstance(own, T.ConfigurationTracker) and own.adaptive and own.fps == 30.0
    # its measurement noise is the size of the estimator's errors on frames it was not fitted on
    assert np.all(own.measurement_sd_deg_ > 0.05) and np.all(own.measurement_sd_deg_ < 90.0)
    F = pipe.track(lefts, rights)
    np.testing.assert_array_equal(F, own.run(pipe.predict_many(lefts, rights)))
    assert np.isfinite(F).all()
    loaded = StereoPipeline.load(pipe.save(tmp_path / "pipe.skops"))
    np.testing.assert_array_equal(loaded.track(lefts, rights), F)
    assert loaded.tracker_.get_params() == own.get_params()
    bare = StereoPipeline.from_fitted(pipe.segmenter_, pipe.estimator_)
    with pytest.raises(ValueError, match="no tracker of its own.*pass tracker="):
        bare.track(lefts, rights)


def test_the_default_tracker_learns_the_noise_of_estimates_it_did_not_fit():
    rng = np.random.default_rng(3)
    E = rng.uniform(-0.5, 0.5, (400, 2, 3))
    seen = []

    def fit_predict(train, test):  # an estimator that knows its training frames, 3 deg off elsewhere
        seen.append((set(train.tolist()), set(test.tolist())))
        return E[test] + np.radians(3.0) * rng.normal(size=E[test].shape)
    tracker = T.default_tracker(fit_predict, E, n_splits=3, max_frames=300)
    assert len(seen) == 3 and all(not (a & b) for a, b in seen)           # folds: disjoint
    assert len(set().union(*(b for _, b in seen))) == 300                 # every sampled frame once
    np.testing.assert_allclose(tracker.measurement_sd_deg_, 3.0, rtol=0.2)
    with pytest.raises(ValueError, match="n_splits"):
        T.default_tracker(fit_predict, E, n_splits=1)
    with pytest.raises(ValueError, match="at least 2 n_splits"):
        T.default_tracker(fit_predict, E[:5])


def test_track_refuses_what_is_not_a_fitted_tracker(small_pipeline):
    pipe, frames, E, seq, E_seq = small_pipeline
    lefts, rights = [f.left for f in seq], [f.right for f in seq]
    with pytest.raises(TypeError, match="tracker must be a fitted"):
        pipe.track(lefts, rights, "kalman")
    with pytest.raises(NotFittedError):
        pipe.track(lefts, rights, T.ConfigurationTracker())
    two = T.ConfigurationTracker(model="euler").fit(E[:, :2], E[:, :2], [E_seq[:, :2]])
    with pytest.raises(ValueError, match="fitted for 2 segments"):
        pipe.track(lefts, rights, two)
    with pytest.raises(TypeError, match="candidates must be"):
        pipe.track(lefts, rights, T.ConfigurationTracker(model="euler").fit(E, E, [E_seq]), candidates="knn")


# ---------------------------------------------------------------- outputs pinned bit for bit

PINNED = Path(__file__).parent / "fixtures" / "tracking" / "filter-outputs.json"


def chain_motion(n, seed):
    """A smooth motion of a three-segment robot's end disks (bend and plane oscillating)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FPS
    bend = np.radians(rng.uniform(15, 40, 3))[None] * (1 + 0.3 * np.sin(2 * np.pi * 0.4 * t))[:, None]
    delta = rng.uniform(-np.pi, np.pi, 3)[None] + 0.8 * np.sin(2 * np.pi * 0.2 * t)[:, None]
    return Robot().euler_targets(np.stack([np.pi / 2 - bend, np.arctan2(np.sin(delta), np.cos(delta))], axis=-1))


def pinned_case(model):
    """Fit data, parameters, a measured sequence (a hidden segment, a rejected jump, a shift
    the gate rejects until the segment is restarted) and two candidates per frame."""
    if model == "euler":
        E, train = smooth_signal(70, 2, 0), smooth_signal(90, 2, 1)
    else:
        E, train = chain_motion(70, 2), chain_motion(90, 3)
    n_seg = E.shape[1]
    held_true = np.concatenate([train[::3], E[::5]])
    Z = noisy(E, 1.5, 5)
    Z[25:33, n_seg - 1] = np.nan
    Z[40, 0, 1] += np.radians(35.0)
    Z[50:55, 0] = wrap_angle(Z[50:55, 0] + np.radians(30.0))
    C = np.stack([wrap_angle(E + np.radians(20.0)), noisy(E, 1.5, 6)], axis=2)
    fit = (noisy(held_true, 1.5, 4), held_true, [train], [noisy(train, 1.5, 7)])
    return fit, {"model": model, "fps": FPS, "reset_after": 3, "max_coast": 6}, Z, C


def assert_pinned(actual, expected, what):
    a = np.asarray(actual)
    assert list(a.shape) == expected["shape"] and str(a.dtype) == expected["dtype"], what
    if expected["values"] is not None:
        np.testing.assert_array_equal(a.ravel(), [np.nan if v is None else float.fromhex(v) for v in
                                                  expected["values"]], err_msg=what)
    assert hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest() == expected["sha256"], what


RECORD_FIELDS = ("estimates", "rejected", "missing", "mahalanobis2", "chosen", "states", "covariances")


def pinned_outputs(model):
    """Everything pinned of one state model: the filter with its learned noise as it was
    before the online adaptation (``adaptive=False, fallback=1.0``; unchanged bytes), and
    the default, adaptive tracker (``"adaptive"``)."""
    fit, params, Z, C = pinned_case(model)
    tracker = T.ConfigurationTracker(**params, process_scale="ml", adaptive=False, fallback=1.0).fit(*fit)
    detailed = tracker.run_detailed(Z, C)
    live = tracker.start()
    fixed = T.ConfigurationTracker(**params, process_scale=20.0, gate=0.95, adaptive=False, fallback=1.0).fit(*fit[:3])
    adaptive = T.ConfigurationTracker(**params, process_scale="ml").fit(*fit)
    fast = Z.copy()  # and from frame 56 on segment 1 turns at 3 deg per frame, far faster than trained
    fast[56:, 0] = wrap_angle(fast[56:, 0] + np.radians(3.0) * np.arange(1, 15)[:, None])
    with pytest.warns(T.MotionModelWarning):
        rec = adaptive.run_detailed(fast)
    rec_c = adaptive.run_detailed(fast, C)  # a candidate follows the true motion: no fallback needed
    return {"process_scale_": tracker.process_scale_,
            "fitted": {name: getattr(tracker, name) for name in
                       ("R_", "acceleration_var_", "measurement_sd_deg_", "outlier_fraction_", "rate_sd_")},
            "run": tracker.run(Z),
            "run_detailed_candidates": {name: getattr(detailed, name) for name in RECORD_FIELDS},
            "smooth": tracker.smooth(Z), "step": np.stack([live.step(z) for z in Z]),
            "fixed_scale_run": fixed.run(Z),
            "adaptive": {"run": rec.estimates, "fallback": rec.fallback, "process_scale": rec.process_scale,
                         "rejected": rec.rejected, "candidates_run": rec_c.estimates,
                         "candidates_fallback": rec_c.fallback}}


WITH_VALUES = {"fitted", "run"}  # pinned value by value (the rest by hash only)


def pin_entry(a, values: bool) -> dict:
    """What the fixture holds for one array: shape, dtype, sha256 and (small ones) the values in hex."""
    a = np.asarray(a)
    vals = None if not values else [None if np.isnan(v) else float(v).hex() for v in a.ravel().astype(float)]
    return {"dtype": str(a.dtype), "sha256": hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest(),
            "shape": list(a.shape), "values": vals}


def write_pinned():
    """Regenerate the fixture from the code: ``PYTHONPATH=. python tests/test_tracking.py``."""
    out = {}
    for model in T.MODELS:
        o = pinned_outputs(model)
        out[model] = {key: (value.hex() if key == "process_scale_" else
                            pin_entry(value, key in WITH_VALUES) if isinstance(value, np.ndarray) else
                            {k: pin_entry(v, key in WITH_VALUES or (key == "adaptive" and k == "run"))
                             for k, v in value.items()})
                      for key, value in o.items()}
    PINNED.write_text(json.dumps(out, sort_keys=True, separators=(",", ":")))


@pytest.mark.parametrize("model", T.MODELS)
def test_the_filters_outputs_are_the_pinned_bytes(model):
    # recorded from the filter on a fixed sequence; any change of these bytes is a change of the filter
    expected = json.loads(PINNED.read_text())[model]
    actual = pinned_outputs(model)
    assert actual["process_scale_"] == float.fromhex(expected["process_scale_"])
    for key, value in actual.items():
        if isinstance(value, dict):
            for name, a in value.items():
                assert_pinned(a, expected[key][name], f"{key} {name}")
        elif key != "process_scale_":
            assert_pinned(value, expected[key], key)
    ad = actual["adaptive"]
    assert ad["fallback"].any() and (ad["process_scale"] > 1).any()  # the pin covers both


# ---------------------------------------------------------------- layers

def loaded_modules(module):
    """The snakelab modules a fresh interpreter holds after importing ``module``."""
    code = f"import sys, {module}; print(' '.join(sorted(m for m in sys.modules if m.startswith('snakelab'))))"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(run.stdout.split())


def test_the_tracker_and_the_motions_import_only_the_stages_below_them():
    assert loaded_modules("snakelab.tracking") == {"snakelab", "snakelab._checks", "snakelab.kinematics",
                                                   "snakelab.metrics", "snakelab.tracking"}
    assert not {"snakelab.tracking", "snakelab.pipeline", "snakelab.plotting"} & loaded_modules("snakelab.trajectories")
    assert not {m for m in loaded_modules("snakelab.experiments.tracking") if m.startswith("snakelab.plotting")}


if __name__ == "__main__":
    write_pinned()
