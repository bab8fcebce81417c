"""Physics-perturbed robot shapes: settle a pymunk vertebra chain under gravity, tip load, contact.

The constant-curvature model (``snakelab.kinematics``) is what the *commands* assume;
a real segment sags under its own weight, bends further under a load at its tip and
deforms around an obstacle it presses against. ``settle(robot, config, ...)`` turns one
commanded configuration ``(n_seg, 2)`` into the *true* shape, a
``snakelab.robot.RobotShape`` with the same layout as ``Robot.shape(config)``, so the
renderer and the dataset treat both alike; its ``end_rotations`` are the end-disk
rotations ``R^0_k`` the paper's magnetic trackers would measure.

Model
-----
Each segment is a planar chain in its commanded bending plane (the plane spanned by the
segment's base axis ``z`` and the bending direction ``[cos(delta), -sin(delta), 0]`` of
its base frame). Its ``n_disks`` spacer disks are rigid pymunk bodies (in-plane
cross-section ``2 disk_radius x disk_thickness``); the base disk is fixed. Neighbouring
disks are joined by a ``PivotJoint`` and a ``DampedRotarySpring`` of stiffness
``k = EI / ds`` [N m/rad] (``EI``: the segment's bending stiffness [N m^2], ``ds =
L / n_disks``: the backbone length between disks [m]) whose rest angle is the commanded
bend per disk ``phi / n_disks`` (``phi = theta0 - theta_L``); optional
``RotaryLimitJoint``\\ s bound the bend of each joint. The pivot sits where the
commanded tangents of the two disks intersect, at ``h = (ds / a) tan(a / 2)`` from each
disk centre (``a`` the rest angle; ``ds / 2`` when straight), so that the unloaded chain
puts every disk exactly on the constant-curvature arc of ``Robot.shape``.

Loads, in the robot's base frame (z along the straight robot, metres, newtons):

* gravity ``g`` [m/s^2] on every disk of mass ``disk_mass`` [kg] (a disk with its share
  of the backbones), applied at the disk centre;
* a tip load [N] at the centre of the last end disk: a number is a force of that size
  along the base frame's ``-z`` (the default gravity direction), a 3-vector is the force;
* an optional rigid, frictionless obstacle (``SphereObstacle`` or ``PlaneObstacle``, or
  their ``to_dict()`` form), intersected with each segment's bending plane into a pymunk
  ``Circle`` (sphere) or half-plane ``Poly`` (plane) that the disks collide with
  (``space.on_collision`` records the contact forces).

Coupling of the segments
------------------------
Every segment has its own pymunk ``Space`` in its own bending plane, and the spaces are
stepped side by side. Every ``_COUPLE_EVERY`` steps the chains are coupled through
their current shapes: a segment's base frame (hence its plane in the world, the
in-plane gravity and the obstacle's cross-section) is the proximal segment's current end
disk, and a segment's end disk carries the resultant force and moment of everything
distal to it (the distal disks' weights, their contact forces and the tip load). At the
common rest point each segment is in equilibrium under the in-plane part of all loads
acting on it, which is the stationary point of the robot's potential energy (springs,
gravity, tip load) over shapes in which every segment bends in its commanded plane.

Contact is resolved by pymunk inside the touching segment's space, with that
segment's base held where the proximal segments put it; the contact force is passed to
the proximal segments as a load. Because the touching segment alone is much stiffer
than the chain behind it, passing the force on at once would overshoot, so the size of
each segment's transmitted contact load is iterated to its fixed point (relaxed by the
ratio of the contact point's compliances, then regula falsi once bracketed), relaxing
the chains after every update. This costs tens of milliseconds; a contact within a disk
or two of a segment's base can jam the touching segment and not come to rest, in which
case ``settle`` warns.

Approximations (stated, not hidden): only the component of each load's moment about a
segment's bending-plane normal bends it; the out-of-plane bending moment and the torsion
about the backbone are neglected (the segment keeps its commanded bending plane; the
settled ``SettleResult.base_moments`` report how large the neglected parts are); each
inter-disk backbone piece is a lumped rotary spring (inextensible backbone, no shear);
contact is computed on the bending-plane cross-section of the disks and the backbone
and is frictionless; the actuation is locked, so ``EI`` is an *effective* stiffness.
The simulation's inertia and damping are fictitious (dynamic relaxation): they only
shape the path to equilibrium, never the equilibrium itself; the result depends on the
input alone (deterministic).

Default parameters (a 3 x 30 mm NiTi multi-backbone robot): ``DEFAULT_BENDING_STIFFNESS``
and ``DEFAULT_DISK_MASS``, chosen so that gravity alone bends a typical configuration by
a degree or a few and a tip load of 0.05-0.2 N clearly more (see their docstrings).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
import pymunk

from . import kinematics
from ._checks import as_float_array, check_int_range
from .kinematics import rotation_angle
from .robot import Robot, RobotShape

__all__ = [
    "DEFAULT_BENDING_STIFFNESS",
    "DEFAULT_DISK_MASS",
    "GRAVITY",
    "LIMITS",
    "PlaneObstacle",
    "SettleResult",
    "SphereObstacle",
    "as_obstacle",
    "plane_chain",
    "settle",
    "settle_detailed",
    "sphere_against",
]

DEFAULT_BENDING_STIFFNESS = 1.5e-3
"""Effective bending stiffness ``EI`` of one segment [N m^2].

A central NiTi backbone and three secondary NiTi backbones of 0.6 mm diameter
(``E`` about 60 GPa) give ``4 E pi d^4 / 64`` of about 1.53e-3 N m^2, rounded here to 1.5e-3. With the default disk
mass, gravity alone then tilts the end disks of the standard workspace (bends up to
45 deg, robot pointing up) by about 1 deg (median; 2-3 deg at the 90th percentile) and a
0.1 N tip load by about 5-7 deg (notebook 02b shows the figures).
"""

DEFAULT_DISK_MASS = 0.3e-3
"""Mass of one spacer disk with its share of the backbones [kg].

An aluminium disk of 4.5 mm radius and 1.2 mm thickness (0.21 g) plus 3.75 mm of the
four NiTi backbones (0.02 g) and screws/markers: about 0.3 g, 7.2 g for 24 disks.
"""

GRAVITY = (0.0, 0.0, -9.81)
"""Standard gravity along the base frame's ``-z`` [m/s^2] (the robot points up)."""

LIMITS = MappingProxyType({
    "max_steps": (1, 100_000),
    "disks": (1, 1_000),
    "gravity": 100.0,
    "tip_load": 10.0,
    "bending_stiffness": (1.0e-6, 1.0),
    "disk_mass": (0.0, 0.05),
    "obstacle_radius": 1.0,
    "contact_depth": 0.01,
})
"""Accepted ranges of the size-like arguments of ``settle`` (outside them: ``ValueError``).

``max_steps``: step budget (the default 6000 settles every load of the studies; the bound
is about 17 times that); ``disks``: disks in the whole robot (``n_segments * n_disks``),
each a pymunk body; ``gravity`` [m/s^2] and ``tip_load`` [N]: largest magnitude (10 g, and
about 140 times the default robot's weight); ``bending_stiffness`` [N m^2] per segment (silicone
to steel rod); ``disk_mass`` [kg] per disk; ``obstacle_radius`` [m]: largest sphere;
``contact_depth`` [m]: largest ``|depth|`` of ``sphere_against``.
"""

