"""Beyond the paper: why the distal segment is worst, the cascade, more data, a new scene.

One job: the studies of chapter 08 and of the ``beyond`` section of ``make reproduce``,
as tidy JSON dicts (degrees for angles, millimetres and % of length for positions).

* ``variants_study`` -- every idea on the standard 50/50 split, one row each (the paper's
  method, PCA level, per segment, rotation targets, cubic partitioned RBF, junction
  features, relative targets, the fed-forward parent, pooled distal segments, chained
  descriptors, absolute targets with context, the cross-validated default, and the
  default fed the *true* parent rotations as an oracle).
* ``distal_study`` -- the evidence: error against each segment's own bend and its
  absolute tilt, nearest-neighbour consistency in descriptor space (do near descriptors
  mean near rotations, absolute and relative?), what the true parent buys, and the floor
  that the unobservable twist of segment k-1's end frame puts under any estimate of a
  segment k >= 3 from its own view (``twist_floor``).
* ``learning_curve_study`` -- error, fit time and traced peak memory against the number
  of training frames on one fixed test set.
* ``heldout_scene_study`` -- ``HELDOUT_SCENE``, a scene the defaults were never tuned on
  (other marker colours, rig pose, focal length, background, lighting, noise): the
  default ``StereoPipeline()`` from its images beside the paper's method; ``HELDOUT_SCENE_B``
  is a second one built apart from the first (``HELDOUT_SCENES`` names both).
* ``STUDIES`` -- the four as study records of the reproduction; ``section_results`` runs
  them alone, ``reproduce_summary`` / ``reproduce_table_rows`` give their summary and rows.

The expensive loops are independent units (a variant, a training size): given an
``engine.Engine`` (``make reproduce`` passes its own) they run on it as ``variant_unit`` /
``curve_unit``, on local workers or a dask cluster and cached one by one; without one they
are mapped with ``joblib.Parallel``.

Examples
--------
>>> sorted(HELDOUT_SCENE)[:3]
['azimuth_deg', 'background', 'baseline']
"""

from __future__ import annotations

import dataclasses
import os
import time
import tracemalloc
from types import MappingProxyType

import numpy as np
from joblib import Parallel, delayed
from sklearn.base import clone
from sklearn.decomposition import PCA
from sklearn.neighbors import NearestNeighbors

from .. import features, kinematics, metrics
from .._checks import as_generator, check_positive_int
from ..camera import StereoRig
from ..cascade import frame_bases
from ..dataset import Dataset, make_dataset, sample_workspace
from ..estimation import ConfigurationEstimator, angles_to_rotations
from ..features import dataset_geometry
from ..geometry import junction_features
from ..pipeline import StereoPipeline
from ..robot import DEFAULT_COLORS_BGR, Robot
from ..studies import Need, Study, run, summarize, table_rows
from .common import PAPER, benchmark_context, check_study_data, frame_splitter

__all__ = ["FIXED_CASCADE", "HELDOUT_SCENE", "HELDOUT_SCENES", "HELDOUT_SCENE_B", "LEVELS", "STANDARD_DATA",
           "STUDIES", "VARIANTS", "beyond_data",
           "curve_unit", "distal_study", "fit_and_score", "heldout_dataset", "heldout_scene_study",
           "learning_curve_study",
           "oracle_parent_predict", "reproduce_summary", "reproduce_table_rows", "running_under_test",
           "score_estimates", "section_results", "standard_split",
           "twist_floor", "two_segment_example", "variant_unit", "variants_study"]

FIXED_CASCADE = MappingProxyType({"n_components": 0.95, "parent_weight": 0.3, "junction_weight": 0.3})
"""The cascade's hyperparameters at the middle of their grids: the variants' common ground."""

VARIANTS = MappingProxyType({
    "paper: pooled, PCA 85 %, thin-plate RBF, Euler targets": ("paper", {}),
    "paper, PCA 95 %": ("paper", {"n_components": 0.95}),
    "per segment, rotation targets (PCA 95 %)": ("paper", {"n_components": 0.95, "per_segment": True,
                                                          "target": "rotation"}),
    "+ cubic kernel, partitioned RBF": ("cascade", {**FIXED_CASCADE, "per_segment": True, "relative": False,
                                                   "parent_weight": 0.0, "junction_weight": 0.0}),
    "+ junction features (absolute targets)": ("cascade", {**FIXED_CASCADE, "per_segment": True,
                                                          "relative": False, "parent_weight": 0.0}),
    "relative targets R_{k-1}^T R_k, no context": ("cascade", {**FIXED_CASCADE, "per_segment": True,
                                                              "parent_weight": 0.0, "junction_weight": 0.0}),
    "relative + parent fed forward": ("cascade", {**FIXED_CASCADE, "per_segment": True,
                                                 "junction_weight": 0.0}),
    "relative + parent + junction, per segment": ("cascade", {**FIXED_CASCADE, "per_segment": True}),
    "relative + parent + junction, distal pooled": ("cascade", {**FIXED_CASCADE}),
    "+ chained descriptors (parent's 3 eigen-features)": ("cascade", {**FIXED_CASCADE, "chained": 3}),
    "relative + parent + junction, all pooled": ("cascade", {**FIXED_CASCADE, "per_segment": False}),
    "absolute targets + parent + junction, distal pooled": ("cascade", {**FIXED_CASCADE,
                                                                       "relative": False}),
    "default: cascade, cross-validated": ("cascade", {}),
})
"""Rows of ``variants_study``: name -> (``"paper"`` or ``"cascade"`` preset, overrides), each
adding or changing one idea (read-only)."""

DEFAULT_VARIANT = "default: cascade, cross-validated"
ORACLE_VARIANT = "oracle: the default fed the true parent rotations"

HELDOUT_SCENE = MappingProxyType({
    "colors": DEFAULT_COLORS_BGR[3:6], "focal_px": 700.0, "distance": 0.34, "baseline": 0.06,
    "elevation_deg": 28.0, "azimuth_deg": 35.0, "background": "plain", "noise_sigma": 2.0,
    "blur_sigma": 0.6, "brightness": 0.85, "seed": 7, "workspace": "standard",
})
"""A scene snakelab's defaults were never tuned on: yellow / magenta / cyan markers, a rig
raised to 28 deg and turned by 35 deg, 700 px focal length at 0.34 m with a 6 cm baseline,
the plain background, darker, blurred and with other sensor noise (read-only)."""

