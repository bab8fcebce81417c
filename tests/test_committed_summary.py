"""The committed copy of a full ``make reproduce`` (``notebooks/data/reproduce-summary.json``) is what reproduce writes.

Chapters 00 and 06-08 show the paper-scale studies from it when a clone has no ``results/``
(``reproduce.load_full_results``). The file must be a ``summary.json`` exactly as
``reproduce.reproduce`` writes it at the full level: the summary's keys beside ``studies``
and ``meta``, every registered study present, and its summary figures the ones
``reproduce.summarize`` computes from those studies with today's code (a summary edited by
hand, or left behind by a change of a study's summary, fails).
"""

import json

import pytest

from snakelab import reproduce, studies
from workbook import COMMITTED_SUMMARY

pytestmark = pytest.mark.skipif(not COMMITTED_SUMMARY.is_file(), reason="no committed summary")


@pytest.fixture(scope="module")
def stored():
    return json.loads(COMMITTED_SUMMARY.read_text())


def test_it_is_a_full_level_summary_json_with_every_study(stored):
    assert stored["meta"]["level"] == "full"
    assert stored["meta"]["n_frames"] == reproduce.LEVELS["full"]["n_frames"]
    assert set(stored["studies"]) == set(studies.study_names())
    # the keys reproduce() adds to the summary after the studies ran
    assert {"wall_time_s", "peak_rss_mb", "units", "seconds"} <= set(stored)
    assert set(reproduce.SUMMARY_KEYS) <= set(stored)


def test_its_summary_is_what_reproduce_computes_from_its_studies(stored):
    results = {**stored["studies"], "_meta": stored["meta"]}
    recomputed = json.loads(json.dumps(reproduce.summarize(results, stored["wall_time_s"]), default=float))
    top = {k: v for k, v in stored.items() if k not in ("studies", "meta", "peak_rss_mb", "units", "seconds")}
    assert set(top) == set(recomputed)
    for key, value in recomputed.items():
        assert _close(top[key], value), key


def _close(a, b) -> bool:
    """Equal, numbers to 1e-9 relative (NaN equal to NaN), through nested lists and dicts."""
    if isinstance(b, dict):
        return isinstance(a, dict) and set(a) == set(b) and all(_close(a[k], b[k]) for k in b)
    if isinstance(b, (list, tuple)):
        return (isinstance(a, (list, tuple)) and len(a) == len(b)
                and all(_close(x, y) for x, y in zip(a, b, strict=True)))
    if isinstance(b, float) or isinstance(a, float):
        return a == pytest.approx(b, rel=1e-9, nan_ok=True)
    return a == b


def test_load_full_results_prefers_local_results_and_falls_back_to_the_committed_copy(tmp_path, stored):
    results, source = reproduce.load_full_results(tmp_path / "no-results", COMMITTED_SUMMARY)
    assert results["_meta"] == stored["meta"] and "committed" in source
    assert set(results) - {"_meta"} == set(stored["studies"])
    local = tmp_path / "results"
    local.mkdir()
    (local / "summary.json").write_text(json.dumps({"studies": {"x": 1}, "meta": {"level": "full"}}))
    results, source = reproduce.load_full_results(local, COMMITTED_SUMMARY)
    assert results == {"x": 1, "_meta": {"level": "full"}} and "this machine" in source
    (local / "summary.json").write_text(json.dumps({"studies": {"x": 1}, "meta": {"level": "quick"}}))
    results, source = reproduce.load_full_results(local, COMMITTED_SUMMARY)   # a quick run is not shown as full
    assert "committed" in source


def test_load_full_results_without_either_file_says_so(tmp_path):
    assert reproduce.load_full_results(tmp_path, tmp_path / "missing.json") == (
        None, "no full-scale results: run `make reproduce`")
