"""The studies of snakelab.experiments and the reproduction's caching and tables.

The array-level studies run on a smooth synthetic descriptor map (an RBF can learn it),
so the tests check behaviour in seconds: more training data helps, splits are by frame
and reproducible, the follow-up retrains the high-dimensional settings, a pure-noise
descriptor is much worse than a smooth one, the cached study is reused or rebuilt.
"""

import json

import numpy as np
import pytest

from snakelab import experiments as X
from snakelab import metrics
from snakelab import reproduce as R
from snakelab.estimation import ConfigurationEstimator


@pytest.fixture(scope="module")
def smooth_data():
    rng = np.random.default_rng(0)
    n, n_seg, d = 240, 3, 40
    E = rng.uniform(-1.0, 1.0, (n, n_seg, 3))
    W = rng.normal(size=(3, d))
    H = np.tanh(E @ W) + 0.002 * rng.normal(size=(n, n_seg, d))
    return H, E


def test_frame_splits_are_reproducible_disjoint_and_nested():
    H = np.zeros((50, 3, 4))
    a = list(X.frame_splitter(0.3, 3, seed=4).split(H))
    b = list(X.frame_splitter(0.3, 3, seed=4).split(H))
    assert all(np.array_equal(x[0], y[0]) and np.array_equal(x[1], y[1])
               for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0][0], a[1][0])
    train, test = a[0]
    assert len(train) == 15 and len(test) == 35
    assert set(train).isdisjoint(test) and set(train) | set(test) == set(range(50))
    # the same seed, a larger fraction: the training frames grow, the test frames shrink
    big_train, _ = next(X.frame_splitter(0.6, 1, seed=4).split(H))
    assert set(train) <= set(big_train)
    # a generator seed draws the splitter's seed: reproducible from the generator's seed
    g1 = X.frame_splitter(0.3, 1, np.random.default_rng(9)).random_state
    assert g1 == X.frame_splitter(0.3, 1, np.random.default_rng(9)).random_state


@pytest.mark.parametrize("bad", [0.0, 1.0, -0.2, 1.5, "half"])
def test_frame_splitter_rejects_bad_fraction(bad):
    with pytest.raises(ValueError, match="train_fraction"):
        X.frame_splitter(bad)


@pytest.mark.parametrize("seed, error", [(-1, ValueError), (2**32, ValueError), (1.5, TypeError),
                                         (None, TypeError), (True, TypeError)])
def test_frame_splitter_rejects_bad_seeds(seed, error):
    with pytest.raises(error, match="seed"):
        X.frame_splitter(0.5, seed=seed)


def test_cross_validate_frames_scores_each_split(smooth_data):
    H, E = smooth_data
    cv = X.frame_splitter(0.5, 2, seed=3)
    runs = X.cross_validate_frames(ConfigurationEstimator.paper(), H, E, cv)
    assert len(runs) == 2 and all(r["n_train_frames"] == 120 for r in runs)
    # the same number as fitting and scoring by hand on the same frames
    train, test = next(cv.split(H))
    est = ConfigurationEstimator.paper().fit(H[train], E[train])
    assert runs[0]["overall"] == metrics.median_rotational_error_deg(est.predict(H[test]), E[test])
    assert runs[0]["per_segment"] == metrics.median_error_per_segment_deg(
        est.predict(H[test]), E[test]).tolist()
    assert runs[0]["n_train_samples"] == est.n_train_ and runs[0]["n_components"] == est.n_components_


def test_a_failing_fit_raises_instead_of_a_nan_score(smooth_data):
    H, E = smooth_data
    with pytest.raises(ValueError, match="fit needs at least 502 samples"):
        X.cross_validate_frames(ConfigurationEstimator(n_components=500), H, E, X.frame_splitter(0.5, 1))


