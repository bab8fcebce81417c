"""The eigen-feature and estimation chapters' studies (snakelab.experiments.estimation_studies)."""

import numpy as np
import pytest

from snakelab import features
from snakelab.camera import StereoRig
from snakelab.dataset import make_dataset
from snakelab.estimation import ConfigurationEstimator
from snakelab.experiments import estimation_studies as S
from snakelab.pipeline import StereoPipeline
from snakelab.render import render_stereo
from snakelab.robot import Robot


def _brute_force(X, E, groups):
    out = []
    for i in range(len(X)):
        d = np.linalg.norm(X - X[i], axis=1)
        d[groups == groups[i]] = np.inf
        j = int(np.argmin(d))
        out.append(np.abs((E[j] - E[i] + np.pi) % (2 * np.pi) - np.pi))
    return np.degrees(np.array(out))


def test_neighbour_disagreement_matches_a_brute_force_search_with_other_groups_only():
    rng = np.random.default_rng(0)
    X, E = rng.normal(size=(60, 2)), rng.uniform(-3, 3, (60, 3))
    groups = np.arange(60) // 3
    expected = _brute_force(X, E, groups)
    assert S.neighbour_disagreement(X, E, groups, n_neighbors=60) == pytest.approx(np.median(expected))
    np.testing.assert_allclose(S.neighbour_disagreement(X, E, groups, per_axis=True, n_neighbors=60),
                               np.median(expected, axis=0))


def test_neighbour_disagreement_checks_its_input():
    with pytest.raises(ValueError, match="same samples"):
        S.neighbour_disagreement(np.zeros((4, 2)), np.zeros((3, 3)), np.arange(4))
    with pytest.raises(ValueError, match="n_neighbors"):
        S.neighbour_disagreement(np.zeros((4, 2)), np.zeros((4, 3)), np.arange(4), n_neighbors=1)


def test_random_pairs_are_seeded_and_wrap():
    E = np.radians([[179.0, 0, 0], [-179.0, 0, 0]])
    assert S.random_pair_disagreement(E, rng=0) in (0.0, pytest.approx(1.0))
    E = np.random.default_rng(3).uniform(-1, 1, (50, 3))
    assert S.random_pair_disagreement(E, 5) == S.random_pair_disagreement(E, 5)


def test_errors_by_abs_beta_wraps_bins_and_leaves_empty_bins_nan():
    E_true = np.radians([[179.0, 10.0, 0.0], [0.0, -60.0, 0.0]])
    E_est = np.radians([[-179.0, 12.0, 1.0], [0.0, -61.0, np.nan]])
    r = S.errors_by_abs_beta(E_est, E_true, (0, 30, 50, 90))
    assert r["samples"] == [1, 0, 0]                 # the NaN estimate is left out
    np.testing.assert_allclose(r["median_error_deg"][0], [2.0, 2.0, 1.0])
    assert np.isnan(r["median_error_deg"][1]).all()


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    ds = make_dataset(40, seed=3, render_options={"background": "bench", "noise_sigma": 3.0},
                      cache_dir=tmp_path_factory.mktemp("cache"), n_jobs=1, progress=False)
    H = features.dataset_descriptors(ds, progress=False)
    est = ConfigurationEstimator.paper().fit(H[:30], ds.targets[:30])
    frames = list(ds.frames(range(10)))
    pipe = StereoPipeline.from_fitted(features.fit_segmenter(ds), est, lefts=[f.left for f in frames],
                                      rights=[f.right for f in frames])
    return ds, pipe


def test_hide_segment_paints_over_that_segment_only():
    robot, rig = Robot(), StereoRig.default()
    frame = render_stereo(robot, rig, np.array([[1.1, 0.3], [0.9, 2.0], [1.0, -1.0]]), 0)
    left, right = S.hide_segment(frame, 1)
    for new, old, masks in ((left, frame.left, frame.masks_left), (right, frame.right, frame.masks_right)):
        changed = (new != old).any(axis=2)
        assert changed[masks[1]].mean() > 0.9       # the hidden segment is repainted
        assert changed[masks[0] & ~np.roll(masks[1], 4, 0)].mean() < 0.3
    with pytest.raises(ValueError, match="grow_px"):
        S.hide_segment(frame, 1, grow_px=0)


def test_occlusion_gives_nan_for_the_hidden_segment_and_estimates_the_others(fitted):
    ds, pipe = fitted
    r = S.occlusion_study(pipe, ds.frame(35), 1)
    assert r["hidden_segment"] == 2
    assert np.isnan(r["hidden_deg"][1]).all()
    assert np.isfinite(np.array(r["hidden_deg"])[[0, 2]]).all()
    assert sorted(r["shift_deg"]) == [1, 3] and r["largest_shift_deg"] == max(r["shift_deg"].values())


