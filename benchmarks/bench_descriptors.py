"""Speed of the image-to-descriptor path against two cv2.cvtColor(BGR2LAB) calls.

From a rendered 640x480 stereo pair (textured background, noise on) to all three segments'
240-D radial descriptors (``descriptors.image_descriptors``, the one path the pipeline and
the data-set features share: ``ColorSegmenter.segment_edges`` on both images, the
mask-area visibility test, then ``descriptors.frame_descriptors``), single-threaded, measured side by side with two
``cv2.cvtColor(image, cv2.COLOR_BGR2LAB)`` calls on the same images. Target: ratio <= 4.
Both sides are timed in alternating rounds (best of each round, median over rounds), over
several frames, and the per-stage breakdown says where the time goes.

    .venv/bin/python benchmarks/bench_descriptors.py [--frames 5] [--rounds 7] [--number 40]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from snakelab import descriptors as D  # noqa: E402
from snakelab.camera import StereoRig  # noqa: E402
from snakelab.dataset import sample_workspace  # noqa: E402
from snakelab.render import render_stereo  # noqa: E402
from snakelab.robot import Robot  # noqa: E402
from snakelab.segmentation import ColorSegmenter, sobel_edge_points  # noqa: E402
from snakelab.timing import best_time as _best_time  # noqa: E402

TARGET = 4.0


def best_time(fn, number: int) -> float:
    """Best of three timeit runs of ``number`` calls, per call [s] (``snakelab.timing.best_time``)."""
    return _best_time(fn, number, repeat=3)


def main(argv=None) -> float:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=5, help="rendered stereo pairs to average over")
    p.add_argument("--rounds", type=int, default=7, help="alternating measurement rounds")
    p.add_argument("--number", type=int, default=40, help="calls per timing run")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)

    cv2.setNumThreads(1)
    robot, rig = Robot(), StereoRig.default()
    rng = np.random.default_rng(args.seed)
    configs = sample_workspace(args.frames, rng, n_segments=robot.n_segments)
    frames = render_stereo(robot, rig, configs, rng, background="bench", noise_sigma=3.0)
    seg = ColorSegmenter(segment_colors=robot.colors).fit(frames[0].left)
    W, H = rig.image_size
    print(f"{args.frames} rendered {W}x{H} stereo pairs (bench background, noise 3), "
          f"cv2 threads: {cv2.getNumThreads()}, OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}")

    lab_t, desc_t = [], []
    for fr in frames:
        left, right = fr.left, fr.right

        def lab(left=left, right=right):
            cv2.cvtColor(left, cv2.COLOR_BGR2LAB)
            cv2.cvtColor(right, cv2.COLOR_BGR2LAB)

        def desc(left=left, right=right):
            D.image_descriptors(left, right, seg)

        desc()  # warm-up (caches, lazy imports)
        for _ in range(args.rounds):
            lab_t.append(best_time(lab, args.number))
            desc_t.append(best_time(desc, args.number))
    t_lab, t_desc = float(np.median(lab_t)), float(np.median(desc_t))
    ratio = t_desc / t_lab
    out = D.image_descriptors(frames[0].left, frames[0].right, seg)
    print(f"two cvtColor(BGR2LAB):            {1e3 * t_lab:7.3f} ms")
    print(f"pair -> {out.shape[0]} x {out.shape[1]}-D descriptors: {1e3 * t_desc:7.3f} ms")
    print(f"ratio: {ratio:.2f}  (target <= {TARGET:g}: {'met' if ratio <= TARGET else 'NOT met'})")

    # where the time goes, per image (both images of frame 0, the same calls as above)
    fr = frames[0]
    stages = {}
    for _side, img in (("left", fr.left), ("right", fr.right)):
        labels = seg._raw_labels(img)
        masks = [seg._segment_mask_u8(labels, k) for k in range(seg.n_segments_)]
        pts = [sobel_edge_points(m) for m in masks]
        parts = {
            "input checks": lambda img=img: seg._check_fitted_image(img),
            "cvtColor BGR2LAB": lambda img=img: cv2.cvtColor(img, cv2.COLOR_BGR2LAB),
            "labels (BGRA word -> label table)": lambda img=img: seg._raw_labels(img),
            "masks (labels == k+1) x n_seg": lambda labels=labels: [
                seg._segment_mask_u8(labels, k) for k in range(seg.n_segments_)],
            "mask areas (countNonZero) x n_seg": lambda masks=masks: [cv2.countNonZero(m)
                                                                      for m in masks],
            "Sobel edge points x n_seg": lambda masks=masks: [sobel_edge_points(m) for m in masks],
            "radial histograms x n_seg": lambda pts=pts: [D.radial_histogram(q) for q in pts],
        }
        for name, fn in parts.items():
            stages.setdefault(name, []).append(best_time(fn, args.number))
    print("breakdown per image (frame 0, mean of left/right):")
    for name, ts in stages.items():
        print(f"  {name:32s} {1e3 * np.mean(ts):7.3f} ms")
    n_pts = [len(q) for q in seg.edge_points(fr.left)]
    print(f"  edge points per segment (left): {n_pts}")
    return ratio


if __name__ == "__main__":
    main()
