"""A smoke run of the tracking study's main path on a tiny benchmark, and its study record."""

import dataclasses
import json
from types import MappingProxyType

import numpy as np
import pytest

from snakelab import experiments, reproduce, studies
from snakelab.engine import Engine
from snakelab.experiments import tracking as X
from snakelab.tracking import tracking_errors

TINY = MappingProxyType({"n_frames": 40, "n_train": 1, "n_test": 1, "speeds": (1.0, 4.0), "sweep_frames": 30,
                         "occlusion_frames": 6, "timing_frames": 3})


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cache")
    ds = experiments.benchmark_dataset(100, cache_dir=folder, n_jobs=1, progress=False)
    H = experiments.benchmark_features(ds, n_jobs=1, progress=False, cache_dir=folder)
    levels = MappingProxyType({**X.LEVELS, "tiny": TINY})
    mp = pytest.MonkeyPatch()
    mp.setattr(X, "LEVELS", levels)
    result = X.tracking_study(ds, H, ds.targets, "tiny", 0, n_jobs=1, cache_dir=folder)
    warm = Engine(folder, n_jobs=1)
    again = X.tracking_study(ds, H, ds.targets, "tiny", 0, cache_dir=folder, engine=warm)  # sequences cached
    on_two = X.tracking_study(ds, H, ds.targets, "tiny", 0, cache_dir=folder, engine=Engine(None, n_jobs=2))
    mp.undo()
    return result, again, folder, warm, on_two


def computed(r):
    """All but the timing, the one part that is measured; as JSON text (NaN == NaN)."""
    return json.dumps({k: v for k, v in r.items() if k != "timing"}, sort_keys=True)


def test_the_study_runs_its_main_path_and_is_deterministic(tiny_study):
    result, again, folder, warm, _ = tiny_study
    assert computed(result) == computed(again)
    assert len(warm.records) == 5 and not any(r["computed"] for r in warm.records)  # nothing re-rendered
    assert 0 < result["timing"]["filter_s_per_frame"] < result["timing"]["predict_s_per_frame"]
    assert set(result["methods"]) == {"per_frame", "filtered", "filtered_euler", "filtered_candidates", "smoothed"}
    for m in result["methods"].values():
        assert len(m["per_segment_p95_error_deg"]) == 3 and np.isfinite(m["median_error_deg"])
    occ = result["occlusion"]
    assert occ["measurement_missing_frames"] == TINY["occlusion_frames"]  # the pipeline saw it hidden
    assert occ["finite"]
    assert [r["speed_factor"] for r in result["speed_sweep"]] == [1.0, 4.0]
    assert len(list((folder / "units").glob("tracking-sequence-*.json"))) == 1 + 1 + 1 + 2  # one unit each


def test_the_same_seed_gives_the_same_bytes_on_one_worker_and_on_two(tiny_study):
    result, _, _, _, on_two = tiny_study  # on two workers, computed again (no unit cache)
    assert computed(on_two) == computed(result)


