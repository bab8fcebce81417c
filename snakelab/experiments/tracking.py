"""Tracking studies: the per-frame estimator against the filter on moving robots it was not tuned on.

One job: the tracking study as one tidy result (``tracking_study``) and its study record
for the reproduction (``STUDY``). The setup (``tracking_setup``): the standard
benchmark's frames are split (``frame_splitter``) into training frames, on which the
per-frame estimator (``ConfigurationEstimator.paper()``, the paper's method) and the candidate
index (``tracking.NeighbourCandidates``) are fitted, and held-out frames, whose residuals
give the filter's measurement noise. Moving robots (``trajectories.make_trajectories``)
are rendered like the benchmark and described by a ``StereoPipeline`` built from the same
segmenter (``StereoPipeline.from_fitted``, its input model learned from training
frames): *training* sequences (their true motion gives the process noise, their
estimates its maximum-likelihood scale), and *test* sequences with other seeds, on which
everything is measured. Rendering, describing and estimating a sequence per frame is
one ``snakelab.engine`` unit (``sequence_unit``; ``tracking_plan`` yields one per
sequence), run on the run's workers or dask cluster and cached per sequence under the
setup's key, the motion, the frame seed and the code, so a warm rerun re-renders nothing.

Measured on the test sequences: the per-frame error's lag-1 autocorrelation per segment
(white vs correlated part), median and 95th-percentile errors per segment, jitter and lag
(against the truth; less the per-frame estimate's, the delay filtering adds)
for the per-frame estimate, the filter (Euler-angle state and constant-curvature state),
the filter with candidates from the nearest training samples, and the offline RTS
smoother; a segment occluded for ``occlusion_frames`` frames (its error, growth per frame
and recovery); the cost of a filter step beside ``StereoPipeline.predict`` (one run);
and a speed sweep of the same filter on faster and faster motions.
"""

from __future__ import annotations

import copy
import dataclasses
import time
import warnings
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from .. import cache, features
from .. import tracking as T
from .. import trajectories as M
from ..engine import code_fingerprint
from ..estimation import ConfigurationEstimator
from ..pipeline import StereoPipeline
from ..segmentation import SuspiciousInputWarning
from ..studies import Study
from .common import frame_splitter

__all__ = ["HELDOUT_LEVELS", "LEVELS", "STUDY", "SetupRef", "TrackingSetup", "heldout_motions_study",
           "heldout_summary", "occlusion_sequence", "recovery_frames",
           "reproduce_summary", "reproduce_table_rows", "sequence_unit", "tracking_plan", "tracking_setup",
           "tracking_study"]

LEVELS = MappingProxyType({
    "full": MappingProxyType({"n_frames": 200, "n_train": 2, "n_test": 3, "speeds": (0.5, 1.0, 2.0, 4.0, 8.0),
                              "sweep_frames": 120, "occlusion_frames": 15, "timing_frames": 40}),
    "quick": MappingProxyType({"n_frames": 90, "n_train": 1, "n_test": 1, "speeds": (1.0, 6.0),
                               "sweep_frames": 60, "occlusion_frames": 15, "timing_frames": 10}),
    "chapter": MappingProxyType({"n_frames": 180, "n_train": 2, "n_test": 2, "speeds": (0.5, 1.0, 2.0, 4.0, 8.0),
                                 "sweep_frames": 90, "occlusion_frames": 15, "timing_frames": 20}),
})
"""Sizes of the tracking study per level (read-only): frames per sequence, training and test
sequences, speed factors of the sweep (speed x s, acceleration x s^2) and its sequence
length, the occlusion's length and the frames timed. ``"full"`` and ``"quick"`` are the
reproduce levels, ``"chapter"`` the size chapter 09 runs in a minute or two."""

HOLDOUT = 0.2
"""Share of the benchmark's frames held out for the measurement noise."""

INPUT_FRAMES = 40
"""Training frames the pipeline's input model (visibility checks) is learned from."""

OCCLUDED_SEGMENT = 2
"""The segment (1-based) hidden in the occlusion sequence."""

_SEEDS = MappingProxyType({"train": 1000, "test": 2000, "sweep": 3000})
_SEQUENCE_CODE = ("render", "segmentation", "descriptors", "pipeline", "trajectories", "features")


def _level(level: str):
    """The sizes of a level (``LEVELS``), or a ValueError naming the levels."""
    if level not in LEVELS:
        raise ValueError(f"level must be one of {tuple(LEVELS)}, got {level!r}")
    return LEVELS[level]


@dataclass(frozen=True, eq=False)
class TrackingSetup:
    """What the tracking study builds from a benchmark before any sequence is seen.

    Parameters
    ----------
    pipeline : snakelab.pipeline.StereoPipeline
        Images in, per-frame angles out (fitted on the training frames).
    candidates : snakelab.tracking.NeighbourCandidates
        Nearest training samples.
    heldout_measured, heldout_true : numpy.ndarray, shape (n, n_seg, 3)
        The estimator's output on the held-out frames and the truth [rad].
    key : str
        Identifies the setup in cache manifests (benchmark, split, code).

    Examples
    --------
    >>> TrackingSetup.__dataclass_fields__["key"].type
    'str'
    """

    pipeline: StereoPipeline
    candidates: T.NeighbourCandidates
    heldout_measured: np.ndarray
    heldout_true: np.ndarray
    key: str


