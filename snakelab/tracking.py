"""Tracking over time: a recursive Bayesian filter over the robot's state, fed by per-frame estimates.

The paper (Sec. VI) names tracking as future work: along a smooth motion the angles change
slowly, so each frame's estimate can lean on the last ones. ``ConfigurationTracker`` is an
unscented Kalman filter (``filterpy.kalman.UnscentedKalmanFilter``) whose measurement is
the per-frame estimator's output, the ZYX Euler angles ``e_k = [alpha, beta, gamma]`` of
every segment's end disk ``(n_seg, 3)`` [rad].

State-space model (constant velocity, frame interval ``dt = 1 / fps``)::

    x_t = [p_t, v_t],   p_{t+1} = p_t + v_t dt + w_p,   v_{t+1} = v_t + w_v,
    z_t = h(p_t) + r_t,  r_t ~ N(0, R),   [w_p, w_v] ~ N(0, Q),
    Q = q * [[dt^4/4, dt^3/2], [dt^3/2, dt^2]]  (per position component: white acceleration)

with two choices of the position ``p`` (``model=``):

* ``"euler"``: ``p`` is the measured angles themselves (``3 n_seg`` values), ``h`` the
  identity; angles wrap: the state's and the measurement's residuals are wrapped to
  ``(-pi, pi]`` and the means of sigma points are taken relative to the central one, so
  a motion across +-180 deg gives no jump.
* ``"constant_curvature"``: ``p`` is every segment's *bend vector* ``b_k = phi_k (cos
  delta_k, sin delta_k)`` (bending angle ``phi = theta0 - theta_L`` and bending plane,
  ``2 n_seg`` values), ``h(b)`` the chain's Euler angles (``kinematics.chain``, eqs. 2, 5,
  9). The segment's relative rotation is then a rotation about an axis in its base plane,
  the constant-curvature constraint: 9 measured angles are explained by 6 numbers. The bend
  vector is smooth where ``(theta_L, delta)`` is not (``delta`` is undefined when straight).

Noise comes from data (``fit``): the measurement noise ``R`` per segment (a 3 x 3 block over
its three axes) is a robust covariance (``sklearn.covariance.MinCovDet``) of the estimator's
wrapped residuals on held-out training frames; the process noise ``q`` per position
component is the mean squared acceleration of training trajectories (second differences of
their true states over ``dt^2``), optionally rescaled by maximum likelihood of the
innovations on measured training sequences.

Each ``step``: predict; a segment whose measurement is NaN (not visible) contributes
nothing (prediction only); a visible segment whose innovation's squared Mahalanobis
distance ``y_k^T S_kk^{-1} y_k`` exceeds the chi-square quantile ``gate`` (3 degrees of
freedom, 99 % by default) is rejected and counted; after ``reset_after`` rejections of a
segment in a row that segment is started anew from its measurement (the filter, not the
estimator, is then taken to be wrong). A segment
not measured for more than ``max_coast`` frames, or never seen, is NaN in the output.
``run`` filters a whole sequence causally (frame ``t`` sees only frames ``<= t``);
``smooth`` adds the Rauch-Tung-Striebel backward pass (offline, for analysis).

The tracking error measures (per-frame error percentiles, jitter, lag, the lag-1
autocorrelation of the error, how long large errors last) are ``tracking_errors``,
``jitter_deg``, ``lag_frames``, ``error_autocorrelation`` and ``error_run_lengths``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter
from scipy.linalg import cholesky
from scipy.optimize import minimize_scalar
from scipy.stats import chi2
from sklearn.base import BaseEstimator
from sklearn.covariance import MinCovDet
from sklearn.decomposition import PCA
from sklearn.neighbors import NearestNeighbors
from sklearn.utils.validation import check_is_fitted

from . import kinematics
from ._checks import as_float_array, check_int_range, check_number_range
from .metrics import angle_errors, wrap_angle

__all__ = ["MODELS", "ConfigurationTracker", "NeighbourCandidates", "TrackingRun", "bend_vectors", "configs_from_bend",
           "configs_from_euler", "error_run_lengths",
           "error_autocorrelation", "jitter_deg", "lag_frames", "tracking_errors"]

MODELS = ("euler", "constant_curvature")
"""State models of ``ConfigurationTracker`` (see the module docstring)."""

_INIT_BEND_SD = np.radians(10.0)    # initial sd of a bend-vector component never measured
_MIN_VAR = np.radians(0.05) ** 2    # floor of every learned variance [rad^2]
_TWO_PI = 2 * np.pi


# ====================================================================== kinematics helpers

def bend_vectors(configs) -> np.ndarray:
    """Bend vectors ``phi (cos delta, sin delta)`` of configurations, ``phi = theta0 - theta_L``.

    Parameters
    ----------
    configs : array_like, shape (..., n_seg, 2)
        Rows ``[theta_L, delta]`` [rad].

    Returns
    -------
    numpy.ndarray, shape (..., n_seg, 2)
        Bend vectors [rad]; smooth where ``delta`` is not (a straight segment is ``(0, 0)``).

    Examples
    --------
    >>> bend_vectors([[np.pi / 2 - 0.5, np.pi / 2]]).round(6).tolist()
    [[0.0, 0.5]]
    """
    configs = kinematics.check_configs(configs)
    phi = kinematics.THETA0 - configs[..., 0]
    return np.stack([phi * np.cos(configs[..., 1]), phi * np.sin(configs[..., 1])], axis=-1)


def configs_from_bend(b) -> np.ndarray:
    """Configurations ``[theta_L, delta]`` of bend vectors (inverse of ``bend_vectors``).

    Parameters
    ----------
    b : array_like, shape (..., n_seg, 2)
        Bend vectors [rad], length at most ``pi``.

    Returns
    -------
    numpy.ndarray, shape (..., n_seg, 2)
        ``theta_L = theta0 - |b|``, ``delta = atan2(b_y, b_x)`` (0 for a straight segment).

    Raises
    ------
    ValueError
        A bend vector longer than ``pi`` (a segment bent past full reversal).

    Examples
    --------
    >>> cfg = np.array([[1.0, -2.0], [0.3, 3.0]])
    >>> np.allclose(configs_from_bend(bend_vectors(cfg)), cfg)
    True
    """
    b = as_float_array(b, "b")
    phi = np.hypot(b[..., 0], b[..., 1])
    if np.any(phi > np.pi):
        raise ValueError(f"bend vectors must be at most pi rad long, got {phi.max():.6g}")
    return np.stack([kinematics.THETA0 - phi, np.arctan2(b[..., 1], b[..., 0])], axis=-1)


def _euler_of_bend(b: np.ndarray) -> np.ndarray:
    """``(..., n_seg, 3)`` Euler angles of the chain of bend vectors ``(..., n_seg, 2)``.

    Segment ``k`` turns by ``|b_k|`` about ``(b_y, b_x, 0)`` (eq. 2: ``Rz(-delta)
    Ry(phi) Rz(delta)`` turns about ``(sin delta, cos delta, 0)``), by Rodrigues' formula;
    the chain is eq. 5 and the angles eq. 9 (``kinematics.euler_zyx``'s atan2 form). Lean
    (no argument checks): the filter calls it for every sigma point.
    """
    rx, ry = b[..., 1], b[..., 0]
    phi2 = rx * rx + ry * ry
    phi = np.maximum(np.sqrt(phi2), 1e-12)
    s = np.sin(phi) / phi                                 # sin(phi) / phi
    c = 2.0 * (np.sin(0.5 * phi) / phi) ** 2              # (1 - cos(phi)) / phi^2, stable
    sx, sy, cxy = s * rx, s * ry, c * rx * ry
    R = np.stack([1 + c * (rx * rx - phi2), cxy, sy,
                  cxy, 1 + c * (ry * ry - phi2), -sx,
                  -sy, sx, 1 - c * phi2], axis=-1).reshape(b.shape[:-1] + (3, 3))
    for k in range(1, R.shape[-3]):
        R[..., k, :, :] = R[..., k - 1, :, :] @ R[..., k, :, :]
    alpha = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    beta = np.arctan2(-R[..., 2, 0], np.hypot(R[..., 0, 0], R[..., 1, 0]))
    gamma = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    return np.stack([alpha, beta, gamma], axis=-1)


def _bend_of_euler(E: np.ndarray) -> np.ndarray:
    """Bend vectors ``(..., n_seg, 2)`` of base-frame Euler angles (the twist is dropped)."""
    R0 = kinematics.rotation_from_euler_zyx(E)
    rel = R0.copy()
    rel[..., 1:, :, :] = np.swapaxes(R0[..., :-1, :, :], -1, -2) @ R0[..., 1:, :, :]
    theta_L, delta = kinematics.segment_configuration(rel)
    phi = kinematics.THETA0 - theta_L
    return np.stack([phi * np.cos(delta), phi * np.sin(delta)], axis=-1)


def configs_from_euler(E) -> np.ndarray:
    """Constant-curvature configurations whose chain comes nearest given base-frame angles.

    Segment ``k``'s relative rotation ``R^0_{k-1}^T R^0_k`` is read by eqs. (3), (4)
    (``kinematics.segment_configuration``), which drops its twist about the segment's
    axis: exact for angles of a constant-curvature chain, a projection otherwise.

    Parameters
    ----------
    E : array_like, shape (..., n_seg, 3)
        ZYX Euler angles of the end disks in the base frame [rad] (finite).

    Returns
    -------
    numpy.ndarray, shape (..., n_seg, 2)
        Rows ``[theta_L, delta]`` [rad].

    Examples
    --------
    >>> from snakelab.robot import Robot
    >>> cfg = np.array([[1.2, 0.4], [1.0, -2.0], [0.9, 3.0]])
    >>> np.allclose(configs_from_euler(Robot().euler_targets(cfg)), cfg)
    True
    """
    E = as_float_array(E, "E")
    return configs_from_bend(_bend_of_euler(E))


# ====================================================================== error measures

def _check_sequence(E, name: str) -> np.ndarray:
    E = as_float_array(E, name, finite=False)
    if E.ndim != 3 or E.shape[2] != 3:
        raise ValueError(f"{name} must have shape (n_frames, n_seg, 3) (ZYX Euler angles in rad), "
                         f"got {E.shape}")
    return E


def _check_pair(E_est, E_true):
    E_est, E_true = _check_sequence(E_est, "E_est"), _check_sequence(E_true, "E_true")
    if E_est.shape != E_true.shape:
        raise ValueError(f"E_est {E_est.shape} and E_true {E_true.shape} must have the same shape")
    return E_est, E_true


def tracking_errors(E_est, E_true) -> dict:
    """Per-segment error percentiles of an estimated sequence, in degrees.

    Parameters
    ----------
    E_est, E_true : array_like, shape (n_frames, n_seg, 3)
        Estimated (NaN: missing) and true ZYX Euler angles [rad].

    Returns
    -------
    dict
        ``median``, ``p95`` (pooled over segments and axes), ``per_segment_median``,
        ``per_segment_p95`` (lists, three axes pooled) and ``n_missing`` (segment-frames
        without an estimate).

    Examples
    --------
    >>> E = np.zeros((4, 1, 3))
    >>> tracking_errors(E + np.radians(2.0), E)["median"]
    2.0
    """
    E_est, E_true = _check_pair(E_est, E_true)
    err = np.degrees(angle_errors(E_est, E_true))
    n_seg = err.shape[1]

    def pct(x, q):
        x = x[np.isfinite(x)]
        return float(np.percentile(x, q)) if x.size else float("nan")
    return {"median": pct(err, 50), "p95": pct(err, 95),
            "per_segment_median": [pct(err[:, k], 50) for k in range(n_seg)],
            "per_segment_p95": [pct(err[:, k], 95) for k in range(n_seg)],
            "n_missing": int(np.sum(~np.all(np.isfinite(E_est), axis=-1)))}


def jitter_deg(E_est, E_true, per_segment: bool = False):
    """Median frame-to-frame change of the estimate beyond the true change, in degrees.

    ``|wrap((e_t - e_{t-1}) - (e*_t - e*_{t-1}))|`` pooled over axes (and segments), the
    median over consecutive frames where both estimates exist.

    Parameters
    ----------
    E_est, E_true : array_like, shape (n_frames, n_seg, 3)
        Estimated and true ZYX Euler angles [rad].
    per_segment : bool
        One value per segment instead of one pooled value.

    Returns
    -------
    float or list of float
        Degrees (NaN if no two consecutive estimates exist).

    Examples
    --------
    >>> E = np.zeros((5, 1, 3))
    >>> E_est = E.copy()
    >>> E_est[::2] += np.radians(1.0)  # +-1 deg flicker
    >>> jitter_deg(E_est, E)
    1.0
    """
    E_est, E_true = _check_pair(E_est, E_true)
    d = np.degrees(np.abs(wrap_angle(np.diff(E_est, axis=0) - np.diff(E_true, axis=0))))

    def med(x):
        x = x[np.isfinite(x)]
        return float(np.median(x)) if x.size else float("nan")
    if per_segment:
        return [med(d[:, k]) for k in range(d.shape[1])]
    return med(d)


def _unwrap_with_gaps(X: np.ndarray) -> np.ndarray:
    """Unwrap the columns of ``X`` ``(n, m)`` along time across NaN gaps (NaN stays NaN)."""
    out = np.full_like(X, np.nan)
    for j in range(X.shape[1]):
        ok = np.isfinite(X[:, j])
        if ok.any():
            out[ok, j] = np.unwrap(X[ok, j])
    return out


def lag_frames(E_est, E_ref, max_lag: int = 10, resolution: float = 0.05) -> float:
    """Delay of an estimated sequence behind a reference, by shifting the reference, in frames.

    The reference angles (unwrapped along time, linearly interpolated between frames) are
    shifted by ``tau`` in steps of ``resolution`` within ``[-max_lag, max_lag]``; the lag
    is the shift whose reference matches the estimate best in least squares over all
    segments, axes and frames where both exist (the maximum of their cross-correlation
    ``sum_t e(t) e_ref(t - tau)`` when the energies are equal). Positive: the estimate
    comes later than the reference.

    Against the truth, an estimator's systematic error (a smooth function of the
    configuration, so of time) biases the fit, most on short or slow sequences: the
    per-frame estimate, which has no delay, measures the bias, and a filter's own delay is
    its lag minus that one. (Against the per-frame estimates themselves a causal filter
    looks later than it is: it carries their recent, correlated errors.)

    Parameters
    ----------
    E_est, E_ref : array_like, shape (n_frames, n_seg, 3), or lists of them
        Estimated and reference ZYX Euler angles [rad] (NaN: missing); lists: several
        sequences pooled (sequences not longer than ``2 max_lag + 2`` frames are left out).
    max_lag : int
        Largest shift searched [frames], ``>= 1``.
    resolution : float
        Step of the shifts [frames], in ``(0, 1]``.

    Returns
    -------
    float
        The lag [frames]; NaN when no sequence is long enough.

    Examples
    --------
    >>> t = np.arange(200) / 30.0
    >>> E = np.zeros((200, 1, 3))
    >>> E[:, 0, 0] = np.sin(2 * t)
    >>> late = np.roll(E, 2, axis=0)
    >>> round(lag_frames(late[5:], E[5:]), 2)
    2.0
    """
    if isinstance(E_est, (list, tuple)) != isinstance(E_ref, (list, tuple)):
        raise TypeError("E_est and E_ref must both be arrays or both be lists of sequences")
    pairs = list(zip(E_est, E_ref, strict=True)) if isinstance(E_est, (list, tuple)) else [(E_est, E_ref)]
    max_lag = check_int_range(max_lag, "max_lag", 1, 10_000)
    resolution = check_number_range(resolution, "resolution", 0.0, 1.0, "frames", low_open=True)
    taus = np.arange(-max_lag, max_lag + resolution / 2, resolution)
    total, count = np.zeros(len(taus)), np.zeros(len(taus))
    for a, b in pairs:
        a, b = _check_pair(a, b)
        n = len(b)
        if n <= 2 * max_lag + 2:
            continue
        ref = _unwrap_with_gaps(b.reshape(n, -1))
        est = ref + wrap_angle(a.reshape(n, -1) - ref)          # unwrapped like the reference
        frames = np.arange(max_lag, n - max_lag)                # every shift stays inside
        for i, tau in enumerate(taus):
            x = frames - tau
            lo = np.floor(x).astype(int)
            w = (x - lo)[:, None]
            d = est[frames] - ((1 - w) * ref[lo] + w * ref[np.minimum(lo + 1, n - 1)])
            ok = np.isfinite(d)
            total[i] += np.sum(d[ok] ** 2)
            count[i] += ok.sum()
    if not np.any(count):
        return float("nan")
    return float(taus[int(np.argmin(total / np.maximum(count, 1)))])


def error_autocorrelation(E_est, E_true, lag: int = 1) -> list:
    """Lag-``lag`` autocorrelation of the signed wrapped error, per segment.

    Near 1: the error is a smooth (systematic) function of the configuration, which no
    filter can average away; near 0: white, removable by averaging. Per segment the three
    axes' correlations are averaged.

    Parameters
    ----------
    E_est, E_true : array_like, shape (n_frames, n_seg, 3)
        Estimated and true ZYX Euler angles [rad].
    lag : int
        Frames, ``>= 1``.

    Returns
    -------
    list of float
        One per segment (NaN where too few consecutive estimates exist).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> E = np.zeros((2000, 1, 3))
    >>> white = rng.normal(0.0, 0.01, E.shape)
    >>> round(error_autocorrelation(E + white, E)[0], 1)
    0.0
    """
    E_est, E_true = _check_pair(E_est, E_true)
    lag = check_int_range(lag, "lag", 1, max(len(E_est) - 2, 1))
    r = wrap_angle(E_est - E_true)
    out = []
    for k in range(r.shape[1]):
        cs = []
        for a in range(3):
            x, y = r[:-lag, k, a], r[lag:, k, a]
            ok = np.isfinite(x) & np.isfinite(y)
            if ok.sum() > 3 and np.std(x[ok]) > 0 and np.std(y[ok]) > 0:
                cs.append(float(np.corrcoef(x[ok], y[ok])[0, 1]))
        out.append(float(np.mean(cs)) if cs else float("nan"))
    return out


def error_run_lengths(E_est, E_true, quantile: float = 0.9) -> list:
    """Mean length [frames] of the stretches a segment's error stays above its own quantile.

    A jump that a filter can bridge lasts a frame or two; an error that is a smooth function
    of the configuration stays large for as long as the robot stays where it is wrong.

    Parameters
    ----------
    E_est, E_true : array_like, shape (n_frames, n_seg, 3)
        Estimated and true ZYX Euler angles [rad]; the largest axis error of a frame counts.
    quantile : float
        In ``(0, 1)``: the threshold of "large" per segment.

    Returns
    -------
    list of float
        One per segment (NaN without any large error).

    Examples
    --------
    >>> E = np.zeros((10, 1, 3))
    >>> est = E.copy()
    >>> est[2:5, 0, 0] = 1.0  # one stretch of three large errors
    >>> error_run_lengths(est, E, 0.5)
    [3.0]
    """
    E_est, E_true = _check_pair(E_est, E_true)
    quantile = check_number_range(quantile, "quantile", 0.0, 1.0, low_open=True)
    err = angle_errors(E_est, E_true).max(axis=-1)
    out = []
    for k in range(err.shape[1]):
        e = err[:, k]
        if not np.any(np.isfinite(e)):
            out.append(float("nan"))
            continue
        big = np.nan_to_num(e, nan=-1.0) > np.nanquantile(e, quantile)
        edges = np.diff(np.concatenate([[0], big.astype(int), [0]]))
        runs = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
        out.append(float(runs.mean()) if len(runs) else float("nan"))
    return out


# ====================================================================== the filter

@dataclass(frozen=True, eq=False)
class TrackingRun:
    """What ``ConfigurationTracker.run_detailed`` returns for one sequence.

    Parameters
    ----------
    estimates : numpy.ndarray, shape (n, n_seg, 3)
        Filtered ZYX Euler angles [rad] (NaN: never seen, or not measured for longer than
        ``max_coast`` frames).
    rejected : numpy.ndarray of bool, shape (n, n_seg)
        Visible measurements rejected by the gate.
    missing : numpy.ndarray of bool, shape (n, n_seg)
        Measurements that were NaN (prediction only).
    mahalanobis2 : numpy.ndarray, shape (n, n_seg)
        Squared Mahalanobis distance of every visible segment's innovation (NaN: missing).
    chosen : numpy.ndarray of int, shape (n, n_seg)
        Which measurement was used: 0 the estimate, ``j > 0`` candidate ``j - 1``, -1 none
        chosen (no candidates given, or not visible).
    states : numpy.ndarray, shape (n, dim_x)
        Posterior state means.
    covariances : numpy.ndarray, shape (n, dim_x, dim_x)
        Posterior state covariances.

    Examples
    --------
    >>> TrackingRun.__dataclass_fields__["rejected"].type
    'np.ndarray'
    """

    estimates: np.ndarray
    rejected: np.ndarray
    missing: np.ndarray
    mahalanobis2: np.ndarray
    chosen: np.ndarray
    states: np.ndarray
    covariances: np.ndarray

    @property
    def n_rejected(self) -> int:
        """Measurements rejected by the gate (int)."""
        return int(self.rejected.sum())


def _robust_sqrt(P: np.ndarray) -> np.ndarray:
    """Upper Cholesky factor of ``P`` (filterpy's convention), repaired if ``P`` lost definiteness."""
    P = 0.5 * (P + P.T)
    try:
        return cholesky(P)
    except np.linalg.LinAlgError:
        w, V = np.linalg.eigh(P)
        w = np.maximum(w, 1e-12 * max(float(w.max()), 1e-12))
        return cholesky((V * w) @ V.T)


def _angle_residual(a, b):
    """``a - b`` wrapped to ``[-pi, pi]`` (angles; fast for small arrays)."""
    d = np.subtract(a, b)
    return d - _TWO_PI * np.round(d / _TWO_PI)


def _angle_unscented_transform(sigmas, Wm, Wc, noise_cov=None, mean_fn=None, residual_fn=None):
    """filterpy's ``unscented_transform`` for angles, vectorised over the sigma points.

    The mean is taken relative to the central sigma point (``ref + sum W_i wrap(s_i - ref)``),
    exact for sigma points within +-pi of it, also with negative weights; ``mean_fn`` and
    ``residual_fn`` are not used (the wrap is the residual).
    """
    ref = sigmas[0]
    mean = ref + Wm @ _angle_residual(sigmas, ref)
    Y = _angle_residual(sigmas, mean)
    P = (Y.T * Wc) @ Y
    if noise_cov is not None:
        P = P + noise_cov
    return mean, P


class _SigmaPoints(MerweScaledSigmaPoints):
    """filterpy's Van der Merwe sigma points, computed for all points at once (same points)."""

    def sigma_points(self, x, P):
        U = self.sqrt(self.alpha ** 2 * (self.n + self.kappa) * P)   # (lambda + n) P
        x = np.asarray(x, float)
        return np.concatenate([x[None], x[None] + U, x[None] - U])


class _AngleUKF(UnscentedKalmanFilter):
    """filterpy's UKF with the sigma-point loops vectorised (same algebra).

    ``F``, the linear constant-velocity transition, moves all sigma points at once; the
    cross covariance is one matrix product.
    """

    F = None

    def compute_process_sigmas(self, dt, fx=None, **fx_args):
        if fx is not None or self.F is None:
            return super().compute_process_sigmas(dt, fx, **fx_args)
        self.sigmas_f = self.points_fn.sigma_points(self.x, self.P) @ self.F.T

    def cross_variance(self, x, z, sigmas_f, sigmas_h):
        dx = self.residual_x(sigmas_f, x[None, :])
        dz = self.residual_z(sigmas_h, z[None, :])
        return (dx.T * self.Wc) @ dz


class ConfigurationTracker(BaseEstimator):
    """A constant-velocity unscented Kalman filter over the robot's configuration.

    Parameters
    ----------
    model : {"euler", "constant_curvature"}
        The state's positions: the Euler angles themselves, or every segment's bend
        vector with the chain's Euler angles as the measurement (see the module docstring).
    fps : float
        Frame rate [1/s] of the sequences, in ``(0, 1000]``.
    gate : float
        Chi-square probability of the innovation gate, in ``(0, 1)``; ``1.0`` disables it.
    reset_after : int
        Rejections of a segment in a row after which the filter starts it anew from the
        measurement (initial covariance, rate 0) and accepts it, ``>= 1``.
    max_coast : int
        Frames without an accepted measurement after which a segment is NaN, ``>= 0``.
    process_scale : float, "ml" or None
        Multiplier of the process noise learned from the trajectories; ``"ml"`` chooses it
        by maximum likelihood of the innovations on ``measured_sequences`` in ``fit``;
        None: ``"ml"`` when ``fit`` is given ``measured_sequences``, else 1.0.

    Attributes
    ----------
    R_ : numpy.ndarray, shape (n_seg, 3, 3)
        Measurement-noise covariance per segment [rad^2] (axes alpha, beta, gamma).
    measurement_sd_deg_ : numpy.ndarray, shape (n_seg, 3)
        Its per-axis standard deviations [deg].
    outlier_fraction_ : numpy.ndarray, shape (n_seg,)
        Share of held-out residuals outside the gate of ``R_`` (the estimator's jumps).
    acceleration_var_ : numpy.ndarray, shape (n_pos,)
        Mean squared acceleration per position component [rad^2 / s^4], times the scale.
    process_scale_ : float
        The multiplier used (1.0 unless chosen by maximum likelihood).
    rate_sd_ : numpy.ndarray, shape (n_pos,)
        Standard deviation of the rates in the training trajectories [rad / s].
    n_segments_ : int
        Segments.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> t = np.arange(300) / 30.0
    >>> E_true = np.zeros((300, 1, 3))
    >>> E_true[:, 0, 0] = 0.5 * np.sin(t)
    >>> noisy = E_true + rng.normal(0.0, np.radians(2.0), E_true.shape)
    >>> tracker = ConfigurationTracker(model="euler").fit(noisy, E_true, [E_true])
    >>> E_f = tracker.run(noisy)
    >>> bool(jitter_deg(E_f, E_true) < jitter_deg(noisy, E_true) / 3)
    True
    """

    def __init__(self, model="constant_curvature", fps=30.0, gate=0.99, reset_after=15, max_coast=30,
                 process_scale=None):
        self.model = model
        self.fps = fps
        self.gate = gate
        self.reset_after = reset_after
        self.max_coast = max_coast
        self.process_scale = process_scale

    # ------------------------------------------------------------------ parameters
    def _check_params(self):
        if self.model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {self.model!r}")
        fps = check_number_range(self.fps, "fps", 0.0, 1000.0, "frames per second",
                                 low_open=True)
        gate = check_number_range(self.gate, "gate", 0.0, 1.0, "(chi-square probability)",
                                  low_open=True)
        reset = check_int_range(self.reset_after, "reset_after", 1, 1_000_000)
        coast = check_int_range(self.max_coast, "max_coast", 0, 1_000_000_000)
        scale = self.process_scale
        if scale is not None and not (isinstance(scale, str) and scale == "ml"):
            scale = check_number_range(scale, "process_scale", 0.0, 1e12, "(or 'ml')",
                                       low_open=True)
        return fps, gate, reset, coast, scale

    def _positions(self, E: np.ndarray) -> np.ndarray:
        """The state's positions ``(n, n_pos)`` of Euler sequences ``(n, n_seg, 3)``."""
        if self.model == "euler":
            return np.unwrap(E.reshape(len(E), -1), axis=0)
        return _bend_of_euler(E).reshape(len(E), -1)

    # ------------------------------------------------------------------ learning
    def fit(self, E_measured, E_true, sequences, measured_sequences=None):
        """Learn the measurement noise from held-out residuals, the process noise from motions.

        Parameters
        ----------
        E_measured, E_true : array_like, shape (n, n_seg, 3)
            The per-frame estimator's output on held-out training frames (NaN rows: not
            visible) and the true ZYX Euler angles [rad].
        sequences : sequence of array_like, shape (n_t, n_seg, 3)
            True angle sequences of training motions at ``fps`` (at least 3 frames each).
        measured_sequences : sequence of array_like or None
            The estimator's output along ``sequences`` (same shapes); needed for
            ``process_scale="ml"``, otherwise unused.

        Returns
        -------
        ConfigurationTracker
            ``self``.

        Raises
        ------
        ValueError
            Bad shapes, fewer than 10 finite residuals of a segment, or ``"ml"`` without
            ``measured_sequences``.
        """
        fps, _, _, _, scale = self._check_params()
        E_measured, E_true = _check_pair(E_measured, E_true)
        n_seg = E_true.shape[1]
        if not np.all(np.isfinite(E_true)):
            raise ValueError("E_true must be finite (true angles of every segment)")
        residuals = wrap_angle(E_measured - E_true)
        R = np.empty((n_seg, 3, 3))
        outliers = np.empty(n_seg)
        limit = chi2.ppf(0.99, 3)
        for k in range(n_seg):
            r = residuals[:, k][np.all(np.isfinite(residuals[:, k]), axis=1)]
            if len(r) < 10:
                raise ValueError(f"segment {k + 1} has {len(r)} finite held-out residuals; at least "
                                 "10 are needed to learn its measurement noise")
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)  # MCD's determinant notes
                    warnings.filterwarnings("ignore", "The covariance matrix associated to your dataset is not full",
                                            UserWarning)  # degenerate residuals: handled below
                    cov = MinCovDet(random_state=0, assume_centered=True).fit(r).covariance_
            except ValueError:  # (nearly) all residuals equal: no robust support to work on
                cov = r.T @ r / len(r)
            cov = cov + np.eye(3) * _MIN_VAR
            R[k] = cov
            d2 = np.einsum("ij,jk,ik->i", r, np.linalg.inv(cov), r)
            outliers[k] = float(np.mean(d2 > limit))
        seqs = self._check_sequences(sequences, n_seg, "sequences")
        dt = 1.0 / fps
        acc, rates = [], []
        for S in seqs:
            p = self._positions(S)
            acc.append(np.diff(p, 2, axis=0) / dt ** 2)
            rates.append(np.diff(p, axis=0) / dt)
        acc, rates = np.concatenate(acc), np.concatenate(rates)
        self.R_ = R
        self.measurement_sd_deg_ = np.degrees(np.sqrt(np.einsum("kii->ki", R)))
        self.outlier_fraction_ = outliers
        self.n_segments_ = n_seg
        base_var = np.maximum(np.mean(acc ** 2, axis=0), _MIN_VAR)
        self.rate_sd_ = np.maximum(np.sqrt(np.mean(rates ** 2, axis=0)), np.radians(1.0))
        if scale is None:
            scale = 1.0 if measured_sequences is None else "ml"
        if isinstance(scale, str):
            if measured_sequences is None:
                raise ValueError("process_scale='ml' needs measured_sequences (the estimator's "
                                 "output along the training sequences)")
            measured = self._check_sequences(measured_sequences, n_seg, "measured_sequences")
            if [len(m) for m in measured] != [len(s) for s in seqs]:
                raise ValueError("measured_sequences must match sequences frame for frame")
            scale = self._ml_scale(base_var, measured)
        self.process_scale_ = float(scale)
        self.acceleration_var_ = base_var * self.process_scale_
        self._ukf = None
        return self

    @staticmethod
    def _check_sequences(sequences, n_seg: int, name: str) -> list:
        if isinstance(sequences, np.ndarray) and sequences.ndim == 3:
            sequences = [sequences]
        try:
            seqs = [_check_sequence(S, f"{name}[{i}]") for i, S in enumerate(sequences)]
        except TypeError:
            raise TypeError(f"{name} must be a sequence of (n_t, n_seg, 3) angle arrays") from None
        if not seqs:
            raise ValueError(f"{name} must hold at least one sequence")
        for i, S in enumerate(seqs):
            if S.shape[1] != n_seg or len(S) < 3:
                raise ValueError(f"{name}[{i}] must have shape (n_t >= 3, {n_seg}, 3), got {S.shape}")
        return seqs

    def _ml_scale(self, base_var: np.ndarray, measured: list) -> float:
        """The process-noise multiplier maximising the innovations' log-likelihood."""
        def nll(log_s):
            self.acceleration_var_ = base_var * 10.0 ** log_s
            total = 0.0
            for Z in measured:
                total -= self._run(Z, loglik=True)
            return total
        res = minimize_scalar(nll, bounds=(-3.0, 4.0), method="bounded", options={"xatol": 0.05})
        return float(10.0 ** res.x)

    # ------------------------------------------------------------------ the filter machinery
    @property
    def dim_pos(self) -> int:
        """Position components of the state (``3 n_seg`` or ``2 n_seg``; int)."""
        check_is_fitted(self, "R_")
        return (3 if self.model == "euler" else 2) * self.n_segments_

    def _fx(self, x, dt):
        n = self._np
        out = x.copy()
        out[:n] += x[n:] * dt
        return out

    def _h_all(self, x) -> np.ndarray:
        """Euler angles ``(n_seg, 3)`` of a state, wrapped to ``(-pi, pi]``."""
        p = x[:self._np]
        if self.model == "euler":
            return wrap_angle(p.reshape(self.n_segments_, 3))
        return wrap_angle(_euler_of_bend(p.reshape(self.n_segments_, 2)))  # atan2 may give -pi

    def _h(self, x, idx):
        """The measured components ``idx`` of a state (unwrapped angles for ``"euler"``)."""
        if self.model == "euler":
            return x[idx]
        return _euler_of_bend(x[:self._np].reshape(self.n_segments_, 2)).ravel()[idx]

    def _batched_h(self, idx):
        """``hx`` for filterpy's update loop over the sigma points, computed for all of them at once.

        filterpy calls ``hx(s)`` for each row ``s`` of ``sigmas_f`` (a view); the rows'
        measurements are computed in one vectorised call and looked up by the row's offset.
        Any other argument is computed on its own.
        """
        if self.model == "euler":
            return lambda x: x[idx]
        sig = self._ukf.sigmas_f
        batch = _euler_of_bend(sig[:, :self._np].reshape(len(sig), self.n_segments_, 2))
        batch = batch.reshape(len(sig), -1)[:, idx]
        base, stride = sig.__array_interface__["data"][0], sig.strides[0]

        def hx(x):
            i, r = divmod(x.__array_interface__["data"][0] - base, stride)
            if x.base is sig and r == 0 and 0 <= i < len(sig):
                return batch[i]
            return self._h(x, idx)
        return hx

    def _make_ukf(self, fps: float) -> UnscentedKalmanFilter:
        self._np = self.dim_pos
        n = 2 * self._np
        points = _SigmaPoints(n, alpha=1.0, beta=2.0, kappa=0.0, sqrt_method=_robust_sqrt)
        all_idx = np.arange(3 * self.n_segments_)
        ukf = _AngleUKF(dim_x=n, dim_z=3 * self.n_segments_, dt=1.0 / fps,
                        hx=lambda x: self._h(x, all_idx), fx=self._fx, points=points,
                        sqrt_fn=_robust_sqrt, residual_z=_angle_residual)
        ukf.F = np.kron(np.array([[1.0, 1.0 / fps], [0.0, 1.0]]), np.eye(self._np))
        ukf.Q = np.kron(Q_discrete_white_noise(2, dt=1.0 / fps, var=1.0), np.diag(self.acceleration_var_))
        return ukf

    def _initial_state(self, e: np.ndarray, seen: np.ndarray):
        n = self._np
        x = np.zeros(2 * n)
        if self.model == "euler":
            x[:n] = np.where(seen[:, None], e, 0.0).ravel()
            var = np.where(seen[:, None], np.einsum("kii->ki", self.R_), np.pi ** 2).ravel()
        else:
            filled = np.where(seen[:, None], e, 0.0)
            b = _bend_of_euler(filled)
            x[:n] = b.ravel()
            sd = np.sqrt(np.einsum("kii->k", self.R_) / 3)
            # a segment after an unseen one is not determined by its own angles
            known = np.cumprod(seen).astype(bool)
            var = np.repeat(np.where(known, 2 * sd ** 2, _INIT_BEND_SD ** 2), 2)
            x[:n] = np.where(np.repeat(known, 2), x[:n], 0.0)
        P = np.zeros((2 * n, 2 * n))
        P[:n, :n] = np.diag(var)
        P[n:, n:] = np.diag(self.rate_sd_ ** 2)
        return x, P

    # ------------------------------------------------------------------ online use
    def reset(self):
        """Forget the sequence (the next ``step`` starts a new one).

        Returns
        -------
        ConfigurationTracker
            ``self``.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        """
        check_is_fitted(self, "R_")
        fps, gate, reset, coast, _ = self._check_params()
        self._ukf = self._make_ukf(fps)
        self._R_full = np.zeros((3 * self.n_segments_,) * 2)
        for k in range(self.n_segments_):
            self._R_full[3 * k:3 * k + 3, 3 * k:3 * k + 3] = self.R_[k]
        self._limit = np.inf if gate >= 1.0 else float(chi2.ppf(gate, 3))
        self._reset_after, self._max_coast = reset, coast
        self._started = False
        self._seen = np.zeros(self.n_segments_, bool)
        self._since = np.zeros(self.n_segments_, int)      # frames since an accepted measurement
        self._streak = np.zeros(self.n_segments_, int)     # rejections in a row
        self._last = {}
        self.n_rejected = 0
        return self

    def _check_measurement(self, e) -> np.ndarray:
        e = as_float_array(e, "e_measured", finite=False)
        if e.shape != (self.n_segments_, 3):
            raise ValueError(f"e_measured must have shape ({self.n_segments_}, 3) (ZYX Euler angles "
                             f"in rad, NaN rows: not visible), got {e.shape}")
        return e

    def _reinitialise(self, e: np.ndarray, visible: np.ndarray, stuck: np.ndarray):
        """Start the stuck segments anew from their measurement: position from it (a bend
        vector relative to the filter's chain below it), rate 0, the initial covariance, no
        correlation with the rest."""
        x_init, P_init = self._initial_state(e, visible)
        x, P = self._ukf.x.copy(), self._ukf.P.copy()
        per = 3 if self.model == "euler" else 2
        pos = np.flatnonzero(np.repeat(stuck, per))
        comps = np.concatenate([pos, pos + self._np])
        if self.model == "constant_curvature":
            # the stuck segments' bend relative to the filter's own chain below them
            mixed = np.where(stuck[:, None], e, self._h_all(x))
            x_init[:self._np] = _bend_of_euler(mixed).ravel()
        x[comps] = x_init[comps]
        x[pos + self._np] = 0.0
        P[comps, :] = 0.0
        P[:, comps] = 0.0
        P[np.ix_(comps, comps)] = P_init[np.ix_(comps, comps)]
        self._ukf.x, self._ukf.P = x, P
        self._ukf.sigmas_f = self._ukf.points_fn.sigma_points(x, P)  # what update reads

    def _update(self, e: np.ndarray, use: np.ndarray):
        idx = np.flatnonzero(np.repeat(use, 3))
        self._ukf.update(e.ravel()[idx], R=self._R_full[np.ix_(idx, idx)], UT=_angle_unscented_transform,
                         hx=self._batched_h(idx))
        self._ukf.P = 0.5 * (self._ukf.P + self._ukf.P.T)

    def _mahalanobis2(self, use: np.ndarray) -> np.ndarray:
        """Per used segment ``y_k^T S_kk^-1 y_k`` of the last update's innovation."""
        y, S = self._ukf.y, self._ukf.S
        m = len(y) // 3
        blocks = S.reshape(m, 3, m, 3)[np.arange(m), :, np.arange(m), :]  # (m, 3, 3) diagonal blocks
        yk = y.reshape(m, 3)
        out = np.full(self.n_segments_, np.nan)
        out[use] = np.einsum("ij,ij->i", yk, np.linalg.solve(blocks, yk[..., None])[..., 0])
        return out

    def _select(self, e: np.ndarray, candidates: np.ndarray, visible: np.ndarray) -> tuple:
        """Per visible segment: ``e[k]`` if it passes the gate, else of ``e[k]`` and
        ``candidates[k]`` the one nearest (Mahalanobis, predicted measurement covariance) to
        the predicted measurement."""
        sig = self._ukf.sigmas_f
        Z = self._batched_h(np.arange(3 * self.n_segments_))
        Zs = np.array([Z(s) for s in sig])
        zp, S = _angle_unscented_transform(Zs, self._ukf.Wm, self._ukf.Wc, self._R_full)
        e = e.copy()
        chosen = np.full(self.n_segments_, -1)
        for k in np.flatnonzero(visible):
            sl = slice(3 * k, 3 * k + 3)
            options = np.concatenate([e[k][None], candidates[k]])
            options = options[np.all(np.isfinite(options), axis=1)]
            y = _angle_residual(options, zp[sl][None])
            d2 = np.einsum("ij,ij->i", y, np.linalg.solve(S[sl, sl], y.T).T)
            j = 0 if d2[0] <= self._limit else int(np.argmin(d2))
            chosen[k] = j
            e[k] = options[j]
        return e, chosen

    def _check_candidates(self, candidates, n: int | None = None) -> np.ndarray:
        name = "candidates"
        c = as_float_array(candidates, name, finite=False)
        lead = () if n is None else (n,)
        if c.ndim != len(lead) + 3 or c.shape[:len(lead)] != lead or c.shape[len(lead)] != self.n_segments_ \
                or c.shape[-1] != 3:
            shape = ", ".join(map(str, lead + (self.n_segments_,)))
            raise ValueError(f"{name} must have shape ({shape}, m, 3) (m alternative ZYX Euler angles "
                             f"per segment, rad), got {c.shape}")
        return c

    def step(self, e_measured, candidates=None, loglik: bool = False) -> np.ndarray:
        """One frame: predict, then update with the visible, gated segments.

        Parameters
        ----------
        e_measured : array_like, shape (n_seg, 3)
            The per-frame estimate [rad]; a NaN row is a segment not visible.
        candidates : array_like, shape (n_seg, m, 3), or None
            Alternative estimates per segment (e.g. ``NeighbourCandidates``): where
            ``e_measured[k]`` fails the gate, the one of them and it nearest the predicted
            measurement (Mahalanobis) is used instead (motion prediction inside estimation);
            it then passes the same gate or is rejected.
        loglik : bool
            Also return the log-likelihood of the accepted innovation (0.0 if none).

        Returns
        -------
        numpy.ndarray, shape (n_seg, 3)
            The filtered angles [rad]; NaN for a segment never seen or not measured for
            more than ``max_coast`` frames. With ``loglik``: ``(angles, log-likelihood)``.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        ValueError
            A measurement of the wrong shape.
        """
        check_is_fitted(self, "R_")
        if self._ukf is None:
            self.reset()
        e = self._check_measurement(e_measured)
        visible = np.all(np.isfinite(e), axis=1)
        ukf = self._ukf
        d2 = np.full(self.n_segments_, np.nan)
        rejected = np.zeros(self.n_segments_, bool)
        chosen = np.full(self.n_segments_, -1)
        ll = 0.0
        if not self._started:
            if visible.any():
                ukf.x, ukf.P = self._initial_state(e, visible)
                self._started = True
                self._seen |= visible
                self._since[visible] = 0
        else:
            ukf.predict()
            self._since += 1
            if visible.any():
                if candidates is not None:
                    e, chosen = self._select(e, self._check_candidates(candidates), visible)
                x0, P0 = ukf.x.copy(), ukf.P.copy()
                self._update(e, visible)
                d2[visible] = self._mahalanobis2(visible)[visible]
                bad = visible & (d2 > self._limit)
                stuck = bad & (self._streak + 1 >= self._reset_after)
                self._streak = np.where(bad & ~stuck, self._streak + 1, 0)
                rejected = bad & ~stuck
                use = visible & ~rejected
                if bad.any():
                    ukf.x, ukf.P = x0, P0
                    if stuck.any():  # the filter has lost these segments: start them anew
                        self._reinitialise(e, visible, stuck)
                    if use.any():
                        self._update(e, use)
                if use.any() and loglik:
                    ll = float(ukf.log_likelihood)
                self._since[use] = 0
                self._seen |= use
                self.n_rejected += int(rejected.sum())
        out = self._h_all(ukf.x) if self._started else np.full((self.n_segments_, 3), np.nan)
        out[~self._seen | (self._since > self._max_coast)] = np.nan
        self._last = {"rejected": rejected, "missing": ~visible, "d2": d2, "chosen": chosen}
        return (out, ll) if loglik else out

    def _run(self, E, candidates=None, loglik: bool = False, keep: bool = False):
        self.reset()
        n = len(E)
        if candidates is not None:
            candidates = self._check_candidates(candidates, n)
        out = np.empty((n, self.n_segments_, 3))
        keys = ("rejected", "missing", "d2", "chosen")
        info = {k: [] for k in keys}
        states, covs = [], []
        total = 0.0
        for t in range(n):
            c = None if candidates is None else candidates[t]
            if loglik:
                out[t], ll = self.step(E[t], c, loglik=True)
                total += ll
            else:
                out[t] = self.step(E[t], c)
            if keep:
                for k in keys:
                    info[k].append(self._last[k])
                states.append(self._ukf.x.copy())
                covs.append(self._ukf.P.copy())
        if loglik:
            return total
        if keep:
            return TrackingRun(out, *(np.array(info[k]) for k in keys), np.array(states), np.array(covs))
        return out

    def run(self, E_measured, candidates=None) -> np.ndarray:
        """Filter a whole sequence, causally (as ``step`` frame after frame, from a reset).

        Parameters
        ----------
        E_measured : array_like, shape (n, n_seg, 3)
            Per-frame estimates [rad] (NaN rows: not visible).
        candidates : array_like, shape (n, n_seg, m, 3), or None
            Alternative estimates per frame and segment (see ``step``).

        Returns
        -------
        numpy.ndarray, shape (n, n_seg, 3)
            Filtered angles [rad].

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        ValueError
            Bad shapes.
        """
        check_is_fitted(self, "R_")
        return self._run(self._check_run_input(E_measured), candidates)

    def run_detailed(self, E_measured, candidates=None) -> TrackingRun:
        """``run`` that also returns the gate's decisions, the states and covariances.

        Parameters
        ----------
        E_measured : array_like, shape (n, n_seg, 3)
            Per-frame estimates [rad] (NaN rows: not visible).
        candidates : array_like, shape (n, n_seg, m, 3), or None
            Alternative estimates (see ``step``).

        Returns
        -------
        TrackingRun
            Estimates, rejections, missing measurements, Mahalanobis distances, the
            candidate chosen, states and covariances.
        """
        check_is_fitted(self, "R_")
        return self._run(self._check_run_input(E_measured), candidates, keep=True)

    def smooth(self, E_measured, candidates=None) -> np.ndarray:
        """Offline Rauch-Tung-Striebel smoothing of a sequence (uses future frames).

        Parameters
        ----------
        E_measured : array_like, shape (n, n_seg, 3)
            Per-frame estimates [rad] (NaN rows: not visible).
        candidates : array_like, shape (n, n_seg, m, 3), or None
            Alternative estimates for the forward pass (see ``step``).

        Returns
        -------
        numpy.ndarray, shape (n, n_seg, 3)
            Smoothed angles [rad]; NaN where the forward filter gave NaN.
        """
        check_is_fitted(self, "R_")
        run = self.run_detailed(E_measured, candidates)
        out = np.full_like(run.estimates, np.nan)
        started = np.flatnonzero(np.any(np.isfinite(run.estimates[:, :, 0]), axis=1))
        if not len(started):
            return out
        start = int(started[0])
        xs, Ps = run.states[start:], run.covariances[start:]
        if len(xs) > 1:
            xs, _, _ = self._ukf.rts_smoother(xs, Ps)
        for i, x in enumerate(xs):
            out[start + i] = self._h_all(x)
        out[~np.isfinite(run.estimates)] = np.nan
        return out

    def _check_run_input(self, E) -> np.ndarray:
        E = _check_sequence(E, "E_measured")
        if E.shape[1] != self.n_segments_:
            raise ValueError(f"E_measured must have {self.n_segments_} segments (as in fit), got "
                             f"{E.shape[1]}")
        return E


