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
  delta_k, sin delta_k)`` (``kinematics.bend_vectors``; ``2 n_seg`` values), ``h(b)`` the
  chain's Euler angles (``kinematics.euler_from_bend``, eqs. 2, 5, 9). The segment's
  relative rotation is then a rotation about an axis in its base plane, the
  constant-curvature constraint: 9 measured angles are explained by 6 numbers. The bend
  vector is smooth where ``(theta_L, delta)`` is not (``delta`` is undefined when straight).

Noise comes from data (``ConfigurationTracker.fit``): the measurement noise ``R`` per
segment (a 3 x 3 block over its three axes) is a robust covariance
(``sklearn.covariance.MinCovDet``) of the estimator's wrapped residuals on held-out
training frames; the process noise ``q`` per position component is the mean squared
acceleration of training trajectories (second differences of their true states over
``dt^2``), optionally rescaled by maximum likelihood of the innovations on measured
training sequences.

A fitted tracker is a model: running it changes nothing in it, so one tracker can filter
several sequences at once and a saved tracker (``snakelab.persistence.save``) holds no
sequence. The filter's state of one sequence lives in a ``TrackerRun``
(``ConfigurationTracker.start``), fed one frame at a time (``TrackerRun.step``):
predict; a segment whose measurement is NaN (not visible) contributes nothing
(prediction only); a visible segment whose innovation's squared Mahalanobis distance
``y_k^T S_kk^{-1} y_k`` exceeds the chi-square quantile ``gate`` (3 degrees of freedom,
99 % by default) is rejected and counted; after ``reset_after`` rejections of a segment
in a row that segment is started anew from its measurement (the filter, not the
estimator, is then taken to be wrong). A segment not measured for more than
``max_coast`` frames, or never seen, is NaN in the output.

The learned process noise fits the training motions; a run watches whether it fits the
motion at hand. A lagging prediction shows as innovations of one sign frame after frame,
so per segment the median of the whitened innovations over the last ``window`` frames
gives a chi-square statistic (3 degrees of freedom) of their bias: while it is large,
the segment's process noise is raised online (a multiplier that returns to 1 once the
bias is gone), and beyond the ``fallback`` quantile the segment's output is its
per-frame estimate, flagged per frame in ``TrackingRecord.fallback`` and announced by a
``MotionModelWarning``, until the filter fits again (``adaptive=False, fallback=1.0``:
the learned noise as it is, never falling back).

The adaptive filter also keeps a hidden segment apart from the others' measurements: while
a segment is not visible, its state is a consider state (Schmidt's filter: no measurement
updates it, though its uncertainty enters theirs), and the measurements of the segments
above it do not update those below it (in the bend-vector state they see the chain below
only through the hidden segment's unknown bend). Its angles then follow the visible chain
below it and its own last motion, not the estimates of its neighbours, which an occluder
often biases; as it goes out of sight its rates are combined once with their prior (zero
mean, the spread ``rate_sd_``), so a rate the filter is unsure of does not carry the
prediction away. When it reappears and its measurement fails the gate, the filter starts it
anew from that measurement at once, rather than after ``reset_after`` rejections. The
transition is linear, so the adaptive filter predicts the state's mean and covariance
exactly and draws the sigma points of the update once. ``ConfigurationTracker.run``
filters a whole sequence causally (frame ``t`` sees only frames ``<= t``),
``run_detailed`` also returns the gate's decisions and the states (a
``TrackingRecord``), ``smooth`` adds the Rauch-Tung-Striebel backward pass (offline, for
analysis).

``NeighbourCandidates`` gives alternative per-frame estimates (the angles of the nearest
training samples), from which a step takes the one consistent with the motion where the
estimate fails the gate. The tracking error measures (per-frame error percentiles,
jitter, lag, the lag-1 autocorrelation of the error, how long large errors last) are
``tracking_errors``, ``jitter_deg``, ``lag_frames``, ``error_autocorrelation`` and
``error_run_lengths``.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from numbers import Integral, Real
from types import MappingProxyType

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
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted

from ._checks import as_float_array, check_angles_rad, check_int_range, check_number_range
from .kinematics import bend_from_euler, euler_from_bend, wrap_angle
from .metrics import angle_errors

__all__ = ["MODELS", "ConfigurationTracker", "MotionModelWarning", "NeighbourCandidates", "StepReport",
           "TooFewFramesError", "TrackerRun", "TrackingRecord", "default_tracker", "error_autocorrelation",
           "error_run_lengths", "jitter_deg", "lag_frames", "tracking_errors"]

MODELS = ("euler", "constant_curvature")
"""State models of ``ConfigurationTracker`` (see the module docstring)."""

PRIOR_PERIOD_S = 3.0
"""The motion prior of a tracker fitted without training sequences [s]: every position
component moves like a sine over the training frames' spread (its standard deviation) with
this period, which sets its rms acceleration ``sd (2 pi / T)^2`` (the white-acceleration
noise) and rms rate ``sd 2 pi / T``; the online adaptation raises it where a motion is faster."""

_INIT_BEND_SD = np.radians(10.0)    # initial sd of a bend-vector component never measured
_MIN_VAR = np.radians(0.05) ** 2    # floor of every learned variance [rad^2]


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


def lag_frames(E_est, E_ref, max_lag: int = 10) -> float:
    """Delay of an estimated sequence behind a reference: the shift that best correlates their increments.

    The frame-to-frame increments ``d_t = wrap(e_t - e_{t-1})`` of both sequences are
    cross-correlated over all segments, axes and frames where both exist,

        ``c(tau) = sum_t d_est(t) . d_ref(t - tau) / sqrt(sum_t |d_est(t)|^2 sum_t |d_ref(t - tau)|^2)``,

    for integer shifts ``|tau| <= max_lag``. The lag is the maximising shift; as a smooth
    motion's increments are alike over many frames, ``c`` is flat near its top, so the lag
    is the mean of the shifts whose ``c`` is within ``1 / sqrt(n)`` (its sampling error, ``n``
    the frames compared) of the largest, and NaN when that set reaches ``+-max_lag`` (the
    motion is too slow, or too short, for the noise to tell a delay). The sign: positive
    means the estimate comes *later* than the reference (``e_est(t)`` follows
    ``e_ref(t - tau)``), what a causal filter does; negative, earlier.

    Increments, not the angles themselves: an estimator's systematic error is a smooth
    function of the configuration, so in the angles it pulls a least-squares fit of the
    shift one way or the other, while its increments move with the true ones at no delay;
    the white part of the error has increments correlated with nothing. A delay-free
    estimate, however noisy or biased, has lag about 0.

    Parameters
    ----------
    E_est, E_ref : array_like, shape (n_frames, n_seg, 3), or lists of them
        Estimated and reference ZYX Euler angles [rad] (NaN: missing); lists: several
        sequences pooled (sequences not longer than ``2 max_lag + 2`` frames are left out).
    max_lag : int
        Largest shift searched [frames], ``>= 1``.

    Returns
    -------
    float
        The lag [frames], a multiple of 0.5 / (shifts counted); NaN when no sequence is long
        enough, nothing moves, or the data do not determine it.

    Examples
    --------
    >>> t = np.arange(200) / 30.0
    >>> E = np.zeros((200, 1, 3))
    >>> E[:, 0, 0] = np.sin(2 * t)
    >>> late = np.roll(E, 2, axis=0)      # the same motion two frames later
    >>> round(lag_frames(late[5:], E[5:]), 1), round(lag_frames(E[5:], late[5:]), 1)
    (2.0, -2.0)
    """
    if isinstance(E_est, (list, tuple)) != isinstance(E_ref, (list, tuple)):
        raise TypeError("E_est and E_ref must both be arrays or both be lists of sequences")
    pairs = list(zip(E_est, E_ref, strict=True)) if isinstance(E_est, (list, tuple)) else [(E_est, E_ref)]
    max_lag = check_int_range(max_lag, "max_lag", 1, 10_000)
    taus = np.arange(-max_lag, max_lag + 1)
    cross, e_est, e_ref = (np.zeros(len(taus)) for _ in range(3))
    n_compared = 0
    for a, b in pairs:
        a, b = _check_pair(a, b)
        n = len(b)
        if n <= 2 * max_lag + 2:
            continue
        da = wrap_angle(np.diff(a, axis=0)).reshape(n - 1, -1)
        db = wrap_angle(np.diff(b, axis=0)).reshape(n - 1, -1)
        frames = np.arange(max_lag, n - 1 - max_lag)         # every shift stays inside
        n_compared += len(frames)
        for i, tau in enumerate(taus):
            x, y = da[frames], db[frames - tau]
            ok = np.isfinite(x) & np.isfinite(y)
            cross[i] += np.sum(x[ok] * y[ok])
            e_est[i] += np.sum(x[ok] ** 2)
            e_ref[i] += np.sum(y[ok] ** 2)
    norm = np.sqrt(e_est * e_ref)
    if not np.any(norm > 0):
        return float("nan")
    c = np.where(norm > 0, cross / np.where(norm > 0, norm, 1.0), -np.inf)
    near = taus[c >= c.max() - 1.0 / np.sqrt(n_compared)]
    if near.min() == -max_lag or near.max() == max_lag:
        return float("nan")
    return float(near.mean())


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


