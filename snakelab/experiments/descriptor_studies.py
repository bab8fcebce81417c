"""The descriptor chapter's studies (notebook 04): smoothing, stability variants, empty bins, HoG.

One job: the experiments chapter 04 shows about the radial histogram and HoG, as functions
that return plain dicts of numbers and lists (JSON values; descriptor changes are relative
Euclidean changes ``||H - H_0|| / ||H_0||``, percent differences are eq. (18)-(19)):

* ``centre_noise_change`` -- how far a histogram moves under Gaussian centre noise;
* ``smoothing_tradeoff`` -- for each Gaussian vote spread sigma, the change under 1 px of
  centre noise against the change when a segment's bending plane turns by 3 deg;
* ``stability_variants`` -- the Sec. V-C stability study over many segment views, with
  sub-bin votes, a longer focal length and the other empty-bin rule;
* ``empty_bin_rules`` -- how the rule for (nearly) empty reference bins in eq. (19)
  decides the percent difference of a strongly bent segment;
* ``descriptor_turn_sweep`` -- the radial histogram and HoG of one segment as its bending
  plane turns, beside their noise floors (the same configuration re-rendered);
* ``segmentation_gap`` -- how far descriptors from K-means masks are from those of the
  renderer's exact masks, per segment;
* ``mask_traits`` -- what differs between the two: edge pixels (votes) and how jagged the
  histograms are;
* ``cross_segmentation`` -- the estimation error when the test frames are segmented the
  other way than the training frames (does the estimator learn a segmentation's traits?).

Examples
--------
>>> import numpy as np
>>> a = np.linspace(0, 2 * np.pi, 120, endpoint=False)
>>> pts = np.c_[30 * np.cos(a), 10 * np.sin(a)] + 200
>>> r = empty_bin_rules(pts, n_trials=20, noise_levels=(0.5, 2.0))
>>> list(r)[0], r["floor at 1 vote (default)"]["pd_2px"] > r["floor at 1 vote (default)"]["pd_0.5px"]
('floor at 1 vote (default)', True)
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from .. import descriptors as D
from .. import metrics
from .._checks import as_generator, check_positive_int

__all__ = ["DEFAULT_SIGMAS", "DEFAULT_TURNS_DEG", "EMPTY_BIN_RULES", "centre_noise_change",
           "cross_segmentation", "descriptor_turn_sweep", "empty_bin_rules", "mask_traits", "segmentation_gap",
           "smoothing_tradeoff", "stability_variants"]

DEFAULT_SIGMAS = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0)
"""Gaussian vote spreads [bins] of the smoothing trade-off."""

DEFAULT_TURNS_DEG = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 15.0, 20.0, 25.0, 30.0,
                     35.0, 40.0, 45.0, 50.0, 55.0, 60.0)
"""Turns of the bending plane [deg] of the radial-vs-HoG sweep: fine up to 10 deg, then 5 deg steps."""

EMPTY_BIN_RULES = MappingProxyType({
    "floor at 1 vote (default)": MappingProxyType({"empty": "floor", "floor": 1.0}),
    "floor at 0.1 vote": MappingProxyType({"empty": "floor", "floor": 0.1}),
    "exclude bins < 1 vote": MappingProxyType({"empty": "exclude", "floor": 1.0}),
    "exclude only empty bins": MappingProxyType({"empty": "exclude", "floor": 0.0}),
})
"""Rules for (nearly) empty reference bins in eq. (19): name -> ``descriptor_stability`` keywords."""

_STABILITY_KEYS = ("pd_0.5px", "pd_2px", "slope", "intercept", "n_empty_ref")


def centre_noise_change(points, *, noise_px: float = 1.0, n_trials: int = 100, sigma: float = D.DEFAULT_SIGMA,
                        n_bins: int = D.DEFAULT_N_BINS, rng=0) -> float:
    """Mean relative change of a radial histogram when its centre is off by Gaussian noise.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        One segment's edge pixels in one camera.
    noise_px : float
        Standard deviation of the centre noise per axis [px].
    n_trials : int
        Noisy centres (>= 1).
    sigma : float
        Gaussian vote spread [bins].
    n_bins : int
        Bins of the histogram.
    rng : numpy.random.Generator or int
        The noise source (the same seed gives the same centres whatever ``sigma``).

    Returns
    -------
    float
        Mean of ``||H(c + noise) - H(c)|| / ||H(c)||`` over the trials, ``c`` the median centre.

    Raises
    ------
    ValueError
        ``n_trials`` below 1 or a negative ``noise_px``.

    Examples
    --------
    >>> a = np.linspace(0, 2 * np.pi, 100, endpoint=False)
    >>> pts = np.c_[20 * np.cos(a), 8 * np.sin(a)] + 50
    >>> centre_noise_change(pts, noise_px=0.0) == 0.0
    True
    """
    n_trials = check_positive_int(n_trials, "n_trials")
    if not np.isfinite(noise_px) or noise_px < 0:
        raise ValueError(f"noise_px must be a finite number >= 0, got {noise_px!r}")
    pts = np.asarray(points, dtype=float)
    centre = np.median(pts, axis=0)
    centres = centre + noise_px * as_generator(rng).standard_normal((n_trials, 2))
    h0 = D.radial_histogram(pts, n_bins=n_bins, sigma=sigma, center=centre)
    return float(np.mean(D.relative_change(D.radial_histogram(pts, n_bins=n_bins, sigma=sigma,
                                                              center=centres), h0)))


def _turned(config, segment: int, turn_deg: float) -> np.ndarray:
    turned = np.array(config, dtype=float, copy=True)
    turned[..., segment, 1] += np.radians(turn_deg)
    return turned


def smoothing_tradeoff(robot, rig, config, segmenter, sigmas=DEFAULT_SIGMAS, *, turn_deg: float = 3.0,
                       noise_px: float = 1.0, n_trials: int = 100, render_options=None, seed: int = 0,
                       noise_seed: int = 1) -> dict:
    """How much Gaussian vote smoothing buys: centre-noise change against a segment's turn.

    The frame of ``config`` is rendered (left camera); for each segment ``k`` the same
    frame with that segment's bending plane ``delta_k`` turned by ``turn_deg`` (same
    background and noise). For each ``sigma``: the mean relative change of the segments'
    histograms under ``noise_px`` of centre noise (the same noisy centres for every
    ``sigma``), and under the turn; their ratio is a signal-to-noise figure.

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The robot.
    rig : snakelab.camera.StereoRig
        The cameras.
    config : array_like, shape (n_seg, 2)
        The configuration [rad].
    segmenter : snakelab.segmentation.ColorSegmenter
        A fitted segmenter.
    sigmas : sequence of float
        Vote spreads [bins].
    turn_deg : float
        The turn of each segment's bending plane [deg].
    noise_px : float
        Centre noise per axis [px].
    n_trials : int
        Noisy centres per segment.
    render_options : mapping or None
        ``render_stereo`` keywords (background, noise, ...).
    seed : int
        Render seed of every frame.
    noise_seed : int
        Seed of the noisy centres.

    Returns
    -------
    dict
        ``sigmas``, ``noise_change`` and ``turn_change`` (mean over segments), ``ratio``
        (turn / noise), ``turn_deg``, ``noise_px``, ``n_trials``.

    Examples
    --------
    >>> from snakelab.camera import StereoRig
    >>> from snakelab.render import render_stereo
    >>> from snakelab.robot import Robot
    >>> from snakelab.segmentation import ColorSegmenter
    >>> robot, rig = Robot(), StereoRig.default()
    >>> config = np.array([[1.1, 0.3], [0.9, 2.0], [1.0, -1.0]])
    >>> seg = ColorSegmenter(segment_colors=robot.colors).fit(render_stereo(robot, rig, config, 0).left)
    >>> r = smoothing_tradeoff(robot, rig, config, seg, sigmas=(0.0, 2.0), n_trials=10)
    >>> r["noise_change"][1] < r["noise_change"][0]
    True
    """
    from ..render import render_stereo

    options = dict(render_options or {})
    reference = segmenter.edge_points(render_stereo(robot, rig, config, seed, **options).left)
    turned = [segmenter.edge_points(render_stereo(robot, rig, _turned(config, k, turn_deg), seed,
                                                  **options).left)[k] for k in range(len(reference))]
    noise, turn = [], []
    for s in sigmas:
        noise.append(float(np.mean([centre_noise_change(p, noise_px=noise_px, n_trials=n_trials, sigma=s,
                                                        rng=noise_seed) for p in reference])))
        turn.append(float(np.mean([D.relative_change(D.radial_histogram(q, sigma=s), D.radial_histogram(p, sigma=s))
                                   for p, q in zip(reference, turned, strict=True)])))
    return {"sigmas": [float(s) for s in sigmas], "noise_change": noise, "turn_change": turn,
            "ratio": [t / n if n > 0 else float("nan") for t, n in zip(turn, noise, strict=True)],
            "turn_deg": float(turn_deg), "noise_px": float(noise_px), "n_trials": int(n_trials)}


def stability_variants(robot, rig, configs, *, render_options=None, seed: int = 5, n_trials: int = 100,
                       focal_factor: float = 2.0, min_points: int = 20,
                       noise_levels=D.DEFAULT_NOISE_LEVELS) -> dict:
    """The Sec. V-C stability study over many segment views, and its variants.

    Every segment of every frame of ``configs`` seen by at least ``min_points`` edge
    pixels in the left camera is one view (K-means segmenter fitted on the first frame).
    Variants: the default (floored eq. (19), votes centred on bins); sub-bin votes; the
    same frames through a lens ``focal_factor`` times longer (segments that much larger
    in the image, their own segmenter); both; bins below one vote excluded instead of
    floored. View ``i`` uses noise seed ``i`` in every variant.

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The robot.
    rig : snakelab.camera.StereoRig
        The default cameras (the longer lens: ``StereoRig.default(focal_px=...)``).
    configs : array_like, shape (n, n_seg, 2)
        Configurations [rad].
    render_options : mapping or None
        ``render_stereo`` keywords.
    seed : int
        Render seed.
    n_trials : int
        Noisy centres per noise level.
    focal_factor : float
        How much longer the zoomed lens is (> 0).
    min_points : int
        Fewest edge pixels of a view.
    noise_levels : sequence of float
        Centre-noise levels [px].

    Returns
    -------
    dict
        Variant name -> ``views`` (count) and the mean over views of ``pd_0.5px``,
        ``pd_2px``, ``slope``, ``intercept`` and ``n_empty_ref``.

    Raises
    ------
    ValueError
        A non-positive ``focal_factor``.
    """
    from ..camera import StereoRig
    from ..render import render_stereo
    from ..segmentation import ColorSegmenter

    if not np.isfinite(focal_factor) or focal_factor <= 0:
        raise ValueError(f"focal_factor must be a positive number, got {focal_factor!r}")
    options = dict(render_options or {})
    zoom_rig = StereoRig.default(focal_px=float(rig.left.K[0, 0]) * focal_factor)

    def views_of(camera_rig):
        frames = render_stereo(robot, camera_rig, configs, seed, **options)
        seg = ColorSegmenter(segment_colors=robot.colors).fit(frames[0].left)
        return [p for f in frames for p in seg.edge_points(f.left) if len(p) >= min_points]

    views = {"default": views_of(rig), "zoom": views_of(zoom_rig)}
    zoom = f"{focal_factor:g}x focal length"
    variants = {"default (floor, bin votes)": ("default", {}), "sub-bin votes": ("default", {"subbin": True}),
                zoom: ("zoom", {}), f"{zoom}, sub-bin votes": ("zoom", {"subbin": True}),
                "exclude empty bins": ("default", {"empty": "exclude"})}
    out = {}
    for name, (which, kw) in variants.items():
        runs = [D.descriptor_stability(p, rng=i, n_trials=n_trials, noise_levels=noise_levels, **kw)
                for i, p in enumerate(views[which])]
        out[name] = {"views": len(runs), **{key: float(np.mean([r[key] for r in runs])) for key in _STABILITY_KEYS}}
    return out


def empty_bin_rules(points, rules=EMPTY_BIN_RULES, *, n_trials: int = 400, seed: int = 7,
                    noise_levels=D.DEFAULT_NOISE_LEVELS) -> dict:
    """The stability study of one view under each rule for (nearly) empty reference bins.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        One segment's edge pixels in one camera.
    rules : mapping
        Name -> ``descriptor_stability`` keywords (``empty``, ``floor``).
    n_trials : int
        Noisy centres per level.
    seed : int
        Noise seed (the same noisy centres under every rule).
    noise_levels : sequence of float
        Centre-noise levels [px].

    Returns
    -------
    dict
        Rule name -> the ``descriptor_stability`` result.

    Examples
    --------
    >>> a = np.linspace(0, 2 * np.pi, 120, endpoint=False)
    >>> r = empty_bin_rules(np.c_[30 * np.cos(a), 10 * np.sin(a)], n_trials=10, noise_levels=(0.5, 2.0))
    >>> sorted(r) == sorted(EMPTY_BIN_RULES)
    True
    """
    return {name: D.descriptor_stability(points, rng=seed, n_trials=n_trials, noise_levels=noise_levels,
                                         **dict(kw))
            for name, kw in rules.items()}


def _segment_descriptors(segmenter, frame, segment: int):
    (ml, el), (mr, er) = segmenter.masks_and_edges(frame.left), segmenter.masks_and_edges(frame.right)
    return (D.frame_descriptors(el, er)[segment],
            D.frame_hog_descriptors(frame.left, frame.right, ml, mr)[segment])


def descriptor_turn_sweep(robot, rig, config, segmenter, *, segment: int = -1, turns_deg=DEFAULT_TURNS_DEG,
                          n_nuisance: int = 8, render_options=None, seed: int = 0) -> dict:
    """The radial histogram and HoG of one segment as its bending plane turns, beside their noise floors.

    Each turn is rendered with the reference frame's seed (same background and noise, only
    the geometry differs); the *noise floor* of a descriptor is its mean change between the
    reference and ``n_nuisance`` renders of the very same configuration with other seeds
    (other background texture and sensor noise).

    Parameters
    ----------
    robot : snakelab.robot.Robot
        The robot.
    rig : snakelab.camera.StereoRig
        The cameras.
    config : array_like, shape (n_seg, 2)
        The reference configuration [rad].
    segmenter : snakelab.segmentation.ColorSegmenter
        A fitted segmenter.
    segment : int
        Index of the turning segment (``-1``: the distal one).
    turns_deg : sequence of float
        Turns of its bending plane [deg].
    n_nuisance : int
        Re-renders of the reference configuration for the noise floor (>= 1).
    render_options : mapping or None
        ``render_stereo`` keywords.
    seed : int
        Render seed of the reference and of the turns (the nuisance renders use
        ``seed + 1 ..``).

    Returns
    -------
    dict
        ``turns_deg``, ``segment`` (1-based), ``names`` and ``dims`` of the two
        descriptors, and per name: ``change`` (per turn), ``floor``, ``turn_at_floor``
        (the smallest turn whose change reaches the floor, interpolated [deg]);
        ``radial_left`` and ``hog_left`` (per turn, the left camera's half).

    Raises
    ------
    ValueError
        ``n_nuisance`` below 1.
    """
    from ..render import render_stereo

    n_nuisance = check_positive_int(n_nuisance, "n_nuisance")
    options = dict(render_options or {})
    k = int(np.arange(robot.n_segments)[segment])
    turns = np.asarray(turns_deg, dtype=float)
    ref = _segment_descriptors(segmenter, render_stereo(robot, rig, config, seed, **options), k)
    sweep = [_segment_descriptors(segmenter, render_stereo(robot, rig, _turned(config, k, t), seed, **options), k)
             for t in turns]
    noise = [_segment_descriptors(segmenter, render_stereo(robot, rig, config, seed + 1 + s, **options), k)
             for s in range(n_nuisance)]
    names = ["radial histogram", "HoG"]
    out = {"turns_deg": turns.tolist(), "segment": k + 1, "names": names,
           "dims": [int(ref[0].size), int(ref[1].size)], "change": {}, "floor": {}, "turn_at_floor": {}}
    for j, name in enumerate(names):
        change = D.relative_change(np.array([s[j] for s in sweep]), ref[j])
        floor = float(np.mean(D.relative_change(np.array([s[j] for s in noise]), ref[j])))
        out["change"][name] = change.tolist()
        out["floor"][name] = floor
        out["turn_at_floor"][name] = float(np.interp(floor, np.maximum.accumulate(change), turns))
    out["radial_left"] = np.array([s[0][:ref[0].size // 2] for s in sweep]).tolist()
    out["hog_left"] = np.array([s[1][:ref[1].size // 2] for s in sweep]).tolist()
    return out


def segmentation_gap(H, H_reference) -> list[float]:
    """Per segment, the median relative change from reference-mask descriptors to K-means ones.

    Parameters
    ----------
    H : array_like, shape (n_frames, n_seg, D)
        Descriptors from K-means masks.
    H_reference : array_like, shape (n_frames, n_seg, D)
        The same frames' descriptors from the renderer's exact masks.

    Returns
    -------
    list of float
        One median (over the frames where both are finite) per segment.

    Raises
    ------
    ValueError
        The shapes differ.

    Examples
    --------
    >>> H_ref = np.ones((4, 2, 3))
    >>> [round(g, 6) for g in segmentation_gap(H_ref * 1.1, H_ref)]
    [0.1, 0.1]
    """
    H, H_ref = np.asarray(H, dtype=float), np.asarray(H_reference, dtype=float)
    if H.shape != H_ref.shape or H.ndim != 3:
        raise ValueError(f"H and H_reference must be (n_frames, n_seg, D) of one shape, got {H.shape} "
                         f"and {H_ref.shape}")
    gap = np.linalg.norm(H - H_ref, axis=-1) / np.linalg.norm(H_ref, axis=-1)
    return [float(np.nanmedian(gap[:, k])) for k in range(H.shape[1])]


def _roughness(h):
    """Mean absolute step between neighbouring bins (wrapped) per vote: 0 for a flat histogram."""
    return np.abs(np.diff(h, axis=-1, append=h[..., :1])).sum(-1) / h.sum(-1)


def mask_traits(H, H_reference) -> dict:
    """Per segment, how K-means descriptors differ from those of exact masks: votes and jaggedness.

    Every camera half of a radial stereo descriptor sums to its number of edge pixels (one
    vote each); its *roughness* is the sum of the absolute steps between neighbouring bins
    (wrapped at +-180 deg) divided by the votes, so a smoother histogram has a lower one.

    Parameters
    ----------
    H : array_like, shape (n_frames, n_seg, 2 * n_bins)
        Stereo descriptors from K-means masks.
    H_reference : array_like, shape (n_frames, n_seg, 2 * n_bins)
        The same frames' descriptors from the renderer's exact masks.

    Returns
    -------
    dict
        Lists per segment, medians over the frames and both cameras where both are finite:
        ``edge_pixel_ratio`` (K-means votes / reference votes), ``roughness`` and
        ``roughness_reference``.

    Raises
    ------
    ValueError
        The shapes differ or the descriptor length is odd.

    Examples
    --------
    >>> ref = np.tile(np.r_[np.ones(4), 3 * np.ones(4)], (1, 1, 2))   # one frame, one segment, 2 x 8 bins
    >>> r = mask_traits(ref + 0.5, ref)
    >>> r["edge_pixel_ratio"], r["roughness"] < r["roughness_reference"]
    ([1.25], True)
    """
    H, H_ref = np.asarray(H, dtype=float), np.asarray(H_reference, dtype=float)
    if H.shape != H_ref.shape or H.ndim != 3 or H.shape[2] % 2:
        raise ValueError(f"H and H_reference must be (n_frames, n_seg, 2 * n_bins) of one shape, got {H.shape} "
                         f"and {H_ref.shape}")
    halves = [np.stack(np.split(x, 2, axis=-1)) for x in (H, H_ref)]  # (camera, frame, segment, bins)
    votes = [x.sum(-1) for x in halves]
    ratio, rough, rough_ref = votes[0] / votes[1], _roughness(halves[0]), _roughness(halves[1])
    ok = np.isfinite(ratio) & np.isfinite(rough) & np.isfinite(rough_ref)
    out = {"edge_pixel_ratio": [], "roughness": [], "roughness_reference": []}
    for k in range(H.shape[1]):
        m = ok[:, :, k]
        for key, x in (("edge_pixel_ratio", ratio), ("roughness", rough), ("roughness_reference", rough_ref)):
            out[key].append(float(np.median(x[:, :, k][m])))
    return out


def cross_segmentation(H_train, H_other, E, train_fraction: float = 0.5, n_permutations: int = 3, seed=0,
                       estimator=None) -> dict:
    """The estimation error when test frames are segmented otherwise than the training frames.

    On every frame split the estimator is fitted on ``H_train`` of the training frames and
    tested on the test frames' descriptors of both kinds: ``H_train`` (matched) and
    ``H_other`` (crossed). If the estimator has learnt traits of its training segmentation
    (a systematic rim, say), the crossed error is the larger.

    Parameters
    ----------
    H_train : array_like, shape (n_frames, n_seg, D)
        Descriptors the estimator trains on (e.g. from K-means masks).
    H_other : array_like, shape (n_frames, n_seg, D)
        The same frames' descriptors from the other segmentation.
    E : array_like, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    train_fraction : float in (0, 1)
        Training share of every split.
    n_permutations : int >= 1
        Random frame splits (``frame_splitter``).
    seed : int
        Seed of the splits.
    estimator : ConfigurationEstimator or None
        None: ``ConfigurationEstimator.paper()``; cloned for every split.

    Returns
    -------
    dict
        ``matched_deg`` and ``crossed_deg``: the pooled per-axis median error of every split
        [deg].

    Raises
    ------
    ValueError
        The descriptor arrays differ in shape.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> E = rng.uniform(-1.0, 1.0, (60, 3, 3))
    >>> H = np.tanh(E @ rng.normal(size=(3, 12)))
    >>> r = cross_segmentation(H, H + 0.3, E, n_permutations=2)
    >>> len(r["matched_deg"]), all(c > m for m, c in zip(r["matched_deg"], r["crossed_deg"]))
    (2, True)
    """
    from sklearn.base import clone

    from ..estimation import ConfigurationEstimator
    from .common import frame_splitter

    H_a, H_b, E = (np.asarray(x, dtype=float) for x in (H_train, H_other, E))
    if H_a.shape != H_b.shape:
        raise ValueError(f"H_train and H_other must have one shape, got {H_a.shape} and {H_b.shape}")
    base = ConfigurationEstimator.paper() if estimator is None else estimator
    out = {"matched_deg": [], "crossed_deg": []}
    for train, test in frame_splitter(train_fraction, n_permutations, seed).split(H_a):
        est = clone(base).fit(H_a[train], E[train])
        for key, H in (("matched_deg", H_a), ("crossed_deg", H_b)):
            out[key].append(float(metrics.error_summary(est.predict(H[test]), E[test])["overall"]))
    return out
