"""Images in, angles out: a stereo pipeline composed of a segmenter, a descriptor, input checks and an estimator.

``StereoPipeline`` chains the paper's stages (Sec. IV-A to IV-D) for stereo pairs of uint8
BGR images, each a part it is composed of:

1. an optional **preprocessing** step applied to every pair before segmentation
   (``preprocess``: undistortion or rectification, ``snakelab.preprocess``);
2. a **segmenter** fitted on one training frame: by default ``segmentation.make_segmenter``'s
   ``ColorSegmenter`` (clusters matched automatically to the marker colours, BGR, one per
   segment; the robot's by default) with ``ROBUST_SEGMENTATION``, or any unfitted segmenter
   given as ``segmenter``;
3. a registered **descriptor** of every segment (``descriptor="radial"``, the paper's radial
   histogram; ``descriptors.register_descriptor`` adds one), made through
   ``descriptors.describe_stereo``, the one path from an image pair to descriptors;
4. the **input checks** (``input_checks.InputModel``), learned from the training frames: a
   segment that is a fragment, unlike every training segment or inconsistent between the
   cameras is a NaN row, and a frame that contradicts the training frames (RGB order, marker
   colours out of order, left and right swapped) gives a ``SuspiciousInputWarning`` (or a
   ``ValueError`` with ``on_suspicious_input="raise"``; the RGB order is also caught when
   the segmenter is fitted);
5. an **estimator**: a registered one by name (``method``, ``estimation.make_estimator``:
   the cascade by default, or the paper's) or any scikit-learn regressor (``estimator``,
   pooled over segments by ``estimation.as_frame_regressor``). An estimator whose ``fit``
   and ``predict`` take ``geometry=`` also gets the segments' image geometry
   (``geometry.stereo_geometry`` of the same edge pixels).

``predict(left, right)`` returns the ZYX Euler angles ``(n_seg, 3)`` in radians of every
segment's end disk in the base frame, with a NaN row for a segment that is not estimated
while the others still are (Sec. V). ``predict``, ``predict_many``, ``descriptors``,
``descriptors_many`` and ``track`` take one path: preprocess, describe, check, estimate.
Nothing in it depends on snakelab's renderer or on a camera calibration: any image pair
with the marker colours works. ``save`` writes the fitted pipeline, every part included,
to one ``.skops`` file (``snakelab.persistence``); ``load`` reads it back, checked.

Optionally (``roi``) only a fixed image region is processed, e.g. the region the robot
covered in the training frames (``roi="auto"``): the per-pixel colour conversion and
labelling dominate the cost of a frame, and the robot fills only part of the view. The
segmenter is still fitted on the whole first frame, and labelling is per pixel, so a
robot inside the region gets exactly the descriptors (and estimates) of the whole image.
Pixel boxes are ``(x0, y0, x1, y1)``, half-open.
"""

from __future__ import annotations

import inspect
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import cv2
import numpy as np
from sklearn.base import BaseEstimator, clone
from sklearn.utils.validation import check_is_fitted, has_fit_parameter
from tqdm.auto import tqdm

from . import persistence
from ._checks import as_float_array, check_int_range, check_number_range, check_pixel_box
from .descriptors import StereoDescription, describe_stereo, get_descriptor
from .estimation import as_frame_regressor, make_estimator
from .geometry import stereo_geometry
from .input_checks import DEFAULT_MAX_NOVELTY, InputModel
from .metrics import error_summary
from .segmentation import SuspiciousInputWarning, check_image, make_segmenter

__all__ = ["DEFAULT_MAX_NOVELTY", "ON_SUSPICIOUS_INPUT", "PAPER_SEGMENTATION", "ROBUST_SEGMENTATION",
           "InputModel", "StereoPipeline", "SuspiciousInputWarning"]

ON_SUSPICIOUS_INPUT = ("warn", "raise", "ignore")
"""What ``StereoPipeline`` does when an input contradicts what it learned in training."""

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


# ---------------------------------------------------------------- parameters, checked in one table

def _flag(name: str):
    def check(value) -> bool:
        if not isinstance(value, (bool, np.bool_)):
            raise TypeError(f"{name} must be True or False, got {value!r}")
        return bool(value)
    return check


def _on_suspicious(value) -> str:
    if value not in ON_SUSPICIOUS_INPUT:
        raise ValueError(f"on_suspicious_input must be one of {ON_SUSPICIOUS_INPUT}, got {value!r}")
    return value


