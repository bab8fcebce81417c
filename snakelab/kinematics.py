"""Kinematics of a multi-segment multi-backbone continuum robot (paper Sec. II).

Configuration of segment k: ``psi_k = [theta_L, delta]`` (eq. 1), ``theta_L`` the
angle of the backbone tangent at the end disk, ``delta`` the bending plane. With
``theta0 = pi/2`` a straight segment has ``theta_L = pi/2``; the *bending angle* is
``phi = theta0 - theta_L`` and is accepted in ``[0, pi]`` (so ``theta_L`` in
``[-pi/2, pi/2]``).

Conventions (radians everywhere, arrays batched on leading axes):

* End-disk rotation, eq. (2): ``R = Rz(-delta) Ry(theta0 - theta_L) Rz(-delta)^T``.
  Its third column (the end tangent) is ``[cos(delta) sin(phi), -sin(delta) sin(phi),
  cos(phi)]``: the segment bends towards the direction ``[cos(delta), -sin(delta), 0]``.
* Backbone, at arc-length fraction ``s`` in ``[0, 1]``: frame ``R(s) = Rz(-delta)
  Ry(s phi) Rz(-delta)^T`` and position ``p(s) = (L / phi) [cos(delta) (1 - cos(s phi)),
  -sin(delta) (1 - cos(s phi)), sin(s phi)]``. The companion paper's position formula
  (its eq. 5, written with ``Theta = theta_L - pi/2 = -phi``) has the opposite sign in
  z: with ``Theta < 0`` it puts the tip *below* the base while the rotation bends the
  tangent upwards. We keep the rotation (the paper's eq. 2) and derive the position
  from it, so that ``dp/ds = L * R(s)[:, 2]`` holds exactly (tested). The slip is in
  that z entry alone: the companion's x, y entries equal ours, its orientation
  (companion eq. 6; the extracted (2,1) entry lost its minus sign) is our eq. (2)
  rotation, and its Jacobian (companion eqs. 8, 9) is the derivative of *our* z,
  ``L (Theta s_thetaL + c_thetaL) / Theta^2``.
* Secondary backbones ``i = 1, 2, 3`` pass through the base disk at angle
  ``(i - 1) beta`` from ``x_b`` at pitch radius ``r``; their lengths are
  ``L_i = L + Delta_i Theta`` with ``Delta_i = r cos(sigma_i)``, ``sigma_i = delta +
  (i - 1) beta`` and ``Theta = theta_L - pi/2`` (companion eq. 2): the backbone on the
  inside of the bend shortens.
* Chain, eq. (5): ``R^0_k = R^0_1 R^1_2 ... R^{k-1}_k`` (each segment's base is the
  previous end disk).
* ZYX Euler angles, eqs. (6)-(9): ``R = Rz(alpha) Ry(beta) Rx(gamma)``. The default
  ``euler_zyx(R)`` is the robust atan2 form, identical to
  ``scipy.spatial.transform.Rotation.as_euler("ZYX")``; ``method="paper"`` is the
  paper's arcsin form, which folds ``alpha`` and ``gamma`` into ``[-90, 90]`` deg.
* Bend vector of a segment: ``b = phi (cos delta, sin delta)``, smooth where ``(theta_L,
  delta)`` is not (``delta`` is undefined when straight); ``bend_vectors``,
  ``configurations_from_bend``, ``euler_from_bend`` and ``bend_from_euler`` convert
  between configurations, bend vectors and the end disks' Euler angles;
  ``configurations_from_euler`` reads configurations off the angles by eqs. (3)-(5)
  (NaN-aware); ``wrap_angle`` wraps an angle to ``(-pi, pi]``.
"""

from __future__ import annotations

import numpy as np

from ._checks import as_float_array, check_last_axes, check_range

__all__ = [
    "BETA", "THETA0", "backbone", "backbone_lengths", "bend_from_euler", "bend_vectors", "chain",
    "check_configs", "configurations_from_bend", "configurations_from_euler", "euler_from_bend",
    "euler_zyx", "jacobian_q_psi", "jacobian_x_psi", "rot_x", "rot_y", "rot_z", "rotation_angle",
    "rotation_from_euler_zyx", "segment_configuration", "segment_rotation", "tip_position",
    "wrap_angle",
]

THETA0 = np.pi / 2
"""Tangent angle of a straight segment (the paper's ``theta_0``)."""

