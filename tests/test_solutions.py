"""Every exercise's solution runs and shows what its docstring explains (snakelab.solutions)."""

import importlib

import numpy as np
import pytest

from snakelab import solutions
from snakelab.solutions import chapter01, chapter02, chapter02b, chapter03, chapter04


def test_every_chapter_has_a_solution_module_with_two_or_three_exercises():
    for name in solutions.CHAPTERS:
        module = importlib.import_module(f"snakelab.solutions.{name}")
        exercises = [n for n in module.__all__ if n.startswith("exercise_")]
        assert 2 <= len(exercises) <= 3, name
        assert all(getattr(module, n).__doc__ for n in exercises)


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
    r = chapter02.exercise_2(n_frames=60)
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


@pytest.mark.parametrize("name", solutions.CHAPTERS)
def test_solution_modules_import(name):
    importlib.import_module(f"snakelab.solutions.{name}")
