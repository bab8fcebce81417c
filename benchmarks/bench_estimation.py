"""Accuracy, fit time / peak memory and predict speed of the estimator on the standard benchmark.

Standard benchmark: 3483 frames of the standard workspace (every segment bent up to
45 deg), seed 0, textured "bench" background with sensor noise, radial descriptors
(120 bins per camera, K-means segmentation fitted on frame 0), a 50/50 random split by
frame (seed 0). Printed:

1. Accuracy (degrees): the default ``ConfigurationEstimator()`` (the cascade of issue 15,
   cross-validated on the training half, fed the segments' image geometry), the
   paper-faithful estimator (``ConfigurationEstimator.paper()``: pooled segments, PCA at
   85 % variance, thin-plate RBF, Euler targets), the same with PCA size and smoothing
   chosen by 3-fold cross-validation on the training half only, variants beyond the paper
   (rotation targets, one model per segment), the look-up-table predecessor and a
   predict-the-mean baseline: overall median error, per segment, per axis, geodesic,
   tip position error in % of the robot's length.
   1b. The paper-faithful error when the K-means segmenter is fitted on another frame
   (the paper fits it on one frame; which frame matters).
2. Fitting the pooled paper model on 90 % of the frames (about 9400 samples), and the
   default cascade (with its cross-validation) on the 1741-frame training half: wall
   and CPU time and peak resident memory, measured in a fresh child process.
3. Predict speed of one stereo frame (segmentation, descriptors, PCA, RBF, 3 segments),
   single-threaded, of the default pipeline and the paper's, side by side with two
   ``cv2.cvtColor(BGR2LAB)`` calls on the same images in the same run, and the ratios.

Run: ``OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_estimation.py``
(``--quick`` for a 600-frame smoke run; ``--skip-tuning``, ``--skip-lut``, ``--only-speed``
to shorten). Section 3 also times the pipeline with ``roi="auto"`` (only the image region
the robot covered in training frames is segmented).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import resource
import sys
import time

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from sklearn.model_selection import GridSearchCV, KFold  # noqa: E402

from snakelab import features, timing  # noqa: E402
from snakelab.dataset import make_dataset  # noqa: E402
from snakelab.estimation import ConfigurationEstimator, pool_segments, unpool_segments  # noqa: E402
from snakelab.experiments import STANDARD_BENCHMARK  # noqa: E402
from snakelab.lookup_table import LookupTableEstimator  # noqa: E402
from snakelab.metrics import error_summary, median_rotational_error_deg  # noqa: E402
from snakelab.pipeline import StereoPipeline  # noqa: E402

BENCHMARK = STANDARD_BENCHMARK
"""The standard benchmark's data set (``make_dataset`` arguments), shared with ``make reproduce``."""

TUNING_GRID = {"n_components": [0.8, 0.85, 0.9, 0.95, 0.97], "smoothing": [0.0, 1.0, 10.0]}
"""Paper-faithful settings searched by cross-validation on the training half."""


def load(n_frames: int):
    ds = make_dataset(n_frames, BENCHMARK["seed"], BENCHMARK["workspace"],
                      render_options=dict(BENCHMARK["render_options"]), progress=True)
    H = features.dataset_descriptors(ds, progress=True)
    return ds, H, ds.targets, features.dataset_geometry(ds, progress=True)


def fmt(summary: dict) -> str:
    seg = " ".join(f"{v:5.2f}" for v in summary["per_segment"])
    ax = " ".join(f"{v:5.2f}" for v in summary["per_axis"])
    tip = (f" | tip {summary['tip_error_pct_of_length']:5.2f} % of length"
           if "tip_error_pct_of_length" in summary else "")
    return (f"{summary['overall']:7.3f} | seg {seg} | a/b/g {ax} | geodesic "
            f"{summary['geodesic']:6.2f}{tip}")


