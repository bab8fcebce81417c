"""Moving robots: smooth configuration trajectories and their rendered stereo sequences with events.

A trajectory is a configuration ``(n_frames, n_seg, 2)`` (rows ``[theta_L, delta]``)
sampled at a frame rate (30 fps by default). Motions are made in the segments' *bend
vectors* ``b = phi (cos delta, sin delta)`` (``phi = theta0 - theta_L``; see
``kinematics.bend_vectors``), where a segment passing through straight is smooth:

* ``random_trajectory``: smoothed random waypoints. The waypoints are drawn like the data
  sets' workspace (``dataset.sample_workspace``: bend uniform in ``[0, max_bend]``, plane
  uniform) and are the control points of a uniform cubic B-spline
  (``scipy.interpolate.BSpline``), which stays inside the workspace (a convex disk holds
  the convex hull of its control points) and is twice continuously differentiable. Time
  is scaled so that the speed ``|db/dt|`` of every segment stays below ``max_speed`` and
  its acceleration ``|d^2 b / dt^2|`` below ``max_accel``; the faster bound of the two
  decides, so a trajectory touches one of them.
* ``bend_sweep`` (one segment bends up and back in a fixed plane) and ``plane_rotation``
  (one segment at a fixed bend turns its bending plane through 360 deg, so its Euler
  angles cross +-180 deg), scripted motions for teaching.
* ``scripted_motion``: a second generator, for testing a tracker on motions unlike those
  it was tuned on: minimum-jerk point-to-point moves with pauses, constant-speed moves
  that stop dead, oscillating sweeps, and a robot that sits still, at any speed factor.

``make_trajectories(n, n_frames, seed, ...)`` makes a seeded set (trajectory ``i`` depends
only on ``(seed, i)``), cached under ``snakelab.cache`` like the data sets.
``render_sequence`` renders a trajectory with ``render.render_shape`` frame by frame, with
optional events: ``Occlusion`` (a grey shaft, ``render.Occluder``, slides in front of one
segment, hides it for a stretch of frames and slides out again), ``NoiseBurst`` (more
sensor noise for a stretch) and ``BrightnessChange`` (a gain from a frame on, or for a
stretch). Frame ``i`` is drawn from ``sequence_rng(seed, i)``: same seed, same bytes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.interpolate import BSpline

from . import cache, engine, kinematics
from ._checks import as_float_array, as_generator, check_int_range, check_number_range
from .camera import StereoRig
from .dataset import max_bend, sample_workspace
from .render import Occluder, StereoFrame, check_render_options, render_shape
from .robot import Robot

__all__ = ["DEFAULT_FPS", "DEFAULT_MAX_ACCEL", "DEFAULT_MAX_SPEED", "MOTION_KINDS", "BrightnessChange", "NoiseBurst",
           "Occlusion", "Trajectory", "bend_sweep", "events_manifest", "make_trajectories", "motion_statistics",
           "plane_rotation", "random_trajectory", "render_sequence", "scripted_motion", "sequence_rng"]

DEFAULT_FPS = 30.0
"""Frame rate of the trajectories [1/s] (video rate)."""

DEFAULT_MAX_SPEED = float(np.radians(30.0))
"""Largest bend-vector speed of a segment [rad/s] (30 deg/s)."""

DEFAULT_MAX_ACCEL = float(np.radians(60.0))
"""Largest bend-vector acceleration of a segment [rad/s^2] (60 deg/s^2)."""

_SAMPLES_PER_KNOT = 24


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A configuration trajectory sampled at a frame rate.

    Parameters
    ----------
    configs : numpy.ndarray, shape (n_frames, n_seg, 2)
        Rows ``[theta_L, delta]`` [rad] per frame.
    fps : float
        Frame rate [1/s].
    name : str
        What made it (e.g. ``"random 3"``, ``"bend sweep of segment 2"``).

    Examples
    --------
    >>> traj = bend_sweep(60, segment=2)
    >>> traj.configs.shape, traj.targets(Robot()).shape, round(traj.duration, 3)
    ((60, 3, 2), (60, 3, 3), 1.967)
    """

    configs: np.ndarray
    fps: float = DEFAULT_FPS
    name: str = ""

    def __post_init__(self):
        configs = kinematics.check_configs(self.configs)
        if configs.ndim != 3:
            raise ValueError(f"configs must have shape (n_frames, n_seg, 2), got {configs.shape}")
        configs = configs.copy()
        configs.setflags(write=False)
        object.__setattr__(self, "configs", configs)
        object.__setattr__(self, "fps", check_number_range(self.fps, "fps", 0.0, 1000.0, "1/s",
                                                           low_open=True))

    def __len__(self) -> int:
        return int(self.configs.shape[0])

    @property
    def duration(self) -> float:
        """Time from the first to the last frame [s] (float)."""
        return (len(self) - 1) / self.fps

    @property
    def times(self) -> np.ndarray:
        """Time of every frame [s], ``(n_frames,)``."""
        return np.arange(len(self)) / self.fps

    @cached_property
    def bend(self) -> np.ndarray:
        """Bend vectors ``(n_frames, n_seg, 2)`` [rad]."""
        return kinematics.bend_vectors(self.configs)

    def targets(self, robot: Robot | None = None) -> np.ndarray:
        """True ZYX Euler angles of every end disk, ``(n_frames, n_seg, 3)`` [rad].

        Parameters
        ----------
        robot : snakelab.robot.Robot or None
            The robot (its segment count must match; default ``Robot(n_segments)``).

        Returns
        -------
        numpy.ndarray
            ``robot.euler_targets(configs)``.
        """
        robot = Robot(n_segments=self.configs.shape[1]) if robot is None else robot
        return robot.euler_targets(self.configs)


