"""Images in, angles out: segmentation, stereo descriptors and the RBF estimator in one object.

``StereoPipeline`` chains the paper's stages (Sec. IV-A, IV-B, IV-C, IV-D) for stereo
pairs of uint8 BGR images: a ``ColorSegmenter`` fitted on the first training frame
(``segmentation.make_segmenter``: clusters matched automatically to the marker colours,
BGR, one per segment; the robot's by default), the radial stereo descriptor of every
segment (``descriptors.describe_stereo``, the one path from an image pair to
descriptors), and a ``ConfigurationEstimator`` (pooled segments, PCA, thin-plate RBF by
default). ``predict(left, right)`` returns the ZYX Euler angles ``(n_seg, 3)`` in radians
of every segment's end disk in the base frame, with a NaN row for a segment that is not
visible in either camera while the others are still estimated (Sec. V). Nothing in it
depends on snakelab's renderer or on a camera calibration: any image pair with the
marker colours works.

What the training frames looked like is learned in ``fit`` (``InputModel``) and checked
for every predicted frame, because the failures it catches give confident, wrong angles:

* a segment reduced to a fragment (e.g. the anti-aliased rim of a segment that is
  otherwise hidden, ~150 px instead of ~2000) is *not visible*: its mask must cover at
  least ``min_area_fraction`` of that segment's median area in the training frames;
* the chain structure: segment k's mask adjoins segment k-1's, and the proximal
  segment's base end stays where it was in every training frame; contradicted (in the
  training frames at ``fit``, or in a predicted frame) when the marker colours are in the
  wrong order or the images are in RGB order;
* the left/right order: the sign of the disparity of the segment medians, where the
  training frames show one, and which camera order the training descriptors support
  (the nearest training descriptor of ``[H_L, H_R]`` against that of ``[H_R, H_L]``):
  contradicted when left and right images are swapped.

A contradiction gives a ``SuspiciousInputWarning`` (or a ``ValueError`` with
``on_suspicious_input="raise"``); the RGB order is also caught when the segmenter is fitted.

Optionally (``roi``) only a fixed image region is processed, e.g. the region the robot
covered in the training frames (``roi="auto"``): the per-pixel colour conversion and
labelling dominate the cost of a frame, and the robot fills only part of the view. The
segmenter is still fitted on the whole first frame, and labelling is per pixel, so a
robot inside the region gets exactly the descriptors (and estimates) of the whole image.
Pixel boxes are ``(x0, y0, x1, y1)``, half-open.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from types import MappingProxyType

import cv2
import numpy as np
from sklearn.base import BaseEstimator, clone
from sklearn.neighbors import NearestNeighbors
from sklearn.utils.validation import check_is_fitted
from tqdm.auto import tqdm

from . import descriptors as _desc
from . import legacy_persistence as persistence
from ._checks import as_float_array, check_int_range, check_number_range, check_pixel_box
from .estimation import ConfigurationEstimator
from .geometry import stereo_geometry
from .metrics import error_summary
from .segmentation import ColorSegmenter, SuspiciousInputWarning, check_image, make_segmenter

__all__ = ["DEFAULT_MAX_NOVELTY", "METHODS", "NOVELTY_NEIGHBORS", "ON_SUSPICIOUS_INPUT",
           "PAPER_SEGMENTATION", "ROBUST_SEGMENTATION", "ROW_MARGIN_PX",
           "InputModel", "StereoPipeline", "SuspiciousInputWarning"]

METHODS = ("cascade", "paper")
"""Estimators ``StereoPipeline(method=...)`` builds: ``ConfigurationEstimator()`` (the
cascade past the paper, cross-validated on the training frames) or
``ConfigurationEstimator.paper()``."""

ON_SUSPICIOUS_INPUT = ("warn", "raise", "ignore")
"""What ``StereoPipeline`` does when an input contradicts what it learned in training."""

ADJACENCY_PX = 3.0
"""Consecutive segments adjoin when their edge bands come within this many pixels."""

MIN_CHECK_FRAMES = 10
"""Fewest training frames (with the segments seen) for a structure check to be learned."""

ORDER_MARGIN_FRAME = 0.6
"""A frame looks left/right swapped when ``sum_k log(d_swapped / d_given) < -0.6``: the
swapped descriptors are that much nearer the training ones (see ``InputModel``)."""

ORDER_MARGIN_BATCH = 0.2
"""A batch of at least ``MIN_BATCH`` frames looks swapped when the median of that sum is
below ``-0.2``."""

MIN_BATCH = 5
"""Frames with evidence needed for the batch-level left/right test."""

DEFAULT_MAX_NOVELTY = 2.0
"""``StereoPipeline(max_novelty=...)`` by default (see ``InputModel.max_novelty``)."""

ROBUST_SEGMENTATION = MappingProxyType({"max_pixel_distance": 30.0, "connected_gap": 0,
                                         "morphology": "open-close"})
"""The segmenter options ``StereoPipeline`` adds under its ``segmenter_options`` (read-only):
the colour gate, the robot's own blob and a 3 x 3 opening and closing of each mask
(``segmentation.ColorSegmenter``), which keep a background object of another colour, or of
a marker's colour but apart from the robot, and one-pixel slivers of anti-aliasing out of
the segments' masks. Give ``segmenter_options=dict(PAPER_SEGMENTATION)`` for the paper's
whole-frame labelling."""

PAPER_SEGMENTATION = MappingProxyType({k: None for k in ROBUST_SEGMENTATION})
"""``segmenter_options`` that switch ``ROBUST_SEGMENTATION`` off: the paper's labelling (every
pixel takes its nearest K-means cluster, nothing is removed), read-only."""


def _as_image_list(images, name: str) -> list[np.ndarray]:
    """A sequence of ``(H, W, 3)`` uint8 images, or one ``(n, H, W, 3)`` array, as a list."""
    if isinstance(images, np.ndarray):
        if images.ndim == 3:
            raise ValueError(f"{name} must be a sequence of images or an (n, H, W, 3) array; "
                             "got a single image (use predict for one stereo pair)")
        if images.ndim != 4:
            raise ValueError(f"{name} must be an (n, H, W, 3) uint8 array, got shape {images.shape}")
        return list(images)
    try:
        out = list(images)
    except TypeError:
        raise TypeError(f"{name} must be a sequence of (H, W, 3) uint8 BGR images, "
                        f"got {type(images).__name__}") from None
    return out


def _median_x(points: np.ndarray) -> float:
    return float(np.median(points[:, 0])) if len(points) else np.nan


def _gap(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance [px] between two sets of integer edge pixels (inf if one is empty).

    Rasterised on the pair's bounding box: a distance transform of ``a`` read at ``b``'s
    pixels (a k-d tree query of every point costs ten times more).
    """
    if not len(a) or not len(b):
        return np.inf
    lo = np.minimum(a.min(axis=0), b.min(axis=0)).astype(np.intp)
    hi = np.maximum(a.max(axis=0), b.max(axis=0)).astype(np.intp) + 1
    canvas = np.ones((hi[1] - lo[1], hi[0] - lo[0]), np.uint8)
    ia = a.astype(np.intp) - lo
    canvas[ia[:, 1], ia[:, 0]] = 0
    dist = cv2.distanceTransform(canvas, cv2.DIST_L2, cv2.DIST_MASK_5)  # within ~2 % of exact
    ib = b.astype(np.intp) - lo
    return float(dist[ib[:, 1], ib[:, 0]].min())


def _frames(indices) -> str:
    """``frame(s) [0, 3, ...]`` for a message, at most ten indices shown."""
    idx = sorted(set(int(i) for i in indices))
    shown = ", ".join(map(str, idx[:10])) + (f", ... ({len(idx)} frames)" if len(idx) > 10 else "")
    return f"frame(s) [{shown}]"


def _swap_halves(H: np.ndarray) -> np.ndarray:
    """``[H_L, H_R] -> [H_R, H_L]`` on the last axis."""
    n = H.shape[-1] // 2
    return np.concatenate([H[..., n:], H[..., :n]], axis=-1)


