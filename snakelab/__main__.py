"""Command line of the workbook: ``python -m snakelab <command>`` (or the ``snakelab`` script).

``generate`` builds (or loads from the cache) a synthetic data set, e.g. the paper's
3483 frames: ``python -m snakelab generate --frames 3483 --seed 0 --workspace standard``.
``reproduce`` runs every study and prints the table "paper vs snakelab" (``make reproduce``);
``--quick`` is a small smoke run of the same code. Both run their work on ``--jobs`` local
processes, or with ``--scheduler ADDRESS`` on a dask.distributed cluster.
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


COMMANDS = MappingProxyType({"generate": _generate, "reproduce": _reproduce})
"""The handler of each command (read-only): ``handler(args) -> exit code``."""


def _folder(text: str) -> str:
    """argparse type of a folder option: an empty string would mean the current directory."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must be a folder path, not an empty string (which would "
                                         "mean the current directory)")
    return text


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
    cache_help = "cache folder (default $SNAKELAB_CACHE, else <repo>/data/cache or ~/.cache/snakelab)"
    scheduler_help = ("run the work on a dask.distributed cluster (tcp://host:8786) through joblib's dask "
                      "backend instead of --jobs local processes; --cache-dir must be a folder every "
                      "worker sees at the same path")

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
    gen.add_argument("--cache-dir", type=_folder, default=None, help=cache_help)
    gen.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    gen.add_argument("--scheduler", default=None, metavar="ADDRESS", help=scheduler_help)
    gen.add_argument("--chunk-size", type=int, default=64, help="frames per resumable chunk")
    gen.add_argument("--no-progress", action="store_true", help="no progress bar")
    gen.set_defaults(handler=COMMANDS["generate"])

    rep = sub.add_parser("reproduce", help="run every study of the paper and print 'paper vs snakelab'",
                         description="Generate (or load) the standard benchmark, run the paper's "
                                     "experiments and the ones beyond it, print the side-by-side table "
                                     "and write figures and summary.md/summary.json to --out.")
    rep.add_argument("--quick", action="store_true",
                     help="a small smoke run of the same code (600 frames, one permutation)")
    rep.add_argument("--seed", type=int, default=0, help="seed of the benchmark and the splits (default 0)")
    rep.add_argument("--out", type=_folder, default="results", help="output folder (default results/)")
    rep.add_argument("--cache-dir", type=_folder, default=None, help=cache_help)
    rep.add_argument("--jobs", type=int, default=2,
                     help="local worker processes for the data and the studies' units (default 2)")
    rep.add_argument("--scheduler", default=None, metavar="ADDRESS", help=scheduler_help)
    rep.add_argument("--no-progress", action="store_true", help="no progress bars")
    rep.set_defaults(handler=COMMANDS["reproduce"])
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
            child.kill()
            child.join(1.0)


def _describe(exc: OSError) -> str:
    """One line for a file-system error: what failed, on which file."""
    if exc.strerror and exc.filename is not None:
        return f"{exc.strerror}: {exc.filename!r}"
    return str(exc)


def _run(parser: argparse.ArgumentParser, argv) -> int:
    args = parser.parse_args(argv)
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_interrupted) if in_main else None
    try:
        return args.handler(args)
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: no worker may outlive us
        if in_main:  # a second signal must not cut the clean-up short with a traceback
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            previous_int = signal.signal(signal.SIGINT, signal.SIG_IGN)
        _stop_workers()
        if in_main:
            signal.signal(signal.SIGINT, previous_int)
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"snakelab {args.command}: interrupted by {signal.Signals(signum).name}; finished "
              "chunks and studies stay in the cache, a rerun resumes", file=sys.stderr)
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