def motion_statistics(trajectory: Trajectory) -> dict:
    """Speed and acceleration of every segment's bend vector, by finite differences.

    Parameters
    ----------
    trajectory : Trajectory
        At least three frames.

    Returns
    -------
    dict
        ``max_speed``, ``rms_speed`` [rad/s], ``max_accel``, ``rms_accel`` [rad/s^2]: lists,
        one per segment.

    Examples
    --------
    >>> s = motion_statistics(random_trajectory(300, 0))
    >>> bool(max(s["max_speed"]) <= DEFAULT_MAX_SPEED * 1.01)
    True
    """
    b = trajectory.bend
    if len(b) < 3:
        raise ValueError("motion_statistics needs a trajectory of at least 3 frames")
    v = np.linalg.norm(np.diff(b, axis=0), axis=-1) * trajectory.fps
    a = np.linalg.norm(np.diff(b, 2, axis=0), axis=-1) * trajectory.fps ** 2
    return {"max_speed": v.max(axis=0).tolist(), "rms_speed": np.sqrt(np.mean(v ** 2, 0)).tolist(),
            "max_accel": a.max(axis=0).tolist(), "rms_accel": np.sqrt(np.mean(a ** 2, 0)).tolist()}


# ====================================================================== motions

def _check_common(n_frames, fps):
    return (check_int_range(n_frames, "n_frames", 2, 1_000_000),
            check_number_range(fps, "fps", 0.0, 1000.0, "1/s", low_open=True))


