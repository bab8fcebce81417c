"""Tests of snakelab.experiments.beyond: the studies past the paper on a small rendered set."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from snakelab import kinematics
from snakelab.estimation import ConfigurationEstimator
from snakelab.experiments import beyond as B
from snakelab.experiments.common import benchmark_dataset
from snakelab.metrics import median_error_per_segment_deg
from snakelab.robot import Robot


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    cache = tmp_path_factory.mktemp("beyond")
    ds = benchmark_dataset(120, cache_dir=cache, n_jobs=1, progress=False)
    H, E, G = B.beyond_data(ds, cache_dir=cache, n_jobs=1, progress=False)
    return ds, H, E, G, cache


def test_the_standard_split_is_half_and_disjoint():
    train, test = B.standard_split(101, seed=3)
    assert len(train) == 50 and not set(train) & set(test) and len(set(train) | set(test)) == 101
    np.testing.assert_array_equal(B.standard_split(101, seed=3)[0], train)


@given(st.floats(-np.pi + 1e-3, np.pi - 1e-3), st.floats(0.05, 2.5), st.floats(-3.0, 3.0))
def test_twist_reads_the_rotation_about_the_own_axis(tau, phi, delta):
    M = kinematics.segment_rotation(np.array([np.pi / 2 - phi]), np.array([delta]))
    assert abs(B._twist(M)[0]) < 1e-9                                   # a minimal frame: no twist
    twisted = M @ kinematics.rot_z(np.array([tau]))
    assert B._twist(twisted)[0] == pytest.approx(tau, abs=1e-9)


def test_the_twist_floor_is_zero_for_segment_2_and_not_for_segment_3():
    r = B.twist_floor(6000, n_query=400)
    assert r["floor_geodesic_deg"][1] < 1e-9 and r["median_abs_twist_deg"][1] < 1e-9
    assert 0.3 < r["floor_geodesic_deg"][2] < 10 and r["floor_per_axis_deg"][2] > 0.05
    with pytest.raises(ValueError, match="n_samples must be an integer >= 102"):
        B.twist_floor(50)


def test_the_oracle_with_exact_parents_equals_the_cascade_on_segment_1(small):
    ds, H, E, G, _ = small
    train, test = B.standard_split(len(ds))
    est = ConfigurationEstimator(**B.FIXED_CASCADE).fit(H[train], E[train], geometry=G[train])
    P = est.predict(H[test], geometry=G[test])
    O = B.oracle_parent_predict(est, H[test], E[test], G[test])
    np.testing.assert_array_equal(O[:, 0], P[:, 0])
    # at the training frames the estimated parents are exact, so the oracle changes nothing
    np.testing.assert_allclose(B.oracle_parent_predict(est, H[train], E[train], G[train]),
                               est.predict(H[train], geometry=G[train]), atol=1e-6)
    with pytest.raises(ValueError, match="needs a fitted ConfigurationEstimator with cascade=True"):
        B.oracle_parent_predict(ConfigurationEstimator.paper(), H, E, G)


def test_variants_study_rows_and_the_oracle_row(small):
    ds, H, E, G, _ = small
    train, test = B.standard_split(len(ds))
    names = ["paper: pooled, PCA 85 %, thin-plate RBF, Euler targets", B.DEFAULT_VARIANT]
    r = B.variants_study(H, E, G, train, test, ds.robot, names)
    assert r["names"] == names + [B.ORACLE_VARIANT]
    paper = r["rows"][0]
    ref = ConfigurationEstimator.paper().fit(H[train], E[train]).predict(H[test])
    assert paper["per_segment"] == median_error_per_segment_deg(ref, E[test]).tolist()
    assert {"tip_error_pct_of_length", "per_segment_geodesic_p95", "fit_cpu_s"} <= set(paper)
    assert r["rows"][1]["best_params"] is not None
    with pytest.raises(ValueError, match="unknown variants"):
        B.variants_study(H, E, G, train, test, ds.robot, ["nope"])


def test_learning_curve_points_and_a_held_out_test_set(small):
    ds, H, E, G, _ = small
    train, test = B.standard_split(len(ds))
    r = B.learning_curve_study(H, E, G, train, test, (20, 60), ds.robot,
                               estimator=ConfigurationEstimator(**B.FIXED_CASCADE))
    assert [p["n_train"] for p in r["points"]] == [20, 60]
    assert all(p["peak_mib"] > 0 and p["fit_s"] > 0 for p in r["points"])
    with pytest.raises(ValueError, match="pool and test share frames"):
        B.learning_curve_study(H, E, G, np.arange(100), test, (20,), ds.robot)
    with pytest.raises(ValueError, match="sizes go up to 90 but the pool holds 60"):
        B.learning_curve_study(H, E, G, train, test, (90,), ds.robot)


def test_distal_study_has_every_piece_of_evidence(small):
    ds, H, E, G, _ = small
    train, test = B.standard_split(len(ds))
    r = B.distal_study(ds, H, E, G, train, test, estimator=ConfigurationEstimator(**B.FIXED_CASCADE),
                       twist_samples=3000)
    n_bins = len(r["bend"]["edges_deg"]) - 1
    assert len(r["bend"]["cascade"]) == 3 and len(r["bend"]["cascade"][0]) == n_bins
    assert len(r["nearest_neighbour"]["absolute_deg"]) == 3
    assert r["oracle"]["true_parent_deg"][0] == r["oracle"]["estimated_parent_deg"][0]
    assert r["twist"]["floor_geodesic_deg"][2] > 0


def test_the_held_out_scene_is_another_scene(tmp_path):
    ds = B.heldout_dataset(2, cache_dir=tmp_path, n_jobs=1, progress=False)
    std = benchmark_dataset(2, cache_dir=tmp_path, n_jobs=1, progress=False)
    assert ds.robot.colors != std.robot.colors and ds.key != std.key
    assert ds.rig.left.K[0, 0] != std.rig.left.K[0, 0]
    assert ds.robot == Robot(colors=B.HELDOUT_SCENE["colors"])


def _hues(colors):
    import cv2
    return {int(cv2.cvtColor(np.uint8([[c]]), cv2.COLOR_BGR2HSV)[0, 0, 0]) * 2 for c in colors}


def test_the_second_held_out_scene_differs_from_the_first_and_the_standard_one(tmp_path):
    b = B.heldout_dataset(3, scene="B", cache_dir=tmp_path, n_jobs=1, progress=False)
    for other in (B.heldout_dataset(3, cache_dir=tmp_path, n_jobs=1, progress=False),
                  benchmark_dataset(3, cache_dir=tmp_path, n_jobs=1, progress=False)):
        assert b.key != other.key and b.robot == Robot(colors=B.HELDOUT_SCENE_B["colors"])
        # marker hues at least 25 deg from every marker hue of the other scene
        gaps = [min(abs(h - g), 360 - abs(h - g)) for h in _hues(b.robot.colors) for g in _hues(other.robot.colors)]
        assert min(gaps) >= 25
        assert b.rig.left.K[0, 0] != other.rig.left.K[0, 0]
        centres = [np.linalg.norm(b.rig.left.center - other.rig.left.center),
                   np.linalg.norm(b.rig.right.center - other.rig.right.center)]
        assert min(centres) > 0.05  # metres: another rig pose
        assert b.render_options["background"] != other.render_options["background"]
    assert B.HELDOUT_SCENES["B"] is B.HELDOUT_SCENE_B and B.HELDOUT_SCENES["A"] is B.HELDOUT_SCENE
    f = b.frame(0)
    seen = f.masks_left.sum(axis=(1, 2))
    assert f.left.shape == (480, 640, 3) and (seen > 50).all()  # every segment is in view
    for k, colour in enumerate(b.robot.colors):  # and drawn in its own colour
        mean = f.left[f.masks_left[k]].mean(axis=0)
        assert np.argmax(mean) == np.argmax(colour)


def test_held_out_scene_names_are_checked(tmp_path):
    with pytest.raises(ValueError, match="scene must be one of"):
        B.heldout_dataset(2, scene="C", cache_dir=tmp_path)
    with pytest.raises(ValueError, match="scene lacks the keys"):
        B.heldout_dataset(2, scene={"colors": B.HELDOUT_SCENE["colors"]}, cache_dir=tmp_path)


def test_held_out_scene_study_runs_both_pipelines(tmp_path):
    r = B.heldout_scene_study(30, 10, cache_dir=tmp_path, n_jobs=1, progress=False)
    assert set(r) >= {"default", "paper", "scene"} and len(r["default"]["per_segment"]) == 3
    assert r["default"]["best_params"] is not None and r["paper"]["best_params"] is None


def test_section_results_keys_its_studies_as_make_reproduce_does(small, monkeypatch):
    from types import MappingProxyType

    from snakelab import studies
    from snakelab.experiments import common
    ds, _, _, _, cache = small
    calls = []
    monkeypatch.setattr(common, "LEVELS", MappingProxyType({**common.LEVELS, "quick": MappingProxyType(
        {**common.LEVELS["quick"], "n_frames": len(ds)})}))
    monkeypatch.setattr(B, "run", lambda chosen, ctx, timings: calls.append((chosen, ctx))
                        or ({s.name: {"study": s.name} for s in chosen}, {}))
    out = B.section_results("quick", cache_dir=cache, n_jobs=1)
    assert out["_meta"] == {"level": "quick", "seed": 0, "n_frames": len(ds)}
    ((chosen, ctx),) = calls
    names = ["beyond_variants", "beyond_distal", "beyond_learning_curve", "beyond_heldout"]
    assert [s.name for s in chosen] == names == [n for n in studies.study_names() if n.startswith("beyond_")]
    assert ctx.dataset.key == ds.key
    for study in chosen:   # run_studies' manifest: the benchmark, and the section's own code
        manifest = studies.study_manifest(study, ctx)
        expected = {"dataset": ds.key, "seed": 0, "level": "quick"}
        assert {k: manifest[k] for k in expected} == expected
        assert any(k.startswith("snakelab.experiments.beyond") for k in manifest["code"])
    with pytest.raises(ValueError, match="level must be one of"):
        B.section_results("huge")


def test_variants_and_curve_points_run_as_engine_units_with_the_joblib_result(small, tmp_path):
    import json

    from snakelab import engine

    def same(r):   # as JSON text, without timings and the traced memory
        return json.dumps(engine.without_timings(r), sort_keys=True, default=float).replace("peak_mib", "")
    ds, H, E, G, _ = small
    train, test = B.standard_split(len(ds))
    names = ["relative + parent fed forward"]
    eng = engine.Engine(tmp_path, n_jobs=1)
    direct = B.variants_study(H, E, G, train, test, ds.robot, names)
    on_engine = B.variants_study(H, E, G, train, test, ds.robot, names, engine=eng)
    assert same(on_engine) == same(direct)
    assert len(list((tmp_path / "units").glob("beyond-variant-*.json"))) == 1    # cached unit by unit
    assert same(B.variants_study(H, E, G, train, test, ds.robot, names, engine=eng)) == same(direct)
    pool, est = np.random.default_rng(0).permutation(train), ConfigurationEstimator(**B.FIXED_CASCADE)
    curve = B.learning_curve_study(H, E, G, pool, test, [20, 40], ds.robot, estimator=est)
    curve_units = B.learning_curve_study(H, E, G, pool, test, [20, 40], ds.robot, estimator=est, engine=eng)
    points = [{k: v for k, v in p.items() if k != "peak_mib"} for p in curve["points"]]
    assert same({"points": points}) == same({"points": [{k: v for k, v in p.items() if k != "peak_mib"}
                                                        for p in curve_units["points"]]})
    assert len(list((tmp_path / "units").glob("beyond-curve-*.json"))) == 2
