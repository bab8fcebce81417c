"""OpenCV renderer: stereo BGR images of the robot and its per-segment ground-truth masks.

Every visible part of the scene is a short cylinder given by two end rings of 3D points:
the spacer disks (radius ``robot.disk_radius``, thickness ``robot.disk_thickness``), the
tube between consecutive disks (the segment's colour-coded sleeve), the grey mount
below the base disk and, optionally, a grey instrument shaft (``Occluder``) cut into
short pieces. Per camera, all ring points of a frame are projected in ONE
``cv2.projectPoints`` call; each cylinder's silhouette is the convex hull of its two
projected rings (exact for a convex body), filled anti-aliased (``LINE_AA`` with a
4-bit sub-pixel ``shift``), and the visible end face of a disk is filled on top of it.
Cylinders are drawn far to near (painter's algorithm on their centres' camera depth),
so nearer parts hide farther ones. Colours are Lambert-shaded by the orientation of
each disk / tube against a fixed light, which keeps hue (and so the CIELAB (a, b)
chroma the segmenter uses) and changes only brightness.

The masks come from the same depth-ordered drawing into a label image (no
anti-aliasing): ``masks_left[k]`` is exactly what the left camera sees of segment k
after occlusion by other segments, the mount and the occluder.

Options (all random choices come from the ``rng`` argument; same rng, same bytes):
``background`` ``"plain"`` (uniform light grey), ``"bench"`` (a low-saturation
textured bench top) or ``"fabric"`` (a cloth of soft blotches in every hue, up to about a
third of the markers' chroma: a background the segmenter was not fitted on);
``noise_sigma`` (Gaussian sensor noise, grey levels), ``blur_sigma`` (Gaussian optical
blur, px), ``brightness`` (gain on the whole image); each of the three is a number or a
``(low, high)`` range drawn uniformly per frame, inside the bounds of ``LIMITS`` (a blur of
1e4 px would take hours, not make a picture);
``occluder`` ``None``, an ``Occluder``, its ``to_dict()``, or ``"random"`` (a shaft
placed in front of a random disk of the robot, per frame); ``clutter`` ``None``, a
``Clutter`` (or its ``to_dict()``: random objects behind the robot, drawn per frame, some
coloured near a marker) or a sequence of ``Distractor`` objects (upright cylinders of one
colour that are not the robot). ``clutter`` is the one option added after the benchmark was
fixed: left at ``None`` it draws nothing and consumes no random numbers, so every frame
rendered without it keeps its bytes.

Pixel boxes are ``(x0, y0, x1, y1)``, half-open integer pixels, as everywhere in the package.

Speed: per-pixel random numbers for a 640 x 480 x 3 image cost several milliseconds,
so sensor noise and the bench texture are taken from fixed, read-only banks (made once per
process and image size from a constant seed and memoised; nothing mutable at module
level); the frame's
``rng`` picks an offset into the bank (and a sign for the noise). Noise and brightness
are then one ``cv2.addWeighted`` pass.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from types import MappingProxyType

import cv2
import numpy as np

from ._checks import as_float_array, as_generator, check_int_range, check_last_axes
from .camera import PinholeCamera, StereoRig
from .robot import Robot, RobotShape

__all__ = [
    "AMBIENT",
    "BACKGROUNDS",
    "Clutter",
    "DIFFUSE",
    "Distractor",
    "LABEL_DISTRACTOR",
    "LABEL_MOUNT",
    "LABEL_OCCLUDER",
    "LIGHT_DIRECTION",
    "LIMITS",
    "MOUNT_COLOR",
    "MOUNT_LENGTH",
    "MOUNT_RADIUS_FRACTION",
    "N_RING",
    "Occluder",
    "PLAIN_BACKGROUND",
    "StereoFrame",
    "TUBE_RADIUS_FRACTION",
    "check_render_options",
    "render_masks",
    "render_shape",
    "render_stereo",
]

# ---------------------------------------------------------------- scene constants
N_RING = 16
"""Points per ring (polygon approximating each projected circle)."""

TUBE_RADIUS_FRACTION = 0.55
"""Radius of the sleeve between disks, as a fraction of the disk radius."""

MOUNT_LENGTH = 0.025
"""Length [m] of the grey mount below the base disk."""

MOUNT_RADIUS_FRACTION = 1.15
"""Mount radius as a fraction of the disk radius."""

MOUNT_COLOR = (95, 95, 100)
"""BGR colour of the mount (the base disk is its top face)."""

LIGHT_DIRECTION = np.array([-0.35, -0.75, 0.55]) / np.linalg.norm([-0.35, -0.75, 0.55])
LIGHT_DIRECTION.setflags(write=False)
"""Unit vector towards the light (world frame): from the cameras' side, above, left."""

AMBIENT, DIFFUSE = 0.38, 0.62
"""Lambert shading ``AMBIENT + DIFFUSE * max(0, n . l)``."""

PLAIN_BACKGROUND = (182, 182, 182)
"""BGR colour of the ``"plain"`` background (neutral: no chroma)."""

BACKGROUNDS = ("plain", "bench", "fabric")

LABEL_MOUNT, LABEL_OCCLUDER = 254, 255
"""Label-image values of the non-robot objects (0 is background, k + 1 is segment k)."""

LABEL_DISTRACTOR = 253
"""Label-image value of a ``Distractor`` (an object of the clutter, not the robot)."""

LIMITS = MappingProxyType({
    "noise_sigma": 64.0,
    "blur_sigma": 20.0,
    "brightness": 4.0,
    "disks": 2_000,
    "occluder_radius": 0.05,
    "occluder_length": 2.0,
    "occluder_offset": 1.0,
    "occluder_pieces": 256,
    "distractor_size": 0.2,
    "clutter_objects": 64,
})
"""Upper bounds of the renderer's size-like options (outside them: ``ValueError``).

``noise_sigma`` [grey levels] (64 already clips a quarter of the pixels), ``blur_sigma``
[px] (20 px smears a 9 mm disk over the whole robot at the default rig; the kernel's cost
grows with sigma), ``brightness`` (gain, > 0), ``disks``: disks of the robot drawn
(``n_segments * n_disks``, each three cylinders); an occluder's ``radius`` [m], length
``|end - start|`` [m], ``offset`` from the point it crosses [m] and ``n_pieces``; a
``Distractor``'s radius and height [m] (``distractor_size``) and the objects of a
``Clutter`` (``clutter_objects``).
"""

_SHIFT = 4
_SCALE = 1 << _SHIFT
_NOISE_UNIT = 32.0      # noise bank: int8 values round(32 * N(0, 1)), clipped at +-127
_BANK_PAD = 128         # the banks are this many pixels larger than the image, per axis
_BANK_SEED = 20120514   # constant seed of the banks (not a global state)

_ANGLES = np.linspace(0.0, 2.0 * np.pi, N_RING, endpoint=False)
_COS, _SIN = np.cos(_ANGLES), np.sin(_ANGLES)
for _a in (_ANGLES, _COS, _SIN):
    _a.setflags(write=False)
del _a


# ---------------------------------------------------------------- frames and occluders

