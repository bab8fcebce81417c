"""Tests of snakelab.partitioned_rbf: the global case is SciPy's, cells interpolate, save/load round trip."""

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import RBFInterpolator

from snakelab import persistence
from snakelab.eigen_rbf import fit_rbf
from snakelab.partitioned_rbf import PartitionedRBF


def smooth(x):
    return np.stack([np.sin(2 * x[:, 0]) * np.cos(x[:, 1]), x[:, 0] * x[:, 1]], axis=1)


def nodes(n, seed=0):
    return np.random.default_rng(seed).uniform(-1, 1, (n, 2))


def test_one_cell_is_exactly_scipys_global_interpolator():
    X = nodes(300)
    ours = PartitionedRBF(X, smooth(X), local_size=300, kernel="cubic")
    ref = RBFInterpolator(X, smooth(X), kernel="cubic")
    Q = nodes(50, seed=1)
    assert ours.n_cells == 1
    np.testing.assert_array_equal(ours(Q), ref(Q))


def test_cells_interpolate_their_nodes_and_are_accurate_between_them():
    X = nodes(2400)
    rbf = PartitionedRBF(X, smooth(X), cell_size=300, local_size=600, kernel="cubic")
    assert rbf.n_cells == 8 and rbf.n_nodes == 2400
    # every node is in its nearest centre's local set (the cell's own nodes are nearest)
    np.testing.assert_allclose(rbf(X), smooth(X), atol=1e-8)
    Q = nodes(400, seed=2) * 0.95
    global_err = np.abs(RBFInterpolator(X, smooth(X), kernel="cubic")(Q) - smooth(Q))
    local_err = np.abs(rbf(Q) - smooth(Q))
    assert np.median(local_err) < 2 * np.median(global_err) + 1e-6


def test_a_query_goes_to_its_nearest_centre():
    X = nodes(1200)
    rbf = PartitionedRBF(X, smooth(X), cell_size=200, local_size=400)
    Q = nodes(100, seed=3)
    d = np.linalg.norm(Q[:, None] - rbf.centers[None], axis=2)
    np.testing.assert_array_equal(rbf.cell_of(Q), np.argmin(d, axis=1))
    one = rbf(Q)
    for j in np.unique(rbf.cell_of(Q)):
        rows = rbf.cell_of(Q) == j
        np.testing.assert_array_equal(one[rows], rbf.models[j](Q[rows]))


def test_the_same_seed_gives_the_same_cells():
    X = nodes(1500)
    a = PartitionedRBF(X, smooth(X), cell_size=300, local_size=600, random_state=3)
    b = PartitionedRBF(X, smooth(X), cell_size=300, local_size=600, random_state=3)
    np.testing.assert_array_equal(a.centers, b.centers)
    np.testing.assert_array_equal(a(X[:20]), b(X[:20]))


@settings(max_examples=10, deadline=None)
@given(st.integers(40, 400), st.integers(1, 3))
def test_save_load_round_trip_is_bit_identical(n, dims):
    rng = np.random.default_rng(n)
    X = rng.normal(size=(n, dims))
    y = np.sin(X).sum(axis=1)
    rbf = PartitionedRBF(X, y, cell_size=30, local_size=60, kernel="cubic")
    with tempfile.TemporaryDirectory() as tmp:
        back = persistence.load(persistence.save(rbf, Path(tmp) / "rbf"), kind=PartitionedRBF)
    Q = rng.normal(size=(25, dims))
    np.testing.assert_array_equal(back(Q), rbf(Q))
    assert back.n_cells == rbf.n_cells and back.nbytes == rbf.nbytes


def test_1d_values_keep_their_shape():
    X = nodes(500)
    rbf = PartitionedRBF(X, smooth(X)[:, 0], cell_size=100, local_size=200)
    assert rbf(X[:7]).shape == (7,)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="nodes must have shape"):
        PartitionedRBF(np.zeros(5), np.zeros(5))
    with pytest.raises(ValueError, match="cell_size must be an integer >= 1"):
        PartitionedRBF(nodes(10), np.zeros(10), cell_size=0)


def test_fit_rbf_partitions_on_request_and_refuses_both_local_schemes():
    X = nodes(800)
    rbf, eps = fit_rbf(X, smooth(X), kernel="cubic", cell_size=200, local_size=400)
    assert isinstance(rbf, PartitionedRBF) and rbf.n_cells == 4 and eps == 1.0
    with pytest.raises(ValueError, match="neighbors .* and cell_size .* are alternatives"):
        fit_rbf(X, smooth(X), cell_size=200, local_size=400, neighbors=10)
    with pytest.raises(ValueError, match=r"local_size \(100\) must be >= cell_size \(200\)"):
        fit_rbf(X, smooth(X), cell_size=200, local_size=100)
