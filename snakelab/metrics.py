"""Error measures of estimated ZYX Euler angles against the truth, in radians or degrees.

One job: score estimates. Every study, benchmark, notebook and the reproduce table
takes its numbers from here, so one error means one thing everywhere:

* ``angle_errors``: absolute per-axis errors, each wrapped to ``[0, pi]``;
* the paper's overall median rotational error (``median_rotational_error_deg``, all
  three axes and all segments pooled, Sec. V-A), per axis and per segment, and the same
  pooled median for any number of angle columns (``median_angle_error_deg``);
* ``geodesic_errors``: the angle of the relative rotation ``R_est^T R_true``, with its
  median and 95th percentile (``finite_percentile``) per segment;
* ``end_positions`` / ``position_errors``: each segment's constant-curvature
  configuration ``(theta_L, delta)`` recovered from the estimated end rotations
  (``kinematics.configurations_from_euler``), the forward kinematics of the robot, and
  the distance of every segment's end disk to the true one [m] (the shape-sensing
  literature's tip error, also in % of the robot's length);
* ``error_summary``: all of them at once.

NaN estimates (a segment that was not visible) are left out of medians and counted.

Examples
--------
>>> import numpy as np
>>> E_true = np.zeros((2, 3))
>>> E_est = np.radians([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
>>> round(median_rotational_error_deg(E_est, E_true), 6)
3.5
"""

from __future__ import annotations

import numpy as np

from . import kinematics
from ._checks import as_float_array, check_last_axes
from .kinematics import wrap_angle

__all__ = ["angle_errors", "end_positions", "error_summary", "finite_median",
           "finite_percentile", "geodesic_errors", "median_angle_error_deg",
           "median_error_per_axis_deg", "median_error_per_segment_deg",
           "median_geodesic_error_deg", "median_rotational_error_deg", "position_errors"]

_EULER = "ZYX Euler angles [alpha, beta, gamma] in rad"


def _check_pair(E_est, E_true):
    E_est = check_last_axes(as_float_array(E_est, "E_est", finite=False), (3,), "E_est", _EULER)
    E_true = check_last_axes(as_float_array(E_true, "E_true", finite=False), (3,), "E_true",
                             _EULER)
    if E_est.shape != E_true.shape:
        raise ValueError(f"E_est {E_est.shape} and E_true {E_true.shape} must have the same shape")
    return E_est, E_true


def angle_errors(E_est, E_true) -> np.ndarray:
    """Absolute per-axis angle errors, each wrapped to ``[0, pi]`` rad.

    Parameters
    ----------
    E_est, E_true : array_like, shape (..., 3)
        Estimated and true ZYX Euler angles [rad]; NaN marks a missing estimate.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        ``|wrap(E_est - E_true)|``; NaN where either side is NaN.

    Raises
    ------
    ValueError
        The last axis is not 3 or the shapes differ.
    TypeError
        Non-numeric or complex input.

    Examples
    --------
    >>> np.degrees(angle_errors(np.radians([[179.0, 10.0, 0.0]]),
    ...                         np.radians([[-179.0, 30.0, 0.0]]))).round(6).tolist()
    [[2.0, 20.0, 0.0]]
    """
    E_est, E_true = _check_pair(E_est, E_true)
    return np.abs(wrap_angle(E_est - E_true))


def finite_median(x) -> float:
    """Median of the finite values of ``x`` (NaN if there are none).

    Parameters
    ----------
    x : array_like
        Values, any shape.

    Returns
    -------
    float
        The median of the finite values; NaN when ``x`` has none.

    Examples
    --------
    >>> finite_median([1.0, np.nan, 3.0])
    2.0
    """
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else float("nan")


def finite_percentile(x, q: float) -> float:
    """The ``q``-th percentile of the finite values of ``x`` (NaN if there are none).

    Parameters
    ----------
    x : array_like
        Values, any shape.
    q : float
        Percentile in ``[0, 100]`` (95: the value 95 % of the finite values do not exceed).

    Returns
    -------
    float
        The percentile (linear interpolation, ``numpy.percentile``'s default); NaN when
        ``x`` has no finite value.

    Raises
    ------
    ValueError
        ``q`` outside ``[0, 100]``.

    Examples
    --------
    >>> finite_percentile([1.0, 2.0, np.nan, 3.0, 4.0, 5.0], 50)
    3.0
    """
    if isinstance(q, bool) or not np.isscalar(q) or not 0.0 <= float(q) <= 100.0:
        raise ValueError(f"q must be a percentile in [0, 100], got {q!r}")
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.percentile(x, float(q))) if x.size else float("nan")


