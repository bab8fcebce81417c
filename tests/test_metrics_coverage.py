"""``error_summary`` says what its medians cover: the fraction of segment estimates that exist,
pooled and per segment, so a segment never estimated cannot pass for a good one."""

import numpy as np
import pytest

from snakelab.metrics import error_summary


def test_error_summary_reports_coverage_beside_its_pooled_median():
    truth = np.zeros((4, 3, 3))
    est = np.full_like(truth, np.radians(2.0))
    est[:, 2] = np.nan  # segment 3 never estimated
    est[0, 1] = np.nan  # segment 2 missed once
    s = error_summary(est, truth)
    assert s["coverage"] == pytest.approx(7 / 12)
    assert s["per_segment_coverage"] == [1.0, 0.75, 0.0]
    assert s["overall"] == pytest.approx(2.0) and np.isnan(s["per_segment"][2])  # pooled over what exists
    assert s["n_estimated"] == 7 and s["n_missing"] == 5  # the existing keys stay


def test_full_coverage_is_one():
    s = error_summary(np.zeros((5, 2, 3)), np.zeros((5, 2, 3)))
    assert s["coverage"] == 1.0 and s["per_segment_coverage"] == [1.0, 1.0]


def test_coverage_of_single_rotations_is_pooled_only():
    s = error_summary(np.array([[0.0, 0.0, 0.0], [np.nan] * 3]), np.zeros((2, 3)))
    assert s["coverage"] == 0.5 and "per_segment_coverage" not in s
