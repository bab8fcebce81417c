"""The calibrated stereo rig: two pinhole cameras that project 3D points with OpenCV.

``PinholeCamera`` holds intrinsics ``K`` (3x3), distortion coefficients (OpenCV order
``k1, k2, p1, p2, k3``), the image size ``(width, height)`` in pixels and the
world-to-camera extrinsics ``R`` (3x3), ``t`` (3,): a world point ``X`` has camera
coordinates ``R X + t`` (x right, y down, z along the optical axis). ``project``
calls ``cv2.projectPoints`` once for a whole batch and refuses points behind the camera.

``StereoRig`` pairs a left and a right camera. ``StereoRig.default()`` is a
640 x 480 pair (fx = fy = 860 px) 30 cm from the robot, looking from the side and
15 deg from above, with a 70 mm baseline and both optical axes converging on the
middle of the workspace (about 13 deg of vergence), so that every disk of every
configuration of the *wide* workspace (each segment bent up to 70 deg, any bending
plane) lies inside both images, with a margin of about 60 px.
World frame: the robot's base frame (metres, z along the straight robot).

A rig from a stereo calibration (``cv2.stereoCalibrate``: ``K1, D1, K2, D2, R, T``) is
``StereoRig.from_opencv``; its world frame is the left camera's (OpenCV's convention), and
``to_opencv`` gives any rig's calibration back. A calibration says nothing of where the
robot stands: ``placed(R_b, t_b)`` moves the rig's world frame to the robot's base, given
the base's pose in the rig's frame (e.g. ``snakelab.refinement.estimate_base_pose``).

Sizes are bounded to ranges that mean something (``LIMITS``): a typo of an image size or a
focal length is an error naming the argument, not an image of gigabytes.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import cv2
import numpy as np

from ._checks import as_float_array, check_last_axes, check_number_range

__all__ = ["LIMITS", "OPENCV_KEYS", "PinholeCamera", "StereoRig"]

OPENCV_KEYS = ("K1", "D1", "K2", "D2", "R", "T", "image_size")
"""The items of a stereo calibration, ``cv2.stereoCalibrate``'s names (``StereoRig.to_opencv``)."""

LIMITS = MappingProxyType({
    "image_size": (16, 8192),
    "focal_px": (1.0, 1.0e5),
    "distance": (0.01, 10.0),
    "baseline": (1.0e-4, 1.0),
})
"""Accepted ranges (outside them: ``ValueError``).

``image_size``: width and height [px] (an 8192 x 8192 BGR image is 200 MB);
``focal_px``: ``fx``, ``fy`` and ``focal_px`` [px] (1 px is a 175 deg field of view of a
640 px image, 1e5 px a 0.4 deg one); ``distance`` of the default rig from its target [m];
``baseline`` [m].
"""

_DIST_LENGTHS = (4, 5, 8, 12, 14)  # the distortion-vector lengths OpenCV accepts


def _check_image_size(image_size) -> tuple[int, int]:
    lo, hi = LIMITS["image_size"]
    try:
        w, h = image_size
    except (TypeError, ValueError) as exc:
        raise ValueError(f"image_size must be (width, height) in pixels, got {image_size!r}") from exc
    ok = all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in (w, h))
    if not ok or not (lo <= w <= hi and lo <= h <= hi):
        raise ValueError(f"image_size must be two integers in [{lo}, {hi}] (width, height) in pixels, "
                         f"got {image_size!r}")
    return int(w), int(h)


def _check_length(value, name: str, unit: str) -> float:
    return check_number_range(value, name, *LIMITS[name], unit)


def _check_rotation_matrix(R, name: str) -> np.ndarray:
    R = as_float_array(R, name)
    if R.shape != (3, 3):
        raise ValueError(f"{name} must be a 3x3 rotation matrix, got shape {R.shape}")
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) <= 0:
        raise ValueError(f"{name} must be a proper rotation (R R^T = I, det R = +1)")
    return R