def accuracy(H, E, G, robot, train, test, tune: bool, lut: bool) -> None:
    print(f"\n== 1. accuracy: {len(train)} training / {len(test)} test frames, "
          f"{np.sum(~np.isfinite(H).all(-1))} invisible segment samples in all ==")
    print(f"{'method':<44}{'overall':>8} | per segment (1 2 3) | per axis | geodesic [deg] | tip")
    t = time.perf_counter()
    default = ConfigurationEstimator().fit(H[train], E[train], geometry=G[train])
    dt = time.perf_counter() - t
    print(f"{'default: cascade, cross-validated':<44}"
          f"{fmt(error_summary(default.predict(H[test], geometry=G[test]), E[test], robot))}  ({dt:.1f} s)")
    print(f"    chosen per model: {default.best_params_}")
    rows = []
    paper = ConfigurationEstimator.paper()
    t = time.perf_counter()
    paper.fit(H[train], E[train])
    rows.append((f"paper-faithful (85 % var -> {paper.n_components_} dims)", paper,
                 time.perf_counter() - t))
    if tune:
        t = time.perf_counter()
        grid = GridSearchCV(ConfigurationEstimator.paper(), TUNING_GRID,
                            cv=KFold(3, shuffle=True, random_state=0)).fit(H[train], E[train])
        best = grid.best_estimator_
        p = grid.best_params_
        rows.append((f"paper-faithful, CV-tuned (var {p['n_components']}, "
                     f"smooth {p['smoothing']:g} -> {best.n_components_} dims)", best,
                     time.perf_counter() - t))
        base = {"n_components": p["n_components"], "smoothing": p["smoothing"]}
    else:
        base = {"n_components": 0.95}
    for name, extra in (("rotation targets", {"target": "rotation"}),
                        ("sin/cos targets", {"target": "sincos"}),
                        ("one model per segment", {"per_segment": True}),
                        ("per segment + rotation targets", {"per_segment": True,
                                                            "target": "rotation"})):
        est = ConfigurationEstimator.paper(**base, **extra)
        t = time.perf_counter()
        est.fit(H[train], E[train])
        rows.append((f"{name} (var {base['n_components']})", est, time.perf_counter() - t))
    for name, est, dt in rows:
        print(f"{name:<44}{fmt(error_summary(est.predict(H[test]), E[test], robot))}  ({dt:.1f} s)")
    if lut:
        Hp, Ep, _ = pool_segments(H[train], E[train])
        t = time.perf_counter()
        table = LookupTableEstimator(grid_step=np.radians(3.0)).fit(Hp, Ep)
        dt = time.perf_counter() - t
        Pt = unpool_segments(table.predict(pool_segments(H[test])[0]), H.shape[1])
        print(f"{'look-up table [20] (3 deg grid over e)':<44}"
              f"{fmt(error_summary(Pt, E[test]))}  ({dt:.1f} s)")
        print(f"    table: {table.table_configs_.shape[0]} entries of "
              f"{table.n_components_} eigen-features, {table.table_bytes_ / 2**20:.1f} MiB "
              f"(full 3-D grid: {table.full_table_entries_} entries)")
    mean = np.nanmean(E[train].reshape(-1, 3), axis=0)
    print(f"{'predict the training mean':<44}"
          f"{fmt(error_summary(np.broadcast_to(mean, E[test].shape), E[test]))}")


def fit_frame_sensitivity(ds, E, train, test, fit_frames) -> None:
    """The paper-faithful error when the K-means segmenter is fitted on other frames."""
    print("\n== 1b. sensitivity to the frame the segmenter is fitted on (paper-faithful, "
          "same split) ==")
    errors = []
    for k in fit_frames:
        Hk = features.dataset_descriptors(ds, fit_frame=int(k), progress=True)
        s = error_summary(ConfigurationEstimator.paper().fit(Hk[train], E[train]).predict(Hk[test]),
                          E[test])
        errors.append(s["overall"])
        print(f"segmenter fitted on frame {k:4d}: {fmt(s)}")
    print(f"overall median error over these fit frames: mean {np.mean(errors):.3f}, "
          f"min {np.min(errors):.3f}, max {np.max(errors):.3f} deg")


def _fit_child(path: str, params: dict, queue) -> None:
    """Child process: load the training arrays, fit, report time and peak RSS."""
    data = np.load(path)
    H, E = data["H"], data["E"]
    G = data["G"] if "G" in data.files else None
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t, c = time.perf_counter(), time.process_time()
    if G is None:
        est = ConfigurationEstimator.paper(**params).fit(H, E)
    else:
        est = ConfigurationEstimator(**params).fit(H, E, geometry=G)
    dt, cpu = time.perf_counter() - t, time.process_time() - c
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    queue.put({"time": dt, "cpu": cpu, "peak_mib": peak, "base_mib": base, "n": est.n_train_,
               "dims": np.asarray(est.n_components_).tolist()})


def _run_fit_child(path: str, params: dict) -> dict:
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=_fit_child, args=(path, params, queue))
    proc.start()
    res = queue.get()
    proc.join()
    return res


