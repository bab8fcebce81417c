"""Where each segment lies in the images: edge-point medians and extents, and the junction features.

One job: the image-position context of the cascade estimator (issue 15), from the same
edge points the radial descriptor is made of (``descriptors.describe_stereo`` ->
``segmentation.SegmentEdges``), so a stereo pair gives descriptors and geometry in one
pass and nothing needs a camera calibration.

* ``edge_geometry(edges)`` -- per segment in one image: ``GEOMETRY_FIELDS`` = the median
  and the mean of its edge pixels and its extent (RMS distance of the edge pixels from
  their mean) [px]; NaN for a segment not seen.
* ``stereo_geometry(description)`` -- both images of a ``StereoDescription``:
  ``(n_seg, 2, 5)``, NaN rows where the descriptor is NaN (not visible).
* ``junction_features(geometry, base)`` -- what the estimator uses, ``JUNCTION_FEATURES``
  per segment: the image vector from the parent's edge median (the base's learned image
  position for segment 1) to the segment's, and from the segment's mean to its median
  (how lopsided its edge pixels are, a cue of the bend), each divided by the segment's
  extent in that camera, so the features do not change with image scale.
* ``dataset_geometry(dataset, ...)`` -- ``stereo_geometry`` of every frame of a data set
  through the same segmenter as ``features.dataset_descriptors`` (``fit_segmenter``),
  cached beside it with ``snakelab.cache`` (a separate file, so the descriptors' cache
  is untouched).

Pixel coordinates are ``(x, y)``; cameras are ordered left, right.

Examples
--------
>>> import numpy as np
>>> from snakelab.segmentation import SegmentEdges
>>> pts = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0], [10.0, 0.0]])
>>> edge_geometry(SegmentEdges((pts, np.empty((0, 2))), np.array([4, 0]))).round(3).tolist()
[[3.0, 0.0, 4.0, 0.0, 3.742], [nan, nan, nan, nan, nan]]
"""

from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np

from . import cache, features
from ._checks import as_float_array, check_int_range, check_last_axes
from ._files import code_digest
from .dataset import Dataset
from .descriptors import describe_stereo
from .segmentation import SegmentEdges

__all__ = ["GEOMETRY_FIELDS", "GEOMETRY_VERSION", "JUNCTION_FEATURES", "dataset_geometry",
           "edge_geometry", "geometry_manifest", "junction_features", "stereo_geometry"]

GEOMETRY_FIELDS = ("median_x", "median_y", "mean_x", "mean_y", "extent")
"""Per segment and camera [px]: median and mean of the edge pixels, RMS distance from the mean."""

JUNCTION_FEATURES = ("junction_left_x", "junction_left_y", "junction_right_x", "junction_right_y",
                     "skew_left_x", "skew_left_y", "skew_right_x", "skew_right_y")
"""What ``junction_features`` returns per segment, in this order (dimensionless)."""

GEOMETRY_VERSION = 1
"""Bumped by hand when the meaning of cached geometry changes beyond the code digest."""

_CODE_MODULES = ("descriptors", "segmentation", "features", "geometry")


