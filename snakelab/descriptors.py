"""Shape descriptors of a segment's edge points: the paper's radial angle histogram and HoG.

Radial histogram (paper Sec. IV-B)
----------------------------------
Each edge point ``(x, y)`` of one segment in one camera votes for the angle
``a = atan2(y - c_y, x - c_x)`` about the centre ``c`` (the median of the points unless
given). Coordinates are image pixels, x to the right, y *down*: ``a = 0`` points right,
``a = +pi/2`` points down the image, so angles grow *clockwise on screen*. Bin ``i`` of
``n_bins`` covers ``[-pi + i w, -pi + (i + 1) w)`` with ``w = 2 pi / n_bins`` (3 deg at
120 bins); ``a = +pi`` falls in bin 0, the same ray as ``-pi``.

Each vote is spread over the neighbouring bins by a Gaussian of ``sigma`` bins centred
on the bin the vote falls in, truncated at ``+-ceil(3 sigma)`` bins, normalised so the
weights of one vote sum to 1 and wrapped around at +-180 deg (the histogram is cyclic).
This is a circular convolution of the hard histogram with that kernel, and is computed
so (``np.bincount`` then ``scipy.ndimage.convolve1d(mode="wrap")``); the per-vote
scatter form gives the same numbers (tested) and is also used for ``subbin=True``,
where each Gaussian is centred on the point's exact (fractional) bin position instead.
Raw counts, as in the paper: a histogram of ``n`` points sums to ``n``. Points exactly
at the centre have no angle; they are dropped (and so do not count towards the sum).

Default ``sigma = 1`` bin (3 deg; the paper gives no value): a centre error of ``e`` px
moves the angle of an edge point at radius ``r`` px by at most ``e / r`` rad, about 0.6 bin
per pixel at the 20-40 px radii of a segment's outline in the default 640x480 views (a
segment there is about 75 x 20 px). A Gaussian of one bin absorbs shifts of that order
(a vote that moves by one bin changes its bins by ~40 % instead of 100 %), while its full
width at half maximum (2.4 bins = 7 deg) keeps the descriptor as sharp as the paper asks
("densely binned so that small changes in shape are captured"). Notebook 04 measures the
trade-off: most of the stability is gained by sigma = 1, larger sigma blurs shape and
noise alike.

The stereo descriptor of a segment is its left histogram followed by its right one
(240-D at 120 bins); a segment without edge points in either camera gives all NaN.

HoG alternative (paper Sec. V-D)
--------------------------------
``skimage.feature.hog`` (OpenCV 5 has no ``HOGDescriptor``; see environment.txt) on the
gray image of each segment's region: the square box around the segment's mask (plus a
margin) resized to a fixed window, so the descriptor length does not depend on the
segment's size; gradient-magnitude votes into orientation bins; left + right concatenated.

Stability study (paper Sec. V-C)
--------------------------------
``descriptor_stability`` adds Gaussian noise to the median centre and measures the
percent difference, eqs. (18)-(19), of the noisy histogram to the reference one. Eq. (19)
divides by ``H_ref(i)``, which is zero (or a tiny Gaussian tail) in bins no edge point
reaches; by default the denominator is floored at one vote (``empty="floor"``,
``floor=1``: a bin difference is measured relative to at least one edge pixel), the
alternative ``empty="exclude"`` leaves bins with ``H_ref(i) < floor`` out of the mean.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache
from types import MappingProxyType

import cv2
import numpy as np
from scipy import ndimage

from ._checks import (
    as_float_array,
    as_generator,
    check_int_range,
    check_number_range,
    check_positive_int,
)
from ._registry import Registry
from .segmentation import SegmentEdges

__all__ = [
    "DESCRIPTORS", "Descriptor", "StereoSegments", "descriptor_names", "get_descriptor", "register_descriptor",
    "DEFAULT_N_BINS", "DEFAULT_NOISE_LEVELS", "DEFAULT_SIGMA", "HOG_DEFAULTS", "HOG_LIMITS",
    "MAX_N_BINS", "MAX_NOISE_LEVELS", "MAX_TRIALS", "PAPER_STABILITY", "StereoDescription", "bin_centers",
    "bin_edges", "check_hog_options", "check_n_bins", "check_radial_options", "check_sigma",
    "describe_stereo", "descriptor_stability", "frame_descriptors", "frame_hog_descriptors",
    "gaussian_kernel", "hog_descriptor", "hog_length", "hog_stereo_descriptor",
    "image_descriptors", "percent_difference", "point_angles", "radial_histogram",
    "relative_change", "segment_window", "stereo_descriptor",
]

DEFAULT_N_BINS = 120
"""Bins per camera (every 3 deg), as in the paper."""

DEFAULT_SIGMA = 1.0
"""Gaussian vote spread in bins (see the module docstring for the choice)."""

MAX_N_BINS = 3600
"""Most bins per camera (0.1 deg each): finer than any edge pixel's angle is known."""

MAX_TRIALS = 100_000
"""Most noisy centres per level in the stability study (the paper uses 400)."""

DEFAULT_NOISE_LEVELS = (0.1, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0)
"""Centre-noise standard deviations [px] of the stability study (0.1 to 8 px, Sec. V-C)."""

PAPER_STABILITY = MappingProxyType({"pd_0.5px": 4.3, "pd_2px": 12.8, "slope": 5.2, "n_trials": 400})
"""The paper's stability figures (Sec. V-C): percent differences [%] and slope [%/px]
(read-only; ``dict(PAPER_STABILITY)`` for a copy to edit or store as JSON)."""

HOG_DEFAULTS = MappingProxyType({"window": 64, "orientations": 9, "pixels_per_cell": 16,
                                 "cells_per_block": 2, "margin": 0.1})
"""HoG parameters: 64x64 window, 4x4 cells of 16 px, 2x2 blocks, 9 orientations,
i.e. 3*3*2*2*9 = 324 values per camera (648 stereo), the order of the 240-D radial one
(read-only; ``check_hog_options`` returns a plain dict of them)."""

HOG_LIMITS = MappingProxyType({"window": (8, 512), "orientations": (1, 180),
                               "pixels_per_cell": (2, 512), "cells_per_block": (1, 256),
                               "margin": (0.0, 10.0)})
"""Accepted range of each HoG option (a window of 512 px is larger than a whole segment
region at 640 x 480; a margin of 10 box sides already shows mostly background); read-only."""

_STABILITY_CHUNK = 2_000_000  # (centres x points) per batch of the stability study


# ---------------------------------------------------------------- argument checks

def _check_points(points, name: str) -> np.ndarray:
    pts = as_float_array(points, name)
    if pts.size == 0:
        return pts.reshape(0, 2)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"{name} must have shape (n, 2) (pixel x, y), got {pts.shape}")
    return pts


def check_n_bins(n_bins) -> int:
    """Validate the number of angular bins per camera.

    Parameters
    ----------
    n_bins : int
        In ``[2, MAX_N_BINS]``.

    Returns
    -------
    int
        ``n_bins``.

    Raises
    ------
    TypeError
        If it is not an integer.
    ValueError
        If it is out of range.

    Examples
    --------
    >>> check_n_bins(120)
    120
    """
    return check_int_range(n_bins, "n_bins", 2, MAX_N_BINS)


