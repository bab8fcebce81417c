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
from ._checks import as_float_array, check_positive_int

DEFAULT_COLORS_BGR = ((40, 40, 230), (40, 200, 40), (230, 110, 30), (0, 200, 230),
                      (200, 40, 200), (230, 200, 0))
"""Saturated, well separated marker colours (BGR): red, green, blue, yellow, magenta, cyan."""


@dataclass(frozen=True)
class RobotShape:
    """3D geometry of a batch of robot configurations (base frame, metres).

    ``disk_centers``: ``(..., n_seg, n_disks, 3)``; ``disk_frames``:
    ``(..., n_seg, n_disks, 3, 3)`` (columns: disk x, y and normal); the last disk of
    each segment is its end disk. ``end_rotations``: ``(..., n_seg, 3, 3)``, the
    paper's ``R^0_k``; ``end_positions``: ``(..., n_seg, 3)``. ``base_position``
    ``(3,)`` is the centre of the robot's base disk.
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
    n_segments: number of segments (``>= 1``), proximal first.
    segment_lengths: primary-backbone length of each segment [m] (a float applies to all).
    disk_radius: spacer-disk radius [m].
    disk_thickness: spacer-disk thickness along the backbone [m].
    n_disks: spacer disks per segment, the end disk included (``>= 2``).
    pitch_radius: radius of the secondary-backbone pitch circle [m].
    colors: one BGR marker colour per segment (defaults: ``DEFAULT_COLORS_BGR``).
    """

    n_segments: int = 3
    segment_lengths: tuple | float = 0.03
    disk_radius: float = 0.0045
    disk_thickness: float = 0.0012
    n_disks: int = 8
    pitch_radius: float = 0.0032
    colors: tuple | None = None

    def __post_init__(self):
        n = check_positive_int(self.n_segments, "n_segments")
        bad_lengths = ValueError(f"segment_lengths must be one or {n} positive lengths in "
                                 f"metres, got {self.segment_lengths!r}")
        try:
            lengths = np.broadcast_to(np.asarray(self.segment_lengths, dtype=float), (n,))
        except (TypeError, ValueError) as exc:
            raise bad_lengths from exc
        if np.any(~np.isfinite(lengths)) or np.any(lengths <= 0):
            raise bad_lengths
        object.__setattr__(self, "segment_lengths", tuple(float(x) for x in lengths))
        check_positive_int(self.n_disks, "n_disks", minimum=2)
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
        """Sum of the segment lengths [m]."""
        return float(sum(self.segment_lengths))

    def disk_fractions(self) -> np.ndarray:
        """Arc-length fractions of the disks of one segment: ``j / n_disks``, ``j = 1..n_disks``."""
        return np.arange(1, self.n_disks + 1) / self.n_disks

    def check_configs(self, configs) -> np.ndarray:
        """Validate a configuration batch ``(..., n_segments, 2)`` for this robot."""
        configs = kinematics._check_configs(configs)
        if configs.shape[-2] != self.n_segments:
            raise ValueError(f"configs must have shape (..., {self.n_segments}, 2) for a "
                             f"{self.n_segments}-segment robot, got {configs.shape}")
        return configs

    def shape(self, configs, s=None) -> RobotShape:
        """The 3D geometry of ``configs`` ``(..., n_seg, 2)``.

        ``s`` (optional): arc-length fractions at which to place the "disks" (default
        ``disk_fractions()``); pass a fine grid to sample the backbone densely.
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
        """``R^0_k`` for every segment, ``(..., n_seg, 3, 3)`` (eq. 5)."""
        return kinematics.chain(self.check_configs(configs))

    def euler_targets(self, configs) -> np.ndarray:
        """ZYX Euler angles of every end disk in the base frame, ``(..., n_seg, 3)``."""
        return kinematics.euler_zyx(self.end_rotations(configs))
