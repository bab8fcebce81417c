"""Colour segmentation of the robot's segments: K-means in CIELAB (a, b), masks, Sobel edges.

The paper's Sec. IV-A: one frame's pixels are clustered by scikit-learn K-means on their
CIELAB chromaticity (the a and b channels; lightness is left out so that shading matters
less), each cluster is then either assigned to a segment by hand (``segment_clusters``,
the paper's manual choice) or matched automatically to the robot's marker colours
(``segment_colors``, BGR), and every later frame is labelled independently. The binary
mask of each segment gives its edge pixels through the Sobel operator; those points feed
the radial descriptor (``snakelab.descriptors``).

Colour conventions are OpenCV's 8-bit ones: ``cv2.cvtColor(image, cv2.COLOR_BGR2LAB)`` on
a uint8 BGR image gives a and b in 0..255 with 128 neutral (grey); one unit is one CIELAB
unit, so distances in (a, b) are CIELAB chroma differences (Delta E_ab without lightness).

Speed: ``fit`` turns the clustering into a 256 x 256 look-up table from (a, b) to label.
Composed with OpenCV's own BGR -> Lab conversion of every 24-bit colour (computed once
per process, ``bgr_ab_index``), it becomes a 16 MB table from the BGR colour to the label,
so labelling a frame is one ``cvtColor(BGR2BGRA)`` (to read a pixel as one 32-bit word)
and one table gather, giving exactly the labels of ``cvtColor(BGR2LAB)`` plus the (a, b)
table at less than half the cost; masks, optional morphology and the Sobel edges work
inside each segment's bounding box.
"""

from __future__ import annotations

import sys
import warnings
from functools import lru_cache

import cv2
import numpy as np
from sklearn.base import BaseEstimator
from sklearn.cluster import KMeans
from sklearn.exceptions import NotFittedError

from ._checks import check_pixel_box, check_positive_int

NEUTRAL_AB = 128
"""The 8-bit value of a and b for a colourless (grey) pixel."""

MORPHOLOGY_MODES = (None, "open", "close", "open-close")
"""Accepted ``morphology`` settings of :class:`ColorSegmenter` (``None`` = no clean-up)."""


def check_image(image, name: str = "image") -> np.ndarray:
    """Require an ``(H, W, 3)`` uint8 BGR image; return it C-contiguous."""
    if not isinstance(image, np.ndarray):
        raise TypeError(f"{name} must be a numpy array (H, W, 3) of dtype uint8 (BGR), "
                        f"got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise TypeError(f"{name} must have dtype uint8 (8-bit BGR, values 0..255), got {image.dtype}")
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"{name} must have shape (H, W, 3) (3-channel BGR), got {image.shape}")
    if image.shape[0] < 1 or image.shape[1] < 1:
        raise ValueError(f"{name} must have at least one pixel, got shape {image.shape}")
    return np.ascontiguousarray(image)


def bgr_to_ab(colors) -> np.ndarray:
    """8-bit CIELAB chromaticity ``(..., 2)`` (a, b; 128 neutral) of BGR colours ``(..., 3)``.

    Uses ``cv2.cvtColor(BGR2LAB)`` on uint8, exactly the conversion applied to images.
    """
    arr = np.asarray(colors)
    if arr.ndim < 1 or arr.shape[-1] != 3:
        raise ValueError(f"colors must have shape (..., 3) (BGR triples), got {arr.shape}")
    if not np.issubdtype(arr.dtype, np.number) or np.any(~np.isfinite(arr)) \
            or np.any(arr < 0) or np.any(arr > 255):
        raise ValueError("colors must be BGR values in 0..255")
    px = np.ascontiguousarray(np.rint(arr).astype(np.uint8).reshape(1, -1, 3))
    lab = cv2.cvtColor(px, cv2.COLOR_BGR2LAB)
    return lab[0, :, 1:].astype(np.float64).reshape(arr.shape[:-1] + (2,))


def image_ab(image) -> np.ndarray:
    """CIELAB (a, b) of every pixel of a BGR uint8 image, ``(H, W, 2)`` uint8 (128 neutral)."""
    image = check_image(image)
    return cv2.cvtColor(image, cv2.COLOR_BGR2LAB)[..., 1:]


