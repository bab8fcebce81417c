"""Command line of the workbook: ``python -m snakelab <command>`` (or the ``snakelab`` script).

``generate`` builds (or loads from the cache) a synthetic data set, e.g. the paper's
3483 frames: ``python -m snakelab generate --frames 3483 --seed 0 --workspace standard``.
``reproduce`` runs every study and prints the table "paper vs snakelab" (``make reproduce``);
``--quick`` is a small smoke run of the same code. Both run their work on ``--jobs`` local
processes, or with ``--scheduler ADDRESS`` on a dask.distributed cluster.

Your own robot, from images on disk (``snakelab.io``: two folders of PNG/JPEG pairs, or a
CSV ``left,right,seg1_alpha,...`` of paths relative to it and angles in degrees):

* ``fit LABELS.csv --colors "B,G,R;B,G,R;B,G,R" --model OUT`` fits a ``StereoPipeline``
  and saves it (``OUT.skops``, ``snakelab.persistence``); ``--pick-colors`` proposes the marker
  colours from the first frame's K-means clusters instead and writes a preview PNG;
* ``predict --model M (--labels CSV | --left DIR --right DIR) --out PRED.csv`` writes
  the estimates in the labels' layout (degrees; empty cells for a hidden segment; image
  paths relative to PRED.csv), refusing an ``--out`` that is one of its inputs; folders
  pair by the frame key of the names (``snakelab.io.pairs_from_folders``), and
  ``--resize`` resamples images of another size but never of another aspect ratio;
* ``evaluate --model M LABELS.csv`` prints the error table (``snakelab.metrics``), every
  median beside how many segment estimates exist, with a note when some do not;
* ``export --frames N --out DIR`` writes a synthetic set in that layout (images and
  ``labels.csv``), the standard benchmark's frames.

With a calibrated rig, ``fit --calibration FILE [FILE ...]`` (the YAML / XML a ``cv2.FileStorage``
wrote after ``cv2.stereoCalibrate``; ``--t-scale 1e-3`` for ``T`` in millimetres; ``--robot
FILE``: the robot's geometry as JSON) places the robot's base in the rig from the labelled
frames and saves a model that refines every estimate against both images
(``snakelab.refinement``); ``predict`` and ``evaluate`` take ``--calibration`` (and ``--robot``)
too, for cameras recalibrated since, keeping the base pose found at fit.

Each command is a subparser with a handler in ``COMMANDS``; add more beside it.

Failures end in one line on stderr and a non-zero exit code, never a traceback: a bad
argument exits 2, a file-system error (a cache folder that is a file, no permission, a
full disk) exits 1, SIGTERM or Ctrl-C stops the worker processes first and exits 143 or
130, and a closed pipe (``python -m snakelab generate ... | head -1``) ends quietly.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import signal
import sys
import threading
import time
import warnings
from pathlib import Path
from types import MappingProxyType

import numpy as np

__all__ = ["COMMANDS", "build_parser", "main"]


def _generate(args: argparse.Namespace) -> int:
    from .dataset import make_dataset
    from .engine import parallel_backend

    options = {"background": args.background, "noise_sigma": args.noise_sigma,
               "blur_sigma": args.blur_sigma, "brightness": args.brightness,
               "occluder": None if args.occluder == "none" else args.occluder}
    start = time.perf_counter()
    with parallel_backend(args.scheduler, args.jobs) as jobs:
        ds = make_dataset(args.frames, args.seed, args.workspace, render_options=options,
                          shapes=args.shapes, cache_dir=args.cache_dir, n_jobs=jobs,
                          progress=not args.no_progress, chunk_size=args.chunk_size)
    elapsed = time.perf_counter() - start
    how = "loaded from cache" if ds.from_cache else "generated"
    print(f"dataset {ds.key}: {len(ds)} frames, {ds.workspace} workspace, {ds.shapes} shapes, "
          f"seed {ds.seed} ({how} in {elapsed:.1f} s)")
    print(f"cache: {ds.path}")
    visible = ds.visible().mean(axis=0) * 100
    print("visible in both cameras: " + ", ".join(
        f"segment {k + 1} {v:.1f} %" for k, v in enumerate(visible)))
    lo, hi = np.rad2deg(ds.targets.min(axis=(0, 1))), np.rad2deg(ds.targets.max(axis=(0, 1)))
    print("targets (deg): " + ", ".join(
        f"{name} [{a:.1f}, {b:.1f}]" for name, a, b in zip(("alpha", "beta", "gamma"), lo, hi,
                                                            strict=True)))
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from .reproduce import reproduce

    reproduce(level="quick" if args.quick else "full", seed=args.seed, out_dir=args.out,
              cache_dir=args.cache_dir, progress=not args.no_progress, n_jobs=args.jobs,
              scheduler=args.scheduler)
    return 0


def _parse_colors(text: str) -> np.ndarray:
    """``"B,G,R;B,G,R;..."`` as an ``(n, 3)`` int array (ValueError naming the problem)."""
    try:
        rows = [[int(v) for v in part.split(",")] for part in text.split(";") if part.strip()]
    except ValueError:
        rows = None
    if not rows or any(len(r) != 3 or min(r) < 0 or max(r) > 255 for r in rows):
        raise ValueError(f"--colors must be B,G,R triples of integers 0..255 separated by ';', one per "
                         f"segment (proximal first), got {text!r}")
    return np.array(rows)


def _progress(args) -> bool:
    return not getattr(args, "no_progress", False)


def _fit(args: argparse.Namespace) -> int:
    from . import io
    from .persistence import model_path
    from .pipeline import StereoPipeline
    from .segmentation import ColorSegmenter, preview_segmentation, propose_marker_colors

    if args.colors is None and not args.pick_colors:
        raise ValueError('give the marker colours with --colors "B,G,R;B,G,R;..." (BGR, proximal first) '
                         "or let --pick-colors propose them")
    if args.colors is not None and args.pick_colors:
        raise ValueError("give either --colors or --pick-colors, not both")
    labels = io.read_labels(args.labels)
    lefts, rights = _read_pairs(labels.files, _progress(args))
    n_seg = labels.n_segments
    if args.pick_colors:
        colors = propose_marker_colors(lefts[:10], n_seg)
        text = ";".join(",".join(str(int(c)) for c in row) for row in colors)
        model = model_path(args.model)
        preview = model.with_name(model.stem + "-colors.png") if args.preview is None else args.preview
        seg = ColorSegmenter(segment_colors=colors).fit(lefts[0])
        io.write_image(preview, preview_segmentation(lefts[0], seg))
        print(f'proposed marker colours (BGR, proximal first): --colors "{text}"; preview: {preview}')
    else:
        colors = _parse_colors(args.colors)
        if len(colors) != n_seg:
            raise ValueError(f"--colors gives {len(colors)} colours, {args.labels} has {n_seg} segments")
    rig = _calibration(args)
    pipe = StereoPipeline(segment_colors=colors, progress=_progress(args), rig=rig, refine=rig is not None)
    pipe = pipe.fit(lefts, rights, labels.euler)
    path = pipe.save(args.model)
    print(f"fitted on {len(labels)} frames ({n_seg} segments, {pipe.image_size_[0]} x {pipe.image_size_[1]} "
          f"px; {pipe.n_invisible_train_} segment samples not visible); model: {path}")
    if pipe.refiner_ is not None:
        pose = pipe.refiner_.base_pose_
        print(f"calibrated: the robot's base placed in the rig from {pose.n_frames} frames (centroid fit "
              f"{pose.centroid_rms * 1e3:.2f} mm RMS, outline residual {pose.outline_residual:.2f} px); "
              "estimates are refined against both images")
    return 0


def _calibration(args):
    """``--calibration`` / ``--robot`` as a ``refinement.Refiner`` (None without a calibration)."""
    from .calibration_files import read_calibration, read_robot
    from .refinement import Refiner

    robot = None if getattr(args, "robot", None) is None else read_robot(args.robot)
    if not getattr(args, "calibration", None):
        if robot is not None:
            raise ValueError("--robot is the geometry the refinement needs: give it with --calibration FILE")
        return None
    return Refiner(read_calibration(*args.calibration, t_scale=args.t_scale), robot=robot)


def _recalibrated(pipe, args):
    """The loaded pipeline with the cameras (and robot) of ``--calibration`` / ``--robot``, base pose kept."""
    given = _calibration(args)
    if given is None:
        return pipe
    if getattr(pipe, "refiner_", None) is None:
        raise ValueError(f"{args.model} was fitted without a calibration, so the robot's base was never placed "
                         "in a rig: refit it with fit --calibration FILE")
    ref = pipe.refiner_
    if given.robot is not None:
        if given.robot.n_segments != pipe.n_segments_:
            raise ValueError(f"--robot has {given.robot.n_segments} segments, the model {pipe.n_segments_}")
        ref.robot_ = given.robot
    ref.rig = given.rig
    ref.rig_ = given.rig.placed(ref.base_pose_.rotation, ref.base_pose_.translation)
    pipe.refine = True
    return pipe


def _read_pairs(files, progress: bool):
    """Every pair of ``files``, all of the first image's size, with a progress bar."""
    from tqdm.auto import tqdm

    lefts, rights = [], []
    with tqdm(total=len(files), desc="reading images", disable=not progress) as bar:
        for a, b in files.chunks(32):
            lefts += a
            rights += b
            bar.update(len(a))
    return lefts, rights


