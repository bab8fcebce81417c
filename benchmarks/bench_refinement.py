"""Refinement by analysis by synthesis against the learned estimate, where it holds and where it does not.

For each data set: the learned estimator (the default cascade, cross-validated, and the
paper's preset) is fitted on the training frames' cached descriptors; a ``Refiner`` on the
calibration of the data set's rig as ``cv2.stereoCalibrate`` would give it
(``StereoRig.from_opencv(**rig.to_opencv())``: no world frame) places the robot's base from
``--pose-frames`` labelled training frames; then ``--test`` test frames are refined from each
learned estimate, their edges from the data set's own segmenter (``features.fit_segmenter``).
Printed per row: the pooled per-axis median error ("overall") and per segment, the median
geodesic error per segment and of all, tip in % of the robot's length, the coverage (a
failed refinement is NaN), for

1. the standard benchmark, 50 % training (learned; refined with the prior on the learned
   estimate, ``Refiner``'s default; refined from the outline alone);
2. the held-out scene (``experiments.beyond.HELDOUT_SCENE``: other colours, rig, lighting),
   50 % of ``--heldout`` frames for training;
3. the standard benchmark with 10 % training (348 frames);
4. the cost of a refinement per stereo frame on one core, beside two ``cv2.cvtColor`` calls;
5. a wrong calibration (the right camera turned by 0.5 deg, both focal lengths 1 % long) and
   a rig that moved 0.5 deg after calibration: errors, and how many estimates the residual
   check rejects;
6. physics-perturbed shapes (``PHYSICS_BENCHMARK``: gravity and a tip load), which the
   constant-curvature model cannot fit exactly.

Run: ``OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_refinement.py``
(``--quick``: a smoke run of 400 frames, 40 test frames; ``--skip heldout ten wrong physics`` to shorten).
Sizes of the full run: 3483 standard frames (1741 training, 348 for 10 %), 1200 held-out-scene frames,
1000 physics frames; 200 test frames of each refined, the base placed from 60 training frames.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from snakelab import features  # noqa: E402
from snakelab.camera import StereoRig  # noqa: E402
from snakelab.dataset import make_dataset  # noqa: E402
from snakelab.estimation import ConfigurationEstimator  # noqa: E402
from snakelab.experiments import PHYSICS_BENCHMARK, STANDARD_BENCHMARK  # noqa: E402
from snakelab.experiments.beyond import heldout_dataset, standard_split  # noqa: E402
from snakelab.metrics import error_summary  # noqa: E402
from snakelab.refinement import RefinementWarning, Refiner, held_out_estimates, learned_prior  # noqa: E402


def fmt(s: dict) -> str:
    axes = " ".join(f"{v:4.2f}" for v in s["per_segment"])
    seg = " ".join(f"{v:5.2f}" for v in s["per_segment_geodesic"])
    return (f"overall {s['overall']:4.2f} (seg {axes}) | geodesic seg {seg}, all {s['geodesic']:5.2f} | "
            f"tip {s['tip_error_pct_of_length']:5.2f} % | coverage {100 * s['coverage']:5.1f} %")


def edges_of(seg, ds, idx):
    out = []
    for i in idx:
        f = ds.frame(int(i))
        out.append((seg.segment_edges(f.left).points, seg.segment_edges(f.right).points))
    return out


def learned(H, E, G, train, which):
    """The estimator fitted on ``train``, run on frames ``idx``; and its prior (``learned_prior``)."""
    def fit_predict(tr, te):
        if which == "cascade":
            return ConfigurationEstimator().fit(H[tr], E[tr], geometry=G[tr]).predict(H[te], geometry=G[te])
        return ConfigurationEstimator.paper().fit(H[tr], E[tr]).predict(H[te])
    sample, cv = held_out_estimates(lambda tr, te: fit_predict(train[tr], train[te]), len(train))
    return (lambda idx: fit_predict(train, idx)), learned_prior(cv, E[train[sample]])


def refined(refiner, P, edges):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RefinementWarning)
        t = time.perf_counter()
        out, res = refiner.refine_many(P, edges)
        dt = (time.perf_counter() - t) / max(len(P), 1)
    return out, res, dt, len(caught)


def calibrated_refiner(rig, seg, ds, train, E, n_pose, **kw):
    pose_idx = train[np.linspace(0, len(train) - 1, n_pose).round().astype(int)]
    refiner = Refiner(StereoRig.from_opencv(**rig.to_opencv()), robot=ds.robot, **kw)
    t = time.perf_counter()
    refiner.fit(edges_of(seg, ds, pose_idx), E[pose_idx])
    pose = refiner.base_pose_
    err_R = np.rad2deg(np.arccos(np.clip((np.trace(pose.rotation.T @ rig.left.R) - 1) / 2, -1, 1)))
    print(f"    base pose from {len(pose_idx)} labelled frames ({time.perf_counter() - t:.1f} s): centroid fit "
          f"{pose.centroid_rms * 1e3:.2f} mm RMS, outline residual {pose.outline_residual:.2f} px; off the truth "
          f"{err_R:.3f} deg, {np.linalg.norm(pose.translation - rig.left.t) * 1e3:.2f} mm; poor-fit threshold "
          f"{refiner.max_residual_:.2f} px")
    return refiner


def compare(title, ds, train, test, args, methods=("cascade", "paper"), no_prior=True):
    print(f"\n== {title}: {len(train)} training frames, {len(test)} test frames ==")
    H = features.dataset_descriptors(ds, progress=False)
    G = features.dataset_geometry(ds, progress=False)
    E = ds.targets
    seg = features.fit_segmenter(ds)
    refiner = calibrated_refiner(ds.rig, seg, ds, train, E, args.pose_frames)
    edges = edges_of(seg, ds, test)
    out = {"refiner": refiner, "edges": edges, "seg": seg}
    for which in methods:
        predict, sigma = learned(H, E, G, train, which)
        P = predict(test)
        print(f"  {which + ' learned':<28}{fmt(error_summary(P, E[test], ds.robot))}")
        R, res, dt, n_warn = refined(refiner, P, edges)
        print(f"  {which + ' refined (0.01 prior)':<28}{fmt(error_summary(R, E[test], ds.robot))}  "
              f"[{dt * 1e3:.0f} ms/frame, residual median {np.nanmedian(res):.2f} px]")
        refiner.prior_sigma_ = sigma  # the prior of this estimator's own held-out errors
        R, res, dt, n_warn = refined(refiner, P, edges)
        refiner.prior_sigma_ = refiner.prior_sigma
        out.setdefault("sigma", {})[which] = sigma
        print(f"  {which + ' refined (learned prior)':<28}{fmt(error_summary(R, E[test], ds.robot))}  "
              f"[sigma {', '.join(f'{v:.4f}' for v in sigma)} rad; residual median {np.nanmedian(res):.2f} px]")
        if no_prior:
            alone = Refiner(refiner.rig, robot=ds.robot, prior_sigma=None,
                            base_pose=(refiner.base_pose_.rotation, refiner.base_pose_.translation))
            alone.fit(edges_of(seg, ds, train[:20]), E[train[:20]])
            R2, _, _, _ = refined(alone, P, edges)
            print(f"  {which + ' refined (outline only)':<28}{fmt(error_summary(R2, E[test], ds.robot))}")
        out[which] = P
    out["E"] = E[test]
    return out


def cost(ds, seg, refiner, P, edges, test) -> None:
    """Medians over frames, each frame's refinement timed beside two cvtColor calls of its own images."""
    ours, two = [], []
    for i in range(min(40, len(P))):
        f = ds.frame(int(test[i]))
        t = time.perf_counter()
        cv2.cvtColor(f.left, cv2.COLOR_BGR2LAB)
        cv2.cvtColor(f.right, cv2.COLOR_BGR2LAB)
        two.append(time.perf_counter() - t)
        ours.append(refined(refiner, P[i:i + 1], edges[i:i + 1])[2])
    dt, c = np.median(ours), np.median(two)
    print(f"\n== 4. cost on one core (median of {len(ours)} frames): refinement {dt * 1e3:.1f} ms per stereo frame; "
          f"two cv2.cvtColor(BGR2LAB) {c * 1e3:.2f} ms; ratio {dt / c:.1f} ==")