def tracking_setup(dataset, H, E, *, seed: int = 0, estimator=None) -> TrackingSetup:
    """Split the benchmark, fit the estimator and the candidates, build the pipeline.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        The benchmark (its frames give the segmenter and the pipeline's input model).
    H : numpy.ndarray, shape (n, n_seg, D)
        Its descriptors.
    E : numpy.ndarray, shape (n, n_seg, 3)
        Its targets [rad].
    seed : int
        Seed of the split.
    estimator : ConfigurationEstimator or None
        Unfitted per-frame estimator (default ``ConfigurationEstimator.paper()``, the paper's method
        the filter is built on; the package default is another estimator).

    Returns
    -------
    TrackingSetup
        The fitted pieces and the held-out residual data.
    """
    train, held = next(frame_splitter(1.0 - HOLDOUT, 1, seed).split(H))
    train = np.sort(train)
    est = (ConfigurationEstimator.paper() if estimator is None else estimator).fit(H[train], E[train])
    cand = T.NeighbourCandidates().fit(H[train], E[train])
    frames = [dataset.frame(int(i)) for i in train[:INPUT_FRAMES]]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SuspiciousInputWarning)
        pipe = StereoPipeline.from_fitted(features.fit_segmenter(dataset), est,  # checks on, as by default
                                          lefts=[f.left for f in frames], rights=[f.right for f in frames])
    key = cache.manifest_key({"dataset": dataset.key, "seed": seed, "holdout": HOLDOUT,
                              "input_frames": INPUT_FRAMES, "train": cache.array_digest(train),
                              "code": code_fingerprint(tracking_setup)})
    return TrackingSetup(pipe, cand, est.predict(H[held]), E[held], key)


@dataclass(frozen=True, eq=False)
class SetupRef:
    """A ``TrackingSetup`` given to units: named in their keys by ``TrackingSetup.key``.

    The setup (the fitted pipeline and candidates) travels with each unit to the worker
    that runs it (an ``engine`` reference: ``load()`` and ``manifest()``).

    Parameters
    ----------
    setup : TrackingSetup
        Made by ``tracking_setup``.

    Examples
    --------
    >>> SetupRef(TrackingSetup(None, None, None, None, key="3f2a")).manifest()
    {'tracking_setup': '3f2a'}
    """

    setup: TrackingSetup

    def load(self) -> TrackingSetup:
        """The setup.

        Returns
        -------
        TrackingSetup
            As given.
        """
        return self.setup

    def manifest(self) -> dict:
        """What names the setup in a unit's key.

        Returns
        -------
        dict
            ``{"tracking_setup": key}``.
        """
        return {"tracking_setup": self.setup.key}


def sequence_unit(*, setup, dataset, configs, fps: float, seed: int, occlusion=None) -> dict:
    """Render one sequence like the benchmark, describe it, estimate it per frame: one engine unit.

    Parameters
    ----------
    setup : SetupRef
        The fitted pipeline and candidates.
    dataset : snakelab.dataset.DatasetRef
        The benchmark whose robot, rig and render options are used.
    configs : engine reference
        The trajectory's configurations ``(n, n_seg, 2)`` [rad] (``engine.ref``).
    fps : float
        Its frame rate [1/s].
    seed : int
        Seed of the frames' noise.
    occlusion : dict or None
        ``trajectories.Occlusion`` fields (``dataclasses.asdict``), or None.

    Returns
    -------
    dict
        As lists: ``E`` ``(n, n_seg, 3)`` true angles, ``M`` the per-frame estimates,
        ``C`` ``(n, n_seg, k, 3)`` the candidates, ``visible_pixels`` ``(n, 2, n_seg)``
        from the renderer's masks.
    """
    from .. import engine

    s, ds = engine.load(setup), engine.load(dataset)
    trajectory = M.Trajectory(engine.load(configs), fps)
    events = () if occlusion is None else (M.Occlusion(**occlusion),)
    frames = M.render_sequence(trajectory, ds.robot, ds.rig, seed=seed, render_options=ds.render_options,
                               events=events)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SuspiciousInputWarning)
        H = s.pipeline.descriptors_many([f.left for f in frames], [f.right for f in frames], progress=False)
    return {"E": trajectory.targets(ds.robot).tolist(), "M": s.pipeline.estimator_.predict(H).tolist(),
            "C": s.candidates.candidates(H).tolist(),
            "visible_pixels": np.stack([f.visible_pixels for f in frames]).tolist()}


