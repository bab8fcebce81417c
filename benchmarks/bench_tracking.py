"""Tracking on sequences the filter was not tuned on: the error, jitter, lag and cost figures, and their targets.

Runs ``experiments.tracking.tracking_study`` (the standard benchmark; the sequences are
rendered once and cached under ``data/cache/tracking``) and prints, per segment, the
white and correlated parts of the per-frame error (lag-1 autocorrelation), median and
95th-percentile errors, jitter and lag of the per-frame estimate, the filter (bend-vector
and Euler-angle states), the filter with candidates from the nearest training samples,
and the offline smoother; the occluded segment; the cost of a filter step beside
``StereoPipeline.predict`` measured in the same run; and the speed sweep. Then the
targets on what nothing was tuned on (``experiments.tracking.heldout_motions_study``):
the default ``StereoPipeline()`` fitted on ``experiments.beyond.HELDOUT_SCENE`` alone,
its own tracker (what ``track(lefts, rights)`` runs) on motions of the second generator
(``trajectories.scripted_motion``) from 0.25x to 8x speed, beside the same tracker with
its online adaptation and fallback off (the filter as it was).

    .venv/bin/python benchmarks/bench_tracking.py [--level full|quick|chapter] [--seed 0] [--heldout-only]

The machine may be shared: the cost is a ratio of two timings taken frame by frame in one
loop, not an absolute figure.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from snakelab import experiments
from snakelab.experiments import tracking as X


def _fmt(values, digits=2):
    return "[" + ", ".join(f"{v:.{digits}f}" for v in values) + "]"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--level", default="full", choices=list(X.LEVELS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-jobs", type=int, default=2)
    parser.add_argument("--heldout-only", action="store_true", help="only the held-out scene and motions")
    args = parser.parse_args(argv)
    if args.heldout_only:
        heldout(args.level)
        return
    t0 = time.perf_counter()
    n_frames = None if args.level == "full" else 600
    ds = experiments.benchmark_dataset(n_frames, progress=False)
    H = experiments.benchmark_features(ds, progress=False)
    r = X.tracking_study(ds, H, ds.targets, args.level, args.seed, n_jobs=args.n_jobs)
    print(f"tracking study, level {args.level}: {r['n_test_sequences']} test sequences of {r['n_frames']} frames "
          f"at {r['fps']:.0f} fps (filter tuned on {r['n_train_sequences']} others and "
          f"{r['noise']['n_heldout_frames']} held-out frames), {time.perf_counter() - t0:.0f} s\n")
    nz = r["noise"]
    print("measurement noise sd per segment [alpha, beta, gamma] deg:",
          "; ".join(_fmt(s) for s in nz["measurement_sd_deg"]))
    print("held-out residuals outside the 99 % gate per segment:", _fmt(nz["outlier_fraction"], 3))
    print(f"process noise: rms acceleration {_fmt(nz['acceleration_sd_deg_s2'], 0)} deg/s^2 "
          f"(x {nz['process_scale']:.1f} by maximum likelihood)\n")
    m = r["methods"]
    pf = m["per_frame"]
    print("per-frame error, lag-1 autocorrelation per segment:", _fmt(pf["lag1_autocorrelation"]),
          " white share of the variance (1 - rho^2):", _fmt(pf["white_variance_fraction"]),
          " frames in a row above the 90th percentile:", _fmt(pf["tail_run_frames"], 1))
    head = f"{'':22s} {'median':>7s} {'p95':>6s}  {'median per segment':24s} {'p95 per segment':24s} " \
           f"{'jitter':>7s} {'lag*':>6s} {'lag**':>6s}"
    print(head)
    for name, s in m.items():
        print(f"{name:22s} {s['median_error_deg']:7.2f} {s['p95_error_deg']:6.2f}  "
              f"{_fmt(s['per_segment_median_error_deg']):24s} {_fmt(s['per_segment_p95_error_deg']):24s} "
              f"{s['jitter_deg']:7.3f} {s['lag_frames']:6.2f} {s['added_lag_frames']:6.2f}")
    print("lag* against the truth (increments' cross-correlation; positive: later); lag** less the per-frame "
          "estimate's (it has no delay)")
    fl = m["filtered"]
    p95_drop = 1 - np.array(fl["per_segment_p95_error_deg"]) / np.array(pf["per_segment_p95_error_deg"])
    print("\ntargets (filtered against per-frame):")
    print(f"  jitter down {pf['jitter_deg'] / fl['jitter_deg']:.1f}x (>= 3x: "
          f"{'met' if pf['jitter_deg'] >= 3 * fl['jitter_deg'] else 'NOT met'})")
    print(f"  p95 per segment down {_fmt(100 * p95_drop, 0)} % (>= 30 % each: "
          f"{'met' if np.all(p95_drop >= 0.3) else 'NOT met'})")
    print(f"  median {pf['median_error_deg']:.2f} -> {fl['median_error_deg']:.2f} deg (not worse: "
          f"{'met' if fl['median_error_deg'] <= pf['median_error_deg'] else 'NOT met'})")
    print(f"  lag against the truth {fl['lag_frames']:.2f} frames (<= 1: "
          f"{'met' if abs(fl['lag_frames']) <= 1 else 'NOT met'}); the per-frame estimate's, which has no delay, "
          f"reads {pf['lag_frames']:.2f}")
    c = m["filtered_candidates"]
    print(f"  candidates from the nearest training samples: median {c['median_error_deg']:.2f}, "
          f"p95 {c['p95_error_deg']:.2f} (filter alone {fl['median_error_deg']:.2f}, {fl['p95_error_deg']:.2f})")
    for key, label in (("occlusion", "bend-vector state"), ("occlusion_euler", "Euler-angle state")):
        o = r[key]
        print(f"  segment {o['segment']} occluded for {o['stop'] - o['start']} frames ({label}): finite "
              f"{o['finite']}, median error {o['median_error_deg']:.2f} deg (<= 5: "
              f"{'met' if o['median_error_deg'] <= 5 else 'NOT met'}), growth {o['growth_deg_per_frame']:.2f} "
              f"deg/frame, recovered in {o['recovery_frames']} frames (<= 3: "
              f"{'met' if o['recovery_frames'] <= 3 else 'NOT met'}; threshold {o['recovery_threshold_deg']:.1f} deg)")
    t = r["timing"]
    print(f"  cost: predict {1e3 * t['predict_s_per_frame']:.2f} ms/frame, filter step "
          f"{1e3 * t['filter_s_per_frame']:.2f} ms/frame, +{100 * t['filter_overhead_fraction']:.1f} % (<= 10 %: "
          f"{'met' if t['filter_overhead_fraction'] <= 0.1 else 'NOT met'}; one run, shared machine)")
    print("\nspeed sweep (filter tuned at speed factor 1):")
    print(f"{'factor':>6s} {'max deg/s':>9s}  {'median pf -> filt':>18s}  {'p95 pf -> filt':>16s}  "
          f"{'jitter pf -> filt':>18s}  {'lag**':>5s}")
    for row in r["speed_sweep"]:
        a, b = row["per_frame"], row["filtered"]
        hurt = " <- filtering hurts" if b["median_error_deg"] > a["median_error_deg"] else ""
        print(f"{row['speed_factor']:6.1f} {row['max_speed_deg_s']:9.0f}  {a['median_error_deg']:7.2f} -> "
              f"{b['median_error_deg']:6.2f}  {a['p95_error_deg']:6.2f} -> {b['p95_error_deg']:6.2f}  "
              f"{a['jitter_deg']:7.3f} -> {b['jitter_deg']:6.3f}  {b['added_lag_frames']:5.2f}{hurt}")
    heldout(args.level)


def _met(ok) -> str:
    return "met" if ok else "NOT met"


def heldout(level: str) -> None:
    """Print the held-out motions' table and the targets (filtered against per-frame)."""
    t0 = time.perf_counter()
    h = X.heldout_motions_study(level)
    print(f"\nheld-out scene and motions, level {level}: pipeline fitted on {h['n_train']} frames of "
          f"HELDOUT_SCENE, {len(h['motions'])} motions of {h['n_frames']} frames, {time.perf_counter() - t0:.0f} s")
    print("learned measurement sd per segment [deg]:", "; ".join(_fmt(s, 1) for s in h["noise"]["measurement_sd_deg"]))
    print("(ratios on the segment-frames with a per-frame estimate; 'coasted': segment-frames the filter "
          "predicted where the estimator gave none, and their median error)")
    print(f"{'motion':>12s} {'deg/s':>6s} {'per-frame med/p95':>18s}  {'new: median p95 jitter x':>25s} "
          f"{'fallback':>8s} {'coasted (deg)':>14s}  {'old: median p95 jitter x':>25s}")
    for m in h["motions"]:
        n, o, pf, c = m["new"]["ratios"], m["old"]["ratios"], m["new"]["per_frame"], m["new"]["coasted"]
        print(f"{m['kind'] + ' x' + format(m['speed'], 'g'):>12s} {m['max_speed_deg_s']:6.0f} "
              f"{pf['median_error_deg']:8.2f} {pf['p95_error_deg']:8.2f}  {n['median_error_deg']:9.2f} "
              f"{n['p95_error_deg']:6.2f} {n['jitter_deg']:6.2f}  {m['fallback_fraction']:8.2f} "
              f"{c['segment_frames']:5d} ({c['median_error_deg']:5.1f})  "
              f"{o['median_error_deg']:9.2f} {o['p95_error_deg']:6.2f} {o['jitter_deg']:6.2f}")
    sm = X.heldout_summary(h)
    a, b = sm["up_to_2x"], sm["above_2x"]
    print("targets on held-out motions (worst motion of the band, the pipeline's own tracker):")
    print(f"  up to 2x ({a['n_motions']} motions): median {a['worst_median_error_deg_ratio']:.2f}x (<= 1.0: "
          f"{_met(a['worst_median_error_deg_ratio'] <= 1.0)}), p95 {a['worst_p95_error_deg_ratio']:.2f}x (<= 0.8: "
          f"{_met(a['worst_p95_error_deg_ratio'] <= 0.8)}), jitter {a['worst_jitter_deg_ratio']:.2f}x (<= 1/3: "
          f"{_met(a['worst_jitter_deg_ratio'] <= 1 / 3)})")
    print(f"  above 2x ({b['n_motions']} motions): median {b['worst_median_error_deg_ratio']:.2f}x, p95 "
          f"{b['worst_p95_error_deg_ratio']:.2f}x (never worse than per-frame by > 5 %: "
          f"{_met(max(b['worst_median_error_deg_ratio'], b['worst_p95_error_deg_ratio']) <= 1.05)})")
    o = h["occlusion"]
    print(f"  segment {o['segment']} hidden 15 frames: finite {o['finite']} ({_met(o['finite'])}), median error "
          f"{o['median_error_deg']:.2f} deg (<= 5: {_met(o['median_error_deg'] <= 5)}), back within "
          f"{o['recovery_frames']} frames (<= 3: {_met(o['recovery_frames'] <= 3)})")
    t = h["timing"]
    print(f"  cost: predict {1e3 * t['predict_s_per_frame']:.2f} ms/frame, a step of the pipeline's tracker "
          f"{1e3 * t['filter_s_per_frame']:.2f} ms/frame: {100 * t['filter_overhead_fraction']:.1f} % (<= 10 %: "
          f"{_met(t['filter_overhead_fraction'] <= 0.1)}; one run, medians of {X.TIMED_FRAMES} frames, shared machine)")


if __name__ == "__main__":
    main()
