"""Every exercise's solution runs and shows what its docstring explains (workbook.solutions)."""

import importlib

import numpy as np
import pytest

from snakelab import experiments
from snakelab.estimation import ConfigurationEstimator
from workbook import readouts, solutions
from workbook.solutions import (
    chapter00,
    chapter01,
    chapter02,
    chapter02b,
    chapter03,
    chapter04,
    chapter05,
    chapter06,
    chapter07,
)


def test_every_chapter_has_a_solution_module_with_two_or_three_exercises():
    for name in solutions.CHAPTERS:
        module = importlib.import_module(f"workbook.solutions.{name}")
        exercises = [n for n in module.__all__ if n.startswith("exercise_")]
        assert 2 <= len(exercises) <= 3, name
        assert all(getattr(module, n).__doc__ for n in exercises)


# ---------------------------------------------------------------- chapter 00 (a small benchmark)

@pytest.fixture(scope="module")
def bench_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("bench")


def test_00_the_distal_segment_is_most_often_the_worst(bench_cache):
    share = chapter00.exercise_1(n_frames=120, cache_dir=bench_cache)["worst_share"]
    assert sum(share) == pytest.approx(1.0) and np.argmax(share) == 2 and share[0] < share[1]


def test_00_more_variance_helps_the_distal_segments_most(bench_cache):
    gain = chapter00.exercise_2(n_frames=120, cache_dir=bench_cache)["gain_deg"]
    assert gain[2] > gain[0]


def test_00_a_hidden_segment_is_nan_and_the_others_are_estimated(bench_cache):
    r = chapter00.exercise_3(n_frames=120, cache_dir=bench_cache)
    assert r["hidden_segment"] == 3 and np.isnan(r["hidden_deg"][2]).all()
    _, H, E, train, test = chapter00._data(120, bench_cache)            # the frame the chapter shows
    est = ConfigurationEstimator.paper().fit(H[train], E[train])
    assert r["frame"] == readouts.typical_frame(est, H, E, test)[0]
    assert np.isfinite(np.array(r["hidden_deg"])[:2]).all()


# ---------------------------------------------------------------- chapter 01

def test_01_straight_distal_segments_inherit_the_proximal_bend():
    r = chapter01.exercise_1(bend_deg=60.0)
    np.testing.assert_allclose(r["euler_deg"], [[0, 60, 0]] * 3, atol=1e-9)


def test_01_in_the_standard_workspace_only_the_distal_targets_fold():
    f = chapter01.exercise_2(n=5000)["folded_fraction"]
    assert f[0] == 0 and f[1] <= f[2] and 0 < f[2] < 0.05


def test_01_the_integrated_tangent_is_the_tip_and_c5_has_the_wrong_z():
    r = chapter01.exercise_3(n=20)
    assert r["max_error_vs_tip_position_m"] < 1e-8 and r["max_error_vs_c5_xy_m"] < 1e-8
    assert r["c5_z_sign_flipped"]


# ---------------------------------------------------------------- chapter 02

def test_02_a_shaft_behind_the_robot_hides_nothing():
    r = chapter02.exercise_1()
    assert r["visible_with"][0] < r["visible_without"] == r["visible_with"][1]


def test_02_the_distal_segment_varies_most():
    r = chapter02.exercise_2()                      # the chapter's data set: 300 frames, masks only
    assert r["most_variable"] == 3 and r["least_variable"] == 1


def test_02_the_hand_projection_is_opencvs():
    assert chapter02.exercise_3()["max_difference_px"] < 1e-9


# ---------------------------------------------------------------- chapter 02b

def test_02b_twice_the_stiffness_a_little_less_than_half_the_error():
    assert 0.4 < chapter02b.exercise_1(n=8)["ratio"] < 0.5


def test_02b_a_straight_robot_does_not_sag():
    assert chapter02b.exercise_2()["max_error_deg"] < 1e-6


def test_02b_what_a_tip_load_adds_is_about_linear():
    r = chapter02b.exercise_3(n=8)
    assert all(1.8 < x < 2.6 for x in r["added_ratio"])


# ---------------------------------------------------------------- chapter 03

def test_03_the_number_of_clusters_barely_matters_down_to_one_background_cluster():
    r = chapter03.exercise_1(cluster_counts=(4, 5), n_frames=3)
    assert all(v > 0.9 for v in r[4] + r[5])


def test_03_a_dark_fit_frame_generalises_better_than_a_normal_one_to_dark_frames():
    r = chapter03.exercise_2(n_frames=3)
    assert min(r["fit dark, test normal"]) > min(r["fit normal, test dark"])
    assert np.mean(r["fit dark, test normal"]) < np.mean(r["fit normal, test normal"])