def check_sigma(sigma, n_bins=None) -> float:
    """Validate the Gaussian vote spread [bins].

    Wrapped on the circle of ``n_bins`` bins, a Gaussian of ``sigma = n_bins / 2``
    damps the first harmonic of any shape by ``exp(-2 pi^2 sigma^2 / n_bins^2) < 0.01``:
    wider, the histogram is flat whatever the segment, while the kernel's length keeps
    growing with ``sigma`` (``sigma=1e9`` would ask for 45 GiB).

    Parameters
    ----------
    sigma : float
        In ``[0, n_bins / 2]`` (``[0, MAX_N_BINS / 2]`` when ``n_bins`` is None).
    n_bins : int or None
        The histogram's bins.

    Returns
    -------
    float
        ``sigma``.

    Raises
    ------
    TypeError
        If it is not a real number.
    ValueError
        If it is out of range (the message gives the range).

    Examples
    --------
    >>> check_sigma(1.0, 120)
    1.0
    """
    hi = (MAX_N_BINS if n_bins is None else check_n_bins(n_bins)) / 2
    if isinstance(sigma, (bool, complex, np.bool_, np.complexfloating)):
        raise TypeError(f"sigma must be a number of bins in [0, {hi:g}], got {sigma!r}")
    try:
        s = float(sigma)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"sigma must be a number of bins in [0, {hi:g}], got {sigma!r}") from exc
    if not np.isfinite(s) or not 0 <= s <= hi:
        raise ValueError(f"sigma must be a finite number of bins in [0, {hi:g}] (n_bins / 2: "
                         f"wider, the histogram is flat), got {sigma!r}")
    return s


def _check_flag(value, name: str) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def check_radial_options(n_bins=DEFAULT_N_BINS, sigma=DEFAULT_SIGMA, normalize=False,
                         subbin=False, min_points=1) -> dict:
    """Validate the radial-descriptor options together.

    Parameters
    ----------
    n_bins : int
        Bins per camera, in ``[2, MAX_N_BINS]``.
    sigma : float
        Gaussian vote spread [bins], in ``[0, n_bins / 2]``.
    normalize : bool
        Divide each histogram by its total (default: raw counts).
    subbin : bool
        Centre each vote's Gaussian on the point's exact angle, not on its bin.
    min_points : int
        Fewest edge points (``>= 1``) for a camera to see a segment.

    Returns
    -------
    dict
        ``{"n_bins", "sigma", "normalize", "subbin", "min_points"}`` with checked values.

    Raises
    ------
    TypeError, ValueError
        Naming the argument and its accepted range.

    Examples
    --------
    >>> check_radial_options(n_bins=60)["sigma"]
    1.0
    """
    n_bins = check_n_bins(n_bins)
    return {"n_bins": n_bins, "sigma": check_sigma(sigma, n_bins),
            "normalize": _check_flag(normalize, "normalize"),
            "subbin": _check_flag(subbin, "subbin"),
            "min_points": check_positive_int(min_points, "min_points")}


def check_hog_options(hog_options=None) -> dict:
    """Validate HoG options and fill in the defaults.

    Parameters
    ----------
    hog_options : dict or Mapping or None
        Any of ``HOG_DEFAULTS`` (``window``, ``orientations``, ``pixels_per_cell``,
        ``cells_per_block``, ``margin``; ranges in ``HOG_LIMITS``) and ``masked``.

    Returns
    -------
    dict
        Every option, checked.

    Raises
    ------
    TypeError
        If ``hog_options`` is not a mapping or a value has the wrong type.
    ValueError
        On an unknown key, a value out of range, or a window too small for one block.

    Examples
    --------
    >>> check_hog_options({"window": 32, "pixels_per_cell": 8})["cells_per_block"]
    2
    """
    if hog_options is not None and not isinstance(hog_options, Mapping):
        raise TypeError(f"hog_options must be a dict or None, got {type(hog_options).__name__}")
    opts = {**HOG_DEFAULTS, "masked": False, **(hog_options or {})}
    unknown = set(opts) - set(HOG_DEFAULTS) - {"masked"}
    if unknown:
        raise ValueError(f"hog_options accepts {sorted(HOG_DEFAULTS) + ['masked']}, "
                         f"got unknown {sorted(unknown)}")
    for name in ("window", "orientations", "pixels_per_cell", "cells_per_block"):
        opts[name] = check_int_range(opts[name], name, *HOG_LIMITS[name])
    opts["margin"] = check_number_range(opts["margin"], "margin", *HOG_LIMITS["margin"],
                                          "(fraction of the box side)")
    opts["masked"] = _check_flag(opts["masked"], "masked")
    hog_length(opts["window"], opts["orientations"], opts["pixels_per_cell"],
               opts["cells_per_block"])
    return opts


# ---------------------------------------------------------------- the radial histogram

@lru_cache(maxsize=64)
def gaussian_kernel(sigma: float) -> np.ndarray:
    """Vote weights of the Gaussian spread, at bin offsets ``-r..r``, ``r = ceil(3 sigma)``.

    Parameters
    ----------
    sigma : float
        Spread [bins], in ``[0, MAX_N_BINS / 2]``; 0 gives ``[1.0]`` (hard binning).

    Returns
    -------
    numpy.ndarray, shape (2 r + 1,)
        Weights summing to 1 (read-only).

    Raises
    ------
    TypeError, ValueError
        As ``check_sigma``.

    Examples
    --------
    >>> gaussian_kernel(0.5).round(3).tolist()
    [0.0, 0.106, 0.787, 0.106, 0.0]
    """
    sigma = check_sigma(sigma)
    if sigma == 0:
        k = np.ones(1)
    else:
        r = int(np.ceil(3 * sigma))
        d = np.arange(-r, r + 1)
        k = np.exp(-0.5 * (d / sigma) ** 2)
        k /= k.sum()
    k.setflags(write=False)
    return k


def point_angles(points, center) -> np.ndarray:
    """Angles of ``points`` about ``center``, image convention (clockwise on screen).

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Pixels ``(x, y)``, y down.
    center : array_like, shape (..., 2)
        One centre, or a batch of them.

    Returns
    -------
    numpy.ndarray, shape (..., n)
        ``atan2(y - c_y, x - c_x)`` in ``[-pi, pi]`` [rad].

    Raises
    ------
    TypeError, ValueError
        On non-numeric, non-finite or malformed input.

    Examples
    --------
    >>> point_angles([[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0])  # right, then down
    array([0.        , 1.57079633])
    """
    pts = _check_points(points, "points")
    c = as_float_array(center, "center")[..., None, :]
    return np.arctan2(pts[:, 1] - c[..., 1], pts[:, 0] - c[..., 0])


