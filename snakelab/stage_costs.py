"""Where one stereo frame's time goes: a fitted pipeline's stages, ``predict_many`` and ``track``, beside cvtColor.

One job: time a fitted ``StereoPipeline`` stage by stage on a sequence of stereo pairs, every
figure beside the same reference (two ``cv2.cvtColor(BGR2LAB)`` calls on the same two images,
measured in the same loop, so every figure meets the same load of a shared machine), and set
the ratios against the speed targets. ``benchmarks/bench_predict_stages.py`` and chapter 09
call the same functions; they differ only in the size of the run.

* ``stage_times(pipe, lefts, rights)``: frame by frame, in one loop, the median seconds of each
  of ``STAGES``: ``segment`` (the fitted segmenter's ``segment_edges`` on both images, inside
  the pipeline's region), ``describe`` (``descriptors.describe_stereo`` less the segmentation
  timed just before), ``checks`` (segment 1's base registered once, ``InputModel.base_shifts``,
  also alone as ``base``; ``InputModel.check`` with it; ``InputModel.trusted``), ``estimator``
  (the geometry with the registered base and the estimator's ``predict``,
  ``pipeline.stage_estimates``), ``filter`` (one ``TrackerRun.step`` of the pipeline's own
  tracker ``tracker_``), ``predict`` (the whole ``StereoPipeline.predict``) and ``reference``;
* ``batch_times(pipe, lefts, rights, chunk)``: chunk by chunk, in one loop, the time per frame
  of each of ``BATCH``: ``predict_many``, ``track`` (each frame labelled in the box around the
  robot of the frame before) and ``track_whole`` (the same tracking without that box,
  ``tracker_.run(predict_many(...))``), each as the median over chunks of its ratio to the
  reference on the chunk's frames;
* ``stage_costs(pipe, lefts, rights, chunk)``: both, as tidy rows with the targets of
  ``TARGETS`` and whether each is met, computed from the figures;
* ``cost_table(costs)``: those rows as a markdown table.

Timings on a shared machine vary from run to run; the ratios, measured side by side, less so.
Set one thread (``OMP_NUM_THREADS=1``, ``cv2.setNumThreads(1)``) before timing.

Examples
--------
>>> sorted(TARGETS)
['checks', 'filter', 'predict', 'predict_many', 'track']
>>> TARGETS["track"]
(0.8, 'ratio')
"""

from __future__ import annotations

import time
from types import MappingProxyType

import cv2
import numpy as np

from ._checks import check_positive_int
from .descriptors import describe_stereo
from .pipeline import describe_stage, stage_estimates

__all__ = ["BATCH", "STAGES", "TARGETS", "batch_times", "cost_table", "stage_costs", "stage_times"]

STAGES = ("segment", "describe", "checks", "base", "estimator", "filter", "predict", "reference")
"""The stages ``stage_times`` times, in its order (``base``: the part of ``checks`` that registers
segment 1's base; ``reference``: two ``cv2.cvtColor(BGR2LAB)`` calls)."""

BATCH = ("predict_many", "track", "track_whole")
"""The batch calls ``batch_times`` times (``track_whole``: tracking without the box of the frame before)."""

PER_FRAME = ("segment", "describe", "checks", "estimator")
"""The stages whose sum is the per-frame cost (the filter's share is taken of it)."""

TARGETS = MappingProxyType({
    "predict": (1.5, "ratio"), "predict_many": (1.2, "ratio"), "track": (0.8, "ratio"),
    "checks": (0.2, "share of predict"), "filter": (0.1, "share of the per-frame cost"),
})
"""Speed targets, read-only: name -> (bound, what is bounded): the ratio to the reference, or a
share (of ``predict``'s time, or of the per-frame cost, the sum of ``PER_FRAME``)."""

_LABELS = MappingProxyType({
    "segment": "segment", "describe": "describe", "checks": "checks (base included)",
    "base": "of which the base registration", "estimator": "estimator", "filter": "filter",
    "predict": "predict", "predict_many": "predict_many per frame", "track": "track, region of interest",
    "track_whole": "track, whole region", "reference": "2 x cv2.cvtColor(BGR2LAB)",
})


def _timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0


def _reference(lefts, rights) -> None:
    for left, right in zip(lefts, rights, strict=True):
        cv2.cvtColor(left, cv2.COLOR_BGR2LAB), cv2.cvtColor(right, cv2.COLOR_BGR2LAB)


