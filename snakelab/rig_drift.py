"""Where the robot's base is in each frame, and whether the cameras moved since fit.

One job: the base of a continuum robot does not move, so in the training frames of a fixed
rig the proximal end of segment 1's outline is the same set of pixels. ``BaseAnchor.learn``
keeps those pixels (the ones on segment 1's edge in at least ``TEMPLATE_SHARE`` of the
training frames) as a template per camera; ``BaseAnchor.shifts`` registers the template
onto each new frame's segment-1 edge points (a translation, by trimmed nearest-point
iterations) and returns how far the base moved in the image [px]. Two uses:

* **the base in the frame** (``BaseAnchor.base_positions``): the template's training
  position plus the frame's shift, a sub-pixel base that moves with a moved rig, so that
  the cascade's context (``geometry.junction_features``) is a difference of positions in
  one image and keeps the accuracy of a base learned at fit;
* **rig drift** (``BaseAnchor.drift_problem``): a batch whose base sits consistently
  away from where the training frames had it gets the sentence "the cameras seem to
  have moved since fit", with the shift and the remedy; ``BaseAnchor.moved`` is the
  anchor of the moved rig (re-anchoring from a few unlabelled frames).

Everything is per camera (axis 0: left, right); pixel coordinates ``(x, y)``.

Examples
--------
>>> from snakelab.segmentation import SegmentEdges
>>> from snakelab.descriptors import StereoDescription
>>> u = np.linspace(0, np.pi, 40)
>>> cap = np.stack([100 + 10 * np.cos(u), 200 + 5 * np.sin(u)], axis=1)   # the base's outline
>>> def pair(shift):
...     e = SegmentEdges((cap + shift, cap + shift + [0.0, -40.0]), np.array([40, 40]))
...     return StereoDescription(np.zeros((2, 4)), e, e)
>>> anchor = BaseAnchor.learn([pair(0.0)] * 12)
>>> anchor.shifts([pair(np.array([3.0, -2.0]))]).round(2).tolist()
[[[3.0, -2.0], [3.0, -2.0]]]
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["DRIFT_PX", "MIN_TEMPLATE_POINTS", "TEMPLATE_SHARE", "BaseAnchor", "moved_box"]

TEMPLATE_SHARE = 0.9
"""A pixel belongs to the base's template when it is on segment 1's edge in this share of
the training frames."""

MIN_TEMPLATE_POINTS = 12
"""Fewest template pixels for the anchor to be learned (else off: no base per frame)."""

DRIFT_PX = 2.0
"""A batch's median base shift beyond this [px] (and beyond four times the training frames'
own spread) in both cameras reads as a moved rig."""

_MAX_RESIDUAL_PX = 2.5  # median distance of the registered template from the frame's edge: found
_ITERATIONS = 12
_SEARCH_PX = 12.0  # edge points this far around the template's first placement are searched


def _median(values: np.ndarray) -> float:
    """``np.median`` of a non-empty 1-D float array without NaN (the same value, less overhead)."""
    n = len(values)
    if n % 2:
        return float(np.partition(values, n // 2)[n // 2])
    part = np.partition(values, (n // 2 - 1, n // 2))
    return float((part[n // 2 - 1] + part[n // 2]) / 2)


def _register(points: np.ndarray, template: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Translation taking ``template`` onto ``points`` (trimmed nearest-point iterations), NaN if
    the template does not lie on the frame's edge afterwards. Only the edge points near the
    template's first placement take part (a small tree)."""
    t = start.astype(float).copy()
    x, y = template[:, 0], template[:, 1]  # per column: a reduction over axis 0 of (n, 2) is slow
    lo = np.array([x.min(), y.min()]) + t - _SEARCH_PX
    hi = np.array([x.max(), y.max()]) + t + _SEARCH_PX
    px, py = points[:, 0], points[:, 1]
    near = points[(px >= lo[0]) & (px <= hi[0]) & (py >= lo[1]) & (py <= hi[1])]
    if len(near) < MIN_TEMPLATE_POINTS:
        return np.full(2, np.nan)
    tree = cKDTree(near)
    for _ in range(_ITERATIONS):
        d, j = tree.query(template + t)
        keep = d <= max(2.0, 2.0 * _median(d))
        step = np.mean(near[j[keep]] - template[keep] - t, axis=0)
        t += step
        if float(np.hypot(*step)) < 0.01:
            break
    d, _ = tree.query(template + t)
    return t if _median(d) <= _MAX_RESIDUAL_PX else np.full(2, np.nan)