def random_trajectory(n_frames: int, rng, *, n_segments: int = 3, workspace: str = "standard",
                      fps: float = DEFAULT_FPS, max_speed: float = DEFAULT_MAX_SPEED,
                      max_accel: float = DEFAULT_MAX_ACCEL) -> Trajectory:
    """A smooth random motion: a B-spline through random waypoints, time-scaled to the bounds.

    Parameters
    ----------
    n_frames : int
        Frames, in ``[2, 1e6]``.
    rng : numpy.random.Generator or int
        Generator or seed of the waypoints.
    n_segments : int
        Segments.
    workspace : {'standard', 'wide'}
        Bending up to 45 or 70 deg (``dataset.WORKSPACES``).
    fps : float
        Frame rate [1/s].
    max_speed : float
        Largest bend-vector speed of a segment [rad/s], in ``(0, 100]``.
    max_accel : float
        Largest bend-vector acceleration [rad/s^2], in ``(0, 1e4]``.

    Returns
    -------
    Trajectory
        The motion (the larger of the two time scales the bounds ask for is used).

    Raises
    ------
    TypeError, ValueError
        A bad argument (named in the message).

    Examples
    --------
    >>> a, b = random_trajectory(90, 4), random_trajectory(90, 4)
    >>> a.configs.tobytes() == b.configs.tobytes()
    True
    """
    n_frames, fps = _check_common(n_frames, fps)
    v_max = check_number_range(max_speed, "max_speed", 0.0, 100.0, "rad/s", low_open=True)
    a_max = check_number_range(max_accel, "max_accel", 0.0, 1e4, "rad/s^2", low_open=True)
    top = max_bend(workspace)
    rng = as_generator(rng)
    duration = (n_frames - 1) / fps
    n_ctrl = 8
    ctrl = kinematics.bend_vectors(sample_workspace(n_ctrl, rng, n_segments, workspace))  # (n_ctrl, n_seg, 2)
    while True:
        knots = np.arange(-3, n_ctrl + 1, dtype=float)   # uniform: valid on [0, n_ctrl - 3]
        spline = BSpline(knots, ctrl, 3, extrapolate=False)
        u = np.linspace(0.0, n_ctrl - 3, (n_ctrl - 3) * _SAMPLES_PER_KNOT + 1)
        # the largest speed and acceleration on [0, u] (per unit of u), for every grid point u
        speed = np.maximum.accumulate(np.linalg.norm(spline.derivative(1)(u), axis=-1).max(axis=-1))
        accel = np.maximum.accumulate(np.linalg.norm(spline.derivative(2)(u), axis=-1).max(axis=-1))

        def needed(tau, speed=speed, accel=accel):  # s per knot interval the sampled part asks for
            i = min(int(np.ceil(duration / tau * _SAMPLES_PER_KNOT)), len(speed) - 1)
            return max(speed[i] / v_max, np.sqrt(accel[i] / a_max), 1e-9)
        hi = needed(1e-300)
        if duration / hi <= n_ctrl - 3:
            break
        more = int(np.ceil(duration / hi)) + 3 - n_ctrl + 4
        ctrl = np.concatenate([ctrl, kinematics.bend_vectors(sample_workspace(more, rng, n_segments, workspace))])
        n_ctrl = len(ctrl)
    lo = 1e-9  # the shortest time scale whose sampled part keeps both bounds: bisection
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if mid >= needed(mid) else (mid, hi)
    tau = hi
    b = spline(np.minimum(np.arange(n_frames) / fps / tau, n_ctrl - 3))
    phi = np.hypot(b[..., 0], b[..., 1])
    b = b * np.minimum(1.0, top / np.maximum(phi, 1e-300))[..., None]  # rounding only
    return Trajectory(kinematics.configurations_from_bend(b), fps, "random")


def _scripted_base(n_segments: int, base):
    if base is None:
        return np.tile([kinematics.THETA0 - np.radians(15.0), 0.0], (n_segments, 1))
    base = kinematics.check_configs(as_float_array(base, "base"))
    if base.shape != (n_segments, 2):
        raise ValueError(f"base must have shape ({n_segments}, 2) (one [theta_L, delta] per "
                         f"segment), got {base.shape}")
    return base


def _check_segment(segment, n_segments: int) -> int:
    return check_int_range(segment, "segment (1-based)", 1, n_segments) - 1


