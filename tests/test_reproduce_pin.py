"""``reproduce --quick`` is pinned: its ``summary.json`` (timings aside) and its printed table
equal the ones recorded from the code before the studies were restructured.

Since then two studies were added, ``estimators`` (every registered estimator on one split, one
table row each) and ``refinement`` (the default and the paper's estimator, learned and refined
with a calibrated rig): their summary keys, their results and their rows, appended after the
recorded ones, are all that may differ; and ``error_summary`` gained the coverage of its estimates
(``ADDED_MEASURES``), keys beside the recorded ones in every study's errors. The tracking
study's keys and row are recorded from the code of the tracker that watches its motion
model, with the held-out motions its row reports (``tests/fixtures``, written from a
``reproduce --quick`` run)."""

import json
from pathlib import Path

from snakelab.engine import without_timings

FIXTURES = Path(__file__).parent / "fixtures"
ADDED = ("estimators", "refinement")
"""Studies (and their summary keys) added after the recording."""
ADDED_MEASURES = ("coverage", "per_segment_coverage")
"""Keys of ``metrics.error_summary`` added after the recording."""


def without_added_measures(value):
    """``value`` with the ``ADDED_MEASURES`` keys left out of every dict inside it."""
    if isinstance(value, dict):
        return {k: without_added_measures(v) for k, v in value.items() if k not in ADDED_MEASURES}
    if isinstance(value, list):
        return [without_added_measures(v) for v in value]
    return value


def printed_table(stdout: str) -> str:
    """The table "paper vs snakelab" as ``reproduce`` prints it (what comes before the timings)."""
    return stdout.split("\ncomputed this run:")[0].rstrip("\n")


def test_the_quick_summary_is_the_recorded_one(quick_reproduction):
    root, _ = quick_reproduction
    summary = json.loads((root / "results" / "summary.json").read_text())
    recorded = json.loads((FIXTURES / "reproduce_quick_summary.json").read_text())
    ours = without_added_measures(without_timings(summary))
    assert sorted(ours) == sorted([*recorded, *ADDED])
    assert sorted(ours["studies"]) == sorted([*recorded["studies"], *ADDED])
    for key in recorded:  # one key at a time, so a failure names the study that moved
        if key != "studies":
            assert ours[key] == recorded[key], key
    for name in recorded["studies"]:
        assert ours["studies"][name] == recorded["studies"][name], name


def test_the_quick_table_is_the_recorded_one(quick_reproduction):
    _, run = quick_reproduction
    recorded = (FIXTURES / "reproduce_quick_table.txt").read_text().rstrip("\n").splitlines()
    ours = printed_table(run.stdout).splitlines()
    assert ours[:len(recorded)] == recorded
    added = ours[len(recorded):]
    estimators = [line for line in added if line.startswith("estimator ")]  # the paper's and the cascade
    refined = [line for line in added if line.startswith("refinement: ")]  # each of the two learned and refined
    assert len(estimators) == 2 and len(refined) == 4 and len(added) == 6