BETA = 2 * np.pi / 3
"""Separation angle of the three secondary backbones."""

_SMALL = 1e-4  # below this bending angle the arc formulas switch to their Taylor series
_TWO_PI = 2 * np.pi
_REVERSED = 1e-6  # sin(phi) below this with R33 < 0: read delta from the symmetric part


# ---------------------------------------------------------------- elementary rotations

def rot_x(a) -> np.ndarray:
    """Rotation by ``a`` about x, batched.

    Parameters
    ----------
    a : float or array_like, shape (...)
        Angles [rad].

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
        ``[[1, 0, 0], [0, cos a, -sin a], [0, sin a, cos a]]``.

    Examples
    --------
    >>> rot_x(np.pi / 2).round(12) @ [0.0, 1.0, 0.0]
    array([0., 0., 1.])
    """
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rot_y(a) -> np.ndarray:
    """Rotation by ``a`` about y, batched.

    Parameters
    ----------
    a : float or array_like, shape (...)
        Angles [rad].

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
        ``[[cos a, 0, sin a], [0, 1, 0], [-sin a, 0, cos a]]``.

    Examples
    --------
    >>> rot_y(np.pi / 2).round(12) @ [0.0, 0.0, 1.0]
    array([1., 0., 0.])
    """
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def rot_z(a) -> np.ndarray:
    """Rotation by ``a`` about z, batched.

    Parameters
    ----------
    a : float or array_like, shape (...)
        Angles [rad].

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
        ``[[cos a, -sin a, 0], [sin a, cos a, 0], [0, 0, 1]]``.

    Examples
    --------
    >>> rot_z([0.0, np.pi]).shape
    (2, 3, 3)
    """
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


# ---------------------------------------------------------------- input checks

def _check_config(theta_L, delta):
    theta_L = as_float_array(theta_L, "theta_L")
    delta = as_float_array(delta, "delta")
    check_range(theta_L, THETA0 - np.pi, THETA0, "theta_L",
                unit="rad (bending angle theta0 - theta_L in [0, pi])")
    try:
        theta_L, delta = np.broadcast_arrays(theta_L, delta)
    except ValueError as exc:
        raise ValueError(f"theta_L {theta_L.shape} and delta {delta.shape} must broadcast") from exc
    return theta_L, delta


def _check_positive(x, name, meaning="a length") -> np.ndarray:
    x = as_float_array(x, name)
    if np.any(x <= 0):
        raise ValueError(f"{name} must be > 0 ({meaning}), got minimum {np.min(x):.6g}")
    return x


def _broadcast_with(theta_L, delta, other, name):
    try:
        return np.broadcast_arrays(theta_L, delta, other)
    except ValueError as exc:
        raise ValueError(f"{name} {other.shape} must broadcast with the configuration "
                         f"{theta_L.shape}") from exc


def _check_rotation(R, name="R") -> np.ndarray:
    R = check_last_axes(as_float_array(R, name), (3, 3), name, "rotation matrices")
    return R


def check_configs(configs, name: str = "configs") -> np.ndarray:
    """Validate a batch of configurations ``(..., n_seg, 2)`` of ``[theta_L, delta]`` rows.

    Parameters
    ----------
    configs : array_like, shape (..., n_seg, 2)
        ``[theta_L, delta]`` per segment [rad], proximal first.
    name : str
        The argument's name in error messages.

    Returns
    -------
    numpy.ndarray, shape (..., n_seg, 2)
        ``configs`` as float64.

    Raises
    ------
    TypeError
        If ``configs`` is not numeric.
    ValueError
        If it is not finite, has the wrong shape, no segment, or a ``theta_L`` outside
        ``[-pi/2, pi/2]`` (bending angle in ``[0, pi]``).

    Examples
    --------
    >>> check_configs([[np.pi / 2, 0.0]]).shape
    (1, 2)
    """
    configs = check_last_axes(as_float_array(configs, name), (None, 2), name,
                              "n_seg x [theta_L, delta]")
    if configs.shape[-2] < 1:
        raise ValueError(f"{name} must hold at least one segment, got shape {configs.shape}")
    check_range(configs[..., 0], THETA0 - np.pi, THETA0, f"{name}[..., 0] (theta_L)",
                unit="rad (bending angle theta0 - theta_L in [0, pi])")
    return configs


# ---------------------------------------------------------------- one segment, eqs. (2)-(4)