def occlusion_sequence(level: str = "full", seed: int = 0, cache_dir=None) -> tuple:
    """The occlusion sequence of ``tracking_study``: the first test motion with a segment hidden.

    Parameters
    ----------
    level : {'full', 'quick', 'chapter'}
        Sizes (``LEVELS``).
    seed : int
        The study's seed.
    cache_dir : str, os.PathLike or None
        Cache folder of the trajectories.

    Returns
    -------
    trajectory : snakelab.trajectories.Trajectory
        The motion.
    occlusion : snakelab.trajectories.Occlusion
        Segment ``OCCLUDED_SEGMENT`` hidden for ``occlusion_frames`` frames in the middle.
    frame_seed : int
        The seed its frames are rendered with (``render_sequence(..., seed=frame_seed)``).

    Examples
    --------
    >>> import tempfile
    >>> traj, occ, frame_seed = occlusion_sequence("quick", cache_dir=tempfile.mkdtemp())
    >>> len(traj), occ.segment, occ.stop - occ.start, frame_seed
    (90, 2, 15, 100)
    """
    cfg = _level(level)
    n = cfg["n_frames"]
    traj = M.make_trajectories(cfg["n_test"], n, _SEEDS["test"] + seed, cache_dir=cache_dir)[0]
    start = n // 2 - cfg["occlusion_frames"] // 2
    return traj, M.Occlusion(OCCLUDED_SEGMENT, start, start + cfg["occlusion_frames"]), 10 * seed + 100


def recovery_frames(err_deg: np.ndarray, stop: int, threshold: float) -> int:
    """Frames after ``stop`` until an error series first drops to ``threshold``.

    Parameters
    ----------
    err_deg : numpy.ndarray, shape (n,)
        Error per frame [deg] (NaN: no estimate, not recovered).
    stop : int
        First frame with the measurement back.
    threshold : float
        The error counted as recovered [deg].

    Returns
    -------
    int
        0 if frame ``stop`` is already within ``threshold``; ``n - stop`` if never.

    Examples
    --------
    >>> recovery_frames(np.array([9.0, 9.0, 6.0, 2.0, 1.0]), 1, 3.0)
    2
    """
    after = err_deg[stop:]
    ok = np.flatnonzero(np.isfinite(after) & (after <= threshold))
    return int(ok[0]) if len(ok) else int(len(after))


def _max_axis_error(E_est, E_true) -> np.ndarray:
    """Per frame and segment the largest axis error [deg] (NaN where no estimate)."""
    from ..metrics import angle_errors
    return np.degrees(angle_errors(E_est, E_true)).max(axis=-1)


def _scores(estimates: list, truths: list) -> dict:
    """Pooled errors, jitter, lag and the error's autocorrelation over several sequences."""
    cat_est, cat_true = np.concatenate(estimates), np.concatenate(truths)
    err = T.tracking_errors(cat_est, cat_true)
    jit = [T.jitter_deg(a, b, per_segment=True) for a, b in zip(estimates, truths, strict=True)]
    rho = [T.error_autocorrelation(a, b) for a, b in zip(estimates, truths, strict=True)]
    return {"median_error_deg": err["median"], "p95_error_deg": err["p95"],
            "per_segment_median_error_deg": err["per_segment_median"],
            "per_segment_p95_error_deg": err["per_segment_p95"],
            "jitter_deg": float(np.nanmedian([T.jitter_deg(a, b) for a, b in zip(estimates, truths, strict=True)])),
            "per_segment_jitter_deg": np.nanmedian(jit, axis=0).tolist(),
            "lag_frames": T.lag_frames(list(estimates), list(truths)),
            "lag1_autocorrelation": np.nanmean(rho, axis=0).tolist(),
            "white_variance_fraction": (1.0 - np.nanmean(rho, axis=0) ** 2).tolist(),
            "tail_run_frames": np.nanmean([T.error_run_lengths(a, b) for a, b in zip(estimates, truths, strict=True)],
                                          axis=0).tolist(),
            "n_missing": err["n_missing"]}


def _occlusion_scores(est: np.ndarray, meas: np.ndarray, true: np.ndarray, start: int, stop: int,
                      segment: int) -> dict:
    k = segment - 1
    err = _max_axis_error(est, true)[:, k]
    err_meas = _max_axis_error(meas, true)[:, k]
    hidden = np.arange(start, stop)
    gone = ~np.all(np.isfinite(meas[:, k]), axis=-1)
    outside = np.ones(len(err), bool)
    outside[max(start - 10, 0):stop + 10] = False
    threshold = float(np.nanpercentile(err[outside], 90))
    fit = np.polyfit(np.arange(len(hidden)), err[hidden], 1) if np.all(np.isfinite(err[hidden])) else [np.nan]
    return {"segment": segment, "start": start, "stop": stop,
            "measurement_missing_frames": int(gone[hidden].sum()),
            "measurement_missing_outside": int(gone[outside].sum()),
            "finite": bool(np.all(np.isfinite(est[hidden, k]))),
            "median_error_deg": float(np.nanmedian(err[hidden])),
            "max_error_deg": float(np.nanmax(err[hidden])) if np.any(np.isfinite(err[hidden])) else float("nan"),
            "growth_deg_per_frame": float(fit[0]),
            "recovery_threshold_deg": threshold,
            "recovery_frames": recovery_frames(err, stop, threshold),
            "per_frame_error_deg": err.tolist(), "measured_error_deg": err_meas.tolist(),
            "missing": gone.tolist()}


