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
   segment that is a fragment, unlike every training segment, inconsistent between the
   cameras or cut off by the border of the image (or of ``roi``) is a NaN row, and a frame
   that contradicts the training frames (RGB order, marker colours out of order, left and
   right swapped, identical left and right images) gives a ``SuspiciousInputWarning`` (or a
   ``ValueError`` with ``on_suspicious_input="raise"``; the RGB order is also caught when
   the segmenter is fitted). What the checks found in the training frames is kept
   (``fit_suspicions_``, saved with the model) and repeated at every later estimate;
5. an **estimator**: a registered one by name (``method``, ``estimation.make_estimator``:
   the cascade by default, or the paper's) or any scikit-learn regressor (``estimator``).

The estimator protocol: an estimator whose class sets ``takes_frames = True`` (snakelab's,
``estimation.PooledRegressor``) gets descriptors by frame and segment, ``(n_frames, n_seg, d)``
with a NaN row for a segment not visible, and angles ``(n_frames, n_seg, 3)``; any other
regressor is wrapped by ``estimation.as_frame_regressor`` (segments pooled, NaN rows
skipped). The image-position context is passed by keyword: if the estimator's ``fit``
(or ``predict``) has a ``geometry`` parameter, it gets ``geometry=`` the segments' image
geometry (``geometry.stereo_geometry`` of the same edge pixels, ``(n_frames, n_seg, 2, 7)``,
NaN where the descriptor is), otherwise it is called with the descriptors alone.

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
``track`` goes further: each frame of a sequence is labelled only in the box around the
robot of the frame before (grown by a fixed margin), and labelled again in the whole
region where the robot comes near a side of that box, a segment seen before is missing, or
the frame before showed no robot. Its descriptors are those of the whole region, unless a
blob of marker colours larger than the robot lies outside the box (the whole image would
then take that blob for the robot).
Pixel boxes are ``(x0, y0, x1, y1)``, half-open.
"""

from __future__ import annotations

import inspect
import warnings
from dataclasses import dataclass, replace
from types import MappingProxyType

import cv2
import numpy as np
from sklearn.base import BaseEstimator, clone
from sklearn.utils.validation import check_is_fitted
from tqdm.auto import tqdm

from . import persistence
from ._checks import as_float_array, check_angles_rad, check_int_range, check_number_range, check_pixel_box
from .augmentation import Augmentation
from .descriptors import StereoDescription, describe_stereo, get_descriptor
from .eigen_rbf import TooFewSamplesError
from .estimation import as_frame_regressor, make_estimator
from .geometry import stereo_geometry
from .input_checks import DEFAULT_MAX_NOVELTY, InputModel
from .metrics import error_summary
from .refinement import fit_pipeline_refiner, refine_descriptions
from .rig_drift import moved_box
from .segmentation import SuspiciousInputWarning, check_image, make_segmenter
from .tracking import TooFewFramesError, default_tracker

__all__ = ["DEFAULT_MAX_NOVELTY", "ON_SUSPICIOUS_INPUT", "PAPER_SEGMENTATION", "ROBUST_SEGMENTATION",
           "InputModel", "StereoPipeline", "SuspiciousInputWarning", "describe_stage", "stage_estimates"]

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


def _augmentation(value):
    if value is not None and not isinstance(value, Augmentation):
        raise TypeError(f"augment must be a snakelab.augmentation.Augmentation or None, got {type(value).__name__}")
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
    "refine": _flag("refine"),
    "augment": _augmentation,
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
    return lefts, rights, check_angles_rad(E, "E")  # before any image is described


def _report(problems, when: str, action: str, stacklevel: int = 4) -> None:
    """Warn about (or refuse) a suspicious input, as ``on_suspicious_input`` (``action``) says.

    Called from a helper of a public method (``stacklevel`` frames up from here): the warning
    names the line that called that method.
    """
    if not problems or action == "ignore":
        return
    message = f"suspicious input {when}: " + "; ".join(problems)
    if action == "raise":
        raise ValueError(message)
    warnings.warn(message, SuspiciousInputWarning, stacklevel=stacklevel)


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

    def pair(self, left, right, names=("left", "right"), region=None) -> StereoDescription:
        for image, name in zip((left, right), names, strict=True):
            image = check_image(image, name)
            if (image.shape[1], image.shape[0]) != self.image_size:
                raise ValueError(f"{name} must have the fitted size (width, height) = "
                                 f"{self.image_size}, got {(image.shape[1], image.shape[0])}")
        if self.preprocess is not None:
            left, right = self.preprocess.transform(left, right)
        return describe_stereo(left, right, self.segmenter, descriptor=self.descriptor,
                               region=self.roi if region is None else region, min_area=self.min_area, **self.options)

    def pairs(self, lefts, rights, progress: bool) -> list[StereoDescription]:
        lefts, rights = _image_pairs(lefts, rights)
        pairs = tqdm(zip(lefts, rights, strict=True), total=len(lefts), disable=not progress, desc="descriptors")
        return [self.pair(a, b, (f"lefts[{i}]", f"rights[{i}]")) for i, (a, b) in enumerate(pairs)]

    def follow(self, lefts, rights, progress: bool) -> tuple[list[StereoDescription], np.ndarray]:
        """``pairs`` of a sequence in time order, each frame labelled only in the box around the
        robot of the frame before (``_follow_box``), and again in the whole window where the box
        does not hold it (``_held``); also which frames were labelled again (or whole: the first,
        one after a frame without the robot)."""
        lefts, rights = _image_pairs(lefts, rights)
        window = self.roi or (0, 0) + tuple(getattr(self.segmenter, "image_size_", self.image_size))
        pairs = tqdm(zip(lefts, rights, strict=True), total=len(lefts), disable=not progress, desc="descriptors")
        descs, whole, box = [], np.zeros(len(lefts), bool), None
        for i, (a, b) in enumerate(pairs):
            names = (f"lefts[{i}]", f"rights[{i}]")
            d = None if box is None else self.pair(a, b, names, box)
            if d is None or not _held(d, descs[-1], box, window, _guard(self.segmenter)):
                d, whole[i] = self.pair(a, b, names), True
            descs.append(d)
            box = _follow_box(d, window, _FOLLOW_MARGIN_PX)
        return descs, whole


_FOLLOW_MARGIN_PX = 32
"""While tracking, the box a frame is labelled in: the robot's extent in the frame before grown by
this many pixels on each side (the robot may move about ``_FOLLOW_MARGIN_PX - _guard`` px per frame
before a frame is labelled again in the whole window)."""


def _guard(segmenter) -> int:
    """Pixels a segment's edge must keep from a side of the box for the box's labels to be those of
    the whole window: the reach of the mask cleaning and the Sobel band."""
    return int(getattr(segmenter, "kernel_size", 3)) + 4


def _extent(d: StereoDescription):
    """``(lo, hi)``: the smallest and largest ``(x, y)`` of every segment's edge points in both
    cameras (None: no segment seen)."""
    pts = [p for e in (d.left, d.right) for p in e.points if len(p)]
    if not pts:
        return None
    x, y = np.concatenate([p[:, 0] for p in pts]), np.concatenate([p[:, 1] for p in pts])
    return np.array([x.min(), y.min()]), np.array([x.max(), y.max()])


def _follow_box(d: StereoDescription, window, margin: int):
    """The ``(x0, y0, x1, y1)`` box to label the next frame in: the robot's extent in ``d`` grown
    by ``margin``, inside ``window``, its corner on even pixels (the robot's blob is found on
    2 x 2 blocks, ``segmentation``: the same blocks as the whole image's); None: no segment seen."""
    ext = _extent(d)
    if ext is None:
        return None
    (lx, ly), (hx, hy) = ext
    x0, y0 = max(int(lx) - margin, window[0]), max(int(ly) - margin, window[1])
    x0, y0 = x0 - (x0 - window[0]) % 2, y0 - (y0 - window[1]) % 2
    return x0, y0, min(int(hx) + 1 + margin, window[2]), min(int(hy) + 1 + margin, window[3])


def _held(d: StereoDescription, before: StereoDescription, box, window, guard: int) -> bool:
    """Whether the box held the robot of frame ``d``: every segment seen in the frame before is seen
    (in both cameras), and every edge point keeps ``guard`` pixels from each side of the box that is
    not a side of ``window``."""
    seen = [(e.areas > 0) for e in (d.left, d.right)]
    if any(np.any((e.areas > 0) & ~s) for e, s in zip((before.left, before.right), seen, strict=True)):
        return False
    ext = _extent(d)
    if ext is None:
        return False
    (lx, ly), (hx, hy) = ext
    x0, y0, x1, y1 = box
    return bool((x0 == window[0] or lx >= x0 + guard) and (y0 == window[1] or ly >= y0 + guard)
                and (x1 == window[2] or hx <= x1 - 1 - guard) and (y1 == window[3] or hy <= y1 - 1 - guard))


def _stage(pipe) -> _Describe:
    """The describe stage of a fitted pipeline (its region ``roi_``, None when it is the whole frame)."""
    whole = tuple(pipe.roi_) == (0, 0) + tuple(getattr(pipe.segmenter_, "image_size_", ()))
    return _Describe(pipe.segmenter_, pipe.preprocess_, pipe.image_size_, None if whole else pipe.roi_,
                     pipe.input_model_.min_area, pipe.descriptor, pipe.descriptor_options_)


def _described(stage: _Describe, lefts, rights, progress: bool, follow: bool) -> list[StereoDescription]:
    """``stage.pairs``, or with ``follow`` (a sequence in time order) ``stage.follow``: the same
    descriptions, each frame labelled around the robot of the frame before. Not with a segmenter
    that balances each image's colours (``white_balance``: the box's mean is not the image's)."""
    if follow and not getattr(stage.segmenter, "white_balance", False):
        return stage.follow(lefts, rights, progress)[0]
    return stage.pairs(lefts, rights, progress)


def _fit_segmenter(seg, image, n_seg: int, action: str):
    """``seg`` fitted on the fit frame, and its suspicious-input warnings (also reported through ``_report``)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        seg.fit(image)
    suspicions = []
    for w in caught:  # the segmenter's own warnings, the suspicious ones as we are told
        if issubclass(w.category, SuspiciousInputWarning):
            suspicions.append(str(w.message))
            _report([str(w.message)], "in the fit frame", action)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if seg.n_segments_ != n_seg:
        raise ValueError(f"the segmenter has {seg.n_segments_} segments, E has {n_seg}")
    return seg, suspicions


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
    return model, H, descs, problems


def _with_copies(augment, stage: _Describe, model, pairs, E, described, rig=None):
    """The estimator's training set: the trusted descriptors of the training pairs (``described``:
    ``(H, descriptions)``) and, with ``augment``, of their copies (``Augmentation.iter_copies``, the
    warp through ``rig``'s cameras if given), described as at predict time and checked by ``model``
    (learned from the originals), with the originals' angles ``E``."""
    H, descs = described
    if augment is None:
        return H, E, descs
    K = (rig.left.K, rig.right.K) if hasattr(getattr(rig, "left", None), "K") else None
    at_predict = replace(stage, min_area=model.min_area)
    copies = [at_predict.pair(a, b) for a, b in augment.iter_copies(*pairs, K)]
    box = (0, 0) + tuple(stage.image_size) if stage.roi is None else stage.roi
    return (np.concatenate([H, model.trusted(copies, box)]), np.concatenate([E] * (augment.copies + 1)),
            descs + copies)


def _geometry(descriptions, H, model=None, shifts=None) -> np.ndarray:
    """``geometry.stereo_geometry`` of described pairs, NaN where ``H`` is NaN, with segment 1's
    base registered in each frame by the input model (``InputModel.place_base``, its ``shifts``
    if already found), if given."""
    G = np.stack([stereo_geometry(d) for d in descriptions])
    if model is not None:
        model.place_base(G, descriptions, shifts)
    G[~np.all(np.isfinite(H), axis=-1)] = np.nan
    return G


def _geometry_kwargs(estimator, method: str, descriptions, H, model=None, shifts=None) -> dict:
    """``{"geometry": ...}`` if the estimator's ``method`` (``"fit"`` or ``"predict"``) takes
    ``geometry=``, else ``{}``: the protocol by which the segments' image position reaches an
    estimator that uses it."""
    try:
        takes = "geometry" in inspect.signature(getattr(estimator, method)).parameters
    except (TypeError, ValueError):
        takes = False
    return {"geometry": _geometry(descriptions, H, model, shifts)} if takes else {}


def _estimates(estimator, H, descriptions, model=None, shifts=None) -> np.ndarray:
    """The estimator's angles of trusted descriptors (``_geometry_kwargs`` for their geometry)."""
    if len(H) == 0:
        return np.empty(H.shape[:2] + (3,))
    return estimator.predict(H, **_geometry_kwargs(estimator, "predict", descriptions, H, model, shifts))


def _tracker_of(pipe, tracker, candidates):
    """The tracker ``pipe.track`` runs: ``tracker``, or the fitted pipeline's own, checked (``_check_tracker``)."""
    check_is_fitted(pipe, "estimator_")
    if tracker is None:
        tracker = getattr(pipe, "tracker_", None)
        if tracker is None:
            raise ValueError("this pipeline has no tracker of its own (made by from_fitted, fitted on "
                             "too few frames to cross-validate, or saved before fit learned one): pass "
                             "tracker=, a fitted ConfigurationTracker")
    _check_tracker(tracker, candidates, pipe.n_segments_)
    return tracker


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


def _tracked(pipe, tracker, candidates, H, E, descs) -> np.ndarray:
    """``track``'s filtered estimates of a batch, each refined against its images when the pipeline refines."""
    if len(E) == 0:
        return E
    F = tracker.run(E) if candidates is None else tracker.run(E, candidates.candidates(H))
    refiner = getattr(pipe, "refiner_", None)  # none in a pipeline saved before it had one
    return refine_descriptions(refiner, F, descs) if pipe.refine and refiner is not None else F


def _own_tracker(fit_predict, E):
    """``tracking.default_tracker`` of the training frames; None where they are too few to cross-validate.

    Too few: ``TooFewFramesError``, or a fold's refit refused by the RBF (``eigen_rbf.TooFewSamplesError``,
    or an error raised from one); ``track()`` then asks for a tracker. Any other error is raised.
    """
    try:
        return default_tracker(fit_predict, E)
    except TooFewFramesError:
        return None
    except ValueError as exc:
        cause = exc
        while cause is not None and not isinstance(cause, TooFewSamplesError):
            cause = cause.__cause__
        if cause is None:
            raise
        return None


def _fitted_parts(pipe, lefts, rights, E) -> dict:
    """Every learned attribute of ``pipe.fit`` on checked training data, ``pipe`` left untouched."""
    n_seg = E.shape[1]
    fit_frame = _check_fit_frame(pipe.fit_frame, len(E))
    params = pipe.get_params(deep=False)
    settings = _checked(params)
    options = _descriptor_options(pipe.descriptor, pipe.descriptor_options)
    est = _new_estimator(pipe.estimator, pipe.method)
    first = check_image(lefts[fit_frame], "lefts[fit_frame]")
    image_size = (first.shape[1], first.shape[0])
    prep = _fitted_preprocess(pipe.preprocess, lefts, rights)
    if prep is not None:
        first = prep.transform(first, check_image(rights[fit_frame], "rights[fit_frame]"))[0]
    seg, suspicions = _fit_segmenter(_new_segmenter(params, n_seg), first, n_seg, settings["on_suspicious_input"])
    frame_size = (first.shape[1], first.shape[0])
    roi = _region(pipe.roi, lefts, rights, seg, prep, frame_size, settings["roi_margin"], settings["progress"])
    stage = _Describe(seg, prep, image_size, roi, 0, pipe.descriptor, options)
    model, H, descs, problems = _learn_checks(stage, lefts, rights, settings, frame_size, "in the training frames")
    shifts = model.base_shifts(descs)  # segment 1's base, registered once for the fit and every fold
    Ha, Ea, descs_a = _with_copies(settings["augment"], stage, model, (lefts, rights), E, (H, descs), pipe.rig)
    est.fit(Ha, Ea, **_geometry_kwargs(est, "fit", descs_a, Ha, model, shifts if Ha is H else None))

    def fit_predict(train, test):  # the estimator refitted on some training frames, run on others
        part = clone(est).fit(H[train], E[train], **_geometry_kwargs(
            est, "fit", [descs[i] for i in train], H[train], model, None if shifts is None else shifts[train]))
        return _estimates(part, H[test], [descs[i] for i in test], model, None if shifts is None else shifts[test])
    refiner = fit_pipeline_refiner(pipe.rig, settings["refine"], descs, E, fit_predict)
    return {"refiner_": refiner, "tracker_": _own_tracker(fit_predict, E), "preprocess_": prep, "segmenter_": seg,
            "descriptor_options_": options, "input_model_": model, "estimator_": est, "n_segments_": n_seg,
            "image_size_": image_size,
            "roi_": (0, 0) + frame_size if roi is None else roi, "n_train_frames_": len(E),
            "n_invisible_train_": int(np.sum(~np.all(np.isfinite(H), axis=-1))),
            "fit_suspicions_": tuple(suspicions + problems)}


def _assemble(pipe, segmenter, estimator, lefts, rights):
    """``pipe`` (a ``StereoPipeline`` of ``from_fitted``'s parameters) made ready from fitted parts."""
    if not (callable(getattr(segmenter, "segment_edges", None)) and hasattr(segmenter, "n_segments_")):
        raise TypeError("segmenter must be a fitted segmenter (e.g. snakelab.segmentation.ColorSegmenter), "
                        f"got {type(segmenter).__name__}")
    if not getattr(estimator, "takes_frames", False):
        raise TypeError("estimator must be a fitted estimator that takes frames (snakelab's estimators, "
                        f"estimation.PooledRegressor), got {type(estimator).__name__}")
    check_is_fitted(estimator, "n_features_in_")
    settings = _checked(pipe.get_params(deep=False))
    options = _descriptor_options(pipe.descriptor, pipe.descriptor_options)
    length = get_descriptor(pipe.descriptor).length(options)
    if estimator.n_features_in_ != length:
        raise ValueError(f"the estimator expects {estimator.n_features_in_} features, the {pipe.descriptor!r} "
                         f"descriptor gives {length}")
    size = tuple(segmenter.image_size_)
    box = None if pipe.roi is None else check_pixel_box(pipe.roi, size, "roi", accepted="None or ")
    model, problems = InputModel.off(segmenter.n_segments_), []
    if lefts is not None or rights is not None:
        if lefts is None or rights is None:
            raise TypeError("give both lefts and rights (training images), or neither")
        stage = _Describe(segmenter, None, size, box, 0, pipe.descriptor, options)
        model, _, _, problems = _learn_checks(stage, lefts, rights, {**settings, "progress": False}, size,
                                              "in the training images")
    pipe.preprocess_, pipe.segmenter_, pipe.descriptor_options_ = None, segmenter, options
    pipe.input_model_, pipe.estimator_, pipe.n_segments_ = model, estimator, segmenter.n_segments_
    pipe.image_size_, pipe.roi_ = size, (0, 0) + size if box is None else box
    pipe.fit_suspicions_ = tuple(problems)
    return pipe


def _check_batch(pipe, descs, check: str, first_frame: int, shifts=None) -> None:
    """Report (``_report``) what the fitted ``pipe`` carries from its training frames and what
    its input model finds in the described batch ``descs`` (``check``: ``"pair"`` or ``"batch"``,
    whose frames are named from ``first_frame``; ``shifts``: the batch's base, if found)."""
    action = _on_suspicious(pipe.on_suspicious_input)
    if action == "ignore":
        return
    _report(list(pipe.fit_suspicions_), "in the frames this model was fitted on (refit it on "
            "corrected frames; its estimates are not to be trusted)", action, stacklevel=5)
    problems = pipe.input_model_.check(descs, pipe.roi_, 0 if check == "pair" else first_frame, shifts)
    if check == "pair":
        problems = [p.replace("frame(s) [0]: ", "") for p in problems]
    where = f"frames {first_frame}..{first_frame + len(descs) - 1}" if first_frame else f"{len(descs)} stereo pairs"
    _report(problems, "in this stereo pair" if check == "pair" else f"in {where}", action, stacklevel=5)


def _checked_estimates(pipe, descs, check, first_frame: int, estimate: bool) -> tuple:
    """The end of the one path on a described batch: the check (``_check_batch``; ``check``
    None: none), the trusted descriptors and (``estimate``) their angles, refined if the
    pipeline refines. Segment 1's base is registered once for the batch and serves both the
    check and the estimator's geometry."""
    model = pipe.input_model_
    shifts = model.base_shifts(descs) if estimate or check is not None else None
    if check is not None:
        _check_batch(pipe, descs, check, check_int_range(first_frame, "first_frame", 0, 2**62), shifts)
    H = model.trusted(descs, pipe.roi_)
    E = _estimates(pipe.estimator_, H, descs, model, shifts) if estimate else None
    if estimate and pipe.refine and getattr(pipe, "refiner_", None) is not None:
        E = refine_descriptions(pipe.refiner_, E, descs, first_frame)
    return H, E


def _probe(pipe, seed: int = 0) -> np.ndarray:
    """Outputs of every part of a fitted pipeline on fixed inputs, for the check of a load.

    A fixed pair of colour blocks (``_probe_pair``) through the one path (its raw and
    trusted descriptors and their estimates), and the estimates of up to four frames
    made of the input model's training descriptors.
    """
    left, right = _probe_pair(pipe.image_size_, seed)
    H, _, descs = pipe._run([left], [right], False)
    raw = descs[0].descriptors[None]
    refs = pipe.input_model_.references
    n = min([len(r) for r in refs] + [4])
    parts = [raw, H, _estimates(pipe.estimator_, raw, descs, pipe.input_model_)]
    if n > 0:
        frames = np.stack([r[:n] for r in refs], axis=1)
        parts.append(_estimates(pipe.estimator_, frames, descs * n, pipe.input_model_))
    return np.concatenate([np.ravel(p) for p in parts])


class StereoPipeline(persistence.Saveable, BaseEstimator):
    """Stereo images -> per-segment ZYX Euler angles (the paper's whole method), composed of parts.

    The constructor stores its arguments untouched; ``fit`` checks them, returns ``self``,
    and leaves the pipeline as it was if it raises.

    Parameters
    ----------
    segment_colors, n_clusters : array_like or None, int or None
        The segmenter's marker colours and K-means clusters, as for
        ``segmentation.make_segmenter`` (None: the robot's colours for as many segments
        as ``E`` has; ``n_seg + 2`` clusters).
    segmenter_options : dict or None
        Further ``ColorSegmenter`` arguments, laid over ``ROBUST_SEGMENTATION``
        (``dict(PAPER_SEGMENTATION)``: the paper's whole-frame labelling).
    segmenter : segmenter or None
        Instead of the three above: an unfitted segmenter to clone and fit on frame
        ``fit_frame`` (``fit(image)``, ``segment_edges(image, region)`` returning
        ``segmentation.SegmentEdges``, ``masks(image)``, ``n_segments_``).
    descriptor : str
        A registered descriptor (``descriptors.descriptor_names()``): ``"radial"`` (the
        paper's radial histogram), ``"hog"``, or one of your own.
    descriptor_options : dict or None
        Its options, checked by the descriptor (radial: ``descriptors.check_radial_options``);
        None: its defaults.
    preprocess : object or None
        A step applied to every image pair before segmentation (``snakelab.preprocess``),
        cloned and fitted on the training pairs.
    estimator : scikit-learn regressor or None
        The estimator to clone and fit: one that takes frames (snakelab's), or any other
        regressor, pooled over segments (``estimation.as_frame_regressor``). None: the
        registered one ``method`` names (``estimation.estimator_names()``: ``"cascade"``,
        the default, or ``"paper"``).
    method : str
        See ``estimator``.
    min_area_fraction : float
        In ``[0, 1]``: the visibility check (``snakelab.input_checks``), in training and
        at predict time.
    max_novelty : float or None
        In ``(0, 1000]``: the novelty check's factor (``InputModel.max_novelty``); None: off.
    stereo_check : bool
        The stereo row check (``InputModel.row_tolerance``); False: off.
    on_suspicious_input : {"warn", "raise", "ignore"}
        When a frame contradicts the training frames: ``SuspiciousInputWarning``,
        ``ValueError``, or nothing.
    fit_frame : int
        Index of the training frame the segmenter is fitted on (default the first).
    roi : None, "auto" or sequence of 4 int
        The region ``(x0, y0, x1, y1)`` to process in both cameras (module docstring).
        None: the whole image. "auto": the bounding box of every pixel labelled as a
        segment in the training images, grown by ``roi_margin`` (in ``[0, 10000]``).
    roi_margin : int
        See ``roi``.
    progress : bool
        Show tqdm bars (the default of every method's ``progress``).
    rig : snakelab.camera.StereoRig, snakelab.refinement.Refiner or None
        A calibrated rig of the images the segmenter sees (``StereoRig.from_opencv``,
        ``calibration_files.read_calibration``; after ``preprocess``): ``fit`` places the
        robot's base in it from the training frames (``snakelab.refinement``). None: none
        (the default: nothing needs a calibration).
    refine : bool
        Refine every estimate against both images through ``rig`` (analysis by synthesis,
        ``refinement.Refiner``; a failed refinement is NaN and a ``RefinementWarning``).
    augment : snakelab.augmentation.Augmentation or None
        Perturbed copies of every training pair (blur, light, JPEG, a turned and zoomed rig)
        join the estimator's training set with its labels; the checks learn from the originals.

    Attributes
    ----------
    preprocess_, segmenter_, input_model_, estimator_ : object
        The fitted parts (the segmenter on frame ``fit_frame``, after preprocessing; the
        estimator on every trusted training segment).
    descriptor_options_ : dict
        The descriptor's options, checked and completed.
    n_segments_, image_size_ : int, tuple of int
        Segments; ``(W, H)`` of the input frames.
    roi_ : tuple of int
        ``(x0, y0, x1, y1)``, the whole (preprocessed) frame when ``roi`` is None.
    n_train_frames_, n_invisible_train_ : int
        Training frames, and training segment samples not visible (skipped).
    refiner_ : snakelab.refinement.Refiner or None
        Fitted with ``rig`` (the base pose in ``refiner_.base_pose_``); None without one.
    tracker_ : snakelab.tracking.ConfigurationTracker or None
        The tracker ``track`` uses by default (``tracking.default_tracker``; None when the
        training frames are too few to cross-validate).
    fit_suspicions_ : tuple of str
        What the input checks found suspicious in the training frames (e.g. marker colours out
        of order), saved with the model; every estimate repeats it as ``on_suspicious_input`` says.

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
                 on_suspicious_input="warn", fit_frame=0, roi=None, roi_margin=16, progress=False, rig=None,
                 refine=False, augment=None):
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
        self.rig = rig
        self.refine = refine
        self.augment = augment

    # ------------------------------------------------------------------ fitting
    def fit(self, lefts, rights, E):
        """Fit every part on stereo pairs and their true angles; return ``self``.

        In that order: the preprocessing (on the training pairs), the segmenter (on frame
        ``fit_frame``), the input checks and the estimator (on every trusted segment).

        Parameters
        ----------
        lefts, rights : sequence of numpy.ndarray or numpy.ndarray, shape (n, H, W, 3)
            uint8 BGR images, one pair per frame; every later call takes pairs of this size.
        E : array_like, shape (n_frames, n_seg, 3)
            ZYX Euler angles [rad] of the end disks.

        Returns
        -------
        StereoPipeline
            ``self``, fitted.

        Raises
        ------
        TypeError, ValueError
            Bad parameters or input; with ``on_suspicious_input="raise"``, training frames that
            contradict themselves (RGB order, marker colours out of order; else a warning).
        """
        fitted = _fitted_parts(self, *_training_set(lefts, rights, E))
        for name, value in fitted.items():  # set together, after the last step that can raise
            setattr(self, name, value)
        return self

    @classmethod
    def from_fitted(cls, segmenter, estimator, roi=None, *, lefts=None, rights=None, descriptor="radial",
                    descriptor_options=None, min_area_fraction=0.2, max_novelty=DEFAULT_MAX_NOVELTY,
                    stereo_check=True, on_suspicious_input="warn") -> StereoPipeline:
        """A ready pipeline from an already fitted segmenter and estimator.

        For estimators trained on cached descriptors (``snakelab.features``): pass the
        segmenter that made them (``features.fit_segmenter(dataset)``) and the same
        descriptor and options. The input checks are learned from training images
        (``lefts``, ``rights``: a few dozen frames); without them nothing is checked.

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
            As for ``StereoPipeline`` (the checks' settings matter only with training images).

        Returns
        -------
        StereoPipeline
            Fitted.

        Raises
        ------
        TypeError, ValueError
            On an unfitted segmenter or estimator, unknown options, an estimator for another
            descriptor length, or a region outside the images.
        """
        pipe = cls(segmenter=segmenter, estimator=estimator, roi=roi, descriptor=descriptor,
                   descriptor_options=descriptor_options, min_area_fraction=min_area_fraction,
                   max_novelty=max_novelty, stereo_check=stereo_check, on_suspicious_input=on_suspicious_input)
        return _assemble(pipe, segmenter, estimator, lefts, rights)

    # ------------------------------------------------------------------ the one path
    def _run(self, lefts, rights, progress=None, check=None, estimate=False, first_frame=0, follow=False) -> tuple:
        """The one path: preprocess, describe, check, and (``estimate``) estimate a batch.

        ``check``: None (no report), ``"pair"`` or ``"batch"`` (``_check_batch``). Returns the trusted
        descriptors, the angles (None without ``estimate``) and the ``StereoDescription`` of every pair.
        """
        check_is_fitted(self, "input_model_")
        descs = _described(_stage(self), lefts, rights, self.progress if progress is None else progress, follow)
        if not descs:
            length = get_descriptor(self.descriptor).length(self.descriptor_options_)
            H = np.empty((0, self.n_segments_, length))
            return H, np.empty((0, self.n_segments_, 3)) if estimate else None, descs
        return (*_checked_estimates(self, descs, check, first_frame, estimate), descs)

    def descriptors(self, left, right) -> np.ndarray:
        """Stereo descriptors of one pair, as the estimator sees them (NaN rows: not visible or not trusted).

        Parameters
        ----------
        left, right : numpy.ndarray, shape (H, W, 3), uint8
            BGR images of the fitted size (``image_size_``); bad images are a ``TypeError``
            or ``ValueError``, a call before ``fit`` a ``NotFittedError``.

        Returns
        -------
        numpy.ndarray, shape (n_seg, d)
            One descriptor row per segment (the descriptor's length ``d``); NaN rows: the
            segment is not visible or its view is not trusted (``snakelab.input_checks``).
        """
        return self._run([left], [right], False)[0][0]

    def descriptors_many(self, lefts, rights, progress=None) -> np.ndarray:
        """``descriptors`` of a batch: ``(n, n_seg, d)``.

        Parameters
        ----------
        lefts, rights : sequence of numpy.ndarray or numpy.ndarray, shape (n, H, W, 3)
            Stereo pairs of the fitted size, as for ``fit``.
        progress : bool or None
            tqdm bar (None: the ``progress`` parameter).

        Returns
        -------
        numpy.ndarray, shape (n, n_seg, d)
            ``descriptors`` of each pair, in order (NaN rows as there).
        """
        return self._run(lefts, rights, progress)[0]

    def predict(self, left, right) -> np.ndarray:
        """ZYX Euler angles [rad] of every segment in one stereo pair, ``(n_seg, 3)``.

        Parameters
        ----------
        left, right : numpy.ndarray, shape (H, W, 3), uint8
            As for ``descriptors``.

        Returns
        -------
        numpy.ndarray, shape (n_seg, 3)
            NaN rows: not visible or not trusted. A pair that contradicts the training
            frames (``snakelab.input_checks``) is reported as ``on_suspicious_input`` says.
        """
        return self._run([left], [right], False, "pair", estimate=True)[1][0]

    def predict_many(self, lefts, rights, progress=None, first_frame=0) -> np.ndarray:
        """``predict`` of a batch: ``(n, n_seg, 3)``; one warning names every suspicious frame.

        Parameters
        ----------
        lefts, rights, progress
            As for ``descriptors_many``.
        first_frame : int
            Index of the first pair in the whole sequence (a chunk of a longer one): warnings name
            frame ``i`` of the batch as ``first_frame + i``.

        Returns
        -------
        numpy.ndarray, shape (n, n_seg, 3)
            ``predict`` of each pair, in order: angles [rad], NaN rows not visible or not
            trusted.
        """
        return self._run(lefts, rights, progress, "batch", estimate=True, first_frame=first_frame)[1]

    def track(self, lefts, rights, tracker=None, progress=None, candidates=None) -> np.ndarray:
        """Filtered ZYX Euler angles of a stereo sequence: ``predict_many``, then a tracker.

        The per-frame estimates (the same path and checks) feed a fitted
        ``snakelab.tracking.ConfigurationTracker``, run causally in a fresh ``TrackerRun``.
        Each frame is labelled only in a box around the robot of the frame before, and in the
        whole region again where the box does not hold it: the estimates of ``predict_many``;
        with ``rig`` and ``refine``, each filtered estimate is refined against its own images.

        Parameters
        ----------
        lefts, rights, progress
            As for ``descriptors_many``, in time order.
        tracker : snakelab.tracking.ConfigurationTracker or None
            Fitted (anything with ``run(E)`` / ``run(E, candidates)``); None: ``tracker_``,
            the one ``fit`` learned (``tracking.default_tracker``: 30 frames per second,
            its measurement noise from cross-validated residuals of the training frames, a
            motion prior that adapts online).
        candidates : snakelab.tracking.NeighbourCandidates or None
            Fitted on training descriptors: alternative estimates from the trusted
            descriptors (``candidates(H)``) for the tracker where an estimate fails its gate.

        Returns
        -------
        numpy.ndarray, shape (n, n_seg, 3)
            Angles [rad]; NaN rows: a segment not seen yet or for over ``max_coast`` frames.

        Raises
        ------
        sklearn.exceptions.NotFittedError, TypeError, ValueError
            Before ``fit``; an unfitted tracker, of the wrong type or segments; bad images.
        """
        tracker = _tracker_of(self, tracker, candidates)
        H, E, descs = self._run(lefts, rights, progress, "batch", estimate=True, follow=True)
        return _tracked(self, tracker, candidates, H, E, descs)

    def reanchor(self, lefts, rights) -> np.ndarray:
        """Make a moved rig the reference of the input checks, from a few of its unlabelled pairs.

        After the cameras were bumped: segment 1's base is found in these pairs (``InputModel.moved``)
        and the checks that hold image positions (the base end, the rig drift warning, the region of
        interest) move with it. The estimates take the base from each frame already.

        Parameters
        ----------
        lefts, rights : sequence of numpy.ndarray
            A few stereo pairs (5 or more) of the moved rig that show the robot's base.

        Returns
        -------
        numpy.ndarray, shape (2, 2)
            The base's shift per camera ``(dx, dy)`` [px] that was applied.

        Raises
        ------
        ValueError
            The base found in none of the pairs, or a pipeline without a base anchor.
        """
        _, _, descs = self._run(lefts, rights, False)
        self.input_model_, shift = self.input_model_.moved(descs)
        self.roi_ = moved_box(self.roi_, shift, self.image_size_)
        return shift

    def score(self, lefts, rights, E) -> float:
        """``-evaluate(lefts, rights, E)["overall"]``: the negative median rotational error [deg].

        Parameters
        ----------
        lefts, rights, E : see ``evaluate``

        Returns
        -------
        float
            Higher is better.
        """
        return -self.evaluate(lefts, rights, E)["overall"]

    def evaluate(self, lefts, rights, E) -> dict:
        """``snakelab.metrics.error_summary`` (degrees) of ``predict_many`` against true angles.

        Parameters
        ----------
        lefts, rights, E
            Stereo pairs and their true angles [rad], as for ``fit``.

        Returns
        -------
        dict
            The errors [deg] by key, as ``error_summary`` returns them: ``overall`` (median
            rotational error), ``per_axis``, ``per_segment``, ``n_missing`` and the rest.
        """
        return error_summary(self.predict_many(lefts, rights), as_float_array(E, "E"))

    def _persistence_probe(self) -> dict:
        return {"method": "_probe_outputs", "args": (), "kwargs": {}, "expected": self._probe_outputs()}

    _probe_outputs = _probe  # outputs of every part on fixed inputs, replayed by persistence.load

    def _persistence_manifest(self) -> dict:  # the header of the file ``save`` writes
        check_is_fitted(self, "estimator_")
        est = type(self.estimator_)
        return {"n_segments": int(self.n_segments_), "image_size": [int(v) for v in self.image_size_],
                "descriptor": self.descriptor, "estimator": f"{est.__module__}.{est.__qualname__}"}


# ---------------------------------------------------------------- the stages, for measuring them

def describe_stage(pipe):
    """The describe stage of a fitted pipeline, for timing it apart from the rest of the path.

    Parameters
    ----------
    pipe : StereoPipeline
        Fitted.

    Returns
    -------
    object
        The stage ``predict`` describes with: ``roi`` (the region labelled, None: the whole
        frame), ``pair(left, right)`` and ``follow(lefts, rights, progress)`` (the descriptions
        ``track`` uses and which frames it labelled in the whole region).
    """
    check_is_fitted(pipe, "input_model_")
    return _stage(pipe)


def stage_estimates(pipe, descriptions, H, shifts=None) -> np.ndarray:
    """The fitted estimator's angles of trusted descriptors, as ``predict`` computes them (unrefined).

    Parameters
    ----------
    pipe : StereoPipeline
        Fitted.
    descriptions : list of snakelab.descriptors.StereoDescription
        The described pairs.
    H : numpy.ndarray, shape (n, n_seg, d)
        Their trusted descriptors (``InputModel.trusted``).
    shifts : numpy.ndarray or None
        Segment 1's base registered in each pair (``InputModel.base_shifts``; None: found here).

    Returns
    -------
    numpy.ndarray, shape (n, n_seg, 3)
        Angles [rad], NaN rows where ``H`` is NaN.
    """
    check_is_fitted(pipe, "estimator_")
    return _estimates(pipe.estimator_, H, descriptions, pipe.input_model_, shifts)