def median_rotational_error_deg(E_est, E_true) -> float:
    """The paper's "overall median rotational error" in degrees (Sec. V-A, Figs. 5-6).

    The median of the absolute angle errors of all three axes (and all segments, for
    ``(..., n_seg, 3)`` input) pooled together, each wrapped to ``[0, 180]`` deg.

    Parameters
    ----------
    E_est, E_true : array_like, shape (..., 3)
        Estimated and true ZYX Euler angles [rad]; rows with NaN are left out.

    Returns
    -------
    float
        Degrees; NaN if nothing is left.

    Raises
    ------
    ValueError
        The last axis is not 3 or the shapes differ.

    Examples
    --------
    >>> E_true = np.zeros((2, 3))
    >>> E_est = np.radians([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    >>> round(median_rotational_error_deg(E_est, E_true), 6)
    3.5
    """
    return float(np.degrees(finite_median(angle_errors(E_est, E_true))))


def median_angle_error_deg(A_est, A_true) -> float:
    """Median wrapped absolute error of any angles, all values pooled, in degrees.

    The same measure as ``median_rotational_error_deg`` for any number of angle
    columns (one angle, or a segment's ``[theta_L, delta]``): the scikit-learn ``score``
    of the estimators uses it so that one-column targets work too.

    Parameters
    ----------
    A_est, A_true : array_like
        Estimated and true angles [rad], the same shape; NaN values are left out.

    Returns
    -------
    float
        Degrees; NaN if nothing is left.

    Raises
    ------
    ValueError
        The shapes differ.

    Examples
    --------
    >>> round(median_angle_error_deg(np.radians([179.0, 10.0, 3.0]),
    ...                              np.radians([-179.0, 0.0, 0.0])), 6)
    3.0
    """
    A_est = as_float_array(A_est, "A_est", finite=False)
    A_true = as_float_array(A_true, "A_true", finite=False)
    if A_est.shape != A_true.shape:
        raise ValueError(f"A_est {A_est.shape} and A_true {A_true.shape} must have the same shape")
    return float(np.degrees(finite_median(np.abs(wrap_angle(A_est - A_true)))))


def median_error_per_axis_deg(E_est, E_true) -> np.ndarray:
    """Median wrapped absolute error of alpha, beta, gamma separately, in degrees.

    Parameters
    ----------
    E_est, E_true : array_like, shape (..., 3)
        Estimated and true ZYX Euler angles [rad]; NaN rows are left out.

    Returns
    -------
    numpy.ndarray, shape (3,)
        Degrees, in the order alpha, beta, gamma; NaN for an axis with no finite error.

    Raises
    ------
    ValueError
        The last axis is not 3 or the shapes differ.

    Examples
    --------
    >>> median_error_per_axis_deg(np.radians([[1.0, 2.0, 3.0]]), np.zeros((1, 3))).round(6)
    array([1., 2., 3.])
    """
    err = angle_errors(E_est, E_true).reshape(-1, 3)
    return np.degrees([finite_median(err[:, a]) for a in range(3)])


def median_error_per_segment_deg(E_est, E_true) -> np.ndarray:
    """Median wrapped absolute error per segment (three axes pooled), in degrees.

    Parameters
    ----------
    E_est, E_true : array_like, shape (..., n_seg, 3)
        Estimated and true ZYX Euler angles [rad]; the segment is the second-to-last
        axis; NaN rows are left out.

    Returns
    -------
    numpy.ndarray, shape (n_seg,)
        Degrees, one per segment in array order; NaN for a segment never estimated.

    Raises
    ------
    ValueError
        Fewer than two axes, the last axis is not 3, or the shapes differ.

    Examples
    --------
    >>> E_est = np.radians([[[1.0, 1.0, 1.0], [5.0, 5.0, 5.0]]])
    >>> median_error_per_segment_deg(E_est, np.zeros((1, 2, 3))).round(6)
    array([1., 5.])
    """
    err = angle_errors(E_est, E_true)
    if err.ndim < 2:
        raise ValueError("E_est and E_true must have shape (..., n_seg, 3) for per-segment errors")
    err = np.moveaxis(err, -2, 0).reshape(err.shape[-2], -1)
    return np.degrees([finite_median(e) for e in err])