def segment_rotation(theta_L, delta) -> np.ndarray:
    """End-disk rotation ``R^{k-1}_k`` of one segment, eq. (2).

    ``R = Rz(-delta) Ry(theta0 - theta_L) Rz(-delta)^T`` with ``theta0 = pi/2``.

    Parameters
    ----------
    theta_L : float or array_like
        End tangent angle [rad] in ``[-pi/2, pi/2]`` (``pi/2``: straight).
    delta : float or array_like
        Bending-plane angle [rad]; broadcasts against ``theta_L``.

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
        The rotations.

    Raises
    ------
    ValueError
        If ``theta_L`` is out of range or the two do not broadcast.

    Examples
    --------
    >>> np.allclose(segment_rotation(np.pi / 2, 0.3), np.eye(3))
    True
    """
    theta_L, delta = _check_config(theta_L, delta)
    Rz = rot_z(-delta)
    return Rz @ rot_y(THETA0 - theta_L) @ np.swapaxes(Rz, -1, -2)


def segment_configuration(R) -> tuple[np.ndarray, np.ndarray]:
    """Configuration ``(theta_L, delta)`` of an end-disk rotation, eqs. (3), (4).

    ``theta_L = theta0 - atan2(sqrt(R13^2 + R23^2), R33)``,
    ``delta = -atan2(R23, R13)`` (in ``(-pi, pi]``). For a straight segment the bending
    plane is undefined and ``delta = 0`` is returned. Eq. (4) loses precision as the
    segment approaches full reversal (``theta_L -> -pi/2``, where only ``delta`` modulo
    ``pi`` is defined); within ``1e-6`` of ``sin(phi) = 0`` there ``delta`` is read from
    the symmetric part of ``R`` (see the code), so ``segment_rotation`` rebuilds ``R``.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        End-disk rotations of the form of eq. (2).

    Returns
    -------
    theta_L, delta : numpy.ndarray, shape (...)
        The configuration [rad].

    Raises
    ------
    ValueError
        If ``R`` is not ``(..., 3, 3)`` or not finite.

    Examples
    --------
    >>> t, d = segment_configuration(segment_rotation(0.5, -1.0))
    >>> bool(np.isclose(t, 0.5) and np.isclose(d, -1.0))
    True
    """
    R = _check_rotation(R)
    r13, r23, r33 = R[..., 0, 2], R[..., 1, 2], R[..., 2, 2]
    sin_phi = np.hypot(r13, r23)
    theta_L = THETA0 - np.arctan2(sin_phi, r33)
    delta = np.where(sin_phi > 1e-12, -np.arctan2(r23, r13), 0.0)
    # Fully reversed (phi -> pi): the third column tends to -z and loses delta, but the
    # bend about the axis [sin(delta), cos(delta), 0] still fixes 2 delta through
    # R12 + R21 = sin(2 delta) (1 - cos phi), R22 - R11 = cos(2 delta) (1 - cos phi).
    reversed_ = (sin_phi < _REVERSED) & (r33 < 0)
    if np.any(reversed_):
        delta_sym = 0.5 * np.arctan2(R[..., 0, 1] + R[..., 1, 0], R[..., 1, 1] - R[..., 0, 0])
        branch = np.round((delta - delta_sym) / np.pi)  # nearest to eq. (4) when it is usable
        delta = np.where(reversed_, delta_sym + branch * np.pi, delta)
    # -atan2 maps (-pi, pi] to [-pi, pi); keep the half-open (-pi, pi] range of atan2.
    delta = np.where(delta <= -np.pi, delta + 2 * np.pi, delta)
    delta = np.where(delta > np.pi, delta - 2 * np.pi, delta)
    return theta_L, delta


# ---------------------------------------------------------------- the chain, eq. (5)

def chain(configs) -> np.ndarray:
    """Base-frame rotations ``R^0_k`` of every segment's end disk, eq. (5).

    Parameters
    ----------
    configs : array_like, shape (..., n_seg, 2)
        Rows ``[theta_L, delta]`` [rad], proximal first.

    Returns
    -------
    numpy.ndarray, shape (..., n_seg, 3, 3)
        ``R^0_k = R^0_1 R^1_2 ... R^{k-1}_k``.

    Raises
    ------
    ValueError
        If ``configs`` is malformed (see ``check_configs``).

    Examples
    --------
    >>> chain([[np.pi / 2, 0.0], [0.2, 1.0]]).shape
    (2, 3, 3)
    """
    configs = check_configs(configs)
    local = segment_rotation(configs[..., 0], configs[..., 1])
    out = np.empty_like(local)
    acc = local[..., 0, :, :]
    out[..., 0, :, :] = acc
    for k in range(1, configs.shape[-2]):  # loop over segments only, never over frames
        acc = acc @ local[..., k, :, :]
        out[..., k, :, :] = acc
    return out


