"""Stereo images and angle labels on disk: folders of PNG/JPEG pairs and CSV files, in and out.

One job: the file formats of a real rig, so that images from any camera reach
``StereoPipeline`` exactly as snakelab's own renderer's do, and its estimates go back out.

* A stereo set is two folders of images paired by frame, the part of the names that
  differs between a folder's files (``pairs_from_folders``, ``frame_keys``), or a CSV
  with columns ``left,right`` (``pairs_from_csv``), paths relative to the CSV.
  ``StereoFiles`` holds the paths and reads the pairs (``pair``, ``read_all``,
  ``chunks``), checking every image against the first one's size.
* Labels (``read_labels``) are a CSV with one row per frame: ``left,right`` then
  ``seg1_alpha,seg1_beta,seg1_gamma,seg2_alpha,...``, the ZYX Euler angles of each
  segment's end disk in the base frame, in degrees; or ``seg1_theta,seg1_delta,...``,
  each segment's configuration ``(theta_L, delta)`` in degrees (``theta_L = 90`` is a
  straight segment, the paper's eq. (2)), converted with ``snakelab.kinematics``.
  ``write_labels`` writes the same layout (an empty cell for a segment without an
  estimate); ``write_stereo_set`` writes images and labels together.

Everything returned is in radians and BGR uint8 (``cv2.imread``), as inside the package.
A missing file is a ``FileNotFoundError`` naming it; an unreadable image, an image whose
size differs from the others', left and right folders with different counts, or a
malformed CSV is a ``ValueError`` that names the file (and row, column).

Examples
--------
>>> import tempfile, pathlib
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> image = np.full((4, 6, 3), 128, np.uint8)
>>> E = np.radians([[[10.0, 20.0, 30.0]]])
>>> csv_path = write_stereo_set(folder, [image], [image], E)
>>> labels = read_labels(csv_path)
>>> len(labels.files), np.degrees(labels.euler).round(6).tolist()
(1, [[[10.0, 20.0, 30.0]]])
"""

from __future__ import annotations

import csv
import io as _io
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from . import kinematics
from ._checks import check_int_range
from ._files import atomic_write, atomic_write_text
from .segmentation import check_image

__all__ = ["IMAGE_SUFFIXES", "Labels", "StereoFiles", "frame_keys", "image_files", "label_columns", "pairs_from_csv",
           "pairs_from_folders", "read_image", "read_labels", "write_image", "write_labels",
           "write_stereo_set"]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
"""File suffixes read as images (any letter case)."""

EULER_AXES = ("alpha", "beta", "gamma")
CONFIG_AXES = ("theta", "delta")
_COLUMN = re.compile(r"^seg(\d+)_(alpha|beta|gamma|theta|delta)$")


