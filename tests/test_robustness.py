"""Tests of snakelab.experiments.robustness: the shifted frames, the per-frame outcomes, a small
study end to end, the targets and the study record."""

import json
import warnings

import numpy as np
import pytest

from snakelab.camera import StereoRig
from snakelab.dataset import make_dataset
from snakelab.estimation import ConfigurationEstimator
from snakelab.experiments import robustness as R
from snakelab.experiments import robustness_study
from snakelab.robot import Robot

ROBOT = Robot()
RIG = StereoRig.default()
OPTIONS = {"background": "bench", "noise_sigma": 3.0}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return make_dataset(36, 0, render_options=OPTIONS, cache_dir=tmp_path_factory.mktemp("cache"), n_jobs=1,
                        progress=False)


def test_frame_outcomes_count_wrong_and_flagged_frames():
    ref = np.zeros((4, 2, 3))
    est = ref.copy()
    est[0, 1, 0] = np.radians(11.0)   # moved 11 deg: wrong
    est[1, 0, 2] = np.radians(9.0)    # 9 deg: not wrong
    est[2, 1] = np.nan                # estimated on the clean twin, not here: flagged
    ref[3, 0] = np.nan                # not estimated on the clean twin either: nothing
    est[3, 0] = np.nan
    wrong, flagged = R.frame_outcomes(est, ref)
    assert wrong.tolist() == [True, False, False, False] and flagged.tolist() == [False, False, True, False]
    with pytest.raises(ValueError, match="one shape"):
        R.frame_outcomes(est[:2], ref)


def test_the_clean_twin_is_the_benchmark_frame(dataset):
    left, right = R.shifted_frame("none", None, dataset.robot, dataset.rig, dataset.shape(3), dataset.seed, 3,
                                  dataset.render_options)
    frame = dataset.frame(3)
    np.testing.assert_array_equal(left, frame.left)
    np.testing.assert_array_equal(right, frame.right)


@pytest.mark.parametrize("shift", sorted(R.SHIFTS))
def test_every_shift_changes_the_frame_reproducibly(dataset, shift):
    strength = R.SHIFTS[shift][1][-1]
    args = (dataset.robot, dataset.rig, dataset.shape(5), dataset.seed, 5, dataset.render_options)
    left, right = R.shifted_frame(shift, strength, *args)
    clean = dataset.frame(5)
    assert left.shape == clean.left.shape and left.dtype == np.uint8
    assert not np.array_equal(left, clean.left) and not np.array_equal(right, clean.right)
    again = R.shifted_frame(shift, strength, *args)
    np.testing.assert_array_equal(again[0], left)


def test_unknown_shifts_are_refused(dataset):
    with pytest.raises(ValueError, match="shift must be 'none' or one of"):
        R.shifted_frame("fog", 1.0, dataset.robot, dataset.rig, dataset.shape(0), 0, 0, {})
    with pytest.raises(ValueError, match="unknown shifts"):
        robustness_study(dataset, 20, 2, strengths={"fog": (1,)})
    with pytest.raises(ValueError, match="variants must be names from"):
        robustness_study(dataset, 20, 2, variants=["magic"])
    with pytest.raises(ValueError, match=r"n_train \(>= 20\) \+ n_test \(>= 1\) must fit"):
        robustness_study(dataset, 30, 10)


def test_a_randomized_frame_is_seeded_by_its_index(dataset):
    args = (dataset.robot, dataset.rig, dataset.shape(7), dataset.seed)
    a = R.randomized_frame(*args, 7, dataset.render_options)
    b = R.randomized_frame(*args, 7, dataset.render_options)
    c = R.randomized_frame(*args, 8, dataset.render_options)
    np.testing.assert_array_equal(a[0], b[0])
    assert not np.array_equal(a[0], c[0])


@pytest.fixture(scope="module")
def small_study(dataset):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return robustness_study(dataset, 30, 4, strengths={"near_marker": (1,), "brightness": (0.7, 1.3),
                                                           "rig_rotation": (1.0,)},
                                variants=["before", "remedies"], estimator=ConfigurationEstimator(n_components=5),
                                n_jobs=1, progress=False)


