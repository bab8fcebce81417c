"""Error measures of estimated ZYX Euler angles against the truth, in radians or degrees.

One job: score estimates. Every study, benchmark, notebook and the reproduce table
takes its numbers from here, so one error means one thing everywhere:

* ``angle_errors``: absolute per-axis errors, each wrapped to ``[0, pi]``;
* the paper's overall median rotational error (``median_rotational_error_deg``, all
  three axes and all segments pooled, Sec. V-A), per axis and per segment, and the same
  pooled median for any number of angle columns (``median_angle_error_deg``);
* ``geodesic_errors``: the angle of the relative rotation ``R_est^T R_true``;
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

__all__ = ["angle_errors", "error_summary", "finite_median", "geodesic_errors",
           "median_angle_error_deg", "median_error_per_axis_deg",
           "median_error_per_segment_deg", "median_geodesic_error_deg",
           "median_rotational_error_deg", "wrap_angle"]

_EULER = "ZYX Euler angles [alpha, beta, gamma] in rad"


def wrap_angle(a):
    """Angles wrapped to ``(-pi, pi]`` (NaN stays NaN).

    Parameters
    ----------
    a : array_like
        Angles [rad], any shape.

    Returns
    -------
    numpy.ndarray
        Same shape, float; ``-pi`` maps to ``pi``.

    Examples
    --------
    >>> wrap_angle([3 * np.pi / 2, -np.pi]).round(6).tolist()
    [-1.570796, 3.141593]
    """
    a = np.asarray(a, dtype=float)
    w = np.remainder(a + np.pi, 2 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)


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


def error_summary(E_est, E_true) -> dict:
    """All metrics at once, in degrees.

    Parameters
    ----------
    E_est, E_true : array_like, shape (..., 3) or (..., n_seg, 3)
        Estimated and true ZYX Euler angles [rad]; NaN rows are missing estimates.

    Returns
    -------
    dict
        ``overall``, ``per_axis`` (alpha, beta, gamma), ``geodesic``, ``n_estimated``,
        ``n_missing`` (rows with NaN estimates) and, for ``(..., n_seg, 3)`` input with
        at least three axes, ``per_segment`` and ``per_segment_geodesic``.

    Raises
    ------
    ValueError
        The last axis is not 3 or the shapes differ.

    Examples
    --------
    >>> s = error_summary(np.radians([[[2.0, 2.0, 2.0]], [[np.nan] * 3]]), np.zeros((2, 1, 3)))
    >>> round(s["overall"], 6), s["n_estimated"], s["n_missing"], len(s["per_segment"])
    (2.0, 1, 1, 1)
    """
    E_est, E_true = _check_pair(E_est, E_true)
    missing = ~np.all(np.isfinite(E_est), -1)
    out = {
        "overall": median_rotational_error_deg(E_est, E_true),
        "per_axis": median_error_per_axis_deg(E_est, E_true).tolist(),
        "geodesic": median_geodesic_error_deg(E_est, E_true),
        "n_estimated": int(np.sum(~missing)),
        "n_missing": int(np.sum(missing)),
    }
    if E_est.ndim >= 3:
        out["per_segment"] = median_error_per_segment_deg(E_est, E_true).tolist()
        geo = np.moveaxis(geodesic_errors(E_est, E_true), -1, 0).reshape(E_est.shape[-2], -1)
        out["per_segment_geodesic"] = [float(np.degrees(finite_median(g))) for g in geo]
    return out
