"""Synthetic data sets: workspace sampling, cached ground truth and frames rendered on demand.

``sample_workspace`` draws configurations: every segment bent by ``theta0 - theta_L``
uniform in ``[0, 45]`` deg (``"standard"``) or ``[0, 70]`` deg (``"wide"``), its
bending plane ``delta`` uniform in ``[-180, 180)`` deg.

``make_dataset(n_frames, seed, ...)`` is the paper's data collection (Sec. V): random
configurations with, as targets, the ZYX Euler angles of every end disk in the base
frame (the magnetic trackers' ground truth, eqs. 16-17 and 6-8). Images are NOT
stored: ``Dataset.frame(i)`` re-renders frame ``i`` deterministically from
``(seed, i)`` (``frame_rng``). What is cached (``snakelab.cache``; ``data/cache`` by
default) is the configurations, the targets and, from rendering every frame's masks
once, the visible pixel count of each segment in each camera; for
``shapes="physics"`` also the settled shapes (``snakelab.physics.settle``), which the
frames then render. The manifest holds every parameter and the code fingerprint
(``engine.code_fingerprint``) of ``make_dataset``, so a changed parameter or a change
in the code that produces the data makes a different cache.

Worker processes never receive a data set's arrays: the chunks of a build get the
few parameters that make the configurations (and sample them again), and work on a
built data set names it by a ``DatasetRef`` (its cache file and key), which
``load_dataset`` opens where the work runs (a local worker or a cluster's, with the
cache on a shared path).
"""

from __future__ import annotations

import dataclasses
import functools
import os
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from types import MappingProxyType

import numpy as np

from . import cache, engine, kinematics
from ._checks import as_generator, check_int_range, check_positive_int
from .camera import StereoRig
from .render import StereoFrame, check_render_options, render_masks, render_shape
from .robot import Robot, RobotShape

__all__ = [
    "LIMITS",
    "SHAPES",
    "WORKSPACES",
    "Dataset",
    "DatasetRef",
    "config_rng",
    "frame_rng",
    "load_dataset",
    "make_dataset",
    "max_bend",
    "sample_workspace",
]

WORKSPACES = MappingProxyType({"standard": float(np.deg2rad(45.0)), "wide": float(np.deg2rad(70.0))})
"""Maximum bending angle ``theta0 - theta_L`` of every segment [rad], per workspace (read-only)."""

SHAPES = ("model", "physics")
"""What the frames show: the constant-curvature ``"model"`` or ``"physics"``-settled shapes."""

LIMITS = MappingProxyType({"n_frames": (1, 1_000_000), "n_samples": (1, 10_000_000),
                           "n_segments": (1, 20), "chunk_size": (1, 10_000)})
"""Accepted ranges of the data set's sizes (outside them: ``ValueError``).

``n_frames`` of ``make_dataset`` (the paper has 3483; a million frames take days to
render), ``n_samples`` and ``n_segments`` of ``sample_workspace``, ``chunk_size`` (frames
per resumable chunk); worker counts follow ``cache.LIMITS["n_jobs"]``.
"""


# ---------------------------------------------------------------- seeds and sampling

def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def config_rng(seed: int) -> np.random.Generator:
    """The generator of a data set's configurations (independent of every frame's).

    Parameters
    ----------
    seed : int
        The data set's seed (>= 0).

    Returns
    -------
    numpy.random.Generator
        A fresh generator, the same for the same seed.

    Examples
    --------
    >>> config_rng(0).random() == config_rng(0).random()
    True
    """
    return np.random.default_rng(np.random.SeedSequence(_check_seed(seed), spawn_key=(0,)))