ASPECT_TOLERANCE = 0.01
"""Relative difference of aspect ratios ``--resize`` accepts (rounding of a scaled size)."""


def _check_aspect(got, want) -> None:
    """Refuse to resample ``got = (w, h)`` to ``want`` when that would stretch the image."""
    a, b = got[0] / got[1], want[0] / want[1]
    if abs(a / b - 1.0) > ASPECT_TOLERANCE:
        raise ValueError(f"the images are {got[0]} x {got[1]} px (aspect ratio {a:.2f}), the model was fitted "
                         f"on {want[0]} x {want[1]} px (aspect ratio {b:.2f}): --resize would stretch them and "
                         "distort every angle; crop (or pad) them to the model's aspect ratio first, or fit a "
                         "model on images of this size")


def _estimates(args, files):
    """The model's estimates [rad] of every pair of ``files``, in chunks."""
    from tqdm.auto import tqdm

    from .pipeline import StereoPipeline
    from .shifts import resize as _resize

    pipe = _recalibrated(StereoPipeline.load(args.model), args)
    size = pipe.image_size_
    first = files.image_size
    if tuple(first) != tuple(size) and not args.resize:
        raise ValueError(f"the images are {first[0]} x {first[1]} px, the model was fitted on "
                         f"{size[0]} x {size[1]} px: give --resize to resample them")
    _check_aspect(first, size)
    out = []
    with tqdm(total=len(files), desc="estimating", disable=not _progress(args)) as bar:
        for a, b in files.chunks(32, first):
            if tuple(first) != tuple(size):
                a, b = [_resize(x, size) for x in a], [_resize(x, size) for x in b]
            out.append(pipe.predict_many(a, b, progress=False, first_frame=sum(map(len, out))))  # global indices
            bar.update(len(a))
    return pipe, np.concatenate(out)


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except OSError:
        return False