def geodesic_errors(E_est, E_true) -> np.ndarray:
    """Angle of the relative rotation ``R_est^T R_true`` in ``[0, pi]`` rad.

    The rotations are rebuilt from the Euler angles with
    ``kinematics.rotation_from_euler_zyx``.

    Parameters
    ----------
    E_est, E_true : array_like, shape (..., 3)
        Estimated and true ZYX Euler angles [rad].

    Returns
    -------
    numpy.ndarray, shape (...)
        NaN where either side is NaN.

    Raises
    ------
    ValueError
        The last axis is not 3 or the shapes differ.

    Examples
    --------
    >>> np.degrees(geodesic_errors(np.radians([[177.0, 0.0, 0.0]]),
    ...                            np.radians([[-176.0, 0.0, 0.0]]))).round(6)
    array([7.])
    """
    E_est, E_true = _check_pair(E_est, E_true)
    ok = np.all(np.isfinite(E_est), -1) & np.all(np.isfinite(E_true), -1)
    out = np.full(E_est.shape[:-1], np.nan)
    if np.any(ok):
        out[ok] = kinematics.rotation_angle(kinematics.rotation_from_euler_zyx(E_est[ok]),
                                            kinematics.rotation_from_euler_zyx(E_true[ok]))
    return out


def median_geodesic_error_deg(E_est, E_true) -> float:
    """Median geodesic (relative-rotation) angle in degrees; NaN rows left out.

    Parameters
    ----------
    E_est, E_true : array_like, shape (..., 3)
        Estimated and true ZYX Euler angles [rad].

    Returns
    -------
    float
        Degrees; NaN if nothing is left.

    Raises
    ------
    ValueError
        The last axis is not 3 or the shapes differ.

    Examples
    --------
    >>> round(median_geodesic_error_deg(np.radians([[0.0, 0.0, 4.0]]), np.zeros((1, 3))), 6)
    4.0
    """
    return float(np.degrees(finite_median(geodesic_errors(E_est, E_true))))


def _check_robot_angles(E, robot, name: str) -> np.ndarray:
    from .robot import Robot

    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a snakelab.robot.Robot, got {type(robot).__name__}")
    E = check_last_axes(as_float_array(E, name, finite=False), (3,), name, _EULER)
    if E.ndim < 2 or E.shape[-2] != robot.n_segments:
        raise ValueError(f"{name} must have shape (..., {robot.n_segments}, 3) (one row of ZYX "
                         f"Euler angles per segment of the robot), got {E.shape}")
    return E


def end_positions(E, robot) -> np.ndarray:
    """Every end disk's centre [m]: ``kinematics.configurations_from_euler``, then the robot's kinematics.

    Parameters
    ----------
    E : array_like, shape (..., n_seg, 3)
        ZYX Euler angles [rad] of the end disks in the base frame; NaN rows are missing.
    robot : snakelab.robot.Robot
        The robot (its segment lengths); ``n_seg = robot.n_segments``.

    Returns
    -------
    numpy.ndarray, shape (..., n_seg, 3)
        End-disk centres in the base frame [m] (``Robot.shape(...).end_positions``); NaN
        for a missing segment and every segment distal to it.

    Raises
    ------
    TypeError
        ``robot`` is not a ``Robot``.
    ValueError
        ``E`` does not have one row per segment of the robot.

    Examples
    --------
    >>> from snakelab.robot import Robot
    >>> end_positions(np.zeros((3, 3)), Robot()).round(6).tolist()  # straight: up the z axis
    [[0.0, 0.0, 0.03], [0.0, 0.0, 0.06], [0.0, 0.0, 0.09]]
    """
    E = _check_robot_angles(E, robot, "E")
    configs = kinematics.configurations_from_euler(E).reshape(-1, robot.n_segments, 2)
    ok = np.all(np.isfinite(configs), axis=-1)  # False from the first missing segment on
    # segment k's end depends on segments 1..k only: a straight stand-in for the missing
    # ones leaves the known ends as they are, and those after a gap become NaN
    filled = np.where(ok[..., None], configs, [kinematics.THETA0, 0.0])
    out = robot.shape(filled, s=np.ones(1)).end_positions
    out[~ok] = np.nan
    return out.reshape(E.shape)


def position_errors(E_est, E_true, robot) -> np.ndarray:
    """Distance [m] of every estimated end disk to the true one (the tip: the last segment).

    Both sides go through ``end_positions`` (configurations from ``R_{k-1}^T R_k``, then
    the forward kinematics), so an error in segment k's rotation moves every end disk
    distal to it. Divide by ``robot.total_length`` for the error as a fraction of the
    robot's length (vision-based shape sensing reports the tip error in % of length).

    Parameters
    ----------
    E_est, E_true : array_like, shape (..., n_seg, 3)
        Estimated and true ZYX Euler angles [rad] of the end disks; NaN marks a missing
        estimate.
    robot : snakelab.robot.Robot
        The robot; ``n_seg = robot.n_segments``.

    Returns
    -------
    numpy.ndarray, shape (..., n_seg)
        Euclidean distances [m]; NaN for a missing segment and every segment distal to it.

    Raises
    ------
    TypeError
        ``robot`` is not a ``Robot``.
    ValueError
        The shapes differ or do not have one row per segment.

    Examples
    --------
    >>> from snakelab.robot import Robot
    >>> E = np.zeros((1, 3, 3))
    >>> position_errors(E, E, Robot()).tolist()
    [[0.0, 0.0, 0.0]]
    """
    E_est = _check_robot_angles(E_est, robot, "E_est")
    E_true = _check_robot_angles(E_true, robot, "E_true")
    if E_est.shape != E_true.shape:
        raise ValueError(f"E_est {E_est.shape} and E_true {E_true.shape} must have the same shape")
    return np.linalg.norm(end_positions(E_est, robot) - end_positions(E_true, robot), axis=-1)


