"""The descriptors of a whole data set: re-render, segment, describe, cache next to the data.

``dataset_descriptors(dataset, method, ...)`` returns an array ``(n_frames, n_seg, D)`` of
any registered descriptor (``descriptors.descriptor_names()``: ``"radial"``, ``D = 2 n_bins``;
``"hog"``, ``D = 2 hog_length``; or one added with ``descriptors.register_descriptor``), its
options checked by the descriptor's own ``check_options``; NaN rows for segments not seen
in a camera. Each frame is re-rendered by
``dataset.frame(i)``; the segment pixels come either from a ``ColorSegmenter`` fitted ONCE
on the left image of frame ``fit_frame`` with automatic cluster assignment from
``dataset.robot.colors`` (``segmentation="kmeans"``, the paper's pipeline) or from the
renderer's ground-truth masks (``segmentation="ground_truth"``, for the ablation). The
segmenter is built by ``segmentation.make_segmenter`` and the radial descriptors of a frame
by ``descriptors.image_descriptors``: the very path ``StereoPipeline`` takes from images.

The result is cached with ``snakelab.cache`` beside the data set's own cache file (or in
``cache_dir``): the manifest is the data set's key plus every descriptor and segmenter
parameter and the code fingerprint of what computes them, so changing any of them makes a
new file; frames are computed in resumable chunks over joblib workers with a
``tqdm.auto`` bar, and writes are atomic. The chunks get the data set as a
``dataset.DatasetRef`` and open it where they run; ``descriptors_ref`` names the
cached descriptors the same way for the studies' units.

``dataset_geometry(dataset, ...)`` is ``geometry.stereo_geometry`` of every frame through
the same segmenter, cached beside the descriptors in a file of its own (the cascade's
junction features).
"""

from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np

from . import cache, engine
from . import descriptors as D
from ._checks import check_int_range
from .dataset import Dataset
from .geometry import GEOMETRY_FIELDS, stereo_geometry
from .segmentation import ColorSegmenter, make_segmenter, sobel_edge_points

__all__ = ["MAX_CHUNK_SIZE", "SEGMENTATIONS", "dataset_descriptors",
           "dataset_geometry", "descriptors_ref", "features_manifest", "features_path", "fit_segmenter",
           "frame_features", "geometry_manifest"]

SEGMENTATIONS = ("kmeans", "ground_truth")
"""Where the segment pixels come from: a fitted ``ColorSegmenter`` or the renderer's masks."""

MAX_CHUNK_SIZE = 100_000
"""Most frames per resumable chunk."""


def _descriptor(method: str) -> D.Descriptor:
    """The registered descriptor ``method`` (the message lists the registered names)."""
    names = D.descriptor_names()
    if not isinstance(method, str) or method not in names:
        raise ValueError(f"method must be one of {names} (descriptors.descriptor_names()), got {method!r}")
    return D.get_descriptor(method)


def _check_options(dataset, method, segmentation, descriptor_options, segmenter_options, fit_frame) -> dict:
    if segmentation not in SEGMENTATIONS:
        raise ValueError(f"segmentation must be one of {SEGMENTATIONS}, got {segmentation!r}")
    desc = _descriptor(method).check_options(**descriptor_options)
    if segmenter_options is not None and not isinstance(segmenter_options, dict):
        raise TypeError(f"segmenter_options must be a dict or None, got "
                        f"{type(segmenter_options).__name__}")
    seg_opts = dict(segmenter_options or {})
    if segmentation == "ground_truth" and seg_opts:
        raise ValueError("segmenter_options are only used with segmentation='kmeans'")
    if segmentation == "kmeans":  # the same checks (and messages) as the segmenter's own
        _make_segmenter(dataset, seg_opts)
    fit_frame = check_int_range(fit_frame, "fit_frame", 0, len(dataset) - 1)
    return {"descriptor": desc, "segmenter": seg_opts, "fit_frame": fit_frame}


