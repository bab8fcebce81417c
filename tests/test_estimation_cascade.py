"""Tests of the cascade estimator (snakelab.cascade, ConfigurationEstimator's default).

A synthetic chain whose descriptors see only each segment's own bend (relative to its
parent) makes the point of the cascade testable: absolute per-segment models cannot
know where a distal segment's parent points, the relative cascade composes it.
"""

import numpy as np
import pytest
from sklearn.base import clone

from snakelab import kinematics, persistence
from snakelab.estimation import (
    CASCADE_VARIANCES,
    CASCADE_WEIGHTS,
    CascadeEstimator,
    ConfigurationEstimator,
    SegmentModel,
    segment_groups,
)
from snakelab.metrics import median_error_per_segment_deg, median_rotational_error_deg
from snakelab.partitioned_rbf import PartitionedRBF
from snakelab.robot import Robot

FIXED = {"n_components": 0.99, "parent_weight": 0.3, "junction_weight": 0.3}


def chain(n, seed=0, d=16):
    """Frames of a 3-segment robot whose descriptor k is a smooth function of segment k's bend."""
    rng = np.random.default_rng(seed)
    configs = np.stack([np.pi / 2 - rng.uniform(0.05, 0.7, (n, 3)), rng.uniform(-np.pi, np.pi, (n, 3))], -1)
    E = Robot().euler_targets(configs)
    bend = np.pi / 2 - configs[..., 0]
    v = np.stack([bend * np.cos(configs[..., 1]), bend * np.sin(configs[..., 1])], -1)   # (n, 3, 2)
    A = np.random.default_rng(99).normal(size=(2, d))
    H = np.tanh(v @ A) + 0.3 * np.sin(v @ A[:, ::-1])
    return H, E, configs


def geometry_of(configs):
    """Plausible image geometry: the end positions seen from the side, in 'pixels'."""
    pos = Robot().shape(configs, s=np.array([0.5, 1.0])).disk_centers        # (n, 3, 2, 3)
    g = np.empty(configs.shape[:2] + (2, 7))
    starts = np.concatenate([np.zeros_like(pos[..., :1, 1, :]), pos[..., :-1, 1, :]], axis=-2)
    for c, shift in enumerate((0.0, 6.0)):
        g[..., c, 0] = 4000 * pos[..., 0, 0] + 320 + shift
        g[..., c, 1] = -4000 * pos[..., 0, 2] + 400
        g[..., c, 2] = 4000 * (0.7 * pos[..., 0, 0] + 0.3 * pos[..., 1, 0]) + 320 + shift
        g[..., c, 3] = -4000 * (0.7 * pos[..., 0, 2] + 0.3 * pos[..., 1, 2]) + 400
        g[..., c, 4] = 40.0
        g[..., c, 5] = 4000 * starts[..., 0] + 320 + shift       # far end: where the segment starts
        g[..., c, 6] = -4000 * starts[..., 2] + 400
    g[..., -1, :, 5:] = np.nan                                   # the last segment has none
    return g


@pytest.fixture(scope="module")
def data():
    H, E, configs = chain(260)
    return H, E, geometry_of(configs)


@pytest.fixture(scope="module")
def fitted(data):
    H, E, G = data
    return ConfigurationEstimator(**FIXED).fit(H[:200], E[:200], geometry=G[:200])


def test_the_default_is_the_cascade_and_the_paper_is_a_preset():
    est = ConfigurationEstimator()
    assert est.cascade and est.relative and est.per_segment == "distal"
    assert est.n_components == est.parent_weight == est.junction_weight == "cv"
    paper = ConfigurationEstimator.paper()
    assert not paper.cascade and paper.n_components == 0.85 and paper.cell_size is None
    assert clone(est).get_params() == est.get_params()


