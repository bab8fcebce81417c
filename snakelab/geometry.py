"""Where each segment lies in the images: edge-point medians and extents, and the junction features.

One job: the image-position context of the cascade estimator, from the same
edge points the radial descriptor is made of (``descriptors.describe_stereo`` ->
``segmentation.SegmentEdges``), so a stereo pair gives descriptors and geometry in one
pass and nothing needs a camera calibration.

* ``edge_geometry(edges)`` -- per segment in one image: ``GEOMETRY_FIELDS`` = the median
  and the mean of its edge pixels and its extent (RMS distance of the edge pixels from
  their mean) [px]; NaN for a segment not seen. The last two fields, the base's position
  in the frame (segment 1's row only), are NaN here: one image alone does not say which
  pixels are the base; a fitted ``StereoPipeline`` fills them by registering the base's
  outline from its training frames (``rig_drift.BaseAnchor``, ``InputModel.place_base``).
* ``stereo_geometry(description)`` -- both images of a ``StereoDescription``:
  ``(n_seg, 2, 7)``, NaN rows where the descriptor is NaN (not visible).
* ``junction_features(geometry, base=None)`` -- what the estimator uses,
  ``JUNCTION_FEATURES`` per segment: the image vector from the parent's edge median to
  the segment's, and from the segment's mean to its median (how lopsided its edge
  pixels are, a cue of the bend), each divided by the segment's extent in that camera.
  Segment 1's parent is the base: a fixed position (learned at fit) or, per frame, where
  the frame shows it (``far_x``, ``far_y``), so that every feature is a difference of
  positions in one image and a rig moved after fit leaves the features as they were.

The geometry of a whole data set, cached beside its descriptors, is
``features.dataset_geometry``. This module needs numpy only, so the estimators that use
the junction features load no image or data-set code.

Pixel coordinates are ``(x, y)``; cameras are ordered left, right.

Examples
--------
>>> import numpy as np
>>> from snakelab.segmentation import SegmentEdges
>>> pts = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0], [10.0, 0.0]])
>>> edge_geometry(SegmentEdges((pts, np.empty((0, 2))), np.array([4, 0])))[:, :5].round(3).tolist()
[[3.0, 0.0, 4.0, 0.0, 3.742], [nan, nan, nan, nan, nan]]
"""

from __future__ import annotations

import numpy as np

from ._checks import as_float_array, check_last_axes

__all__ = ["GEOMETRY_FIELDS", "JUNCTION_FEATURES", "edge_geometry", "junction_features", "stereo_geometry"]

GEOMETRY_FIELDS = ("median_x", "median_y", "mean_x", "mean_y", "extent", "far_x", "far_y")
"""Per segment and camera [px]: median and mean of the edge pixels, RMS distance from the
mean, and (segment 1 only, filled by a fitted pipeline; NaN from ``edge_geometry``) the
base's position found in the frame."""

JUNCTION_FEATURES = ("junction_left_x", "junction_left_y", "junction_right_x", "junction_right_y",
                     "skew_left_x", "skew_left_y", "skew_right_x", "skew_right_y")
"""What ``junction_features`` returns per segment, in this order (dimensionless)."""

def edge_geometry(edges) -> np.ndarray:
    """Median, mean and extent of every segment's edge pixels in one image.

    Parameters
    ----------
    edges : snakelab.segmentation.SegmentEdges
        One image's edge pixels per segment (``ColorSegmenter.segment_edges``).

    Returns
    -------
    numpy.ndarray, shape (n_seg, 7)
        ``GEOMETRY_FIELDS`` [px] per segment; NaN for a segment without edge pixels.

    Raises
    ------
    TypeError
        ``edges`` has no ``points`` per segment and ``n_segments`` (not a ``SegmentEdges``).

    Examples
    --------
    >>> from snakelab.segmentation import SegmentEdges
    >>> pts = np.array([[1.0, 1.0], [3.0, 1.0]])
    >>> edge_geometry(SegmentEdges((pts,), np.array([2]))).tolist()
    [[2.0, 1.0, 2.0, 1.0, 1.0, nan, nan]]
    """
    if not (hasattr(edges, "points") and hasattr(edges, "n_segments")):
        raise TypeError(f"edges must be a snakelab.segmentation.SegmentEdges, got {type(edges).__name__}")
    out = np.full((edges.n_segments, len(GEOMETRY_FIELDS)), np.nan)
    for k, p in enumerate(edges.points):
        if len(p):
            mean = p.mean(axis=0)
            out[k, :2] = np.median(p, axis=0)
            out[k, 2:4] = mean
            out[k, 4] = np.sqrt(np.mean(np.sum((p - mean) ** 2, axis=1)))
    return out


