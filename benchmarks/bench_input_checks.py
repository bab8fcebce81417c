"""The default pipeline's input checks on the held-out scene: what each refuses, what it saves, what it costs.

The default ``StereoPipeline()`` is fitted on the images of the first ``--train`` frames of
``experiments.beyond.HELDOUT_SCENE`` (nothing tuned on it); the next ``--test`` frames are
rendered clean and with one object of a colour near a marker's
(``experiments.robustness.shifted_frame("near_marker", 1, ...)``), and with ``--sweep`` under
every setting of the robustness study's distractor sweep (``robustness.FAMILIES["distractors"]``:
size, gap to the robot, colour distance to a marker, count, one camera). The fitted input model
is then varied one check at a time (``dataclasses.replace`` of ``input_model_``: the novelty
factor over a sweep, the stereo row check off) on the very same described frames. Printed,
side by side in one run:

1. Per check setting: the share of segment estimates refused (NaN) on the clean frames
   (false refusals; target <= 0.5 %), and with the distractor the frames silently wrong
   (some segment more than ``WRONG_DEG`` from its clean twin without being NaN) and
   flagged (a segment NaN that the clean twin has); with ``--sweep``, the silently wrong
   frames of every distractor setting (target <= 2 % each) and their worst: the trade-off
   curve of refused against silently wrong per check.
2. The per-frame cost of the checks (``InputModel.check`` + ``trusted`` + ``place_base``,
   which registers the base once per batch) against ``predict_many`` of the whole pipeline
   (which runs them) on the same frames, and the ratio (target <= 20 %); best of
   ``--rounds`` alternating rounds.

    .venv/bin/python benchmarks/bench_input_checks.py [--train 600] [--test 200] [--rounds 3] [--sweep]
        [--pipeline PATH: the fitted pipeline saved there, and loaded from there when it exists]
"""

from __future__ import annotations

import argparse
import copy
import os
import time
import warnings
from dataclasses import replace

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from snakelab import persistence  # noqa: E402
from snakelab.descriptors import describe_stereo  # noqa: E402
from snakelab.experiments.beyond import heldout_dataset  # noqa: E402
from snakelab.experiments.robustness import FAMILIES, SHIFTS, WRONG_DEG, frame_outcomes, shifted_frame  # noqa: E402
from snakelab.geometry import stereo_geometry  # noqa: E402
from snakelab.pipeline import StereoPipeline  # noqa: E402

TARGET_REFUSED = 0.005
TARGET_COST = 0.20
NOVELTY = (1.5, 2.0, 2.5, 3.0, None)


def _estimate(pipe, model, descs):
    """The pipeline's estimates of described frames with another input model (its predict path)."""
    H = model.trusted(descs, pipe.roi_)
    G = np.stack([stereo_geometry(d) for d in descs])
    model.place_base(G, descs)
    G[~np.all(np.isfinite(H), axis=-1)] = np.nan
    return pipe.estimator_.predict(H, geometry=G)


