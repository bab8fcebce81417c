"""Figures of the tracking chapter: angles over time, the speed sweep, the estimated robot over the view.

Each function takes the tidy dict of ``snakelab.experiments.tracking.tracking_study`` (or
arrays), draws with labelled axes (degrees, seconds) and returns what it drew;
``animate_tracking`` returns a ``matplotlib.animation.FuncAnimation`` of the left view with
the estimated robot's backbone drawn over the true one. ``plot_occlusion`` and
``plot_speed_sweep`` are the study's figures of ``make reproduce`` (named in
``snakelab.experiments.tracking.STUDY``).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import animation
from matplotlib.ticker import NullFormatter, NullLocator, ScalarFormatter

from .. import kinematics
from ..style import segment_color
from .images import mask_box, show_image

__all__ = ["animate_tracking", "plot_angles", "plot_frame_strip", "plot_motion", "plot_occlusion",
           "plot_speed_sweep"]

_AXES = ("alpha", "beta", "gamma")


def plot_motion(trajectory, axes=None):
    """A trajectory's bend vectors in the bending plane, and every segment's speed over time.

    Parameters
    ----------
    trajectory : snakelab.trajectories.Trajectory
        The motion.
    axes : sequence of two matplotlib.axes.Axes or None
        Paths, speeds (default: a new figure).

    Returns
    -------
    list of matplotlib.axes.Axes
        The two axes.
    """
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10.0, 3.8), gridspec_kw={"width_ratios": [1, 1.6]})
        axes = list(axes)
    b = np.degrees(trajectory.bend)
    speed = np.linalg.norm(np.diff(b, axis=0), axis=-1) * trajectory.fps
    for k in range(b.shape[1]):
        axes[0].plot(b[:, k, 0], b[:, k, 1], color=segment_color(k), lw=1.2, label=f"segment {k + 1}")
        axes[0].plot(*b[0, k], "o", color=segment_color(k), ms=4)
        axes[1].plot(trajectory.times[1:], speed[:, k], color=segment_color(k), lw=1.2)
    axes[0].set_aspect("equal")
    axes[0].set_xlabel(r"$\varphi\cos\delta$ [deg]")
    axes[0].set_ylabel(r"$\varphi\sin\delta$ [deg]")
    axes[0].legend(fontsize="small")
    axes[0].set_title(trajectory.name or "bend vectors")
    axes[1].set_xlabel("time [s]")
    axes[1].set_ylabel("bend speed [deg/s]")
    return axes


def plot_angles(times, true, per_frame, filtered, axes=None, *, axis: int | None = None, span=None,
                span_label: str = "occluded"):
    """Angle against time per segment: truth, per-frame estimates and filtered estimates.

    Parameters
    ----------
    times : array_like, shape (n,)
        Seconds.
    true, per_frame, filtered : array_like, shape (n, n_seg, 3)
        ZYX Euler angles [rad] (NaN: missing).
    axes : sequence of matplotlib.axes.Axes or None
        One per segment (default: a new figure).
    axis : int or None
        The Euler angle shown (0 alpha, 1 beta, 2 gamma); None: per segment the one that
        moves most.
    span : tuple of float or None
        ``(t0, t1)`` [s] shaded (e.g. the occlusion).
    span_label : str
        Legend label of the span.

    Returns
    -------
    list of matplotlib.axes.Axes
        The axes, segment 1 first.
    """
    t = np.asarray(times, float)
    true, per_frame, filtered = (np.degrees(np.asarray(a, float)) for a in (true, per_frame, filtered))
    n_seg = true.shape[1]
    if axes is None:
        _, axes = plt.subplots(n_seg, 1, figsize=(8.0, 2.0 * n_seg + 0.6), sharex=True, squeeze=False)
        axes = list(axes[:, 0])
    for k, ax in enumerate(axes):
        a = int(np.argmax(np.ptp(np.unwrap(np.radians(true[:, k]), axis=0), axis=0))) if axis is None else axis
        ax.plot(t, true[:, k, a], color="k", lw=1.6, label="true")
        ax.plot(t, per_frame[:, k, a], ".", ms=3, color="0.55", label="per-frame estimate")
        ax.plot(t, filtered[:, k, a], color=segment_color(k), lw=1.4, label="filtered")
        if span is not None:
            ax.axvspan(*span, color="0.85", zorder=0, label=span_label)
        ax.set_ylabel(f"segment {k + 1}\n{_AXES[a]} [deg]")
    axes[0].legend(loc="upper right", fontsize="small", ncol=4)
    axes[-1].set_xlabel("time [s]")
    return axes


def plot_occlusion(result: dict, axes=None):
    """The occlusion sequence of ``tracking_study``: angles over time with the hidden stretch shaded.

    Parameters
    ----------
    result : dict
        From ``experiments.tracking.tracking_study``.
    axes : sequence of matplotlib.axes.Axes or None
        One per segment.

    Returns
    -------
    list of matplotlib.axes.Axes
        The axes.
    """
    ex, occ, fps = result["example"], result["occlusion"], result["fps"]
    axes = plot_angles(ex["times"], ex["occlusion_true"], ex["occlusion_per_frame"], ex["occlusion_filtered"],
                       axes, span=(occ["start"] / fps, occ["stop"] / fps),
                       span_label=f"segment {occ['segment']} occluded")
    axes[0].set_title(f"segment {occ['segment']} hidden for {occ['stop'] - occ['start']} frames "
                      f"({(occ['stop'] - occ['start']) / fps:.2f} s)")
    return axes


def plot_speed_sweep(result: dict, axes=None):
    """Median and 95th-percentile error, and jitter, against the motion's speed.

    Parameters
    ----------
    result : dict
        From ``experiments.tracking.tracking_study``.
    axes : sequence of two matplotlib.axes.Axes or None
        Errors, jitter.

    Returns
    -------
    list of matplotlib.axes.Axes
        The two axes.
    """
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10.0, 3.8))
        axes = list(axes)
    rows = result["speed_sweep"]
    v = [r["max_speed_deg_s"] for r in rows]
    for key, style, label in (("per_frame", dict(color="0.5", marker="o"), "per-frame"),
                              ("filtered", dict(color="C0", marker="s"), "filtered")):
        axes[0].plot(v, [r[key]["median_error_deg"] for r in rows], ls="-", label=f"{label}, median", **style)
        axes[0].plot(v, [r[key]["p95_error_deg"] for r in rows], ls="--", label=f"{label}, 95th pct.", **style)
        axes[1].plot(v, [r[key]["jitter_deg"] for r in rows], ls="-", label=label, **style)
    nominal = [r["max_speed_deg_s"] for r in rows if r["speed_factor"] == 1.0]
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xticks(v)  # one labelled tick per motion: a decade's ticks would label one or two
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xlabel("largest bend speed of the motion [deg/s]")
        if nominal:
            ax.axvline(nominal[0], color="0.7", lw=1, zorder=0)
        ax.legend(fontsize="small")
    axes[0].set_ylabel("error [deg]")
    axes[1].set_ylabel("jitter [deg]")
    axes[0].set_title("filter tuned at the grey line")
    return axes


def _backbone_uv(robot, rig, E, camera: int) -> np.ndarray:
    """Pixels ``(n_seg * n_disks + 1, 2)`` in one camera of the backbone of the chain of angles ``E``."""
    shape = robot.shape(kinematics.configurations_from_euler(E))
    pts = np.concatenate([np.asarray(shape.base_position).reshape(1, 3),
                          np.asarray(shape.disk_centers).reshape(-1, 3)])
    return rig.cameras[camera].project(pts)


def animate_tracking(frames, E_true, E_est, robot, rig, *, interval: float = 100.0, crops=None,
                     dpi: float = 72.0, height: float = 4.0):
    """The stereo view of a sequence with the estimated robot's backbone drawn over the true one.

    Parameters
    ----------
    frames : sequence of snakelab.render.StereoFrame
        The rendered frames.
    E_true, E_est : array_like, shape (n, n_seg, 3)
        True and estimated ZYX Euler angles [rad]; a frame with a NaN segment shows no estimate.
    robot : snakelab.robot.Robot
        The robot.
    rig : snakelab.camera.StereoRig
        The cameras.
    interval : float
        Milliseconds per frame of the animation.
    crops : tuple of two pixel boxes or None
        ``(x0, y0, x1, y1)`` shown per camera (default: around the robot in every frame).
    dpi : float
        Resolution of the animation's figure (small keeps an embedded animation small).
    height : float
        Height of the figure [in].

    Returns
    -------
    matplotlib.animation.FuncAnimation
        Embed with ``IPython.display.HTML(anim.to_jshtml())`` or save as a GIF.
    """
    E_true, E_est = np.asarray(E_true, float), np.asarray(E_est, float)
    if crops is None:
        crops = [mask_box(np.concatenate([np.asarray(f.masks_left if c == 0 else f.masks_right) for f in frames]),
                          pad=25, min_aspect=0.5) for c in (0, 1)]
    widths = [(b[2] - b[0]) / max(b[3] - b[1], 1) for b in crops]
    fig, axes = plt.subplots(1, 2, figsize=(height * sum(widths) + 0.4, height), dpi=dpi,
                             gridspec_kw={"width_ratios": widths})
    images, true_lines, est_lines = [], [], []
    for c, (ax, crop) in enumerate(zip(axes, crops, strict=True)):
        show_image(ax, frames[0].left if c == 0 else frames[0].right, crop=crop)
        ax.set_axis_off()
        ax.set_title(("left", "right")[c], fontsize="small")
        images.append(ax.images[-1])
        true_lines.append(ax.plot([], [], color="w", lw=3.0, alpha=0.8, label="true")[0])
        est_lines.append([ax.plot([], [], color=segment_color(k), lw=1.6, marker="o", ms=2.0)[0]
                          for k in range(robot.n_segments)])
    est_lines[0][0].set_label("estimated")
    axes[0].legend(loc="lower left", fontsize="x-small")
    title = fig.suptitle("", fontsize="small")
    n_disks = robot.n_disks

    def draw(i):
        ok = bool(np.all(np.isfinite(E_est[i])))
        for c in (0, 1):
            images[c].set_data((frames[i].left if c == 0 else frames[i].right)[..., ::-1])
            uv = _backbone_uv(robot, rig, E_true[i], c)
            true_lines[c].set_data(uv[:, 0], uv[:, 1])
            uv = _backbone_uv(robot, rig, E_est[i], c) if ok else None
            for k, line in enumerate(est_lines[c]):
                seg = uv[k * n_disks: (k + 1) * n_disks + 1] if ok else np.empty((0, 2))
                line.set_data(seg[:, 0], seg[:, 1])
        title.set_text(f"frame {i}")
        return [*images, *true_lines, *(l for ls in est_lines for l in ls), title]
    return animation.FuncAnimation(fig, draw, frames=len(frames), interval=interval, blit=False)



def plot_frame_strip(frames, E_true, E_est, robot, rig, *, n_shown: int = 6, camera: int = 0, labels=None,
                     height: float = 2.4, dpi: float = 72.0):
    """A strip of frames of a sequence, the estimated backbone over the true one (a still ``animate_tracking``).

    Parameters
    ----------
    frames : sequence of snakelab.render.StereoFrame
        The rendered frames.
    E_true, E_est : array_like, shape (n, n_seg, 3)
        True and estimated ZYX Euler angles [rad]; a segment with NaN angles is not drawn
        (nor the segments after it).
    robot : snakelab.robot.Robot
        The robot.
    rig : snakelab.camera.StereoRig
        The cameras.
    n_shown : int
        Frames shown, evenly spaced from the first to the last.
    camera : {0, 1}
        Left or right image.
    labels : sequence of str or None
        A title per frame of ``frames`` (default ``"frame i"``).
    height : float
        Height of the figure [in].
    dpi : float
        Resolution of the figure (a small one keeps an embedded still small).

    Returns
    -------
    list of matplotlib.axes.Axes
        One per frame shown.
    """
    E_true, E_est = np.asarray(E_true, float), np.asarray(E_est, float)
    picks = np.unique(np.linspace(0, len(frames) - 1, n_shown).round().astype(int))
    masks = np.concatenate([np.asarray(frames[i].masks_left if camera == 0 else frames[i].masks_right)
                            for i in picks])
    crop = mask_box(masks, pad=25, min_aspect=0.8)
    width = (crop[2] - crop[0]) / max(crop[3] - crop[1], 1)
    fig, axes = plt.subplots(1, len(picks), figsize=(height * width * len(picks) + 0.2, height), dpi=dpi)
    axes = np.atleast_1d(axes)
    n_disks = robot.n_disks
    for ax, i in zip(axes, picks, strict=True):
        show_image(ax, frames[i].left if camera == 0 else frames[i].right, crop=crop)
        ax.set_axis_off()
        ax.set_title(labels[i] if labels is not None else f"frame {i}", fontsize="small")
        uv = _backbone_uv(robot, rig, E_true[i], camera)
        ax.plot(uv[:, 0], uv[:, 1], color="w", lw=3.0, alpha=0.8, label="true")
        shown = np.cumprod(np.all(np.isfinite(E_est[i]), axis=1)).astype(bool)
        if shown.any():
            uv = _backbone_uv(robot, rig, np.where(shown[:, None], E_est[i], 0.0), camera)
            for k in np.flatnonzero(shown):
                seg = uv[k * n_disks: (k + 1) * n_disks + 1]
                ax.plot(seg[:, 0], seg[:, 1], color=segment_color(k), lw=1.6, marker="o", ms=2.0,
                        label="estimated" if k == 0 else None)
    axes[0].legend(loc="lower left", fontsize="x-small")
    return list(axes)
