"""Per-frame cost of the segmentation against one cv2.cvtColor(BGR2LAB) of the same image.

Rendered 640x480 frames of the standard workspace (textured bench, sensor noise on), left
and right images; a ``ColorSegmenter`` fitted on the first left image. For every image,
single-threaded, these are timed side by side in alternating rounds (best of a few timeit
runs per round, median over rounds, mean over images):

- ``cvtColor``: ``cv2.cvtColor(image, cv2.COLOR_BGR2LAB)``, the reference;
- ``predict``: the label image (cvtColor + one (a, b) -> label table gather);
- ``masks``: the ``(n_seg, H, W)`` boolean masks;
- ``edge_points``: the Sobel edge points of every segment (what the descriptors use);
- ``masks_and_edges``: both from one labelling.

Budget: ``edge_points`` at most ~2-2.5 x one cvtColor per image, so that the stereo pair to
descriptors path (benchmarks/bench_descriptors.py) stays within 4 x two cvtColor calls.

    .venv/bin/python benchmarks/bench_segmentation.py [--frames 4] [--rounds 5] [--number 20]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from snakelab.camera import StereoRig  # noqa: E402
from snakelab.dataset import sample_workspace  # noqa: E402
from snakelab.render import render_stereo  # noqa: E402
from snakelab.robot import Robot  # noqa: E402
from snakelab.segmentation import ColorSegmenter  # noqa: E402
from snakelab.timing import side_by_side  # noqa: E402

BUDGET = 2.5
"""Largest acceptable ratio edge_points / cvtColor per image."""


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=4, help="rendered stereo frames (2 images each)")
    p.add_argument("--rounds", type=int, default=5, help="alternating measurement rounds")
    p.add_argument("--number", type=int, default=20, help="calls per timeit run")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)

    cv2.setNumThreads(1)
    robot, rig = Robot(), StereoRig.default()
    configs = sample_workspace(args.frames, np.random.default_rng(args.seed))
    frames = render_stereo(robot, rig, configs, rng=args.seed, background="bench",
                           noise_sigma=4.0)
    images = [img for f in frames for img in (f.left, f.right)]
    seg = ColorSegmenter(segment_colors=robot.colors).fit(images[0])
    W, H = rig.image_size
    print(f"{len(images)} rendered {W}x{H} images (standard workspace, bench background, "
          f"noise 4), cv2 threads {cv2.getNumThreads()}, "
          f"OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}")

    ops = {
        "cvtColor": lambda im: cv2.cvtColor(im, cv2.COLOR_BGR2LAB),
        "predict": seg.predict,
        "masks": seg.masks,
        "edge_points": seg.edge_points,
        "masks_and_edges": seg.masks_and_edges,
    }
    # side by side: every op on the same image in turn, in alternating rounds
    per_image = side_by_side(ops, images, rounds=args.rounds, number=args.number)
    ref = per_image["cvtColor"]
    print(f"{'operation':<18}{'ms / image':>12}{'x cvtColor':>12}")
    for name, t in per_image.items():
        print(f"{name:<18}{1e3 * t:>12.3f}{t / ref:>12.2f}")
    ratio = per_image["edge_points"] / ref
    verdict = "within" if ratio <= BUDGET else "OVER"
    print(f"edge_points / cvtColor = {ratio:.2f} ({verdict} the {BUDGET:g} x budget); "
          f"a stereo pair: {2e3 * per_image['edge_points']:.3f} ms vs two cvtColor "
          f"{2e3 * ref:.3f} ms")
    return per_image


if __name__ == "__main__":
    main()