def test_the_study_record_summary_table_and_figures(tiny_study, tmp_path):
    result, *_ = tiny_study
    assert studies.get_study("tracking") is X.STUDY and not X.STUDY.plan
    summary = X.STUDY.summary({"tracking": result})["tracking"]
    for key in ("per_frame_median_error_deg", "filtered_median_error_deg", "per_frame_p95_error_deg",
                "filtered_p95_error_deg", "per_frame_jitter_deg", "filtered_jitter_deg", "lag_frames"):
        assert isinstance(summary[key], float)
    (row,) = X.STUDY.rows({"tracking": summary})
    assert row[0].startswith("tracking") and "->" in row[2]
    paths = reproduce.write_figures({"tracking": result}, tmp_path, chosen=[X.STUDY])
    assert [p.name for p in paths] == ["tracking-occlusion.png", "tracking-speed-sweep.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_the_study_is_keyed_by_its_level_sizes():
    ctx = studies.StudyContext("quick", 0, None, 1, False, dataset=None, H=None, E=None, H_ref=None, E_ref=None,
                               engine=None)
    assert X.STUDY.params(ctx) == {"levels": dict(X.LEVELS["quick"]), "holdout": X.HOLDOUT,
                                   "input_frames": X.INPUT_FRAMES}
    with pytest.raises(ValueError, match="level must be one of"):
        X.STUDY.params(dataclasses.replace(ctx, level="huge"))


def test_an_unknown_level_is_refused():
    with pytest.raises(ValueError, match="level must be one of"):
        X.occlusion_sequence("huge")


# ---------------------------------------------------------------- held-out motions and scene

HELDOUT_TINY = MappingProxyType({"n_train": 60, "n_frames": 30, "speeds": (1.0, 8.0), "kinds": ("stops",)})


@pytest.fixture(scope="module")
def heldout_tiny(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setattr(X, "HELDOUT_LEVELS", MappingProxyType({**X.HELDOUT_LEVELS, "tiny": HELDOUT_TINY}))
    result = X.heldout_motions_study("tiny", 0, cache_dir=tmp_path_factory.mktemp("heldout"))
    mp.undo()
    return result


def test_the_heldout_study_tracks_second_generator_motions_with_the_pipelines_own_tracker(heldout_tiny):
    r = heldout_tiny
    assert [(m["kind"], m["speed"]) for m in r["motions"]] == [("stops", 1.0), ("stops", 8.0), ("still", 1.0)]
    still = r["motions"][-1]
    assert still["max_speed_deg_s"] == 0.0
    fast, slow = r["motions"][1], r["motions"][0]
    assert fast["max_speed_deg_s"] == pytest.approx(8 * slow["max_speed_deg_s"], rel=0.05)
    for m in r["motions"]:
        for which in ("new", "old"):
            s = m[which]
            assert s["ratios"]["median_error_deg"] == pytest.approx(
                s["filtered"]["median_error_deg"] / s["per_frame"]["median_error_deg"])
        assert m["new"]["per_frame"] == m["old"]["per_frame"]  # the same per-frame estimates
        assert 0.0 <= m["fallback_fraction"] <= 1.0
    assert r["occlusion"]["measurement_missing_frames"] == 15 and r["occlusion"]["finite"]
    assert 0.0 < r["timing"]["filter_s_per_frame"] and 0.0 < r["timing"]["filter_overhead_fraction"]
    summary = X.STUDY.summary({"tracking": {**_fake_study_result(), "heldout": r}})["tracking"]["heldout"]
    assert summary["above_2x"]["n_motions"] == 1 and summary["up_to_2x"]["n_motions"] == 2
    assert summary["above_2x"]["worst_median_error_deg_ratio"] == fast["new"]["ratios"]["median_error_deg"]
    (row,) = X.STUDY.rows({"tracking": X.STUDY.summary({"tracking": {**_fake_study_result(), "heldout": r}})[
        "tracking"]})
    assert "held-out motions" in row[0] and "(2 + 1 motions)" in row[2] and row[2].startswith("<= 2x: median ")


def test_filtered_and_per_frame_are_compared_on_the_same_segment_frames():
    rng = np.random.default_rng(0)
    true = rng.uniform(-0.5, 0.5, (40, 2, 3))
    per_frame = true + np.radians(2.0) * rng.normal(size=true.shape)
    per_frame[10:20, 1] = np.nan                          # the estimator gives nothing here ...
    filtered = true + np.radians(1.0) * rng.normal(size=true.shape)
    filtered[10:20, 1] = true[10:20, 1] + np.radians(30.0)  # ... and the filter's prediction is far off
    s = X._pair_scores(per_frame, filtered, true)
    alike = filtered.copy()
    alike[10:20, 1] = np.nan
    assert s["filtered"]["median_error_deg"] == tracking_errors(alike, true)["median"]   # scored apart
    assert s["coasted"]["segment_frames"] == 10
    assert s["coasted"]["median_error_deg"] == pytest.approx(30.0, abs=1e-6)
    assert s["ratios"]["median_error_deg"] < 0.7


def _fake_study_result():
    """The keys of a tracking_study result the summary reads, with made-up values (not scores)."""
    m = {"median_error_deg": 1.0, "p95_error_deg": 2.0, "jitter_deg": 0.5, "lag_frames": 0.0,
         "added_lag_frames": 0.0, "per_segment_p95_error_deg": [2.0], "lag1_autocorrelation": [0.5]}
    return {"methods": {"per_frame": m, "filtered": m},
            "occlusion": {"median_error_deg": 1.0, "recovery_frames": 0, "growth_deg_per_frame": 0.0},
            "timing": {"filter_overhead_fraction": 0.01}}