def frame_features(frame, method: str = "radial", segmenter=None, **descriptor_options):
    """Descriptors of one rendered stereo frame.

    With a segmenter, the descriptor is ``descriptors.describe_stereo`` of the frame's two
    images (the same path as ``StereoPipeline``); without one, the frame's ground-truth
    masks are described.

    Parameters
    ----------
    frame : snakelab.render.StereoFrame
        Anything with ``left``, ``right`` (and, without a segmenter, ``masks_left``,
        ``masks_right``).
    method : str
        A registered descriptor (``descriptors.descriptor_names()``): the paper's radial
        histogram ``"radial"``, ``"hog"`` (Sec. V-D), or one of your own.
    segmenter : snakelab.segmentation.ColorSegmenter or None
        Fitted; None uses the ground-truth masks.
    **descriptor_options
        The descriptor's options (its ``check_options``).

    Returns
    -------
    numpy.ndarray, shape (n_seg, D)
        NaN rows: not visible.

    Raises
    ------
    ValueError
        On an unknown method or bad options.

    Examples
    --------
    >>> from snakelab.camera import StereoRig
    >>> from snakelab.render import render_stereo
    >>> from snakelab.robot import Robot
    >>> frame = render_stereo(Robot(), StereoRig.default(), np.tile([1.2, 0.3], (3, 1)), rng=0)
    >>> frame_features(frame, n_bins=60).shape
    (3, 120)
    """
    entry = D.get_descriptor(method)
    if segmenter is not None:
        return D.describe_stereo(frame.left, frame.right, segmenter, descriptor=method,
                                 **descriptor_options).descriptors
    segments = D.StereoSegments(frame.left, frame.right, [sobel_edge_points(m) for m in frame.masks_left],
                                [sobel_edge_points(m) for m in frame.masks_right],
                                frame.masks_left, frame.masks_right)
    return entry.describe(segments, entry.check_options(**descriptor_options))


def _features_chunk(start: int, stop: int, *, dataset_ref, method: str, segmenter, desc: dict,
                    length: int) -> dict:
    dataset = dataset_ref.load()  # opened where the chunk runs (memoised per worker), never sent
    n_seg = dataset.robot.n_segments
    out = np.empty((stop - start, n_seg, length))
    for j, i in enumerate(range(start, stop)):
        out[j] = frame_features(dataset.frame(i), method, segmenter, **desc)
    return {"descriptors": out}


def fit_segmenter(dataset, fit_frame: int = 0, **segmenter_options) -> ColorSegmenter:
    """The data set's ``ColorSegmenter``, fitted on the left image of one frame.

    Built by ``segmentation.make_segmenter`` from ``dataset.robot.colors`` (the manual
    ``segment_clusters``, if given in ``segmenter_options``, decide the labels).

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        The data set (frames re-rendered with ``dataset.frame(i)``).
    fit_frame : int
        The frame, in ``[0, len(dataset))``.
    **segmenter_options
        Further ``ColorSegmenter`` arguments (``segmentation.SEGMENTER_OPTIONS``).

    Returns
    -------
    ColorSegmenter
        Fitted.

    Raises
    ------
    TypeError, ValueError
        On a bad frame index or option.

    Examples
    --------
    >>> import tempfile
    >>> from snakelab.dataset import make_dataset
    >>> tmp = tempfile.TemporaryDirectory()
    >>> ds = make_dataset(2, 0, cache_dir=tmp.name, n_jobs=1, progress=False)
    >>> fit_segmenter(ds).n_segments_
    3
    >>> tmp.cleanup()
    """
    if not isinstance(dataset, Dataset):
        raise TypeError(f"dataset must be a snakelab.dataset.Dataset, got {type(dataset).__name__}")
    fit_frame = check_int_range(fit_frame, "fit_frame", 0, len(dataset) - 1)
    return _make_segmenter(dataset, segmenter_options).fit(dataset.frame(fit_frame).left)


def _make_segmenter(dataset, segmenter_options) -> ColorSegmenter:
    """``make_segmenter`` for the data set's robot; ``n_clusters`` may be one of the options."""
    opts = dict(segmenter_options)
    n_clusters = opts.pop("n_clusters", None)
    return make_segmenter(dataset.robot.n_segments, dataset.robot.colors, n_clusters, opts)