class NeighbourCandidates(BaseEstimator):
    """Alternative per-frame estimates: the angles of the nearest training samples.

    Per segment, the descriptors are compressed by PCA (``sklearn.decomposition.PCA``) and
    the ``n_neighbors`` nearest training samples (``sklearn.neighbors.NearestNeighbors``)
    give their true angles as candidates; where the per-frame estimator jumps to a wrong
    solution, the right one is often among them, and ``ConfigurationTracker.step`` keeps the
    candidate consistent with the motion.

    Parameters
    ----------
    n_neighbors : int
        Candidates per segment, in ``[1, 1000]``.
    n_components : float or int
        PCA: variance fraction in ``(0, 1)`` or component count.

    Attributes
    ----------
    models_ : list of tuple
        Per segment ``(pca, neighbours, targets)``.
    n_segments_ : int
        Segments.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-1.0, 1.0, (200, 2, 3))
    >>> H = np.tanh(E @ rng.normal(size=(3, 12)))
    >>> cand = NeighbourCandidates(n_neighbors=4).fit(H, E)
    >>> cand.candidates(H[:5]).shape
    (5, 2, 4, 3)
    """

    def __init__(self, n_neighbors=10, n_components=0.85):
        self.n_neighbors = n_neighbors
        self.n_components = n_components

    def fit(self, H, E):
        """Index the training samples of every segment.

        Parameters
        ----------
        H : array_like, shape (n, n_seg, D)
            Training descriptors (NaN rows: not visible, skipped).
        E : array_like, shape (n, n_seg, 3)
            Their true ZYX Euler angles [rad].

        Returns
        -------
        NeighbourCandidates
            ``self``.

        Raises
        ------
        ValueError
            Bad shapes, or a segment with fewer visible samples than ``n_neighbors``.
        """
        k = check_int_range(self.n_neighbors, "n_neighbors", 1, 1000)
        H = as_float_array(H, "H", finite=False)
        E = _check_sequence(E, "E")
        if H.ndim != 3 or H.shape[:2] != E.shape[:2]:
            raise ValueError(f"H must have shape (n, n_seg, D) matching E {E.shape}, got {H.shape}")
        models = []
        for s in range(H.shape[1]):
            ok = np.all(np.isfinite(H[:, s]), axis=1)
            if ok.sum() < max(k, 2):
                raise ValueError(f"segment {s + 1} has {int(ok.sum())} visible training samples, fewer "
                                 f"than n_neighbors={k}")
            pca = PCA(self.n_components, random_state=0).fit(H[ok, s])
            nn = NearestNeighbors(n_neighbors=k).fit(pca.transform(H[ok, s]))
            models.append((pca, nn, E[ok, s]))
        self.models_ = models
        self.n_segments_ = H.shape[1]
        self.n_features_in_ = H.shape[2]
        return self

    def candidates(self, H) -> np.ndarray:
        """The nearest training samples' angles for descriptors of frames.

        Parameters
        ----------
        H : array_like, shape (n, n_seg, D) or (n_seg, D)
            Descriptors (NaN rows: not visible).

        Returns
        -------
        numpy.ndarray, shape (n, n_seg, n_neighbors, 3) or (n_seg, n_neighbors, 3)
            Candidate angles [rad], nearest first; NaN for a segment not visible.
        """
        check_is_fitted(self, "models_")
        H = as_float_array(H, "H", finite=False)
        one = H.ndim == 2
        H = H[None] if one else H
        if H.ndim != 3 or H.shape[1:] != (self.n_segments_, self.n_features_in_):
            raise ValueError(f"H must have shape (n, {self.n_segments_}, {self.n_features_in_}), "
                             f"got {H.shape}")
        out = np.full(H.shape[:2] + (self.n_neighbors, 3), np.nan)
        for s, (pca, nn, targets) in enumerate(self.models_):
            ok = np.all(np.isfinite(H[:, s]), axis=1)
            if ok.any():
                idx = nn.kneighbors(pca.transform(H[ok, s]), return_distance=False)
                out[ok, s] = targets[idx]
        return out[0] if one else out