@dataclass(frozen=True, eq=False)
class InputModel:
    """What the training frames of a ``StereoPipeline`` looked like, to check new frames.

    Learned by ``InputModel.learn`` in ``StereoPipeline.fit``; every array is per camera
    (axis 0: left, right) and/or per segment (proximal first). A check that the
    training frames did not support is off (NaN / 0 / False / empty).

    Parameters
    ----------
    min_area : numpy.ndarray, shape (2, n_seg)
        Smallest mask area [px] for a camera to see a segment: ``min_area_fraction`` of
        the segment's median area in the training frames where it was seen.
    base_point : numpy.ndarray, shape (2, 2)
        Per camera, the pixel ``(x, y)`` on the proximal segment's outline in the most
        training frames (its base end, which does not move); NaN if it did not stay put.
    base_tolerance : numpy.ndarray, shape (2,)
        Largest distance [px] from ``base_point`` to the proximal segment's edge points
        accepted in a new frame: twice the 90th percentile in training, and at least the
        segment's size (square root of its median area), so that an occluder over the
        base is not mistaken for a segment in the wrong place.
    adjacent : numpy.ndarray, shape (n_seg - 1,), bool
        Joint ``j``: segments ``j`` and ``j + 1`` (0-based) adjoined (edge bands within
        ``ADJACENCY_PX``) in at least 90 % of the training frames, in both cameras.
    gap_tolerance : numpy.ndarray, shape (2, n_seg - 1)
        Largest gap [px] between the edge points of an adjoining pair accepted in a new
        frame (the larger segment's size; inf where ``adjacent`` is False).
    disparity_sign : numpy.ndarray, shape (n_seg,), int
        Sign of ``median x (left) - median x (right)`` of each segment's edge points
        where every training frame agreed (0: no consistent sign, e.g. verged cameras).
    references : tuple of numpy.ndarray
        Per segment, the finite training descriptors ``(m_k, 2 n_bins)`` (for the
        left/right order test and the novelty check).
    n_frames : int
        Training frames.
    order_test : bool
        The left/right order test is on (off when the training views are too alike for it).
    reference_spread : tuple of numpy.ndarray
        Per segment, each training descriptor's mean distance to its ``NOVELTY_NEIGHBORS``
        nearest other training descriptors ``(m_k,)`` (the local density of the training
        set; empty when the novelty check is off).
    max_novelty : float or None
        The novelty check (a local outlier factor): a new descriptor whose mean distance
        to its ``NOVELTY_NEIGHBORS`` nearest training descriptors exceeds ``max_novelty``
        times their own ``reference_spread`` is unlike anything the estimator was trained
        on (a distractor merged into the segment's mask, a heavy occlusion) and its row is
        made NaN rather than estimated. None: off.
    row_tolerance : numpy.ndarray, shape (n_seg, 2), or None
        The stereo row check: per segment, the largest difference [px] accepted between
        the left and the right camera's topmost and bottommost edge rows. The cameras sit
        side by side, so a segment spans nearly the same rows in both views; a distractor
        merged into its mask in one view only stretches it there. Learned as twice the 99th
        percentile of the training frames' differences plus ``ROW_MARGIN_PX``; inf (or
        None): off.

    Examples
    --------
    >>> m = InputModel.off(2)
    >>> m.min_area.tolist(), m.adjacent.tolist(), m.disparity_sign.tolist()
    ([[0.0, 0.0], [0.0, 0.0]], [False], [0, 0])
    """

    min_area: np.ndarray
    base_point: np.ndarray
    base_tolerance: np.ndarray
    adjacent: np.ndarray
    gap_tolerance: np.ndarray
    disparity_sign: np.ndarray
    references: tuple
    n_frames: int
    order_test: bool = True
    reference_spread: tuple = ()
    max_novelty: float | None = None
    row_tolerance: np.ndarray | None = None

    @property
    def n_segments(self) -> int:
        """Number of segments (int)."""
        return self.min_area.shape[1]

    @classmethod
    def off(cls, n_segments: int) -> InputModel:
        """A model that checks nothing (every segment with a mask is visible).

        Parameters
        ----------
        n_segments : int
            Number of segments.

        Returns
        -------
        InputModel
            No area threshold, no structure checks.
        """
        n = int(n_segments)
        return cls(np.zeros((2, n)), np.full((2, 2), np.nan), np.full(2, np.nan),
                   np.zeros(max(n - 1, 0), bool), np.full((2, max(n - 1, 0)), np.inf),
                   np.zeros(n, int),
                   tuple(np.empty((0, 0)) for _ in range(n)), 0, False, (), None, np.full((n, 2), np.inf))

    # ------------------------------------------------------------------ saved state
    _ARRAYS = MappingProxyType({"min_area": "f", "base_point": "f", "base_tolerance": "f", "adjacent": "b",
                                "gap_tolerance": "f", "disparity_sign": "i"})

    def state(self, prefix: str = "") -> tuple[dict, dict]:
        """The model as JSON and arrays, for ``StereoPipeline.save``.

        Parameters
        ----------
        prefix : str
            Prepended to the names of the arrays.

        Returns
        -------
        meta : dict
            ``n_frames``, ``order_test``, ``max_novelty``, ``n_segments``.
        arrays : dict of str to numpy.ndarray
            Every array field; ``references/<k>`` and ``spread/<k>`` per segment.

        Examples
        --------
        >>> meta, arrays = InputModel.off(2).state()
        >>> back = InputModel.from_state(meta, arrays, "demo")
        >>> back.adjacent.tolist(), back.max_novelty
        ([False], None)
        """
        arrays = {prefix + k: np.asarray(getattr(self, k)) for k in self._ARRAYS}
        for k, ref in enumerate(self.references):
            arrays[f"{prefix}references/{k}"] = np.asarray(ref, dtype=float)
        for k, spread in enumerate(self.reference_spread):
            arrays[f"{prefix}spread/{k}"] = np.asarray(spread, dtype=float)
        arrays[prefix + "row_tolerance"] = self._row_tolerance
        meta = {"n_frames": int(self.n_frames), "order_test": bool(self.order_test),
                "max_novelty": self.max_novelty, "n_segments": self.n_segments,
                "n_spread": len(self.reference_spread)}
        return meta, arrays

    @classmethod
    def from_state(cls, meta, arrays, where: str, prefix: str = "") -> InputModel:
        """The model saved by ``state``, with every array's shape checked.

        Parameters
        ----------
        meta : dict
            ``state``'s first result, as read from a manifest.
        arrays : mapping of str to numpy.ndarray
            The arrays (``prefix + name``).
        where : str
            Where ``meta`` is, for error messages.
        prefix : str
            As given to ``state``.

        Returns
        -------
        InputModel
            The model.

        Raises
        ------
        ValueError
            Missing fields or arrays of the wrong shape or type.
        """
        req = persistence.require
        n = req(meta, "n_segments", "int", where)
        n_spread = req(meta, "n_spread", "int", where)
        if n < 1 or n_spread not in (0, n):
            raise ValueError(f"{where}: n_segments {n} / n_spread {n_spread} are not a model's")
        shapes = {"min_area": (2, n), "base_point": (2, 2), "base_tolerance": (2,), "adjacent": (n - 1,),
                  "gap_tolerance": (2, n - 1), "disparity_sign": (n,)}
        fields = persistence.require_arrays(arrays, {k: (shapes[k], kind) for k, kind in cls._ARRAYS.items()},
                                            where, prefix)
        refs = tuple(persistence.require_array(arrays, f"{prefix}references/{k}", where, ndim=2).copy()
                     for k in range(n))
        spread = tuple(persistence.require_array(arrays, f"{prefix}spread/{k}", where, ndim=1).copy()
                       for k in range(n_spread))
        if any(len(sp) not in (0, len(r)) for sp, r in zip(spread, refs, strict=False)):
            raise ValueError(f"{where}: the reference spreads do not match the references")
        rows = persistence.require_arrays(arrays, {"row_tolerance": ((n, 2), "f")}, where, prefix)["row_tolerance"]
        if np.any(np.isnan(rows)) or np.any(rows < 0):
            raise ValueError(f"{where}: row_tolerance must be non-negative")
        return cls(**fields, references=refs, n_frames=req(meta, "n_frames", "int", where),
                   order_test=req(meta, "order_test", "bool", where), reference_spread=spread,
                   max_novelty=req(meta, "max_novelty", "float_or_none", where), row_tolerance=rows)

    # ------------------------------------------------------------------ learning
    @classmethod
    def learn(cls, descriptions, image_size, min_area_fraction: float = 0.2,
              min_points: int = 1, max_novelty: float | None = None, stereo_rows: bool = True
              ) -> tuple[InputModel, np.ndarray, list[str]]:
        """Learn the model from the training frames' descriptions.

        Parameters
        ----------
        descriptions : sequence of snakelab.descriptors.StereoDescription
            One per training frame, made with ``min_area=0``.
        image_size : tuple of int
            ``(width, height)`` of the frames.
        min_area_fraction : float
            Fraction of a segment's median training area below which a mask is a
            fragment (not visible).
        min_points : int
            Fewest edge points for a camera to see a segment.
        max_novelty : float or None
            Factor of the novelty check (see ``max_novelty`` above); None: no check.
        stereo_rows : bool
            Learn the stereo row check (``row_tolerance``); False: off.

        Returns
        -------
        model : InputModel
            The learned model.
        H : numpy.ndarray, shape (n, n_seg, 2 n_bins)
            The training descriptors with fragments made NaN.
        problems : list of str
            Contradictions found in the training frames themselves (e.g. marker
            colours in the wrong order).
        """
        n = len(descriptions)
        H = np.stack([d.descriptors for d in descriptions])
        n_seg = H.shape[1]
        areas = np.stack([[d.left.areas, d.right.areas] for d in descriptions])  # (n, 2, n_seg)
        counts = np.stack([[d.left.counts, d.right.counts] for d in descriptions])
        min_area = np.zeros((2, n_seg))
        for c in range(2):
            for k in range(n_seg):
                a = areas[:, c, k][areas[:, c, k] > 0]
                if a.size:
                    min_area[c, k] = np.ceil(min_area_fraction * np.median(a))
        # a segment's size in pixels: sqrt of its median area (~45 px at 640 x 480)
        scale = np.sqrt(min_area / max(min_area_fraction, 1e-3))
        seen = (areas >= min_area[None]) & (counts >= min_points) & (areas > 0)  # (n, 2, n_seg)
        H = np.where(seen.all(axis=1)[..., None], H, np.nan)
        problems = []

        def edges(i, c, k):
            e = descriptions[i].left if c == 0 else descriptions[i].right
            return e.points[k] if seen[i, c, k] else np.empty((0, 2))

        # the proximal segment's base end: the pixel on its outline in the most frames
        W, Hh = image_size
        base_point = np.full((2, 2), np.nan)
        base_tol = np.full(2, np.nan)
        for c in range(2):
            frames = [i for i in range(n) if seen[i, c, 0]]
            if len(frames) < MIN_CHECK_FRAMES:
                continue
            cover = np.zeros(W * Hh, np.float32)
            for i in frames:
                p = edges(i, c, 0).astype(np.intp)
                cover[np.unique(p[:, 0] + W * p[:, 1])] += 1
            cover = cv2.blur(cover.reshape(Hh, W), (5, 5))
            y, x = np.unravel_index(int(np.argmax(cover)), cover.shape)
            b = np.array([x, y], float)
            d = np.array([np.min(np.hypot(*(edges(i, c, 0) - b).T)) for i in frames])
            stays = float(np.mean(d <= ADJACENCY_PX))
            if stays >= 0.5:
                base_point[c] = b
                base_tol[c] = max(2 * float(np.quantile(d, 0.9)), scale[c, 0])
            else:
                problems.append(
                    f"segment 1's base end does not stay put in the training frames "
                    f"({'left' if c == 0 else 'right'} camera: its outline passes the most "
                    f"frequent point in only {100 * stays:.0f} % of them)")

        # consecutive segments adjoin
        adjacent = np.zeros(max(n_seg - 1, 0), bool)
        for j in range(n_seg - 1):
            fractions = []
            for c in range(2):
                frames = [i for i in range(n) if seen[i, c, j] and seen[i, c, j + 1]]
                if len(frames) >= MIN_CHECK_FRAMES:
                    near = [_gap(edges(i, c, j), edges(i, c, j + 1)) <= ADJACENCY_PX
                            for i in frames]
                    fractions.append(float(np.mean(near)))
            if len(fractions) == 2:
                adjacent[j] = min(fractions) >= 0.9
                if min(fractions) < 0.6:
                    problems.append(f"segment {j + 2} does not adjoin segment {j + 1} in "
                                    f"{100 * (1 - min(fractions)):.0f} % of the training frames")
        if problems:
            problems.append("are the marker colours (segment_colors) in proximal-to-distal "
                            "order, and the images BGR?")

        # left/right: disparity sign of the segment medians, and the descriptors' order
        sign = np.zeros(n_seg, int)
        both = seen.all(axis=1)
        for k in range(n_seg):
            frames = np.flatnonzero(both[:, k])
            if len(frames) < MIN_CHECK_FRAMES:
                continue
            dx = np.array([_median_x(descriptions[i].left.points[k])
                           - _median_x(descriptions[i].right.points[k]) for i in frames])
            for s in (1, -1):
                if np.mean(s * dx > 0) >= 0.98 and np.median(np.abs(dx)) >= 2.0:
                    sign[k] = s
        visible = np.all(np.isfinite(H), axis=-1)
        references = tuple(H[visible[:, k], k] for k in range(n_seg))
        order_test = _order_test_works(H, visible)
        spread = () if max_novelty is None else tuple(_spread(r) for r in references)
        row_tol = np.full((n_seg, 2), np.inf)
        for k in range(n_seg) if stereo_rows else ():
            frames = np.flatnonzero(both[:, k])
            if len(frames) >= MIN_CHECK_FRAMES:
                dy = np.array([_row_extent(descriptions[i].left.points[k])
                               - _row_extent(descriptions[i].right.points[k]) for i in frames])
                row_tol[k] = 2 * np.quantile(np.abs(dy), 0.99, axis=0) + ROW_MARGIN_PX
        gap_tol = np.maximum(scale[:, :-1], scale[:, 1:]) if n_seg > 1 else np.zeros((2, 0))
        model = cls(min_area, base_point, base_tol, adjacent, np.where(adjacent, gap_tol, np.inf),
                    sign, references, n, order_test, spread,
                    None if max_novelty is None else float(max_novelty), row_tol)
        return model, H, problems

    # ------------------------------------------------------------------ checking
    @cached_property
    def _reference_norms(self) -> tuple:
        return tuple(np.einsum("ij,ij->i", r, r) for r in self.references)

    def order_evidence(self, descriptions) -> np.ndarray:
        """Evidence that each frame's left and right images are in the trained order.

        Parameters
        ----------
        descriptions : sequence of snakelab.descriptors.StereoDescription
            The frames.

        Returns
        -------
        numpy.ndarray, shape (n,)
            Per frame ``sum_k log(d_swapped / d_given)`` over its visible segments, ``d``
            the distance to the nearest training descriptor of that segment with the
            halves as given or swapped: positive supports the given order, negative the
            swapped one; NaN without evidence (or when the test is off).

        Examples
        --------
        >>> InputModel.off(2).order_evidence([]).shape
        (0,)
        """
        n = len(descriptions)
        total, used = np.zeros(n), np.zeros(n, bool)
        if n == 0:
            return total
        if not self.order_test:
            return np.full(n, np.nan)
        H = np.stack([d.descriptors for d in descriptions])
        for k, (ref, norms) in enumerate(zip(self.references, self._reference_norms,
                                             strict=True)):
            rows = np.flatnonzero(np.all(np.isfinite(H[:, k]), axis=1))
            if len(ref) == 0 or len(rows) == 0:
                continue
            q = np.concatenate([H[rows, k], _swap_halves(H[rows, k])])  # given, then swapped
            d2 = np.einsum("ij,ij->i", q, q)[:, None] + norms[None] - 2.0 * (q @ ref.T)
            d = np.sqrt(np.maximum(d2.min(axis=1), 0.0))
            given, swapped = d[:len(rows)], d[len(rows):]
            total[rows] += np.log(np.maximum(swapped, 1e-12) / np.maximum(given, 1e-12))
            used[rows] = True
        return np.where(used, total, np.nan)

    def novel(self, H) -> np.ndarray:
        """Which descriptors are too far from every training descriptor to be trusted.

        Parameters
        ----------
        H : numpy.ndarray, shape (n, n_seg, 2 n_bins)
            Stereo descriptors (NaN rows: not visible).

        Returns
        -------
        numpy.ndarray, shape (n, n_seg), bool
            True where a finite descriptor's mean distance to its ``NOVELTY_NEIGHBORS``
            nearest training descriptors exceeds ``max_novelty`` times their mean
            ``reference_spread`` (all False when the check is off).

        Examples
        --------
        >>> InputModel.off(2).novel(np.zeros((1, 2, 8))).tolist()
        [[False, False]]
        """
        H = np.asarray(H, dtype=float)
        out = np.zeros(H.shape[:2], bool)
        if self.max_novelty is None:
            return out
        for k, (ref, norms, spread) in enumerate(zip(self.references, self._reference_norms,
                                                     self.reference_spread, strict=True)):
            rows = np.flatnonzero(np.all(np.isfinite(H[:, k]), axis=1))
            if len(ref) <= NOVELTY_NEIGHBORS or len(rows) == 0:
                continue
            q = H[rows, k]
            d2 = np.einsum("ij,ij->i", q, q)[:, None] + norms[None] - 2.0 * (q @ ref.T)
            idx = np.argpartition(d2, NOVELTY_NEIGHBORS - 1, axis=1)[:, :NOVELTY_NEIGHBORS]
            dist = np.sqrt(np.maximum(np.take_along_axis(d2, idx, axis=1), 0.0)).mean(axis=1)
            out[rows, k] = dist > self.max_novelty * np.maximum(spread[idx].mean(axis=1), 1e-12)
        return out

    @property
    def _row_tolerance(self) -> np.ndarray:
        n = self.n_segments
        return np.full((n, 2), np.inf) if self.row_tolerance is None else np.asarray(self.row_tolerance, float)

    def row_mismatch(self, descriptions) -> np.ndarray:
        """Which segments span rows in the two cameras too different to be one object.

        Parameters
        ----------
        descriptions : sequence of snakelab.descriptors.StereoDescription
            The frames.

        Returns
        -------
        numpy.ndarray, shape (n, n_seg), bool
            True where a segment with a descriptor has its topmost or bottommost edge row
            in the left view more than ``row_tolerance`` from the right view's (all False
            when the check is off).

        Examples
        --------
        >>> from snakelab.descriptors import StereoDescription
        >>> from snakelab.segmentation import SegmentEdges
        >>> model = InputModel.off(1)
        >>> e = SegmentEdges((np.array([[1, 0], [1, 9]]),), np.array([5]))
        >>> d = StereoDescription(np.zeros((1, 8)), e, e)
        >>> model.row_mismatch([d]).tolist()
        [[False]]
        """
        tol = self._row_tolerance
        out = np.zeros((len(descriptions), len(tol)), bool)
        if not np.isfinite(tol).any():
            return out
        for i, d in enumerate(descriptions):
            for k in np.flatnonzero(d.visible & np.isfinite(tol).any(axis=1)):
                dy = np.abs(_row_extent(d.left.points[k]) - _row_extent(d.right.points[k]))
                out[i, k] = bool(np.any(dy > tol[k]))
        return out

    def check(self, descriptions) -> list[str]:
        """What in these frames contradicts the training frames.

        Parameters
        ----------
        descriptions : sequence of snakelab.descriptors.StereoDescription
            Frames described with ``min_area=self.min_area``.

        Returns
        -------
        list of str
            One sentence per kind of contradiction, naming the frames (0-based indices
            into ``descriptions``); empty if none.

        Examples
        --------
        >>> InputModel.off(3).check([])
        []
        """
        base, base_swapped, joint, disparity = {}, [], {}, []
        order = self.order_evidence(descriptions)
        for i, d in enumerate(descriptions):
            seen = [(e.areas >= self.min_area[c]) & (e.counts > 0)
                    for c, e in enumerate((d.left, d.right))]
            for c, e in enumerate((d.left, d.right)):
                if seen[c][0] and np.isfinite(self.base_point[c, 0]):
                    dist = float(np.min(np.hypot(*(e.points[0] - self.base_point[c]).T)))
                    other = float(np.min(np.hypot(*(e.points[0] - self.base_point[1 - c]).T)))
                    if dist <= self.base_tolerance[c]:
                        pass
                    elif other <= self.base_tolerance[1 - c]:  # where the other camera had it
                        base_swapped.append(i)
                    else:
                        base[i] = max(base.get(i, 0.0), dist)
                for j in np.flatnonzero(self.adjacent):
                    if seen[c][j] and seen[c][j + 1] and \
                            _gap(e.points[j], e.points[j + 1]) > self.gap_tolerance[c, j]:
                        joint.setdefault(j, []).append(i)
            checked = contradicted = 0
            for k in np.flatnonzero(self.disparity_sign):
                if seen[0][k] and seen[1][k] and d.visible[k]:
                    dx = _median_x(d.left.points[k]) - _median_x(d.right.points[k])
                    checked += 1
                    contradicted += self.disparity_sign[k] * dx < 0
            if checked and contradicted == checked:
                disparity.append(i)
        problems = []
        if base:
            worst = max(base.values())
            problems.append(f"{_frames(base)}: segment 1's outline is {worst:.0f} px from "
                            "its base end in the training frames (marker colours in another "
                            "order, or RGB images?)")
        if base_swapped:
            problems.append(f"{_frames(base_swapped)}: segment 1's base end is where the other "
                            "camera saw it in the training frames (left and right images "
                            "swapped?)")
        for j, frames in sorted(joint.items()):
            problems.append(f"{_frames(frames)}: segment {j + 2} does not adjoin "
                            f"segment {j + 1} as in every training frame (marker colours in "
                            "another order?)")
        if disparity:
            problems.append(f"{_frames(disparity)}: the left/right disparity of the segments has "
                            "the opposite sign to every training frame (left and right images "
                            "swapped?)")
        flagged = np.flatnonzero(order < -ORDER_MARGIN_FRAME).tolist()
        evidence = order[np.isfinite(order)]
        if evidence.size >= MIN_BATCH:  # a batch: its median (single frames are noisy)
            if np.median(evidence) < -ORDER_MARGIN_BATCH:
                problems.append("the segments' descriptors match the training ones better with "
                                "left and right swapped (median evidence "
                                f"{np.median(evidence):.2f} over {evidence.size} frames): left "
                                "and right images swapped?")
        elif flagged:
            problems.append(f"{_frames(flagged)}: the segments' descriptors match the training "
                            "ones much better with left and right swapped (left and right "
                            "images swapped?)")
        return problems


