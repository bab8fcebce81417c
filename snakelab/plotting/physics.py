"""Figures of chapter 02b (physics-perturbed shapes).

The settling chains, commanded vs true shapes, the constant-curvature model's error as
loads grow, the neglected moments.

Inputs come from ``snakelab.physics`` (``SettleResult``) and ``snakelab.experiments``
(``model_error_sweep``) in metres and radians; the axes show millimetres and degrees.
Every function draws on given axes (or makes a figure) and returns what it drew.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import PolyCollection
from matplotlib.patches import Circle, Polygon

from .._checks import check_int_range
from ..robot import Robot
from ..style import segment_color
from .images import show_image
from .kinematics import new_3d_axes, set_equal_aspect

__all__ = ["MM", "mask_shift_image", "plot_commanded_vs_true", "plot_mask_shift",
           "plot_model_error", "plot_neglected_moments", "plot_relaxation", "shapes_figure"]

MM = 1e3
"""Metres to millimetres."""


def _disk_polygons(centers, angles, radius, thickness):
    """In-plane cross-sections of the disks, ``(n, 4, 2)`` corners [same unit as input]."""
    t = np.stack([np.sin(angles), np.cos(angles)], axis=-1)        # tangents
    lat = np.stack([np.cos(angles), -np.sin(angles)], axis=-1)     # in-plane laterals
    corners = []
    for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        corners.append(centers + a * radius * lat + b * thickness / 2 * t)
    return np.stack(corners, axis=-2)


def _draw_section(ax, section, extent):
    """The obstacle's cross-section (plane coordinates, m) on a 2D ``ax`` in mm."""
    if section is None:
        return None
    if section["type"] == "circle":
        patch = Circle(np.asarray(section["center"]) * MM, section["radius"] * MM,
                       facecolor="0.82", edgecolor="0.35", lw=1.0, zorder=0)
    else:
        p, n = np.asarray(section["point"]) * MM, np.asarray(section["normal"])
        t = np.array([-n[1], n[0]])
        far = 4 * extent
        patch = Polygon([p - far * t, p + far * t, p + far * t - far * n, p - far * t - far * n],
                        closed=True, facecolor="0.82", edgecolor="0.35", lw=1.0, zorder=0)
    ax.add_patch(patch)
    return patch