def default_fit_cost(H, E, G, train, tmpdir: str) -> None:
    """The default cascade, cross-validation included, on the 50/50 training half."""
    path = os.path.join(tmpdir, f"bench-estimation-default-{os.getpid()}.npz")
    np.savez(path, H=H[train], E=E[train], G=G[train])
    try:
        res = _run_fit_child(path, {})
    finally:
        os.unlink(path)
    print(f"\n== 2b. fit the default cascade (2-fold CV of PCA level and weights included) on the "
          f"{len(train)}-frame training half, fresh child process ==")
    print(f"eigen-features per model {res['dims']}: fit {res['time']:6.2f} s wall, {res['cpu']:6.2f} s CPU "
          f"(target <= 10 s), peak RSS {res['peak_mib']:6.0f} MiB ({res['base_mib']:.0f} MiB before fitting); "
          f"load average {os.getloadavg()[0]:.1f} (shared machine)")


def fit_cost(H, E, order, tmpdir: str, settings=({}, {"n_components": 0.95})) -> None:
    n90 = int(round(0.9 * len(order)))
    idx = order[:n90]
    Hp, Ep, _ = pool_segments(H[idx], E[idx])
    path = os.path.join(tmpdir, f"bench-estimation-fit-{os.getpid()}.npz")
    np.savez(path, H=Hp, E=Ep)
    print(f"\n== 2. fit the pooled model on 90 % of the frames ({n90} frames, "
          f"{int(np.isfinite(Hp).all(1).sum())} pooled samples), fresh child process each ==")
    try:
        for params in settings:
            res = _run_fit_child(path, params)
            name = ", ".join(f"{k}={v}" for k, v in params.items()) or "paper-faithful defaults"
            print(f"{name:<28} ({res['dims']:3d} eigen-features): fit {res['time']:6.2f} s "
                  f"(target < 30 s), peak RSS {res['peak_mib']:6.0f} MiB (target < 3072 MiB; "
                  f"{res['base_mib']:.0f} MiB before fitting)")
    finally:
        os.unlink(path)