def bend_sweep(n_frames: int, segment: int = 1, *, bend: float = np.radians(40.0), delta: float = 0.0,
               n_segments: int = 3, base=None, fps: float = DEFAULT_FPS) -> Trajectory:
    """One segment bends from straight to ``bend`` and back (a cosine), the others hold still.

    Parameters
    ----------
    n_frames : int
        Frames.
    segment : int
        The moving segment, 1 (proximal) .. ``n_segments``.
    bend : float
        Largest bending angle ``theta0 - theta_L`` [rad], in ``[0, pi]``.
    delta : float
        The bending plane [rad].
    n_segments : int
        Segments.
    base : array_like or None
        ``(n_segments, 2)`` configuration of the others (default: each bent 15 deg).
    fps : float
        Frame rate [1/s].

    Returns
    -------
    Trajectory
        The sweep.

    Examples
    --------
    >>> traj = bend_sweep(31, segment=1)
    >>> round(float(np.degrees(kinematics.THETA0 - traj.configs[15, 0, 0])), 6)
    40.0
    """
    n_frames, fps = _check_common(n_frames, fps)
    k = _check_segment(segment, n_segments)
    bend = check_number_range(bend, "bend", 0.0, np.pi, "rad")
    configs = np.repeat(_scripted_base(n_segments, base)[None], n_frames, axis=0)
    s = 0.5 * (1 - np.cos(2 * np.pi * np.arange(n_frames) / (n_frames - 1)))
    configs[:, k, 0] = kinematics.THETA0 - bend * s
    configs[:, k, 1] = delta
    return Trajectory(configs, fps, f"bend sweep of segment {k + 1}")


def plane_rotation(n_frames: int, segment: int = 1, *, bend: float = np.radians(30.0),
                   turns: float = 1.0, start: float = -np.pi, n_segments: int = 3, base=None,
                   fps: float = DEFAULT_FPS) -> Trajectory:
    """One segment at a fixed bend turns its bending plane ``delta`` at constant rate.

    Parameters
    ----------
    n_frames : int
        Frames.
    segment : int
        The moving segment, 1 (proximal) .. ``n_segments``.
    bend : float
        Its bending angle ``theta0 - theta_L`` [rad], in ``[0, pi]``.
    turns : float
        Full turns of the plane over the trajectory (negative: the other way).
    start : float
        The plane's first angle [rad].
    n_segments : int
        Segments.
    base : array_like or None
        ``(n_segments, 2)`` configuration of the others (default: each bent 15 deg).
    fps : float
        Frame rate [1/s].

    Returns
    -------
    Trajectory
        The rotation (``delta`` wrapped to ``(-pi, pi]``).

    Examples
    --------
    >>> traj = plane_rotation(90, segment=3)
    >>> bool(np.ptp(traj.configs[:, 2, 1]) > 6.0)  # delta sweeps all the way round
    True
    """
    n_frames, fps = _check_common(n_frames, fps)
    k = _check_segment(segment, n_segments)
    bend = check_number_range(bend, "bend", 0.0, np.pi, "rad")
    turns = check_number_range(turns, "turns", -100.0, 100.0)
    configs = np.repeat(_scripted_base(n_segments, base)[None], n_frames, axis=0)
    d = start + 2 * np.pi * turns * np.arange(n_frames) / (n_frames - 1)
    configs[:, k, 0] = kinematics.THETA0 - bend
    configs[:, k, 1] = np.arctan2(np.sin(d), np.cos(d))
    return Trajectory(configs, fps, f"plane rotation of segment {k + 1}")


MOTION_KINDS = ("moves", "stops", "sweeps", "still")
"""Kinds of ``scripted_motion``, the second generator of motions (see its docstring)."""

_NOMINAL_SPEED = float(np.radians(20.0))  # mean bend-vector speed of a move at speed factor 1 [rad/s]


def _quintic(tau: np.ndarray) -> np.ndarray:
    """The minimum-jerk profile ``10 t^3 - 15 t^4 + 6 t^5`` on ``[0, 1]`` (rest to rest)."""
    return tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)


