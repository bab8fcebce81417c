"""workbook.prose_check: numbers quoted in a chapter's prose must be printed by that chapter.

The last tests replay chapters as they were before the check existed (their markdown and text
outputs, ``fixtures/chapters-before-prose-check/``) and show that the check finds the defects
they hold: a number with a unit that no output prints, and a segment named by an ordinal."""

import json
from pathlib import Path

import pytest

from workbook.prose_check import comparisons, contradictions, numbering_problems, quantities, unbacked

FIXTURES = Path(__file__).parent / "fixtures" / "chapters-before-prose-check"


def _nb(markdown, *outputs, code=""):
    cells = [{"cell_type": "markdown", "source": markdown}]
    cells.append({"cell_type": "code", "source": code,
                  "outputs": [{"output_type": "stream", "name": "stdout", "text": t} for t in outputs]})
    return {"cells": cells}


def _texts(text):
    return [q.text for q in quantities(text)]


def test_quantities_are_numbers_with_units_and_ranges_give_both_ends():
    qs = quantities("errors of 1.39-1.56 deg, 15 to 20 px, 80-85 %, 3483 frames and a 12-dimensional space")
    assert [(q.value, q.family) for q in qs] == [(1.39, "angle"), (1.56, "angle"), (15, "pixel"), (20, "pixel"),
                                                 (80, "percent"), (85, "percent"), (3483, "frames"), (12, "dims")]
    assert [q.decimals for q in qs[:2]] == [2, 2]


def test_equations_sections_figures_math_code_and_references_are_not_quantities():
    text = ("Eq. (18) and eqs. 6-9, Fig. 7, Sec. V-C, chapter 04, segment 3; $\\sigma = 2$ bins; "
            "`n_components=0.95`; 640 × 480 pixels? no: 640 x 480.\n\n## References\n\n1.5 deg in a paper title")
    assert _texts(text) == ["480 pixels"]


def test_number_words_count_for_measures_only_and_degrees_of_freedom_are_not_angles():
    assert _texts("about ten degrees, half a pixel, one frame, two views, three degrees of freedom") == [
        "ten degrees", "half a pixel"]


def test_size_words_are_claims_about_printed_sizes():
    (q,) = quantities("the table is already in the gigabyte range")
    assert q.family == "magnitude" and q.value == 1e9
    claim = "The table is already in the gigabyte range."
    assert _texts(claim) == ["gigabyte"]
    assert [x.text for x in unbacked(_nb(claim, "table: 0.24 GB"))] == ["gigabyte"]
    assert unbacked(_nb(claim, "table: 3.5 GB")) == []
    assert [x.text for x in unbacked(_nb(claim, "table: 240 MiB"))] == ["gigabyte"]
    assert unbacked(_nb("The table takes well under a megabyte.", "table: 0.2 MiB")) == []
    assert [x.text for x in unbacked(_nb("The table takes well under a megabyte.", "table: 3 MB"))] == ["megabyte"]
    assert unbacked(_nb("It needs over a terabyte.", "table: 996503.1 MiB")) == []


def test_a_printed_value_backs_a_quantity_at_the_prose_precision_and_of_the_same_kind():
    assert unbacked(_nb("The error is 1.4 deg.", "median error 1.44 deg")) == []
    assert [q.text for q in unbacked(_nb("The error is 1.4 deg.", "median error 1.46 deg"))] == ["1.4 deg"]
    # a number printed with another unit does not back it
    assert [q.text for q in unbacked(_nb("at 10°", "10 % training: 2.1 deg"))] == ["10°"]
    # a bare number backs it when its line or its output's header shows the unit
    assert unbacked(_nb("segment 2 errs by 2.4 deg", "median error [deg]\n0.7  2.4  4.2")) == []
    assert [q.text for q in unbacked(_nb("segment 2 errs by 2.4 deg", "visible pixels\n0.7  2.4"))] == ["2.4 deg"]


def test_code_literals_back_the_settings_a_chapter_chooses_but_not_figure_plumbing():
    assert unbacked(_nb("a 0.2 N tip load", code="settle(robot, c, tip_load=0.2)")) == []
    assert [q.text for q in unbacked(_nb("about 9 deg", code="fig = plt.figure(figsize=(9, 4))"))] == ["9 deg"]
    assert [q.text for q in unbacked(_nb("5.2 %/px", code='print(f"{x:5.2f}")'))] == ["5.2 %/px"]


def test_given_quantities_are_accepted_as_written():
    assert unbacked(_nb("steel has E = 200 GPa"), given=["200 GPa"]) == []


def test_ordinal_segment_names_and_segment_zero_are_numbering_problems():
    assert numbering_problems(_nb("Segment 2 is in the middle.", "segment 1: 0.7 deg")) == []
    assert len(numbering_problems(_nb("The first segment bends.", "seg 0: 0.7"))) == 2


# ---------------------------------------------------------------- sentences that compare two quantities