def test_training_size_error_falls_with_more_data(smooth_data):
    H, E = smooth_data
    r = X.training_size_study(H, E, fractions=(0.1, 0.5, 0.9), n_permutations=2, seed=1, progress=False)
    err = r["median_error_deg"]
    assert err[0] > err[1] > 0 and err[0] > err[2]
    assert r["n_train_frames"] == [24, 120, 216]
    assert np.array(r["per_segment_median_error_deg"]).shape == (3, 3)
    assert len(r["per_permutation"][0]) == 2
    again = X.training_size_study(H, E, fractions=(0.1, 0.5, 0.9), n_permutations=2, seed=1, progress=False)
    assert again["median_error_deg"] == err


def test_pca_study_reports_dims_and_followup(smooth_data):
    H, E = smooth_data
    r = X.pca_dimensionality_study(H, E, variances=(0.3, 0.9, 0.999), n_permutations=1, progress=False)
    assert r["dims"] == sorted(r["dims"]) and r["dims"][0] < r["dims"][-1]
    assert r["best_median_error_deg"] == min(r["median_error_deg"])
    fu = r["followup"]
    assert all(d > r["best_dims"] for d in fu["dims"])
    assert len(fu["median_error_deg"]) == len(fu["variances"])


def test_descriptor_comparison_tells_smooth_from_noise(smooth_data):
    H, E = smooth_data
    noise = np.random.default_rng(1).normal(size=H.shape)
    r = X.descriptor_comparison({"smooth": H, "noise": noise}, E, n_permutations=1, progress=False)
    smooth, noisy = r["median_error_deg"]
    assert noisy > 5 * smooth
    with pytest.raises(TypeError, match="features"):
        X.descriptor_comparison({}, E)


def test_kernel_and_lookup_studies(smooth_data):
    H, E = smooth_data
    k = X.kernel_study(H, E, kernels=("thin_plate_spline", "linear"), n_permutations=1, progress=False)
    assert len(k["median_error_deg"]) == 2 and all(e > 0 for e in k["median_error_deg"])
    lt = X.lookup_table_study(H[:, :, :], E, grid_step_deg=12.0, max_dof=4)
    mem = lt["memory_vs_dof"]["bytes"]
    assert all(b2 > 5 * b1 for b1, b2 in zip(mem, mem[1:], strict=False))  # exponential in DOF
    assert lt["rbf"]["median_error_deg"] < lt["lookup_table"]["median_error_deg"]


def test_check_data_names_arguments():
    with pytest.raises(ValueError, match="H must have shape"):
        X.training_size_study(np.zeros((5, 3)), np.zeros((5, 3)))
    with pytest.raises(ValueError, match="E must have shape"):
        X.training_size_study(np.zeros((5, 3, 4)), np.zeros((5, 2, 3)))


def test_a_cached_study_is_reused_recomputed_for_other_params_and_for_an_unreadable_file(tmp_path):
    from snakelab import studies
    from snakelab.engine import Engine

    class Data:
        key = "k"

    class Calls:  # an object, not a plain constant: no part of the code fingerprint
        n = 0

        def __call__(self):
            self.n += 1
            return {"value": np.float64(1.5), "list": np.arange(3)}

    calls = Calls()
    study = studies.Study("demo", lambda ctx: calls(), lambda ctx: {"p": ctx.seed}, plan=False)

    def n_calls():
        return calls.n

    def run(seed):
        ctx = studies.StudyContext(level="quick", seed=seed, cache_dir=tmp_path, n_jobs=1, progress=False,
                                   dataset=Data(), H=None, E=None, H_ref=None, E_ref=None, engine=Engine(tmp_path))
        return studies.run([study], ctx, {})[0]["demo"]

    assert run(1) == run(1) == {"value": 1.5, "list": [0, 1, 2]} and n_calls() == 1
    run(2)  # another manifest: recomputed
    assert n_calls() == 2
    (path,) = [p for p in (tmp_path / "experiments").glob("demo-*.json")
               if json.loads(p.read_text())["manifest"]["p"] == 1]
    path.write_text("{not json")
    with pytest.warns(UserWarning, match="unreadable"):
        run(1)
    assert n_calls() == 3


def test_level_is_checked():
    with pytest.raises(ValueError, match="level must be one of"):
        R.run_studies("huge")