HELDOUT_SCENE_B = MappingProxyType({
    "colors": ((20, 115, 240), (139, 230, 20), (230, 30, 90)), "focal_px": 560.0, "distance": 0.25,
    "baseline": 0.09, "elevation_deg": 6.0, "azimuth_deg": -60.0, "background": "fabric", "noise_sigma": 4.0,
    "blur_sigma": 0.9, "brightness": 1.1, "seed": 23, "workspace": "standard",
})
"""A second scene built apart from ``HELDOUT_SCENE`` and nothing tuned on either: orange /
spring-green / violet markers (hues 26, 154 and 258 deg, at least 25 deg from every marker
hue of the standard scene's red, green, blue and of the first held-out scene's yellow,
magenta, cyan), a rig almost level
(6 deg) and turned the other way (-60 deg), a wide lens (560 px focal length) close by
(0.25 m) with a 9 cm baseline, the ``"fabric"`` background (soft blotches in every hue,
where the standard scene has the bench and the first held-out scene the plain grey),
brighter light, more blur and more sensor noise (read-only). On this background the
segmenter's default ``n_seg + 2`` K-means clusters leave the orange and green markers without
a cluster (their masks are empty and ``fit`` raises); ``n_clusters=10`` gives each its own."""

HELDOUT_SCENES = MappingProxyType({"A": HELDOUT_SCENE, "B": HELDOUT_SCENE_B})
"""The held-out scenes by name (read-only)."""

LEVELS = MappingProxyType({
    "full": MappingProxyType({"sizes": (348, 871, 1741), "variants": tuple(VARIANTS), "heldout_train": 600,
                              "heldout_test": 400, "twist_samples": 100_000}),
    "quick": MappingProxyType({"sizes": (60, 150, 300), "variants": (
        "paper: pooled, PCA 85 %, thin-plate RBF, Euler targets", "relative + parent + junction, distal pooled",
        DEFAULT_VARIANT), "heldout_train": 60, "heldout_test": 40, "twist_samples": 20_000}),
})
"""Study sizes of the reproduce section per level (read-only). ``full``: the learning curve
stops at the 1741 training frames of the standard split (the benchmark script and chapter
08 go to 30 000 from a larger cached data set)."""

_TIP = "tip_error_pct_of_length"


# ---------------------------------------------------------------- data and scores

def running_under_test() -> bool:
    """Whether the code runs under pytest / nbval (chapter 08 then uses small settings).

    Returns
    -------
    bool
        True when ``PYTEST_CURRENT_TEST`` (set by pytest, inherited by nbval's kernel) or
        ``SNAKELAB_SMALL`` is in the environment.

    Examples
    --------
    >>> running_under_test()   # doctests run under pytest
    True
    """
    return "PYTEST_CURRENT_TEST" in os.environ or "SNAKELAB_SMALL" in os.environ


def beyond_data(dataset: Dataset, H=None, *, cache_dir=None, n_jobs: int = 2, progress: bool = True):
    """Descriptors, targets and segment geometry of a data set (descriptors and geometry cached).

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        The frames.
    H : numpy.ndarray or None
        Its radial descriptors if already loaded (``features.dataset_descriptors``).
    cache_dir : path or None
        Cache folder (None: beside the data set).
    n_jobs : int
        joblib workers for frames not yet cached.
    progress : bool
        ``tqdm.auto`` bars.

    Returns
    -------
    H : numpy.ndarray, shape (n, n_seg, 240)
        Radial descriptors.
    E : numpy.ndarray, shape (n, n_seg, 3)
        ZYX Euler targets [rad].
    G : numpy.ndarray, shape (n, n_seg, 2, 7)
        ``features.dataset_geometry``.
    """
    if H is None:
        H = features.dataset_descriptors(dataset, cache_dir=cache_dir, n_jobs=n_jobs, progress=progress)
    G = dataset_geometry(dataset, cache_dir=cache_dir, n_jobs=n_jobs, progress=progress)
    return H, dataset.targets, G