def scripted_motion(kind: str, n_frames: int, rng, *, speed: float = 1.0, n_segments: int = 3,
                    workspace: str = "standard", fps: float = DEFAULT_FPS) -> Trajectory:
    """A motion of a second generator, unlike ``random_trajectory``'s smooth splines.

    In the segments' bend vectors, from a random workspace configuration
    (``dataset.sample_workspace``), with targets drawn like it:

    * ``"moves"``: point-to-point moves to random targets, each a minimum-jerk profile
      (rest to rest) whose mean speed is ``20 deg/s x speed`` for the segment that moves
      most, separated by pauses of 0.2-1 s;
    * ``"stops"``: moves at constant speed ``20 deg/s x speed`` that stop dead at their
      target (a jump of the velocity at both ends), then hold for 0.2-1 s;
    * ``"sweeps"``: every segment oscillates about a configuration, at 0.2-0.5 Hz times
      ``speed`` with a bend amplitude of 5-15 deg per segment;
    * ``"still"``: the robot sits still (``speed`` is not used).

    Bend vectors stay within the workspace's largest bend (linear moves between points
    of the disk do; sweeps are clipped to it).

    Parameters
    ----------
    kind : {"moves", "stops", "sweeps", "still"}
        The motion (``MOTION_KINDS``).
    n_frames : int
        Frames, in ``[2, 1e6]``.
    rng : numpy.random.Generator or int
        Generator or seed.
    speed : float
        Speed factor, in ``(0, 100]`` (durations divided, rates multiplied by it).
    n_segments : int
        Segments.
    workspace : {'standard', 'wide'}
        Bending up to 45 or 70 deg.
    fps : float
        Frame rate [1/s].

    Returns
    -------
    Trajectory
        Named ``"<kind> x<speed>"``.

    Raises
    ------
    ValueError
        An unknown kind or a bad argument (named in the message).

    Examples
    --------
    >>> still = scripted_motion("still", 30, 0)
    >>> bool(np.all(still.configs == still.configs[0]))
    True
    >>> fast, slow = (scripted_motion("stops", 300, 1, speed=s) for s in (4.0, 1.0))
    >>> s_fast, s_slow = (max(motion_statistics(t)["max_speed"]) for t in (fast, slow))
    >>> round(float(s_fast / s_slow), 1)
    4.0
    """
    if kind not in MOTION_KINDS:
        raise ValueError(f"kind must be one of {MOTION_KINDS}, got {kind!r}")
    n_frames, fps = _check_common(n_frames, fps)
    speed = check_number_range(speed, "speed", 0.0, 100.0, low_open=True)
    rng = as_generator(rng)
    top = max_bend(workspace)

    def draw():
        return kinematics.bend_vectors(sample_workspace(1, rng, n_segments, workspace))[0]  # (n_seg, 2)
    t = np.arange(n_frames) / fps
    b = np.repeat(draw()[None], n_frames, axis=0)
    if kind == "sweeps":
        amp = np.radians(rng.uniform(5.0, 15.0, (n_segments, 1))) * rng.choice([-1.0, 1.0], (n_segments, 2))
        freq = rng.uniform(0.2, 0.5, (n_segments, 1)) * speed
        phase = rng.uniform(0.0, 2 * np.pi, (n_segments, 2))
        b = b + amp * np.sin(2 * np.pi * freq * t[:, None, None] + phase)
        phi = np.hypot(b[..., 0], b[..., 1])
        b = b * np.minimum(1.0, top / np.maximum(phi, 1e-300))[..., None]
    elif kind in ("moves", "stops"):
        here, start = b[0].copy(), 0.0
        while start < t[-1]:
            goal = draw()
            dist = float(np.max(np.linalg.norm(goal - here, axis=-1)))
            v = _NOMINAL_SPEED * speed
            duration = max(dist / v, 2.0 / fps)
            tau = np.clip((t - start) / duration, 0.0, 1.0)
            s = _quintic(tau) if kind == "moves" else tau
            moving = t >= start
            b[moving] = here + s[moving, None, None] * (goal - here)
            here, start = goal, start + duration + rng.uniform(0.2, 1.0)
    return Trajectory(kinematics.configurations_from_bend(b), fps, f"{kind} x{speed:g}")


