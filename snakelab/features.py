"""The descriptors of a whole data set: re-render, segment, describe, cache next to the data.

``dataset_descriptors(dataset, method="radial"|"hog", ...)`` returns an array
``(n_frames, n_seg, D)`` (``D = 2 n_bins`` for the radial histogram, ``2 hog_length`` for
HoG; NaN rows for segments not seen in a camera). Each frame is re-rendered by
``dataset.frame(i)``; the segment pixels come either from a ``ColorSegmenter`` fitted ONCE
on the left image of frame ``fit_frame`` with automatic cluster assignment from
``dataset.robot.colors`` (``segmentation="kmeans"``, the paper's pipeline) or from the
renderer's ground-truth masks (``segmentation="ground_truth"``, for the ablation).

The result is cached with ``snakelab.cache`` beside the data set's own cache file (or in
``cache_dir``): the manifest is the data set's key plus every descriptor and segmenter
parameter and digests of the code that computes them, so changing any of them makes a
new file; frames are computed in resumable chunks over joblib workers with a
``tqdm.auto`` bar, and writes are atomic.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np

from . import cache
from . import descriptors as D
from ._checks import check_positive_int
from ._files import code_digest
from .dataset import Dataset
from .segmentation import ColorSegmenter, sobel_edge_points

METHODS = ("radial", "hog")
SEGMENTATIONS = ("kmeans", "ground_truth")
FEATURES_VERSION = 1
"""Bumped by hand when the meaning of cached features changes beyond the code digest."""

_CODE_MODULES = ("descriptors", "segmentation", "features")




def _check_options(method, segmentation, n_bins, sigma, normalize, subbin, min_points,
                   hog_options, segmenter_options, fit_frame) -> dict:
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if segmentation not in SEGMENTATIONS:
        raise ValueError(f"segmentation must be one of {SEGMENTATIONS}, got {segmentation!r}")
    if method == "radial":
        n_bins = D._check_n_bins(n_bins)
        desc = {"n_bins": n_bins, "sigma": D._check_sigma(sigma), "normalize": bool(normalize),
                "subbin": bool(subbin),
                "min_points": check_positive_int(min_points, "min_points")}
    else:
        if hog_options is not None and not isinstance(hog_options, dict):
            raise TypeError(f"hog_options must be a dict or None, got {type(hog_options).__name__}")
        hog = {**D.HOG_DEFAULTS, "masked": False, **(hog_options or {})}
        unknown = set(hog) - set(D.HOG_DEFAULTS) - {"masked"}
        if unknown:
            raise ValueError(f"hog_options accepts {sorted(D.HOG_DEFAULTS) + ['masked']}, "
                             f"got unknown {sorted(unknown)}")
        D.hog_length(hog["window"], hog["orientations"], hog["pixels_per_cell"],
                     hog["cells_per_block"])
        desc = hog
    if segmenter_options is not None and not isinstance(segmenter_options, dict):
        raise TypeError(f"segmenter_options must be a dict or None, got "
                        f"{type(segmenter_options).__name__}")
    seg_opts = dict(segmenter_options or {})
    if "segment_colors" in seg_opts:
        raise ValueError("segmenter_options must not set segment_colors: the data set's robot "
                         "colours are used (or give segment_clusters for a manual choice)")
    if segmentation == "ground_truth" and seg_opts:
        raise ValueError("segmenter_options are only used with segmentation='kmeans'")
    fit_frame = check_positive_int(fit_frame, "fit_frame", minimum=0)
    return {"descriptor": desc, "segmenter": seg_opts, "fit_frame": fit_frame}


def _descriptor_length(method: str, desc: dict) -> int:
    if method == "radial":
        return 2 * desc["n_bins"]
    return 2 * D.hog_length(desc["window"], desc["orientations"], desc["pixels_per_cell"],
                            desc["cells_per_block"])


def frame_features(frame, method: str = "radial", segmenter=None, **descriptor_options):
    """Descriptors ``(n_seg, D)`` of one rendered ``StereoFrame``.

    ``segmenter``: a fitted ``ColorSegmenter``; ``None`` uses the frame's ground-truth
    masks. ``descriptor_options``: those of ``descriptors.frame_descriptors`` (radial) or
    ``descriptors.hog_descriptor`` (HoG).
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if segmenter is None:
        ml, mr = frame.masks_left, frame.masks_right
        if method == "radial":
            el = [sobel_edge_points(m) for m in ml]
            er = [sobel_edge_points(m) for m in mr]
    elif method == "radial":
        el, er = segmenter.edge_points(frame.left), segmenter.edge_points(frame.right)
    else:
        ml, mr = segmenter.masks(frame.left), segmenter.masks(frame.right)
    if method == "radial":
        return D.frame_descriptors(el, er, **descriptor_options)
    return D.frame_hog_descriptors(frame.left, frame.right, ml, mr, **descriptor_options)


def _features_chunk(start: int, stop: int, *, dataset, method: str, segmenter, desc: dict,
                    length: int) -> dict:
    n_seg = dataset.robot.n_segments
    out = np.empty((stop - start, n_seg, length))
    for j, i in enumerate(range(start, stop)):
        out[j] = frame_features(dataset.frame(i), method, segmenter, **desc)
    return {"descriptors": out}


