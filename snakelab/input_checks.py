"""What a stereo pipeline's training frames looked like, learned at fit and checked on new frames.

``InputModel.learn`` reads the described training frames of a ``StereoPipeline``
(``descriptors.StereoDescription``: descriptors, edge points and mask areas per camera and
segment) and keeps what a new frame must agree with, because the failures it catches give
confident, wrong angles:

* **visibility**: a segment reduced to a fragment (e.g. the anti-aliased rim of a segment
  that is otherwise hidden, ~150 px instead of ~2000) is *not visible*: its mask must
  cover at least ``min_area_fraction`` of that segment's median area in the training
  frames (``InputModel.min_area``);
* **the chain**: segment k's mask adjoins segment k-1's, and the proximal segment's base
  end stays where it was in every training frame; contradicted (in the training frames
  themselves, or in a new frame) when the marker colours are in the wrong order or the
  images are in RGB order;
* **left/right order**: the sign of the disparity of the segment medians, where the
  training frames show one, and which camera order the training descriptors support (the
  nearest training descriptor of ``[H_L, H_R]`` against that of ``[H_R, H_L]``: the
  descriptor is its left camera's half followed by its right camera's); contradicted
  when left and right images are swapped;
* **novelty**: a descriptor far from every training descriptor of its segment, measured
  against the training set's own local density (a distractor merged into the mask, a
  heavy occlusion), is not trusted;
* **stereo rows**: the cameras sit side by side, so a segment spans nearly the same image
  rows in both views; a segment whose top or bottom row differs more than in training is
  not trusted;
* **whole segments** (``at_border``): a segment whose mask reaches the border of the
  image, or of the region of interest, is partly out of view and not trusted;
* **two views**: identical left and right views (the same image given for both cameras:
  zero disparity everywhere) cannot come from a stereo rig;
* **rig drift** (``base_anchor``, a ``rig_drift.BaseAnchor``): segment 1's base found in a
  batch consistently away from where the training frames showed it: the cameras moved since
  fit (``InputModel.moved`` re-anchors the checks on frames of the moved rig); the same
  anchor places the base in each frame for the estimator (``InputModel.place_base``).

``InputModel.check`` turns contradictions of a batch into sentences naming the frames;
``InputModel.trusted`` gives the batch's descriptors with a NaN row wherever the novelty,
the row or the border check refuses a segment. Every learned array is per camera (axis 0: left,
right) and/or per segment (proximal first); a check the training frames did not support
is off (NaN / 0 / False / inf / empty).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import cv2
import numpy as np
from sklearn.neighbors import NearestNeighbors

from .rig_drift import BaseAnchor

__all__ = ["ADJACENCY_PX", "DEFAULT_MAX_NOVELTY", "MIN_BATCH", "MIN_CHECK_FRAMES", "NOVELTY_NEIGHBORS",
           "ORDER_MARGIN_BATCH", "ORDER_MARGIN_FRAME", "ROW_MARGIN_PX", "InputModel", "at_border"]

ADJACENCY_PX = 3.0
"""Consecutive segments adjoin when their edge bands come within this many pixels."""

MIN_CHECK_FRAMES = 10
"""Fewest training frames (with the segments seen) for a structure check to be learned."""

ORDER_MARGIN_FRAME = 0.6
"""A frame looks left/right swapped when ``sum_k log(d_swapped / d_given) < -0.6``: the
swapped descriptors are that much nearer the training ones (``InputModel.order_evidence``)."""

ORDER_MARGIN_BATCH = 0.2
"""A batch of at least ``MIN_BATCH`` frames looks swapped when the median of that sum is
below ``-0.2``."""

MIN_BATCH = 5
"""Frames with evidence needed for the batch-level left/right test."""

DEFAULT_MAX_NOVELTY = 2.0
"""The factor of the novelty check by default (``InputModel.max_novelty``)."""

NOVELTY_NEIGHBORS = 3
"""Nearest training descriptors the novelty check averages over."""

ROW_MARGIN_PX = 4.0
"""Pixels added to the stereo row check's learned tolerance (``InputModel.row_tolerance``)."""


