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
``background`` ``"plain"`` (uniform light grey) or ``"bench"`` (a low-saturation
textured bench top); ``noise_sigma`` (Gaussian sensor noise, grey levels),
``blur_sigma`` (Gaussian optical blur, px), ``brightness`` (gain on the whole image);
each of the three is a number or a ``(low, high)`` range drawn uniformly per frame;
``occluder`` ``None``, an ``Occluder``, its ``to_dict()``, or ``"random"`` (a shaft
placed in front of a random disk of the robot, per frame).

Speed: per-pixel random numbers for a 640 x 480 x 3 image cost several milliseconds,
so sensor noise and the bench texture are taken from fixed banks (made once per
process and image size from a constant seed, never from global state); the frame's
``rng`` picks an offset into the bank (and a sign for the noise). Noise and brightness
are then one ``cv2.addWeighted`` pass.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ._checks import as_float_array, as_generator, check_last_axes
from .camera import PinholeCamera, StereoRig
from .robot import Robot, RobotShape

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
"""Unit vector towards the light (world frame): from the cameras' side, above, left."""

AMBIENT, DIFFUSE = 0.38, 0.62
"""Lambert shading ``AMBIENT + DIFFUSE * max(0, n . l)``."""

PLAIN_BACKGROUND = (182, 182, 182)
"""BGR colour of the ``"plain"`` background (neutral: no chroma)."""

BACKGROUNDS = ("plain", "bench")

LABEL_MOUNT, LABEL_OCCLUDER = 254, 255
"""Label-image values of the non-robot objects (0 is background, k + 1 is segment k)."""

_SHIFT = 4
_SCALE = 1 << _SHIFT
_NOISE_UNIT = 32.0      # noise bank: int8 values round(32 * N(0, 1)), clipped at +-127
_BANK_PAD = 128         # the banks are this many pixels larger than the image, per axis
_BANK_SEED = 20120514   # constant seed of the banks (not a global state)
_BANKS: dict = {}

_ANGLES = np.linspace(0.0, 2.0 * np.pi, N_RING, endpoint=False)
_COS, _SIN = np.cos(_ANGLES), np.sin(_ANGLES)


# ---------------------------------------------------------------- frames and occluders

