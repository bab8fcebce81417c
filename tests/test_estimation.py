"""Tests of snakelab.estimation: PCA + RBF estimator, look-up table baseline."""

import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from sklearn.base import clone
from sklearn.decomposition import PCA
from sklearn.exceptions import NotFittedError
from sklearn.model_selection import GridSearchCV, KFold, cross_val_score
from sklearn.utils.estimator_checks import (
    check_no_attributes_set_in_init,
    check_parameters_default_constructible,
)

from snakelab import kinematics
from snakelab.estimation import (
    KERNELS,
    ConfigurationEstimator,
    LookupTableEstimator,
    lookup_table_bytes,
    pool_segments,
    unpool_segments,
)
from snakelab.metrics import angle_errors, median_rotational_error_deg, wrap_angle

D = np.radians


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
    est = ConfigurationEstimator(n_components=None).fit(H[:700], E[:700])
    assert est.n_components_ == H.shape[1]
    # exact at the nodes (smoothing 0), accurate between them
    np.testing.assert_allclose(est.predict(H[:50]), E[:50], atol=1e-6)
    assert median_rotational_error_deg(est.predict(H[700:]), E[700:]) < 0.5


def test_reproduces_linear_functions_of_the_eigen_features_exactly():
    # thin-plate RBF with degree-1 tail (eq. 13) reproduces affine maps everywhere
    rng = np.random.default_rng(1)
    H = rng.normal(size=(150, 12))
    est0 = ConfigurationEstimator(n_components=5)
    L = PCA(n_components=5, svd_solver="full").fit(H).transform(H)
    W = rng.normal(size=(5, 3)) * 0.1
    E = L @ W + 0.2
    est0.fit(H, E)
    Hq = rng.normal(size=(40, 12))
    Lq = PCA(n_components=5, svd_solver="full").fit(H).transform(Hq)
    np.testing.assert_allclose(est0.predict(Hq), wrap_angle(Lq @ W + 0.2), atol=1e-8)


def test_eigen_features_are_eq_11():
    H, E = smooth_problem(200)
    est = ConfigurationEstimator(n_components=6).fit(H, E)
    pca = PCA(n_components=6, svd_solver="full").fit(H)
    np.testing.assert_allclose(est.transform(H), pca.transform(H), atol=1e-9)
    np.testing.assert_allclose(est.transform(H), (H - H.mean(0)) @ est.components_.T, atol=1e-9)


@pytest.mark.parametrize("fraction", [0.5, 0.8, 0.95])
def test_variance_fraction_picks_the_fewest_components(fraction):
    H, E = smooth_problem(300)
    est = ConfigurationEstimator(n_components=fraction).fit(H, E)
    s = np.linalg.svd(H - H.mean(0), compute_uv=False) ** 2
    cum = np.cumsum(s) / s.sum()
    assert est.n_components_ == int(np.searchsorted(cum, fraction) + 1)
    assert est.explained_variance_ratio_.sum() >= fraction


@pytest.mark.parametrize("kernel", KERNELS)
def test_every_kernel_fits_and_predicts(kernel):
    H, E = smooth_problem(300)
    est = ConfigurationEstimator(n_components=8, kernel=kernel, smoothing=1e-6,
                                 degree=1 if kernel != "quintic" else 2).fit(H[:250], E[:250])
    err = median_rotational_error_deg(est.predict(H[250:]), E[250:])
    assert np.isfinite(err) and err < 10.0
    assert est.epsilon_ > 0


@pytest.mark.parametrize("target", ["euler", "sincos", "rotation"])
@pytest.mark.parametrize("scaling", ["none", "standardize", "whiten"])
def test_targets_and_scalings(target, scaling):
    H, E = smooth_problem(500)
    est = ConfigurationEstimator(n_components=0.99, target=target, scaling=scaling)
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
        est = ConfigurationEstimator(n_components=None, target=target).fit(H[:500], E[:500])
        errs[target] = np.degrees(np.max(angle_errors(est.predict(H[500:]), E[500:])))
    assert errs["sincos"] < 1.0 and errs["rotation"] < 1.0
    assert errs["euler"] > 20.0


