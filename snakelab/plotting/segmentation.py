"""Figures of the segmentation chapter (notebook 03): CIELAB clusters, labels, masks and edges.

``plot_ab_clusters`` draws the K-means clustering in the (a, b) plane with the fitted
decision regions, the cluster centres and the marker colours; ``show_labels`` the label
image; ``show_mask_edges`` one binary mask with its Sobel edges in red;
``segmentation_figure`` puts these together as the paper's Fig. 3.
"""

from __future__ import annotations

import cv2
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

from ..style import bgr_to_rgb01

BACKGROUND_RGB = (0.15, 0.15, 0.15)
"""Colour of background pixels in label images."""


def _segment_rgb(segmenter, k):
    colors = getattr(segmenter, "segment_colors", None)
    if colors is not None:
        return bgr_to_rgb01(np.asarray(colors)[k])
    return plt.get_cmap("tab10")(k)[:3]


def label_colormap(segmenter) -> ListedColormap:
    """Colormap for label images: background dark grey, segment k in its marker colour."""
    return ListedColormap([BACKGROUND_RGB] + [_segment_rgb(segmenter, k)
                                              for k in range(segmenter.n_segments_)])


def show_image(ax, image_bgr, title=None):
    """Show a BGR uint8 image (pixel axes)."""
    ax.imshow(cv2.cvtColor(image_bgr, cv2.COLOR_BGR2RGB))
    ax.set(xlabel="x [px]", ylabel="y [px]")
    ax.grid(False)
    if title:
        ax.set_title(title)
    return ax


def show_labels(ax, labels, segmenter, title="K-means labels", crop=None):
    """Show a label image (0 background, k + 1 segment k) in the segments' marker colours.

    ``crop``: optional ``(x0, x1, y0, y1)`` pixel window to zoom into.
    """
    ax.imshow(labels, cmap=label_colormap(segmenter), vmin=-0.5,
              vmax=segmenter.n_segments_ + 0.5, interpolation="nearest")
    if crop is not None:
        x0, x1, y0, y1 = crop
        ax.set_xlim(x0 - 0.5, x1 - 0.5)
        ax.set_ylim(y1 - 0.5, y0 - 0.5)
    ax.set(xlabel="x [px]", ylabel="y [px]", title=title)
    ax.grid(False)
    return ax


def _show_pixels(ax, rgb, title=None, crop=None):
    """Show an RGB pixel image (pixel exact), zoomed to ``crop`` = ``(x0, x1, y0, y1)``."""
    ax.imshow(rgb, interpolation="nearest")
    if crop is not None:
        x0, x1, y0, y1 = crop
        ax.set_xlim(x0 - 0.5, x1 - 0.5)
        ax.set_ylim(y1 - 0.5, y0 - 0.5)
    ax.set(xlabel="x [px]", ylabel="y [px]")
    ax.grid(False)
    if title:
        ax.set_title(title)
    return ax


def show_mask_edges(ax, mask, edge_points, title=None, crop=None):
    """A binary mask in white on black with its Sobel edge pixels painted red (pixel exact).

    ``crop``: optional ``(x0, x1, y0, y1)`` pixel window to zoom into.
    """
    rgb = np.repeat(np.asarray(mask, dtype=np.float64)[..., None], 3, axis=2)
    if len(edge_points):
        x, y = np.asarray(edge_points, dtype=np.intp).T
        rgb[y, x] = (0.9, 0.0, 0.0)
    return _show_pixels(ax, rgb, title, crop)


def show_mask_errors(ax, pred, truth, title=None, crop=None):
    """Predicted vs true mask: agreement white, false positives orange, false negatives cyan.

    ``crop``: optional ``(x0, x1, y0, y1)`` pixel window to zoom into.
    """
    pred = np.asarray(pred, dtype=bool)
    truth = np.asarray(truth, dtype=bool)
    rgb = np.zeros(pred.shape + (3,))
    rgb[pred & truth] = 1.0
    rgb[pred & ~truth] = (1.0, 0.55, 0.0)
    rgb[~pred & truth] = (0.0, 0.8, 1.0)
    return _show_pixels(ax, rgb, title, crop)


def bbox_crop(mask, pad=12, square=False):
    """``(x0, x1, y0, y1)`` window around a mask's nonzero pixels, grown by ``pad`` (or None).

    ``square``: grow the shorter side to the longer one (panels of equal scale and shape).
    """
    mask = np.asarray(mask)
    if not mask.any():
        return None
    H, W = mask.shape
    x, y, w, h = cv2.boundingRect(mask.astype(np.uint8))
    x0, x1, y0, y1 = x - pad, x + w + pad, y - pad, y + h + pad
    if square:
        side = max(x1 - x0, y1 - y0)
        cx, cy = (x0 + x1) // 2, (y0 + y1) // 2
        x0, x1, y0, y1 = cx - side // 2, cx + side - side // 2, cy - side // 2, cy + side - side // 2
    return (max(x0, 0), min(x1, W), max(y0, 0), min(y1, H))


def plot_ab_clusters(ax, image, segmenter, n_points=6000, rng=0, window=None):
    """The K-means clustering of ``image`` in the CIELAB (a, b) plane.

    Background: the fitted (a, b) -> label table (the decision regions); dots: a random
    sample of ``n_points`` pixels drawn in their own colour; crosses: the cluster centres
    (numbered by cluster index); circles: the marker colours (if given).
    ``window``: ``(a0, a1, b0, b1)`` axis limits (default: around the data).
    """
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
        window = (lo[0], hi[0], lo[1], hi[1])
    ax.set(xlim=window[:2], ylim=window[2:], aspect="equal",
           xlabel="a (CIELAB, 8-bit, 128 = neutral)", ylabel="b (CIELAB, 8-bit, 128 = neutral)",
           title="K-means in the (a, b) plane")
    ax.legend(loc="lower right", fontsize=8)
    return ax


def segmentation_figure(image, segmenter, titles=None, crop_pad=12):
    """The paper's Fig. 3: (a) K-means labels, (b)... one mask per segment with Sobel edges.

    Each mask panel is zoomed on the segment's bounding box grown by ``crop_pad`` pixels,
    the label panel on the robot's, grown by ``3 * crop_pad``.
    Returns the figure.
    """
    labels = segmenter.predict(image)
    masks, edges = segmenter.masks_and_edges(image)
    n = segmenter.n_segments_
    fig, axes = plt.subplots(1, n + 1, figsize=(3.2 * (n + 1), 3.4))
    show_labels(axes[0], labels, segmenter, title="(a) K-means labels",
                crop=bbox_crop(labels > 0, 3 * crop_pad, square=True))
    for k in range(n):
        title = titles[k] if titles else f"({chr(ord('b') + k)}) segment {k + 1}"
        show_mask_edges(axes[k + 1], masks[k], edges[k], title=title,
                        crop=bbox_crop(masks[k], crop_pad, square=True))
    fig.tight_layout()
    return fig
