"""Chapter 09's exercise solutions run and show what their docstrings explain (workbook.solutions.chapter09)."""

import numpy as np
import pytest

from workbook import solutions
from workbook.solutions import chapter09


def test_chapter09_is_listed_among_the_solution_modules():
    assert "chapter09" in solutions.CHAPTERS


def test_09_filtering_lowers_the_median_of_a_white_error_only():
    r = chapter09.exercise_1(rhos=(0.0, 0.95), n_frames=150)
    assert r[0.0]["median_ratio"] < 0.8 < 0.9 < r[0.95]["median_ratio"]
    for row in r.values():
        assert row["filtered"]["jitter_deg"] < row["per_frame"]["jitter_deg"] / 2
        assert row["median_ratio"] == pytest.approx(row["filtered"]["median_error_deg"]
                                                    / row["per_frame"]["median_error_deg"])


def test_09_the_maximum_likelihood_process_noise_beats_one_a_hundredfold_off():
    r = chapter09.exercise_2(factors=(0.01, 1.0, 100.0), n_frames=150)
    f = r["filtered"]
    assert r["ml_scale"] > 0
    assert f[1.0]["median_error_deg"] < min(f[0.01]["median_error_deg"], f[100.0]["median_error_deg"])
    assert f[0.01]["jitter_deg"] < f[100.0]["jitter_deg"] < r["per_frame"]["jitter_deg"]


def test_09_a_gap_longer_than_max_coast_has_frames_without_an_estimate():
    r = chapter09.exercise_3(gaps=(4, 40), max_coast=20, n_frames=150)
    assert r[4]["nan_frames"] == 0 and r[40]["nan_frames"] == 20
    assert r[4]["max_error_deg"] < r[40]["max_error_deg"]
    assert np.isfinite(r[40]["median_error_deg"])