def _check_out_is_no_input(args, files) -> None:
    """Refuse a ``predict --out`` that would overwrite the labels, an image or the model it reads."""
    from .persistence import model_path

    out = Path(args.out)
    inputs = [(Path(args.labels), "the labels CSV it reads")] if args.labels else []
    inputs.append((model_path(args.model), "the model it reads"))
    inputs += [(p, "one of the images it reads") for p in (*files.left, *files.right)]
    for path, what in inputs:
        if _same_file(out, path):
            raise ValueError(f"--out {args.out} is {what} ({path}): it would be overwritten; "
                             "write the estimates to a new CSV")


def _predict(args: argparse.Namespace) -> int:
    from . import io

    if (args.labels is None) == (args.left is None or args.right is None) or \
            (args.labels is not None and (args.left is not None or args.right is not None)):
        raise ValueError("give either --labels CSV or both --left DIR and --right DIR")
    files = io.pairs_from_csv(args.labels) if args.labels else io.pairs_from_folders(args.left, args.right)
    _check_out_is_no_input(args, files)
    pipe, E = _estimates(args, files)
    io.write_labels(args.out, files.left, files.right, E)
    seen = np.all(np.isfinite(E), axis=2).mean(axis=0) * 100
    print(f"{len(files)} frames -> {args.out}; estimated: " + ", ".join(
        f"segment {k + 1} {v:.0f} %" for k, v in enumerate(seen)))
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from . import io

    labels = io.read_labels(args.labels)
    pipe, E = _estimates(args, labels.files)
    if E.shape != labels.euler.shape:
        raise ValueError(f"the model estimates {E.shape[1]} segments, {args.labels} has {labels.n_segments}")
    print(f"{args.labels}: {len(labels)} frames, {labels.n_segments} segments; model {args.model}")
    print("\n".join(_error_table(E, labels.euler)))
    return 0