# ---- numerical relaxation (fictitious dynamics; never changes the equilibrium) ----
_DT = 1.0 / 60.0            # time step of the (fictitious) clock [s]
_INERTIA = 0.7              # disk moment of inertia = _INERTIA * k * dt^2
_SPRING_DAMPING = 1.0       # rotary-spring damping = _SPRING_DAMPING * k * dt
_SPACE_DAMPING = 1.0e-4     # pymunk's per-second velocity damping of the fictitious clock
_TRANSLATIONAL = 1.0e-3      # disk mass = _TRANSLATIONAL * moment / ds^2 (fictitious)
_TRANSLATIONAL_CONTACT = 0.3  # the same with an obstacle
_ITERATIONS = 10            # pymunk solver iterations per step
_ITERATIONS_LIMITS = 60     # the same with rotary limits
_COUPLE_EVERY = 10          # steps between two coupling updates of the segments
_TOL = 2.0e-7               # converged: every disk angle moved < _TOL rad per coupling window
_MAX_STEPS = 6000
_FORCE_TOL = 1.0e-4         # contact loads passed on change by less than this [N]: done
_INNER_STEPS = 600          # step cap of one relaxation between two contact-load updates
_MOMENT_ARM = 0.1           # moments / this arm [m] -> newtons in the contact fixed point
_FAR = 1.0e3                # where an obstacle without a cross-section is parked [m]
_SLOP = 1.0e-6              # pymunk collision slop (allowed overlap) [m]
_DISK, _OBSTACLE = 1, 2     # pymunk collision types


# ---------------------------------------------------------------- obstacles

@dataclass(frozen=True)
class SphereObstacle:
    """A rigid sphere the robot may press against (base frame, metres).

    Parameters
    ----------
    center : array_like of float, shape (3,)
        Centre of the sphere [m].
    radius : float
        Radius [m], in ``(0, LIMITS["obstacle_radius"]]``.

    Raises
    ------
    ValueError
        A centre that is not 3 finite coordinates, or a radius out of range.

    See Also
    --------
    PlaneObstacle, sphere_against, settle

    Examples
    --------
    >>> ball = SphereObstacle((0.01, 0.0, 0.05), 0.004)
    >>> ball.to_dict()
    {'type': 'sphere', 'center': [0.01, 0.0, 0.05], 'radius': 0.004}
    >>> round(float(ball.contains([0.01, 0.0, 0.06])), 6)  # 1 cm from the centre: 6 mm outside
    0.006
    """

    center: tuple
    radius: float

    def __post_init__(self):
        c = as_float_array(self.center, "obstacle center")
        if c.shape != (3,):
            raise ValueError(f"obstacle center must be 3 coordinates in metres, got shape {c.shape}")
        r = _bounded_float(self.radius, "obstacle radius", LIMITS["obstacle_radius"], "m")
        object.__setattr__(self, "center", tuple(float(x) for x in c))
        object.__setattr__(self, "radius", r)

    def to_dict(self) -> dict:
        """The JSON form, for ``physics_options`` and cache manifests.

        Returns
        -------
        dict
            ``{"type": "sphere", "center": [x, y, z], "radius": r}``, accepted by
            ``as_obstacle`` and ``settle``.
        """
        return {"type": "sphere", "center": list(self.center), "radius": self.radius}

    def contains(self, points) -> np.ndarray:
        """Signed distance of points outside the sphere's surface.

        Parameters
        ----------
        points : array_like of float, shape (..., 3)
            Points [m] in the base frame.

        Returns
        -------
        numpy.ndarray of float, shape (...)
            Distance [m] outside the surface; negative inside.
        """
        p = np.asarray(points, dtype=float)
        return np.linalg.norm(p - np.asarray(self.center), axis=-1) - self.radius


@dataclass(frozen=True)
class PlaneObstacle:
    """A rigid half-space ``{x : (x - point) . normal < 0}`` (base frame, metres).

    Parameters
    ----------
    point : array_like of float, shape (3,)
        A point of the bounding plane [m].
    normal : array_like of float, shape (3,)
        Direction from the solid into free space; it is normalised.

    Raises
    ------
    ValueError
        Arguments that are not 3 coordinates each, or a zero normal.

    See Also
    --------
    SphereObstacle, settle

    Examples
    --------
    >>> wall = PlaneObstacle((0.0, 0.0, 0.08), (0.0, 0.0, -2.0))
    >>> wall.normal
    (0.0, 0.0, -1.0)
    >>> float(wall.contains([0.0, 0.0, 0.07]))  # 1 cm below the ceiling: in free space
    0.01
    """

    point: tuple
    normal: tuple

    def __post_init__(self):
        p = as_float_array(self.point, "obstacle point")
        n = as_float_array(self.normal, "obstacle normal")
        if p.shape != (3,) or n.shape != (3,):
            raise ValueError("obstacle point and normal must be 3 coordinates each, got shapes "
                             f"{p.shape} and {n.shape}")
        norm = float(np.linalg.norm(n))
        if norm < 1e-12:
            raise ValueError("obstacle normal must be a non-zero vector")
        object.__setattr__(self, "point", tuple(float(x) for x in p))
        object.__setattr__(self, "normal", tuple(float(x) for x in n / norm))

    def to_dict(self) -> dict:
        """The JSON form, for ``physics_options`` and cache manifests.

        Returns
        -------
        dict
            ``{"type": "plane", "point": [...], "normal": [...]}``, accepted by
            ``as_obstacle`` and ``settle``.
        """
        return {"type": "plane", "point": list(self.point), "normal": list(self.normal)}

    def contains(self, points) -> np.ndarray:
        """Signed distance of points outside the solid.

        Parameters
        ----------
        points : array_like of float, shape (..., 3)
            Points [m] in the base frame.

        Returns
        -------
        numpy.ndarray of float, shape (...)
            Distance [m] from the plane on the free side; negative inside the solid.
        """
        p = np.asarray(points, dtype=float)
        return (p - np.asarray(self.point)) @ np.asarray(self.normal)


def as_obstacle(obstacle) -> SphereObstacle | PlaneObstacle | None:
    """Normalise an obstacle given as an instance or in its ``to_dict()`` form.

    Parameters
    ----------
    obstacle : None, SphereObstacle, PlaneObstacle or dict
        A dict needs exactly the keys of ``SphereObstacle.to_dict()`` or
        ``PlaneObstacle.to_dict()``.

    Returns
    -------
    SphereObstacle, PlaneObstacle or None
        The obstacle (``None`` stays ``None``).

    Raises
    ------
    TypeError
        Anything else than the accepted types.
    ValueError
        A dict with an unknown ``type``, missing or extra keys, or bad values.

    Examples
    --------
    >>> as_obstacle({"type": "sphere", "center": [0.0, 0.0, 0.05], "radius": 0.01})
    SphereObstacle(center=(0.0, 0.0, 0.05), radius=0.01)
    """
    if obstacle is None or isinstance(obstacle, (SphereObstacle, PlaneObstacle)):
        return obstacle
    if not isinstance(obstacle, dict):
        raise TypeError("obstacle must be None, a SphereObstacle/PlaneObstacle or a dict like "
                        "{'type': 'sphere', 'center': [x, y, z], 'radius': r}, got "
                        f"{type(obstacle).__name__}")
    kind = obstacle.get("type")
    keys = {"sphere": {"type", "center", "radius"}, "plane": {"type", "point", "normal"}}
    if kind not in keys:
        raise ValueError(f"obstacle['type'] must be 'sphere' or 'plane', got {kind!r}")
    if set(obstacle) != keys[kind]:
        raise ValueError(f"a {kind} obstacle needs exactly the keys {sorted(keys[kind])}, "
                         f"got {sorted(obstacle)}")
    if kind == "sphere":
        return SphereObstacle(obstacle["center"], obstacle["radius"])
    return PlaneObstacle(obstacle["point"], obstacle["normal"])