@dataclass(frozen=True, eq=False)
class PinholeCamera:
    """A calibrated pinhole camera (OpenCV model).

    Parameters
    ----------
    K : array_like of float, shape (3, 3)
        Intrinsic matrix ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]`` in pixels, with ``fx``
        and ``fy`` in ``LIMITS["focal_px"]``.
    dist : array_like of float or None
        Distortion coefficients in OpenCV order (length 4, 5, 8, 12 or 14); ``None`` is no
        distortion.
    image_size : tuple of int
        ``(width, height)`` in pixels, each in ``LIMITS["image_size"]``.
    R : array_like of float, shape (3, 3)
        World-to-camera rotation.
    t : array_like of float, shape (3,)
        World-to-camera translation [m]: a world point ``X`` has camera coordinates
        ``R X + t``.

    Raises
    ------
    ValueError
        A malformed or out-of-range argument (named in the message).

    See Also
    --------
    StereoRig.default : the workbook's rig.

    Examples
    --------
    >>> cam = PinholeCamera.look_at([0.0, -0.3, 0.03], [0.0, 0.0, 0.03], focal_px=800.0)
    >>> cam.project([0.0, 0.0, 0.03])  # the target lands on the principal point
    array([319.5, 239.5])
    >>> cam.image_size
    (640, 480)
    """

    K: np.ndarray
    dist: np.ndarray | None
    image_size: tuple
    R: np.ndarray
    t: np.ndarray

    def __post_init__(self):
        K = as_float_array(self.K, "K")
        lo, hi = LIMITS["focal_px"]
        if K.shape != (3, 3) or not (lo <= K[0, 0] <= hi and lo <= K[1, 1] <= hi) \
                or not np.allclose(K[2], [0, 0, 1]) or K[1, 0] != 0:
            raise ValueError("K must be a 3x3 intrinsic matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]] "
                             f"with fx, fy in [{lo:g}, {hi:g}] px, got {np.asarray(self.K).tolist()}")
        dist = np.zeros(5) if self.dist is None else as_float_array(self.dist, "dist").ravel()
        if dist.shape[0] not in _DIST_LENGTHS:
            raise ValueError(f"dist must hold 4, 5, 8, 12 or 14 coefficients, got {dist.shape[0]}")
        size = _check_image_size(self.image_size)
        R = _check_rotation_matrix(self.R, "R")
        t = check_last_axes(as_float_array(self.t, "t").ravel(), (3,), "t", "translation [m]")
        for name, value in (("K", K), ("dist", dist), ("R", R), ("t", t)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "image_size", size)
        rvec, _ = cv2.Rodrigues(R)
        object.__setattr__(self, "_rvec", rvec)
        object.__setattr__(self, "_tvec", t.reshape(3, 1).copy())

    # ------------------------------------------------------------ construction
    @classmethod
    def look_at(cls, eye, target, *, focal_px: float = 860.0, image_size=(640, 480),
                up=(0.0, 0.0, 1.0), principal_point=None, dist=None) -> PinholeCamera:
        """A camera at a point whose optical axis passes through a target.

        Image x points along ``forward x up`` (to the right when ``up`` is up) and image
        y downwards.

        Parameters
        ----------
        eye : array_like of float, shape (3,)
            Optical centre [m].
        target : array_like of float, shape (3,)
            A point [m] on the optical axis.
        focal_px : float
            ``fx = fy`` [px], in ``LIMITS["focal_px"]``.
        image_size : tuple of int
            ``(width, height)`` [px].
        up : array_like of float, shape (3,)
            The world direction that is up in the image.
        principal_point : tuple of float or None
            ``(cx, cy)`` [px]; default the image centre ``((W - 1) / 2, (H - 1) / 2)``.
        dist : array_like of float or None
            Distortion coefficients (OpenCV order).

        Returns
        -------
        PinholeCamera
            The camera.

        Raises
        ------
        ValueError
            Equal ``eye`` and ``target``, ``up`` along the view, or a bad size.
        """
        eye = check_last_axes(as_float_array(eye, "eye").ravel(), (3,), "eye", "position [m]")
        target = check_last_axes(as_float_array(target, "target").ravel(), (3,), "target")
        up = check_last_axes(as_float_array(up, "up").ravel(), (3,), "up", "direction")
        w, h = _check_image_size(image_size)
        focal_px = _check_length(focal_px, "focal_px", "px")
        forward = target - eye
        if np.linalg.norm(forward) < 1e-12:
            raise ValueError("eye and target must be different points")
        forward = forward / np.linalg.norm(forward)
        right = np.cross(forward, up)
        if np.linalg.norm(right) < 1e-9:
            raise ValueError("up must not be parallel to the viewing direction")
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        R = np.stack([right, down, forward])
        cx, cy = ((w - 1) / 2, (h - 1) / 2) if principal_point is None else principal_point
        K = np.array([[focal_px, 0.0, cx], [0.0, focal_px, cy], [0.0, 0.0, 1.0]])
        return cls(K, dist, (w, h), R, -R @ eye)

    # ------------------------------------------------------------ geometry
    @property
    def center(self) -> np.ndarray:
        """Optical centre in world coordinates [m]: ``-R^T t``.

        Returns
        -------
        numpy.ndarray of float, shape (3,)
            The centre.
        """
        return -self.R.T @ self.t

    @property
    def optical_axis(self) -> np.ndarray:
        """Unit viewing direction in world coordinates (the camera's z axis).

        Returns
        -------
        numpy.ndarray of float, shape (3,)
            The direction.
        """
        return self.R[2].copy()

    def to_camera(self, points) -> np.ndarray:
        """Camera coordinates ``R X + t`` of world points.

        Parameters
        ----------
        points : array_like of float, shape (..., 3)
            World points [m].

        Returns
        -------
        numpy.ndarray of float, shape (..., 3)
            Camera coordinates [m] (x right, y down, z along the optical axis).
        """
        points = check_last_axes(as_float_array(points, "points"), (3,), "points", "x, y, z [m]")
        return points @ self.R.T + self.t

    def depth(self, points) -> np.ndarray:
        """Camera-z (distance along the optical axis) of world points.

        Parameters
        ----------
        points : array_like of float, shape (..., 3)
            World points [m].

        Returns
        -------
        numpy.ndarray of float, shape (...)
            Depth [m].
        """
        points = check_last_axes(as_float_array(points, "points"), (3,), "points", "x, y, z [m]")
        return points @ self.R[2] + self.t[2]

    def project(self, points, *, name: str = "camera") -> np.ndarray:
        """Pixel coordinates (x right, y down) of world points, with ``cv2.projectPoints``.

        One ``cv2.projectPoints`` call for the whole batch.

        Parameters
        ----------
        points : array_like of float, shape (..., 3)
            World points [m].
        name : str
            The camera's name in error messages.

        Returns
        -------
        numpy.ndarray of float, shape (..., 2)
            Pixel coordinates.

        Raises
        ------
        ValueError
            A point not in front of the camera (camera-z <= 0), where the pinhole model
            has no meaning.
        """
        points = check_last_axes(as_float_array(points, "points"), (3,), "points", "x, y, z [m]")
        flat = np.ascontiguousarray(points.reshape(-1, 3))
        if flat.shape[0] == 0:
            return np.empty(points.shape[:-1] + (2,))
        z = flat @ self.R[2] + self.t[2]
        behind = z <= 1e-9
        if np.any(behind):
            raise ValueError(f"points must lie in front of the {name} (camera-z > 0): "
                             f"{int(behind.sum())} of {z.size} point(s) are behind it "
                             f"(min camera-z {z.min():.4g} m)")
        uv, _ = cv2.projectPoints(flat, self._rvec, self._tvec, self.K, self.dist)
        return uv.reshape(points.shape[:-1] + (2,))

    def in_image(self, uv, margin: float = 0.0) -> np.ndarray:
        """Whether pixel coordinates lie inside the image by a margin.

        Parameters
        ----------
        uv : array_like of float, shape (..., 2)
            Pixel coordinates (NaN allowed: outside).
        margin : float
            Least distance [px] from the image border.

        Returns
        -------
        numpy.ndarray of bool, shape (...)
            True inside.
        """
        uv = check_last_axes(as_float_array(uv, "uv", finite=False), (2,), "uv", "x, y [px]")
        w, h = self.image_size
        return ((uv[..., 0] >= margin - 0.5) & (uv[..., 0] <= w - 0.5 - margin)
                & (uv[..., 1] >= margin - 0.5) & (uv[..., 1] <= h - 0.5 - margin))

    def frustum(self, depth: float) -> np.ndarray:
        """The optical centre and the image corners back-projected to a depth, for drawing.

        Parameters
        ----------
        depth : float
            Camera-z [m] of the corners (distortion ignored).

        Returns
        -------
        numpy.ndarray of float, shape (5, 3)
            World coordinates [m] of the centre and the four corners.
        """
        w, h = self.image_size
        corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]])
        rays = np.linalg.solve(self.K, np.column_stack([corners, np.ones(4)]).T).T
        cam = rays * (depth / rays[:, 2:3])
        world = (cam - self.t) @ self.R  # R^T (X_c - t)
        return np.vstack([self.center, world])

    # ------------------------------------------------------------ serialisation
    def to_dict(self) -> dict:
        """Plain-JSON description (lists of floats), e.g. for a cache manifest.

        Returns
        -------
        dict
            ``K``, ``dist``, ``image_size``, ``R``, ``t``.
        """
        return {"K": self.K.tolist(), "dist": self.dist.tolist(),
                "image_size": list(self.image_size), "R": self.R.tolist(), "t": self.t.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> PinholeCamera:
        """The camera described by a ``to_dict()`` result.

        Parameters
        ----------
        d : dict
            As returned by ``to_dict``.

        Returns
        -------
        PinholeCamera
            The camera.
        """
        return cls(np.array(d["K"]), np.array(d["dist"]), tuple(d["image_size"]),
                   np.array(d["R"]), np.array(d["t"]))


@dataclass(frozen=True, eq=False)
class StereoRig:
    """A left and a right ``PinholeCamera`` with the same image size.

    Parameters
    ----------
    left, right : PinholeCamera
        The two cameras.

    Raises
    ------
    TypeError
        A camera that is not a ``PinholeCamera``.
    ValueError
        Different image sizes.

    Examples
    --------
    >>> rig = StereoRig.default()
    >>> rig.image_size, round(rig.baseline, 6)
    ((640, 480), 0.07)
    >>> StereoRig.from_dict(rig.to_dict()).to_dict() == rig.to_dict()
    True
    """

    left: PinholeCamera
    right: PinholeCamera

    def __post_init__(self):
        for name in ("left", "right"):
            if not isinstance(getattr(self, name), PinholeCamera):
                raise TypeError(f"{name} must be a PinholeCamera, got {type(getattr(self, name)).__name__}")
        if self.left.image_size != self.right.image_size:
            raise ValueError(f"left and right cameras must have the same image_size, got "
                             f"{self.left.image_size} and {self.right.image_size}")

    @classmethod
    def default(cls, image_size=(640, 480), *, focal_px: float = 860.0, distance: float = 0.30,
                baseline: float = 0.07, elevation: float = np.deg2rad(15.0),
                azimuth: float = 0.0, target=(0.0, 0.0, 0.032)) -> StereoRig:
        """The workbook's rig: a verged pair looking at the robot from the side.

        The midpoint of the two optical centres sits ``distance`` from ``target`` on the
        ``-y`` side of the robot (rotated by ``azimuth`` about z), raised by
        ``elevation``; the cameras are ``baseline`` apart along the horizontal
        perpendicular to the view, and both look at ``target`` (vergence
        ``2 atan(baseline / (2 distance))``).

        Parameters
        ----------
        image_size : tuple of int
            ``(width, height)`` [px], each in ``LIMITS["image_size"]``.
        focal_px : float
            Focal length [px] at 640 px wide; it scales with the width, so a larger image
            sees the same field of view.
        distance : float
            Distance [m] of the cameras' midpoint from ``target``, in ``LIMITS["distance"]``.
        baseline : float
            Distance [m] between the optical centres, in ``LIMITS["baseline"]``.
        elevation : float
            Angle [rad] above the horizontal, in ``(-pi/2, pi/2)``.
        azimuth : float
            Rotation [rad] of the viewpoint about z.
        target : array_like of float, shape (3,)
            The point [m] both cameras look at.

        Returns
        -------
        StereoRig
            The rig.

        Raises
        ------
        ValueError
            An argument out of its range (named in the message).
        """
        w, h = _check_image_size(image_size)
        distance = _check_length(distance, "distance", "m")
        baseline = _check_length(baseline, "baseline", "m")
        focal_px = _check_length(focal_px, "focal_px", "px")
        if not abs(elevation) < np.pi / 2:
            raise ValueError(f"elevation must lie in (-pi/2, pi/2) rad, got {elevation!r}")
        target = check_last_axes(as_float_array(target, "target").ravel(), (3,), "target")
        back = np.array([np.sin(azimuth) * np.cos(elevation), -np.cos(azimuth) * np.cos(elevation),
                         np.sin(elevation)])
        side = np.array([np.cos(azimuth), np.sin(azimuth), 0.0])  # towards the image's right
        mid = target + distance * back
        f = focal_px * w / 640.0
        left = PinholeCamera.look_at(mid - side * baseline / 2, target, focal_px=f, image_size=(w, h))
        right = PinholeCamera.look_at(mid + side * baseline / 2, target, focal_px=f, image_size=(w, h))
        return cls(left, right)

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` in pixels, shared by both cameras.

        Returns
        -------
        tuple of int
            The size.
        """
        return self.left.image_size

    @property
    def cameras(self) -> tuple[PinholeCamera, PinholeCamera]:
        """Both cameras.

        Returns
        -------
        tuple of PinholeCamera
            ``(left, right)``.
        """
        return (self.left, self.right)

    @property
    def baseline(self) -> float:
        """Distance between the optical centres [m].

        Returns
        -------
        float
            The baseline.
        """
        return float(np.linalg.norm(self.right.center - self.left.center))

    @property
    def vergence(self) -> float:
        """Angle between the two optical axes [rad].

        Returns
        -------
        float
            The vergence.
        """
        c = np.clip(self.left.optical_axis @ self.right.optical_axis, -1.0, 1.0)
        return float(np.arccos(c))

    def project(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates of world points in both cameras.

        Parameters
        ----------
        points : array_like of float, shape (..., 3)
            World points [m].

        Returns
        -------
        uv_left, uv_right : numpy.ndarray of float, shape (..., 2)
            Pixel coordinates in the left and the right image.

        Raises
        ------
        ValueError
            A point behind a camera (the message names which).
        """
        return (self.left.project(points, name="left camera"),
                self.right.project(points, name="right camera"))

    def in_both_images(self, points, margin: float = 0.0) -> np.ndarray:
        """Whether world points project inside both images by a margin.

        Parameters
        ----------
        points : array_like of float, shape (..., 3)
            World points [m].
        margin : float
            Least distance [px] from the image borders.

        Returns
        -------
        numpy.ndarray of bool, shape (...)
            True where inside both.
        """
        uv_l, uv_r = self.project(points)
        return self.left.in_image(uv_l, margin) & self.right.in_image(uv_r, margin)

    def moved(self, rotation=(0.0, 0.0, 0.0), translation=(0.0, 0.0, 0.0), about=None) -> StereoRig:
        """The rig after a rigid motion of both cameras together (e.g. bumped after calibration).

        The rig turns by the rotation vector ``rotation`` (axis times angle, Rodrigues) about
        the point ``about``, then shifts by ``translation``; intrinsics, distortion and the
        cameras' relative pose are kept.

        Parameters
        ----------
        rotation : array_like of float, shape (3,)
            Rotation vector [rad] in the world frame.
        translation : array_like of float, shape (3,)
            Shift [m] in the world frame.
        about : array_like of float, shape (3,), or None
            Centre of the rotation [m]; None: the midpoint of the two optical centres.

        Returns
        -------
        StereoRig
            The moved rig.

        Raises
        ------
        ValueError
            A malformed argument.

        Examples
        --------
        >>> rig = StereoRig.default()
        >>> moved = rig.moved(rotation=[0.0, 0.0, np.deg2rad(1.0)], translation=[0.002, 0.0, 0.0])
        >>> round(moved.baseline, 6), round(float(np.rad2deg(moved.vergence - rig.vergence)), 9)
        (0.07, 0.0)
        >>> float(np.linalg.norm(moved.left.center - rig.left.center)) > 0.002
        True
        """
        rvec = check_last_axes(as_float_array(rotation, "rotation").ravel(), (3,), "rotation",
                               "rotation vector [rad]")
        shift = check_last_axes(as_float_array(translation, "translation").ravel(), (3,),
                                "translation", "shift [m]")
        centre = ((self.left.center + self.right.center) / 2 if about is None else
                  check_last_axes(as_float_array(about, "about").ravel(), (3,), "about", "point [m]"))
        Rm, _ = cv2.Rodrigues(rvec.reshape(3, 1))
        cams = []
        for cam in self.cameras:
            c = Rm @ (cam.center - centre) + centre + shift
            R = cam.R @ Rm.T  # camera-to-world turns with the rig
            cams.append(PinholeCamera(cam.K, cam.dist, cam.image_size, R, -R @ c))
        return StereoRig(*cams)

    @classmethod
    def from_opencv(cls, K1, D1, K2, D2, R, T, image_size) -> StereoRig:
        """The rig of a stereo calibration, in the left camera's frame (``cv2.stereoCalibrate``).

        OpenCV's convention: a point ``X`` in the left camera's frame is ``R X + T`` in the
        right camera's; the returned rig's world frame is the left camera's (left ``R = I``,
        ``t = 0``). ``placed`` puts the robot's base at its origin.

        Parameters
        ----------
        K1, K2 : array_like of float, shape (3, 3)
            Camera matrices [px] of the left and the right camera.
        D1, D2 : array_like of float or None
            Their distortion coefficients, OpenCV's order (4, 5, 8, 12 or 14; any shape
            that flattens to that, e.g. ``(1, 5)``); None: none.
        R : array_like of float, shape (3, 3)
            Rotation from the left camera's frame to the right's.
        T : array_like of float, shape (3,) or (3, 1)
            Translation [m] from the left camera's frame to the right's (metres: a
            calibration made with a board in millimetres must be scaled by 1e-3).
        image_size : tuple of int
            ``(width, height)`` [px] of both cameras.

        Returns
        -------
        StereoRig
            The rig.

        Raises
        ------
        ValueError
            A malformed matrix, a distortion vector of another length, ``R`` not a
            rotation, a baseline outside ``LIMITS["baseline"]`` (a ``T`` in millimetres).

        Examples
        --------
        >>> rig = StereoRig.default()
        >>> calib = rig.to_opencv()
        >>> sorted(calib) == sorted(OPENCV_KEYS), round(float(np.linalg.norm(calib["T"])), 6)
        (True, 0.07)
        >>> again = StereoRig.from_opencv(**calib).placed(rig.left.R, rig.left.t)
        >>> X = [0.01, 0.0, 0.05]
        >>> bool(np.allclose(again.project(X), rig.project(X)))
        True
        """
        T = check_last_axes(as_float_array(T, "T").ravel(), (3,), "T", "translation [m]")
        lo, hi = LIMITS["baseline"]
        if not lo <= np.linalg.norm(T) <= hi:
            raise ValueError(f"T must be the translation between the cameras in metres, |T| in [{lo:g}, {hi:g}], "
                             f"got |T| = {np.linalg.norm(T):.6g} (a calibration in millimetres: scale T by 1e-3)")
        left = PinholeCamera(K1, D1, image_size, np.eye(3), np.zeros(3))
        right = PinholeCamera(K2, D2, image_size, _check_rotation_matrix(R, "R"), T)
        return cls(left, right)

    def to_opencv(self) -> dict:
        """The rig's stereo calibration, as ``cv2.stereoCalibrate`` gives it.

        Returns
        -------
        dict
            ``K1, D1, K2, D2`` (camera matrices and distortion coefficients), ``R``, ``T``
            (right-from-left rotation and translation [m]) and ``image_size``: the keywords
            of ``from_opencv`` (``OPENCV_KEYS``). The rig's world frame is lost: the left
            camera's pose in it is ``(self.left.R, self.left.t)``.
        """
        R = self.right.R @ self.left.R.T
        return {"K1": self.left.K.copy(), "D1": self.left.dist.copy(), "K2": self.right.K.copy(),
                "D2": self.right.dist.copy(), "R": R, "T": self.right.t - R @ self.left.t,
                "image_size": self.image_size}

    def placed(self, rotation, translation) -> StereoRig:
        """The same cameras with the world frame moved to a frame whose pose in this one is given.

        With ``X_here = rotation @ X_new + translation`` (e.g. the robot's base in the left
        camera's frame), each camera's extrinsics become ``R rotation``, ``R translation + t``.

        Parameters
        ----------
        rotation : array_like of float, shape (3, 3)
            Rotation of the new frame in this rig's world frame.
        translation : array_like of float, shape (3,)
            Its origin [m] in this rig's world frame.

        Returns
        -------
        StereoRig
            The rig with the new world frame.

        Raises
        ------
        ValueError
            ``rotation`` not a rotation, or a malformed ``translation``.
        """
        Rb = _check_rotation_matrix(rotation, "rotation")
        tb = check_last_axes(as_float_array(translation, "translation").ravel(), (3,), "translation",
                             "position [m]")
        return StereoRig(*(PinholeCamera(c.K, c.dist, c.image_size, c.R @ Rb, c.R @ tb + c.t)
                           for c in self.cameras))

    def to_dict(self) -> dict:
        """Plain-JSON description of both cameras.

        Returns
        -------
        dict
            ``{"left": ..., "right": ...}``, each ``PinholeCamera.to_dict()``.
        """
        return {"left": self.left.to_dict(), "right": self.right.to_dict()}

    @classmethod
    def from_dict(cls, d: dict) -> StereoRig:
        """The rig described by a ``to_dict()`` result.

        Parameters
        ----------
        d : dict
            As returned by ``to_dict``.

        Returns
        -------
        StereoRig
            The rig.
        """
        return cls(PinholeCamera.from_dict(d["left"]), PinholeCamera.from_dict(d["right"]))
