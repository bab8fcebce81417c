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

from functools import lru_cache

import cv2
import numpy as np
from scipy import ndimage

from ._checks import as_float_array, as_generator, check_positive_int

DEFAULT_N_BINS = 120
"""Bins per camera (every 3 deg), as in the paper."""

DEFAULT_SIGMA = 1.0
"""Gaussian vote spread in bins (see the module docstring for the choice)."""

DEFAULT_NOISE_LEVELS = (0.1, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0)
"""Centre-noise standard deviations [px] of the stability study (0.1 to 8 px, Sec. V-C)."""

PAPER_STABILITY = {"pd_0.5px": 4.3, "pd_2px": 12.8, "slope": 5.2, "n_trials": 400}
"""The paper's stability figures (Sec. V-C): percent differences [%] and slope [%/px]."""

HOG_DEFAULTS = {"window": 64, "orientations": 9, "pixels_per_cell": 16,
                "cells_per_block": 2, "margin": 0.1}
"""HoG parameters: 64x64 window, 4x4 cells of 16 px, 2x2 blocks, 9 orientations,
i.e. 3*3*2*2*9 = 324 values per camera (648 stereo), the order of the 240-D radial one."""


# ---------------------------------------------------------------- argument checks

def _check_points(points, name: str) -> np.ndarray:
    pts = as_float_array(points, name)
    if pts.size == 0:
        return pts.reshape(0, 2)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"{name} must have shape (n, 2) (pixel x, y), got {pts.shape}")
    return pts


def _check_sigma(sigma) -> float:
    try:
        s = float(sigma)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"sigma must be a number of bins >= 0, got {sigma!r}") from exc
    if not np.isfinite(s) or s < 0:
        raise ValueError(f"sigma must be a finite number of bins >= 0, got {sigma!r}")
    return s


def _check_n_bins(n_bins) -> int:
    return check_positive_int(n_bins, "n_bins", minimum=2)


# ---------------------------------------------------------------- the radial histogram

@lru_cache(maxsize=64)
def gaussian_kernel(sigma: float) -> np.ndarray:
    """Vote weights at bin offsets ``-r..r``, ``r = ceil(3 sigma)``, summing to 1 (read-only).

    ``sigma = 0`` gives ``[1.0]`` (hard binning).
    """
    sigma = _check_sigma(sigma)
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
    """Angles [rad] in ``[-pi, pi]`` of ``points`` ``(n, 2)`` about ``center`` (``(..., 2)``).

    Image convention: ``atan2(y - c_y, x - c_x)``, clockwise on screen (y points down).
    Returns ``(..., n)``.
    """
    pts = _check_points(points, "points")
    c = as_float_array(center, "center")[..., None, :]
    return np.arctan2(pts[:, 1] - c[..., 1], pts[:, 0] - c[..., 0])


def bin_edges(n_bins: int = DEFAULT_N_BINS) -> np.ndarray:
    """The ``n_bins + 1`` bin boundaries [rad], from ``-pi`` to ``pi``."""
    return np.linspace(-np.pi, np.pi, _check_n_bins(n_bins) + 1)


