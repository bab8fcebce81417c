"""Tests of snakelab.estimation: the PCA + RBF estimator, its inputs, refits and bad data."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.interpolate import RBFInterpolator
from sklearn.base import clone
from sklearn.decomposition import PCA
from sklearn.exceptions import NotFittedError
from sklearn.model_selection import GridSearchCV, KFold, cross_val_score
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from snakelab import estimator_base
from snakelab.estimation import (
    KERNELS,
    ConfigurationEstimator,
    fit_rbf,
    make_pca,
    pool_segments,
    unpool_segments,
)
from snakelab.metrics import angle_errors, median_rotational_error_deg, wrap_angle


def smooth_problem(n, d=24, seed=0, span=0.8):
    """Descriptors that are a smooth, injective function of three angles."""
    rng = np.random.default_rng(seed)
    E = rng.uniform(-span, span, (n, 3))
    A = np.random.default_rng(99).normal(size=(3, d))
    B = np.random.default_rng(98).normal(size=(3, d))
    H = np.tanh(E @ A) + 0.5 * np.sin(E @ B)
    return H, E


# ---------------------------------------------------------------- pooling

def test_pool_unpool_round_trip():
    H = np.arange(4 * 3 * 5, dtype=float).reshape(4, 3, 5)
    E = np.arange(4 * 3 * 3, dtype=float).reshape(4, 3, 3)
    Hp, Ep, seg = pool_segments(H, E)
    assert Hp.shape == (12, 5) and Ep.shape == (12, 3)
    np.testing.assert_array_equal(Hp[4], H[1, 1])  # row i*n_seg + k
    np.testing.assert_array_equal(seg, [0, 1, 2] * 4)
    np.testing.assert_array_equal(unpool_segments(Ep, 3), E)
    with pytest.raises(ValueError, match="n_frames"):
        unpool_segments(np.zeros((7, 3)), 3)
    with pytest.raises(ValueError, match="E must have shape"):
        pool_segments(H, E[:2])


# ---------------------------------------------------------------- the RBF inverse map

def test_reproduces_a_smooth_map():
    H, E = smooth_problem(900)
    est = ConfigurationEstimator.paper(n_components=None).fit(H[:700], E[:700])
    assert est.n_components_ == H.shape[1]
    # exact at the nodes (smoothing 0), accurate between them
    np.testing.assert_allclose(est.predict(H[:50]), E[:50], atol=1e-6)
    assert median_rotational_error_deg(est.predict(H[700:]), E[700:]) < 0.5


def test_reproduces_linear_functions_of_the_eigen_features_exactly():
    # thin-plate RBF with degree-1 tail (eq. 13) reproduces affine maps everywhere
    rng = np.random.default_rng(1)
    H = rng.normal(size=(150, 12))
    L = PCA(n_components=5, svd_solver="full").fit(H).transform(H)
    W = rng.normal(size=(5, 3)) * 0.1
    est = ConfigurationEstimator.paper(n_components=5).fit(H, L @ W + 0.2)
    Hq = rng.normal(size=(40, 12))
    Lq = PCA(n_components=5, svd_solver="full").fit(H).transform(Hq)
    np.testing.assert_allclose(est.predict(Hq), wrap_angle(Lq @ W + 0.2), atol=1e-8)


def test_eigen_features_are_eq_11():
    H, E = smooth_problem(200)
    est = ConfigurationEstimator.paper(n_components=6).fit(H, E)
    pca = PCA(n_components=6, svd_solver="full").fit(H)
    np.testing.assert_allclose(est.transform(H), pca.transform(H), atol=1e-9)
    np.testing.assert_allclose(est.transform(H), (H - H.mean(0)) @ est.components_.T, atol=1e-9)
    assert isinstance(est.pca_, PCA) and est.mean_ is est.pca_.mean_


def _hand_written_estimator(H, E, Hq, n_components, scaling):
    """The estimator as it was written before it used StandardScaler / PCA.transform:
    hand-made z-scores, (X - c) E (eq. 11), hand-made whitening, then the RBF."""
    if scaling == "standardize":
        mean, std = H.mean(axis=0), H.std(axis=0)
        scale = np.where(std > 1e-12 * max(1.0, float(std.max())), std, 1.0)
    else:
        mean, scale = np.zeros(H.shape[1]), np.ones(H.shape[1])
    pca = PCA(n_components=n_components, svd_solver="full").fit((H - mean) / scale)
    comp_scale = (np.sqrt(pca.explained_variance_) if scaling == "whiten"
                  else np.ones(pca.n_components_))

    def project(X):
        return (((X - mean) / scale - pca.mean_) @ pca.components_.T) / comp_scale

    rbf = RBFInterpolator(project(H), E, kernel="thin_plate_spline", epsilon=1.0,
                          smoothing=0.0, degree=1)
    return wrap_angle(rbf(project(Hq)))


@pytest.mark.parametrize("scaling", ["none", "standardize", "whiten"])
def test_library_scaling_and_projection_predict_as_the_hand_written_code(scaling):
    H, E = smooth_problem(400)
    H = H * np.linspace(0.5, 3.0, H.shape[1]) + 1.0  # unequal bin scales: standardize matters
    est = ConfigurationEstimator.paper(n_components=0.95, scaling=scaling).fit(H[:300], E[:300])
    assert isinstance(est.scaler_, StandardScaler) == (scaling == "standardize")
    assert est.pca_.whiten == (scaling == "whiten")
    ref = _hand_written_estimator(H[:300], E[:300], H[300:], 0.95, scaling)
    np.testing.assert_allclose(est.predict(H[300:]), ref, rtol=0, atol=1e-9)


@pytest.mark.parametrize("fraction", [0.5, 0.8, 0.95])
def test_variance_fraction_picks_the_fewest_components(fraction):
    H, E = smooth_problem(300)
    est = ConfigurationEstimator.paper(n_components=fraction).fit(H, E)
    s = np.linalg.svd(H - H.mean(0), compute_uv=False) ** 2
    cum = np.cumsum(s) / s.sum()
    assert est.n_components_ == int(np.searchsorted(cum, fraction) + 1)
    assert est.explained_variance_ratio_.sum() >= fraction


@pytest.mark.parametrize("kernel", KERNELS)
def test_every_kernel_fits_and_predicts(kernel):
    H, E = smooth_problem(300)
    est = ConfigurationEstimator.paper(n_components=8, kernel=kernel, smoothing=1e-6,
                                 degree=1 if kernel != "quintic" else 2).fit(H[:250], E[:250])
    err = median_rotational_error_deg(est.predict(H[250:]), E[250:])
    assert np.isfinite(err) and err < 10.0
    assert est.epsilon_ > 0


@pytest.mark.parametrize("target", ["euler", "sincos", "rotation"])
@pytest.mark.parametrize("scaling", ["none", "standardize", "whiten"])
def test_targets_and_scalings(target, scaling):
    H, E = smooth_problem(500)
    est = ConfigurationEstimator.paper(n_components=0.99, target=target, scaling=scaling)
    est.fit(H[:400], E[:400])
    P = est.predict(H[400:])
    assert P.shape == (100, 3) and np.all(P <= np.pi) and np.all(P > -np.pi)
    assert median_rotational_error_deg(P, E[400:]) < 2.0


def test_sincos_target_handles_the_wrap_at_180():
    # alpha sweeps across +-180 deg: plain regression interpolates through 0 there
    rng = np.random.default_rng(5)
    n = 600
    a = rng.uniform(np.pi - 0.6, np.pi + 0.6, n)
    b = rng.uniform(-0.4, 0.4, n)
    H = np.stack([np.cos(a), np.sin(a), b, a * 0 + np.cos(b)], -1)
    E = np.stack([wrap_angle(a), b, 0.3 * b], -1)
    errs = {}
    for target in ("euler", "sincos", "rotation"):
        est = ConfigurationEstimator.paper(n_components=None, target=target).fit(H[:500], E[:500])
        errs[target] = np.degrees(np.max(angle_errors(est.predict(H[500:]), E[500:])))
    assert errs["sincos"] < 1.0 and errs["rotation"] < 1.0
    assert errs["euler"] > 20.0


@pytest.mark.parametrize("target", ["euler", "sincos"])
def test_any_number_of_angles(target):
    # one angle (1-D y) and two angles: predictions keep y's layout
    H, E = smooth_problem(300)
    one = ConfigurationEstimator.paper(n_components=10, target=target).fit(H[:250], E[:250, 0])
    assert one.predict(H[250:]).shape == (50,) and one.n_outputs_ == 1 and not one.outputs_2d_
    assert -one.score(H[250:], E[250:, 0]) < 1.0
    two = ConfigurationEstimator.paper(n_components=10, target=target).fit(H[:250], E[:250, :2])
    assert two.predict(H[250:]).shape == (50, 2)
    with pytest.raises(ValueError, match="target='rotation' needs y with 3 columns"):
        ConfigurationEstimator.paper(target="rotation").fit(H, E[:, :2])


# ---------------------------------------------------------------- NaN handling

def test_nan_rows_are_skipped_in_fit_and_nan_in_predict():
    H, E = smooth_problem(400)
    Hn = H.copy()
    Hn[::7, 3] = np.nan
    est = ConfigurationEstimator.paper(n_components=10).fit(Hn, E)
    ref = ConfigurationEstimator.paper(n_components=10).fit(H[np.isfinite(Hn).all(1)],
                                                      E[np.isfinite(Hn).all(1)])
    assert est.n_skipped_ == len(range(0, 400, 7)) and est.n_train_ == 400 - est.n_skipped_
    Hq = H[:20].copy()
    Hq[[2, 5]] = np.nan
    P = est.predict(Hq)
    assert np.all(np.isnan(P[[2, 5]]))
    ok = np.setdiff1d(np.arange(20), [2, 5])
    np.testing.assert_allclose(P[ok], ref.predict(Hq[ok]), atol=1e-10)


def test_nan_descriptor_rows_may_have_nan_targets_but_others_may_not():
    H, E = smooth_problem(100)
    H[0] = np.nan
    E[0] = np.nan
    ConfigurationEstimator.paper(n_components=5).fit(H, E)
    E[1] = np.nan
    with pytest.raises(ValueError, match="y must be finite"):
        ConfigurationEstimator.paper(n_components=5).fit(H, E)


# ---------------------------------------------------------------- frames and per-segment models

def test_frame_input_pools_segments():
    H, E = smooth_problem(3 * 120)
    H3, E3 = H.reshape(120, 3, -1), E.reshape(120, 3, 3)
    est = ConfigurationEstimator.paper(n_components=8).fit(H3, E3)
    flat = ConfigurationEstimator.paper(n_components=8).fit(H, E)
    np.testing.assert_allclose(est.predict(H3), flat.predict(H).reshape(120, 3, 3))
    assert est.transform(H3).shape == (120, 3, 8)
    with pytest.raises(ValueError, match=r"y must have shape \(120, 3, k\)"):
        ConfigurationEstimator.paper().fit(H3, E)


def test_per_segment_models():
    H, E = smooth_problem(3 * 150)
    H3, E3 = H.reshape(150, 3, -1), E.reshape(150, 3, 3)
    H3[4, 1] = np.nan
    est = ConfigurationEstimator.paper(n_components=6, per_segment=True).fit(H3, E3)
    assert len(est.estimators_) == 3 and est.segments_.tolist() == [0, 1, 2]
    assert est.n_skipped_ == 1
    P = est.predict(H3)
    assert P.shape == (150, 3, 3) and np.all(np.isnan(P[4, 1])) and np.isfinite(P[4, 0]).all()
    for k in range(3):
        ok = np.isfinite(H3[:, k]).all(1)
        ref = ConfigurationEstimator.paper(n_components=6).fit(H3[ok, k], E3[ok, k])
        np.testing.assert_allclose(P[ok, k], ref.predict(H3[ok, k]))
    # the same with flat rows and explicit segment indices
    Hp, Ep, seg = pool_segments(H3, E3)
    est2 = ConfigurationEstimator.paper(n_components=6, per_segment=True).fit(Hp, Ep, segments=seg)
    np.testing.assert_allclose(est2.predict(Hp, segments=seg).reshape(150, 3, 3), P)
    with pytest.raises(ValueError, match="per_segment=True needs"):
        est2.predict(Hp)
    with pytest.raises(ValueError, match="not seen in fit"):
        est2.predict(Hp[:2], segments=np.array([0, 7]))
    with pytest.raises(ValueError, match="transform"):
        est2.transform(Hp)


# ---------------------------------------------------------------- scikit-learn API

def test_sklearn_conventions():
    est = ConfigurationEstimator.paper(n_components=7, kernel="cubic", smoothing=0.1)
    c = clone(est)
    assert c.get_params() == est.get_params() and c is not est
    H, E = smooth_problem(120)
    assert est.fit(H, E) is est
    assert not hasattr(c, "rbf_")
    with pytest.raises(NotFittedError):
        c.predict(H)
    assert ConfigurationEstimator.paper().get_params() == ConfigurationEstimator.paper().get_params()


def test_cross_val_score_grid_search_and_pipeline():
    H, E = smooth_problem(3 * 100)
    H3, E3 = H.reshape(100, 3, -1), E.reshape(100, 3, 3)
    scores = cross_val_score(ConfigurationEstimator.paper(n_components=8), H3, E3,
                             cv=KFold(3, shuffle=True, random_state=0))
    assert scores.shape == (3,) and np.all(scores < 0) and np.all(scores > -10)
    grid = GridSearchCV(ConfigurationEstimator.paper(),
                        {"n_components": [1, 10], "smoothing": [0.0, 1e-3]}, cv=3).fit(H, E)
    assert grid.best_params_["n_components"] == 10  # one eigen-feature cannot hold 3 angles
    assert grid.best_estimator_.predict(H[:5]).shape == (5, 3)
    # as a transformer: eigen-features feed another model
    pipe = make_pipeline(ConfigurationEstimator.paper(n_components=4), StandardScaler()).fit(H, E)
    assert pipe.transform(H[:5]).shape == (5, 4)


def test_score_is_the_negative_paper_error():
    H, E = smooth_problem(300)
    est = ConfigurationEstimator.paper(n_components=8).fit(H[:200], E[:200])
    assert est.score(H[200:], E[200:]) == -median_rotational_error_deg(est.predict(H[200:]), E[200:])
    with pytest.raises(ValueError, match=r"y must have shape \(100, 3\)"):
        est.score(H[200:], E[200:, :2])


# ---------------------------------------------------------------- a failed refit

def _fitted_state(est):
    return {k: v for k, v in vars(est).items() if k.endswith("_")}


@pytest.mark.parametrize("bad", [
    # fails in the RBF step, after PCA: degree-3 tail in 5-D needs 56 samples
    {"params": {"n_components": 5, "degree": 3}, "n": 20, "d": 24},
    # other data: 10 constant features (the old code had already set n_features_in_ = 10)
    {"params": {}, "constant": True, "n": 50, "d": 10},
])
def test_a_failed_refit_leaves_the_old_model_intact(bad):
    H, E = smooth_problem(200)
    est = ConfigurationEstimator.paper(n_components=6).fit(H, E)
    before, state = est.predict(H[:30]), _fitted_state(est)
    Hb, Eb = smooth_problem(bad["n"], d=bad["d"], seed=3)
    if bad.get("constant"):
        Hb = np.ones_like(Hb)
    with pytest.raises(ValueError):
        est.set_params(**bad["params"]).fit(Hb, Eb)
    est.set_params(n_components=6, degree=1)
    assert _fitted_state(est).keys() == state.keys()
    assert all(_fitted_state(est)[k] is v for k, v in state.items())
    np.testing.assert_array_equal(est.predict(H[:30]), before)


def test_a_failed_per_segment_refit_leaves_the_old_model_intact():
    H, E = smooth_problem(3 * 60)
    H3, E3 = H.reshape(60, 3, -1), E.reshape(60, 3, 3)
    est = ConfigurationEstimator.paper(n_components=4, per_segment=True).fit(H3, E3)
    before, state = est.predict(H3), _fitted_state(est)
    H_bad = H3.copy()
    H_bad[:, 2] = np.nan  # segment 3 never visible: its model cannot be fitted
    with pytest.raises(ValueError, match="segment index 2"):
        est.fit(H_bad, E3)
    assert all(_fitted_state(est)[k] is v for k, v in state.items())
    np.testing.assert_array_equal(est.predict(H3), before)


def test_a_refit_leaves_no_stale_attributes():
    H, E = smooth_problem(3 * 60)
    H3, E3 = H.reshape(60, 3, -1), E.reshape(60, 3, 3)
    est = ConfigurationEstimator.paper(n_components=4, per_segment=True).fit(H3, E3)
    est.set_params(per_segment=False).fit(H3, E3)
    assert not hasattr(est, "estimators_") and not hasattr(est, "segments_")
    est.set_params(scaling="standardize").fit(H3, E3)
    est.set_params(scaling="none").fit(H3, E3)
    assert est.scaler_ is None


# ---------------------------------------------------------------- duplicates

def test_duplicate_descriptors_with_other_angles_say_what_to_do():
    H, E = smooth_problem(100)
    Hd, Ed = np.concatenate([H, H[:5]]), np.concatenate([E, E[:5] + 0.1])
    with pytest.raises(ValueError, match=r"5 duplicate training sample.*rows 0 and 100.*"
                                         r"smoothing > 0.*drop the duplicate rows"):
        ConfigurationEstimator.paper(n_components=5).fit(Hd, Ed)
    # smoothing > 0 is a well-posed least-squares fit of the same data
    est = ConfigurationEstimator.paper(n_components=5, smoothing=1e-3).fit(Hd, Ed)
    assert np.isfinite(est.predict(H)).all()


def test_repeated_samples_are_one_node():
    H, E = smooth_problem(100)
    rep = ConfigurationEstimator.paper(n_components=5).fit(np.concatenate([H, H[:5]]),
                                                     np.concatenate([E, E[:5]]))
    ref = ConfigurationEstimator.paper(n_components=5).fit(H, E)
    Hq = smooth_problem(20, seed=8)[0]
    np.testing.assert_allclose(rep.predict(Hq), ref.predict(Hq), atol=1e-9)


@pytest.mark.parametrize("smoothing", [0.0, 1.0])
def test_constant_descriptors_are_refused_by_name(smoothing):
    H, E = smooth_problem(50)
    with pytest.raises(ValueError, match="X is constant: all 50 training descriptors are identical"):
        ConfigurationEstimator.paper(smoothing=smoothing).fit(np.ones_like(H), E)


def test_fit_rbf_turns_a_singular_system_into_advice():
    with pytest.raises(ValueError, match="RBF system is singular.*smoothing > 0"):
        fit_rbf(np.zeros((5, 2)), np.arange(10.0).reshape(5, 2), smoothing=1.0)
    with pytest.raises(ValueError, match="nodes has 4 duplicate"):
        fit_rbf(np.zeros((5, 2)), np.arange(10.0).reshape(5, 2))


# ---------------------------------------------------------------- bad input

@pytest.mark.parametrize("params, match", [
    ({"n_components": 1.5}, r"'n_components' parameter of PaperEstimator must be a float in the range \(0.0, 1.0\]"),
    ({"n_components": 0}, r"'n_components' parameter of PaperEstimator must be .* an int in the range \[1, inf\)"),
    ({"n_components": "all"}, "'n_components' parameter of PaperEstimator must be a float"),
    ({"kernel": "sinc"}, "'kernel' parameter of PaperEstimator must be a str among"),
    ({"epsilon": -1.0}, r"'epsilon' parameter of PaperEstimator must be a float in the range \(0.0, inf\) or None"),
    ({"smoothing": -0.1}, r"'smoothing' parameter of PaperEstimator must be a float in the range \[0.0, inf\)"),
    ({"smoothing": 1j}, "'smoothing' parameter of PaperEstimator must be a float"),
    ({"degree": 1.5}, r"'degree' parameter of PaperEstimator must be an int in the range \[-1, inf\) or None"),
    ({"neighbors": 0}, r"'neighbors' parameter of PaperEstimator must be an int in the range \[1, inf\)"),
    ({"target": "quaternion"}, "'target' parameter of PaperEstimator must be a str among"),
    ({"scaling": "minmax"}, "'scaling' parameter of PaperEstimator must be a str among"),
    ({"per_segment": "yes"}, "'per_segment' parameter of PaperEstimator must be an instance of 'bool'"),
])
def test_bad_parameters_fail_in_fit(params, match):
    H, E = smooth_problem(50)
    est = ConfigurationEstimator.paper(**params)  # constructing never validates
    with pytest.raises((ValueError, TypeError), match=match):
        est.fit(H, E)


def test_bad_arrays():
    H, E = smooth_problem(50)
    est = ConfigurationEstimator.paper(n_components=4)
    with pytest.raises(ValueError, match="inconsistent numbers of samples"):
        est.fit(H, E[:40])
    with pytest.raises(ValueError, match="Expected 2D array, got 1D array"):
        est.fit(H[0], E)
    with pytest.raises(ValueError, match="Input X contains infinity"):
        est.fit(np.where(H > 0.5, np.inf, H), E)
    with pytest.raises(ValueError, match="could not convert"):
        est.fit([["a"] * 3] * 50, E)
    with pytest.raises(ValueError, match="Complex data not supported"):
        est.fit(H + 1j, E)
    with pytest.raises(ValueError, match="requires y to be passed, but the target y is None"):
        est.fit(H, None)
    with pytest.raises(ValueError, match="at least"):
        est.fit(np.full_like(H, np.nan), E)
    with pytest.raises(ValueError, match="n_components=30 must be <="):
        ConfigurationEstimator.paper(n_components=30).fit(H, E)
    est.fit(H, E)
    with pytest.raises(ValueError, match="X has 5 features, but PaperEstimator is "
                                         "expecting 24 features as input"):
        est.predict(H[:, :5])
    with pytest.raises(ValueError, match="X has 5 features"):
        est.predict(H[:, :5].reshape(10, 5, 5))
    with pytest.raises(ValueError, match="Complex data not supported"):
        est.predict(H + 0j)


def test_make_pca_reads_the_variance_fraction():
    assert make_pca(1.0).n_components is None and make_pca(7).n_components == 7
    assert make_pca(0.9, whiten=True).whiten
    with pytest.raises(ValueError, match=r"\(0, 1\]"):
        make_pca(0.0)


# ---------------------------------------------------------------- properties of the maths

euler = st.tuples(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))


@given(st.lists(euler, min_size=1, max_size=8))
def test_target_encodings_round_trip(rows):
    E = np.array(rows)
    for target in ("euler", "sincos", "rotation"):
        back = estimator_base.decode_targets(estimator_base.encode_targets(E, target), target)
        np.testing.assert_allclose(np.degrees(angle_errors(back, E)), 0, atol=1e-6)