# ---------------------------------------------------------------- Euler angles, eqs. (6)-(9)

def euler_zyx(R, method: str = "atan2") -> np.ndarray:
    """ZYX Euler angles ``[alpha, beta, gamma]`` with ``R = Rz(alpha) Ry(beta) Rx(gamma)``.

    ``method="atan2"`` (default): ``alpha = atan2(R21, R11)``, ``beta = atan2(-R31,
    eta)``, ``gamma = atan2(R32, R33)``, ``eta = sqrt(R11^2 + R21^2)`` (eq. 9); it
    covers ``alpha, gamma`` in ``(-pi, pi]``, ``beta`` in ``[-pi/2, pi/2]`` and agrees
    with scipy's ``as_euler("ZYX")``. At gimbal lock (``eta ~ 0``, ``beta = +-pi/2``)
    only ``alpha - gamma`` (or ``alpha + gamma``) is defined; like scipy we return
    ``gamma = 0`` and put the whole rotation in ``alpha``, never NaN.

    ``method="paper"``: the arcsin form of eqs. (6)-(8), ``alpha = arcsin(R21/eta)``,
    ``beta = arcsin(-R31)``, ``gamma = arcsin(R32/eta)``. It equals the atan2 form while
    ``|alpha|, |gamma| <= pi/2`` and otherwise *folds* them (``alpha -> pi - alpha``),
    so the returned angles no longer rebuild ``R``.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Rotation matrices.
    method : {"atan2", "paper"}
        The formulas (see above).

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        ``[alpha, beta, gamma]`` [rad].

    Raises
    ------
    ValueError
        If ``R`` is malformed or ``method`` unknown.

    Examples
    --------
    >>> euler_zyx(rotation_from_euler_zyx([0.1, -0.2, 0.3])).round(12)
    array([ 0.1, -0.2,  0.3])
    """
    R = _check_rotation(R)
    r11, r21, r31 = R[..., 0, 0], R[..., 1, 0], R[..., 2, 0]
    r32, r33 = R[..., 2, 1], R[..., 2, 2]
    eta = np.hypot(r11, r21)
    locked = eta < 1e-9
    if method == "atan2":
        alpha = np.arctan2(r21, r11)
        beta = np.arctan2(-r31, eta)
        gamma = np.arctan2(r32, r33)
        # gimbal lock: R = Rz(alpha) Ry(+-pi/2) with gamma = 0 -> alpha = atan2(-R12, R22)
        alpha = np.where(locked, np.arctan2(-R[..., 0, 1], R[..., 1, 1]), alpha)
        gamma = np.where(locked, 0.0, gamma)
    elif method == "paper":
        safe = np.where(locked, 1.0, eta)
        beta = np.arcsin(np.clip(-r31, -1.0, 1.0))
        alpha = np.arcsin(np.clip(r21 / safe, -1.0, 1.0))
        gamma = np.arcsin(np.clip(r32 / safe, -1.0, 1.0))
        alpha = np.where(locked, np.arcsin(np.clip(-R[..., 0, 1], -1.0, 1.0)), alpha)
        gamma = np.where(locked, 0.0, gamma)
    else:
        raise ValueError(f"method must be 'atan2' or 'paper', got {method!r}")
    return np.stack([alpha, beta, gamma], axis=-1)


def rotation_from_euler_zyx(e) -> np.ndarray:
    """Rotation ``Rz(alpha) Ry(beta) Rx(gamma)`` from ZYX Euler angles.

    Parameters
    ----------
    e : array_like, shape (..., 3)
        ``[alpha, beta, gamma]`` [rad].

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
        The rotations.

    Raises
    ------
    ValueError
        If ``e`` does not end in an axis of 3 or is not finite.

    Examples
    --------
    >>> np.allclose(rotation_from_euler_zyx([0.0, 0.0, 0.0]), np.eye(3))
    True
    """
    e = check_last_axes(as_float_array(e, "e"), (3,), "e", "[alpha, beta, gamma]")
    return rot_z(e[..., 0]) @ rot_y(e[..., 1]) @ rot_x(e[..., 2])


