"""Where one stereo frame's time goes: the default pipeline's stages and the tracker, beside cv2.cvtColor.

The default ``StereoPipeline()`` is fitted on the first ``--train`` frames of the standard
benchmark (600-frame prefix); then, frame by frame over ``--frames`` further frames and
in one loop, so that every figure meets the same load of a shared machine, it times:

* ``segment``: the fitted segmenter's ``segment_edges`` on both images (inside the
  pipeline's region);
* ``describe``: ``descriptors.describe_stereo`` (segmentation, visibility, descriptor)
  less the segmentation timed just before;
* ``checks``: the input checks (``InputModel.check`` and ``InputModel.trusted``);
* ``estimator``: the estimator's ``predict`` of the trusted descriptors;
* ``filter``: one ``TrackerRun.step`` of the pipeline's own tracker (``tracker_``);
* ``predict``: the whole ``StereoPipeline.predict``;
* the reference: two ``cv2.cvtColor(BGR2LAB)`` calls, on the same two images.

Printed: the median time per frame of each, its ratio to the reference, and each stage's
share of the per-frame cost (segment + describe + checks + estimator); the filter's share
of it against the 10 % target. One thread (``OMP_NUM_THREADS=1``, ``cv2.setNumThreads(1)``).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_predict_stages.py [--train 300] [--frames 60]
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

from snakelab import experiments  # noqa: E402
from snakelab.descriptors import describe_stereo  # noqa: E402
from snakelab.pipeline import StereoPipeline  # noqa: E402

STAGES = ("segment", "describe", "checks", "estimator", "filter", "predict", "2x cvtColor")


def _timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0


def _segment(seg, left, right, region):
    return seg.segment_edges(left, region), seg.segment_edges(right, region)


def _checks(model, desc, roi):
    model.check([desc], roi)
    return model.trusted([desc], roi)


def _lab(left, right):
    return cv2.cvtColor(left, cv2.COLOR_BGR2LAB), cv2.cvtColor(right, cv2.COLOR_BGR2LAB)


def stage_times(pipe: StereoPipeline, lefts, rights) -> dict:
    """Seconds per frame of every stage (``STAGES``), frame by frame in one loop (medians)."""
    from snakelab.geometry import stereo_geometry

    seg, model, est = pipe.segmenter_, pipe.input_model_, pipe.estimator_
    whole = tuple(pipe.roi_) == (0, 0) + tuple(seg.image_size_)
    region = None if whole else pipe.roi_
    run = pipe.tracker_.start()
    times = {k: [] for k in STAGES}
    for left, right in zip(lefts, rights, strict=True):
        _, t_seg = _timed(_segment, seg, left, right, region)
        desc, t_desc = _timed(describe_stereo, left, right, seg, descriptor=pipe.descriptor, region=region,
                              min_area=model.min_area, **pipe.descriptor_options_)
        H, t_chk = _timed(_checks, model, desc, pipe.roi_)
        geometry = {"geometry": stereo_geometry(desc)[None]} if getattr(est, "junction_used_", False) else {}
        E, t_est = _timed(est.predict, H, **geometry)
        _, t_filt = _timed(run.step, E[0])
        _, t_pred = _timed(pipe.predict, left, right)
        _, t_ref = _timed(_lab, left, right)
        for k, v in zip(STAGES, (t_seg, t_desc - t_seg, t_chk, t_est, t_filt, t_pred, t_ref), strict=True):
            times[k].append(v)
    return {k: float(np.median(v)) for k, v in times.items()}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train", type=int, default=300)
    parser.add_argument("--frames", type=int, default=60)
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    ds = experiments.benchmark_dataset(600, progress=False)
    frames = list(ds.frames(range(args.train + args.frames)))
    lefts, rights = [f.left for f in frames], [f.right for f in frames]
    warnings.simplefilter("ignore")
    pipe = StereoPipeline().fit(lefts[:args.train], rights[:args.train], ds.targets[:args.train])
    t = stage_times(pipe, lefts[args.train:], rights[args.train:])
    ref = t["2x cvtColor"]
    per_frame = sum(t[k] for k in ("segment", "describe", "checks", "estimator"))
    print(f"default StereoPipeline() fitted on {args.train} benchmark frames; median over {args.frames} frames, "
          "one thread, one loop")
    print(f"{'stage':>12s} {'ms/frame':>9s} {'x 2 cvtColor':>13s} {'share of per-frame':>19s}")
    for k in STAGES:
        share = f"{100 * t[k] / per_frame:18.1f}%" if k not in ("predict", "2x cvtColor") else ""
        print(f"{k:>12s} {1e3 * t[k]:9.3f} {t[k] / ref:13.2f} {share}")
    print(f"sum of the stages {1e3 * per_frame:.3f} ms/frame ({per_frame / ref:.2f}x); predict "
          f"{t['predict'] / ref:.2f}x (target <= 1.5x: {'met' if t['predict'] <= 1.5 * ref else 'NOT met'})")
    print(f"filter {100 * t['filter'] / per_frame:.1f} % of the per-frame cost (target <= 10 %: "
          f"{'met' if t['filter'] <= 0.1 * per_frame else 'NOT met'})")


if __name__ == "__main__":
    main()