def _checks(model, descs, roi):
    t0 = time.perf_counter()
    shifts = model.base_shifts(descs)
    t_base = time.perf_counter() - t0
    model.check(descs, roi, 0, shifts)
    return (model.trusted(descs, roi), shifts), t_base


def _pairs(lefts, rights) -> tuple[list, list]:
    lefts, rights = list(lefts), list(rights)
    if len(lefts) != len(rights) or not lefts:
        raise ValueError(f"lefts and rights must hold as many images, at least one; got {len(lefts)} and {len(rights)}")
    return lefts, rights


def _tracker(pipe):
    tracker = getattr(pipe, "tracker_", None)
    if tracker is None:
        raise ValueError("pipe must be a fitted StereoPipeline with a tracker of its own (tracker_): fit it on "
                         "enough frames to cross-validate")
    return tracker


def stage_times(pipe, lefts, rights) -> dict[str, float]:
    """Median seconds per stereo frame of every stage of ``STAGES``, timed frame by frame in one loop.

    Parameters
    ----------
    pipe : snakelab.pipeline.StereoPipeline
        Fitted, with its own tracker (``tracker_``).
    lefts, rights : sequence of numpy.ndarray, shape (H, W, 3), uint8
        Stereo pairs of the fitted size, in time order (a motion, so the filter follows it).

    Returns
    -------
    dict of str to float
        Stage -> median seconds per frame, in the order of ``STAGES``.

    Raises
    ------
    ValueError
        No pairs, unequal counts, or a pipeline without a tracker.
    """
    lefts, rights = _pairs(lefts, rights)
    stage = describe_stage(pipe)
    seg, model = pipe.segmenter_, pipe.input_model_
    run = _tracker(pipe).start()
    times = {k: [] for k in STAGES}
    for left, right in zip(lefts, rights, strict=True):
        _, t_seg = _timed(lambda a, b: (seg.segment_edges(a, stage.roi), seg.segment_edges(b, stage.roi)), left, right)
        desc, t_desc = _timed(describe_stereo, left, right, seg, descriptor=pipe.descriptor, region=stage.roi,
                              min_area=model.min_area, **pipe.descriptor_options_)
        ((H, shifts), t_base), t_chk = _timed(_checks, model, [desc], pipe.roi_)
        E, t_est = _timed(stage_estimates, pipe, [desc], H, shifts)
        _, t_filt = _timed(run.step, E[0])
        _, t_pred = _timed(pipe.predict, left, right)
        _, t_ref = _timed(_reference, [left], [right])
        for k, v in zip(STAGES, (t_seg, t_desc - t_seg, t_chk, t_base, t_est, t_filt, t_pred, t_ref), strict=True):
            times[k].append(v)
    return {k: float(np.median(v)) for k, v in times.items()}


def batch_times(pipe, lefts, rights, chunk: int = 20) -> tuple[dict[str, float], dict[str, float]]:
    """Per frame, ``predict_many``, ``track`` and tracking without the box, chunk by chunk beside the reference.

    Parameters
    ----------
    pipe, lefts, rights
        As for ``stage_times``; at least ``chunk`` pairs.
    chunk : int
        Frames per timed call (>= 1); every whole chunk of the sequence is one measurement.

    Returns
    -------
    ratios : dict of str to float
        ``BATCH`` name -> the median over chunks of its time over the reference's on the chunk.
    seconds : dict of str to float
        ``BATCH`` names and ``"reference"`` -> the median over chunks of seconds per frame.

    Raises
    ------
    ValueError
        Fewer pairs than ``chunk``, unequal counts, or a pipeline without a tracker.
    """
    lefts, rights = _pairs(lefts, rights)
    chunk = check_positive_int(chunk, "chunk")
    if len(lefts) < chunk:
        raise ValueError(f"lefts must hold at least chunk = {chunk} pairs, got {len(lefts)}")
    tracker = _tracker(pipe)
    calls = (pipe.predict_many, pipe.track, lambda a, b: tracker.run(pipe.predict_many(a, b)))
    ratios, seconds = {k: [] for k in BATCH}, {k: [] for k in BATCH + ("reference",)}
    for i in range(0, len(lefts) - chunk + 1, chunk):
        L, R = lefts[i:i + chunk], rights[i:i + chunk]
        _, t_ref = _timed(_reference, L, R)
        for k, fn in zip(BATCH, calls, strict=True):
            _, t = _timed(fn, L, R)
            ratios[k].append(t / t_ref)
            seconds[k].append(t / chunk)
        seconds["reference"].append(t_ref / chunk)
    return ({k: float(np.median(v)) for k, v in ratios.items()},
            {k: float(np.median(v)) for k, v in seconds.items()})