def _timing(pipeline: StereoPipeline, tracker: T.ConfigurationTracker, frames) -> dict:
    """Seconds per frame of ``pipeline.predict`` and of a tracker run's ``step``, side by side, one run."""
    run = tracker.start()
    t_predict, t_step = [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SuspiciousInputWarning)
        for f in frames:
            t0 = time.perf_counter()
            e = pipeline.predict(f.left, f.right)
            t1 = time.perf_counter()
            run.step(e)
            t2 = time.perf_counter()
            t_predict.append(t1 - t0)
            t_step.append(t2 - t1)
    p, s = float(np.median(t_predict)), float(np.median(t_step))
    return {"predict_s_per_frame": p, "filter_s_per_frame": s, "filter_overhead_fraction": s / p}


def tracking_study(dataset, H, E, level: str = "full", seed: int = 0, *, n_jobs: int = 2, cache_dir=None,
                   setup: TrackingSetup | None = None, engine=None) -> dict:
    """Per-frame estimates against the filter on test sequences; occlusion, cost and speed sweep.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        The benchmark (built with a cache file: its units open it by ``dataset.ref()``).
    H : numpy.ndarray, shape (n, n_seg, D)
        Its descriptors.
    E : numpy.ndarray, shape (n, n_seg, 3)
        Its targets [rad].
    level : {'full', 'quick'}
        Sizes (``LEVELS``).
    seed : int
        Seed of the split, the trajectories and the frames.
    n_jobs : int
        Worker processes rendering and describing the sequences (without ``engine``).
    cache_dir : str, os.PathLike or None
        Cache folder of the trajectories and of the sequences' units.
    setup : TrackingSetup or None
        A setup already made by ``tracking_setup`` (default: made here).
    engine : snakelab.engine.Engine or None
        Where the sequences' units run (default ``Engine(cache_dir, n_jobs)``).

    Returns
    -------
    dict
        JSON values: ``noise`` (learned), ``methods`` (``per_frame``, ``filtered``,
        ``filtered_euler``, ``filtered_candidates``, ``smoothed``: scores of ``_scores``),
        ``occlusion``, ``timing``, ``speed_sweep``, ``example`` (angle series of one test
        sequence) and the sizes.

    Raises
    ------
    ValueError
        An unknown level.
    """
    from ..engine import Engine

    _level(level)  # before the setup's fit
    setup = tracking_setup(dataset, H, E, seed=seed) if setup is None else setup
    runner = Engine(cache.resolve_cache_dir(cache_dir), n_jobs) if engine is None else engine
    return runner.run_plan(tracking_plan(dataset, setup, level, seed, cache_dir=cache_dir), "tracking")


def tracking_plan(dataset, setup: TrackingSetup, level: str = "full", seed: int = 0, *, cache_dir=None):
    """``tracking_study`` as an engine plan: one unit per sequence (``sequence_unit``), then the filters.

    Every sequence (training, test, occlusion and speed-sweep motions) is one unit keyed
    by the setup, its configurations and its frame seed; the filters are fitted and run
    on the units' per-frame estimates where the plan runs.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        The benchmark.
    setup : TrackingSetup
        From ``tracking_setup``.
    level : {'full', 'quick'}
        Sizes (``LEVELS``).
    seed : int
        Seed of the trajectories and the frames.
    cache_dir : str, os.PathLike or None
        Cache folder of the trajectories.

    Yields
    ------
    list of snakelab.engine.Unit
        One unit per sequence (training, test, occlusion, speed sweep), once.

    Returns
    -------
    dict
        ``tracking_study``'s result.

    Raises
    ------
    ValueError
        An unknown level.
    """
    from .. import engine

    cfg = _level(level)
    n, fps = cfg["n_frames"], M.DEFAULT_FPS
    train, test, occlusion, sweep, sequences = _motions(cfg, level, seed, cache_dir)
    setup_ref, dataset_ref = SetupRef(setup), dataset.ref()
    out = yield [engine.Unit(sequence_unit, {"setup": setup_ref, "dataset": dataset_ref,
                                             "configs": engine.ref(t.configs), "fps": t.fps, "seed": s,
                                             "occlusion": occ},
                             label="tracking-sequence", cost=len(t), code=_SEQUENCE_CODE)
                 for t, s, occ in sequences]
    with warnings.catch_warnings():  # the records say where a filter fell back to the per-frame estimate
        warnings.simplefilter("ignore", T.MotionModelWarning)
        seqs = [{"E": np.asarray(u["E"], float), "M": np.asarray(u["M"], float), "C": np.asarray(u["C"], float),
                 "visible_pixels": np.asarray(u["visible_pixels"])} for u in out]
        n_tr, n_te = len(train), len(test)
        tr_seqs, te_seqs, occ, sw = seqs[:n_tr], seqs[n_tr:n_tr + n_te], seqs[n_tr + n_te], seqs[n_tr + n_te + 1:]
        cc, eu = (T.ConfigurationTracker(model=model, fps=fps, process_scale="ml").fit(
            setup.heldout_measured, setup.heldout_true, [s["E"] for s in tr_seqs], [s["M"] for s in tr_seqs])
            for model in ("constant_curvature", "euler"))
        methods = _method_scores(cc, eu, te_seqs)
        occ_est = cc.run(occ["M"])
        occlusion_result = _occlusion_scores(occ_est, occ["M"], occ["E"], occlusion.start, occlusion.stop,
                                             OCCLUDED_SEGMENT)
        occlusion_result["visible_pixels_left"] = occ["visible_pixels"][:, 0, OCCLUDED_SEGMENT - 1].tolist()
        occlusion_euler = _occlusion_scores(eu.run(occ["M"]), occ["M"], occ["E"], occlusion.start, occlusion.stop,
                                            OCCLUDED_SEGMENT)
        timing_frames = M.render_sequence(test[0], dataset.robot, dataset.rig, seed=10 * seed + 100,
                                          render_options=dataset.render_options,
                                          frames=range(min(cfg["timing_frames"], n)))
        example = te_seqs[0]
        return {
            "level": level, "seed": seed, "fps": fps, "n_frames": n, "n_train_sequences": n_tr,
            "n_test_sequences": n_te, "speeds": list(cfg["speeds"]),
            "noise": {"measurement_sd_deg": cc.measurement_sd_deg_.tolist(),
                      "outlier_fraction": cc.outlier_fraction_.tolist(),
                      "acceleration_sd_deg_s2": np.degrees(np.sqrt(cc.acceleration_var_)).tolist(),
                      "process_scale": cc.process_scale_, "process_scale_euler": eu.process_scale_,
                      "n_heldout_frames": int(len(setup.heldout_true))},
            "methods": methods, "occlusion": occlusion_result,
            "occlusion_euler": {k: v for k, v in occlusion_euler.items() if not isinstance(v, list)},
            "timing": _timing(setup.pipeline, cc, timing_frames),
            "speed_sweep": _speed_sweep(cc, cfg["speeds"], sw, sweep),
            "example": {"times": (np.arange(n) / fps).tolist(), "true": example["E"].tolist(),
                        "per_frame": example["M"].tolist(), "filtered": cc.run(example["M"]).tolist(),
                        "occlusion_true": occ["E"].tolist(), "occlusion_per_frame": occ["M"].tolist(),
                        "occlusion_filtered": occ_est.tolist()},
        }