def speed(ds, H, E, G, train, test, n_frames: int, repeats: int, n_roi_frames: int) -> None:
    cv2.setNumThreads(1)
    seg = features.fit_segmenter(ds)
    est = ConfigurationEstimator().fit(H[train], E[train], geometry=G[train])
    paper = ConfigurationEstimator.paper().fit(H[train], E[train])
    full = StereoPipeline.from_fitted(seg, est)
    full_paper = StereoPipeline.from_fitted(seg, paper)
    # the region the robot covered in (part of) the training images, found by the pipeline
    roi_train = [ds.frame(int(i)) for i in train[:n_roi_frames]]
    probe = StereoPipeline(roi="auto", estimator=ConfigurationEstimator.paper(n_components=3))
    probe.fit([f.left for f in roi_train], [f.right for f in roi_train], E[train[:n_roi_frames]])
    del roi_train
    # the same segmenter and estimator, labelling only that region of each frame
    roi = StereoPipeline.from_fitted(full.segmenter_, est, roi=probe.roi_)
    frames = [ds.frame(int(i)) for i in test[:n_frames]]
    lefts = [f.left for f in frames]
    rights = [f.right for f in frames]
    del frames
    # the same images through the pipeline as through dataset_descriptors
    np.testing.assert_allclose(full.descriptors(lefts[0], rights[0]), H[test[0]], equal_nan=True)

    def cvt(left, right):
        cv2.cvtColor(left, cv2.COLOR_BGR2LAB)
        cv2.cvtColor(right, cv2.COLOR_BGR2LAB)

    fns = (full.predict, cvt, full.descriptors, roi.predict, full_paper.predict)
    pairs = list(zip(lefts, rights, strict=True))  # timed by the chapters' function (chapter 06 quotes it)
    runs = np.array([[timing.per_item_time(lambda p, fn=fn: fn(*p), pairs) for fn in fns] for _ in range(repeats)])
    full_t, cvt_t, desc_t, roi_t, paper_t = np.median(runs, axis=0)
    ratios = runs[:, 0] / runs[:, 1]
    Hq = np.stack([full.descriptors(a, b) for a, b in zip(lefts, rights, strict=True)])
    Gq = G[test[:n_frames]]
    t = time.perf_counter()
    for h, g in zip(Hq, Gq, strict=True):
        est.predict(h[None], geometry=g[None])
    est_t = (time.perf_counter() - t) / len(Hq)
    t = time.perf_counter()
    est.predict(H[test], geometry=G[test])
    batch_t = (time.perf_counter() - t) / (H[test].shape[0] * H.shape[1])
    P_full = np.stack([full.predict(a, b) for a, b in zip(lefts, rights, strict=True)])
    P_roi = np.stack([roi.predict(a, b) for a, b in zip(lefts, rights, strict=True)])
    truth = E[test[:n_frames]]
    W, Ht = ds.rig.image_size
    x0, y0, x1, y1 = roi.roi_
    print(f"\n== 3. predict speed, single-threaded, {len(lefts)} test stereo frames {W}x{Ht}, "
          f"median of {repeats} runs (shared machine, load average {os.getloadavg()[0]:.1f}) ==")
    print(f"default pipeline.predict (cascade), whole image: {1e3 * full_t:6.2f} ms/frame = "
          f"{1 / full_t:5.0f} frames/s")
    print(f"  of which segmentation + descriptors {1e3 * desc_t:6.2f} ms, geometry + PCA + RBF cascade "
          f"{1e3 * est_t:5.2f} ms")
    print(f"paper pipeline.predict, whole image:             {1e3 * paper_t:6.2f} ms/frame")
    print(f"two cv2.cvtColor(BGR2LAB) on the same images:    {1e3 * cvt_t:6.2f} ms/frame")
    print(f"ratio default pipeline / two cvtColor: {full_t / cvt_t:5.2f} (target <= 1.5; per run "
          f"{', '.join(f'{r:.2f}' for r in ratios)}); paper pipeline / two cvtColor {paper_t / cvt_t:5.2f}")
    print(f"default pipeline.predict, roi='auto' {x1 - x0}x{y1 - y0} px from {n_roi_frames} training "
          f"frames: {1e3 * roi_t:6.2f} ms/frame = {1 / roi_t:5.0f} frames/s, ratio "
          f"{roi_t / cvt_t:.2f}")
    lost = int(np.sum(np.isnan(P_roi).any(-1) & ~np.isnan(P_full).any(-1)))
    print(f"  on these frames: median error whole image "
          f"{median_rotational_error_deg(P_full, truth):.3f} deg, roi "
          f"{median_rotational_error_deg(P_roi, truth):.3f} deg (same segmenter and estimator), "
          f"largest difference {np.degrees(np.nanmax(np.abs(P_roi - P_full))):.2g} deg; "
          f"segments lost by the roi: {lost}")
    print(f"default estimator alone, one batch of {H[test].shape[0]} frames: {1e6 * batch_t:6.1f} us/sample")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="600 frames instead of 3483")
    ap.add_argument("--skip-tuning", action="store_true", help="no cross-validated tuning")
    ap.add_argument("--skip-lut", action="store_true", help="no look-up-table baseline")
    ap.add_argument("--only-speed", action="store_true", help="section 3 only")
    ap.add_argument("--fit-frames", type=int, nargs="*", default=[1, 2, 3],
                    help="further segmenter fit frames for section 1b (frame 0 is section 1)")
    ap.add_argument("--speed-frames", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--roi-frames", type=int, default=300,
                    help="training frames from which roi='auto' finds the robot's region")
    ap.add_argument("--tmpdir", default=os.environ.get("TMPDIR", "/tmp"))
    args = ap.parse_args(argv)
    n_frames = 600 if args.quick else BENCHMARK["n_frames"]
    t0 = time.perf_counter()
    ds, H, E, G = load(n_frames)
    print(f"standard benchmark: {n_frames} frames, seed {BENCHMARK['seed']}, "
          f"{BENCHMARK['workspace']} workspace, render {dict(BENCHMARK['render_options'])}, "
          f"descriptors {H.shape[1:]} (loaded in {time.perf_counter() - t0:.1f} s)")
    order = np.random.default_rng(0).permutation(n_frames)
    train, test = np.sort(order[: n_frames // 2]), np.sort(order[n_frames // 2:])
    if not args.only_speed:
        accuracy(H, E, G, ds.robot, train, test, tune=not args.skip_tuning, lut=not args.skip_lut)
        if args.fit_frames:
            fit_frame_sensitivity(ds, E, train, test, [0, *args.fit_frames])
        fit_cost(H, E, order, args.tmpdir)
        default_fit_cost(H, E, G, train, args.tmpdir)
    speed(ds, H, E, G, train, test, args.speed_frames, args.repeats, args.roi_frames)
    print(f"\ntotal {time.perf_counter() - t0:.0f} s; cpu count {os.cpu_count()}, "
          f"load average {os.getloadavg()[0]:.2f}; python {sys.version.split()[0]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