def _verdict(name: str, ratio: float, share: float | None) -> tuple[str, bool | None]:
    if name not in TARGETS:
        return "", None
    bound, kind = TARGETS[name]
    if kind == "ratio":
        return f"<= {bound:g}x", bool(ratio <= bound)
    return f"<= {100 * bound:.0f} % of {kind.removeprefix('share of ')}", bool(share <= bound)


def stage_costs(pipe, lefts, rights, chunk: int = 20) -> dict:
    """Every stage and batch call of a fitted pipeline as ms per frame and as a ratio to the reference, with its target.

    ``stage_times`` then ``batch_times`` on the same pairs; ``predict``, ``predict_many`` and
    ``track`` are judged by their ratio to the reference, the checks by their share of
    ``predict`` and the filter by its share of the per-frame cost (``PER_FRAME``'s sum).

    Parameters
    ----------
    pipe, lefts, rights, chunk
        As for ``batch_times``.

    Returns
    -------
    dict
        ``rows``: one dict per figure (``name``, ``label``, ``ms`` per frame, ``ratio`` to the
        reference, ``share`` of the per-frame cost for ``PER_FRAME`` and the filter (else
        None), ``target`` text and ``met``: True, False or None without a target);
        ``per_frame_ms`` (the sum of ``PER_FRAME``), ``checks_share`` (of ``predict``),
        ``checks_share_without_base``, ``filter_share`` (of the per-frame cost),
        ``n_frames``, ``chunk`` and ``whole_frames`` (the frames ``track`` labelled in the
        whole region: the first, and where the box did not hold the robot).

    Raises
    ------
    ValueError
        As for ``batch_times``.
    """
    t = stage_times(pipe, lefts, rights)
    ratio, seconds = batch_times(pipe, lefts, rights, chunk)
    ref, per = t["reference"], sum(t[k] for k in PER_FRAME)
    shares = {"checks": t["checks"] / t["predict"], "filter": t["filter"] / per}
    rows = []
    for name in STAGES[:-1] + BATCH + ("reference",):
        ms = 1e3 * (seconds[name] if name in BATCH else t[name])
        r = ratio[name] if name in BATCH else t[name] / ref
        share = t[name] / per if name in PER_FRAME + ("base", "filter") else None
        target, met = _verdict(name, r, shares.get(name))
        rows.append({"name": name, "label": _LABELS[name], "ms": ms, "ratio": r, "share": share,
                     "target": target, "met": met})
    whole = describe_stage(pipe).follow(lefts, rights, False)[1]
    return {"rows": rows, "per_frame_ms": 1e3 * per, "checks_share": shares["checks"],
            "checks_share_without_base": (t["checks"] - t["base"]) / t["predict"], "filter_share": shares["filter"],
            "n_frames": len(lefts), "chunk": chunk, "whole_frames": int(np.sum(whole))}


def cost_table(costs: dict) -> str:
    """The rows of ``stage_costs`` as a markdown table: ms per frame, ratio, share, target, met or not.

    Parameters
    ----------
    costs : dict
        A ``stage_costs`` result.

    Returns
    -------
    str
        One line per figure under a header; the stages' shares are of the per-frame cost.

    Examples
    --------
    >>> row = {"name": "predict", "label": "predict", "ms": 2.0, "ratio": 1.25, "share": None,
    ...        "target": "<= 1.5x", "met": True}
    >>> print(cost_table({"rows": [row]}).splitlines()[-1])
    | predict | 2.00 | 1.25 |  | <= 1.5x | met |
    """
    lines = ["| | ms per frame | x 2 cvtColor | share of the per-frame cost | target | |", "|---|---|---|---|---|---|"]
    for row in costs["rows"]:
        share = "" if row["share"] is None else f"{100 * row['share']:.1f} %"
        met = {True: "met", False: "not met", None: ""}[row["met"]]
        lines.append(f"| {row['label']} | {row['ms']:.2f} | {row['ratio']:.2f} | {share} | {row['target']} | {met} |")
    return "\n".join(lines)
