"""Solutions of chapter 04's exercises (descriptors): coarser bins, noisy edge pixels, blur as a turn.

Examples
--------
>>> r = exercise_1(n_bins=(30, 120))
>>> r["pd"][0] < r["pd"][1]
True
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from snakelab import descriptors as D
from snakelab.camera import StereoRig
from snakelab.experiments.descriptor_studies import descriptor_turn_sweep
from snakelab.render import render_stereo
from snakelab.robot import Robot
from snakelab.segmentation import ColorSegmenter

__all__ = ["exercise_1", "exercise_2", "exercise_3"]

_RENDER = MappingProxyType({"background": "bench", "noise_sigma": 3.0})
_CONFIG = np.array([[np.pi / 2 - 0.5, 0.3], [np.pi / 2 - 0.7, 2.0], [np.pi / 2 - 0.6, -1.0]])
_CONFIG.setflags(write=False)
"""The chapter's configuration."""


def _scene():
    robot, rig = Robot(), StereoRig.default()
    frame = render_stereo(robot, rig, _CONFIG, 0, **dict(_RENDER))
    return robot, rig, ColorSegmenter(segment_colors=robot.colors).fit(frame.left), frame


def exercise_1(n_bins=(30, 60, 120, 240), offset_px: float = 1.0, sigma: float = 1.0) -> dict:
    """Percent difference of segment 2's histogram under a fixed centre offset, for several bin counts.

    A centre offset turns each edge pixel's angle by a fixed amount. Wider bins (fewer of
    them) hold more votes each, and the same turn moves a smaller fraction of a bin's votes
    into its neighbour, so the PD *shrinks* with coarser bins -- at the price of the angular
    detail that tells shapes apart (the chapter's trade-off again, now in the bin width).

    Parameters
    ----------
    n_bins : sequence of int
        Bin counts.
    offset_px : float
        Length of the centre offset (down and to the right) [px].
    sigma : float
        Vote spread [bins].

    Returns
    -------
    dict
        ``n_bins`` and ``pd`` (percent, eqs. 18-19) per bin count.
    """
    _, _, seg, frame = _scene()
    pts = seg.edge_points(frame.left)[1]
    c = np.median(pts, axis=0)
    shift = offset_px * np.array([1.0, 1.0]) / np.sqrt(2)
    pd = [float(D.percent_difference(D.radial_histogram(pts, n_bins=n, sigma=sigma, center=c + shift),
                                     D.radial_histogram(pts, n_bins=n, sigma=sigma, center=c))) for n in n_bins]
    return {"n_bins": [int(n) for n in n_bins], "pd": pd}


def exercise_2(noise_px=(0.5, 2.0), n_trials: int = 100, seed: int = 0) -> dict:
    """PD when the edge pixels are noisy (the centre recomputed) against PD when the centre is.

    Noise on every pixel moves the median centre only a little (the median of many noisy
    pixels averages the noise out), but it turns every pixel's angle independently, and the
    pixels near the centre by a lot. Eq. (19) adds the *absolute* change of every bin, so
    votes scattered in both directions do not cancel; and the edge pixels of a rendered
    outline sit on the integer grid, many of them on exactly the same ray, which the noise
    breaks up. So pixel noise costs *more* than the same amount of centre noise: the
    paper's study, which moves only the centre, measures the gentler of the two.

    Parameters
    ----------
    noise_px : sequence of float
        Noise levels [px] (standard deviation per axis).
    n_trials : int
        Trials per level.
    seed : int
        Noise seed.

    Returns
    -------
    dict
        ``noise_px``, ``pd_centre_noise`` and ``pd_pixel_noise`` [%] per level.
    """
    _, _, seg, frame = _scene()
    pts = seg.edge_points(frame.left)[1].astype(float)
    ref = D.radial_histogram(pts)
    rng = np.random.default_rng(seed)
    levels = tuple(float(s) for s in noise_px)
    centre = D.descriptor_stability(pts, rng=seed, n_trials=n_trials,
                                    noise_levels=levels if len(levels) > 1 else levels + (8.0,))
    pixel = []
    for s in noise_px:
        pixel.append(float(np.mean([D.percent_difference(D.radial_histogram(pts + s * rng.standard_normal(pts.shape)),
                                                         ref) for _ in range(n_trials)])))
    return {"noise_px": [float(s) for s in noise_px], "pd_centre_noise": centre["mean_pd"][:len(noise_px)],
            "pd_pixel_noise": pixel}


def exercise_3(blur_sigma: float = 1.0, segment: int = 2) -> dict:
    """The radial histogram's change under image blur, expressed as an equivalent turn.

    Blur widens the anti-aliased rim, and with it the K-means mask, by a fraction of a pixel
    all round, and smooths the corners of the disks' outlines. The outline's overall shape
    stays, but its edge pixels move: a pixel of blur changes the histogram as much as a turn
    of a couple of degrees -- more than another background or sensor noise (the chapter's
    floor, about a degree), because blur moves the outline itself.

    Parameters
    ----------
    blur_sigma : float
        Gaussian blur [px].
    segment : int
        Index of the segment (0-based; 2 is segment 3, the one the chapter turns).

    Returns
    -------
    dict
        ``blur_change`` (relative change of the stereo descriptor) and ``equivalent_turn_deg``.
    """
    robot, rig, seg, frame = _scene()
    sweep = descriptor_turn_sweep(robot, rig, _CONFIG, seg, segment=segment, turns_deg=np.arange(0.0, 11.0),
                                  n_nuisance=1, render_options=dict(_RENDER))
    blurred = render_stereo(robot, rig, _CONFIG, 0, blur_sigma=blur_sigma, **dict(_RENDER))
    (_, el), (_, er) = seg.masks_and_edges(frame.left), seg.masks_and_edges(frame.right)
    (_, bl), (_, br) = seg.masks_and_edges(blurred.left), seg.masks_and_edges(blurred.right)
    change = float(D.relative_change(D.frame_descriptors(bl, br)[segment], D.frame_descriptors(el, er)[segment]))
    curve = np.maximum.accumulate(np.array(sweep["change"]["radial histogram"]))
    return {"blur_change": change, "equivalent_turn_deg": float(np.interp(change, curve, sweep["turns_deg"]))}