# ====================================================================== the filter's parts

@dataclass(frozen=True, eq=False)
class TrackingRecord:
    """One filtered sequence frame by frame: what ``ConfigurationTracker.run_detailed`` returns.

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
    fallback : numpy.ndarray of bool, shape (n, n_seg)
        Frames where the motion model did not fit a segment (its recent normalised
        innovations squared beyond their chi-square bound) and the output is that
        segment's per-frame estimate, not the filter's.
    process_scale : numpy.ndarray, shape (n, n_seg)
        The online multiplier of every segment's process noise after the frame (1.0: as
        learned in ``fit``).

    Examples
    --------
    >>> TrackingRecord.__dataclass_fields__["fallback"].type
    'np.ndarray'
    """

    estimates: np.ndarray
    rejected: np.ndarray
    missing: np.ndarray
    mahalanobis2: np.ndarray
    chosen: np.ndarray
    states: np.ndarray
    covariances: np.ndarray
    fallback: np.ndarray
    process_scale: np.ndarray

    @property
    def n_rejected(self) -> int:
        """Measurements rejected by the gate (int)."""
        return int(self.rejected.sum())

    @property
    def n_fallback(self) -> int:
        """Segment-frames given as the per-frame estimate because the motion model did not fit (int)."""
        return int(self.fallback.sum())


@dataclass(frozen=True, eq=False)
class StepReport:
    """What the gate decided in one ``TrackerRun.step``, per segment.

    Parameters
    ----------
    rejected, missing, mahalanobis2, chosen : numpy.ndarray, shape (n_seg,)
        One frame of the fields of the same name of ``TrackingRecord``.
    log_likelihood : float
        Log-likelihood of the accepted innovation (0.0 if none was accepted, or if the run
        does not compute it).
    fallback, process_scale : numpy.ndarray, shape (n_seg,), or None
        One frame of the fields of the same name of ``TrackingRecord`` (set by the step
        once the output is known).

    Examples
    --------
    >>> report = StepReport(np.zeros(2, bool), np.ones(2, bool), np.full(2, np.nan), np.full(2, -1))
    >>> bool(report.missing.all()), report.log_likelihood
    (True, 0.0)
    """

    rejected: np.ndarray
    missing: np.ndarray
    mahalanobis2: np.ndarray
    chosen: np.ndarray
    log_likelihood: float = 0.0
    fallback: np.ndarray | None = None
    process_scale: np.ndarray | None = None


def _robust_sqrt(P: np.ndarray) -> np.ndarray:
    """Upper Cholesky factor of ``P`` (filterpy's convention), repaired if ``P`` lost definiteness."""
    P = 0.5 * (P + P.T)
    try:
        return cholesky(P)
    except np.linalg.LinAlgError:
        w, V = np.linalg.eigh(P)
        w = np.maximum(w, 1e-12 * max(float(w.max()), 1e-12))
        return cholesky((V * w) @ V.T)


def _angle_unscented_transform(sigmas, Wm, Wc, noise_cov=None, mean_fn=None, residual_fn=None):
    """filterpy's ``unscented_transform`` for angles, vectorised over the sigma points.

    The mean is taken relative to the central sigma point (``ref + sum W_i wrap(s_i - ref)``),
    exact for sigma points within +-pi of it, also with negative weights; ``mean_fn`` and
    ``residual_fn`` are not used (the wrap is the residual).
    """
    ref = sigmas[0]
    mean = ref + Wm @ wrap_angle(sigmas - ref, residual=True)
    Y = wrap_angle(sigmas - mean, residual=True)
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

    def sigma_points_fast(self, x, P):
        """The same points from numpy's Cholesky factor (lower, transposed: the same factor), repaired
        like ``_robust_sqrt`` if ``P`` lost definiteness."""
        A = self.alpha ** 2 * (self.n + self.kappa) * P
        try:
            U = np.linalg.cholesky(A).T
        except np.linalg.LinAlgError:
            U = _robust_sqrt(A)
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


def _constant_velocity(x, dt):
    """The state one frame on: positions (first half of ``x``) moved by the rates (second half)."""
    n = len(x) // 2
    out = x.copy()
    out[:n] += x[n:] * dt
    return out