# ---------------------------------------------------------------- small measures

def _median_x(points: np.ndarray) -> float:
    return float(np.median(points[:, 0])) if len(points) else np.nan


def _row_extent(points: np.ndarray) -> np.ndarray:
    """Topmost and bottommost row [px] of a segment's edge points (NaN if none)."""
    return np.array([points[:, 1].min(), points[:, 1].max()], float) if len(points) else np.full(2, np.nan)


def _gap(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance [px] between two sets of integer edge pixels (inf if one is empty).

    Rasterised on the pair's bounding box: a distance transform of ``a`` read at ``b``'s
    pixels (a k-d tree query of every point costs ten times more). Edge bands of segments
    that touch share pixels, and then the gap is 0 without the transform.
    """
    if not len(a) or not len(b):
        return np.inf
    ax, ay, bx, by = a[:, 0], a[:, 1], b[:, 0], b[:, 1]  # per column: faster than axis=0 of (n, 2)
    lo = np.array([min(ax.min(), bx.min()), min(ay.min(), by.min())]).astype(np.intp)
    hi = np.array([max(ax.max(), bx.max()), max(ay.max(), by.max())]).astype(np.intp) + 1
    canvas = np.ones((hi[1] - lo[1], hi[0] - lo[0]), np.uint8)
    ia = a.astype(np.intp) - lo
    canvas[ia[:, 1], ia[:, 0]] = 0
    ib = b.astype(np.intp) - lo
    if not canvas[ib[:, 1], ib[:, 0]].all():  # a shared pixel
        return 0.0
    dist = cv2.distanceTransform(canvas, cv2.DIST_L2, cv2.DIST_MASK_5)  # within ~2 % of exact
    return float(dist[ib[:, 1], ib[:, 0]].min())


def _nearest(points: np.ndarray, point: np.ndarray) -> float:
    """Distance [px] from ``point`` to the nearest of ``points``."""
    return float(np.min(np.hypot(*(points - point).T)))


def _frames(indices, first: int = 0) -> str:
    """``frame(s) [0, 3, ...]`` for a message (each index plus ``first``), at most ten shown."""
    idx = sorted(set(int(i) + first for i in indices))
    shown = ", ".join(map(str, idx[:10])) + (f", ... ({len(idx)} frames)" if len(idx) > 10 else "")
    return f"frame(s) [{shown}]"


def _swap_halves(H: np.ndarray) -> np.ndarray:
    """``[H_L, H_R] -> [H_R, H_L]`` on the last axis."""
    n = H.shape[-1] // 2
    return np.concatenate([H[..., n:], H[..., :n]], axis=-1)


def _squared_distances(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``(len(q), len(ref))`` squared Euclidean distances (one matrix product)."""
    return np.einsum("ij,ij->i", q, q)[:, None] + np.einsum("ij,ij->i", ref, ref)[None] - 2.0 * (q @ ref.T)


def _spread(ref: np.ndarray) -> np.ndarray:
    """Each row's mean distance to its ``NOVELTY_NEIGHBORS`` nearest other rows (empty if too few)."""
    if len(ref) <= NOVELTY_NEIGHBORS:
        return np.empty(0)
    nn = NearestNeighbors(n_neighbors=NOVELTY_NEIGHBORS).fit(ref)
    return nn.kneighbors(return_distance=True)[0].mean(axis=1)  # excludes each row itself


def _distinct_rows(ref: np.ndarray) -> np.ndarray:
    """``ref`` without rows that repeat an earlier one exactly, in their first order.

    A repeated training descriptor is one point of the reference: counted twice, it would
    be its own nearest neighbour at distance 0 and shrink ``_spread``.
    """
    if len(ref) == 0:
        return ref
    _, first = np.unique(ref, axis=0, return_index=True)
    return ref[np.sort(first)]


def _repeated_frames(H: np.ndarray) -> int:
    """Frames whose descriptors (NaN where not visible) repeat an earlier frame's exactly."""
    return len(H) - len({row.tobytes() for row in H.reshape(len(H), -1)})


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


# ---------------------------------------------------------------- learning, one check each

def _visibility(descriptions, min_area_fraction: float, min_points: int):
    """``min_area`` (2, n_seg), ``seen`` (n, 2, n_seg) and the descriptors with fragments NaN."""
    H = np.stack([d.descriptors for d in descriptions])
    areas = np.stack([[d.left.areas, d.right.areas] for d in descriptions])  # (n, 2, n_seg)
    counts = np.stack([[d.left.counts, d.right.counts] for d in descriptions])
    min_area = np.zeros((2, H.shape[1]))
    for c in range(2):
        for k in range(H.shape[1]):
            a = areas[:, c, k][areas[:, c, k] > 0]
            if a.size:
                min_area[c, k] = np.ceil(min_area_fraction * np.median(a))
    seen = (areas >= min_area[None]) & (counts >= min_points) & (areas > 0)
    return min_area, seen, np.where(seen.all(axis=1)[..., None], H, np.nan)


def _base_end(descriptions, seen, image_size, scale):
    """Per camera, the pixel on segment 1's outline in the most frames and its tolerance; problems."""
    W, Hh = image_size
    base_point, base_tol, problems = np.full((2, 2), np.nan), np.full(2, np.nan), []
    for c in range(2):
        points = [(d.left, d.right)[c].points[0] for i, d in enumerate(descriptions) if seen[i, c, 0]]
        if len(points) < MIN_CHECK_FRAMES:
            continue
        cover = np.zeros(W * Hh, np.float32)
        for p in points:
            p = p.astype(np.intp)
            cover[np.unique(p[:, 0] + W * p[:, 1])] += 1
        cover = cv2.blur(cover.reshape(Hh, W), (5, 5))
        y, x = np.unravel_index(int(np.argmax(cover)), cover.shape)
        b = np.array([x, y], float)
        d = np.array([_nearest(p, b) for p in points])
        stays = float(np.mean(d <= ADJACENCY_PX))
        if stays >= 0.5:
            base_point[c] = b
            base_tol[c] = max(2 * float(np.quantile(d, 0.9)), scale[c, 0])
        else:
            problems.append(
                f"segment 1's base end does not stay put in the training frames "
                f"({'left' if c == 0 else 'right'} camera: its outline passes the most "
                f"frequent point in only {100 * stays:.0f} % of them)")
    return base_point, base_tol, problems


def _adjacency(descriptions, seen):
    """Which consecutive segments adjoin in at least 90 % of the frames (both cameras); problems."""
    n_seg = seen.shape[2]
    adjacent, problems = np.zeros(max(n_seg - 1, 0), bool), []
    for j in range(n_seg - 1):
        fractions = []
        for c in range(2):
            edges = [(d.left, d.right)[c].points for i, d in enumerate(descriptions)
                     if seen[i, c, j] and seen[i, c, j + 1]]
            if len(edges) >= MIN_CHECK_FRAMES:
                fractions.append(float(np.mean([_gap(e[j], e[j + 1]) <= ADJACENCY_PX for e in edges])))
        if len(fractions) == 2:
            adjacent[j] = min(fractions) >= 0.9
            if min(fractions) < 0.6:
                problems.append(f"segment {j + 2} does not adjoin segment {j + 1} in "
                                f"{100 * (1 - min(fractions)):.0f} % of the training frames")
    return adjacent, problems


def _disparity_signs(descriptions, both) -> np.ndarray:
    """Per segment, the sign of ``median x (left) - median x (right)`` all frames agree on (or 0)."""
    sign = np.zeros(both.shape[1], int)
    for k in range(both.shape[1]):
        frames = np.flatnonzero(both[:, k])
        if len(frames) < MIN_CHECK_FRAMES:
            continue
        dx = np.array([_median_x(descriptions[i].left.points[k]) - _median_x(descriptions[i].right.points[k])
                       for i in frames])
        for s in (1, -1):
            if np.mean(s * dx > 0) >= 0.98 and np.median(np.abs(dx)) >= 2.0:
                sign[k] = s
    return sign


def _row_tolerances(descriptions, both) -> np.ndarray:
    """Per segment, the accepted top and bottom row differences between the cameras (inf: off)."""
    row_tol = np.full((both.shape[1], 2), np.inf)
    for k in range(both.shape[1]):
        frames = np.flatnonzero(both[:, k])
        if len(frames) >= MIN_CHECK_FRAMES:
            dy = np.array([_row_extent(descriptions[i].left.points[k]) - _row_extent(descriptions[i].right.points[k])
                           for i in frames])
            row_tol[k] = 2 * np.quantile(np.abs(dy), 0.99, axis=0) + ROW_MARGIN_PX
    return row_tol


# ---------------------------------------------------------------- checking a batch

def _base_finding(model, d, seen) -> tuple[bool, float | None]:
    """Segment 1's base end in one frame: seen where the other camera had it (in either camera),
    and the largest distance [px] from the base end where it is neither (None if none)."""
    swapped, worst = False, None
    for c, e in enumerate((d.left, d.right)):
        if not (seen[c][0] and np.isfinite(model.base_point[c, 0])):
            continue
        dist = _nearest(e.points[0], model.base_point[c])
        if dist <= model.base_tolerance[c]:
            continue
        if _nearest(e.points[0], model.base_point[1 - c]) <= model.base_tolerance[1 - c]:
            swapped = True
        else:
            worst = dist if worst is None else max(worst, dist)
    return swapped, worst


def _identical_views(d) -> bool:
    """Left and right show exactly the same segments (the same image for both cameras)."""
    return bool(d.left.counts.any()) and np.array_equal(d.left.areas, d.right.areas) and all(
        np.array_equal(a, b) for a, b in zip(d.left.points, d.right.points, strict=True))


def _identical_problems(descriptions, first: int = 0) -> list[str]:
    """The sentence for the frames whose two views are identical (none: empty)."""
    same = [i for i, d in enumerate(descriptions) if _identical_views(d)]
    if not same:
        return []
    return [f"{_frames(same, first)}: the left and right views are identical (zero disparity "
            "everywhere, which no stereo rig gives: the same images given for both cameras?)"]


def at_border(descriptions, box) -> np.ndarray:
    """Which segments touch the border of the labelled window, in either camera.

    A segment whose mask reaches the window's edge (the image, or the region of interest)
    is cut off: part of it is outside the view, so its descriptor is not that of a whole
    segment. The edge band of a mask (``segmentation.sobel_edge_points``) reaches the
    window's first or last row or column exactly where the mask does.

    Parameters
    ----------
    descriptions : sequence of snakelab.descriptors.StereoDescription
        The frames.
    box : sequence of 4 int
        ``(x0, y0, x1, y1)``, half-open: the window the frames were labelled in.

    Returns
    -------
    numpy.ndarray, shape (n, n_seg), bool
        True where a segment's edge points reach the window's border.

    Examples
    --------
    >>> from snakelab.descriptors import StereoDescription
    >>> from snakelab.segmentation import SegmentEdges
    >>> e = SegmentEdges((np.array([[5.0, 0.0], [6.0, 3.0]]), np.array([[5.0, 5.0]])), np.array([9, 9]))
    >>> at_border([StereoDescription(np.zeros((2, 8)), e, e)], (0, 0, 20, 20)).tolist()
    [[True, False]]
    """
    x0, y0, x1, y1 = (float(v) for v in box)
    out = np.zeros((len(descriptions), descriptions[0].n_segments if descriptions else 0), bool)
    for i, d in enumerate(descriptions):
        for e in (d.left, d.right):
            for k, p in enumerate(e.points):
                if len(p):
                    out[i, k] |= bool(p[:, 0].min() <= x0 or p[:, 1].min() <= y0
                                      or p[:, 0].max() >= x1 - 1 or p[:, 1].max() >= y1 - 1)
    return out


def _border_problems(cut: np.ndarray, first: int = 0) -> list[str]:
    """One sentence per segment cut off by the window's border in some frames."""
    return [f"{_frames(np.flatnonzero(cut[:, k]), first)}: segment {k + 1} touches the border of the "
            "image (or of the region of interest): part of it is out of view, so it is not estimated "
            "(move the cameras or the robot so that it is whole in both views)"
            for k in np.flatnonzero(cut.any(axis=0))]


def _structure_problems(model, descriptions, first: int = 0) -> list[str]:
    """The base-end, adjacency and disparity contradictions of a batch, one sentence each
    (frame indices plus ``first``)."""
    base, base_swapped, joint, disparity = {}, [], {}, []
    for i, d in enumerate(descriptions):
        seen = [(e.areas >= model.min_area[c]) & (e.counts > 0) for c, e in enumerate((d.left, d.right))]
        swapped, worst = _base_finding(model, d, seen)
        if swapped:
            base_swapped.append(i)
        if worst is not None:
            base[i] = worst
        for c, e in enumerate((d.left, d.right)):
            for j in np.flatnonzero(model.adjacent):
                if seen[c][j] and seen[c][j + 1] and _gap(e.points[j], e.points[j + 1]) > model.gap_tolerance[c, j]:
                    joint.setdefault(j, []).append(i)
        checked = [k for k in np.flatnonzero(model.disparity_sign) if seen[0][k] and seen[1][k] and d.visible[k]]
        if checked and all(model.disparity_sign[k] * (_median_x(d.left.points[k]) - _median_x(d.right.points[k])) < 0
                           for k in checked):
            disparity.append(i)
    problems = []
    if base:
        problems.append(f"{_frames(base, first)}: segment 1's outline is {max(base.values()):.0f} px from "
                        "its base end in the training frames (marker colours in another "
                        "order, or RGB images?)")
    if base_swapped:
        problems.append(f"{_frames(base_swapped, first)}: segment 1's base end is where the other "
                        "camera saw it in the training frames (left and right images swapped?)")
    for j, frames in sorted(joint.items()):
        problems.append(f"{_frames(frames, first)}: segment {j + 2} does not adjoin segment {j + 1} as in "
                        "every training frame (marker colours in another order?)")
    if disparity:
        problems.append(f"{_frames(disparity, first)}: the left/right disparity of the segments has "
                        "the opposite sign to every training frame (left and right images swapped?)")
    return problems


def _order_problems(order: np.ndarray, first: int = 0) -> list[str]:
    """The left/right order contradiction of a batch's ``order_evidence`` (at most one sentence;
    frame indices plus ``first``)."""
    evidence = order[np.isfinite(order)]
    if evidence.size >= MIN_BATCH:  # a batch: its median (single frames are noisy)
        if np.median(evidence) < -ORDER_MARGIN_BATCH:
            return ["the segments' descriptors match the training ones better with left and right "
                    f"swapped (median evidence {np.median(evidence):.2f} over {evidence.size} frames): "
                    "left and right images swapped?"]
        return []
    flagged = np.flatnonzero(order < -ORDER_MARGIN_FRAME).tolist()
    if flagged:
        return [f"{_frames(flagged, first)}: the segments' descriptors match the training ones much better "
                "with left and right swapped (left and right images swapped?)"]
    return []


@dataclass(frozen=True, eq=False)
class InputModel:
    """What the training frames of a ``StereoPipeline`` looked like, to check new frames.

    Learned by ``InputModel.learn`` (see the module docstring for the checks); immutable.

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
        Per segment, the finite training descriptors ``(m_k, d)`` (for the left/right
        order test and the novelty check).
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
        times their own ``reference_spread`` is not trusted. None: off.
    row_tolerance : numpy.ndarray, shape (n_seg, 2), or None
        The stereo row check: per segment, the largest difference [px] accepted between
        the left and the right camera's topmost and bottommost edge rows, learned as twice
        the 99th percentile of the training frames' differences plus ``ROW_MARGIN_PX``;
        inf (or None, stored as inf): off.
    base_anchor : snakelab.rig_drift.BaseAnchor or None
        The template of segment 1's base in the training frames (the base in each frame,
        the rig drift check); None: off.

    Examples
    --------
    >>> m = InputModel.off(2)
    >>> m.min_area.tolist(), m.adjacent.tolist(), m.disparity_sign.tolist()
    ([[0.0, 0.0], [0.0, 0.0]], [False], [0, 0])
    >>> m.check([]), m.novel(np.zeros((1, 2, 8))).tolist()
    ([], [[False, False]])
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
    base_anchor: BaseAnchor | None = None

    def __post_init__(self):
        if self.row_tolerance is None:
            object.__setattr__(self, "row_tolerance", np.full((self.n_segments, 2), np.inf))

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
                   np.zeros(max(n - 1, 0), bool), np.full((2, max(n - 1, 0)), np.inf), np.zeros(n, int),
                   tuple(np.empty((0, 0)) for _ in range(n)), 0, False, (), None, np.full((n, 2), np.inf))

    @classmethod
    def learn(cls, descriptions, image_size, min_area_fraction: float = 0.2, min_points: int = 1,
              max_novelty: float | None = None, stereo_rows: bool = True) -> tuple[InputModel, np.ndarray, list[str]]:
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
            Factor of the novelty check (``max_novelty`` above); None: no check.
        stereo_rows : bool
            Learn the stereo row check (``row_tolerance``); False: off.

        Returns
        -------
        model : InputModel
            The learned model.
        H : numpy.ndarray, shape (n, n_seg, d)
            The training descriptors with fragments made NaN.
        problems : list of str
            Contradictions found in the training frames themselves (e.g. marker
            colours in the wrong order).

        Warns
        -----
        UserWarning
            Training frames that repeat an earlier one exactly (the same descriptors, e.g.
            a labels row given twice). A repeated descriptor counts once in ``references``
            (and so in ``reference_spread``): twice, it would be its own nearest neighbour
            and halve the spread, and the novelty check would then refuse valid frames.
        """
        min_area, seen, H = _visibility(descriptions, min_area_fraction, min_points)
        n_seg = H.shape[1]
        scale = np.sqrt(min_area / max(min_area_fraction, 1e-3))  # a segment's size [px]: ~45 at 640 x 480
        base_point, base_tol, problems = _base_end(descriptions, seen, image_size, scale)
        adjacent, joint_problems = _adjacency(descriptions, seen)
        problems += joint_problems
        if problems:
            problems.append("are the marker colours (segment_colors) in proximal-to-distal "
                            "order, and the images BGR?")
        problems += _identical_problems(descriptions)
        both = seen.all(axis=1)
        visible = np.all(np.isfinite(H), axis=-1)
        repeated = _repeated_frames(H)
        if repeated:
            warnings.warn(f"{repeated} training frame(s) repeat an earlier one exactly (the same "
                          "descriptors): each counts once in the novelty reference; are rows of the "
                          "labels repeated?", UserWarning, stacklevel=3)
        references = tuple(_distinct_rows(H[visible[:, k], k]) for k in range(n_seg))
        gap_tol = np.maximum(scale[:, :-1], scale[:, 1:]) if n_seg > 1 else np.zeros((2, 0))
        model = cls(min_area, base_point, base_tol, adjacent, np.where(adjacent, gap_tol, np.inf),
                    _disparity_signs(descriptions, both), references, len(descriptions),
                    _order_test_works(H, visible),
                    () if max_novelty is None else tuple(_spread(r) for r in references),
                    None if max_novelty is None else float(max_novelty),
                    _row_tolerances(descriptions, both) if stereo_rows else np.full((n_seg, 2), np.inf),
                    BaseAnchor.learn(descriptions))
        return model, H, problems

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
        """
        n = len(descriptions)
        total, used = np.zeros(n), np.zeros(n, bool)
        if n == 0:
            return total
        if not self.order_test:
            return np.full(n, np.nan)
        H = np.stack([d.descriptors for d in descriptions])
        for k, ref in enumerate(self.references):
            rows = np.flatnonzero(np.all(np.isfinite(H[:, k]), axis=1))
            if len(ref) == 0 or len(rows) == 0:
                continue
            q = np.concatenate([H[rows, k], _swap_halves(H[rows, k])])  # given, then swapped
            d = np.sqrt(np.maximum(_squared_distances(q, ref).min(axis=1), 0.0))
            given, swapped = d[:len(rows)], d[len(rows):]
            total[rows] += np.log(np.maximum(swapped, 1e-12) / np.maximum(given, 1e-12))
            used[rows] = True
        return np.where(used, total, np.nan)

    def novel(self, H) -> np.ndarray:
        """Which descriptors are too far from every training descriptor to be trusted.

        Parameters
        ----------
        H : numpy.ndarray, shape (n, n_seg, d)
            Stereo descriptors (NaN rows: not visible).

        Returns
        -------
        numpy.ndarray, shape (n, n_seg), bool
            True where a finite descriptor's mean distance to its ``NOVELTY_NEIGHBORS``
            nearest training descriptors exceeds ``max_novelty`` times their mean
            ``reference_spread`` (all False when the check is off).
        """
        H = np.asarray(H, dtype=float)
        out = np.zeros(H.shape[:2], bool)
        if self.max_novelty is None:
            return out
        for k, (ref, spread) in enumerate(zip(self.references, self.reference_spread, strict=True)):
            rows = np.flatnonzero(np.all(np.isfinite(H[:, k]), axis=1))
            if len(ref) <= NOVELTY_NEIGHBORS or len(rows) == 0:
                continue
            d2 = _squared_distances(H[rows, k], ref)
            idx = np.argpartition(d2, NOVELTY_NEIGHBORS - 1, axis=1)[:, :NOVELTY_NEIGHBORS]
            dist = np.sqrt(np.maximum(np.take_along_axis(d2, idx, axis=1), 0.0)).mean(axis=1)
            out[rows, k] = dist > self.max_novelty * np.maximum(spread[idx].mean(axis=1), 1e-12)
        return out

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
        """
        tol = np.asarray(self.row_tolerance, float)
        out = np.zeros((len(descriptions), len(tol)), bool)
        if not np.isfinite(tol).any():
            return out
        for i, d in enumerate(descriptions):
            for k in np.flatnonzero(d.visible & np.isfinite(tol).any(axis=1)):
                dy = np.abs(_row_extent(d.left.points[k]) - _row_extent(d.right.points[k]))
                out[i, k] = bool(np.any(dy > tol[k]))
        return out

    def base_shifts(self, descriptions) -> np.ndarray | None:
        """Segment 1's base registered in each frame (``rig_drift.BaseAnchor.shifts``), or None without an anchor.

        A batch's shifts, found once, serve both ``check`` (the rig drift sentence) and
        ``place_base`` (the base in each frame): give them to both as ``base_shifts``.

        Parameters
        ----------
        descriptions : sequence of snakelab.descriptors.StereoDescription
            The frames.

        Returns
        -------
        numpy.ndarray, shape (n, 2, 2), or None
            Per frame and camera ``(dx, dy)`` [px] (NaN where the base is not found or the
            anchor is not active); None when the model has no anchor.
        """
        return None if self.base_anchor is None else self.base_anchor.shifts(descriptions)

    def check(self, descriptions, box=None, first_frame: int = 0, base_shifts=None) -> list[str]:
        """What in these frames contradicts the training frames, or cannot be a whole stereo view.

        Parameters
        ----------
        descriptions : sequence of snakelab.descriptors.StereoDescription
            Frames described with ``min_area=self.min_area``.
        box : sequence of 4 int or None
            ``(x0, y0, x1, y1)``: the window the frames were labelled in, for the sentence
            on segments cut off by its border (``at_border``); None: not checked.
        first_frame : int
            Index of ``descriptions[0]`` in the whole sequence (a batch that is one chunk
            of a longer one), added to every frame index named.
        base_shifts : numpy.ndarray, shape (n, 2, 2), or None
            ``base_shifts(descriptions)`` if already found (None: found here).

        Returns
        -------
        list of str
            One sentence per kind of contradiction, naming the frames (0-based indices
            into ``descriptions``, plus ``first_frame``); identical left and right views
            and cut-off segments included; empty if none.
        """
        first = int(first_frame)
        structure = _structure_problems(self, descriptions, first)
        if base_shifts is None:
            base_shifts = self.base_shifts(descriptions)
        drift = None if self.base_anchor is None else self.base_anchor.drift_problem(
            base_shifts, np.where(np.isfinite(self.base_tolerance), self.base_tolerance,
                                                            np.inf))
        if drift is not None:  # the base is elsewhere because the rig moved, not the colours
            structure = [drift] + [p for p in structure if "from its base end" not in p]
        return (_identical_problems(descriptions, first) + structure
                + _order_problems(self.order_evidence(descriptions), first)
                + ([] if box is None or not descriptions else _border_problems(at_border(descriptions, box), first)))

    def place_base(self, geometry, descriptions, base_shifts=None) -> np.ndarray:
        """``geometry`` with segment 1's far end replaced by its base registered in each frame.

        Parameters
        ----------
        geometry : numpy.ndarray, shape (n, n_seg, 2, 7)
            ``geometry.stereo_geometry`` of the described frames.
        descriptions : sequence of snakelab.descriptors.StereoDescription
            The same frames.
        base_shifts : numpy.ndarray, shape (n, 2, 2), or None
            ``base_shifts(descriptions)`` if already found (None: found here).

        Returns
        -------
        numpy.ndarray
            ``geometry`` itself (changed in place): ``far_x``, ``far_y`` of segment 1 are
            ``base_anchor.base_positions`` (NaN where the base is not found), unchanged
            when the anchor is off.
        """
        if self.base_anchor is not None and self.base_anchor.active and len(geometry):
            shifts = self.base_shifts(descriptions) if base_shifts is None else base_shifts
            geometry[:, 0, :, 5:7] = self.base_anchor.base_positions(shifts)
        return geometry

    def moved(self, descriptions) -> tuple[InputModel, np.ndarray]:
        """The model re-anchored on frames of a moved rig: the base where these frames show it.

        Parameters
        ----------
        descriptions : sequence of snakelab.descriptors.StereoDescription
            Unlabelled frames of the moved rig.

        Returns
        -------
        model : InputModel
            ``base_point`` and ``base_anchor`` moved by the frames' median base shift.
        shift : numpy.ndarray, shape (2, 2)
            That shift per camera [px].

        Raises
        ------
        ValueError
            No anchor, or the base found in none of the frames.
        """
        if self.base_anchor is None or not self.base_anchor.active:
            raise ValueError("this model has no base anchor (segment 1's base did not stay put in the "
                             "training frames): fit again on frames of the moved rig")
        s = self.base_anchor.shifts(descriptions)
        found = np.all(np.isfinite(s), axis=(1, 2))
        if not found.any():
            raise ValueError(f"segment 1's base was found in none of the {len(s)} frames given: give frames "
                             "of the moved rig that show the robot's base")
        shift = np.median(s[found], axis=0)
        return replace(self, base_point=self.base_point + shift,
                       base_anchor=self.base_anchor.moved(shift)), shift

    def trusted(self, descriptions, box=None) -> np.ndarray:
        """The descriptors of a batch, NaN where a segment cannot be trusted.

        Not trusted: a segment not visible, novel, failing the row check or (with ``box``) cut
        off by the window's border.

        Parameters
        ----------
        descriptions : sequence of snakelab.descriptors.StereoDescription
            Frames described with ``min_area=self.min_area`` (at least one).
        box : sequence of 4 int or None
            As for ``check``; None: the border is not checked.

        Returns
        -------
        numpy.ndarray, shape (n, n_seg, d)
            A copy where a check refused a segment.
        """
        H = np.stack([d.descriptors for d in descriptions])
        refused = self.novel(H) | self.row_mismatch(descriptions)
        if box is not None:
            refused |= at_border(descriptions, box)
        if refused.any():
            H = H.copy()
            H[refused] = np.nan
        return H