def features_manifest(dataset, method: str = "radial", *, segmentation: str = "kmeans",
                      segmenter_options=None, fit_frame: int = 0, **descriptor_options) -> dict:
    """The cache manifest of ``dataset_descriptors`` with these arguments.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        The data set whose key the manifest carries.
    method : str
        A registered descriptor (``descriptors.descriptor_names()``): the paper's radial
        histogram ``"radial"``, ``"hog"`` (Sec. V-D), or one registered with
        ``descriptors.register_descriptor``.
    segmentation : {"kmeans", "ground_truth"}
        Segment pixels from a ``ColorSegmenter`` or from the renderer's masks.
    segmenter_options : dict or None
        Further ``ColorSegmenter`` arguments (``segmentation="kmeans"`` only).
    fit_frame : int
        Frame the segmenter is fitted on, in ``[0, len(dataset))``.
    **descriptor_options
        The descriptor's options, checked (and defaulted) by its ``check_options``:
        for ``"radial"`` ``n_bins``, ``sigma``, ``normalize``, ``subbin``, ``min_points``
        (``descriptors.check_radial_options``), for ``"hog"`` ``window``,
        ``orientations``, ``pixels_per_cell``, ``cells_per_block``, ``margin``,
        ``masked`` (``descriptors.check_hog_options``).

    Returns
    -------
    dict
        JSON types only: the data set's key, every descriptor and segmenter parameter
        and the code fingerprint (``engine.code_fingerprint``) of ``dataset_descriptors``
        and of the descriptor's registered functions.

    Raises
    ------
    TypeError, ValueError
        On a bad argument (named, with its accepted range).

    Examples
    --------
    >>> import tempfile
    >>> from snakelab.dataset import make_dataset
    >>> tmp = tempfile.TemporaryDirectory()
    >>> ds = make_dataset(2, 0, cache_dir=tmp.name, n_jobs=1, progress=False)
    >>> features_manifest(ds, n_bins=60)["descriptor"]["n_bins"]
    60
    >>> tmp.cleanup()
    """
    if not isinstance(dataset, Dataset):
        raise TypeError(f"dataset must be a snakelab.dataset.Dataset, got {type(dataset).__name__}")
    opts = _check_options(dataset, method, segmentation, descriptor_options, segmenter_options, fit_frame)
    entry = D.get_descriptor(method)
    manifest = {
        "kind": "snakelab.features",
        "code": engine.code_fingerprint(dataset_descriptors, entry.check_options, entry.length, entry.describe),
        "dataset_key": dataset.key, "n_frames": len(dataset),
        "n_segments": dataset.robot.n_segments, "method": method,
        "descriptor": opts["descriptor"], "segmentation": segmentation,
        "segmenter": ({"segment_colors": dataset.robot.colors, **opts["segmenter"]}
                      if segmentation == "kmeans" else None),
        "fit_frame": opts["fit_frame"] if segmentation == "kmeans" else None,
    }
    try:
        return cache.canonical_manifest(manifest)
    except TypeError as exc:
        raise TypeError(f"segmenter_options and the descriptor's options must be JSON-serialisable: "
                        f"{exc}") from exc


def features_path(dataset, manifest: dict, cache_dir=None) -> Path:
    """Where the features of ``manifest`` are cached: beside the data set by default.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        The data set.
    manifest : dict
        From ``features_manifest``.
    cache_dir : str or pathlib.Path or None
        Another cache folder.

    Returns
    -------
    pathlib.Path
        ``features-<data set key>-<manifest key>.npz`` in that folder.

    Examples
    --------
    >>> import tempfile
    >>> from snakelab.dataset import make_dataset
    >>> tmp = tempfile.TemporaryDirectory()
    >>> ds = make_dataset(2, 0, cache_dir=tmp.name, n_jobs=1, progress=False)
    >>> features_path(ds, features_manifest(ds)).name.startswith("features-")
    True
    >>> tmp.cleanup()
    """
    folder = Path(dataset.path).parent if cache_dir is None else cache.resolve_cache_dir(cache_dir)
    return folder / f"features-{dataset.key[:16]}-{cache.manifest_key(manifest)}.npz"