@dataclass(frozen=True, eq=False)
class StereoFrame:
    """One rendered stereo frame: both images and the ground-truth masks of each segment.

    Parameters
    ----------
    left, right : numpy.ndarray of uint8, shape (H, W, 3)
        The left and right BGR images.
    masks_left, masks_right : numpy.ndarray of bool, shape (n_seg, H, W)
        The pixels of each segment that the left / right camera sees.

    See Also
    --------
    render_stereo, render_shape

    Examples
    --------
    >>> import numpy as np
    >>> from snakelab.camera import StereoRig
    >>> from snakelab.robot import Robot
    >>> config = np.array([[np.pi / 2 - 0.5, 0.3], [np.pi / 2 - 0.4, 2.0], [np.pi / 2 - 0.6, -1.2]])
    >>> frame = render_stereo(Robot(), StereoRig.default(), config, rng=0)
    >>> frame.left.shape, frame.left.dtype, frame.masks_left.shape
    ((480, 640, 3), dtype('uint8'), (3, 480, 640))
    >>> bool(np.all(frame.visible_pixels > 100))  # every segment seen by both cameras
    True
    """

    left: np.ndarray
    right: np.ndarray
    masks_left: np.ndarray
    masks_right: np.ndarray

    @property
    def visible_pixels(self) -> np.ndarray:
        """Visible pixel count of each segment, row 0 the left camera, row 1 the right.

        Returns
        -------
        numpy.ndarray of int, shape (2, n_seg)
            Pixels of each mask.
        """
        return np.stack([self.masks_left.sum(axis=(1, 2)), self.masks_right.sum(axis=(1, 2))])


