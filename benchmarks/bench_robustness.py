"""A distractor of a marker's colour: silently wrong frames and per-frame cost, with and without the remedies.

The target, measured side by side in one run: with the remedies on (the default
``StereoPipeline`` segmentation: colour gate, the robot's own blob, opening and closing of
each mask; the novelty check; the stereo row check), one small object of a colour near a marker's, anywhere in the
background, leaves at most 2 % of the frames silently wrong by more than 10 deg on some
segment, at no more than 1.2 x the per-frame cost of the pipeline without the
remedies (the paper's whole-frame labelling, ``PAPER_SEGMENTATION``, no novelty or row check).

Every variant is trained on the same clean frames of the standard workspace with the same
explicit estimator (``ConfigurationEstimator.paper()``) and predicts the same test frames,
each rendered twice: clean and with one ``render.Clutter(n_objects=1, n_near_marker=1)``
object. A frame is *silently wrong* when some segment's estimate moved by more than 10 deg
(geodesic) from the same pipeline's estimate on the clean twin without being flagged (NaN);
*flagged* when a segment estimated on the clean twin is NaN. The cost is ``predict_many`` on
the distractor frames, the variants timed in alternating rounds (the best round of each: the
least disturbed by other jobs); the machine may be shared, so only the ratio measured here
means something.

    .venv/bin/python benchmarks/bench_robustness.py [--train 600] [--test 300] [--rounds 5]
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from snakelab.camera import StereoRig  # noqa: E402
from snakelab.dataset import sample_workspace  # noqa: E402
from snakelab.estimation import ConfigurationEstimator  # noqa: E402
from snakelab.experiments.robustness import frame_outcomes  # noqa: E402
from snakelab.pipeline import PAPER_SEGMENTATION, StereoPipeline  # noqa: E402
from snakelab.render import Clutter, render_shape, render_stereo  # noqa: E402
from snakelab.robot import Robot  # noqa: E402

TARGET_WRONG = 0.02
"""Largest fraction of silently wrong frames with the remedies."""

TARGET_COST = 1.2
"""Largest per-frame cost of the remedies, relative to the pipeline without them."""

VARIANTS = {
    "no remedies (paper labelling)": dict(segmenter_options=dict(PAPER_SEGMENTATION), max_novelty=None,
                                          stereo_check=False),
    "default (remedies)": {},
    "default, no novelty check": dict(max_novelty=None),
    "default, no stereo row check": dict(stereo_check=False),
    "default + white balance": dict(segmenter_options={"white_balance": True}),
}


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--train", type=int, default=600, help="clean training frames")
    p.add_argument("--test", type=int, default=300, help="test frames (each clean and with a distractor)")
    p.add_argument("--rounds", type=int, default=5, help="alternating timing rounds")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    cv2.setNumThreads(1)
    warnings.simplefilter("ignore")  # suspicious-input warnings are not the subject here

    robot, rig = Robot(), StereoRig.default()
    configs = sample_workspace(args.train + args.test, np.random.default_rng(args.seed))
    E = robot.euler_targets(configs)
    train = render_stereo(robot, rig, configs[:args.train], rng=args.seed)
    clean, shifted = [], []
    for i in range(args.train, args.train + args.test):
        shape = robot.shape(configs[i])
        clean.append(render_shape(robot, rig, shape, rng=np.random.default_rng([args.seed, i])))
        shifted.append(render_shape(robot, rig, shape, rng=np.random.default_rng([args.seed, i]),
                                    clutter=Clutter(n_objects=1, n_near_marker=1)))
    print(f"{args.train} clean training frames, {args.test} test frames each clean and with one "
          f"distractor near a marker colour; cv2 threads {cv2.getNumThreads()}, "
          f"OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}; the machine may be shared")

    pipes = {name: StereoPipeline(estimator=ConfigurationEstimator.paper(), **opts).fit(
        [f.left for f in train], [f.right for f in train], E[:args.train])
        for name, opts in VARIANTS.items()}
    L, R = [f.left for f in shifted], [f.right for f in shifted]
    times = {name: [] for name in pipes}
    for _ in range(args.rounds):
        for name, pipe in pipes.items():
            t0 = time.perf_counter()
            pipe.predict_many(L, R)
            times[name].append((time.perf_counter() - t0) / len(L))
    base = float(np.min(times["no remedies (paper labelling)"]))
    out = {}
    print(f"\n{'variant':30s} {'ms/frame':>9s} {'x no rem.':>9s} {'silently wrong':>15s} {'flagged':>8s}")
    for name, pipe in pipes.items():
        ref = pipe.predict_many([f.left for f in clean], [f.right for f in clean])
        est = pipe.predict_many(L, R)
        wrong, flagged = frame_outcomes(est, ref)
        cost = float(np.min(times[name]))
        out[name] = {"ms_per_frame": 1e3 * cost, "cost_ratio": cost / base,
                     "silently_wrong": float(wrong.mean()), "flagged": float(flagged.mean())}
        print(f"{name:30s} {1e3 * cost:9.2f} {cost / base:9.2f} {100 * wrong.mean():14.1f}% "
              f"{100 * flagged.mean():7.1f}%")
    d = out["default (remedies)"]
    ok = d["silently_wrong"] <= TARGET_WRONG and d["cost_ratio"] <= TARGET_COST
    print(f"\ntarget: silently wrong <= {100 * TARGET_WRONG:.0f} % at <= {TARGET_COST} x the cost "
          f"without the remedies: {'met' if ok else 'NOT met'} ({100 * d['silently_wrong']:.1f} %, "
          f"{d['cost_ratio']:.2f} x)")
    return out


if __name__ == "__main__":
    main()