def make_trajectories(n: int, n_frames: int, seed: int, *, n_segments: int = 3,
                      workspace: str = "standard", fps: float = DEFAULT_FPS,
                      max_speed: float = DEFAULT_MAX_SPEED, max_accel: float = DEFAULT_MAX_ACCEL,
                      cache_dir=None) -> list[Trajectory]:
    """A seeded set of random trajectories, cached (``snakelab.cache``).

    Parameters
    ----------
    n : int
        Trajectories, in ``[1, 10000]``.
    n_frames : int
        Frames of each.
    seed : int
        Seed (>= 0); trajectory ``i`` depends only on ``(seed, i)`` and the motion bounds.
    n_segments : int
        Segments.
    workspace : {'standard', 'wide'}
        Bending up to 45 or 70 deg.
    fps : float
        Frame rate [1/s].
    max_speed : float
        Largest bend-vector speed of a segment [rad/s].
    max_accel : float
        Largest bend-vector acceleration [rad/s^2].
    cache_dir : str, os.PathLike or None
        Cache folder (``None``: ``cache.default_cache_dir()``).

    Returns
    -------
    list of Trajectory
        Named ``"random <seed>/<i>"``.

    Examples
    --------
    >>> import tempfile
    >>> folder = tempfile.mkdtemp()
    >>> a = make_trajectories(2, 40, seed=3, cache_dir=folder)
    >>> b = make_trajectories(2, 40, seed=3, cache_dir=folder)  # from the cache
    >>> [t.name for t in b], a[1].configs.tobytes() == b[1].configs.tobytes()
    (['random 3/0', 'random 3/1'], True)
    """
    n = check_int_range(n, "n", 1, 10_000)
    n_frames, fps = _check_common(n_frames, fps)
    seed = check_int_range(seed, "seed", 0, 2**63 - 1)
    manifest = {"kind": "snakelab.trajectories", "code": engine.code_fingerprint(make_trajectories), "n": n,
                "n_frames": n_frames, "seed": seed, "n_segments": n_segments, "workspace": workspace,
                "fps": fps, "max_speed": float(max_speed), "max_accel": float(max_accel)}
    path = cache.resolve_cache_dir(cache_dir) / f"trajectories-{cache.manifest_key(manifest)}.npz"

    def build():
        trajs = [random_trajectory(n_frames, np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(i,))),
                                   n_segments=n_segments, workspace=workspace, fps=fps, max_speed=max_speed,
                                   max_accel=max_accel) for i in range(n)]
        return {"configs": np.stack([t.configs for t in trajs])}
    configs = cache.load_or_build(path, manifest, build)["configs"]
    return [Trajectory(c, fps, f"random {seed}/{i}") for i, c in enumerate(configs)]


# ====================================================================== rendering with events

def _check_span(start, stop, what: str) -> tuple[int, int]:
    start = check_int_range(start, f"{what} start", 0, 10**9)
    stop = check_int_range(stop, f"{what} stop", start + 1, 10**9)
    return start, stop


