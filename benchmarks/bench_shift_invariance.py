"""The cascade's context under a moved rig: segment 1's base found in each frame vs learned at fit.

Segment 1's junction feature is the image vector from the base to its edge median. A fitted
``StereoPipeline`` registers the outline of the base from its training frames onto each new
frame (``rig_drift.BaseAnchor``) and the default cascade (``CascadeEstimator.anchor =
"frame"``) moves its learned base by that shift when it exceeds the largest shift of the
training frames (``cascade.frame_bases``), so every context feature is a difference of
positions in one image; the alternative (``anchor = "fit"``) keeps the base's mean image
position in the training frames, which a rig moved after ``fit`` no longer matches. Printed,
side by side in one run, for both and for the paper's preset:

1. The standard benchmark (3483 frames, 50/50 split by frame, seed 0; the cached descriptors
   and geometry, the base registered as the pipeline does it, the anchor learned from the
   1741 training frames): median errors per segment, geodesic, tip position (% of length)
   and the pooled per-axis median [deg], and the share refused (NaN).
2. The held-out scene (``experiments.beyond.HELDOUT_SCENE``, nothing tuned on it): the
   pipelines fitted on the images of its first ``--train`` frames, tested on the next
   ``--test`` frames clean, with the rig turned by 1 deg and moved by 2 mm after fit
   (``experiments.robustness.shifted_frame``, a random axis per frame, and one move for
   the whole batch, as a bump gives); the same measures,
   the share of segment estimates refused (NaN), the ratio to the clean pooled median, and
   whether the drift check warns on the batch ("the cameras seem to have moved since fit").

   The lens zoomed by +-2 % after fit is rendered for the whole batch. Per frame, the share
   silently wrong (a segment off by more than 10 deg geodesic, none refused) and the share
   flagged (a segment refused) are printed too.

   ``--image-shifts`` adds the test frames blurred (Gaussian sigma 0.5-2 px) and JPEG-compressed
   (quality 90-30), the pipelines fitted on sharp frames. ``--scene B`` takes the second
   held-out scene (``HELDOUT_SCENE_B``).

``--augment`` compares, side by side in one run, the default with and without training
augmentation (``StereoPipeline(augment=Augmentation())``: one perturbed copy of every training
pair, ``snakelab.augmentation``) beside the paper's preset, with each one's fit time; on the
standard benchmark it adds the default cascade fitted on the training descriptors and those of
one copy of every training frame.

    .venv/bin/python benchmarks/bench_shift_invariance.py [--train 600] [--test 300] [--image-shifts]
        [--scene A|B] [--augment] [--skip-standard] [--skip-heldout]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from joblib import Parallel, delayed  # noqa: E402

from snakelab import features, metrics  # noqa: E402
from snakelab.augmentation import Augmentation  # noqa: E402
from snakelab.camera import StereoRig  # noqa: E402
from snakelab.cascade import CascadeEstimator  # noqa: E402
from snakelab.dataset import frame_rng  # noqa: E402
from snakelab.descriptors import describe_stereo  # noqa: E402
from snakelab.estimation import ConfigurationEstimator  # noqa: E402
from snakelab.experiments.beyond import HELDOUT_SCENES, beyond_data, heldout_dataset, standard_split  # noqa: E402
from snakelab.experiments.common import benchmark_dataset  # noqa: E402
from snakelab.experiments.robustness import frame_outcomes, shifted_frame  # noqa: E402
from snakelab.geometry import stereo_geometry  # noqa: E402
from snakelab.pipeline import StereoPipeline  # noqa: E402
from snakelab.render import render_shape  # noqa: E402
from snakelab.rig_drift import BaseAnchor  # noqa: E402


class FitAnchoredCascade(CascadeEstimator):
    """The default cascade with segment 1's base learned at fit (the context before the change)."""

    anchor = "fit"