def _motions(cfg, level: str, seed: int, cache_dir) -> tuple:
    """The study's motions, and every sequence to render as ``(trajectory, frame seed, occlusion)``.

    Returns ``(train, test, occlusion, sweep, sequences)``: the training, test and
    speed-sweep trajectories, the ``trajectories.Occlusion`` of the first test motion,
    and the sequences in the order training, test, occluded test, sweep.
    """
    n = cfg["n_frames"]
    train = M.make_trajectories(cfg["n_train"], n, _SEEDS["train"] + seed, cache_dir=cache_dir)
    test = M.make_trajectories(cfg["n_test"], n, _SEEDS["test"] + seed, cache_dir=cache_dir)
    _, occlusion, occlusion_seed = occlusion_sequence(level, seed, cache_dir=cache_dir)
    sweep = [M.make_trajectories(1, cfg["sweep_frames"], _SEEDS["sweep"] + seed, max_speed=M.DEFAULT_MAX_SPEED * s,
                                 max_accel=M.DEFAULT_MAX_ACCEL * s * s, cache_dir=cache_dir)[0]
             for s in cfg["speeds"]]
    sequences = ([(t, 10 * seed + i, None) for i, t in enumerate(train)]
                 + [(t, 10 * seed + 100 + i, None) for i, t in enumerate(test)]
                 + [(test[0], occlusion_seed, dataclasses.asdict(occlusion))]
                 + [(t, 10 * seed + 200 + i, None) for i, t in enumerate(sweep)])
    return train, test, occlusion, sweep, sequences


def _method_scores(cc, eu, te_seqs: list) -> dict:
    """``_scores`` of every method on the test sequences, with the lag each adds and the gate's rejections.

    ``cc`` and ``eu`` are the fitted trackers with the bend-vector and the Euler-angle
    state; ``te_seqs`` the test sequences' units (``E`` truth, ``M`` per-frame, ``C``
    candidates).
    """
    truths = [s["E"] for s in te_seqs]
    per_frame = [s["M"] for s in te_seqs]
    estimates = {"per_frame": per_frame, "filtered": [cc.run(m) for m in per_frame],
                 "filtered_euler": [eu.run(m) for m in per_frame],
                 "filtered_candidates": [cc.run(s["M"], s["C"]) for s in te_seqs],
                 "smoothed": [cc.smooth(m) for m in per_frame]}
    methods = {key: _scores(est_list, truths) for key, est_list in estimates.items()}
    for m in methods.values():  # the fit's bias is the per-frame estimate's lag (it has no delay)
        m["added_lag_frames"] = m["lag_frames"] - methods["per_frame"]["lag_frames"]
    runs = [cc.run_detailed(s["M"]) for s in te_seqs]
    methods["filtered"]["rejected_fraction"] = float(np.mean([r.rejected.mean() for r in runs]))
    methods["filtered"]["fallback_fraction"] = float(np.mean([r.fallback.mean() for r in runs]))
    return methods