def test_the_cascade_reproduces_its_training_frames(data, fitted):
    H, E, G = data
    np.testing.assert_allclose(fitted.predict(H[:200], geometry=G[:200]), E[:200], atol=1e-6)
    assert fitted.groups_ == [[0], [1, 2]] and fitted.junction_used_
    assert [m.uses_parent for m in fitted.models_] == [False, True]
    assert fitted.fallbacks_[0] is None and isinstance(fitted.fallbacks_[1], SegmentModel)


class _FitAnchored(CascadeEstimator):
    anchor = "fit"


def test_a_moved_rig_shifts_nothing_the_cascade_sees_when_the_base_is_found_per_frame(data, fitted):
    """Every position moved by the same pixels (a rig turned or shifted a little after fit)."""
    H, E, G = data
    moved = G[200:].copy()
    moved[..., [0, 2, 5]] += 25.0
    moved[..., [1, 3, 6]] -= 12.0
    np.testing.assert_allclose(fitted.predict(H[200:], geometry=moved),
                               fitted.predict(H[200:], geometry=G[200:]), atol=1e-9)
    learned = _FitAnchored(**FIXED).fit(H[:200], E[:200], geometry=G[:200])  # base learned at fit
    shifted = median_error_per_segment_deg(learned.predict(H[200:], geometry=moved), E[200:])
    clean = median_error_per_segment_deg(learned.predict(H[200:], geometry=G[200:]), E[200:])
    assert shifted[0] > 2 * clean[0]
    assert fitted.base_anchor_["deadband_px"] < 1e-9 and learned.base_anchor_ is None


def test_segment_1_without_its_far_end_keeps_the_base_learned_at_fit(data, fitted):
    H, E, G = data
    Gh = G[200:].copy()
    Gh[:, 0, :, 5:] = np.nan                                  # segment 2 not seen: no far end
    learned = _FitAnchored(**FIXED).fit(H[:200], E[:200], geometry=G[:200])
    np.testing.assert_allclose(fitted.predict(H[200:], geometry=Gh)[:, 0],
                               learned.predict(H[200:], geometry=G[200:])[:, 0], atol=1e-12)

def test_relative_targets_compose_the_distal_rotation(data, fitted):
    """What only the cascade can do: each descriptor sees its own bend, not its parent's pose."""
    H, E, G = data
    P = fitted.predict(H[200:], geometry=G[200:])
    absolute = ConfigurationEstimator(**FIXED, relative=False).set_params(parent_weight=0.0)
    A = absolute.fit(H[:200], E[:200], geometry=G[:200]).predict(H[200:], geometry=G[200:])
    cascade_err = median_error_per_segment_deg(P, E[200:])
    absolute_err = median_error_per_segment_deg(A, E[200:])
    assert cascade_err[2] < 0.25 * absolute_err[2]
    # R_k = R_{k-1} S_k, with S_k the model's relative rotation given the estimated parent
    R1 = kinematics.rotation_from_euler_zyx(P[:, 0])
    J = fitted._plan().junction(type("F", (), {"geometry": G[200:]})())
    S2 = kinematics.rotation_from_euler_zyx(fitted.models_[1].predict(H[200:, 1], R1, J[:, 1]))
    np.testing.assert_allclose(kinematics.rotation_from_euler_zyx(P[:, 1]), R1 @ S2, atol=1e-9)


def test_a_hidden_segment_is_nan_and_its_child_falls_back_to_its_own_view(data, fitted):
    H, E, G = data
    Hh, Gh = H[200:].copy(), G[200:].copy()
    Hh[:, 1], Gh[:, 1] = np.nan, np.nan
    P = fitted.predict(Hh, geometry=Gh)
    full = fitted.predict(H[200:], geometry=G[200:])
    np.testing.assert_array_equal(P[:, 0], full[:, 0])       # the proximal segment is untouched
    assert np.isnan(P[:, 1]).all() and np.isfinite(P[:, 2]).all()
    own = fitted.fallbacks_[1].predict(H[200:, 2])            # segment 3 from its view alone
    np.testing.assert_array_equal(P[:, 2], own)