def dataset_descriptors(dataset, method: str = "radial", *, segmentation: str = "kmeans",
                        segmenter_options=None, fit_frame: int = 0, cache_dir=None, n_jobs: int = 2,
                        progress: bool = True, chunk_size: int = 64, **descriptor_options) -> np.ndarray:
    """Descriptors of every frame of a data set, cached beside it.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        Frames re-rendered with ``dataset.frame(i)``.
    method : str
        As for ``features_manifest``.
    segmentation : {"kmeans", "ground_truth"}
        ``fit_segmenter(dataset, fit_frame, **segmenter_options)`` (the paper's
        pipeline), or the renderer's masks.
    segmenter_options : dict or None
        Further ``ColorSegmenter`` arguments.
    fit_frame : int
        Frame the segmenter is fitted on.
    cache_dir : str or pathlib.Path or None
        Cache folder (default: the data set's own, ``dataset.path.parent``).
    n_jobs : int
        joblib worker processes for the frames not yet cached, in
        ``cache.LIMITS["n_jobs"]`` (-1: every core).
    progress : bool
        Show a ``tqdm.auto`` bar while frames are described.
    chunk_size : int
        Frames per resumable chunk, in ``[1, MAX_CHUNK_SIZE]``.
    **descriptor_options
        As for ``features_manifest``.

    Returns
    -------
    numpy.ndarray, shape (n_frames, n_seg, D)
        ``D`` is the descriptor's ``length`` (``2 n_bins`` radial, ``2 hog_length`` HoG);
        segments it cannot describe (not seen in a camera) give NaN rows.

    Raises
    ------
    TypeError, ValueError
        On a bad argument.
    RuntimeError
        If a cache file holds an array of the wrong shape.

    Examples
    --------
    >>> import tempfile
    >>> from snakelab.dataset import make_dataset
    >>> tmp = tempfile.TemporaryDirectory()
    >>> ds = make_dataset(2, 0, cache_dir=tmp.name, n_jobs=1, progress=False)
    >>> dataset_descriptors(ds, n_jobs=1, progress=False).shape
    (2, 3, 240)
    >>> tmp.cleanup()
    """
    chunk_size = check_int_range(chunk_size, "chunk_size", 1, MAX_CHUNK_SIZE)
    manifest = features_manifest(dataset, method, segmentation=segmentation, segmenter_options=segmenter_options,
                                 fit_frame=fit_frame, **descriptor_options)
    path = features_path(dataset, manifest, cache_dir)
    desc = manifest["descriptor"]
    length = D.get_descriptor(method).length(desc)

    def build() -> dict:
        segmenter = None
        if segmentation == "kmeans":
            segmenter = fit_segmenter(dataset, fit_frame, **(segmenter_options or {}))
        chunk = partial(_features_chunk, dataset_ref=dataset.ref(), method=method, segmenter=segmenter,
                        desc=desc, length=length)
        return cache.build_chunked(path, manifest, len(dataset), chunk, chunk_size=chunk_size,
                                   n_jobs=n_jobs, progress=progress,
                                   desc=f"{method} descriptors {dataset.key[:8]}")

    arrays = cache.load_or_build(path, manifest, build)
    out = arrays["descriptors"]
    expected = (len(dataset), dataset.robot.n_segments, length)
    if out.shape != expected:
        raise RuntimeError(f"cache {path} holds descriptors of shape {out.shape}, expected "
                           f"{expected}; delete it")
    return out


