"""The robot's 3D geometry: disks along each colour-coded segment, from a configuration.

``Robot`` holds the physical description (segment count and lengths, disk radius and
count, pitch radius of the secondary backbones, one BGR marker colour per segment) and
turns a batch of configurations ``(..., n_seg, 2)`` (``[theta_L, delta]`` per segment,
the kinematics' convention) into ``RobotShape``: disk centres and frames in the base
frame and each segment's end-disk rotation ``R^0_k``. Lengths are in metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import kinematics
from ._checks import as_float_array, check_int_range

__all__ = ["DEFAULT_COLORS_BGR", "MAX_DISKS", "MAX_SEGMENTS", "Robot", "RobotShape"]

MAX_SEGMENTS = 253
"""Most segments: label images are uint8, 0 is background and the renderer keeps 254 and
255 for the mount and the occluder."""

MAX_DISKS = 200
"""Most spacer disks per segment (each is drawn as a cylinder; 8 in the default robot)."""

DEFAULT_COLORS_BGR = ((40, 40, 230), (40, 200, 40), (230, 110, 30), (0, 200, 230),
                      (200, 40, 200), (230, 200, 0))
"""Saturated, well separated marker colours (BGR): red, green, blue, yellow, magenta, cyan."""


@dataclass(frozen=True)
class RobotShape:
    """3D geometry of a batch of robot configurations (base frame, metres).

    Made by ``Robot.shape``; the last disk of each segment is its end disk.

    Parameters
    ----------
    disk_centers : numpy.ndarray, shape (..., n_seg, n_disks, 3)
        Disk centres [m].
    disk_frames : numpy.ndarray, shape (..., n_seg, n_disks, 3, 3)
        Disk frames (columns: disk x, y and normal).
    end_rotations : numpy.ndarray, shape (..., n_seg, 3, 3)
        The paper's ``R^0_k``.
    end_positions : numpy.ndarray, shape (..., n_seg, 3)
        End-disk centres [m].
    base_position : numpy.ndarray, shape (3,)
        Centre of the robot's base disk [m].

    Examples
    --------
    >>> shape = Robot().shape(np.tile([np.pi / 2, 0.0], (3, 1)))
    >>> shape.disk_centers.shape, shape.end_positions[-1].round(6)
    ((3, 8, 3), array([0.  , 0.  , 0.09]))
    """

    disk_centers: np.ndarray
    disk_frames: np.ndarray
    end_rotations: np.ndarray
    end_positions: np.ndarray
    base_position: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True)
class Robot:
    """A multi-segment continuum robot.

    Parameters
    ----------
    n_segments : int
        Number of segments, proximal first, in ``[1, MAX_SEGMENTS]``.
    segment_lengths : float or tuple of float
        Primary-backbone length of each segment [m] (a float applies to all).
    disk_radius : float
        Spacer-disk radius [m].
    disk_thickness : float
        Spacer-disk thickness along the backbone [m].
    n_disks : int
        Spacer disks per segment, the end disk included, in ``[2, MAX_DISKS]``.
    pitch_radius : float
        Radius of the secondary-backbone pitch circle [m] (smaller than ``disk_radius``).
    colors : tuple of BGR triples or None
        One BGR marker colour (0..255) per segment; None: ``DEFAULT_COLORS_BGR``.

    Raises
    ------
    TypeError, ValueError
        On a parameter out of its range (the message names it).

    Examples
    --------
    >>> robot = Robot(n_segments=2)
    >>> robot.total_length, robot.colors
    (0.06, ((40, 40, 230), (40, 200, 40)))
    >>> robot.euler_targets(np.tile([np.pi / 2, 0.0], (2, 1))).shape
    (2, 3)
    """

    n_segments: int = 3
    segment_lengths: tuple | float = 0.03
    disk_radius: float = 0.0045
    disk_thickness: float = 0.0012
    n_disks: int = 8
    pitch_radius: float = 0.0032
    colors: tuple | None = None

    def __post_init__(self):
        n = check_int_range(self.n_segments, "n_segments", 1, MAX_SEGMENTS)
        bad_lengths = ValueError(f"segment_lengths must be one or {n} positive lengths in "
                                 f"metres, got {self.segment_lengths!r}")
        try:
            lengths = np.broadcast_to(np.asarray(self.segment_lengths, dtype=float), (n,))
        except (TypeError, ValueError) as exc:
            raise bad_lengths from exc
        if np.any(~np.isfinite(lengths)) or np.any(lengths <= 0):
            raise bad_lengths
        object.__setattr__(self, "segment_lengths", tuple(float(x) for x in lengths))
        check_int_range(self.n_disks, "n_disks", 2, MAX_DISKS)
        for name in ("disk_radius", "disk_thickness", "pitch_radius"):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float, np.number))
                    or not np.isfinite(value) or value <= 0):
                raise ValueError(f"{name} must be a positive length in metres, got {value!r}")
        if self.pitch_radius >= self.disk_radius:
            raise ValueError("pitch_radius must be smaller than disk_radius "
                             f"({self.pitch_radius} >= {self.disk_radius})")
        colors = self.colors
        if colors is None:
            if n > len(DEFAULT_COLORS_BGR):
                raise ValueError(f"give colors explicitly for more than {len(DEFAULT_COLORS_BGR)} segments")
            colors = DEFAULT_COLORS_BGR[:n]
        bad_colors = ValueError(f"colors must be {n} BGR triples with values in 0..255, "
                                f"got {self.colors!r}")
        try:
            colors = tuple(tuple(int(c) for c in col) for col in colors)
        except (TypeError, ValueError) as exc:
            raise bad_colors from exc
        if len(colors) != n or any(len(c) != 3 or min(c) < 0 or max(c) > 255 for c in colors):
            raise bad_colors
        object.__setattr__(self, "colors", colors)

    @property
    def total_length(self) -> float:
        """Sum of the segment lengths [m] (float)."""
        return float(sum(self.segment_lengths))

    def disk_fractions(self) -> np.ndarray:
        """Arc-length fractions of the disks of one segment.

        Returns
        -------
        numpy.ndarray, shape (n_disks,)
            ``j / n_disks`` for ``j = 1..n_disks``.

        Examples
        --------
        >>> Robot(n_disks=4).disk_fractions()
        array([0.25, 0.5 , 0.75, 1.  ])
        """
        return np.arange(1, self.n_disks + 1) / self.n_disks

    def check_configs(self, configs) -> np.ndarray:
        """Validate a configuration batch for this robot.

        Parameters
        ----------
        configs : array_like, shape (..., n_segments, 2)
            ``[theta_L, delta]`` rows [rad].

        Returns
        -------
        numpy.ndarray, shape (..., n_segments, 2)
            ``configs`` as float64.

        Raises
        ------
        ValueError
            If the shape or a value is wrong (see ``kinematics.check_configs``).

        Examples
        --------
        >>> Robot(n_segments=1).check_configs([[np.pi / 2, 0.0]]).shape
        (1, 2)
        """
        configs = kinematics.check_configs(configs)
        if configs.shape[-2] != self.n_segments:
            raise ValueError(f"configs must have shape (..., {self.n_segments}, 2) for a "
                             f"{self.n_segments}-segment robot, got {configs.shape}")
        return configs

    def shape(self, configs, s=None) -> RobotShape:
        """The 3D geometry of a batch of configurations.

        Parameters
        ----------
        configs : array_like, shape (..., n_seg, 2)
            ``[theta_L, delta]`` rows [rad].
        s : array_like, shape (n_s,), optional
            Arc-length fractions in ``[0, 1]`` at which to place the "disks" (default
            ``disk_fractions()``); pass a fine grid to sample the backbone densely.

        Returns
        -------
        RobotShape
            Disk centres and frames, end rotations and positions.

        Raises
        ------
        ValueError
            If ``configs`` or ``s`` is malformed.

        Examples
        --------
        >>> Robot().shape(np.tile([np.pi / 2, 0.0], (5, 3, 1))).disk_centers.shape
        (5, 3, 8, 3)
        """
        configs = self.check_configs(configs)
        if s is None:
            s = self.disk_fractions()
        else:
            s = as_float_array(s, "s")
            if s.ndim != 1:
                raise ValueError(f"s must be a 1-D array of arc-length fractions in [0, 1], "
                                 f"got shape {s.shape}")
        batch = configs.shape[:-2]
        n_s = s.shape[0]
        centers = np.empty(batch + (self.n_segments, n_s, 3))
        frames = np.empty(batch + (self.n_segments, n_s, 3, 3))
        end_R = np.empty(batch + (self.n_segments, 3, 3))
        end_p = np.empty(batch + (self.n_segments, 3))
        R_base = np.broadcast_to(np.eye(3), batch + (3, 3))
        p_base = np.zeros(batch + (3,))
        ends = np.append(s, 1.0)
        for k in range(self.n_segments):
            pos, fr = kinematics.backbone(configs[..., k, 0], configs[..., k, 1], ends,
                                          self.segment_lengths[k])
            world_pos = p_base[..., None, :] + np.einsum("...ij,...nj->...ni", R_base, pos)
            world_fr = R_base[..., None, :, :] @ fr
            centers[..., k, :, :] = world_pos[..., :-1, :]
            frames[..., k, :, :, :] = world_fr[..., :-1, :, :]
            p_base = world_pos[..., -1, :]
            R_base = world_fr[..., -1, :, :]
            end_p[..., k, :] = p_base
            end_R[..., k, :, :] = R_base
        return RobotShape(centers, frames, end_R, end_p)

    def end_rotations(self, configs) -> np.ndarray:
        """``R^0_k`` for every segment (eq. 5).

        Parameters
        ----------
        configs : array_like, shape (..., n_seg, 2)
            ``[theta_L, delta]`` rows [rad].

        Returns
        -------
        numpy.ndarray, shape (..., n_seg, 3, 3)
            End-disk rotations in the base frame.

        Raises
        ------
        ValueError
            If ``configs`` is malformed.

        Examples
        --------
        >>> Robot().end_rotations(np.tile([np.pi / 2, 0.0], (3, 1))).shape
        (3, 3, 3)
        """
        return kinematics.chain(self.check_configs(configs))

    def euler_targets(self, configs) -> np.ndarray:
        """ZYX Euler angles of every end disk in the base frame.

        Parameters
        ----------
        configs : array_like, shape (..., n_seg, 2)
            ``[theta_L, delta]`` rows [rad].

        Returns
        -------
        numpy.ndarray, shape (..., n_seg, 3)
            ``[alpha, beta, gamma]`` [rad] per segment.

        Raises
        ------
        ValueError
            If ``configs`` is malformed.

        Examples
        --------
        >>> Robot().euler_targets(np.tile([np.pi / 2, 0.0], (3, 1))).round(12) + 0.0
        array([[0., 0., 0.],
               [0., 0., 0.],
               [0., 0., 0.]])
        """
        return kinematics.euler_zyx(self.end_rotations(configs))
