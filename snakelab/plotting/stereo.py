"""Figures of chapter 02 (synthetic stereo views): the rig in 3D, stereo pairs, masks, coverage.

Every function draws on given axes (or makes a figure) and returns what it drew; 3D
axes are in millimetres, images in pixels. Images are BGR (OpenCV) and shown as RGB by
``plotting.images.show_image``; crops are ``(x0, y0, x1, y1)``, half-open.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .._checks import check_int_range
from ..camera import StereoRig
from ..render import StereoFrame
from ..robot import Robot, RobotShape
from ..style import bgr_to_rgb01
from .images import mask_box, show_image

__all__ = ["MM", "image_grid", "mask_image", "mask_pieces", "plot_image_coverage", "plot_rig_3d",
           "plot_visibility", "robot_crop", "show_masks", "show_stereo_pair", "stereo_grid"]

MM = 1000.0
"""Metres to millimetres."""


def plot_rig_3d(ax, rig: StereoRig, robot: Robot | None = None, shapes=(), *,
                frustum_depth: float = 0.06, cameras: bool = True, legend: bool = True):
    """The two cameras (frusta, optical axes) and robot shapes in the base frame [mm].

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
        A 3D axes.
    rig : snakelab.camera.StereoRig
        The cameras.
    robot : snakelab.robot.Robot or None
        For the colours and length (default ``Robot()``).
    shapes : RobotShape or sequence of RobotShape
        Single configurations, drawn as backbone polylines with their disk centres,
        coloured per segment (the first opaque, the others faded), on the grey mount.
    frustum_depth : float
        Length of the drawn frusta [m].
    cameras : bool
        False leaves the cameras out and zooms on the robot.
    legend : bool
        Draw a legend.

    Returns
    -------
    mpl_toolkits.mplot3d.Axes3D
        ``ax``.
    """
    robot = Robot() if robot is None else robot
    if isinstance(shapes, RobotShape):
        shapes = [shapes]
    pts = [np.zeros(3), [0.0, 0.0, robot.total_length * MM]]
    if cameras:
        for cam, name, color in ((rig.left, "left", "tab:blue"), (rig.right, "right", "tab:orange")):
            f = cam.frustum(frustum_depth) * MM
            c, corners = f[0], f[1:]
            for p in corners:
                ax.plot(*np.stack([c, p]).T, color=color, lw=0.8)
            loop = np.vstack([corners, corners[:1]])
            ax.plot(*loop.T, color=color, lw=1.2, label=f"{name} camera")
            end = c + cam.optical_axis * np.linalg.norm(cam.center) * MM
            ax.plot(*np.stack([c, end]).T, color=color, lw=0.6, ls="--")
            pts += [c]
    for j, shape in enumerate(shapes):
        alpha = 1.0 if j == 0 else 0.45
        centers = np.asarray(shape.disk_centers) * MM
        base = np.asarray(shape.base_position).reshape(3) * MM
        ax.plot(*np.stack([base, base - [0, 0, 25.0]]).T, color="0.35", lw=5, alpha=alpha)
        prev = base
        for k in range(centers.shape[0]):
            col = bgr_to_rgb01(robot.colors[k])
            ax.plot(*np.vstack([prev, centers[k]]).T, color=col, lw=2, alpha=alpha)
            ax.scatter(*centers[k].T, color=col, s=14, alpha=alpha, depthshade=False,
                       label=f"segment {k + 1}" if j == 0 else None)
            prev = centers[k, -1]
        pts += list(centers.reshape(-1, 3))
    pts = np.array(pts, dtype=float)
    mid = (pts.max(0) + pts.min(0)) / 2
    half = (pts.max(0) - pts.min(0)).max() / 2 + (20 if cameras else 8)
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    if legend:
        ax.legend(loc="upper left", fontsize=8)
    return ax


def mask_pieces(mask, min_area: int = 5) -> int:
    """How many separate pieces a segment's mask falls into (8-connected, ignoring specks).

    One piece: the segment is seen whole; more: something in front of it (another segment,
    an instrument) cuts it apart.

    Parameters
    ----------
    mask : array_like, shape (H, W), bool
        One segment's mask.
    min_area : int
        Smallest piece counted [px] (rendering specks are smaller).

    Returns
    -------
    int
        The number of pieces of at least ``min_area`` pixels.

    Examples
    --------
    >>> m = np.zeros((10, 20), bool)
    >>> m[2:8, 1:6] = m[2:8, 10:18] = True
    >>> m[0, 19] = True                      # a one-pixel speck
    >>> mask_pieces(m)
    2
    """
    import cv2

    n, _, stats, _ = cv2.connectedComponentsWithStats(np.asarray(mask, dtype=np.uint8), connectivity=8)
    return int(np.sum(stats[1:, cv2.CC_STAT_AREA] >= min_area))


def mask_image(masks, robot: Robot | None = None, background=(255, 255, 255)) -> np.ndarray:
    """A BGR image showing each segment's mask in its marker colour.

    Parameters
    ----------
    masks : array_like, shape (n_seg, H, W), bool
        Ground-truth or segmenter masks.
    robot : snakelab.robot.Robot or None
        For the colours (default ``Robot(n_segments=n_seg)``).
    background : tuple of int
        BGR colour of the other pixels.

    Returns
    -------
    numpy.ndarray, shape (H, W, 3), uint8
        BGR image (later segments painted over earlier ones).

    Examples
    --------
    >>> m = np.zeros((1, 2, 2), bool); m[0, 0, 0] = True
    >>> mask_image(m)[0, 0].tolist(), mask_image(m)[1, 1].tolist()
    ([40, 40, 230], [255, 255, 255])
    """
    masks = np.asarray(masks, dtype=bool)
    robot = Robot(n_segments=masks.shape[0]) if robot is None else robot
    img = np.empty(masks.shape[1:] + (3,), np.uint8)
    img[:] = background
    for k in range(masks.shape[0]):
        img[masks[k]] = robot.colors[k]
    return img


def show_stereo_pair(frame: StereoFrame, axes=None, *, crop=None,
                     titles=("left camera", "right camera")):
    """Left and right images of ``frame`` side by side.

    Parameters
    ----------
    frame : snakelab.render.StereoFrame
        The frame.
    axes : sequence of 2 matplotlib.axes.Axes or None
        Where to draw (default: a new figure).
    crop : sequence of 4 int or None
        ``(x0, y0, x1, y1)`` (half-open) pixel window.
    titles : tuple of str
        Panel titles.

    Returns
    -------
    sequence of matplotlib.axes.Axes
        The two axes.
    """
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
    for ax, img, title in zip(axes, (frame.left, frame.right), titles, strict=True):
        show_image(ax, img, title, crop=crop)
    return axes


def show_masks(frame: StereoFrame, robot: Robot | None = None, axes=None, *, crop=None,
               titles=("left masks", "right masks")):
    """The ground-truth masks of both cameras, each segment in its marker colour.

    Parameters
    ----------
    frame : snakelab.render.StereoFrame
        The frame.
    robot : snakelab.robot.Robot or None
        For the colours.
    axes : sequence of 2 matplotlib.axes.Axes or None
        Where to draw (default: a new figure).
    crop : sequence of 4 int or None
        ``(x0, y0, x1, y1)`` (half-open) pixel window.
    titles : tuple of str
        Panel titles.

    Returns
    -------
    sequence of matplotlib.axes.Axes
        The two axes.
    """
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
    for ax, m, title in zip(axes, (frame.masks_left, frame.masks_right), titles, strict=True):
        show_image(ax, mask_image(m, robot), title, crop=crop)
    return axes


def robot_crop(frames, pad: int = 25, min_aspect: float = 0.75) -> tuple[int, int, int, int]:
    """A common box around every mask of ``frames`` (both cameras).

    Parameters
    ----------
    frames : StereoFrame or sequence of StereoFrame
        The frames.
    pad : int
        Pixels added on every side.
    min_aspect : float
        The box is widened (or heightened) to a width / height ratio in
        ``[min_aspect, 1 / min_aspect]``.

    Returns
    -------
    tuple of int
        ``(x0, y0, x1, y1)`` half-open, inside the image (the whole image if no mask has
        a pixel).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> m = np.zeros((1, 100, 200), bool); m[0, 40:60, 50:150] = True
    >>> robot_crop(SimpleNamespace(masks_left=m, masks_right=m), pad=0)
    (50, 12, 150, 88)
    """
    frames = [frames] if hasattr(frames, "masks_left") else list(frames)
    masks = np.stack([np.concatenate([f.masks_left, f.masks_right]) for f in frames])
    box = mask_box(masks, pad, min_aspect=min_aspect)
    h, w = masks.shape[-2:]
    return (0, 0, w, h) if box is None else box


def image_grid(images, titles=None, *, crop=None, row_titles=None, panel_height: float = 2.8):
    """A figure of BGR images (a list of rows), sized to the crop's aspect.

    Only the outer panels carry pixel labels.

    Parameters
    ----------
    images : sequence of sequence of numpy.ndarray
        Rows of BGR images of one size.
    titles : sequence of sequence of str or None
        Rows of panel titles.
    crop : sequence of 4 int or None
        ``(x0, y0, x1, y1)`` (half-open) pixel window of every panel.
    row_titles : sequence of str or None
        One label per row.
    panel_height : float
        Panel height [inch].

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    axes : numpy.ndarray of matplotlib.axes.Axes
        ``(n_rows, n_cols)``; unused panels are switched off.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> img = np.zeros((40, 60, 3), np.uint8)
    >>> fig, axes = image_grid([[img, img], [img]], crop=(10, 0, 50, 20))
    >>> axes.shape, axes[1, 1].axison
    ((2, 2), False)
    >>> plt.close(fig)
    """
    rows = [list(r) for r in images]
    n_row, n_col = len(rows), max(len(r) for r in rows)
    h, w = rows[0][0].shape[:2]
    box = (0, 0, w, h) if crop is None else crop
    aspect = (box[2] - box[0]) / max(box[3] - box[1], 1)
    fig, axes = plt.subplots(n_row, n_col, squeeze=False, constrained_layout=True,
                             figsize=(n_col * panel_height * aspect + 0.9, n_row * panel_height + 0.5))
    for r, row in enumerate(rows):
        for c in range(n_col):
            ax = axes[r, c]
            if c >= len(row):
                ax.set_axis_off()
                continue
            title = titles[r][c] if titles is not None else None
            show_image(ax, row[c], title, crop=box)
            if c > 0:
                ax.set_ylabel("")
                ax.tick_params(labelleft=False)
            if r < n_row - 1:
                ax.set_xlabel("")
                ax.tick_params(labelbottom=False)
        if row_titles is not None:
            axes[r, 0].set_ylabel(f"{row_titles[r]}\ny [px]")
    return fig, axes


def stereo_grid(frames, robot: Robot | None = None, *, masks: bool = False, row_titles=None,
                crop="auto", panel_height: float = 2.8):
    """One row per frame: left, right (and with ``masks`` their masks).

    Parameters
    ----------
    frames : sequence of StereoFrame
        The frames.
    robot : snakelab.robot.Robot or None
        For the mask colours.
    masks : bool
        Also show the ground-truth masks.
    row_titles : sequence of str or None
        One label per row.
    crop : "auto", sequence of 4 int or None
        ``(x0, y0, x1, y1)``; "auto": ``robot_crop(frames)``; None: the whole image.
    panel_height : float
        Panel height [inch].

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    axes : numpy.ndarray of matplotlib.axes.Axes
        ``(n_frames, 2 or 4)``.
    """
    frames = list(frames)
    box = robot_crop(frames) if isinstance(crop, str) and crop == "auto" else crop
    rows, titles = [], []
    for f in frames:
        row = [f.left, f.right]
        names = ["left camera", "right camera"]
        if masks:
            row += [mask_image(f.masks_left, robot), mask_image(f.masks_right, robot)]
            names += ["left masks", "right masks"]
        rows.append(row)
        titles.append(names if not titles else [None] * len(names))
    return image_grid(rows, titles, crop=box, row_titles=row_titles, panel_height=panel_height)


def plot_image_coverage(ax, rig: StereoRig, robot: Robot, configs, *, camera: str = "left",
                        max_points: int = 20000, label=None, color=None):
    """Projected disk centres of many configurations over the image rectangle of one camera.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    rig : snakelab.camera.StereoRig
        The cameras.
    robot : snakelab.robot.Robot
        The robot.
    configs : array_like, shape (n, n_seg, 2)
        Configurations [rad].
    camera : {"left", "right"}
        Which camera.
    max_points : int
        Most points drawn, in ``[1, 10**7]``.
    label : str or None
        Legend label of the points (None: no legend entry).
    color : color or None
        Any matplotlib colour of the points (None: the next colour of the axes' cycle).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.

    Raises
    ------
    ValueError
        On an unknown camera or a bad ``max_points``.
    """
    if camera not in ("left", "right"):
        raise ValueError(f"camera must be 'left' or 'right', got {camera!r}")
    max_points = check_int_range(max_points, "max_points", 1, 10**7)
    cam = rig.left if camera == "left" else rig.right
    uv = cam.project(robot.shape(configs).disk_centers).reshape(-1, 2)
    if len(uv) > max_points:
        uv = uv[np.linspace(0, len(uv) - 1, max_points).astype(int)]
    w, h = cam.image_size
    ax.scatter(uv[:, 0], uv[:, 1], s=1, alpha=0.3, lw=0, color=color, label=label, rasterized=True)
    ax.plot([-0.5, w - 0.5, w - 0.5, -0.5, -0.5], [-0.5, -0.5, h - 0.5, h - 0.5, -0.5], color="k", lw=1)
    ax.set_xlim(-20, w + 20)
    ax.set_ylim(h + 20, -20)
    ax.set_aspect("equal")
    ax.set_xlabel("x [px]")
    ax.set_ylabel("y [px]")
    ax.set_title(f"{camera} camera: disk centres")
    return ax


def plot_visibility(ax, visibility, robot: Robot | None = None, *, camera: int = 0, bins: int = 40,
                    title: str | None = None):
    """Histograms of the visible pixel count of each segment.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    visibility : array_like, shape (n, 2, n_seg)
        Visible pixels per frame, camera and segment (``Dataset.visibility``).
    robot : snakelab.robot.Robot or None
        For the colours.
    camera : int
        0 (left) or 1 (right).
    bins : int
        Histogram bins, in ``[1, 10000]``.
    title : str or None
        Axes title (default: which camera).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.

    Raises
    ------
    ValueError
        On a bad camera or bin count.
    """
    if camera not in (0, 1):
        raise ValueError(f"camera must be 0 (left) or 1 (right), got {camera!r}")
    bins = check_int_range(bins, "bins", 1, 10_000)
    vis = np.asarray(visibility)[:, camera]
    robot = Robot(n_segments=vis.shape[1]) if robot is None else robot
    edges = np.linspace(0, vis.max() * 1.02 + 1, bins + 1)
    for k in range(vis.shape[1]):
        ax.hist(vis[:, k], bins=edges, histtype="step", lw=1.5, color=bgr_to_rgb01(robot.colors[k]),
                label=f"segment {k + 1}")
    name = "left" if camera == 0 else "right"
    ax.set_xlabel(f"visible pixels ({name} camera)")
    ax.set_ylabel("frames")
    ax.set_title(f"{name} camera" if title is None else title)
    ax.legend()
    return ax