def descriptors_ref(dataset, method: str = "radial", *, cache_dir=None, **options) -> cache.CacheRef:
    """The reference to descriptors already cached by ``dataset_descriptors`` (for worker processes).

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        The data set.
    method : str
        As for ``features_manifest``.
    cache_dir : str or pathlib.Path or None
        As for ``dataset_descriptors``.
    **options
        The other arguments given to ``dataset_descriptors`` that enter
        ``features_manifest`` (the segmentation and the descriptor's options).

    Returns
    -------
    snakelab.cache.CacheRef
        Its array ``"descriptors"``, loaded with ``ref.load()`` where a unit runs.

    Raises
    ------
    FileNotFoundError
        The descriptors are not in the cache (compute them with ``dataset_descriptors``).

    Examples
    --------
    >>> import tempfile
    >>> from snakelab.dataset import make_dataset
    >>> tmp = tempfile.TemporaryDirectory()
    >>> ds = make_dataset(2, 0, cache_dir=tmp.name, n_jobs=1, progress=False)
    >>> H = dataset_descriptors(ds, n_jobs=1, progress=False)
    >>> bool(np.array_equal(descriptors_ref(ds).load(), H, equal_nan=True))
    True
    >>> tmp.cleanup()
    """
    manifest = features_manifest(dataset, method, **options)
    path = features_path(dataset, manifest, cache_dir)
    if not path.exists():
        raise FileNotFoundError(f"no cached {method} descriptors of data set {dataset.key} at {path}: "
                                "compute them with features.dataset_descriptors first")
    return cache.CacheRef.of(path, manifest, "descriptors")


# ---------------------------------------------------------------- the segments' image geometry, cached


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
        visibility) and the code fingerprint of ``dataset_geometry``.

    Raises
    ------
    TypeError, ValueError
        On a bad argument (from ``features.features_manifest``).
    """
    base = features_manifest(dataset, "radial", fit_frame=fit_frame,
                                      segmenter_options=segmenter_options, **descriptor_options)
    return cache.canonical_manifest({"kind": "snakelab.geometry", "code": engine.code_fingerprint(dataset_geometry),
                                     "features": base})


def _geometry_chunk(start: int, stop: int, *, dataset, segmenter, desc: dict) -> dict:
    out = np.empty((stop - start, dataset.robot.n_segments, 2, len(GEOMETRY_FIELDS)))
    for j, i in enumerate(range(start, stop)):
        frame = dataset.frame(i)
        out[j] = stereo_geometry(D.describe_stereo(frame.left, frame.right, segmenter, **desc))
    return {"geometry": out}


def dataset_geometry(dataset, *, fit_frame: int = 0, segmenter_options=None, cache_dir=None,
                     n_jobs: int = 2, progress: bool = True, chunk_size: int = 64,
                     **descriptor_options) -> np.ndarray:
    """``stereo_geometry`` of every frame of a data set, cached beside it.

    The frames are re-rendered and described exactly as ``features.dataset_descriptors``
    does with ``segmentation="kmeans"`` (``fit_segmenter(dataset, fit_frame)``,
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
        Frames per resumable chunk, in ``[1, MAX_CHUNK_SIZE]``.
    **descriptor_options
        Radial descriptor options, as given to ``features.dataset_descriptors``.

    Returns
    -------
    numpy.ndarray, shape (n_frames, n_seg, 2, 7)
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
    (2, 3, 2, 7)
    >>> tmp.cleanup()
    """
    if not isinstance(dataset, Dataset):
        raise TypeError(f"dataset must be a snakelab.dataset.Dataset, got {type(dataset).__name__}")
    chunk_size = check_int_range(chunk_size, "chunk_size", 1, MAX_CHUNK_SIZE)
    manifest = geometry_manifest(dataset, fit_frame=fit_frame, segmenter_options=segmenter_options,
                                 **descriptor_options)
    folder = Path(dataset.path).parent if cache_dir is None else cache.resolve_cache_dir(cache_dir)
    path = folder / f"geometry-{dataset.key[:16]}-{cache.manifest_key(manifest)}.npz"
    desc = manifest["features"]["descriptor"]

    def build() -> dict:
        segmenter = fit_segmenter(dataset, fit_frame, **(segmenter_options or {}))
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
