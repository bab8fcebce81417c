"""Wall time of ``reproduce`` on 1 and 2 local workers and on a 2-worker dask LocalCluster, cold and warm.

Each configuration runs ``python -m snakelab reproduce --quick`` (``--level full`` for the
paper's scale) twice as a user would, in a subprocess: cold (a fresh cache folder: data,
descriptors, units and studies all computed) and warm (the same folder again: everything
loaded). It prints

* the wall times, cold and warm, with the cold run's data time, the paper studies' time
  (their wave of units), the rest (the sections such as tracking, with their own units,
  the figures and the start-up) and its peak resident memory (this process, largest worker);
* the per-study time table of the 2-worker cold run: units, computed / shared with an
  earlier study, the seconds of compute in the study's units and its longest unit (the
  critical path a larger cluster cannot shorten);
* whether every configuration wrote the same ``summary.json`` (timings excluded).

The machine is shared by other work: compare the ratios of one run, not figures across runs.

    .venv/bin/python benchmarks/bench_reproduce.py                 # quick level, ~4-8 min
    .venv/bin/python benchmarks/bench_reproduce.py --level full    # the paper's scale (long)
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from snakelab.engine import without_timings
from snakelab.reproduce import TIME_TABLE_HEAD, format_table, study_time_table


def _run(args: list[str], cache: Path, out: Path) -> tuple[float, dict, str]:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "snakelab", "reproduce", *args, "--cache-dir", str(cache), "--out", str(out),
           "--no-progress"]
    t0 = time.perf_counter()
    run = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if run.returncode:
        raise SystemExit(f"{' '.join(cmd)} failed ({run.returncode}):\n{run.stderr}")
    return wall, json.loads((out / "summary.json").read_text()), run.stdout


def _data_and_units(summary: dict) -> tuple[float, float]:
    seconds = summary.get("seconds", {})
    units = sum(v for k, v in seconds.items() if k.startswith("studies ("))
    data = sum(v for k, v in seconds.items() if "data" in k or "descriptors" in k)
    return data, units


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--level", choices=("quick", "full"), default="quick")
    args = parser.parse_args(argv)
    level = ["--quick"] if args.level == "quick" else []

    from distributed import LocalCluster

    rows, summaries, tables = [], {}, {}
    with tempfile.TemporaryDirectory(prefix="bench-reproduce-") as tmp, \
            LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        configs = [("1 local worker", ["--jobs", "1"]), ("2 local workers", ["--jobs", "2"]),
                   ("LocalCluster, 2 workers", ["--scheduler", cluster.scheduler_address])]
        for name, extra in configs:
            folder = Path(tmp) / name.replace(" ", "_").replace(",", "")
            cold, summary, _ = _run(level + extra, folder / "cache", folder / "cold")
            warm, again, _ = _run(level + extra, folder / "cache", folder / "warm")
            data, units = _data_and_units(summary)
            peak = summary["peak_rss_mb"]
            rows.append((name, f"{cold:.1f}", f"{data:.1f}", f"{units:.1f}", f"{cold - data - units:.1f}",
                         f"{warm:.1f}", f"{peak['main_mb']:.0f} / {peak['largest_worker_mb']:.0f}"))
            summaries[name] = without_timings(summary)
            tables[name] = summary["units"]
            assert without_timings(again) == summaries[name], "the warm run wrote another summary"
    print(f"reproduce --level {args.level}, {os.cpu_count()} cores (shared machine: compare within this run)\n")
    print(format_table(rows, head=("configuration", "cold [s]", "of which data [s]", "studies' units [s]",
                                   "rest: sections, figures, start [s]", "warm [s]", "peak RSS main / worker [MB]")))
    base = float(rows[0][1])
    print("\ncold speed-up against 1 worker: " + ", ".join(f"{r[0]} {base / float(r[1]):.2f}x" for r in rows))
    print("\nper-study time, 2 local workers, cold:\n")
    print(format_table(study_time_table(tables["2 local workers"]), head=TIME_TABLE_HEAD))
    first = next(iter(summaries.values()))
    same = all(s == first for s in summaries.values())
    print(f"\nthe same summary.json (timings excluded) in every configuration: {'yes' if same else 'NO'}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
