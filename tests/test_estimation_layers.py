"""Importing the estimators loads no image, camera or data-set code (the layers point down)."""

import subprocess
import sys

HEAVY = ("snakelab.render", "snakelab.camera", "snakelab.dataset", "snakelab.cache", "snakelab.features",
         "snakelab.segmentation", "snakelab.descriptors", "cv2")


def test_import_estimation_loads_no_renderer_camera_or_dataset():
    code = ("import sys, snakelab.estimation, snakelab.lookup_table; "
            f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"importing snakelab.estimation loaded {out.stdout.strip()}"


def test_import_geometry_needs_numpy_only():
    code = ("import sys, snakelab.geometry; "
            "print(','.join(sorted(m for m in sys.modules if m.startswith('snakelab.'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert set(out.stdout.strip().split(",")) <= {"snakelab.geometry", "snakelab._checks"}