def _degrees(x: float, width: int) -> str:
    return f"{x:{width}.2f}" if np.isfinite(x) else f"{'n/a':>{width}s}"


def _error_table(E, truth) -> list[str]:
    """``evaluate``'s table: median errors [deg] pooled and per segment, each beside its coverage.

    The pooled row covers only the segment estimates that exist; when some are missing,
    lines below the table say how many, and name a segment that was never estimated
    (its error is unknown, and leaving it out flatters the pooled medians).
    """
    from .metrics import error_summary

    s = error_summary(E, truth)
    n_frames, n_seg = E.shape[:2]
    lines = [f"{'':24s}{'median':>9s}{'alpha':>8s}{'beta':>8s}{'gamma':>8s}{'geodesic':>10s}{'estimated':>11s}"]
    rows = [("all segments [deg]", s, n_frames * n_seg)]
    rows += [(f"segment {k + 1} [deg]", error_summary(E[:, k:k + 1], truth[:, k:k + 1]), n_frames)
             for k in range(n_seg)]
    for name, part, total in rows:
        lines.append(f"{name:24s}{_degrees(part['overall'], 9)}" + "".join(_degrees(v, 8) for v in part["per_axis"])
                     + f"{_degrees(part['geodesic'], 10)}{part['n_estimated']:>6d}/{total}")
    if s["n_missing"]:
        lines.append(f"coverage: the medians of all segments pool only the {s['n_estimated']} of "
                     f"{n_frames * n_seg} segment estimates that exist ({100 * s['coverage']:.0f} %); "
                     "a missing one counts as neither right nor wrong")
        lines += [f"segment {k + 1}: none of {n_frames} frames estimated, its error is unknown"
                  for k, c in enumerate(s["per_segment_coverage"]) if c == 0]
    return lines


