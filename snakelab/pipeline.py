"""Images in, angles out: segmentation, stereo descriptors and the RBF estimator in one object.

``StereoPipeline`` chains the paper's stages (Sec. IV-A, IV-B, IV-C, IV-D) for stereo
pairs of uint8 BGR images: a ``ColorSegmenter`` fitted on the first training frame
(clusters matched automatically to the marker colours, BGR, one per segment; the robot's
by default), the radial stereo descriptor of every segment (``snakelab.descriptors``),
and a ``ConfigurationEstimator`` (pooled segments, PCA, thin-plate RBF by default).
``predict(left, right)`` returns the ZYX Euler angles ``(n_seg, 3)`` in radians of
every segment's end disk in the base frame, with a NaN row for a segment that is not
visible in either camera while the others are still estimated (Sec. V). Nothing in it
depends on snakelab's renderer: any image pair with the marker colours works.

Optionally (``roi``) only a fixed image region is processed, e.g. the region the robot
covered in the training frames (``roi="auto"``): the per-pixel colour conversion and
labelling dominate the cost of a frame, and the robot fills only part of the view. The
segmenter is still fitted on the whole first frame, and labelling is per pixel, so a
robot inside the region gets exactly the descriptors (and estimates) of the whole image.
"""

from __future__ import annotations

import cv2
import numpy as np
from sklearn.base import BaseEstimator, clone
from sklearn.utils.validation import check_is_fitted
from tqdm.auto import tqdm

from . import descriptors as _desc
from ._checks import as_float_array, check_pixel_box, check_positive_int
from .estimation import ConfigurationEstimator
from .metrics import error_summary
from .robot import DEFAULT_COLORS_BGR
from .segmentation import ColorSegmenter, check_image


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
        out = list(images)
    except TypeError:
        raise TypeError(f"{name} must be a sequence of (H, W, 3) uint8 BGR images, "
                        f"got {type(images).__name__}") from None
    return out


