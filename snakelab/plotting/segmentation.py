"""Figures of the segmentation chapter (notebook 03): CIELAB clusters, labels, masks and edges.

``plot_ab_clusters`` draws the K-means clustering in the (a, b) plane with the fitted
decision regions, the cluster centres and the marker colours; ``show_labels`` the label
image; ``show_mask_edges`` one binary mask with its Sobel edges in red;
``segmentation_figure`` puts these together as the paper's Fig. 3. Images go through
``plotting.images.show_image``; crops are ``(x0, y0, x1, y1)`` (``plotting.images.mask_box``).
"""

from __future__ import annotations

from types import MappingProxyType

import cv2
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

from .._checks import check_int_range
from ..style import bgr_to_rgb01
from .images import mask_box, show_image

__all__ = ["BACKGROUND_RGB", "MASK_ERROR_COLORS", "label_colormap", "plot_ab_clusters", "segmentation_figure",
           "show_labels", "show_mask_edges", "show_mask_errors"]

BACKGROUND_RGB = (0.15, 0.15, 0.15)
"""Colour of background pixels in label images."""


def _segment_rgb(segmenter, k):
    colors = getattr(segmenter, "segment_colors", None)
    if colors is not None:
        return bgr_to_rgb01(np.asarray(colors)[k])
    return plt.get_cmap("tab10")(k)[:3]


def label_colormap(segmenter) -> ListedColormap:
    """Colormap for label images: background dark grey, segment k in its marker colour.

    Parameters
    ----------
    segmenter : snakelab.segmentation.ColorSegmenter
        Fitted (its ``segment_colors``, or tab10 colours for a manual cluster choice).

    Returns
    -------
    matplotlib.colors.ListedColormap
        ``n_seg + 1`` colours, label 0 first.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> seg = SimpleNamespace(segment_colors=[(0, 0, 255)], n_segments_=1)
    >>> [float(c) for c in label_colormap(seg).colors[1]]
    [1.0, 0.0, 0.0]
    """
    return ListedColormap([BACKGROUND_RGB] + [_segment_rgb(segmenter, k)
                                              for k in range(segmenter.n_segments_)])


def show_labels(ax, labels, segmenter, title="K-means labels", crop=None):
    """Show a label image (0 background, k + 1 segment k) in the segments' marker colours.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    labels : array_like, shape (H, W), int
        From ``ColorSegmenter.predict``.
    segmenter : snakelab.segmentation.ColorSegmenter
        The fitted segmenter (for its colours).
    title : str
        Axes title.
    crop : sequence of 4 int or None
        ``(x0, y0, x1, y1)`` (half-open) pixel window to zoom into.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> from types import SimpleNamespace
    >>> seg = SimpleNamespace(segment_colors=[(0, 0, 255)], n_segments_=1)
    >>> fig, ax = plt.subplots()
    >>> _ = show_labels(ax, np.eye(4, dtype=np.uint8), seg, crop=(0, 0, 2, 2))
    >>> plt.close(fig)
    """
    return show_image(ax, np.asarray(labels), title, crop=crop, cmap=label_colormap(segmenter),
                      vmin=-0.5, vmax=segmenter.n_segments_ + 0.5)


def show_mask_edges(ax, mask, edge_points, title=None, crop=None):
    """A binary mask in white on black with its Sobel edge pixels painted red (pixel exact).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    mask : array_like, shape (H, W), bool
        One segment's mask.
    edge_points : array_like, shape (n, 2)
        Its edge pixels ``(x, y)``.
    title : str or None
        Axes title.
    crop : sequence of 4 int or None
        ``(x0, y0, x1, y1)`` (half-open) pixel window to zoom into.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> fig, ax = plt.subplots()
    >>> _ = show_mask_edges(ax, np.ones((3, 3), bool), [[1, 1]])
    >>> ax.get_images()[0].get_array()[1, 1].tolist()
    [0.9, 0.0, 0.0]
    >>> plt.close(fig)
    """
    rgb = np.repeat(np.asarray(mask, dtype=np.float64)[..., None], 3, axis=2)
    if len(edge_points):
        x, y = np.asarray(edge_points, dtype=np.intp).T
        rgb[y, x] = (0.9, 0.0, 0.0)
    return show_image(ax, rgb, title, crop=crop, bgr=False)


MASK_ERROR_COLORS = MappingProxyType({"predicted and true": (1.0, 1.0, 1.0),
                                      "predicted, not true": (1.0, 0.55, 0.0),
                                      "true, missed": (0.0, 0.8, 1.0), "neither": (0.0, 0.0, 0.0)})
"""The colours of ``show_mask_errors`` and their meaning (read-only)."""


def show_mask_errors(ax, pred, truth, title=None, crop=None, legend: bool = False):
    """Predicted vs true mask: agreement white, false positives orange, false negatives cyan.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    pred, truth : array_like, shape (H, W), bool
        Predicted and true mask.
    title : str or None
        Axes title.
    crop : sequence of 4 int or None
        ``(x0, y0, x1, y1)`` (half-open) pixel window to zoom into.
    legend : bool
        Add the key of the colours (``MASK_ERROR_COLORS``).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> fig, ax = plt.subplots()
    >>> _ = show_mask_errors(ax, np.eye(2, dtype=bool), np.ones((2, 2), bool), legend=True)
    >>> [t.get_text() for t in ax.get_legend().get_texts()][:2]
    ['predicted and true', 'predicted, not true']
    >>> ax.get_images()[0].get_array()[0, 1].tolist()    # a false negative
    [0.0, 0.8, 1.0]
    >>> plt.close(fig)
    """
    pred = np.asarray(pred, dtype=bool)
    truth = np.asarray(truth, dtype=bool)
    rgb = np.zeros(pred.shape + (3,))
    c = MASK_ERROR_COLORS
    rgb[pred & truth] = c["predicted and true"]
    rgb[pred & ~truth] = c["predicted, not true"]
    rgb[~pred & truth] = c["true, missed"]
    show_image(ax, rgb, title, crop=crop, bgr=False)
    if legend:
        from matplotlib.patches import Patch
        ax.legend([Patch(facecolor=v, edgecolor="0.5") for v in c.values()], list(c), fontsize=7,
                  loc="upper left", bbox_to_anchor=(1.02, 1.0), framealpha=0.9)
    return ax


