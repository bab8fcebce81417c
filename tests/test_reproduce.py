"""Tests of the study model and snakelab.reproduce's plumbing: cached study results keyed by the
code fingerprint and checked on load, timings returned rather than kept in a module, study
records that bring their summary, rows and figures, refused output folders."""

import json

import numpy as np
import pytest

from snakelab import cache, engine, experiments, reproduce, studies
from snakelab._registry import Registry
from snakelab.engine import Engine
from snakelab.experiments import beyond as B


class _Data:
    """A stand-in benchmark: the studies' manifests read only its key."""

    key = "benchmark-key"


def _context(tmp_path, level="quick"):
    H, E = np.ones((2, 3, 4)), np.zeros((2, 3, 3))
    return studies.StudyContext(level=level, seed=0, cache_dir=tmp_path, n_jobs=1, progress=False, dataset=_Data(),
                                H=H, E=E, H_ref=None, E_ref=None, engine=Engine(tmp_path, 1))


class _Calls:
    """The contexts ``_demo`` was called with (an object, not a plain constant: no part of its code fingerprint)."""

    def __init__(self):
        self.contexts = []

    def append(self, ctx):
        self.contexts.append(ctx)

    def clear(self):
        self.contexts.clear()

    def __len__(self):
        return len(self.contexts)


_CALLS = _Calls()


def _demo(ctx):
    _CALLS.append(ctx)
    return {"median_error_deg": np.float64(2.5), "per_segment": np.array([1.0, 2.0, 3.0])}


def _other_demo(ctx):
    return {"median_error_deg": 9.0}


def _study(params=None, compute=_demo, name="demo"):
    return studies.Study(name, compute, (lambda ctx: {"p": 1}) if params is None else params, plan=False)


def _stored(tmp_path, name="demo"):
    (path,) = (tmp_path / "experiments").glob(f"{name}-*.json")
    return path, json.loads(path.read_text())


@pytest.fixture(autouse=True)
def _no_calls():
    _CALLS.clear()


def test_an_edited_study_result_behind_an_intact_manifest_is_reported_and_recomputed(tmp_path):
    ctx = _context(tmp_path)
    first, _ = studies.run([_study()], ctx, {})
    path, stored = _stored(tmp_path)
    stored["result"]["median_error_deg"] = 0.1  # a better number, typed in by hand
    path.write_text(json.dumps(stored))
    with pytest.warns(cache.CacheCorruptWarning, match="does not match the digest stored with it"):
        again, _ = studies.run([_study()], ctx, {})
    assert again == first == {"demo": {"median_error_deg": 2.5, "per_segment": [1.0, 2.0, 3.0]}}
    assert len(_CALLS) == 2
    assert studies.run([_study()], ctx, {})[0] == first and len(_CALLS) == 2


def test_a_result_without_a_digest_is_recomputed(tmp_path):
    ctx = _context(tmp_path)
    studies.run([_study()], ctx, {})
    path, stored = _stored(tmp_path)
    del stored["digest"]  # a file of an older snakelab
    path.write_text(json.dumps(stored))
    with pytest.warns(cache.CacheCorruptWarning):
        studies.run([_study()], ctx, {})
    assert len(_CALLS) == 2


def test_timings_go_to_the_callers_dict_not_to_module_state(tmp_path):
    spent = {}
    studies.run([_study()], _context(tmp_path), spent)
    assert list(spent) == ["demo"] and spent["demo"] >= 0
    again = {}
    studies.run([_study()], _context(tmp_path), again)
    assert again == {}  # loaded, nothing computed
    assert not hasattr(reproduce, "_TIMINGS") and not hasattr(studies, "_TIMINGS")


def test_a_read_only_constant_in_the_params_is_stored_and_keyed_like_its_dict(tmp_path):
    ctx = _context(tmp_path)
    studies.run([_study(lambda ctx: {"physics": experiments.PHYSICS_BENCHMARK})], ctx, {})
    _, stored = _stored(tmp_path)
    plain = {"n_frames": 1000, "seed": 1, "physics_options": {"tip_load": 0.1}}
    assert stored["manifest"]["physics"] == plain
    studies.run([_study(lambda ctx: {"physics": plain})], ctx, {})
    assert len(_CALLS) == 1  # the same cache entry: loaded, not recomputed


