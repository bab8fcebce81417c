"""reproduce.load_results: the studies of the last `make reproduce`, read back for the notebooks."""

import json

import numpy as np

from snakelab import reproduce


def test_reproduce_writes_what_load_results_reads_back(tmp_path, monkeypatch):
    fake = {"training_size": {"median_error_deg": [np.float64(2.5), 1.5]},
            "_meta": {"level": "full", "seed": 0, "n_frames": 3483, "seconds": {}, "units": {}}}
    monkeypatch.setattr(reproduce, "run_studies", lambda *args, **kwargs: fake)
    monkeypatch.setattr(reproduce, "summarize", lambda results, wall: {"wall_time_s": wall})
    monkeypatch.setattr(reproduce, "paper_table", lambda summary: [])
    reproduce.reproduce("full", out_dir=tmp_path, figures=False, echo=False)
    assert reproduce.load_results(tmp_path) == {"training_size": {"median_error_deg": [2.5, 1.5]},
                                                "_meta": fake["_meta"]}


def test_load_results_is_none_without_a_readable_summary_of_the_studies(tmp_path):
    assert reproduce.load_results(tmp_path) is None
    (tmp_path / "summary.json").write_text("{not json")
    assert reproduce.load_results(tmp_path) is None
    (tmp_path / "summary.json").write_text(json.dumps({"studies": {"a": {}}}))  # before the run's meta was kept
    assert reproduce.load_results(tmp_path) is None
