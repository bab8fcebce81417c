"""Tests of snakelab.lookup_table: the predecessor's tabulated forward map and its memory."""

import numpy as np
import pytest

from snakelab import kinematics
from snakelab.lookup_table import LookupTableEstimator, lookup_table_bytes
from snakelab.metrics import wrap_angle

D = np.radians


def smooth_problem(n, d=24, seed=0, span=0.8):
    rng = np.random.default_rng(seed)
    E = rng.uniform(-span, span, (n, 3))
    A = np.random.default_rng(99).normal(size=(3, d))
    return np.tanh(E @ A), E


def two_dof_problem(n, seed):
    """The predecessor's setting: one segment, psi = [theta_L, delta] -> descriptors."""
    rng = np.random.default_rng(seed)
    C = np.stack([rng.uniform(D(45), D(90), n), rng.uniform(-0.8, 0.8, n)], -1)
    R = kinematics.segment_rotation(C[:, 0], C[:, 1])
    H = np.concatenate([R.reshape(n, 9), np.tanh(R.reshape(n, 9) @ np.ones((9, 6)))], 1)
    return H, C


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


def test_one_coordinate_keeps_the_layout_of_y():
    H, C = two_dof_problem(300, 1)
    lut = LookupTableEstimator(n_components=None, grid_step=D(1.0)).fit(H, C[:, 1])
    assert lut.predict(H[:7]).shape == (7,) and not lut.outputs_2d_
    assert lut.fit(H, C[:, 1:]).predict(H[:7]).shape == (7, 1)


def test_five_angles_at_a_coarse_grid():
    # scikit-learn's multi-output check uses targets of hundreds of rad (a table far
    # above max_entries); with angles the same estimator handles five outputs
    rng = np.random.default_rng(2)
    C = rng.uniform(-0.5, 0.5, (200, 5))
    H = np.tanh(C @ rng.normal(size=(5, 12)))
    lut = LookupTableEstimator(n_components=None, grid_step=0.25).fit(H, C)
    assert lut.predict(H[:4]).shape == (4, 5) and lut.predict(H).dtype == np.float64


def test_repeated_configurations_are_one_node_at_the_mean_descriptor():
    # configurations on a grid, each seen twice with descriptor noise
    H, C = two_dof_problem(150, 3)
    noise = np.random.default_rng(4).normal(scale=1e-3, size=H.shape)
    twice = LookupTableEstimator(n_components=None, grid_step=D(2.0)).fit(
        np.concatenate([H + noise, H - noise]), np.concatenate([C, C]))
    # the forward map passes through the mean eigen-features of each pair (PCA is affine,
    # so that is the eigen-features of the noise-free descriptor)
    np.testing.assert_allclose(twice.forward_(C[:20]), twice.pca_.transform(H[:20]), atol=1e-8)
    assert np.all(np.isfinite(twice.table_features_))


def test_lookup_table_refuses_huge_tables():
    H, E = smooth_problem(200)
    with pytest.raises(ValueError, match="max_entries"):
        LookupTableEstimator(grid_step=D(0.5), max_entries=10_000).fit(H, E)
    with pytest.raises(ValueError, match="'grid_step' parameter of LookupTableEstimator must be a float in the range"):
        LookupTableEstimator(grid_step=0).fit(H, E)
    with pytest.raises(ValueError, match="inconsistent numbers of samples"):
        LookupTableEstimator().fit(H, E[:10])
    with pytest.raises(ValueError, match="requires y to be passed"):
        LookupTableEstimator().fit(H, None)
    lut = LookupTableEstimator(grid_step=D(6.0)).fit(H, E)
    with pytest.raises(ValueError, match="X has 5 features, but LookupTableEstimator is expecting 24"):
        lut.predict(H[:, :5])


def test_a_failed_refit_leaves_the_old_table_intact():
    # a fit refused by the table-size check must not replace the PCA either
    H, E = smooth_problem(200)
    lut = LookupTableEstimator(grid_step=D(6.0)).fit(H[:150], E[:150])
    before = lut.predict(H[150:])
    state = {k: v for k, v in vars(lut).items() if k.endswith("_")}
    Hb, Eb = smooth_problem(120, d=24, seed=7, span=1.2)
    with pytest.raises(ValueError, match="max_entries"):
        lut.set_params(grid_step=D(0.5), max_entries=1000).fit(Hb, Eb)
    assert all(vars(lut)[k] is v for k, v in state.items())
    np.testing.assert_array_equal(lut.set_params(grid_step=D(6.0)).predict(H[150:]), before)