# ---------------------------------------------------------------- NaN handling

def test_nan_rows_are_skipped_in_fit_and_nan_in_predict():
    H, E = smooth_problem(400)
    Hn = H.copy()
    Hn[::7, 3] = np.nan
    est = ConfigurationEstimator(n_components=10).fit(Hn, E)
    ref = ConfigurationEstimator(n_components=10).fit(H[np.isfinite(Hn).all(1)],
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
    ConfigurationEstimator(n_components=5).fit(H, E)
    E[1] = np.nan
    with pytest.raises(ValueError, match="E must be finite"):
        ConfigurationEstimator(n_components=5).fit(H, E)


# ---------------------------------------------------------------- frames and per-segment models

def test_frame_input_pools_segments():
    H, E = smooth_problem(3 * 120)
    H3, E3 = H.reshape(120, 3, -1), E.reshape(120, 3, 3)
    est = ConfigurationEstimator(n_components=8).fit(H3, E3)
    flat = ConfigurationEstimator(n_components=8).fit(H, E)
    np.testing.assert_allclose(est.predict(H3), flat.predict(H).reshape(120, 3, 3))


def test_per_segment_models():
    H, E = smooth_problem(3 * 150)
    H3, E3 = H.reshape(150, 3, -1), E.reshape(150, 3, 3)
    H3[4, 1] = np.nan
    est = ConfigurationEstimator(n_components=6, per_segment=True).fit(H3, E3)
    assert len(est.estimators_) == 3 and est.segments_.tolist() == [0, 1, 2]
    assert est.n_skipped_ == 1
    P = est.predict(H3)
    assert P.shape == (150, 3, 3) and np.all(np.isnan(P[4, 1])) and np.isfinite(P[4, 0]).all()
    for k in range(3):
        ok = np.isfinite(H3[:, k]).all(1)
        ref = ConfigurationEstimator(n_components=6).fit(H3[ok, k], E3[ok, k])
        np.testing.assert_allclose(P[ok, k], ref.predict(H3[ok, k]))
    # the same with flat rows and explicit segment indices
    Hp, Ep, seg = pool_segments(H3, E3)
    est2 = ConfigurationEstimator(n_components=6, per_segment=True).fit(Hp, Ep, segments=seg)
    np.testing.assert_allclose(est2.predict(Hp, segments=seg).reshape(150, 3, 3), P)
    with pytest.raises(ValueError, match="per_segment=True needs"):
        est2.predict(Hp)
    with pytest.raises(ValueError, match="not seen in fit"):
        est2.predict(Hp[:2], segments=np.array([0, 7]))
    with pytest.raises(ValueError, match="transform"):
        est2.transform(Hp)


# ---------------------------------------------------------------- scikit-learn API

def test_sklearn_conventions():
    est = ConfigurationEstimator(n_components=7, kernel="cubic", smoothing=0.1)
    check_parameters_default_constructible("ConfigurationEstimator", est)
    check_no_attributes_set_in_init("ConfigurationEstimator", est)
    check_no_attributes_set_in_init("LookupTableEstimator", LookupTableEstimator())
    c = clone(est)
    assert c.get_params() == est.get_params() and c is not est
    H, E = smooth_problem(120)
    assert est.fit(H, E) is est
    assert not hasattr(c, "rbf_")
    with pytest.raises(NotFittedError):
        c.predict(H)


def test_cross_val_score_and_grid_search():
    H, E = smooth_problem(3 * 100)
    H3, E3 = H.reshape(100, 3, -1), E.reshape(100, 3, 3)
    scores = cross_val_score(ConfigurationEstimator(n_components=8), H3, E3,
                             cv=KFold(3, shuffle=True, random_state=0))
    assert scores.shape == (3,) and np.all(scores < 0) and np.all(scores > -10)
    grid = GridSearchCV(ConfigurationEstimator(),
                        {"n_components": [1, 10], "smoothing": [0.0, 1e-3]}, cv=3).fit(H, E)
    assert grid.best_params_["n_components"] == 10  # one eigen-feature cannot hold 3 angles
    assert grid.best_estimator_.predict(H[:5]).shape == (5, 3)


# ---------------------------------------------------------------- persistence

@pytest.mark.parametrize("params", [
    {},
    {"n_components": 5, "kernel": "gaussian", "smoothing": 1e-3, "target": "sincos"},
    {"n_components": 0.9, "target": "rotation", "scaling": "standardize"},
    {"n_components": 6, "scaling": "whiten", "neighbors": 30},
    {"n_components": 6, "per_segment": True},
])
def test_save_load_gives_identical_predictions(tmp_path, params):
    H, E = smooth_problem(3 * 80)
    H3, E3 = H.reshape(80, 3, -1), E.reshape(80, 3, 3)
    H3[3, 2] = np.nan
    est = ConfigurationEstimator(**params).fit(H3, E3)
    npz, js = est.save(tmp_path / "model")
    assert npz.suffix == ".npz" and js.suffix == ".json"
    manifest = json.loads(js.read_text())
    assert manifest["params"] == est.get_params()
    with np.load(npz, allow_pickle=False) as data:  # plain arrays, no pickled objects
        assert all(data[k].dtype != object for k in data.files)
    with np.load(npz, allow_pickle=False) as data:
        stored = sum(data[k].nbytes for k in data.files if k != "segments_")
    assert est.nbytes() == stored
    back = ConfigurationEstimator.load(tmp_path / "model.npz")
    assert back.get_params() == est.get_params()
    Hq = smooth_problem(3 * 30, seed=7)[0].reshape(30, 3, -1)
    Hq[0, 0] = np.nan
    np.testing.assert_array_equal(back.predict(Hq), est.predict(Hq))


def test_load_rejects_foreign_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="manifest"):
        ConfigurationEstimator.load(tmp_path / "missing")
    (tmp_path / "x.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(ValueError, match="not a saved ConfigurationEstimator"):
        ConfigurationEstimator.load(tmp_path / "x")
    with pytest.raises(NotFittedError):
        ConfigurationEstimator().save(tmp_path / "y")


# ---------------------------------------------------------------- bad input

@pytest.mark.parametrize("params, match", [
    ({"n_components": 1.5}, r"n_components .* \(0, 1\]"),
    ({"n_components": 0}, "n_components must be an integer >= 1"),
    ({"n_components": "all"}, "n_components must be a float"),
    ({"kernel": "sinc"}, "kernel must be one of"),
    ({"epsilon": -1.0}, "epsilon must be None or a positive float"),
    ({"smoothing": -0.1}, "smoothing must be a float >= 0"),
    ({"degree": 1.5}, "degree must be None or an integer >= -1"),
    ({"neighbors": 0}, "neighbors must be an integer >= 1"),
    ({"target": "quaternion"}, "target must be one of"),
    ({"scaling": "minmax"}, "scaling must be one of"),
    ({"per_segment": "yes"}, "per_segment must be True or False"),
])
def test_bad_parameters_fail_in_fit(params, match):
    H, E = smooth_problem(50)
    est = ConfigurationEstimator(**params)  # constructing never validates
    with pytest.raises((ValueError, TypeError), match=match):
        est.fit(H, E)


def test_bad_arrays():
    H, E = smooth_problem(50)
    est = ConfigurationEstimator(n_components=4)
    with pytest.raises(ValueError, match=r"E must have shape \(50, 3\)"):
        est.fit(H, E[:, :2])
    with pytest.raises(ValueError, match="H must have shape"):
        est.fit(H[0], E)
    with pytest.raises(ValueError, match="inf"):
        est.fit(np.where(H > 0.5, np.inf, H), E)
    with pytest.raises(TypeError, match="H must be numeric"):
        est.fit([["a"] * 3] * 50, E)
    with pytest.raises(ValueError, match="at least"):
        est.fit(np.full_like(H, np.nan), E)
    with pytest.raises(ValueError, match="n_components=30 must be <="):
        ConfigurationEstimator(n_components=30).fit(H, E)
    est.fit(H, E)
    with pytest.raises(ValueError, match="fitted with 24"):
        est.predict(H[:, :5])


# ---------------------------------------------------------------- the look-up table predecessor

def test_lookup_table_bytes_hand_computed():
    # 90 deg at 3 deg: 31 nodes per axis; 10 features + q coordinates, 8 bytes each
    assert lookup_table_bytes(1, D(3), D(90), 10) == 31 * 11 * 8
    assert lookup_table_bytes(2, D(3), D(90), 10) == 31 ** 2 * 12 * 8
    assert lookup_table_bytes(3, D(3), D(90), 10) == 31 ** 3 * 13 * 8
    # one span per coordinate: a segment's [theta_L, delta] over 45 and 360 deg
    assert lookup_table_bytes(2, D(3), [D(45), D(360)], 10) == 16 * 121 * 12 * 8
    sizes = [lookup_table_bytes(q, D(3), D(90), 30) for q in range(1, 7)]
    assert all(b / a > 30 for a, b in zip(sizes, sizes[1:], strict=False))
    with pytest.raises(ValueError, match="grid_step"):
        lookup_table_bytes(2, 0.0, 1.0, 10)
    with pytest.raises(ValueError, match="span must be"):
        lookup_table_bytes(2, 0.1, [1.0, 2.0, 3.0], 10)


def two_dof_problem(n, seed):
    """The predecessor's setting: one segment, psi = [theta_L, delta] -> descriptors."""
    rng = np.random.default_rng(seed)
    C = np.stack([rng.uniform(D(45), D(90), n), rng.uniform(-0.8, 0.8, n)], -1)
    R = kinematics.segment_rotation(C[:, 0], C[:, 1])
    H = np.concatenate([R.reshape(n, 9), np.tanh(R.reshape(n, 9) @ np.ones((9, 6)))], 1)
    return H, C


def test_lookup_table_recovers_two_dof_configurations():
    H, C = two_dof_problem(700, 0)
    lut = LookupTableEstimator(n_components=None, grid_step=D(1.0))
    lut.fit(H[:600], C[:600])
    assert lut.table_configs_.shape[1] == 2
    assert lut.table_bytes_ == lut.table_configs_.nbytes + lut.table_features_.nbytes
    assert lut.table_configs_.shape[0] <= lut.full_table_entries_
    err = np.degrees(np.abs(wrap_angle(lut.predict(H[600:]) - C[600:])))
    assert np.median(err) < 1.0
    assert lut.score(H[600:], C[600:]) == pytest.approx(-np.median(err))
    Hq = H[600:605].copy()
    Hq[1] = np.nan
    P = lut.predict(Hq)
    assert np.isnan(P[1]).all() and np.isfinite(P[[0, 2, 3, 4]]).all()


def test_lookup_table_refuses_huge_tables():
    H, E = smooth_problem(200)
    with pytest.raises(ValueError, match="max_entries"):
        LookupTableEstimator(grid_step=D(0.5), max_entries=10_000).fit(H, E)
    with pytest.raises(ValueError, match="grid_step must be a positive angle"):
        LookupTableEstimator(grid_step=0).fit(H, E)
    with pytest.raises(ValueError, match=r"C must have shape \(200, q\)"):
        LookupTableEstimator().fit(H, E[:10])


# ---------------------------------------------------------------- properties of the maths

euler = st.tuples(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))


@given(st.lists(euler, min_size=1, max_size=8))
def test_target_encodings_round_trip(rows):
    from snakelab.estimation import _decode_targets, _encode_targets

    E = np.array(rows)
    for target in ("euler", "sincos", "rotation"):
        back = _decode_targets(_encode_targets(E, target), target)
        np.testing.assert_allclose(np.degrees(angle_errors(back, E)), 0, atol=1e-6)