def plot_relaxation(result, robot: Robot | None = None, *, n_snapshots: int = 5, axes=None,
                    colors_bgr=None):
    """The pymunk chains settling, one panel per segment in its own bending plane (mm).

    Disk cross-sections at ``n_snapshots`` steps of ``result.history_*`` (needs
    ``settle_detailed(..., record_every=...)``), from light grey (commanded, step 0) to
    the segment's colour (settled); the obstacle's cross-section in grey. The plane's
    axes are the bending direction and the segment's base axis (its base disk at the
    origin). The path between is a numerical relaxation; only its end is physical.

    Parameters
    ----------
    result : snakelab.physics.SettleResult
        With a history (``settle_detailed(..., record_every=...)``).
    robot : snakelab.robot.Robot or None
        Its geometry and colours (default ``Robot()``).
    n_snapshots : int
        Steps drawn, in ``[1, 1000]``.
    axes : sequence of matplotlib.axes.Axes or None
        One per segment (default: a new figure).
    colors_bgr : sequence of BGR triples or None
        Segment colours (default the robot's).

    Returns
    -------
    numpy.ndarray of matplotlib.axes.Axes
        The axes.

    Raises
    ------
    ValueError
        If ``result`` has no history or ``n_snapshots`` is out of range.
    """
    n_snapshots = check_int_range(n_snapshots, "n_snapshots", 1, 1000)
    robot = Robot() if robot is None else robot
    n_seg = result.disk_angles.shape[0]
    if axes is None:
        _, axes = plt.subplots(1, n_seg, figsize=(3.4 * n_seg, 3.6), constrained_layout=True)
    axes = np.atleast_1d(axes)
    if len(result.history_steps) == 0:
        raise ValueError("result has no history: settle it with record_every=... first")
    picks = np.unique(np.linspace(0, len(result.history_steps) - 1, n_snapshots).round().astype(int))
    colors_bgr = robot.colors if colors_bgr is None else colors_bgr
    for k, ax in enumerate(axes[:n_seg]):
        col = np.array(segment_color(k, colors_bgr))
        extent = robot.segment_lengths[k] * MM
        for rank, i in enumerate(picks):
            w = rank / max(len(picks) - 1, 1)
            angles = result.history_angles[i, k]
            centers = result.plane_centers(result.history_angles[i])[k] * MM
            polys = _disk_polygons(centers, angles, robot.disk_radius * MM,
                                   robot.disk_thickness * MM)
            face = (1 - w) * np.array([0.85, 0.85, 0.85]) + w * col
            ax.add_collection(PolyCollection(polys, facecolors=[face], edgecolors="0.3",
                                             linewidths=0.4, alpha=0.35 + 0.65 * w,
                                             zorder=1 + rank))
            chain = np.vstack([[0.0, 0.0], centers])
            ax.plot(*chain.T, color=face, lw=0.8, zorder=1 + rank,
                    label=f"step {result.history_steps[i]}")
        base = _disk_polygons(np.zeros((1, 2)), np.zeros(1), robot.disk_radius * MM,
                              robot.disk_thickness * MM)
        ax.add_collection(PolyCollection(base, facecolors="0.45", edgecolors="0.2"))
        section = result.sections[k] if result.sections else None
        pts = np.vstack([result.plane_centers(a)[k] for a in result.history_angles[picks]]) * MM
        lo = pts.min(axis=0) - robot.disk_radius * MM * 1.5
        hi = pts.max(axis=0) + robot.disk_radius * MM * 1.5
        lo, hi = np.minimum(lo, [-6.0, -2.0]), np.maximum(hi, [6.0, extent * 0.3])
        if section is not None and section["type"] == "circle":  # show the obstacle's near side
            c, r = np.asarray(section["center"]) * MM, section["radius"] * MM
            lo = np.maximum(np.minimum(lo, c - r), lo - extent / 2)
            hi = np.minimum(np.maximum(hi, c + r), hi + extent / 2)
        _draw_section(ax, section, extent)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_xlabel("bending direction [mm]")
        ax.set_ylabel("segment base axis [mm]")
        err = np.degrees(result.model_error()[k])
        ax.set_title(f"segment {k + 1}: end disk off by {err:.2f}°", fontsize=9)
    axes[n_seg - 1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    return axes


def _polyline(shape, k, base):
    """Base point and the disk centres of segment ``k`` (mm)."""
    return np.vstack([base, shape.disk_centers[k]]) * MM


def plot_commanded_vs_true(ax, robot: Robot, commanded, true, *, exaggerate: float = 1.0,
                           frames: bool = True, legend: bool = True):
    """Commanded (constant-curvature, dashed) and true (settled, solid) shapes on 3D ``ax`` [mm].

    ``commanded``/``true``: ``RobotShape`` of one configuration. ``exaggerate`` scales
    the true disks' displacement from the commanded ones (1 = as computed) to make small
    sags visible; the title should then say so. ``frames`` draws each end disk's normal
    (commanded dashed, true solid).

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
        A 3D axes.
    robot : snakelab.robot.Robot
        The robot.
    commanded, true : snakelab.robot.RobotShape
        Shapes of one configuration.
    exaggerate : float
        Scale of the true disks' displacement.
    frames : bool
        Draw the end-disk normals.
    legend : bool
        Draw a legend.

    Returns
    -------
    mpl_toolkits.mplot3d.Axes3D
        ``ax``.
    """
    comm_c = np.asarray(commanded.disk_centers)
    true_c = comm_c + exaggerate * (np.asarray(true.disk_centers) - comm_c)
    comm_base, true_base = np.zeros(3), np.zeros(3)
    pts = [np.zeros(3)]
    arrow = 0.25 * robot.segment_lengths[0] * MM
    for k in range(comm_c.shape[0]):
        col = segment_color(k, robot.colors)
        c_line = np.vstack([comm_base, comm_c[k]]) * MM
        t_line = np.vstack([true_base, true_c[k]]) * MM
        ax.plot(*c_line.T, color=col, lw=1.2, ls="--", alpha=0.8,
                label="commanded (constant curvature)" if k == 0 else None)
        ax.plot(*t_line.T, color=col, lw=2.2, label="true (settled)" if k == 0 else None)
        ax.scatter(*t_line[1:].T, color=col, s=10, depthshade=False)
        if frames:
            for R, p, ls in ((commanded.end_rotations[k], c_line[-1], "--"),
                             (true.end_rotations[k], t_line[-1], "-")):
                tip = p + arrow * np.asarray(R)[:, 2]
                ax.plot(*np.vstack([p, tip]).T, color="k", lw=0.9, ls=ls)
        comm_base, true_base = comm_c[k, -1], true_c[k, -1]
        pts += [c_line, t_line]
    ax.plot([0, 0], [0, 0], [-12, 0], color="0.4", lw=5)
    set_equal_aspect(ax, np.vstack(pts))
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    if legend:
        ax.legend(fontsize=7, loc="upper left")
    return ax


def shapes_figure(robot: Robot, results, titles=None, *, exaggerate: float = 1.0,
                  size: float = 3.8):
    """A row of 3D panels, commanded vs true, one per ``SettleResult``.

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The robot.
    results : sequence of snakelab.physics.SettleResult
        One per panel.
    titles : sequence of str or None
        Panel titles (the model error is appended).
    exaggerate : float
        As in ``plot_commanded_vs_true``.
    size : float
        Panel size [inch].

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    axes : list of mpl_toolkits.mplot3d.Axes3D
        The panels.
    """
    fig = plt.figure(figsize=(size * len(results), size + 0.4), constrained_layout=True)
    axes = []
    for i, result in enumerate(results):
        ax = new_3d_axes(fig, (1, len(results), i + 1), elev=18, azim=-62)
        plot_commanded_vs_true(ax, robot, result.commanded, result.shape,
                               exaggerate=exaggerate, legend=i == 0)
        err = np.degrees(result.model_error())
        title = "" if titles is None else titles[i] + "\n"
        ax.set_title(title + "model error " + ", ".join(f"{e:.1f}°" for e in err), fontsize=9)
        axes.append(ax)
    return fig, axes


def plot_model_error(ax, values, errors, *, xlabel: str, robot: Robot | None = None,
                     band: bool = True, log: bool = False):
    """Median model error per segment [deg] against a growing load, with the IQR band.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    values : array_like, shape (n_values,)
        The load values.
    errors : array_like, shape (n_values, n_configs, n_seg)
        Geodesic angle between commanded and true ``R^0_k`` [rad] (from
        ``experiments.model_error_sweep``).
    xlabel : str
        Label of the load axis.
    robot : snakelab.robot.Robot or None
        For the colours.
    band : bool
        Shade the inter-quartile range.
    log : bool
        Logarithmic error axis.

    Returns
    -------
    list of matplotlib.lines.Line2D
        One line per segment.
    """
    robot = Robot() if robot is None else robot
    values = np.asarray(values, dtype=float)
    err = np.degrees(np.asarray(errors, dtype=float))
    lines = []
    for k in range(err.shape[-1]):
        col = segment_color(k, robot.colors)
        med = np.median(err[:, :, k], axis=1)
        lines += ax.plot(values, med, "o-", color=col, ms=3.5, label=f"segment {k + 1}")
        if band:
            lo, hi = np.percentile(err[:, :, k], [25, 75], axis=1)
            ax.fill_between(values, lo, hi, color=col, alpha=0.15, lw=0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("model orientation error [deg]")
    if log:
        ax.set_yscale("log")
    ax.legend(fontsize=8)
    return lines


def plot_neglected_moments(ax, base_moments, robot: Robot | None = None):
    """How large the neglected moments are: ratio to the simulated in-plane one, per segment.

    ``base_moments`` ``(n, n_seg, 3)`` [N m] (``SettleResult.base_moments`` stacked over
    configurations): in-plane bending, out-of-plane bending, torsion at each segment base.
    Box plots of ``|out-of-plane| / |in-plane|`` and ``|torsion| / |in-plane|``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    base_moments : array_like, shape (n, n_seg, 3)
        Moments [N m].
    robot : snakelab.robot.Robot or None
        For the colours.

    Returns
    -------
    dict
        What ``ax.boxplot`` returns.
    """
    robot = Robot() if robot is None else robot
    m = np.abs(np.asarray(base_moments, dtype=float))
    ratio = m[..., 1:] / np.maximum(m[..., :1], 1e-12)
    n_seg = m.shape[1]
    data, pos, colors = [], [], []
    for k in range(n_seg):
        for j in range(2):
            data.append(ratio[:, k, j])
            pos.append(k * 3 + j)
            colors.append(segment_color(k, robot.colors))
    parts = ax.boxplot(data, positions=pos, widths=0.7, patch_artist=True, showfliers=False)
    for patch, col, j in zip(parts["boxes"], colors, [0, 1] * n_seg, strict=True):
        patch.set_facecolor(col)
        patch.set_alpha(0.8 if j == 0 else 0.35)
    ax.set_xticks([k * 3 + 0.5 for k in range(n_seg)], [f"segment {k + 1}" for k in range(n_seg)])
    ax.set_ylabel("neglected / simulated moment [-]")
    ax.set_title("out-of-plane bending (dark) and torsion (light) at each segment base",
                 fontsize=9)
    return parts


def mask_shift_image(masks_commanded, masks_true) -> np.ndarray:
    """Where the robot moved in one camera, as an RGB image.

    Pixels covered only by the commanded shape are red, only by the true shape blue, by
    both grey, by neither white.

    Parameters
    ----------
    masks_commanded, masks_true : array_like, shape (n_seg, H, W), bool
        The two renders' masks.

    Returns
    -------
    numpy.ndarray, shape (H, W, 3), float
        RGB in ``[0, 1]``.

    Examples
    --------
    >>> a = np.zeros((1, 1, 2), bool); a[0, 0, 0] = True
    >>> mask_shift_image(a, a[:, :, ::-1])[0].tolist()
    [[0.85, 0.15, 0.15], [0.15, 0.35, 0.9]]
    """
    c = np.asarray(masks_commanded, bool).any(axis=0)
    t = np.asarray(masks_true, bool).any(axis=0)
    img = np.ones(c.shape + (3,))
    img[c & t] = (0.55, 0.55, 0.55)
    img[c & ~t] = (0.85, 0.15, 0.15)
    img[t & ~c] = (0.15, 0.35, 0.9)
    return img


def plot_mask_shift(ax, frame_commanded, frame_true, *, camera: str = "left", crop=None,
                    title=None):
    """``mask_shift_image`` of one camera on ``ax``, in pixels.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    frame_commanded, frame_true : snakelab.render.StereoFrame
        The two renders.
    camera : {"left", "right"}
        Which camera.
    crop : sequence of 4 int or None
        ``(x0, y0, x1, y1)`` (half-open) pixel window.
    title : str or None
        Axes title.

    Returns
    -------
    int
        Pixels covered by exactly one of the two shapes (the robot moved there).

    Raises
    ------
    ValueError
        On an unknown camera or a bad crop.
    """
    if camera not in ("left", "right"):
        raise ValueError(f"camera must be 'left' or 'right', got {camera!r}")
    name = f"masks_{camera}"
    commanded, true = getattr(frame_commanded, name), getattr(frame_true, name)
    show_image(ax, mask_shift_image(commanded, true), crop=crop, bgr=False)
    ax.set_title(title or f"{camera}: commanded only (red), true only (blue)", fontsize=9)
    return int(np.sum(np.any(commanded, axis=0) ^ np.any(true, axis=0)))  # pixels that moved