class StereoPipeline(BaseEstimator):
    """Stereo images -> per-segment ZYX Euler angles (the paper's whole method).

    Parameters
    ----------
    segment_colors : (n_seg, 3) BGR or None
        Marker colour of each segment; None uses the robot's default colours
        (``snakelab.robot.DEFAULT_COLORS_BGR``) for as many segments as ``E`` has.
    n_clusters : int or None
        K-means clusters of the segmenter (None: its default, ``n_seg + 2``).
    segmenter_options : dict or None
        Further ``ColorSegmenter`` arguments (``morphology``, ``max_color_distance``,
        ``n_init``, ``random_state``, ``segment_clusters`` for the paper's manual choice...).
    n_bins, sigma, normalize, min_points :
        Radial descriptor options (``snakelab.descriptors.frame_descriptors``): bins per
        camera (120 in the paper), Gaussian vote spread in bins, normalised histograms,
        fewest edge points for a segment to count as visible.
    estimator : ConfigurationEstimator or None
        The estimator to clone and fit (None: ``ConfigurationEstimator()``, the paper's
        pooled PCA + thin-plate RBF).
    fit_frame : int
        Index of the training frame the segmenter is fitted on (default the first).
    roi : None, "auto" or (x0, y0, x1, y1)
        Image region to process, the same in both cameras, in pixels (half-open:
        columns ``x0 <= x < x1``, rows ``y0 <= y < y1``). None (default): the whole
        image. "auto": the bounding box of every pixel labelled as a segment in the
        training images (found with a first segmenter fitted on the whole first frame),
        grown by ``roi_margin``; anything of the robot outside it is not seen at predict
        time. The segmenter is fitted on the region of the first frame. The descriptors
        do not depend on where the region starts (the histogram is taken about the
        median of the edge points).
    roi_margin : int
        Pixels added on every side of the "auto" region (default 16).
    progress : bool
        Show a tqdm bar while computing the training descriptors.

    Attributes (after ``fit``): ``segmenter_`` (fitted ``ColorSegmenter``, on the region),
    ``estimator_`` (fitted ``ConfigurationEstimator``), ``n_segments_``, ``image_size_``
    ``(W, H)`` of the full frames, ``roi_`` (``(x0, y0, x1, y1)``, the whole image when
    ``roi`` is None), ``n_train_frames_``, ``n_invisible_train_`` (training segment
    samples with NaN descriptors, skipped).
    """

    def __init__(self, segment_colors=None, n_clusters=None, segmenter_options=None,
                 n_bins=_desc.DEFAULT_N_BINS, sigma=_desc.DEFAULT_SIGMA, normalize=False,
                 min_points=1, estimator=None, fit_frame=0, roi=None, roi_margin=16,
                 progress=False):
        self.segment_colors = segment_colors
        self.n_clusters = n_clusters
        self.segmenter_options = segmenter_options
        self.n_bins = n_bins
        self.sigma = sigma
        self.normalize = normalize
        self.min_points = min_points
        self.estimator = estimator
        self.fit_frame = fit_frame
        self.roi = roi
        self.roi_margin = roi_margin
        self.progress = progress

    # ------------------------------------------------------------------ pieces
    def _make_segmenter(self, n_seg: int) -> ColorSegmenter:
        opts = dict(self.segmenter_options or {})
        for key in ("segment_colors", "n_clusters"):
            if key in opts:
                raise ValueError(f"segmenter_options must not repeat {key!r}: it is a "
                                 "StereoPipeline parameter")
        colors = self.segment_colors
        if colors is None and "segment_clusters" not in opts:
            if n_seg > len(DEFAULT_COLORS_BGR):
                raise ValueError(f"give segment_colors for more than {len(DEFAULT_COLORS_BGR)} "
                                 "segments")
            colors = DEFAULT_COLORS_BGR[:n_seg]
        if colors is not None:
            arr = np.asarray(colors)
            if arr.ndim != 2 or arr.shape != (n_seg, 3):
                raise ValueError(f"segment_colors must have shape ({n_seg}, 3) (one BGR colour "
                                 f"per segment of E), got {arr.shape}")
        return ColorSegmenter(segment_colors=colors, n_clusters=self.n_clusters, **opts)

    def _descriptor_options(self) -> dict:
        return {"n_bins": self.n_bins, "sigma": self.sigma, "normalize": self.normalize,
                "min_points": self.min_points}

    @staticmethod
    def _check_roi(roi, image_size) -> tuple[int, int, int, int]:
        """Validate an ``(x0, y0, x1, y1)`` region inside an image of ``(W, H)`` pixels."""
        return check_pixel_box(roi, image_size, "roi", accepted="None, 'auto' or ")

    def _edge_points(self, image, name):
        image = check_image(image, name)
        if (image.shape[1], image.shape[0]) != self.image_size_:
            raise ValueError(f"{name} must have the fitted size (width, height) = "
                             f"{self.image_size_}, got {(image.shape[1], image.shape[0])}")
        whole = tuple(self.roi_) == (0, 0) + tuple(self.image_size_)
        return self.segmenter_.edge_points(image, region=None if whole else self.roi_)

    def _auto_roi(self, lefts, rights, seg) -> tuple[int, int, int, int]:
        """Bounding box (grown by ``roi_margin``) of all segment pixels in the training images."""
        margin = check_positive_int(self.roi_margin, "roi_margin", minimum=0)
        lo, hi = np.array([np.inf, np.inf]), np.array([-np.inf, -np.inf])
        for image in tqdm([*lefts, *rights], disable=not self.progress, desc="region"):
            x, y, w, h = cv2.boundingRect((seg.predict(image) > 0).view(np.uint8))
            if w > 0 and h > 0:
                lo = np.minimum(lo, [x, y])
                hi = np.maximum(hi, [x + w, y + h])
        W, H = self.image_size_
        if not np.all(np.isfinite(lo)):
            return 0, 0, W, H
        return (max(int(lo[0]) - margin, 0), max(int(lo[1]) - margin, 0),
                min(int(hi[0]) + margin, W), min(int(hi[1]) + margin, H))

    def descriptors(self, left, right) -> np.ndarray:
        """Stereo descriptors ``(n_seg, 2 n_bins)`` of one pair (NaN rows: not visible)."""
        check_is_fitted(self, "segmenter_")
        return _desc.frame_descriptors(self._edge_points(left, "left"), self._edge_points(right, "right"),
                                       **self._descriptor_options())

    def descriptors_many(self, lefts, rights, progress=None) -> np.ndarray:
        """Stereo descriptors ``(n, n_seg, 2 n_bins)`` of a batch of pairs."""
        check_is_fitted(self, "segmenter_")
        lefts = _as_image_list(lefts, "lefts")
        rights = _as_image_list(rights, "rights")
        if len(lefts) != len(rights):
            raise ValueError(f"lefts and rights must hold the same number of images, got "
                             f"{len(lefts)} and {len(rights)}")
        show = self.progress if progress is None else progress
        out = np.empty((len(lefts), self.n_segments_, 2 * self.n_bins))
        pairs = zip(lefts, rights, strict=True)
        for i, (left, right) in enumerate(tqdm(pairs, total=len(lefts), disable=not show,
                                               desc="descriptors")):
            out[i] = self.descriptors(left, right)
        return out

    @classmethod
    def from_fitted(cls, segmenter: ColorSegmenter, estimator: ConfigurationEstimator,
                    roi=None, **descriptor_options) -> StereoPipeline:
        """A ready pipeline from an already fitted segmenter and estimator.

        For estimators trained on cached descriptors (``snakelab.features``): pass the
        segmenter that made them (``features.fit_segmenter(dataset)``) and the same
        descriptor options (``n_bins``, ``sigma``, ``normalize``, ``min_points``).
        ``roi=(x0, y0, x1, y1)``: only that region of the (full-size) frames is labelled.
        """
        if not isinstance(segmenter, ColorSegmenter) or not hasattr(segmenter, "label_lut_"):
            raise TypeError("segmenter must be a fitted snakelab.segmentation.ColorSegmenter")
        if not isinstance(estimator, ConfigurationEstimator):
            raise TypeError("estimator must be a fitted ConfigurationEstimator, got "
                            f"{type(estimator).__name__}")
        check_is_fitted(estimator, "n_features_in_")
        unknown = set(descriptor_options) - {"n_bins", "sigma", "normalize", "min_points"}
        if unknown:
            raise TypeError(f"unknown descriptor options {sorted(unknown)} (accepted: n_bins, "
                            "sigma, normalize, min_points)")
        pipe = cls(segment_colors=segmenter.segment_colors, n_clusters=segmenter.n_clusters,
                   estimator=estimator, **descriptor_options)
        if estimator.n_features_in_ != 2 * pipe.n_bins:
            raise ValueError(f"the estimator expects {estimator.n_features_in_} features, the "
                             f"descriptor gives 2 * n_bins = {2 * pipe.n_bins}")
        pipe.segmenter_ = segmenter
        pipe.estimator_ = estimator
        pipe.n_segments_ = segmenter.n_segments_
        pipe.image_size_ = tuple(segmenter.image_size_)
        if roi is None:
            pipe.roi_ = (0, 0) + pipe.image_size_
        else:
            pipe.roi_ = cls._check_roi(roi, pipe.image_size_)
            pipe.roi = pipe.roi_
        return pipe

    # ------------------------------------------------------------------ fit / predict
    def fit(self, lefts, rights, E):
        """Fit the segmenter on frame ``fit_frame``, compute every training descriptor and
        fit the estimator on all segments (NaN descriptors skipped). Returns ``self``.

        ``lefts``, ``rights``: sequences (or ``(n, H, W, 3)`` arrays) of uint8 BGR images;
        ``E``: ``(n_frames, n_seg, 3)`` ZYX Euler angles [rad] of the end disks.
        """
        lefts = _as_image_list(lefts, "lefts")
        rights = _as_image_list(rights, "rights")
        E = as_float_array(E, "E")
        if E.ndim != 3 or E.shape[2] != 3:
            raise ValueError(f"E must have shape (n_frames, n_seg, 3) (ZYX Euler angles in "
                             f"rad), got {E.shape}")
        n = E.shape[0]
        if len(lefts) != n or len(rights) != n:
            raise ValueError(f"lefts ({len(lefts)}), rights ({len(rights)}) and E ({n}) must "
                             "hold the same number of frames")
        fit_frame = check_positive_int(self.fit_frame, "fit_frame", minimum=0)
        if fit_frame >= n:
            raise ValueError(f"fit_frame must index a training frame (0..{n - 1}), got {fit_frame}")
        check_positive_int(self.n_bins, "n_bins", minimum=2)
        if self.estimator is not None and not isinstance(self.estimator, ConfigurationEstimator):
            raise TypeError("estimator must be a ConfigurationEstimator or None, got "
                            f"{type(self.estimator).__name__}")
        first = check_image(lefts[fit_frame], "lefts[fit_frame]")
        self.n_segments_ = E.shape[1]
        self.image_size_ = (first.shape[1], first.shape[0])
        self.segmenter_ = self._make_segmenter(self.n_segments_).fit(first)
        if self.roi is None:
            self.roi_ = (0, 0) + self.image_size_
        elif isinstance(self.roi, str) and self.roi == "auto":
            self.roi_ = self._auto_roi(lefts, rights, self.segmenter_)
        else:
            self.roi_ = self._check_roi(self.roi, self.image_size_)
        if self.segmenter_.n_segments_ != self.n_segments_:
            raise ValueError(f"the segmenter has {self.segmenter_.n_segments_} segments, E has "
                             f"{self.n_segments_}")
        H = self.descriptors_many(lefts, rights)
        est = ConfigurationEstimator() if self.estimator is None else clone(self.estimator)
        self.estimator_ = est.fit(H, E)
        self.n_train_frames_ = n
        self.n_invisible_train_ = int(np.sum(~np.all(np.isfinite(H), axis=-1)))
        return self

    def predict(self, left, right) -> np.ndarray:
        """ZYX Euler angles ``(n_seg, 3)`` [rad] of one stereo pair; NaN rows: not visible."""
        check_is_fitted(self, "estimator_")
        return self.estimator_.predict(self.descriptors(left, right)[None])[0]

    def predict_many(self, lefts, rights, progress=None) -> np.ndarray:
        """ZYX Euler angles ``(n, n_seg, 3)`` [rad] of a batch of stereo pairs."""
        check_is_fitted(self, "estimator_")
        return self.estimator_.predict(self.descriptors_many(lefts, rights, progress))

    def score(self, lefts, rights, E) -> float:
        """Negative overall median rotational error [deg] (higher is better)."""
        return -self.evaluate(lefts, rights, E)["overall"]

    def evaluate(self, lefts, rights, E) -> dict:
        """``snakelab.metrics.error_summary`` of the predictions against ``E`` (degrees)."""
        return error_summary(self.predict_many(lefts, rights), as_float_array(E, "E"))