def _export(args: argparse.Namespace) -> int:
    from tqdm.auto import tqdm

    from . import io
    from .dataset import make_dataset
    from .engine import parallel_backend
    from .experiments import STANDARD_BENCHMARK

    out = Path(args.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ValueError(f"--out {out} exists and is not an empty folder: choose a new one")
    with parallel_backend(None, args.jobs) as jobs:  # checks --jobs also when the set is cached
        ds = make_dataset(args.frames, args.seed, args.workspace,
                          render_options=dict(STANDARD_BENCHMARK["render_options"]), cache_dir=args.cache_dir,
                          n_jobs=jobs, progress=False)
    suffix = "." + args.format
    paths = {"left": [], "right": []}
    for i in tqdm(range(len(ds)), desc="writing images", disable=not _progress(args)):
        frame = ds.frame(i)
        for side in paths:
            paths[side].append(io.write_image(out / side / f"frame_{i:06d}{suffix}", getattr(frame, side)))
    csv_path = io.write_labels(out / "labels.csv", paths["left"], paths["right"], ds.targets)
    print(f"{len(ds)} stereo frames ({ds.workspace} workspace, seed {ds.seed}) -> {out}/left, {out}/right; "
          f"labels: {csv_path}")
    return 0


COMMANDS = MappingProxyType({"generate": _generate, "reproduce": _reproduce, "fit": _fit,
                             "predict": _predict, "evaluate": _evaluate, "export": _export})
"""The handler of each command (read-only): ``handler(args) -> exit code``."""


def _folder(text: str) -> str:
    """argparse type of a folder option: an empty string would mean the current directory."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must be a folder path, not an empty string (which would "
                                         "mean the current directory)")
    return text


_CACHE_HELP = "cache folder (default $SNAKELAB_CACHE, else <repo>/data/cache or ~/.cache/snakelab)"
_SCHEDULER_HELP = ("run the work on a dask.distributed cluster (tcp://host:8786) through joblib's dask "
                   "backend instead of --jobs local processes; --cache-dir must be a folder every "
                   "worker sees at the same path")
_NO_PROGRESS = MappingProxyType({"action": "store_true", "help": "no progress bars"})


def _add_generate(sub) -> None:
    """The ``generate`` command: a cached synthetic data set."""
    gen = sub.add_parser("generate", help="generate (or load) a cached synthetic data set",
                         description="Generate a synthetic stereo data set into the cache "
                                     "(frames are re-rendered on demand, not stored).")
    gen.add_argument("--frames", type=int, default=3483, help="number of frames (default 3483)")
    gen.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    gen.add_argument("--workspace", choices=("standard", "wide"), default="standard",
                     help="bending up to 45 deg (standard) or 70 deg (wide)")
    gen.add_argument("--shapes", choices=("model", "physics"), default="model",
                     help="constant-curvature model shapes or physics-settled shapes")
    gen.add_argument("--background", choices=("plain", "bench"), default="plain")
    gen.add_argument("--noise-sigma", type=float, default=0.0, help="sensor noise [grey levels]")
    gen.add_argument("--blur-sigma", type=float, default=0.0, help="optical blur [px]")
    gen.add_argument("--brightness", type=float, default=1.0, help="image gain")
    gen.add_argument("--occluder", choices=("none", "random"), default="none",
                     help="a random grey shaft in front of the robot in every frame")
    gen.add_argument("--cache-dir", type=_folder, default=None, help=_CACHE_HELP)
    gen.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    gen.add_argument("--scheduler", default=None, metavar="ADDRESS", help=_SCHEDULER_HELP)
    gen.add_argument("--chunk-size", type=int, default=64, help="frames per resumable chunk")
    gen.add_argument("--no-progress", action="store_true", help="no progress bar")
    gen.set_defaults(handler=COMMANDS["generate"])


def _add_reproduce(sub) -> None:
    """The ``reproduce`` command: every study, the table "paper vs snakelab"."""
    rep = sub.add_parser("reproduce", help="run every study of the paper and print 'paper vs snakelab'",
                         description="Generate (or load) the standard benchmark, run the paper's "
                                     "experiments and the ones beyond it, print the side-by-side table "
                                     "and write figures and summary.md/summary.json to --out.")
    rep.add_argument("--quick", action="store_true",
                     help="a small smoke run of the same code (600 frames, one permutation)")
    rep.add_argument("--seed", type=int, default=0, help="seed of the benchmark and the splits (default 0)")
    rep.add_argument("--out", type=_folder, default="results", help="output folder (default results/)")
    rep.add_argument("--cache-dir", type=_folder, default=None, help=_CACHE_HELP)
    rep.add_argument("--jobs", type=int, default=2,
                     help="local worker processes for the data and the studies' units (default 2)")
    rep.add_argument("--scheduler", default=None, metavar="ADDRESS", help=_SCHEDULER_HELP)
    rep.add_argument("--no-progress", **_NO_PROGRESS)
    rep.set_defaults(handler=COMMANDS["reproduce"])


def _add_model_commands(sub) -> None:
    """The own-robot commands on a saved model: ``fit``, ``predict`` and ``evaluate``."""
    fit = sub.add_parser("fit", help="fit a pipeline on your labelled stereo images and save it",
                         description="Fit a StereoPipeline on the pairs and angles of a labels CSV "
                                     "(left,right,seg1_alpha,... in degrees, or seg1_theta,seg1_delta,...) "
                                     "and save it as OUT.skops.")
    fit.add_argument("labels", help="labels CSV (image paths relative to it)")
    fit.add_argument("--model", required=True, help="where to save the model (OUT or OUT.skops)")
    fit.add_argument("--colors", help='marker colours "B,G,R;B,G,R;..." (BGR 0..255, proximal first)')
    fit.add_argument("--pick-colors", action="store_true",
                     help="propose the marker colours from the first frame's K-means clusters")
    fit.add_argument("--preview", help="where --pick-colors writes its preview PNG (default OUT-colors.png)")
    _add_calibration_arguments(fit, "refine every estimate against both images (the robot's base is placed "
                                    "in the rig from the labelled frames)")
    fit.add_argument("--no-progress", **_NO_PROGRESS)
    fit.set_defaults(handler=COMMANDS["fit"])

    pred = sub.add_parser("predict", help="estimate the angles of stereo pairs with a saved model",
                          description="Estimate every segment's ZYX Euler angles and write them as a "
                                      "CSV in the labels' layout (degrees; empty cells: not visible).")
    pred.add_argument("--model", required=True, help="a model saved by fit (M or M.skops)")
    pred.add_argument("--labels", help="a CSV with columns left,right (paths relative to it)")
    pred.add_argument("--left", help="folder of left images (paired with --right by the frame number or "
                                     "key in their names)")
    pred.add_argument("--right", help="folder of right images")
    pred.add_argument("--out", required=True, help="the CSV to write")
    pred.add_argument("--resize", action="store_true", help="resample images of another size to the model's")
    _add_calibration_arguments(pred, "the cameras recalibrated since fit (the base pose found at fit is kept)")
    pred.add_argument("--no-progress", **_NO_PROGRESS)
    pred.set_defaults(handler=COMMANDS["predict"])

    ev = sub.add_parser("evaluate", help="print a saved model's errors on a labels CSV",
                        description="Estimate the angles of a labels CSV's pairs and print the median "
                                    "errors (all segments, per axis, per segment, geodesic) in degrees.")
    ev.add_argument("labels", help="labels CSV")
    ev.add_argument("--model", required=True, help="a model saved by fit (M or M.skops)")
    ev.add_argument("--resize", action="store_true", help="resample images of another size to the model's")
    _add_calibration_arguments(ev, "the cameras recalibrated since fit (the base pose found at fit is kept)")
    ev.add_argument("--no-progress", **_NO_PROGRESS)
    ev.set_defaults(handler=COMMANDS["evaluate"])


def _add_calibration_arguments(parser, what: str) -> None:
    parser.add_argument("--calibration", nargs="+", metavar="FILE",
                        help="a stereo calibration written by cv2.FileStorage (YAML/XML/JSON: K1/M1, D1, K2/M2, "
                             f"D2, R, T, image_width, image_height; one file or several): {what}")
    parser.add_argument("--t-scale", type=float, default=1.0,
                        help="metres per unit of T in the calibration (1e-3 for a board in millimetres)")
    parser.add_argument("--robot", help="a JSON file of the robot's geometry (snakelab.robot.Robot's parameters: "
                                        "segment_lengths, disk_radius, ... in metres), with --calibration")


def _add_export(sub) -> None:
    """The ``export`` command: a synthetic set in the layout the own-robot commands read."""
    ex = sub.add_parser("export", help="write a synthetic stereo set as images and a labels CSV",
                        description="Write frames of the standard benchmark (bench top, sensor noise) as "
                                    "DIR/left/*.png, DIR/right/*.png and DIR/labels.csv, the layout "
                                    "fit, predict and evaluate read.")
    ex.add_argument("--frames", type=int, required=True, help="number of frames")
    ex.add_argument("--out", type=_folder, required=True, help="a new (or empty) folder")
    ex.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    ex.add_argument("--workspace", choices=("standard", "wide"), default="standard")
    ex.add_argument("--format", choices=("png", "jpg"), default="png", help="image format (default png)")
    ex.add_argument("--cache-dir", type=_folder, default=None, help=_CACHE_HELP)
    ex.add_argument("--jobs", type=int, default=1, help="worker processes for the configurations (default 1)")
    ex.add_argument("--no-progress", **_NO_PROGRESS)
    ex.set_defaults(handler=COMMANDS["export"])


def build_parser() -> argparse.ArgumentParser:
    """The argument parser, with one subparser per command of ``COMMANDS``.

    Returns
    -------
    argparse.ArgumentParser
        The parser of ``python -m snakelab``.

    Examples
    --------
    >>> args = build_parser().parse_args(["generate", "--frames", "10", "--no-progress"])
    >>> args.command, args.frames, args.workspace
    ('generate', 10, 'standard')
    """
    parser = argparse.ArgumentParser(prog="snakelab", description=(
        "Learning-based configuration estimation of a multi-segment continuum robot "
        "(Reiter et al., BioRob 2012) on synthetic stereo views."))
    sub = parser.add_subparsers(dest="command", required=True, metavar="command")
    for add in (_add_generate, _add_reproduce, _add_model_commands, _add_export):
        add(sub)
    return parser


class _Interrupted(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that every ``finally`` (and joblib's abort) runs."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise_interrupted(signum, frame):
    raise _Interrupted(signum)


def _stop_workers(timeout: float = 3.0) -> None:
    """Terminate the worker processes this process started (joblib's loky pool), then kill."""
    children = multiprocessing.active_children()
    for child in children:
        child.terminate()
    deadline = time.monotonic() + timeout
    for child in children:
        child.join(max(deadline - time.monotonic(), 0.0))
        if child.is_alive():
            try:  # loky's processes have no Popen.kill: send the signal by pid
                os.kill(child.pid, signal.SIGKILL)
            except (ProcessLookupError, TypeError):  # gone meanwhile, or never started
                pass
            child.join(1.0)


def _one_line_warning(command: str):
    """A ``warnings.showwarning`` that prints ``snakelab <command>: warning: ...`` on one line."""
    def show(message, category, filename, lineno, file=None, line=None):
        text = " ".join(str(message).split())
        print(f"snakelab {command}: warning: {text} ({category.__name__})", file=sys.stderr)
    return show


def _describe(exc: OSError) -> str:
    """One line for a file-system error: what failed, on which file."""
    if exc.strerror and exc.filename is not None:
        return f"{exc.strerror}: {exc.filename!r}"
    return str(exc)


AFTER_INTERRUPT = MappingProxyType({
    "generate": "finished chunks stay in the cache, a rerun resumes",
    "reproduce": "finished chunks and studies stay in the cache, a rerun resumes",
    "fit": "nothing was written (the model is saved only at the end); a rerun starts again",
    "predict": "nothing was written (the CSV is written only at the end); a rerun starts again",
    "evaluate": "nothing was written; a rerun starts again",
    "export": "the images written so far stay in --out; remove that folder and rerun",
})
"""What an interrupted command leaves behind, and what a rerun does, by command."""


def _run(parser: argparse.ArgumentParser, argv) -> int:
    args = parser.parse_args(argv)
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_interrupted) if in_main else None
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning(args.command)
            return args.handler(args)
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: no worker may outlive us
        if in_main:  # a second signal must not cut the clean-up short with a traceback
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            previous_int = signal.signal(signal.SIGINT, signal.SIG_IGN)
        _stop_workers()
        if in_main:
            signal.signal(signal.SIGINT, previous_int)
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"snakelab {args.command}: interrupted by {signal.Signals(signum).name}; "
              f"{AFTER_INTERRUPT[args.command]}", file=sys.stderr)
        return 128 + int(signum)
    except (ValueError, TypeError) as exc:
        parser.exit(2, f"snakelab {args.command}: error: {exc}\n")
    except BrokenPipeError:
        raise
    except OSError as exc:
        print(f"snakelab {args.command}: error: {_describe(exc)}", file=sys.stderr)
        return 1
    finally:
        if in_main:
            signal.signal(signal.SIGTERM, previous)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m snakelab`` and the ``snakelab`` script.

    Parameters
    ----------
    argv : list of str or None
        The arguments; default ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit code: 0 done, 1 a file-system error, 128 + the signal number when
        interrupted, 141 when stdout was closed (a pipe).

    Raises
    ------
    SystemExit
        From argparse (``--help``: 0, a bad argument: 2).
    """
    parser = build_parser()
    try:
        try:
            return _run(parser, argv)
        finally:
            sys.stdout.flush()  # a reader that went away shows up here, inside the handler
    except BrokenPipeError:
        # the reader (``| head``) closed the pipe: stop quietly, and keep the interpreter's
        # own final flush from reporting it again
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
        return 128 + signal.SIGPIPE


if __name__ == "__main__":
    sys.exit(main())