def bin_edges(n_bins: int = DEFAULT_N_BINS) -> np.ndarray:
    """The bin boundaries of the radial histogram.

    Parameters
    ----------
    n_bins : int
        Bins over 360 deg, in ``[2, MAX_N_BINS]``.

    Returns
    -------
    numpy.ndarray, shape (n_bins + 1,)
        From ``-pi`` to ``pi`` [rad].

    Raises
    ------
    TypeError, ValueError
        As ``check_n_bins``.

    Examples
    --------
    >>> np.degrees(bin_edges(4))
    array([-180.,  -90.,    0.,   90.,  180.])
    """
    return np.linspace(-np.pi, np.pi, check_n_bins(n_bins) + 1)


def bin_centers(n_bins: int = DEFAULT_N_BINS) -> np.ndarray:
    """The bin centres of the radial histogram.

    Parameters
    ----------
    n_bins : int
        Bins over 360 deg, in ``[2, MAX_N_BINS]``.

    Returns
    -------
    numpy.ndarray, shape (n_bins,)
        Centres [rad].

    Raises
    ------
    TypeError, ValueError
        As ``check_n_bins``.

    Examples
    --------
    >>> np.degrees(bin_centers(4))
    array([-135.,  -45.,   45.,  135.])
    """
    e = bin_edges(n_bins)
    return 0.5 * (e[:-1] + e[1:])


def _positions(points: np.ndarray, center: np.ndarray, n_bins: int):
    """Fractional bin positions ``(T, n)`` of every point for each of ``T`` centres, and validity."""
    dx = points[:, 0] - center[:, None, 0]
    dy = points[:, 1] - center[:, None, 1]
    valid = (dx != 0) | (dy != 0)
    u = (np.arctan2(dy, dx) + np.pi) * (n_bins / (2 * np.pi))  # in [0, n_bins]
    return u, valid


def _hist_convolve(points, center, n_bins, sigma):
    """Hard histogram per centre, then circular convolution with the Gaussian kernel."""
    u, valid = _positions(points, center, n_bins)
    idx = np.floor(u).astype(np.intp) % n_bins
    t = center.shape[0]
    flat = (idx + n_bins * np.arange(t)[:, None])[valid]
    hard = np.bincount(flat, minlength=t * n_bins).astype(np.float64).reshape(t, n_bins)
    if sigma == 0:
        return hard
    return ndimage.convolve1d(hard, gaussian_kernel(sigma), axis=-1, mode="wrap")


def _hist_scatter(points, center, n_bins, sigma, subbin=False):
    """Every vote scattered onto its ``2r + 1`` wrapped neighbour bins (np.bincount)."""
    u, valid = _positions(points, center, n_bins)
    t = center.shape[0]
    if sigma == 0:
        base = np.floor(u).astype(np.intp)
        offsets = np.zeros(1, dtype=np.intp)
        w = np.ones(u.shape + (1,))
    elif subbin:
        # Gaussian centred on the exact position (bin j's centre sits at j + 0.5), lowered
        # by its value at the cut-off radius R so every weight is continuous in u.
        r = int(np.ceil(3 * sigma))
        cut = np.exp(-0.5 * ((r + 0.5) / sigma) ** 2)
        base = np.floor(u - 0.5).astype(np.intp)
        offsets = np.arange(-r, r + 2)
        d = (base[..., None] + offsets + 0.5) - u[..., None]
        w = np.maximum(np.exp(-0.5 * (d / sigma) ** 2) - cut, 0.0)
        w /= w.sum(axis=-1, keepdims=True)
    else:
        k = gaussian_kernel(sigma)
        r = (k.size - 1) // 2
        base = np.floor(u).astype(np.intp)
        offsets = np.arange(-r, r + 1)
        w = np.broadcast_to(k, u.shape + k.shape)
    idx = (base[..., None] + offsets) % n_bins + n_bins * np.arange(t)[:, None, None]
    w = np.where(valid[..., None], w, 0.0)
    return np.bincount(idx.ravel(), weights=w.ravel(), minlength=t * n_bins).reshape(t, n_bins)


def radial_histogram(points, n_bins: int = DEFAULT_N_BINS, sigma: float = DEFAULT_SIGMA,
                     center=None, normalize: bool = False, subbin: bool = False) -> np.ndarray:
    """Gaussian-smoothed histogram of the angles of ``points`` about their centre (Sec. IV-B).

    See the module docstring for the angle convention and the points at the centre.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Pixel coordinates ``(x, y)`` of one segment's edge points; an empty set gives a
        zero histogram.
    n_bins : int
        Angular bins over 360 deg (120 in the paper), in ``[2, MAX_N_BINS]``.
    sigma : float
        Standard deviation of the Gaussian vote spread [bins] (0: hard binning), in
        ``[0, n_bins / 2]``.
    center : array_like, shape (2,) or (..., 2), optional
        Centre ``(x, y)``, or a batch of centres (one histogram each); default: the
        per-coordinate median of the points.
    normalize : bool
        Divide by the total so the histogram sums to 1 (default: raw counts).
    subbin : bool
        Centre each vote's Gaussian on the point's exact angle rather than on its bin,
        so the histogram is continuous in the points and the centre (not the paper's
        formulation); the Gaussian is lowered by its value at the cut-off
        ``ceil(3 sigma) + 0.5`` bins so the weights reach zero there continuously.

    Returns
    -------
    numpy.ndarray, shape (n_bins,) or (..., n_bins), float64
        The histogram(s).

    Raises
    ------
    TypeError, ValueError
        Naming the bad argument (points, n_bins, sigma, center) and the accepted range.

    Examples
    --------
    >>> a = np.radians([10.0, 100.0, 190.0, 280.0])
    >>> h = radial_histogram(np.c_[np.cos(a), np.sin(a)], n_bins=4, sigma=0, center=[0, 0])
    >>> h
    array([1., 1., 1., 1.])
    """
    pts = _check_points(points, "points")
    opts = check_radial_options(n_bins, sigma, normalize, subbin)
    n_bins, sigma = opts["n_bins"], opts["sigma"]
    if center is None:
        c = np.median(pts, axis=0) if len(pts) else np.zeros(2)
    else:
        c = as_float_array(center, "center")
        if c.ndim == 0 or c.shape[-1] != 2:
            raise ValueError(f"center must have shape (2,) or (..., 2) (pixel x, y), got {c.shape}")
    batch = c.shape[:-1]
    c2 = c.reshape(-1, 2)
    if sigma > 0 and subbin:
        h = _hist_scatter(pts, c2, n_bins, sigma, subbin=True)
    else:
        h = _hist_convolve(pts, c2, n_bins, sigma)
    if normalize:
        total = h.sum(axis=-1, keepdims=True)
        h = np.divide(h, total, out=np.zeros_like(h), where=total > 0)
    return h.reshape(batch + (n_bins,))


