"""The estimators predict what they predicted before the estimation package was split into modules.

``tests/fixtures/estimators-before.npz`` holds the predictions of the cascade (cross-validated,
with geometry; fixed weights with a partitioned RBF and chained descriptors; one segment per
frame), the paper's method (pooled, per segment, whitened with (cos, sin) targets) and the
look-up table on a tiny seeded synthetic set, written by the code as it was before. The
geometry also holds the base found in each frame (jittered as a registration is, never
beyond the training frames' own jitter in a test frame here), which the cascade must then
leave where it learned it. The estimators of today must reproduce them bit for bit. Run this
file as a script to see how the fixture was made (it writes ``estimators-now.npz`` beside the
fixture, never over it).
"""

from pathlib import Path

import numpy as np
import pytest

from snakelab.estimation import ConfigurationEstimator
from snakelab.lookup_table import LookupTableEstimator
from snakelab.robot import Robot

FIXTURE = Path(__file__).resolve().parent / "fixtures" / "estimators-before.npz"


def synthetic_frames(n=90, seed=3, d=14):
    """Frames of a 3-segment robot: descriptors from each segment's bend, image geometry, angles."""
    rng = np.random.default_rng(seed)
    configs = np.stack([np.pi / 2 - rng.uniform(0.05, 0.7, (n, 3)), rng.uniform(-np.pi, np.pi, (n, 3))], -1)
    robot = Robot()
    E = robot.euler_targets(configs)
    bend = np.pi / 2 - configs[..., 0]
    v = np.stack([bend * np.cos(configs[..., 1]), bend * np.sin(configs[..., 1])], -1)
    A = np.random.default_rng(seed + 1).normal(size=(2, d))
    H = np.tanh(v @ A) + 0.3 * np.sin(v @ A[:, ::-1]) + rng.normal(0.0, 0.01, (n, 3, d))
    pos = robot.shape(configs, s=np.array([0.5, 1.0])).disk_centers
    G = np.empty((n, 3, 2, 7))
    starts = np.concatenate([np.zeros_like(pos[..., :1, 1, :]), pos[..., :-1, 1, :]], axis=-2)
    for c, shift in enumerate((0.0, 6.0)):
        G[..., c, 0] = 4000 * pos[..., 0, 0] + 320 + shift
        G[..., c, 1] = -4000 * pos[..., 0, 2] + 400
        G[..., c, 2] = 4000 * (0.7 * pos[..., 0, 0] + 0.3 * pos[..., 1, 0]) + 320 + shift
        G[..., c, 3] = -4000 * (0.7 * pos[..., 0, 2] + 0.3 * pos[..., 1, 2]) + 400
        G[..., c, 4] = 40.0 + rng.normal(0.0, 1.0, n)[:, None]
    found = np.random.default_rng(seed + 2).normal(0.0, 0.5, (n, 3, 2, 2))  # the base found in each frame
    G[..., 5] = 4000 * starts[..., None, 0] + 320 + np.array([0.0, 6.0]) + found[..., 0]
    G[..., 6] = -4000 * starts[..., None, 2] + 400 + found[..., 1]
    G[..., 1:, :, 5:] = np.nan       # filled for segment 1 only
    H[[2, 11], 1] = np.nan       # segment 2 hidden in two training frames
    G[[2, 11], 1] = np.nan
    G[[2, 11], 0, :, 5:] = np.nan    # ... nor the base in one of them
    return H, E, G, configs


def predictions() -> dict:
    """Every estimator's predictions on the test frames (some with a hidden segment)."""
    H, E, G, configs = synthetic_frames()
    tr, te = slice(0, 70), slice(70, None)
    Ht, Gt = H[te].copy(), G[te].copy()
    Ht[[1, 5], 1], Gt[[1, 5], 1] = np.nan, np.nan          # a hidden parent: the fallback path
    Gt[[1, 5], 0, :, 5:] = np.nan                          # (and the base not found)
    Ht[3, 0], Gt[3, 0] = np.nan, np.nan
    out = {}
    cascade = ConfigurationEstimator(cv_frames=40).fit(H[tr], E[tr], geometry=G[tr])
    out["cascade"] = cascade.predict(Ht, geometry=Gt)
    fixed = ConfigurationEstimator(n_components=0.95, parent_weight=0.3, junction_weight=0.3, chained=2,
                                   cell_size=30, local_size=60, target="rotation")
    out["cascade_fixed"] = fixed.fit(H[tr], E[tr], geometry=G[tr]).predict(Ht, geometry=Gt)
    one = ConfigurationEstimator(n_components=5, junction_weight=0.0)
    out["cascade_2d"] = one.fit(H[tr, 0], E[tr, 0, 0]).predict(H[te, 0])
    out["paper"] = ConfigurationEstimator.paper().fit(H[tr], E[tr]).predict(Ht)
    out["paper_per_segment"] = ConfigurationEstimator.paper(n_components=6, per_segment=True).fit(
        H[tr], E[tr]).predict(Ht)
    out["paper_whiten_sincos"] = ConfigurationEstimator.paper(
        n_components=0.95, scaling="whiten", target="sincos", kernel="cubic").fit(H[tr], E[tr]).predict(Ht)
    out["paper_standardize_partitioned"] = ConfigurationEstimator.paper(
        n_components=8, scaling="standardize", cell_size=60, local_size=120).fit(H[tr], E[tr]).predict(Ht)
    lut = LookupTableEstimator(n_components=None, grid_step=np.radians(4.0))
    out["lookup_table"] = lut.fit(H[tr, 0], configs[tr, 0]).predict(Ht[:, 0])
    return out


@pytest.fixture(scope="module")
def now():
    return predictions()


@pytest.mark.parametrize("name", ["cascade", "cascade_fixed", "cascade_2d", "paper", "paper_per_segment",
                                  "paper_whiten_sincos", "paper_standardize_partitioned", "lookup_table"])
def test_predictions_are_those_of_the_code_before_the_split(now, name):
    with np.load(FIXTURE, allow_pickle=False) as before:
        expected = before[name]
    assert now[name].shape == expected.shape
    assert np.isnan(expected).any() == (name not in ("cascade_2d",))  # the NaN paths are pinned too
    np.testing.assert_array_equal(now[name], expected)


if __name__ == "__main__":
    target = FIXTURE.with_name("estimators-now.npz")
    np.savez(target, **predictions())
    print(f"wrote {target}")
