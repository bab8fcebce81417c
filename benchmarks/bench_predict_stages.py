"""Where one stereo frame's time goes: the default pipeline's stages, predict_many and track, beside cv2.cvtColor.

The default ``StereoPipeline()`` is fitted on the first ``--train`` frames of the standard
benchmark (600-frame prefix); the timed frames are a rendered motion of ``--frames`` frames
(``trajectories.random_trajectory``, seed 3), so that ``track`` follows a robot that moves.
The measurement is ``snakelab.stage_costs.stage_costs`` (chapter 09 calls the same function on
a smaller run; its module docstring says what each stage holds): frame by frame in one loop,
every stage beside two ``cv2.cvtColor(BGR2LAB)`` calls on the same images, then chunk by chunk
(``--chunk`` frames) ``predict_many``, ``track`` with its region of interest (the box around the
robot of the frame before) and without it, each the median over chunks of its ratio to the
reference on the chunk.

Printed: the median time per frame of each, its ratio to the reference, each stage's share of
the per-frame cost (segment + describe + checks + estimator), the targets (``predict`` <= 1.5x,
``predict_many`` <= 1.2x, ``track`` <= 0.8x, checks <= 20 % of ``predict``, filter <= 10 % of the
per-frame cost) and whether each is met, the checks' share of ``predict`` without the base
registration (the estimator's geometry needs it when every check is off), and the frames
``track`` labelled in the whole region. One thread (``OMP_NUM_THREADS=1``, ``cv2.setNumThreads(1)``).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_predict_stages.py [--train 300] [--frames 60] [--chunk 20]
"""

from __future__ import annotations

import argparse
import os
import warnings

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import cv2  # noqa: E402

from snakelab import experiments, trajectories  # noqa: E402
from snakelab.pipeline import StereoPipeline  # noqa: E402
from snakelab.stage_costs import stage_costs  # noqa: E402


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
    pipe = StereoPipeline().fit([f.left for f in frames], [f.right for f in frames], ds.targets[:args.train])
    seq = trajectories.render_sequence(trajectories.random_trajectory(args.frames, 3), ds.robot, seed=0)
    costs = stage_costs(pipe, [f.left for f in seq], [f.right for f in seq], args.chunk)
    print(f"default StereoPipeline() fitted on {args.train} benchmark frames; a rendered motion of {args.frames} "
          f"frames, one thread, one loop; batch calls in chunks of {args.chunk} frames")
    print(f"{'':>32s} {'ms/frame':>9s} {'x 2 cvtColor':>13s} {'share':>8s}  target")
    for row in costs["rows"]:
        share = "" if row["share"] is None else f"{100 * row['share']:7.1f}%"
        met = {True: "met", False: "NOT met", None: ""}[row["met"]]
        print(f"{row['label']:>32s} {row['ms']:9.3f} {row['ratio']:13.2f} {share:>8s}  {row['target']} {met}")
    print(f"checks {100 * costs['checks_share']:.1f} % of predict, "
          f"{100 * costs['checks_share_without_base']:.1f} % without the base registration (which the "
          f"estimator's geometry needs with every check off); filter {100 * costs['filter_share']:.1f} % of the "
          f"per-frame cost ({costs['per_frame_ms']:.2f} ms)")
    print(f"track labelled {costs['whole_frames']} of {costs['n_frames']} frames in the whole region (the first, "
          "and where the box did not hold the robot)")


if __name__ == "__main__":
    main()