def test_the_manifest_holds_the_benchmark_the_params_and_the_code_fingerprint(tmp_path):
    ctx = _context(tmp_path)
    manifest = studies.study_manifest(_study(), ctx)
    assert {k: manifest[k] for k in ("study", "dataset", "seed", "level", "p")} == \
        {"study": "demo", "dataset": "benchmark-key", "seed": 0, "level": "quick", "p": 1}
    assert manifest["code"] == engine.code_fingerprint(_demo)
    assert studies.study_manifest(_study(compute=_other_demo), ctx)["code"] != manifest["code"]
    studies.run([_study(), _study(compute=_other_demo)], ctx, {})  # other code: another cache entry
    assert len(list((tmp_path / "experiments").glob("demo-*.json"))) == 2
    assert studies.study_manifest(_study(), _context(tmp_path, "full"))["level"] == "full"


def test_levels_are_read_only():
    with pytest.raises(TypeError):
        reproduce.LEVELS["quick"]["n_frames"] = 10


@pytest.mark.parametrize("out_dir", ["", "  "])
def test_an_empty_output_folder_is_refused_before_any_work(tmp_path, monkeypatch, out_dir):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match="out_dir must be a folder path, got an empty string"):
        reproduce.reproduce("quick", out_dir=out_dir, cache_dir=tmp_path / "cache")
    assert not list(tmp_path.iterdir())


# ---------------------------------------------------------------- the study model

def _plan_demo(ctx):
    results = yield [engine.Unit(_cube, {"x": float(ctx.H.sum())})]
    return {"value": results[0]["y"], "need": ctx.data["doubled"]}


def _cube(*, x):
    return {"y": x ** 3}


def test_a_plan_study_runs_on_the_engine_with_its_needs_prepared_once(tmp_path):
    prepared = []
    need = studies.Need("doubled", "the doubled data", lambda ctx: prepared.append(1) or 2 * ctx.H.shape[0])
    plan = studies.Study("plan_demo", _plan_demo, needs=(need,))
    also = studies.Study("also_demo", lambda ctx: {"need": ctx.data["doubled"]}, plan=False, needs=(need,))
    timings = {}
    results, units = studies.run([plan, also], _context(tmp_path), timings)
    assert results == {"plan_demo": {"value": 24.0 ** 3, "need": 4}, "also_demo": {"need": 4}}
    assert prepared == [1] and "the doubled data" in timings and "studies (1 units)" in timings
    assert units["plan_demo"]["units"] == 1 and units["also_demo"] == {}
    again = {}
    assert studies.run([plan, also], _context(tmp_path), again)[0] == results
    assert again == {} and prepared == [1]  # both loaded: no need prepared, no unit run


def test_a_registered_study_adds_its_summary_rows_and_figures(tmp_path, monkeypatch):
    monkeypatch.setattr(studies, "STUDIES", Registry("study", "study"))
    toy = studies.register_study(studies.Study(
        "toy", _other_demo, plan=False, summary=lambda results: {"toy_error": results["toy"]["median_error_deg"]},
        rows=lambda summary: [("toy error [deg]", "-", f"{summary['toy_error']:.1f}")],
        figures=(("toy.png", "experiments:plot_kernels"),)))
    assert studies.study_names() == ("toy",) and studies.get_study("toy") is toy
    results = {"toy": {"median_error_deg": 9.0}}
    summary = reproduce.summarize(results, 1.5)
    assert summary == {"toy_error": 9.0, "wall_time_s": 1.5}
    assert reproduce.paper_table(summary) == [("toy error [deg]", "-", "9.0")]
    drawn = []
    monkeypatch.setattr("snakelab.plotting.experiments.plot_kernels", lambda result, **kw: drawn.append(result)
                        or _axes())
    assert reproduce.write_figures(results, tmp_path) == [tmp_path / "toy.png"]
    assert drawn == [results["toy"]] and (tmp_path / "toy.png").stat().st_size > 0
    with pytest.raises(ValueError, match="registered already"):
        studies.register_study(toy)
    with pytest.raises(TypeError, match="snakelab.studies.Study"):
        studies.register_study({"name": "toy"})


def _axes():
    import matplotlib.pyplot as plt

    return plt.subplots()[1]


def test_every_standard_study_is_registered_in_the_order_of_the_table():
    names = studies.study_names()
    assert names[:7] == ("training_size", "pca_dimensionality", "stability", "descriptors", "kernels",
                         "lookup_table", "physics")
    assert names[7:9] == ("tracking", "robustness") and names[9:13] == tuple(s.name for s in B.STUDIES)
    assert names[13:] == ("estimators", "refinement")
    files = [f[0] for n in names for f in studies.get_study(n).figures]
    assert len(files) == len(set(files)) and "fig5-training-size.png" in files


def test_no_study_module_imports_the_plotting_layer():
    import ast
    from pathlib import Path

    for path in Path(experiments.__file__).parent.glob("*.py"):
        if path.name == "tracking.py":  # its plotting call is registered through the study record instead
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                assert "plotting" not in (node.module or ""), path.name
