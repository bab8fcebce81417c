"""Studies of physics-perturbed shapes: how far the constant-curvature model is off, and vision beside it.

One job: the physics studies of chapter 02b and ``make reproduce``. ``physics_study``
sets the model's error beside the vision estimator's on frames of settled (pymunk)
shapes (its plan, ``physics_plan``, is a vision unit per split, and one trained with the
standard benchmark's frames too, on ``snakelab.engine``); ``model_error_sweep`` and
``model_error_vs_contact`` measure the model's error as one load grows
(``snakelab.physics`` settles one shape; these loops study it).

Examples
--------
>>> import numpy as np
>>> from snakelab.robot import Robot
>>> configs = np.tile([[np.pi / 2 - 0.3, 0.0]], (1, 3, 1))
>>> err = model_error_sweep(Robot(), configs, "tip_load", [0.0, 0.1], progress=False)
>>> err.shape, bool(err[1].mean() > err[0].mean())
((2, 1, 3), True)
"""

from __future__ import annotations

import numpy as np

from .. import features, metrics
from .._checks import check_positive_int
from ..dataset import Dataset
from ..estimation import ConfigurationEstimator
from ..kinematics import rotation_angle
from ..studies import Need, Study
from .common import (
    PHYSICS_BENCHMARK,
    benchmark_dataset,
    benchmark_features,
    check_fraction,
    check_level,
    estimator_spec,
    fit_unit,
    mean_or_nan,
    mean_summary,
    run_plan,
    split_indices,
    split_random_state,
    study_inputs,
)

__all__ = ["PHYSICS_DATA", "STUDY", "model_error_sweep", "model_error_vs_contact", "physics_plan", "physics_study"]


# ---------------------------------------------------------------- physics

def physics_plan(dataset: Dataset, H, train_fraction: float = 0.5, n_permutations: int = 3, seed=0,
                 estimator=None, extra_train=None):
    """The plan of ``physics_study``: per permutation a vision unit (and one with the extra frames).

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        Made with ``shapes="physics"``.
    H : reference or array_like, shape (n_frames, n_seg, D)
        Its descriptors.
    train_fraction : float in (0, 1)
        Training share of every split.
    n_permutations : int >= 1
        Random frame splits.
    seed : int in [0, 2**32) or numpy.random.Generator
        Seed of the frame splits.
    estimator : ConfigurationEstimator or None
        None: ``ConfigurationEstimator.paper()``.
    extra_train : tuple or None
        ``(H_extra, E_extra)`` (references or arrays) shaped like ``(H, E)``.

    Yields
    ------
    list of snakelab.engine.Unit
        The vision units of every split (each followed by its extra-frames unit).

    Returns
    -------
    dict
        The result of ``physics_study``.

    Raises
    ------
    ValueError
        A data set without physics shapes, badly shaped arrays.
    """
    if not isinstance(dataset, Dataset) or dataset.shapes != "physics":
        raise ValueError(f"dataset must be made with shapes='physics', got shapes="
                         f"{getattr(dataset, 'shapes', None)!r}")
    h, e, H, E = study_inputs(H, dataset.array_ref("targets") if dataset.path.exists() else dataset.targets)
    train_fraction = check_fraction(train_fraction)
    n_perm = check_positive_int(n_permutations, "n_permutations")
    spec = estimator_spec(ConfigurationEstimator.paper() if estimator is None else estimator)
    state = split_random_state(seed)
    extra = None
    if extra_train is not None:
        h_x, e_x, H_x, _ = study_inputs(*extra_train)
        if H_x.shape[1:] != H.shape[1:]:
            raise ValueError(f"extra_train descriptors must have shape (n, {H.shape[1]}, {H.shape[2]}) "
                             f"like H, got {H_x.shape}")
        extra = (h_x, e_x, H_x.shape[0])
    units = []
    for j in range(n_perm):
        units.append(fit_unit(h, e, train_fraction, j, state, spec, shape=H.shape, label="physics"))
        if extra is not None:
            units.append(fit_unit(h, e, train_fraction, j, state, spec, shape=H.shape, extra_train=extra,
                                  label="physics_extra"))
    runs = yield units
    step = 2 if extra is not None else 1
    vision, big = runs[::step], runs[1::step] if extra is not None else []
    commanded_R = dataset.robot.end_rotations(dataset.configs)
    model_err = np.degrees(rotation_angle(commanded_R, dataset.end_rotations))  # (n, n_seg)
    model_rows, model_overall = [], []
    for j in range(n_perm):
        _, test = split_indices(H.shape[0], train_fraction, j, state)
        model_rows.append(np.median(model_err[test], axis=0))
        model_overall.append(metrics.median_rotational_error_deg(dataset.commanded_targets[test], E[test]))
    out = {}
    if extra is not None:
        out = {"n_extra_train_frames": int(extra[2]),
               "vision_extra_error_deg_per_segment": np.mean(
                   [r["errors"]["per_segment_geodesic"] for r in big], axis=0).tolist(),
               "vision_extra_median_error_deg": mean_or_nan([r["errors"]["overall"] for r in big]),
               "vision_extra_errors": mean_summary([r["errors"] for r in big])}
    return {
        "study": "physics", "n_frames": len(dataset), "physics_options": dataset.manifest.get("physics_options"),
        "train_fraction": train_fraction, "n_permutations": n_perm,
        "model_error_deg_per_segment": np.mean(model_rows, axis=0).tolist(),
        "vision_error_deg_per_segment": np.mean([r["errors"]["per_segment_geodesic"] for r in vision],
                                                axis=0).tolist(),
        "model_median_error_deg": mean_or_nan(model_overall),
        "vision_median_error_deg": mean_or_nan([r["errors"]["overall"] for r in vision]),
        "vision_errors": mean_summary([r["errors"] for r in vision]),
        "model_error_deg_all_frames": np.median(model_err, axis=0).tolist(),
        **out,
    }