def _speed_sweep(cc, speeds, sequences: list, trajectories: list) -> list:
    """One row per speed factor: the per-frame and filtered scores of its sequence, its top speed."""
    rows = []
    for s, q, traj in zip(speeds, sequences, trajectories, strict=True):
        filtered = cc.run(q["M"])
        pf, fl = _scores([q["M"]], [q["E"]]), _scores([filtered], [q["E"]])
        fl["added_lag_frames"] = fl["lag_frames"] - pf["lag_frames"]
        stats = M.motion_statistics(traj)
        rows.append({"speed_factor": s, "max_speed_deg_s": float(np.degrees(max(stats["max_speed"]))),
                     "per_frame": pf, "filtered": fl})
    return rows


# ---------------------------------------------------------------- motions and a scene never tuned on

HELDOUT_LEVELS = MappingProxyType({
    "full": MappingProxyType({"n_train": 600, "n_frames": 150, "speeds": (0.25, 0.5, 1.0, 2.0, 4.0, 8.0),
                              "kinds": ("moves", "stops", "sweeps")}),
    "chapter": MappingProxyType({"n_train": 300, "n_frames": 90, "speeds": (0.25, 1.0, 2.0, 4.0, 8.0),
                                 "kinds": ("moves", "stops", "sweeps")}),
    "quick": MappingProxyType({"n_train": 150, "n_frames": 60, "speeds": (1.0, 8.0), "kinds": ("moves", "stops")}),
})
"""Sizes of ``heldout_motions_study`` per level (read-only): training frames of the scene,
frames per motion, speed factors and kinds of ``trajectories.scripted_motion`` (each kind
at each speed, and one robot sitting still)."""

_HELDOUT_SEED = 4000

TIMED_FRAMES = 30
"""Frames of the held-out scene on which ``predict`` and a step of the tracker are timed side by side."""


def _pair_scores(per_frame: np.ndarray, filtered: np.ndarray, true: np.ndarray) -> dict:
    """Per-frame and filtered median, p95 and jitter of one sequence [deg], and their ratios.

    Both are scored on the same segment-frames, those with a per-frame estimate: where the
    estimator gives none (a segment not seen, or not trusted), the filter's prediction is
    scored apart (``coasted``: how many segment-frames it filled and their median error),
    so a ratio compares the two on equal terms.
    """
    seen = np.all(np.isfinite(per_frame), axis=-1)
    out = {}
    for name, est in (("per_frame", per_frame), ("filtered", np.where(seen[..., None], filtered, np.nan))):
        e = T.tracking_errors(est, true)
        out[name] = {"median_error_deg": e["median"], "p95_error_deg": e["p95"], "jitter_deg": T.jitter_deg(est, true)}
    a, b = out["per_frame"], out["filtered"]
    out["ratios"] = {k: b[k] / a[k] if a[k] > 0 else float("nan")
                     for k in ("median_error_deg", "p95_error_deg", "jitter_deg")}
    coasted = ~seen & np.all(np.isfinite(filtered), axis=-1)
    out["coasted"] = {"segment_frames": int(coasted.sum()),
                      "median_error_deg": T.tracking_errors(np.where(coasted[..., None], filtered, np.nan),
                                                            true)["median"]}
    return out


