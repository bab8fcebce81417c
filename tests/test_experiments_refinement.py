"""The refinement study and its record: learned against refined on a small standard split."""

import numpy as np
import pytest

from snakelab.dataset import make_dataset
from snakelab.experiments import STANDARD_BENCHMARK
from snakelab.experiments import refinement as R
from snakelab.experiments.beyond import beyond_data, standard_split


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    cache = tmp_path_factory.mktemp("cache")
    ds = make_dataset(120, STANDARD_BENCHMARK["seed"], STANDARD_BENCHMARK["workspace"],
                      render_options=dict(STANDARD_BENCHMARK["render_options"]), cache_dir=cache, progress=False)
    H, E, G = beyond_data(ds, cache_dir=cache, n_jobs=1, progress=False)
    train, test = standard_split(len(ds))
    return R.refinement_study(ds, H, E, G, train, test, n_test=6, pose_frames=12)


def test_the_study_places_the_base_and_scores_both_stages(result):
    assert result["n_test"] == 6 and result["n_train"] == 60
    assert result["base_error_deg"] < 1.0 and result["base_error_mm"] < 2.0
    for name in ("default", "paper"):
        learned, refined = result[name]["learned"], result[name]["refined"]
        assert len(refined["per_segment_geodesic"]) == 3 and np.isfinite(learned["tip_error_pct_of_length"])
        assert refined["per_segment_geodesic"] != learned["per_segment_geodesic"]


def test_the_record_gives_rows_from_its_summary(result):
    summary = R.STUDY.summary({"refinement": result})
    rows = R.STUDY.rows(summary)
    assert len(rows) == 4 and rows[0][0].startswith("refinement: default estimator, learned")
    assert R.STUDY.rows({}) == []