def _base_clearance(obstacle, robot) -> float:
    """Gap [m] between the obstacle and the fixed base disk (a flat cylinder at the origin)."""
    r, half = robot.disk_radius, robot.disk_thickness / 2
    if isinstance(obstacle, SphereObstacle):
        c = np.asarray(obstacle.center)
        radial = max(float(np.hypot(c[0], c[1])) - r, 0.0)
        axial = max(abs(float(c[2])) - half, 0.0)
        return float(np.hypot(radial, axial)) - obstacle.radius
    n = np.asarray(obstacle.normal)
    lowest = -r * float(np.hypot(n[0], n[1])) - half * abs(float(n[2]))
    return float(-np.asarray(obstacle.point) @ n) + lowest


# ---------------------------------------------------------------- argument checks

def _bounded_float(value, name, hi, unit, *, hi_name=None, high_open=False) -> float:
    """A number in ``(0, hi]`` (``(0, hi)`` with ``high_open``): a radius, a joint limit."""
    top = f"{'<' if high_open else '<='} {hi_name or format(hi, 'g')}"
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"{name} must be a number > 0 and {top} {unit}, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value) or not (0 < value < hi if high_open else 0 < value <= hi):
        raise ValueError(f"{name} must be > 0 and {top} {unit}, got {value!r}")
    return value


def _per_segment(value, n_seg, name, meaning, lo, hi, *, allow_zero=False) -> np.ndarray:
    arr = as_float_array(value, name)
    try:
        arr = np.broadcast_to(arr, (n_seg,)).astype(float)
    except ValueError as exc:
        raise ValueError(f"{name} must be one value or {n_seg} values (one per segment; "
                         f"{meaning}), got shape {arr.shape}") from exc
    if np.any(arr < 0) or (not allow_zero and np.any(arr == 0)):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {bound} ({meaning}), got {value!r}")
    if np.any(arr > hi) or np.any((arr > 0) & (arr < lo)):
        span = f"[{lo:g}, {hi:g}]" + (" (or 0)" if allow_zero and lo > 0 else "")
        raise ValueError(f"{name} must lie in {span} ({meaning}), got {value!r}")
    return arr


def _check_vector(value, name, meaning, limit) -> np.ndarray:
    arr = as_float_array(value, name)
    if arr.shape != (3,):
        raise ValueError(f"{name} must be a 3-vector in the base frame ({meaning}), "
                         f"got shape {arr.shape}")
    if np.linalg.norm(arr) > limit:
        raise ValueError(f"{name} must have a magnitude <= {limit:g} {meaning}, got "
                         f"{np.linalg.norm(arr):.6g}")
    return arr


def _check_tip_load(tip_load) -> np.ndarray:
    arr = as_float_array(tip_load, "tip_load")
    limit = LIMITS["tip_load"]
    if arr.ndim == 0:
        if not 0 <= arr <= limit:
            raise ValueError(f"tip_load must be >= 0 and <= {limit:g} N (a force along the base "
                             f"frame's -z) or a 3-vector in newtons, got {float(arr)!r}")
        return np.array([0.0, 0.0, -float(arr)])
    if arr.shape != (3,):
        raise ValueError("tip_load must be a number >= 0 [N] (along -z) or a 3-vector [N] in "
                         f"the base frame, got shape {arr.shape}")
    return _check_vector(arr, "tip_load", "N", limit)


def _check_joint_limit(joint_limit, robot: Robot) -> np.ndarray | None:
    """Per-segment bound on the bend of each joint [rad], or ``None`` (no limits)."""
    if joint_limit is None:
        return None
    if isinstance(joint_limit, str):
        if joint_limit != "disks":
            raise ValueError(f"joint_limit must be None, a positive angle in radians or "
                             f"'disks', got {joint_limit!r}")
        ds = np.asarray(robot.segment_lengths) / robot.n_disks
        gap = ds - robot.disk_thickness
        if np.any(gap <= 0):
            raise ValueError("joint_limit='disks' needs disks thinner than their spacing "
                             f"(disk_thickness {robot.disk_thickness} m >= spacing {ds.min()} m)")
        return 2 * np.arctan(gap / (2 * robot.disk_radius))
    limit = _bounded_float(joint_limit, "joint_limit", math.pi, "rad per joint", hi_name="pi",
                           high_open=True)
    return np.full(robot.n_segments, limit)


# ---------------------------------------------------------------- geometry of the chains

def _pivot_offsets(rest, ds) -> np.ndarray:
    """Distance ``h = (ds / a) tan(a / 2)`` from a disk centre to the pivot (``a`` = rest)."""
    a = np.asarray(rest, dtype=float)
    small = np.abs(a) < 1e-4
    safe = np.where(small, 1.0, a)
    return np.where(small, ds / 2 * (1 + a**2 / 12), ds / safe * np.tan(a / 2))


def plane_chain(angles, offsets) -> np.ndarray:
    """Disk centres of the chains in their bending planes, from the disks' tangent angles.

    Plane coordinates are ``(along the bending direction, along the base axis)``; the base
    disk is at the origin with angle 0, and consecutive disks are joined by pivots ``h``
    from each disk centre along its tangent.

    Parameters
    ----------
    angles : array_like of float, shape (n_seg, n_disks)
        Tangent angle of each disk from the segment's base axis towards its bending
        direction [rad].
    offsets : array_like of float, shape (n_seg,)
        Pivot offset ``h`` [m] of each segment.

    Returns
    -------
    numpy.ndarray of float, shape (n_seg, n_disks, 2)
        Disk centres [m] in each bending plane.

    Examples
    --------
    >>> plane_chain([[0.0, 0.0]], [0.005])  # straight: 2 h = 1 cm apart along the axis
    array([[[0.  , 0.01],
            [0.  , 0.02]]])
    """
    th = np.asarray(angles, dtype=float)
    full = np.concatenate([np.zeros(th.shape[:-1] + (1,)), th], axis=-1)
    t = np.stack([np.sin(full), np.cos(full)], axis=-1)
    steps = np.asarray(offsets, dtype=float)[..., None, None] * (t[..., :-1, :] + t[..., 1:, :])
    return np.cumsum(steps, axis=-2)