def physics_study(dataset: Dataset, H, train_fraction: float = 0.5, n_permutations: int = 3, seed=0,
                  estimator=None, extra_train=None, progress: bool = True, engine=None) -> dict:
    """The constant-curvature model's error beside the vision estimator's, on physics frames.

    The model's error of a frame is the geodesic angle between the commanded
    (constant-curvature) and the true end-disk rotations; the vision estimator is
    trained on the true targets of ``train_fraction`` of the frames and tested on the
    rest (``frame_splitter`` splits, as elsewhere). Both are reported on the *same test
    frames*, per segment, in degrees.

    ``extra_train`` (optional ``(H_extra, E_extra)``, e.g. the standard benchmark's
    constant-curvature frames): a second vision estimator is trained on these *plus* the
    physics training frames. The image-to-rotation map does not depend on what bent the
    robot, so frames of ideal shapes are valid training data for perturbed ones; this
    shows how much of the vision error is just a lack of training frames.

    Parameters
    ----------
    dataset : snakelab.dataset.Dataset
        Made with ``shapes="physics"`` (true, settled end rotations).
    H : array_like or reference, shape (n_frames, n_seg, D)
        Its descriptors.
    train_fraction : float in (0, 1), default 0.5
        Share of the frames each split trains on; the rest are tested.
    n_permutations : int >= 1, default 3
        Random frame splits averaged (the paper's 3).
    seed : int in [0, 2**32) or numpy.random.Generator, default 0
        Seed of the frame splits (``frame_splitter``); the same seed, the same splits.
    estimator : ConfigurationEstimator or None
        None: ``ConfigurationEstimator.paper()``.
    extra_train : tuple of array_like or None
        ``(H_extra, E_extra)`` shaped like ``(H, E)`` (arrays or references).
    progress : bool, default True
        A ``tqdm.auto`` bar over the units (when ``engine`` is None).
    engine : snakelab.engine.Engine or None
        Where the units run (None: in this process).

    Returns
    -------
    dict
        ``model_error_deg_per_segment``, ``vision_error_deg_per_segment`` (geodesic,
        median over test frames, mean over splits), ``model_median_error_deg``,
        ``vision_median_error_deg`` (overall median rotational errors), ``vision_errors``
        (mean ``error_summary``), ``model_error_deg_all_frames`` and, with
        ``extra_train``, the extra estimator's.

    Raises
    ------
    ValueError
        A data set without physics shapes, badly shaped arrays.

    Examples
    --------
    >>> ds = benchmark_dataset(16, shapes="physics", progress=False)  # doctest: +SKIP
    >>> physics_study(ds, benchmark_features(ds), n_permutations=1)["model_median_error_deg"]  # doctest: +SKIP
    """
    plan = physics_plan(dataset, H, train_fraction, n_permutations, seed, estimator, extra_train)
    return run_plan(plan, engine, "physics", progress)



