"""Tests of snakelab.engine: units whose results do not depend on the workers, cached by the code
that computes them, references instead of arrays, peak memory, the dask backend's address checks."""

import functools
import importlib
import json
import pickle
import subprocess
import sys
import textwrap
from functools import partial

import numpy as np
import pytest

from snakelab import cache, dataset, engine, experiments, features
from snakelab.engine import Engine, Unit
from snakelab.estimation import ConfigurationEstimator


@pytest.fixture(scope="module")
def smooth_data():
    rng = np.random.default_rng(0)
    n, n_seg, d = 120, 3, 30
    E = rng.uniform(-1.0, 1.0, (n, n_seg, 3))
    H = np.tanh(E @ rng.normal(size=(3, d))) + 0.002 * rng.normal(size=(n, n_seg, d))
    H[5, 1] = np.nan  # a segment not seen
    return H, E


def _bytes(result) -> str:
    return json.dumps(engine.without_timings(result), sort_keys=True)


def _plans(H, E):
    from snakelab.experiments import paper

    return {"training_size": paper.training_size_plan(H, E, (0.3, 0.6), 2, seed=3),
            "pca": paper.pca_dimensionality_plan(H, E, (0.5, 0.9, 0.99), n_permutations=2, seed=3),
            "kernels": paper.kernel_plan(H, E, ("linear", "cubic", "thin_plate_spline"), n_permutations=2, seed=3)}


def test_the_same_seed_gives_the_same_bytes_on_one_worker_and_on_two(smooth_data):
    H, E = smooth_data
    one = Engine(n_jobs=1).run_plans(_plans(H, E))
    two = Engine(n_jobs=2).run_plans(_plans(H, E))
    assert _bytes(one) == _bytes(two)
    # and the same bytes as each study run on its own, in this process
    alone = experiments.training_size_study(H, E, (0.3, 0.6), 2, seed=3, progress=False)
    assert _bytes(alone) == _bytes(one["training_size"])


def test_stability_examples_draw_their_own_noise_whatever_runs_beside_them(tmp_path):
    from snakelab.experiments import paper

    ds = dataset.make_dataset(3, seed=2, cache_dir=tmp_path, n_jobs=1, progress=False)
    kw = dict(n_examples=3, noise_levels=(0.5, 1.0, 2.0), n_trials=30, seed=7)
    one = Engine(n_jobs=1).run_plan(paper.stability_plan(ds, **kw))
    two = Engine(n_jobs=2).run_plan(paper.stability_plan(ds, **kw))
    assert _bytes(one) == _bytes(two) and one["n_examples"] == 3
    fewer = Engine().run_plan(paper.stability_plan(ds, **{**kw, "n_examples": 2}))
    assert fewer["per_example"] == one["per_example"][:2]  # example 2 did not change examples 0 and 1


def test_results_come_back_in_unit_order_whatever_order_they_finish_in(smooth_data):
    H, E = smooth_data
    h, e = engine.ref(H), engine.ref(E)
    units = [experiments.common.fit_unit(h, e, f, j, 0, ConfigurationEstimator.paper(), shape=H.shape)
             for f in (0.8, 0.2, 0.5) for j in range(2)]  # costs unsorted: the engine runs them longest first
    forward = Engine(n_jobs=2).run(units)
    backward = Engine(n_jobs=2).run(units[::-1])
    assert _bytes(forward) == _bytes(backward[::-1])
    assert [r["n_train_frames"] for r in forward] == [96, 96, 24, 24, 60, 60]


def test_identical_units_of_two_studies_run_once(smooth_data):
    H, E = smooth_data
    eng = Engine()
    eng.run_plans(_plans(H, E))
    times = eng.study_times()
    # these three ask for different units (other fractions, variance levels, kernels)
    assert all(t["shared"] == 0 for t in times.values())
    from snakelab.experiments import paper

    eng.run_plans({"lookup": paper.lookup_table_plan(H, E, grid_step_deg=12.0, max_dof=2),
                   "kernels again": paper.kernel_plan(H, E, ("thin_plate_spline",), n_permutations=1)})
    times = eng.study_times()
    # the look-up study's RBF is the kernel study's thin-plate unit on the first split: computed once
    assert times["kernels again"]["shared"] == 1 and times["kernels again"]["computed"] == 0


