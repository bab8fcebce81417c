"""Figures of the kinematics chapter (notebook 01): the robot in 3D, joint space, Euler folds.

``draw_robot`` draws one configuration on a 3D ``Axes`` (each segment's backbone in its
marker colour, the spacer disks as circles, every end-disk frame as an RGB triad, equal
aspect, millimetres); ``plot_robot`` makes a figure of several configurations;
``plot_backbone_lengths`` shows the secondary-backbone lengths against an angle;
``plot_euler_fold`` compares recovered Euler angles with the true ones (where the
paper's arcsin form folds); ``robot_explorer`` is an ipywidgets slider explorer (a
``plotting.explorers.Explorer``) that shows its first frame where widgets cannot run.
Inputs are in metres and radians; axes show mm and deg.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .._checks import check_int_range
from ..style import segment_color

__all__ = ["MM", "TRIAD_COLORS", "config_title", "draw_frame", "draw_robot", "new_3d_axes",
           "plot_backbone_lengths", "plot_euler_fold", "plot_robot", "robot_explorer",
           "set_equal_aspect"]

MM = 1e3
"""Metres to millimetres."""

TRIAD_COLORS = ("#b2182b", "#1b7837", "#2166ac")
"""Colours of a frame's x, y and z axes (RGB triad)."""

_BASE_GREY = (0.45, 0.45, 0.45)


def new_3d_axes(fig=None, position=111, *, elev=22.0, azim=-58.0):
    """A 3D axes on a figure.

    Parameters
    ----------
    fig : matplotlib.figure.Figure or None
        The figure (a new one if None).
    position : int or tuple of int
        Subplot position (``111`` or ``(rows, cols, index)``).
    elev, azim : float
        View angles [deg].

    Returns
    -------
    mpl_toolkits.mplot3d.Axes3D
        The axes.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> ax = new_3d_axes()
    >>> ax.name
    '3d'
    >>> plt.close(ax.figure)
    """
    fig = plt.figure(figsize=(5.0, 5.0)) if fig is None else fig
    if isinstance(position, tuple):
        ax = fig.add_subplot(*position, projection="3d")
    else:
        ax = fig.add_subplot(position, projection="3d")
    ax.view_init(elev=elev, azim=azim)
    return ax


