"""pytest set-up shared by all tests: thread limits, the workbook's tools on the path, the hypothesis profile."""

import os
import sys
from pathlib import Path

# Two cores on CI: K-means / BLAS oversubscription slows everything down.
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

# The workbook's own tools (``notebooks/workbook``: the chapter map, the chapters' checks, the
# exercise solutions) are not part of the installed library; the chapters import them from their
# working directory, the tests from here.
NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
if str(NOTEBOOKS) not in sys.path:
    sys.path.insert(0, str(NOTEBOOKS))

from hypothesis import HealthCheck, settings  # noqa: E402

# No per-example deadline: timing on a shared 2-core machine is not behaviour. Derandomised:
# every run (and CI's) draws the same examples, so a result is repeatable and a found case stays
# found; new cases are kept with @example.
settings.register_profile("snakelab", deadline=None, max_examples=60, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("snakelab")


import pytest  # noqa: E402


@pytest.fixture(scope="session")
def quick_reproduction(tmp_path_factory):
    """``reproduce --quick`` run once per session, as a user runs it, from an empty cache.

    Returns ``(root, run)``: the folder holding ``cache/`` and ``results/``, and the
    finished ``subprocess.CompletedProcess`` (its ``stdout`` holds the printed table).
    Under pytest-xdist the workers share one run: the first to ask computes it in the
    session's common temporary folder while holding a lock, the others wait and read it.
    """
    import fcntl
    import json
    import subprocess

    from test_cli import snakelab  # the CLI as a user runs it (tests/ is on sys.path)

    if os.environ.get("PYTEST_XDIST_WORKER") is None:
        root = tmp_path_factory.mktemp("quick-reproduction")
    else:  # the workers' base folders share a parent, unique to this session
        root = tmp_path_factory.getbasetemp().parent / "quick-reproduction"
        root.mkdir(exist_ok=True)
    record = root / "run.json"
    with open(root / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if record.exists():
            run = subprocess.CompletedProcess(**json.loads(record.read_text()))
        else:
            run = snakelab("reproduce", "--quick", "--jobs", "2", "--cache-dir", str(root / "cache"), "--out",
                           str(root / "results"), "--no-progress", cwd=root, timeout=900)
            record.write_text(json.dumps({"args": run.args, "returncode": run.returncode, "stdout": run.stdout,
                                          "stderr": run.stderr}))
    assert run.returncode == 0, run.stderr
    return root, run