NOVELTY_NEIGHBORS = 3
"""Nearest training descriptors the novelty check averages over (see ``InputModel``)."""

ROW_MARGIN_PX = 4.0
"""Pixels added to the stereo row check's learned tolerance (``InputModel.row_tolerance``)."""


def _row_extent(points: np.ndarray) -> np.ndarray:
    """Topmost and bottommost row [px] of a segment's edge points (NaN if none)."""
    return np.array([points[:, 1].min(), points[:, 1].max()], float) if len(points) else np.full(2, np.nan)


def _spread(ref: np.ndarray) -> np.ndarray:
    """Each row's mean distance to its ``NOVELTY_NEIGHBORS`` nearest other rows (empty if too few)."""
    if len(ref) <= NOVELTY_NEIGHBORS:
        return np.empty(0)
    nn = NearestNeighbors(n_neighbors=NOVELTY_NEIGHBORS).fit(ref)
    return nn.kneighbors(return_distance=True)[0].mean(axis=1)  # excludes each row itself


def _order_test_works(H: np.ndarray, visible: np.ndarray) -> bool:
    """Do the training descriptors tell the camera order apart? (leave-one-out evidence)

    ``H``: ``(n, n_seg, D)`` training descriptors, ``visible``: ``(n, n_seg)``. For every
    training frame, ``InputModel.order_evidence`` with that frame left out of the
    references; the test is kept when the median clearly favours the true order.
    """
    evidence = np.zeros(H.shape[0])
    for k in range(H.shape[1]):
        rows = np.flatnonzero(visible[:, k])
        if len(rows) < MIN_CHECK_FRAMES:
            return False
        ref = H[rows, k]
        nn = NearestNeighbors(n_neighbors=2).fit(ref)
        d_given = nn.kneighbors(return_distance=True)[0][:, 0]  # excludes each sample itself
        dist, idx = nn.kneighbors(_swap_halves(ref))
        self_hit = idx[:, 0] == np.arange(len(ref))
        d_swap = np.where(self_hit, dist[:, 1], dist[:, 0])
        evidence[rows] += np.log(np.maximum(d_swap, 1e-12) / np.maximum(d_given, 1e-12))
    used = visible.any(axis=1)
    return bool(used.any()) and float(np.median(evidence[used])) > 2 * ORDER_MARGIN_BATCH