def _unit(v) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _perpendicular_basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors ``(..., 3)`` perpendicular to unit ``axis`` and to each other."""
    helper = np.where(np.abs(axis[..., 2:3]) < 0.9, [0.0, 0.0, 1.0], [1.0, 0.0, 0.0])
    u = _unit(np.cross(axis, helper))
    return u, np.cross(axis, u)


@dataclass(frozen=True, eq=False)
class Occluder:
    """A grey instrument shaft: a cylinder that can hide parts of the robot.

    It is drawn in ``n_pieces`` short pieces, each depth-sorted with the robot's parts,
    so the shaft can pass in front of one segment and behind another.

    Parameters
    ----------
    start, end : array_like of float, shape (3,)
        The axis' end points [m], at most ``LIMITS["occluder_length"]`` apart.
    radius : float
        Radius [m], in ``(0, LIMITS["occluder_radius"]]``.
    color : tuple of int
        BGR colour, each in 0..255.
    n_pieces : int
        Pieces drawn, in ``[1, LIMITS["occluder_pieces"]]``.

    Raises
    ------
    ValueError
        Equal end points, or a value out of range.

    See Also
    --------
    render_shape : takes ``occluder=`` an ``Occluder``, its ``to_dict()`` or ``"random"``.

    Examples
    --------
    >>> shaft = Occluder([0.0, -0.05, 0.03], [0.0, 0.05, 0.03], radius=0.002)
    >>> Occluder.from_dict(shaft.to_dict()).to_dict() == shaft.to_dict()
    True
    >>> shaft.to_dict()["n_pieces"]
    12
    """

    start: np.ndarray
    end: np.ndarray
    radius: float = 0.003
    color: tuple = (150, 150, 150)
    n_pieces: int = 12

    def __post_init__(self):
        for name in ("start", "end"):
            v = check_last_axes(as_float_array(getattr(self, name), name).ravel(), (3,), name,
                                "point [m]")
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        length = float(np.linalg.norm(self.end - self.start))
        if length < 1e-9:
            raise ValueError("Occluder start and end must be different points")
        if length > LIMITS["occluder_length"]:
            raise ValueError(f"Occluder start and end must be at most {LIMITS['occluder_length']:g} m "
                             f"apart, got {length:.6g} m")
        if not np.isfinite(self.radius) or not 0 < self.radius <= LIMITS["occluder_radius"]:
            raise ValueError(f"Occluder radius must be > 0 and <= {LIMITS['occluder_radius']:g} m, "
                             f"got {self.radius!r}")
        color = tuple(int(c) for c in self.color)
        if len(color) != 3 or min(color) < 0 or max(color) > 255:
            raise ValueError(f"Occluder color must be a BGR triple in 0..255, got {self.color!r}")
        object.__setattr__(self, "color", color)
        try:
            pieces = check_int_range(self.n_pieces, "Occluder n_pieces", 1, LIMITS["occluder_pieces"])
        except TypeError as exc:
            raise ValueError(str(exc)) from None
        object.__setattr__(self, "n_pieces", pieces)

    @classmethod
    def across(cls, rig: StereoRig, point, angle: float, *, offset: float = 0.01,
               radius: float = 0.003, length: float = 0.2, **kwargs) -> Occluder:
        """A shaft crossing the view in front of a point.

        The shaft is perpendicular to the rig's mean viewing direction, tilted by
        ``angle`` in the image plane, centred on ``point`` moved ``offset`` towards the
        cameras.

        Parameters
        ----------
        rig : snakelab.camera.StereoRig
            The rig whose view the shaft crosses.
        point : array_like of float, shape (3,)
            The point [m] the shaft passes in front of.
        angle : float
            Tilt [rad] in the image plane; 0 is horizontal in the images.
        offset : float
            Distance [m] from ``point`` towards the cameras (negative: behind it), at most
            ``LIMITS["occluder_offset"]`` in size.
        radius : float
            Radius of the shaft [m].
        length : float
            Length of the shaft [m].
        **kwargs
            ``color``, ``n_pieces`` of the ``Occluder``.

        Returns
        -------
        Occluder
            The shaft.

        Examples
        --------
        >>> from snakelab.camera import StereoRig
        >>> shaft = Occluder.across(StereoRig.default(), [0.0, 0.0, 0.03], angle=0.0)
        >>> round(float(np.linalg.norm(shaft.end - shaft.start)), 6)
        0.2
        """
        point = check_last_axes(as_float_array(point, "point").ravel(), (3,), "point")
        if not np.isfinite(offset) or abs(offset) > LIMITS["occluder_offset"]:
            raise ValueError(f"offset must lie in [-{LIMITS['occluder_offset']:g}, "
                             f"{LIMITS['occluder_offset']:g}] m, got {offset!r}")
        view = _unit(rig.left.optical_axis + rig.right.optical_axis)
        right = _unit(rig.left.R[0] + rig.right.R[0])
        right = _unit(right - (right @ view) * view)
        down = np.cross(view, right)
        direction = np.cos(angle) * right + np.sin(angle) * down
        centre = point - offset * view
        return cls(centre - direction * length / 2, centre + direction * length / 2,
                   radius=radius, **kwargs)

    @classmethod
    def random(cls, rng, rig: StereoRig, shape: RobotShape, *, disk_radius: float = 0.0045,
               radius=(0.002, 0.0035), max_gap: float = 0.012, length: float = 0.2) -> Occluder:
        """A shaft in front of a random disk of one robot shape, hiding part of the robot.

        Picks a disk uniformly, a tilt uniformly in ``[0, pi)``, a radius uniformly in
        ``radius`` and a clearance uniformly in ``[0, max_gap]`` between the rim of the
        disk and the shaft on the cameras' side.

        Parameters
        ----------
        rng : numpy.random.Generator or int
            Generator (or seed) of the random choices.
        rig : snakelab.camera.StereoRig
            The rig.
        shape : snakelab.robot.RobotShape
            The shape of ONE configuration.
        disk_radius : float
            Radius of the robot's disks [m].
        radius : tuple of float
            ``(low, high)`` range of the shaft's radius [m].
        max_gap : float
            Largest clearance [m] between the disk's rim and the shaft.
        length : float
            Length of the shaft [m].

        Returns
        -------
        Occluder
            The shaft.

        Examples
        --------
        >>> import numpy as np
        >>> from snakelab.camera import StereoRig
        >>> from snakelab.robot import Robot
        >>> robot = Robot()
        >>> shape = robot.shape(np.array([[np.pi / 2 - 0.5, 0.0]] * 3))
        >>> a = Occluder.random(7, StereoRig.default(), shape)
        >>> b = Occluder.random(7, StereoRig.default(), shape)
        >>> a.to_dict() == b.to_dict()  # same seed, same shaft
        True
        """
        rng = as_generator(rng)
        if not 0 <= max_gap <= LIMITS["occluder_offset"]:
            raise ValueError(f"max_gap must lie in [0, {LIMITS['occluder_offset']:g}] m, got {max_gap!r}")
        centers = np.asarray(shape.disk_centers).reshape(-1, 3)
        u = rng.random(4)
        point = centers[min(int(u[0] * len(centers)), len(centers) - 1)]
        r = radius[0] + u[1] * (radius[1] - radius[0])
        return cls.across(rig, point, np.pi * u[2], offset=disk_radius + r + max_gap * u[3],
                          radius=r, length=length)

    def to_dict(self) -> dict:
        """Plain-JSON description, for render options and cache manifests.

        Returns
        -------
        dict
            ``start``, ``end`` (lists), ``radius``, ``color`` (list), ``n_pieces``.
        """
        return {"start": self.start.tolist(), "end": self.end.tolist(), "radius": float(self.radius),
                "color": list(self.color), "n_pieces": self.n_pieces}

    @classmethod
    def from_dict(cls, d: dict) -> Occluder:
        """The occluder described by a ``to_dict()`` result.

        Parameters
        ----------
        d : dict
            As returned by ``to_dict``.

        Returns
        -------
        Occluder
            The occluder.
        """
        return cls(np.array(d["start"]), np.array(d["end"]), radius=float(d["radius"]),
                   color=tuple(d["color"]), n_pieces=int(d["n_pieces"]))


@dataclass(frozen=True, eq=False)
class Distractor:
    """An object in the scene that is not the robot: an upright cylinder of one colour.

    Clutter on the bench (a cap, a pen, a cup) that the segmenter may take for a segment
    when its colour is near a marker's. Drawn depth-sorted with the robot (label
    ``LABEL_DISTRACTOR``), Lambert-shaded like the robot's parts.

    Parameters
    ----------
    center : array_like of float, shape (3,)
        Centre of the cylinder [m] (world frame, z up).
    radius : float
        Radius [m], in ``(0, LIMITS["distractor_size"]]``.
    height : float
        Height [m] along z, in ``(0, LIMITS["distractor_size"]]``.
    color : tuple of int
        BGR colour, each in 0..255.

    Raises
    ------
    ValueError
        A value out of range.

    See Also
    --------
    Clutter : random distractors, drawn per frame.

    Examples
    --------
    >>> cap = Distractor([0.03, 0.1, 0.02], radius=0.004, height=0.012, color=(40, 40, 230))
    >>> Distractor.from_dict(cap.to_dict()).to_dict() == cap.to_dict()
    True
    """

    center: np.ndarray
    radius: float = 0.004
    height: float = 0.015
    color: tuple = (60, 160, 200)

    def __post_init__(self):
        c = check_last_axes(as_float_array(self.center, "center").ravel(), (3,), "center", "point [m]")
        c.setflags(write=False)
        object.__setattr__(self, "center", c)
        top = LIMITS["distractor_size"]
        for name in ("radius", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.number)) or not np.isfinite(v) \
                    or not 0 < v <= top:
                raise ValueError(f"Distractor {name} must be > 0 and <= {top:g} m, got {v!r}")
            object.__setattr__(self, name, float(v))
        color = tuple(int(x) for x in self.color)
        if len(color) != 3 or min(color) < 0 or max(color) > 255:
            raise ValueError(f"Distractor color must be a BGR triple in 0..255, got {self.color!r}")
        object.__setattr__(self, "color", color)

    def to_dict(self) -> dict:
        """Plain-JSON description.

        Returns
        -------
        dict
            ``center`` (list), ``radius``, ``height``, ``color`` (list).
        """
        return {"center": self.center.tolist(), "radius": self.radius, "height": self.height,
                "color": list(self.color)}

    @classmethod
    def from_dict(cls, d: dict) -> Distractor:
        """The distractor described by a ``to_dict()`` result.

        Parameters
        ----------
        d : dict
            As returned by ``to_dict``.

        Returns
        -------
        Distractor
            The object.
        """
        return cls(np.array(d["center"]), radius=float(d["radius"]), height=float(d["height"]),
                   color=tuple(d["color"]))


def _ab(colors) -> np.ndarray:
    """8-bit CIELAB (a, b) of BGR colours ``(n, 3)`` (OpenCV's conversion of uint8)."""
    px = np.ascontiguousarray(np.asarray(colors, np.uint8).reshape(1, -1, 3))
    return cv2.cvtColor(px, cv2.COLOR_BGR2LAB)[0, :, 1:].astype(float)


def _shade_line_distance(ab: np.ndarray, markers_ab: np.ndarray) -> float:
    """Least (a, b) distance from a colour to the line from grey through each marker to twice
    its chroma (its shades, and a more saturated colour of the same hue)."""
    v = markers_ab - 128.0
    t = np.clip(((ab - 128.0) @ v.T) / np.maximum(np.sum(v * v, axis=1), 1e-12), 0.0, 2.0)
    return float(np.min(np.hypot(*(ab - 128.0 - t[:, None] * v).T)))


def _check_range(value, name: str, lo: float, hi: float) -> tuple[float, float]:
    arr = as_float_array(value, name)
    if arr.shape != (2,) or not lo <= arr[0] <= arr[1] <= hi:
        raise ValueError(f"Clutter {name} must be a (low, high) range inside [{lo:g}, {hi:g}], "
                         f"got {value!r}")
    return float(arr[0]), float(arr[1])


@dataclass(frozen=True)
class Clutter:
    """Random distractor objects behind the robot, drawn anew for every frame.

    ``n_objects`` upright cylinders at random places of the view (a random pixel of the
    left image, seen by both cameras), ``depth`` behind the point the rig looks at;
    ``n_near_marker`` of them take a marker's colour (a random segment's, each BGR channel
    moved by up to ``marker_offset``), the others a random colour at least
    ``min_marker_distance`` (CIELAB a, b units) from every marker's hue (the line from
    neutral grey through the marker's (a, b) to twice its chroma).

    Parameters
    ----------
    n_objects : int
        Objects per frame, in ``[0, LIMITS["clutter_objects"]]``.
    n_near_marker : int
        How many of them are coloured near a marker, in ``[0, n_objects]``.
    marker_offset : float
        Largest change of each BGR channel of a near-marker colour, in ``[0, 255]``.
    min_marker_distance : float
        Least (a, b) distance of the other colours from every marker, in ``[0, 100]``.
    depth : tuple of float
        ``(low, high)`` [m] behind the rig's target along the mean view, in ``[-0.1, 1]``.
    radius, height : tuple of float
        ``(low, high)`` ranges [m] of the objects' size, inside ``(0, LIMITS["distractor_size"]]``.

    Raises
    ------
    ValueError
        A value out of range.

    Examples
    --------
    >>> from snakelab.camera import StereoRig
    >>> from snakelab.robot import DEFAULT_COLORS_BGR
    >>> objects = Clutter(n_objects=3).draw(0, StereoRig.default(), DEFAULT_COLORS_BGR[:3])
    >>> len(objects), type(objects[0]).__name__
    (3, 'Distractor')
    >>> Clutter.from_dict(Clutter(n_objects=2).to_dict()) == Clutter(n_objects=2)
    True
    """

    n_objects: int = 4
    n_near_marker: int = 1
    marker_offset: float = 12.0
    min_marker_distance: float = 45.0
    depth: tuple = (0.1, 0.2)
    radius: tuple = (0.003, 0.006)
    height: tuple = (0.008, 0.025)

    def __post_init__(self):
        n = check_int_range(self.n_objects, "Clutter n_objects", 0, LIMITS["clutter_objects"])
        object.__setattr__(self, "n_objects", n)
        object.__setattr__(self, "n_near_marker", check_int_range(self.n_near_marker,
                                                                  "Clutter n_near_marker", 0, n))
        for name, hi in (("marker_offset", 255.0), ("min_marker_distance", 100.0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.number)) or not 0 <= v <= hi:
                raise ValueError(f"Clutter {name} must lie in [0, {hi:g}], got {v!r}")
            object.__setattr__(self, name, float(v))
        object.__setattr__(self, "depth", _check_range(self.depth, "depth", -0.1, 1.0))
        top = LIMITS["distractor_size"]
        for name in ("radius", "height"):
            lo, hi = _check_range(getattr(self, name), name, 0.0, top)
            if lo <= 0:
                raise ValueError(f"Clutter {name} must be positive, got {getattr(self, name)!r}")
            object.__setattr__(self, name, (lo, hi))

    def to_dict(self) -> dict:
        """Plain-JSON description, for render options and cache manifests.

        Returns
        -------
        dict
            Every field (ranges as lists).
        """
        return {"n_objects": self.n_objects, "n_near_marker": self.n_near_marker,
                "marker_offset": self.marker_offset, "min_marker_distance": self.min_marker_distance,
                "depth": list(self.depth), "radius": list(self.radius), "height": list(self.height)}

    @classmethod
    def from_dict(cls, d: dict) -> Clutter:
        """The clutter described by a ``to_dict()`` result.

        Parameters
        ----------
        d : dict
            As returned by ``to_dict``.

        Returns
        -------
        Clutter
            The specification.
        """
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})

    def draw(self, rng, rig: StereoRig, marker_colors) -> tuple[Distractor, ...]:
        """The objects of one frame.

        Parameters
        ----------
        rng : numpy.random.Generator or int
            Generator (or seed) of the random choices.
        rig : snakelab.camera.StereoRig
            The cameras (every object is placed where both see it, if it can be).
        marker_colors : sequence of BGR triples
            The robot's marker colours.

        Returns
        -------
        tuple of Distractor
            ``n_objects`` objects, the near-marker ones first.
        """
        rng = as_generator(rng)
        markers = np.asarray(marker_colors, float).reshape(-1, 3)
        markers_ab = _ab(markers)
        cam = rig.left
        w, h = cam.image_size
        view = _unit(rig.left.optical_axis + rig.right.optical_axis)
        mid = (rig.left.center + rig.right.center) / 2
        regard = (_point_of_regard(rig) - mid) @ view   # distance of the views' crossing
        out = []
        for i in range(self.n_objects):
            if i < self.n_near_marker:
                m = markers[rng.integers(len(markers))]
                color = np.clip(np.rint(m + rng.uniform(-1, 1, 3) * self.marker_offset), 0, 255)
            else:
                for _ in range(100):
                    color = rng.integers(0, 256, 3).astype(float)
                    if _shade_line_distance(_ab(color)[0], markers_ab) >= self.min_marker_distance:
                        break
            radius = rng.uniform(*self.radius)
            height = rng.uniform(*self.height)
            plane = regard + rng.uniform(*self.depth)
            for _ in range(20):  # a pixel of the left image whose point the right camera sees too
                u = rng.uniform([0.05 * w, 0.05 * h], [0.95 * w, 0.95 * h])
                ray = cam.R.T @ np.linalg.solve(cam.K, [u[0], u[1], 1.0])
                point = cam.center + (plane - (cam.center - mid) @ view) / (ray @ view) * ray
                if rig.right.in_image(rig.right.project(point), 0.05 * w):
                    break
            out.append(Distractor(point, radius=radius, height=height,
                                  color=tuple(int(c) for c in color)))
        return tuple(out)