def standard_split(n_frames: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The 50/50 frame split of the studies (``frame_splitter(0.5, 1, seed)``), sorted.

    Parameters
    ----------
    n_frames : int
        Frames of the data set.
    seed : int
        The split's seed.

    Returns
    -------
    train, test : numpy.ndarray of int
        Frame indices (``floor(n / 2)`` for training).

    Examples
    --------
    >>> train, test = standard_split(10)
    >>> len(train), len(test), len(set(train) | set(test))
    (5, 5, 10)
    """
    train, test = next(frame_splitter(0.5, 1, seed).split(np.zeros(n_frames)))
    return np.sort(train), np.sort(test)


def score_estimates(P, E, robot: Robot) -> dict:
    """The measures every row reports: per-axis median, per segment, geodesic, tip position.

    Parameters
    ----------
    P, E : array_like, shape (n, n_seg, 3)
        Estimated and true ZYX Euler angles [rad].
    robot : snakelab.robot.Robot
        For the end-disk positions.

    Returns
    -------
    dict
        ``metrics.error_summary`` with the robot (degrees, mm, % of length).

    Examples
    --------
    >>> E = np.zeros((2, 3, 3))
    >>> score_estimates(E, E, Robot())["tip_error_mm"]
    0.0
    """
    return metrics.error_summary(P, E, robot)


def _estimator(kind: str, overrides: dict) -> ConfigurationEstimator:
    return ConfigurationEstimator.paper(**overrides) if kind == "paper" else ConfigurationEstimator(**overrides)


def fit_and_score(estimator, H, E, G, train, test, robot: Robot, *, oracle: bool = False,
                  trace_memory: bool = False) -> dict:
    """Fit a clone on the training frames, score it on the test frames (one unit of a study).

    Parameters
    ----------
    estimator : ConfigurationEstimator
        Cloned, then fitted with ``geometry=G[train]``.
    H, E, G : numpy.ndarray
        Descriptors, targets, geometry of all frames.
    train, test : array_like of int
        Frame indices.
    robot : snakelab.robot.Robot
        For the tip error.
    oracle : bool
        Also score the fitted cascade fed the true parent rotations (``oracle_parent_predict``).
    trace_memory : bool
        Measure the fit's peak of traced (Python and numpy) memory with ``tracemalloc``.

    Returns
    -------
    dict
        ``score_estimates`` of the test predictions, ``fit_s`` (wall), ``fit_cpu_s``
        (this process's CPU time, less sensitive to a shared machine), ``predict_s``,
        ``peak_mib`` (if traced), ``n_train``, ``n_components`` and the cascade's
        ``best_params`` (if any); with ``oracle``, ``oracle`` (the same measures).
    """
    est = clone(estimator)
    if trace_memory:
        tracemalloc.start()
    t0, c0 = time.perf_counter(), time.process_time()
    est.fit(H[train], E[train], geometry=G[train])
    fit_s, fit_cpu = time.perf_counter() - t0, time.process_time() - c0
    peak = None
    if trace_memory:
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
    t0 = time.perf_counter()
    P = est.predict(H[test], geometry=G[test])
    out = score_estimates(P, E[test], robot)
    out.update(fit_s=fit_s, fit_cpu_s=fit_cpu, predict_s=time.perf_counter() - t0, n_train=int(len(train)),
               n_components=np.asarray(est.n_components_).tolist(), peak_mib=peak,
               best_params=getattr(est, "best_params_", None))
    if oracle:
        out["oracle"] = score_estimates(oracle_parent_predict(est, H[test], E[test], G[test]), E[test], robot)
    return out


def oracle_parent_predict(estimator: ConfigurationEstimator, H, E_true, G=None) -> np.ndarray:
    """A fitted cascade's estimates when every segment is fed its parent's *true* rotation.

    What the fed-forward parent would buy if it were exact: segment k's model gets
    ``R_{k-1}`` from ``E_true`` instead of the estimate, and (relative targets)
    ``R_k = R_{k-1}^true S_k``.

    Parameters
    ----------
    estimator : ConfigurationEstimator
        Fitted with ``cascade=True``.
    H : array_like, shape (n, n_seg, d)
        Descriptors.
    E_true : array_like, shape (n, n_seg, 3)
        True ZYX Euler angles [rad].
    G : array_like or None
        Geometry (needed when the cascade uses junction features).

    Returns
    -------
    numpy.ndarray, shape (n, n_seg, 3)
        Estimated angles [rad]; NaN where a segment is not visible.

    Raises
    ------
    ValueError
        Not a fitted cascade.
    """
    if not getattr(estimator, "cascade", False) or not hasattr(estimator, "models_"):
        raise ValueError("oracle_parent_predict needs a fitted ConfigurationEstimator with cascade=True")
    H, E_true = check_study_data(H, E_true)
    R_true = angles_to_rotations(E_true)
    J = (junction_features(G, frame_bases(G, estimator.base_, getattr(estimator, "base_anchor_", None)))
         if estimator.junction_used_ else None)
    group_of = {k: g for g, segs in enumerate(estimator.groups_) for k in segs}
    out = np.full(E_true.shape, np.nan)
    eye = np.broadcast_to(np.eye(3), (H.shape[0], 3, 3))
    for k in range(H.shape[1]):
        model = estimator.models_[group_of[k]]
        parent = eye if k == 0 else R_true[:, k - 1]
        ok = np.all(np.isfinite(H[:, k]), axis=1)
        if J is not None:
            ok &= np.all(np.isfinite(J[:, k]), axis=1)
        if model.uses_parent_descriptor:
            ok &= np.all(np.isfinite(H[:, k - 1]), axis=1)
        if not np.any(ok):
            continue
        angles = model.predict(H[ok, k], parent[ok] if model.uses_parent else None,
                               None if J is None else J[ok, k],
                               H[ok, k - 1] if model.uses_parent_descriptor else None)
        if estimator.relative and k > 0:
            angles = kinematics.euler_zyx(parent[ok] @ kinematics.rotation_from_euler_zyx(angles))
        out[ok, k] = angles
    return out


# ---------------------------------------------------------------- the variants

def _variant_unit(name, H, E, G, train, test, robot):
    kind, overrides = VARIANTS[name]
    res = fit_and_score(_estimator(kind, dict(overrides)), H, E, G, train, test, robot,
                        oracle=name == DEFAULT_VARIANT)
    res["name"] = name
    return res


def variant_unit(*, name, H, E, G, train, test, robot) -> dict:
    """One row of ``variants_study`` as a ``snakelab.engine`` unit (references and JSON in, JSON out).

    Parameters
    ----------
    name : str
        A key of ``VARIANTS``.
    H, E, G : engine references
        Descriptors, targets and geometry of all frames (``engine.ref``).
    train, test : list of int
        Frame indices.
    robot : dict
        ``dataclasses.asdict`` of the ``Robot`` (for the tip error).

    Returns
    -------
    dict
        ``fit_and_score``'s dict and ``name`` (the default's row with ``oracle``).
    """
    from .. import engine
    return _variant_unit(name, engine.load(H), engine.load(E), engine.load(G), np.asarray(train, dtype=int),
                         np.asarray(test, dtype=int), Robot(**robot))


def _unit_data(H, E, G, robot) -> dict:
    from .. import engine
    return {"H": engine.ref(H), "E": engine.ref(E), "G": engine.ref(G), "robot": dataclasses.asdict(robot)}


def _variants_plan(names, H, E, G, train, test, robot):
    from .. import engine
    data = _unit_data(H, E, G, robot)
    rows = yield [engine.Unit(variant_unit, {"name": n, **data, "train": np.asarray(train).tolist(),
                                             "test": np.asarray(test).tolist()},
                              label="beyond-variant", cost=3.0 if n == DEFAULT_VARIANT else 1.0) for n in names]
    return rows


def variants_study(H, E, G, train, test, robot: Robot, names=None, n_jobs: int = 1, engine=None) -> dict:
    """Every variant of ``VARIANTS`` fitted on ``train`` and scored on ``test``.

    Parameters
    ----------
    H, E, G : numpy.ndarray
        Descriptors ``(n, n_seg, D)``, targets ``(n, n_seg, 3)``, geometry ``(n, n_seg, 2, 7)``.
    train, test : array_like of int
        Frame indices.
    robot : snakelab.robot.Robot
        For the tip error.
    names : sequence of str or None
        Rows to run (default: all of ``VARIANTS``); the default's row adds the oracle row.
    n_jobs : int
        joblib workers (one variant each), without ``engine``.
    engine : snakelab.engine.Engine or None
        Where the variants run as units (``variant_unit``), cached one by one.

    Returns
    -------
    dict
        ``names`` and ``rows`` (each ``fit_and_score``'s dict), ``n_train``, ``n_test``.

    Raises
    ------
    ValueError
        An unknown variant name.
    """
    H, E = check_study_data(H, E)
    names = list(VARIANTS) if names is None else list(names)
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        raise ValueError(f"unknown variants {unknown}; known: {list(VARIANTS)}")
    if engine is None:
        rows = Parallel(n_jobs=n_jobs)(delayed(_variant_unit)(n, H, E, G, train, test, robot) for n in names)
    else:
        rows = engine.run_plan(_variants_plan(names, H, E, G, train, test, robot), "beyond_variants")
    out_rows = []
    for row in rows:
        oracle = row.pop("oracle", None)
        out_rows.append(row)
        if oracle is not None:  # angles only: its positions would mix true and estimated frames
            positions = {k: None for k in oracle if "position" in k or k.startswith("tip_")}
            out_rows.append({**oracle, **positions, "name": ORACLE_VARIANT, "fit_s": None,
                             "n_train": row["n_train"]})
    return {"study": "beyond_variants", "names": [r["name"] for r in out_rows], "rows": out_rows,
            "n_train": int(len(train)), "n_test": int(len(test))}


# ---------------------------------------------------------------- why the distal segment is worst

def _binned_medians(x, err, edges) -> list:
    """Median of ``err`` in each bin of ``x`` (NaN for an empty bin)."""
    idx = np.digitize(x, edges) - 1
    return [metrics.finite_median(err[idx == b]) for b in range(len(edges) - 1)]


def _minimal_frame(t: np.ndarray) -> np.ndarray:
    """The rotation taking z to the unit vector ``t`` about ``z x t`` (no twist): ``(n, 3, 3)``."""
    phi = np.arccos(np.clip(t[:, 2], -1.0, 1.0))
    delta = -np.arctan2(t[:, 1], t[:, 0])
    return kinematics.segment_rotation(np.pi / 2 - phi, delta)


def _twist(R: np.ndarray) -> np.ndarray:
    """Angle [rad] of ``R`` about its own third axis, relative to the minimal frame of that axis."""
    D = np.swapaxes(_minimal_frame(R[:, :, 2]), 1, 2) @ R   # a rotation about z
    return np.arctan2(D[:, 1, 0], D[:, 0, 0])


def two_segment_example(configs=((1.2, 0.4), (1.0, -1.1)), parent_error_deg: float = 2.0, seed=0) -> dict:
    """The chain of two segments worked through: what the paper regresses and what the cascade does.

    Segment k's relative rotation is eq. (2), ``R^{k-1}_k = segment_rotation(theta_L, delta)``
    (two degrees of freedom); segment 2's absolute rotation composes both (eq. 5),
    ``R^0_2 = R^0_1 R^1_2``, and its three ZYX angles are the paper's target. The cascade's
    target for segment 2 is ``S_2 = R^0_1^T R^0_2`` (``= R^1_2``: eqs. 3-4 give back its
    configuration) and its estimate is composed, ``R^0_2 = R^0_1 S_2``: an error in the
    parent passes on. Here the parent is off by ``parent_error_deg`` about a random axis and
    ``S_2`` is exact, so the composed segment 2 is off by the same angle.

    Parameters
    ----------
    configs : sequence of two (theta_L, delta)
        The two segments' configurations [rad].
    parent_error_deg : float >= 0
        The parent's error [deg].
    seed : int or numpy.random.Generator
        Seed of the error's axis.

    Returns
    -------
    dict
        ``euler_deg``: ZYX angles [deg] of ``R01``, ``R12`` and ``R02`` (the paper's
        targets for segments 1 and 2 are ``R01`` and ``R02``); ``relative_config_deg``:
        ``(theta_L, delta)`` of segment 2 read back from ``R^0_1^T R^0_2``;
        ``parent_error_deg`` and ``composed_error_deg`` (geodesic error of the composed
        segment 2).

    Raises
    ------
    ValueError
        A negative ``parent_error_deg`` or configurations of another shape.

    Examples
    --------
    >>> ex = two_segment_example()
    >>> [round(v, 6) for v in ex["relative_config_deg"]]   # segment 2's (theta_L, delta) read back
    [57.29578, -63.025357]
    >>> round(ex["composed_error_deg"], 6)
    2.0
    """
    from scipy.spatial.transform import Rotation

    c = np.asarray(configs, dtype=float)
    if c.shape != (2, 2):
        raise ValueError(f"configs must be two (theta_L, delta) pairs, got shape {c.shape}")
    if not np.isfinite(parent_error_deg) or parent_error_deg < 0:
        raise ValueError(f"parent_error_deg must be a non-negative angle in degrees, got {parent_error_deg!r}")
    R01, R12 = kinematics.segment_rotation(*c[0]), kinematics.segment_rotation(*c[1])
    R02 = R01 @ R12
    theta, delta = kinematics.segment_configuration(R01.T @ R02)
    axis = as_generator(seed).normal(size=3)
    R01_hat = R01 @ Rotation.from_rotvec(np.radians(parent_error_deg) * axis / np.linalg.norm(axis)).as_matrix()
    R02_hat = R01_hat @ (R01.T @ R02)
    euler = {name: np.degrees(kinematics.euler_zyx(R)).tolist() for name, R in (("R01", R01), ("R12", R12),
                                                                                ("R02", R02))}
    return {"euler_deg": euler, "relative_config_deg": [float(np.degrees(theta)), float(np.degrees(delta))],
            "parent_error_deg": float(parent_error_deg),
            "composed_error_deg": float(np.degrees(kinematics.rotation_angle(R02_hat, R02)))}


def twist_floor(n_samples: int = 100_000, seed: int = 0, workspace: str = "standard",
                n_neighbors: int = 50, n_query: int = 2000) -> dict:
    """The floor the invisible twist of segment k-1's end frame puts under segment k >= 3.

    Segment k's image shows its arc, hence its base tangent ``t_{k-1}``, but not how
    segment k-1's end frame is twisted about that tangent; that twist passes into
    ``R_k = R_{k-1} S_k``. For segment 2 the base frame ``R_1`` is a constant-curvature
    rotation of the fixed base, untwisted; for segment 3, ``R_2 = R_1 S_2`` has a twist
    that the configurations sharing one ``t_2`` spread over. The best any estimate from
    segment 3's view alone can do is the median twist of the configurations with (nearly)
    the same ``t_2``; the error that leaves is the floor, reported per-axis (Euler) and
    geodesic, for segments 2 (zero) and 3.

    Parameters
    ----------
    n_samples : int
        Workspace configurations sampled (``dataset.sample_workspace``).
    seed : int
        Their seed.
    workspace : str
        ``dataset.WORKSPACES`` name.
    n_neighbors : int
        Configurations with the nearest ``t_{k-1}`` that define the best twist guess.
    n_query : int
        Configurations the floor is measured on (held out of the neighbours).

    Returns
    -------
    dict
        ``median_abs_twist_deg`` per segment (its base frame's twist itself),
        ``floor_twist_deg`` (median error of the best guess), ``floor_per_axis_deg``
        and ``floor_geodesic_deg`` per segment (index 0: segment 1, no parent: 0).

    Examples
    --------
    >>> r = twist_floor(4000, n_query=300)
    >>> r["floor_geodesic_deg"][1] < 1e-6 < r["floor_geodesic_deg"][2]
    True
    """
    n_samples = check_positive_int(n_samples, "n_samples", minimum=2 * n_neighbors + 2)
    rng = as_generator(seed)
    configs = sample_workspace(n_samples, rng, 3, workspace)
    R = kinematics.chain(configs)
    n_q = min(int(n_query), n_samples // 2)
    out = {"median_abs_twist_deg": [0.0], "floor_twist_deg": [0.0], "floor_per_axis_deg": [0.0],
           "floor_geodesic_deg": [0.0], "n_samples": int(n_samples), "n_neighbors": int(n_neighbors)}
    for k in (1, 2):
        base = R[:, k - 1]
        tau = _twist(base)
        t = base[:, :, 2]
        nn = NearestNeighbors(n_neighbors=n_neighbors).fit(t[n_q:])
        _, idx = nn.kneighbors(t[:n_q])
        near = tau[n_q:][idx]
        guess = np.arctan2(np.median(np.sin(near), axis=1), np.median(np.cos(near), axis=1))
        err = np.abs(metrics.wrap_angle(guess - tau[:n_q]))
        # the best own-view estimate of R_k: the true arc, the base frame twisted by the guess
        M = _minimal_frame(t[:n_q])
        retwist = kinematics.rot_z(guess) @ np.swapaxes(kinematics.rot_z(tau[:n_q]), 1, 2)
        R_hat = M @ retwist @ np.swapaxes(M, 1, 2) @ R[:n_q, k]
        E_hat, E_k = kinematics.euler_zyx(R_hat), kinematics.euler_zyx(R[:n_q, k])
        out["median_abs_twist_deg"].append(float(np.degrees(np.median(np.abs(tau)))))
        out["floor_twist_deg"].append(float(np.degrees(np.median(err))))
        out["floor_per_axis_deg"].append(metrics.median_rotational_error_deg(E_hat, E_k))
        out["floor_geodesic_deg"].append(metrics.median_geodesic_error_deg(E_hat, E_k))
    return out


def _nn_consistency(H, E, train, test, variance: float = 0.95) -> dict:
    """Per segment: the rotation distance between each test sample and its descriptor's
    nearest training neighbour, absolute (``R_k``) and relative (``R_{k-1}^T R_k``)."""
    R = angles_to_rotations(E)
    parent = np.concatenate([np.broadcast_to(np.eye(3), (E.shape[0], 1, 3, 3)), R[:, :-1]], axis=1)
    rel = np.swapaxes(parent, -1, -2) @ R
    out = {"absolute_deg": [], "relative_deg": [], "descriptor_distance": []}
    for k in range(H.shape[1]):
        tr = train[np.all(np.isfinite(H[train, k]), axis=1)]
        te = test[np.all(np.isfinite(H[test, k]), axis=1)]
        pca = PCA(variance, svd_solver="full").fit(H[tr, k])
        nn = NearestNeighbors(n_neighbors=1).fit(pca.transform(H[tr, k]))
        dist, idx = nn.kneighbors(pca.transform(H[te, k]))
        j = tr[idx[:, 0]]
        out["absolute_deg"].append(float(np.degrees(np.median(kinematics.rotation_angle(R[te, k], R[j, k])))))
        out["relative_deg"].append(float(np.degrees(np.median(kinematics.rotation_angle(rel[te, k], rel[j, k])))))
        out["descriptor_distance"].append(float(np.median(dist) / np.sqrt(pca.explained_variance_[0])))
    return out


def distal_study(dataset: Dataset, H, E, G, train, test, *, estimator=None, twist_samples: int = 100_000,
                 seed: int = 0, bend_edges_deg=(0, 9, 18, 27, 36, 45), tilt_edges_deg=(0, 15, 30, 45, 60, 90, 135)):
    """Why the distal segment is worst: the evidence of chapter 08.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        Its configurations give each segment's own bend.
    H, E, G : numpy.ndarray
        Descriptors, targets, geometry.
    train, test : array_like of int
        Frame indices.
    estimator : ConfigurationEstimator or None
        The cascade to examine (default ``ConfigurationEstimator()``).
    twist_samples : int
        Workspace samples of ``twist_floor``.
    seed : int
        Seed of ``twist_floor``.
    bend_edges_deg, tilt_edges_deg : sequence of float
        Bins of the own bend ``theta0 - theta_L`` and of the absolute tilt (angle of the
        end tangent from the base's z axis) [deg].

    Returns
    -------
    dict
        ``bend`` / ``tilt``: bin edges and per-segment median per-axis error in each bin
        for the paper's method and the cascade; ``nearest_neighbour`` (``_nn_consistency``:
        median rotation distance to the nearest training descriptor, absolute and
        relative, per segment); ``oracle``: per-segment error with the estimated and with
        the true parent; ``twist``: ``twist_floor``; the per-segment errors of both methods.
    """
    H, E = check_study_data(H, E)
    robot = dataset.robot
    cascade = clone(ConfigurationEstimator() if estimator is None else estimator)
    cascade.fit(H[train], E[train], geometry=G[train])
    P_cascade = cascade.predict(H[test], geometry=G[test])
    P_paper = ConfigurationEstimator.paper().fit(H[train], E[train]).predict(H[test])
    P_oracle = oracle_parent_predict(cascade, H[test], E[test], G[test])
    bend = np.degrees(np.pi / 2 - dataset.configs[test, :, 0])
    tilt = np.degrees(np.arccos(np.clip(angles_to_rotations(E[test])[..., 2, 2], -1, 1)))
    out = {"study": "beyond_distal", "bend": {"edges_deg": list(bend_edges_deg)},
           "tilt": {"edges_deg": list(tilt_edges_deg)}}
    for name, P in (("paper", P_paper), ("cascade", P_cascade)):
        err = np.degrees(np.nanmedian(metrics.angle_errors(P, E[test]), axis=-1))   # per sample
        out["bend"][name] = [_binned_medians(bend[:, k], err[:, k], bend_edges_deg) for k in range(E.shape[1])]
        out["tilt"][name] = [_binned_medians(tilt[:, k], err[:, k], tilt_edges_deg) for k in range(E.shape[1])]
        out[f"{name}_per_segment_deg"] = metrics.median_error_per_segment_deg(P, E[test]).tolist()
        out[f"{name}_per_segment_geodesic_deg"] = score_estimates(P, E[test], robot)["per_segment_geodesic"]
    out["nearest_neighbour"] = _nn_consistency(H, E, train, test)
    out["oracle"] = {"estimated_parent_deg": out["cascade_per_segment_deg"],
                     "true_parent_deg": metrics.median_error_per_segment_deg(P_oracle, E[test]).tolist(),
                     "true_parent_geodesic_deg": score_estimates(P_oracle, E[test], robot)["per_segment_geodesic"]}
    out["twist"] = twist_floor(twist_samples, seed)
    return out


# ---------------------------------------------------------------- the learning curve

def _curve_unit(n, estimator, H, E, G, pool, test, robot):
    res = fit_and_score(estimator, H, E, G, np.sort(pool[:n]), test, robot, trace_memory=True)
    return {"n_train": int(n), "median_error_deg": res["overall"],
            "per_segment_median_error_deg": res["per_segment"],
            "per_segment_geodesic_error_deg": res["per_segment_geodesic"],
            _TIP: res[_TIP], "fit_s": res["fit_s"], "fit_cpu_s": res["fit_cpu_s"],
            "predict_s": res["predict_s"], "peak_mib": res["peak_mib"], "best_params": res["best_params"]}


def curve_unit(*, n, params, H, E, G, pool, test, robot) -> dict:
    """One point of ``learning_curve_study`` as a ``snakelab.engine`` unit.

    Parameters
    ----------
    n : int
        Training frames (``pool[:n]``).
    params : dict
        ``ConfigurationEstimator`` parameters (``get_params()``).
    H, E, G : engine references
        Descriptors, targets and geometry of all frames.
    pool, test : list of int
        Training frames in the order they are added; test frames.
    robot : dict
        ``dataclasses.asdict`` of the ``Robot``.

    Returns
    -------
    dict
        One learning-curve point.
    """
    from .. import engine
    return _curve_unit(int(n), ConfigurationEstimator(**params), engine.load(H), engine.load(E), engine.load(G),
                       np.asarray(pool, dtype=int), np.asarray(test, dtype=int), Robot(**robot))


def _curve_plan(sizes, estimator, H, E, G, pool, test, robot):
    from .. import engine
    data = _unit_data(H, E, G, robot)
    points = yield [engine.Unit(curve_unit, {"n": int(n), "params": estimator.get_params(), **data,
                                             "pool": pool.tolist(), "test": test.tolist()},
                                label="beyond-curve", cost=float(n)) for n in sizes]
    return points


def learning_curve_study(H, E, G, pool, test, sizes, robot: Robot, estimator=None, n_jobs: int = 1,
                         engine=None) -> dict:
    """Error and cost against the number of training frames, on one fixed test set.

    Parameters
    ----------
    H, E, G : numpy.ndarray
        Descriptors, targets, geometry of all frames.
    pool : array_like of int
        Training frames in the order they are added (size ``n`` trains on ``pool[:n]``).
    test : array_like of int
        Test frames (disjoint from ``pool``).
    sizes : sequence of int
        Training sizes.
    robot : snakelab.robot.Robot
        For the tip error.
    estimator : ConfigurationEstimator or None
        Default ``ConfigurationEstimator()``.
    n_jobs : int
        joblib workers (one size each; timings then share the machine), without ``engine``.
    engine : snakelab.engine.Engine or None
        Where the sizes run as units (``curve_unit``), cached one by one.

    Returns
    -------
    dict
        ``points``: one dict per size (``n_train``, ``median_error_deg``,
        ``per_segment_median_error_deg``, ``per_segment_geodesic_error_deg``,
        ``tip_error_pct_of_length``, ``fit_s``, ``fit_cpu_s``, ``predict_s``, ``peak_mib``
        (peak traced numpy and Python memory of the fit), ``best_params``).

    Raises
    ------
    ValueError
        A size beyond the pool, or a pool that meets the test set.
    """
    H, E = check_study_data(H, E)
    pool, test = np.asarray(pool), np.asarray(test)
    if np.intersect1d(pool, test).size:
        raise ValueError("pool and test share frames: the test set must be held out")
    sizes = [check_positive_int(n, "sizes") for n in sizes]
    if max(sizes) > pool.size:
        raise ValueError(f"sizes go up to {max(sizes)} but the pool holds {pool.size} frames")
    est = ConfigurationEstimator() if estimator is None else estimator
    if engine is None:
        points = Parallel(n_jobs=n_jobs)(delayed(_curve_unit)(n, est, H, E, G, pool, test, robot) for n in sizes)
    else:
        points = engine.run_plan(_curve_plan(sizes, est, H, E, G, pool, test, robot), "beyond_learning_curve")
    return {"study": "beyond_learning_curve", "points": points, "n_test": int(test.size)}


# ---------------------------------------------------------------- a scene never tuned on

def heldout_dataset(n_frames: int, *, scene=HELDOUT_SCENE, cache_dir=None, n_jobs: int = 2,
                    progress: bool = True) -> Dataset:
    """The frames of a held-out scene (cached like any data set).

    Parameters
    ----------
    n_frames : int
        Frames (a smaller set is a prefix of a larger one).
    scene : mapping or str
        ``HELDOUT_SCENE`` (the default), ``HELDOUT_SCENE_B``, a name of ``HELDOUT_SCENES``
        or a mapping with the same keys.
    cache_dir : path or None
        Cache folder.
    n_jobs : int
        Rendering workers.
    progress : bool
        ``tqdm.auto`` bar.

    Returns
    -------
    snakelab.dataset.Dataset
        The held-out scene's frames.

    Raises
    ------
    ValueError
        An unknown scene name or a scene mapping without the keys of ``HELDOUT_SCENE``.
    """
    s = _scene(scene)
    rig = StereoRig.default(focal_px=s["focal_px"], distance=s["distance"], baseline=s["baseline"],
                            elevation=np.radians(s["elevation_deg"]), azimuth=np.radians(s["azimuth_deg"]))
    return make_dataset(n_frames, s["seed"], s["workspace"], robot=Robot(colors=s["colors"]), rig=rig,
                        render_options={"background": s["background"], "noise_sigma": s["noise_sigma"],
                                        "blur_sigma": s["blur_sigma"], "brightness": s["brightness"]},
                        cache_dir=cache_dir, n_jobs=n_jobs, progress=progress)


def _scene(scene):
    if isinstance(scene, str):
        if scene not in HELDOUT_SCENES:
            raise ValueError(f"scene must be one of {sorted(HELDOUT_SCENES)} or a scene mapping, got {scene!r}")
        return HELDOUT_SCENES[scene]
    missing = sorted(set(HELDOUT_SCENE) - set(scene))
    if missing:
        raise ValueError(f"scene lacks the keys {missing} (a scene has those of HELDOUT_SCENE)")
    return scene


def heldout_scene_study(n_train: int = 600, n_test: int = 600, *, scene=HELDOUT_SCENE, cache_dir=None,
                        n_jobs: int = 2, progress: bool = True) -> dict:
    """The default ``StereoPipeline()`` and the paper's, trained and tested on a held-out scene.

    Both pipelines are fitted on the images of the first ``n_train`` frames (nothing of
    the scene is given to them but the images, the angles and the marker colours) and
    predict the images of the next ``n_test``.

    Parameters
    ----------
    n_train, n_test : int
        Training and test frames.
    scene : mapping or str
        The scene (``heldout_dataset``), ``HELDOUT_SCENE`` by default.
    cache_dir : path or None
        Cache folder of the scene's data set.
    n_jobs : int
        Rendering workers.
    progress : bool
        ``tqdm.auto`` bars.

    Returns
    -------
    dict
        ``default`` and ``paper``: ``score_estimates`` of each pipeline, its ``fit_s``,
        and the default's cross-validated ``best_params``; ``scene``: the scene's mapping.
    """
    n_train = check_positive_int(n_train, "n_train")
    n_test = check_positive_int(n_test, "n_test")
    scene = _scene(scene)
    ds = heldout_dataset(n_train + n_test, scene=scene, cache_dir=cache_dir, n_jobs=n_jobs, progress=progress)
    colors = ds.robot.colors

    def images(indices):
        frames = [ds.frame(int(i)) for i in indices]
        return [f.left for f in frames], [f.right for f in frames]

    train_l, train_r = images(range(n_train))
    test_l, test_r = images(range(n_train, n_train + n_test))
    E_train, E_test = ds.targets[:n_train], ds.targets[n_train:n_train + n_test]
    out = {"study": "beyond_heldout", "scene": dict(scene), "n_train": n_train, "n_test": n_test}
    for name, method in (("default", "cascade"), ("paper", "paper")):
        t0 = time.perf_counter()
        pipe = StereoPipeline(segment_colors=colors, method=method, on_suspicious_input="ignore")
        pipe.fit(train_l, train_r, E_train)
        fit_s = time.perf_counter() - t0
        P = pipe.predict_many(test_l, test_r, progress=False)
        out[name] = {**score_estimates(P, E_test, ds.robot), "fit_s": fit_s,
                     "best_params": getattr(pipe.estimator_, "best_params_", None)}
    return out


# ---------------------------------------------------------------- the study records

def _standard_data(ctx) -> dict:
    """The benchmark's descriptors, targets and geometry with the standard split and learning-curve pool."""
    ds = ctx.dataset
    H, E, G = beyond_data(ds, ctx.H, cache_dir=ctx.cache_dir, n_jobs=ctx.n_jobs, progress=ctx.progress)
    train, test = standard_split(len(ds), ctx.seed)
    return {"H": H, "E": E, "G": G, "train": train, "test": test,
            "pool": np.random.default_rng(ctx.seed).permutation(train)}


STANDARD_DATA = Need("beyond", "descriptors, targets and geometry of the standard split", _standard_data)
"""What the section's studies on the standard benchmark share (``beyond_data``, ``standard_split``)."""


def _sizes(ctx) -> list:
    """The learning curve's training sizes at the run's level that fit in the standard split."""
    n_train = len(standard_split(len(ctx.dataset), ctx.seed)[0])
    return [n for n in LEVELS[ctx.level]["sizes"] if n <= n_train]


def _variants(ctx) -> dict:
    d = ctx.data["beyond"]
    return variants_study(d["H"], d["E"], d["G"], d["train"], d["test"], ctx.dataset.robot,
                          LEVELS[ctx.level]["variants"], n_jobs=ctx.n_jobs, engine=ctx.engine)


def _distal(ctx) -> dict:
    d = ctx.data["beyond"]
    return distal_study(ctx.dataset, d["H"], d["E"], d["G"], d["train"], d["test"],
                        twist_samples=LEVELS[ctx.level]["twist_samples"], seed=ctx.seed)


def _learning_curve(ctx) -> dict:
    d = ctx.data["beyond"]
    return learning_curve_study(d["H"], d["E"], d["G"], d["pool"], d["test"], _sizes(ctx), ctx.dataset.robot,
                                n_jobs=1, engine=ctx.engine)


def _heldout(ctx) -> dict:
    cfg = LEVELS[ctx.level]
    return heldout_scene_study(cfg["heldout_train"], cfg["heldout_test"], cache_dir=ctx.cache_dir,
                               n_jobs=ctx.n_jobs, progress=ctx.progress)


def _row(results: dict, name: str) -> dict:
    v = results["beyond_variants"]
    return v["rows"][v["names"].index(name)]


def _variants_summary(results: dict) -> dict:
    best = _row(results, DEFAULT_VARIANT)
    paper = _row(results, next(iter(VARIANTS)))
    return {"beyond_median_error_deg_at_50pct": best["overall"],
            "beyond_per_segment_median_error_deg": best["per_segment"],
            "beyond_per_segment_geodesic_error_deg": best["per_segment_geodesic"],
            "tip_error_pct_of_length_at_50pct": best[_TIP], "paper_tip_error_pct_of_length_at_50pct": paper[_TIP],
            "beyond_fit_at_50pct_s": best["fit_s"]}


def _variants_rows(s: dict) -> list:
    seg = ", ".join(f"{e:.2f}" for e in s["beyond_per_segment_median_error_deg"])
    geo = ", ".join(f"{e:.2f}" for e in s["beyond_per_segment_geodesic_error_deg"])
    return [
        ("beyond: cascade (default), median error, 50 % training [deg]", "-",
         f"{s['beyond_median_error_deg_at_50pct']:.2f}"),
        ("beyond: cascade, per segment 1, 2, 3, 50 % [deg]", "- (pooled only)", seg),
        ("beyond: cascade, geodesic per segment, 50 % [deg]", "-", geo),
        ("beyond: tip position error, 50 %, cascade (paper's method) [% of length]",
         "- (the paper gives no tip error)",
         f"{s['tip_error_pct_of_length_at_50pct']:.2f} ({s['paper_tip_error_pct_of_length_at_50pct']:.2f})"),
    ]


def _curve_summary(results: dict) -> dict:
    return {"learning_curve": [{k: p[k] for k in ("n_train", "median_error_deg", "per_segment_median_error_deg",
                                                  "fit_s", "peak_mib")}
                               for p in results["beyond_learning_curve"]["points"]]}


def _curve_rows(s: dict) -> list:
    first, last = s["learning_curve"][0], s["learning_curve"][-1]
    return [(f"beyond: cascade, median error at {first['n_train']} / {last['n_train']} training frames [deg]",
             f"{PAPER['median_error_deg_at_10pct']:.2f} at {PAPER['n_train_at_10pct']}",
             f"{first['median_error_deg']:.2f} / {last['median_error_deg']:.2f}")]


def _heldout_summary(results: dict) -> dict:
    held = results["beyond_heldout"]
    return {"heldout_median_error_deg": held["default"]["overall"],
            "heldout_per_segment_median_error_deg": held["default"]["per_segment"],
            "heldout_paper_median_error_deg": held["paper"]["overall"]}


def _heldout_rows(s: dict) -> list:
    held = ", ".join(f"{e:.2f}" for e in s["heldout_per_segment_median_error_deg"])
    return [("beyond: held-out scene, default pipeline (paper's), median error [deg]", "-",
             f"{s['heldout_median_error_deg']:.2f} ({s['heldout_paper_median_error_deg']:.2f})"),
            ("beyond: held-out scene, default pipeline, per segment [deg]", "-", held)]


STUDIES = (
    Study("beyond_variants", _variants, lambda ctx: {"variants": list(LEVELS[ctx.level]["variants"])}, plan=False,
          needs=(STANDARD_DATA,), summary=_variants_summary, rows=_variants_rows,
          figures=(("beyond-variants.png", "beyond:plot_variants"),)),
    Study("beyond_distal", _distal, lambda ctx: {"twist_samples": LEVELS[ctx.level]["twist_samples"]}, plan=False,
          needs=(STANDARD_DATA,), figures=(("beyond-distal.png", "beyond:plot_distal"),)),
    Study("beyond_learning_curve", _learning_curve, lambda ctx: {"sizes": _sizes(ctx)}, plan=False,
          needs=(STANDARD_DATA,), summary=_curve_summary, rows=_curve_rows,
          figures=(("beyond-learning-curve.png", "beyond:plot_learning_curve"),)),
    Study("beyond_heldout", _heldout, lambda ctx: {"n_train": LEVELS[ctx.level]["heldout_train"],
                                                   "n_test": LEVELS[ctx.level]["heldout_test"],
                                                   "scene": dict(HELDOUT_SCENE)}, plan=False,
          summary=_heldout_summary, rows=_heldout_rows, figures=(("beyond-heldout.png", "beyond:plot_heldout"),)),
)
"""The section's studies (the variants, the distal segment, the learning curve, the held-out
scene) as study records."""


def reproduce_summary(results: dict) -> dict:
    """The section's keys of ``results/summary.json`` (each of ``STUDIES``' ``summary``).

    Parameters
    ----------
    results : dict
        The section's results, e.g. from ``section_results``.

    Returns
    -------
    dict
        ``beyond_median_error_deg_at_50pct``, ``beyond_per_segment_median_error_deg``,
        ``beyond_per_segment_geodesic_error_deg``, ``tip_error_pct_of_length_at_50pct``
        (the cascade's), ``paper_tip_error_pct_of_length_at_50pct``, ``learning_curve``,
        ``heldout_median_error_deg`` and ``heldout_per_segment_median_error_deg`` (the
        default pipeline's), ``heldout_paper_median_error_deg``.
    """
    return summarize(results, STUDIES)


def reproduce_table_rows(summary: dict) -> list[tuple[str, str, str]]:
    """The section's rows ``(quantity, paper, snakelab)`` of the side-by-side table (no timings).

    Parameters
    ----------
    summary : dict
        With the keys of ``reproduce_summary``.

    Returns
    -------
    list of tuple of str
        One row per quantity, in the order of ``STUDIES``.
    """
    return table_rows(summary, STUDIES)


def section_results(level: str = "full", seed: int = 0, *, cache_dir=None, n_jobs: int = 2,
                    progress: bool = False) -> dict:
    """This section's studies at a level without the rest of ``make reproduce`` (chapter 08).

    The same benchmark, the same study records and the same cache entries as
    ``reproduce.run_studies`` at that level: what one computes, the other loads.

    Parameters
    ----------
    level : {"full", "quick"}
        ``common.LEVELS`` (the benchmark's size) and ``LEVELS`` (the studies' sizes).
    seed : int
        Seed of the benchmark and the splits.
    cache_dir : path or None
        Cache folder (None: the default one).
    n_jobs : int
        Workers for data, descriptors and the studies' units.
    progress : bool
        ``tqdm.auto`` bars.

    Returns
    -------
    dict
        ``STUDIES``' results by name and ``_meta`` (``level``, ``seed``, ``n_frames``).

    Raises
    ------
    ValueError
        An unknown level.
    """
    if level not in LEVELS:
        raise ValueError(f"level must be one of {tuple(LEVELS)}, got {level!r}")
    ctx = benchmark_context(level, seed, cache_dir=cache_dir, n_jobs=n_jobs, progress=progress)
    results, _ = run(STUDIES, ctx, {})
    return {**results, "_meta": {"level": level, "seed": seed, "n_frames": len(ctx.dataset)}}