def wrong_calibration(ds, seg, train, E_all, refiner, P, edges, E, n_pose) -> None:
    print("\n== 5. a calibration that is off, and a rig that moved ==")
    c = ds.rig.to_opencv()
    turn = cv2.Rodrigues(np.array([0.0, np.deg2rad(0.5), 0.0]))[0]
    K1, K2 = c["K1"].copy(), c["K2"].copy()
    for K in (K1, K2):
        K[0, 0] *= 1.01
        K[1, 1] *= 1.01
    off = StereoRig.from_opencv(K1, c["D1"], K2, c["D2"], turn @ c["R"], turn @ c["T"], c["image_size"])
    pose_idx = train[np.linspace(0, len(train) - 1, n_pose).round().astype(int)]
    wrong = Refiner(off, robot=ds.robot, prior_sigma=refiner.prior_sigma_)  # the base placed through it
    wrong.fit(edges_of(seg, ds, pose_idx), E_all[pose_idx])
    moved = Refiner(refiner.rig, robot=ds.robot)
    for name in ("robot_", "base_pose_", "max_residual_", "train_residuals_", "prior_sigma_"):
        setattr(moved, name, getattr(refiner, name))
    moved.rig_ = refiner.rig_.moved(rotation=[0.0, 0.0, np.deg2rad(0.5)])
    print(f"    wrong calibration: base pose outline residual {wrong.base_pose_.outline_residual:.2f} px at fit "
          f"(as made: {refiner.base_pose_.outline_residual:.2f} px), threshold {wrong.max_residual_:.2f} px; labelled "
          f"frames refined from their labels / at them {wrong.label_fit_:.2f} (as made {refiner.label_fit_:.2f}; "
          f"below 0.85 flagged at fit: {'flagged' if wrong.label_fit_ < 0.85 else 'NOT flagged'})")
    print(f"  {'learned (no calibration needed)':<42}{fmt(error_summary(P, E, ds.robot))}")
    for name, r in (("calibration as made", refiner), ("wrong calibration (0.5 deg, 1 % focal)", wrong),
                    ("rig moved 0.5 deg after calibration", moved)):
        R, res, _, n_warn = refined(r, P, edges)
        rejected = np.mean(~np.all(np.isfinite(R), axis=-1)) * 100
        print(f"  {name:<42}{fmt(error_summary(R, E, ds.robot))} | residual median {np.nanmedian(res):.2f} px, "
              f"{rejected:.0f} % of segments rejected")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--test", type=int, default=200, help="test frames refined per data set")
    ap.add_argument("--pose-frames", type=int, default=60)
    ap.add_argument("--heldout", type=int, default=1200, help="frames of the held-out scene")
    ap.add_argument("--skip", nargs="*", default=(), help="sections to skip (heldout, ten, wrong, physics)")
    args = ap.parse_args()
    n_std = 400 if args.quick else STANDARD_BENCHMARK["n_frames"]
    if args.quick:
        args.test, args.heldout, args.pose_frames = 40, 300, 30
    rng = np.random.default_rng(0)
    ds = make_dataset(n_std, STANDARD_BENCHMARK["seed"], STANDARD_BENCHMARK["workspace"],
                      render_options=dict(STANDARD_BENCHMARK["render_options"]), progress=False)
    train, test = standard_split(len(ds))
    test_sub = np.sort(rng.choice(test, min(args.test, len(test)), replace=False))
    std = compare("1. standard benchmark, 50 % training", ds, train, test_sub, args)
    std["refiner"].prior_sigma_ = std["sigma"]["cascade"]  # the cascade's refinement from here on
    cost(ds, std["seg"], std["refiner"], std["cascade"], std["edges"], test_sub)
    if "wrong" not in args.skip:
        wrong_calibration(ds, std["seg"], train, ds.targets, std["refiner"], std["cascade"], std["edges"], std["E"],
                          args.pose_frames)
    if "ten" not in args.skip:
        ten = np.sort(rng.choice(train, int(round(0.1 * len(ds))), replace=False))
        compare("3. standard benchmark, 10 % training", ds, ten, test_sub, args, methods=("cascade",),
                no_prior=False)
    if "heldout" not in args.skip:
        hd = heldout_dataset(args.heldout, progress=False)
        h_train, h_test = standard_split(len(hd))
        compare("2. held-out scene, 50 % training", hd, h_train,
                np.sort(rng.choice(h_test, min(args.test, len(h_test)), replace=False)), args)
    if "physics" not in args.skip:
        n_phys = 300 if args.quick else PHYSICS_BENCHMARK["n_frames"]
        ph = make_dataset(n_phys, PHYSICS_BENCHMARK["seed"], STANDARD_BENCHMARK["workspace"],
                          render_options=dict(STANDARD_BENCHMARK["render_options"]), shapes="physics",
                          physics_options=dict(PHYSICS_BENCHMARK["physics_options"]), progress=False)
        p_train, p_test = standard_split(len(ph))
        compare("6. physics-perturbed shapes (gravity, 0.1 N tip load), 50 % training", ph, p_train,
                np.sort(rng.choice(p_test, min(args.test, len(p_test)), replace=False)), args,
                methods=("cascade",))


if __name__ == "__main__":
    main()