def _point_of_regard(rig: StereoRig) -> np.ndarray:
    """The midpoint of the closest approach of the two optical axes (where the views cross)."""
    c1, c2 = rig.left.center, rig.right.center
    a1, a2 = rig.left.optical_axis, rig.right.optical_axis
    b = a1 @ a2
    d = c1 - c2
    denom = 1.0 - b * b
    if denom < 1e-12:  # parallel axes: the point one baseline-free metre ahead
        return (c1 + c2) / 2 + _unit(a1 + a2)
    s = (b * (a2 @ d) - (a1 @ d)) / denom
    t = ((a2 @ d) - b * (a1 @ d)) / denom
    return (c1 + s * a1 + c2 + t * a2) / 2


# ---------------------------------------------------------------- options

@dataclass(frozen=True)
class _Options:
    background: str = "plain"
    noise_sigma: tuple = (0.0, 0.0)
    blur_sigma: tuple = (0.0, 0.0)
    brightness: tuple = (1.0, 1.0)
    occluder: object = None   # None, "random" or Occluder
    clutter: object = None    # None, Clutter or a tuple of Distractor


def _scalar_or_range(value, name: str, unit: str, *, positive: bool = False) -> tuple[float, float]:
    arr = as_float_array(value, name)
    if arr.ndim == 0:
        lo = hi = float(arr)
    elif arr.shape == (2,):
        lo, hi = (float(v) for v in arr)
    else:
        raise ValueError(f"{name} must be a number or a (low, high) range in {unit}, got {value!r}")
    top = LIMITS[name]
    bad = (lo <= 0) if positive else (lo < 0)
    if bad or hi < lo or hi > top:
        span = f"{'(' if positive else '['}0, {top:g}]"
        raise ValueError(f"{name} must lie in {span} {unit} (or be a range low <= high inside it), "
                         f"got {value!r}")
    return lo, hi


def _parse_clutter(clutter):
    """``None``, a ``Clutter`` or a tuple of ``Distractor`` from the option's accepted forms."""
    if clutter is None or isinstance(clutter, Clutter):
        return clutter
    if isinstance(clutter, dict):
        return Clutter.from_dict(clutter)
    if isinstance(clutter, (list, tuple)):
        objects = tuple(Distractor.from_dict(d) if isinstance(d, dict) else d for d in clutter)
        if all(isinstance(d, Distractor) for d in objects):
            if len(objects) > LIMITS["clutter_objects"]:
                raise ValueError(f"clutter must hold at most {LIMITS['clutter_objects']} distractors, "
                                 f"got {len(objects)}")
            return objects
    raise ValueError("clutter must be None, a Clutter (or its to_dict()) or a sequence of Distractor "
                     f"(or their to_dict()), got {clutter!r}")


def _parse_options(background="plain", noise_sigma=0.0, blur_sigma=0.0, brightness=1.0,
                   occluder=None, clutter=None) -> _Options:
    if background not in BACKGROUNDS:
        raise ValueError(f"background must be one of {BACKGROUNDS}, got {background!r}")
    if isinstance(occluder, dict):
        occluder = Occluder.from_dict(occluder)
    if not (occluder is None or occluder == "random" or isinstance(occluder, Occluder)):
        raise ValueError(f"occluder must be None, 'random', an Occluder or its to_dict(), "
                         f"got {occluder!r}")
    return _Options(background,
                    _scalar_or_range(noise_sigma, "noise_sigma", "grey levels"),
                    _scalar_or_range(blur_sigma, "blur_sigma", "px"),
                    _scalar_or_range(brightness, "brightness", "(gain)", positive=True),
                    occluder, _parse_clutter(clutter))