# ---------------------------------------------------------------- physics: the model's error as a load grows
# (moved here from snakelab.physics, which settles ONE shape; these loops are studies of it)

def _settle_study(robot, configs, n_settings: int, desc: str, progress: bool, settle_one):
    """``(n_settings, n, n_seg)`` geodesic angles [rad] between commanded and settled end disks.

    ``settle_one(i, config)`` settles ``config`` at setting ``i`` and returns the shape.
    """
    from tqdm.auto import tqdm

    from ..robot import Robot

    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a snakelab.robot.Robot, got {type(robot).__name__}")
    configs = robot.check_configs(configs)
    if configs.ndim != 3:
        raise ValueError(f"configs must be a stack (n, {robot.n_segments}, 2), got {configs.shape}")
    commanded = robot.end_rotations(configs)
    out = np.empty((n_settings, configs.shape[0], robot.n_segments))
    with tqdm(total=out.shape[0] * out.shape[1], desc=desc, disable=not progress) as bar:
        for i in range(n_settings):
            for n, config in enumerate(configs):
                out[i, n] = rotation_angle(commanded[n], settle_one(i, config).end_rotations)
                bar.update()
    return out


def model_error_sweep(robot, configs, name: str, values, *, progress: bool = True,
                      **options) -> np.ndarray:
    """Constant-curvature model error as one physics option of ``physics.settle`` grows.

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The robot.
    configs : array_like of float, shape (n, n_seg, 2)
        Commanded configurations [rad].
    name : str
        The option that grows: ``"gravity"`` (then each value scales the ``gravity``
        vector of ``options``, default ``physics.GRAVITY``) or any keyword of
        ``physics.settle`` (``"tip_load"``, ``"disk_mass"``, ...).
    values : iterable
        The values of the option.
    progress : bool
        Show a ``tqdm.auto`` bar.
    **options
        Further keywords of ``physics.settle``, the same for every value.

    Returns
    -------
    numpy.ndarray of float, shape (len(values), n, n_seg)
        Geodesic angle [rad] between the commanded and the true end-disk rotations.

    Raises
    ------
    ValueError
        ``configs`` is not a stack, or ``physics.settle`` rejects an option.

    Examples
    --------
    >>> import numpy as np
    >>> from snakelab.robot import Robot
    >>> configs = np.array([[[np.pi / 2 - 0.6, 0.3], [np.pi / 2 - 0.4, 2.4], [np.pi / 2 - 0.7, -1.0]]])
    >>> err = model_error_sweep(Robot(), configs, "tip_load", [0.0, 0.1], progress=False)
    >>> err.shape, bool(np.all(err[1] > err[0]))  # a tip load bends every segment further
    ((2, 1, 3), True)
    """
    from .. import physics

    values = list(values)
    base_gravity = np.asarray(options.pop("gravity", physics.GRAVITY), dtype=float)

    def settle_one(i, config):
        opts = dict(options, gravity=base_gravity)
        if name == "gravity":
            opts["gravity"] = base_gravity * float(values[i])
        else:
            opts[name] = values[i]
        return physics.settle(robot, config, **opts)

    return _settle_study(robot, configs, len(values), f"settle ({name})", progress, settle_one)