_PARAMETERS = MappingProxyType({
    "min_area_fraction": lambda v: check_number_range(v, "min_area_fraction", 0.0, 1.0,
                                                      "(of the segment's median training area)"),
    "max_novelty": lambda v: None if v is None else check_number_range(
        v, "max_novelty", 0.0, 1000.0, "(factor of the training distances), or None", low_open=True),
    "stereo_check": _flag("stereo_check"),
    "on_suspicious_input": _on_suspicious,
    "roi_margin": lambda v: check_int_range(v, "roi_margin", 0, 10_000),
    "progress": _flag("progress"),
})
"""The check of each scalar parameter of ``StereoPipeline`` (the parts are checked where they are built)."""


def _checked(params: dict) -> dict:
    """Every parameter of ``_PARAMETERS`` checked (errors name the parameter and its range)."""
    return {name: check(params[name]) for name, check in _PARAMETERS.items()}


def _descriptor_options(name, options) -> dict:
    """The registered descriptor's options, checked and completed (``Descriptor.check_options``)."""
    entry = get_descriptor(name)
    if options is not None and not isinstance(options, dict):
        raise TypeError(f"descriptor_options must be a dict or None, got {type(options).__name__}")
    try:
        return entry.check_options(**(options or {}))
    except TypeError as exc:
        raise TypeError(f"descriptor_options has an option the {name!r} descriptor does not take: {exc}") from None


def _new_segmenter(params: dict, n_seg: int):
    """An unfitted segmenter: a clone of ``segmenter``, or ``make_segmenter``'s from the colour spec."""
    spec = {k: params[k] for k in ("segment_colors", "n_clusters", "segmenter_options")}
    if params["segmenter"] is not None:
        given = sorted(k for k, v in spec.items() if v is not None)
        if given:
            raise ValueError(f"give either segmenter= or {', '.join(given)}, not both")
        seg = params["segmenter"]
        if not all(callable(getattr(seg, m, None)) for m in ("fit", "segment_edges", "masks")):
            raise TypeError("segmenter must have fit(image), segment_edges(image, region) and masks(image) "
                            f"(e.g. snakelab.segmentation.ColorSegmenter), got {type(seg).__name__}")
        return clone(seg, safe=False)
    opts = spec["segmenter_options"]
    if opts is not None and not isinstance(opts, dict):
        raise TypeError(f"segmenter_options must be a dict or None, got {type(opts).__name__}")
    return make_segmenter(n_seg, spec["segment_colors"], spec["n_clusters"], {**ROBUST_SEGMENTATION, **(opts or {})})


def _new_estimator(estimator, method):
    """A fresh frame estimator: a clone of ``estimator`` (pooled if need be), or the registered ``method``."""
    if estimator is None:
        return make_estimator(method)
    if method != "cascade":
        raise ValueError(f"give either estimator= or method={method!r}, not both")
    return clone(as_frame_regressor(estimator))


def _fitted_preprocess(preprocess, lefts, rights):
    """A clone of the preprocessing step, fitted on the training pairs if it has ``fit`` (None: none)."""
    if preprocess is None:
        return None
    if not callable(getattr(preprocess, "transform", None)):
        raise TypeError("preprocess must have transform(left, right) -> (left, right) (e.g. "
                        f"snakelab.preprocess.StereoUndistort), or be None; got {type(preprocess).__name__}")
    step = clone(preprocess, safe=False)
    return step.fit(lefts, rights) if callable(getattr(step, "fit", None)) else step


def _check_fit_frame(fit_frame, n: int) -> int:
    if isinstance(fit_frame, bool) or not isinstance(fit_frame, (int, np.integer)):
        raise TypeError(f"fit_frame must be an integer index of a training frame, got {fit_frame!r}")
    if not 0 <= fit_frame < n:
        raise ValueError(f"fit_frame must index a training frame (0..{n - 1}), got {fit_frame}")
    return int(fit_frame)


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
        return list(images)
    except TypeError:
        raise TypeError(f"{name} must be a sequence of (H, W, 3) uint8 BGR images, "
                        f"got {type(images).__name__}") from None


def _image_pairs(lefts, rights) -> tuple[list, list]:
    lefts, rights = _as_image_list(lefts, "lefts"), _as_image_list(rights, "rights")
    if len(lefts) != len(rights):
        raise ValueError(f"lefts and rights must hold the same number of images, got "
                         f"{len(lefts)} and {len(rights)}")
    return lefts, rights


