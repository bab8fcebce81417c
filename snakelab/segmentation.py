"""Colour segmentation of the robot's segments: K-means in CIELAB (a, b), masks, Sobel edges.

The paper's Sec. IV-A: one frame's pixels are clustered by scikit-learn K-means on their
CIELAB chromaticity (the a and b channels; lightness is left out so that shading matters
less), each cluster is then either assigned to a segment by hand (``segment_clusters``,
the paper's manual choice) or matched automatically to the robot's marker colours
(``segment_colors``, BGR), and every later frame is labelled independently. The binary
mask of each segment gives its edge pixels through the Sobel operator; those points (and
the mask's area, ``SegmentEdges``) feed the radial descriptor (``snakelab.descriptors``).
``make_segmenter`` is the one place that builds the segmenter of a robot (its marker
colours by default); the pipeline and the data-set features both use it.

Colour conventions are OpenCV's 8-bit ones: ``cv2.cvtColor(image, cv2.COLOR_BGR2LAB)`` on
a uint8 BGR image gives a and b in 0..255 with 128 neutral (grey); one unit is one CIELAB
unit, so distances in (a, b) are CIELAB chroma differences (Delta E_ab without lightness).
An image handed over in RGB order is detected at ``fit`` when the clusters match the
channel-reversed marker colours better than the marker colours themselves
(``SuspiciousInputWarning``).

Speed: ``fit`` turns the clustering into a 256 x 256 look-up table from (a, b) to label.
Composed with OpenCV's own BGR -> Lab conversion of every 24-bit colour (computed once
per process, ``bgr_ab_index``), it becomes a 16 MB table from the BGR colour to the label,
so labelling a frame is one ``cvtColor(BGR2BGRA)`` (to read a pixel as one 32-bit word)
and one table gather, giving exactly the labels of ``cvtColor(BGR2LAB)`` plus the (a, b)
table at less than half the cost; masks, optional morphology and the Sobel edges work
inside each segment's bounding box. Pixel boxes are ``(x0, y0, x1, y1)``, half-open.
"""

from __future__ import annotations

import sys
import warnings
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
from sklearn.base import BaseEstimator
from sklearn.cluster import KMeans
from sklearn.exceptions import NotFittedError

from ._checks import check_int_range, check_number_range, check_pixel_box
from .robot import DEFAULT_COLORS_BGR, MAX_SEGMENTS

__all__ = [
    "MAX_CLUSTERS", "MAX_CONNECTED_GAP", "MAX_KERNEL_SIZE", "MAX_N_INIT", "MAX_PROFILE_DISTANCE",
    "MARKER_HUE_TOLERANCE_DEG", "MAX_SHADE", "MIN_MARKER_CHROMA", "MORPHOLOGY_MODES",
    "NEUTRAL_AB", "SEGMENTER_OPTIONS", "ColorSegmenter",
    "SegmentEdges", "SuspiciousInputWarning", "bgr_ab_index", "bgr_to_ab",
    "boundary_error_profile", "check_image", "image_ab", "make_segmenter", "mask_iou",
    "preview_segmentation", "propose_marker_colors", "shading_distance", "sobel_edge_points",
    "stereo_iou",
]

NEUTRAL_AB = 128
"""The 8-bit value of a and b for a colourless (grey) pixel."""

MORPHOLOGY_MODES = (None, "open", "close", "open-close")
"""Accepted ``morphology`` settings of :class:`ColorSegmenter` (``None`` = no clean-up)."""

MAX_KERNEL_SIZE = 51
"""Largest morphology kernel [px]: wider than a segment (~20 px across at 640 x 480)."""

MAX_N_INIT = 100
"""Most K-means restarts (``n_init``); the default 4 already gives stable clusters."""

MAX_CLUSTERS = 255
"""Most K-means clusters: cluster and label tables are uint8."""

MAX_AB_DISTANCE = float(np.hypot(255.0, 255.0))
"""Largest possible distance between two 8-bit (a, b) points."""

MAX_SHADE = 2.0
"""The colour gate's shading line runs from grey to this multiple of a cluster's chroma
(a brighter light, or a more saturated part of the marker, has more chroma)."""

MAX_CONNECTED_GAP = 1000
"""Largest ``connected_gap`` [px]."""


class SuspiciousInputWarning(UserWarning):
    """The input looks wrong in a way that gives confident, wrong estimates.

    Raised as a warning (``warnings.warn``) for images in RGB instead of BGR order,
    left and right images swapped, or marker colours given in the wrong order: the
    results are computed, but they cannot be trusted. Turn it into an error with
    ``warnings.simplefilter("error", SuspiciousInputWarning)``.

    Examples
    --------
    >>> issubclass(SuspiciousInputWarning, UserWarning)
    True
    """


def check_image(image, name: str = "image") -> np.ndarray:
    """Require an ``(H, W, 3)`` uint8 BGR image; return it C-contiguous.

    Parameters
    ----------
    image : numpy.ndarray
        The image to check.
    name : str
        The argument's name in error messages.

    Returns
    -------
    numpy.ndarray, shape (H, W, 3), uint8
        ``image`` (a contiguous copy if it was a strided view).

    Raises
    ------
    TypeError
        If it is not a numpy array of dtype uint8.
    ValueError
        If it is not ``(H, W, 3)`` with at least one pixel.

    Examples
    --------
    >>> check_image(np.zeros((2, 3, 3), np.uint8)).shape
    (2, 3, 3)
    """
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
    """8-bit CIELAB chromaticity (a, b; 128 neutral) of BGR colours.

    Uses ``cv2.cvtColor(BGR2LAB)`` on uint8, exactly the conversion applied to images.

    Parameters
    ----------
    colors : array_like, shape (..., 3)
        BGR values in 0..255.

    Returns
    -------
    numpy.ndarray, shape (..., 2), float64
        ``(a, b)`` of each colour.

    Raises
    ------
    ValueError
        If ``colors`` is not ``(..., 3)`` or holds values outside 0..255.

    Examples
    --------
    >>> bgr_to_ab([[128, 128, 128], [40, 40, 230]])
    array([[128., 128.],
           [197., 177.]])
    """
    arr = np.asarray(colors)
    if arr.ndim < 1 or arr.shape[-1] != 3:
        raise ValueError(f"colors must have shape (..., 3) (BGR triples), got {arr.shape}")
    if not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr) \
            or np.any(~np.isfinite(arr)) or np.any(arr < 0) or np.any(arr > 255):
        raise ValueError("colors must be BGR values in 0..255")
    px = np.ascontiguousarray(np.rint(arr).astype(np.uint8).reshape(1, -1, 3))
    lab = cv2.cvtColor(px, cv2.COLOR_BGR2LAB)
    return lab[0, :, 1:].astype(np.float64).reshape(arr.shape[:-1] + (2,))


def image_ab(image) -> np.ndarray:
    """CIELAB (a, b) of every pixel of a BGR uint8 image.

    Parameters
    ----------
    image : numpy.ndarray, shape (H, W, 3), uint8
        A BGR image.

    Returns
    -------
    numpy.ndarray, shape (H, W, 2), uint8
        ``(a, b)``, 128 neutral.

    Raises
    ------
    TypeError, ValueError
        As ``check_image``.

    Examples
    --------
    >>> image_ab(np.full((1, 2, 3), 128, np.uint8))[0, 0]
    array([128, 128], dtype=uint8)
    """
    image = check_image(image)
    return cv2.cvtColor(image, cv2.COLOR_BGR2LAB)[..., 1:]