class _EulerState:
    """Positions are the measured angles themselves (3 per segment), the measurement the identity."""

    per_segment = 3

    def __init__(self, n_segments: int):
        self.n_segments = n_segments
        self.dim_pos = 3 * n_segments

    def positions(self, E: np.ndarray) -> np.ndarray:
        """The positions ``(n, dim_pos)`` of angle sequences ``(n, n_seg, 3)``, unwrapped along time."""
        return np.unwrap(E.reshape(len(E), -1), axis=0)

    def frame_positions(self, E: np.ndarray) -> np.ndarray:
        """The positions ``(n, dim_pos)`` of unordered frames ``(n, n_seg, 3)`` (angles as they are)."""
        return E.reshape(len(E), -1)

    def angles(self, x: np.ndarray) -> np.ndarray:
        """Euler angles ``(n_seg, 3)`` of a state, wrapped to ``(-pi, pi]``."""
        return wrap_angle(x[:self.dim_pos].reshape(self.n_segments, 3))

    def measure(self, x: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """The measured components ``idx`` of a state (unwrapped angles)."""
        return x[idx]

    def measure_sigmas(self, sigmas: np.ndarray, idx: np.ndarray):
        """``hx`` for filterpy's update loop over the rows of ``sigmas``."""
        return lambda x: x[idx]

    def measure_all(self, sigmas: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """The measured components ``idx`` of every row of ``sigmas``."""
        return sigmas[:, idx]

    def initial(self, e: np.ndarray, seen: np.ndarray, R: np.ndarray) -> tuple:
        """Positions and their variances ``(dim_pos,)`` of a first measurement."""
        return (np.where(seen[:, None], e, 0.0).ravel(),
                np.where(seen[:, None], np.einsum("kii->ki", R), np.pi ** 2).ravel())

    def restart(self, e: np.ndarray, stuck: np.ndarray, x: np.ndarray, p_init: np.ndarray) -> np.ndarray:
        """Positions of segments started anew from their measurement (``p_init`` as it is)."""
        return p_init


class _BendState:
    """Positions are the segments' bend vectors (2 per segment), the measurement the chain's angles."""

    per_segment = 2

    def __init__(self, n_segments: int):
        self.n_segments = n_segments
        self.dim_pos = 2 * n_segments

    def positions(self, E: np.ndarray) -> np.ndarray:
        """The bend vectors ``(n, dim_pos)`` of angle sequences ``(n, n_seg, 3)``."""
        return bend_from_euler(E).reshape(len(E), -1)

    frame_positions = positions

    def angles(self, x: np.ndarray) -> np.ndarray:
        """Euler angles ``(n_seg, 3)`` of a state, wrapped to ``(-pi, pi]`` (atan2 may give -pi)."""
        return wrap_angle(euler_from_bend(x[:self.dim_pos].reshape(self.n_segments, 2)))

    def measure(self, x: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """The measured angles ``idx`` of a state."""
        return euler_from_bend(x[:self.dim_pos].reshape(self.n_segments, 2)).ravel()[idx]

    def measure_all(self, sigmas: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """The measured angles ``idx`` of every row of ``sigmas``."""
        return euler_from_bend(sigmas[:, :self.dim_pos].reshape(len(sigmas), self.n_segments, 2)).reshape(
            len(sigmas), -1)[:, idx]

    def measure_sigmas(self, sigmas: np.ndarray, idx: np.ndarray):
        """``hx`` for filterpy's update loop, computed for all rows of ``sigmas`` at once.

        filterpy calls ``hx(s)`` for each row ``s`` of ``sigmas`` (a view); the rows'
        measurements are computed in one vectorised call and looked up by the row's offset.
        Any other argument is computed on its own.
        """
        batch = euler_from_bend(sigmas[:, :self.dim_pos].reshape(len(sigmas), self.n_segments, 2))
        batch = batch.reshape(len(sigmas), -1)[:, idx]
        base, stride = sigmas.__array_interface__["data"][0], sigmas.strides[0]

        def hx(x):
            i, r = divmod(x.__array_interface__["data"][0] - base, stride)
            if x.base is sigmas and r == 0 and 0 <= i < len(sigmas):
                return batch[i]
            return self.measure(x, idx)
        return hx

    def initial(self, e: np.ndarray, seen: np.ndarray, R: np.ndarray) -> tuple:
        """Bend vectors and their variances of a first measurement (a segment after an unseen
        one is not determined by its own angles: zero, with the prior's variance)."""
        b = bend_from_euler(np.where(seen[:, None], e, 0.0)).ravel()
        sd = np.sqrt(np.einsum("kii->k", R) / 3)
        known = np.cumprod(seen).astype(bool)
        return (np.where(np.repeat(known, 2), b, 0.0),
                np.repeat(np.where(known, 2 * sd ** 2, _INIT_BEND_SD ** 2), 2))

    def restart(self, e: np.ndarray, stuck: np.ndarray, x: np.ndarray, p_init: np.ndarray) -> np.ndarray:
        """Bend vectors of the stuck segments relative to the filter's own chain below them."""
        return bend_from_euler(np.where(stuck[:, None], e, self.angles(x))).ravel()


_STATES = MappingProxyType({"euler": _EulerState, "constant_curvature": _BendState})


def _check_candidates(candidates, n_seg: int, n: int | None = None) -> np.ndarray:
    """Candidates ``(n_seg, m, 3)`` of one frame, or ``(n, n_seg, m, 3)`` of ``n`` frames."""
    c = as_float_array(candidates, "candidates", finite=False)
    lead = () if n is None else (n,)
    if c.ndim != len(lead) + 3 or c.shape[:len(lead)] != lead or c.shape[len(lead)] != n_seg or c.shape[-1] != 3:
        shape = ", ".join(map(str, lead + (n_seg,)))
        raise ValueError(f"candidates must have shape ({shape}, m, 3) (m alternative ZYX Euler angles "
                         f"per segment, rad), got {c.shape}")
    return c


def _check_sequences(sequences, n_seg: int, name: str) -> list:
    """A list of angle sequences ``(n_t >= 3, n_seg, 3)`` (one array is one sequence)."""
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


def _measurement_noise(residuals: np.ndarray) -> tuple:
    """Robust covariance ``(n_seg, 3, 3)`` of wrapped residuals per segment, and the share
    of residuals outside its 99 % gate ``(n_seg,)``."""
    n_seg = residuals.shape[1]
    R = np.empty((n_seg, 3, 3))
    outliers = np.empty(n_seg)
    limit = chi2.ppf(0.99, 3)
    for k in range(n_seg):
        r = residuals[:, k][np.all(np.isfinite(residuals[:, k]), axis=1)]
        if len(r) < 10:
            raise TooFewFramesError(f"segment {k + 1} has {len(r)} finite held-out residuals; at least "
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
    return R, outliers


class TooFewFramesError(ValueError):
    """Too few frames to learn a tracker's measurement noise from (``default_tracker``, ``fit``).

    Fewer frames than the cross-validation needs, or a segment with fewer than 10 finite
    residuals; ``StereoPipeline.fit`` then learns no tracker of its own.

    Examples
    --------
    >>> E = np.zeros((4, 1, 3))
    >>> try:
    ...     default_tracker(lambda train, test: E[test], E)
    ... except TooFewFramesError as err:
    ...     print(err)
    E_true has 4 frames; at least 2 n_splits = 6 are needed
    """


class MotionModelWarning(UserWarning):
    """The tracker's motion model did not fit a segment: its output there is the per-frame estimate.

    ``TrackingRecord.fallback`` flags the frames; a run warns once, on the first of them.

    Examples
    --------
    >>> issubclass(MotionModelWarning, UserWarning)
    True
    """


_REACQUIRE_GAP = 2     # frames out of sight after which a segment failing the gate is started anew
_MIN_WINDOW = 5       # frames in the window before the watch judges a segment
_CONFIRM = 1          # frames in a row beyond the bound before a segment falls back
_SCALE_MAX = 1e4      # largest online process-noise multiplier
_ADAPT_GAIN = 0.2     # log-multiplier rise per frame per unit log(z / _ADAPT_FROM)
_ADAPT_FROM = float(chi2.ppf(0.9, 3))  # the bias statistic z above which the process noise rises
_ADAPT_LEAK = 0.05    # share of the log-multiplier given back per frame


class _Consistency:
    """The online watch of one run: adapts every segment's process noise and flags a motion
    model that does not fit, from the whitened innovations.

    A motion model that does not fit shows as innovations of one sign frame after frame
    (the prediction lags the motion); the estimator's jumps, which the gate rejects, as
    large innovations of any sign. So the watch keeps, per segment, the whitened
    innovations ``u_t = L_t^{-1} y_t`` (``S_kk = L L^T``; standard normal when the
    filter fits) of the last ``window`` frames it was visible, and their per-axis median
    ``b``: with ``n`` frames, ``z = n |b|^2 / (pi / 2)`` is about chi-square with 3
    degrees of freedom when the filter fits (the median of ``n`` standard normals has
    variance ``pi / (2 n)``), large when it lags; a few jumps hardly move it.

    The process-noise multiplier ``s >= 1`` of a visible segment follows ``log s <-
    (1 - leak) log s + gain max(0, log(z / z_0))`` (``z_0`` the 90 % quantile): it rises
    while the innovations are biased and returns to 1 within about ``1 / leak`` frames
    once they are not (only rising on evidence matters: where the measurement noise
    dominates the innovation, its size hardly depends on ``s``). A segment not visible
    goes back to the learned noise (``s = 1``). The segment is *failing* (its output the
    per-frame estimate) from the frame ``z`` exceeds the ``fallback`` chi-square quantile
    until ``z`` is below the median; while failing, its process noise
    rises also on frames the gate rejects (the filter has lost the motion).
    """

    def __init__(self, n_seg: int, per_segment: int, acceleration_var: np.ndarray, dt: float, adapt: bool,
                 fallback: float, window: int):
        self.scale = np.ones(n_seg)
        self.failing = np.zeros(n_seg, bool)
        self.bias = np.zeros(n_seg)
        self._buf = np.full((window, n_seg, 3), np.nan)
        self._count = np.zeros(n_seg, int)
        self._high = np.zeros(n_seg, int)
        self._adapt, self._fallback, self._per = adapt, fallback, per_segment
        self._enter, self._leave = float(chi2.ppf(min(fallback, 1 - 1e-12), 3)), float(chi2.ppf(0.5, 3))
        self._acc = np.asarray(acceleration_var, float)
        # kron(Q_wn, diag(a)) = kron(Q_wn, I) * [a, a] column-wise: one product per change of the multipliers
        self._kron = np.kron(Q_discrete_white_noise(2, dt=dt, var=1.0), np.eye(len(self._acc)))

    def watch(self, u: np.ndarray, visible: np.ndarray, accepted: np.ndarray) -> bool:
        """Take one frame's whitened innovations ``(n_seg, 3)`` (NaN rows: not measured) and
        which of them the gate accepts; True if the multipliers changed."""
        seen = visible & np.all(np.isfinite(u), axis=1)
        w = len(self._buf)
        ks = np.flatnonzero(seen)
        self._buf[self._count[ks] % w, ks] = u[ks]
        self._count[seen] += 1
        n = np.minimum(self._count, w)
        z = np.zeros(len(n))
        for m in np.unique(n[n >= _MIN_WINDOW]):  # a segment's first n rows are its last n innovations
            ks = np.flatnonzero(n == m)
            z[ks] = m * np.sum(np.median(self._buf[:m, ks], axis=0) ** 2, axis=1) / (np.pi / 2)
        self.bias = z
        if self._fallback < 1.0:
            self._high = np.where(seen, np.where(z > self._enter, self._high + 1, 0), self._high)
            self.failing = np.where(self.failing, seen & (z >= self._leave), self._high >= _CONFIRM)
        if not self._adapt:
            return False
        rise = _ADAPT_GAIN * np.maximum(np.log(np.maximum(z, 1e-12) / _ADAPT_FROM), 0.0)
        rise = np.where(accepted | self.failing, rise, 0.0)
        log_s = np.where(seen, (1 - _ADAPT_LEAK) * np.log(self.scale) + rise, 0.0)  # unseen: the prior model
        old = self.scale
        self.scale = np.exp(np.clip(log_s, 0.0, np.log(_SCALE_MAX)))
        return bool(np.any(self.scale != old))

    def process_noise(self) -> np.ndarray:
        """The UKF's ``Q`` for the current multipliers (white acceleration, per position component)."""
        return self._kron * np.tile(self._acc * np.repeat(self.scale, self._per), 2)[None, :]

    def message(self, fallback: np.ndarray, frame: int) -> str:
        """What the warning says on the first frame given as the per-frame estimate."""
        segs = ", ".join(str(k + 1) for k in np.flatnonzero(fallback))
        return (f"the motion model does not fit segment(s) {segs} from frame {frame} on (the filter's "
                f"innovations are biased beyond their {100 * self._fallback:.1f} % chi-square bound): "
                "the per-frame estimate is returned for them until the filter fits again; "
                "run_detailed(...).fallback flags the frames")


# ====================================================================== the fitted tracker

class ConfigurationTracker(BaseEstimator):
    """A constant-velocity unscented Kalman filter over the robot's configuration.

    A fitted model: ``fit`` learns the noises; ``start`` opens a ``TrackerRun`` holding
    one sequence's filter state, and ``run``, ``run_detailed`` and ``smooth`` filter a
    whole sequence through one. Running changes nothing in the tracker.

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
    adaptive : bool
        Raise a segment's process noise online while its recent innovations are biased
        (the prediction lags the motion), back to the learned noise once they are not,
        and keep a hidden segment apart from its neighbours' measurements, re-acquiring it
        at once when it reappears; False keeps the learned noise and the plain update
        (see the module docstring).
    fallback : float
        Chi-square probability in ``(0, 1]``: where the bias statistic of a segment's
        whitened innovations over the last ``window`` frames exceeds this quantile, the
        motion model does not fit it, and the output is the segment's per-frame estimate
        (``TrackingRecord.fallback``, a ``MotionModelWarning``) until the statistic is
        back below its median; ``1.0`` never falls back.
    window : int
        Frames a segment was visible that the bias statistic looks back on, in ``[5, 1000]``.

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
    >>> live = tracker.start()  # frame by frame: the same estimates
    >>> bool(np.array_equal(np.stack([live.step(e) for e in noisy]), E_f))
    True
    """

    _parameter_constraints = {
        "model": [StrOptions(set(MODELS))],
        "fps": [Interval(Real, 0.0, 1000.0, closed="right")],
        "gate": [Interval(Real, 0.0, 1.0, closed="right")],
        "reset_after": [Interval(Integral, 1, None, closed="left")],
        "max_coast": [Interval(Integral, 0, None, closed="left")],
        "process_scale": [Interval(Real, 0.0, 1e12, closed="right"), StrOptions({"ml"}), None],
        "adaptive": ["boolean"],
        "fallback": [Interval(Real, 0.0, 1.0, closed="right")],
        "window": [Interval(Integral, _MIN_WINDOW, 1000, closed="both")],
    }

    def __init__(self, model="constant_curvature", fps=30.0, gate=0.99, reset_after=15, max_coast=30,
                 process_scale=None, adaptive=True, fallback=0.999, window=5):
        self.model = model
        self.fps = fps
        self.gate = gate
        self.reset_after = reset_after
        self.max_coast = max_coast
        self.process_scale = process_scale
        self.adaptive = adaptive
        self.fallback = fallback
        self.window = window

    def fit(self, E_measured, E_true, sequences=None, measured_sequences=None):
        """Learn the measurement noise from held-out residuals, the process noise from motions.

        Parameters
        ----------
        E_measured, E_true : array_like, shape (n, n_seg, 3)
            The per-frame estimator's output on held-out training frames (NaN rows: not
            visible) and the true ZYX Euler angles [rad].
        sequences : sequence of array_like, shape (n_t, n_seg, 3), or None
            True angle sequences of training motions at ``fps`` (at least 3 frames each);
            None: the motion prior ``PRIOR_PERIOD_S`` over the spread of ``E_true``.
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
            A parameter outside its range (``_parameter_constraints``, scikit-learn's
            ``InvalidParameterError``), bad shapes, angles beyond +-4 pi (degrees, not
            radians: ``_checks.check_angles_rad``), fewer than 10 finite residuals of a
            segment, or ``"ml"`` without ``measured_sequences``.
        """
        self._validate_params()
        fps, scale = float(self.fps), self.process_scale
        E_measured, E_true = _check_pair(E_measured, E_true)
        n_seg = E_true.shape[1]
        if not np.all(np.isfinite(E_true)):
            raise ValueError("E_true must be finite (true angles of every segment)")
        check_angles_rad(E_measured, "E_measured")
        check_angles_rad(E_true, "E_true")
        R, outliers = _measurement_noise(wrap_angle(E_measured - E_true))
        state, dt = _STATES[self.model](n_seg), 1.0 / fps
        if sequences is None:  # the motion prior: the training frames' spread, crossed in PRIOR_PERIOD_S
            if measured_sequences is not None or isinstance(scale, str):
                raise ValueError("process_scale='ml' and measured_sequences need the training sequences")
            omega = 2 * np.pi / PRIOR_PERIOD_S
            spread = np.std(state.frame_positions(E_true), axis=0)
            acc, rates = (spread * omega ** 2)[None], (spread * omega)[None]
        else:
            seqs = _check_sequences(sequences, n_seg, "sequences")
            for i, S in enumerate(seqs):
                check_angles_rad(S, f"sequences[{i}]")
            acc, rates = [], []
            for S in seqs:
                p = state.positions(S)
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
            measured = _check_sequences(measured_sequences, n_seg, "measured_sequences")
            for i, S in enumerate(measured):
                check_angles_rad(S, f"measured_sequences[{i}]")
            if [len(m) for m in measured] != [len(s) for s in seqs]:
                raise ValueError("measured_sequences must match sequences frame for frame")
            scale = self._ml_scale(base_var, measured)
        self.process_scale_ = float(scale)
        self.acceleration_var_ = base_var * self.process_scale_
        return self

    def _ml_scale(self, base_var: np.ndarray, measured: list) -> float:
        """The process-noise multiplier maximising the innovations' log-likelihood."""
        def nll(log_s):
            total = 0.0
            for Z in measured:
                run = TrackerRun(self, likelihood=True, acceleration_var=base_var * 10.0 ** log_s, adaptive=False)
                self._feed(run, Z)
                total -= run.log_likelihood
            return total
        res = minimize_scalar(nll, bounds=(-3.0, 4.0), method="bounded", options={"xatol": 0.05})
        return float(10.0 ** res.x)

    @property
    def dim_pos(self) -> int:
        """Position components of the state (``3 n_seg`` or ``2 n_seg``; int)."""
        check_is_fitted(self, "R_")
        return _STATES[self.model](self.n_segments_).dim_pos

    def start(self, *, record: bool = False) -> TrackerRun:
        """Open a run: the filter state of a new sequence, fed frame by frame (``TrackerRun.step``).

        Parameters
        ----------
        record : bool
            Keep every frame's estimate, the gate's decisions and the state
            (``TrackerRun.record``, ``TrackerRun.smoothed``).

        Returns
        -------
        TrackerRun
            A run of this tracker; several runs are independent of each other.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        """
        return TrackerRun(self, record=record)

    def _feed(self, run: TrackerRun, E: np.ndarray, candidates=None) -> np.ndarray:
        """Step ``run`` through the frames of ``E`` (with their candidates); the estimates."""
        n = len(E)
        if candidates is not None:
            candidates = _check_candidates(candidates, self.n_segments_, n)
        out = np.empty((n, self.n_segments_, 3))
        for t in range(n):
            out[t] = run.step(E[t], None if candidates is None else candidates[t])
        return out

    def _check_run_input(self, E) -> np.ndarray:
        check_is_fitted(self, "R_")
        E = _check_sequence(E, "E_measured")
        if E.shape[1] != self.n_segments_:
            raise ValueError(f"E_measured must have {self.n_segments_} segments (as in fit), got "
                             f"{E.shape[1]}")
        return E

    def run(self, E_measured, candidates=None) -> np.ndarray:
        """Filter a whole sequence causally, in a run of its own (``start``, then a step per frame).

        Parameters
        ----------
        E_measured : array_like, shape (n, n_seg, 3)
            Per-frame estimates [rad] (NaN rows: not visible).
        candidates : array_like, shape (n, n_seg, m, 3), or None
            Alternative estimates per frame and segment (see ``TrackerRun.step``).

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
        E = self._check_run_input(E_measured)
        return self._feed(self.start(), E, candidates)

    def run_detailed(self, E_measured, candidates=None) -> TrackingRecord:
        """``run`` that also returns the gate's decisions, the states and covariances.

        Parameters
        ----------
        E_measured, candidates
            As for ``run``.

        Returns
        -------
        TrackingRecord
            Estimates, rejections, missing measurements, Mahalanobis distances, the
            candidate chosen, states and covariances.
        """
        E = self._check_run_input(E_measured)
        run = self.start(record=True)
        self._feed(run, E, candidates)
        return run.record()

    def smooth(self, E_measured, candidates=None) -> np.ndarray:
        """Offline Rauch-Tung-Striebel smoothing of a sequence (uses future frames).

        Parameters
        ----------
        E_measured, candidates
            As for ``run`` (the candidates are used by the forward pass).

        Returns
        -------
        numpy.ndarray, shape (n, n_seg, 3)
            Smoothed angles [rad]; NaN where the forward filter gave NaN.
        """
        E = self._check_run_input(E_measured)
        run = self.start(record=True)
        self._feed(run, E, candidates)
        return run.smoothed()

    def _persistence_probe(self) -> dict:
        """A short run over a fixed sequence (one segment hidden for a frame), replayed on loading."""
        check_is_fitted(self, "R_")
        phase = np.arange(3 * self.n_segments_).reshape(self.n_segments_, 3)
        E = 0.2 * np.sin(0.3 * np.arange(8)[:, None, None] + phase)
        E[5, -1] = np.nan
        return {"method": "run", "args": (E,), "kwargs": {}, "expected": self.run(E)}


def default_tracker(fit_predict, E_true, *, n_splits: int = 3, max_frames: int = 300, seed: int = 0,
                    **params) -> ConfigurationTracker:
    """A tracker learned from an estimator's training frames alone: no sequences, no held-out set.

    The measurement noise comes from cross-validated residuals: the training frames (at most
    ``max_frames`` of them, drawn at random, so the cost does not grow with the training
    set) are split into ``n_splits`` folds (``sklearn.model_selection.KFold``); each fold is
    estimated by the estimator refitted on the other folds of the sample. The process noise
    is the motion prior (``PRIOR_PERIOD_S``), adapted online.

    Parameters
    ----------
    fit_predict : callable
        ``fit_predict(train, test)``: the estimator refitted on training frames ``train``
        (an index array), then its estimates ``(len(test), n_seg, 3)`` [rad] of frames ``test``.
    E_true : array_like, shape (n, n_seg, 3)
        The training frames' true angles [rad].
    n_splits : int
        Folds, in ``[2, 20]``.
    max_frames : int
        Frames the folds are drawn from, ``>= 2 n_splits`` (all of them when fewer).
    seed : int
        Seed of the sample and the folds.
    **params
        ``ConfigurationTracker`` parameters (e.g. ``fps``).

    Returns
    -------
    ConfigurationTracker
        Fitted.

    Raises
    ------
    TooFewFramesError
        Fewer than ``2 n_splits`` frames, or fewer than 10 finite residuals of a segment (a
        ``ValueError``).
    ValueError
        Bad arguments.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-0.5, 0.5, (90, 1, 3))
    >>> def fit_predict(train, test):  # an "estimator" 1 degree off
    ...     return E[test] + np.radians(1.0) * rng.normal(size=E[test].shape)
    >>> tracker = default_tracker(fit_predict, E)
    >>> bool(0.6 < tracker.measurement_sd_deg_.mean() < 1.4)
    True
    """
    from sklearn.model_selection import KFold

    E_true = _check_sequence(E_true, "E_true")
    n_splits = check_int_range(n_splits, "n_splits", 2, 20)
    max_frames = check_int_range(max_frames, "max_frames", 2 * n_splits, 10 ** 9)
    if len(E_true) < 2 * n_splits:
        raise TooFewFramesError(f"E_true has {len(E_true)} frames; at least 2 n_splits = {2 * n_splits} are needed")
    rng = np.random.default_rng(seed)
    sample = np.sort(rng.choice(len(E_true), min(max_frames, len(E_true)), replace=False))
    E_cv = np.full((len(sample),) + E_true.shape[1:], np.nan)
    for train, test in KFold(n_splits, shuffle=True, random_state=seed).split(sample):
        E_cv[test] = fit_predict(sample[train], sample[test])
    return ConfigurationTracker(**params).fit(E_cv, E_true[sample])


# ====================================================================== one sequence's filter state

class TrackerRun:
    """The filter state of one sequence: a ``ConfigurationTracker``'s UKF, coast and gate counters.

    Made by ``ConfigurationTracker.start``; each ``step`` takes one frame's per-frame
    estimate and returns the filtered angles (see the module docstring for what a step
    does). The tracker is only read, so runs of one tracker are independent.

    Parameters
    ----------
    tracker : ConfigurationTracker
        Fitted.
    record : bool
        Keep every frame (``record``, ``smoothed``).
    likelihood : bool
        Sum the log-likelihood of the accepted innovations in ``log_likelihood``.
    acceleration_var : numpy.ndarray or None
        Process noise per position component [rad^2 / s^4] (default the tracker's
        ``acceleration_var_``).
    adaptive : bool
        Watch the motion model as the tracker's ``adaptive`` and ``fallback`` say; False:
        the learned noise as it is, never falling back (how ``fit`` scores process noises).

    Attributes
    ----------
    n_frames : int
        Frames stepped.
    n_rejected : int
        Measurements the gate rejected so far.
    log_likelihood : float
        With ``likelihood``: the sum over frames of the accepted innovations' log-likelihood.
    last_step : StepReport or None
        The gate's decisions in the last step.

    Raises
    ------
    sklearn.exceptions.NotFittedError
        An unfitted tracker.
    ValueError
        A parameter of the tracker set out of its range after ``fit``.

    Examples
    --------
    >>> E = np.zeros((40, 1, 3))
    >>> E[:, 0, 0] = np.linspace(0.0, 0.4, 40)
    >>> tracker = ConfigurationTracker(model="euler").fit(E + 0.01 * np.cos(np.arange(40))[:, None, None], E, [E])
    >>> a, b = tracker.start(), tracker.start()
    >>> e_a = [a.step(e) for e in E[:20]]  # one sequence ...
    >>> e_b = b.step(E[0])                  # ... and another, at once
    >>> a.n_frames, b.n_frames, bool(a.last_step.missing.any())
    (20, 1, False)
    """

    def __init__(self, tracker: ConfigurationTracker, *, record: bool = False, likelihood: bool = False,
                 acceleration_var=None, adaptive: bool = True):
        check_is_fitted(tracker, "R_")
        tracker._validate_params()  # parameters set after fit are checked here
        fps, gate, self._reset_after, self._max_coast = (float(tracker.fps), float(tracker.gate),
                                                         int(tracker.reset_after), int(tracker.max_coast))
        n_seg = self.n_segments = tracker.n_segments_
        self._state = _STATES[tracker.model](n_seg)
        self._R, self._rate_var = tracker.R_, tracker.rate_sd_ ** 2
        acc = tracker.acceleration_var_ if acceleration_var is None else np.asarray(acceleration_var, float)
        self._ukf = _make_ukf(self._state, fps, acc)
        self._consistency = _Consistency(n_seg, self._state.per_segment, acc, 1.0 / fps,
                                         adaptive and bool(tracker.adaptive),
                                         float(tracker.fallback) if adaptive else 1.0, int(tracker.window))
        self._warned = False
        self._R_full = np.zeros((3 * n_seg,) * 2)
        for k in range(n_seg):
            self._R_full[3 * k:3 * k + 3, 3 * k:3 * k + 3] = self._R[k]
        self._limit = np.inf if gate >= 1.0 else float(chi2.ppf(gate, 3))
        self._likelihood = likelihood
        self._started = False
        self._seen = np.zeros(n_seg, bool)
        self._since = np.zeros(n_seg, int)      # frames since an accepted measurement
        self._streak = np.zeros(n_seg, int)     # rejections in a row
        self._gap = np.zeros(n_seg, int)        # frames in a row not visible
        self._gaps = adaptive and bool(tracker.adaptive)  # the hidden-segment handling (see _advance)
        self._history = [] if record else None
        self.n_frames = self.n_rejected = 0
        self.log_likelihood = 0.0
        self.last_step = None

    def step(self, e_measured, candidates=None) -> np.ndarray:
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

        Returns
        -------
        numpy.ndarray, shape (n_seg, 3)
            The filtered angles [rad]; NaN for a segment never seen or not measured for
            more than ``max_coast`` frames.

        Raises
        ------
        ValueError
            A measurement or candidates of the wrong shape.
        """
        e = as_float_array(e_measured, "e_measured", finite=False)
        if e.shape != (self.n_segments, 3):
            raise ValueError(f"e_measured must have shape ({self.n_segments}, 3) (ZYX Euler angles "
                             f"in rad, NaN rows: not visible), got {e.shape}")
        visible = np.all(np.isfinite(e), axis=1)
        if self._started:
            report = self._advance(e, visible, candidates)
        else:
            self._begin(e, visible)
            report = StepReport(np.zeros(self.n_segments, bool), ~visible, np.full(self.n_segments, np.nan),
                                np.full(self.n_segments, -1))
        out = self._state.angles(self._ukf.x) if self._started else np.full((self.n_segments, 3), np.nan)
        out[~self._seen | (self._since > self._max_coast)] = np.nan
        fallback = self._consistency.failing & visible
        out[fallback] = e[fallback]
        if fallback.any() and not self._warned:
            self._warned = True
            warnings.warn(self._consistency.message(fallback, self.n_frames), MotionModelWarning, stacklevel=3)
        report = dataclasses.replace(report, fallback=fallback, process_scale=self._consistency.scale.copy())
        self.n_frames += 1
        self.n_rejected += int(report.rejected.sum())
        self.log_likelihood += report.log_likelihood
        self.last_step = report
        if self._history is not None:
            self._history.append((out.copy(), report, self._ukf.x.copy(), self._ukf.P.copy()))
        return out

    def _begin(self, e: np.ndarray, visible: np.ndarray):
        """Start the filter at the first frame with a visible segment."""
        if visible.any():
            self._ukf.x, self._ukf.P = self._initial_state(e, visible)
            self._started = True
            self._seen |= visible
            self._since[visible] = 0

    def _advance(self, e: np.ndarray, visible: np.ndarray, candidates) -> StepReport:
        """Predict, then update with the segments that pass the gate (restarting the stuck ones)."""
        ukf, n_seg = self._ukf, self.n_segments
        d2, rejected, chosen, ll = np.full(n_seg, np.nan), np.zeros(n_seg, bool), np.full(n_seg, -1), 0.0
        if self._gaps:  # the transition is linear: the prior exactly, then its sigma points once
            gone = np.flatnonzero(~visible & (self._gap == 0) & self._seen)
            if len(gone):
                self._rest_prior(gone)
            ukf.x = ukf.F @ ukf.x
            ukf.P = ukf.F @ ukf.P @ ukf.F.T + ukf.Q
            ukf.sigmas_f = ukf.points_fn.sigma_points_fast(ukf.x, ukf.P)
        else:
            ukf.predict()
        self._since += 1
        gap, self._gap = self._gap, np.where(visible, 0, self._gap + 1)
        if visible.any():
            if candidates is not None:
                e, chosen = self._select(e, _check_candidates(candidates, n_seg), visible)
            x0, P0 = ukf.x.copy(), ukf.P.copy()
            if self._gaps:  # the innovations once; the update then uses the accepted part of them
                inn = self._innovation(e, visible)
                d2, u = self._mahalanobis2(visible, inn[3], inn[1])
            else:
                self._update(e, visible)
                d2, u = self._mahalanobis2(visible, ukf.y, ukf.S)
            bad = visible & (d2 > self._limit)
            if self._consistency.watch(u, visible, ~bad):
                ukf.Q = self._consistency.process_noise()  # for the next predict
            stuck = bad & ((self._streak + 1 >= self._reset_after) | (self._gaps & (gap >= _REACQUIRE_GAP)))
            self._streak = np.where(bad & ~stuck, self._streak + 1, 0)
            rejected = bad & ~stuck
            use = visible & ~rejected
            if self._gaps:
                if stuck.any():  # the filter has lost these segments (or they are back from out of sight)
                    self._reinitialise(e, visible, stuck)
                    inn = self._innovation(e, visible)
                if use.any():
                    self._apply(inn, visible, use)
            elif bad.any():
                ukf.x, ukf.P = x0, P0
                if stuck.any():  # the filter has lost these segments: start them anew
                    self._reinitialise(e, visible, stuck)
                if use.any():
                    self._update(e, use)
            if use.any() and self._likelihood:
                ll = float(ukf.log_likelihood)
            self._since[use] = 0
            self._seen |= use
        return StepReport(rejected, ~visible, d2, chosen, ll)

    def _rest_prior(self, segments: np.ndarray):
        """Combine the rates of segments going out of sight with the prior of the rates (zero
        mean, the learned spread ``rate_sd_``): a rate the filter is unsure of shrinks."""
        ukf, per, n = self._ukf, self._state.per_segment, self._state.dim_pos
        r = n + (segments[:, None] * per + np.arange(per)[None]).ravel()
        S = ukf.P[np.ix_(r, r)] + np.diag(self._rate_var[r - n])
        K = np.linalg.solve(S, ukf.P[r, :]).T
        ukf.x = ukf.x - K @ ukf.x[r]
        P = ukf.P - K @ ukf.P[r, :]
        ukf.P = 0.5 * (P + P.T)

    def _initial_state(self, e: np.ndarray, seen: np.ndarray) -> tuple:
        n = self._state.dim_pos
        x = np.zeros(2 * n)
        x[:n], var = self._state.initial(e, seen, self._R)
        P = np.zeros((2 * n, 2 * n))
        P[:n, :n] = np.diag(var)
        P[n:, n:] = np.diag(self._rate_var)
        return x, P

    def _reinitialise(self, e: np.ndarray, visible: np.ndarray, stuck: np.ndarray):
        """Start the stuck segments anew from their measurement: position from it, rate 0, the
        initial covariance, no correlation with the rest."""
        n = self._state.dim_pos
        x_init, P_init = self._initial_state(e, visible)
        x, P = self._ukf.x.copy(), self._ukf.P.copy()
        pos = np.flatnonzero(np.repeat(stuck, self._state.per_segment))
        comps = np.concatenate([pos, pos + n])
        x_init[:n] = self._state.restart(e, stuck, x, x_init[:n])
        x[comps] = x_init[comps]
        x[pos + n] = 0.0
        P[comps, :] = 0.0
        P[:, comps] = 0.0
        P[np.ix_(comps, comps)] = P_init[np.ix_(comps, comps)]
        self._ukf.x, self._ukf.P = x, P
        self._ukf.sigmas_f = self._ukf.points_fn.sigma_points(x, P)  # what update reads

    def _update(self, e: np.ndarray, use: np.ndarray):
        idx = np.flatnonzero(np.repeat(use, 3))
        self._ukf.update(e.ravel()[idx], R=self._R_full[np.ix_(idx, idx)], UT=_angle_unscented_transform,
                         hx=self._state.measure_sigmas(self._ukf.sigmas_f, idx))
        self._ukf.P = 0.5 * (self._ukf.P + self._ukf.P.T)

    def _innovation(self, e: np.ndarray, visible: np.ndarray) -> tuple:
        """The unscented transform of the predicted sigma points for the visible segments'
        angles: ``(zp, S, Pxz, y)`` (predicted measurement, its covariance with the noise, the
        cross covariance with the state, the wrapped innovation). The same of a subset of
        segments is the sub-blocks."""
        ukf = self._ukf
        idx = np.flatnonzero(np.repeat(visible, 3))
        sig = ukf.sigmas_f
        Zs = self._state.measure_all(sig, idx)
        zp, S = _angle_unscented_transform(Zs, ukf.Wm, ukf.Wc, self._R_full[np.ix_(idx, idx)])
        Pxz = ((sig - ukf.x[None]).T * ukf.Wc) @ wrap_angle(Zs - zp, residual=True)
        return zp, S, Pxz, wrap_angle(e.ravel()[idx] - zp, residual=True)

    def _apply(self, innovation: tuple, visible: np.ndarray, use: np.ndarray):
        """The unscented update with the accepted segments ``use`` of an ``_innovation`` of ``visible``.

        The gain is held at zero where a hidden segment breaks the chain: a segment out of
        sight is not updated by the others' measurements (a consider state, Schmidt's filter),
        and the measurements of segments above it do not update the segments below it (they
        see them only through the hidden segment's unknown bend). The covariance is the
        general form ``P - K Pxz^T - Pxz K^T + K S K^T``, right for any gain.
        """
        ukf = self._ukf
        sub = np.repeat(use[visible], 3)
        _, S, Pxz, y = innovation
        S, Pxz, y = S[np.ix_(sub, sub)], Pxz[:, sub], y[sub]
        K = np.linalg.solve(S, Pxz.T).T
        hidden = np.flatnonzero(~visible)
        if len(hidden):
            per = self._state.per_segment
            seg_x = np.tile(np.repeat(np.arange(self.n_segments), per), 2)[None, :, None]  # segment of a state entry
            seg_z = np.repeat(np.flatnonzero(use), 3)[None, None, :]                       # ... of a measured angle
            h = hidden[:, None, None]
            K[np.any((seg_x == h) | ((seg_x < h) & (seg_z > h)), axis=0)] = 0.0
        ukf.x = ukf.x + K @ y
        P = ukf.P - K @ Pxz.T - Pxz @ K.T + K @ S @ K.T
        ukf.P = 0.5 * (P + P.T)
        ukf.y, ukf.S, ukf.K = y, S, K
        ukf._log_likelihood = ukf._likelihood = ukf._mahalanobis = None

    def _mahalanobis2(self, use: np.ndarray, y: np.ndarray, S: np.ndarray) -> tuple:
        """Per used segment ``y_k^T S_kk^-1 y_k`` of an innovation ``y`` of covariance ``S``
        ``(n_seg,)``, and the whitened innovation ``L_k^-1 y_k`` (``S_kk = L_k L_k^T``)
        ``(n_seg, 3)``; NaN where unused."""
        m = len(y) // 3
        blocks = S.reshape(m, 3, m, 3)[np.arange(m), :, np.arange(m), :]  # (m, 3, 3) diagonal blocks
        yk = y.reshape(m, 3)
        d2, u = np.full(self.n_segments, np.nan), np.full((self.n_segments, 3), np.nan)
        d2[use] = np.einsum("ij,ij->i", yk, np.linalg.solve(blocks, yk[..., None])[..., 0])
        u[use] = np.linalg.solve(np.linalg.cholesky(blocks), yk[..., None])[..., 0]
        return d2, u

    def _select(self, e: np.ndarray, candidates: np.ndarray, visible: np.ndarray) -> tuple:
        """Per visible segment: ``e[k]`` if it passes the gate, else of ``e[k]`` and
        ``candidates[k]`` the one nearest (Mahalanobis, predicted measurement covariance) to
        the predicted measurement."""
        sig = self._ukf.sigmas_f
        Z = self._state.measure_sigmas(sig, np.arange(3 * self.n_segments))
        Zs = np.array([Z(s) for s in sig])
        zp, S = _angle_unscented_transform(Zs, self._ukf.Wm, self._ukf.Wc, self._R_full)
        e = e.copy()
        chosen = np.full(self.n_segments, -1)
        for k in np.flatnonzero(visible):
            sl = slice(3 * k, 3 * k + 3)
            options = np.concatenate([e[k][None], candidates[k]])
            options = options[np.all(np.isfinite(options), axis=1)]
            y = wrap_angle(options - zp[sl][None], residual=True)
            d2 = np.einsum("ij,ij->i", y, np.linalg.solve(S[sl, sl], y.T).T)
            j = 0 if d2[0] <= self._limit else int(np.argmin(d2))
            chosen[k] = j
            e[k] = options[j]
        return e, chosen

    def record(self) -> TrackingRecord:
        """The frames stepped so far (a run started with ``record=True``).

        Returns
        -------
        TrackingRecord
            Estimates, the gate's decisions, states and covariances per frame.

        Raises
        ------
        ValueError
            The run keeps no record.
        """
        if self._history is None:
            raise ValueError("this run keeps no record: start it with ConfigurationTracker.start(record=True)")
        rows = self._history
        estimates = np.array([r[0] for r in rows]).reshape(len(rows), self.n_segments, 3)
        fields = [np.array([getattr(r[1], f) for r in rows]).reshape(len(rows), self.n_segments)
                  for f in ("rejected", "missing", "mahalanobis2", "chosen", "fallback", "process_scale")]
        states = np.array([r[2] for r in rows]).reshape(len(rows), -1)
        covs = np.array([r[3] for r in rows]).reshape(len(rows), states.shape[1], states.shape[1])
        return TrackingRecord(estimates, *fields[:4], states, covs, *fields[4:])

    def smoothed(self) -> np.ndarray:
        """The recorded frames smoothed by the Rauch-Tung-Striebel backward pass.

        Returns
        -------
        numpy.ndarray, shape (n_frames, n_seg, 3)
            Smoothed angles [rad]; NaN where the filter gave NaN.

        Raises
        ------
        ValueError
            The run keeps no record.
        """
        rec = self.record()
        out = np.full_like(rec.estimates, np.nan)
        started = np.flatnonzero(np.any(np.isfinite(rec.estimates[:, :, 0]), axis=1))
        if not len(started):
            return out
        start = int(started[0])
        xs, Ps = rec.states[start:], rec.covariances[start:]
        if len(xs) > 1:
            xs, _, _ = self._ukf.rts_smoother(xs, Ps)
        for i, x in enumerate(xs):
            out[start + i] = self._state.angles(x)
        out[~np.isfinite(rec.estimates)] = np.nan
        return out


def _make_ukf(state, fps: float, acceleration_var: np.ndarray) -> _AngleUKF:
    """The UKF of a state model: constant velocity at ``fps``, white-acceleration process noise."""
    n_pos = state.dim_pos
    n = 2 * n_pos
    points = _SigmaPoints(n, alpha=1.0, beta=2.0, kappa=0.0, sqrt_method=_robust_sqrt)
    all_idx = np.arange(3 * state.n_segments)
    ukf = _AngleUKF(dim_x=n, dim_z=3 * state.n_segments, dt=1.0 / fps, hx=lambda x: state.measure(x, all_idx),
                    fx=_constant_velocity, points=points, sqrt_fn=_robust_sqrt,
                    residual_z=lambda a, b: wrap_angle(np.subtract(a, b), residual=True))
    ukf.F = np.kron(np.array([[1.0, 1.0 / fps], [0.0, 1.0]]), np.eye(n_pos))
    ukf.Q = np.kron(Q_discrete_white_noise(2, dt=1.0 / fps, var=1.0), np.diag(acceleration_var))
    return ukf


# ====================================================================== candidates

class NeighbourCandidates(BaseEstimator):
    """Alternative per-frame estimates: the angles of the nearest training samples.

    Per segment, the descriptors are compressed by PCA (``sklearn.decomposition.PCA``) and
    the ``n_neighbors`` nearest training samples (``sklearn.neighbors.NearestNeighbors``)
    give their true angles as candidates; where the per-frame estimator jumps to a wrong
    solution, the right one is often among them, and ``TrackerRun.step`` keeps the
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

    _parameter_constraints = {
        "n_neighbors": [Interval(Integral, 1, 1000, closed="both")],
        "n_components": "no_validation",  # checked by PCA
    }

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
            ``n_neighbors`` outside ``[1, 1000]``, bad shapes, or a segment with fewer
            visible samples than ``n_neighbors``.
        """
        self._validate_params()
        k = self.n_neighbors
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

    def _persistence_probe(self) -> dict:
        """Candidates of descriptors at every segment's PCA mean and one sd along its first axis."""
        check_is_fitted(self, "models_")
        H = np.stack([np.stack([pca.mean_ + a * np.sqrt(pca.explained_variance_[0]) * pca.components_[0]
                                for pca, _, _ in self.models_]) for a in (0.0, 1.0, -1.0)])
        return {"method": "candidates", "args": (H,), "kwargs": {}, "expected": self.candidates(H)}