def fit_segmenter(dataset, fit_frame: int = 0, **segmenter_options) -> ColorSegmenter:
    """A ``ColorSegmenter`` fitted on the left image of frame ``fit_frame`` of ``dataset``.

    Clusters are assigned to segments automatically from ``dataset.robot.colors`` (unless
    ``segment_clusters`` is given in ``segmenter_options``).
    """
    colors = None if "segment_clusters" in segmenter_options else dataset.robot.colors
    seg = ColorSegmenter(segment_colors=colors, **segmenter_options)
    return seg.fit(dataset.frame(fit_frame).left)


def features_manifest(dataset, method: str = "radial", *, n_bins: int = D.DEFAULT_N_BINS,
                      sigma: float = D.DEFAULT_SIGMA, normalize: bool = False,
                      subbin: bool = False, min_points: int = 1, hog_options=None,
                      segmentation: str = "kmeans", segmenter_options=None,
                      fit_frame: int = 0) -> dict:
    """The cache manifest of ``dataset_descriptors`` with these arguments (JSON types)."""
    if not isinstance(dataset, Dataset):
        raise TypeError(f"dataset must be a snakelab.dataset.Dataset, got {type(dataset).__name__}")
    opts = _check_options(method, segmentation, n_bins, sigma, normalize, subbin, min_points,
                          hog_options, segmenter_options, fit_frame)
    if opts["fit_frame"] >= len(dataset):
        raise ValueError(f"fit_frame must lie in [0, {len(dataset)}), got {fit_frame}")
    manifest = {
        "kind": "snakelab.features", "features_version": FEATURES_VERSION,
        "code": code_digest(_CODE_MODULES), "dataset_key": dataset.key, "n_frames": len(dataset),
        "n_segments": dataset.robot.n_segments, "method": method,
        "descriptor": opts["descriptor"], "segmentation": segmentation,
        "segmenter": ({"segment_colors": dataset.robot.colors, **opts["segmenter"]}
                      if segmentation == "kmeans" else None),
        "fit_frame": opts["fit_frame"] if segmentation == "kmeans" else None,
    }
    try:
        return cache.canonical_manifest(manifest)
    except TypeError as exc:
        raise TypeError(f"segmenter_options and hog_options must be JSON-serialisable: {exc}") from exc


def features_path(dataset, manifest: dict, cache_dir=None) -> Path:
    """Where the features of ``manifest`` are cached: beside the data set by default."""
    folder = Path(dataset.path).parent if cache_dir is None else cache.resolve_cache_dir(cache_dir)
    return folder / f"features-{dataset.key[:16]}-{cache.manifest_key(manifest)}.npz"


def dataset_descriptors(dataset, method: str = "radial", *, n_bins: int = D.DEFAULT_N_BINS,
                        sigma: float = D.DEFAULT_SIGMA, normalize: bool = False,
                        subbin: bool = False, min_points: int = 1, hog_options=None,
                        segmentation: str = "kmeans", segmenter_options=None,
                        fit_frame: int = 0, cache_dir=None, n_jobs: int = 2,
                        progress: bool = True, chunk_size: int = 64) -> np.ndarray:
    """Descriptors ``(n_frames, n_seg, D)`` of every frame of ``dataset``, cached.

    Parameters
    ----------
    dataset: a ``snakelab.dataset.Dataset`` (frames re-rendered with ``dataset.frame(i)``).
    method: ``"radial"`` (the paper's 2 x ``n_bins`` stereo histogram) or ``"hog"``
        (Sec. V-D, ``hog_options`` as in ``descriptors.hog_descriptor``).
    n_bins, sigma, normalize, subbin, min_points: radial descriptor options
        (``descriptors.stereo_descriptor``).
    segmentation: ``"kmeans"`` (``ColorSegmenter`` fitted once on the left image of frame
        ``fit_frame``, clusters matched to ``dataset.robot.colors``; further arguments in
        ``segmenter_options``) or ``"ground_truth"`` (the renderer's masks).
    cache_dir: cache folder (default: the data set's own, ``dataset.path.parent``).
    n_jobs, chunk_size, progress: joblib workers, frames per resumable chunk, tqdm bar.

    Segments not seen (no edge pixels / empty mask in a camera) give NaN rows.
    """
    manifest = features_manifest(dataset, method, n_bins=n_bins, sigma=sigma, normalize=normalize,
                                 subbin=subbin, min_points=min_points, hog_options=hog_options,
                                 segmentation=segmentation, segmenter_options=segmenter_options,
                                 fit_frame=fit_frame)
    path = features_path(dataset, manifest, cache_dir)
    desc = manifest["descriptor"]
    length = _descriptor_length(method, desc)

    def build() -> dict:
        segmenter = None
        if segmentation == "kmeans":
            segmenter = fit_segmenter(dataset, fit_frame, **(segmenter_options or {}))
        chunk = partial(_features_chunk, dataset=dataset, method=method, segmenter=segmenter,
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