def rotation_angle(R_a, R_b) -> np.ndarray:
    """Geodesic angle between rotations, ``arccos((tr(R_a^T R_b) - 1) / 2)``.

    Computed as ``atan2(|skew|, cos)`` so that small angles keep their precision
    (``arccos`` loses digits near 1).

    Parameters
    ----------
    R_a, R_b : array_like, shape (..., 3, 3)
        Rotations (broadcast against each other).

    Returns
    -------
    numpy.ndarray, shape (...)
        Angles in ``[0, pi]`` [rad].

    Raises
    ------
    ValueError
        If either is not ``(..., 3, 3)`` or not finite.

    Examples
    --------
    >>> round(float(rotation_angle(np.eye(3), rot_z(0.25))), 12)
    0.25
    """
    R_a = _check_rotation(R_a, "R_a")
    R_b = _check_rotation(R_b, "R_b")
    trace = np.einsum("...ij,...ij->...", R_a, R_b)
    rel = np.swapaxes(R_a, -1, -2) @ R_b
    skew = np.stack([rel[..., 2, 1] - rel[..., 1, 2], rel[..., 0, 2] - rel[..., 2, 0],
                     rel[..., 1, 0] - rel[..., 0, 1]], axis=-1)
    return np.arctan2(0.5 * np.linalg.norm(skew, axis=-1), 0.5 * (trace - 1.0))


# ---------------------------------------------------------------- backbone arc

def _arc_terms(phi):
    """``(1 - cos phi)/phi`` and ``sin(phi)/phi``, smooth through ``phi = 0``."""
    small = np.abs(phi) < _SMALL
    safe = np.where(small, 1.0, phi)
    # 1 - cos(phi) = 2 sin^2(phi/2): no cancellation just above the Taylor switch
    f = np.where(small, phi / 2 - phi**3 / 24, 2 * np.sin(phi / 2) ** 2 / safe)
    g = np.where(small, 1 - phi**2 / 6, np.sin(phi) / safe)
    return f, g


def _arc_term_derivatives(phi):
    """Derivatives of ``(1 - cos phi)/phi`` and ``sin(phi)/phi`` in ``phi``."""
    small = np.abs(phi) < _SMALL
    safe = np.where(small, 1.0, phi)
    df = np.where(small, 0.5 - phi**2 / 8,
                  (phi * np.sin(phi) - 2 * np.sin(phi / 2) ** 2) / safe**2)
    dg = np.where(small, -phi / 3 + phi**3 / 30, (phi * np.cos(phi) - np.sin(phi)) / safe**2)
    return df, dg


def backbone(theta_L, delta, s, length=1.0) -> tuple[np.ndarray, np.ndarray]:
    """Positions and frames along one segment's primary backbone, in its base frame.

    ``p(s) = s L [cos(delta) f, -sin(delta) f, g]`` with ``f = (1 - cos(s phi))/(s phi)``
    and ``g = sin(s phi)/(s phi)`` (smooth at ``phi = 0``);
    ``frames[..., -1, :, :] == segment_rotation(theta_L, delta)`` when ``s[-1] = 1``.

    Parameters
    ----------
    theta_L, delta : float or array_like, shape B
        The configuration [rad] (broadcast together).
    s : array_like, shape (n_s,)
        Arc-length fractions in ``[0, 1]``.
    length : float or array_like
        Backbone length ``L`` (any unit, > 0, broadcast with ``B``).

    Returns
    -------
    positions : numpy.ndarray, shape B + (n_s, 3)
        Backbone points, in the unit of ``length``.
    frames : numpy.ndarray, shape B + (n_s, 3, 3)
        Backbone frames (third column: the tangent).

    Raises
    ------
    ValueError
        If an argument is out of range or the shapes do not broadcast.

    Examples
    --------
    >>> pos, frames = backbone(np.pi / 2, 0.0, [0.0, 0.5, 1.0], length=2.0)
    >>> pos[:, 2]
    array([0., 1., 2.])
    """
    theta_L, delta = _check_config(theta_L, delta)
    s = as_float_array(s, "s")
    if s.ndim != 1:
        raise ValueError(f"s must be a 1-D array of arc-length fractions, got shape {s.shape}")
    check_range(s, 0.0, 1.0, "s", unit="(arc-length fraction)")
    length = _check_positive(length, "length", "the backbone length L")
    theta_L, delta, length = _broadcast_with(theta_L, delta, length, "length")
    phi = (THETA0 - theta_L)[..., None] * s  # B + (n_s,)
    f, g = _arc_terms(phi)
    c, sn = np.cos(delta)[..., None], np.sin(delta)[..., None]
    scale = length[..., None] * s
    positions = np.stack([scale * c * f, -scale * sn * f, scale * g], axis=-1)
    Rz = rot_z(-delta)[..., None, :, :]
    frames = Rz @ rot_y(phi) @ np.swapaxes(Rz, -1, -2)
    return positions, frames