def test_junction_features_need_geometry_at_predict_time(data, fitted):
    H, E, G = data
    with pytest.raises(ValueError, match="fitted with geometry="):
        fitted.predict(H[200:])
    with pytest.raises(ValueError, match=r"geometry must have shape \(60, 3, 2, 7\)"):
        fitted.predict(H[200:], geometry=G[200:, :, 0])
    no_geometry = ConfigurationEstimator(**FIXED).fit(H[:200], E[:200])
    assert not no_geometry.junction_used_
    assert no_geometry.predict(H[200:]).shape == (60, 3, 3)


def test_cross_validation_picks_from_the_grids_on_the_training_frames(data):
    H, E, G = data
    est = ConfigurationEstimator().fit(H[:200], E[:200], geometry=G[:200])
    for params, log in zip(est.best_params_, est.cv_results_, strict=True):
        assert params["n_components"] in CASCADE_VARIANCES
        assert params["junction_weight"] in CASCADE_WEIGHTS
        best = int(np.argmin(log["score"]))
        assert {k: params[k] for k in log["params"][best]} == log["params"][best]
    assert "parent_weight" not in est.cv_results_[0]["params"][0]     # segment 1 has no parent
    # both weights move together for the distal model (one scale of the context)
    assert all(p["parent_weight"] == p["junction_weight"] for p in est.cv_results_[1]["params"])
    again = ConfigurationEstimator().fit(H[:200], E[:200], geometry=G[:200])
    assert again.best_params_ == est.best_params_
    np.testing.assert_array_equal(again.predict(H[200:], geometry=G[200:]),
                                  est.predict(H[200:], geometry=G[200:]))
    fixed = ConfigurationEstimator(**FIXED).fit(H[:40], E[:40], geometry=G[:40])
    assert fixed.cv_results_ == [{"params": [], "score": []}] * 2


def test_too_few_frames_take_the_middle_of_the_grids(data):
    H, E, G = data
    est = ConfigurationEstimator().fit(H[:7], E[:7], geometry=G[:7])
    assert est.best_params_[1] == {"n_components": CASCADE_VARIANCES[1],
                                   "parent_weight": CASCADE_WEIGHTS[1],
                                   "junction_weight": CASCADE_WEIGHTS[1]}


def test_partitioned_models_beyond_local_size(data):
    H, E, G = data
    est = ConfigurationEstimator(**FIXED, cell_size=60, local_size=120).fit(H[:200], E[:200], geometry=G[:200])
    assert isinstance(est.models_[1].rbf_, PartitionedRBF) and est.models_[1].rbf_.n_cells == 7
    assert median_rotational_error_deg(est.predict(H[200:], geometry=G[200:]), E[200:]) < 5.0


def test_save_load_round_trip_bit_identically(data, fitted, tmp_path):
    H, E, G = data
    back = persistence.load(persistence.save(fitted, tmp_path / "cascade"), kind=CascadeEstimator)
    np.testing.assert_array_equal(back.predict(H[200:], geometry=G[200:]),
                                  fitted.predict(H[200:], geometry=G[200:]))
    hidden = H[200:].copy()
    hidden[:, 1] = np.nan
    np.testing.assert_array_equal(back.predict(hidden, geometry=G[200:]),
                                  fitted.predict(hidden, geometry=G[200:]))
    assert back.best_params_ == fitted.best_params_ and back.groups_ == fitted.groups_
    assert back.get_params() == fitted.get_params()


def test_two_d_input_is_one_segment_per_frame_and_any_angles_work():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(60, 5))
    y = np.tanh(X[:, 0]) + 0.5 * X[:, 1]
    est = ConfigurationEstimator(n_components=4, junction_weight=0.0).fit(X, y)
    assert est.groups_ == [[0]] and est.target_ == "sincos" and est.predict(X).shape == (60,)
    np.testing.assert_allclose(est.predict(X), y, atol=1e-6)
    assert est.transform(X).shape == (60, 4)
    with pytest.raises(ValueError, match="segments= is for the paper's method"):
        est.predict(X, segments=np.zeros(60, int))