def stereo_descriptor(points_left, points_right, n_bins: int = DEFAULT_N_BINS,
                      sigma: float = DEFAULT_SIGMA, normalize: bool = False,
                      subbin: bool = False, min_points: int = 1) -> np.ndarray:
    """One segment's stereo descriptor ``[H_L, H_R]`` (Sec. IV-B).

    Each side is a ``radial_histogram`` about its own median centre.

    Parameters
    ----------
    points_left, points_right : array_like, shape (n, 2)
        The segment's edge pixels in each camera.
    n_bins : int
        Angular bins per camera over 360 deg (120 in the paper), in ``[2, MAX_N_BINS]``.
    sigma : float
        Standard deviation of the Gaussian vote spread [bins] (0: hard binning), in
        ``[0, n_bins / 2]``.
    normalize : bool
        Divide each camera's histogram by its total so it sums to 1 (default: raw counts).
    subbin : bool
        Centre each vote's Gaussian on the point's exact angle rather than on its bin
        (see ``radial_histogram``).
    min_points : int
        If either camera has fewer edge points (``>= 1``), the segment is invisible.

    Returns
    -------
    numpy.ndarray, shape (2 n_bins,)
        The descriptor; all NaN if invisible.

    Raises
    ------
    TypeError, ValueError
        As ``check_radial_options`` and for malformed points.

    Examples
    --------
    >>> stereo_descriptor([[1.0, 0.0]], [], n_bins=4).tolist()
    [nan, nan, nan, nan, nan, nan, nan, nan]
    """
    pl = _check_points(points_left, "points_left")
    pr = _check_points(points_right, "points_right")
    opts = check_radial_options(n_bins, sigma, normalize, subbin, min_points)
    min_points = opts.pop("min_points")
    if len(pl) < min_points or len(pr) < min_points:
        return np.full(2 * opts["n_bins"], np.nan)
    return np.concatenate([radial_histogram(pl, **opts), radial_histogram(pr, **opts)])


def frame_descriptors(edges_left, edges_right, n_bins: int = DEFAULT_N_BINS,
                      sigma: float = DEFAULT_SIGMA, normalize: bool = False,
                      subbin: bool = False, min_points: int = 1) -> np.ndarray:
    """All segments' stereo descriptors of one frame from their edge points.

    Parameters
    ----------
    edges_left, edges_right : sequence of array_like
        One ``(n_k, 2)`` edge-point array per segment (as ``ColorSegmenter.edge_points``
        or ``sobel_edge_points`` of ground-truth masks give them).
    n_bins : int
        Angular bins per camera over 360 deg (120 in the paper), in ``[2, MAX_N_BINS]``.
    sigma : float
        Standard deviation of the Gaussian vote spread [bins] (0: hard binning), in
        ``[0, n_bins / 2]``.
    normalize : bool
        Divide each camera's histogram by its total so it sums to 1 (default: raw counts).
    subbin : bool
        Centre each vote's Gaussian on the point's exact angle rather than on its bin
        (see ``radial_histogram``).
    min_points : int
        Fewest edge points (``>= 1``) in each camera for a segment to be visible; with
        fewer in either camera its row is NaN.

    Returns
    -------
    numpy.ndarray, shape (n_seg, 2 n_bins)
        Rows of invisible segments are NaN.

    Raises
    ------
    TypeError, ValueError
        If the two lists differ in length, are empty, or an option is bad.

    Examples
    --------
    >>> frame_descriptors([[[1.0, 0.0]], []], [[[0.0, 1.0]], [[2.0, 2.0]]], n_bins=4).shape
    (2, 8)
    """
    if len(edges_left) != len(edges_right):
        raise ValueError("edges_left and edges_right must list the same number of segments, "
                         f"got {len(edges_left)} and {len(edges_right)}")
    if len(edges_left) == 0:
        raise ValueError("edges_left must list at least one segment's edge points")
    opts = check_radial_options(n_bins, sigma, normalize, subbin, min_points)
    return np.stack([stereo_descriptor(pl, pr, **opts)
                     for pl, pr in zip(edges_left, edges_right, strict=True)])


@dataclass(frozen=True, eq=False)
class StereoDescription:
    """One stereo pair as the pipeline sees it: descriptors and what they were made from.

    Made by ``describe_stereo``.

    Parameters
    ----------
    descriptors : numpy.ndarray, shape (n_seg, 2 n_bins)
        Stereo radial descriptors; NaN rows: not visible (too few edge points, or a mask
        smaller than ``min_area``, in either camera).
    left, right : snakelab.segmentation.SegmentEdges
        Edge points and mask areas of every segment in each image.

    Examples
    --------
    >>> e = SegmentEdges((np.array([[1.0, 0.0], [0.0, 1.0]]),), np.array([5]))
    >>> d = StereoDescription(np.zeros((1, 8)), e, e)
    >>> d.visible.tolist(), d.n_segments
    ([True], 1)
    """

    descriptors: np.ndarray
    left: SegmentEdges
    right: SegmentEdges

    @property
    def n_segments(self) -> int:
        """Number of segments (int)."""
        return self.descriptors.shape[0]

    @property
    def visible(self) -> np.ndarray:
        """``(n_seg,)`` bool: the segment has a descriptor (seen in both cameras)."""
        return np.all(np.isfinite(self.descriptors), axis=1)


def _check_min_area(min_area, n_seg: int) -> np.ndarray:
    try:
        arr = np.broadcast_to(as_float_array(min_area, "min_area"), (2, n_seg))
    except ValueError as exc:
        if "min_area must" in str(exc):
            raise
        raise ValueError(f"min_area must be a pixel count, or one per camera and segment "
                         f"(2, {n_seg}), got shape {np.shape(min_area)}") from None
    if np.any(arr < 0):
        raise ValueError("min_area must be >= 0 pixels")
    return arr


