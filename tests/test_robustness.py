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
    assert not np.array_equal(left, clean.left)
    if shift in ("distractor_one_camera", "camera_rotation"):  # the right camera sees what it saw
        np.testing.assert_array_equal(right, clean.right)
    else:
        assert not np.array_equal(right, clean.right)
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
                                                           "rig_rotation": (1.0,), "distractor_gap": (0, 50),
                                                           "out_of_frame": (0.25,)},
                                variants=["default", "paper's preset", "before", "remedies"],
                                estimator=ConfigurationEstimator(n_components=5), n_jobs=1, progress=False)


def test_a_small_study_has_every_number_per_shift_strength_and_variant(small_study):
    r = small_study
    assert r["variants"] == ["default", "paper's preset", "before", "remedies"]
    assert (r["n_train"], r["n_test"]) == (30, 4)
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
    assert set(t) == {"default", "paper's preset", "before", "remedies"}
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
    # per variant the clean error, then one row per family the study ran (the image, the scene,
    # distractors, the rig), the default and the paper's preset first
    assert len(rows) == 4 * 5 and all(len(r) == 3 and all(isinstance(c, str) for c in r) for r in rows)
    assert rows[0][0] == "robustness [default]: clean error" and rows[5][0].startswith("robustness [paper's preset]")
    fam = summary["robustness_families"]["default"]
    assert list(fam) == ["the image", "the scene", "distractors", "the rig"]
    n = small_study["n_test"]
    gap = small_study["shifts"]["distractor_gap"]["default"]["silently_wrong"]
    assert fam["distractors"]["silently_wrong"] == round(max(gap) * n)
    assert f"{fam['distractors']['silently_wrong']} of {n}" in rows[3][2]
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


def test_the_family_summary_takes_each_familys_worst_setting():
    fake = {"variants": ["x"], "n_test": 40, "clean": {"x": {"overall": 2.0}}, "shifts": {
        "blur": {"strengths": [0.5, 2.0], "x": {"overall": [2.2, 5.0], "silently_wrong": [0.0, 0.05],
                                                 "flagged": [0.1, 0.025]}},
        "jpeg": {"strengths": [30], "x": {"overall": [3.0], "silently_wrong": [0.1], "flagged": [0.0]}}}}
    got = R.family_summary(fake)["x"]
    assert list(got) == ["the image"]
    f = got["the image"]
    assert f["error_ratio"] == 2.5 and f["ratio_setting"] == "blur 2.0"
    assert (f["silently_wrong"], f["silently_wrong_setting"]) == (4, "jpeg 30")
    assert (f["flagged"], f["flagged_setting"], f["n"]) == (4, "blur 0.5", 40)


def test_marker_distractors_stand_where_they_are_asked(dataset):
    shape = dataset.shape(4)
    rig, robot = dataset.rig, dataset.robot
    for gap in (0.0, 30.0):
        objects = R.marker_distractors(3, robot, rig, shape, size=12.0, gap=gap, count=2)
        assert len(objects) == 2
        disks = rig.left.project(shape.disk_centers.reshape(-1, 3))
        for d in objects:
            uv = rig.left.project(d.center)
            px_per_m = rig.left.K[0, 0] / float(rig.left.depth(d.center))
            assert 2 * d.radius * px_per_m == pytest.approx(12.0, rel=1e-6)
            # the nearest disk centre lies a disk radius, the gap and the object's radius away
            nearest = np.min(np.linalg.norm(disks - uv, axis=1))
            assert nearest <= (robot.disk_radius + d.radius) * px_per_m + gap + 1.0
            assert d.color in [tuple(int(c) for c in col) for col in robot.colors]   # distance 0: a marker's colour
    far = R.marker_distractors(3, robot, rig, shape, color_distance=40.0)[0]
    assert far.color not in [tuple(int(c) for c in col) for col in robot.colors]


def test_bad_distractor_and_out_of_frame_settings_are_named(dataset):
    args = (0, dataset.robot, dataset.rig, dataset.shape(0))
    with pytest.raises(ValueError, match="size"):
        R.marker_distractors(*args, size=0.0)
    with pytest.raises(ValueError, match="gap"):
        R.marker_distractors(*args, gap=-1.0)
    with pytest.raises(ValueError, match="color_distance"):
        R.marker_distractors(*args, color_distance=500.0)
    with pytest.raises(ValueError, match="count"):
        R.marker_distractors(*args, count=0)
    with pytest.raises(ValueError, match=r"out_of_frame strength must lie in \(0, 1\)"):
        R.shifted_frame("out_of_frame", 1.5, dataset.robot, dataset.rig, dataset.shape(0), 0, 0, {})


def test_the_rig_shifts_move_the_image_as_the_camera_model_says(dataset):
    shape, rig = dataset.shape(2), dataset.rig
    pts = shape.disk_centers.reshape(-1, 3)
    focal = R._intrinsics_changed(rig, focal=1.02)
    K = rig.left.K
    uv, uv2 = rig.left.project(pts), focal.left.project(pts)
    np.testing.assert_allclose(uv2 - K[:2, 2], 1.02 * (uv - K[:2, 2]), rtol=1e-9, atol=1e-9)
    moved = R._intrinsics_changed(rig, shift=(3.0, -2.0))
    np.testing.assert_allclose(moved.right.project(pts), rig.right.project(pts) + [3.0, -2.0], atol=1e-9)
    # the left camera alone turned about its centre: the right one is unchanged, the left one's
    # view of a point far away turns by the angle
    from scipy.spatial.transform import Rotation

    turned = R._turned_left_camera(rig, [0.0, 0.0, np.radians(1.0)])
    assert turned.right is rig.right
    np.testing.assert_allclose(turned.left.center, rig.left.center, atol=1e-12)
    rel = Rotation.from_matrix(turned.left.R @ rig.left.R.T)
    assert np.degrees(rel.magnitude()) == pytest.approx(1.0)
    # out of frame: the asked share of the robot's extent lies past the border
    out = R._intrinsics_changed(rig, shift=R._out_of_frame_shift(rig, shape, 0.25))
    uv = out.left.project(pts)
    W, H = rig.image_size
    outside = (uv[:, 0] < -0.5) | (uv[:, 0] > W - 0.5) | (uv[:, 1] < -0.5) | (uv[:, 1] > H - 0.5)
    assert 0.1 < outside.mean() < 0.5