class StereoPipeline(BaseEstimator):
    """Stereo images -> per-segment ZYX Euler angles (the paper's whole method).

    A scikit-learn-style estimator: the constructor stores its arguments untouched,
    ``fit`` does all the work and returns ``self``, learned state ends in ``_``; a
    ``fit`` that raises leaves the previously fitted pipeline exactly as it was.

    Parameters
    ----------
    segment_colors : array_like, shape (n_seg, 3), or None
        Marker colour of each segment (BGR, proximal first); None uses the robot's
        default colours (``snakelab.robot.DEFAULT_COLORS_BGR``) for as many segments as
        ``E`` has.
    n_clusters : int or None
        K-means clusters of the segmenter (None: its default, ``n_seg + 2``).
    segmenter_options : dict or None
        Further ``ColorSegmenter`` arguments (``morphology``, ``max_color_distance``,
        ``n_init``, ``random_state``, ``segment_clusters`` for the paper's manual choice...),
        laid over ``ROBUST_SEGMENTATION`` (``dict(PAPER_SEGMENTATION)``: the paper's
        whole-frame labelling).
    n_bins : int
        Bins per camera of the radial descriptor (120 in the paper), in ``[2, 3600]``.
    sigma : float
        Gaussian vote spread [bins], in ``[0, n_bins / 2]``.
    normalize : bool
        Normalised histograms.
    min_points : int
        Fewest edge points for a camera to see a segment.
    min_area_fraction : float
        In ``[0, 1]``: a segment whose mask covers less than this fraction of its median
        area in the training frames (in either camera) is not visible (NaN row), in
        training and at predict time: a fragment such as an anti-aliased rim gives no
        estimate rather than a wrong one.
    estimator : ConfigurationEstimator or None
        The estimator to clone and fit (None: the one ``method`` names).
    method : {"cascade", "paper"}
        Without ``estimator``: ``ConfigurationEstimator()`` (default: the cascade, its
        PCA level and context weights chosen by cross-validation on the training frames,
        fed the segments' image geometry) or ``ConfigurationEstimator.paper()``.
    fit_frame : int
        Index of the training frame the segmenter is fitted on (default the first).
    roi : None, "auto" or sequence of 4 int
        Image region ``(x0, y0, x1, y1)`` to process, the same in both cameras, in pixels
        (half-open: columns ``x0 <= x < x1``, rows ``y0 <= y < y1``). None (default): the
        whole image. "auto": the bounding box of every pixel labelled as a segment in the
        training images, grown by ``roi_margin``; anything of the robot outside it is not
        seen at predict time. The descriptors do not depend on where the region starts
        (the histogram is taken about the median of the edge points).
    roi_margin : int
        Pixels added on every side of the "auto" region, in ``[0, 10000]``.
    on_suspicious_input : {"warn", "raise", "ignore"}
        When a frame contradicts the training frames (see the module docstring):
        ``SuspiciousInputWarning``, ``ValueError``, or nothing.
    progress : bool
        Show a tqdm bar while describing the training frames.
    max_novelty : float or None
        The novelty check (``InputModel.max_novelty``), in ``(0, 1000]``: a segment's
        descriptor farther from the training descriptors than this factor times their
        own neighbour distances is NaN, not estimated (default ``DEFAULT_MAX_NOVELTY``).
        None: off.
    stereo_check : bool
        The stereo row check (``InputModel.row_tolerance``): a segment whose top or bottom
        edge row differs between the cameras more than in training is NaN (a distractor
        merged into its mask in one view). False: off.

    Attributes
    ----------
    segmenter_ : ColorSegmenter
        Fitted on frame ``fit_frame``.
    estimator_ : ConfigurationEstimator
        Fitted on every visible training segment.
    input_model_ : InputModel
        What the training frames looked like (visibility threshold, chain, left/right).
    n_segments_ : int
        Segments.
    image_size_ : tuple of int
        ``(W, H)`` of the frames.
    roi_ : tuple of int
        ``(x0, y0, x1, y1)``, the whole image when ``roi`` is None.
    n_train_frames_ : int
        Training frames.
    n_invisible_train_ : int
        Training segment samples without a descriptor (not visible), skipped.

    Examples
    --------
    >>> from snakelab.camera import StereoRig
    >>> from snakelab.dataset import sample_workspace
    >>> from snakelab.render import render_stereo
    >>> from snakelab.robot import Robot
    >>> robot = Robot()
    >>> configs = sample_workspace(40, np.random.default_rng(0))
    >>> frames = render_stereo(robot, StereoRig.default(), configs, rng=0)
    >>> pipe = StereoPipeline(estimator=ConfigurationEstimator(n_components=5))
    >>> pipe = pipe.fit([f.left for f in frames[:30]], [f.right for f in frames[:30]],
    ...                 robot.euler_targets(configs[:30]))
    >>> pipe.predict(frames[35].left, frames[35].right).shape
    (3, 3)
    """

    def __init__(self, segment_colors=None, n_clusters=None, segmenter_options=None,
                 n_bins=_desc.DEFAULT_N_BINS, sigma=_desc.DEFAULT_SIGMA, normalize=False,
                 min_points=1, min_area_fraction=0.2, estimator=None, fit_frame=0, roi=None,
                 roi_margin=16, on_suspicious_input="warn", progress=False,
                 max_novelty=DEFAULT_MAX_NOVELTY, stereo_check=True, method="cascade"):
        self.segment_colors = segment_colors
        self.n_clusters = n_clusters
        self.segmenter_options = segmenter_options
        self.n_bins = n_bins
        self.sigma = sigma
        self.normalize = normalize
        self.min_points = min_points
        self.min_area_fraction = min_area_fraction
        self.estimator = estimator
        self.fit_frame = fit_frame
        self.roi = roi
        self.roi_margin = roi_margin
        self.on_suspicious_input = on_suspicious_input
        self.progress = progress
        self.max_novelty = max_novelty
        self.stereo_check = stereo_check
        self.method = method

    # ------------------------------------------------------------------ pieces
    def _make_estimator(self) -> ConfigurationEstimator:
        """A fresh estimator: a clone of ``estimator``, or the one ``method`` names."""
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.estimator is not None:
            if not isinstance(self.estimator, ConfigurationEstimator):
                raise TypeError("estimator must be a ConfigurationEstimator or None, got "
                                f"{type(self.estimator).__name__}")
            if self.method != "cascade":
                raise ValueError(f"give either estimator= or method={self.method!r}, not both")
            return clone(self.estimator)
        return ConfigurationEstimator.paper() if self.method == "paper" else ConfigurationEstimator()

    @staticmethod
    def _geometry(descriptions, H=None) -> np.ndarray:
        """``geometry.stereo_geometry`` of described pairs, NaN where ``H`` (if given) is NaN."""
        G = np.stack([stereo_geometry(d) for d in descriptions])
        if H is not None:
            G[~np.all(np.isfinite(H), axis=-1)] = np.nan
        return G
    def _descriptor_options(self) -> dict:
        opts = _desc.check_radial_options(self.n_bins, self.sigma, self.normalize, False,
                                          self.min_points)
        opts.pop("subbin")
        return opts

    def _check_on_suspicious(self) -> str:
        if self.on_suspicious_input not in ON_SUSPICIOUS_INPUT:
            raise ValueError(f"on_suspicious_input must be one of {ON_SUSPICIOUS_INPUT}, got "
                             f"{self.on_suspicious_input!r}")
        return self.on_suspicious_input

    def _check_max_novelty(self) -> float | None:
        if self.max_novelty is None:
            return None
        return check_number_range(self.max_novelty, "max_novelty", 0.0, 1000.0,
                                  "(factor of the training distances), or None", low_open=True)

    def _check_stereo_check(self) -> bool:
        if not isinstance(self.stereo_check, (bool, np.bool_)):
            raise TypeError(f"stereo_check must be True or False, got {self.stereo_check!r}")
        return bool(self.stereo_check)

    def _segmenter_options(self) -> dict:
        """``ROBUST_SEGMENTATION`` under the given ``segmenter_options`` (which win)."""
        opts = self.segmenter_options
        if opts is not None and not isinstance(opts, dict):
            raise TypeError(f"segmenter_options must be a dict or None, got {type(opts).__name__}")
        return {**ROBUST_SEGMENTATION, **(opts or {})}

    def _trusted(self, descriptions) -> np.ndarray:
        """The descriptors of a batch, ``(n, n_seg, 2 n_bins)``, NaN where not visible, novel or
        failing the stereo row check."""
        H = np.stack([d.descriptors for d in descriptions])
        novel = self.input_model_.novel(H) | self.input_model_.row_mismatch(descriptions)
        if novel.any():
            H = H.copy()
            H[novel] = np.nan
        return H

    def _report(self, problems, when: str) -> None:
        """Warn about (or refuse) a suspicious input, as ``on_suspicious_input`` says."""
        if not problems:
            return
        action = self._check_on_suspicious()
        message = f"suspicious input {when}: " + "; ".join(problems)
        if action == "raise":
            raise ValueError(message)
        if action == "warn":
            warnings.warn(message, SuspiciousInputWarning, stacklevel=3)

    @staticmethod
    def _check_roi(roi, image_size) -> tuple[int, int, int, int]:
        """Validate an ``(x0, y0, x1, y1)`` region inside an image of ``(W, H)`` pixels."""
        return check_pixel_box(roi, image_size, "roi", accepted="None, 'auto' or ")

    def _describe(self, left, right, *, segmenter, image_size, roi, min_area, opts,
                  names=("left", "right")) -> _desc.StereoDescription:
        """The one path (``descriptors.describe_stereo``) for one pair, sizes checked."""
        for image, name in zip((left, right), names, strict=True):
            image = check_image(image, name)
            if (image.shape[1], image.shape[0]) != image_size:
                raise ValueError(f"{name} must have the fitted size (width, height) = "
                                 f"{image_size}, got {(image.shape[1], image.shape[0])}")
        whole = tuple(roi) == (0, 0) + tuple(image_size)
        return _desc.describe_stereo(left, right, segmenter, region=None if whole else roi,
                                     min_area=min_area, **opts)

    def _describe_pairs(self, lefts, rights, *, segmenter, image_size, roi, min_area, opts,
                        progress) -> list[_desc.StereoDescription]:
        """``_describe`` of every pair of two equally long image sequences."""
        lefts = _as_image_list(lefts, "lefts")
        rights = _as_image_list(rights, "rights")
        if len(lefts) != len(rights):
            raise ValueError(f"lefts and rights must hold the same number of images, got "
                             f"{len(lefts)} and {len(rights)}")
        pairs = tqdm(zip(lefts, rights, strict=True), total=len(lefts), disable=not progress,
                     desc="descriptors")
        return [self._describe(a, b, segmenter=segmenter, image_size=image_size, roi=roi,
                               min_area=min_area, opts=opts, names=(f"lefts[{i}]", f"rights[{i}]"))
                for i, (a, b) in enumerate(pairs)]

    def _describe_fitted(self, lefts, rights, progress) -> list[_desc.StereoDescription]:
        """The fitted pipeline's descriptions of a batch (its segmenter, region, areas)."""
        return self._describe_pairs(lefts, rights, segmenter=self.segmenter_,
                                    image_size=self.image_size_, roi=self.roi_,
                                    min_area=self.input_model_.min_area,
                                    opts=self._descriptor_options(),
                                    progress=self.progress if progress is None else progress)

    def _auto_roi(self, lefts, rights, seg, image_size) -> tuple[int, int, int, int]:
        """Bounding box (grown by ``roi_margin``) of all segment pixels in the training images."""
        margin = check_int_range(self.roi_margin, "roi_margin", 0, 10_000)
        lo, hi = np.array([np.inf, np.inf]), np.array([-np.inf, -np.inf])
        for image in tqdm([*lefts, *rights], disable=not self.progress, desc="region"):
            x, y, w, h = cv2.boundingRect((seg.predict(image) > 0).view(np.uint8))
            if w > 0 and h > 0:
                lo = np.minimum(lo, [x, y])
                hi = np.maximum(hi, [x + w, y + h])
        W, H = image_size
        if not np.all(np.isfinite(lo)):
            return 0, 0, W, H
        return (max(int(lo[0]) - margin, 0), max(int(lo[1]) - margin, 0),
                min(int(hi[0]) + margin, W), min(int(hi[1]) + margin, H))

    def descriptors(self, left, right) -> np.ndarray:
        """Stereo descriptors of one pair, as the estimator sees them.

        Parameters
        ----------
        left, right : numpy.ndarray, shape (H, W, 3), uint8
            BGR images of the fitted size.

        Returns
        -------
        numpy.ndarray, shape (n_seg, 2 n_bins)
            NaN rows: not visible.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        TypeError, ValueError
            On bad images.
        """
        check_is_fitted(self, "segmenter_")
        return self._trusted(self._describe_fitted([left], [right], False))[0]

    def descriptors_many(self, lefts, rights, progress=None) -> np.ndarray:
        """Stereo descriptors of a batch of pairs.

        Parameters
        ----------
        lefts, rights : sequence of numpy.ndarray or numpy.ndarray, shape (n, H, W, 3)
            uint8 BGR images of the fitted size.
        progress : bool or None
            tqdm bar (None: the ``progress`` parameter).

        Returns
        -------
        numpy.ndarray, shape (n, n_seg, 2 n_bins)
            NaN rows: not visible.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        TypeError, ValueError
            On bad images or unequal counts.
        """
        check_is_fitted(self, "segmenter_")
        d = self._describe_fitted(lefts, rights, progress)
        if not d:
            return np.empty((0, self.n_segments_, 2 * self.n_bins))
        return self._trusted(d)

    @classmethod
    def from_fitted(cls, segmenter: ColorSegmenter, estimator: ConfigurationEstimator,
                    roi=None, *, lefts=None, rights=None, min_area_fraction=0.2,
                    on_suspicious_input="warn", max_novelty=DEFAULT_MAX_NOVELTY, stereo_check=True,
                    **descriptor_options) -> StereoPipeline:
        """A ready pipeline from an already fitted segmenter and estimator.

        For estimators trained on cached descriptors (``snakelab.features``): pass the
        segmenter that made them (``features.fit_segmenter(dataset)``) and the same
        descriptor options. The checks of new frames (``InputModel``) need training
        images: give some (``lefts``, ``rights``, e.g. a few dozen training frames);
        without them every segment with a mask counts as visible and nothing is checked.

        Parameters
        ----------
        segmenter : ColorSegmenter
            Fitted.
        estimator : ConfigurationEstimator
            Fitted on descriptors with ``2 n_bins`` features.
        roi : sequence of 4 int or None
            ``(x0, y0, x1, y1)``: only that region of the (full-size) frames is labelled.
        lefts, rights : sequence of numpy.ndarray or None
            Training images to learn the input model from.
        min_area_fraction : float
            In ``[0, 1]``: a segment whose mask covers less than this fraction of its
            median area in ``lefts``/``rights`` (in either camera) is not visible (NaN row);
            unused without training images.
        on_suspicious_input : {"warn", "raise", "ignore"}
            When a frame contradicts the training images: ``SuspiciousInputWarning``,
            ``ValueError``, or nothing.
        max_novelty : float or None
            As for ``StereoPipeline``; unused without training images.
        stereo_check : bool
            As for ``StereoPipeline``; unused without training images.
        **descriptor_options
            ``n_bins``, ``sigma``, ``normalize``, ``min_points``.

        Returns
        -------
        StereoPipeline
            Fitted.

        Raises
        ------
        TypeError
            On an unfitted segmenter, a wrong estimator or unknown options.
        ValueError
            If the estimator's feature count does not match ``2 n_bins`` or the region
            does not fit the images.
        """
        if not isinstance(segmenter, ColorSegmenter) or not hasattr(segmenter, "label_lut_"):
            raise TypeError("segmenter must be a fitted snakelab.segmentation.ColorSegmenter")
        if not isinstance(estimator, ConfigurationEstimator):
            raise TypeError("estimator must be a fitted ConfigurationEstimator, got "
                            f"{type(estimator).__name__}")
        check_is_fitted(estimator, "n_features_in_")
        unknown = set(descriptor_options) - {"n_bins", "sigma", "normalize", "min_points"}
        if unknown:
            raise TypeError(f"unknown descriptor options {sorted(unknown)} (accepted: n_bins, "
                            "sigma, normalize, min_points)")
        image_size = tuple(segmenter.image_size_)
        roi_ = (0, 0) + image_size if roi is None else cls._check_roi(roi, image_size)
        pipe = cls(segment_colors=segmenter.segment_colors, n_clusters=segmenter.n_clusters,
                   estimator=estimator, roi=None if roi is None else roi_,
                   min_area_fraction=min_area_fraction,
                   on_suspicious_input=on_suspicious_input, max_novelty=max_novelty,
                   stereo_check=stereo_check, **descriptor_options)
        opts = pipe._descriptor_options()
        fraction = pipe._check_min_area_fraction()
        pipe._check_on_suspicious()
        pipe._check_stereo_check()
        if estimator.n_features_in_ != 2 * opts["n_bins"]:
            raise ValueError(f"the estimator expects {estimator.n_features_in_} features, the "
                             f"descriptor gives 2 * n_bins = {2 * opts['n_bins']}")
        model = InputModel.off(segmenter.n_segments_)
        if lefts is not None or rights is not None:
            if lefts is None or rights is None:
                raise TypeError("give both lefts and rights (training images), or neither")
            descs = pipe._describe_pairs(lefts, rights, segmenter=segmenter,
                                         image_size=image_size, roi=roi_, min_area=0, opts=opts,
                                         progress=False)
            if not descs:
                raise ValueError("lefts and rights must hold at least one training image each")
            model, _, problems = InputModel.learn(descs, image_size, fraction,
                                                  opts["min_points"], pipe._check_max_novelty(),
                                                  pipe._check_stereo_check())
            pipe._report(problems, "in the training images")
        pipe.segmenter_ = segmenter
        pipe.estimator_ = estimator
        pipe.input_model_ = model
        pipe.n_segments_ = segmenter.n_segments_
        pipe.image_size_ = image_size
        pipe.roi_ = roi_
        return pipe

    def _check_min_area_fraction(self) -> float:
        return check_number_range(self.min_area_fraction, "min_area_fraction", 0.0, 1.0,
                                    "(of the segment's median training area)")

    # ------------------------------------------------------------------ fit / predict
    def fit(self, lefts, rights, E):
        """Fit the segmenter, learn the input model and fit the estimator.

        The segmenter is fitted on frame ``fit_frame``, every training pair is described
        (``descriptors.describe_stereo``), the input model (``InputModel``) is learned,
        and the estimator is fitted on all visible segments. Nothing is stored until the
        last step has succeeded.

        Parameters
        ----------
        lefts, rights : sequence of numpy.ndarray or numpy.ndarray, shape (n, H, W, 3)
            uint8 BGR images.
        E : array_like, shape (n_frames, n_seg, 3)
            ZYX Euler angles [rad] of the end disks.

        Returns
        -------
        StereoPipeline
            ``self``, fitted.

        Raises
        ------
        TypeError, ValueError
            On bad parameters or input (and, with ``on_suspicious_input="raise"``,
            training frames that contradict themselves).

        Warns
        -----
        SuspiciousInputWarning
            If the training frames look wrong (RGB order, marker colours out of order).
        """
        lefts = _as_image_list(lefts, "lefts")
        rights = _as_image_list(rights, "rights")
        E = as_float_array(E, "E")
        if E.ndim != 3 or E.shape[2] != 3:
            raise ValueError(f"E must have shape (n_frames, n_seg, 3) (ZYX Euler angles in "
                             f"rad), got {E.shape}")
        n, n_seg = E.shape[:2]
        if len(lefts) != n or len(rights) != n:
            raise ValueError(f"lefts ({len(lefts)}), rights ({len(rights)}) and E ({n}) must "
                             "hold the same number of frames")
        if n == 0:
            raise ValueError("fit needs at least one training frame")
        if isinstance(self.fit_frame, bool) or not isinstance(self.fit_frame, (int, np.integer)):
            raise TypeError(f"fit_frame must be an integer index of a training frame, got "
                            f"{self.fit_frame!r}")
        if not 0 <= self.fit_frame < n:
            raise ValueError(f"fit_frame must index a training frame (0..{n - 1}), got "
                             f"{self.fit_frame}")
        fit_frame = int(self.fit_frame)
        opts = self._descriptor_options()
        fraction = self._check_min_area_fraction()
        self._check_on_suspicious()
        est = self._make_estimator()
        first = check_image(lefts[fit_frame], "lefts[fit_frame]")
        image_size = (first.shape[1], first.shape[0])
        seg = make_segmenter(n_seg, self.segment_colors, self.n_clusters, self._segmenter_options())
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            seg.fit(first)
        for w in caught:  # the segmenter's own warnings, the suspicious ones as we are told
            if issubclass(w.category, SuspiciousInputWarning):
                self._report([str(w.message)], "in the fit frame")
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        if seg.n_segments_ != n_seg:
            raise ValueError(f"the segmenter has {seg.n_segments_} segments, E has {n_seg}")
        if self.roi is None:
            roi = (0, 0) + image_size
        elif isinstance(self.roi, str) and self.roi == "auto":
            roi = self._auto_roi(lefts, rights, seg, image_size)
        else:
            roi = self._check_roi(self.roi, image_size)
        descs = self._describe_pairs(lefts, rights, segmenter=seg, image_size=image_size, roi=roi,
                                     min_area=0, opts=opts, progress=self.progress)
        model, H, problems = InputModel.learn(descs, image_size, fraction, opts["min_points"],
                                              self._check_max_novelty(), self._check_stereo_check())
        self._report(problems, "in the training frames")
        est.fit(H, E, geometry=self._geometry(descs, H))
        # every learned attribute is set together, after the last step that can raise
        self.segmenter_ = seg
        self.estimator_ = est
        self.input_model_ = model
        self.n_segments_ = n_seg
        self.image_size_ = image_size
        self.roi_ = roi
        self.n_train_frames_ = n
        self.n_invisible_train_ = int(np.sum(~np.all(np.isfinite(H), axis=-1)))
        return self

    def predict(self, left, right) -> np.ndarray:
        """ZYX Euler angles of every segment in one stereo pair.

        Parameters
        ----------
        left, right : numpy.ndarray, shape (H, W, 3), uint8
            BGR images of the fitted size.

        Returns
        -------
        numpy.ndarray, shape (n_seg, 3)
            Angles [rad]; NaN rows: not visible.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        TypeError, ValueError
            On bad images (or, with ``on_suspicious_input="raise"``, a suspicious pair).

        Warns
        -----
        SuspiciousInputWarning
            If the pair contradicts the training frames (see the module docstring).
        """
        check_is_fitted(self, "estimator_")
        d = self._describe_fitted([left], [right], False)
        if self._check_on_suspicious() != "ignore":
            self._report([p.replace("frame(s) [0]: ", "") for p in self.input_model_.check(d)],
                         "in this stereo pair")
        H = self._trusted(d)
        return self.estimator_.predict(H, geometry=self._geometry(d, H))[0]

    def predict_many(self, lefts, rights, progress=None) -> np.ndarray:
        """ZYX Euler angles of every segment in a batch of stereo pairs.

        Parameters
        ----------
        lefts, rights : sequence of numpy.ndarray or numpy.ndarray, shape (n, H, W, 3)
            uint8 BGR images of the fitted size.
        progress : bool or None
            tqdm bar (None: the ``progress`` parameter).

        Returns
        -------
        numpy.ndarray, shape (n, n_seg, 3)
            Angles [rad]; NaN rows: not visible.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        TypeError, ValueError
            On bad images (or, with ``on_suspicious_input="raise"``, suspicious pairs).

        Warns
        -----
        SuspiciousInputWarning
            Once, naming the frames that contradict the training frames.
        """
        check_is_fitted(self, "estimator_")
        d = self._describe_fitted(lefts, rights, progress)
        if not d:
            return np.empty((0, self.n_segments_, 3))
        if self._check_on_suspicious() != "ignore":
            self._report(self.input_model_.check(d), f"in {len(d)} stereo pairs")
        H = self._trusted(d)
        return self.estimator_.predict(H, geometry=self._geometry(d, H))

    def track(self, lefts, rights, tracker, progress=None, candidates=None) -> np.ndarray:
        """Filtered ZYX Euler angles of a stereo sequence: ``predict_many``, then a tracker.

        The per-frame estimates (``predict_many``, the same checks and warnings) feed a
        fitted ``snakelab.tracking.ConfigurationTracker``, which is run over the sequence
        from a reset, causally (frame ``t``'s estimate uses frames ``<= t`` only).

        Parameters
        ----------
        lefts, rights : sequence of numpy.ndarray or numpy.ndarray, shape (n, H, W, 3)
            uint8 BGR images of the fitted size, in time order.
        tracker : snakelab.tracking.ConfigurationTracker
            Fitted (its noises learned from this pipeline's residuals on held-out frames).
        progress : bool or None
            tqdm bar (None: the ``progress`` parameter).
        candidates : snakelab.tracking.NeighbourCandidates or None
            If given (fitted on training descriptors), alternative per-frame estimates
            the tracker may use where an estimate fails its gate.

        Returns
        -------
        numpy.ndarray, shape (n, n_seg, 3)
            Angles [rad]; NaN rows: a segment not yet seen, or not seen for longer than
            the tracker's ``max_coast`` frames.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``, or with an unfitted tracker.
        TypeError
            ``tracker`` (or ``candidates``) of the wrong type.
        ValueError
            On bad images, or a tracker for another number of segments.
        """
        from .tracking import ConfigurationTracker, NeighbourCandidates  # tracking imports nothing of this

        check_is_fitted(self, "estimator_")
        if not isinstance(tracker, ConfigurationTracker):
            raise TypeError("tracker must be a fitted snakelab.tracking.ConfigurationTracker, got "
                            f"{type(tracker).__name__}")
        check_is_fitted(tracker, "R_")
        if tracker.n_segments_ != self.n_segments_:
            raise ValueError(f"tracker was fitted for {tracker.n_segments_} segments, the pipeline has "
                             f"{self.n_segments_}")
        if candidates is not None and not isinstance(candidates, NeighbourCandidates):
            raise TypeError("candidates must be a fitted snakelab.tracking.NeighbourCandidates or None, got "
                            f"{type(candidates).__name__}")
        if candidates is None:
            return tracker.run(self.predict_many(lefts, rights, progress))
        check_is_fitted(self, "segmenter_")
        d = self._describe_fitted(lefts, rights, progress)
        if not d:
            return np.empty((0, self.n_segments_, 3))
        if self._check_on_suspicious() != "ignore":
            self._report(self.input_model_.check(d), f"in {len(d)} stereo pairs")
        H = self._trusted(d)  # the novelty and row checks as in predict_many (issue 11)
        return tracker.run(self.estimator_.predict(H, geometry=self._geometry(d, H)), candidates.candidates(H))

    def score(self, lefts, rights, E) -> float:
        """Negative overall median rotational error [deg] (higher is better).

        Parameters
        ----------
        lefts, rights : sequence of numpy.ndarray
            Stereo pairs.
        E : array_like, shape (n, n_seg, 3)
            True ZYX Euler angles [rad].

        Returns
        -------
        float
            ``-evaluate(lefts, rights, E)["overall"]``.
        """
        return -self.evaluate(lefts, rights, E)["overall"]

    def evaluate(self, lefts, rights, E) -> dict:
        """Error summary of the predictions against true angles.

        Parameters
        ----------
        lefts, rights : sequence of numpy.ndarray
            Stereo pairs.
        E : array_like, shape (n, n_seg, 3)
            True ZYX Euler angles [rad].

        Returns
        -------
        dict
            ``snakelab.metrics.error_summary`` (degrees).
        """
        return error_summary(self.predict_many(lefts, rights), as_float_array(E, "E"))

    # ------------------------------------------------------------------ persistence
    def save(self, path) -> tuple[Path, Path]:
        """Write the fitted pipeline as ``<path>.npz`` (arrays) + ``<path>.json`` (manifest).

        No pickle (``snakelab.persistence``): the parameters and fitted scalars as JSON;
        the segmenter's label tables and cluster centres (``ColorSegmenter.fitted_state``),
        the input model's thresholds and training descriptors (``InputModel.state``) and
        the estimator, through its own ``save`` (``persistence.embed_model``: any
        estimator class with the persistence protocol), as arrays. Both files are written
        as one unit, with the format version and a digest of every array.

        Parameters
        ----------
        path : str or os.PathLike
            With or without the ``.npz`` / ``.json`` suffix; folders are created.

        Returns
        -------
        tuple of pathlib.Path
            ``(npz_path, json_path)``.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        TypeError, ValueError
            A parameter JSON cannot hold, or an estimator without ``save``/``load``.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> from snakelab.camera import StereoRig
        >>> from snakelab.dataset import sample_workspace
        >>> from snakelab.render import render_stereo
        >>> from snakelab.robot import Robot
        >>> robot = Robot()
        >>> configs = sample_workspace(30, np.random.default_rng(1))
        >>> frames = render_stereo(robot, StereoRig.default(), configs, rng=1)
        >>> pipe = StereoPipeline(estimator=ConfigurationEstimator(n_components=5)).fit(
        ...     [f.left for f in frames[:25]], [f.right for f in frames[:25]],
        ...     robot.euler_targets(configs[:25]))
        >>> npz, js = pipe.save(pathlib.Path(tempfile.mkdtemp()) / "pipeline")
        >>> back = StereoPipeline.load(npz)
        >>> f = frames[27]
        >>> bool(np.array_equal(back.predict(f.left, f.right), pipe.predict(f.left, f.right),
        ...                     equal_nan=True))
        True
        """
        check_is_fitted(self, "estimator_")
        params = self.get_params(deep=False)
        given = params.pop("estimator")
        seg_meta, arrays = self.segmenter_.fitted_state("segmenter/")
        model_meta, model_arrays = self.input_model_.state("input_model/")
        est_meta, est_arrays = persistence.embed_model(self.estimator_, "estimator/")
        fitted = {"n_segments_": int(self.n_segments_), "image_size_": list(self.image_size_),
                  "roi_": [int(v) for v in self.roi_]}
        for name in ("n_train_frames_", "n_invisible_train_"):
            if hasattr(self, name):
                fitted[name] = int(getattr(self, name))
        payload = {"params": params, "estimator_given": given is not None, "fitted": fitted,
                   "segmenter": seg_meta, "input_model": model_meta, "estimator": est_meta}
        return persistence.save_model(path, _KIND, payload, {**arrays, **model_arrays, **est_arrays})

    @classmethod
    def load(cls, path) -> StereoPipeline:
        """Rebuild a pipeline written by ``save``; it predicts exactly as the saved one did.

        Parameters
        ----------
        path : str or os.PathLike
            As given to ``save`` (with or without the suffix).

        Returns
        -------
        StereoPipeline
            Fitted. Its ``estimator`` parameter is an unfitted copy of the fitted
            estimator (None if it was None).

        Raises
        ------
        FileNotFoundError
            No manifest or arrays file.
        ValueError
            The two files do not belong together or were modified, another format or
            format version, a manifest field missing or of the wrong type, parameters
            that fail validation, or parts that contradict each other.

        Examples
        --------
        >>> StereoPipeline.load("/nonexistent/pipeline")
        Traceback (most recent call last):
        ...
        FileNotFoundError: no StereoPipeline manifest at /nonexistent/pipeline.json
        """
        manifest, arrays = persistence.load_model(path, _KIND)
        where = manifest["json_path"]
        req = persistence.require
        params = req(manifest, "params", "dict", where)
        try:
            pipe = cls(**params)
            pipe._descriptor_options()
            pipe._check_min_area_fraction()
            pipe._check_on_suspicious()
            pipe._check_max_novelty()
            pipe._check_stereo_check()
            pipe._segmenter_options()
            pipe._make_estimator()  # the method
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{where}: the saved parameters fail validation: {exc}") from None
        seg = ColorSegmenter.from_fitted_state(req(manifest, "segmenter", "dict", where), arrays,
                                               f"{where} (segmenter)", "segmenter/")
        model = InputModel.from_state(req(manifest, "input_model", "dict", where), arrays,
                                      f"{where} (input model)", "input_model/")
        est = persistence.restore_model(req(manifest, "estimator", "dict", where), arrays, "estimator/",
                                        f"{where} (estimator)")
        fitted = req(manifest, "fitted", "dict", where)
        n_seg = req(fitted, "n_segments_", "int", where)
        size = tuple(req(fitted, "image_size_", "list", where))
        roi = req(fitted, "roi_", "list", where)
        n_bins = pipe._descriptor_options()["n_bins"]
        if n_seg != seg.n_segments_ or n_seg != model.n_segments or size != tuple(seg.image_size_):
            raise ValueError(f"{where}: the segmenter, the input model and the pipeline disagree on the "
                             "number of segments or the image size")
        if getattr(est, "n_features_in_", None) != 2 * n_bins:
            raise ValueError(f"{where}: the estimator expects {getattr(est, 'n_features_in_', None)} "
                             f"features, the descriptor gives 2 * n_bins = {2 * n_bins}")
        try:
            roi = cls._check_roi(roi, size)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        if req(manifest, "estimator_given", "bool", where):
            pipe.estimator = clone(est)
        pipe.segmenter_ = seg
        pipe.estimator_ = est
        pipe.input_model_ = model
        pipe.n_segments_ = n_seg
        pipe.image_size_ = size
        pipe.roi_ = roi
        for name in ("n_train_frames_", "n_invisible_train_"):
            if name in fitted:
                setattr(pipe, name, req(fitted, name, "int", where))
        return pipe


_KIND = "StereoPipeline"