@pytest.fixture(scope="module")
def tiny_physics(tmp_path_factory):
    cache_dir = tmp_path_factory.mktemp("cache")
    # the read-only constant itself, as reproduce passes it (benchmark_dataset copies it to a dict)
    ds = X.benchmark_dataset(16, seed=3, shapes="physics",
                             physics_options=X.PHYSICS_BENCHMARK["physics_options"],
                             cache_dir=cache_dir, n_jobs=1, progress=False)
    H = X.benchmark_features(ds, n_jobs=1, progress=False, cache_dir=cache_dir)
    ideal = X.benchmark_dataset(16, seed=4, cache_dir=cache_dir, n_jobs=1, progress=False)
    H_ideal = X.benchmark_features(ideal, n_jobs=1, progress=False, cache_dir=cache_dir)
    return ds, H, (H_ideal, ideal.targets)


def test_physics_study_compares_model_and_vision_on_the_same_frames(tiny_physics, smooth_data):
    ds, H, extra = tiny_physics
    r = X.physics_study(ds, H, n_permutations=1, progress=False, extra_train=extra)
    # a 0.1 N tip load bends the robot away from its commanded arcs, more at the tip
    model = r["model_error_deg_per_segment"]
    assert min(model) > 0.5 and model[2] > model[0]
    assert len(r["vision_error_deg_per_segment"]) == 3
    assert r["n_extra_train_frames"] == 16
    with pytest.raises(ValueError, match="extra_train"):
        X.physics_study(ds, H, n_permutations=1, progress=False, extra_train=smooth_data)


def test_benchmark_constants_are_read_only_all_the_way_down():
    for constant, nested in ((X.PAPER, None), (X.STANDARD_BENCHMARK, "render_options"),
                             (X.PHYSICS_BENCHMARK, "physics_options")):
        key = next(iter(constant))
        with pytest.raises(TypeError):
            constant[key] = 0
        if nested is not None:
            with pytest.raises(TypeError):
                constant[nested]["extra"] = 1.0
    assert X.PAPER["median_error_deg_at_10pct"] == 2.77 and X.PAPER["best_pca_variance"] == (0.80, 0.85)
    copy = dict(X.STANDARD_BENCHMARK, n_frames=10)  # an editable copy, as a notebook would make
    assert copy["n_frames"] == 10 and X.STANDARD_BENCHMARK["n_frames"] == 3483


def test_the_physics_frames_are_those_of_the_benchmark_options(tiny_physics):
    ds, _, _ = tiny_physics
    assert ds.manifest["physics_options"] == {"tip_load": 0.1}


def test_physics_study_needs_physics_frames(tmp_path):
    ds = X.benchmark_dataset(4, seed=3, cache_dir=tmp_path, n_jobs=1, progress=False)
    assert ds.manifest["render_options"]["background"] == "bench"
    assert ds.manifest["render_options"]["noise_sigma"] == 3.0
    with pytest.raises(ValueError, match="shapes='physics'"):
        X.physics_study(ds, np.zeros((4, 3, 240)))


def test_stability_study_on_rendered_segments(tiny_physics):
    ds, _, _ = tiny_physics
    r = X.stability_study(ds, n_examples=2, noise_levels=(0.5, 1.0, 2.0, 4.0), n_trials=40, seed=0)
    assert r["n_examples"] == 2 and len(r["mean_pd"]) == 4
    assert np.all(np.diff(r["mean_pd"]) > 0) and r["slope"] > 0  # PD grows with centre noise
    again = X.stability_study(ds, n_examples=2, noise_levels=(0.5, 1.0, 2.0, 4.0), n_trials=40, seed=0)
    assert again["mean_pd"] == r["mean_pd"]


def test_cli_reproduce_rejects_a_bad_seed(capsys):
    from snakelab.__main__ import main

    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "--quick", "--seed", "-1", "--no-progress"])
    assert exc.value.code == 2
    assert "seed must be a non-negative integer" in capsys.readouterr().err
