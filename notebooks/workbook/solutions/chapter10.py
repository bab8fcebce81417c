"""Solutions of chapter 10's exercises (your own robot): training frames, the stereo row check, the colour gate.

Each function runs its experiment on the standard benchmark (``experiments.benchmark_dataset``,
cached) at a small size and returns its numbers.
"""

from __future__ import annotations

import warnings

import numpy as np

from snakelab import experiments, shifts
from snakelab.estimation import ConfigurationEstimator
from snakelab.experiments.robustness import frame_outcomes, shifted_frame
from snakelab.metrics import median_rotational_error_deg
from snakelab.pipeline import ROBUST_SEGMENTATION, StereoPipeline
from snakelab.segmentation import make_segmenter

__all__ = ["exercise_1", "exercise_2", "exercise_3"]


def _pairs(ds, indices):
    frames = [ds.frame(int(i)) for i in indices]
    return [f.left for f in frames], [f.right for f in frames]


def exercise_1(sizes=(50, 100, 200), n_test: int = 50, cache_dir=None) -> dict:
    """How many training frames a rig needs: the held-out error against the training-set size.

    The default pipeline (``StereoPipeline()``: the remedies and the cascade, the model the
    chapter fits) is fitted on the first ``n`` frames of the benchmark for each ``n`` of
    ``sizes`` and scored on the same ``n_test`` later frames. The error falls steeply at first and then ever more slowly
    (chapter 07's training-size curve): each new frame fills less of the workspace that
    is not yet covered. A real rig needs a few hundred labelled frames spread over the
    workspace before extra frames stop paying.

    Parameters
    ----------
    sizes : sequence of int
        Training-set sizes, increasing, each at least 20.
    n_test : int
        Held-out frames.
    cache_dir : path or None
        The benchmark's cache (None: the default).

    Returns
    -------
    dict
        ``n_train`` and ``median_error_deg`` (one per size).
    """
    sizes = [int(n) for n in sizes]
    ds = experiments.benchmark_dataset(max(sizes) + n_test, cache_dir=cache_dir, progress=False)
    test = np.arange(max(sizes), max(sizes) + n_test)
    L, R = _pairs(ds, range(max(sizes)))
    TL, TR = _pairs(ds, test)
    errors = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for n in sizes:
            pipe = StereoPipeline(on_suspicious_input="ignore").fit(L[:n], R[:n], ds.targets[:n])
            errors.append(float(median_rotational_error_deg(pipe.predict_many(TL, TR), ds.targets[test])))
    return {"n_train": sizes, "median_error_deg": errors}


def exercise_2(n_train: int = 200, n_test: int = 100, n_objects: int = 1, cache_dir=None) -> dict:
    """What the stereo row check catches: a marker-coloured object touching the robot in one view.

    A distractor far from the robot in the image is dropped by the segmentation's blob
    filter; one that happens to touch the robot's outline (in one camera: the other sees
    it elsewhere) is merged into a segment's mask and stretches it there. The default
    pipeline and the same pipeline with ``stereo_check=False`` predict the same frames with
    ``n_objects`` near-marker distractors; the check turns most of the silently wrong
    frames into flagged ones (the segment is NaN), at the price of a few flagged frames
    where the estimate would have been fine.

    Parameters
    ----------
    n_train, n_test : int
        Training and test frames of the benchmark.
    n_objects : int
        Distractors per frame, each of a colour near a marker.
    cache_dir : path or None
        The benchmark's cache.

    Returns
    -------
    dict
        Per variant (``"with row check"``, ``"without row check"``): ``silently_wrong``
        and ``flagged`` (fractions of frames, against each pipeline's clean-twin estimates).
    """
    ds = experiments.benchmark_dataset(n_train + n_test, cache_dir=cache_dir, progress=False)
    L, R = _pairs(ds, range(n_train))
    test = range(n_train, n_train + n_test)
    clean = [shifted_frame("none", None, ds.robot, ds.rig, ds.shape(i), ds.seed, i, ds.render_options)
             for i in test]
    cluttered = [shifted_frame("near_marker", n_objects, ds.robot, ds.rig, ds.shape(i), ds.seed, i,
                               ds.render_options) for i in test]
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, check in (("with row check", True), ("without row check", False)):
            pipe = StereoPipeline(estimator=ConfigurationEstimator.paper(), stereo_check=check,
                                  on_suspicious_input="ignore").fit(L, R, ds.targets[:n_train])
            ref = pipe.predict_many([p[0] for p in clean], [p[1] for p in clean])
            est = pipe.predict_many([p[0] for p in cluttered], [p[1] for p in cluttered])
            wrong, flagged = frame_outcomes(est, ref)
            out[name] = {"silently_wrong": float(wrong.mean()), "flagged": float(flagged.mean())}
    return out


def exercise_3(gains=(0.4, 0.55, 0.7, 1.0, 1.3, 1.6), frame: int = 0, cache_dir=None) -> dict:
    """How far the colour gate tolerates a change of brightness.

    The default segmenter (``pipeline.ROBUST_SEGMENTATION``) is fitted on one benchmark
    frame; the same frame, darkened or brightened by each gain, is labelled again, and for
    every segment the share of its true pixels that keep their label is counted. The
    gate compares a pixel's CIELAB chroma (a, b) with the marker's cluster: a gain moves
    lightness much more than chroma, so moderate gains keep nearly every pixel; a dark
    frame shrinks the chroma of the markers towards grey until pixels fall outside the
    gate, and a bright one saturates channels and shifts the hue.

    Parameters
    ----------
    gains : sequence of float
        Brightness gains (1: the fitted frame).
    frame : int
        The benchmark frame.
    cache_dir : path or None
        The benchmark's cache.

    Returns
    -------
    dict
        ``gains`` and ``kept`` (per gain, per segment, the share of its true pixels
        labelled as it, left camera).
    """
    ds = experiments.benchmark_dataset(frame + 1, cache_dir=cache_dir, progress=False)
    f = ds.frame(frame)
    seg = make_segmenter(ds.robot.n_segments, segmenter_options=dict(ROBUST_SEGMENTATION)).fit(f.left)
    kept = []
    for g in gains:
        labels = seg.predict(shifts.apply_shift("brightness", f.left, float(g)))
        kept.append([float(np.mean(labels[f.masks_left[k]] == k + 1)) for k in range(ds.robot.n_segments)])
    return {"gains": [float(g) for g in gains], "kept": kept}
