"""Tests of snakelab.reproduce's plumbing: cached study results that are checked on load,
timings returned rather than kept in the module, refused output folders."""

import json

import numpy as np
import pytest

from snakelab import cache, experiments, reproduce


def _run_counter():
    calls = []

    def run():
        calls.append(1)
        return {"median_error_deg": np.float64(2.5), "per_segment": np.array([1.0, 2.0, 3.0])}

    return run, calls


def _stored(tmp_path):
    (path,) = (tmp_path / "experiments").glob("demo-*.json")
    return path, json.loads(path.read_text())


def test_an_edited_study_result_behind_an_intact_manifest_is_reported_and_recomputed(tmp_path):
    run, calls = _run_counter()
    first = reproduce.cached_study("demo", {"p": 1}, run, tmp_path)
    path, stored = _stored(tmp_path)
    stored["result"]["median_error_deg"] = 0.1  # a better number, typed in by hand
    path.write_text(json.dumps(stored))
    with pytest.warns(cache.CacheCorruptWarning, match="does not match the digest stored with it"):
        again = reproduce.cached_study("demo", {"p": 1}, run, tmp_path)
    assert again == first and len(calls) == 2
    assert reproduce.cached_study("demo", {"p": 1}, run, tmp_path) == first and len(calls) == 2


def test_a_result_without_a_digest_is_recomputed(tmp_path):
    run, calls = _run_counter()
    reproduce.cached_study("demo", {"p": 1}, run, tmp_path)
    path, stored = _stored(tmp_path)
    del stored["digest"]  # a file of an older snakelab
    path.write_text(json.dumps(stored))
    with pytest.warns(cache.CacheCorruptWarning):
        reproduce.cached_study("demo", {"p": 1}, run, tmp_path)
    assert len(calls) == 2


def test_timings_go_to_the_callers_dict_not_to_module_state(tmp_path):
    run, _ = _run_counter()
    spent = {}
    reproduce.cached_study("demo", {"p": 1}, run, tmp_path, spent)
    assert list(spent) == ["demo"] and spent["demo"] >= 0
    again = {}
    reproduce.cached_study("demo", {"p": 1}, run, tmp_path, again)
    assert again == {}  # loaded, nothing computed
    assert not hasattr(reproduce, "_TIMINGS")


def test_a_read_only_constant_in_a_manifest_is_stored_and_keyed_like_its_dict(tmp_path):
    run, calls = _run_counter()
    reproduce.cached_study("demo", {"physics": experiments.PHYSICS_BENCHMARK}, run, tmp_path)
    _, stored = _stored(tmp_path)
    plain = {"n_frames": 1000, "seed": 1, "physics_options": {"tip_load": 0.1}}
    assert stored["manifest"]["physics"] == plain
    reproduce.cached_study("demo", {"physics": plain}, run, tmp_path)
    assert len(calls) == 1  # the same cache entry: loaded, not recomputed


def test_levels_are_read_only():
    with pytest.raises(TypeError):
        reproduce.LEVELS["quick"]["n_frames"] = 10


@pytest.mark.parametrize("out_dir", ["", "  "])
def test_an_empty_output_folder_is_refused_before_any_work(tmp_path, monkeypatch, out_dir):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match="out_dir must be a folder path, got an empty string"):
        reproduce.reproduce("quick", out_dir=out_dir, cache_dir=tmp_path / "cache")
    assert not list(tmp_path.iterdir())


# ---------------------------------------------------------------- the section protocol

def _fake_section(monkeypatch, name="physics"):
    """A module with the section protocol standing in for snakelab.experiments.<name> (a real
    file, so that its code digest exists)."""
    import sys
    import types

    mod = types.ModuleType(f"snakelab.experiments.{name}")
    calls = []

    def reproduce_section(ctx):
        calls.append(ctx)
        return {"fake": ctx.cached("fake", {"p": 1}, lambda: {"value": float(ctx.H.sum())})}

    mod.reproduce_section = reproduce_section
    mod.reproduce_summary = lambda results: {"fake_value": results["fake"]["value"]}
    mod.reproduce_table_rows = lambda summary: [("fake value", "-", f"{summary['fake_value']:.1f}")]
    mod.reproduce_figures = lambda results, out_dir: []
    monkeypatch.setitem(sys.modules, mod.__name__, mod)
    return calls


def test_a_section_runs_with_the_benchmark_and_caches_under_its_own_code(tmp_path, monkeypatch):
    calls = _fake_section(monkeypatch)
    H, E = np.ones((2, 3, 4)), np.zeros((2, 3, 3))
    timings = {}
    kw = dict(level="quick", seed=0, cache_dir=tmp_path, n_jobs=1, progress=False, dataset=None, H=H, E=E)
    out = reproduce._run_sections(("physics",), {"dataset": "key"}, timings, **kw)
    assert out == {"fake": {"value": 24.0}} and list(timings) == ["fake"]
    assert calls[0].level == "quick" and calls[0].H is H
    (path,) = (tmp_path / "experiments").glob("fake-*.json")
    stored = json.loads(path.read_text())["manifest"]
    assert stored["dataset"] == "key" and stored["p"] == 1
    assert "experiments.physics" in stored["code"]  # the section's own source is in the key
    # a second run loads the cached result: no new timing
    timings.clear()
    assert reproduce._run_sections(("physics",), {"dataset": "key"}, timings, **kw) == out
    assert timings == {}


def test_extra_code_changes_the_cache_key(tmp_path):
    reproduce.cached_study("k", {"p": 1}, lambda: {"x": 1.0}, tmp_path)
    reproduce.cached_study("k", {"p": 1}, lambda: {"x": 1.0}, tmp_path, extra_code=("kinematics",))
    assert reproduce.cached_study("k", {"p": 1}, lambda: {"x": 2.0}, tmp_path) == {"x": 1.0}
    assert len(list((tmp_path / "experiments").glob("k-*.json"))) == 2


def test_two_sections_may_not_return_the_same_study(tmp_path, monkeypatch):
    _fake_section(monkeypatch, "paper")
    _fake_section(monkeypatch, "physics")
    kw = dict(level="quick", seed=0, cache_dir=tmp_path, n_jobs=1, progress=False, dataset=None,
              H=np.ones((1, 1, 1)), E=np.zeros((1, 1, 3)))
    with pytest.raises(ValueError, match="study names must be unique"):
        reproduce._run_sections(("paper", "physics"), {}, {}, **kw)