@dataclass(frozen=True, eq=False)
class StereoFrame:
    """One rendered stereo frame.

    ``left``, ``right``: ``(H, W, 3)`` uint8 BGR images; ``masks_left``,
    ``masks_right``: ``(n_seg, H, W)`` bool, the visible pixels of each segment.
    """

    left: np.ndarray
    right: np.ndarray
    masks_left: np.ndarray
    masks_right: np.ndarray

    @property
    def visible_pixels(self) -> np.ndarray:
        """Visible pixel count of each segment, ``(2, n_seg)`` int (row 0 left, row 1 right)."""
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
    """A grey instrument shaft: a cylinder from ``start`` to ``end`` [m] of ``radius`` [m].

    It is drawn in ``n_pieces`` short pieces, each depth-sorted with the robot's parts,
    so the shaft can pass in front of one segment and behind another.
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
        if np.linalg.norm(self.end - self.start) < 1e-9:
            raise ValueError("Occluder start and end must be different points")
        if not np.isfinite(self.radius) or self.radius <= 0:
            raise ValueError(f"Occluder radius must be a positive length in metres, got {self.radius!r}")
        color = tuple(int(c) for c in self.color)
        if len(color) != 3 or min(color) < 0 or max(color) > 255:
            raise ValueError(f"Occluder color must be a BGR triple in 0..255, got {self.color!r}")
        object.__setattr__(self, "color", color)
        if isinstance(self.n_pieces, bool) or not isinstance(self.n_pieces, (int, np.integer)) \
                or self.n_pieces < 1:
            raise ValueError(f"Occluder n_pieces must be an integer >= 1, got {self.n_pieces!r}")
        object.__setattr__(self, "n_pieces", int(self.n_pieces))

    @classmethod
    def across(cls, rig: StereoRig, point, angle: float, *, offset: float = 0.01,
               radius: float = 0.003, length: float = 0.2, **kwargs) -> Occluder:
        """A shaft crossing the view in front of ``point`` [m].

        The shaft is perpendicular to the rig's mean viewing direction, tilted by
        ``angle`` [rad] in the image plane (0: horizontal in the images), centred on
        ``point`` moved ``offset`` [m] towards the cameras (negative: behind it).
        """
        point = check_last_axes(as_float_array(point, "point").ravel(), (3,), "point")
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
        """A shaft in front of a random disk of ``shape`` (one configuration).

        Picks a disk uniformly, a tilt uniformly in ``[0, pi)``, a radius uniformly in
        ``radius`` [m] and a clearance uniformly in ``[0, max_gap]`` [m] between the
        rim of the disk (of ``disk_radius`` [m]) and the shaft on the cameras' side, so
        the shaft hides part of the robot.
        """
        rng = as_generator(rng)
        centers = np.asarray(shape.disk_centers).reshape(-1, 3)
        u = rng.random(4)
        point = centers[min(int(u[0] * len(centers)), len(centers) - 1)]
        r = radius[0] + u[1] * (radius[1] - radius[0])
        return cls.across(rig, point, np.pi * u[2], offset=disk_radius + r + max_gap * u[3],
                          radius=r, length=length)

    def to_dict(self) -> dict:
        """Plain-JSON description."""
        return {"start": self.start.tolist(), "end": self.end.tolist(), "radius": float(self.radius),
                "color": list(self.color), "n_pieces": self.n_pieces}

    @classmethod
    def from_dict(cls, d: dict) -> Occluder:
        """Inverse of ``to_dict``."""
        return cls(np.array(d["start"]), np.array(d["end"]), radius=float(d["radius"]),
                   color=tuple(d["color"]), n_pieces=int(d["n_pieces"]))


# ---------------------------------------------------------------- options

@dataclass(frozen=True)
class _Options:
    background: str = "plain"
    noise_sigma: tuple = (0.0, 0.0)
    blur_sigma: tuple = (0.0, 0.0)
    brightness: tuple = (1.0, 1.0)
    occluder: object = None   # None, "random" or Occluder


def _scalar_or_range(value, name: str, unit: str, *, positive: bool = False) -> tuple[float, float]:
    arr = as_float_array(value, name)
    if arr.ndim == 0:
        lo = hi = float(arr)
    elif arr.shape == (2,):
        lo, hi = (float(v) for v in arr)
    else:
        raise ValueError(f"{name} must be a number or a (low, high) range in {unit}, got {value!r}")
    bad = (lo <= 0) if positive else (lo < 0)
    if bad or hi < lo:
        bound = "> 0" if positive else ">= 0"
        raise ValueError(f"{name} must be {bound} (or a range low <= high, low {bound}) in {unit}, "
                         f"got {value!r}")
    return lo, hi


def _parse_options(background="plain", noise_sigma=0.0, blur_sigma=0.0, brightness=1.0,
                   occluder=None) -> _Options:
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
                    occluder)


def check_render_options(options: dict | None) -> dict:
    """Validate a render-options dict and return it in plain-JSON form (for manifests).

    Accepted keys: ``background``, ``noise_sigma``, ``blur_sigma``, ``brightness``,
    ``occluder`` (see the module docstring). Ranges become ``[low, high]`` lists, an
    ``Occluder`` becomes its ``to_dict()``; the result can be passed back to
    ``render_stereo(..., **options)``.
    """
    options = {} if options is None else options
    if not isinstance(options, dict):
        raise TypeError(f"render_options must be a dict or None, got {type(options).__name__}")
    allowed = ("background", "noise_sigma", "blur_sigma", "brightness", "occluder")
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
    return out


# ---------------------------------------------------------------- banks (noise, bench)

def _bank(kind: str, width: int, height: int) -> np.ndarray:
    """The fixed noise or bench bank for an image size (made once per process)."""
    key = (kind, width, height)
    if key not in _BANKS:
        rng = np.random.default_rng([_BANK_SEED, 0 if kind == "noise" else 1, width, height])
        shape = (height + _BANK_PAD, width + _BANK_PAD)
        if kind == "noise":
            normal = rng.standard_normal(shape + (3,), dtype=np.float32)
            _BANKS[key] = np.clip(np.rint(normal * _NOISE_UNIT), -127, 127).astype(np.int8)
        else:
            _BANKS[key] = _bench_texture(rng, *shape)
    return _BANKS[key]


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
    base = check_last_axes(as_float_array(shape.base_position, "shape.base_position").ravel(), (3,),
                           "shape.base_position")
    return centers, frames, base


def _shade_side(axes: np.ndarray) -> np.ndarray:
    """Brightness of a cylinder's side: its best-lit generator line, ``sqrt(1 - (a.l)^2)``."""
    al = axes @ LIGHT_DIRECTION
    return AMBIENT + DIFFUSE * 0.9 * np.sqrt(np.clip(1.0 - al * al, 0.0, 1.0))