def test_a_warm_rerun_loads_every_unit_and_an_edited_result_is_recomputed(tmp_path, smooth_data):
    H, E = smooth_data
    cold = Engine(tmp_path)
    first = cold.run_plans(_plans(H, E))
    files = sorted((tmp_path / "units").glob("*.json"))
    assert len(files) == len({r["key"] for r in cold.records}) >= 4 + 3 * 2 + 6  # one file per unit
    warm = Engine(tmp_path)
    assert _bytes(warm.run_plans(_plans(H, E))) == _bytes(first)
    assert not any(r["computed"] for r in warm.records)
    stored = json.loads(files[0].read_text())
    stored["result"]["errors"]["overall"] = 0.01  # a better number, typed in by hand
    files[0].write_text(json.dumps(stored))
    again = Engine(tmp_path)
    with pytest.warns(cache.CacheCorruptWarning, match="does not match the digest stored with it"):
        assert _bytes(again.run_plans(_plans(H, E))) == _bytes(first)
    assert sum(r["computed"] for r in again.records) == 1


def _write_module(folder, name, body):
    (folder / f"{name}.py").write_text(textwrap.dedent(body))
    importlib.invalidate_caches()
    if name in sys.modules:
        return importlib.reload(sys.modules[name])
    return importlib.import_module(name)


