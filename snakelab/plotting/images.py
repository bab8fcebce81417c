"""Pixel images on matplotlib axes: the one ``show_image``, and boxes around masks.

Every figure helper that shows an image goes through ``show_image``: BGR uint8 images
(OpenCV's order, as everywhere in snakelab) are shown as RGB, pixel-exact (no
interpolation), with axes in pixels (x to the right, y down). A crop or box is
``(x0, y0, x1, y1)`` in integer pixels, half-open (columns ``x0 <= x < x1``, rows
``y0 <= y < y1``): the convention of the whole package (``StereoPipeline.roi``,
``ColorSegmenter.segment_edges(region=...)``).
"""

from __future__ import annotations

import cv2
import numpy as np

from .._checks import check_int_range, check_pixel_box

__all__ = ["mask_box", "show_image"]

MAX_PAD = 10_000
"""Largest padding [px] of ``mask_box``."""


def show_image(ax, image, title=None, *, crop=None, bgr=True, **imshow_kwargs):
    """Show an image pixel-exactly on ``ax``, optionally zoomed to a box.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    image : array_like, shape (H, W, 3) or (H, W)
        A BGR uint8 image (shown as RGB), an RGB image (``bgr=False``, uint8 or floats
        in ``[0, 1]``), or a 2-D array (a label or gray image; pass ``cmap`` etc.).
    title : str or None
        Axes title.
    crop : sequence of 4 int or None
        ``(x0, y0, x1, y1)`` (half-open) pixel window to zoom into.
    bgr : bool
        The 3-channel image is BGR (default) and is reversed for display.
    **imshow_kwargs
        Passed to ``ax.imshow`` (``cmap``, ``vmin``, ``vmax``, ``alpha``...).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.

    Raises
    ------
    ValueError
        If the image is not 2-D or 3-channel, or ``crop`` is not a box inside it.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> fig, ax = plt.subplots()
    >>> img = np.zeros((20, 30, 3), np.uint8)
    >>> img[..., 2] = 255                            # red in BGR
    >>> _ = show_image(ax, img, "red", crop=(5, 2, 15, 12))
    >>> [float(v) for v in ax.get_xlim() + ax.get_ylim()]
    [4.5, 14.5, 11.5, 1.5]
    >>> ax.get_images()[0].get_array()[0, 0].tolist()           # shown as RGB
    [255, 0, 0]
    >>> plt.close(fig)
    """
    img = np.asarray(image)
    if not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)):
        raise ValueError(f"image must be (H, W, 3) or (H, W), got shape {img.shape}")
    if img.ndim == 3 and bgr:
        img = img[..., ::-1]
    ax.imshow(img, **{"interpolation": "nearest", **imshow_kwargs})
    if crop is not None:
        x0, y0, x1, y1 = check_pixel_box(crop, (img.shape[1], img.shape[0]), "crop")
        ax.set_xlim(x0 - 0.5, x1 - 0.5)
        ax.set_ylim(y1 - 0.5, y0 - 0.5)
    ax.set(xlabel="x [px]", ylabel="y [px]")
    ax.grid(False)
    if title:
        ax.set_title(title)
    return ax


def mask_box(masks, pad: int = 0, *, square: bool = False,
             min_aspect: float | None = None) -> tuple[int, int, int, int] | None:
    """The box around the nonzero pixels of one or more masks, grown and clipped to the image.

    Parameters
    ----------
    masks : array_like, shape (..., H, W)
        Masks; the box covers every pixel nonzero in any of them.
    pad : int
        Pixels added on every side, in ``[0, MAX_PAD]``.
    square : bool
        Grow the shorter side to the longer one (panels of equal scale and shape).
    min_aspect : float or None
        Widen (or heighten) the box so that width / height lies in
        ``[min_aspect, 1 / min_aspect]`` (``0 < min_aspect <= 1``).

    Returns
    -------
    tuple of int or None
        ``(x0, y0, x1, y1)`` half-open, inside the image; None if every mask is empty.

    Raises
    ------
    ValueError
        On masks that are not at least 2-D, or a bad ``pad`` / ``min_aspect``.

    Examples
    --------
    >>> m = np.zeros((10, 20), bool)
    >>> m[2:4, 5:9] = True
    >>> mask_box(m), mask_box(m, 1), mask_box(m, square=True)
    ((5, 2, 9, 4), (4, 1, 10, 5), (5, 1, 9, 5))
    """
    m = np.asarray(masks)
    if m.ndim < 2:
        raise ValueError(f"masks must have shape (..., H, W), got {m.shape}")
    pad = check_int_range(pad, "pad", 0, MAX_PAD)
    if min_aspect is not None and not 0 < float(min_aspect) <= 1:
        raise ValueError(f"min_aspect must lie in (0, 1], got {min_aspect!r}")
    union = m.reshape((-1,) + m.shape[-2:]).any(axis=0)
    if not union.any():
        return None
    H, W = union.shape
    x, y, w, h = cv2.boundingRect(union.astype(np.uint8))
    x0, y0, x1, y1 = float(x - pad), float(y - pad), float(x + w + pad), float(y + h + pad)
    if square:
        side = max(x1 - x0, y1 - y0)
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        x0, x1, y0, y1 = cx - side / 2, cx + side / 2, cy - side / 2, cy + side / 2
    if min_aspect is not None:
        bw, bh = x1 - x0, y1 - y0
        if bw < min_aspect * bh:
            grow = (min_aspect * bh - bw) / 2
            x0, x1 = x0 - grow, x1 + grow
        elif bh < min_aspect * bw:
            grow = (min_aspect * bw - bh) / 2
            y0, y1 = y0 - grow, y1 + grow
    return (max(int(np.floor(x0)), 0), max(int(np.floor(y0)), 0),
            min(int(np.ceil(x1)), W), min(int(np.ceil(y1)), H))
