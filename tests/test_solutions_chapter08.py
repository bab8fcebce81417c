"""Chapter 08's exercise solutions show what their docstrings explain (workbook.solutions.chapter08)."""

import numpy as np
import pytest

from workbook.solutions import chapter08


def test_08_the_twist_floor_grows_with_the_workspace_and_segment_2_has_none():
    r = chapter08.exercise_1(n_samples=6000)
    for ws in ("standard", "wide"):
        assert r[ws]["floor_geodesic_deg"][1] < 1e-9 < r[ws]["floor_geodesic_deg"][2]
    assert r["wide"]["floor_per_axis_deg"][2] > 1.5 * r["standard"]["floor_per_axis_deg"][2]


def test_08_the_fed_forward_parent_helps_the_distal_segments_and_leaves_segment_1(tmp_path):
    r = chapter08.exercise_2(n_frames=120, cache_dir=tmp_path)
    assert r["no_context"][0] == pytest.approx(r["parent_fed_forward"][0]) == pytest.approx(r["true_parent"][0])
    assert r["parent_fed_forward"][2] < r["no_context"][2]
    assert np.isfinite(np.array(list(r.values()))).all()


def test_08_the_power_law_is_recovered_from_an_exact_curve():
    pts = [{"n_train": n, "median_error_deg": 3.0 * n ** -0.3} for n in (348, 1741, 6964, 30000)]
    r = chapter08.exercise_3(pts, target_deg=0.25)
    assert r["p"] == pytest.approx(0.3) and r["a"] == pytest.approx(3.0)
    assert r["gain_per_doubling"] == pytest.approx(1 - 2 ** -0.3)
    assert 3.0 * r["n_for_target"] ** -0.3 == pytest.approx(0.25)
    assert r["largest_relative_residual"] < 1e-9


def test_08_the_power_law_needs_two_points_and_a_positive_target():
    with pytest.raises(ValueError, match="at least two"):
        chapter08.exercise_3([{"n_train": 10, "median_error_deg": 1.0}])
    with pytest.raises(ValueError, match="target_deg must be > 0"):
        chapter08.exercise_3([], target_deg=0.0)
