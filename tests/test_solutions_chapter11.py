"""Chapter 11's exercise solutions run and show what their docstrings explain (small sizes)."""

import numpy as np

from workbook.solutions import chapter11


def test_11_a_prior_of_the_learned_error_beats_none_on_the_narrow_rig():
    r = chapter11.exercise_1(prior_sigmas=(None, 0.01), n_frames=6)
    none, middle = np.array(r["refined_deg"])
    assert middle.mean() < none.mean() and middle[2] < r["start_deg"][2]


def test_11_a_wide_rig_refines_from_the_outline_alone():
    r = chapter11.exercise_2(baselines=(0.07, 0.2), n_frames=6)
    narrow, wide = np.array(r["refined_deg"])
    assert wide.mean() < narrow.mean() and wide[2] < narrow[2]