def tip_position(theta_L, delta, length=1.0) -> np.ndarray:
    """End-disk position ``p(1)`` of one segment in its base frame.

    Parameters
    ----------
    theta_L, delta : float or array_like
        The configuration [rad].
    length : float or array_like
        Backbone length (> 0).

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        The tip, in the unit of ``length``.

    Raises
    ------
    ValueError
        As ``backbone``.

    Examples
    --------
    >>> tip_position(np.pi / 2, 0.0, 0.03).round(12) + 0.0
    array([0.  , 0.  , 0.03])
    """
    pos, _ = backbone(theta_L, delta, np.array([1.0]), length)
    return pos[..., 0, :]


# ---------------------------------------------------------------- joint space and Jacobians

def backbone_lengths(theta_L, delta, length=1.0, pitch_radius=1.0, beta=BETA) -> np.ndarray:
    """Secondary-backbone lengths ``L_i = L + r cos(delta + (i-1) beta) Theta``.

    ``Theta = theta_L - pi/2`` (companion paper eq. 2); the joint values are
    ``q_i = L_i - L``.

    Parameters
    ----------
    theta_L, delta : float or array_like
        The configuration [rad].
    length : float or array_like
        Primary-backbone length ``L`` (> 0).
    pitch_radius : float or array_like
        Pitch-circle radius ``r`` (> 0), same unit.
    beta : float
        Angle between the secondary backbones [rad].

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        ``L_1, L_2, L_3``.

    Raises
    ------
    ValueError
        If an argument is out of range.

    Examples
    --------
    >>> backbone_lengths(np.pi / 2, 0.0, 1.0, 0.1)
    array([1., 1., 1.])
    """
    theta_L, delta = _check_config(theta_L, delta)
    length = _check_positive(length, "length", "the backbone length L")
    pitch_radius = _check_positive(pitch_radius, "pitch_radius", "the pitch-circle radius r")
    beta = as_float_array(beta, "beta")
    sigma = delta[..., None] + np.arange(3) * beta
    Theta = (theta_L - THETA0)[..., None]
    return length[..., None] + pitch_radius[..., None] * np.cos(sigma) * Theta


def jacobian_q_psi(theta_L, delta, pitch_radius=1.0, beta=BETA) -> np.ndarray:
    """``J_q_psi = dq/dpsi`` (companion eq. 4): rows ``[r c_sigma_i, -r Theta s_sigma_i]``.

    Defined everywhere, the straight case included.

    Parameters
    ----------
    theta_L, delta : float or array_like
        The configuration [rad].
    pitch_radius : float or array_like
        Pitch-circle radius ``r`` (> 0).
    beta : float
        Angle between the secondary backbones [rad].

    Returns
    -------
    numpy.ndarray, shape (..., 3, 2)
        The Jacobian.

    Raises
    ------
    ValueError
        If an argument is out of range.

    Examples
    --------
    >>> jacobian_q_psi(np.pi / 2, 0.0).shape
    (3, 2)
    """
    theta_L, delta = _check_config(theta_L, delta)
    r = _check_positive(pitch_radius, "pitch_radius", "the pitch-circle radius r")[..., None]
    beta = as_float_array(beta, "beta")
    sigma = delta[..., None] + np.arange(3) * beta
    Theta = (theta_L - THETA0)[..., None]
    return np.stack([r * np.cos(sigma), -r * Theta * np.sin(sigma)], -1)


