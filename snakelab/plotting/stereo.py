"""Figures of chapter 02 (synthetic stereo views): the rig in 3D, stereo pairs, masks, coverage.

Every function draws on given axes (or makes a figure) and returns what it drew; 3D
axes are in millimetres, images in pixels. Images are BGR (OpenCV) and shown as RGB.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..camera import StereoRig
from ..render import StereoFrame
from ..robot import Robot, RobotShape
from ..style import bgr_to_rgb01

MM = 1000.0


def plot_rig_3d(ax, rig: StereoRig, robot: Robot | None = None, shapes=(), *,
                frustum_depth: float = 0.06, cameras: bool = True, legend: bool = True):
    """The two cameras (frusta, optical axes) and robot shapes in the base frame, 3D ``ax`` [mm].

    ``shapes``: RobotShape(s) of single configurations, drawn as backbone polylines with
    their disk centres, coloured per segment (the first opaque, the others faded), on
    the grey mount. ``cameras=False`` leaves the cameras out and zooms on the robot.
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


def show_image(ax, image_bgr, title=None, *, crop=None):
    """A BGR image on ``ax`` (as RGB), pixel axes; ``crop`` = (u0, u1, v0, v1) px."""
    ax.imshow(np.asarray(image_bgr)[..., ::-1], interpolation="nearest")
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    ax.grid(False)
    if title:
        ax.set_title(title)
    if crop is not None:
        ax.set_xlim(crop[0], crop[1])
        ax.set_ylim(crop[3], crop[2])
    return ax


def mask_image(masks, robot: Robot | None = None, background=(255, 255, 255)) -> np.ndarray:
    """A BGR image showing each segment's mask ``(n_seg, H, W)`` in its marker colour."""
    robot = Robot(n_segments=masks.shape[0]) if robot is None else robot
    img = np.empty(masks.shape[1:] + (3,), np.uint8)
    img[:] = background
    for k in range(masks.shape[0]):
        img[masks[k]] = robot.colors[k]
    return img


def show_stereo_pair(frame: StereoFrame, axes=None, *, crop=None,
                     titles=("left camera", "right camera")):
    """Left and right images of ``frame`` side by side; ``crop`` = (u0, u1, v0, v1) px."""
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
    for ax, img, title in zip(axes, (frame.left, frame.right), titles, strict=True):
        show_image(ax, img, title, crop=crop)
    return axes


def show_masks(frame: StereoFrame, robot: Robot | None = None, axes=None, *, crop=None,
               titles=("left masks", "right masks")):
    """The ground-truth masks of both cameras, each segment in its marker colour."""
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
    for ax, m, title in zip(axes, (frame.masks_left, frame.masks_right), titles, strict=True):
        show_image(ax, mask_image(m, robot), title, crop=crop)
    return axes


def robot_crop(frames, pad: int = 25, min_aspect: float = 0.75) -> tuple[int, int, int, int]:
    """A common ``(u0, u1, v0, v1)`` box around every mask of ``frames`` (both cameras),
    widened (or heightened) to a width / height ratio of at least ``min_aspect``
    (at most ``1 / min_aspect``)."""
    frames = [frames] if isinstance(frames, StereoFrame) else list(frames)
    any_mask = np.zeros(frames[0].masks_left.shape[1:], bool)
    for f in frames:
        any_mask |= f.masks_left.any(0) | f.masks_right.any(0)
    h, w = any_mask.shape
    if not any_mask.any():
        return (0, w - 1, 0, h - 1)
    v, u = np.nonzero(any_mask)
    u0, u1, v0, v1 = u.min() - pad, u.max() + pad, v.min() - pad, v.max() + pad
    bw, bh = u1 - u0, v1 - v0
    if bw < min_aspect * bh:
        grow = (min_aspect * bh - bw) / 2
        u0, u1 = u0 - grow, u1 + grow
    elif bh < min_aspect * bw:
        grow = (min_aspect * bw - bh) / 2
        v0, v1 = v0 - grow, v1 + grow
    return (max(int(u0), 0), min(int(u1), w - 1), max(int(v0), 0), min(int(v1), h - 1))


def image_grid(images, titles=None, *, crop=None, row_titles=None, panel_height: float = 2.8):
    """A figure of BGR images (a list of rows), sized to the crop's aspect; returns (fig, axes).

    Only the outer panels carry pixel labels; ``titles`` is a list of rows of titles
    (or ``None``), ``row_titles`` one label per row.
    """
    rows = [list(r) for r in images]
    n_row, n_col = len(rows), max(len(r) for r in rows)
    h, w = rows[0][0].shape[:2]
    box = (0, w - 1, 0, h - 1) if crop is None else crop
    aspect = (box[1] - box[0]) / max(box[3] - box[2], 1)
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
            axes[r, 0].set_ylabel(f"{row_titles[r]}\nv [px]")
    return fig, axes


def stereo_grid(frames, robot: Robot | None = None, *, masks: bool = False, row_titles=None,
                crop="auto", panel_height: float = 2.8):
    """One row per frame: left, right (and with ``masks`` their masks); returns (fig, axes)."""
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
    """Projected disk centres of many configurations over the image rectangle of one camera."""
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
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    ax.set_title(f"{camera} camera: disk centres")
    return ax


def plot_visibility(ax, visibility, robot: Robot | None = None, *, camera: int = 0, bins: int = 40):
    """Histograms of the visible pixel count of each segment (``visibility`` ``(n, 2, n_seg)``)."""
    vis = np.asarray(visibility)[:, camera]
    robot = Robot(n_segments=vis.shape[1]) if robot is None else robot
    edges = np.linspace(0, vis.max() * 1.02 + 1, bins + 1)
    for k in range(vis.shape[1]):
        ax.hist(vis[:, k], bins=edges, histtype="step", lw=1.5, color=bgr_to_rgb01(robot.colors[k]),
                label=f"segment {k + 1}")
    ax.set_xlabel(f"visible pixels ({'left' if camera == 0 else 'right'} camera)")
    ax.set_ylabel("frames")
    ax.legend()
    return ax
