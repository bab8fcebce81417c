"""Solutions of chapter 01's exercises (kinematics): chained targets, folding, the sign of z.

Examples
--------
>>> r = exercise_1(bend_deg=30.0)
>>> [round(float(b), 6) for b in r["euler_deg"][:, 1]]
[30.0, 30.0, 30.0]
"""

from __future__ import annotations

import numpy as np

from snakelab import kinematics as kin
from snakelab.dataset import WORKSPACES
from snakelab.robot import Robot

__all__ = ["exercise_1", "exercise_2", "exercise_3"]


def exercise_1(bend_deg: float = 60.0) -> dict:
    """Segment 1 bent by ``bend_deg`` in the plane delta = 0, segments 2 and 3 straight.

    Expect ``e_k = [0, bend, 0]`` for *every* segment: in the plane delta = 0 the bend is a
    rotation about the base y axis (eq. 2 with delta = 0 is ``Ry(theta0 - theta_L)``), so
    beta = bend; the straight distal segments add the identity (eq. 5), so their end
    disks carry the proximal rotation unchanged. The estimator learns base-frame targets,
    which is why a distal segment's target holds all proximal bends.

    Parameters
    ----------
    bend_deg : float
        Bending angle of segment 1 [deg].

    Returns
    -------
    dict
        ``bend_deg`` and ``euler_deg`` ``(3, 3)``: ``[alpha, beta, gamma]`` per segment.
    """
    config = np.array([[np.pi / 2 - np.radians(bend_deg), 0.0], [np.pi / 2, 0.0], [np.pi / 2, 0.0]])
    return {"bend_deg": float(bend_deg), "euler_deg": np.degrees(Robot().euler_targets(config)) + 0.0}


def exercise_2(n: int = 20000, seed: int = 2012) -> dict:
    """How often the arcsin form (eqs. 6-9) folds targets of the standard workspace.

    Every segment bent by up to ``WORKSPACES["standard"]`` (45 deg) in a random plane. A
    single segment never folds below 90 deg, so segment 1 never does; chained, segment 2
    tilts by at most 90 deg from the base and (in this sample) never folds either, while
    segment 3 can tilt by up to 135 deg and about one target in seventy folds -- the
    chapter's table at 60 deg already shows that the distal targets fold first.

    Parameters
    ----------
    n : int
        Random configurations.
    seed : int
        Their seed.

    Returns
    -------
    dict
        ``max_bend_deg`` and ``folded_fraction`` per segment.
    """
    rng = np.random.default_rng(seed)
    bend = WORKSPACES["standard"]
    sample = np.stack([np.pi / 2 - bend * rng.uniform(0, 1, (n, 3)), rng.uniform(-np.pi, np.pi, (n, 3))], -1)
    R = kin.chain(sample)
    folded = np.abs(kin.euler_zyx(R, method="paper") - kin.euler_zyx(R)).max(-1) > 1e-9
    return {"max_bend_deg": float(np.degrees(bend)), "folded_fraction": folded.mean(0)}


def exercise_3(n: int = 50, seed: int = 0, length: float = 0.03) -> dict:
    """The tip as the integral of the backbone tangent, against ``tip_position`` and (C5).

    ``p(1) = L * integral_0^1 R(s) e_z ds`` with ``R(s)`` the rotation of the arc at the
    fraction ``s``. The numerical integral equals ``kin.tip_position`` to the quadrature's
    accuracy; (C5) as printed agrees in x and y and has the opposite z.

    Parameters
    ----------
    n : int
        Random configurations.
    seed : int
        Their seed.
    length : float
        Segment length [m].

    Returns
    -------
    dict
        ``max_error_vs_tip_position_m`` and ``max_error_vs_c5_xy_m`` (tiny),
        ``c5_z_sign_flipped`` (True for every bent configuration).
    """
    from scipy.integrate import trapezoid

    rng = np.random.default_rng(seed)
    theta = np.pi / 2 - rng.uniform(0.05, np.pi - 0.05, n)
    delta = rng.uniform(-np.pi, np.pi, n)
    s = np.linspace(0.0, 1.0, 4001)
    _, frames = kin.backbone(theta, delta, s, length)  # (n, n_s, 3, 3)
    p = length * trapezoid(frames[..., :, 2], s, axis=1)
    tip = kin.tip_position(theta, delta, length)
    Th = theta - np.pi / 2
    c5 = length / Th[:, None] * np.stack([np.cos(delta) * (np.sin(theta) - 1), -np.sin(delta) * (np.sin(theta) - 1),
                                          np.cos(theta)], -1)
    return {"max_error_vs_tip_position_m": float(np.abs(p - tip).max()),
            "max_error_vs_c5_xy_m": float(np.abs(p[:, :2] - c5[:, :2]).max()),
            "c5_z_sign_flipped": bool(np.all(np.sign(c5[:, 2]) == -np.sign(p[:, 2])))}
