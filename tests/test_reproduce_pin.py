"""``reproduce --quick`` is pinned: its ``summary.json`` (timings aside) and its printed table
equal the ones recorded from the code before the studies were restructured."""

import json
from pathlib import Path

from snakelab.engine import without_timings

FIXTURES = Path(__file__).parent / "fixtures"


def printed_table(stdout: str) -> str:
    """The table "paper vs snakelab" as ``reproduce`` prints it (what comes before the timings)."""
    return stdout.split("\ncomputed this run:")[0].rstrip("\n")


def test_the_quick_summary_is_the_recorded_one(quick_reproduction):
    root, _ = quick_reproduction
    summary = json.loads((root / "results" / "summary.json").read_text())
    recorded = json.loads((FIXTURES / "reproduce_quick_summary.json").read_text())
    ours = without_timings(summary)
    assert sorted(ours) == sorted(recorded)
    for key in recorded:  # one key at a time, so a failure names the study that moved
        assert ours[key] == recorded[key], key


def test_the_quick_table_is_the_recorded_one(quick_reproduction):
    _, run = quick_reproduction
    assert printed_table(run.stdout) == (FIXTURES / "reproduce_quick_table.txt").read_text().rstrip("\n")