def describe_stereo(left, right, segmenter, *, descriptor: str = "radial", region=None, min_area=0,
                    **options) -> StereoDescription:
    """From a stereo image pair to every segment's descriptor: the one path.

    ``StereoPipeline`` (fit, predict, descriptors) and ``snakelab.features`` all go
    through here: the segmenter's ``segment_edges`` in each image (optionally inside
    ``region``), the visibility test (mask area in both cameras), then the registered
    ``descriptor`` (``get_descriptor``) of the segments, which also decides a segment
    with too few edge points not visible.

    Parameters
    ----------
    left, right : numpy.ndarray, shape (H, W, 3), uint8
        BGR images of the size the segmenter was fitted on.
    segmenter : snakelab.segmentation.ColorSegmenter
        Fitted (anything with ``segment_edges(image, region)`` returning
        ``SegmentEdges``, and ``masks(image)`` for a descriptor that needs masks).
    descriptor : str
        A registered descriptor's name (``descriptor_names()``): ``"radial"`` (the paper's
        radial histogram, Sec. IV-B) or ``"hog"`` (Sec. V-D), or one of your own.
    region : sequence of 4 int, optional
        ``(x0, y0, x1, y1)`` half-open: only that window of both images is labelled.
    min_area : float or array_like, shape (2, n_seg)
        Smallest mask area [px] for a camera to see a segment (row 0: left, row 1:
        right); a smaller fragment (e.g. an anti-aliased rim) counts as not visible.
    **options
        The descriptor's options, checked by its ``check_options`` (radial: ``n_bins``,
        ``sigma``, ``normalize``, ``subbin``, ``min_points``; see ``check_radial_options``).

    Returns
    -------
    StereoDescription
        Descriptors (NaN rows: not visible) and the edges they came from.

    Raises
    ------
    TypeError, ValueError
        On bad images, region, descriptor name or options.

    Examples
    --------
    >>> import cv2
    >>> from snakelab.segmentation import ColorSegmenter
    >>> rng = np.random.default_rng(0)
    >>> image = rng.integers(110, 130, (60, 80, 3)).astype(np.uint8)
    >>> _ = cv2.rectangle(image, (10, 10), (29, 49), (40, 40, 230), -1)
    >>> seg = ColorSegmenter(segment_colors=[(40, 40, 230)]).fit(image)
    >>> d = describe_stereo(image, image, seg)
    >>> d.descriptors.shape, d.left.areas.tolist()
    ((1, 240), [800])
    >>> bool(describe_stereo(image, image, seg, min_area=801).visible[0])
    False
    >>> describe_stereo(image, image, seg, descriptor="hog").descriptors.shape
    (1, 648)
    """
    entry = get_descriptor(descriptor)
    opts = entry.check_options(**options)
    el = segmenter.segment_edges(left, region)
    er = segmenter.segment_edges(right, region)
    if el.n_segments != er.n_segments:
        raise ValueError(f"the segmenter gave {el.n_segments} segments for left and "
                         f"{er.n_segments} for right")
    area = _check_min_area(min_area, el.n_segments)
    empty = np.empty((0, 2))
    pl = [p if a >= m else empty for p, a, m in zip(el.points, el.areas, area[0], strict=True)]
    pr = [p if a >= m else empty for p, a, m in zip(er.points, er.areas, area[1], strict=True)]
    masks = (segmenter.masks(left), segmenter.masks(right)) if entry.needs_masks else (None, None)
    segments = StereoSegments(left, right, pl, pr, *masks)
    return StereoDescription(entry.describe(segments, opts), el, er)


def image_descriptors(left, right, segmenter, n_bins: int = DEFAULT_N_BINS,
                      sigma: float = DEFAULT_SIGMA, normalize: bool = False,
                      subbin: bool = False, min_points: int = 1, *, region=None,
                      min_area=0) -> np.ndarray:
    """Every segment's descriptor of a stereo pair: ``describe_stereo(...).descriptors``.

    Parameters
    ----------
    left, right : numpy.ndarray, shape (H, W, 3), uint8
        BGR images of the size the segmenter was fitted on.
    segmenter : snakelab.segmentation.ColorSegmenter
        Fitted (anything with ``segment_edges(image, region)`` returning
        ``SegmentEdges``).
    n_bins : int
        Angular bins per camera over 360 deg (120 in the paper), in ``[2, MAX_N_BINS]``.
    sigma : float
        Standard deviation of the Gaussian vote spread [bins] (0: hard binning), in
        ``[0, n_bins / 2]``.
    normalize : bool
        Divide each camera's histogram by its total so it sums to 1 (default: raw counts).
    subbin : bool
        Centre each vote's Gaussian on the point's exact angle rather than on its bin
        (see ``radial_histogram``).
    min_points : int
        Fewest edge points (``>= 1``) in each camera for a segment to be visible; with
        fewer in either camera its row is NaN.
    region : sequence of 4 int, optional
        ``(x0, y0, x1, y1)`` half-open: only that window of both images is labelled.
    min_area : float or array_like, shape (2, n_seg)
        Smallest mask area [px] for a camera to see a segment (row 0: left, row 1:
        right).

    Returns
    -------
    numpy.ndarray, shape (n_seg, 2 n_bins)
        NaN rows: not visible.

    Raises
    ------
    TypeError, ValueError
        As ``describe_stereo``.

    Examples
    --------
    >>> import cv2
    >>> from snakelab.segmentation import ColorSegmenter
    >>> image = np.random.default_rng(0).integers(110, 130, (60, 80, 3)).astype(np.uint8)
    >>> _ = cv2.rectangle(image, (10, 10), (29, 49), (40, 40, 230), -1)
    >>> seg = ColorSegmenter(segment_colors=[(40, 40, 230)]).fit(image)
    >>> image_descriptors(image, image, seg, n_bins=60).shape
    (1, 120)
    """
    return describe_stereo(left, right, segmenter, descriptor="radial", region=region,
                           min_area=min_area, n_bins=n_bins, sigma=sigma, normalize=normalize,
                           subbin=subbin, min_points=min_points).descriptors


# ---------------------------------------------------------------- HoG (Sec. V-D)

def _gray(image, name: str) -> np.ndarray:
    img = np.asarray(image)
    if img.dtype != np.uint8:
        raise TypeError(f"{name} must be a uint8 image, got dtype {img.dtype}")
    if img.ndim == 3 and img.shape[2] == 3:
        return cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_BGR2GRAY)
    if img.ndim == 2:
        return img
    raise ValueError(f"{name} must be (H, W, 3) BGR or (H, W) gray, got shape {img.shape}")


def segment_window(image, mask, window: int = HOG_DEFAULTS["window"],
                   margin: float = HOG_DEFAULTS["margin"], masked: bool = False):
    """The gray square patch of a segment's region, resized to ``window x window``.

    The region is the square around the bounding box of ``mask`` (side: the longer box
    side times ``1 + 2 margin``), so the segment is not distorted; parts outside the
    image are filled by edge replication.

    Parameters
    ----------
    image : numpy.ndarray, shape (H, W, 3) or (H, W), uint8
        BGR or gray image.
    mask : array_like, shape (H, W), bool
        The segment's pixels.
    window : int
        Output side [px], in ``HOG_LIMITS["window"]``.
    margin : float
        Extra border, as a fraction of the box side, in ``HOG_LIMITS["margin"]``.
    masked : bool
        Zero the pixels outside the mask.

    Returns
    -------
    numpy.ndarray, shape (window, window), uint8, or None
        The patch; None if the mask is empty.

    Raises
    ------
    TypeError, ValueError
        On a bad image, mask or option.

    Examples
    --------
    >>> img = np.zeros((40, 40), np.uint8)
    >>> m = np.zeros((40, 40), bool); m[10:20, 5:30] = True
    >>> segment_window(img, m, window=16).shape
    (16, 16)
    """
    gray = _gray(image, "image")
    m = np.asarray(mask)
    if m.shape != gray.shape:
        raise ValueError(f"mask must have the image's shape {gray.shape}, got {m.shape}")
    window = check_int_range(window, "window", *HOG_LIMITS["window"])
    margin = check_number_range(margin, "margin", *HOG_LIMITS["margin"],
                                  "(fraction of the box side)")
    m = m.astype(bool)
    if not m.any():
        return None
    x, y, w, h = cv2.boundingRect(m.astype(np.uint8))
    side = max(int(np.ceil(max(w, h) * (1 + 2 * margin))), 2)
    x0 = x + w // 2 - side // 2
    y0 = y + h // 2 - side // 2
    src = np.where(m, gray, 0).astype(np.uint8) if masked else gray
    H, W = gray.shape
    pad = max(0, -x0, -y0, x0 + side - W, y0 + side - H)
    if pad:
        src = cv2.copyMakeBorder(src, pad, pad, pad, pad, cv2.BORDER_REPLICATE)
    patch = src[y0 + pad:y0 + pad + side, x0 + pad:x0 + pad + side]
    interp = cv2.INTER_AREA if side > window else cv2.INTER_LINEAR
    return cv2.resize(np.ascontiguousarray(patch), (window, window), interpolation=interp)