def heldout_motions_study(level: str = "quick", seed: int = 0, *, cache_dir=None, n_jobs: int = 1) -> dict:
    """``StereoPipeline().track`` on a scene and motions nothing was tuned on, against ``predict_many``.

    The default pipeline is fitted on the images of ``experiments.beyond.HELDOUT_SCENE``
    alone (so its tracker is the default one ``fit`` learns: cross-validated residuals,
    the motion prior adapted online). Motions of the second generator
    (``trajectories.scripted_motion``: each kind at each speed factor, and a robot
    sitting still) are rendered in that scene and estimated per frame; the filter is
    the pipeline's ``tracker_`` (what ``track`` runs), and, for comparison, the same
    tracker with its online adaptation and fallback switched off (``adaptive=False,
    fallback=1.0``: the filter as it was). One ``moves`` motion at speed 1 has segment
    ``OCCLUDED_SEGMENT`` hidden for 15 frames.

    Parameters
    ----------
    level : {"quick", "chapter", "full"}
        Sizes (``HELDOUT_LEVELS``).
    seed : int
        Seed of the motions and their frames.
    cache_dir : str, os.PathLike or None
        Cache folder of the scene's frames.
    n_jobs : int
        Workers rendering the scene's training frames.

    Returns
    -------
    dict
        ``motions``: one row per motion (``kind``, ``speed``, ``max_speed_deg_s``,
        ``fallback_fraction``, and ``_pair_scores`` of the default tracker, ``new``, and
        of the fixed one, ``old``); ``occlusion`` (``_occlusion_scores``); ``noise`` (the
        learned measurement sd per segment [deg]); ``timing`` (``predict`` and a step of
        the tracker per frame, side by side on a motion of ``TIMED_FRAMES`` frames); sizes.

    Raises
    ------
    ValueError
        An unknown level.
    """
    from .beyond import heldout_dataset

    if level not in HELDOUT_LEVELS:
        raise ValueError(f"level must be one of {tuple(HELDOUT_LEVELS)}, got {level!r}")
    cfg = HELDOUT_LEVELS[level]
    ds = heldout_dataset(cfg["n_train"], cache_dir=cache_dir, n_jobs=n_jobs, progress=False)
    frames = list(ds.frames(range(cfg["n_train"])))
    pipe = StereoPipeline(segment_colors=ds.robot.colors, on_suspicious_input="ignore")
    pipe.fit([f.left for f in frames], [f.right for f in frames], ds.targets[:cfg["n_train"]])
    new = pipe.tracker_
    old = copy.deepcopy(new).set_params(adaptive=False, fallback=1.0)  # the same noises, no watch
    plan = [(k, s) for s in cfg["speeds"] for k in cfg["kinds"]] + [("still", 1.0)]
    rows = []
    for i, (kind, speed) in enumerate(plan):
        traj = M.scripted_motion(kind, cfg["n_frames"], np.random.default_rng([_HELDOUT_SEED + seed, i]),
                                 speed=speed)
        est = _sequence_estimates(pipe, traj, ds, 10 * seed + i)
        true = traj.targets(ds.robot)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", T.MotionModelWarning)  # the record says where it fell back
            rec = new.run_detailed(est)
        rows.append({"kind": kind, "speed": speed, "max_speed_deg_s": float(np.degrees(max(
            M.motion_statistics(traj)["max_speed"]))), "fallback_fraction": float(rec.fallback.mean()),
            "new": _pair_scores(est, rec.estimates, true), "old": _pair_scores(est, old.run(est), true)})
    traj = M.scripted_motion("moves", cfg["n_frames"], np.random.default_rng([_HELDOUT_SEED + seed, len(plan)]))
    start = cfg["n_frames"] // 2 - 7
    est = _sequence_estimates(pipe, traj, ds, 10 * seed + len(plan),
                              M.Occlusion(OCCLUDED_SEGMENT, start, start + 15))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", T.MotionModelWarning)
        occ = _occlusion_scores(new.run(est), est, traj.targets(ds.robot), start, start + 15, OCCLUDED_SEGMENT)
    return {"level": level, "seed": seed, "n_train": cfg["n_train"], "n_frames": cfg["n_frames"],
            "scene": "experiments.beyond.HELDOUT_SCENE", "motions": rows,
            "timing": _heldout_timing(pipe, ds, seed),
            "occlusion": {k: v for k, v in occ.items() if not isinstance(v, list)},
            "noise": {"measurement_sd_deg": new.measurement_sd_deg_.tolist()}}


def _heldout_timing(pipe: StereoPipeline, ds, seed: int) -> dict:
    """``_timing`` of the pipeline and its tracker on a ``moves`` motion of ``TIMED_FRAMES`` frames in the scene."""
    traj = M.scripted_motion("moves", TIMED_FRAMES, np.random.default_rng([_HELDOUT_SEED + seed, 999]))
    frames = M.render_sequence(traj, ds.robot, ds.rig, seed=seed, render_options=ds.render_options)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", T.MotionModelWarning)
        return _timing(pipe, pipe.tracker_, frames)


def _sequence_estimates(pipe: StereoPipeline, traj, ds, seed: int, occlusion=None) -> np.ndarray:
    """The pipeline's per-frame estimates of a motion rendered in the data set's scene."""
    frames = M.render_sequence(traj, ds.robot, ds.rig, seed=seed, render_options=ds.render_options,
                               events=() if occlusion is None else (occlusion,))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SuspiciousInputWarning)
        return pipe.predict_many([f.left for f in frames], [f.right for f in frames], progress=False)


# ---------------------------------------------------------------- the study record

def _params(ctx) -> dict:
    """What the tracking study's result depends on besides its code and the benchmark.

    Parameters
    ----------
    ctx : snakelab.studies.StudyContext
        The run (its level).

    Returns
    -------
    dict
        The level's sizes (``LEVELS``), ``holdout`` (``HOLDOUT``) and ``input_frames``
        (``INPUT_FRAMES``).
    """
    return {"levels": dict(_level(ctx.level)), "holdout": HOLDOUT, "input_frames": INPUT_FRAMES}


def _tracking(ctx) -> dict:
    """``tracking_study`` at the run's level and seed on its benchmark, its sequences on the run's engine.

    Parameters
    ----------
    ctx : snakelab.studies.StudyContext
        The run: level, seed, benchmark, engine and cache.

    Returns
    -------
    dict
        ``tracking_study``'s result.
    """
    out = tracking_study(ctx.dataset, ctx.H, ctx.E, ctx.level, ctx.seed, n_jobs=ctx.n_jobs,
                         cache_dir=ctx.cache_dir, engine=ctx.engine)
    out["heldout"] = heldout_motions_study(ctx.level, ctx.seed, cache_dir=ctx.cache_dir, n_jobs=ctx.n_jobs)
    return out


