"""Speed of settling one 3-segment robot with snakelab.physics.settle.

Target: well under 50 ms per settle (aim 10-20 ms) for the default physics (gravity
only, the standard workspace), so that a 3483-frame physics data set is affordable.
Prints, per load case, the mean and median wall time per ``settle`` call, the mean
number of simulation steps, and what a 3483-frame data set would cost on one core. The
first settle of each case is a warm-up and not timed. Contact cases are slower (the
contact loads passed to proximal segments are iterated to their fixed point) and shown
for reference.

    .venv/bin/python benchmarks/bench_physics.py [--configs 60] [--repeat 2] [--seed 0]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from snakelab import physics  # noqa: E402
from snakelab.dataset import sample_workspace  # noqa: E402
from snakelab.robot import Robot  # noqa: E402
from snakelab.timing import settle_times  # noqa: E402

TARGET_MS = 50.0
PAPER_FRAMES = 3483


def contact_case(robot, config):
    """A sphere pressing 1 mm into the middle disk of the last segment, in its plane."""
    result = physics.settle_detailed(robot, config)
    k, j = robot.n_segments - 1, robot.n_disks // 2
    centre, frame = result.shape.disk_centers[k, j], result.shape.disk_frames[k, j]
    lateral = np.cross(frame[:, 2], result.planes[k][:, 2])
    radius = 0.008
    return {"type": "sphere", "radius": radius,
            "center": (centre + lateral * (robot.disk_radius + radius - 0.001)).tolist()}


def main(argv=None) -> float:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--configs", type=int, default=60, help="standard-workspace configurations")
    p.add_argument("--repeat", type=int, default=2, help="timed passes over the configurations")
    p.add_argument("--contact-configs", type=int, default=10, help="configurations with contact")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)

    robot = Robot()
    configs = sample_workspace(args.configs, np.random.default_rng(args.seed), robot.n_segments)
    cases = {
        "no loads (gravity off)": lambda c: {"gravity": (0.0, 0.0, 0.0)},
        "gravity (default)": lambda c: {},
        "gravity + 0.1 N tip load": lambda c: {"tip_load": 0.1},
        "gravity + 0.2 N tip load": lambda c: {"tip_load": 0.2},
        "gravity + joint limits 'disks'": lambda c: {"joint_limit": "disks", "tip_load": 0.1},
    }
    print(f"settle() of one {robot.n_segments}-segment robot, {args.configs} standard-workspace "
          f"configurations x {args.repeat} passes, one core (load average "
          f"{os.getloadavg()[0]:.2f})")
    print(f"{'case':34s} {'mean ms':>8s} {'median ms':>10s} {'p90 ms':>8s} {'steps':>6s} "
          f"{'3483 frames':>12s}")
    median_default = None
    for name, options_of in cases.items():
        times, steps = settle_times(robot, configs, args.repeat, options_of)
        median = float(np.median(times))
        if name == "gravity (default)":
            median_default = median
        print(f"{name:34s} {times.mean():8.1f} {median:10.1f} {np.percentile(times, 90):8.1f} "
              f"{steps:6.0f} {PAPER_FRAMES * times.mean() / 1e3:10.0f} s")
    contact_configs = configs[:args.contact_configs]
    obstacles = {i: contact_case(robot, c) for i, c in enumerate(contact_configs)}
    lookup = {c.tobytes(): obstacles[i] for i, c in enumerate(contact_configs)}
    times, steps = settle_times(robot, contact_configs, 1, lambda c: {"obstacle": lookup[c.tobytes()]})
    print(f"{'gravity + sphere contact (ref.)':34s} {times.mean():8.1f} {np.median(times):10.1f} "
          f"{np.percentile(times, 90):8.1f} {steps:6.0f} {'':>12s}")
    verdict = "meets" if median_default < TARGET_MS else "MISSES"
    print(f"default physics: median {median_default:.1f} ms per settle, {verdict} the "
          f"< {TARGET_MS:.0f} ms target")
    return median_default


if __name__ == "__main__":
    main()