def set_equal_aspect(ax, points, margin=0.08):
    """Cubic limits around points and a 1:1:1 box.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
        The axes.
    points : array_like, shape (n, 3)
        Points in plot units.
    margin : float
        Fraction added to the half side.

    Returns
    -------
    mpl_toolkits.mplot3d.Axes3D
        ``ax``.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    center, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1e-9) * (1 + margin)
    ax.set_xlim(center[0] - half, center[0] + half)
    ax.set_ylim(center[1] - half, center[1] + half)
    ax.set_zlim(center[2] - half, center[2] + half)
    ax.set_box_aspect((1, 1, 1))
    return ax


def draw_frame(ax, origin, R, length, *, label=None, linewidth=1.4):
    """An RGB triad of arrows: the columns of a rotation drawn from a point.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
        The axes.
    origin : array_like, shape (3,)
        Start of the arrows (plot units).
    R : array_like, shape (3, 3)
        Its columns are the x (red), y (green), z (blue) arrows.
    length : float
        Arrow length (plot units).
    label : str or None
        Text at the x arrow's tip.
    linewidth : float
        Arrow width.

    Returns
    -------
    mpl_toolkits.mplot3d.art3d.Line3DCollection
        The arrows.
    """
    origin = np.asarray(origin, dtype=float)
    R = np.asarray(R, dtype=float)
    arrows = ax.quiver(*np.repeat(origin[:, None], 3, axis=1), *(length * R),
                       colors=TRIAD_COLORS, linewidths=linewidth, arrow_length_ratio=0.25)
    if label:
        ax.text(*(origin + 1.3 * length * R[:, 0]), label, fontsize=8, color=TRIAD_COLORS[0])
    return arrows


def _circle(center, frame, radius, n=32):
    t = np.linspace(0, 2 * np.pi, n)
    return (center[None, :] + radius * (np.cos(t)[:, None] * frame[:, 0]
                                        + np.sin(t)[:, None] * frame[:, 1]))


def draw_robot(ax, robot, config, *, n_arc=40, disks=True, frames=True, base_frame=True,
               frame_length=None, legend=False, equal_aspect=True, alpha=1.0):
    """Draw a robot in one configuration on a 3D axes (mm).

    The backbone of segment ``k`` in ``segment_color(k, robot.colors)``, its disks as
    circles of ``robot.disk_radius``, each end disk's frame ``R^0_k`` as an RGB triad
    (x red, y green, z blue), the base frame ``{0}`` likewise.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
        The axes.
    robot : snakelab.robot.Robot
        The robot.
    config : array_like, shape (n_seg, 2)
        ``[theta_L, delta]`` rows [rad].
    n_arc : int
        Points along each backbone, in ``[2, 10000]``.
    disks, frames, base_frame, legend, equal_aspect : bool
        What to draw.
    frame_length : float or None
        Triad length [m] (default 40 % of the shortest segment).
    alpha : float
        Opacity.

    Returns
    -------
    snakelab.robot.RobotShape
        The shape drawn (disks).

    Raises
    ------
    ValueError
        If ``config`` is not one configuration or ``n_arc`` is out of range.

    Examples
    --------
    >>> from snakelab.robot import Robot
    >>> ax = new_3d_axes()
    >>> shape = draw_robot(ax, Robot(), np.tile([1.2, 0.4], (3, 1)))
    >>> shape.disk_centers.shape
    (3, 8, 3)
    >>> import matplotlib.pyplot as plt; plt.close(ax.figure)
    """
    n_arc = check_int_range(n_arc, "n_arc", 2, 10_000)
    config = robot.check_configs(config)
    if config.ndim != 2:
        raise ValueError(f"config must be one configuration (n_seg, 2), got shape {config.shape}")
    dense = robot.shape(config, s=np.linspace(0.0, 1.0, n_arc))
    shape = robot.shape(config)
    if frame_length is None:
        frame_length = 0.4 * min(robot.segment_lengths)
    points = [np.zeros((1, 3))]
    base_circle = _circle(np.zeros(3), np.eye(3), robot.disk_radius) * MM
    ax.plot(*base_circle.T, color=_BASE_GREY, linewidth=1.2, alpha=alpha)
    points.append(base_circle)
    for k in range(robot.n_segments):
        color = segment_color(k, robot.colors)
        arc = dense.disk_centers[k] * MM
        ax.plot(*arc.T, color=color, linewidth=3.0, alpha=alpha, label=f"segment {k + 1}")
        points.append(arc)
        if disks:
            for j in range(robot.n_disks):
                circ = _circle(shape.disk_centers[k, j], shape.disk_frames[k, j],
                               robot.disk_radius) * MM
                ax.plot(*circ.T, color=color, linewidth=0.9, alpha=0.45 * alpha)
                points.append(circ)
        if frames:
            draw_frame(ax, shape.end_positions[k] * MM, shape.end_rotations[k],
                       frame_length * MM, label=f"{{{k + 1}}}")
            points.append(shape.end_positions[k][None] * MM
                          + frame_length * MM * shape.end_rotations[k].T)
    if base_frame:
        draw_frame(ax, np.zeros(3), np.eye(3), frame_length * MM, label="{0}")
        points.append(frame_length * MM * np.eye(3))
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    if equal_aspect:
        set_equal_aspect(ax, np.vstack(points))
    if legend:
        ax.legend(loc="upper left", fontsize=8)
    return shape


def config_title(config) -> str:
    """Short title for a configuration: theta_L / delta of each segment in degrees.

    Parameters
    ----------
    config : array_like, shape (n_seg, 2)
        ``[theta_L, delta]`` rows [rad].

    Returns
    -------
    str
        One line per segment.

    Examples
    --------
    >>> print(config_title([[np.pi / 2, 0.0]]))
    1: θL=+90°, δ=+0°
    """
    config = np.asarray(config, dtype=float)
    return "\n".join(f"{k + 1}: θL={np.degrees(t):+.0f}°, δ={np.degrees(d):+.0f}°"
                     for k, (t, d) in enumerate(config))


def plot_robot(robot, configs, titles=None, *, ncols=None, size=4.2, **draw_kwargs):
    """One 3D panel per configuration.

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The robot.
    configs : array_like, shape (n, n_seg, 2) or (n_seg, 2)
        Configurations [rad].
    titles : sequence of str or None
        One per panel (default: the configuration in degrees).
    ncols : int or None
        Panels per row.
    size : float
        Panel size [inch].
    **draw_kwargs
        Passed to ``draw_robot``.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    configs = robot.check_configs(configs)
    configs = configs.reshape((-1,) + configs.shape[-2:])
    n = len(configs)
    ncols = min(n, 3 if n != 4 else 2) if ncols is None else ncols
    nrows = int(np.ceil(n / ncols))
    fig = plt.figure(figsize=(size * ncols, size * nrows + 0.6))
    for i, config in enumerate(configs):
        ax = new_3d_axes(fig, (nrows, ncols, i + 1))
        draw_robot(ax, robot, config, legend=(i == 0), **draw_kwargs)
        ax.set_title(titles[i] if titles is not None else config_title(config), fontsize=8)
    return fig


