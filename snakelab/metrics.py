"""Error measures of estimated ZYX Euler angles against the truth, in radians or degrees.

One job: score estimates. Every study, benchmark, notebook and the reproduce table
takes its numbers from here, so one error means one thing everywhere:

* ``angle_errors``: absolute per-axis errors, each wrapped to ``[0, pi]``;
* the paper's overall median rotational error (``median_rotational_error_deg``, all
  three axes and all segments pooled, Sec. V-A), per axis and per segment;
* ``geodesic_errors``: the angle of the relative rotation ``R_est^T R_true``;
* ``error_summary``: all of them at once.

NaN estimates (a segment that was not visible) are left out of medians and counted.
"""

from __future__ import annotations

import numpy as np

from . import kinematics
from ._checks import as_float_array, check_last_axes

__all__ = ["angle_errors", "error_summary", "finite_median", "geodesic_errors",
           "median_error_per_axis_deg", "median_error_per_segment_deg",
           "median_geodesic_error_deg", "median_rotational_error_deg", "wrap_angle"]


def wrap_angle(a):
    """Angles wrapped to ``(-pi, pi]`` (NaN stays NaN)."""
    a = np.asarray(a, dtype=float)
    w = np.remainder(a + np.pi, 2 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)



def _check_pair(E_est, E_true):
    E_est = check_last_axes(as_float_array(E_est, "E_est", finite=False), (3,), "E_est",
                            "ZYX Euler angles [alpha, beta, gamma] in rad")
    E_true = check_last_axes(as_float_array(E_true, "E_true", finite=False), (3,), "E_true",
                             "ZYX Euler angles [alpha, beta, gamma] in rad")
    if E_est.shape != E_true.shape:
        raise ValueError(f"E_est {E_est.shape} and E_true {E_true.shape} must have the same shape")
    return E_est, E_true


def angle_errors(E_est, E_true) -> np.ndarray:
    """Absolute per-axis angle errors, each wrapped to ``[0, pi]`` rad, shape ``(..., 3)``.

    NaN where either side is NaN (a segment that was not estimated).
    """
    E_est, E_true = _check_pair(E_est, E_true)
    return np.abs(wrap_angle(E_est - E_true))


def finite_median(x) -> float:
    """Median of the finite values of ``x`` (NaN if there are none)."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else float("nan")


def median_rotational_error_deg(E_est, E_true) -> float:
    """The paper's "overall median rotational error" in degrees (Sec. V-A, Figs. 5-6).

    The median of the absolute angle errors of all three axes (and all segments, for
    ``(..., n_seg, 3)`` input) pooled together, each wrapped to ``[0, 180]`` deg. Rows with
    NaN (not estimated) are left out; NaN if nothing is left.
    """
    return float(np.degrees(finite_median(angle_errors(E_est, E_true))))


def median_error_per_axis_deg(E_est, E_true) -> np.ndarray:
    """Median wrapped absolute error of alpha, beta, gamma separately, ``(3,)`` degrees."""
    err = angle_errors(E_est, E_true).reshape(-1, 3)
    return np.degrees([finite_median(err[:, a]) for a in range(3)])


def median_error_per_segment_deg(E_est, E_true) -> np.ndarray:
    """Median wrapped absolute error per segment (three axes pooled), ``(n_seg,)`` degrees.

    Input ``(..., n_seg, 3)``; the segment is the second-to-last axis.
    """
    err = angle_errors(E_est, E_true)
    if err.ndim < 2:
        raise ValueError("E_est and E_true must have shape (..., n_seg, 3) for per-segment errors")
    err = np.moveaxis(err, -2, 0).reshape(err.shape[-2], -1)
    return np.degrees([finite_median(e) for e in err])


def geodesic_errors(E_est, E_true) -> np.ndarray:
    """Angle of the relative rotation ``R_est^T R_true`` in ``[0, pi]`` rad, shape ``(...,)``.

    The rotations are rebuilt from the Euler angles with
    ``kinematics.rotation_from_euler_zyx``; NaN where either side is NaN.
    """
    E_est, E_true = _check_pair(E_est, E_true)
    ok = np.all(np.isfinite(E_est), -1) & np.all(np.isfinite(E_true), -1)
    out = np.full(E_est.shape[:-1], np.nan)
    if np.any(ok):
        out[ok] = kinematics.rotation_angle(kinematics.rotation_from_euler_zyx(E_est[ok]),
                                            kinematics.rotation_from_euler_zyx(E_true[ok]))
    return out


def median_geodesic_error_deg(E_est, E_true) -> float:
    """Median geodesic (relative-rotation) angle in degrees; NaN rows left out."""
    return float(np.degrees(finite_median(geodesic_errors(E_est, E_true))))


def error_summary(E_est, E_true) -> dict:
    """All metrics at once (degrees): ``overall``, ``per_axis`` (alpha, beta, gamma),
    ``per_segment`` (for ``(..., n_seg, 3)`` input), ``geodesic``, ``per_segment_geodesic``,
    ``n_estimated`` and ``n_missing`` (rows with NaN estimates)."""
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