def shading_distance(ab, marker_ab, min_chroma_fraction=0.3) -> np.ndarray:
    """Distance from (a, b) points to each marker's shading segment.

    The shading segment of a marker ``m`` is ``g + t (m - g)`` for ``t`` in
    ``[min_chroma_fraction, 1]``, ``g = (128, 128)`` neutral grey: the colours of the
    marker in shadow (same hue, less chroma). A point whose projection ``t`` falls below
    ``min_chroma_fraction`` (too grey, or the opposite hue) gets ``inf``.

    Parameters
    ----------
    ab : array_like, shape (n, 2)
        (a, b) points.
    marker_ab : array_like, shape (k, 2)
        (a, b) of the marker colours.
    min_chroma_fraction : float
        Darkest shading accepted, in ``[0, 1]``.

    Returns
    -------
    numpy.ndarray, shape (n, k)
        Distances in CIELAB units (``inf``: not on the marker's side of grey).

    Notes
    -----
    A surface in shadow has the marker's hue but less chroma, because CIELAB a and b
    shrink with lightness (an 8-bit BGR colour scaled by 0.5 keeps ~0.58 of its (a, b)
    distance to neutral grey, scaled by 0.38 about 0.47). So a segment's pixels lie on the
    line from grey to its marker and a dark cluster centre can be 40 units from the marker:
    ``ColorSegmenter`` compares a cluster centre ``c`` with this segment, whose projection
    ``t(c) = (c - g).(m - g) / |m - g|^2`` must be at least ``min_chroma_fraction``; for a
    cluster at the marker colour the distance is the plain (a, b) distance.

    Examples
    --------
    >>> shading_distance([[148.0, 128.0], [100.0, 128.0]], [[168.0, 128.0]])
    array([[ 0.],
           [inf]])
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
    """The (a, b) table index of every 24-bit BGR colour, as ``cv2.cvtColor(BGR2LAB)`` gives it.

    Built once per process in about a second (32 MB, read-only).

    Returns
    -------
    numpy.ndarray, shape (2**24,), uint16
        At ``b + 256 g + 65536 r``: ``a + 256 b`` of that colour's 8-bit CIELAB (a, b).

    Examples
    --------
    >>> int(bgr_ab_index()[128 + 256 * 128 + 65536 * 128]) == 128 + 256 * 128
    True
    """
    codes = np.arange(1 << 24, dtype=np.uint32).view(np.uint8).reshape(4096, 4096, 4)
    lab = cv2.cvtColor(np.ascontiguousarray(codes[..., :3]), cv2.COLOR_BGR2LAB)
    index = _ab_index(lab).reshape(-1).astype(np.uint16)
    index.setflags(write=False)
    return index


_LITTLE_ENDIAN = sys.byteorder == "little"


def _bbox(mask_u8: np.ndarray, pad: int):
    """Box ``(x0, y0, x1, y1)`` (half-open) of the nonzero pixels grown by ``pad``, or None."""
    x, y, w, h = cv2.boundingRect(mask_u8)
    if w == 0 or h == 0:
        return None
    H, W = mask_u8.shape
    return max(x - pad, 0), max(y - pad, 0), min(x + w + pad, W), min(y + h + pad, H)


@lru_cache(maxsize=16)
def _structuring_element(kernel_size: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (kernel_size, kernel_size))


def sobel_edge_points(mask) -> np.ndarray:
    """Edge pixels of a binary mask by the Sobel operator, as (x, y) pixels.

    ``cv2.Sobel`` (3 x 3, x and y derivatives) is applied to the 0/1 mask; every pixel with
    a nonzero gradient is an edge pixel, so the edge is the two-pixel band straddling the
    mask's outline (one pixel inside, one outside), in raster order (y, then x). The image
    border itself is not an edge (OpenCV's default reflected border). The work is done on
    the mask's bounding box grown by 2 pixels, which gives exactly the result of the
    whole-image Sobel.

    Parameters
    ----------
    mask : numpy.ndarray, shape (H, W), bool or uint8
        Nonzero = inside.

    Returns
    -------
    numpy.ndarray, shape (n, 2), float64
        Edge pixels ``(x, y)``; ``(0, 2)`` for an empty mask.

    Raises
    ------
    TypeError
        If the dtype is not bool or uint8.
    ValueError
        If the mask is not 2-D.

    Examples
    --------
    >>> m = np.zeros((5, 5), bool)
    >>> m[2, 2] = True
    >>> len(sobel_edge_points(m))  # its 8 neighbours (the pixel itself has no gradient)
    8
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
    x0, y0, x1, y1 = box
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


@dataclass(frozen=True, eq=False)
class SegmentEdges:
    """What one image shows of each segment: its Sobel edge pixels and its mask's area.

    Made by ``ColorSegmenter.segment_edges``; the input of the radial descriptor
    (``snakelab.descriptors.describe_stereo``), whose visibility test uses ``areas``.

    Parameters
    ----------
    points : tuple of numpy.ndarray
        One ``(n_k, 2)`` float array of edge pixels ``(x, y)`` per segment, in the
        coordinates of the whole image; ``(0, 2)`` for a segment not seen.
    areas : numpy.ndarray, shape (n_seg,), int64
        Pixels of each segment's mask.

    Examples
    --------
    >>> e = SegmentEdges((np.zeros((4, 2)), np.empty((0, 2))), np.array([9, 0]))
    >>> e.n_segments, e.counts.tolist()
    (2, [4, 0])
    """

    points: tuple
    areas: np.ndarray

    def __post_init__(self):
        areas = np.asarray(self.areas)
        if areas.shape != (len(self.points),):
            raise ValueError(f"areas must hold one pixel count per segment ({len(self.points)}), "
                             f"got shape {areas.shape}")
        object.__setattr__(self, "points", tuple(self.points))
        object.__setattr__(self, "areas", areas.astype(np.int64))

    @property
    def n_segments(self) -> int:
        """Number of segments (int)."""
        return len(self.points)

    @property
    def counts(self) -> np.ndarray:
        """Edge pixels per segment, ``(n_seg,)`` int."""
        return np.array([len(p) for p in self.points], dtype=np.int64)


# ---------------------------------------------------------------- the segmenter's parts

def _segment_spec(segment_colors, segment_clusters):
    """Validated ``(marker BGR or None, marker (a, b) or None, clusters per segment or None, n_seg)``."""
    arr = colors = clusters = None
    if segment_colors is not None:
        arr = np.asarray(segment_colors)
        if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
            raise ValueError("segment_colors must have shape (n_seg, 3) (one BGR colour "
                             f"per segment), got {arr.shape}")
        try:
            colors = bgr_to_ab(arr)
        except ValueError as exc:
            raise ValueError("segment_colors must be BGR values in 0..255") from exc
    if segment_clusters is not None:
        if isinstance(segment_clusters, (int, np.integer)) or len(segment_clusters) < 1:
            raise TypeError("segment_clusters must be a sequence with one cluster index "
                            "(or list of indices) per segment")
        clusters = []
        for k, c in enumerate(segment_clusters):
            idx = [c] if isinstance(c, (int, np.integer)) else list(c)
            if not idx or any(isinstance(i, bool) or not isinstance(i, (int, np.integer)) for i in idx):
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
    if n_seg > MAX_SEGMENTS:
        raise ValueError(f"at most {MAX_SEGMENTS} segments can be labelled, got {n_seg}")
    return arr, colors, clusters, n_seg


def _check_cluster_choice(clusters, n_clusters: int) -> None:
    """The manual ``segment_clusters`` must name existing clusters, each at most once."""
    used = [i for c in clusters for i in c]
    bad = [i for i in used if not 0 <= i < n_clusters]
    if bad:
        raise ValueError(f"segment_clusters must hold indices in 0..{n_clusters - 1}, got {bad}")
    if len(set(used)) != len(used):
        raise ValueError("segment_clusters must not give one cluster to two segments")


def _check_params(seg) -> tuple:
    """A ``ColorSegmenter``'s parameters, checked: the segment spec, ``n_clusters`` and both distances."""
    arr, colors, clusters, n_seg = _segment_spec(seg.segment_colors, seg.segment_clusters)
    n_clusters = n_seg + 2 if seg.n_clusters is None else seg.n_clusters
    n_clusters = check_int_range(n_clusters, "n_clusters", n_seg + 1, MAX_CLUSTERS)
    if clusters is not None:
        _check_cluster_choice(clusters, n_clusters)
    if seg.morphology not in MORPHOLOGY_MODES:
        raise ValueError(f"morphology must be one of {MORPHOLOGY_MODES}, got {seg.morphology!r}")
    ks = check_int_range(seg.kernel_size, "kernel_size", 1, MAX_KERNEL_SIZE)
    if ks % 2 == 0:
        raise ValueError(f"kernel_size must be an odd number of pixels, got {ks}")
    dist = check_number_range(seg.max_color_distance, "max_color_distance", 0.0,
                              round(MAX_AB_DISTANCE, 1), "(a, b) units", low_open=True)
    frac = check_number_range(seg.min_chroma_fraction, "min_chroma_fraction", 0.0, 1.0,
                              "(fraction of the marker's chroma)")
    check_int_range(seg.n_init, "n_init", 1, MAX_N_INIT)
    if not isinstance(seg.white_balance, (bool, np.bool_)):
        raise TypeError(f"white_balance must be True or False, got {seg.white_balance!r}")
    if seg.max_pixel_distance is not None:
        check_number_range(seg.max_pixel_distance, "max_pixel_distance", 0.0,
                           round(MAX_AB_DISTANCE, 1), "(a, b) units, or None", low_open=True)
    if seg.connected_gap is not None:
        check_int_range(seg.connected_gap, "connected_gap", 0, MAX_CONNECTED_GAP)
    return arr, colors, clusters, n_seg, n_clusters, dist, frac


def _cluster_segments(centers, spec, max_dist: float, min_frac: float) -> np.ndarray:
    """The segment of every cluster (-1: background): the manual choice, or matched to the markers.

    Matching warns (``SuspiciousInputWarning``) when the channel-reversed marker colours match
    more segments than the marker colours (an RGB image), and (``RuntimeWarning``) for a
    segment no cluster matches.
    """
    arr, colors, clusters, n_seg = spec
    if clusters is not None:
        cluster_segment = np.full(len(centers), -1, dtype=np.intp)
        for k, idx in enumerate(clusters):
            cluster_segment[idx] = k
        return cluster_segment
    cluster_segment = _match_clusters(centers, colors, max_dist, min_frac)
    missing = sorted(set(range(n_seg)) - set(cluster_segment.tolist()))
    reversed_ = _match_clusters(centers, bgr_to_ab(arr[:, ::-1]), max_dist, min_frac)
    n_rev = len(set(reversed_.tolist()) - {-1})
    if n_rev > n_seg - len(missing) and n_rev == n_seg:
        warnings.warn(f"the K-means clusters match the marker colours of only "
                      f"{n_seg - len(missing)} of {n_seg} segments but all {n_seg} "
                      "channel-reversed marker colours: the image looks like RGB "
                      "order; give BGR images (cv2.cvtColor(image, "
                      "cv2.COLOR_RGB2BGR)) or reverse segment_colors",
                      SuspiciousInputWarning, stacklevel=3)
    elif missing:
        warnings.warn(f"no K-means cluster within max_color_distance={max_dist:g} of the "
                      f"marker colour of segment(s) {[k + 1 for k in missing]}: they "
                      "get empty masks (not visible in the fit frame?)",
                      RuntimeWarning, stacklevel=3)
    return cluster_segment


def _label_tables(km, rank, cluster_segment, centers, n_seg: int, max_pixel_distance,
                  min_frac: float) -> tuple[np.ndarray, np.ndarray]:
    """The (a, b) -> cluster and (a, b) -> label tables, ``(256, 256)`` uint8 each, ``[a, b]``.

    A label is 0 for background and ``k + 1`` for segment k: the label of the nearest
    cluster, or with the colour gate (``max_pixel_distance``) that of the nearest cluster
    shading line within the gate.
    """
    grid = np.stack(np.meshgrid(np.arange(256), np.arange(256), indexing="ij"),
                    axis=-1).reshape(-1, 2).astype(np.float64)  # row a*256 + b = (a, b)
    cluster_lut = rank[km.predict(grid)].astype(np.uint8).reshape(256, 256)
    label_lut = (cluster_segment + 1).astype(np.uint8)[cluster_lut]
    if max_pixel_distance is not None:
        label_lut = _shading_labels(cluster_segment, centers, n_seg, float(max_pixel_distance), min_frac)
    return cluster_lut, label_lut


def _white_balanced(image: np.ndarray, reference_means: np.ndarray) -> np.ndarray:
    """``image`` with each channel scaled so that its mean is ``reference_means`` (grey world)."""
    means = np.maximum(np.array(cv2.mean(image)[:3]), 1.0)
    gains = reference_means / means
    table = np.clip(np.rint(np.arange(256.0)[:, None] * gains), 0, 255).astype(np.uint8)
    return cv2.LUT(image, np.ascontiguousarray(table.reshape(256, 1, 3)))


def _clean_mask(labels: np.ndarray, k: int, morphology, kernel_size: int) -> np.ndarray:
    """Segment k's 0/1 uint8 mask of a label image, opened and/or closed as ``morphology`` says.

    The morphology runs on the mask's bounding box grown by the kernel's reach, which gives
    the result of the whole image.
    """
    m = (labels == k + 1).view(np.uint8)
    if morphology is None:
        return m
    box = _bbox(m, kernel_size + 2)
    if box is None:
        return m
    x0, y0, x1, y1 = box
    roi = m[y0:y1, x0:x1]
    kernel = _structuring_element(kernel_size)
    if morphology in ("open", "open-close"):
        roi = cv2.morphologyEx(roi, cv2.MORPH_OPEN, kernel)
    if morphology in ("close", "open-close"):
        roi = cv2.morphologyEx(roi, cv2.MORPH_CLOSE, kernel)
    out = np.zeros_like(m)
    out[y0:y1, x0:x1] = roi
    return out


def _table_labels(image: np.ndarray, label_lut: np.ndarray, bgr_table) -> np.ndarray:
    """Per-pixel labels of a BGR image through the (a, b) table, ``(H, W)`` uint8.

    On a little-endian machine, one ``cvtColor(BGR2BGRA)`` reads each pixel as a 32-bit word
    and ``bgr_table()`` (the table composed with BGR -> (a, b)) is gathered at it; otherwise
    the Lab image's (a, b) bytes index the table directly. Both give the labels of
    ``cvtColor(BGR2LAB)`` and ``label_lut``.
    """
    if not _LITTLE_ENDIAN:  # the 32-bit word trick reads bytes as B, G, R, A
        lab = cv2.cvtColor(image, cv2.COLOR_BGR2LAB)
        return np.take(_ab_table(label_lut), _ab_index(lab)).reshape(image.shape[:2])
    words = cv2.cvtColor(image, cv2.COLOR_BGR2BGRA).view(np.uint32)[..., 0]
    return np.take(bgr_table(), words & np.uint32(0xFFFFFF))


def _ab_table(label_lut: np.ndarray) -> np.ndarray:
    """The label table indexed by ``a + 256 b`` (the uint16 view of the (a, b) bytes)."""
    return np.ascontiguousarray(label_lut.T).reshape(-1)


class ColorSegmenter(BaseEstimator):
    """K-means colour segmentation of the robot's segments (paper Sec. IV-A).

    A scikit-learn estimator (``get_params`` / ``clone`` work; ``fit`` learns the ``_``
    attributes and, if it raises, leaves the previous fit as it was), saved by
    ``snakelab.persistence`` like any other.

    Parameters
    ----------
    segment_colors : array_like, shape (n_seg, 3), or None
        One BGR marker colour (0..255) per segment. Each K-means cluster is
        matched to the marker colour it is nearest to in (a, b), measured to the marker's
        *shading segment* (``shading_distance``): a cluster farther than
        ``max_color_distance`` from every marker, or less saturated than
        ``min_chroma_fraction`` of it, is background. A segment that gets no cluster (not
        visible in the fit frame) triggers a warning and always yields an empty mask;
        clusters that match the channel-reversed marker colours better (the image is in
        RGB order) give a ``SuspiciousInputWarning``.
    n_clusters : int or None
        Number of K-means clusters, in ``[n_seg + 1, 255]``. Default ``n_seg + 2`` (one
        per segment, the neutral background and one spare for background colour or
        anti-aliased blends).
    segment_clusters : sequence or None
        The paper's manual choice: for each segment a cluster index or a list of them
        (indices into ``cluster_centers_``, which ``fit`` orders by chroma: cluster 0 is
        the most neutral). Give either this or ``segment_colors`` (both: the manual
        choice wins and the colours are only used for plotting).
    morphology : {None, "open", "close", "open-close"}
        No clean-up (default), ``"open"`` (removes specks smaller than the kernel),
        ``"close"`` (fills small holes and gaps) or ``"open-close"`` (both, in this
        order), applied to each segment's binary mask with ``cv2.morphologyEx`` and an
        elliptical ``kernel_size`` kernel. When closing makes two segments' masks overlap,
        ``predict`` gives the overlap to the lower segment index; ``masks`` keeps both.
    kernel_size : int
        Odd size in pixels of the morphology kernel, in ``[1, MAX_KERNEL_SIZE]``.
    max_color_distance : float
        Largest (a, b) distance (CIELAB units, in ``(0, 361]``) between a cluster centre
        and a marker's shading segment for the cluster to count as that segment.
    min_chroma_fraction : float
        Darkest shading accepted, as the fraction of the marker's chroma in ``[0, 1]``; it
        also keeps the near-neutral background clusters from matching any marker.
    n_init : int
        K-means restarts, in ``[1, MAX_N_INIT]``.
    random_state : int, numpy.random.RandomState or None
        K-means seed (``sklearn.cluster.KMeans``, k-means++ initialisation): the same
        image and settings give the same clusters.
    max_pixel_distance : float or None
        Colour gate of the labelling, in CIELAB (a, b) units in ``(0, 361]``: a pixel is
        labelled as the segment whose clusters' shading line (from ``min_chroma_fraction``
        to ``MAX_SHADE`` times the cluster centre's chroma) is nearest to its (a, b), if
        that line is within this distance; otherwise it is background. None (the paper's
        whole-frame labelling): each pixel takes its nearest K-means cluster, so every
        colour of a segment cluster's Voronoi cell is that segment. Built into the
        look-up table: no cost per frame.
    connected_gap : int or None
        Keep only the robot's own blob, in pixels in ``[0, 1000]``: of the connected
        components (8-neighbour) of all segment pixels, the largest is the robot; another
        component stays labelled only if it comes within ``connected_gap`` pixels of it
        or shows a segment the largest one does not (the far side of an occluder). The
        others (a distractor of a marker's colour elsewhere in the view, specks of noise)
        become background, and so does a piece of a segment's colour off the robot's chain
        (``_keep_chain``). None: off.
    white_balance : bool
        Chroma normalisation per frame (grey world): before labelling, each channel of a
        frame is scaled so that its mean equals the fit frame's (``channel_means_``),
        which undoes a global change of the light's colour or level. Costs one
        ``cv2.LUT`` pass per frame; off by default.

    Attributes
    ----------
    kmeans_ : sklearn.cluster.KMeans
        The fitted K-means (its own cluster order).
    cluster_centers_ : numpy.ndarray, shape (n_clusters, 2)
        (a, b) centres, ordered by chroma (distance to neutral grey), most neutral first.
    cluster_segment_ : numpy.ndarray, shape (n_clusters,), int
        The segment of each cluster, -1 = background.
    segment_ab_ : numpy.ndarray, shape (n_seg, 2)
        The marker colours in (a, b) (NaN if not given).
    cluster_lut_ : numpy.ndarray, shape (256, 256), uint8
        Cluster index of every (a, b) (``[a, b]``).
    label_lut_ : numpy.ndarray, shape (256, 256), uint8
        Label of every (a, b): 0 background, ``k + 1`` segment k (after the colour gate
        ``max_pixel_distance``).
    image_size_ : tuple of int
        ``(width, height)`` of the fit frame; later frames must have this size.
    channel_means_ : numpy.ndarray, shape (3,)
        Mean B, G, R of the fit frame (the reference of ``white_balance``).
    n_segments_ : int
        Number of segments.
    n_clusters_ : int
        Number of K-means clusters.

    Notes
    -----
    K-means runs on the histogram of the fit frame's (a, b) values (each distinct pair once,
    weighted by its pixel count), which is the same objective as clustering every pixel but
    costs a few thousand points instead of ``H * W``: no subsampling is needed.

    Examples
    --------
    >>> import cv2
    >>> rng = np.random.default_rng(0)
    >>> image = rng.integers(110, 130, (60, 80, 3)).astype(np.uint8)     # noisy grey
    >>> _ = cv2.rectangle(image, (10, 10), (29, 49), (40, 40, 230), -1)   # red, BGR
    >>> _ = cv2.rectangle(image, (45, 10), (69, 49), (40, 200, 40), -1)   # green
    >>> seg = ColorSegmenter(segment_colors=[(40, 40, 230), (40, 200, 40)]).fit(image)
    >>> seg.n_segments_, np.bincount(seg.predict(image).ravel()).tolist()
    (2, [3000, 800, 1000])
    >>> seg.segment_edges(image).areas.tolist()
    [800, 1000]
    """

    def __init__(self, segment_colors=None, n_clusters=None, segment_clusters=None, *,
                 morphology=None, kernel_size=3, max_color_distance=15.0,
                 min_chroma_fraction=0.3, n_init=4, random_state=0, max_pixel_distance=None,
                 connected_gap=None, white_balance=False):
        self.segment_colors = segment_colors
        self.n_clusters = n_clusters
        self.segment_clusters = segment_clusters
        self.morphology = morphology
        self.kernel_size = kernel_size
        self.max_color_distance = max_color_distance
        self.min_chroma_fraction = min_chroma_fraction
        self.n_init = n_init
        self.random_state = random_state
        self.max_pixel_distance = max_pixel_distance
        self.connected_gap = connected_gap
        self.white_balance = white_balance

    def fit(self, image, y=None):
        """Learn the K-means clusters of one BGR uint8 frame and the (a, b) -> label table.

        Parameters
        ----------
        image : numpy.ndarray, shape (H, W, 3), uint8
            The fit frame, BGR; later frames must have its size.
        y : None
            Ignored (scikit-learn's signature).

        Returns
        -------
        ColorSegmenter
            ``self``, fitted.

        Raises
        ------
        TypeError, ValueError
            On a bad parameter or image, or an image with fewer distinct (a, b) colours
            than ``n_clusters``.

        Warns
        -----
        SuspiciousInputWarning
            If the clusters match the channel-reversed marker colours better than the
            marker colours (the image is in RGB order).
        RuntimeWarning
            If a segment gets no cluster (not visible in the fit frame?).
        """
        arr, colors, clusters, n_seg, n_clusters, max_dist, min_frac = _check_params(self)
        image = check_image(image)
        km, rank, centers = _kmeans_ab(image, n_clusters, self.n_init, self.random_state)
        cluster_segment = _cluster_segments(centers, (arr, colors, clusters, n_seg), max_dist, min_frac)
        cluster_lut, label_lut = _label_tables(km, rank, cluster_segment, centers, n_seg,
                                               self.max_pixel_distance, min_frac)
        # everything learned is set together, after the last step that can raise
        self.kmeans_ = km
        self.cluster_centers_ = centers
        self.cluster_segment_ = cluster_segment
        self.segment_ab_ = colors if colors is not None else np.full((n_seg, 2), np.nan)
        self.cluster_lut_ = cluster_lut
        self.label_lut_ = label_lut
        self.image_size_ = (image.shape[1], image.shape[0])
        self.channel_means_ = np.array(cv2.mean(image)[:3])
        self.n_segments_ = n_seg
        self.n_clusters_ = n_clusters
        return self

    def __getstate__(self):
        state = dict(super().__getstate__())  # a copy: the live __dict__ keeps its cache
        state.pop("_bgr_cache", None)  # rebuilt on first use; keeps saved files and workers small
        return state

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
        """The fitted (a, b) -> label table composed with BGR -> (a, b): 2**24 uint8 labels.

        A cache of ``label_lut_`` (built on first use, 16 MB), not learned state: it is
        tied to the table it was made from, so a refit never reads a stale one.
        """
        cache = self.__dict__.get("_bgr_cache")
        if cache is None or cache[0] is not self.label_lut_:
            cache = (self.label_lut_, np.take(_ab_table(self.label_lut_), bgr_ab_index()))
            self.__dict__["_bgr_cache"] = cache
        return cache[1]

    def _raw_labels(self, image) -> np.ndarray:
        """Per-pixel labels from the look-up table, (H, W) uint8, no morphology; only the
        robot's blob when ``connected_gap`` is set."""
        if self.white_balance:
            image = _white_balanced(image, self.channel_means_)
        labels = _table_labels(image, self.label_lut_, self._bgr_lut)
        gap = self.connected_gap
        return labels if gap is None else _keep_chain(_keep_connected(labels, gap), self.n_segments_, CHAIN_REACH + gap)

    def _mask(self, labels, k: int) -> np.ndarray:
        """Segment k's 0/1 uint8 mask (cleaned if ``morphology`` is on)."""
        return _clean_mask(labels, k, self.morphology, self.kernel_size)

    def predict(self, image) -> np.ndarray:
        """Label image of one frame: 0 = background, ``k + 1`` = segment k.

        Parameters
        ----------
        image : numpy.ndarray, shape (H, W, 3), uint8
            A BGR frame of the fitted size.

        Returns
        -------
        numpy.ndarray, shape (H, W), uint8
            The labels (after the per-mask morphology, if on).

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        TypeError, ValueError
            On a bad image or one of another size.
        """
        labels = self._raw_labels(self._check_fitted_image(image))
        if self.morphology is None:
            return labels
        out = np.zeros_like(labels)
        for k in range(self.n_segments_ - 1, -1, -1):  # lower index painted last: wins overlaps
            out[self._mask(labels, k).view(np.bool_)] = k + 1
        return out

    def masks(self, image) -> np.ndarray:
        """One boolean mask per segment (all False for an unseen segment).

        Parameters
        ----------
        image : numpy.ndarray, shape (H, W, 3), uint8
            A BGR frame of the fitted size.

        Returns
        -------
        numpy.ndarray, shape (n_seg, H, W), bool
            The masks (with morphology, they may overlap).

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        TypeError, ValueError
            On a bad image or one of another size.
        """
        labels = self._raw_labels(self._check_fitted_image(image))
        if self.morphology is None:
            return labels[None, :, :] == np.arange(1, self.n_segments_ + 1, dtype=np.uint8)[:, None, None]
        return np.stack([self._mask(labels, k).view(np.bool_) for k in range(self.n_segments_)])

    def edges(self, mask) -> np.ndarray:
        """Sobel edge pixels of one binary mask (``sobel_edge_points``).

        Parameters
        ----------
        mask : numpy.ndarray, shape (H, W), bool or uint8
            Nonzero = inside.

        Returns
        -------
        numpy.ndarray, shape (n, 2), float64
            Edge pixels ``(x, y)``.
        """
        return sobel_edge_points(mask)

    def check_region(self, region) -> tuple[int, int, int, int]:
        """``region`` as integer pixels inside the fitted image size.

        Parameters
        ----------
        region : sequence of 4 int
            ``(x0, y0, x1, y1)``, half-open.

        Returns
        -------
        tuple of int
            ``(x0, y0, x1, y1)``.

        Raises
        ------
        ValueError
            If it is not a non-empty box inside the image.
        """
        return check_pixel_box(region, self.image_size_, "region")

    def segment_edges(self, image, region=None) -> SegmentEdges:
        """Every segment's Sobel edge pixels and mask area in one image.

        Parameters
        ----------
        image : numpy.ndarray, shape (H, W, 3), uint8
            A BGR frame of the fitted size.
        region : sequence of 4 int, optional
            ``(x0, y0, x1, y1)`` (half-open): label only that window, which is faster when
            the robot fills part of the view. The points are still in full-image
            coordinates and equal those of the whole image for a segment lying inside
            the window (labelling is per pixel).

        Returns
        -------
        SegmentEdges
            Edge points ``(n_k, 2)`` (empty for an unseen segment) and areas.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        TypeError, ValueError
            On a bad image, one of another size, or a bad region.
        """
        image = self._check_fitted_image(image)
        offset = np.zeros(2)
        if region is not None:
            x0, y0, x1, y1 = self.check_region(region)
            image = np.ascontiguousarray(image[y0:y1, x0:x1])
            offset = np.array([x0, y0], dtype=float)
        labels = self._raw_labels(image)
        # every segment's work inside the box of all segment pixels, grown by the morphology's
        # and the Sobel band's reach (the same results as on the whole image, in less time)
        box = _bbox((labels > 0).view(np.uint8), self.kernel_size + 2)
        if box is not None:
            x0, y0, x1, y1 = box
            labels = labels[y0:y1, x0:x1]
            offset = offset + (x0, y0)
        points, areas = [], np.empty(self.n_segments_, dtype=np.int64)
        for k in range(self.n_segments_):
            m = self._mask(labels, k)
            areas[k] = cv2.countNonZero(m)
            points.append((sobel_edge_points(m) if areas[k] else np.empty((0, 2))) + offset)
        return SegmentEdges(tuple(points), areas)

    def edge_points(self, image, region=None) -> list[np.ndarray]:
        """Sobel edge pixels of every segment's mask (``segment_edges(...).points``).

        Parameters
        ----------
        image : numpy.ndarray, shape (H, W, 3), uint8
            A BGR frame of the fitted size.
        region : sequence of 4 int, optional
            ``(x0, y0, x1, y1)``, as in ``segment_edges``.

        Returns
        -------
        list of numpy.ndarray
            One ``(n_k, 2)`` float array per segment (``(0, 2)`` if unseen).

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        TypeError, ValueError
            As ``segment_edges``.
        """
        return list(self.segment_edges(image, region).points)

    def masks_and_edges(self, image) -> tuple[np.ndarray, list[np.ndarray]]:
        """``masks(image)`` and ``edge_points(image)`` from one labelling of the frame.

        Parameters
        ----------
        image : numpy.ndarray, shape (H, W, 3), uint8
            A BGR frame of the fitted size.

        Returns
        -------
        masks : numpy.ndarray, shape (n_seg, H, W), bool
            As ``masks``.
        edges : list of numpy.ndarray
            As ``edge_points``.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        TypeError, ValueError
            On a bad image or one of another size.
        """
        labels = self._raw_labels(self._check_fitted_image(image))
        m = [self._mask(labels, k) for k in range(self.n_segments_)]
        return np.stack([x.view(np.bool_) for x in m]), [sobel_edge_points(x) for x in m]


def _kmeans_ab(image, n_clusters: int, n_init: int, random_state):
    """K-means of an image's (a, b) histogram: the model, kmeans index -> chroma rank, and the
    centres ordered by chroma (most neutral first)."""
    lab = cv2.cvtColor(image, cv2.COLOR_BGR2LAB)
    counts = np.bincount(_ab_index(lab), minlength=65536)
    present = np.flatnonzero(counts)
    if present.size < n_clusters:
        raise ValueError(f"image has only {present.size} distinct (a, b) colours, fewer "
                         f"than n_clusters={n_clusters}")
    ab = np.column_stack([present % 256, present // 256]).astype(np.float64)
    km = KMeans(n_clusters=n_clusters, n_init=n_init, random_state=random_state)
    km.fit(ab, sample_weight=counts[present].astype(np.float64))
    chroma = np.hypot(*(km.cluster_centers_ - NEUTRAL_AB).T)
    order = np.argsort(chroma, kind="stable")  # sorted index -> kmeans index
    rank = np.empty(n_clusters, dtype=np.intp)
    rank[order] = np.arange(n_clusters)  # kmeans index -> sorted index
    return km, rank, km.cluster_centers_[order]


MIN_MARKER_CHROMA = 20.0
"""Least CIELAB chroma of a K-means cluster that ``propose_marker_colors`` takes for a marker."""

MARKER_HUE_TOLERANCE_DEG = 25.0
"""Clusters whose hues differ by less than this are one marker (its lit and shaded sides)."""


def propose_marker_colors(images, n_segments: int, *, n_clusters=None, random_state=0) -> np.ndarray:
    """Marker colours (BGR, proximal first) proposed from the first frame's K-means clusters.

    The first image's (a, b) colours are clustered (K-means, as ``ColorSegmenter.fit``);
    clusters with at least ``MIN_MARKER_CHROMA`` of chroma are grouped by hue
    (``MARKER_HUE_TOLERANCE_DEG``: a marker's lit and shaded sides are one colour), and the
    ``n_segments`` groups with the most pixels are the markers; each marker's colour is the
    median BGR of its more saturated half of pixels. The markers are then ordered proximal
    first: the proximal segment moves least over the images (its base is fixed), so they
    are sorted by how far their mask's centroid moves over up to ten images; from a single
    image, lowest in the image first.

    Parameters
    ----------
    images : sequence of numpy.ndarray
        BGR uint8 frames of one camera, the first showing every segment.
    n_segments : int
        Segments (markers) to find, in ``[1, MAX_SEGMENTS]``.
    n_clusters : int or None
        K-means clusters (None: ``n_segments + 3``).
    random_state : int
        K-means seed.

    Returns
    -------
    numpy.ndarray, shape (n_segments, 3), int
        BGR marker colours, proximal first (give them as ``segment_colors``).

    Raises
    ------
    ValueError
        Fewer colourful clusters than segments (markers not in the first frame?), or bad
        arguments.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> image = rng.integers(110, 130, (60, 80, 3)).astype(np.uint8)     # noisy grey
    >>> _ = cv2.rectangle(image, (10, 30), (29, 59), (40, 40, 230), -1)  # red, below
    >>> _ = cv2.rectangle(image, (10, 0), (29, 29), (40, 200, 40), -1)   # green, above
    >>> propose_marker_colors([image], 2).tolist()
    [[40, 40, 230], [40, 200, 40]]
    """
    n_segments = check_int_range(n_segments, "n_segments", 1, MAX_SEGMENTS)
    images = list(images)
    if not images:
        raise ValueError("images must hold at least one frame")
    first = check_image(images[0], "images[0]")
    n_clusters = n_segments + 3 if n_clusters is None else check_int_range(n_clusters, "n_clusters",
                                                                          n_segments + 1, MAX_CLUSTERS)
    km, rank, centers = _kmeans_ab(first, n_clusters, 4, random_state)
    v = centers - NEUTRAL_AB
    chroma = np.hypot(*v.T)
    hue = np.degrees(np.arctan2(v[:, 1], v[:, 0]))
    ab = image_ab(first).reshape(-1, 2).astype(np.float64)
    cluster = rank[km.predict(ab)]                      # per pixel, chroma-ordered cluster index
    sizes = np.bincount(cluster, minlength=n_clusters)
    groups = []                                        # lists of clusters, one hue each
    for c in np.argsort(-sizes):
        if chroma[c] < MIN_MARKER_CHROMA:
            continue
        for g in groups:
            if abs((hue[c] - hue[g[0]] + 180.0) % 360.0 - 180.0) < MARKER_HUE_TOLERANCE_DEG:
                g.append(c)
                break
        else:
            groups.append([c])
    if len(groups) < n_segments:
        raise ValueError(f"the first frame shows {len(groups)} colourful clusters (chroma >= "
                         f"{MIN_MARKER_CHROMA:g}), fewer than the {n_segments} segments: are all markers "
                         "visible in it? give --colors / segment_colors instead")
    groups.sort(key=lambda g: -sizes[g].sum())
    pixels = first.reshape(-1, 3)
    pixel_chroma = np.hypot(*(ab - NEUTRAL_AB).T)
    colors = []
    for g in groups[:n_segments]:
        mine = np.isin(cluster, g)
        vivid = mine & (pixel_chroma >= np.median(pixel_chroma[mine]))
        colors.append(np.median(pixels[vivid], axis=0).round().astype(int))
    colors = np.array(colors)
    seg = ColorSegmenter(segment_colors=colors, n_clusters=n_clusters, random_state=random_state)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        seg.fit(first)
    centroids = []
    for image in images[:10]:
        masks = seg.masks(check_image(image))
        centroids.append([np.argwhere(m).mean(axis=0) if m.any() else np.full(2, np.nan) for m in masks])
    c = np.asarray(centroids)                           # (frames, n_seg, (y, x))
    if len(images) > 1:
        key = np.nanmean(np.linalg.norm(c - np.nanmean(c, axis=0), axis=2), axis=0)
    else:
        key = -c[0, :, 0]                               # lowest first
    return colors[np.argsort(np.nan_to_num(key, nan=np.inf), kind="stable")]


def preview_segmentation(image, segmenter: ColorSegmenter) -> np.ndarray:
    """An image to check marker colours by eye: each segment outlined, with a legend strip.

    Parameters
    ----------
    image : numpy.ndarray, shape (H, W, 3), uint8
        A BGR frame of the segmenter's size.
    segmenter : ColorSegmenter
        Fitted with ``segment_colors``.

    Returns
    -------
    numpy.ndarray, shape (H + 24 * n_seg, W, 3), uint8
        The frame, the background dimmed, each segment's outline in white over its
        mask, and below it one row per segment: a swatch of its marker colour and
        ``segment k: B,G,R (n px)``.

    Raises
    ------
    TypeError, ValueError
        As ``ColorSegmenter.masks``.

    Examples
    --------
    >>> image = np.full((40, 60, 3), 120, np.uint8)
    >>> _ = cv2.rectangle(image, (5, 5), (20, 30), (40, 40, 230), -1)
    >>> seg = ColorSegmenter(segment_colors=[(40, 40, 230)], n_clusters=2).fit(image)
    >>> preview_segmentation(image, seg).shape
    (64, 60, 3)
    """
    masks = segmenter.masks(image)
    any_mask = masks.any(axis=0)
    out = image.copy()
    out[~any_mask] = (out[~any_mask] * 0.45).astype(np.uint8)
    for m in masks:
        contours, _ = cv2.findContours(m.view(np.uint8).copy(), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        cv2.drawContours(out, contours, -1, (255, 255, 255), 1, cv2.LINE_AA)
    h, w = image.shape[:2]
    strip = np.full((24 * len(masks), w, 3), 32, np.uint8)
    colors = (np.asarray(segmenter.segment_colors) if segmenter.segment_colors is not None
              else np.full((len(masks), 3), 200))
    for k, (m, color) in enumerate(zip(masks, colors, strict=True)):
        y = 24 * k
        cv2.rectangle(strip, (4, y + 4), (40, y + 20), tuple(int(c) for c in color), -1)
        text = f"segment {k + 1}: {','.join(str(int(c)) for c in color)} ({int(m.sum())} px)"
        cv2.putText(strip, text, (48, y + 17), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (235, 235, 235), 1, cv2.LINE_AA)
    return np.vstack([out, strip])


def _match_clusters(centers, marker_ab, max_dist, min_frac) -> np.ndarray:
    """Segment of each cluster centre (nearest marker's shading segment), -1 if none is near."""
    d = shading_distance(centers, marker_ab, min_frac)
    nearest = np.argmin(d, axis=1)
    ok = d[np.arange(len(centers)), nearest] <= max_dist
    return np.where(ok, nearest, -1).astype(np.intp)


def _shading_labels(cluster_segment, centers, n_seg, max_distance, min_frac) -> np.ndarray:
    """The (a, b) -> label table of the colour gate: each (a, b) is the segment whose cluster
    shading line (grey + t (centre - grey), ``t`` in ``[min_frac, MAX_SHADE]``) is nearest,
    if that line is within ``max_distance``; background (0) otherwise."""
    grid = np.stack(np.meshgrid(np.arange(256.0), np.arange(256.0), indexing="ij"),
                    axis=-1).reshape(-1, 2)
    best = np.full(len(grid), np.inf)
    label = np.zeros(len(grid), np.uint8)
    for c in np.flatnonzero(cluster_segment >= 0):
        d = shading_distance(grid, centers[c][None], min_frac)[:, 0]
        v = centers[c] - NEUTRAL_AB
        t = (grid - NEUTRAL_AB) @ v / max(float(v @ v), 1e-12)
        # beyond the centre the line goes on to MAX_SHADE times its chroma
        far = np.hypot(*(grid - NEUTRAL_AB - np.clip(t, 1.0, MAX_SHADE)[:, None] * v).T)
        d = np.where(t > 1.0, far, d)
        better = (d <= max_distance) & (d < best)
        best[better] = d[better]
        label[better] = cluster_segment[c] + 1
    return label.reshape(256, 256)


CHAIN_REACH = 1
"""Pixels [px] within which another piece of a segment's colour joins that segment's own piece
(``_keep_chain``): the gaps between a segment's disks seen edge-on."""


def _keep_chain(labels: np.ndarray, n_seg: int, reach: int = CHAIN_REACH) -> np.ndarray:
    """``labels`` with the pieces of a segment's colour that are not on the robot's chain made background.

    The robot is a chain: segment k's pixels form one piece that touches segment k - 1's. Per
    segment in chain order, of the 8-connected pieces of its label the one kept is the largest
    of those touching (one pixel apart) what was kept of the segment before it, or the largest
    of all when none does (segment 1, or a segment whose predecessor is hidden); other pieces
    stay when they come within ``reach`` pixels of it (disks seen edge-on; the segmenter passes
    ``CHAIN_REACH`` plus its ``connected_gap``). A marker-coloured
    object touching the robot next to another segment than its colour's thus goes, which the
    robot's blob (``_keep_connected``) cannot tell apart. Runs on the segments' bounding box;
    a segment in one piece costs one ``cv2.connectedComponents`` on its own bounding box.
    """
    box = _bbox((labels > 0).view(np.uint8), reach + 2)
    if box is None:
        return labels
    x0, y0, x1, y1 = box
    crop = labels[y0:y1, x0:x1]
    out, prev = None, None
    near = _structuring_element(3)
    for k in range(1, n_seg + 1):
        m = (crop == k).view(np.uint8)
        x, y, w, h = cv2.boundingRect(m)
        if w == 0:
            continue
        if cv2.connectedComponents(m[y:y + h, x:x + w], connectivity=8, ltype=cv2.CV_32S)[0] <= 2:
            prev = m          # one piece (counted on its own bounding box: the common case, cheap)
            continue
        n, comp, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8, ltype=cv2.CV_32S)
        areas = stats[1:, cv2.CC_STAT_AREA]
        touching = np.unique(comp[(cv2.dilate(prev, near) > 0) & (m > 0)]) if prev is not None else []
        pool = np.asarray([c for c in touching if c > 0], int)
        main = int(pool[np.argmax(areas[pool - 1])]) if pool.size else int(np.argmax(areas)) + 1
        dist = cv2.distanceTransform((comp != main).view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5)
        keep = np.zeros(n, bool)
        keep[np.unique(comp[dist <= reach])] = True
        keep[0] = False
        drop = (comp > 0) & ~keep[comp]
        if drop.any():
            out = labels.copy() if out is None else out
            out[y0:y1, x0:x1][drop] = 0
        prev = (m & keep[comp].view(np.uint8))
    return labels if out is None else out


def _keep_connected(labels: np.ndarray, gap: int) -> np.ndarray:
    """``labels`` with the segment pixels outside the robot's blob made background.

    Components are found on the mask of all segment pixels pooled over 2 x 2 blocks (a
    quarter of the pixels; parts one pixel apart count as touching): the robot is the
    largest 8-connected component. Another component stays when it comes within ``gap``
    pixels of it (Euclidean, ``cv2.distanceTransform`` on its bounding box grown by
    ``gap``), or when it shows a segment the largest one does not (the far side of an
    occluder); the rest go. Costs one small ``cv2.connectedComponents`` when there is a
    single blob.
    """
    h, w = labels.shape
    fg = cv2.threshold(labels, 0, 255, cv2.THRESH_BINARY)[1]      # 255 on segment pixels
    even = fg if not (h % 2 or w % 2) else cv2.copyMakeBorder(fg, 0, h % 2, 0, w % 2, cv2.BORDER_CONSTANT,
                                                              value=0)
    # the mean of a 2 x 2 block of 0 / 255 is > 0 when any pixel is set: a max-pooling
    small = cv2.resize(even, (even.shape[1] // 2, even.shape[0] // 2), interpolation=cv2.INTER_AREA)
    n, comp = cv2.connectedComponents(small, connectivity=8, ltype=cv2.CV_32S)
    if n <= 2:
        return labels
    xy = cv2.findNonZero(fg).reshape(-1, 2)  # ten times faster than np.nonzero
    xs, ys = xy[:, 0], xy[:, 1]
    ids = comp[ys // 2, xs // 2]
    main = int(np.argmax(np.bincount(ids, minlength=n)[1:])) + 1
    on = ids == main
    keep = np.zeros(n, bool)
    keep[main] = True
    values = labels[ys, xs]
    seen = np.zeros(256, bool)
    seen[values[on]] = True
    keep[np.unique(ids[~seen[values]])] = True      # a segment the robot's blob does not show
    if gap > 0:
        x0, y0 = max(int(xs[on].min()) - gap, 0), max(int(ys[on].min()) - gap, 0)
        x1, y1 = min(int(xs[on].max()) + gap + 1, w), min(int(ys[on].max()) + gap + 1, h)
        inside = (xs >= x0) & (xs < x1) & (ys >= y0) & (ys < y1)
        box = np.zeros((y1 - y0, x1 - x0), np.int32)   # component ids at full resolution
        box[ys[inside] - y0, xs[inside] - x0] = ids[inside]
        dist = cv2.distanceTransform((box != main).view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5)
        keep[np.unique(box[(dist <= gap) & (box > 0)])] = True
    drop = ~keep[ids]
    if not drop.any():
        return labels
    out = labels.copy()
    out[ys[drop], xs[drop]] = 0
    return out


SEGMENTER_OPTIONS = ("segment_clusters", "morphology", "kernel_size", "max_color_distance",
                     "min_chroma_fraction", "n_init", "random_state", "max_pixel_distance",
                     "connected_gap", "white_balance")
"""The ``ColorSegmenter`` parameters ``make_segmenter`` passes through ``segmenter_options``."""


def make_segmenter(n_segments: int, segment_colors=None, n_clusters=None,
                   segmenter_options=None) -> ColorSegmenter:
    """The (unfitted) ``ColorSegmenter`` of a robot: the one segmenter factory.

    ``StereoPipeline`` and ``snakelab.features`` both build their segmenter here, so a
    pipeline fitted on images and descriptors cached for a data set use the same one.

    Parameters
    ----------
    n_segments : int
        Number of segments, in ``[1, MAX_SEGMENTS]``.
    segment_colors : array_like, shape (n_segments, 3), or None
        BGR marker colours, proximal first; None: the robot's defaults
        (``snakelab.robot.DEFAULT_COLORS_BGR``), unless ``segment_clusters`` is given.
    n_clusters : int or None
        K-means clusters (None: ``n_segments + 2``).
    segmenter_options : dict or None
        Further ``ColorSegmenter`` arguments (``SEGMENTER_OPTIONS``: ``morphology``,
        ``segment_clusters`` for the paper's manual choice, ...).

    Returns
    -------
    ColorSegmenter
        Not fitted; call ``fit(image)`` on one frame.

    Raises
    ------
    TypeError
        If ``segmenter_options`` is not a dict or has an unknown key.
    ValueError
        If it repeats ``segment_colors`` / ``n_clusters``, the colours do not have
        one row per segment, or there are more segments than default colours.

    Examples
    --------
    >>> seg = make_segmenter(2, segmenter_options={"morphology": "open"})
    >>> seg.segment_colors, seg.morphology
    (((40, 40, 230), (40, 200, 40)), 'open')
    """
    n_segments = check_int_range(n_segments, "n_segments", 1, MAX_SEGMENTS)
    if segmenter_options is not None and not isinstance(segmenter_options, dict):
        raise TypeError(f"segmenter_options must be a dict or None, got "
                        f"{type(segmenter_options).__name__}")
    opts = dict(segmenter_options or {})
    for key, value in (("segment_colors", segment_colors), ("n_clusters", n_clusters)):
        if key in opts:
            raise ValueError(f"segmenter_options must not set {key!r}: it is a parameter of "
                             "its own" + ("" if value is None else f" (given as {value!r})"))
    unknown = sorted(set(opts) - set(SEGMENTER_OPTIONS))
    if unknown:
        raise TypeError(f"segmenter_options has unknown keys {unknown} (accepted: "
                        f"{', '.join(SEGMENTER_OPTIONS)})")
    colors = segment_colors
    if colors is None and "segment_clusters" not in opts:
        if n_segments > len(DEFAULT_COLORS_BGR):
            raise ValueError(f"give segment_colors for more than {len(DEFAULT_COLORS_BGR)} "
                             "segments")
        colors = DEFAULT_COLORS_BGR[:n_segments]
    if colors is not None:
        arr = np.asarray(colors)
        if arr.shape != (n_segments, 3):
            raise ValueError(f"segment_colors must have shape ({n_segments}, 3) (one BGR colour "
                             f"per segment), got {arr.shape}")
    clusters = opts.get("segment_clusters")
    if clusters is not None and not isinstance(clusters, (int, np.integer)) \
            and len(clusters) != n_segments:
        raise ValueError(f"segment_clusters must list {n_segments} segments, got {len(clusters)}")
    return ColorSegmenter(segment_colors=colors, n_clusters=n_clusters, **opts)


def mask_iou(pred, truth) -> np.ndarray:
    """Intersection over union of boolean masks.

    Parameters
    ----------
    pred, truth : array_like, shape (..., H, W), bool
        Masks of one shape.

    Returns
    -------
    numpy.ndarray, shape (...)
        IoU in ``[0, 1]``; two empty masks agree perfectly (1), NaN is never returned.

    Raises
    ------
    ValueError
        If the shapes differ or are not at least 2-D.

    Examples
    --------
    >>> a = np.zeros((4, 4), bool); a[:2] = True
    >>> b = np.zeros((4, 4), bool); b[1:3] = True
    >>> float(mask_iou(a, b))
    0.3333333333333333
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
    """IoU of the predicted masks against the true ones for stereo frames.

    Parameters
    ----------
    segmenter : ColorSegmenter
        Fitted.
    frames : iterable
        Objects with ``left``, ``right``, ``masks_left`` and ``masks_right`` (e.g.
        ``snakelab.render.StereoFrame``).

    Returns
    -------
    numpy.ndarray, shape (n, 2, n_seg)
        Axis 1 is (left, right).

    Raises
    ------
    ValueError
        If ``frames`` is empty.
    """
    out = []
    for f in frames:
        out.append([mask_iou(segmenter.masks(f.left), f.masks_left),
                    mask_iou(segmenter.masks(f.right), f.masks_right)])
    if not out:
        raise ValueError("frames must hold at least one stereo frame")
    return np.asarray(out)


MAX_PROFILE_DISTANCE = 1000
"""Largest ``max_distance`` of ``boundary_error_profile`` [px]."""


def boundary_error_profile(pred, truth, max_distance: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Where mask errors sit: false positives and negatives by distance to the true outline.

    Bin ``d`` holds errors whose distance (pixels, city-block) to the nearest pixel on
    the other side of the true outline is ``d + 1``, the last bin everything farther. A
    one-pixel-wide disagreement along the outline lands in bin 0.

    Parameters
    ----------
    pred, truth : array_like, shape (H, W), bool
        Predicted and true mask.
    max_distance : int
        Last bin, in ``[0, MAX_PROFILE_DISTANCE]``.

    Returns
    -------
    fp, fn : numpy.ndarray, shape (max_distance + 1,), int
        Pixel counts of false positives and false negatives per distance bin.

    Raises
    ------
    TypeError, ValueError
        On masks of different shapes or a bad ``max_distance``.

    Examples
    --------
    >>> truth = np.zeros((8, 8), bool); truth[2:6, 2:6] = True
    >>> pred = np.zeros((8, 8), bool); pred[2:6, 2:7] = True   # one column too many
    >>> [a.tolist() for a in boundary_error_profile(pred, truth, 2)]
    [[4, 0, 0], [0, 0, 0]]
    """
    pred = np.asarray(pred, dtype=bool)
    truth = np.asarray(truth, dtype=bool)
    if pred.shape != truth.shape or pred.ndim != 2:
        raise ValueError(f"pred and truth must be (H, W) boolean masks of one shape, "
                         f"got {pred.shape} and {truth.shape}")
    max_distance = check_int_range(max_distance, "max_distance", 0, MAX_PROFILE_DISTANCE)
    t = truth.view(np.uint8)
    inside = cv2.distanceTransform(t, cv2.DIST_L1, 3)       # to the nearest outside pixel
    outside = cv2.distanceTransform(1 - t, cv2.DIST_L1, 3)  # to the nearest inside pixel
    fp = np.minimum(outside[pred & ~truth].astype(np.intp) - 1, max_distance)
    fn = np.minimum(inside[~pred & truth].astype(np.intp) - 1, max_distance)
    n = max_distance + 1
    return np.bincount(fp, minlength=n), np.bincount(fn, minlength=n)