def _coarse_start(points: np.ndarray, next_points: np.ndarray, far_reference: np.ndarray) -> np.ndarray:
    """A first guess of the shift: segment 1's edge pixels farthest from segment 2, against training."""
    if len(next_points) == 0 or not np.all(np.isfinite(far_reference)):
        return np.zeros(2)
    mx, my = np.median(next_points, axis=0)
    d = (points[:, 0] - mx) ** 2 + (points[:, 1] - my) ** 2
    n_far = max(1, len(points) // 10)
    return points[np.argpartition(d, len(points) - n_far)[len(points) - n_far:]].mean(axis=0) - far_reference


@dataclass(frozen=True, eq=False)
class BaseAnchor:
    """The base's outline in the training frames, registered onto new frames.

    Parameters
    ----------
    templates : tuple of numpy.ndarray
        Per camera, the template pixels ``(m, 2)`` (empty: that camera is off).
    reference : numpy.ndarray, shape (2, 2)
        Per camera, the base's position in the training frames [px]: the template's mean.
    far_reference : numpy.ndarray, shape (2, 2)
        Per camera, the mean far end of segment 1 (its 10 % of edge pixels farthest from
        segment 2) in the training frames: the registration's first guess.
    spread : numpy.ndarray, shape (2,)
        Per camera, the RMS length of the training frames' own shifts [px] (how well the
        base is found where it did not move).

    Examples
    --------
    >>> BaseAnchor.off().shifts([]).shape
    (0, 2, 2)
    """

    templates: tuple
    reference: np.ndarray
    far_reference: np.ndarray
    spread: np.ndarray

    @classmethod
    def off(cls) -> BaseAnchor:
        """An anchor that finds no base (every shift NaN).

        Returns
        -------
        BaseAnchor
            No templates.
        """
        return cls((np.empty((0, 2)), np.empty((0, 2))), np.full((2, 2), np.nan), np.full((2, 2), np.nan),
                   np.full(2, np.nan))

    @property
    def active(self) -> bool:
        """Whether a template was learned in both cameras."""
        return all(len(t) >= MIN_TEMPLATE_POINTS for t in self.templates)

    @classmethod
    def learn(cls, descriptions) -> BaseAnchor:
        """The template of segment 1's base from described training frames of one rig.

        Parameters
        ----------
        descriptions : sequence of snakelab.descriptors.StereoDescription
            Training frames (their ``left`` and ``right`` edge points per segment).

        Returns
        -------
        BaseAnchor
            Off (``active`` False) with fewer than ``MIN_TEMPLATE_POINTS`` template pixels
            in a camera (e.g. a base that moves, or too few frames).
        """
        descriptions = list(descriptions)
        if len(descriptions) < 10:
            return cls.off()
        templates, far = [], np.full((2, 2), np.nan)
        for c in range(2):
            edges = [(d.left, d.right)[c] for d in descriptions]
            pts = [np.unique(np.round(e.points[0]).astype(np.int64), axis=0) for e in edges if len(e.points[0])]
            if not pts:
                templates.append(np.empty((0, 2)))
                continue
            allp = np.concatenate(pts)
            keys, counts = np.unique(allp, axis=0, return_counts=True)
            tpl = keys[counts >= TEMPLATE_SHARE * len(descriptions)].astype(float)
            templates.append(tpl if len(tpl) >= MIN_TEMPLATE_POINTS else np.empty((0, 2)))
            starts = [_coarse_start(e.points[0], e.points[1], np.zeros(2)) for e in edges
                      if len(e.points[0]) and len(e.points) > 1 and len(e.points[1])]
            if starts:
                far[c] = np.mean(starts, axis=0)
        reference = np.array([t.mean(axis=0) if len(t) else np.full(2, np.nan) for t in templates])
        anchor = cls(tuple(templates), reference, far, np.full(2, np.nan))
        if not anchor.active:
            return cls.off()
        s = anchor.shifts(descriptions)
        spread = np.sqrt(np.nanmean(np.sum(s ** 2, axis=-1), axis=0))
        return replace(anchor, spread=spread)

    def shifts(self, descriptions) -> np.ndarray:
        """How far the base moved in each frame since the training frames [px].

        Parameters
        ----------
        descriptions : sequence of snakelab.descriptors.StereoDescription
            The frames.

        Returns
        -------
        numpy.ndarray, shape (n, 2, 2)
            Per frame and camera, the template's translation ``(dx, dy)``; NaN where
            segment 1 is not seen, the template does not lie on its edge (occluded base,
            colours in another order) or the anchor is off.
        """
        descriptions = list(descriptions)
        out = np.full((len(descriptions), 2, 2), np.nan)
        if not self.active:
            return out
        for i, d in enumerate(descriptions):
            for c, e in enumerate((d.left, d.right)):
                p = e.points[0]
                if len(p) < MIN_TEMPLATE_POINTS:
                    continue
                nxt = e.points[1] if len(e.points) > 1 else np.empty((0, 2))
                start = _coarse_start(p, nxt, self.far_reference[c])
                out[i, c] = _register(p, self.templates[c], start)
        return out

    def base_positions(self, shifts) -> np.ndarray:
        """The base's image position in each frame: the training position plus the frame's shift.

        Parameters
        ----------
        shifts : numpy.ndarray, shape (n, 2, 2)
            From ``shifts``.

        Returns
        -------
        numpy.ndarray, shape (n, 2, 2)
            ``(x, y)`` per frame and camera [px]; NaN where the shift is.
        """
        return self.reference + np.asarray(shifts, float)

    def drift(self, shifts, max_px=np.inf) -> np.ndarray | None:
        """The batch's consistent base shift per camera, if it reads as a moved rig.

        Parameters
        ----------
        shifts : numpy.ndarray, shape (n, 2, 2)
            From ``shifts``.
        max_px : float or array_like of shape (2,), default inf
            Per camera, the largest shift read as a moved rig (a base much farther away is
            another segment's end: marker colours in another order).

        Returns
        -------
        numpy.ndarray, shape (2, 2), or None
            The median shift per camera when it exceeds ``DRIFT_PX`` and four times
            ``spread`` and stays within ``max_px`` in both cameras, over at least one frame
            with the base found; else None.
        """
        s = np.asarray(shifts, float)
        found = np.all(np.isfinite(s), axis=(1, 2))
        if not self.active or not found.any():
            return None
        med = np.median(s[found], axis=0)
        size = np.hypot(med[:, 0], med[:, 1])
        limit = np.maximum(DRIFT_PX, 4 * np.nan_to_num(self.spread))
        return med if bool(np.all((size > limit) & (size <= np.asarray(max_px, float)))) else None

    def drift_problem(self, shifts, max_px=np.inf) -> str | None:
        """The sentence for a batch whose base moved since fit (None: it did not).

        Parameters
        ----------
        shifts : numpy.ndarray, shape (n, 2, 2)
            From ``shifts``.
        max_px : float or array_like of shape (2,), default inf
            As for ``drift``.

        Returns
        -------
        str or None
            Names the shift in each camera, how many frames show it, and the remedy.
        """
        med = self.drift(shifts, max_px)
        if med is None:
            return None
        n = int(np.sum(np.all(np.isfinite(shifts), axis=(1, 2))))
        return (f"the cameras seem to have moved since fit: segment 1's base, which does not move, sits "
                f"({med[0, 0]:+.1f}, {med[0, 1]:+.1f}) px in the left and ({med[1, 0]:+.1f}, {med[1, 1]:+.1f}) px "
                f"in the right image from where the training frames showed it (median of {n} frame(s)). The "
                "estimates follow the base, which absorbs a small move, but a larger turn or another focus "
                "changes the views themselves: check a few frames against known angles and fit again on "
                "frames of the moved rig if they are off; reanchor(lefts, rights) with a few frames of the "
                "moved rig makes it the reference of these checks")

    def moved(self, shift) -> BaseAnchor:
        """The anchor of the rig after its base moved by ``shift`` in the images.

        Parameters
        ----------
        shift : array_like, shape (2, 2)
            Per camera ``(dx, dy)`` [px] (e.g. ``drift`` of frames of the moved rig).

        Returns
        -------
        BaseAnchor
            Templates and reference positions moved; the spread kept.

        Raises
        ------
        ValueError
            ``shift`` not a finite (2, 2) array.
        """
        s = np.asarray(shift, float)
        if s.shape != (2, 2) or not np.all(np.isfinite(s)):
            raise ValueError(f"shift must be a finite (2, 2) array (dx, dy per camera), got {s.tolist()}")
        return replace(self, templates=tuple(t + s[c] for c, t in enumerate(self.templates)),
                       reference=self.reference + s, far_reference=self.far_reference + s)


def moved_box(box, shift, image_size) -> tuple:
    """A pixel box ``(x0, y0, x1, y1)`` moved by the mean of a per-camera shift, kept in the image.

    Parameters
    ----------
    box : sequence of 4 int
        Half-open pixel box.
    shift : array_like, shape (2, 2)
        Per camera ``(dx, dy)`` [px]; the box moves by their mean, rounded.
    image_size : tuple of int
        ``(width, height)``.

    Returns
    -------
    tuple of int
        The moved box, clipped to the image (its size kept where it fits).

    Examples
    --------
    >>> moved_box((10, 10, 50, 40), [[5.2, -3.0], [4.8, -3.0]], (640, 480))
    (15, 7, 55, 37)
    >>> moved_box((600, 0, 640, 20), [[9.0, 0.0], [9.0, 0.0]], (640, 480))
    (600, 0, 640, 20)
    """
    x0, y0, x1, y1 = (int(v) for v in box)
    W, H = (int(v) for v in image_size)
    dx, dy = (int(round(float(v))) for v in np.mean(np.asarray(shift, float), axis=0))
    dx = min(max(dx, -x0), W - x1)
    dy = min(max(dy, -y0), H - y1)
    return x0 + dx, y0 + dy, x1 + dx, y1 + dy