def hog_length(window: int = HOG_DEFAULTS["window"],
               orientations: int = HOG_DEFAULTS["orientations"],
               pixels_per_cell: int = HOG_DEFAULTS["pixels_per_cell"],
               cells_per_block: int = HOG_DEFAULTS["cells_per_block"]) -> int:
    """Length of one camera's HoG descriptor for these parameters.

    Parameters
    ----------
    window : int
        Side [px] of the square patch the segment's region is resized to, in
        ``HOG_LIMITS["window"]``.
    orientations : int
        Orientation bins of the gradient histograms, in ``HOG_LIMITS["orientations"]``.
    pixels_per_cell : int
        Side [px] of a square cell, in ``HOG_LIMITS["pixels_per_cell"]``.
    cells_per_block : int
        Side [cells] of a square normalisation block, in ``HOG_LIMITS["cells_per_block"]``.

    Returns
    -------
    int
        ``blocks^2 * cells_per_block^2 * orientations``.

    Raises
    ------
    TypeError, ValueError
        On a value out of range, or a window too small for one block.

    Examples
    --------
    >>> hog_length()
    324
    """
    window = check_int_range(window, "window", *HOG_LIMITS["window"])
    for name, v in (("orientations", orientations), ("pixels_per_cell", pixels_per_cell),
                    ("cells_per_block", cells_per_block)):
        check_int_range(v, name, *HOG_LIMITS[name])
    cells = window // pixels_per_cell
    blocks = cells - cells_per_block + 1
    if blocks < 1:
        raise ValueError(f"window ({window} px) must hold at least cells_per_block "
                         f"({cells_per_block}) cells of pixels_per_cell ({pixels_per_cell}) px")
    return blocks * blocks * cells_per_block * cells_per_block * orientations


def hog_descriptor(image, mask, window: int = HOG_DEFAULTS["window"],
                   orientations: int = HOG_DEFAULTS["orientations"],
                   pixels_per_cell: int = HOG_DEFAULTS["pixels_per_cell"],
                   cells_per_block: int = HOG_DEFAULTS["cells_per_block"],
                   margin: float = HOG_DEFAULTS["margin"], masked: bool = False,
                   visualize: bool = False):
    """HoG of one segment's region in one camera (Sec. V-D).

    ``skimage.feature.hog`` with gradient-magnitude votes and L2-Hys block normalisation
    on ``segment_window(image, mask, window, margin, masked)``.

    Parameters
    ----------
    image : numpy.ndarray, shape (H, W, 3) or (H, W), uint8
        BGR or gray image.
    mask : array_like, shape (H, W), bool
        The segment's pixels.
    window : int
        Side [px] of the square patch the segment's region is resized to, in
        ``HOG_LIMITS["window"]``.
    orientations : int
        Orientation bins of the gradient histograms, in ``HOG_LIMITS["orientations"]``.
    pixels_per_cell : int
        Side [px] of a square cell, in ``HOG_LIMITS["pixels_per_cell"]``.
    cells_per_block : int
        Side [cells] of a square normalisation block, in ``HOG_LIMITS["cells_per_block"]``.
    margin : float
        Extra border around the mask's box, as a fraction of the box side, in
        ``HOG_LIMITS["margin"]``.
    masked : bool
        Zero the pixels outside the mask before computing the gradients.
    visualize : bool
        Also return skimage's HoG picture and the patch.

    Returns
    -------
    numpy.ndarray, shape (hog_length(...),)
        The descriptor, NaN if the mask is empty; with ``visualize`` a tuple
        ``(descriptor, hog_image, patch)`` (the last two None if invisible).

    Raises
    ------
    TypeError, ValueError
        On a bad image, mask or option.

    Examples
    --------
    >>> img = np.zeros((40, 40, 3), np.uint8); img[10:20, 5:30] = 200
    >>> m = img[..., 0] > 0
    >>> hog_descriptor(img, m, window=32, pixels_per_cell=8).shape
    (324,)
    """
    from skimage.feature import hog

    n = hog_length(window, orientations, pixels_per_cell, cells_per_block)
    patch = segment_window(image, mask, window=window, margin=margin, masked=masked)
    if patch is None:
        out = np.full(n, np.nan)
        return (out, None, None) if visualize else out
    res = hog(patch, orientations=orientations, pixels_per_cell=(pixels_per_cell,) * 2,
              cells_per_block=(cells_per_block,) * 2, block_norm="L2-Hys",
              visualize=visualize, feature_vector=True)
    if visualize:
        return res[0].astype(np.float64), res[1], patch
    return res.astype(np.float64)


def hog_stereo_descriptor(left, right, mask_left, mask_right, **hog_options) -> np.ndarray:
    """One segment's stereo HoG ``[HoG_L, HoG_R]``.

    Parameters
    ----------
    left, right : numpy.ndarray, uint8
        BGR or gray images.
    mask_left, mask_right : array_like, shape (H, W), bool
        The segment in each image.
    **hog_options
        As in ``hog_descriptor``.

    Returns
    -------
    numpy.ndarray, shape (2 hog_length(...),)
        All NaN if the segment is invisible in either camera.

    Raises
    ------
    TypeError, ValueError
        As ``hog_descriptor``.

    Examples
    --------
    >>> img = np.zeros((40, 40), np.uint8); img[10:20, 5:30] = 200
    >>> hog_stereo_descriptor(img, img, img > 0, img > 0).shape
    (648,)
    """
    hl = hog_descriptor(left, mask_left, **hog_options)
    hr = hog_descriptor(right, mask_right, **hog_options)
    if np.isnan(hl).any() or np.isnan(hr).any():
        return np.full(hl.size + hr.size, np.nan)
    return np.concatenate([hl, hr])


def frame_hog_descriptors(left, right, masks_left, masks_right, **hog_options) -> np.ndarray:
    """Every segment's stereo HoG of one frame (the gray conversion done once).

    Parameters
    ----------
    left, right : numpy.ndarray, uint8
        BGR or gray images.
    masks_left, masks_right : array_like, shape (n_seg, H, W), bool
        From the segmenter's ``masks(image)`` or the renderer's ground truth.
    **hog_options
        As in ``hog_descriptor``.

    Returns
    -------
    numpy.ndarray, shape (n_seg, 2 hog_length(...))
        NaN rows: not visible.

    Raises
    ------
    TypeError, ValueError
        On masks of other shapes or a bad option.

    Examples
    --------
    >>> img = np.zeros((40, 40), np.uint8); img[10:20, 5:30] = 200
    >>> frame_hog_descriptors(img, img, [img > 0], [img > 0]).shape
    (1, 648)
    """
    ml, mr = np.asarray(masks_left), np.asarray(masks_right)
    if ml.ndim != 3 or ml.shape != mr.shape:
        raise ValueError("masks_left and masks_right must both have shape (n_seg, H, W), "
                         f"got {ml.shape} and {mr.shape}")
    gl, gr = _gray(left, "left"), _gray(right, "right")
    return np.stack([hog_stereo_descriptor(gl, gr, a, b, **hog_options)
                     for a, b in zip(ml, mr, strict=True)])