def jacobian_x_psi(theta_L, delta, length=1.0) -> np.ndarray:
    """Instantaneous direct kinematics ``[v; omega] = J_x_psi psi_dot``, ``(..., 6, 2)``.

    Rows 0-2: derivative of the end position ``p(1)`` (this module's sign convention,
    see the module docstring); rows 3-5: angular velocity of the end disk in the base
    frame, ``omega_theta = [-s_delta, -c_delta, 0]`` and ``omega_delta = [c_delta
    c_thetaL, -s_delta c_thetaL, s_thetaL - 1]`` (companion eqs. 6-8). At the straight
    configuration this is the companion's eq. (9): ``[-L/2 c_delta, L/2 s_delta, 0,
    -s_delta, -c_delta, 0]^T`` and a zero second column; no division by zero.

    Parameters
    ----------
    theta_L, delta : float or array_like
        The configuration [rad].
    length : float or array_like
        Backbone length ``L`` (> 0).

    Returns
    -------
    numpy.ndarray, shape (..., 6, 2)
        Columns: d/dtheta_L, d/ddelta of ``[v; omega]``.

    Raises
    ------
    ValueError
        If an argument is out of range.

    Examples
    --------
    >>> J = jacobian_x_psi(np.pi / 2, 0.0, length=2.0)
    >>> J[:, 0]
    array([-1.,  0.,  0., -0., -1.,  0.])
    """
    theta_L, delta = _check_config(theta_L, delta)
    L = _check_positive(length, "length", "the backbone length L")
    theta_L, delta, L = _broadcast_with(theta_L, delta, L, "length")
    phi = THETA0 - theta_L
    f, _ = _arc_terms(phi)
    df, dg = _arc_term_derivatives(phi)
    c, s = np.cos(delta), np.sin(delta)
    z = np.zeros_like(phi)
    # dphi/dtheta_L = -1
    dp_dtheta = np.stack([-L * c * df, L * s * df, -L * dg + z], -1)
    dp_ddelta = np.stack([-L * s * f, -L * c * f, z], -1)
    cth, sth = np.cos(theta_L), np.sin(theta_L)
    w_theta = np.stack([-s, -c, z], -1)
    w_delta = np.stack([c * cth, -s * cth, sth - 1], -1)
    col_theta = np.concatenate([dp_dtheta, w_theta], -1)
    col_delta = np.concatenate([dp_ddelta, w_delta], -1)
    return np.stack([col_theta, col_delta], -1)


# ---------------------------------------------------------------- angles, bend vectors, conversions

def wrap_angle(a, *, residual: bool = False):
    """Angles wrapped to ``(-pi, pi]`` (NaN stays NaN).

    Parameters
    ----------
    a : array_like
        Angles [rad], any shape.
    residual : bool
        Wrap as a residual, ``a - 2 pi round(a / 2 pi)``: ``a`` itself, to the last bit,
        for ``|a| < pi``, and a value in ``[-pi, pi]``. A filter's innovations are
        wrapped so, as their last bits feed every later frame. The default rounds
        ``a + pi`` (to the spacing of floats near ``pi``) and maps ``-pi`` to ``pi``.

    Returns
    -------
    numpy.ndarray
        Same shape, float.

    Examples
    --------
    >>> wrap_angle([3 * np.pi / 2, -np.pi]).round(6).tolist()
    [-1.570796, 3.141593]
    >>> float(wrap_angle(1e-20, residual=True)), float(wrap_angle(1e-20))
    (1e-20, 0.0)
    """
    a = np.asarray(a, dtype=float)
    if residual:
        return a - _TWO_PI * np.round(a / _TWO_PI)
    w = np.remainder(a + np.pi, _TWO_PI) - np.pi
    return np.where(w == -np.pi, np.pi, w)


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
    configs = check_configs(configs)
    phi = THETA0 - configs[..., 0]
    return np.stack([phi * np.cos(configs[..., 1]), phi * np.sin(configs[..., 1])], axis=-1)