def _fitted(ds, n_train: int, path=None) -> StereoPipeline:
    """The default pipeline fitted on the first ``n_train`` frames (read from ``path`` when saved there)."""
    if path is not None and os.path.exists(path):
        return persistence.load(path)
    frames = [ds.frame(i) for i in range(n_train)]
    pipe = StereoPipeline(segment_colors=ds.robot.colors)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pipe.fit([f.left for f in frames], [f.right for f in frames], ds.targets[:n_train])
    if path is not None:
        persistence.save(pipe, path)
    return pipe


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--train", type=int, default=600)
    p.add_argument("--test", type=int, default=200)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--sweep", action="store_true", help="every distractor setting of the robustness study")
    p.add_argument("--pipeline", default=None, help="fitted pipeline file (written when missing)")
    args = p.parse_args(argv)
    ds = heldout_dataset(args.train + args.test, progress=False)
    pipe = _fitted(ds, args.train, args.pipeline)
    test = range(args.train, args.train + args.test)
    settings = [("none", None), ("near_marker", 1)]
    if args.sweep:
        settings += [(k, v) for k in FAMILIES["distractors"] for v in SHIFTS[k][1]]
    min_area = pipe.input_model_.min_area
    descs = {}
    for s, v in settings:
        pairs = [shifted_frame(s, v, ds.robot, ds.rig, ds.shape(i), ds.seed, i, ds.render_options) for i in test]
        descs[(s, v)] = [describe_stereo(a, b, pipe.segmenter_, min_area=min_area) for a, b in pairs]
        if s == "none":
            clean_pairs = pairs
    base = pipe.input_model_
    variants = {f"novelty {f}, rows on" if f else "novelty off, rows on": replace(base, max_novelty=f)
                for f in NOVELTY}
    no_rows = np.full_like(base.row_tolerance, np.inf)
    variants["novelty 2.0 (default), rows off"] = replace(base, row_tolerance=no_rows)
    variants["every check off"] = replace(base, max_novelty=None, row_tolerance=no_rows)
    print(f"1. held-out scene, {args.train} training frames, {args.test} test frames (clean / one distractor "
          f"near a marker colour); silently wrong: > {WRONG_DEG:.0f} deg from the clean twin, not NaN")
    print(f"  {'input model':36s}  refused clean  silently wrong  flagged"
          + ("   worst of the sweep" if args.sweep else ""))
    out = {"variants": {}}
    seen = np.all(np.isfinite(ds.targets[args.train:args.train + args.test]), axis=2)
    for name, model in variants.items():
        clean = _estimate(pipe, model, descs[("none", None)])
        refused = float(np.mean(~np.isfinite(clean).all(axis=2)[seen]))
        counts = {}
        for key in settings[1:]:
            wrong, flagged = frame_outcomes(_estimate(pipe, model, descs[key]), clean)
            counts[key] = (int(wrong.sum()), int(flagged.sum()))
        n = args.test
        worst = max(settings[1:], key=lambda k: counts[k][0])
        out["variants"][name] = {"refused": refused, "counts": {f"{k} {v}": c for (k, v), c in counts.items()}}
        w, f = counts[("near_marker", 1)]
        print(f"  {name:36s}  {100 * refused:9.2f} %  {w:4d} of {n} frames  {f:4d} of {n}"
              + (f"   {counts[worst][0]} of {n} ({worst[0]} {worst[1]})" if args.sweep else ""))
    if args.sweep:
        print(f"\n   the sweep: frames silently wrong / flagged of {args.test}, per setting, per input model")
        names = list(variants)
        print("  " + f"{'setting':26s}" + "".join(f"{n[:18]:>20s}" for n in names))
        for key in settings[1:]:
            pairs = [out["variants"][n]["counts"][f"{key[0]} {key[1]}"] for n in names]
            cells = "".join(f"{f'{w} / {f}':>20s}" for w, f in pairs)
            print(f"  {key[0] + ' ' + str(key[1]):26s}{cells}")
    L, R = [a for a, _ in clean_pairs], [b for _, b in clean_pairs]
    best = {"predict_many": np.inf, "checks": np.inf}
    for _ in range(args.rounds):
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            pipe.predict_many(L, R)
        best["predict_many"] = min(best["predict_many"], time.perf_counter() - t0)
        batch = [copy.copy(d) for d in descs[("none", None)]]  # new objects: nothing of an earlier round is reused
        t0 = time.perf_counter()
        base.check(batch, pipe.roi_)
        base.trusted(batch, pipe.roi_)
        base.place_base(np.stack([stereo_geometry(d) for d in batch]), batch)
        best["checks"] = min(best["checks"], time.perf_counter() - t0)
    n = len(L)
    ratio = best["checks"] / best["predict_many"]
    print(f"\n2. per frame: predict_many {1000 * best['predict_many'] / n:.2f} ms, the checks "
          f"{1000 * best['checks'] / n:.2f} ms: {100 * ratio:.1f} % of predict (target <= {100 * TARGET_COST:.0f} %)")
    out.update(best, ratio=ratio)
    return out


if __name__ == "__main__":
    main()