def check_render_options(options: dict | None) -> dict:
    """Validate a render-options dict and return it in plain-JSON form, for manifests.

    Parameters
    ----------
    options : dict or None
        Keyword arguments of ``render_stereo``: ``background``, ``noise_sigma``,
        ``blur_sigma``, ``brightness``, ``occluder``, ``clutter`` (see the module docstring).

    Returns
    -------
    dict
        Every option: ranges as ``[low, high]`` lists, single values as numbers, an
        ``Occluder`` as its ``to_dict()``; ``clutter`` only when it is given (a ``Clutter``
        or each ``Distractor`` as its ``to_dict()``), so a data set without clutter has
        the same manifest whether ``clutter=None`` is passed or left out; it can be passed back to
        ``render_stereo(..., **options)``.

    Raises
    ------
    TypeError
        ``options`` is not a dict.
    ValueError
        An unknown key or a value out of range (``LIMITS``).

    Examples
    --------
    >>> check_render_options({"noise_sigma": (1, 3)})
    {'background': 'plain', 'noise_sigma': [1.0, 3.0], 'blur_sigma': 0.0, 'brightness': 1.0, 'occluder': None}
    >>> check_render_options({"blur_sigma": 1e4})
    Traceback (most recent call last):
    ...
    ValueError: blur_sigma must lie in [0, 20] px (or be a range low <= high inside it), got 10000.0
    """
    options = {} if options is None else options
    if not isinstance(options, dict):
        raise TypeError(f"render_options must be a dict or None, got {type(options).__name__}")
    allowed = ("background", "noise_sigma", "blur_sigma", "brightness", "occluder", "clutter")
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ValueError(f"unknown render option(s) {unknown}; accepted: {list(allowed)}")
    parsed = _parse_options(**options)
    out = {"background": parsed.background}
    for name in ("noise_sigma", "blur_sigma", "brightness"):
        lo, hi = getattr(parsed, name)
        out[name] = lo if lo == hi else [lo, hi]
    occ = parsed.occluder
    out["occluder"] = occ.to_dict() if isinstance(occ, Occluder) else occ
    if parsed.clutter is not None:
        c = parsed.clutter
        out["clutter"] = c.to_dict() if isinstance(c, Clutter) else [d.to_dict() for d in c]
    return out


# ---------------------------------------------------------------- banks (noise, bench)

@lru_cache(maxsize=8)
def _bank(kind: str, width: int, height: int) -> np.ndarray:
    """The fixed, read-only noise / bench / plain bank of an image size (memoised)."""
    if kind == "plain":
        bank = np.full((height, width, 3), PLAIN_BACKGROUND, np.uint8)
    elif kind == "fabric":
        rng = np.random.default_rng([_BANK_SEED, 2, width, height])
        bank = _fabric_texture(rng, height + _BANK_PAD, width + _BANK_PAD)
    else:
        rng = np.random.default_rng([_BANK_SEED, 0 if kind == "noise" else 1, width, height])
        shape = (height + _BANK_PAD, width + _BANK_PAD)
        if kind == "noise":
            normal = rng.standard_normal(shape + (3,), dtype=np.float32)
            bank = np.clip(np.rint(normal * _NOISE_UNIT), -127, 127).astype(np.int8)
        else:
            bank = _bench_texture(rng, *shape)
    bank.setflags(write=False)
    return bank


def _bench_texture(rng: np.random.Generator, height: int, width: int) -> np.ndarray:
    """A low-saturation bench top: smooth blotches and a soft grain, BGR uint8."""
    def smooth(h, w):  # uniform noise on a coarse grid, upsampled smoothly
        small = rng.random((h, w)).astype(np.float32)
        return cv2.resize(small, (width, height), interpolation=cv2.INTER_CUBIC)

    grain = cv2.GaussianBlur(rng.random((height, width)).astype(np.float32), (0, 0), 9.0, sigmaY=1.5)
    lum = 0.6 * smooth(5, 7) + 0.3 * smooth(20, 26) + 3.0 * grain
    lum = (lum - lum.mean()) / (lum.std() + 1e-6)
    tint = smooth(3, 4) - 0.5
    base = np.array([148.0, 158.0, 170.0], dtype=np.float32)   # warm light grey (BGR)
    warm = np.array([-1.0, 0.0, 1.0], dtype=np.float32)        # low-saturation tint
    img = base + 13.0 * lum[..., None] + 12.0 * tint[..., None] * warm
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


FABRIC_CHROMA = 24.0
"""Largest CIELAB chroma of the ``"fabric"`` background (the markers have about 60-80)."""


def _fabric_texture(rng: np.random.Generator, height: int, width: int) -> np.ndarray:
    """A cloth of soft blotches of every hue (chroma up to ``FABRIC_CHROMA``), BGR uint8."""
    def smooth(h, w):
        small = rng.random((h, w)).astype(np.float32)
        return cv2.resize(small, (width, height), interpolation=cv2.INTER_CUBIC)

    hue = 2 * np.pi * smooth(6, 8)
    chroma = FABRIC_CHROMA * np.clip(smooth(9, 12), 0.0, 1.0)
    grain = cv2.GaussianBlur(rng.random((height, width)).astype(np.float32), (0, 0), 2.0)
    lightness = 150.0 + 25.0 * (smooth(7, 9) - 0.5) + 20.0 * (grain - 0.5)
    lab = np.stack([lightness, 128.0 + chroma * np.cos(hue), 128.0 + chroma * np.sin(hue)], axis=-1)
    return cv2.cvtColor(np.clip(np.rint(lab), 0, 255).astype(np.uint8), cv2.COLOR_LAB2BGR)


# ---------------------------------------------------------------- scene geometry

@dataclass(frozen=True)
class _Scene:
    """All cylinders of one frame (N of them, rings of N_RING points)."""

    points: np.ndarray      # (N, 2, N_RING, 3) ring 0 = "bottom", ring 1 = "top"
    centres: np.ndarray     # (N, 3)
    axes: np.ndarray        # (N, 3) unit, bottom -> top
    side_colors: np.ndarray  # (N, 3) shaded BGR
    base_colors: np.ndarray  # (N, 3) unshaded BGR (for end faces)
    has_cap: np.ndarray     # (N,) bool: draw the visible end face
    labels: np.ndarray      # (N,) uint8


def _check_shape(robot: Robot, shape: RobotShape) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if not isinstance(shape, RobotShape):
        raise TypeError(f"shape must be a RobotShape, got {type(shape).__name__}")
    centers = as_float_array(shape.disk_centers, "shape.disk_centers")
    frames = as_float_array(shape.disk_frames, "shape.disk_frames")
    if centers.ndim != 3 or centers.shape[0] != robot.n_segments or centers.shape[2] != 3:
        raise ValueError(f"shape.disk_centers must be (n_seg={robot.n_segments}, n_disks, 3) for one "
                         f"configuration of this robot, got {centers.shape}")
    if frames.shape != centers.shape + (3,):
        raise ValueError(f"shape.disk_frames must have shape {centers.shape + (3,)}, got {frames.shape}")
    if centers.shape[0] * centers.shape[1] > LIMITS["disks"]:
        raise ValueError(f"the robot must have at most {LIMITS['disks']} disks in all to render, got "
                         f"{centers.shape[0]} segments x {centers.shape[1]} disks")
    base = check_last_axes(as_float_array(shape.base_position, "shape.base_position").ravel(), (3,),
                           "shape.base_position")
    return centers, frames, base


