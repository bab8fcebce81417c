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
frames then render. The manifest holds every parameter (and a digest of the code that
produced the data), so a changed parameter makes a different cache.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from . import cache, kinematics
from ._checks import as_generator, check_positive_int
from ._files import code_digest
from .camera import StereoRig
from .render import StereoFrame, check_render_options, render_masks, render_shape
from .robot import Robot, RobotShape

WORKSPACES = {"standard": np.deg2rad(45.0), "wide": np.deg2rad(70.0)}
"""Maximum bending angle ``theta0 - theta_L`` of every segment [rad], per workspace."""

SHAPES = ("model", "physics")

GENERATOR_VERSION = 1
"""Bumped by hand when the meaning of cached data changes beyond the code digest."""

_CODE_MODULES = ("kinematics", "robot", "camera", "render", "dataset")


# ---------------------------------------------------------------- seeds and sampling

def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def config_rng(seed: int) -> np.random.Generator:
    """The generator of a data set's configurations (independent of every frame's)."""
    return np.random.default_rng(np.random.SeedSequence(_check_seed(seed), spawn_key=(0,)))


def frame_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of frame ``index`` of the data set with ``seed`` (noise, occluder, ...)."""
    index = check_positive_int(index, "index", minimum=0)
    return np.random.default_rng(np.random.SeedSequence(_check_seed(seed), spawn_key=(1, index)))


def max_bend(workspace) -> float:
    """Maximum bending angle [rad] of ``workspace`` (a name in ``WORKSPACES``)."""
    if workspace not in WORKSPACES:
        raise ValueError(f"workspace must be one of {sorted(WORKSPACES)}, got {workspace!r}")
    return float(WORKSPACES[workspace])


def sample_workspace(n, rng, n_segments: int = 3, workspace: str = "standard") -> np.ndarray:
    """``n`` random configurations ``(n, n_segments, 2)`` of ``[theta_L, delta]`` [rad].

    Bending ``theta0 - theta_L`` uniform in ``[0, max_bend(workspace)]``, ``delta``
    uniform in ``[-pi, pi)``, independently per segment. One ``rng.random`` call of
    shape ``(n, n_segments, 2)``, so the first ``m`` of ``n`` samples equal a sample of
    ``m`` from the same generator state.
    """
    n = check_positive_int(n, "n")
    n_segments = check_positive_int(n_segments, "n_segments")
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

    ``configs`` ``(n, n_seg, 2)``; ``targets`` ``(n, n_seg, 3)`` ZYX Euler angles [rad]
    of the end disks of the shapes that are rendered (the settled ones for physics
    shapes); ``commanded_targets`` those of the commanded configurations (equal to
    ``targets`` for model shapes); ``end_rotations`` ``(n, n_seg, 3, 3)`` of the
    rendered shapes; ``visibility`` ``(n, 2, n_seg)`` visible pixel counts (left, right)
    of each segment. ``manifest`` holds every parameter, ``key`` its hash (later
    caches use it), ``path`` the cache file.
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
        """The 3D shape rendered in frame ``i`` (model or settled)."""
        i = self._index(i)
        if self.shape_arrays is None:
            return self.robot.shape(self.configs[i])
        a = self.shape_arrays
        return RobotShape(a["disk_centers"][i], a["disk_frames"][i], a["end_rotations"][i],
                          a["end_positions"][i], a["base_positions"][i])

    def frame(self, i) -> StereoFrame:
        """Frame ``i`` rendered from ``(seed, i)``: the same bytes on every call."""
        i = self._index(i)
        return render_shape(self.robot, self.rig, self.shape(i), frame_rng(self.seed, i),
                            **self.render_options)

    def frames(self, indices: Iterable[int] | None = None) -> Iterator[StereoFrame]:
        """Frames ``indices`` (default: all), rendered one at a time."""
        for i in range(len(self)) if indices is None else indices:
            yield self.frame(i)

    def visible(self, min_pixels: int = 1) -> np.ndarray:
        """``(n, n_seg)`` bool: segment seen by at least ``min_pixels`` px in BOTH cameras."""
        return self.visibility.min(axis=1) >= min_pixels


# ---------------------------------------------------------------- building



def _physics_module():
    from . import physics  # lazily: only the physics shapes need it (and pymunk)
    return physics


def _manifest(n_frames, seed, workspace, robot, rig, render_options, shapes, physics_options):
    code = code_digest(_CODE_MODULES + (("physics",) if shapes == "physics" else ()))
    return {
        "kind": "snakelab.dataset", "generator_version": GENERATOR_VERSION, "code": code,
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


def _dataset_chunk(start: int, stop: int, *, configs, seed, robot, rig, render_options, shapes,
                   physics_options) -> dict:
    """Per-frame work of a chunk: (settle,) render the masks, count visible pixels."""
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


def make_dataset(n_frames: int, seed: int, workspace: str = "standard", *, robot: Robot | None = None,
                 rig: StereoRig | None = None, render_options: dict | None = None,
                 shapes: str = "model", physics_options: dict | None = None, cache_dir=None,
                 n_jobs: int = 2, progress: bool = True, chunk_size: int = 64) -> Dataset:
    """Generate (or load from the cache) a synthetic data set of ``n_frames`` stereo frames.

    Parameters
    ----------
    n_frames, seed: size and seed; configuration ``i`` and frame ``i`` depend only on
        ``(seed, i)`` (a smaller set is a prefix of a larger one with the same seed).
    workspace: ``"standard"`` (bending up to 45 deg) or ``"wide"`` (70 deg).
    robot, rig: default ``Robot()`` and ``StereoRig.default()``.
    render_options: keyword arguments of ``render_stereo`` used for every frame
        (``background``, ``noise_sigma``, ``blur_sigma``, ``brightness``, ``occluder``).
    shapes: ``"model"`` (constant-curvature kinematics) or ``"physics"``
        (``snakelab.physics.settle(robot, configs[i], **physics_options)`` per frame).
    cache_dir: folder of the cache (default ``$SNAKELAB_CACHE`` or ``<repo>/data/cache``).
    n_jobs, chunk_size: joblib workers and frames per resumable chunk.
    progress: show a ``tqdm.auto`` bar while generating.
    """
    n_frames = check_positive_int(n_frames, "n_frames")
    seed = _check_seed(seed)
    max_bend(workspace)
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

    manifest = cache.canonical_manifest(_manifest(n_frames, seed, workspace, robot, rig, options,
                                                  shapes, phys_json))
    key = cache.manifest_key(manifest)
    path = cache.resolve_cache_dir(cache_dir) / f"dataset-{key}.npz"
    configs = sample_workspace(n_frames, config_rng(seed), robot.n_segments, workspace)

    built = []

    def build() -> dict:
        built.append(time.perf_counter())
        chunk = partial(_dataset_chunk, configs=configs, seed=seed, robot=robot, rig=rig,
                        render_options=options, shapes=shapes, physics_options=phys)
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