def edge_geometry(edges: SegmentEdges) -> np.ndarray:
    """Median, mean and extent of every segment's edge pixels in one image.

    Parameters
    ----------
    edges : snakelab.segmentation.SegmentEdges
        One image's edge pixels per segment (``ColorSegmenter.segment_edges``).

    Returns
    -------
    numpy.ndarray, shape (n_seg, 5)
        ``GEOMETRY_FIELDS`` [px] per segment; NaN for a segment without edge pixels.

    Raises
    ------
    TypeError
        ``edges`` is not a ``SegmentEdges``.

    Examples
    --------
    >>> pts = np.array([[1.0, 1.0], [3.0, 1.0]])
    >>> edge_geometry(SegmentEdges((pts,), np.array([2]))).tolist()
    [[2.0, 1.0, 2.0, 1.0, 1.0]]
    """
    if not isinstance(edges, SegmentEdges):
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
    numpy.ndarray, shape (n_seg, 2, 5)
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
    >>> e = SegmentEdges((np.array([[1.0, 1.0], [3.0, 1.0]]),), np.array([2]))
    >>> stereo_geometry(StereoDescription(np.zeros((1, 8)), e, e)).shape
    (1, 2, 5)
    """
    try:
        left, right, visible = description.left, description.right, description.visible
    except AttributeError:
        raise TypeError("description must be a snakelab.descriptors.StereoDescription, got "
                        f"{type(description).__name__}") from None
    out = np.stack([edge_geometry(left), edge_geometry(right)], axis=1)
    out[~visible] = np.nan
    return out


def junction_features(geometry, base) -> np.ndarray:
    """Junction vector and skew of every segment in both cameras, in units of its extent.

    For segment k in each camera: ``(median_k - median_{k-1}) / extent_k`` (segment 1:
    ``(median_1 - base) / extent_1``) and ``(median_k - mean_k) / extent_k``.

    Parameters
    ----------
    geometry : array_like, shape (..., n_seg, 2, 5)
        ``stereo_geometry`` of frames (NaN rows: not visible).
    base : array_like, shape (2, 2)
        The base's image position ``(x, y)`` [px] in the left and right image; learn it
        from training frames (the estimator uses the mean median of segment 1), it needs
        no calibration.

    Returns
    -------
    numpy.ndarray, shape (..., n_seg, 8)
        ``JUNCTION_FEATURES``; the junction columns are NaN where the segment or its
        parent is not visible, the skew columns where the segment is not.

    Raises
    ------
    ValueError
        ``geometry`` or ``base`` of another shape.

    Examples
    --------
    >>> g = np.zeros((2, 2, 5))
    >>> g[:, :, 4] = 2.0                       # extent 2 px
    >>> g[1, :, :2] = [4.0, 0.0]               # segment 2's median 4 px right of segment 1's
    >>> junction_features(g, np.zeros((2, 2)))[1].tolist()
    [2.0, 0.0, 2.0, 0.0, 2.0, 0.0, 2.0, 0.0]
    """
    g = as_float_array(geometry, "geometry", finite=False)
    g = check_last_axes(g, (2, len(GEOMETRY_FIELDS)), "geometry",
                        "stereo_geometry: (camera, [median x, y, mean x, y, extent])")
    if g.ndim < 3:
        raise ValueError(f"geometry must have shape (..., n_seg, 2, 5), got {g.shape}")
    base = as_float_array(base, "base")
    if base.shape != (2, 2):
        raise ValueError(f"base must have shape (2, 2) (x, y per camera), got {base.shape}")
    median, mean, extent = g[..., :2], g[..., 2:4], g[..., 4:5]
    parent = np.concatenate([np.broadcast_to(base, g.shape[:-3] + (1, 2, 2)), median[..., :-1, :, :]],
                            axis=-3)
    with np.errstate(divide="ignore", invalid="ignore"):
        junction = (median - parent) / extent
        skew = (median - mean) / extent
    shape = g.shape[:-2] + (4,)
    return np.concatenate([junction.reshape(shape), skew.reshape(shape)], axis=-1)


# ---------------------------------------------------------------- a whole data set, cached

def geometry_manifest(dataset, *, fit_frame: int = 0, segmenter_options=None, **descriptor_options) -> dict:
    """The cache manifest of ``dataset_geometry`` with these arguments.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        The data set.
    fit_frame : int
        Frame the segmenter is fitted on (as ``features.dataset_descriptors``).
    segmenter_options : dict or None
        Further ``ColorSegmenter`` arguments.
    **descriptor_options
        Radial descriptor options (``n_bins``, ``sigma``, ``normalize``, ``subbin``,
        ``min_points``): they decide which segments count as visible.

    Returns
    -------
    dict
        JSON types only: the descriptor features' manifest (same segmenter, same
        visibility), this module's version and a digest of its code.

    Raises
    ------
    TypeError, ValueError
        On a bad argument (from ``features.features_manifest``).
    """
    base = features.features_manifest(dataset, "radial", fit_frame=fit_frame,
                                      segmenter_options=segmenter_options, **descriptor_options)
    return cache.canonical_manifest({"kind": "snakelab.geometry", "geometry_version": GEOMETRY_VERSION,
                                     "geometry_code": code_digest(_CODE_MODULES), "features": base})


def _geometry_chunk(start: int, stop: int, *, dataset, segmenter, desc: dict) -> dict:
    out = np.empty((stop - start, dataset.robot.n_segments, 2, len(GEOMETRY_FIELDS)))
    for j, i in enumerate(range(start, stop)):
        frame = dataset.frame(i)
        out[j] = stereo_geometry(describe_stereo(frame.left, frame.right, segmenter, **desc))
    return {"geometry": out}


def dataset_geometry(dataset, *, fit_frame: int = 0, segmenter_options=None, cache_dir=None,
                     n_jobs: int = 2, progress: bool = True, chunk_size: int = 64,
                     **descriptor_options) -> np.ndarray:
    """``stereo_geometry`` of every frame of a data set, cached beside it.

    The frames are re-rendered and described exactly as ``features.dataset_descriptors``
    does with ``segmentation="kmeans"`` (``features.fit_segmenter(dataset, fit_frame)``,
    ``descriptors.describe_stereo``), so row ``i`` belongs to that function's row ``i``.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        Frames re-rendered with ``dataset.frame(i)``.
    fit_frame : int
        Frame the segmenter is fitted on.
    segmenter_options : dict or None
        Further ``ColorSegmenter`` arguments.
    cache_dir : str or pathlib.Path or None
        Cache folder (default: the data set's own).
    n_jobs : int
        joblib worker processes for the frames not yet cached.
    progress : bool
        Show a ``tqdm.auto`` bar.
    chunk_size : int
        Frames per resumable chunk, in ``[1, features.MAX_CHUNK_SIZE]``.
    **descriptor_options
        Radial descriptor options, as given to ``features.dataset_descriptors``.

    Returns
    -------
    numpy.ndarray, shape (n_frames, n_seg, 2, 5)
        ``GEOMETRY_FIELDS`` per frame, segment and camera; NaN where the segment is not
        visible.

    Raises
    ------
    TypeError, ValueError
        On a bad argument.
    RuntimeError
        A cache file that holds an array of the wrong shape.

    Examples
    --------
    >>> import tempfile
    >>> from snakelab.dataset import make_dataset
    >>> tmp = tempfile.TemporaryDirectory()
    >>> ds = make_dataset(2, 0, cache_dir=tmp.name, n_jobs=1, progress=False)
    >>> dataset_geometry(ds, n_jobs=1, progress=False).shape
    (2, 3, 2, 5)
    >>> tmp.cleanup()
    """
    if not isinstance(dataset, Dataset):
        raise TypeError(f"dataset must be a snakelab.dataset.Dataset, got {type(dataset).__name__}")
    chunk_size = check_int_range(chunk_size, "chunk_size", 1, features.MAX_CHUNK_SIZE)
    manifest = geometry_manifest(dataset, fit_frame=fit_frame, segmenter_options=segmenter_options,
                                 **descriptor_options)
    folder = Path(dataset.path).parent if cache_dir is None else cache.resolve_cache_dir(cache_dir)
    path = folder / f"geometry-{dataset.key[:16]}-{cache.manifest_key(manifest)}.npz"
    desc = manifest["features"]["descriptor"]

    def build() -> dict:
        segmenter = features.fit_segmenter(dataset, fit_frame, **(segmenter_options or {}))
        chunk = partial(_geometry_chunk, dataset=dataset, segmenter=segmenter, desc=desc)
        return cache.build_chunked(path, manifest, len(dataset), chunk, chunk_size=chunk_size,
                                   n_jobs=n_jobs, progress=progress,
                                   desc=f"segment geometry {dataset.key[:8]}")

    out = cache.load_or_build(path, manifest, build)["geometry"]
    expected = (len(dataset), dataset.robot.n_segments, 2, len(GEOMETRY_FIELDS))
    if out.shape != expected:
        raise RuntimeError(f"cache {path} holds geometry of shape {out.shape}, expected {expected}; "
                           "delete it")
    return out