def _cross(a, b) -> np.ndarray:
    """``np.cross`` over the last axis without its overhead (small arrays, hot loop)."""
    a, b = np.broadcast_arrays(a, b)
    out = np.empty(a.shape)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _bend_frames(angles, delta) -> np.ndarray:
    """``Rz(-delta) Ry(angle) Rz(-delta)^T``, ``(n_seg, n, 3, 3)``: a bend by ``angle`` about
    the bending-plane normal ``[sin(delta), cos(delta), 0]`` (Rodrigues' formula)."""
    c, s = np.cos(angles), np.sin(angles)
    sd, cd = np.sin(delta)[:, None], np.cos(delta)[:, None]
    v = 1.0 - c
    out = np.empty(angles.shape + (3, 3))
    out[..., 0, 0] = c + v * sd * sd
    out[..., 0, 1] = v * sd * cd
    out[..., 0, 2] = s * cd
    out[..., 1, 0] = v * sd * cd
    out[..., 1, 1] = c + v * cd * cd
    out[..., 1, 2] = -s * sd
    out[..., 2, 0] = -s * cd
    out[..., 2, 1] = s * sd
    out[..., 2, 2] = c
    return out


def _chain_shape(angles, offsets, delta):
    """World geometry of the chains: centres, frames, end frames and each segment's base."""
    n_seg, n_disks = angles.shape
    local2 = plane_chain(angles, offsets)
    u = np.stack([np.cos(delta), -np.sin(delta), np.zeros_like(delta)], axis=-1)
    local3 = local2[..., 0:1] * u[:, None, :]
    local3[..., 2] += local2[..., 1]
    local_frames = _bend_frames(angles, delta)
    centers = np.empty((n_seg, n_disks, 3))
    frames = np.empty((n_seg, n_disks, 3, 3))
    bases_R = np.empty((n_seg, 3, 3))
    bases_p = np.empty((n_seg, 3))
    R, p = np.eye(3), np.zeros(3)
    for k in range(n_seg):  # the chain of segments (eq. 5), a loop over segments only
        bases_R[k], bases_p[k] = R, p
        centers[k] = p + local3[k] @ R.T
        frames[k] = R @ local_frames[k]
        R, p = frames[k, -1], centers[k, -1]
    return centers, frames, bases_R, bases_p


# ---------------------------------------------------------------- the settled result

@dataclass(frozen=True)
class SettleResult:
    """Everything ``settle_detailed`` found (base frame, SI units, radians).

    Parameters
    ----------
    shape : snakelab.robot.RobotShape
        The true (settled) shape.
    commanded : snakelab.robot.RobotShape
        The constant-curvature shape of the commanded configuration.
    disk_angles : numpy.ndarray of float, shape (n_seg, n_disks)
        Settled tangent angle of each disk in its segment's bending plane [rad].
    commanded_angles : numpy.ndarray of float, shape (n_seg, n_disks)
        The same for the commanded shape.
    pivot_offsets : numpy.ndarray of float, shape (n_seg,)
        Distance ``h`` [m] from a disk centre to its pivots.
    planes : numpy.ndarray of float, shape (n_seg, 3, 3)
        Columns: bending direction, base axis and in-plane rotation axis of each segment's
        bending plane, in the base frame.
    plane_origins : numpy.ndarray of float, shape (n_seg, 3)
        The settled segment bases [m].
    steps : int
        Steps of the (fictitious) relaxation.
    converged : bool
        Whether the chain came to rest within the step budget.
    residual : float
        Largest disk-angle change over the last coupling window [rad].
    base_moments : numpy.ndarray of float, shape (n_seg, 3)
        Moment [N m] of all loads distal to each segment's base about it: the in-plane
        bending part (simulated), then the neglected out-of-plane bending and torsion.
    contact_points : numpy.ndarray of float, shape (n_c, 3)
        Where the obstacle touches the disks [m].
    contact_forces : numpy.ndarray of float, shape (n_c, 3)
        The obstacle's force on the disks there [N].
    contact_segments : numpy.ndarray of int, shape (n_c,)
        Segment index of each contact.
    history_steps : numpy.ndarray of int, shape (n_snap,)
        Step of each snapshot of the relaxation (empty unless requested).
    history_angles : numpy.ndarray of float, shape (n_snap, n_seg, n_disks)
        Disk angles at each snapshot [rad].
    sections : tuple
        Per segment ``None`` or the obstacle's cross-section in plane coordinates (a dict).

    Examples
    --------
    >>> import numpy as np
    >>> from snakelab.robot import Robot
    >>> config = np.array([[np.pi / 2 - 0.5, 0.0]] * 3)
    >>> result = settle_detailed(Robot(), config, record_every=5)
    >>> result.converged, result.history_angles.shape[1:]
    (True, (3, 8))
    >>> bool(np.all(np.abs(result.base_moments[:, 1:]) < 1e-12))  # one plane: nothing neglected
    True
    """

    shape: RobotShape
    commanded: RobotShape
    disk_angles: np.ndarray
    commanded_angles: np.ndarray
    pivot_offsets: np.ndarray
    planes: np.ndarray
    plane_origins: np.ndarray
    steps: int
    converged: bool
    residual: float
    base_moments: np.ndarray
    contact_points: np.ndarray
    contact_forces: np.ndarray
    contact_segments: np.ndarray
    history_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    history_angles: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
    sections: tuple = ()

    def model_error(self) -> np.ndarray:
        """Orientation error of the constant-curvature model per segment.

        Returns
        -------
        numpy.ndarray of float, shape (n_seg,)
            Geodesic angle [rad] between commanded and true end-disk rotations ``R^0_k``.
        """
        return rotation_angle(self.commanded.end_rotations, self.shape.end_rotations)

    def plane_centers(self, angles=None) -> np.ndarray:
        """Disk centres in each bending plane for given disk angles.

        Parameters
        ----------
        angles : array_like of float, shape (n_seg, n_disks), optional
            Disk angles [rad], e.g. a snapshot of ``history_angles``; default the settled
            ones.

        Returns
        -------
        numpy.ndarray of float, shape (n_seg, n_disks, 2)
            ``plane_chain(angles, pivot_offsets)`` [m].
        """
        return plane_chain(self.disk_angles if angles is None else angles, self.pivot_offsets)


# ---------------------------------------------------------------- one segment's pymunk chain