def test_transform_needs_a_single_eigen_space(fitted, data):
    with pytest.raises(ValueError, match="transform needs a single eigen-space"):
        fitted.transform(data[0][:3])


@pytest.mark.parametrize("params, match", [
    ({"parent_weight": -1.0}, "'parent_weight' parameter of CascadeEstimator must be a str among {'cv'} or a float"),
    ({"junction_weight": "auto"}, "'junction_weight' parameter of CascadeEstimator must be a str among"),
    ({"cascade": False, "n_components": "cv"}, "n_components='cv' is for the cascade"),
    ({"cascade": False, "n_components": 0.9, "per_segment": "distal", "parent_weight": 0.0,
      "junction_weight": 0.0, "relative": False}, "per_segment='distal' is a cascade option"),
    ({"cascade": False, "n_components": 0.9, "per_segment": False, "relative": False},
     "parent_weight is a cascade option"),
    ({"cascade": "yes"}, "cascade must be True or False"),
    ({"cv": 1}, r"'cv' parameter of CascadeEstimator must be an int in the range \[2, inf\)"),
    ({"random_state": -1}, r"'random_state' parameter of CascadeEstimator must be an int in the range \[0, inf\)"),
    ({"cell_size": 500, "local_size": 100}, r"local_size \(100\) must be >= cell_size \(500\)"),
    ({"per_segment": "some"}, "'per_segment' parameter of CascadeEstimator must be an instance of 'bool'"),
])
def test_bad_cascade_parameters_fail_in_fit_by_name(params, match, data):
    H, E, _ = data
    with pytest.raises((ValueError, TypeError), match=match):
        ConfigurationEstimator(**params).fit(H[:30], E[:30])


def test_a_chain_needs_three_euler_angles_per_segment(data):
    H, E, _ = data
    with pytest.raises(ValueError, match="the cascade composes segment rotations"):
        ConfigurationEstimator(**FIXED).fit(H[:30], E[:30, :, :2])
    with pytest.raises(ValueError, match="target='rotation' needs y with 3 columns"):
        ConfigurationEstimator(**FIXED, target="rotation").fit(H[:30, 0], E[:30, 0, :2])


def test_segment_groups():
    assert segment_groups(4, False) == [[0, 1, 2, 3]]
    assert segment_groups(2, "distal") == [[0], [1]]


def test_chained_descriptors_are_an_input_of_the_distal_model(data, tmp_path):
    H, E, G = data
    est = ConfigurationEstimator(**FIXED, chained=3).fit(H[:200], E[:200], geometry=G[:200])
    assert est.models_[1].uses_parent_descriptor and not est.models_[0].uses_parent_descriptor
    assert 0 < est.models_[1].chain_block_.size <= 3   # at most 3 directions (fewer if dependent)
    np.testing.assert_allclose(est.predict(H[:200], geometry=G[:200]), E[:200], atol=1e-6)
    back = persistence.load(persistence.save(est, tmp_path / "chained"))
    np.testing.assert_array_equal(back.predict(H[200:], geometry=G[200:]),
                                  est.predict(H[200:], geometry=G[200:]))
    with pytest.raises(ValueError, match="chained is a cascade option"):
        ConfigurationEstimator.paper(chained=2).fit(H[:30], E[:30])


def test_cross_validation_on_a_subset_of_the_training_frames(data):
    H, E, G = data
    sub = ConfigurationEstimator(cv_frames=80).fit(H[:200], E[:200], geometry=G[:200])
    again = ConfigurationEstimator(cv_frames=80).fit(H[:200], E[:200], geometry=G[:200])
    assert sub.best_params_ == again.best_params_ and len(sub.cv_results_[1]["score"]) == 5
    with pytest.raises(ValueError, match=r"'cv_frames' parameter of CascadeEstimator must be an int in the range "
                                         r"\[10, inf\)"):
        ConfigurationEstimator(cv_frames=5).fit(H[:30], E[:30])