def configurations_from_bend(b) -> np.ndarray:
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
    >>> np.allclose(configurations_from_bend(bend_vectors(cfg)), cfg)
    True
    """
    b = as_float_array(b, "b")
    phi = np.hypot(b[..., 0], b[..., 1])
    if np.any(phi > np.pi):
        raise ValueError(f"bend vectors must be at most pi rad long, got {phi.max():.6g}")
    return np.stack([THETA0 - phi, np.arctan2(b[..., 1], b[..., 0])], axis=-1)


def euler_from_bend(b: np.ndarray) -> np.ndarray:
    """ZYX Euler angles of the end disks of a chain of bend vectors.

    Segment ``k`` turns by ``|b_k|`` about ``(b_y, b_x, 0)`` (eq. 2: ``Rz(-delta)
    Ry(phi) Rz(delta)`` turns about ``(sin delta, cos delta, 0)``), by Rodrigues' formula;
    the chain is eq. 5 and the angles eq. 9 (``euler_zyx``'s atan2 form). Lean, with no
    argument checks: a filter calls it for every sigma point.

    Parameters
    ----------
    b : numpy.ndarray, shape (..., n_seg, 2)
        Bend vectors [rad] (float).

    Returns
    -------
    numpy.ndarray, shape (..., n_seg, 3)
        ``[alpha, beta, gamma]`` [rad] per end disk in the base frame.

    Examples
    --------
    >>> cfg = np.array([[1.2, 0.4], [1.0, -2.0]])
    >>> np.allclose(euler_from_bend(bend_vectors(cfg)), euler_zyx(chain(cfg)))
    True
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


def bend_from_euler(E: np.ndarray) -> np.ndarray:
    """Bend vectors of the segments whose end disks have given base-frame Euler angles.

    Segment ``k``'s relative rotation ``R^0_{k-1}^T R^0_k`` is read by eqs. (3), (4)
    (``segment_configuration``), which drops its twist about the segment's axis: exact
    for angles of a constant-curvature chain, a projection otherwise.

    Parameters
    ----------
    E : numpy.ndarray, shape (..., n_seg, 3)
        ZYX Euler angles [rad] (finite).

    Returns
    -------
    numpy.ndarray, shape (..., n_seg, 2)
        Bend vectors [rad].

    Examples
    --------
    >>> b = np.array([[0.3, -0.2], [0.0, 0.5]])
    >>> np.allclose(bend_from_euler(euler_from_bend(b)), b)
    True
    """
    R0 = rotation_from_euler_zyx(E)
    rel = R0.copy()
    rel[..., 1:, :, :] = np.swapaxes(R0[..., :-1, :, :], -1, -2) @ R0[..., 1:, :, :]
    theta_L, delta = segment_configuration(rel)
    phi = THETA0 - theta_L
    return np.stack([phi * np.cos(delta), phi * np.sin(delta)], axis=-1)


def configurations_from_euler(E) -> np.ndarray:
    """Constant-curvature configurations of the segments whose end disks have given base-frame angles.

    Segment ``k``'s relative rotation ``R^0_{k-1}^T R^0_k`` (eq. 5 undone, ``R^0_0 = I``)
    is read by eqs. (3), (4) (``segment_configuration``: its third column, the end
    tangent in the parent's frame, fixes ``theta_L`` and ``delta``); a twist about the
    tangent, which no constant-curvature segment has, is dropped: exact for the angles
    of a constant-curvature chain, a projection otherwise.

    Parameters
    ----------
    E : array_like, shape (..., n_seg, 3)
        ZYX Euler angles of the end disks in the base frame [rad]; a NaN marks a missing
        estimate.

    Returns
    -------
    numpy.ndarray, shape (..., n_seg, 2)
        Rows ``[theta_L, delta]`` [rad]; NaN for a missing segment and for every segment
        distal to it (its parent's rotation is unknown).

    Raises
    ------
    ValueError
        ``E`` is not ``(..., n_seg, 3)``.

    Examples
    --------
    >>> cfg = np.array([[1.2, 0.4], [1.0, -2.0], [0.9, 3.0]])
    >>> E = euler_zyx(chain(cfg))
    >>> np.allclose(configurations_from_euler(E), cfg)
    True
    >>> E[1] = np.nan
    >>> np.isnan(configurations_from_euler(E)[:, 0]).tolist()
    [False, True, True]
    """
    E = check_last_axes(as_float_array(E, "E", finite=False), (None, 3), "E", "n_seg x ZYX Euler angles")
    flat = E.reshape(-1, E.shape[-2], 3)
    out = np.full(flat.shape[:-1] + (2,), np.nan)
    known = np.cumprod(np.all(np.isfinite(flat), axis=-1), axis=-1).astype(bool)
    R = np.broadcast_to(np.eye(3), flat.shape[:-1] + (3, 3)).copy()
    R[known] = rotation_from_euler_zyx(flat[known])
    parent = np.concatenate([np.broadcast_to(np.eye(3), (flat.shape[0], 1, 3, 3)), R[:, :-1]], axis=1)
    rel = np.swapaxes(parent, -1, -2) @ R
    if np.any(known):
        theta, delta = segment_configuration(rel[known])
        out[known] = np.stack([theta, delta], axis=-1)
    return out.reshape(E.shape[:-1] + (2,))
