"""Where one stereo frame's time goes: the default pipeline's stages, predict_many and track, beside cv2.cvtColor.

The default ``StereoPipeline()`` is fitted on the first ``--train`` frames of the standard
benchmark (600-frame prefix); the timed frames are a rendered motion of ``--frames`` frames
(``trajectories.random_trajectory``, seed 3), so that ``track`` follows a robot that moves.
Frame by frame, in one loop (every figure meets the same load of a shared machine), it times:

* ``segment``: the fitted segmenter's ``segment_edges`` on both images (inside the
  pipeline's region);
* ``describe``: ``descriptors.describe_stereo`` (segmentation, visibility, descriptor)
  less the segmentation timed just before;
* ``checks``: the input checks: segment 1's base registered once (``InputModel.base_shifts``,
  also printed alone as ``(base)``), ``InputModel.check`` with it and ``InputModel.trusted``;
* ``estimator``: the geometry (the registered base placed in it) and the estimator's ``predict``;
* ``filter``: one ``TrackerRun.step`` of the pipeline's own tracker (``tracker_``);
* ``predict``: the whole ``StereoPipeline.predict``;
* the reference: two ``cv2.cvtColor(BGR2LAB)`` calls, on the same two images.

Then, chunk by chunk (``--chunk`` frames) in one loop again, the time per frame of
``predict_many``, of ``track`` (each frame labelled in the box around the robot of the frame
before), of the same tracking without that box (``tracker_.run(predict_many(...))``) and of the
reference on the chunk's frames; each is the median over chunks of its ratio to the reference.

Printed: the median time per frame of each, its ratio to the reference, each stage's share of
the per-frame cost (segment + describe + checks + estimator), the checks' share of ``predict``
(target <= 20 %), also without the base registration (the estimator's geometry needs it when
every check is off), the filter's share (target <= 10 %), and the frames ``track`` labelled in
the whole region. One thread (``OMP_NUM_THREADS=1``, ``cv2.setNumThreads(1)``).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_predict_stages.py [--train 300] [--frames 60] [--chunk 20]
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

from snakelab import experiments, trajectories  # noqa: E402
from snakelab import pipeline as P  # noqa: E402
from snakelab.descriptors import describe_stereo  # noqa: E402

STAGES = ("segment", "describe", "checks", "(base)", "estimator", "filter", "predict", "2x cvtColor")
BATCH = ("predict_many", "track", "track, no box")


def _timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0


def _segment(seg, left, right, region):
    return seg.segment_edges(left, region), seg.segment_edges(right, region)


def _checks(model, descs, roi):
    t0 = time.perf_counter()
    shifts = model.base_shifts(descs)
    t_base = time.perf_counter() - t0
    model.check(descs, roi, 0, shifts)
    return (model.trusted(descs, roi), shifts), t_base


def _estimate(est, model, descs, H, shifts):
    return est.predict(H, **P._geometry_kwargs(est, "predict", descs, H, model, shifts))


def _lab(lefts, rights):
    for left, right in zip(lefts, rights, strict=True):
        cv2.cvtColor(left, cv2.COLOR_BGR2LAB), cv2.cvtColor(right, cv2.COLOR_BGR2LAB)


def stage_times(pipe, lefts, rights) -> dict:
    """Seconds per frame of every stage (``STAGES``), frame by frame in one loop (medians)."""
    seg, model, est = pipe.segmenter_, pipe.input_model_, pipe.estimator_
    region = P._stage(pipe).roi
    run = pipe.tracker_.start()
    times = {k: [] for k in STAGES}
    for left, right in zip(lefts, rights, strict=True):
        _, t_seg = _timed(_segment, seg, left, right, region)
        desc, t_desc = _timed(describe_stereo, left, right, seg, descriptor=pipe.descriptor, region=region,
                              min_area=model.min_area, **pipe.descriptor_options_)
        ((H, shifts), t_base), t_chk = _timed(_checks, model, [desc], pipe.roi_)
        E, t_est = _timed(_estimate, est, model, [desc], H, shifts)
        _, t_filt = _timed(run.step, E[0])
        _, t_pred = _timed(pipe.predict, left, right)
        _, t_ref = _timed(_lab, [left], [right])
        for k, v in zip(STAGES, (t_seg, t_desc - t_seg, t_chk, t_base, t_est, t_filt, t_pred, t_ref), strict=True):
            times[k].append(v)
    return {k: float(np.median(v)) for k, v in times.items()}


def batch_ratios(pipe, lefts, rights, chunk: int) -> dict:
    """Per frame, the median over chunks of ``BATCH``'s time over the reference's on the same chunk."""
    ratios, per_frame = {k: [] for k in BATCH}, {k: [] for k in BATCH + ("2x cvtColor",)}
    for i in range(0, len(lefts) - chunk + 1, chunk):
        L, R = lefts[i:i + chunk], rights[i:i + chunk]
        _, t_ref = _timed(_lab, L, R)
        for k, fn in zip(BATCH, (pipe.predict_many, pipe.track,
                                 lambda a, b: pipe.tracker_.run(pipe.predict_many(a, b))), strict=True):
            _, t = _timed(fn, L, R)
            ratios[k].append(t / t_ref)
            per_frame[k].append(t / chunk)
        per_frame["2x cvtColor"].append(t_ref / chunk)
    return {k: float(np.median(v)) for k, v in ratios.items()}, {k: float(np.median(v)) for k, v in per_frame.items()}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train", type=int, default=300)
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--chunk", type=int, default=20)
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    ds = experiments.benchmark_dataset(600, progress=False)
    frames = list(ds.frames(range(args.train)))
    warnings.simplefilter("ignore")
    pipe = P.StereoPipeline().fit([f.left for f in frames], [f.right for f in frames], ds.targets[:args.train])
    seq = trajectories.render_sequence(trajectories.random_trajectory(args.frames, 3), ds.robot, seed=0)
    lefts, rights = [f.left for f in seq], [f.right for f in seq]
    t = stage_times(pipe, lefts, rights)
    ratio, per_frame = batch_ratios(pipe, lefts, rights, args.chunk)
    ref = t["2x cvtColor"]
    per = sum(t[k] for k in ("segment", "describe", "checks", "estimator"))
    print(f"default StereoPipeline() fitted on {args.train} benchmark frames; a rendered motion of {args.frames} "
          "frames, one thread, one loop")
    print(f"{'stage':>14s} {'ms/frame':>9s} {'x 2 cvtColor':>13s} {'share of per-frame':>19s}")
    for k in STAGES:
        share = f"{100 * t[k] / per:18.1f}%" if k not in ("predict", "2x cvtColor") else ""
        print(f"{k:>14s} {1e3 * t[k]:9.3f} {t[k] / ref:13.2f} {share}")
    print(f"chunks of {args.chunk} frames (ratio: median over chunks of time / 2x cvtColor on the chunk):")
    for k in BATCH + ("2x cvtColor",):
        print(f"{k:>14s} {1e3 * per_frame[k]:9.3f} {ratio.get(k, 1.0):13.2f}")
    whole = P._stage(pipe).follow(lefts, rights, False)[1]
    verdict = {True: "met", False: "NOT met"}
    print(f"predict {t['predict'] / ref:.2f}x (target <= 1.5x: {verdict[t['predict'] <= 1.5 * ref]}); "
          f"predict_many {ratio['predict_many']:.2f}x per frame (target <= 1.2x: "
          f"{verdict[ratio['predict_many'] <= 1.2]}); "
          f"track {ratio['track']:.2f}x (target <= 0.8x: {verdict[ratio['track'] <= 0.8]}), "
          f"{ratio['track, no box']:.2f}x without the box")
    print(f"checks {100 * t['checks'] / t['predict']:.1f} % of predict (target <= 20 %: "
          f"{verdict[t['checks'] <= 0.2 * t['predict']]}); filter {100 * t['filter'] / per:.1f} % of the per-frame "
          f"cost (target <= 10 %: {verdict[t['filter'] <= 0.1 * per]})")
    print(f"checks without the base registration (which the estimator's geometry needs with every check off): "
          f"{100 * (t['checks'] - t['(base)']) / t['predict']:.1f} % of predict")
    print(f"track labelled {int(whole.sum())} of {len(whole)} frames in the whole region (the first, and where the "
          "box did not hold the robot)")


if __name__ == "__main__":
    main()
