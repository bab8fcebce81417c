"""Solutions of chapter 00's exercises (overview): the worst segment, more variance, a hidden segment.

Each function uses the chapter's data: the quick benchmark (``reproduce.LEVELS["quick"]``,
cached) and its 50/50 split by frame; ``n_frames`` and ``cache_dir`` make it smaller or put
it elsewhere.
"""

from __future__ import annotations

import numpy as np

from snakelab import experiments, features, reproduce
from snakelab.estimation import ConfigurationEstimator
from snakelab.metrics import error_summary, geodesic_errors
from snakelab.pipeline import StereoPipeline

from ..readouts import typical_frame

__all__ = ["exercise_1", "exercise_2", "exercise_3"]


def _data(n_frames, cache_dir):
    ds = experiments.benchmark_dataset(n_frames or reproduce.LEVELS["quick"]["n_frames"], cache_dir=cache_dir,
                                       progress=False)
    H = experiments.benchmark_features(ds, progress=False, cache_dir=cache_dir)
    train, test = (np.sort(x) for x in next(experiments.frame_splitter(0.5, n_permutations=1, seed=0).split(H)))
    return ds, H, ds.targets, train, test


def exercise_1(n_frames=None, cache_dir=None) -> dict:
    """On what share of the test frames each segment has the largest geodesic error.

    Segment 3 on about two thirds of the frames: its end-disk rotation composes all three
    bends, its angles span the largest range, and it is the most often foreshortened in the
    images. Segment 2 takes most of the rest (it composes two bends); segment 1, with two
    degrees of freedom and the most stable view, is the worst only rarely.

    Parameters
    ----------
    n_frames : int or None
        Frames of the benchmark (default: the quick level's).
    cache_dir : str, os.PathLike or None
        Cache folder.

    Returns
    -------
    dict
        ``worst_share`` per segment (sums to 1 over the test frames with every segment seen).
    """
    _, H, E, train, test = _data(n_frames, cache_dir)
    P = ConfigurationEstimator.paper().fit(H[train], E[train]).predict(H[test])
    geo = geodesic_errors(P, E[test])
    ok = np.isfinite(geo).all(axis=1)
    worst = np.argmax(geo[ok], axis=1)
    return {"worst_share": [float(np.mean(worst == k)) for k in range(E.shape[1])]}


def exercise_2(n_frames=None, cache_dir=None) -> dict:
    """Per-segment median errors with 85 % and with 95 % of the variance kept.

    More eigen-features keep more of the shape (chapter 05: the neighbour disagreement
    falls steeply over the first dozen eigen-features and is then flat up to 120, so the
    extra ones neither help nor hurt the nearest neighbours; whether they help the RBF is
    what this exercise measures), and the distal segments, whose angles need the finest
    distinctions, gain the most degrees; segment 1 is already near its floor.

    Parameters
    ----------
    n_frames : int or None
        Frames of the benchmark (default: the quick level's).
    cache_dir : str, os.PathLike or None
        Cache folder.

    Returns
    -------
    dict
        ``0.85`` and ``0.95`` -> median error per segment [deg], and ``gain_deg`` per segment.
    """
    _, H, E, train, test = _data(n_frames, cache_dir)
    out = {}
    for v in (0.85, 0.95):
        P = ConfigurationEstimator.paper(n_components=v).fit(H[train], E[train]).predict(H[test])
        out[v] = [float(x) for x in error_summary(P, E[test])["per_segment"]]
    out["gain_deg"] = [a - b for a, b in zip(out[0.85], out[0.95], strict=True)]
    return out


def exercise_3(segment: int = 2, n_frames=None, cache_dir=None) -> dict:
    """The chapter's frame with one segment painted over, through a ``StereoPipeline``.

    The frame is the one the chapter shows (``readouts.typical_frame``: the test frame of
    median mean geodesic error).

    The hidden segment's mask is (nearly) empty, so its descriptor is NaN and the pipeline
    returns NaN for it -- a missing segment is NaN, never a confident number; the others are
    still estimated (the estimator pools segments, each estimated on its own), a little
    shifted because the paint also takes the slivers where they touch the hidden one.

    Parameters
    ----------
    segment : int
        Index of the hidden segment (0-based; 2 is segment 3).
    n_frames : int or None
        Frames of the benchmark (default: the quick level's).
    cache_dir : str, os.PathLike or None
        Cache folder.

    Returns
    -------
    dict
        ``frame`` (the frame's index) and the entries of ``experiments.occlusion_study``
        (without the images).
    """
    ds, H, E, train, test = _data(n_frames, cache_dir)
    est = ConfigurationEstimator.paper().fit(H[train], E[train])
    frames = list(ds.frames(train[:30]))
    pipe = StereoPipeline.from_fitted(features.fit_segmenter(ds), est, lefts=[f.left for f in frames],
                                      rights=[f.right for f in frames])
    i, _ = typical_frame(est, H, E, test)
    r = experiments.occlusion_study(pipe, ds.frame(i), segment)
    return {"frame": i, **{k: v for k, v in r.items() if k not in ("left", "right")}}
