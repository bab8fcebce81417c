"""The learned estimate refined against both images of a calibrated rig, on the standard split.

One job: the ``refinement`` study. The benchmark's rig is given as a stereo calibration gives
it (``StereoRig.from_opencv(**rig.to_opencv())``: no world frame); a ``refinement.Refiner``
places the robot's base from labelled training frames; the default estimator (the cascade)
and the paper's, fitted on the training half's cached descriptors, are scored on a sample of
test frames before and after refinement (edges from the data set's own segmenter).

Examples
--------
>>> sorted(LEVELS["quick"])
['n_test', 'pose_frames']
"""

from __future__ import annotations

import warnings
from types import MappingProxyType

import numpy as np

from .. import features
from ..camera import StereoRig
from ..estimation import ConfigurationEstimator
from ..kinematics import rotation_angle
from ..refinement import RefinementWarning, Refiner, held_out_estimates
from ..studies import Study
from .beyond import STANDARD_DATA, score_estimates

__all__ = ["LEVELS", "STUDY", "refinement_study"]

LEVELS = MappingProxyType({
    "full": MappingProxyType({"n_test": 200, "pose_frames": 60}),
    "quick": MappingProxyType({"n_test": 6, "pose_frames": 10}),
})
"""Test frames refined and labelled frames the base is placed from, per level (read-only)."""


def _edges(segmenter, dataset, indices) -> list:
    out = []
    for i in indices:
        f = dataset.frame(int(i))
        out.append((segmenter.segment_edges(f.left).points, segmenter.segment_edges(f.right).points))
    return out


def refinement_study(dataset, H, E, G, train, test, *, n_test: int = 200, pose_frames: int = 60,
                     seed: int = 0) -> dict:
    """Learned against refined estimates on test frames of a data set, with its rig as a calibration.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        The frames (their rig and robot).
    H, E, G : numpy.ndarray
        Its descriptors, targets [rad] and segment geometry (``beyond.beyond_data``).
    train, test : numpy.ndarray of int
        The frame split.
    n_test : int
        Test frames refined (drawn from ``test`` with ``seed``).
    pose_frames : int
        Training frames (evenly spread) the base is placed from.
    seed : int
        The test sample's seed.

    Returns
    -------
    dict
        ``n_test``, ``n_train``, the base pose (``base_error_deg``, ``base_error_mm``,
        ``base_outline_residual_px``) and per estimator (``default``, ``paper``) the
        ``learned`` and ``refined`` scores (``beyond.score_estimates``; refined with the prior
        of the estimator's own errors, ``refinement.learned_prior`` of ``held_out_estimates``),
        its ``prior_sigma`` [rad] per segment and the number of ``warnings``.
    """
    seg = features.fit_segmenter(dataset)
    pose_idx = train[np.linspace(0, len(train) - 1, min(pose_frames, len(train))).round().astype(int)]
    refiner = Refiner(StereoRig.from_opencv(**dataset.rig.to_opencv()), robot=dataset.robot)
    pose_edges = _edges(seg, dataset, pose_idx)
    refiner.fit(pose_edges, E[pose_idx])
    pose = refiner.base_pose_
    idx = np.sort(np.random.default_rng(seed).choice(test, min(n_test, len(test)), replace=False))
    edges = _edges(seg, dataset, idx)
    out = {"n_test": int(len(idx)), "n_train": int(len(train)),
           "base_error_deg": float(np.rad2deg(rotation_angle(pose.rotation, dataset.rig.left.R))),
           "base_error_mm": float(np.linalg.norm(pose.translation - dataset.rig.left.t) * 1e3),
           "base_outline_residual_px": float(pose.outline_residual)}
    makers = {"default": (ConfigurationEstimator, True), "paper": (ConfigurationEstimator.paper, False)}
    for name, (make, geometry) in makers.items():
        def fit_predict(tr, te, make=make, geometry=geometry):
            est = make().fit(H[tr], E[tr], **({"geometry": G[tr]} if geometry else {}))
            return est.predict(H[te], **({"geometry": G[te]} if geometry else {}))
        P = fit_predict(train, idx)
        sample, cv = held_out_estimates(lambda tr, te, f=fit_predict: f(train[tr], train[te]), len(train))
        prior = Refiner(refiner.rig, robot=dataset.robot, base_pose=(pose.rotation, pose.translation),
                        prior_sigma="learned")
        prior.fit(pose_edges, E[pose_idx], estimates=cv, estimates_true=E[train[sample]])
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", RefinementWarning)
            R, _ = prior.refine_many(P, edges)
        out[name] = {"learned": score_estimates(P, E[idx], dataset.robot),
                     "refined": score_estimates(R, E[idx], dataset.robot), "warnings": len(caught),
                     "prior_sigma": [float(v) for v in prior.prior_sigma_]}
    return out


def _refinement(ctx) -> dict:
    d = ctx.data["beyond"]
    return refinement_study(ctx.dataset, d["H"], d["E"], d["G"], d["train"], d["test"], seed=ctx.seed,
                            **LEVELS[ctx.level])


def _summary(results: dict) -> dict:
    r = results["refinement"]
    return {"refinement": {name: {stage: {"per_segment_geodesic_deg": r[name][stage]["per_segment_geodesic"],
                                          "tip_pct_of_length": r[name][stage]["tip_error_pct_of_length"]}
                                  for stage in ("learned", "refined")} for name in ("default", "paper")}}


def _rows(summary: dict) -> list:
    rows = []
    for name, entry in summary.get("refinement", {}).items():  # none in results made before it
        for stage in ("learned", "refined"):
            e = entry[stage]
            rows.append((f"refinement: {name} estimator, {stage}, per segment [deg] / tip [% of length]", "-",
                         ", ".join(f"{v:.2f}" for v in e["per_segment_geodesic_deg"])
                         + f" / {e['tip_pct_of_length']:.2f}"))
    return rows


STUDY = Study("refinement", _refinement, lambda ctx: dict(LEVELS[ctx.level]), plan=False, needs=(STANDARD_DATA,),
              summary=_summary, rows=_rows)
"""The refinement study as a study record (rows: each estimator learned and refined)."""