ESTIMATORS = {
    "default (base found per frame)": CascadeEstimator,
    "base learned at fit": FitAnchoredCascade,
    "paper's preset": ConfigurationEstimator.paper,
}
SHIFTS = (("clean", "none", None), ("rig turned 1 deg", "rig_rotation", 1.0),
          ("rig moved 2 mm", "rig_translation", 2.0))
FIXED_MOVES = (("1 deg about one axis, whole batch", "fixed", {"rotation": np.radians([0.6, 0.8, 0.0])}),
               ("2 mm in one direction, whole batch", "fixed", {"translation": [0.0016, 0.0, 0.0012]}))


def _row(name, P, E, robot) -> dict:
    s = metrics.error_summary(P, E, robot)
    seen = np.isfinite(E).all(axis=2)
    refused = float(np.mean(~np.isfinite(P).all(axis=2)[seen]))
    return {"name": name, "segments": s["per_segment"], "geodesic": s["geodesic"],
            "tip": s["tip_error_pct_of_length"], "overall": s["overall"], "refused": refused}


def _print(rows, clean=None) -> None:
    n_seg = len(rows[0]["segments"])
    head = "".join(f"  seg {k + 1:<4}" for k in range(n_seg))
    extra = "  x clean  wrong  flagged  'moved'" if clean else ""
    print(f"  {'':50s}{head}  geodesic  tip[%L]  pooled  refused" + extra)
    for r in rows:
        segs = "".join(f"  {v:8.3f}" for v in r["segments"])
        ratio = (f"  {r['overall'] / clean[r['estimator']]:6.2f}x  {100 * r['silently_wrong']:4.1f} %"
                 f"  {100 * r['flagged']:5.1f} %  {'yes' if r['drift_warning'] else 'no'}" if clean else "")
        print(f"  {r['name'][:50]:50s}{segs}  {r['geodesic']:8.3f}  {r['tip']:7.3f}  {r['overall']:6.3f}"
              f"  {100 * r['refused']:5.1f} %{ratio}")


def _describe(indices, segmenter, anchor=None, augment=None):
    ds = benchmark_dataset()
    out = []
    for i in indices:
        f = ds.frame(int(i))
        pair = (f.left, f.right) if augment is None else augment.copy_pair(f.left, f.right, int(i), 0)
        out.append(describe_stereo(*pair, segmenter))
    return out if anchor is None else anchor.shifts(out)


def _augmented_training(train, seg, anchor, H, E, G, n_jobs, aug):
    """The training rows with one copy (``aug``, an ``Augmentation``) of every training frame appended."""
    parts = Parallel(n_jobs=n_jobs)(delayed(_describe)(c, seg, None, aug) for c in np.array_split(train, 4 * n_jobs))
    descs = [d for part in parts for d in part]
    Hc = np.stack([d.descriptors for d in descs])
    Gc = np.stack([stereo_geometry(d) for d in descs])
    Gc[:, 0, :, 5:7] = anchor.base_positions(anchor.shifts(descs))
    Gc[~np.isfinite(Hc).all(axis=-1)] = np.nan
    return np.concatenate([H[train], Hc]), np.concatenate([E[train], E[train]]), np.concatenate([G[train], Gc])