@dataclass(frozen=True)
class Occlusion:
    """A grey shaft slides in front of one segment, hides it in frames ``[start, stop)``, leaves.

    During ``ramp`` frames before ``start`` (and after ``stop``) the shaft approaches from
    (and leaves to) the side, so neighbouring frames see it partly cover the segment.

    Parameters
    ----------
    segment : int
        The hidden segment, 1 (proximal) .. n.
    start, stop : int
        The hidden frames ``[start, stop)``.
    radius : float
        The shaft's radius [m].
    offset : float
        Its distance in front of the segment's middle, towards the cameras [m].
    ramp : int
        Frames of sliding in and out.

    Examples
    --------
    >>> Occlusion(2, 30, 45).frames
    range(30, 45)
    """

    segment: int
    start: int
    stop: int
    radius: float = 0.006
    offset: float = 0.02
    ramp: int = 4

    def __post_init__(self):
        check_int_range(self.segment, "Occlusion segment", 1, 100)
        _check_span(self.start, self.stop, "Occlusion")
        check_number_range(self.radius, "Occlusion radius", 0.0, 0.05, "m", low_open=True)
        check_number_range(self.offset, "Occlusion offset", 0.0, 1.0, "m", low_open=True)
        check_int_range(self.ramp, "Occlusion ramp", 0, 1000)

    @property
    def frames(self) -> range:
        """The hidden frames (range)."""
        return range(self.start, self.stop)

    def occluder(self, rig: StereoRig, shape, i: int) -> Occluder | None:
        """The shaft in frame ``i`` of a shape, or None when it is out of the view.

        Parameters
        ----------
        rig : snakelab.camera.StereoRig
            The cameras.
        shape : snakelab.robot.RobotShape
            The robot's shape in that frame.
        i : int
            The frame.

        Returns
        -------
        snakelab.render.Occluder or None
            Along the segment's chord, in front of its middle; displaced sideways while
            sliding in or out.
        """
        if not self.start - self.ramp <= i < self.stop + self.ramp:
            return None
        centers = np.asarray(shape.disk_centers)[self.segment - 1]
        base = np.asarray(shape.base_position).reshape(3) if self.segment == 1 else \
            np.asarray(shape.disk_centers)[self.segment - 2][-1]
        first, last = base, centers[-1]
        view = rig.left.optical_axis + rig.right.optical_axis
        view = view / np.linalg.norm(view)
        chord = last - first
        along = chord - (chord @ view) * view
        length = float(np.linalg.norm(along))
        along = along / length if length > 1e-9 else np.cross(view, [0.0, 0.0, 1.0])
        side = np.cross(view, along)
        side = side / np.linalg.norm(side)
        centre = 0.5 * (first + last) - self.offset * view
        if i < self.start:
            shift = (self.start - i) / (self.ramp + 1)
        elif i >= self.stop:
            shift = (i - self.stop + 1) / (self.ramp + 1)
        else:
            shift = 0.0
        centre = centre + side * shift * 4 * self.radius
        half = 0.5 * max(length, 0.01) + 0.5 * self.radius
        return Occluder(centre - half * along, centre + half * along, radius=self.radius, n_pieces=4)


@dataclass(frozen=True)
class NoiseBurst:
    """More sensor noise in frames ``[start, stop)``.

    Parameters
    ----------
    start, stop : int
        The frames.
    noise_sigma : float
        Gaussian sensor noise [grey levels] in those frames (replaces the sequence's).

    Examples
    --------
    >>> NoiseBurst(10, 20, 25.0).noise_sigma
    25.0
    """

    start: int
    stop: int
    noise_sigma: float = 20.0

    def __post_init__(self):
        _check_span(self.start, self.stop, "NoiseBurst")
        check_number_range(self.noise_sigma, "NoiseBurst noise_sigma", 0.0, 64.0, "grey levels")


@dataclass(frozen=True)
class BrightnessChange:
    """A gain on the whole image from frame ``start`` on (until ``stop``, if given).

    Parameters
    ----------
    start : int
        First frame.
    brightness : float
        The gain (replaces the sequence's), in ``(0, 4]``.
    stop : int or None
        First frame after the change (None: to the end).

    Examples
    --------
    >>> BrightnessChange(50, 0.6).brightness
    0.6
    """

    start: int
    brightness: float = 0.6
    stop: int | None = None

    def __post_init__(self):
        check_int_range(self.start, "BrightnessChange start", 0, 10**9)
        if self.stop is not None:
            _check_span(self.start, self.stop, "BrightnessChange")
        check_number_range(self.brightness, "BrightnessChange brightness", 0.0, 4.0, low_open=True)


