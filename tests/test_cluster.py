"""The same reproduction on a dask.distributed cluster: ``--scheduler`` on a 2-worker LocalCluster
prints the table and writes the summary of the local run, and generates the same data."""

import json
import shutil

import numpy as np
import pytest
from test_cli import snakelab  # the CLI as a user runs it (tests/ is on sys.path)

from snakelab import cache
from snakelab.engine import without_timings

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, memory_limit="1.5GiB",
                                  dashboard_address=None) as local:
        yield local


@pytest.fixture(scope="module")
def local_quick(quick_reproduction):
    """``reproduce --quick`` on two local processes, from an empty cache (the session's one run)."""
    return quick_reproduction


def _table(stdout: str) -> str:
    """The printed table "paper vs snakelab" (what comes before the timings)."""
    return stdout.split("\ncomputed this run:")[0]


def test_reproduce_quick_on_a_local_cluster_prints_the_same_table_and_summary(local_quick, cluster, tmp_path):
    root, local = local_quick
    shared = tmp_path / "cache"  # the cluster's workers see it at the same path
    shared.mkdir()
    for pattern in ("dataset-*.npz", "features-*.npz", "trajectories-*"):
        for data in (root / "cache").glob(pattern):
            shutil.copy(data, shared)  # the data, not the studies' results: the cluster computes those
    (shared / "units").mkdir()
    given = list((root / "cache" / "units").glob("tracking-*.json"))
    for unit in given:  # the slowest units, so that the cluster's run is short; it computes every other one
        shutil.copy(unit, shared / "units")
    run = snakelab("reproduce", "--quick", "--scheduler", cluster.scheduler_address, "--cache-dir", str(shared),
                   "--out", str(tmp_path / "results"), "--no-progress", cwd=tmp_path, timeout=900)
    assert run.returncode == 0, run.stderr
    assert _table(run.stdout) == _table(local.stdout)
    assert f"on dask scheduler {cluster.scheduler_address}" in run.stdout
    ours = json.loads((tmp_path / "results" / "summary.json").read_text())
    theirs = json.loads((root / "results" / "summary.json").read_text())
    assert without_timings(ours) == without_timings(theirs)  # every study bit for bit, the refinement's too
    computed = sum(t["computed"] for t in ours["units"].values())
    assert len(given) == ours["units"]["tracking"]["units"] > 0
    assert computed == len(list((shared / "units").glob("*.json"))) - len(given) > 20  # the rest ran on the cluster
    assert ours["peak_rss_mb"]["largest_worker_mb"] > 0  # the cluster's workers report their memory
    assert "peak resident memory" in (tmp_path / "results" / "summary.md").read_text()


def test_a_warm_rerun_loads_every_study(local_quick, tmp_path):
    root, local = local_quick
    run = snakelab("reproduce", "--quick", "--jobs", "1", "--cache-dir", str(root / "cache"), "--out",
                   str(tmp_path / "again"), "--no-progress", cwd=tmp_path, timeout=300)
    assert run.returncode == 0, run.stderr
    assert _table(run.stdout) == _table(local.stdout)
    assert "computed this run: benchmark data and radial descriptors" in run.stdout
    assert "studies (" not in run.stdout  # no unit ran: every study came from the cache


def test_generate_on_a_local_cluster_writes_the_local_data_set(cluster, tmp_path):
    args = ["generate", "--frames", "12", "--chunk-size", "4", "--seed", "5", "--no-progress"]
    here = snakelab(*args, "--jobs", "1", "--cache-dir", str(tmp_path / "local"), cwd=tmp_path)
    there = snakelab(*args, "--scheduler", cluster.scheduler_address, "--cache-dir", str(tmp_path / "cluster"),
                     cwd=tmp_path)
    assert here.returncode == 0 and there.returncode == 0, here.stderr + there.stderr
    (a,) = (tmp_path / "local").glob("dataset-*.npz")
    (b,) = (tmp_path / "cluster").glob("dataset-*.npz")
    assert a.name == b.name
    local, remote = cache.load_arrays(a), cache.load_arrays(b)
    assert sorted(local) == sorted(remote)
    assert all(np.array_equal(local[k], remote[k]) for k in local)


def test_a_bad_scheduler_is_one_clear_line(tmp_path):
    run = snakelab("reproduce", "--quick", "--scheduler", "no such address", "--cache-dir", str(tmp_path / "c"),
                   "--out", str(tmp_path / "r"), "--no-progress", cwd=tmp_path)
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "scheduler must be a dask scheduler address" in lines[0]
    assert not (tmp_path / "c").exists() and not (tmp_path / "r").exists()  # refused before any work


def test_no_scheduler_at_the_address_is_one_clear_line(tmp_path, monkeypatch, capsys):
    from snakelab import engine
    from snakelab.__main__ import main

    monkeypatch.setattr(engine, "CONNECT_TIMEOUT_S", 1.0)
    code = main(["generate", "--frames", "3", "--scheduler", "tcp://127.0.0.1:9", "--cache-dir",
                 str(tmp_path / "c"), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1
    assert err[0].startswith("snakelab generate: error: no dask scheduler answered at 'tcp://127.0.0.1:9'")