def _training_set(lefts, rights, E):
    """The training images and angles, checked: one ``(n, n_seg, 3)`` angle array per pair."""
    lefts, rights = _as_image_list(lefts, "lefts"), _as_image_list(rights, "rights")
    E = as_float_array(E, "E")
    if E.ndim != 3 or E.shape[2] != 3:
        raise ValueError(f"E must have shape (n_frames, n_seg, 3) (ZYX Euler angles in rad), got {E.shape}")
    if len(lefts) != len(E) or len(rights) != len(E):
        raise ValueError(f"lefts ({len(lefts)}), rights ({len(rights)}) and E ({len(E)}) must "
                         "hold the same number of frames")
    if len(E) == 0:
        raise ValueError("fit needs at least one training frame")
    return lefts, rights, E


def _report(problems, when: str, action: str) -> None:
    """Warn about (or refuse) a suspicious input, as ``on_suspicious_input`` (``action``) says.

    Called from a helper of a public method: the warning names the line that called that method.
    """
    if not problems or action == "ignore":
        return
    message = f"suspicious input {when}: " + "; ".join(problems)
    if action == "raise":
        raise ValueError(message)
    warnings.warn(message, SuspiciousInputWarning, stacklevel=4)


# ---------------------------------------------------------------- the describe stage

@dataclass(frozen=True, eq=False)
class _Describe:
    """The describe stage of a pipeline: preprocessing, the fitted segmenter, the region, the
    visibility areas and the registered descriptor, applied to image pairs of ``image_size``."""

    segmenter: object
    preprocess: object
    image_size: tuple
    roi: tuple | None
    min_area: object
    descriptor: str
    options: dict

    def pair(self, left, right, names=("left", "right")) -> StereoDescription:
        for image, name in zip((left, right), names, strict=True):
            image = check_image(image, name)
            if (image.shape[1], image.shape[0]) != self.image_size:
                raise ValueError(f"{name} must have the fitted size (width, height) = "
                                 f"{self.image_size}, got {(image.shape[1], image.shape[0])}")
        if self.preprocess is not None:
            left, right = self.preprocess.transform(left, right)
        return describe_stereo(left, right, self.segmenter, descriptor=self.descriptor, region=self.roi,
                               min_area=self.min_area, **self.options)

    def pairs(self, lefts, rights, progress: bool) -> list[StereoDescription]:
        lefts, rights = _image_pairs(lefts, rights)
        pairs = tqdm(zip(lefts, rights, strict=True), total=len(lefts), disable=not progress, desc="descriptors")
        return [self.pair(a, b, (f"lefts[{i}]", f"rights[{i}]")) for i, (a, b) in enumerate(pairs)]


def _fit_segmenter(seg, image, n_seg: int, action: str):
    """``seg`` fitted on the fit frame; its suspicious-input warnings go through ``_report``."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        seg.fit(image)
    for w in caught:  # the segmenter's own warnings, the suspicious ones as we are told
        if issubclass(w.category, SuspiciousInputWarning):
            _report([str(w.message)], "in the fit frame", action)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if seg.n_segments_ != n_seg:
        raise ValueError(f"the segmenter has {seg.n_segments_} segments, E has {n_seg}")
    return seg


def _region(roi, lefts, rights, seg, prep, frame_size, margin: int, progress: bool):
    """The ``(x0, y0, x1, y1)`` region to label: the whole frame, the given box, or for ``"auto"``
    the bounding box (grown by ``margin``) of every segment pixel in the training images."""
    W, H = frame_size
    if roi is None:
        return None
    if not (isinstance(roi, str) and roi == "auto"):
        return check_pixel_box(roi, frame_size, "roi", accepted="None, 'auto' or ")
    lo, hi = np.array([np.inf, np.inf]), np.array([-np.inf, -np.inf])
    for left, right in tqdm(zip(lefts, rights, strict=True), total=len(lefts), disable=not progress, desc="region"):
        for image in (left, right) if prep is None else prep.transform(left, right):
            x, y, w, h = cv2.boundingRect(seg.masks(image).any(axis=0).view(np.uint8))
            if w > 0 and h > 0:
                lo, hi = np.minimum(lo, [x, y]), np.maximum(hi, [x + w, y + h])
    if not np.all(np.isfinite(lo)):
        return 0, 0, W, H
    return (max(int(lo[0]) - margin, 0), max(int(lo[1]) - margin, 0),
            min(int(hi[0]) + margin, W), min(int(hi[1]) + margin, H))


def _learn_checks(stage: _Describe, lefts, rights, settings: dict, image_size, when: str):
    """Describe the training pairs (no area threshold) and learn the input model from them."""
    descs = stage.pairs(lefts, rights, settings["progress"])
    if not descs:
        raise ValueError("lefts and rights must hold at least one training image each")
    model, H, problems = InputModel.learn(descs, image_size, settings["min_area_fraction"],
                                          stage.options.get("min_points", 1), settings["max_novelty"],
                                          settings["stereo_check"])
    _report(problems, when, settings["on_suspicious_input"])
    return model, H, descs


def _geometry(descriptions, H) -> np.ndarray:
    """``geometry.stereo_geometry`` of described pairs, NaN where ``H`` is NaN."""
    G = np.stack([stereo_geometry(d) for d in descriptions])
    G[~np.all(np.isfinite(H), axis=-1)] = np.nan
    return G


def _estimates(estimator, H, descriptions) -> np.ndarray:
    """The estimator's angles of trusted descriptors, with their geometry if its ``predict`` takes it."""
    if len(H) == 0:
        return np.empty(H.shape[:2] + (3,))
    try:
        geometry = "geometry" in inspect.signature(estimator.predict).parameters
    except (TypeError, ValueError):
        geometry = False
    return estimator.predict(H, **({"geometry": _geometry(descriptions, H)} if geometry else {}))