def read_image(path) -> np.ndarray:
    """One image as OpenCV reads it: BGR uint8 ``(H, W, 3)`` (grey images are made BGR).

    Parameters
    ----------
    path : str or os.PathLike
        A PNG or JPEG file.

    Returns
    -------
    numpy.ndarray, shape (H, W, 3), uint8
        The image.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        A folder, or a file OpenCV cannot decode as an image.

    Examples
    --------
    >>> read_image("/nonexistent/left.png")
    Traceback (most recent call last):
    ...
    FileNotFoundError: [Errno 2] no such image file: '/nonexistent/left.png'
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(2, "no such image file", str(path))
    if not path.is_file():
        raise ValueError(f"{path} is not an image file (a folder?)")
    data = np.fromfile(path, dtype=np.uint8)
    image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if image is None:
        raise ValueError(f"{path} is not a readable image (PNG or JPEG expected)")
    return image


def image_files(folder) -> list[Path]:
    """The image files of a folder (``IMAGE_SUFFIXES``), sorted by name.

    Parameters
    ----------
    folder : str or os.PathLike
        The folder.

    Returns
    -------
    list of pathlib.Path
        Sorted by file name; at least one.

    Raises
    ------
    FileNotFoundError
        No such folder.
    ValueError
        Not a folder, or no image in it.

    Examples
    --------
    >>> image_files("/nonexistent")
    Traceback (most recent call last):
    ...
    FileNotFoundError: [Errno 2] no such image folder: '/nonexistent'
    """
    folder = Path(folder)
    if not folder.exists():
        raise FileNotFoundError(2, "no such image folder", str(folder))
    if not folder.is_dir():
        raise ValueError(f"{folder} is not a folder")
    files = sorted((p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES),
                   key=lambda p: p.name)
    if not files:
        raise ValueError(f"{folder} holds no image ({', '.join(IMAGE_SUFFIXES)} files)")
    return files


@dataclass(frozen=True)
class StereoFiles:
    """The image files of a stereo set, pair by pair; reading them checks their sizes.

    Parameters
    ----------
    left, right : tuple of pathlib.Path
        One left and one right image per frame, of equal length (at least one).

    Raises
    ------
    ValueError
        Lengths that differ, or no frame.

    Examples
    --------
    >>> files = StereoFiles(("a/0.png", "a/1.png"), ("b/0.png", "b/1.png"))
    >>> len(files), files.left[1].name
    (2, '1.png')
    """

    left: tuple
    right: tuple

    def __post_init__(self):
        left = tuple(Path(p) for p in self.left)
        right = tuple(Path(p) for p in self.right)
        if len(left) != len(right):
            raise ValueError(f"the left and right images must be as many, got {len(left)} left and "
                             f"{len(right)} right")
        if not left:
            raise ValueError("a stereo set needs at least one pair of images")
        object.__setattr__(self, "left", left)
        object.__setattr__(self, "right", right)

    def __len__(self) -> int:
        return len(self.left)

    def pair(self, i: int, size=None) -> tuple[np.ndarray, np.ndarray]:
        """Frame ``i``'s images, both of one size.

        Parameters
        ----------
        i : int
            Frame index.
        size : tuple of int or None
            ``(width, height)`` both images must have (None: the left image's).

        Returns
        -------
        tuple of numpy.ndarray
            ``(left, right)``, BGR uint8.

        Raises
        ------
        FileNotFoundError, ValueError
            As ``read_image``; an image of another size.
        """
        images = (read_image(self.left[i]), read_image(self.right[i]))
        want = (images[0].shape[1], images[0].shape[0]) if size is None else tuple(size)
        for image, path in zip(images, (self.left[i], self.right[i]), strict=True):
            got = (image.shape[1], image.shape[0])
            if got != want:
                raise ValueError(f"{path} is {got[0]} x {got[1]} px, the other images are {want[0]} x "
                                 f"{want[1]} px: every image of a set must have one size")
        return images

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` of the first left image (tuple of int)."""
        image = read_image(self.left[0])
        return image.shape[1], image.shape[0]

    def chunks(self, size: int = 64, image_size=None) -> Iterator[tuple[list, list]]:
        """The pairs in order, ``size`` frames at a time (bounded memory).

        Parameters
        ----------
        size : int
            Frames per chunk, in ``[1, 100000]``.
        image_size : tuple of int or None
            ``(width, height)`` every image must have (None: the first image's).

        Yields
        ------
        tuple of list
            ``(lefts, rights)`` of up to ``size`` frames.
        """
        size = check_int_range(size, "size", 1, 100_000)
        want = self.image_size if image_size is None else tuple(image_size)
        for start in range(0, len(self), size):
            pairs = [self.pair(i, want) for i in range(start, min(start + size, len(self)))]
            yield [p[0] for p in pairs], [p[1] for p in pairs]

    def read_all(self, image_size=None) -> tuple[list, list]:
        """Every pair, read into memory (about 1 MB per 640 x 480 image).

        Parameters
        ----------
        image_size : tuple of int or None
            ``(width, height)`` every image must have (None: the first image's).

        Returns
        -------
        tuple of list
            ``(lefts, rights)``.
        """
        lefts, rights = [], []
        for a, b in self.chunks(len(self), image_size):
            lefts += a
            rights += b
        return lefts, rights


def frame_keys(files) -> list:
    """The frame key of each image of one camera: what its name has that the others' do not.

    The stem without the prefix and suffix that every file of the folder shares (cut back
    so that no digits of a frame number are cut off): ``frame_000012.png`` -> ``12``,
    ``cam1_0007.png`` -> ``7``, ``7_right.png`` -> ``7``, ``f40.png`` -> ``40``. Keys that
    are all digits are frame numbers (ints, so ``f7`` and ``f007`` are one frame); any
    other key is kept as text.

    Parameters
    ----------
    files : sequence of pathlib.Path
        The images of one camera.

    Returns
    -------
    list of int or list of str
        One key per file, in the order of ``files``.

    Examples
    --------
    >>> frame_keys([Path("f0.png"), Path("f10.png"), Path("f9.png")])
    [0, 10, 9]
    >>> frame_keys([Path("L_apple.png"), Path("L_pear.png")])
    ['apple', 'pear']
    """
    stems = [Path(f).stem for f in files]
    if len(stems) == 1:
        return [int(m.group(0)) if (m := re.search(r"\d+$", stems[0])) else ""]
    prefix = os.path.commonprefix(stems).rstrip("0123456789")
    rests = [s[len(prefix):] for s in stems]
    suffix = os.path.commonprefix([r[::-1] for r in rests])[::-1].lstrip("0123456789")
    keys = [r[:len(r) - len(suffix)] for r in rests]
    return [int(k) for k in keys] if all(k.isdigit() for k in keys) else keys


def pairs_from_folders(left_folder, right_folder) -> StereoFiles:
    """A stereo set of two folders, each left image paired with the right image of its frame.

    Parameters
    ----------
    left_folder, right_folder : str or os.PathLike
        Folders of PNG/JPEG images. An image's frame is its ``frame_keys`` key, the part
        of its name that differs between the files of its folder (``frame_000012.png``,
        ``f12.png`` and ``cam2_12.png`` are all frame 12); the pairs come in frame order.

    Returns
    -------
    StereoFiles
        The pairs.

    Raises
    ------
    FileNotFoundError
        A folder that does not exist.
    ValueError
        Not a folder, no image, left and right counts that differ, two images of one
        frame in a folder, or a frame that has an image in one folder only.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for side, name in (("L", "f0"), ("R", "f000")):
    ...     (d / side).mkdir()
    ...     _ = cv2.imwrite(str(d / side / f"{name}.png"), np.zeros((2, 2, 3), np.uint8))
    >>> files = pairs_from_folders(d / "L", d / "R")
    >>> files.left[0].name, files.right[0].name
    ('f0.png', 'f000.png')
    """
    left, right = image_files(left_folder), image_files(right_folder)
    if len(left) != len(right):
        raise ValueError(f"{left_folder} holds {len(left)} images but {right_folder} holds {len(right)}: "
                         "each left image needs its right image")
    if len(left) == 1:
        return StereoFiles(tuple(left), tuple(right))
    keyed = []
    for folder, files in ((left_folder, left), (right_folder, right)):
        keys = frame_keys(files)
        if len(set(keys)) < len(keys):
            twice = next(k for k in keys if keys.count(k) > 1)
            raise ValueError(f"cannot pair the images by frame: {folder} holds several images of frame "
                             f"{twice!r} (" + ", ".join(f.name for f, k in zip(files, keys, strict=True)
                                                         if k == twice) + ")")
        keyed.append(dict(zip(keys, files, strict=True)))
    (by_left, by_right), numeric = keyed, all(isinstance(k, int) for k in keyed[0])
    for (mine, other, folder) in ((by_left, by_right, right_folder), (by_right, by_left, left_folder)):
        lonely = [k for k in mine if k not in other]
        if lonely:
            k = min(lonely, key=str)
            frame = f"frame {k}" if numeric else f"frame {k!r}"
            raise ValueError(f"cannot pair the images by frame: {mine[k].name} ({frame}) has no image of "
                             f"{frame} in {folder}; a left and a right image pair when their names share "
                             "a frame key, the part that differs between the files of a folder (the number "
                             "in frame_000012.png, f12.png or cam2_12.png)")
    order = sorted(by_left, key=lambda k: (isinstance(k, str), k))
    return StereoFiles(tuple(by_left[k] for k in order), tuple(by_right[k] for k in order))


def _read_rows(csv_path) -> tuple[Path, list[str], list[list[str]]]:
    csv_path = Path(csv_path)
    if not csv_path.exists():
        raise FileNotFoundError(2, "no such CSV file", str(csv_path))
    try:
        text = csv_path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise ValueError(f"{csv_path} is not a UTF-8 text (CSV) file") from None
    rows = [r for r in csv.reader(_io.StringIO(text)) if any(c.strip() for c in r)]
    if not rows:
        raise ValueError(f"{csv_path} is empty: a header line 'left,right,...' is expected")
    header = [c.strip() for c in rows[0]]
    for name in ("left", "right"):
        if name not in header:
            raise ValueError(f"{csv_path} has no '{name}' column (its header is {','.join(header)!r})")
    if len(set(header)) != len(header):
        raise ValueError(f"{csv_path} repeats a column name in its header")
    for n, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ValueError(f"{csv_path}, line {n}: {len(row)} cells, the header has {len(header)}")
    return csv_path, header, [[c.strip() for c in r] for r in rows[1:]]


def _files_of(csv_path: Path, header, rows) -> StereoFiles:
    if not rows:
        raise ValueError(f"{csv_path} has a header but no frame")
    cols = {name: header.index(name) for name in ("left", "right")}
    paths = {name: [] for name in cols}
    for n, row in enumerate(rows, start=2):
        for name, j in cols.items():
            if not row[j]:
                raise ValueError(f"{csv_path}, line {n}: the '{name}' cell is empty")
            p = Path(row[j])
            paths[name].append(p if p.is_absolute() else csv_path.parent / p)
    return StereoFiles(tuple(paths["left"]), tuple(paths["right"]))


def pairs_from_csv(csv_path) -> StereoFiles:
    """A stereo set listed in a CSV with columns ``left,right`` (paths relative to the CSV).

    Parameters
    ----------
    csv_path : str or os.PathLike
        The CSV; other columns (e.g. labels) are ignored.

    Returns
    -------
    StereoFiles
        The pairs (not read yet: ``pair``/``read_all`` report missing or bad images).

    Raises
    ------
    FileNotFoundError
        No such CSV.
    ValueError
        No ``left``/``right`` column, an empty cell, rows of another length, no frame.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "set.csv"
    >>> _ = p.write_text("left,right\\nL/0.png,R/0.png\\n")
    >>> pairs_from_csv(p).right[0].name
    '0.png'
    """
    return _files_of(*_read_rows(csv_path))


def label_columns(n_segments: int, kind: str = "euler") -> list[str]:
    """The angle columns of a labels CSV: ``seg1_alpha, ..., segN_gamma`` (or theta, delta).

    Parameters
    ----------
    n_segments : int
        Segments, in ``[1, 64]``.
    kind : {"euler", "configuration"}
        ZYX Euler angles or ``(theta_L, delta)`` configurations.

    Returns
    -------
    list of str
        The column names, segment by segment.

    Raises
    ------
    ValueError
        An unknown kind or a bad count.

    Examples
    --------
    >>> label_columns(2)
    ['seg1_alpha', 'seg1_beta', 'seg1_gamma', 'seg2_alpha', 'seg2_beta', 'seg2_gamma']
    """
    n = check_int_range(n_segments, "n_segments", 1, 64)
    if kind not in ("euler", "configuration"):
        raise ValueError(f"kind must be 'euler' or 'configuration', got {kind!r}")
    axes = EULER_AXES if kind == "euler" else CONFIG_AXES
    return [f"seg{k}_{a}" for k in range(1, n + 1) for a in axes]


@dataclass(frozen=True, eq=False)
class Labels:
    """A labels CSV as read: the stereo pairs and the angles of each frame.

    Parameters
    ----------
    files : StereoFiles
        The image pairs, one per row.
    euler : numpy.ndarray, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad] of each segment's end disk (NaN: an empty cell).
    configs : numpy.ndarray or None
        ``(n_frames, n_seg, 2)`` ``[theta_L, delta]`` [rad] when the CSV gave
        configurations, else None.
    path : pathlib.Path
        The CSV.

    Examples
    --------
    >>> lab = Labels(StereoFiles(("l.png",), ("r.png",)), np.zeros((1, 1, 3)), None, Path("x.csv"))
    >>> lab.n_segments, len(lab)
    (1, 1)
    """

    files: StereoFiles
    euler: np.ndarray
    configs: np.ndarray | None
    path: Path

    @property
    def n_segments(self) -> int:
        """Segments per frame (int)."""
        return self.euler.shape[1]

    def __len__(self) -> int:
        return len(self.files)


RADIANS_SIGNATURE_DEG = 3.2
"""A labels set whose every angle lies within +-this many "degrees" (and which bends beyond
``0.5``) is read as radians written where degrees belong: pi rad = 180 deg is the largest
wrapped angle, while a robot's training poses bend far beyond 3 deg."""

MIN_UNIT_CHECK_FRAMES = 5
"""Fewest frames for which ``read_labels`` judges the unit of the whole set."""


def _check_degrees(values: np.ndarray, csv_path: Path, small_angles: bool) -> None:
    """Refuse a labels set that looks like radians (module constants above) unless ``small_angles``."""
    finite = np.abs(values[np.isfinite(values)])
    if (small_angles or len(values) < MIN_UNIT_CHECK_FRAMES or not finite.size
            or not 0.5 < finite.max() <= RADIANS_SIGNATURE_DEG):
        return
    raise ValueError(
        f"{csv_path}: the angles look like radians, not degrees: all {len(values)} frames lie within "
        f"+-{finite.max():.3g} (a robot's poses bend far beyond 3 deg). Write the CSV in degrees "
        "(numpy.degrees of the radians); if they really are degrees of nearly straight poses, "
        "read them with read_labels(..., small_angles=True)")


def read_labels(csv_path, allow_missing: bool = False, small_angles: bool = False) -> Labels:
    """Read a labels CSV: stereo pairs and per-segment angles in degrees.

    Parameters
    ----------
    csv_path : str or os.PathLike
        Columns ``left,right`` then either ``segK_alpha, segK_beta, segK_gamma`` or
        ``segK_theta, segK_delta`` for ``K = 1..n`` (degrees; other columns are ignored).
    allow_missing : bool
        Accept empty angle cells (a segment without an estimate, as ``write_labels``
        writes them) as NaN; otherwise they are an error.
    small_angles : bool
        Accept a set of at least ``MIN_UNIT_CHECK_FRAMES`` frames whose every angle lies
        within +-``RADIANS_SIGNATURE_DEG`` degrees; otherwise such a set is refused as
        radians written where degrees belong.

    Returns
    -------
    Labels
        Pairs and angles [rad]; configurations are converted to the Euler angles of each
        end disk (``kinematics.chain``, ``kinematics.euler_zyx``).

    Raises
    ------
    FileNotFoundError
        No such CSV.
    ValueError
        No angle columns, both kinds or an incomplete set of them, a cell that is not a
        number (or empty, unless ``allow_missing``) or beyond +-360 degrees, angles that
        look like radians (unless ``small_angles``), a configuration out of range.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "labels.csv"
    >>> _ = p.write_text("left,right,seg1_theta,seg1_delta\\nl.png,r.png,90,0\\n")
    >>> np.degrees(read_labels(p).euler).round(9).tolist()   # a straight segment
    [[[0.0, 0.0, 0.0]]]
    """
    csv_path, header, rows = _read_rows(csv_path)
    files = _files_of(csv_path, header, rows)
    found = {}
    for j, name in enumerate(header):
        m = _COLUMN.match(name)
        if m:
            found[(int(m.group(1)), m.group(2))] = j
    kinds = {"euler" if a in EULER_AXES else "configuration" for _, a in found}
    if not kinds:
        raise ValueError(f"{csv_path} has no angle columns: seg1_alpha,seg1_beta,seg1_gamma,... (ZYX "
                         "Euler angles, degrees) or seg1_theta,seg1_delta,... (configurations) expected")
    if len(kinds) > 1:
        raise ValueError(f"{csv_path} mixes Euler-angle and configuration columns; give one kind")
    kind = kinds.pop()
    n_seg = max(k for k, _ in found)
    axes = EULER_AXES if kind == "euler" else CONFIG_AXES
    missing = [f"seg{k}_{a}" for k in range(1, n_seg + 1) for a in axes if (k, a) not in found]
    if missing:
        raise ValueError(f"{csv_path} lacks the columns {missing} (segments are numbered 1..{n_seg})")
    values = np.empty((len(rows), n_seg, len(axes)))
    for n, row in enumerate(rows):
        for k in range(n_seg):
            for a, axis in enumerate(axes):
                cell = row[found[(k + 1, axis)]]
                column = f"seg{k + 1}_{axis}"
                if not cell:
                    if not allow_missing:
                        raise ValueError(f"{csv_path}, line {n + 2}: column {column} is empty")
                    values[n, k, a] = np.nan
                    continue
                try:
                    values[n, k, a] = float(cell)
                except ValueError:
                    raise ValueError(f"{csv_path}, line {n + 2}: column {column} must be a number of "
                                     f"degrees, got {cell!r}") from None
                if not np.isfinite(values[n, k, a]):
                    raise ValueError(f"{csv_path}, line {n + 2}: column {column} must be finite, got {cell!r}")
                if abs(values[n, k, a]) > 360.0:
                    raise ValueError(f"{csv_path}, line {n + 2}: column {column} is {cell!r}, not an angle "
                                     "in degrees (expected within [-360, 360])")
    _check_degrees(values, csv_path, small_angles)
    rad = np.radians(values)
    if kind == "euler":
        return Labels(files, rad, None, csv_path)
    complete = np.all(np.isfinite(rad), axis=(1, 2))
    euler = np.full(rad.shape[:2] + (3,), np.nan)
    try:
        configs = kinematics.check_configs(rad[complete], "configs") if complete.any() else rad[complete]
    except ValueError as exc:
        raise ValueError(f"{csv_path}: the configurations are out of range: {exc} (theta in degrees, "
                         "90 = straight, bending 90 - theta in [0, 180])") from None
    if complete.any():
        euler[complete] = kinematics.euler_zyx(kinematics.chain(configs))
    return Labels(files, euler, rad, csv_path)


def _cell(x: float) -> str:
    return "" if not np.isfinite(x) else repr(float(x))


def write_labels(csv_path, left, right, euler) -> Path:
    """Write a labels CSV (atomically): ``left,right,seg1_alpha,...`` in degrees.

    Parameters
    ----------
    csv_path : str or os.PathLike
        The CSV to write; its folder is created.
    left, right : sequence of str or os.PathLike
        The image paths (relative ones to the working directory), written relative to
        the CSV's folder (``../`` where they lie outside it), so that ``pairs_from_csv``
        finds them from any working directory.
    euler : array_like, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad]; a NaN row is written as empty cells.

    Returns
    -------
    pathlib.Path
        ``csv_path``.

    Raises
    ------
    ValueError
        Lengths or shapes that do not match.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "pred.csv"
    >>> _ = write_labels(p, [p.parent / "l.png"], [p.parent / "r.png"], np.full((1, 1, 3), np.nan))
    >>> p.read_text().splitlines()
    ['left,right,seg1_alpha,seg1_beta,seg1_gamma', 'l.png,r.png,,,']
    """
    csv_path = Path(csv_path)
    E = np.asarray(euler, dtype=float)
    if E.ndim != 3 or E.shape[2] != 3:
        raise ValueError(f"euler must have shape (n_frames, n_seg, 3), got {E.shape}")
    if not (len(left) == len(right) == len(E)):
        raise ValueError(f"left ({len(left)}), right ({len(right)}) and euler ({len(E)}) must be as long")
    base = csv_path.parent.resolve()

    def rel(p) -> str:  # relative to the CSV, wherever it is; absolute only across drives
        p = Path(p).resolve()
        try:
            return Path(os.path.relpath(p, base)).as_posix()
        except ValueError:
            return str(p)

    buffer = _io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["left", "right", *label_columns(E.shape[1])])
    deg = np.degrees(E)
    for a, b, e in zip(left, right, deg, strict=True):
        writer.writerow([rel(a), rel(b), *(_cell(x) for x in e.ravel())])
    return atomic_write_text(csv_path, buffer.getvalue())