def model_error_vs_contact(robot, configs, depths, *, segment: int = -1, disk: int | None = None,
                           radius: float = 0.008, side: int = 1, progress: bool = True,
                           **options) -> np.ndarray:
    """Constant-curvature model error as a sphere presses deeper into the robot.

    For every configuration and depth the obstacle is ``physics.sphere_against(robot,
    config, segment, disk, radius, depth, side)``.

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The robot.
    configs : array_like of float, shape (n, n_seg, 2)
        Commanded configurations [rad].
    depths : iterable of float
        How far [m] the sphere reaches into the commanded disk's rim.
    segment : int
        Segment the sphere presses on (0-based; negative counts from the tip).
    disk : int or None
        Disk of that segment; ``None`` is the middle one.
    radius : float
        Radius of the sphere [m].
    side : {1, -1}
        Inside (``1``) or outside (``-1``) of the bend.
    progress : bool
        Show a ``tqdm.auto`` bar.
    **options
        Further keywords of ``physics.settle`` (gravity, tip load, ...).

    Returns
    -------
    numpy.ndarray of float, shape (len(depths), n, n_seg)
        Geodesic angle [rad] between the commanded and the true end-disk rotations.

    Raises
    ------
    ValueError
        ``configs`` is not a stack, or an argument of ``sphere_against``/``settle`` is bad.

    Examples
    --------
    >>> import numpy as np
    >>> from snakelab.robot import Robot
    >>> configs = np.array([[[np.pi / 2 - 0.5, 0.0], [np.pi / 2 - 0.35, 0.0], [np.pi / 2 - 0.6, 0.0]]])
    >>> err = model_error_vs_contact(Robot(), configs, [0.0, 0.002], progress=False)
    >>> bool(err[1, 0, -1] > err[0, 0, -1])  # pressed deeper, the tip turns further
    True
    """
    from .. import physics

    depths = [float(d) for d in depths]

    def settle_one(i, config):
        obstacle = physics.sphere_against(robot, config, segment, disk, radius, depths[i], side)
        return physics.settle(robot, config, obstacle=obstacle.to_dict(), **options)

    return _settle_study(robot, configs, len(depths), "settle (contact)", progress, settle_one)


# ---------------------------------------------------------------- the study record

def _physics_data(ctx) -> dict:
    """The physics-perturbed frames at the run's level and their radial descriptors (cached)."""
    ds = benchmark_dataset(check_level(ctx.level)["physics_frames"], PHYSICS_BENCHMARK["seed"] + ctx.seed,
                           shapes="physics", physics_options=PHYSICS_BENCHMARK["physics_options"],
                           cache_dir=ctx.cache_dir, n_jobs=ctx.n_jobs, progress=ctx.progress)
    benchmark_features(ds, "radial", n_jobs=ctx.n_jobs, progress=ctx.progress, cache_dir=ctx.cache_dir)
    return {"dataset": ds, "H": features.descriptors_ref(ds, "radial", cache_dir=ctx.cache_dir)}


PHYSICS_DATA = Need("physics", "physics data and descriptors", _physics_data)
"""The physics frames (``PHYSICS_BENCHMARK``) of a run."""


def _physics(ctx):
    data = ctx.data["physics"]
    return physics_plan(data["dataset"], data["H"], n_permutations=check_level(ctx.level)["n_permutations"],
                        seed=ctx.seed, extra_train=(ctx.H_ref, ctx.E_ref))


def _physics_summary(results: dict) -> dict:
    phys = results["physics"]
    return {
        "physics_model_error_deg": float(phys["model_median_error_deg"]),
        "physics_vision_error_deg": float(phys["vision_median_error_deg"]),
        "physics_vision_extra_error_deg": float(phys["vision_extra_median_error_deg"]),
        "physics_model_error_deg_per_segment": list(map(float, phys["model_error_deg_per_segment"])),
        "physics_vision_error_deg_per_segment": list(map(float, phys["vision_error_deg_per_segment"])),
        "physics_vision_extra_error_deg_per_segment": list(map(float, phys["vision_extra_error_deg_per_segment"])),
    }


def _physics_rows(s: dict) -> list:
    return [
        ("physics, median per-axis error: model / vision / vision + benchmark frames [deg]", "- (motivation only)",
         f"{s['physics_model_error_deg']:.2f} / {s['physics_vision_error_deg']:.2f} / "
         f"{s['physics_vision_extra_error_deg']:.2f}"),
        ("physics, median geodesic error per segment: model/vision/vision + benchmark [deg]", "-",
         ", ".join(f"{a:.1f}/{b:.1f}/{c:.1f}" for a, b, c in zip(
             s["physics_model_error_deg_per_segment"], s["physics_vision_error_deg_per_segment"],
             s["physics_vision_extra_error_deg_per_segment"], strict=True))),
    ]


STUDY = Study("physics", _physics, lambda ctx: {"frames": check_level(ctx.level)["physics_frames"],
                                                "physics": PHYSICS_BENCHMARK},
              needs=(PHYSICS_DATA,), summary=_physics_summary, rows=_physics_rows,
              figures=(("physics-model-vs-vision.png", "experiments:plot_physics"),))
"""The constant-curvature model's error beside the vision estimator's, as a study record."""