def _check_tracker(tracker, candidates, n_segments: int) -> None:
    if not callable(getattr(tracker, "run", None)):
        raise TypeError("tracker must be a fitted snakelab.tracking.ConfigurationTracker (anything with "
                        f"run(E, candidates=None)), got {type(tracker).__name__}")
    check_is_fitted(tracker)
    n = getattr(tracker, "n_segments_", n_segments)
    if n != n_segments:
        raise ValueError(f"tracker was fitted for {n} segments, the pipeline has {n_segments}")
    if candidates is not None and not callable(getattr(candidates, "candidates", None)):
        raise TypeError("candidates must be a fitted snakelab.tracking.NeighbourCandidates (anything with "
                        f"candidates(H)) or None, got {type(candidates).__name__}")


def _probe_pair(image_size, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A fixed stereo pair of ``image_size``: blocks of 16 x 16 px in random colours (some of them
    the segments' colours), for the check of a loaded pipeline."""
    W, H = image_size
    blocks = np.random.default_rng(seed).integers(0, 256, (2, -(-H // 16), -(-W // 16), 3), dtype=np.uint8)
    pair = np.repeat(np.repeat(blocks, 16, axis=1), 16, axis=2)[:, :H, :W]
    return np.ascontiguousarray(pair[0]), np.ascontiguousarray(pair[1])


class StereoPipeline(BaseEstimator):
    """Stereo images -> per-segment ZYX Euler angles (the paper's whole method), composed of parts.

    A scikit-learn-style estimator: the constructor stores its arguments untouched,
    ``fit`` checks them, does all the work and returns ``self``, learned state ends in ``_``;
    a ``fit`` that raises leaves the previously fitted pipeline exactly as it was.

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
    segmenter : segmenter or None
        Instead of the three above: an unfitted segmenter to clone and fit on frame
        ``fit_frame`` (``fit(image)``, ``segment_edges(image, region)`` returning
        ``segmentation.SegmentEdges``, ``masks(image)``, ``n_segments_``), e.g. a
        ``ColorSegmenter`` of your own settings.
    descriptor : str
        A registered descriptor (``descriptors.descriptor_names()``): ``"radial"`` (the
        paper's radial histogram), ``"hog"``, or one of your own.
    descriptor_options : dict or None
        Its options (radial: ``n_bins``, ``sigma``, ``normalize``, ``subbin``, ``min_points``,
        ``descriptors.check_radial_options``), checked by the descriptor; None: its defaults.
    preprocess : object or None
        A step applied to every image pair before segmentation (``snakelab.preprocess``:
        ``transform(left, right)``, and ``fit(lefts, rights)`` if it learns), e.g.
        ``preprocess.StereoUndistort``; cloned and fitted on the training pairs.
    estimator : scikit-learn regressor or None
        The estimator to clone and fit: one that takes frames (snakelab's), or any other
        regressor, pooled over segments (``estimation.as_frame_regressor``). None: the one
        ``method`` names.
    method : str
        Without ``estimator``: a registered estimator (``estimation.estimator_names()``):
        ``"cascade"`` (default: the PCA level and context weights cross-validated on the
        training frames, fed the segments' image geometry) or ``"paper"``.
    min_area_fraction : float
        In ``[0, 1]``: a segment whose mask covers less than this fraction of its median
        area in the training frames (in either camera) is not visible (NaN row), in
        training and at predict time: a fragment such as an anti-aliased rim gives no
        estimate rather than a wrong one.
    max_novelty : float or None
        The novelty check (``InputModel.max_novelty``), in ``(0, 1000]``: a segment's
        descriptor farther from the training descriptors than this factor times their
        own neighbour distances is NaN, not estimated. None: off.
    stereo_check : bool
        The stereo row check (``InputModel.row_tolerance``): a segment whose top or bottom
        edge row differs between the cameras more than in training is NaN (a distractor
        merged into its mask in one view). False: off.
    on_suspicious_input : {"warn", "raise", "ignore"}
        When a frame contradicts the training frames (``snakelab.input_checks``):
        ``SuspiciousInputWarning``, ``ValueError``, or nothing.
    fit_frame : int
        Index of the training frame the segmenter is fitted on (default the first).
    roi : None, "auto" or sequence of 4 int
        Image region ``(x0, y0, x1, y1)`` to process, the same in both cameras, in pixels
        (half-open). None (default): the whole image. "auto": the bounding box of every
        pixel labelled as a segment in the training images, grown by ``roi_margin``;
        anything of the robot outside it is not seen at predict time.
    roi_margin : int
        Pixels added on every side of the "auto" region, in ``[0, 10000]``.
    progress : bool
        Show a tqdm bar while describing the training frames.

    Attributes
    ----------
    preprocess_ : object or None
        The fitted preprocessing step.
    segmenter_ : segmenter
        Fitted on frame ``fit_frame`` (after preprocessing).
    descriptor_options_ : dict
        The descriptor's options, checked and completed.
    input_model_ : InputModel
        What the training frames looked like (visibility, chain, left/right, novelty, rows).
    estimator_ : estimator
        Fitted on every trusted training segment (frame protocol).
    n_segments_ : int
        Segments.
    image_size_ : tuple of int
        ``(W, H)`` of the input frames.
    roi_ : tuple of int
        ``(x0, y0, x1, y1)``, the whole (preprocessed) frame when ``roi`` is None.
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
    >>> pipe = StereoPipeline(method="paper", descriptor_options={"n_bins": 60})
    >>> pipe = pipe.fit([f.left for f in frames[:30]], [f.right for f in frames[:30]],
    ...                 robot.euler_targets(configs[:30]))
    >>> pipe.predict(frames[35].left, frames[35].right).shape, pipe.descriptors_many([], []).shape
    ((3, 3), (0, 3, 120))
    """

    def __init__(self, segment_colors=None, n_clusters=None, segmenter_options=None, *, segmenter=None,
                 descriptor="radial", descriptor_options=None, preprocess=None, estimator=None, method="cascade",
                 min_area_fraction=0.2, max_novelty=DEFAULT_MAX_NOVELTY, stereo_check=True,
                 on_suspicious_input="warn", fit_frame=0, roi=None, roi_margin=16, progress=False):
        self.segment_colors = segment_colors
        self.n_clusters = n_clusters
        self.segmenter_options = segmenter_options
        self.segmenter = segmenter
        self.descriptor = descriptor
        self.descriptor_options = descriptor_options
        self.preprocess = preprocess
        self.estimator = estimator
        self.method = method
        self.min_area_fraction = min_area_fraction
        self.max_novelty = max_novelty
        self.stereo_check = stereo_check
        self.on_suspicious_input = on_suspicious_input
        self.fit_frame = fit_frame
        self.roi = roi
        self.roi_margin = roi_margin
        self.progress = progress

    # ------------------------------------------------------------------ fitting
    def fit(self, lefts, rights, E):
        """Fit the preprocessing, the segmenter, the input checks and the estimator.

        The preprocessing step is fitted on the training pairs, the segmenter on frame
        ``fit_frame``, every training pair is described, the input model is learned, and
        the estimator is fitted on every trusted segment. Nothing is stored until the last
        step has succeeded.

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
        lefts, rights, E = _training_set(lefts, rights, E)
        n_seg = E.shape[1]
        fit_frame = _check_fit_frame(self.fit_frame, len(E))
        params = self.get_params(deep=False)
        settings = _checked(params)
        options = _descriptor_options(self.descriptor, self.descriptor_options)
        est = _new_estimator(self.estimator, self.method)
        first = check_image(lefts[fit_frame], "lefts[fit_frame]")
        image_size = (first.shape[1], first.shape[0])
        prep = _fitted_preprocess(self.preprocess, lefts, rights)
        if prep is not None:
            first = prep.transform(first, check_image(rights[fit_frame], "rights[fit_frame]"))[0]
        seg = _fit_segmenter(_new_segmenter(params, n_seg), first, n_seg, settings["on_suspicious_input"])
        frame_size = (first.shape[1], first.shape[0])
        roi = _region(self.roi, lefts, rights, seg, prep, frame_size, settings["roi_margin"], settings["progress"])
        stage = _Describe(seg, prep, image_size, roi, 0, self.descriptor, options)
        model, H, descs = _learn_checks(stage, lefts, rights, settings, frame_size, "in the training frames")
        est.fit(H, E, **({"geometry": _geometry(descs, H)} if has_fit_parameter(est, "geometry") else {}))
        # every learned attribute is set together, after the last step that can raise
        self.preprocess_, self.segmenter_, self.descriptor_options_ = prep, seg, options
        self.input_model_, self.estimator_, self.n_segments_ = model, est, n_seg
        self.image_size_, self.roi_ = image_size, (0, 0) + frame_size if roi is None else roi
        self.n_train_frames_ = len(E)
        self.n_invisible_train_ = int(np.sum(~np.all(np.isfinite(H), axis=-1)))
        return self

    @classmethod
    def from_fitted(cls, segmenter, estimator, roi=None, *, lefts=None, rights=None, descriptor="radial",
                    descriptor_options=None, min_area_fraction=0.2, max_novelty=DEFAULT_MAX_NOVELTY,
                    stereo_check=True, on_suspicious_input="warn") -> StereoPipeline:
        """A ready pipeline from an already fitted segmenter and estimator.

        For estimators trained on cached descriptors (``snakelab.features``): pass the
        segmenter that made them (``features.fit_segmenter(dataset)``) and the same
        descriptor and options. The input checks need training images: give some
        (``lefts``, ``rights``, e.g. a few dozen training frames); without them every
        segment with a mask counts as visible and nothing is checked.

        Parameters
        ----------
        segmenter : segmenter
            Fitted (e.g. a ``ColorSegmenter``).
        estimator : estimator
            Fitted, taking frames (snakelab's estimators, ``estimation.PooledRegressor``),
            on descriptors of the descriptor's length.
        roi : sequence of 4 int or None
            ``(x0, y0, x1, y1)``: only that region of the (full-size) frames is labelled.
        lefts, rights : sequence of numpy.ndarray or None
            Training images to learn the input model from.
        descriptor, descriptor_options, min_area_fraction, max_novelty, stereo_check, on_suspicious_input
            As for ``StereoPipeline`` (the last four are unused without training images
            but ``on_suspicious_input``).

        Returns
        -------
        StereoPipeline
            Fitted.

        Raises
        ------
        TypeError
            On an unfitted segmenter, a wrong estimator or unknown options.
        ValueError
            If the estimator's feature count does not match the descriptor's length or the
            region does not fit the images.
        """
        if not (callable(getattr(segmenter, "segment_edges", None)) and hasattr(segmenter, "n_segments_")):
            raise TypeError("segmenter must be a fitted segmenter (e.g. snakelab.segmentation.ColorSegmenter), "
                            f"got {type(segmenter).__name__}")
        if not getattr(estimator, "takes_frames", False):
            raise TypeError("estimator must be a fitted estimator that takes frames (snakelab's estimators, "
                            f"estimation.PooledRegressor), got {type(estimator).__name__}")
        check_is_fitted(estimator, "n_features_in_")
        pipe = cls(segmenter=segmenter, estimator=estimator, roi=roi, descriptor=descriptor,
                   descriptor_options=descriptor_options, min_area_fraction=min_area_fraction,
                   max_novelty=max_novelty, stereo_check=stereo_check, on_suspicious_input=on_suspicious_input)
        settings = _checked(pipe.get_params(deep=False))
        options = _descriptor_options(descriptor, descriptor_options)
        length = get_descriptor(descriptor).length(options)
        if estimator.n_features_in_ != length:
            raise ValueError(f"the estimator expects {estimator.n_features_in_} features, the {descriptor!r} "
                             f"descriptor gives {length}")
        size = tuple(segmenter.image_size_)
        box = None if roi is None else check_pixel_box(roi, size, "roi", accepted="None or ")
        model, stage = InputModel.off(segmenter.n_segments_), _Describe(segmenter, None, size, box, 0, descriptor,
                                                                          options)
        if lefts is not None or rights is not None:
            if lefts is None or rights is None:
                raise TypeError("give both lefts and rights (training images), or neither")
            model = _learn_checks(stage, lefts, rights, {**settings, "progress": False}, size,
                                  "in the training images")[0]
        pipe.preprocess_, pipe.segmenter_, pipe.descriptor_options_ = None, segmenter, options
        pipe.input_model_, pipe.estimator_, pipe.n_segments_ = model, estimator, segmenter.n_segments_
        pipe.image_size_, pipe.roi_ = size, (0, 0) + size if box is None else box
        return pipe

    # ------------------------------------------------------------------ the one path
    def _run(self, lefts, rights, progress=None, check=None) -> tuple[np.ndarray, list]:
        """Preprocess, describe and check a batch: its trusted descriptors and their descriptions.

        ``check``: None (no report), ``"pair"`` (one pair, reported without frame numbers)
        or ``"batch"``; suspicious input is reported as ``on_suspicious_input`` says.
        """
        check_is_fitted(self, "input_model_")
        whole = tuple(self.roi_) == (0, 0) + tuple(getattr(self.segmenter_, "image_size_", ()))
        stage = _Describe(self.segmenter_, self.preprocess_, self.image_size_, None if whole else self.roi_,
                          self.input_model_.min_area, self.descriptor, self.descriptor_options_)
        descs = stage.pairs(lefts, rights, self.progress if progress is None else progress)
        if not descs:
            length = get_descriptor(self.descriptor).length(self.descriptor_options_)
            return np.empty((0, self.n_segments_, length)), descs
        if check is not None:
            action = _on_suspicious(self.on_suspicious_input)
            if action != "ignore":
                problems = self.input_model_.check(descs)
                if check == "pair":
                    problems = [p.replace("frame(s) [0]: ", "") for p in problems]
                _report(problems, "in this stereo pair" if check == "pair" else f"in {len(descs)} stereo pairs",
                        action)
        return self.input_model_.trusted(descs), descs

    def descriptors(self, left, right) -> np.ndarray:
        """Stereo descriptors of one pair, as the estimator sees them.

        Parameters
        ----------
        left, right : numpy.ndarray, shape (H, W, 3), uint8
            BGR images of the fitted size.

        Returns
        -------
        numpy.ndarray, shape (n_seg, d)
            NaN rows: not visible or not trusted.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        TypeError, ValueError
            On bad images.
        """
        return self._run([left], [right], False)[0][0]

    def descriptors_many(self, lefts, rights, progress=None) -> np.ndarray:
        """Stereo descriptors of a batch of pairs, as the estimator sees them.

        Parameters
        ----------
        lefts, rights : sequence of numpy.ndarray or numpy.ndarray, shape (n, H, W, 3)
            uint8 BGR images of the fitted size.
        progress : bool or None
            tqdm bar (None: the ``progress`` parameter).

        Returns
        -------
        numpy.ndarray, shape (n, n_seg, d)
            NaN rows: not visible or not trusted.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        TypeError, ValueError
            On bad images or unequal counts.
        """
        return self._run(lefts, rights, progress)[0]

    def predict(self, left, right) -> np.ndarray:
        """ZYX Euler angles of every segment in one stereo pair.

        Parameters
        ----------
        left, right : numpy.ndarray, shape (H, W, 3), uint8
            BGR images of the fitted size.

        Returns
        -------
        numpy.ndarray, shape (n_seg, 3)
            Angles [rad]; NaN rows: not visible or not trusted.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        TypeError, ValueError
            On bad images (or, with ``on_suspicious_input="raise"``, a suspicious pair).

        Warns
        -----
        SuspiciousInputWarning
            If the pair contradicts the training frames (``snakelab.input_checks``).
        """
        H, descs = self._run([left], [right], False, "pair")
        return _estimates(self.estimator_, H, descs)[0]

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
            Angles [rad]; NaN rows: not visible or not trusted.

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
        H, descs = self._run(lefts, rights, progress, "batch")
        return _estimates(self.estimator_, H, descs)

    def track(self, lefts, rights, tracker, progress=None, candidates=None) -> np.ndarray:
        """Filtered ZYX Euler angles of a stereo sequence: ``predict_many``, then a tracker.

        The per-frame estimates (``predict_many``, the same checks and warnings) feed a
        fitted ``snakelab.tracking.ConfigurationTracker``, run over the sequence from a
        reset, causally (frame ``t``'s estimate uses frames ``<= t`` only).

        Parameters
        ----------
        lefts, rights : sequence of numpy.ndarray or numpy.ndarray, shape (n, H, W, 3)
            uint8 BGR images of the fitted size, in time order.
        tracker : snakelab.tracking.ConfigurationTracker
            Fitted (anything with ``run(E)`` / ``run(E, candidates)``).
        progress : bool or None
            tqdm bar (None: the ``progress`` parameter).
        candidates : snakelab.tracking.NeighbourCandidates or None
            If given (fitted on training descriptors), alternative per-frame estimates
            from the trusted descriptors (``candidates(H)``) the tracker may use where an
            estimate fails its gate.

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
        check_is_fitted(self, "estimator_")
        _check_tracker(tracker, candidates, self.n_segments_)
        H, descs = self._run(lefts, rights, progress, "batch")
        E = _estimates(self.estimator_, H, descs)
        if len(E) == 0:
            return E
        return tracker.run(E) if candidates is None else tracker.run(E, candidates.candidates(H))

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
    def _probe_outputs(self, seed: int = 0) -> np.ndarray:
        """Outputs of every part on fixed inputs, for ``snakelab.persistence``'s check of a load.

        A fixed pair of colour blocks (``_probe_pair``) through the one path (its raw and
        trusted descriptors and their estimates), and the estimates of up to four frames
        made of the input model's training descriptors.
        """
        left, right = _probe_pair(self.image_size_, seed)
        H, descs = self._run([left], [right], False)
        raw = descs[0].descriptors[None]
        refs = self.input_model_.references
        n = min([len(r) for r in refs] + [4])
        parts = [raw, H, _estimates(self.estimator_, raw, descs)]
        if n > 0:
            frames = np.stack([r[:n] for r in refs], axis=1)
            parts.append(_estimates(self.estimator_, frames, descs * n))
        return np.concatenate([np.ravel(p) for p in parts])

    def _persistence_probe(self) -> dict:
        return {"method": "_probe_outputs", "args": (), "kwargs": {}, "expected": self._probe_outputs()}

    def save(self, path) -> Path:
        """Write the fitted pipeline, every part included, to one ``.skops`` file.

        Through ``snakelab.persistence`` (no pickle, written atomically, with a digest and
        the outputs a load must reproduce bit for bit); its header's manifest names the
        segments, the image size, the descriptor and the estimator's class.

        Parameters
        ----------
        path : str or os.PathLike
            The file, with or without the ``.skops`` suffix; folders are created.

        Returns
        -------
        pathlib.Path
            The file written.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        TypeError
            A part that ``snakelab.persistence`` cannot store.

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
        >>> pipe = StereoPipeline(method="paper").fit(
        ...     [f.left for f in frames[:25]], [f.right for f in frames[:25]],
        ...     robot.euler_targets(configs[:25]))
        >>> path = pipe.save(pathlib.Path(tempfile.mkdtemp()) / "pipeline")
        >>> back = StereoPipeline.load(path)
        >>> f = frames[27]
        >>> path.suffix, bool(np.array_equal(back.predict(f.left, f.right), pipe.predict(f.left, f.right),
        ...                                  equal_nan=True))
        ('.skops', True)
        """
        check_is_fitted(self, "estimator_")
        est = type(self.estimator_)
        manifest = {"n_segments": int(self.n_segments_), "image_size": [int(v) for v in self.image_size_],
                    "descriptor": self.descriptor, "estimator": f"{est.__module__}.{est.__qualname__}"}
        return persistence.save(self, path, manifest=manifest)

    @classmethod
    def load(cls, path, trusted=()) -> StereoPipeline:
        """Read a pipeline written by ``save``; it predicts exactly as the saved one did.

        Parameters
        ----------
        path : str or os.PathLike
            As given to ``save`` (with or without the suffix).
        trusted : sequence of str
            Further ``module.qualname`` types to rebuild (a regressor or segmenter class of
            your own), besides those ``snakelab.persistence.TRUSTED_PREFIXES`` names.

        Returns
        -------
        StereoPipeline
            Fitted.

        Raises
        ------
        FileNotFoundError
            No such file.
        ValueError
            Not a saved ``StereoPipeline``, saved by an older snakelab (such as a ``.npz``
            + ``.json`` pair), modified since it was saved, holding a type snakelab does not
            load, or not reproducing the outputs it gave when saved.

        Examples
        --------
        >>> StereoPipeline.load("/nonexistent/pipeline")
        Traceback (most recent call last):
        ...
        FileNotFoundError: no saved snakelab file at /nonexistent/pipeline.skops
        """
        return persistence.load(path, kind=cls, trusted=tuple(trusted))