def heldout_summary(heldout: dict) -> dict:
    """Filtered against per-frame on the held-out motions, pooled by speed band.

    Parameters
    ----------
    heldout : dict
        ``heldout_motions_study``'s result.

    Returns
    -------
    dict
        For ``"up_to_2x"`` (speed factor <= 2, the robot sitting still included) and
        ``"above_2x"``: the worst (largest) filtered / per-frame ratio of the median, the
        p95 and the jitter over the band's motions, and the motions counted; and the
        occlusion's median error [deg] and recovery [frames].
    """
    out = {}
    for band, rows in (("up_to_2x", [m for m in heldout["motions"] if m["speed"] <= 2.0]),
                       ("above_2x", [m for m in heldout["motions"] if m["speed"] > 2.0])):
        ratios = [m["new"]["ratios"] for m in rows]
        out[band] = {"n_motions": len(rows), **{f"worst_{k}_ratio": max((r[k] for r in ratios), default=float("nan"))
                                                for k in ("median_error_deg", "p95_error_deg", "jitter_deg")}}
    out["occlusion_median_error_deg"] = heldout["occlusion"]["median_error_deg"]
    out["occlusion_recovery_frames"] = heldout["occlusion"]["recovery_frames"]
    return out


def reproduce_summary(results: dict) -> dict:
    """The ``tracking`` keys of ``results/summary.json``.

    Parameters
    ----------
    results : dict
        The run's results (holding ``"tracking"``).

    Returns
    -------
    dict
        ``{"tracking": {per_frame_median_error_deg, filtered_median_error_deg,
        per_frame_p95_error_deg, filtered_p95_error_deg, per_frame_jitter_deg,
        filtered_jitter_deg, lag_frames, ...}}``; ``lag_frames`` is the filtered angles' lag
        behind the truth (``tracking.lag_frames``), ``per_frame_lag_frames`` the per-frame
        estimate's (no delay: the fit's bias), ``added_lag_frames`` their difference.
    """
    r = results["tracking"]
    pf, fl = r["methods"]["per_frame"], r["methods"]["filtered"]
    occ = r["occlusion"]
    return {"tracking": {
        "per_frame_median_error_deg": pf["median_error_deg"], "filtered_median_error_deg": fl["median_error_deg"],
        "per_frame_p95_error_deg": pf["p95_error_deg"], "filtered_p95_error_deg": fl["p95_error_deg"],
        "per_frame_jitter_deg": pf["jitter_deg"], "filtered_jitter_deg": fl["jitter_deg"],
        "lag_frames": fl["lag_frames"], "per_frame_lag_frames": pf["lag_frames"],
        "added_lag_frames": fl["added_lag_frames"],
        "per_segment_per_frame_p95_error_deg": pf["per_segment_p95_error_deg"],
        "per_segment_filtered_p95_error_deg": fl["per_segment_p95_error_deg"],
        "per_frame_lag1_autocorrelation": pf["lag1_autocorrelation"],
        "occlusion_median_error_deg": occ["median_error_deg"], "occlusion_recovery_frames": occ["recovery_frames"],
        "occlusion_growth_deg_per_frame": occ["growth_deg_per_frame"],
        "filter_overhead_fraction": r["timing"]["filter_overhead_fraction"],
        **({"heldout": heldout_summary(r["heldout"])} if "heldout" in r else {}),
    }}


def reproduce_table_rows(summary: dict) -> list:
    """Rows of the side-by-side table (the paper has no tracking: "-").

    Parameters
    ----------
    summary : dict
        The summary holding ``"tracking"``.

    Returns
    -------
    list of tuple of str
        ``(quantity, paper, snakelab)``.
    """
    t = summary["tracking"]
    if "heldout" in t:  # motions and a scene nothing was tuned on: the figures that count
        h = t["heldout"]
        a, b = h["up_to_2x"], h["above_2x"]
        return [("tracking (Sec. VI future work), held-out motions and scene: worst filtered / per-frame ratio",
                 "- (future work)",
                 f"<= 2x: median {a['worst_median_error_deg_ratio']:.2f}, p95 {a['worst_p95_error_deg_ratio']:.2f}, "
                 f"jitter {a['worst_jitter_deg_ratio']:.2f}; > 2x: {b['worst_median_error_deg_ratio']:.2f}, "
                 f"{b['worst_p95_error_deg_ratio']:.2f} ({a['n_motions']} + {b['n_motions']} motions)")]
    return [("tracking (future work, Sec. VI): median / p95 / jitter [deg], per-frame -> filtered, lag [frames]",
             "- (future work)",
             f"{t['per_frame_median_error_deg']:.2f} -> {t['filtered_median_error_deg']:.2f} / "
             f"{t['per_frame_p95_error_deg']:.1f} -> {t['filtered_p95_error_deg']:.1f} / "
             f"{t['per_frame_jitter_deg']:.2f} -> {t['filtered_jitter_deg']:.2f}, lag {t['lag_frames']:.1f}")]



STUDY = Study("tracking", _tracking, _params, plan=False, summary=reproduce_summary, rows=reproduce_table_rows,
              figures=(("tracking-occlusion.png", "tracking:plot_occlusion"),
                       ("tracking-speed-sweep.png", "tracking:plot_speed_sweep")))
"""The tracking study at the reproduction's levels, as a study record: angles over time with the
occlusion marked, and the speed sweep, drawn by ``snakelab.plotting.tracking``."""