def plot_backbone_lengths(ax, angle, lengths, *, length=None,
                          xlabel="bending angle θ0 − θL [deg]", colors=None, legend=True):
    """Secondary-backbone lengths against an angle, in mm against degrees.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    angle : array_like, shape (n,)
        The angle [rad].
    lengths : array_like, shape (n, 3)
        ``L_1, L_2, L_3`` [m].
    length : float or None
        The primary backbone ``L`` [m], drawn dashed.
    xlabel : str
        Label of the angle axis.
    colors : sequence or None
        One colour per backbone.
    legend : bool
        Draw a legend.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.

    Raises
    ------
    ValueError
        If ``lengths`` does not match ``angle``.
    """
    angle = np.degrees(np.asarray(angle, dtype=float))
    lengths = np.asarray(lengths, dtype=float)
    if lengths.shape != angle.shape + (3,):
        raise ValueError(f"lengths must have shape {angle.shape + (3,)} to match angle, "
                         f"got {lengths.shape}")
    for i in range(3):
        kw = {} if colors is None else {"color": colors[i]}
        ax.plot(angle, lengths[:, i] * MM, label=f"$L_{i + 1}$", **kw)
    if length is not None:
        ax.axhline(length * MM, color="k", linestyle="--", linewidth=1, label="$L$")
    ax.set(xlabel=xlabel, ylabel="backbone length [mm]")
    if legend:
        ax.legend()
    return ax


