"""Chapter 10's exercise solutions run and show what their docstrings explain (small sizes)."""

import numpy as np
import pytest

from workbook.solutions import chapter10


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("bench")


def test_10_more_training_frames_lower_the_error(cache):
    r = chapter10.exercise_1(sizes=(20, 80), n_test=20, cache_dir=cache)
    assert r["n_train"] == [20, 80] and r["median_error_deg"][1] < r["median_error_deg"][0]


def test_10_the_row_check_turns_silently_wrong_frames_into_flagged_ones(cache):
    r = chapter10.exercise_2(n_train=60, n_test=30, n_objects=2, cache_dir=cache)
    on, off = r["with row check"], r["without row check"]
    assert on["silently_wrong"] <= off["silently_wrong"] and on["flagged"] >= off["flagged"]
    assert 0.0 <= on["silently_wrong"] <= 1.0 and 0.0 <= off["flagged"] <= 1.0


def test_10_the_colour_gate_keeps_the_fitted_frame_and_loses_pixels_at_extreme_gains(cache):
    r = chapter10.exercise_3(gains=(0.3, 1.0, 1.6), cache_dir=cache)
    kept = np.array(r["kept"])
    assert kept.shape == (3, 3) and np.all((kept >= 0) & (kept <= 1))
    assert np.all(kept[1] > 0.95)  # the frame the segmenter was fitted on
    assert kept[0].min() < kept[1].min()  # a very dark frame loses marker pixels
