"""Write the PCA study's control on the full standard benchmark for chapter 07 (``notebooks/data/07-pca-control.json``).

``python -m workbook.pca_control`` (from ``notebooks/``) loads the standard benchmark at the
paper's size from the cache that ``make reproduce`` fills (or builds it), runs
``snakelab.experiments.pca_control_study`` on the studies' splits (seed 0, three
permutations; every level at 50 % and 90 % training) and stores the result with the command
that made it. About ten minutes on two cores once the benchmark is cached.
"""

from __future__ import annotations

import argparse
import json
import os
import time

from snakelab import experiments

from .chapters import REPO_ROOT

__all__ = ["PCA_CONTROL_JSON", "main"]

PCA_CONTROL_JSON = REPO_ROOT / "notebooks" / "data" / "07-pca-control.json"
"""Where ``main`` writes the control and chapter 07 reads it."""

COMMAND = "cd notebooks && OMP_NUM_THREADS=1 ../.venv/bin/python -m workbook.pca_control"


def main(argv=None) -> int:
    """Run the control and write its JSON.

    Parameters
    ----------
    argv : sequence of str or None
        Command-line arguments (None: ``sys.argv[1:]``): ``--out PATH``, ``--variances V ...``.

    Returns
    -------
    int
        The exit status, 0.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(PCA_CONTROL_JSON), help="the JSON file to write")
    ap.add_argument("--variances", type=float, nargs="+", default=[0.95, 0.97, 0.99], help="PCA levels")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    ds = experiments.benchmark_dataset(progress=False)
    H = experiments.benchmark_features(ds, progress=False)
    result = experiments.pca_control_study(H, ds.targets, variances=args.variances, fractions=(0.5, 0.9))
    result.update(n_frames=len(ds), command=COMMAND, wall_time_s=time.perf_counter() - t0,
                  load_average=os.getloadavg()[0], cpu_count=os.cpu_count())
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump(result, f, indent=1)
        f.write("\n")
    print(f"wrote {args.out} in {result['wall_time_s']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