def plot_euler_fold(ax, true_angle, recovered, *, name="α"):
    """Recovered angle vs true angle (both in rad, drawn in degrees).

    The zone ``|true| > 90 deg``, where arcsin folds, is shaded.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    true_angle : array_like, shape (n,)
        True angle [rad].
    recovered : dict
        ``{label: (n,) recovered angle [rad]}`` (e.g. the atan2 and the paper's arcsin form).
    name : str
        The angle's symbol.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    x = np.degrees(np.asarray(true_angle, dtype=float))
    for side in (-1, 1):
        ax.axvspan(90 * side, 180 * side, color="0.9", zorder=0)
    ax.plot(x, x, color="k", linewidth=0.8, linestyle=":", label="true")
    styles = ("-", "--", "-.", ":")
    for i, (label, values) in enumerate(recovered.items()):
        ax.plot(x, np.degrees(np.asarray(values, dtype=float)), linestyle=styles[i % 4],
                linewidth=2.2 - 0.5 * i, label=label)
    ax.set(xlabel=f"true {name} [deg]", ylabel=f"recovered {name} [deg]",
           xlim=(x.min(), x.max()), xticks=np.arange(-180, 181, 45),
           yticks=np.arange(-180, 181, 45))
    ax.text(135, -160, f"|{name}| > 90°:\narcsin folds", ha="center", fontsize=8)
    ax.legend(loc="upper left")
    return ax


def robot_explorer(robot, config=None, *, step_deg=1.0, continuous_update=False, dpi=90,
                   **draw_kwargs):
    """An ipywidgets explorer: sliders for ``theta_L`` and ``delta`` of every segment.

    Returns a ``plotting.explorers.Explorer`` (display it in a notebook): each slider change
    redraws the 3D view into an ``Image`` widget and lists the end-disk Euler angles; a
    static view of the notebook shows the initial configuration as a PNG. The figure goes
    to the ``Image`` widget, not through an ``Output`` widget: nbclient mirrors
    Output-widget content back to the kernel on the shell channel, which can deadlock a
    headless execution (jupyter/nbclient#312, jupyter/nbconvert#2029).

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The robot.
    config : array_like, shape (n_seg, 2), optional
        Initial configuration [rad] (default: straight).
    step_deg : float
        Slider step [deg].
    continuous_update : bool
        Redraw while a slider moves.
    dpi : int
        Resolution of the drawn image.
    **draw_kwargs
        Passed to ``draw_robot``.

    Returns
    -------
    snakelab.plotting.explorers.Explorer
        The explorer.

    Raises
    ------
    ValueError
        If ``config`` is not one configuration.

    Examples
    --------
    >>> from snakelab.robot import Robot
    >>> ex = robot_explorer(Robot(), np.radians([[60.0, 0.0], [70.0, 90.0], [80.0, 180.0]]))
    >>> ex.controls["theta_L1"].value, "e1 = [" in ex.text.value
    (60.0, True)
    """
    import ipywidgets as widgets  # optional at import time of the package

    from .explorers import Explorer

    if config is None:
        config = np.tile([np.pi / 2, 0.0], (robot.n_segments, 1))
    config = robot.check_configs(config)
    if config.ndim != 2:
        raise ValueError(f"config must be one configuration (n_seg, 2), got shape {config.shape}")
    sliders = {}
    for k in range(robot.n_segments):
        sliders[f"theta_L{k + 1}"] = widgets.FloatSlider(
            value=round(float(np.degrees(config[k, 0])), 6), min=-90.0, max=90.0,
            step=step_deg, description=f"θL{k + 1} [deg]", continuous_update=continuous_update)
        sliders[f"delta{k + 1}"] = widgets.FloatSlider(
            value=round(float(np.degrees(config[k, 1])), 6), min=-180.0, max=180.0,
            step=step_deg, description=f"δ{k + 1} [deg]", continuous_update=continuous_update)

    def draw(fig, **values):
        cfg = np.radians([[values[f"theta_L{k + 1}"], values[f"delta{k + 1}"]]
                          for k in range(robot.n_segments)])
        draw_robot(new_3d_axes(fig), robot, cfg, legend=True, **draw_kwargs)
        e = np.degrees(robot.euler_targets(cfg))
        return ("<pre>end-disk ZYX Euler angles e_k = [alpha, beta, gamma] [deg]\n"
                + "\n".join(f"e{k + 1} = [{a:+7.1f}, {b:+6.1f}, {g:+7.1f}]"
                             for k, (a, b, g) in enumerate(e)) + "</pre>")

    return Explorer(draw, sliders, title="robot explorer", figsize=(5.5, 5.5), dpi=dpi)