def _build_scene(robot: Robot, shape: RobotShape, occluder: Occluder | None) -> _Scene:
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

    if occluder is not None:
        a, b = occluder.start, occluder.end
        axis = _unit(b - a)
        u, v = _perpendicular_basis(axis)
        dirs = _COS[:, None] * u + _SIN[:, None] * v
        k = occluder.n_pieces
        edges = np.linspace(0.0, 1.0, k + 1)
        overlap = 0.15 / k  # pieces overlap a little: no anti-aliasing seam between them
        s0 = np.clip(edges[:-1] - overlap, 0.0, 1.0)
        s1 = np.clip(edges[1:] + overlap, 0.0, 1.0)
        p0 = a + s0[:, None] * (b - a)
        p1 = a + s1[:, None] * (b - a)
        occ_pts = np.stack([p0[:, None] + occluder.radius * dirs, p1[:, None] + occluder.radius * dirs],
                           axis=1)
        parts_pts.append(occ_pts)
        parts_axes.append(np.repeat(axis[None], k, axis=0))
        parts_colors.append(np.repeat(np.array([occluder.color], dtype=float), k, axis=0))
        parts_cap.append(np.zeros(k, bool))
        parts_labels.append(np.full(k, LABEL_OCCLUDER, np.uint8))

    points = np.concatenate(parts_pts)
    axes = np.concatenate(parts_axes)
    base_colors = np.concatenate(parts_colors)
    side = np.clip(base_colors * _shade_side(axes)[:, None], 0, 255)
    return _Scene(points=points, centres=points.mean(axis=(1, 2)), axes=axes, side_colors=side,
                  base_colors=base_colors, has_cap=np.concatenate(parts_cap),
                  labels=np.concatenate(parts_labels))


# ---------------------------------------------------------------- rasterisation

def _draw_camera(scene: _Scene, camera: PinholeCamera, name: str, n_seg: int,
                 image: np.ndarray | None) -> tuple[np.ndarray, tuple]:
    """Draw the scene into ``image`` (in place, if given).

    Returns the (H, W) label image and the pixel box ``(u_min, u_max, v_min, v_max)``
    of every projected point (nothing is drawn outside it).
    """
    w, h = camera.image_size
    n_prim = scene.points.shape[0]
    uv = camera.project(scene.points.reshape(-1, 3), name=name)
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    box = (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))
    lim = 8.0 * max(w, h)  # keep far-off vertices in cv2's fixed-point range
    pts = np.rint(np.clip(uv, -lim, lim) * _SCALE).astype(np.int32).reshape(n_prim, 2 * N_RING, 2)
    depth = camera.depth(scene.centres)
    order = np.argsort(-depth, kind="stable")
    labels = np.zeros((h, w), np.uint8)
    label_list = scene.labels.tolist()
    if image is None:
        for i in order.tolist():
            hull = cv2.convexHull(pts[i])
            cv2.fillConvexPoly(labels, hull, label_list[i], cv2.LINE_8, _SHIFT)
        return labels, box
    # the visible end face: the one whose outward normal points to the camera
    facing = np.einsum("ij,ij->i", scene.axes, camera.center - scene.centres) > 0
    sign = np.where(facing, 1.0, -1.0)
    cap_shade = AMBIENT + DIFFUSE * np.maximum(0.0, sign * (scene.axes @ LIGHT_DIRECTION))
    cap_colors = np.clip(scene.base_colors * cap_shade[:, None], 0, 255).tolist()
    side_colors = scene.side_colors.tolist()
    has_cap = scene.has_cap.tolist()
    cap_ring = np.where(facing, 1, 0).tolist()
    for i in order.tolist():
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
        key = ("plain", width, height)
        if key not in _BANKS:
            _BANKS[key] = np.full((height, width, 3), PLAIN_BACKGROUND, np.uint8)
        return _BANKS[key].copy()
    bank = _bank("bench", width, height)
    y, x = int(u[0] * (_BANK_PAD + 1)), int(u[1] * (_BANK_PAD + 1))
    return bank[y:y + height, x:x + width].copy()


def _blur(image: np.ndarray, sigma: float, box: tuple | None) -> np.ndarray:
    """Gaussian blur; with ``box`` (drawing box on a uniform background) only around it.

    Outside ``box`` the image is uniform, so blurring the box plus a margin wider than
    the kernel gives exactly the full-image result, several times faster.
    """
    if box is None:
        return cv2.GaussianBlur(image, (0, 0), sigma)
    h, w = image.shape[:2]
    margin = int(np.ceil(4 * sigma)) + 3  # > the 8-bit kernel radius, about 3 sigma
    u0, u1 = max(int(np.floor(box[0])) - margin, 0), min(int(np.ceil(box[1])) + margin + 1, w)
    v0, v1 = max(int(np.floor(box[2])) - margin, 0), min(int(np.ceil(box[3])) + margin + 1, h)
    if u1 <= u0 or v1 <= v0:
        return image
    image[v0:v1, u0:u1] = cv2.GaussianBlur(np.ascontiguousarray(image[v0:v1, u0:u1]), (0, 0), sigma)
    return image


