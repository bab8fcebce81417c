"""Renderer speed: stereo frames per second, single process and over 2 joblib workers.

The target: the paper-size data set, 3483 stereo frames, renders in 20 s or
less on the 2-core machine. The script renders the frames exactly as
``Dataset.frame(i)`` does (configuration ``i`` of seed 0, options, ``frame_rng``) and
prints frames/s, the time for 3483 frames, and the ratio of one stereo frame to one
``cv2.cvtColor(BGR2LAB)`` of a 640 x 480 frame measured in the same run (so the
ratio is comparable between machines). The worker pool is started before the rows are
timed. It also times ``make_dataset`` end to end (worker start-up included; masks of
every frame, into a temporary cache).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_render.py            # 3483 frames
    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_render.py --frames 500
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402
from joblib import Parallel, delayed  # noqa: E402

from snakelab.camera import StereoRig  # noqa: E402
from snakelab.dataset import config_rng, make_dataset, sample_workspace  # noqa: E402
from snakelab.render import render_stereo  # noqa: E402
from snakelab.robot import Robot  # noqa: E402
from snakelab.timing import median_time, render_frames  # noqa: E402

SETTINGS = {
    "plain": {},
    "bench+noise+blur": {"background": "bench", "noise_sigma": 3.0, "blur_sigma": 0.8,
                         "brightness": (0.85, 1.15)},
    "bench+noise+blur+occluder": {"background": "bench", "noise_sigma": 3.0, "blur_sigma": 0.8,
                                  "brightness": (0.85, 1.15), "occluder": "random"},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=3483)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    n = args.frames
    configs = sample_workspace(n, config_rng(0))
    frame = render_stereo(Robot(), StereoRig.default(), configs[0]).left

    lab_s = median_time(lambda: [cv2.cvtColor(frame, cv2.COLOR_BGR2LAB) for _ in range(200)], 5) / 200
    print(f"cv2.cvtColor(BGR2LAB) of one 640x480 frame: {lab_s * 1e3:.3f} ms")
    print(f"{n} stereo frames, seed 0, standard workspace, machine load {os.getloadavg()[0]:.2f}")
    # start the worker pool once (loky reuses it), so the rows compare rendering only
    Parallel(n_jobs=args.jobs)(delayed(render_frames)(configs, {}, 0, 0, 2) for _ in range(args.jobs))
    print(f"{'setting':28s} {'1 process':>22s} {f'{args.jobs} workers':>22s}  stereo frame / cvtColor")
    for name, options in SETTINGS.items():
        t1 = time.perf_counter()
        render_frames(configs, options, 0, 0, n)
        single = time.perf_counter() - t1
        bounds = np.linspace(0, n, 4 * args.jobs + 1).astype(int)
        t2 = time.perf_counter()
        Parallel(n_jobs=args.jobs)(delayed(render_frames)(configs, options, 0, a, b)
                                   for a, b in zip(bounds[:-1], bounds[1:], strict=True))
        par = time.perf_counter() - t2
        per_frame = single / n
        print(f"{name:28s} {n / single:7.0f} fr/s {single:7.2f} s {n / par:7.0f} fr/s {par:7.2f} s"
              f"  {per_frame / lab_s:6.1f} x  ({per_frame * 1e3:.2f} ms per stereo frame)")
    t1 = time.perf_counter()
    render_frames(configs, {}, 0, 0, n, masks_only=True)
    masks = time.perf_counter() - t1
    print(f"{'masks only (plain)':28s} {n / masks:7.0f} fr/s {masks:7.2f} s")
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        make_dataset(n, 0, cache_dir=tmp, n_jobs=args.jobs, progress=False)
        build = time.perf_counter() - t
        t = time.perf_counter()
        make_dataset(n, 0, cache_dir=tmp, n_jobs=args.jobs, progress=False)
        load = time.perf_counter() - t
    print(f"make_dataset({n}) with {args.jobs} workers: built in {build:.2f} s, loaded in {load:.3f} s")
    print(f"target: {n} stereo frames in <= 20 s on 2 cores "
          f"(= {n / 20:.0f} frames/s over both cores)")


if __name__ == "__main__":
    main()
