"""Studies of physics-perturbed shapes: how far the constant-curvature model is off, and vision beside it.

One job: the physics studies of chapter 02b and ``make reproduce``. ``physics_study``
sets the model's error beside the vision estimator's on frames of settled (pymunk)
shapes; ``model_error_sweep`` and ``model_error_vs_contact`` measure the model's error as
one load grows (``snakelab.physics`` settles one shape; these loops study it).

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
from sklearn.base import clone

from .. import metrics
from ..dataset import Dataset
from ..estimation import ConfigurationEstimator
from ..kinematics import rotation_angle
from .common import check_study_data, frame_splitter, mean_or_nan, progress_bar

__all__ = ["model_error_sweep", "model_error_vs_contact", "physics_study"]


# ---------------------------------------------------------------- physics

def physics_study(dataset: Dataset, H, train_fraction: float = 0.5, n_permutations: int = 3, seed=0,
                  estimator=None, extra_train=None, progress: bool = True) -> dict:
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
    H : array_like, shape (n_frames, n_seg, D)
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
        ``(H_extra, E_extra)`` shaped like ``(H, E)``.
    progress : bool, default True
        Show a ``tqdm.auto`` progress bar over the splits.

    Returns
    -------
    dict
        ``model_error_deg_per_segment``, ``vision_error_deg_per_segment`` (geodesic,
        median over test frames, mean over splits), ``model_median_error_deg``,
        ``vision_median_error_deg`` (overall median rotational errors),
        ``model_error_deg_all_frames`` and, with ``extra_train``, the extra estimator's.

    Raises
    ------
    ValueError
        A data set without physics shapes, badly shaped arrays.

    Examples
    --------
    >>> ds = benchmark_dataset(16, shapes="physics", progress=False)  # doctest: +SKIP
    >>> physics_study(ds, benchmark_features(ds), n_permutations=1)["model_median_error_deg"]  # doctest: +SKIP
    """
    if dataset.shapes != "physics":
        raise ValueError(f"dataset must be made with shapes='physics', got shapes={dataset.shapes!r}")
    H, E = check_study_data(H, dataset.targets)
    estimator = ConfigurationEstimator.paper() if estimator is None else estimator
    commanded_R = dataset.robot.end_rotations(dataset.configs)
    model_err = np.degrees(rotation_angle(commanded_R, dataset.end_rotations))  # (n, n_seg)
    splits = list(frame_splitter(train_fraction, n_permutations, seed).split(H))
    if extra_train is not None:
        H_x, E_x = check_study_data(*extra_train)
        if H_x.shape[1:] != H.shape[1:]:
            raise ValueError(f"extra_train descriptors must have shape (n, {H.shape[1]}, {H.shape[2]}) "
                             f"like H, got {H_x.shape}")
    model_rows, vision_rows, vision_overall, model_overall = [], [], [], []
    extra_rows, extra_overall = [], []
    for train, test in progress_bar(splits, len(splits), "physics", progress):
        model = clone(estimator).fit(H[train], E[train])
        E_hat = model.predict(H[test])
        vis = np.degrees(metrics.geodesic_errors(E_hat, E[test]))
        vision_rows.append(np.nanmedian(vis, axis=0))
        model_rows.append(np.median(model_err[test], axis=0))
        vision_overall.append(metrics.median_rotational_error_deg(E_hat, E[test]))
        cmd_E = dataset.commanded_targets[test]
        model_overall.append(metrics.median_rotational_error_deg(cmd_E, E[test]))
        if extra_train is not None:
            big = clone(estimator).fit(np.concatenate([H_x, H[train]]), np.concatenate([E_x, E[train]]))
            E_big = big.predict(H[test])
            extra_rows.append(np.nanmedian(np.degrees(metrics.geodesic_errors(E_big, E[test])), axis=0))
            extra_overall.append(metrics.median_rotational_error_deg(E_big, E[test]))
    extra = {}
    if extra_train is not None:
        extra = {"n_extra_train_frames": int(H_x.shape[0]),
                 "vision_extra_error_deg_per_segment": np.mean(extra_rows, axis=0).tolist(),
                 "vision_extra_median_error_deg": mean_or_nan(extra_overall)}
    return {
        "study": "physics", "n_frames": len(dataset), "physics_options": dataset.manifest.get("physics_options"),
        "train_fraction": float(train_fraction), "n_permutations": len(splits),
        "model_error_deg_per_segment": np.mean(model_rows, axis=0).tolist(),
        "vision_error_deg_per_segment": np.mean(vision_rows, axis=0).tolist(),
        "model_median_error_deg": mean_or_nan(model_overall),
        "vision_median_error_deg": mean_or_nan(vision_overall),
        "model_error_deg_all_frames": np.median(model_err, axis=0).tolist(),
        **extra,
    }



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