def plot_ab_clusters(ax, image, segmenter, n_points=6000, rng=0, window=None):
    """The K-means clustering of ``image`` in the CIELAB (a, b) plane.

    Background: the fitted (a, b) -> label table (the decision regions); dots: a random
    sample of ``n_points`` pixels drawn in their own colour; crosses: the cluster centres
    (numbered by cluster index); circles: the marker colours (if given).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    image : numpy.ndarray, shape (H, W, 3), uint8
        BGR image (e.g. the fit frame).
    segmenter : snakelab.segmentation.ColorSegmenter
        Fitted.
    n_points : int
        Pixels drawn, in ``[1, 10**6]``.
    rng : int or numpy.random.Generator
        Seed of the pixel sample.
    window : sequence of 4 float or None
        ``(a0, b0, a1, b1)`` axis limits (the box convention of the package; default:
        around the data).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.

    Raises
    ------
    ValueError
        On a bad ``n_points``.
    """
    n_points = check_int_range(n_points, "n_points", 1, 10**6)
    rng = np.random.default_rng(rng)
    lab = cv2.cvtColor(image, cv2.COLOR_BGR2LAB).reshape(-1, 3)
    rgb = image.reshape(-1, 3)[:, ::-1] / 255.0
    # sample the robot's pixels as well as the background: half from coloured pixels
    chroma = np.hypot(lab[:, 1].astype(float) - 128, lab[:, 2].astype(float) - 128)
    colored = np.flatnonzero(chroma > 15)
    plain = np.flatnonzero(chroma <= 15)
    pick = np.concatenate([
        rng.choice(colored, min(n_points // 2, colored.size), replace=False),
        rng.choice(plain, min(n_points - min(n_points // 2, colored.size), plain.size),
                   replace=False)])
    ax.imshow(segmenter.label_lut_.T, origin="lower", extent=(-0.5, 255.5, -0.5, 255.5),
              cmap=label_colormap(segmenter), vmin=-0.5, vmax=segmenter.n_segments_ + 0.5,
              alpha=0.25, interpolation="nearest")
    ax.scatter(lab[pick, 1], lab[pick, 2], s=3, c=rgb[pick], linewidths=0)
    centers = segmenter.cluster_centers_
    ax.scatter(centers[:, 0], centers[:, 1], marker="x", s=60, c="k", label="cluster centres")
    for i, (a, b) in enumerate(centers):
        ax.annotate(str(i), (a, b), xytext=(4, 4), textcoords="offset points", fontsize=8)
    if np.all(np.isfinite(segmenter.segment_ab_)):
        for k, (a, b) in enumerate(segmenter.segment_ab_):
            ax.scatter([a], [b], s=220, facecolors="none", edgecolors="k", linewidths=2.5,
                       zorder=3, label="marker colours" if k == 0 else None)
            ax.scatter([a], [b], s=220, facecolors="none", edgecolors=[_segment_rgb(segmenter, k)],
                       linewidths=1.2, zorder=4)
    if window is None:
        pts = np.vstack([lab[pick, 1:], centers, np.nan_to_num(segmenter.segment_ab_, nan=128)])
        lo, hi = pts.min(0) - 10, pts.max(0) + 10
        window = (lo[0], lo[1], hi[0], hi[1])
    a0, b0, a1, b1 = window
    ax.set(xlim=(a0, a1), ylim=(b0, b1), aspect="equal",
           xlabel="a (CIELAB, 8-bit, 128 = neutral)", ylabel="b (CIELAB, 8-bit, 128 = neutral)",
           title="K-means in the (a, b) plane")
    ax.legend(loc="lower right", fontsize=8)
    return ax


def segmentation_figure(image, segmenter, titles=None, crop_pad=12):
    """The paper's Fig. 3: (a) K-means labels, (b)... one mask per segment with Sobel edges.

    Each mask panel is zoomed on the segment's bounding box grown by ``crop_pad`` pixels,
    the label panel on the robot's, grown by ``3 * crop_pad``.

    Parameters
    ----------
    image : numpy.ndarray, shape (H, W, 3), uint8
        BGR image.
    segmenter : snakelab.segmentation.ColorSegmenter
        Fitted.
    titles : sequence of str or None
        One title per mask panel.
    crop_pad : int
        Zoom margin [px].

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    labels = segmenter.predict(image)
    masks, edges = segmenter.masks_and_edges(image)
    n = segmenter.n_segments_
    fig, axes = plt.subplots(1, n + 1, figsize=(3.2 * (n + 1), 3.4))
    show_labels(axes[0], labels, segmenter, title="(a) K-means labels",
                crop=mask_box(labels > 0, 3 * crop_pad, square=True))
    for k in range(n):
        title = titles[k] if titles else f"({chr(ord('b') + k)}) segment {k + 1}"
        show_mask_edges(axes[k + 1], masks[k], edges[k], title=title,
                        crop=mask_box(masks[k], crop_pad, square=True))
    fig.tight_layout()
    return fig