def bin_centers(n_bins: int = DEFAULT_N_BINS) -> np.ndarray:
    """The ``n_bins`` bin centres [rad]."""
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

    Parameters
    ----------
    points: ``(n, 2)`` pixel coordinates ``(x, y)`` of one segment's edge points; an
        empty set gives a zero histogram.
    n_bins: angular bins over 360 deg (120 in the paper).
    sigma: standard deviation of the Gaussian vote spread, in bins (0: hard binning).
    center: ``(2,)`` centre ``(x, y)``, or ``(..., 2)`` for a batch of centres (one
        histogram each); default: the per-coordinate median of the points.
    normalize: divide by the total so the histogram sums to 1 (default: raw counts).
    subbin: centre each vote's Gaussian on the point's exact angle rather than on its
        bin, so the histogram is continuous in the points and the centre (not the
        paper's formulation); the Gaussian is lowered by its value at the cut-off
        ``ceil(3 sigma) + 0.5`` bins so the weights reach zero there continuously.

    Returns ``(n_bins,)`` (or ``(..., n_bins)`` for a batch of centres), float64.
    See the module docstring for the angle convention and the points at the centre.
    """
    pts = _check_points(points, "points")
    n_bins = _check_n_bins(n_bins)
    sigma = _check_sigma(sigma)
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
    """One segment's stereo descriptor ``[H_L, H_R]``, ``(2 n_bins,)`` (Sec. IV-B).

    Each side is a ``radial_histogram`` about its own median centre. If either camera has
    fewer than ``min_points`` edge points the segment counts as invisible: all NaN.
    """
    pl = _check_points(points_left, "points_left")
    pr = _check_points(points_right, "points_right")
    n_bins = _check_n_bins(n_bins)
    min_points = check_positive_int(min_points, "min_points")
    if len(pl) < min_points or len(pr) < min_points:
        _check_sigma(sigma)
        return np.full(2 * n_bins, np.nan)
    kw = {"n_bins": n_bins, "sigma": sigma, "normalize": normalize, "subbin": subbin}
    return np.concatenate([radial_histogram(pl, **kw), radial_histogram(pr, **kw)])


def frame_descriptors(edges_left, edges_right, n_bins: int = DEFAULT_N_BINS,
                      sigma: float = DEFAULT_SIGMA, normalize: bool = False,
                      subbin: bool = False, min_points: int = 1) -> np.ndarray:
    """All segments' stereo descriptors of one frame, ``(n_seg, 2 n_bins)``.

    ``edges_left`` / ``edges_right``: one ``(n_k, 2)`` edge-point array per segment (as
    ``ColorSegmenter.edge_points`` returns them); rows of invisible segments are NaN.
    """
    if len(edges_left) != len(edges_right):
        raise ValueError("edges_left and edges_right must list the same number of segments, "
                         f"got {len(edges_left)} and {len(edges_right)}")
    if len(edges_left) == 0:
        raise ValueError("edges_left must list at least one segment's edge points")
    return np.stack([stereo_descriptor(pl, pr, n_bins=n_bins, sigma=sigma, normalize=normalize,
                                       subbin=subbin, min_points=min_points)
                     for pl, pr in zip(edges_left, edges_right, strict=True)])


def image_descriptors(left, right, segmenter, n_bins: int = DEFAULT_N_BINS,
                      sigma: float = DEFAULT_SIGMA, normalize: bool = False,
                      subbin: bool = False, min_points: int = 1) -> np.ndarray:
    """From a stereo image pair to every segment's descriptor, ``(n_seg, 2 n_bins)``.

    ``segmenter``: a fitted ``snakelab.segmentation.ColorSegmenter`` (its
    ``edge_points(image)`` gives each segment's Sobel edge points); ``left``/``right``:
    ``(H, W, 3)`` uint8 BGR images of the size it was fitted on.
    """
    return frame_descriptors(segmenter.edge_points(left), segmenter.edge_points(right),
                             n_bins=n_bins, sigma=sigma, normalize=normalize, subbin=subbin,
                             min_points=min_points)


# ---------------------------------------------------------------- HoG (Sec. V-D)

def _check_image(image, name: str) -> np.ndarray:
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
    """The gray ``window x window`` patch of a segment's region, or ``None`` if the mask is empty.

    The region is the square around the bounding box of ``mask`` (side: the longer box
    side times ``1 + 2 margin``), so the segment is not distorted; parts outside the
    image are filled by edge replication. ``masked=True`` zeroes pixels outside the mask.
    """
    gray = _check_image(image, "image")
    m = np.asarray(mask)
    if m.shape != gray.shape:
        raise ValueError(f"mask must have the image's shape {gray.shape}, got {m.shape}")
    window = check_positive_int(window, "window", minimum=8)
    if not np.isfinite(margin) or margin < 0:
        raise ValueError(f"margin must be a fraction >= 0 of the box side, got {margin!r}")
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
    """Length of one camera's HoG descriptor for these parameters."""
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
    """HoG of one segment's region in one camera, ``(hog_length(...),)``; NaN if the mask is empty.

    ``image``: ``(H, W, 3)`` uint8 BGR (or gray); ``mask``: ``(H, W)`` bool of the segment.
    ``skimage.feature.hog`` with gradient-magnitude votes and L2-Hys block normalisation
    on ``segment_window(image, mask, window, margin, masked)``. ``visualize=True`` returns
    ``(descriptor, hog_image, patch)`` (``None`` for the last two if invisible).
    """
    from skimage.feature import hog

    for name, v in (("orientations", orientations), ("pixels_per_cell", pixels_per_cell),
                    ("cells_per_block", cells_per_block)):
        check_positive_int(v, name)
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
    """One segment's stereo HoG ``[HoG_L, HoG_R]``; all NaN if invisible in either camera."""
    hl = hog_descriptor(left, mask_left, **hog_options)
    hr = hog_descriptor(right, mask_right, **hog_options)
    if np.isnan(hl).any() or np.isnan(hr).any():
        return np.full(hl.size + hr.size, np.nan)
    return np.concatenate([hl, hr])


def frame_hog_descriptors(left, right, masks_left, masks_right, **hog_options) -> np.ndarray:
    """Every segment's stereo HoG of one frame, ``(n_seg, 2 hog_length)``.

    ``masks_left``/``masks_right``: ``(n_seg, H, W)`` bool (from the segmenter's
    ``masks(image)`` or the renderer's ground truth). The gray conversion is done once.
    """
    ml, mr = np.asarray(masks_left), np.asarray(masks_right)
    if ml.ndim != 3 or ml.shape != mr.shape:
        raise ValueError("masks_left and masks_right must both have shape (n_seg, H, W), "
                         f"got {ml.shape} and {mr.shape}")
    gl, gr = _check_image(left, "left"), _check_image(right, "right")
    return np.stack([hog_stereo_descriptor(gl, gr, a, b, **hog_options)
                     for a, b in zip(ml, mr, strict=True)])


# ---------------------------------------------------------------- stability (Sec. V-C)

def percent_difference(h, h_ref, empty: str = "floor", floor: float = 1.0) -> np.ndarray:
    """Eqs. (18)-(19): mean over bins of ``|h(i) - h_ref(i)| / h_ref(i) * 100`` [%].

    ``h``: ``(..., n_bins)``; ``h_ref``: ``(n_bins,)``, raw counts. Empty bins:
    ``empty="floor"`` divides by ``max(h_ref(i), floor)`` (all bins averaged);
    ``empty="exclude"`` averages only bins with ``h_ref(i) >= floor`` (and ``> 0``).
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
    """``||h - h_ref|| / ||h_ref||`` (Euclidean, over the last axis): how far a descriptor moved.

    ``h``: ``(..., D)``, ``h_ref``: ``(D,)``; NaN where either is NaN (invisible segment).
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


def descriptor_stability(points, *, rng, noise_levels=DEFAULT_NOISE_LEVELS, n_trials: int = 400,
                         n_bins: int = DEFAULT_N_BINS, sigma: float = DEFAULT_SIGMA,
                         subbin: bool = False, empty: str = "floor",
                         floor: float = 1.0) -> dict:
    """The descriptor-stability study of Sec. V-C for one segment's edge points in one camera.

    The reference ``H_ref`` is the radial histogram about the median centre; for each
    noise level ``s`` [px], ``n_trials`` centres ``median + N(0, s^2 I_2)`` give noisy
    histograms whose percent difference to ``H_ref`` (eqs. 18-19, empty bins handled as
    in ``percent_difference``) is averaged. ``rng``: Generator or seed.

    Returns a dict: ``noise_levels`` [px], ``mean_pd`` / ``std_pd`` / ``sem_pd`` [%] per
    level, ``slope_origin`` [%/px] (least squares through the origin), ``slope`` and
    ``intercept`` (with intercept), ``r2`` of the latter, ``pd_0.5px`` and ``pd_2px``
    (linear interpolation between the measured levels), ``n_trials``, ``n_points``,
    ``n_empty_ref`` (bins with ``H_ref < floor``), ``empty``, ``floor``, ``sigma``, ``n_bins``.
    """
    gen = as_generator(rng)
    pts = _check_points(points, "points")
    if len(pts) == 0:
        raise ValueError("points must hold at least one edge point for the stability study")
    levels = as_float_array(noise_levels, "noise_levels").ravel()
    if levels.size < 2 or np.any(levels <= 0):
        raise ValueError("noise_levels must hold at least two positive pixel levels, "
                         f"got {noise_levels!r}")
    n_trials = check_positive_int(n_trials, "n_trials")
    kw = {"n_bins": n_bins, "sigma": sigma, "subbin": subbin}
    center = np.median(pts, axis=0)
    ref = radial_histogram(pts, center=center, **kw)
    percent_difference(ref, ref, empty=empty, floor=floor)  # validate the options early
    mean, std = np.empty(levels.size), np.empty(levels.size)
    for j, s in enumerate(levels):
        centers = center + s * gen.standard_normal((n_trials, 2))
        pd = percent_difference(radial_histogram(pts, center=centers, **kw), ref,
                                empty=empty, floor=floor)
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