def _shade_side(axes: np.ndarray) -> np.ndarray:
    """Brightness of a cylinder's side: its best-lit generator line, ``sqrt(1 - (a.l)^2)``."""
    al = axes @ LIGHT_DIRECTION
    return AMBIENT + DIFFUSE * 0.9 * np.sqrt(np.clip(1.0 - al * al, 0.0, 1.0))


def _occluder_part(occluder: Occluder):
    """The occluder as ``n_pieces`` capless cylinders along its axis: points, axes, colours, caps, labels.

    Neighbouring pieces overlap a little, so no anti-aliasing seam shows between them.
    """
    a, b = occluder.start, occluder.end
    axis = _unit(b - a)
    u, v = _perpendicular_basis(axis)
    dirs = _COS[:, None] * u + _SIN[:, None] * v
    k = occluder.n_pieces
    edges = np.linspace(0.0, 1.0, k + 1)
    overlap = 0.15 / k
    s0 = np.clip(edges[:-1] - overlap, 0.0, 1.0)
    s1 = np.clip(edges[1:] + overlap, 0.0, 1.0)
    p0 = a + s0[:, None] * (b - a)
    p1 = a + s1[:, None] * (b - a)
    pts = np.stack([p0[:, None] + occluder.radius * dirs, p1[:, None] + occluder.radius * dirs], axis=1)
    return (pts, np.repeat(axis[None], k, axis=0), np.repeat(np.array([occluder.color], dtype=float), k, axis=0),
            np.zeros(k, bool), np.full(k, LABEL_OCCLUDER, np.uint8))


def _distractor_part(distractors: tuple, base_dirs: np.ndarray):
    """Upright capped cylinders, one per distractor: points, axes, colours, caps, labels.

    ``base_dirs`` (M, 3) are the unit directions of a ring in the horizontal plane.
    """
    zs = np.array([0.0, 0.0, 1.0])
    ctr = np.array([d.center for d in distractors])
    half = np.array([d.height / 2 for d in distractors])[:, None, None]
    ring = np.array([d.radius for d in distractors])[:, None, None] * base_dirs[None]
    pts = np.stack([ctr[:, None] - half * zs + ring, ctr[:, None] + half * zs + ring], axis=1)
    n = len(distractors)
    return (pts, np.tile(zs, (n, 1)), np.array([d.color for d in distractors], dtype=float),
            np.ones(n, bool), np.full(n, LABEL_DISTRACTOR, np.uint8))


def _build_scene(robot: Robot, shape: RobotShape, occluder: Occluder | None,
                 distractors: tuple = ()) -> _Scene:
    """Every cylinder of a frame, robot first: disks, the tubes between them, the mount, then extras.

    Each cylinder is two rings of points (bottom, top) with its axis, colour, whether its
    caps are drawn and its label in the label image; the side colours are shaded here.
    """
    centers, frames, base = _check_shape(robot, shape)
    n_seg, n_disks = centers.shape[:2]
    c = centers.reshape(-1, 3)
    f = frames.reshape(-1, 3, 3)
    n = f[:, :, 2]
    half_h = robot.disk_thickness / 2
    r = robot.disk_radius
    ring_dirs = _COS[:, None] * f[:, None, :, 0] + _SIN[:, None] * f[:, None, :, 1]   # (D, M, 3)
    seg_colors = np.repeat(np.asarray(robot.colors, dtype=float), n_disks, axis=0)   # (D, 3)
    seg_labels = np.repeat(np.arange(1, n_seg + 1, dtype=np.uint8), n_disks)

    # disks: bottom and top faces
    disk_ring = c[:, None, :] + r * ring_dirs
    disk_pts = np.stack([disk_ring - half_h * n[:, None], disk_ring + half_h * n[:, None]], axis=1)

    # tubes from station j's top face to station j+1's bottom face (station 0 = base disk)
    base_dirs = _COS[:, None] * np.array([1.0, 0, 0]) + _SIN[:, None] * np.array([0, 1.0, 0])
    st_c = np.vstack([base, c])
    st_n = np.vstack([[0.0, 0.0, 1.0], n])
    st_dirs = np.concatenate([base_dirs[None], ring_dirs])
    rt = TUBE_RADIUS_FRACTION * r
    t0 = st_c[:-1] + half_h * st_n[:-1]
    t1 = st_c[1:] - half_h * st_n[1:]
    tube_pts = np.stack([t0[:, None] + rt * st_dirs[:-1], t1[:, None] + rt * st_dirs[1:]], axis=1)
    tube_axes = t1 - t0
    length = np.linalg.norm(tube_axes, axis=1, keepdims=True)
    tube_axes = np.where(length > 1e-12, tube_axes / np.maximum(length, 1e-12), n)

    # the mount: base disk on top of a grey post
    rm = MOUNT_RADIUS_FRACTION * r
    top = base + [0.0, 0.0, half_h]
    mount_pts = np.stack([top - [0.0, 0.0, MOUNT_LENGTH + half_h] + rm * base_dirs,
                          top + rm * base_dirs])[None]

    parts_pts = [disk_pts, tube_pts, mount_pts]
    parts_axes = [n, tube_axes, np.array([[0.0, 0.0, 1.0]])]
    parts_colors = [seg_colors, seg_colors * 0.85, np.array([MOUNT_COLOR], dtype=float)]
    parts_cap = [np.ones(len(c), bool), np.zeros(len(c), bool), np.ones(1, bool)]
    parts_labels = [seg_labels, seg_labels, np.array([LABEL_MOUNT], np.uint8)]

    extras = []
    if occluder is not None:
        extras.append(_occluder_part(occluder))
    if distractors:
        extras.append(_distractor_part(distractors, base_dirs))
    for pts, part_axes, colors, cap, labels in extras:
        parts_pts.append(pts)
        parts_axes.append(part_axes)
        parts_colors.append(colors)
        parts_cap.append(cap)
        parts_labels.append(labels)

    points = np.concatenate(parts_pts)
    axes = np.concatenate(parts_axes)
    base_colors = np.concatenate(parts_colors)
    side = np.clip(base_colors * _shade_side(axes)[:, None], 0, 255)
    return _Scene(points=points, centres=points.mean(axis=(1, 2)), axes=axes, side_colors=side,
                  base_colors=base_colors, has_cap=np.concatenate(parts_cap),
                  labels=np.concatenate(parts_labels))


# ---------------------------------------------------------------- rasterisation

def _drawing_box(uv: np.ndarray, image_size) -> tuple[int, int, int, int] | None:
    """Pixel box ``(x0, y0, x1, y1)`` (half-open) of every pixel a drawing of ``uv`` can touch.

    The pixels spanned by the points plus the one-pixel fringe of anti-aliasing, clipped
    to the image; ``None`` when nothing of it falls inside the image.
    """
    w, h = image_size
    lo, hi = np.floor(uv.min(axis=0)) - 1, np.ceil(uv.max(axis=0)) + 2
    x0, y0 = int(max(lo[0], 0)), int(max(lo[1], 0))
    x1, y1 = int(min(hi[0], w)), int(min(hi[1], h))
    return (x0, y0, x1, y1) if x0 < x1 and y0 < y1 else None


def _project_scene(scene: _Scene, camera: PinholeCamera, name: str):
    """Fixed-point polygon vertices, far-to-near drawing order and drawing box of the scene."""
    w, h = camera.image_size
    n_prim = scene.points.shape[0]
    uv = camera.project(scene.points.reshape(-1, 3), name=name)
    lim = 8.0 * max(w, h)  # keep far-off vertices in cv2's fixed-point range
    pts = np.rint(np.clip(uv, -lim, lim) * _SCALE).astype(np.int32).reshape(n_prim, 2 * N_RING, 2)
    order = np.argsort(-camera.depth(scene.centres), kind="stable").tolist()
    return pts, order, _drawing_box(uv, camera.image_size)