def error_summary(E_est, E_true, robot=None) -> dict:
    """All metrics at once, in degrees.

    Parameters
    ----------
    E_est, E_true : array_like, shape (..., 3) or (..., n_seg, 3)
        Estimated and true ZYX Euler angles [rad]; NaN rows are missing estimates.
    robot : snakelab.robot.Robot or None
        With a robot (and ``(..., n_seg, 3)`` input of its segment count), the end-disk
        position errors too (``position_errors``).

    Returns
    -------
    dict
        ``overall``, ``per_axis`` (alpha, beta, gamma), ``geodesic`` (median),
        ``geodesic_p95`` (95th percentile), ``n_estimated``, ``n_missing`` (rows with NaN
        estimates) and ``coverage`` (the fraction of rows estimated). Every error pools
        only the rows that were estimated: read it beside its coverage (a segment never
        estimated leaves the pooled medians lower, not higher). For ``(..., n_seg, 3)``
        input with at least three axes also ``per_segment_coverage``, ``per_segment``
        (NaN for a segment never estimated), ``per_segment_geodesic`` and
        ``per_segment_geodesic_p95``. With
        a robot also ``per_segment_position_mm`` (median end-disk distance per segment),
        ``tip_error_mm`` and ``tip_error_p95_mm`` (the last segment's end disk),
        ``tip_error_pct_of_length`` (median tip error in % of ``robot.total_length``) and
        ``robot_length_mm``.

    Raises
    ------
    ValueError
        The last axis is not 3, the shapes differ, or (with a robot) the segment count
        is not the robot's.
    TypeError
        ``robot`` is not a ``Robot``.

    Examples
    --------
    >>> s = error_summary(np.radians([[[2.0, 2.0, 2.0]], [[np.nan] * 3]]), np.zeros((2, 1, 3)))
    >>> round(s["overall"], 6), s["n_estimated"], s["n_missing"], len(s["per_segment"])
    (2.0, 1, 1, 1)
    >>> s["coverage"], s["per_segment_coverage"]
    (0.5, [0.5])
    >>> from snakelab.robot import Robot
    >>> E = np.zeros((4, 3, 3))
    >>> error_summary(E, E, Robot())["tip_error_pct_of_length"]
    0.0
    """
    E_est, E_true = _check_pair(E_est, E_true)
    missing = ~np.all(np.isfinite(E_est), -1)
    out = {
        "overall": median_rotational_error_deg(E_est, E_true),
        "per_axis": median_error_per_axis_deg(E_est, E_true).tolist(),
        "geodesic": median_geodesic_error_deg(E_est, E_true),
        "geodesic_p95": float(np.degrees(finite_percentile(geodesic_errors(E_est, E_true), 95))),
        "n_estimated": int(np.sum(~missing)),
        "n_missing": int(np.sum(missing)),
        "coverage": float(np.mean(~missing)) if missing.size else float("nan"),
    }
    if E_est.ndim >= 3:
        out["per_segment_coverage"] = [float(c) for c in np.mean(~missing.reshape(-1, E_est.shape[-2]), axis=0)]
        out["per_segment"] = median_error_per_segment_deg(E_est, E_true).tolist()
        geo = np.moveaxis(geodesic_errors(E_est, E_true), -1, 0).reshape(E_est.shape[-2], -1)
        out["per_segment_geodesic"] = [float(np.degrees(finite_median(g))) for g in geo]
        out["per_segment_geodesic_p95"] = [float(np.degrees(finite_percentile(g, 95))) for g in geo]
    if robot is not None:
        pos = np.moveaxis(position_errors(E_est, E_true, robot), -1, 0).reshape(E_est.shape[-2], -1)
        out["per_segment_position_mm"] = [1e3 * finite_median(p) for p in pos]
        out["tip_error_mm"] = 1e3 * finite_median(pos[-1])
        out["tip_error_p95_mm"] = 1e3 * finite_percentile(pos[-1], 95)
        out["tip_error_pct_of_length"] = 100.0 * finite_median(pos[-1]) / robot.total_length
        out["robot_length_mm"] = 1e3 * robot.total_length
    return out