def standard(n_jobs: int = 2, augment: bool = False) -> list:
    """The standard split's cached descriptors and geometry; segment 1's base registered in each
    frame as a fitted pipeline does it (``BaseAnchor`` learned from the training frames)."""
    ds = benchmark_dataset()
    H, E, G = beyond_data(ds, progress=False)
    train, test = standard_split(len(ds))
    seg = features.fit_segmenter(ds)
    chunks = np.array_split(train, 4 * n_jobs)
    descs = [d for part in Parallel(n_jobs=n_jobs)(delayed(_describe)(c, seg) for c in chunks) for d in part]
    anchor = BaseAnchor.learn(descs)
    S = np.full((len(ds), 2, 2), np.nan)
    S[train] = anchor.shifts(descs)
    del descs
    parts = Parallel(n_jobs=n_jobs)(delayed(_describe)(c, seg, anchor) for c in np.array_split(test, 4 * n_jobs))
    S[test] = np.concatenate(parts)
    G = G.copy()
    G[:, 0, :, 5:7] = anchor.base_positions(S)
    rows = []
    for name, make in ESTIMATORS.items():
        est = make()
        kw = (lambda rows: {}) if name == "paper's preset" else (lambda rows: {"geometry": G[rows]})
        t0 = time.perf_counter()
        est.fit(H[train], E[train], **kw(train))
        rows.append({**_row(name, est.predict(H[test], **kw(test)), E[test], ds.robot),
                     "fit_s": time.perf_counter() - t0})
    for name, aug in AUGMENTATIONS.items() if augment else ():  # the training frames and one copy of each
        t0 = time.perf_counter()
        Ha, Ea, Ga = _augmented_training(train, seg, anchor, H, E, G, n_jobs, aug)
        est = CascadeEstimator().fit(Ha, Ea, geometry=Ga)
        rows.append({**_row(name, est.predict(H[test], geometry=G[test]), E[test], ds.robot),
                     "fit_s": time.perf_counter() - t0})
    print("  fit time: " + ", ".join(f"{r['name']} {r['fit_s']:.1f} s" for r in rows))
    moved = np.hypot(*np.nanmean(S[test] - np.nanmean(S[train], axis=0), axis=1).T)
    print(f"  base registered in {100 * np.mean(np.isfinite(S).all(axis=(1, 2))):.1f} % of the frames; "
          f"training shifts RMS {np.round(anchor.spread, 2).tolist()} px; largest test shift {np.nanmax(moved):.2f} px")
    return rows


IMAGE_SHIFTS = tuple((f"blur sigma {v} px", "blur", v) for v in (1.0, 1.5, 2.0)) + tuple(
    (f"JPEG quality {v}", "jpeg", v) for v in (90, 50))
"""``--image-shifts``: the camera's blur and codec, applied to the test frames of a set fitted sharp."""

FOCAL_MOVES = (("focal length +2 %, whole batch", "focal", 1.02), ("focal length -2 %, whole batch", "focal", 0.98))
"""The lens zoomed after fit (the whole batch)."""

AUGMENTATIONS = {"default + augmentation": Augmentation(),
                 "default + photometric augmentation": Augmentation(rotation_deg=0.0, focal_change=0.0)}
"""``--augment``: the default with all of ``Augmentation()`` (photometric shifts, turns and zooms),
and with its photometric shifts alone."""


def _frame_shares(P, P_clean) -> dict:
    """Shares of frames silently wrong and flagged against the same pipeline's clean twins
    (``experiments.robustness.frame_outcomes``: a finite segment moved by > 10 deg; a segment NaN)."""
    wrong, flagged = frame_outcomes(P, P_clean)
    return {"silently_wrong": float(np.mean(wrong)), "flagged": float(np.mean(flagged))}


def heldout_pipelines(colors, train_l, train_r, E, augment: bool, n_clusters=None) -> dict:
    """The pipelines of the held-out rows, fitted on the training pairs, and their fit times [s]."""
    makes = dict(ESTIMATORS)
    if augment:
        makes = {"default": CascadeEstimator, **dict.fromkeys(AUGMENTATIONS, CascadeEstimator),
                 "paper's preset": ConfigurationEstimator.paper}
    pipes, times = {}, {}
    for name, make in makes.items():
        method = "paper" if name == "paper's preset" else "cascade"
        pipe = StereoPipeline(segment_colors=colors, n_clusters=n_clusters, method=method,
                              estimator=None if method == "paper" else make(), augment=AUGMENTATIONS.get(name))
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            pipes[name] = pipe.fit(train_l, train_r, E)
        times[name] = time.perf_counter() - t0
    return pipes, times


