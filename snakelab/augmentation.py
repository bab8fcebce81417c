"""Training augmentation: each training pair also enters the fit as perturbed copies, same labels.

One job: make the copies of training stereo pairs that a camera could have given of the
same robot configuration, so that an estimator fitted on them is not thrown by what a
real camera does to a frame after training. Two families, both applied per copy:

* **photometric** (``snakelab.shifts.randomize_pair``): Gaussian optical blur, a global
  gain of the light, JPEG compression (``cv2.imencode`` / ``imdecode``),
  and optionally sensor noise, strengths drawn uniformly from ``Augmentation.shifts``;
* **geometric**: the rig turned about its cameras' centres by a small random rotation,
  and the focal length changed by a few per cent. A camera turned about its own centre
  by ``R`` (camera coordinates, ``x' = R x``) and zoomed by ``s`` sees the same scene
  through the homography ``K_s R K^-1`` with ``K_s = diag(s, s, 1) K`` (exact: no depth
  enters, ``rotation_homography``), so ``turn_camera`` warps an image
  (``cv2.warpPerspective``) to what that camera would have given. Both cameras of a pair
  take the same turn (a bump turns the whole rig).

The labels (the robot's angles in its base frame) do not change under either family.
``K`` is the rig's when the pipeline is given one, otherwise a pinhole with the principal
point at the image centre and ``focal_px`` (the image width by default: a 53 deg field of
view; a wrong focal length only rescales the turns' range).

``StereoPipeline(augment=Augmentation())`` fits its estimator on the originals and the copies
(its input checks learn from the originals alone). It is off by default: the copies make the
estimates of blurred and compressed frames much better but cost accuracy on clean frames of
the standard benchmark, and the turns do not make a turned rig's estimates better
(``benchmarks/bench_shift_invariance.py --augment`` prints both side by side).

Randomness: copy ``c`` of pair ``i`` draws from ``numpy.random.default_rng([seed, i, c])``,
so the copies do not depend on the order or the number of workers.

Examples
--------
>>> aug = Augmentation(copies=2, seed=3)
>>> image = np.full((48, 64, 3), 120, np.uint8)
>>> lefts, rights, E = aug.pairs([image], [image], np.zeros((1, 3, 3)))
>>> len(lefts), E.shape
(3, (3, 3, 3))
>>> bool(np.array_equal(aug.pairs([image], [image], np.zeros((1, 3, 3)))[0][1], lefts[1]))
True
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from ._checks import as_float_array, check_int_range, check_number_range
from .segmentation import check_image
from .shifts import SHIFTS, randomize_pair

__all__ = ["CAMERA_SHIFTS", "Augmentation", "pinhole_matrix", "rotation_homography", "turn_camera"]

CAMERA_SHIFTS = MappingProxyType({"blur": (0.0, 1.5), "brightness": (0.8, 1.25), "jpeg": (50, 100)})
"""``Augmentation.shifts`` by default (read-only): blur sigma up to 1.5 px, a gain of the
light of 0.8-1.25 and JPEG quality 50-100. Sensor noise (``"noise"``) is left out: the
training frames carry their camera's own, and per-pixel random numbers cost more than
every other shift together."""


def pinhole_matrix(image_size, focal_px: float | None = None) -> np.ndarray:
    """A camera matrix with square pixels and the principal point at the image centre.

    Parameters
    ----------
    image_size : tuple of int
        ``(width, height)`` [px].
    focal_px : float or None
        Focal length [px]; None: the width.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        ``K``.

    Examples
    --------
    >>> pinhole_matrix((640, 480), 800.0).tolist()
    [[800.0, 0.0, 319.5], [0.0, 800.0, 239.5], [0.0, 0.0, 1.0]]
    """
    w = check_int_range(image_size[0], "image_size[0]", 1, 100_000)
    h = check_int_range(image_size[1], "image_size[1]", 1, 100_000)
    f = float(w) if focal_px is None else check_number_range(focal_px, "focal_px", 1.0, 1e5, "px")
    return np.array([[f, 0.0, (w - 1) / 2], [0.0, f, (h - 1) / 2], [0.0, 0.0, 1.0]])


def rotation_homography(K, R, scale: float = 1.0) -> np.ndarray:
    """The image map of a camera turned about its centre by ``R`` and zoomed by ``scale``.

    Parameters
    ----------
    K : array_like, shape (3, 3)
        The camera matrix.
    R : array_like, shape (3, 3)
        The rotation from the old camera's coordinates to the new one's (``x' = R x``).
    scale : float
        Focal length of the new camera over the old one's, in ``[0.5, 2]``.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        ``diag(scale, scale, 1) K R K^-1`` acting on homogeneous pixels (the principal point
        kept).

    Raises
    ------
    ValueError
        ``K`` not an invertible 3 x 3 matrix, ``R`` not a rotation, ``scale`` out of range.

    Examples
    --------
    >>> K = pinhole_matrix((640, 480), 800.0)
    >>> bool(np.allclose(rotation_homography(K, np.eye(3)), np.eye(3)))
    True
    """
    K = as_float_array(K, "K")
    R = as_float_array(R, "R")
    if K.shape != (3, 3) or abs(np.linalg.det(K)) < 1e-12:
        raise ValueError(f"K must be an invertible 3 x 3 camera matrix, got shape {K.shape}")
    if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise ValueError("R must be a 3 x 3 rotation matrix (orthonormal, determinant +1)")
    scale = check_number_range(scale, "scale", 0.5, 2.0)
    Ks = K.copy()
    Ks[:2] *= scale
    Ks[:2, 2] = K[:2, 2]
    return Ks @ R @ np.linalg.inv(K)


def turn_camera(image, K, R, scale: float = 1.0) -> np.ndarray:
    """The image a camera turned about its centre by ``R`` (and zoomed by ``scale``) would give.

    Parameters
    ----------
    image : numpy.ndarray, shape (H, W, 3), uint8
        A BGR image of the camera ``K``.
    K, R, scale
        As for ``rotation_homography``.

    Returns
    -------
    numpy.ndarray, shape (H, W, 3), uint8
        The warped image (``cv2.warpPerspective``, bilinear; the border replicated).

    Examples
    --------
    >>> image = np.zeros((48, 64, 3), np.uint8)
    >>> turn_camera(image, pinhole_matrix((64, 48)), np.eye(3)).shape
    (48, 64, 3)
    """
    image = check_image(image)
    Hm = rotation_homography(K, R, scale)
    h, w = image.shape[:2]
    return cv2.warpPerspective(image, Hm, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


@dataclass(frozen=True)
class Augmentation:
    """Perturbed copies of training stereo pairs with the labels of their originals.

    Parameters
    ----------
    copies : int
        Copies per training pair, in ``[1, 20]``.
    shifts : mapping of str to (float, float), or pairs of them
        Photometric shifts and their ranges (``shifts.randomize_pair``; names from
        ``shifts.SHIFTS``), kept as a tuple of ``(name, (low, high))``; empty: none.
    rotation_deg : float
        Largest turn of the rig [deg], in ``[0, 10]``: a uniformly random axis and an angle
        uniform in ``[0, rotation_deg]``; 0: no turn.
    focal_change : float
        Largest relative change of the focal length, in ``[0, 0.2]`` (uniform in
        ``1 +- focal_change``); 0: none.
    focal_px : float or None
        Focal length [px] of the warp when no camera matrix is given (``pinhole_matrix``).
    seed : int
        Seed of every random draw.

    Raises
    ------
    ValueError
        A parameter out of its range (named in the message).

    Examples
    --------
    >>> aug = Augmentation(copies=1, shifts={}, rotation_deg=0.0, focal_change=0.0)
    >>> image = np.full((8, 8, 3), 90, np.uint8)
    >>> bool(np.array_equal(aug.copy_pair(image, image, 0, 0)[0], image))
    True
    """

    copies: int = 1
    shifts: tuple = tuple(CAMERA_SHIFTS.items())
    rotation_deg: float = 1.0
    focal_change: float = 0.02
    focal_px: float | None = None
    seed: int = 0

    def __post_init__(self):
        check_int_range(self.copies, "copies", 1, 20)
        try:
            ranges = dict(self.shifts)
        except (TypeError, ValueError):
            raise TypeError("shifts must be a mapping {shift name: (low, high)} or (name, (low, high)) pairs, "
                            f"got {self.shifts!r}") from None
        unknown = sorted(set(ranges) - set(SHIFTS))
        if unknown:
            raise ValueError(f"shifts has unknown shifts {unknown} (known: {sorted(SHIFTS)})")
        for name, (lo, hi) in ranges.items():
            if not SHIFTS[name][0] <= lo <= hi <= SHIFTS[name][1]:
                raise ValueError(f"shifts[{name!r}] must be (low, high) inside {SHIFTS[name]}, got {(lo, hi)}")
        object.__setattr__(self, "shifts", tuple((k, (float(lo), float(hi))) for k, (lo, hi) in ranges.items()))
        check_number_range(self.rotation_deg, "rotation_deg", 0.0, 10.0, "deg")
        check_number_range(self.focal_change, "focal_change", 0.0, 0.2)
        if self.focal_px is not None:
            check_number_range(self.focal_px, "focal_px", 1.0, 1e5, "px")
        check_int_range(self.seed, "seed", 0, 2**63 - 1)

    def draw_turn(self, rng) -> tuple[np.ndarray, float]:
        """A random turn of at most ``rotation_deg`` and a zoom of at most ``focal_change``.

        Parameters
        ----------
        rng : numpy.random.Generator
            The draws: a uniformly random axis, an angle uniform in ``[0, rotation_deg]``, a
            zoom uniform in ``1 +- focal_change``.

        Returns
        -------
        R : numpy.ndarray, shape (3, 3)
            The rotation (camera coordinates).
        scale : float
            The zoom.
        """
        axis = rng.standard_normal(3)
        angle = np.radians(self.rotation_deg) * rng.random()
        R = Rotation.from_rotvec(angle * axis / np.linalg.norm(axis)).as_matrix()
        return R, 1.0 + self.focal_change * (2.0 * rng.random() - 1.0)

    def copy_pair(self, left, right, i: int, c: int, K=None) -> tuple[np.ndarray, np.ndarray]:
        """Copy ``c`` of training pair ``i``: turned and zoomed, then the photometric shifts.

        Both cameras take the same turn and zoom (``turn_camera``); the photometric shifts are
        ``shifts.randomize_pair``'s (blur and noise per camera, light and codec shared).

        Parameters
        ----------
        left, right : numpy.ndarray, shape (H, W, 3), uint8
            The pair.
        i, c : int
            Indices of the pair and of its copy (they seed the draws).
        K : array_like, shape (3, 3), pair of them, or None
            The cameras' matrices (one for both, or ``(K_left, K_right)``); None:
            ``pinhole_matrix`` of the image size and ``focal_px``.

        Returns
        -------
        tuple of numpy.ndarray
            The perturbed ``(left, right)``.
        """
        left, right = check_image(left, "left"), check_image(right, "right")
        rng = np.random.default_rng([self.seed, int(i), int(c)])
        if K is None:
            K = pinhole_matrix((left.shape[1], left.shape[0]), self.focal_px)
        Ks = (K, K) if np.ndim(K) == 2 else tuple(K)
        if self.rotation_deg > 0 or self.focal_change > 0:
            R, scale = self.draw_turn(rng)
            left, right = turn_camera(left, Ks[0], R, scale), turn_camera(right, Ks[1], R, scale)
        if self.shifts:
            left, right = randomize_pair(left, right, rng, dict(self.shifts))
        return left, right

    def iter_copies(self, lefts, rights, K=None):
        """Yield the copies of the training pairs one at a time: copy 0 of every pair, then copy 1, ...

        Parameters
        ----------
        lefts, rights : sequence of numpy.ndarray
            The training pairs.
        K : see ``copy_pair``.

        Yields
        ------
        tuple of numpy.ndarray
            ``(left, right)`` of one copy (``copy_pair``).
        """
        for c in range(self.copies):
            for i, (a, b) in enumerate(zip(lefts, rights, strict=True)):
                yield self.copy_pair(a, b, i, c, K)

    def pairs(self, lefts, rights, E, K=None) -> tuple[list, list, np.ndarray]:
        """The training set with its copies appended (originals first, then copy 0 of every pair, ...).

        Parameters
        ----------
        lefts, rights : sequence of numpy.ndarray
            The training pairs.
        E : array_like, shape (n, ...)
            Their labels.
        K : see ``copy_pair``.

        Returns
        -------
        lefts, rights : list of numpy.ndarray
            ``n * (copies + 1)`` images each.
        E : numpy.ndarray
            The labels repeated: ``E[j]`` labels ``lefts[j]``.

        Raises
        ------
        ValueError
            ``lefts``, ``rights`` and ``E`` of different lengths.
        """
        lefts, rights, E = list(lefts), list(rights), np.asarray(E)
        if not len(lefts) == len(rights) == len(E):
            raise ValueError(f"lefts ({len(lefts)}), rights ({len(rights)}) and E ({len(E)}) must hold "
                             "the same number of frames")
        copies = list(self.iter_copies(lefts, rights, K))
        return (lefts + [p[0] for p in copies], rights + [p[1] for p in copies],
                np.concatenate([E] * (self.copies + 1)))