def sequence_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of frame ``index`` of a rendered sequence.

    Parameters
    ----------
    seed : int
        The sequence's seed (>= 0).
    index : int
        The frame (>= 0).

    Returns
    -------
    numpy.random.Generator
        Depends only on ``(seed, index)``.

    Examples
    --------
    >>> sequence_rng(1, 2).random() == sequence_rng(1, 2).random()
    True
    """
    seed = check_int_range(seed, "seed", 0, 2**63 - 1)
    index = check_int_range(index, "index", 0, 10**9)
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2, index)))


def _frame_options(base: dict, events, i: int, rig, shape) -> dict:
    opts = dict(base)
    for ev in events:
        if isinstance(ev, Occlusion):
            occ = ev.occluder(rig, shape, i)
            if occ is not None:
                opts["occluder"] = occ
        elif isinstance(ev, NoiseBurst) and ev.start <= i < ev.stop:
            opts["noise_sigma"] = ev.noise_sigma
        elif isinstance(ev, BrightnessChange) and ev.start <= i and (ev.stop is None or i < ev.stop):
            opts["brightness"] = ev.brightness
    return opts


def _check_events(events, n_segments: int) -> tuple:
    events = tuple(events or ())
    for ev in events:
        if not isinstance(ev, (Occlusion, NoiseBurst, BrightnessChange)):
            raise TypeError(f"events must be Occlusion, NoiseBurst or BrightnessChange, got "
                            f"{type(ev).__name__}")
        if isinstance(ev, Occlusion) and ev.segment > n_segments:
            raise ValueError(f"Occlusion segment must be in 1..{n_segments}, got {ev.segment}")
    return events


def render_sequence(trajectory: Trajectory, robot: Robot | None = None, rig: StereoRig | None = None,
                    *, seed: int = 0, render_options: dict | None = None, events=(),
                    frames=None) -> list[StereoFrame]:
    """Render a trajectory frame by frame with optional events.

    Parameters
    ----------
    trajectory : Trajectory
        The motion.
    robot : snakelab.robot.Robot or None
        Default ``Robot(n_segments)``.
    rig : snakelab.camera.StereoRig or None
        Default ``StereoRig.default()``.
    seed : int
        Seed of the frames' noise (frame ``i`` from ``sequence_rng(seed, i)``).
    render_options : dict or None
        Options of every frame (``render.check_render_options``); events override them.
    events : sequence of Occlusion, NoiseBurst, BrightnessChange
        What happens during the sequence.
    frames : iterable of int or None
        Only these frames (default all).

    Returns
    -------
    list of snakelab.render.StereoFrame
        One per frame.

    Raises
    ------
    TypeError, ValueError
        Bad arguments or events.

    Examples
    --------
    >>> traj = bend_sweep(20, segment=2)
    >>> seq = render_sequence(traj, events=[Occlusion(2, 8, 12, ramp=0)], frames=[0, 10])
    >>> vis = [f.visible_pixels[0, 1] for f in seq]  # segment 2 in the left camera
    >>> bool(vis[0] > 500 and vis[1] < 0.2 * vis[0])
    True
    """
    if not isinstance(trajectory, Trajectory):
        raise TypeError(f"trajectory must be a snakelab.trajectories.Trajectory, got "
                        f"{type(trajectory).__name__}")
    n_seg = trajectory.configs.shape[1]
    robot = Robot(n_segments=n_seg) if robot is None else robot
    rig = StereoRig.default() if rig is None else rig
    if robot.n_segments != n_seg:
        raise ValueError(f"robot has {robot.n_segments} segments, the trajectory {n_seg}")
    base = check_render_options(render_options)
    events = _check_events(events, n_seg)
    out = []
    for i in range(len(trajectory)) if frames is None else frames:
        shape = robot.shape(trajectory.configs[i])
        opts = _frame_options(base, events, int(i), rig, shape)
        out.append(render_shape(robot, rig, shape, sequence_rng(seed, int(i)), **opts))
    return out


def events_manifest(events) -> list:
    """Plain-JSON description of events, for cache manifests.

    Parameters
    ----------
    events : sequence of Occlusion, NoiseBurst, BrightnessChange
        The events.

    Returns
    -------
    list of dict
        ``{"kind": class name, **fields}`` per event.

    Examples
    --------
    >>> events_manifest([NoiseBurst(1, 3, 10.0)])
    [{'kind': 'NoiseBurst', 'start': 1, 'stop': 3, 'noise_sigma': 10.0}]
    """
    return [{"kind": type(ev).__name__, **dataclasses.asdict(ev)} for ev in _check_events(events, 100)]