# --------------------------------------------------------------- eq. 13 as a block system
@pytest.mark.parametrize("kernel", sorted(S.RBF_KERNELS))
@pytest.mark.parametrize("degree", [0, 1])
def test_the_block_system_solved_with_numpy_is_scipys_rbf_interpolator(kernel, degree):
    from scipy.interpolate import RBFInterpolator

    if degree < {"thin_plate_spline": 1, "cubic": 1}.get(kernel, 0):
        pytest.skip("below the kernel's minimum degree the system need not be uniquely solvable")
    rng = np.random.default_rng(1)
    X, y, X_new = rng.normal(size=(50, 4)), rng.normal(size=(50, 3)), rng.normal(size=(30, 4))
    epsilon = 0.7
    A, rhs = S.rbf_block_system(X, y, kernel=kernel, epsilon=epsilon, degree=degree)
    q = 1 + 4 * degree
    assert A.shape == (50 + q, 50 + q) and rhs.shape == (50 + q, 3)
    np.testing.assert_allclose(A, A.T)
    assert np.all(A[50:, 50:] == 0) and np.all(A[50, :50] == 1) and np.all(A[:50, 50] == 1) and np.all(rhs[50:] == 0)
    coef = np.linalg.solve(A, rhs)
    ours = S.rbf_block_predict(X, coef, X_new, kernel=kernel, epsilon=epsilon, degree=degree)
    ref = RBFInterpolator(X, y, kernel=kernel, epsilon=epsilon, degree=degree)(X_new)
    np.testing.assert_allclose(ours, ref, atol=1e-8)
    np.testing.assert_allclose(S.rbf_block_predict(X, coef, X, kernel=kernel, epsilon=epsilon, degree=degree), y,
                               atol=1e-8)                                   # passes through every node
    np.testing.assert_allclose(_tail_of(X, degree).T @ coef[:50], 0.0, atol=1e-8)   # P^T lambda = 0


def _tail_of(X, degree):
    return np.hstack([np.ones((len(X), 1)), X]) if degree else np.ones((len(X), 1))


def test_the_linear_tail_reproduces_a_linear_function_exactly():
    rng = np.random.default_rng(2)
    X = rng.normal(size=(30, 2))
    y = 3.0 + X @ np.array([1.5, -2.0])
    coef = np.linalg.solve(*S.rbf_block_system(X, y))
    np.testing.assert_allclose(coef[:30], 0.0, atol=1e-8)                  # no kernel part needed
    np.testing.assert_allclose(coef[30:, 0], [3.0, 1.5, -2.0], atol=1e-8)


@pytest.mark.parametrize(("kwargs", "match"), [({"kernel": "quintic"}, "kernel must be one of"),
                                               ({"degree": 2}, "degree must be 0"),
                                               ({"epsilon": 0.0}, "epsilon must be a positive")])
def test_the_block_system_refuses_unknown_settings(kwargs, match):
    with pytest.raises(ValueError, match=match):
        S.rbf_block_system(np.zeros((3, 1)), np.zeros(3), **kwargs)


def test_block_predict_refuses_coefficients_of_another_system():
    X = np.arange(4.0)[:, None]
    with pytest.raises(ValueError, match="coef must have 6 rows"):
        S.rbf_block_predict(X, np.zeros((5, 1)), X)


# --------------------------------------------------------------- tracker noise on the labels
def test_label_noise_study_scores_an_exact_model_by_the_noise_it_was_given():
    from sklearn.linear_model import LinearRegression

    from snakelab.estimation import PooledRegressor
    rng = np.random.default_rng(3)
    E = rng.uniform(-0.6, 0.6, (80, 3, 3))
    est = PooledRegressor(LinearRegression())            # the features are the angles: an exact model
    train, test = np.arange(60), np.arange(60, 80)
    zero = S.label_noise_study(est, E, E, train, test, noise_deg=0.0)
    assert zero["label_noise_deg"] == 0.0 and zero["errors"]["exact"]["exact"] < 1e-9
    noisy = S.label_noise_study(est, E, E, train, test, noise_deg=2.0, seed=0)
    # per-axis differences of a rotation vector with N(0, 2 deg) components: median of |N(0, ~2 deg)| ~ 1.35 deg
    assert 0.9 < noisy["label_noise_deg"] < 1.9
    assert noisy["errors"]["exact"]["exact"] < 1e-9
    assert noisy["errors"]["exact"]["noisy"] == pytest.approx(noisy["label_noise_deg"])
    assert 0.0 < noisy["errors"]["noisy"]["exact"] < noisy["label_noise_deg"]   # the fit averages noise away
    with pytest.raises(ValueError, match="noise_deg must be"):
        S.label_noise_study(est, E, E, train, test, noise_deg=-1.0)