class _SegmentChain:
    """The pymunk ``Space`` of one segment: disks, pivots, springs, limits, obstacle."""

    def __init__(self, k, robot, rest, offset, stiffness, mass, limit, obstacle):
        self.k = k
        n = robot.n_disks
        ds = robot.segment_lengths[k] / n
        kj = stiffness / ds  # rotary stiffness of one joint [N m/rad]
        self.mass = mass
        space = pymunk.Space()
        # hard joint limits need more solver passes to rest without chatter
        space.iterations = _ITERATIONS if limit is None else _ITERATIONS_LIMITS
        space.damping = _SPACE_DAMPING
        space.collision_slop = _SLOP
        # pymunk damps the spring impulse with the velocities (not gravity or forces):
        # divide the stiffness by that factor so the equilibrium is the true one
        self.kj = kj
        spring_k = kj / (_SPACE_DAMPING ** _DT)
        # fictitious inertia for a fast, stable relaxation; the weight enters as a force
        moment = _INERTIA * kj * _DT**2
        # a light disk relaxes fastest; contact needs a heavier one to be resolved well
        light = _TRANSLATIONAL if obstacle is None else _TRANSLATIONAL_CONTACT
        self.body_mass = light * moment / (ds * ds)
        self.bodies = []
        theta = rest * np.arange(1, n + 1)
        centres = plane_chain(theta[None], np.array([offset]))[0]
        prev = space.static_body
        no_self = pymunk.ShapeFilter(group=1)
        for j in range(n):
            body = pymunk.Body(self.body_mass, moment)
            body.position = (float(centres[j, 0]), float(centres[j, 1]))
            body.angle = -float(theta[j])
            space.add(body)
            pivot = pymunk.PivotJoint(prev, body, (0.0, offset), (0.0, -offset))
            spring = pymunk.DampedRotarySpring(prev, body, float(rest), spring_k,
                                               _SPRING_DAMPING * kj * _DT)
            space.add(pivot, spring)
            if limit is not None:
                space.add(pymunk.RotaryLimitJoint(prev, body, -float(limit), float(limit)))
            if obstacle is not None:
                half = (robot.disk_radius, robot.disk_thickness / 2)
                disk = pymunk.Poly.create_box(body, (2 * half[0], 2 * half[1]))
                core = pymunk.Segment(body, (0.0, -offset), (0.0, offset),
                                      robot.pitch_radius / 4)
                for shape in (disk, core):
                    shape.collision_type = _DISK
                    shape.friction = 0.0
                    shape.filter = no_self
                    space.add(shape)
            self.bodies.append(body)
            prev = body
        self.end = self.bodies[-1]
        self.space = space
        self.space_gravity = (0.0, 0.0)
        self.end_force = (0.0, 0.0)
        self.end_torque = 0.0
        self.contacts = []
        self.obstacle_body = None
        if obstacle is not None:
            self._add_obstacle(obstacle)

    def _add_obstacle(self, obstacle):
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position = (_FAR, _FAR)
        if isinstance(obstacle, SphereObstacle):
            shape = pymunk.Circle(body, obstacle.radius)
        else:  # a 1 m slab whose face (local y = 0) is the plane's trace, solid below
            shape = pymunk.Poly(body, [(-1.0, -1.0), (1.0, -1.0), (1.0, 0.0), (-1.0, 0.0)])
        shape.collision_type = _OBSTACLE
        shape.friction = 0.0
        self.space.add(body, shape)
        self.obstacle_body, self.obstacle_shape = body, shape

        index = {body: j for j, body in enumerate(self.bodies)}

        def record(arbiter, space, data):
            disk_shape = arbiter.shapes[0]
            points = arbiter.contact_point_set.points
            if points:
                px = sum(p.point_a.x for p in points) / len(points)
                py = sum(p.point_a.y for p in points) / len(points)
                j = arbiter.total_impulse  # the impulse on shapes[0], the disk
                self.contacts.append((index[disk_shape.body], (px, py), (j.x / _DT, j.y / _DT)))

        self.space.on_collision(_DISK, _OBSTACLE, post_solve=record)

    def set_section(self, section):
        """Place the obstacle's cross-section (plane coordinates) or park it far away."""
        body = self.obstacle_body
        if section is None:
            body.position = (_FAR, _FAR)
        elif section["type"] == "circle":
            body.position = tuple(section["center"])
            self.obstacle_shape.unsafe_set_radius(section["radius"])
        else:
            body.position = tuple(section["point"])
            nx, ny = section["normal"]
            body.angle = math.atan2(-nx, ny)  # local +y along the normal
        self.space.reindex_shapes_for_body(body)

    def angles(self) -> np.ndarray:
        return np.array([-b.angle for b in self.bodies])

    def step(self, n_steps, record_last):
        space, end, gravity = self.space, self.end, self.space_gravity
        space.gravity = gravity
        for i in range(n_steps):
            if record_last and i == n_steps - 1:
                self.contacts = []
            end.force = self.end_force
            end.torque = self.end_torque
            space.step(_DT)


# ---------------------------------------------------------------- settle

def _sections(obstacle, planes, origins):
    """The obstacle's cross-section with each segment's bending plane (plane coordinates)."""
    out = []
    for (U, Z, E3), p0 in zip(np.swapaxes(planes, -1, -2), origins, strict=True):
        if obstacle is None:
            out.append(None)
            continue
        if isinstance(obstacle, SphereObstacle):
            rel = np.asarray(obstacle.center) - p0
            off = rel @ E3
            if abs(off) >= obstacle.radius:
                out.append(None)
                continue
            out.append({"type": "circle", "center": (float(rel @ U), float(rel @ Z)),
                        "radius": float(math.sqrt(obstacle.radius**2 - off**2))})
        else:
            n = np.asarray(obstacle.normal)
            n2 = np.array([n @ U, n @ Z])
            norm = float(np.linalg.norm(n2))
            if norm < 1e-9:  # plane parallel to the bending plane: no trace in it
                out.append(None)
                continue
            n2 /= norm
            dist = (p0 - np.asarray(obstacle.point)) @ n / norm  # signed, in the plane
            foot = -dist * n2
            out.append({"type": "half-plane", "point": (float(foot[0]), float(foot[1])),
                        "normal": (float(n2[0]), float(n2[1]))})
    return tuple(out)


def _planes(bases_R, u):
    """Columns ``[U, Z, U x Z]`` of each segment's bending plane in the base frame."""
    U = np.einsum("kij,kj->ki", bases_R, u)
    Z = bases_R[:, :, 2]
    return np.stack([U, Z, _cross(U, Z)], axis=-1)


def _distal_loads(centers, masses, gravity, tip, contact_loads):
    """Own and distal resultant loads of each segment (force, moment about the origin).

    ``contact_loads`` ``(n_seg, 2, 3)``: the obstacle's force on each segment and its
    moment about the origin. Returns ``own_F, own_M`` (each segment's weight and
    contact) and ``dist_F, dist_M`` (everything distal to its end disk, tip load
    included), all ``(n_seg, 3)``.
    """
    weights = masses[:, None] * gravity  # (n_seg, 3) per disk
    own_F = centers.shape[1] * weights + contact_loads[:, 0]
    own_M = _cross(centers.sum(axis=1), weights) + contact_loads[:, 1]
    tip_point = centers[-1, -1]
    dist_F = np.cumsum(own_F[::-1], axis=0)[::-1]
    dist_M = np.cumsum(own_M[::-1], axis=0)[::-1]
    dist_F = np.concatenate([dist_F[1:], np.zeros((1, 3))]) + tip
    dist_M = np.concatenate([dist_M[1:], np.zeros((1, 3))]) + _cross(tip_point, tip)
    return own_F, own_M, dist_F, dist_M