def write_stereo_set(folder, lefts, rights, euler, *, suffix: str = ".png", names=None,
                     labels_name: str = "labels.csv") -> Path:
    """Write images and labels in the layout ``read_labels`` reads.

    ``folder/left/<name><suffix>``, ``folder/right/<name><suffix>`` and
    ``folder/<labels_name>`` (paths relative to it).

    Parameters
    ----------
    folder : str or os.PathLike
        Created if missing.
    lefts, rights : sequence of numpy.ndarray
        BGR uint8 images, one pair per frame.
    euler : array_like, shape (n_frames, n_seg, 3)
        ZYX Euler angles [rad].
    suffix : {".png", ".jpg"}
        Image format (JPEG at OpenCV's quality 95).
    names : sequence of str or None
        File names without suffix (default ``frame_000000``, ...).
    labels_name : str
        File name of the labels CSV.

    Returns
    -------
    pathlib.Path
        The labels CSV.

    Raises
    ------
    ValueError
        An unknown suffix, lengths that differ, a bad image.
    """
    if suffix not in (".png", ".jpg"):
        raise ValueError(f"suffix must be '.png' or '.jpg', got {suffix!r}")
    folder = Path(folder)
    n = len(lefts)
    if len(rights) != n:
        raise ValueError(f"lefts ({n}) and rights ({len(rights)}) must be as long")
    names = [f"frame_{i:06d}" for i in range(n)] if names is None else list(names)
    paths = {"left": [], "right": []}
    for side, images in (("left", lefts), ("right", rights)):
        for name, image in zip(names, images, strict=True):
            paths[side].append(write_image(folder / side / f"{name}{suffix}", image))
    return write_labels(folder / labels_name, paths["left"], paths["right"], euler)


def write_image(path, image) -> Path:
    """Write one BGR uint8 image atomically (PNG or JPEG by the suffix).

    Parameters
    ----------
    path : str or os.PathLike
        ``.png``, ``.jpg`` or ``.jpeg``; the folder is created.
    image : numpy.ndarray, shape (H, W, 3), uint8
        The image.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ValueError
        Another suffix, or an image OpenCV cannot encode.
    """
    path = Path(path)
    image = check_image(image)
    if path.suffix.lower() not in IMAGE_SUFFIXES:
        raise ValueError(f"{path}: the suffix must be one of {IMAGE_SUFFIXES}")
    ok, data = cv2.imencode(path.suffix.lower(), image)
    if not ok:  # pragma: no cover - OpenCV encodes any 3-channel uint8 image
        raise ValueError(f"OpenCV could not encode an image as {path.suffix}")
    return atomic_write(path, lambda fh: fh.write(data.tobytes()))