def _test_pairs(ds, scene, shift, strength, test):
    if shift == "fixed":  # one move of the whole rig for the batch, as a bump does
        rig = ds.rig.moved(**strength)
    elif shift == "focal":
        rig = StereoRig.default(focal_px=scene["focal_px"] * strength, distance=scene["distance"],
                                baseline=scene["baseline"], elevation=np.radians(scene["elevation_deg"]),
                                azimuth=np.radians(scene["azimuth_deg"]))
    else:
        return [shifted_frame(shift, strength, ds.robot, ds.rig, ds.shape(i), ds.seed, i, ds.render_options)
                for i in test]
    pairs = [render_shape(ds.robot, rig, ds.shape(i), frame_rng(ds.seed, i), **ds.render_options) for i in test]
    return [(f.left, f.right) for f in pairs]


def heldout(n_train: int, n_test: int, image_shifts: bool = False, scene: str = "A", augment: bool = False,
            n_clusters=None) -> list:
    spec = HELDOUT_SCENES[scene]
    ds = heldout_dataset(n_train + n_test, scene=spec, progress=False)
    frames = [ds.frame(i) for i in range(n_train)]
    pipes, times = heldout_pipelines(ds.robot.colors, [f.left for f in frames], [f.right for f in frames],
                                     ds.targets[:n_train], augment, n_clusters)
    del frames
    print("  fit time: " + ", ".join(f"{k} {v:.1f} s" for k, v in times.items()))
    test = range(n_train, n_train + n_test)
    E = ds.targets[n_train:n_train + n_test]
    rows, clean = [], {}
    for label, shift, strength in SHIFTS + FIXED_MOVES + FOCAL_MOVES + (IMAGE_SHIFTS if image_shifts else ()):
        pairs = _test_pairs(ds, spec, shift, strength, test)
        print(f"  ({label} ...)", file=sys.stderr, flush=True)
        for name, pipe in pipes.items():
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                P = pipe.predict_many([p[0] for p in pairs], [p[1] for p in pairs], progress=False)
            warned = any("moved since fit" in str(w.message) for w in caught)
            clean.setdefault(name, P)
            rows.append({**_row(f"{label}: {name}", P, E, ds.robot), **_frame_shares(P, clean[name]), "estimator": name,
                         "shift": label, "drift_warning": warned, "fit_s": times[name]})
    return rows


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--train", type=int, default=600, help="held-out scene: training frames")
    p.add_argument("--test", type=int, default=300, help="held-out scene: test frames per shift")
    p.add_argument("--skip-standard", action="store_true")
    p.add_argument("--skip-heldout", action="store_true")
    p.add_argument("--image-shifts", action="store_true", help="also blur sigma 0.5-2 px and JPEG quality 90-30")
    p.add_argument("--scene", choices=sorted(HELDOUT_SCENES), default="A", help="held-out scene (HELDOUT_SCENES)")
    p.add_argument("--n-clusters", type=int, default=None,
                   help="held-out scene: the segmenter's K-means clusters (default n_seg + 2)")
    p.add_argument("--augment", action="store_true",
                   help="the default with training augmentation (Augmentation()) beside the default and the preset")
    args = p.parse_args(argv)
    out = {}
    if not args.skip_standard:
        print("1. standard benchmark, 50 % training (1741 frames), median errors [deg]")
        out["standard"] = standard(augment=args.augment)
        _print(out["standard"])
    if args.skip_heldout:
        return out
    print(f"\n2. held-out scene {args.scene}, {args.train} training frames, {args.test} test frames per shift [deg]")
    out["heldout"] = heldout(args.train, args.test, args.image_shifts, args.scene, args.augment,
                             args.n_clusters)
    clean = {r["estimator"]: r["overall"] for r in out["heldout"] if r["shift"] == "clean"}
    _print(out["heldout"], clean)
    return out


if __name__ == "__main__":
    main()