class _CoSimulation:
    """The segments' spaces stepped side by side and coupled every ``_COUPLE_EVERY`` steps."""

    def __init__(self, chains, angles, offsets, delta, masses, gravity, tip, obstacle):
        self.chains, self.angles = chains, angles
        self.offsets, self.delta, self.masses = offsets, delta, masses
        self.gravity, self.tip, self.obstacle = gravity, tip, obstacle
        self.u = np.stack([np.cos(delta), -np.sin(delta), np.zeros_like(delta)], axis=-1)
        n_seg = len(chains)
        self.transmitted = np.zeros((n_seg, 2, 3))  # contact loads passed to proximal segments
        self.contacts = []                          # (segment, point, force) in the base frame
        self.steps = self.windows = 0
        self.residual = np.inf

    def geometry(self):
        centers, frames, bases_R, bases_p = _chain_shape(self.angles, self.offsets, self.delta)
        return centers, frames, _planes(bases_R, self.u), bases_p

    def contact_loads(self) -> np.ndarray:
        """The obstacle's force and moment (about the origin) on each segment, last step."""
        out = np.zeros((len(self.chains), 2, 3))
        for k, point, force, _ in self.contacts:
            out[k, 0] += force
            out[k, 1] += _cross(point, force)
        return out

    def couple(self):
        """Hand each chain its in-plane gravity, distal end load and obstacle section."""
        centers, _, planes, bases_p = self.geometry()
        _, _, dist_F, dist_M = _distal_loads(centers, self.masses, self.gravity, self.tip,
                                             self.transmitted)
        torque = dist_M - _cross(centers[:, -1], dist_F)  # about each end-disk centre
        g_in = self.gravity @ planes            # (n_seg, 3): along U, Z, U x Z
        f_in = np.einsum("ki,kij->kj", dist_F, planes)
        t_in = np.einsum("ki,ki->k", torque, planes[:, :, 2])
        sections = _sections(self.obstacle, planes, bases_p)
        for ch in self.chains:
            k, scale = ch.k, ch.mass / ch.body_mass
            ch.space_gravity = (float(g_in[k, 0]) * scale, float(g_in[k, 1]) * scale)
            ch.end_force = (float(f_in[k, 0]), float(f_in[k, 1]))
            ch.end_torque = float(t_in[k])
            if self.obstacle is not None:
                ch.set_section(sections[k])
        return planes, bases_p

    def relax(self, max_steps, record_every=None, history=None) -> bool:
        """Step until every disk angle rests (two calm windows in a row) or ``max_steps``."""
        calm = 0
        while self.steps < max_steps:
            planes, origins = self.couple()
            for ch in self.chains:
                ch.step(_COUPLE_EVERY, record_last=self.obstacle is not None)
            self.steps += _COUPLE_EVERY
            self.windows += 1
            new = np.stack([ch.angles() for ch in self.chains])
            self.residual = float(np.max(np.abs(new - self.angles)))
            self.angles = new
            if self.obstacle is not None:
                self.contacts = [(ch.k, origins[ch.k] + px * planes[ch.k][:, 0]
                                  + py * planes[ch.k][:, 1],
                                  fx * planes[ch.k][:, 0] + fy * planes[ch.k][:, 1], j)
                                 for ch in self.chains for j, (px, py), (fx, fy) in ch.contacts]
            if history is not None and self.windows % record_every == 0:
                history.append((self.steps, self.angles.copy()))
            calm = calm + 1 if self.residual < _TOL else 0
            if calm >= 2:
                return True
        return False

    def contact_relaxation(self) -> float:
        """Relaxation factor for the contact loads passed to the proximal segments.

        The segment touching the obstacle resolves the contact with its base held
        fixed, so it over-estimates the force by ``1 + C_prox / C_own`` (``C``: the
        compliance of the contact point along the contact normal due to the segment's
        own joints proximal to it and due to all proximal segments' joints, ``sum of
        ((axis x (x - pivot)) . n)^2 / k``). Passing on ``C_own / (C_own + C_prox)``
        of the residual solves the linearised interface in one update; the smallest
        factor over the contacts keeps every update from overshooting.
        """
        centers, frames, planes, _ = self.geometry()
        pivots = centers - self.offsets[:, None, None] * frames[..., :, 2]
        stiff = np.array([ch.kj for ch in self.chains])
        factor = 1.0
        for k, point, force, j in self.contacts:
            norm = float(np.linalg.norm(force))
            if norm == 0.0:
                continue
            n = force / norm
            arms = _cross(planes[:, None, :, 2], point - pivots) @ n  # (n_seg, n_disks)
            c_own = float(np.sum(arms[k, :j + 1] ** 2)) / stiff[k]
            c_prox = float(np.sum(arms[:k] ** 2 / stiff[:k, None]))
            if c_own + c_prox > 0:
                factor = min(factor, c_own / (c_own + c_prox))
        return factor

    def settle(self, max_steps, record_every=None, history=None) -> bool:
        """Relax; with an obstacle, iterate the contact loads passed to the proximal
        segments to their fixed point (a partitioned coupling, as in fluid-structure
        co-simulation; see ``contact_relaxation``), relaxing again after each update."""
        if self.obstacle is None:
            return self.relax(max_steps, record_every, history)
        # an inner relaxation may jam while the contact loads are far off: cap it
        rested = self.relax(min(max_steps, self.steps + _INNER_STEPS), record_every, history)
        scale = np.array([1.0, 1.0 / _MOMENT_ARM])[None, :, None]  # moments -> newtons
        n_seg = len(self.chains)
        # bracket [low, high] of each load's size with the residuals at its ends
        low, high = np.zeros(n_seg), np.full(n_seg, np.inf)
        r_low, r_high = np.full(n_seg, np.nan), np.full(n_seg, np.nan)
        side = np.zeros(n_seg, dtype=int)  # the end that moved last: -1 low, +1 high
        omega = 1.0
        while True:
            raw = self.contact_loads()
            if self.contacts:
                omega = self.contact_relaxation()
            # the size of each segment's contact load is iterated, its direction and point
            # of application (geometry, no feedback gain) are taken as found: relaxed by
            # the compliance ratio until the fixed point is bracketed, then regula falsi
            # (Illinois variant) inside the bracket
            size_raw = np.linalg.norm(raw[:, 0], axis=-1)
            size_old = np.linalg.norm(self.transmitted[:, 0], axis=-1)
            r = size_raw - size_old
            up, down = r > 0, r < 0
            r_high = np.where(up & (side == -1), r_high / 2, r_high)
            r_low = np.where(down & (side == 1), r_low / 2, r_low)
            low, r_low = np.where(up, np.maximum(low, size_old), low), np.where(up, r, r_low)
            high, r_high = (np.where(down, np.minimum(high, size_old), high),
                            np.where(down, r, r_high))
            side = np.where(up, -1, np.where(down, 1, side))
            size_new = size_old + omega * r
            bracketed = np.isfinite(high) & np.isfinite(r_low) & (high > low)
            with np.errstate(invalid="ignore", divide="ignore"):
                falsi = low - r_low * (high - low) / (r_high - r_low)
            size_new = np.where(bracketed & np.isfinite(falsi), falsi, size_new)
            touching = size_raw > 0
            ratio = np.where(touching, size_new / np.where(touching, size_raw, 1.0), 0.0)
            kept = np.where(size_old > 0, size_new / np.where(size_old > 0, size_old, 1.0), 0.0)
            update = np.where(touching[:, None, None], ratio[:, None, None] * raw,
                              kept[:, None, None] * self.transmitted)
            if rested and np.max(np.abs((update - self.transmitted) * scale)) < _FORCE_TOL:
                return True
            if self.steps >= max_steps:
                return False
            self.transmitted = update
            rested = self.relax(min(max_steps, self.steps + _INNER_STEPS), record_every, history)