def test_a_changed_study_recomputes_only_its_own_units(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    code = tmp_path / "code"
    code.mkdir()
    monkeypatch.syspath_prepend(str(code))
    a = _write_module(code, "study_a_i14", """
        def unit(*, x):
            return {"y": helper(x)}

        def helper(x):
            return x + 1
    """)
    b = _write_module(code, "study_b_i14", """
        def unit(*, x):
            return {"y": 10 * x}
    """)

    def plans():
        return {"a": _one_step([Unit(a.unit, {"x": i}) for i in range(3)]),
                "b": _one_step([Unit(b.unit, {"x": i}) for i in range(3)])}

    assert Engine(tmp_path).run_plans(plans()) == {"a": [1, 2, 3], "b": [0, 10, 20]}
    b = _write_module(code, "study_b_i14", """
        def unit(*, x):
            return {"y": 100 * x}  # the study changed
    """)
    eng = Engine(tmp_path)
    assert eng.run_plans(plans()) == {"a": [1, 2, 3], "b": [0, 100, 200]}
    assert {s: t["computed"] for s, t in eng.study_times().items()} == {"a": 0, "b": 3}
    a = _write_module(code, "study_a_i14", """
        def unit(*, x):
            return {"y": helper(x)}

        def helper(x):
            return x + 2  # a helper of the same module: its callers' keys change too
    """)
    eng = Engine(tmp_path)
    assert eng.run_plans(plans())["a"] == [2, 3, 4]
    assert {s: t["computed"] for s, t in eng.study_times().items()} == {"a": 3, "b": 0}


def _one_step(units):
    results = yield units
    return [r["y"] for r in results]


def test_code_fingerprints_follow_what_a_unit_uses():
    from snakelab.experiments import common, paper

    fp = engine.code_fingerprint(common.split_unit)
    assert "snakelab.experiments.common:score_split" in fp and "snakelab.metrics" in fp
    assert "snakelab.render" not in fp  # the data a unit loads is keyed by its own manifest
    plan = engine.code_fingerprint(paper.training_size_plan)
    assert "snakelab.estimation" in plan and "snakelab.experiments.common:split_unit" in plan
    assert engine.code_fingerprint(paper.training_size_plan) == plan  # stable
    with pytest.raises(TypeError, match="takes functions, classes, modules"):
        engine.code_fingerprint(3)


def _plus_one(x):
    return x + 1


@functools.lru_cache(maxsize=1)
def _memoised(x):
    return _plus_one(x)


def test_code_fingerprints_tell_lambdas_apart_and_see_through_a_memo():
    first, second = (lambda: 1), (lambda: _memoised(2))  # one qualname, "<lambda>", for both
    fp = engine.code_fingerprint(first, second)
    assert len([name for name in fp if "<lambda>" in name]) == 2
    assert any(name.endswith(":_plus_one") for name in fp)  # reached through the lru_cache wrapper
    fp["changed"] = "by the caller"
    assert "changed" not in engine.code_fingerprint(first, second)  # the memo hands out copies


def test_units_check_their_arguments():
    def f(*, x):
        return {"x": x}

    with pytest.raises(TypeError, match="arguments must be JSON values or references"):
        Unit(f, {"x": object()}).key()
    with pytest.raises(TypeError, match="must be a function"):
        Unit(3)
    with pytest.raises(TypeError, match="must return a dict"):
        Engine().run([Unit(lambda: [1])])
    with pytest.raises(TypeError, match="non-empty lists of engine.Unit"):
        Engine().run_plan(x for x in [[1, 2]])
    with pytest.raises(ValueError, match="n_jobs must be an integer"):
        Engine(n_jobs=0)


# ---------------------------------------------------------------- references instead of arrays

def test_workers_get_references_not_the_data_sets_arrays(tmp_path, monkeypatch):
    seen = {}
    real = cache.build_chunked

    def spy(path, manifest, n_items, compute_chunk, **kw):
        seen[path.name.split("-")[0]] = compute_chunk
        return real(path, manifest, n_items, compute_chunk, **kw)

    monkeypatch.setattr(cache, "build_chunked", spy)
    sizes = {}
    for n in (4, 120):
        ds = dataset.make_dataset(n, seed=0, cache_dir=tmp_path, n_jobs=1, progress=False, chunk_size=120)
        seen["features"] = None
        features.dataset_descriptors(ds, n_jobs=1, progress=False, chunk_size=120)
        chunk = seen["features"]
        assert isinstance(chunk, partial) and isinstance(chunk.keywords["dataset_ref"], dataset.DatasetRef)
        sizes[n] = (len(pickle.dumps(seen["dataset"])), len(pickle.dumps(chunk)))
    # what a worker gets does not grow with the data set (no arrays; only the frame count's digits)
    assert abs(sizes[120][0] - sizes[4][0]) <= 4 and sizes[120][1] == sizes[4][1]


def test_a_reference_refuses_a_file_rebuilt_with_other_data(tmp_path):
    path = tmp_path / "a.npz"
    cache.save_arrays(path, {"x": np.arange(3.0)}, {"n": 3})
    ref = cache.CacheRef.of(path, {"n": 3}, "x")
    assert ref.load().tolist() == [0.0, 1.0, 2.0] and not ref.load().flags.writeable
    other = tmp_path / "b.npz"
    cache.save_arrays(other, {"x": np.arange(4.0)}, {"n": 4})
    with pytest.raises(cache.CacheCorruptError, match="holds data of manifest key"):
        cache.CacheRef(str(other), ref.key, "x").load()
    with pytest.raises(KeyError, match="holds no array 'y'"):
        cache.CacheRef.of(path, {"n": 3}, "y").load()
    ds = dataset.make_dataset(3, seed=1, cache_dir=tmp_path, n_jobs=1, progress=False)
    with pytest.raises(cache.CacheCorruptError):
        dataset.DatasetRef(ds.ref().path, "0" * 16).load()


def test_descriptors_ref_needs_the_descriptors_in_the_cache(tmp_path):
    ds = dataset.make_dataset(2, seed=0, cache_dir=tmp_path, n_jobs=1, progress=False)
    with pytest.raises(FileNotFoundError, match="compute them with features.dataset_descriptors"):
        features.descriptors_ref(ds, "hog")


# ---------------------------------------------------------------- memory, comparing, backends

def test_peak_memory_counts_the_child_processes():
    code = "import numpy as np, time; a = np.ones(40_000_000); time.sleep(1.0)"  # 320 MB
    with engine.PeakMemory(interval=0.1) as mem:
        subprocess.run([sys.executable, "-c", code], check=True)
    report = mem.report()
    assert report["largest_worker_mb"] > 300 and report["main_mb"] > 10
    assert mem.report(worker_peak_mb=5000.0)["largest_worker_mb"] == 5000.0  # a cluster worker's report


def test_without_timings_drops_times_and_memory_at_any_depth():
    result = {"a": 1.0, "fit_s": 2.0, "rows": [{"predict_ms_per_sample": 1.0, "b": 2}],
              "peak_rss_mb": {"main_mb": 1}, "seconds": {"x": 1.0}, "units": {}}
    assert engine.without_timings(result) == {"a": 1.0, "rows": [{"b": 2}]}
    tracking = {"tracking": {"timing": {"predict_s_per_frame": 0.1}, "filter_overhead_fraction": 0.2, "lag": 1}}
    assert engine.without_timings(tracking) == {"tracking": {"lag": 1}}  # the tracking study's measured cost


@pytest.mark.parametrize("address", ["not an address", "tcp://", "http://host:80 x"])
def test_a_bad_scheduler_address_is_refused_before_connecting(address):
    with pytest.raises(ValueError, match="scheduler must be a dask scheduler address"):
        with engine.parallel_backend(address):
            pass


def test_no_scheduler_at_the_address_is_an_os_error_naming_it(monkeypatch):
    monkeypatch.setattr(engine, "CONNECT_TIMEOUT_S", 1.0)
    with pytest.raises(OSError, match="no dask scheduler answered at 'tcp://127.0.0.1:9'"):
        with engine.parallel_backend("tcp://127.0.0.1:9"):
            pass
