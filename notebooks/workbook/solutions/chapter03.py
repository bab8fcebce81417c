"""Solutions of chapter 03's exercises (segmentation): the number of clusters, the fit frame's lighting, coverage.

Examples
--------
>>> r = exercise_3()
>>> r["extension_px"]["0.25"] > r["extension_px"]["0.5"] > r["extension_px"]["0.75"]
True
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from snakelab.camera import StereoRig
from snakelab.dataset import sample_workspace
from snakelab.render import render_stereo
from snakelab.robot import Robot
from snakelab.segmentation import ColorSegmenter, stereo_iou

__all__ = ["exercise_1", "exercise_2", "exercise_3"]

_RENDER = MappingProxyType({"background": "bench", "noise_sigma": 4.0})


def _frames(n, seed, **extra):
    return render_stereo(Robot(), StereoRig.default(), sample_workspace(n, np.random.default_rng(seed)), rng=seed,
                         **{**dict(_RENDER), **extra})


def exercise_1(cluster_counts=(4, 5, 6, 8), n_frames: int = 6) -> dict:
    """Mean IoU per segment for several numbers of K-means clusters, fitted on one frame.

    The segmenter refuses fewer than ``n_seg + 1`` clusters: the background needs one.
    With exactly one background cluster, the bench texture, the grey mount and the darkest,
    greyest parts of the sleeves share it; the segments' centres stay on their markers'
    shading segments, so the matching holds and the masks are about as good as with the
    default. More clusters split the background further (or a segment's streak), which
    changes little: a segment may take several clusters.

    Parameters
    ----------
    cluster_counts : sequence of int
        Values of ``n_clusters`` (each at least ``n_seg + 1``).
    n_frames : int
        Test frames (the first is the fit frame).

    Returns
    -------
    dict
        ``n_clusters`` -> mean IoU per segment (NaN-free: an unmatched segment scores 0).
    """
    robot = Robot()
    frames = _frames(n_frames, 3)
    out = {}
    for k in cluster_counts:
        seg = ColorSegmenter(segment_colors=robot.colors, n_clusters=int(k)).fit(frames[0].left)
        out[int(k)] = np.nan_to_num(stereo_iou(seg, frames).mean(axis=(0, 1))).tolist()
    return out


def exercise_2(n_frames: int = 6) -> dict:
    """Fit on a dark frame, label normally lit ones (and the other way round).

    A dark fit frame has its markers' chroma pulled towards grey, so its K-means centres sit
    closer to grey than the normally lit pixels; the clusters still lie on each marker's
    shading segment, so the matching holds and the masks of normally lit frames stay good --
    a little worse than fitting on a normal frame, because the boundary between a segment's
    cluster and the background moves, but better than the chapter's reverse case (fit
    normal, test dark), where the dark sleeves fall past the boundary to grey.

    Parameters
    ----------
    n_frames : int
        Frames of each lighting.

    Returns
    -------
    dict
        Mean IoU per segment for ``fit dark, test normal``, ``fit normal, test normal`` and
        ``fit normal, test dark``.
    """
    robot = Robot()
    normal, dark = _frames(n_frames, 4), _frames(n_frames, 5, brightness=0.6)

    def iou(fit, test):
        seg = ColorSegmenter(segment_colors=robot.colors).fit(fit[0].left)
        return np.nan_to_num(stereo_iou(seg, test).mean(axis=(0, 1))).tolist()

    return {"fit dark, test normal": iou(dark, normal), "fit normal, test normal": iou(normal, normal),
            "fit normal, test dark": iou(normal, dark)}


def exercise_3(thresholds=(0.25, 0.5, 0.75), seed: int = 0) -> dict:
    """How far the anti-aliased fill, thresholded at a coverage, lies beyond ``LINE_8``.

    Lower thresholds take more of the anti-aliased rim. A pixel that is "mostly the marker's
    colour" is more than half covered, so the half-coverage outline is the one the K-means
    masks follow; it still lies a little beyond ``LINE_8``'s, which is what the chapter's
    false positives on the outline measure.

    Parameters
    ----------
    thresholds : sequence of float
        Coverage fractions in (0, 1).
    seed : int
        Seed of the random polygon.

    Returns
    -------
    dict
        ``extension_px``: threshold (as a string) -> pixels beyond ``LINE_8`` per unit of
        perimeter (negative: inside it).
    """
    import cv2

    rng = np.random.default_rng(seed)
    hull = cv2.convexHull(np.rint((150 + rng.normal(0, 25, (8, 2))) * 16).astype(np.int32))
    aa = np.zeros((300, 300), np.uint8)
    l8 = np.zeros((300, 300), np.uint8)
    cv2.fillConvexPoly(aa, hull, 255, cv2.LINE_AA, 4)
    cv2.fillConvexPoly(l8, hull, 1, cv2.LINE_8, 4)
    perimeter = cv2.arcLength(hull.astype(np.float32) / 16, True)
    ext = {str(t): float(((aa >= 255 * t).sum() - l8.sum()) / perimeter) for t in thresholds}
    return {"extension_px": ext}
