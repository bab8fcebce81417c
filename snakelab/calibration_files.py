"""Stereo calibrations on disk: the YAML / XML files ``cv2.FileStorage`` writes.

A stereo calibration (``cv2.stereoCalibrate``) is usually saved with ``cv2.FileStorage``
as named matrices: OpenCV's own sample (``stereo_calib.cpp``) writes ``M1, D1, M2, D2`` to
``intrinsics.yml`` and ``R, T, R1, R2, P1, P2, Q`` to ``extrinsics.yml``; other tools
write ``K1``, ``cameraMatrix1``, ``distCoeffs1`` and so on. ``read_calibration`` reads one
such file, or several that together hold the calibration, accepting every name of
``KEY_ALIASES``, and returns the ``snakelab.camera.StereoRig`` (``StereoRig.from_opencv``:
the left camera's frame). ``write_calibration`` writes a rig's calibration under the names
``K1, D1, K2, D2, R, T`` plus ``image_width`` and ``image_height``; the format follows the
suffix (``.yml`` / ``.yaml``, ``.xml``, ``.json``).

``read_robot`` reads a robot's geometry (``snakelab.robot.Robot``'s parameters) from a JSON
file, e.g. ``{"n_segments": 3, "segment_lengths": 0.03, "disk_radius": 0.0045}``.

``T`` is read in the file's unit times ``t_scale``: a calibration made with a board
measured in millimetres needs ``t_scale=1e-3`` (snakelab's lengths are metres).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from types import MappingProxyType

import cv2
import numpy as np

from .camera import StereoRig
from .robot import Robot

__all__ = ["KEY_ALIASES", "ROBOT_FIELDS", "SUFFIXES", "read_calibration", "read_robot", "write_calibration"]

ROBOT_FIELDS = ("n_segments", "segment_lengths", "disk_radius", "disk_thickness", "n_disks", "pitch_radius", "colors")
"""The keys a robot file may hold (``snakelab.robot.Robot``'s parameters; lengths in metres)."""

KEY_ALIASES = MappingProxyType({
    "K1": ("K1", "M1", "cameraMatrix1", "camera_matrix_1", "camera_matrix_left", "left_camera_matrix"),
    "D1": ("D1", "distCoeffs1", "dist_coeffs_1", "distortion_coefficients_left", "left_dist_coeffs"),
    "K2": ("K2", "M2", "cameraMatrix2", "camera_matrix_2", "camera_matrix_right", "right_camera_matrix"),
    "D2": ("D2", "distCoeffs2", "dist_coeffs_2", "distortion_coefficients_right", "right_dist_coeffs"),
    "R": ("R", "rotation", "R_rl"),
    "T": ("T", "translation", "T_rl"),
})
"""The node names each item of a stereo calibration is read under (the first found wins)."""

SUFFIXES = (".yml", ".yaml", ".xml", ".json")
"""File suffixes ``cv2.FileStorage`` reads and writes."""

_SIZE_KEYS = (("image_width", "image_height"), ("imageWidth", "imageHeight"), ("width", "height"))


def _check_path(path, name: str = "path") -> Path:
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"{name} must be a file path (str or os.PathLike), got {type(path).__name__}")
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise ValueError(f"{name} must end in one of {', '.join(SUFFIXES)} (cv2.FileStorage's formats), "
                         f"got {str(path)!r}")
    return path


def _nodes(path: Path) -> dict:
    """Every top-level node of one FileStorage file: matrices as arrays, numbers as floats, sequences as arrays."""
    if not path.is_file():
        raise FileNotFoundError(f"no calibration file {str(path)!r}")
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:  # OpenCV's parse error (SystemError through some bindings)
        raise ValueError(f"{str(path)!r} is not a file cv2.FileStorage can read: "
                         f"{getattr(exc, 'err', exc)}") from None
    if not fs.isOpened():
        raise ValueError(f"{str(path)!r} is not a file cv2.FileStorage can read")
    out = {}
    try:
        root = fs.root()
        for key in root.keys():
            node = root.getNode(key)
            if node.isReal() or node.isInt():
                out[key] = float(node.real())
            elif node.isSeq():
                out[key] = np.array([node.at(i).real() for i in range(node.size())], dtype=float)
            elif node.isMap() and node.mat() is not None:  # an opencv-matrix node
                out[key] = np.asarray(node.mat(), dtype=float)
    finally:
        fs.release()
    return out


def _image_size(nodes: dict, image_size, paths) -> tuple[int, int]:
    if image_size is not None:
        return tuple(image_size)
    found = nodes.get("image_size", nodes.get("imageSize"))
    if found is not None and np.size(found) == 2:
        return tuple(int(v) for v in np.ravel(found))
    for wk, hk in _SIZE_KEYS:
        if wk in nodes and hk in nodes:
            return int(nodes[wk]), int(nodes[hk])
    raise ValueError(f"{', '.join(map(str, paths))} hold(s) no image size (image_width and image_height, or "
                     "image_size = [width, height]): give image_size=(width, height)")