def _check_robot(robot) -> Robot:
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a snakelab.robot.Robot, got {type(robot).__name__}")
    lo, hi = LIMITS["disks"]
    if robot.n_segments * robot.n_disks > hi:
        raise ValueError(f"robot must have at most {hi} disks in all to settle (each is a pymunk "
                         f"body), got {robot.n_segments} segments x {robot.n_disks} disks")
    return robot


def _simulate(robot, configs, gravity, tip_load, obstacle, bending_stiffness, disk_mass,
              joint_limit, max_steps, record_every) -> dict:
    """Check the arguments, build the chains and settle them (``settle``'s common part)."""
    _check_robot(robot)
    configs = robot.check_configs(configs)
    if configs.shape != (robot.n_segments, 2):
        raise ValueError(f"configs must be ONE configuration of shape ({robot.n_segments}, 2), "
                         f"got {configs.shape} (settle a batch frame by frame)")
    n_seg, n_disks = robot.n_segments, robot.n_disks
    g = _check_vector(gravity, "gravity", "m/s^2", LIMITS["gravity"])
    tip = _check_tip_load(tip_load)
    obstacle = as_obstacle(obstacle)
    EI = _per_segment(bending_stiffness, n_seg, "bending_stiffness", "EI in N m^2",
                      *LIMITS["bending_stiffness"])
    masses = _per_segment(disk_mass, n_seg, "disk_mass", "kg per disk", *LIMITS["disk_mass"],
                          allow_zero=True)
    limits = _check_joint_limit(joint_limit, robot)
    max_steps = check_int_range(max_steps, "max_steps", *LIMITS["max_steps"])
    if record_every is not None:
        record_every = check_int_range(record_every, "record_every", 1, max_steps)

    phi = kinematics.THETA0 - configs[:, 0]
    delta = configs[:, 1]
    rest = phi / n_disks
    if limits is not None and np.any(np.abs(rest) > limits + 1e-12):
        k = int(np.argmax(np.abs(rest) - limits))
        raise ValueError(f"configs: segment {k} bends {np.degrees(rest[k]):.2f} deg per joint, "
                         f"beyond joint_limit {np.degrees(limits[k]):.2f} deg")
    if obstacle is not None and _base_clearance(obstacle, robot) <= 0:
        raise ValueError("obstacle must leave the robot's fixed base disk (radius "
                         f"{robot.disk_radius} m at the origin) free, got {obstacle.to_dict()}")
    ds = np.asarray(robot.segment_lengths) / n_disks
    offsets = _pivot_offsets(rest, ds)
    commanded_angles = rest[:, None] * np.arange(1, n_disks + 1)

    chains = [_SegmentChain(k, robot, rest[k], offsets[k], EI[k], masses[k],
                            None if limits is None else limits[k], obstacle)
              for k in range(n_seg)]
    sim = _CoSimulation(chains, commanded_angles.copy(), offsets, delta, masses, g, tip,
                        obstacle)
    history = [(0, sim.angles.copy())] if record_every is not None else None
    converged = sim.settle(max_steps, record_every, history)
    if history is not None and history[-1][0] != sim.steps:
        history.append((sim.steps, sim.angles.copy()))

    return {"sim": sim, "converged": converged, "history": history, "configs": configs,
            "commanded_angles": commanded_angles, "g": g, "tip": tip, "masses": masses}


_SETTLE_PARAMETERS = """robot : snakelab.robot.Robot
        Segment lengths, disk count and size; at most ``LIMITS["disks"][1]`` disks in all.
    configs : array_like of float, shape (n_seg, 2)
        ONE commanded configuration, rows ``[theta_L, delta]`` [rad].
    gravity : array_like of float, shape (3,)
        Gravity [m/s^2] in the base frame, magnitude at most ``LIMITS["gravity"]``; the
        default ``(0, 0, -9.81)`` has the robot pointing up.
    tip_load : float or array_like of float, shape (3,)
        At the centre of the last end disk: a number ``>= 0`` is a force [N] along the base
        frame's ``-z``, a 3-vector the force [N]; magnitude at most ``LIMITS["tip_load"]``.
    obstacle : None, SphereObstacle, PlaneObstacle or dict
        A rigid, frictionless obstacle (or its ``to_dict()`` form); it must leave the fixed
        base disk free.
    bending_stiffness : float or array_like of float, shape (n_seg,)
        ``EI`` [N m^2], one value or one per segment, in ``LIMITS["bending_stiffness"]``.
    disk_mass : float or array_like of float, shape (n_seg,)
        Mass per disk [kg], one value or one per segment, in ``LIMITS["disk_mass"]``.
    joint_limit : None, float or {'disks'}
        ``None`` (no limits), the largest bend per joint [rad] in ``(0, pi)``, or
        ``"disks"``: where neighbouring disk rims touch, ``2 atan((ds - t) / (2 r))``.
    max_steps : int
        Step budget of the relaxation, in ``LIMITS["max_steps"]``."""


def settle_detailed(robot: Robot, configs, gravity=GRAVITY, tip_load=0.0, obstacle=None, *,
                    bending_stiffness=DEFAULT_BENDING_STIFFNESS, disk_mass=DEFAULT_DISK_MASS,
                    joint_limit=None, max_steps=_MAX_STEPS, record_every=None) -> SettleResult:
    """Settle one configuration and return everything found, as a ``SettleResult``.

    Base frame of the robot, SI units, radians (see the module docstring for the model).

    Parameters
    ----------
    {parameters}
    record_every : int or None
        ``None``, or the number of coupling windows (of 10 steps) between two snapshots of
        the disk angles in ``SettleResult.history_angles`` (at most ``max_steps``).

    Returns
    -------
    SettleResult
        The settled and the commanded shape, the relaxation's diagnostics, the contact
        forces and the moments the planar model neglects.

    Raises
    ------
    TypeError
        ``robot`` is not a ``Robot``, or an argument has the wrong type.
    ValueError
        An argument out of its range (``LIMITS``), a configuration beyond ``joint_limit``,
        or an obstacle that touches the fixed base disk.

    See Also
    --------
    settle : only the settled shape, with a warning when the chain did not come to rest.

    Examples
    --------
    >>> import numpy as np
    >>> from snakelab.robot import Robot
    >>> config = np.array([[np.pi / 2 - 0.6, 0.3], [np.pi / 2 - 0.4, 2.4], [np.pi / 2 - 0.7, -1.0]])
    >>> result = settle_detailed(Robot(), config, tip_load=0.1)
    >>> result.converged, result.disk_angles.shape
    (True, (3, 8))
    >>> bool(np.degrees(result.model_error()).max() > 1.0)  # the load bends the robot
    True
    """
    run = _simulate(robot, configs, gravity, tip_load, obstacle, bending_stiffness, disk_mass,
                    joint_limit, max_steps, record_every)
    sim, history, g, tip, masses = run["sim"], run["history"], run["g"], run["tip"], run["masses"]
    n_seg, n_disks = robot.n_segments, robot.n_disks
    # final geometry and diagnostics at the settled angles
    centers, frames, planes, bases_p = sim.geometry()
    contact_loads = sim.contact_loads()
    own_F, own_M, dist_F, dist_M = _distal_loads(centers, masses, g, tip, contact_loads)
    base_M = own_M + dist_M - _cross(bases_p, own_F + dist_F)
    # [in-plane bending (about U x Z), out-of-plane bending (about U), torsion (about Z)]
    base_moments = np.einsum("ki,kij->kj", base_M, planes)[:, [2, 0, 1]]
    shape = RobotShape(centers, frames, frames[:, -1].copy(), centers[:, -1].copy())
    if sim.contacts:
        c_seg = np.array([c[0] for c in sim.contacts], dtype=int)  # (k, point, force, disk)
        c_pts = np.array([c[1] for c in sim.contacts])
        c_F = np.array([c[2] for c in sim.contacts])
    else:
        c_seg, c_pts, c_F = np.zeros(0, dtype=int), np.zeros((0, 3)), np.zeros((0, 3))
    return SettleResult(
        shape=shape, commanded=robot.shape(run["configs"]), disk_angles=sim.angles,
        commanded_angles=run["commanded_angles"], pivot_offsets=sim.offsets, planes=planes,
        plane_origins=bases_p, steps=sim.steps, converged=run["converged"],
        residual=sim.residual,
        base_moments=base_moments, contact_points=c_pts, contact_forces=c_F,
        contact_segments=c_seg,
        history_steps=np.array([h[0] for h in history or []], dtype=int),
        history_angles=(np.stack([h[1] for h in history]) if history
                        else np.zeros((0, n_seg, n_disks))),
        sections=_sections(sim.obstacle, planes, bases_p))