def shading_distance(ab, marker_ab, min_chroma_fraction=0.3) -> np.ndarray:
    """Distance ``(n, n_markers)`` from (a, b) points to each marker's shading segment.

    The shading segment of a marker ``m`` is ``g + t (m - g)`` for ``t`` in
    ``[min_chroma_fraction, 1]``, ``g = (128, 128)`` neutral grey: the colours of the
    marker in shadow (same hue, less chroma). A point whose projection ``t`` falls below
    ``min_chroma_fraction`` (too grey, or the opposite hue) gets ``inf``.
    """
    ab = np.asarray(ab, dtype=np.float64)
    m = np.asarray(marker_ab, dtype=np.float64)
    v = m - NEUTRAL_AB                                    # (k, 2)
    w = ab[:, None, :] - NEUTRAL_AB                       # (n, 1, 2)
    vv = np.maximum(np.sum(v * v, axis=-1), 1e-12)        # (k,)
    t = np.sum(w * v, axis=-1) / vv                       # (n, k)
    closest = np.clip(t, min_chroma_fraction, 1.0)[..., None] * v
    d = np.linalg.norm(w - closest, axis=-1)
    return np.where(t >= min_chroma_fraction, d, np.inf)


def _ab_index(lab: np.ndarray) -> np.ndarray:
    """``a + 256 * b`` of every pixel of a contiguous (H, W, 3) uint8 Lab image, no copy.

    The bytes (a, b) of a pixel read as one little-endian uint16 are ``a + 256 b``: a strided
    uint16 view starting at byte 1 with a stride of 3 bytes gives the table index directly.
    """
    n = lab.shape[0] * lab.shape[1]
    return np.ndarray((n,), dtype="<u2", buffer=lab, offset=1, strides=(3,))


@lru_cache(maxsize=1)
def bgr_ab_index() -> np.ndarray:
    """For every 24-bit colour ``b + 256 g + 65536 r``, the ``a + 256 b`` index of its 8-bit
    CIELAB chromaticity, as ``cv2.cvtColor(BGR2LAB)`` computes it (``(2**24,)`` uint16,
    32 MB; built once per process in about a second, read-only)."""
    codes = np.arange(1 << 24, dtype=np.uint32).view(np.uint8).reshape(4096, 4096, 4)
    lab = cv2.cvtColor(np.ascontiguousarray(codes[..., :3]), cv2.COLOR_BGR2LAB)
    index = _ab_index(lab).reshape(-1).astype(np.uint16)
    index.setflags(write=False)
    return index


_LITTLE_ENDIAN = sys.byteorder == "little"


def _bbox(mask_u8: np.ndarray, pad: int):
    """Bounding box ``(y0, y1, x0, x1)`` of the nonzero pixels grown by ``pad``, or None."""
    x, y, w, h = cv2.boundingRect(mask_u8)
    if w == 0 or h == 0:
        return None
    H, W = mask_u8.shape
    return max(y - pad, 0), min(y + h + pad, H), max(x - pad, 0), min(x + w + pad, W)


def sobel_edge_points(mask) -> np.ndarray:
    """Edge pixels of a binary mask by the Sobel operator: ``(n, 2)`` float (x, y) pixels.

    ``cv2.Sobel`` (3 x 3, x and y derivatives) is applied to the 0/1 mask; every pixel with
    a nonzero gradient is an edge pixel, so the edge is the two-pixel band straddling the
    mask's outline (one pixel inside, one outside), in raster order (y, then x). The image
    border itself is not an edge (OpenCV's default reflected border). The work is done on
    the mask's bounding box grown by 2 pixels, which gives exactly the result of the
    whole-image Sobel. An empty mask gives a ``(0, 2)`` array.
    """
    mask = np.asarray(mask)
    if mask.ndim != 2:
        raise ValueError(f"mask must be a 2-D (H, W) binary image, got shape {mask.shape}")
    if mask.dtype == np.bool_:
        m = np.ascontiguousarray(mask).view(np.uint8)
    elif mask.dtype == np.uint8:
        m = np.ascontiguousarray(mask)
    else:
        raise TypeError(f"mask must have dtype bool or uint8 (nonzero = inside), got {mask.dtype}")
    box = _bbox(m, 2)
    if box is None:
        return np.empty((0, 2), dtype=np.float64)
    y0, y1, x0, x1 = box
    roi = m[y0:y1, x0:x1]
    if m.dtype == np.uint8 and roi.max() > 1:  # any nonzero value counts as inside
        roi = (roi != 0).view(np.uint8)
    gx = cv2.Sobel(roi, cv2.CV_16S, 1, 0, ksize=3)
    gy = cv2.Sobel(roi, cv2.CV_16S, 0, 1, ksize=3)
    edge = cv2.bitwise_or(gx, gy)  # nonzero iff some gradient component is nonzero
    pts = cv2.findNonZero((edge != 0).view(np.uint8))
    if pts is None:
        return np.empty((0, 2), dtype=np.float64)
    out = pts.reshape(-1, 2).astype(np.float64)
    out[:, 0] += x0
    out[:, 1] += y0
    return out