def _draw_labels(scene: _Scene, camera: PinholeCamera, name: str) -> np.ndarray:
    """The (H, W) uint8 label image of the scene seen by ``camera`` (no anti-aliasing)."""
    w, h = camera.image_size
    pts, order, _ = _project_scene(scene, camera, name)
    labels = np.zeros((h, w), np.uint8)
    label_list = scene.labels.tolist()
    for i in order:
        cv2.fillConvexPoly(labels, cv2.convexHull(pts[i]), label_list[i], cv2.LINE_8, _SHIFT)
    return labels


def _draw_colour(scene: _Scene, camera: PinholeCamera, name: str,
                 image: np.ndarray) -> tuple[np.ndarray, tuple[int, int, int, int] | None]:
    """Draw the shaded scene into ``image`` (in place) and its label image alongside.

    Returns the (H, W) label image and the pixel box ``(x0, y0, x1, y1)`` (half-open,
    clipped to the image; ``None`` if nothing is inside it) outside which nothing was drawn.
    """
    w, h = camera.image_size
    pts, order, box = _project_scene(scene, camera, name)
    labels = np.zeros((h, w), np.uint8)
    label_list = scene.labels.tolist()
    # the visible end face: the one whose outward normal points to the camera
    facing = np.einsum("ij,ij->i", scene.axes, camera.center - scene.centres) > 0
    sign = np.where(facing, 1.0, -1.0)
    cap_shade = AMBIENT + DIFFUSE * np.maximum(0.0, sign * (scene.axes @ LIGHT_DIRECTION))
    cap_colors = np.clip(scene.base_colors * cap_shade[:, None], 0, 255).tolist()
    side_colors = scene.side_colors.tolist()
    has_cap = scene.has_cap.tolist()
    cap_ring = np.where(facing, 1, 0).tolist()
    for i in order:
        hull = cv2.convexHull(pts[i])
        cv2.fillConvexPoly(image, hull, side_colors[i], cv2.LINE_AA, _SHIFT)
        cv2.fillConvexPoly(labels, hull, label_list[i], cv2.LINE_8, _SHIFT)
        if has_cap[i]:
            j = cap_ring[i] * N_RING
            cv2.fillConvexPoly(image, pts[i, j:j + N_RING], cap_colors[i], cv2.LINE_AA, _SHIFT)
    return labels, box


def _masks(labels: np.ndarray, n_seg: int) -> np.ndarray:
    return labels[None] == np.arange(1, n_seg + 1, dtype=np.uint8)[:, None, None]


def _background(kind: str, width: int, height: int, u: np.ndarray) -> np.ndarray:
    if kind == "plain":
        return _bank("plain", width, height).copy()
    bank = _bank(kind, width, height)
    y, x = int(u[0] * (_BANK_PAD + 1)), int(u[1] * (_BANK_PAD + 1))
    return bank[y:y + height, x:x + width].copy()


def _blur_region(box: tuple[int, int, int, int] | None, sigma: float, image_size,
                 uniform_background: bool) -> tuple[int, int, int, int] | None:
    """The pixel box ``(x0, y0, x1, y1)`` whose Gaussian blur equals the full image's.

    On a non-uniform background that is the whole image. On a uniform one, outside the
    drawing ``box`` the image is constant, so ``box`` grown by more than the kernel's
    radius (about 3 sigma) suffices; ``None``: nothing was drawn, nothing changes.
    """
    w, h = image_size
    if not uniform_background:
        return (0, 0, w, h)
    if box is None:
        return None
    margin = int(np.ceil(4 * sigma)) + 3
    x0, y0, x1, y1 = box
    return (max(x0 - margin, 0), max(y0 - margin, 0), min(x1 + margin, w), min(y1 + margin, h))


def _blur(image: np.ndarray, sigma: float, region: tuple[int, int, int, int] | None) -> np.ndarray:
    """Gaussian blur of ``image`` inside ``region`` (``(x0, y0, x1, y1)``; ``None``: nothing)."""
    if region is None:
        return image
    x0, y0, x1, y1 = region
    if (x0, y0, x1, y1) == (0, 0, image.shape[1], image.shape[0]):
        return cv2.GaussianBlur(image, (0, 0), sigma)
    image[y0:y1, x0:x1] = cv2.GaussianBlur(np.ascontiguousarray(image[y0:y1, x0:x1]), (0, 0), sigma)
    return image


def _finish(image: np.ndarray, noise: float, blur: float, gain: float, u: np.ndarray,
            blur_region: tuple[int, int, int, int] | None) -> np.ndarray:
    """Blur (optics) inside ``blur_region``, then gain and sensor noise (one pass)."""
    if blur > 0:
        image = _blur(image, blur, blur_region)
    if noise > 0:
        h, w = image.shape[:2]
        bank = _bank("noise", w, h)
        y, x = int(u[0] * (_BANK_PAD + 1)), int(u[1] * (_BANK_PAD + 1))
        sign = 1.0 if u[2] < 0.5 else -1.0
        tile = bank[y:y + h, x:x + w]
        return cv2.addWeighted(image, gain, tile, sign * noise / _NOISE_UNIT, 0.0, dtype=cv2.CV_8U)
    if gain != 1.0:
        return cv2.convertScaleAbs(image, alpha=gain)
    return image


def _uniform(lo_hi: tuple, u: float) -> float:
    lo, hi = lo_hi
    return lo + (hi - lo) * u


def _default_rng(rng) -> np.random.Generator:
    return np.random.default_rng(0) if rng is None else as_generator(rng)


_CAMERA_NAMES = ("left camera", "right camera")


def _scene_and_look(robot: Robot, rig: StereoRig, shape: RobotShape, rng, opts: _Options):
    """The frame's scene (occluder drawn from ``rng``) and the generator of its look."""
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a snakelab.robot.Robot, got {type(robot).__name__}")
    if not isinstance(rig, StereoRig):
        raise TypeError(f"rig must be a snakelab.camera.StereoRig, got {type(rig).__name__}")
    rng = _default_rng(rng)
    scene_rng, look_rng = rng.spawn(2)
    occluder = opts.occluder
    if occluder == "random":
        occluder = Occluder.random(scene_rng, rig, shape, disk_radius=robot.disk_radius)
    distractors = opts.clutter or ()
    if isinstance(distractors, Clutter):  # a third child: the first two are those of spawn(2)
        distractors = distractors.draw(rng.spawn(1)[0], rig, robot.colors)
    return _build_scene(robot, shape, occluder, distractors), look_rng


def _render_masks(robot: Robot, rig: StereoRig, shape: RobotShape, rng,
                  opts: _Options) -> tuple[np.ndarray, np.ndarray]:
    """``(masks_left, masks_right)`` of one shape: the label images only, no colour."""
    scene, _ = _scene_and_look(robot, rig, shape, rng, opts)
    return tuple(_masks(_draw_labels(scene, cam, name), robot.n_segments)
                 for cam, name in zip(rig.cameras, _CAMERA_NAMES, strict=True))


