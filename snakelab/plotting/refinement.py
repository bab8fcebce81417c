"""Figures of chapter 11 (calibrated refinement): the model's outline points over segment edges.

``plot_outline_fit`` draws one camera image, the Sobel edge pixels of every segment's mask
and the projected outline points (``snakelab.refinement.outline_points``) of one or more
configurations of the chain, zoomed to the edges; axes in pixels.
"""

from __future__ import annotations

import numpy as np

from ..camera import StereoRig
from ..refinement import outline_points
from ..robot import Robot
from .images import show_image

__all__ = ["OUTLINE_COLORS", "plot_outline_fit"]

OUTLINE_COLORS = ("cyan", "yellow", "magenta", "white")
"""Marker colours of the configurations, in order; with a black rim they stand out on every
segment marker colour (red, green, blue) and on the background."""


def plot_outline_fit(ax, image, edges, robot: Robot, rig: StereoRig, configs: dict, *,
                     camera: int = 0, pad: int = 15, title: str | None = None):
    """Projected outline points of configurations over one image's segment edges.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    image : numpy.ndarray, shape (H, W, 3)
        The camera's BGR image.
    edges : sequence of numpy.ndarray, shape (n_k, 2)
        Edge pixels ``(x, y)`` of each segment's mask in this camera
        (``ColorSegmenter.segment_edges(image).points``).
    robot : snakelab.robot.Robot
        The geometry.
    rig : snakelab.camera.StereoRig
        The rig, its world frame the robot's base frame.
    configs : dict of str to array_like, shape (n_seg, 2)
        Legend label to ``[theta_L, delta]`` rows [rad]; drawn in ``OUTLINE_COLORS`` order.
    camera : int
        0 for the left camera, 1 for the right.
    pad : int
        Pixels of margin around the edges and points.
    title : str or None
        Axes title.

    Returns
    -------
    dict of str to numpy.ndarray, shape (n_points, 2)
        The finite outline points drawn per label [px].

    Raises
    ------
    ValueError
        ``camera`` not 0 or 1, more configurations than colours, or no edge pixels.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> from snakelab.render import render_stereo
    >>> robot, rig = Robot(), StereoRig.default()
    >>> cfg = np.tile([np.pi / 2, 0.3], (3, 1))
    >>> frame = render_stereo(robot, rig, cfg[None])[0]
    >>> edges = [np.argwhere(m)[:, ::-1] for m in frame.masks_left]
    >>> fig, ax = plt.subplots()
    >>> drawn = plot_outline_fit(ax, frame.left, edges, robot, rig, {"truth": cfg})
    >>> drawn["truth"].shape[1], ax.get_xlabel()
    (2, 'x [px]')
    >>> plt.close(fig)
    """
    if camera not in (0, 1):
        raise ValueError(f"camera must be 0 (left) or 1 (right), got {camera!r}")
    if len(configs) > len(OUTLINE_COLORS):
        raise ValueError(f"configs: at most {len(OUTLINE_COLORS)} configurations, got {len(configs)}")
    pts = [np.asarray(e, dtype=float).reshape(-1, 2) for e in edges]
    if not any(len(p) for p in pts):
        raise ValueError("edges: no edge pixels in any segment")
    uvs = {label: outline_points(robot, rig, cfg)[camera].reshape(-1, 2) for label, cfg in configs.items()}
    uvs = {label: uv[np.isfinite(uv).all(axis=1)] for label, uv in uvs.items()}
    allp = np.vstack(pts + list(uvs.values()))
    x0, y0 = np.floor(allp.min(axis=0)).astype(int) - pad
    x1, y1 = np.ceil(allp.max(axis=0)).astype(int) + pad + 1
    h, w = image.shape[:2]
    show_image(ax, image, title, crop=(max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)))
    for k, p in enumerate(pts):
        ax.plot(p[:, 0], p[:, 1], ".", ms=1.5, color="black", label="segment edges" if k == 0 else None)
    for (label, uv), colour in zip(uvs.items(), OUTLINE_COLORS[:len(uvs)], strict=True):
        ax.plot(uv[:, 0], uv[:, 1], "o", ms=4, color=colour, mec="black", mew=0.6, label=label)
    ax.set_xlabel("x [px]")
    ax.set_ylabel("y [px]")
    ax.legend(loc="best", fontsize="small", framealpha=0.85)
    return uvs