class ColorSegmenter(BaseEstimator):
    """K-means colour segmentation of the robot's segments (paper Sec. IV-A).

    A scikit-learn estimator: the constructor stores its arguments untouched
    (``get_params`` / ``set_params`` / ``sklearn.base.clone`` work), ``fit`` learns and
    returns ``self``, learned state ends in ``_``.

    Parameters
    ----------
    segment_colors:
        One BGR marker colour (0..255) per segment, ``(n_seg, 3)``. Each K-means cluster is
        matched to the marker colour it is nearest to in (a, b), measured to the marker's
        *shading segment* (see Notes); a cluster farther than ``max_color_distance`` from
        every marker, or less saturated than ``min_chroma_fraction`` of it, is background.
        A segment that gets no cluster (not visible in the fit frame) triggers a warning
        and always yields an empty mask.
    n_clusters:
        Number of K-means clusters. Default ``n_seg + 2`` (one per segment, the neutral
        background and one spare for background colour or anti-aliased blends).
    segment_clusters:
        The paper's manual choice: for each segment a cluster index or a list of them
        (indices into ``cluster_centers_``, which ``fit`` orders by chroma: cluster 0 is
        the most neutral). Give either this or ``segment_colors`` (both: the manual
        choice wins and the colours are only used for plotting).
    morphology:
        ``None`` (default, no clean-up), ``"open"`` (removes specks smaller than the
        kernel), ``"close"`` (fills small holes and gaps) or ``"open-close"`` (both, in this
        order), applied to each segment's binary mask with ``cv2.morphologyEx`` and an
        elliptical ``kernel_size`` kernel. When closing makes two segments' masks overlap,
        ``predict`` gives the overlap to the lower segment index; ``masks`` keeps both.
    kernel_size:
        Odd size in pixels of the morphology kernel.
    max_color_distance:
        Largest (a, b) distance (CIELAB units) between a cluster centre and a marker's
        shading segment for the cluster to count as that segment: a cluster far from every
        marker colour is never a segment, however few clusters there are.
    min_chroma_fraction:
        Darkest shading accepted, as the fraction ``t`` of the marker's chroma (see Notes);
        it also keeps the near-neutral background clusters from matching any marker.
    n_init, random_state:
        K-means restarts and seed (``sklearn.cluster.KMeans``, k-means++ initialisation):
        the same image and settings give the same clusters.

    Fitted attributes
    -----------------
    kmeans_: the fitted ``KMeans`` (its own cluster order).
    cluster_centers_: ``(n_clusters, 2)`` (a, b) centres, ordered by chroma (distance to
        neutral grey), most neutral first.
    cluster_segment_: ``(n_clusters,)`` int, the segment of each cluster, -1 = background.
    segment_ab_: ``(n_seg, 2)`` the marker colours in (a, b) (NaN if not given).
    cluster_lut_: ``(256, 256)`` uint8, cluster index of every (a, b) (``[a, b]``).
    label_lut_: ``(256, 256)`` uint8, label of every (a, b): 0 background, ``k + 1`` segment k.
    image_size_: ``(width, height)`` of the fit frame; later frames must have this size.
    n_segments_: number of segments.

    Notes
    -----
    Shading: a surface in shadow has the marker's hue but less chroma, because CIELAB a
    and b shrink with lightness (an 8-bit BGR colour scaled by 0.5 keeps ~0.58 of its
    (a, b) distance to neutral grey, scaled by 0.38 about 0.47). So a segment's pixels lie
    on the line from neutral grey ``g = (128, 128)`` to its marker ``m`` and a dark
    cluster centre can be 40 units from ``m``. A cluster centre ``c`` is therefore
    compared with the shading segment ``g + t (m - g)``, ``t`` in
    ``[min_chroma_fraction, 1]``: its projection ``t(c) = (c - g).(m - g) / |m - g|^2``
    must be at least ``min_chroma_fraction`` and its distance to the segment at most
    ``max_color_distance``; for a cluster at the marker colour this is the plain
    (a, b) distance.

    K-means runs on the histogram of the fit frame's (a, b) values (each distinct pair once,
    weighted by its pixel count), which is the same objective as clustering every pixel but
    costs a few thousand points instead of ``H * W``: no subsampling is needed.
    """

    def __init__(self, segment_colors=None, n_clusters=None, segment_clusters=None, *,
                 morphology=None, kernel_size=3, max_color_distance=15.0,
                 min_chroma_fraction=0.3, n_init=4, random_state=0):
        self.segment_colors = segment_colors
        self.n_clusters = n_clusters
        self.segment_clusters = segment_clusters
        self.morphology = morphology
        self.kernel_size = kernel_size
        self.max_color_distance = max_color_distance
        self.min_chroma_fraction = min_chroma_fraction
        self.n_init = n_init
        self.random_state = random_state

    # ------------------------------------------------------------------ parameters
    def _segment_spec(self):
        """Validated (segment_ab or None, segment_clusters list or None, n_seg)."""
        colors = clusters = None
        if self.segment_colors is not None:
            arr = np.asarray(self.segment_colors)
            if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
                raise ValueError("segment_colors must have shape (n_seg, 3) (one BGR colour "
                                 f"per segment), got {arr.shape}")
            try:
                colors = bgr_to_ab(arr)
            except ValueError as exc:
                raise ValueError("segment_colors must be BGR values in 0..255") from exc
        if self.segment_clusters is not None:
            if isinstance(self.segment_clusters, (int, np.integer)) or len(self.segment_clusters) < 1:
                raise TypeError("segment_clusters must be a sequence with one cluster index "
                                "(or list of indices) per segment")
            clusters = []
            for k, c in enumerate(self.segment_clusters):
                idx = [c] if isinstance(c, (int, np.integer)) else list(c)
                if not idx or any(isinstance(i, bool) or not isinstance(i, (int, np.integer))
                                  for i in idx):
                    raise TypeError(f"segment_clusters[{k}] must be a cluster index or a "
                                    f"non-empty list of them, got {c!r}")
                clusters.append([int(i) for i in idx])
        if colors is None and clusters is None:
            raise ValueError("give segment_colors (BGR marker colour per segment) or "
                             "segment_clusters (cluster indices per segment)")
        n_seg = len(clusters) if clusters is not None else colors.shape[0]
        if colors is not None and clusters is not None and colors.shape[0] != n_seg:
            raise ValueError(f"segment_colors has {colors.shape[0]} colours but "
                             f"segment_clusters has {n_seg} segments")
        return colors, clusters, n_seg

    def _check_params(self):
        colors, clusters, n_seg = self._segment_spec()
        n_clusters = n_seg + 2 if self.n_clusters is None else self.n_clusters
        n_clusters = check_positive_int(n_clusters, "n_clusters", minimum=n_seg + 1)
        if n_clusters > 255:
            raise ValueError(f"n_clusters must be at most 255, got {n_clusters}")
        if clusters is not None:
            used = [i for c in clusters for i in c]
            bad = [i for i in used if not 0 <= i < n_clusters]
            if bad:
                raise ValueError(f"segment_clusters must hold indices in 0..{n_clusters - 1}, "
                                 f"got {bad}")
            if len(set(used)) != len(used):
                raise ValueError("segment_clusters must not give one cluster to two segments")
        if self.morphology not in MORPHOLOGY_MODES:
            raise ValueError(f"morphology must be one of {MORPHOLOGY_MODES}, got {self.morphology!r}")
        ks = check_positive_int(self.kernel_size, "kernel_size")
        if ks % 2 == 0:
            raise ValueError(f"kernel_size must be an odd number of pixels, got {ks}")
        dist = float(self.max_color_distance)
        if not np.isfinite(dist) or dist <= 0:
            raise ValueError(f"max_color_distance must be a positive (a, b) distance, "
                             f"got {self.max_color_distance!r}")
        frac = float(self.min_chroma_fraction)
        if not 0.0 <= frac <= 1.0:
            raise ValueError(f"min_chroma_fraction must lie in [0, 1] (fraction of the marker's "
                             f"chroma), got {self.min_chroma_fraction!r}")
        check_positive_int(self.n_init, "n_init")
        return colors, clusters, n_seg, n_clusters, dist, frac

    # ------------------------------------------------------------------ fitting
    def fit(self, image, y=None):
        """Learn the K-means clusters of one BGR uint8 frame and the (a, b) -> label table."""
        colors, clusters, n_seg, n_clusters, max_dist, min_frac = self._check_params()
        image = check_image(image)
        lab = cv2.cvtColor(image, cv2.COLOR_BGR2LAB)
        counts = np.bincount(_ab_index(lab), minlength=65536)
        present = np.flatnonzero(counts)
        if present.size < n_clusters:
            raise ValueError(f"image has only {present.size} distinct (a, b) colours, fewer "
                             f"than n_clusters={n_clusters}")
        ab = np.column_stack([present % 256, present // 256]).astype(np.float64)
        km = KMeans(n_clusters=n_clusters, n_init=self.n_init, random_state=self.random_state)
        km.fit(ab, sample_weight=counts[present].astype(np.float64))

        chroma = np.hypot(*(km.cluster_centers_ - NEUTRAL_AB).T)
        order = np.argsort(chroma, kind="stable")  # sorted index -> kmeans index
        rank = np.empty(n_clusters, dtype=np.intp)
        rank[order] = np.arange(n_clusters)  # kmeans index -> sorted index
        centers = km.cluster_centers_[order]

        cluster_segment = np.full(n_clusters, -1, dtype=np.intp)
        if clusters is not None:
            for k, idx in enumerate(clusters):
                cluster_segment[idx] = k
        else:
            d = shading_distance(centers, colors, min_frac)
            nearest = np.argmin(d, axis=1)
            ok = d[np.arange(n_clusters), nearest] <= max_dist
            cluster_segment[ok] = nearest[ok]
            missing = sorted(set(range(n_seg)) - set(cluster_segment[ok].tolist()))
            if missing:
                warnings.warn(f"no K-means cluster within max_color_distance={max_dist:g} of the "
                              f"marker colour of segment(s) {missing}: they get empty masks "
                              "(not visible in the fit frame?)", RuntimeWarning, stacklevel=2)

        grid = np.stack(np.meshgrid(np.arange(256), np.arange(256), indexing="ij"),
                        axis=-1).reshape(-1, 2).astype(np.float64)  # row a*256 + b = (a, b)
        cluster_lut = rank[km.predict(grid)].astype(np.uint8).reshape(256, 256)
        label_lut = (cluster_segment + 1).astype(np.uint8)[cluster_lut]

        self.kmeans_ = km
        self.cluster_centers_ = centers
        self.cluster_segment_ = cluster_segment
        self.segment_ab_ = colors if colors is not None else np.full((n_seg, 2), np.nan)
        self.cluster_lut_ = cluster_lut
        self.label_lut_ = label_lut
        # predict indexes by a + 256 b (the uint16 view of the (a, b) bytes): table [b, a]
        self._lut_ba = np.ascontiguousarray(label_lut.T).reshape(-1)
        self._bgr_label_lut = None  # composed with BGR -> (a, b) on first use
        self.image_size_ = (image.shape[1], image.shape[0])
        self.n_segments_ = n_seg
        self.n_clusters_ = n_clusters
        self._kernel = (None if self.morphology is None else
                        cv2.getStructuringElement(cv2.MORPH_ELLIPSE,
                                                  (self.kernel_size, self.kernel_size)))
        return self

    # ------------------------------------------------------------------ per frame
    def _check_fitted_image(self, image, name="image"):
        if not hasattr(self, "label_lut_"):
            raise NotFittedError("this ColorSegmenter is not fitted yet: call fit(image) on "
                                 "one frame first")
        image = check_image(image, name)
        if (image.shape[1], image.shape[0]) != self.image_size_:
            raise ValueError(f"{name} must have the fitted size (width, height) = "
                             f"{self.image_size_}, got {(image.shape[1], image.shape[0])}")
        return image

    def _bgr_lut(self) -> np.ndarray:
        """The fitted (a, b) -> label table composed with BGR -> (a, b): 2**24 uint8 labels."""
        lut = getattr(self, "_bgr_label_lut", None)
        if lut is None:
            lut = np.take(self._lut_ba, bgr_ab_index())
            self._bgr_label_lut = lut
        return lut

    def _raw_labels(self, image) -> np.ndarray:
        """Per-pixel labels from the look-up table, (H, W) uint8, no morphology."""
        if not _LITTLE_ENDIAN:  # the 32-bit word trick below reads bytes as B, G, R, A
            lab = cv2.cvtColor(image, cv2.COLOR_BGR2LAB)
            return np.take(self._lut_ba, _ab_index(lab)).reshape(image.shape[:2])
        words = cv2.cvtColor(image, cv2.COLOR_BGR2BGRA).view(np.uint32)[..., 0]
        return np.take(self._bgr_lut(), words & np.uint32(0xFFFFFF))

    def _segment_mask_u8(self, labels, k):
        """Segment k's 0/1 uint8 mask (cleaned if morphology is on)."""
        m = (labels == k + 1).view(np.uint8)
        if self._kernel is None:
            return m
        pad = self.kernel_size + 2
        box = _bbox(m, pad)
        if box is None:
            return m
        y0, y1, x0, x1 = box
        roi = m[y0:y1, x0:x1]
        if self.morphology in ("open", "open-close"):
            roi = cv2.morphologyEx(roi, cv2.MORPH_OPEN, self._kernel)
        if self.morphology in ("close", "open-close"):
            roi = cv2.morphologyEx(roi, cv2.MORPH_CLOSE, self._kernel)
        out = np.zeros_like(m)
        out[y0:y1, x0:x1] = roi
        return out

    def predict(self, image) -> np.ndarray:
        """Label image ``(H, W)`` uint8: 0 = background, ``k + 1`` = segment k.

        ``cv2.cvtColor(BGR2LAB)`` and one look-up of the fitted (a, b) -> label table (plus
        the per-mask morphology, if on).
        """
        image = self._check_fitted_image(image)
        labels = self._raw_labels(image)
        if self._kernel is None:
            return labels
        out = np.zeros_like(labels)
        for k in range(self.n_segments_ - 1, -1, -1):  # lower index painted last: wins overlaps
            out[self._segment_mask_u8(labels, k).view(np.bool_)] = k + 1
        return out

    def masks(self, image) -> np.ndarray:
        """One boolean mask per segment, ``(n_seg, H, W)`` (all False for an unseen segment)."""
        image = self._check_fitted_image(image)
        labels = self._raw_labels(image)
        if self._kernel is None:
            return labels[None, :, :] == np.arange(1, self.n_segments_ + 1,
                                                   dtype=np.uint8)[:, None, None]
        return np.stack([self._segment_mask_u8(labels, k).view(np.bool_)
                         for k in range(self.n_segments_)])

    def edges(self, mask) -> np.ndarray:
        """Sobel edge pixels ``(n, 2)`` float (x, y) of one binary mask (see ``sobel_edge_points``)."""
        return sobel_edge_points(mask)

    def check_region(self, region) -> tuple[int, int, int, int]:
        """``region`` as integer pixels ``(x0, y0, x1, y1)`` inside the fitted image size."""
        return check_pixel_box(region, self.image_size_, "region")

    def edge_points(self, image, region=None) -> list[np.ndarray]:
        """Sobel edge pixels of every segment's mask: a list of ``(n_k, 2)`` float (x, y) arrays.

        A segment with no pixels gives an empty ``(0, 2)`` array. ``region`` (optional
        ``(x0, y0, x1, y1)``): label only that window of the (fitted-size) image, which is
        faster when the robot fills part of the view; the points are still in full-image
        coordinates, and equal those of the whole image for a segment lying inside the
        window (labelling is per pixel).
        """
        image = self._check_fitted_image(image)
        if region is None:
            labels, offset = self._raw_labels(image), None
        else:
            x0, y0, x1, y1 = self.check_region(region)
            labels, offset = self._raw_labels(image[y0:y1, x0:x1]), np.array([x0, y0], dtype=float)
        points = [sobel_edge_points(self._segment_mask_u8(labels, k)) for k in range(self.n_segments_)]
        return points if offset is None else [p + offset for p in points]

    def masks_and_edges(self, image) -> tuple[np.ndarray, list[np.ndarray]]:
        """``masks(image)`` and ``edge_points(image)`` from one labelling of the frame."""
        image = self._check_fitted_image(image)
        labels = self._raw_labels(image)
        m = [self._segment_mask_u8(labels, k) for k in range(self.n_segments_)]
        return (np.stack([x.view(np.bool_) for x in m]), [sobel_edge_points(x) for x in m])


def mask_iou(pred, truth) -> np.ndarray:
    """Intersection over union of boolean masks ``(..., H, W)`` -> ``(...)``.

    Two empty masks agree perfectly (IoU 1); NaN is never returned.
    """
    pred = np.asarray(pred, dtype=bool)
    truth = np.asarray(truth, dtype=bool)
    if pred.shape != truth.shape or pred.ndim < 2:
        raise ValueError(f"pred and truth must be boolean masks (..., H, W) of one shape, "
                         f"got {pred.shape} and {truth.shape}")
    inter = np.count_nonzero(pred & truth, axis=(-2, -1))
    union = np.count_nonzero(pred | truth, axis=(-2, -1))
    return np.where(union > 0, inter / np.maximum(union, 1), 1.0)


def stereo_iou(segmenter: ColorSegmenter, frames) -> np.ndarray:
    """IoU of the predicted masks against the true ones for stereo frames: ``(n, 2, n_seg)``.

    ``frames``: an iterable of objects with ``left``, ``right``, ``masks_left`` and
    ``masks_right`` (e.g. ``snakelab.render.StereoFrame``); axis 1 is (left, right).
    """
    out = []
    for f in frames:
        out.append([mask_iou(segmenter.masks(f.left), f.masks_left),
                    mask_iou(segmenter.masks(f.right), f.masks_right)])
    if not out:
        raise ValueError("frames must hold at least one stereo frame")
    return np.asarray(out)


def boundary_error_profile(pred, truth, max_distance: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Where mask errors sit: false positives and negatives by distance to the true outline.

    ``pred``, ``truth``: boolean masks ``(H, W)``. Returns ``(fp, fn)``, each
    ``(max_distance + 1,)`` pixel counts; bin ``d`` holds errors whose distance (pixels,
    city-block) to the nearest pixel on the other side of the true outline is ``d + 1``,
    the last bin everything farther. A one-pixel-wide disagreement along the outline
    lands in bin 0.
    """
    pred = np.asarray(pred, dtype=bool)
    truth = np.asarray(truth, dtype=bool)
    if pred.shape != truth.shape or pred.ndim != 2:
        raise ValueError(f"pred and truth must be (H, W) boolean masks of one shape, "
                         f"got {pred.shape} and {truth.shape}")
    max_distance = check_positive_int(max_distance, "max_distance", minimum=0)
    t = truth.view(np.uint8)
    inside = cv2.distanceTransform(t, cv2.DIST_L1, 3)       # to the nearest outside pixel
    outside = cv2.distanceTransform(1 - t, cv2.DIST_L1, 3)  # to the nearest inside pixel
    fp = np.minimum(outside[pred & ~truth].astype(np.intp) - 1, max_distance)
    fn = np.minimum(inside[~pred & truth].astype(np.intp) - 1, max_distance)
    n = max_distance + 1
    return np.bincount(fp, minlength=n), np.bincount(fn, minlength=n)