def read_calibration(*paths, image_size=None, t_scale: float = 1.0) -> StereoRig:
    """The stereo rig of a calibration saved by ``cv2.FileStorage`` (YAML, XML or JSON).

    Parameters
    ----------
    *paths : str or os.PathLike
        One file, or several that together hold it (e.g. OpenCV's ``intrinsics.yml`` and
        ``extrinsics.yml``); a later file's node of the same name wins.
    image_size : tuple of int or None
        ``(width, height)`` [px]; None: read from the files (``image_width`` and
        ``image_height``, or ``image_size``).
    t_scale : float
        Factor from the file's unit of ``T`` to metres (1e-3 for millimetres), positive.

    Returns
    -------
    StereoRig
        ``StereoRig.from_opencv`` of the calibration: world frame the left camera's.

    Raises
    ------
    FileNotFoundError
        A path that is not a file.
    TypeError, ValueError
        No path, an unknown suffix, a file ``cv2.FileStorage`` cannot read, a missing item
        (the message lists the names looked for), or a malformed one.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> rig = StereoRig.default()
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "stereo.yml"
    >>> write_calibration(path, rig)
    >>> again = read_calibration(path)
    >>> bool(np.allclose(again.to_opencv()["T"], rig.to_opencv()["T"])), again.image_size
    (True, (640, 480))
    """
    if not paths:
        raise TypeError("read_calibration needs at least one file path")
    if isinstance(t_scale, bool) or not isinstance(t_scale, (int, float)) or not np.isfinite(t_scale) \
            or t_scale <= 0:
        raise ValueError(f"t_scale must be a positive number (metres per unit of T in the file), got {t_scale!r}")
    nodes = {}
    for i, p in enumerate(paths):
        nodes.update(_nodes(_check_path(p, f"paths[{i}]")))
    items = {}
    for item, aliases in KEY_ALIASES.items():
        key = next((a for a in aliases if a in nodes), None)
        if key is None:
            raise ValueError(f"{', '.join(map(str, paths))} hold(s) no {item} (looked for {', '.join(aliases)}; "
                             f"found {', '.join(sorted(nodes)) or 'nothing'})")
        items[item] = nodes[key]
    items["T"] = np.asarray(items["T"], dtype=float) * t_scale
    return StereoRig.from_opencv(**items, image_size=_image_size(nodes, image_size, paths))


def write_calibration(path, rig: StereoRig) -> None:
    """Write a rig's stereo calibration with ``cv2.FileStorage`` (format by suffix).

    Parameters
    ----------
    path : str or os.PathLike
        Ends in ``.yml``, ``.yaml``, ``.xml`` or ``.json``; overwritten.
    rig : StereoRig
        The rig; ``rig.to_opencv()`` is written (``K1, D1, K2, D2, R, T`` as matrices,
        ``image_width``, ``image_height`` as integers), ``T`` in metres.

    Raises
    ------
    TypeError, ValueError
        ``rig`` not a ``StereoRig``, or a bad path.
    """
    if not isinstance(rig, StereoRig):
        raise TypeError(f"rig must be a snakelab.camera.StereoRig, got {type(rig).__name__}")
    path = _check_path(path)
    calib = rig.to_opencv()
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE)
    try:
        for key in ("K1", "D1", "K2", "D2", "R", "T"):
            value = np.asarray(calib[key], dtype=np.float64)
            fs.write(key, value.reshape(1, -1) if key.startswith("D") else
                     value if value.ndim == 2 else value.reshape(-1, 1))
        fs.write("image_width", int(calib["image_size"][0]))
        fs.write("image_height", int(calib["image_size"][1]))
    finally:
        fs.release()
    os.replace(tmp, path)


def read_robot(path) -> Robot:
    """A robot's geometry from a JSON file of ``snakelab.robot.Robot``'s parameters.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.json`` file holding an object with keys of ``ROBOT_FIELDS`` (the rest default).

    Returns
    -------
    snakelab.robot.Robot
        The robot.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Not JSON, not an object, an unknown key, or a parameter ``Robot`` refuses.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "robot.json"
    >>> _ = path.write_text('{"n_segments": 2, "segment_lengths": [0.04, 0.03]}')
    >>> read_robot(path).total_length
    0.07
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a file path (str or os.PathLike), got {type(path).__name__}")
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no robot file {str(path)!r}")
    try:
        spec = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{str(path)!r} is not a JSON robot file: {exc}") from None
    if not isinstance(spec, dict):
        raise ValueError(f"{str(path)!r} must hold a JSON object of {', '.join(ROBOT_FIELDS)}")
    unknown = sorted(set(spec) - set(ROBOT_FIELDS))
    if unknown:
        raise ValueError(f"{str(path)!r} has unknown key(s) {unknown}; a robot file takes {', '.join(ROBOT_FIELDS)}")
    if isinstance(spec.get("colors"), list):
        spec["colors"] = tuple(tuple(c) if isinstance(c, list) else c for c in spec["colors"])
    if isinstance(spec.get("segment_lengths"), list):
        spec["segment_lengths"] = tuple(spec["segment_lengths"])
    try:
        return Robot(**spec)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{str(path)!r}: {exc}") from None
