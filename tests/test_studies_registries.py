"""The study records read the shared registries: a registered descriptor is compared in the
descriptor study, a registered estimator gets its row in the reproduce table."""

import dataclasses

import numpy as np
import pytest

import snakelab.experiments  # noqa: F401  (importing it registers the standard studies)
from snakelab import descriptors, estimation, features, studies
from snakelab.dataset import make_dataset
from snakelab.engine import Engine
from snakelab.experiments import paper


def _toy_describe(segments, options):
    """Each segment's mean edge point in the left and the right image [px]; NaN where it is not seen."""
    out = np.full((segments.n_segments, 4), np.nan)
    for k, (left, right) in enumerate(zip(segments.points_left, segments.points_right, strict=True)):
        if len(left) and len(right):
            out[k] = np.r_[np.mean(left, axis=0), np.mean(right, axis=0)]
    return out


@pytest.fixture
def toy_descriptor():
    toy = descriptors.register_descriptor(descriptors.Descriptor(
        "toy", "toy descriptor", lambda **options: {}, lambda options: 4, _toy_describe))
    yield toy
    descriptors.DESCRIPTORS.remove("toy")


class _Data:
    key = "tiny"


def _context(tmp_path, data):
    rng = np.random.default_rng(0)
    E = rng.uniform(-1.0, 1.0, (40, 3, 3))
    H = np.tanh(E @ rng.normal(size=(3, 12)))
    return studies.StudyContext(level="quick", seed=0, cache_dir=tmp_path, n_jobs=1, progress=False,
                                dataset=_Data(), H=H, E=E, H_ref=H, E_ref=E, engine=Engine(), data=data(H, E))


def test_a_registered_descriptor_is_compared_in_the_descriptor_study(toy_descriptor, tmp_path):
    study = studies.get_study("descriptors")
    rng = np.random.default_rng(1)

    def data(H, E):
        return {"descriptors": {"radial": H, "hog": rng.normal(size=H.shape), "toy": np.tanh(2 * H[..., :4])}}

    ctx = _context(tmp_path, data)
    assert study.params(ctx)["descriptors"] == ["radial", "hog", "toy"]  # a new descriptor: a new cache key
    result = ctx.engine.run_plan(study.compute(ctx), "descriptors")
    assert result["names"] == ["radial histogram", "HoG", "toy descriptor"]
    assert result["dims"] == [12, 12, 4]
    assert study.summary({"descriptors": result})["hog_median_error_deg"] == result["median_error_deg"][1]


def test_a_registered_descriptor_is_computed_over_a_data_set_for_the_descriptor_study(toy_descriptor, tmp_path):
    """The toy descriptor goes the whole way: ``features.dataset_descriptors`` computes and caches it over
    a data set, the descriptor study's data step finds it in the registry, and the study compares it."""
    ds = make_dataset(40, 0, cache_dir=tmp_path, n_jobs=1, progress=False)
    H = features.dataset_descriptors(ds, n_jobs=1, progress=False)
    T = features.dataset_descriptors(ds, "toy", n_jobs=1, progress=False)
    assert T.shape == (40, 3, 4)
    seen = ~np.isnan(H[..., 0])
    assert np.array_equal(~np.isnan(T[..., 0]), seen)  # both describe the segments seen in both images
    segmenter = features.fit_segmenter(ds)
    np.testing.assert_array_equal(T[7], features.frame_features(ds.frame(7), "toy", segmenter))

    ctx = studies.StudyContext(level="quick", seed=0, cache_dir=tmp_path, n_jobs=1, progress=False, dataset=ds,
                               H=H, E=ds.targets, H_ref=features.descriptors_ref(ds), E_ref=ds.array_ref("targets"),
                               engine=Engine())
    data = paper.DESCRIPTOR_DATA.prepare(ctx)
    assert list(data) == ["radial", "hog", "toy"]
    np.testing.assert_array_equal(data["toy"].load(), T)  # the cached array, by reference
    result = ctx.engine.run_plan(studies.get_study("descriptors").compute(
        dataclasses.replace(ctx, data={"descriptors": data})), "descriptors")
    assert result["names"] == ["radial histogram", "HoG", "toy descriptor"]
    assert result["dims"][2] == 4


@pytest.fixture
def knn():
    from sklearn.neighbors import KNeighborsRegressor

    entry = estimation.register_estimator("knn", lambda: KNeighborsRegressor(n_neighbors=3),
                                          label="3 nearest neighbours")
    yield entry
    estimation.ESTIMATORS.remove("knn")


def test_a_registered_regressor_gets_its_row_in_the_reproduce_table(knn, tmp_path):
    from snakelab import reproduce

    study = studies.get_study("estimators")
    ctx = _context(tmp_path, lambda H, E: {})
    assert study.params(ctx)["estimators"] == ["cascade", "paper", "knn"]  # a new estimator: a new cache key
    result = ctx.engine.run_plan(study.compute(ctx), "estimators")
    assert result["names"] == ["cascade", "paper", "knn"] and result["labels"][2] == "3 nearest neighbours"
    assert all(np.isfinite(result["median_error_deg"]))
    summary = study.summary({"estimators": result})
    rows = reproduce.paper_table(summary | _other_summaries())[-3:]
    assert [r[0] for r in rows] == [f"estimator {label}: median error, one 50/50 split [deg]"
                                    for label in ("cascade (default)", "the paper's method", "3 nearest neighbours")]
    assert rows[2][2].startswith(f"{result['median_error_deg'][2]:.2f} (")


def _other_summaries() -> dict:
    """The recorded quick run's summary: what the other studies' rows read."""
    import json
    from pathlib import Path

    return json.loads((Path(__file__).parent / "fixtures" / "reproduce_quick_summary.json").read_text())
