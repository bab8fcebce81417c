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
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ._checks import as_float_array, check_last_axes

_DIST_LENGTHS = (4, 5, 8, 12, 14)  # the distortion-vector lengths OpenCV accepts


def _check_image_size(image_size) -> tuple[int, int]:
    try:
        w, h = image_size
    except (TypeError, ValueError) as exc:
        raise ValueError(f"image_size must be (width, height) in pixels, got {image_size!r}") from exc
    ok = all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in (w, h))
    if not ok or w < 1 or h < 1:
        raise ValueError(f"image_size must be two integers >= 1 (width, height) in pixels, "
                         f"got {image_size!r}")
    return int(w), int(h)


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
    K: intrinsic matrix ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]`` in pixels.
    dist: distortion coefficients (length 4, 5, 8, 12 or 14; ``None`` = no distortion).
    image_size: ``(width, height)`` in pixels.
    R, t: world-to-camera rotation (3x3) and translation (3,) [m].
    """

    K: np.ndarray
    dist: np.ndarray | None
    image_size: tuple
    R: np.ndarray
    t: np.ndarray

    def __post_init__(self):
        K = as_float_array(self.K, "K")
        if K.shape != (3, 3) or K[0, 0] <= 0 or K[1, 1] <= 0 or not np.allclose(K[2], [0, 0, 1]) \
                or K[1, 0] != 0:
            raise ValueError("K must be a 3x3 intrinsic matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]] "
                             f"with fx, fy > 0, got {np.asarray(self.K).tolist()}")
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
        """A camera at ``eye`` [m] whose optical axis passes through ``target`` [m].

        Image x points along ``forward x up`` (to the right when ``up`` is up) and image
        y downwards; ``focal_px`` is ``fx = fy``; the principal point defaults to the
        image centre ``((W - 1) / 2, (H - 1) / 2)``.
        """
        eye = check_last_axes(as_float_array(eye, "eye").ravel(), (3,), "eye", "position [m]")
        target = check_last_axes(as_float_array(target, "target").ravel(), (3,), "target")
        up = check_last_axes(as_float_array(up, "up").ravel(), (3,), "up", "direction")
        w, h = _check_image_size(image_size)
        if not np.isfinite(focal_px) or focal_px <= 0:
            raise ValueError(f"focal_px must be a positive focal length in pixels, got {focal_px!r}")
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
        """Optical centre in world coordinates [m]: ``-R^T t``."""
        return -self.R.T @ self.t

    @property
    def optical_axis(self) -> np.ndarray:
        """Unit viewing direction in world coordinates (the camera's z axis)."""
        return self.R[2].copy()

    def to_camera(self, points) -> np.ndarray:
        """Camera coordinates ``R X + t`` of world points ``(..., 3)``."""
        points = check_last_axes(as_float_array(points, "points"), (3,), "points", "x, y, z [m]")
        return points @ self.R.T + self.t

    def depth(self, points) -> np.ndarray:
        """Camera-z (distance along the optical axis) of world points ``(..., 3)`` -> ``(...)``."""
        points = check_last_axes(as_float_array(points, "points"), (3,), "points", "x, y, z [m]")
        return points @ self.R[2] + self.t[2]

    def project(self, points, *, name: str = "camera") -> np.ndarray:
        """Pixel coordinates ``(..., 2)`` (x right, y down) of world points ``(..., 3)``.

        One ``cv2.projectPoints`` call for the whole batch. Raises ``ValueError`` if a
        point is not in front of the camera (camera-z <= 0), where the pinhole model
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
        """Whether pixel coordinates ``(..., 2)`` lie inside the image by ``margin`` px."""
        uv = check_last_axes(as_float_array(uv, "uv", finite=False), (2,), "uv", "x, y [px]")
        w, h = self.image_size
        return ((uv[..., 0] >= margin - 0.5) & (uv[..., 0] <= w - 0.5 - margin)
                & (uv[..., 1] >= margin - 0.5) & (uv[..., 1] <= h - 0.5 - margin))

    def frustum(self, depth: float) -> np.ndarray:
        """World coordinates ``(5, 3)`` of the optical centre and the four image corners
        back-projected to camera-z ``depth`` [m] (distortion ignored): for drawing."""
        w, h = self.image_size
        corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]])
        rays = np.linalg.solve(self.K, np.column_stack([corners, np.ones(4)]).T).T
        cam = rays * (depth / rays[:, 2:3])
        world = (cam - self.t) @ self.R  # R^T (X_c - t)
        return np.vstack([self.center, world])

    # ------------------------------------------------------------ serialisation
    def to_dict(self) -> dict:
        """Plain-JSON description (lists of floats), e.g. for a cache manifest."""
        return {"K": self.K.tolist(), "dist": self.dist.tolist(),
                "image_size": list(self.image_size), "R": self.R.tolist(), "t": self.t.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> PinholeCamera:
        """Inverse of ``to_dict``."""
        return cls(np.array(d["K"]), np.array(d["dist"]), tuple(d["image_size"]),
                   np.array(d["R"]), np.array(d["t"]))


@dataclass(frozen=True, eq=False)
class StereoRig:
    """A left and a right ``PinholeCamera`` with the same image size."""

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
        """The workbook's rig: a verged pair looking at ``target`` [m] from the side.

        The midpoint of the two optical centres sits ``distance`` [m] from ``target``
        on the ``-y`` side of the robot (rotated by ``azimuth`` about z), raised by
        ``elevation`` [rad]; the cameras are ``baseline`` [m] apart along the
        horizontal perpendicular to the view, and both look at ``target`` (vergence
        ``2 atan(baseline / (2 distance))``). ``focal_px`` scales with the image width
        (860 px at 640 px wide), so a larger image sees the same field of view.
        """
        w, h = _check_image_size(image_size)
        for name, value in (("distance", distance), ("baseline", baseline), ("focal_px", focal_px)):
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be positive, got {value!r}")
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
        """``(width, height)`` in pixels, shared by both cameras."""
        return self.left.image_size

    @property
    def cameras(self) -> tuple[PinholeCamera, PinholeCamera]:
        """``(left, right)``."""
        return (self.left, self.right)

    @property
    def baseline(self) -> float:
        """Distance between the optical centres [m]."""
        return float(np.linalg.norm(self.right.center - self.left.center))

    @property
    def vergence(self) -> float:
        """Angle between the two optical axes [rad]."""
        c = np.clip(self.left.optical_axis @ self.right.optical_axis, -1.0, 1.0)
        return float(np.arccos(c))

    def project(self, points) -> tuple[np.ndarray, np.ndarray]:
        """``(uv_left, uv_right)``, each ``(..., 2)`` px, of world points ``(..., 3)``."""
        return (self.left.project(points, name="left camera"),
                self.right.project(points, name="right camera"))

    def in_both_images(self, points, margin: float = 0.0) -> np.ndarray:
        """Whether world points ``(..., 3)`` project inside both images by ``margin`` px."""
        uv_l, uv_r = self.project(points)
        return self.left.in_image(uv_l, margin) & self.right.in_image(uv_r, margin)

    def to_dict(self) -> dict:
        """Plain-JSON description of both cameras."""
        return {"left": self.left.to_dict(), "right": self.right.to_dict()}

    @classmethod
    def from_dict(cls, d: dict) -> StereoRig:
        """Inverse of ``to_dict``."""
        return cls(PinholeCamera.from_dict(d["left"]), PinholeCamera.from_dict(d["right"]))