def frame_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of one frame of a data set (noise, occluder, ...).

    Parameters
    ----------
    seed : int
        The data set's seed (>= 0).
    index : int
        The frame's index (>= 0).

    Returns
    -------
    numpy.random.Generator
        A fresh generator that depends only on ``(seed, index)``.

    Examples
    --------
    >>> frame_rng(0, 5).random() == frame_rng(0, 5).random() != frame_rng(0, 6).random()
    True
    """
    index = check_positive_int(index, "index", minimum=0)
    return np.random.default_rng(np.random.SeedSequence(_check_seed(seed), spawn_key=(1, index)))


def max_bend(workspace) -> float:
    """Maximum bending angle of a workspace.

    Parameters
    ----------
    workspace : {'standard', 'wide'}
        A name in ``WORKSPACES``.

    Returns
    -------
    float
        The largest ``theta0 - theta_L`` of every segment [rad].

    Raises
    ------
    ValueError
        An unknown workspace.

    Examples
    --------
    >>> round(float(np.degrees(max_bend("wide"))), 6)
    70.0
    """
    if workspace not in WORKSPACES:
        raise ValueError(f"workspace must be one of {sorted(WORKSPACES)}, got {workspace!r}")
    return float(WORKSPACES[workspace])


def sample_workspace(n, rng, n_segments: int = 3, workspace: str = "standard") -> np.ndarray:
    """Random configurations of the workspace, uniform in bend and bending plane.

    Bending ``theta0 - theta_L`` uniform in ``[0, max_bend(workspace)]``, ``delta``
    uniform in ``[-pi, pi)``, independently per segment. One ``rng.random`` call of
    shape ``(n, n_segments, 2)``, so the first ``m`` of ``n`` samples equal a sample of
    ``m`` from the same generator state.

    Parameters
    ----------
    n : int
        Number of configurations, in ``LIMITS["n_samples"]``.
    rng : numpy.random.Generator or int
        Generator or seed.
    n_segments : int
        Segments per configuration, in ``LIMITS["n_segments"]``.
    workspace : {'standard', 'wide'}
        Bending up to 45 or 70 deg.

    Returns
    -------
    numpy.ndarray of float, shape (n, n_segments, 2)
        Rows ``[theta_L, delta]`` [rad].

    Raises
    ------
    TypeError, ValueError
        Bad sizes, generator or workspace.

    Examples
    --------
    >>> configs = sample_workspace(4, 0)
    >>> configs.shape
    (4, 3, 2)
    >>> bool(np.array_equal(sample_workspace(2, 0), configs[:2]))  # a prefix
    True
    """
    n = check_int_range(n, "n", *LIMITS["n_samples"])
    n_segments = check_int_range(n_segments, "n_segments", *LIMITS["n_segments"])
    top = max_bend(workspace)
    rng = as_generator(rng)
    u = rng.random((n, n_segments, 2))
    theta_L = kinematics.THETA0 - top * u[..., 0]
    delta = -np.pi + 2 * np.pi * u[..., 1]
    return np.stack([theta_L, delta], axis=-1)


# ---------------------------------------------------------------- the data set

@dataclass(frozen=True, eq=False)
class Dataset:
    """A cached synthetic data set; frames are rendered on demand.

    Made by ``make_dataset``; the arrays come from the cache file ``path``.

    Parameters
    ----------
    configs : numpy.ndarray of float, shape (n, n_seg, 2)
        Commanded configurations [rad].
    targets : numpy.ndarray of float, shape (n, n_seg, 3)
        ZYX Euler angles [rad] of the end disks of the shapes that are rendered (the
        settled ones for physics shapes).
    commanded_targets : numpy.ndarray of float, shape (n, n_seg, 3)
        Those of the commanded configurations (equal to ``targets`` for model shapes).
    end_rotations : numpy.ndarray of float, shape (n, n_seg, 3, 3)
        End-disk rotations ``R^0_k`` of the rendered shapes.
    visibility : numpy.ndarray of int, shape (n, 2, n_seg)
        Visible pixel count of each segment in the left and the right image.
    seed : int
        The seed; frame ``i`` depends only on ``(seed, i)``.
    robot : snakelab.robot.Robot
        The robot.
    rig : snakelab.camera.StereoRig
        The cameras.
    render_options : dict
        Options of every frame (``render.check_render_options`` form).
    shapes : {'model', 'physics'}
        What the frames show.
    workspace : {'standard', 'wide'}
        The sampled workspace.
    manifest : dict
        Every parameter, and the code fingerprint under ``"code"``.
    key : str
        The manifest's hash (later caches use it).
    path : pathlib.Path
        The cache file.
    from_cache : bool
        Whether the arrays were loaded rather than generated.
    shape_arrays : dict or None
        The settled shapes' arrays (physics shapes only).

    Examples
    --------
    >>> import tempfile
    >>> ds = make_dataset(3, seed=0, cache_dir=tempfile.mkdtemp(), n_jobs=1, progress=False)
    >>> len(ds), ds.targets.shape, ds.from_cache
    (3, (3, 3, 3), False)
    >>> ds.frame(1).left.tobytes() == ds.frame(1).left.tobytes()  # rendered from (seed, 1)
    True
    """

    configs: np.ndarray
    targets: np.ndarray
    commanded_targets: np.ndarray
    end_rotations: np.ndarray
    visibility: np.ndarray
    seed: int
    robot: Robot
    rig: StereoRig
    render_options: dict
    shapes: str
    workspace: str
    manifest: dict
    key: str
    path: Path
    from_cache: bool = False
    shape_arrays: dict | None = None

    def __len__(self) -> int:
        return int(self.configs.shape[0])

    def __repr__(self) -> str:
        return (f"Dataset(n_frames={len(self)}, seed={self.seed}, workspace={self.workspace!r}, "
                f"shapes={self.shapes!r}, key={self.key!r})")

    def _index(self, i) -> int:
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
            raise TypeError(f"frame index must be an integer, got {type(i).__name__}")
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"frame index must lie in [-{n}, {n}), got {i}")
        return int(i) % n

    def shape(self, i) -> RobotShape:
        """The 3D shape rendered in one frame (model or settled).

        Parameters
        ----------
        i : int
            Frame index (negative counts from the end).

        Returns
        -------
        snakelab.robot.RobotShape
            The shape of frame ``i``.

        Raises
        ------
        TypeError, IndexError
            Not an integer, or out of range.
        """
        i = self._index(i)
        if self.shape_arrays is None:
            return self.robot.shape(self.configs[i])
        a = self.shape_arrays
        return RobotShape(a["disk_centers"][i], a["disk_frames"][i], a["end_rotations"][i],
                          a["end_positions"][i], a["base_positions"][i])

    def frame(self, i) -> StereoFrame:
        """One frame, rendered from ``(seed, i)``: the same bytes on every call.

        Parameters
        ----------
        i : int
            Frame index (negative counts from the end).

        Returns
        -------
        snakelab.render.StereoFrame
            Images and masks of frame ``i``.
        """
        i = self._index(i)
        return render_shape(self.robot, self.rig, self.shape(i), frame_rng(self.seed, i),
                            **self.render_options)

    def frames(self, indices: Iterable[int] | None = None) -> Iterator[StereoFrame]:
        """Several frames, rendered one at a time.

        Parameters
        ----------
        indices : iterable of int, optional
            Frame indices; default all frames in order.

        Yields
        ------
        snakelab.render.StereoFrame
            One frame per index.
        """
        for i in range(len(self)) if indices is None else indices:
            yield self.frame(i)

    def ref(self) -> DatasetRef:
        """The reference that names this data set by its cache file and key (for worker processes).

        Returns
        -------
        DatasetRef
            ``load_dataset(ref)`` (or ``ref.load()``) opens the same data set elsewhere.
        """
        return DatasetRef(os.fspath(Path(self.path).resolve()), self.key)

    def array_ref(self, name: str) -> cache.CacheRef:
        """The reference to one array of the data set's cache file (e.g. ``"targets"``).

        Parameters
        ----------
        name : str
            An array of the file: ``configs``, ``targets``, ``commanded_targets``,
            ``end_rotations``, ``visibility`` (and the settled shapes' arrays).

        Returns
        -------
        snakelab.cache.CacheRef
            Loaded with ``ref.load()`` where a unit runs.
        """
        return cache.CacheRef(os.fspath(Path(self.path).resolve()), self.key, str(name))

    def visible(self, min_pixels: int = 1) -> np.ndarray:
        """Which segments both cameras see by at least a number of pixels.

        Parameters
        ----------
        min_pixels : int
            Least visible pixels in EACH camera.

        Returns
        -------
        numpy.ndarray of bool, shape (n, n_seg)
            True where the segment is seen by both.
        """
        return self.visibility.min(axis=1) >= min_pixels


@dataclass(frozen=True)
class DatasetRef:
    """A data set named by its cache file and manifest key: what a worker gets instead of the arrays.

    Parameters
    ----------
    path : str
        The data set's ``.npz`` cache file (absolute: every worker must find it).
    key : str
        ``Dataset.key``; ``load`` refuses a file that now holds another data set.

    Examples
    --------
    >>> import tempfile
    >>> ds = make_dataset(2, seed=0, cache_dir=tempfile.mkdtemp(), n_jobs=1, progress=False)
    >>> again = ds.ref().load()
    >>> again.key == ds.key, bool(np.array_equal(again.targets, ds.targets))
    (True, True)
    """

    path: str
    key: str

    def load(self) -> Dataset:
        """The data set, opened from its cache file (memoised per process).

        Returns
        -------
        Dataset
            Frames rendered on demand, as from ``make_dataset``.

        Raises
        ------
        snakelab.cache.CacheCorruptError
            The file is unreadable, fails a check or holds another data set.
        """
        return load_dataset(self)

    def manifest(self) -> dict:
        """What names the data set in a unit's key: its key.

        Returns
        -------
        dict
            ``{"dataset": key}``.
        """
        return {"dataset": self.key}


def load_dataset(ref: DatasetRef) -> Dataset:
    """Open a built data set from its cache file, checked against the key of the reference.

    Parameters
    ----------
    ref : DatasetRef
        From ``Dataset.ref()``.

    Returns
    -------
    Dataset
        The data set (``from_cache`` True); the last few opened are kept per process.

    Raises
    ------
    TypeError
        Not a ``DatasetRef``.
    snakelab.cache.CacheCorruptError
        The file is unreadable, fails a check or holds another data set.

    Examples
    --------
    >>> import tempfile
    >>> ds = make_dataset(3, seed=2, cache_dir=tempfile.mkdtemp(), n_jobs=1, progress=False)
    >>> len(load_dataset(ds.ref()))
    3
    """
    if not isinstance(ref, DatasetRef):
        raise TypeError(f"ref must be a snakelab.dataset.DatasetRef, got {type(ref).__name__}")
    return _open_dataset(ref.path, ref.key)


@functools.lru_cache(maxsize=2)
def _open_dataset(path: str, key: str) -> Dataset:
    manifest = cache.CacheRef(path, key, "configs").file_manifest()  # the file checked against the key
    robot = Robot(**manifest["robot"])
    rig = StereoRig.from_dict(manifest["rig"])
    data = {name: cache.CacheRef(path, key, name).load() for name in
            ("configs", "targets", "commanded_targets", "end_rotations", "visibility")}
    shape_arrays = None
    if manifest["shapes"] == "physics":
        shape_arrays = {k: cache.CacheRef(path, key, k).load() for k in _SHAPE_KEYS}
        shape_arrays["end_rotations"] = data["end_rotations"]
    return Dataset(**data, seed=int(manifest["seed"]), robot=robot, rig=rig,
                   render_options=dict(manifest["render_options"]), shapes=manifest["shapes"],
                   workspace=manifest["workspace"], manifest=manifest, key=key, path=Path(path),
                   from_cache=True, shape_arrays=shape_arrays)


# ---------------------------------------------------------------- building



def _physics_module():
    from . import physics  # lazily: only the physics shapes need it (and pymunk)
    return physics


def _manifest(n_frames, seed, workspace, robot, rig, render_options, shapes, physics_options):
    # the code that computes the frames: make_dataset with what it calls (physics is imported lazily)
    code = engine.code_fingerprint(make_dataset, *(("physics",) if shapes == "physics" else ()))
    return {
        "kind": "snakelab.dataset", "code": code,
        "n_frames": n_frames, "seed": seed, "workspace": workspace,
        "max_bend": max_bend(workspace), "robot": dataclasses.asdict(robot), "rig": rig.to_dict(),
        "render_options": render_options, "shapes": shapes, "physics_options": physics_options,
    }


def _check_settled(shape, robot: Robot, i: int) -> RobotShape:
    if not isinstance(shape, RobotShape):
        raise TypeError(f"physics.settle must return a RobotShape, got {type(shape).__name__} "
                        f"for frame {i}")
    c = np.asarray(shape.disk_centers)
    if c.ndim != 3 or c.shape[0] != robot.n_segments:
        raise ValueError(f"physics.settle returned disk_centers of shape {c.shape} for frame {i}; "
                         f"expected ({robot.n_segments}, n_disks, 3)")
    return shape


@functools.lru_cache(maxsize=2)
def _configs(n_frames: int, seed: int, n_segments: int, workspace: str) -> np.ndarray:
    """The data set's configurations (sampled again where a chunk runs, never sent to it)."""
    configs = sample_workspace(n_frames, config_rng(seed), n_segments, workspace)
    configs.setflags(write=False)
    return configs


def _dataset_chunk(start: int, stop: int, *, n_frames, workspace, seed, robot, rig, render_options, shapes,
                   physics_options) -> dict:
    """Per-frame work of a chunk: (settle,) render the masks, count visible pixels."""
    configs = _configs(n_frames, seed, robot.n_segments, workspace)
    m = stop - start
    vis = np.empty((m, 2, robot.n_segments), np.int32)
    settled = []
    settle = _physics_module().settle if shapes == "physics" else None
    for j, i in enumerate(range(start, stop)):
        if settle is None:
            shape = robot.shape(configs[i])
        else:
            shape = _check_settled(settle(robot, configs[i], **physics_options), robot, i)
            settled.append(shape)
        ml, mr = render_masks(robot, rig, shape, frame_rng(seed, i), **render_options)
        vis[j, 0] = ml.sum(axis=(1, 2))
        vis[j, 1] = mr.sum(axis=(1, 2))
    out = {"visibility": vis}
    if settled:
        out["disk_centers"] = np.stack([np.asarray(s.disk_centers, float) for s in settled])
        out["disk_frames"] = np.stack([np.asarray(s.disk_frames, float) for s in settled])
        out["end_rotations"] = np.stack([np.asarray(s.end_rotations, float) for s in settled])
        out["end_positions"] = np.stack([np.asarray(s.end_positions, float) for s in settled])
        out["base_positions"] = np.stack([np.asarray(s.base_position, float).reshape(3)
                                          for s in settled])
    return out


_SHAPE_KEYS = ("disk_centers", "disk_frames", "end_positions", "base_positions")


def _check_make_arguments(robot, rig, render_options, shapes, physics_options):
    """``make_dataset``'s robot, rig, render and physics arguments, checked and defaulted.

    Returns ``(robot, rig, render_options, physics_options, physics_json)``: the
    ``Robot``/``StereoRig`` defaults filled in, the render options checked, the physics options
    as a dict (``{}`` for none) and their canonical JSON form (``None`` unless
    ``shapes="physics"``). Raises the ``TypeError``/``ValueError`` that ``make_dataset`` documents.
    """
    robot = Robot() if robot is None else robot
    rig = StereoRig.default() if rig is None else rig
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a snakelab.robot.Robot or None, got {type(robot).__name__}")
    if not isinstance(rig, StereoRig):
        raise TypeError(f"rig must be a snakelab.camera.StereoRig or None, got {type(rig).__name__}")
    if shapes not in SHAPES:
        raise ValueError(f"shapes must be one of {SHAPES}, got {shapes!r}")
    options = check_render_options(render_options)
    if physics_options is not None and shapes != "physics":
        raise ValueError("physics_options are only used with shapes='physics'")
    if physics_options is not None and not isinstance(physics_options, dict):
        raise TypeError(f"physics_options must be a dict or None, got {type(physics_options).__name__}")
    phys = {} if physics_options is None else physics_options
    try:
        phys_json = cache.canonical_manifest(phys) if shapes == "physics" else None
    except (TypeError, ValueError) as exc:
        raise TypeError(f"physics_options must be JSON-serialisable (numbers, strings, lists, "
                        f"dicts): {exc}") from exc
    return robot, rig, options, phys, phys_json


def make_dataset(n_frames: int, seed: int, workspace: str = "standard", *, robot: Robot | None = None,
                 rig: StereoRig | None = None, render_options: dict | None = None,
                 shapes: str = "model", physics_options: dict | None = None, cache_dir=None,
                 n_jobs: int = 2, progress: bool = True, chunk_size: int = 64) -> Dataset:
    """Generate (or load from the cache) a synthetic data set of stereo frames.

    Configuration ``i`` and frame ``i`` depend only on ``(seed, i)``, so a smaller set is a
    prefix of a larger one with the same seed. A cache file that fails a check (an array
    edited behind its manifest, a damaged file) is reported and rebuilt.

    Parameters
    ----------
    n_frames : int
        Number of frames, in ``LIMITS["n_frames"]``.
    seed : int
        Seed (>= 0).
    workspace : {'standard', 'wide'}
        Bending up to 45 deg or 70 deg.
    robot : snakelab.robot.Robot or None
        Default ``Robot()``.
    rig : snakelab.camera.StereoRig or None
        Default ``StereoRig.default()``.
    render_options : dict or None
        Keyword arguments of ``render_stereo`` used for every frame (``background``,
        ``noise_sigma``, ``blur_sigma``, ``brightness``, ``occluder``).
    shapes : {'model', 'physics'}
        Constant-curvature kinematics, or ``snakelab.physics.settle(robot, configs[i],
        **physics_options)`` per frame.
    physics_options : dict or None
        Keywords of ``physics.settle`` (JSON values); only with ``shapes="physics"``.
    cache_dir : str, os.PathLike or None
        Folder of the cache (default ``cache.default_cache_dir()``); an empty string is
        refused.
    n_jobs : int
        Worker processes, in ``cache.LIMITS["n_jobs"]`` (or -1: every core).
    progress : bool
        Show a ``tqdm.auto`` bar while generating.
    chunk_size : int
        Frames per resumable chunk, in ``LIMITS["chunk_size"]``.

    Returns
    -------
    Dataset
        The data set (``from_cache`` says whether it was loaded).

    Raises
    ------
    TypeError, ValueError
        A bad argument (named in the message, with its accepted range).
    OSError
        The cache folder cannot be written.

    Warns
    -----
    snakelab.cache.CacheCorruptWarning
        The cache file failed a check; it is rebuilt.

    Examples
    --------
    >>> import tempfile
    >>> folder = tempfile.mkdtemp()
    >>> a = make_dataset(4, seed=1, cache_dir=folder, n_jobs=1, progress=False)
    >>> b = make_dataset(4, seed=1, cache_dir=folder, n_jobs=1, progress=False)
    >>> b.from_cache, a.key == b.key
    (True, True)
    """
    n_frames = check_int_range(n_frames, "n_frames", *LIMITS["n_frames"])
    chunk_size = check_int_range(chunk_size, "chunk_size", *LIMITS["chunk_size"])
    seed = _check_seed(seed)
    max_bend(workspace)
    robot, rig, options, phys, phys_json = _check_make_arguments(robot, rig, render_options, shapes,
                                                                 physics_options)

    manifest = cache.canonical_manifest(_manifest(n_frames, seed, workspace, robot, rig, options,
                                                  shapes, phys_json))
    key = cache.manifest_key(manifest)
    folder = cache.resolve_cache_dir(cache_dir)  # before any work: refuse "" or a file at once
    path = folder / f"dataset-{key}.npz"
    configs = _configs(n_frames, seed, robot.n_segments, workspace).copy()

    built = []

    def build() -> dict:
        built.append(time.perf_counter())
        chunk = partial(_dataset_chunk, n_frames=n_frames, workspace=workspace, seed=seed, robot=robot,
                        rig=rig, render_options=options, shapes=shapes, physics_options=phys)
        per_frame = cache.build_chunked(path, manifest, n_frames, chunk, chunk_size=chunk_size,
                                        n_jobs=n_jobs, progress=progress,
                                        desc=f"dataset {key[:8]} ({n_frames} frames)")
        commanded = robot.euler_targets(configs)
        if shapes == "physics":
            rotations = per_frame["end_rotations"]
            targets = kinematics.euler_zyx(rotations)
        else:
            rotations = robot.end_rotations(configs)
            targets = commanded
        return {"configs": configs, "targets": targets, "commanded_targets": commanded,
                "end_rotations": rotations, **per_frame}

    arrays = cache.load_or_build(path, manifest, build)
    if not np.array_equal(arrays["configs"], configs):  # a stale file under the same key
        raise RuntimeError(f"cache {path} holds other configurations than its manifest says; "
                           "delete it")
    shape_arrays = None
    if shapes == "physics":
        shape_arrays = {k: arrays[k] for k in _SHAPE_KEYS}
        shape_arrays["end_rotations"] = arrays["end_rotations"]
    return Dataset(configs=arrays["configs"], targets=arrays["targets"],
                   commanded_targets=arrays["commanded_targets"],
                   end_rotations=arrays["end_rotations"], visibility=arrays["visibility"],
                   seed=seed, robot=robot, rig=rig, render_options=options, shapes=shapes,
                   workspace=workspace, manifest=manifest, key=key, path=path,
                   from_cache=not built, shape_arrays=shape_arrays)