def _render_frame(robot: Robot, rig: StereoRig, shape: RobotShape, rng, opts: _Options) -> StereoFrame:
    """The ``StereoFrame`` of one shape: shaded images, blur, gain, noise and the masks."""
    scene, look_rng = _scene_and_look(robot, rig, shape, rng, opts)
    u = look_rng.random(3 + 2 * 5)  # fixed consumption, whatever the options
    noise = _uniform(opts.noise_sigma, u[0])
    blur = _uniform(opts.blur_sigma, u[1])
    gain = _uniform(opts.brightness, u[2])
    w, h = rig.image_size
    images, masks = [], []
    for c, (cam, name) in enumerate(zip(rig.cameras, _CAMERA_NAMES, strict=True)):
        uc = u[3 + 5 * c: 8 + 5 * c]
        image = _background(opts.background, w, h, uc[:2])
        labels, box = _draw_colour(scene, cam, name, image)
        region = _blur_region(box, blur, (w, h), uniform_background=opts.background == "plain")
        images.append(_finish(image, noise, blur, gain, uc[2:], region))
        masks.append(_masks(labels, robot.n_segments))
    return StereoFrame(images[0], images[1], masks[0], masks[1])


# ---------------------------------------------------------------- public API

_RENDER_PARAMETERS = """robot : snakelab.robot.Robot
        The robot (colours, disk size).
    rig : snakelab.camera.StereoRig
        The cameras.
    {subject}
    rng : numpy.random.Generator, int or None
        Generator or seed of the frame's random choices (occluder, noise, bench offset);
        ``None`` is seed 0, so the call is deterministic.
    background : {{'plain', 'bench', 'fabric'}}
        Uniform light grey, a low-saturation textured bench top, or a cloth of soft
        blotches of every hue.
    noise_sigma : float or tuple of float
        Gaussian sensor noise [grey levels], or a ``(low, high)`` range drawn per frame,
        in ``[0, LIMITS["noise_sigma"]]``.
    blur_sigma : float or tuple of float
        Gaussian optical blur [px] (or a range), in ``[0, LIMITS["blur_sigma"]]``.
    brightness : float or tuple of float
        Gain on the whole image (or a range), in ``(0, LIMITS["brightness"]]``.
    occluder : None, Occluder, dict or {{'random'}}
        A grey shaft in front of the robot: an ``Occluder``, its ``to_dict()``, or
        ``"random"`` (in front of a random disk, drawn from ``rng``).
    clutter : None, Clutter, dict or sequence of Distractor
        Objects that are not the robot: a ``Clutter`` (or its ``to_dict()``) draws random
        ones per frame from ``rng``; a sequence of ``Distractor`` (or their ``to_dict()``)
        places fixed ones."""


def _fill_parameters(fn, subject: str) -> None:
    if fn.__doc__:  # None under python -OO
        fn.__doc__ = fn.__doc__.replace("{parameters}", _RENDER_PARAMETERS.format(subject=subject))


def render_shape(robot: Robot, rig: StereoRig, shape: RobotShape, rng=None, *,
                 background="plain", noise_sigma=0.0, blur_sigma=0.0, brightness=1.0,
                 occluder=None, clutter=None) -> StereoFrame:
    """Render one arbitrary robot shape (e.g. a physics-settled one) as a ``StereoFrame``.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    StereoFrame
        Both images and the per-segment masks.

    Raises
    ------
    TypeError
        ``robot``, ``rig`` or ``shape`` of the wrong type.
    ValueError
        An option out of range (``LIMITS``), a shape of another robot, or a part of the
        robot behind a camera.

    Examples
    --------
    >>> import numpy as np
    >>> from snakelab.camera import StereoRig
    >>> from snakelab.robot import Robot
    >>> robot, rig = Robot(), StereoRig.default()
    >>> shape = robot.shape(np.array([[np.pi / 2 - 0.5, 0.3]] * 3))
    >>> a = render_shape(robot, rig, shape, rng=1, noise_sigma=3.0)
    >>> b = render_shape(robot, rig, shape, rng=1, noise_sigma=3.0)
    >>> a.left.tobytes() == b.left.tobytes()  # same seed, same bytes
    True
    """
    opts = _parse_options(background, noise_sigma, blur_sigma, brightness, occluder, clutter)
    return _render_frame(robot, rig, shape, rng, opts)


def render_masks(robot: Robot, rig: StereoRig, shape: RobotShape, rng=None,
                 **options) -> tuple[np.ndarray, np.ndarray]:
    """Only the masks of ``render_shape`` with the same arguments, several times faster.

    Same geometry, occluder and depth order, no colour image: for visibility statistics.

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The robot.
    rig : snakelab.camera.StereoRig
        The cameras.
    shape : snakelab.robot.RobotShape
        The shape of ONE configuration.
    rng : numpy.random.Generator, int or None
        As for ``render_shape`` (only the occluder draws from it).
    **options
        The options of ``render_shape``; they are validated alike.

    Returns
    -------
    masks_left, masks_right : numpy.ndarray of bool, shape (n_seg, H, W)
        Exactly the masks of ``render_shape(robot, rig, shape, rng, **options)``.

    Examples
    --------
    >>> import numpy as np
    >>> from snakelab.camera import StereoRig
    >>> from snakelab.robot import Robot
    >>> robot, rig = Robot(), StereoRig.default()
    >>> shape = robot.shape(np.array([[np.pi / 2 - 0.5, 0.3]] * 3))
    >>> left, right = render_masks(robot, rig, shape, rng=2, occluder="random")
    >>> bool(np.array_equal(left, render_shape(robot, rig, shape, rng=2, occluder="random").masks_left))
    True
    """
    opts = _parse_options(**options)
    return _render_masks(robot, rig, shape, rng, opts)


def render_stereo(robot: Robot, rig: StereoRig, configs, rng=None, *, background="plain",
                  noise_sigma=0.0, blur_sigma=0.0, brightness=1.0, occluder=None, clutter=None):
    """Render configurations of a robot seen by a stereo rig.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    StereoFrame or list of StereoFrame
        For ONE configuration ``(n_seg, 2)`` the frame ``render_shape(robot, rig,
        robot.shape(configs), rng, ...)``; for a stack ``(n, n_seg, 2)`` a list of ``n``
        frames, frame ``i`` drawn with the ``i``-th of ``n`` generators spawned from ``rng``.

    Raises
    ------
    TypeError, ValueError
        As ``render_shape``; configurations of another shape.

    Examples
    --------
    >>> import numpy as np
    >>> from snakelab.camera import StereoRig
    >>> from snakelab.robot import Robot
    >>> configs = np.array([[[np.pi / 2 - 0.5, 0.3]] * 3, [[np.pi / 2 - 0.2, -1.0]] * 3])
    >>> frames = render_stereo(Robot(), StereoRig.default(), configs, rng=0, blur_sigma=0.8)
    >>> len(frames), frames[1].right.shape
    (2, (480, 640, 3))
    """
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a snakelab.robot.Robot, got {type(robot).__name__}")
    configs = robot.check_configs(configs)
    if configs.ndim not in (2, 3):
        raise ValueError(f"configs must have shape (n_seg, 2) or (n, n_seg, 2), got {configs.shape}")
    opts = _parse_options(background, noise_sigma, blur_sigma, brightness, occluder, clutter)
    rng = _default_rng(rng)
    if configs.ndim == 2:
        return _render_frame(robot, rig, robot.shape(configs), rng, opts)
    # one shape per frame: exactly the arrays a single-configuration call would draw
    return [_render_frame(robot, rig, robot.shape(cfg), child, opts)
            for cfg, child in zip(configs, rng.spawn(configs.shape[0]), strict=True)]


_fill_parameters(render_shape, """shape : snakelab.robot.RobotShape
        The shape of ONE configuration (``disk_centers`` ``(n_seg, n_disks, 3)``).""")
_fill_parameters(render_stereo, """configs : array_like of float, shape (n_seg, 2) or (n, n_seg, 2)
        One configuration or a stack of them [rad].""")