HOLD = [
    ("Gravity alone costs 0.97 deg, more than the 0.5 deg of the trackers.", "larger"),
    ("Segment 3 errs by 4.61 deg, larger than segment 1 with 0.81 deg.", "larger"),
    ("The error falls from 2.2 deg to 1.4 deg with more data.", "larger"),
    ("The error grows from 1.4 deg to 2.2 deg with less data.", "smaller"),
    ("Sub-bin votes give 7.1 %, the same as the 7.1 % of the default.", "same"),
    ("The rounded 1.4 deg is the same as 1.43 deg.", "same"),
    ("A settle takes 20.6 ms, well under the 50 ms budget.", "smaller"),
    ("The 50 ms budget is met: a settle takes 20.6 ms.", "met"),
    ("The budget of 174 frames/s is not met: two processes give 78 frames/s.", "not met"),
    ("The target of at most 2 % is not met: 2.5 % of the frames are silently wrong.", "not met"),
    ("The target of at least 30 frames/s is met with 39 frames/s.", "met"),
]

FAIL = [
    ("Blur costs 0.05 deg, more than the 0.06 deg of noise.", "larger"),
    ("Segment 1 errs by 0.81 deg, larger than segment 3 with 4.61 deg.", "larger"),
    ("K-means gives 2.39 deg, lower than the 2.23 deg of exact masks.", "smaller"),
    ("The error falls from 1.4 deg to 2.2 deg.", "larger"),
    ("Sub-bin votes give 7.1 %, the same as the 9.6 % of the default.", "same"),
    ("The 50 ms budget is met: a settle takes 60.2 ms.", "met"),
    ("The target of at most 2 % is met: 2.5 % of the frames are silently wrong.", "met"),
    ("The budget of 174 frames/s is met: two processes give 78 frames/s.", "met"),
    ("The 50 ms budget is not met: a settle takes 20.6 ms.", "not met"),
]


@pytest.mark.parametrize("sentence, kind", HOLD)
def test_comparison_sentences_that_agree_with_their_numbers_pass(sentence, kind):
    (c,) = comparisons(sentence)
    assert c.kind == kind and c.holds()
    assert contradictions(_nb(sentence)) == []


@pytest.mark.parametrize("sentence, kind", FAIL)
def test_comparison_sentences_that_their_numbers_contradict_fail(sentence, kind):
    (c,) = comparisons(sentence)
    assert c.kind == kind and not c.holds()
    assert contradictions(_nb(sentence)) == [c]


def test_unreadable_or_unlike_comparisons_are_left_out():
    assert comparisons("The error is not larger than 2 deg at 1 deg of turn.") == []   # a negation
    assert comparisons("It costs 0.97 deg, more than 20 configurations show.") == []    # two kinds of unit
    assert comparisons("Pooling costs 0.43 deg, and absolute targets with the same context 0.40 deg.") == []
    assert comparisons("A budget of 50 ms and a target of 2 ms are met.") == []          # which one is measured?


def test_a_comparison_is_checked_against_the_printed_numbers():
    claim = "The default is met: it runs at 39 frames/s against a budget of 174 frames/s."
    nb = _nb(claim, "measured 39 frames/s, budget 174 frames/s")
    assert unbacked(nb) == [] and [c.kind for c in contradictions(nb)] == ["met"]     # printed, but contradicted
    fixed = _nb(claim.replace("is met", "is not met"), "measured 39 frames/s, budget 174 frames/s")
    assert unbacked(fixed) == [] and contradictions(fixed) == []
    typed = _nb(claim.replace("is met", "is not met"), "measured 41 frames/s")
    assert [q.text for q in unbacked(typed)] == ["39 frames/s", "174 frames/s"]         # numbers no output prints


# ---------------------------------------------------------------- defects of chapters written before the check

def _before(name):
    return json.loads((FIXTURES / f"{name}.json").read_text())


def _flagged(name):
    return [q.text for q in unbacked(_before(name))]


@pytest.mark.parametrize("name, defect", [
    ("04-descriptors", "15°"),                 # HoG above the radial histogram "once the turn exceeds about 15 deg"
    ("06-rbf-estimation", "1.393 deg"),        # one split of the benchmark script, not printed here
    ("06-rbf-estimation", "1.6 times"),        # a ratio typed into the prose
    ("07-paper-experiments", "12-dimensional"),  # the printed level keeps 11
    ("07-paper-experiments", "400 trials"),    # "... we do the same" where 2 views x 100 trials ran
    ("07-paper-experiments", "gigabyte"),      # the figure shows about 0.24 GB
])
def test_the_check_finds_the_unprinted_numbers_of_the_old_chapters(name, defect):
    assert defect in _flagged(name)


def test_the_numbering_check_finds_the_second_segment_of_chapter_02b():
    problems = numbering_problems(_before("02b-physics-perturbed-shapes"))
    assert "prose says 'second segment': write 'segment N' (1 = proximal)" in problems