# ---------------------------------------------------------------- stability (Sec. V-C)

def percent_difference(h, h_ref, empty: str = "floor", floor: float = 1.0) -> np.ndarray:
    """Eqs. (18)-(19): mean over bins of ``|h(i) - h_ref(i)| / h_ref(i) * 100`` [%].

    Parameters
    ----------
    h : array_like, shape (..., n_bins)
        Histograms to compare.
    h_ref : array_like, shape (n_bins,)
        The reference, raw counts.
    empty : {"floor", "exclude"}
        Empty bins: ``"floor"`` divides by ``max(h_ref(i), floor)`` (all bins
        averaged); ``"exclude"`` averages only bins with ``h_ref(i) >= floor`` (and ``> 0``).
    floor : float
        Votes (``>= 0``).

    Returns
    -------
    numpy.ndarray, shape (...)
        Percent differences [%].

    Raises
    ------
    ValueError
        On mismatched shapes, a bad ``empty``/``floor``, or nothing to compare.

    Examples
    --------
    >>> float(percent_difference([3.0, 1.0, 4.0], [2.0, 0.0, 4.0]))
    50.0
    """
    h = as_float_array(h, "h")
    ref = as_float_array(h_ref, "h_ref")
    if ref.ndim != 1 or h.shape[-1:] != ref.shape:
        raise ValueError(f"h must have shape (..., {ref.shape[-1] if ref.ndim else 'n'}) matching "
                         f"h_ref (n_bins,), got {h.shape} and {ref.shape}")
    if not np.isfinite(floor) or floor < 0:
        raise ValueError(f"floor must be a count >= 0, got {floor!r}")
    diff = np.abs(h - ref)
    if empty == "floor":
        denom = np.maximum(ref, floor)
        if np.any(denom == 0):
            raise ValueError("floor must be > 0 with empty='floor' when h_ref has empty bins")
        return 100.0 * np.mean(diff / denom, axis=-1)
    if empty == "exclude":
        keep = (ref >= floor) & (ref > 0)
        if not keep.any():
            raise ValueError(f"no bin of h_ref reaches floor={floor}; nothing to compare")
        return 100.0 * np.mean(diff[..., keep] / ref[keep], axis=-1)
    raise ValueError(f"empty must be 'floor' or 'exclude', got {empty!r}")


def relative_change(h, h_ref) -> np.ndarray:
    """How far a descriptor moved: ``||h - h_ref|| / ||h_ref||`` over the last axis.

    Parameters
    ----------
    h : array_like, shape (..., D)
        Descriptors.
    h_ref : array_like, shape (D,)
        The reference.

    Returns
    -------
    numpy.ndarray, shape (...)
        Relative Euclidean change; NaN where either is NaN (invisible segment).

    Raises
    ------
    ValueError
        On mismatched shapes.

    Examples
    --------
    >>> relative_change([[3.0, 4.0], [0.0, 4.0]], [3.0, 4.0])
    array([0. , 0.6])
    """
    h = as_float_array(h, "h", finite=False)
    ref = as_float_array(h_ref, "h_ref", finite=False)
    if ref.ndim != 1 or h.shape[-1:] != ref.shape:
        raise ValueError(f"h must have shape (..., D) matching h_ref (D,), got {h.shape} and "
                         f"{ref.shape}")
    return np.linalg.norm(h - ref, axis=-1) / np.linalg.norm(ref)


def _fit_lines(x, y):
    slope0 = float(np.dot(x, y) / np.dot(x, x))
    slope, intercept = np.polyfit(x, y, 1)
    pred = slope * x + intercept
    ss_res = float(np.sum((y - pred) ** 2))
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0
    return slope0, float(slope), float(intercept), r2


MAX_NOISE_LEVELS = 1000
"""Most noise levels of one stability study."""