def settle(robot: Robot, configs, gravity=GRAVITY, tip_load=0.0, obstacle=None, *,
           bending_stiffness=DEFAULT_BENDING_STIFFNESS, disk_mass=DEFAULT_DISK_MASS,
           joint_limit=None, max_steps=_MAX_STEPS) -> RobotShape:
    """The true (settled) shape of one commanded configuration.

    Every keyword is a plain JSON value (numbers, lists, ``None``, strings, the obstacle's
    dict), so ``physics_options`` can go into a cache manifest. With gravity, tip load and
    obstacle off this is the constant-curvature shape.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    snakelab.robot.RobotShape
        Laid out exactly like ``robot.shape(configs)``: ``disk_centers`` ``(n_seg,
        n_disks, 3)``, ``disk_frames`` ``(n_seg, n_disks, 3, 3)``, ``end_rotations``
        ``(n_seg, 3, 3)`` (the true ``R^0_k``) and ``end_positions`` ``(n_seg, 3)``, in the
        base frame [m].

    Raises
    ------
    TypeError, ValueError
        As ``settle_detailed``.

    Warns
    -----
    RuntimeWarning
        The chain did not come to rest within ``max_steps``.

    See Also
    --------
    settle_detailed : the same with every diagnostic.

    Examples
    --------
    >>> import numpy as np
    >>> from snakelab.robot import Robot
    >>> robot = Robot()
    >>> straight = np.array([[np.pi / 2, 0.0]] * 3)
    >>> shape = settle(robot, straight, gravity=(0.0, 0.0, 0.0))
    >>> bool(np.allclose(shape.disk_centers, robot.shape(straight).disk_centers))
    True
    """
    run = _simulate(robot, configs, gravity, tip_load, obstacle, bending_stiffness, disk_mass,
                    joint_limit, max_steps, None)
    sim = run["sim"]
    if not run["converged"]:
        warnings.warn(f"physics.settle: the chain did not come to rest within {max_steps} steps "
                      f"(last disk-angle change {sim.residual:.2e} rad)", RuntimeWarning,
                      stacklevel=2)
    centers, frames, _, _ = sim.geometry()
    return RobotShape(centers, frames, frames[:, -1].copy(), centers[:, -1].copy())


for _fn in (settle_detailed, settle):  # one text for the parameters both take
    if _fn.__doc__:  # None under python -OO
        _fn.__doc__ = _fn.__doc__.replace("{parameters}", _SETTLE_PARAMETERS)
del _fn


def sphere_against(robot: Robot, configs, segment: int = -1, disk: int | None = None,
                   radius: float = 0.008, depth: float = 0.001, side: int = 1) -> SphereObstacle:
    """A sphere pressing ``depth`` into the side of one disk of the *commanded* shape.

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The robot.
    configs : array_like of float, shape (n_seg, 2)
        One commanded configuration [rad].
    segment : int
        Index of the segment (0-based; negative counts from the tip).
    disk : int or None
        Index of the disk within the segment; ``None`` is the middle one.
    radius : float
        Radius of the sphere [m], in ``(0, LIMITS["obstacle_radius"]]``.
    depth : float
        How far [m] the sphere reaches into the disk's rim; ``0`` just touches it, a
        negative depth leaves a gap; ``|depth| <= LIMITS["contact_depth"]``.
    side : {1, -1}
        ``1``: on the side of the bending direction (the inside of the bend); ``-1``:
        opposite.

    Returns
    -------
    SphereObstacle
        The sphere, in the segment's bending plane.

    Raises
    ------
    ValueError
        A bad configuration, index, radius, depth or side.

    Examples
    --------
    >>> import numpy as np
    >>> from snakelab.robot import Robot
    >>> robot = Robot()
    >>> straight = np.array([[np.pi / 2, 0.0]] * 3)
    >>> ball = sphere_against(robot, straight, segment=1, disk=3, radius=0.01, depth=0.0)
    >>> centre = robot.shape(straight).disk_centers[1, 3]
    >>> round(float(ball.contains(centre)) / robot.disk_radius, 9)  # the rim just touches it
    1.0
    """
    _check_robot(robot)
    configs = robot.check_configs(configs)
    if configs.shape != (robot.n_segments, 2):
        raise ValueError(f"configs must be one configuration ({robot.n_segments}, 2), "
                         f"got {configs.shape}")
    k = range(robot.n_segments)[segment]
    j = robot.n_disks // 2 if disk is None else range(robot.n_disks)[disk]
    radius = _bounded_float(radius, "radius", LIMITS["obstacle_radius"], "m")
    depth = float(as_float_array(depth, "depth"))
    if abs(depth) > LIMITS["contact_depth"]:
        raise ValueError(f"depth must lie in [-{LIMITS['contact_depth']:g}, "
                         f"{LIMITS['contact_depth']:g}] m, got {depth!r}")
    if side not in (1, -1):
        raise ValueError(f"side must be 1 or -1, got {side!r}")
    shape = robot.shape(configs)
    base_R = np.eye(3) if k == 0 else shape.end_rotations[k - 1]
    u = base_R @ np.array([np.cos(configs[k, 1]), -np.sin(configs[k, 1]), 0.0])
    normal = _cross(u, base_R[:, 2])
    lateral = side * _cross(shape.disk_frames[k, j][:, 2], normal)
    centre = shape.disk_centers[k, j] + lateral * (robot.disk_radius + radius - depth)
    return SphereObstacle(tuple(centre), radius)
