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