def stereo_geometry(description) -> np.ndarray:
    """``edge_geometry`` of both images of a described stereo pair.

    Parameters
    ----------
    description : snakelab.descriptors.StereoDescription
        From ``descriptors.describe_stereo`` (descriptors and the edges they came from).

    Returns
    -------
    numpy.ndarray, shape (n_seg, 2, 7)
        ``[segment, camera (left, right), GEOMETRY_FIELDS]``; a segment without a
        descriptor (not visible) is NaN in both cameras, so geometry and descriptors
        agree on what was seen.

    Raises
    ------
    TypeError
        Not a ``StereoDescription``-like object.

    Examples
    --------
    >>> from snakelab.descriptors import StereoDescription
    >>> from snakelab.segmentation import SegmentEdges
    >>> e = SegmentEdges((np.array([[1.0, 1.0], [3.0, 1.0]]),), np.array([2]))
    >>> stereo_geometry(StereoDescription(np.zeros((1, 8)), e, e)).shape
    (1, 2, 7)
    """
    try:
        left, right, visible = description.left, description.right, description.visible
    except AttributeError:
        raise TypeError("description must be a snakelab.descriptors.StereoDescription, got "
                        f"{type(description).__name__}") from None
    out = np.stack([edge_geometry(left), edge_geometry(right)], axis=1)
    out[~visible] = np.nan
    return out


def junction_features(geometry, base=None) -> np.ndarray:
    """Junction vector and skew of every segment in both cameras, in units of its extent.

    For segment k in each camera: ``(median_k - median_{k-1}) / extent_k`` (segment 1:
    ``(median_1 - base) / extent_1``) and ``(median_k - mean_k) / extent_k``.

    Parameters
    ----------
    geometry : array_like, shape (..., n_seg, 2, 7)
        ``stereo_geometry`` of frames (NaN rows: not visible).
    base : array_like, shape (2, 2) or (..., 2, 2), or None, default None
        The base's image position ``(x, y)`` [px] in the left and right image, for every
        frame or per frame (the cascade's ``frame_bases``: learned at fit, moved with the
        frame's own shift). None: each frame's segment 1's far end (``far_x``, ``far_y``),
        so that the features are differences of positions in one image (NaN where the
        pipeline did not find the base).

    Returns
    -------
    numpy.ndarray, shape (..., n_seg, 8)
        ``JUNCTION_FEATURES``; the junction columns are NaN where the segment or its
        parent (segment 1: the base, when its far end is not known) is not visible, the
        skew columns where the segment is not.

    Raises
    ------
    ValueError
        ``geometry`` or ``base`` of another shape.

    Examples
    --------
    >>> g = np.zeros((2, 2, 7))
    >>> g[:, :, 4] = 2.0                       # extent 2 px
    >>> g[1, :, :2] = [4.0, 0.0]               # segment 2's median 4 px right of segment 1's
    >>> g[0, :, 5:] = [-2.0, 0.0]              # the base 2 px left of segment 1's median
    >>> junction_features(g)[:, :2].tolist()   # left camera's junction vectors
    [[1.0, 0.0], [2.0, 0.0]]
    >>> junction_features(g + 100.0 * (np.arange(7) != 4)).tolist() == junction_features(g).tolist()
    True
    """
    g = as_float_array(geometry, "geometry", finite=False)
    g = check_last_axes(g, (2, len(GEOMETRY_FIELDS)), "geometry",
                        "stereo_geometry: (camera, [median x, y, mean x, y, extent, far x, y])")
    if g.ndim < 3:
        raise ValueError(f"geometry must have shape (..., n_seg, 2, 7), got {g.shape}")
    median, mean, extent = g[..., :2], g[..., 2:4], g[..., 4:5]
    if base is None:
        anchor = g[..., :1, :, 5:7]
    else:
        base = as_float_array(base, "base", finite=False)
        if base.shape not in ((2, 2), g.shape[:-3] + (2, 2)):
            raise ValueError(f"base must have shape (2, 2) or {g.shape[:-3] + (2, 2)} (x, y per camera, "
                             f"for every frame or each) or be None, got {base.shape}")
        anchor = np.broadcast_to(base[..., None, :, :], g.shape[:-3] + (1, 2, 2))
    parent = np.concatenate([anchor, median[..., :-1, :, :]], axis=-3)
    with np.errstate(divide="ignore", invalid="ignore"):
        junction = (median - parent) / extent
        skew = (median - mean) / extent
    shape = g.shape[:-2] + (4,)
    return np.concatenate([junction.reshape(shape), skew.reshape(shape)], axis=-1)