def descriptor_stability(points, *, rng, noise_levels=DEFAULT_NOISE_LEVELS, n_trials: int = 400,
                         n_bins: int = DEFAULT_N_BINS, sigma: float = DEFAULT_SIGMA,
                         subbin: bool = False, empty: str = "floor",
                         floor: float = 1.0) -> dict:
    """The descriptor-stability study of Sec. V-C for one segment's edge points in one camera.

    The reference ``H_ref`` is the radial histogram about the median centre; for each
    noise level ``s`` [px], ``n_trials`` centres ``median + N(0, s^2 I_2)`` give noisy
    histograms whose percent difference to ``H_ref`` (eqs. 18-19, empty bins handled as
    in ``percent_difference``) is averaged. The trials are histogrammed in batches, so
    memory stays bounded whatever ``n_trials``.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Edge pixels (at least one).
    rng : numpy.random.Generator or int
        The noise source.
    noise_levels : sequence of float
        At least two positive pixel levels (at most ``MAX_NOISE_LEVELS``).
    n_trials : int
        Noisy centres per level, in ``[1, MAX_TRIALS]``.
    n_bins : int
        Angular bins of the histograms, in ``[2, MAX_N_BINS]``.
    sigma : float
        Gaussian vote spread [bins], in ``[0, n_bins / 2]``.
    subbin : bool
        Centre each vote's Gaussian on the point's exact angle rather than on its bin.
    empty : {"floor", "exclude"}
        How bins the reference leaves (nearly) empty enter eq. (19): divide by at
        least ``floor`` votes, or leave bins below ``floor`` out (``percent_difference``).
    floor : float
        The vote count (``>= 0``) of that rule.

    Returns
    -------
    dict
        ``noise_levels`` [px], ``mean_pd`` / ``std_pd`` / ``sem_pd`` [%] per level,
        ``slope_origin`` [%/px] (least squares through the origin), ``slope`` and
        ``intercept`` (with intercept), ``r2`` of the latter, ``pd_0.5px`` and ``pd_2px``
        (linear interpolation between the measured levels), ``n_trials``, ``n_points``,
        ``n_empty_ref`` (bins with ``H_ref < floor``), ``empty``, ``floor``, ``sigma``,
        ``n_bins``.

    Raises
    ------
    TypeError, ValueError
        Naming the bad argument and its accepted range.

    Examples
    --------
    >>> a = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    >>> pts = np.c_[40 * np.cos(a), 15 * np.sin(a)] + 100
    >>> r = descriptor_stability(pts, rng=0, n_trials=20, noise_levels=[0.5, 2.0])
    >>> bool(r["pd_2px"] > r["pd_0.5px"] > 0)
    True
    """
    gen = as_generator(rng)
    pts = _check_points(points, "points")
    if len(pts) == 0:
        raise ValueError("points must hold at least one edge point for the stability study")
    levels = as_float_array(noise_levels, "noise_levels").ravel()
    if levels.size < 2 or np.any(levels <= 0):
        raise ValueError("noise_levels must hold at least two positive pixel levels, "
                         f"got {noise_levels!r}")
    if levels.size > MAX_NOISE_LEVELS:
        raise ValueError(f"noise_levels must hold at most {MAX_NOISE_LEVELS} levels, got "
                         f"{levels.size}")
    n_trials = check_int_range(n_trials, "n_trials", 1, MAX_TRIALS)
    kw = {"n_bins": n_bins, "sigma": sigma, "subbin": subbin}
    center = np.median(pts, axis=0)
    ref = radial_histogram(pts, center=center, **kw)
    percent_difference(ref, ref, empty=empty, floor=floor)  # validate the options early
    batch = max(1, _STABILITY_CHUNK // len(pts))
    mean, std = np.empty(levels.size), np.empty(levels.size)
    for j, s in enumerate(levels):
        centers = center + s * gen.standard_normal((n_trials, 2))
        pd = np.concatenate([percent_difference(radial_histogram(pts, center=c, **kw), ref,
                                                empty=empty, floor=floor)
                             for c in np.array_split(centers, -(-n_trials // batch))])
        mean[j], std[j] = pd.mean(), pd.std(ddof=1) if n_trials > 1 else 0.0
    order = np.argsort(levels)
    slope0, slope, intercept, r2 = _fit_lines(levels, mean)
    return {
        "noise_levels": levels, "mean_pd": mean, "std_pd": std, "sem_pd": std / np.sqrt(n_trials),
        "slope_origin": slope0, "slope": slope, "intercept": intercept, "r2": r2,
        "pd_0.5px": float(np.interp(0.5, levels[order], mean[order])),
        "pd_2px": float(np.interp(2.0, levels[order], mean[order])),
        "n_trials": n_trials, "n_points": int(len(pts)),
        "n_empty_ref": int(np.sum(ref < floor)), "empty": empty, "floor": float(floor),
        "sigma": float(sigma), "n_bins": int(n_bins),
    }


# ---------------------------------------------------------------- the registry

@dataclass(frozen=True, eq=False)
class StereoSegments:
    """What a descriptor sees of one segmented stereo pair (made by ``describe_stereo``).

    Parameters
    ----------
    left, right : numpy.ndarray, shape (H, W, 3), uint8
        The BGR images.
    points_left, points_right : list of numpy.ndarray, shape (m, 2)
        Each segment's Sobel edge points ``(x, y)`` [px] in each image, proximal first;
        empty where the segment is not visible in that camera.
    masks_left, masks_right : numpy.ndarray, shape (n_seg, H, W), bool, or None
        Each segment's mask, for a descriptor registered with ``needs_masks=True``
        (None otherwise).

    Examples
    --------
    >>> s = StereoSegments(None, None, [np.zeros((3, 2))], [np.empty((0, 2))])
    >>> s.n_segments
    1
    """

    left: np.ndarray
    right: np.ndarray
    points_left: list
    points_right: list
    masks_left: np.ndarray | None = None
    masks_right: np.ndarray | None = None

    @property
    def n_segments(self) -> int:
        """Number of segments (int)."""
        return len(self.points_left)


@dataclass(frozen=True)
class Descriptor:
    """A stereo descriptor as the pipeline, ``snakelab.features`` and the studies use it.

    Parameters
    ----------
    name : str
        The registry key (``StereoPipeline(descriptor=name)``, ``features.dataset_descriptors(method=name)``).
    label : str
        Its name in tables and figures.
    check_options : callable
        ``check_options(**options) -> dict``: every option checked (errors name the option and
        its range), defaults filled in; the dict is what ``length`` and ``describe`` receive.
    length : callable
        ``length(options) -> int``: the length of one segment's stereo descriptor.
    describe : callable
        ``describe(segments: StereoSegments, options) -> numpy.ndarray`` of shape
        ``(n_seg, length)``, a NaN row for a segment it cannot describe (not visible).
    needs_masks : bool
        Whether ``describe`` reads the segments' masks (else only their edge points).

    Examples
    --------
    >>> get_descriptor("radial").length(check_radial_options(n_bins=60))
    120
    """

    name: str
    label: str
    check_options: Callable[..., dict]
    length: Callable[[dict], int]
    describe: Callable[[StereoSegments, dict], np.ndarray]
    needs_masks: bool = False


DESCRIPTORS = Registry("descriptor", "descriptor")
"""The registered descriptors (``register_descriptor``, ``get_descriptor``, ``descriptor_names``)."""


def register_descriptor(descriptor: Descriptor, *, replace: bool = False) -> Descriptor:
    """Add a descriptor to the registry the pipeline, the features cache and the studies share.

    Parameters
    ----------
    descriptor : Descriptor
        Its ``name`` becomes the key.
    replace : bool
        Allow replacing a registered descriptor of the same name.

    Returns
    -------
    Descriptor
        ``descriptor``.

    Raises
    ------
    TypeError
        Not a ``Descriptor``.
    ValueError
        The name is taken (and ``replace`` is False) or not an identifier.

    Examples
    --------
    >>> register_descriptor(get_descriptor("radial"))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: a descriptor named 'radial' is registered already ...
    """
    if not isinstance(descriptor, Descriptor):
        raise TypeError(f"descriptor must be a snakelab.descriptors.Descriptor, got {type(descriptor).__name__}")
    return DESCRIPTORS.add(descriptor.name, descriptor, replace=replace)


def get_descriptor(name: str) -> Descriptor:
    """The registered descriptor of that name.

    Parameters
    ----------
    name : str
        One of ``descriptor_names()``.

    Returns
    -------
    Descriptor
        Its record (options check, length, describe).

    Raises
    ------
    ValueError
        No descriptor of that name (the message lists the registered ones).

    Examples
    --------
    >>> get_descriptor("hog").label
    'HoG'
    """
    return DESCRIPTORS.get(name)


def descriptor_names() -> tuple[str, ...]:
    """Names of the registered descriptors, in registration order.

    Returns
    -------
    tuple of str
        The keys ``get_descriptor`` accepts.

    Examples
    --------
    >>> descriptor_names()[:2]
    ('radial', 'hog')
    """
    return DESCRIPTORS.names()


def _radial_options(**options) -> dict:
    return check_radial_options(**options)


def _hog_options(**options) -> dict:
    return check_hog_options(options)


register_descriptor(Descriptor(
    "radial", "radial histogram", _radial_options, lambda o: 2 * o["n_bins"],
    lambda seg, o: frame_descriptors(seg.points_left, seg.points_right, **o)))
register_descriptor(Descriptor(
    "hog", "HoG", _hog_options,
    lambda o: 2 * hog_length(o["window"], o["orientations"], o["pixels_per_cell"], o["cells_per_block"]),
    lambda seg, o: frame_hog_descriptors(seg.left, seg.right, seg.masks_left, seg.masks_right, **o),
    needs_masks=True))