def test_03_half_coverage_lies_a_fraction_of_a_pixel_beyond_line_8():
    ext = chapter03.exercise_3()["extension_px"]
    assert ext["0.25"] > ext["0.5"] > ext["0.75"] and 0 < ext["0.5"] < 0.5


# ---------------------------------------------------------------- chapter 04

def test_04_coarser_bins_lower_the_percent_difference():
    pd = chapter04.exercise_1(n_bins=(30, 120, 240))["pd"]
    assert pd[0] < pd[1] < pd[2]


def test_04_noisy_edge_pixels_cost_more_than_a_noisy_centre():
    r = chapter04.exercise_2(noise_px=(0.5, 2.0), n_trials=30)
    assert all(p > c for p, c in zip(r["pd_pixel_noise"], r["pd_centre_noise"], strict=True))


def test_04_a_pixel_of_blur_is_a_turn_of_a_few_degrees():
    r = chapter04.exercise_3()
    assert r["blur_change"] > 0 and 0.5 < r["equivalent_turn_deg"] < 6


# ---------------------------------------------------------------- chapter 05 (a small data set)

@pytest.fixture(scope="module")
def small_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("cache")


def test_05_one_camera_needs_fewer_but_not_half_the_components(small_cache):
    r = chapter05.exercise_1(n_frames=120, cache_dir=small_cache)
    assert r["stereo"] / 2 < r["left"] <= r["stereo"]


def test_05_normalising_the_histograms_changes_the_neighbours_little(small_cache):
    r = chapter05.exercise_2(n_frames=120, cache_dir=small_cache)
    assert abs(r["normalised_deg"] - r["raw_deg"]) < 0.5 * r["raw_deg"]
    low, high = r["edge_pixels_p5_p95"]
    assert high > 1.5 * low                         # the counts the normalisation removes are far from constant


def test_05_the_distal_manifold_is_the_least_smooth(small_cache):
    per = chapter05.exercise_3(n_frames=120, cache_dir=small_cache)["per_segment_deg"]
    assert per[0] < per[1] < per[2]


# ---------------------------------------------------------------- chapter 06 (a small data set)

def test_06_heavy_smoothing_raises_the_error(small_cache):
    r = chapter06.exercise_1(smoothings=(0.0, 1000.0), n_frames=120, cache_dir=small_cache)
    assert r[1000.0]["overall"] > r[0.0]["overall"]


def test_06_less_training_data_costs_the_distal_segment_most(small_cache):
    r = chapter06.exercise_2(n_frames=120, cache_dir=small_cache)
    grow = np.array(r[0.1]["per_segment"]) - np.array(r[0.5]["per_segment"])
    assert r[0.1]["overall"] > r[0.5]["overall"] and np.argmax(grow) == 2


def test_06_the_gaussian_does_not_catch_the_thin_plate_spline(small_cache):
    r = chapter06.exercise_3(factors=(0.3, 1.0), n_frames=120, cache_dir=small_cache)
    assert min(r["gaussian"].values()) > r["thin_plate_spline"]


# ---------------------------------------------------------------- chapter 07 (small studies)

@pytest.fixture(scope="module")
def small_training_size():
    rng = np.random.default_rng(0)
    E = rng.uniform(-1.0, 1.0, (150, 3, 3))
    H = np.tanh(E @ rng.normal(size=(3, 12))) + 0.01 * rng.normal(size=(150, 3, 12))
    return {"training_size": experiments.training_size_study(H, E, (0.1, 0.3, 0.5, 0.7, 0.9), n_permutations=3,
                                                             progress=False)}


def test_07_the_power_law_fits_the_curve_and_has_a_floor_below_its_last_point(small_training_size):
    r = chapter07.exercise_1(small_training_size)
    err = small_training_size["training_size"]["median_error_deg"]
    assert r["p"] > 0 and r["floor_deg"] < err[-1] and r["largest_residual_deg"] < 0.2 * err[0]


def test_07_the_permutation_spread_is_the_std_of_the_runs(small_training_size):
    r = chapter07.exercise_3(small_training_size)
    assert len(r["per_permutation_deg"]) == 3
    assert r["std_deg"] == pytest.approx(np.std(r["per_permutation_deg"]))


def test_07_more_benchmark_frames_help_vision_on_physics_frames(tmp_path):
    r = chapter07.exercise_2(share=0.25, cache_dir=tmp_path, n_frames=150, physics_frames=80)
    assert r["none"][0] > r["share"][0] > r["all"][0]


@pytest.mark.parametrize("name", solutions.CHAPTERS)
def test_solution_modules_import(name):
    importlib.import_module(f"workbook.solutions.{name}")