def test_a_small_study_has_every_number_per_shift_strength_and_variant(small_study):
    r = small_study
    assert r["variants"] == ["before", "remedies"] and (r["n_train"], r["n_test"]) == (30, 4)
    assert r["shifts"]["brightness"]["strengths"] == [0.7, 1.3]
    for v in r["variants"]:
        entry = r["shifts"]["brightness"][v]
        assert len(entry["overall"]) == 2 and np.asarray(entry["per_segment"]).shape == (2, 3)
        for key in ("silently_wrong", "flagged", "wrong_vs_truth"):
            assert all(0.0 <= x <= 1.0 for x in entry[key])
        assert r["clean"][v]["silently_wrong"] == 0.0 and r["clean"][v]["flagged"] == 0.0
    json.dumps(r)  # tidy: plain JSON
    # the remedies' purpose: a distractor of a marker's colour leaves the paper's labelling
    # wrong, the default pipeline right or flagged
    near = r["shifts"]["near_marker"]
    assert near["before"]["silently_wrong"][0] >= 0.5
    assert near["remedies"]["silently_wrong"][0] <= 0.25


def test_the_targets_are_read_from_the_result(small_study):
    t = small_study["targets"]
    assert set(t) == {"before", "remedies"}
    r = small_study
    b = r["shifts"]["brightness"]["remedies"]["overall"]
    assert t["remedies"]["brightness_error_ratio"] == pytest.approx(max(b) / r["clean"]["remedies"]["overall"])
    assert t["remedies"]["near_marker_silently_wrong"] == r["shifts"]["near_marker"]["remedies"]["silently_wrong"][0]
    fake = {"variants": ["x"], "clean": {"x": {"overall": 2.0}}, "shifts": {
        "brightness": {"strengths": [0.6, 0.7, 1.3], "x": {"overall": [9.0, 2.4, 2.6]}},
        "near_marker": {"strengths": [1, 2], "x": {"silently_wrong": [0.01, 0.5]}}}}
    got = R.check_targets(fake)["x"]
    assert got["brightness_error_ratio"] == 1.3 and got["near_marker_silently_wrong"] == 0.01
    assert np.isnan(got["rotation_error_ratio"]) and got["met"] is True  # 0.6 is outside 0.7-1.3
    fake["shifts"]["brightness"]["x"]["overall"][2] = 2.8
    assert R.check_targets(fake)["x"]["met"] is False


def test_the_study_record_summary_rows_and_figures(small_study, tmp_path):
    from snakelab import reproduce

    results = {"robustness": small_study}
    summary = R.STUDY.summary(results)
    assert summary["robustness_near_marker_wrong"]["remedies"] == \
        small_study["targets"]["remedies"]["near_marker_silently_wrong"]
    rows = R.STUDY.rows(summary)
    assert len(rows) == 4 and all(len(r) == 3 and all(isinstance(c, str) for c in r) for r in rows)
    assert rows[1][2].endswith("%")
    paths = reproduce.write_figures(results, tmp_path, [R.STUDY])
    assert [p.name for p in paths] == ["robustness-error.png", "robustness-wrong.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_the_study_runs_through_the_cache(dataset, tmp_path, monkeypatch):
    from snakelab import engine, studies

    calls = []

    def fake_study(ds, n_train, n_test, **kw):
        calls.append((n_train, n_test, kw["strengths"]))
        return {"ran": len(calls)}

    monkeypatch.setattr(R, "robustness_study", fake_study)
    ctx = studies.StudyContext(level="quick", seed=0, cache_dir=tmp_path, n_jobs=1, progress=False, dataset=dataset,
                               H=None, E=None, H_ref=None, E_ref=None, engine=engine.Engine(tmp_path, 1))
    out, _ = studies.run([R.STUDY], ctx, {})
    assert out == {"robustness": {"ran": 1}}
    assert calls[0][:2] == (R.LEVELS["quick"]["n_train"], R.LEVELS["quick"]["n_test"])
    assert studies.run([R.STUDY], ctx, {})[0] == out  # cached
    assert len(calls) == 1
    assert studies.get_study("robustness") is R.STUDY


def test_the_units_run_on_an_engine_and_a_warm_rerun_computes_none(dataset, tmp_path):
    from snakelab import engine

    kw = dict(strengths={"blur": (1.0,)}, variants=["before"], estimator=ConfigurationEstimator(n_components=5),
              progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cold = engine.Engine(tmp_path, 1)
        first = robustness_study(dataset, 30, 4, engine=cold, **kw)
        warm = engine.Engine(tmp_path, 1)
        again = robustness_study(dataset, 30, 4, engine=warm, **kw)
    assert [(r["label"], r["computed"]) for r in cold.records] == [("robustness-shift", True)] * 2  # clean + blur
    assert [r["computed"] for r in warm.records] == [False, False]
    assert json.dumps(first, sort_keys=True) == json.dumps(again, sort_keys=True)
    other = engine.Engine(tmp_path, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robustness_study(dataset, 31, 4, engine=other, **kw)  # other pipelines: other keys
    assert all(r["computed"] for r in other.records)
