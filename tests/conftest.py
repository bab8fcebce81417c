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
