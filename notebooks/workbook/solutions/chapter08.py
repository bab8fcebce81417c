"""Solutions of chapter 08's exercises (beyond the paper): a wider workspace, the fed-forward parent, more data.

Exercise 1 samples the workspace (no images); exercise 2 uses the quick benchmark
(``reproduce.LEVELS["quick"]``, cached) and its 50/50 split; exercise 3 reads the learning
curve the chapter shows (the benchmark's JSON beside the notebook, the full-scale results
of ``make reproduce``, or the quick level).
"""

from __future__ import annotations

import json

import numpy as np

from snakelab import experiments, reproduce
from snakelab.estimation import ConfigurationEstimator
from snakelab.experiments import beyond

from ..chapters import COMMITTED_SUMMARY, REPO_ROOT

__all__ = ["exercise_1", "exercise_2", "exercise_3"]

LEARNING_CURVE_JSON = REPO_ROOT / "notebooks" / "data" / "08-learning-curve.json"
"""The learning curve ``benchmarks/bench_learning_curve.py --json`` writes for chapter 08."""


def exercise_1(n_samples: int = 20_000, seed: int = 0) -> dict:
    """The twist floor under segment 3 in the standard (45 deg) and the wide (70 deg) workspace.

    The twist of segment 2's end frame about its own tangent comes from composing two
    bends in different planes; the more each segment may bend, the larger that twist
    and the more the configurations sharing one tangent differ in it. So the floor under
    any estimate of segment 3 from its own view grows with the workspace (in the wide one
    it is between two and three times the standard one's), while segment 2's stays zero in both: its
    parent frame is a single constant-curvature bend of the fixed base, without twist.

    Parameters
    ----------
    n_samples : int
        Workspace configurations per workspace (``beyond.twist_floor``).
    seed : int
        Their seed.

    Returns
    -------
    dict
        Per workspace name: ``beyond.twist_floor``'s ``floor_per_axis_deg``,
        ``floor_geodesic_deg`` and ``median_abs_twist_deg`` (index 0: segment 1).
    """
    keys = ("floor_per_axis_deg", "floor_geodesic_deg", "median_abs_twist_deg")
    out = {}
    for workspace in ("standard", "wide"):
        r = beyond.twist_floor(n_samples, seed, workspace, n_query=min(2000, n_samples // 4))
        out[workspace] = {k: r[k] for k in keys}
    return out


def exercise_2(n_frames=None, cache_dir=None) -> dict:
    """What feeding the parent rotation forward buys each segment, estimated and true.

    Relative targets without context must guess the parent's twist from segment k's
    own view; fed the *estimated* parent rotation, segments 2 and 3 improve, segment 3 the
    most (its parent carries the twist that its image cannot show). Segment 1 has no
    parent (its input is the fixed base): its error is the same in all three rows. The
    true parent (an oracle) shows how much of the distal error is the parent's own error
    passed on.

    Parameters
    ----------
    n_frames : int or None
        Frames of the benchmark (default: the quick level's).
    cache_dir : str, os.PathLike or None
        Cache folder.

    Returns
    -------
    dict
        ``no_context``, ``parent_fed_forward`` and ``true_parent``: median per-axis error
        per segment [deg] on the test half.
    """
    ds = experiments.benchmark_dataset(n_frames or reproduce.LEVELS["quick"]["n_frames"], cache_dir=cache_dir,
                                       progress=False)
    H, E, G = beyond.beyond_data(ds, cache_dir=cache_dir, n_jobs=1, progress=False)
    train, test = beyond.standard_split(len(ds))
    out = {}
    for key, name in (("no_context", "relative targets R_{k-1}^T R_k, no context"),
                      ("parent_fed_forward", "relative + parent fed forward")):
        est = ConfigurationEstimator(**beyond.VARIANTS[name][1])
        r = beyond.fit_and_score(est, H, E, G, train, test, ds.robot, oracle=key == "parent_fed_forward")
        out[key] = r["per_segment"]
        if "oracle" in r:
            out["true_parent"] = r["oracle"]["per_segment"]
    return out


def _curve_points(points):
    if points is not None:
        return list(points)
    if LEARNING_CURVE_JSON.is_file():
        return [p for p in json.loads(LEARNING_CURVE_JSON.read_text())["points"] if "error" not in p]
    stored, _ = reproduce.load_full_results(REPO_ROOT / "results", COMMITTED_SUMMARY)
    results = stored if stored is not None and "beyond_learning_curve" in stored else \
        reproduce.run_studies("quick", seed=0, progress=False)
    return results["beyond_learning_curve"]["points"]


def exercise_3(points=None, target_deg: float = 0.25) -> dict:
    """A power law ``e(n) = a n^-p`` through the learning curve: the gain per doubling, the frames a target needs.

    Up to 30 000 training frames the cascade's error falls close to a straight line in log-log
    axes (no floor in sight yet). The stored curve bends slightly: from 1741 frames on, the
    doublings remove 18 %, 15 % and 13 % of the error, and the last step (13 928 to 30 000
    frames) about 12 %. A power law removes the same share ``1 - 2^-p`` at every doubling and
    reaches the target at ``n = (target / a)^(-1/p)`` frames; the fit's largest relative
    residual says how well it describes the curve.

    Parameters
    ----------
    points : sequence of dict or None
        Learning-curve points (``n_train``, ``median_error_deg``); None: the curve the
        chapter shows (``LEARNING_CURVE_JSON``, else the results of ``make reproduce``,
        else the quick level).
    target_deg : float
        The overall median error to reach [deg], > 0.

    Returns
    -------
    dict
        ``a``, ``p``, ``gain_per_doubling`` (share of the error removed), ``n_for_target``,
        ``largest_relative_residual`` and ``n_train`` (the sizes fitted).

    Raises
    ------
    ValueError
        Fewer than two points, or a target that is not positive.
    """
    if not target_deg > 0:
        raise ValueError(f"target_deg must be > 0, got {target_deg!r}")
    pts = _curve_points(points)
    if len(pts) < 2:
        raise ValueError(f"points must hold at least two learning-curve points, got {len(pts)}")
    n = np.array([p["n_train"] for p in pts], dtype=float)
    e = np.array([p["median_error_deg"] for p in pts], dtype=float)
    slope, intercept = np.polyfit(np.log(n), np.log(e), 1)
    p, a = -slope, float(np.exp(intercept))
    fitted = a * n ** -p
    return {"a": a, "p": float(p), "gain_per_doubling": float(1.0 - 2.0 ** -p),
            "n_for_target": float((target_deg / a) ** (-1.0 / p)) if p > 0 else float("inf"),
            "largest_relative_residual": float(np.max(np.abs(fitted - e) / e)), "n_train": n.astype(int).tolist()}