def _finish(image: np.ndarray, noise: float, blur: float, gain: float, u: np.ndarray,
            box: tuple | None = None) -> np.ndarray:
    """Blur (optics), then gain and sensor noise (one pass)."""
    if blur > 0:
        image = _blur(image, blur, box)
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


def _render(robot: Robot, rig: StereoRig, shape: RobotShape, rng, opts: _Options,
            colour: bool = True):
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a snakelab.robot.Robot, got {type(robot).__name__}")
    if not isinstance(rig, StereoRig):
        raise TypeError(f"rig must be a snakelab.camera.StereoRig, got {type(rig).__name__}")
    rng = _default_rng(rng)
    scene_rng, look_rng = rng.spawn(2)
    occluder = opts.occluder
    if occluder == "random":
        occluder = Occluder.random(scene_rng, rig, shape, disk_radius=robot.disk_radius)
    scene = _build_scene(robot, shape, occluder)
    n_seg = robot.n_segments
    w, h = rig.image_size
    if not colour:
        return tuple(_masks(_draw_camera(scene, cam, name, n_seg, None)[0], n_seg)
                     for cam, name in zip(rig.cameras, ("left camera", "right camera"), strict=True))
    u = look_rng.random(3 + 2 * 5)  # fixed consumption, whatever the options
    noise = _uniform(opts.noise_sigma, u[0])
    blur = _uniform(opts.blur_sigma, u[1])
    gain = _uniform(opts.brightness, u[2])
    images, masks = [], []
    for c, (cam, name) in enumerate(zip(rig.cameras, ("left camera", "right camera"), strict=True)):
        uc = u[3 + 5 * c: 8 + 5 * c]
        image = _background(opts.background, w, h, uc[:2])
        labels, box = _draw_camera(scene, cam, name, n_seg, image)
        uniform = opts.background == "plain"
        images.append(_finish(image, noise, blur, gain, uc[2:], box if uniform else None))
        masks.append(_masks(labels, n_seg))
    return StereoFrame(images[0], images[1], masks[0], masks[1])


# ---------------------------------------------------------------- public API

def render_shape(robot: Robot, rig: StereoRig, shape: RobotShape, rng=None, *,
                 background="plain", noise_sigma=0.0, blur_sigma=0.0, brightness=1.0,
                 occluder=None) -> StereoFrame:
    """Render one arbitrary robot shape (e.g. a physics-settled one) as a ``StereoFrame``.

    ``shape``: a ``RobotShape`` of ONE configuration (``disk_centers`` ``(n_seg,
    n_disks, 3)``). ``rng``: a Generator or seed (``None``: seed 0, so the call is
    deterministic). Options: see the module docstring.
    """
    opts = _parse_options(background, noise_sigma, blur_sigma, brightness, occluder)
    return _render(robot, rig, shape, rng, opts)


def render_masks(robot: Robot, rig: StereoRig, shape: RobotShape, rng=None,
                 **options) -> tuple[np.ndarray, np.ndarray]:
    """Only the masks ``(masks_left, masks_right)`` of ``render_shape`` with the same arguments.

    Same geometry, occluder and depth order, no colour image: several times faster,
    for visibility statistics.
    """
    opts = _parse_options(**options)
    return _render(robot, rig, shape, rng, opts, colour=False)


def render_stereo(robot: Robot, rig: StereoRig, configs, rng=None, *, background="plain",
                  noise_sigma=0.0, blur_sigma=0.0, brightness=1.0, occluder=None):
    """Render configurations of ``robot`` seen by ``rig``.

    ``configs``: ``(n_seg, 2)`` -> one ``StereoFrame`` (``render_shape(robot, rig,
    robot.shape(configs), rng, ...)``); ``(n, n_seg, 2)`` -> a list of ``n`` frames,
    frame ``i`` drawn with the ``i``-th of ``n`` generators spawned from ``rng``.
    ``rng``: a Generator or seed (``None``: seed 0). Options: see the module docstring.
    """
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a snakelab.robot.Robot, got {type(robot).__name__}")
    configs = robot.check_configs(configs)
    if configs.ndim not in (2, 3):
        raise ValueError(f"configs must have shape (n_seg, 2) or (n, n_seg, 2), got {configs.shape}")
    opts = _parse_options(background, noise_sigma, blur_sigma, brightness, occluder)
    rng = _default_rng(rng)
    if configs.ndim == 2:
        return _render(robot, rig, robot.shape(configs), rng, opts)
    # one shape per frame: exactly the arrays a single-configuration call would draw
    return [_render(robot, rig, robot.shape(cfg), child, opts)
            for cfg, child in zip(configs, rng.spawn(configs.shape[0]), strict=True)]
