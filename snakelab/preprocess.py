"""Preprocessing of stereo pairs before segmentation: undistortion and rectification with OpenCV.

``StereoPipeline(preprocess=step)`` applies ``step`` to every image pair before the
segmenter sees it, in ``fit`` and in every prediction. A step is any object with

* ``transform(left, right) -> (left, right)``: uint8 BGR images in, uint8 BGR images out
  (of one size for every pair), and optionally
* ``fit(lefts, rights) -> self``: called once on the training pairs (on a clone of the
  given step), before anything else in ``StereoPipeline.fit``.

The fitted step is saved with the pipeline (``snakelab.persistence``), so it must hold
only what a ``.skops`` file stores (arrays, numbers, scikit-learn objects, plain classes).

``StereoUndistort`` is the step for a calibrated rig: OpenCV's
``initUndistortRectifyMap`` + ``remap`` for each camera, with the camera matrices and
distortion coefficients of a calibration (``cv2.stereoCalibrate``) and, to rectify, the
rotations and projections of ``cv2.stereoRectify``.
"""

from __future__ import annotations

import cv2
import numpy as np
from sklearn.base import BaseEstimator
from sklearn.exceptions import NotFittedError

from ._checks import as_float_array
from .segmentation import check_image

__all__ = ["DIST_COEFF_COUNTS", "INTERPOLATIONS", "StereoUndistort"]

DIST_COEFF_COUNTS = (4, 5, 8, 12, 14)
"""The distortion-coefficient counts OpenCV's camera model takes."""

INTERPOLATIONS = ("nearest", "linear", "cubic")
"""``StereoUndistort(interpolation=...)``: OpenCV's ``INTER_NEAREST``, ``INTER_LINEAR``, ``INTER_CUBIC``."""


def _pair_of(value, name: str, shapes) -> np.ndarray:
    """``value`` as a real array of two per-camera items of one of ``shapes`` (``(2, *shape)``)."""
    arr = as_float_array(value, name)
    if arr.ndim < 1 or arr.shape[0] != 2 or arr.shape[1:] not in shapes:
        accepted = " or ".join(str((2, *s)) for s in shapes)
        raise ValueError(f"{name} must hold one item per camera (left, right), shape {accepted}, got {arr.shape}")
    return arr


class StereoUndistort(BaseEstimator):
    """Undistort, and optionally rectify, both images of every stereo pair (OpenCV's remap).

    Parameters
    ----------
    camera_matrices : array_like, shape (2, 3, 3)
        The left and right camera matrices ``K`` [px] of the calibration.
    dist_coeffs : array_like, shape (2, n)
        Their distortion coefficients in OpenCV's order (``k1, k2, p1, p2[, k3, ...]``),
        ``n`` in ``DIST_COEFF_COUNTS``.
    rotations : array_like, shape (2, 3, 3), or None
        Rectifying rotations ``R1, R2`` of ``cv2.stereoRectify``; None: undistortion only.
    projections : array_like, shape (2, 3, 3) or (2, 3, 4), or None
        The new camera matrices ``P1, P2`` (their left 3 x 3 part is used); None: the
        camera matrices themselves.
    interpolation : {"nearest", "linear", "cubic"}
        How ``cv2.remap`` samples the images.

    Attributes
    ----------
    image_size_ : tuple of int
        ``(width, height)`` of the training images; every pair must have it.

    Examples
    --------
    >>> K = np.array([[500.0, 0, 40], [0, 500.0, 30], [0, 0, 1]])
    >>> step = StereoUndistort([K, K], np.zeros((2, 5)))
    >>> image = np.random.default_rng(0).integers(0, 256, (60, 80, 3), dtype=np.uint8)
    >>> left, right = step.fit([image], [image]).transform(image, image)
    >>> bool(np.array_equal(left, image))  # no distortion: the same image
    True
    """

    def __init__(self, camera_matrices, dist_coeffs, rotations=None, projections=None, interpolation="linear"):
        self.camera_matrices = camera_matrices
        self.dist_coeffs = dist_coeffs
        self.rotations = rotations
        self.projections = projections
        self.interpolation = interpolation

    def _checked(self) -> tuple:
        K = _pair_of(self.camera_matrices, "camera_matrices", [(3, 3)])
        D = _pair_of(self.dist_coeffs, "dist_coeffs", [(n,) for n in DIST_COEFF_COUNTS])
        R = None if self.rotations is None else _pair_of(self.rotations, "rotations", [(3, 3)])
        P = K if self.projections is None else _pair_of(self.projections, "projections", [(3, 3), (3, 4)])
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"interpolation must be one of {INTERPOLATIONS}, got {self.interpolation!r}")
        return K, D, R, P[:, :, :3]

    def fit(self, lefts, rights):
        """Check the parameters and learn the image size of the training pairs.

        Parameters
        ----------
        lefts, rights : sequence of numpy.ndarray, shape (H, W, 3), uint8
            The training images (only the first pair is read).

        Returns
        -------
        StereoUndistort
            ``self``, fitted.

        Raises
        ------
        TypeError, ValueError
            On bad parameters or images, or a first pair of two sizes.
        """
        self._checked()
        left, right = check_image(lefts[0], "lefts[0]"), check_image(rights[0], "rights[0]")
        if left.shape != right.shape:
            raise ValueError(f"the left and right images must have one size, got {left.shape} and {right.shape}")
        self.image_size_ = (left.shape[1], left.shape[0])
        return self

    def __getstate__(self):
        state = dict(super().__getstate__())
        state.pop("_maps", None)  # rebuilt from the parameters on first use
        return state

    def _camera_maps(self) -> list:
        """Per camera, the fixed-point maps of ``cv2.initUndistortRectifyMap`` (built once)."""
        cache = self.__dict__.get("_maps")
        if cache is None or cache[0] != self.image_size_:
            K, D, R, P = self._checked()
            maps = [cv2.initUndistortRectifyMap(K[c], D[c], None if R is None else R[c], P[c],
                                                self.image_size_, cv2.CV_16SC2) for c in range(2)]
            cache = (self.image_size_, maps)
            self.__dict__["_maps"] = cache
        return cache[1]

    def transform(self, left, right) -> tuple[np.ndarray, np.ndarray]:
        """The pair undistorted (and rectified), as OpenCV's ``remap`` gives it.

        Parameters
        ----------
        left, right : numpy.ndarray, shape (H, W, 3), uint8
            BGR images of the fitted size.

        Returns
        -------
        tuple of numpy.ndarray
            ``(left, right)``, uint8 BGR of the same size; pixels that map from outside
            the image are black.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            Before ``fit``.
        TypeError, ValueError
            On a bad image or one of another size.
        """
        if not hasattr(self, "image_size_"):
            raise NotFittedError("this StereoUndistort is not fitted yet: call fit(lefts, rights) first")
        flag = {"nearest": cv2.INTER_NEAREST, "linear": cv2.INTER_LINEAR, "cubic": cv2.INTER_CUBIC}[self.interpolation]
        out = []
        for image, name, (m1, m2) in zip((left, right), ("left", "right"), self._camera_maps(), strict=True):
            image = check_image(image, name)
            if (image.shape[1], image.shape[0]) != self.image_size_:
                raise ValueError(f"{name} must have the fitted size (width, height) = {self.image_size_}, "
                                 f"got {(image.shape[1], image.shape[0])}")
            out.append(cv2.remap(image, m1, m2, flag, borderMode=cv2.BORDER_CONSTANT))
        return out[0], out[1]
