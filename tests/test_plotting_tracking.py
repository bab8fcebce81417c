"""The tracking figures: a labelled tick per motion on the speed sweep's log axis, and the frame strip
that stands in for the animation on a code host."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from snakelab import trajectories as M  # noqa: E402
from snakelab.camera import StereoRig  # noqa: E402
from snakelab.plotting import tracking as figs  # noqa: E402
from snakelab.robot import Robot  # noqa: E402


def test_the_speed_sweeps_log_axis_labels_every_motions_speed():
    speeds = [15.0, 30.0, 60.0, 120.0, 240.0]
    row = {"median_error_deg": 1.0, "p95_error_deg": 5.0, "jitter_deg": 0.5}
    result = {"speed_sweep": [{"speed_factor": s / 30.0, "max_speed_deg_s": s, "per_frame": row, "filtered": row}
                              for s in speeds]}
    axes = figs.plot_speed_sweep(result)
    plt.gcf().canvas.draw()
    for ax in axes:
        labels = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
        assert labels == ["15", "30", "60", "120", "240"]
    plt.close("all")


def test_the_frame_strip_shows_evenly_spaced_frames_with_both_backbones():
    robot, rig = Robot(), StereoRig.default()
    motion = M.bend_sweep(11, segment=2, bend=np.radians(30.0))
    frames = M.render_sequence(motion, robot, rig, seed=0)
    E = motion.targets(robot)
    E_est = E.copy()
    E_est[5, 1] = np.nan  # segment 2 without an estimate: it and segment 3 are not drawn there
    axes = figs.plot_frame_strip(frames, E, E_est, robot, rig, n_shown=3)
    assert [ax.get_title() for ax in axes] == ["frame 0", "frame 5", "frame 10"]
    assert [len(ax.lines) for ax in axes] == [1 + 3, 1 + 1, 1 + 3]  # the true backbone, then each estimated segment
    assert [t.get_text() for t in axes[0].get_legend().get_texts()] == ["true", "estimated"]
    plt.close("all")
