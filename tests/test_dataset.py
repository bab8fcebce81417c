"""Tests of snakelab.dataset (sampling, cached data sets, frames on demand, physics shapes)
and of the ``generate`` command line."""

import sys
import types

import numpy as np
import pytest

import snakelab
from snakelab import cache, kinematics
from snakelab.__main__ import main
from snakelab.dataset import (
    Dataset,
    config_rng,
    frame_rng,
    make_dataset,
    sample_workspace,
)
from snakelab.render import render_shape, render_stereo
from snakelab.robot import Robot, RobotShape


@pytest.fixture
def cache_dir(tmp_path):
    return tmp_path / "cache"


@pytest.mark.parametrize(("workspace", "top_deg"), [("standard", 45.0), ("wide", 70.0)])
def test_sample_workspace_ranges(workspace, top_deg):
    c = sample_workspace(4000, 0, workspace=workspace)
    assert c.shape == (4000, 3, 2)
    bend = np.rad2deg(kinematics.THETA0 - c[..., 0])
    assert bend.min() >= 0 and bend.max() <= top_deg
    assert bend.max() > top_deg - 1 and bend.min() < 1          # the whole range is used
    assert c[..., 1].min() >= -np.pi and c[..., 1].max() < np.pi
    assert abs(np.mean(bend) - top_deg / 2) < 1.5               # uniform
    assert abs(np.mean(c[..., 1])) < 0.1


def test_sample_workspace_is_seeded_prefix_stable_and_checked():
    a = sample_workspace(50, np.random.default_rng(3), n_segments=2)
    b = sample_workspace(20, np.random.default_rng(3), n_segments=2)
    assert a.shape == (50, 2, 2)
    np.testing.assert_array_equal(a[:20], b)
    with pytest.raises(ValueError, match="workspace must be one of"):
        sample_workspace(5, 0, workspace="huge")
    with pytest.raises(ValueError, match=r"n must be an integer in \[1, 10000000\]"):
        sample_workspace(0, 0)
    with pytest.raises(TypeError, match="rng must be"):
        sample_workspace(5, None)


def test_seed_streams_are_independent_and_deterministic():
    assert config_rng(0).random() != frame_rng(0, 0).random()
    assert frame_rng(0, 1).random() != frame_rng(0, 2).random()
    assert frame_rng(5, 7).random() == frame_rng(5, 7).random()
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        frame_rng(-1, 0)
    with pytest.raises(ValueError, match="index must be an integer >= 0"):
        frame_rng(0, -1)


def test_make_dataset_targets_frames_and_visibility(cache_dir):
    opts = {"noise_sigma": 2.0, "occluder": "random", "background": "bench"}
    ds = make_dataset(12, 7, cache_dir=cache_dir, render_options=opts, n_jobs=1, progress=False,
                      chunk_size=5)
    assert isinstance(ds, Dataset) and len(ds) == 12 and not ds.from_cache
    robot = ds.robot
    np.testing.assert_array_equal(ds.configs, sample_workspace(12, config_rng(7)))
    np.testing.assert_allclose(ds.targets, robot.euler_targets(ds.configs))
    np.testing.assert_array_equal(ds.commanded_targets, ds.targets)
    np.testing.assert_allclose(ds.end_rotations, robot.end_rotations(ds.configs))
    assert ds.visibility.shape == (12, 2, 3) and ds.visibility.dtype == np.int32
    # frames are re-rendered from (seed, i): the same bytes, and the stored visibility
    for i in (0, 6, 11):
        f = ds.frame(i)
        g = render_stereo(robot, ds.rig, ds.configs[i], rng=frame_rng(7, i), **opts)
        assert f.left.tobytes() == g.left.tobytes() and f.right.tobytes() == g.right.tobytes()
        assert f.left.tobytes() == ds.frame(i).left.tobytes()
        np.testing.assert_array_equal(f.visible_pixels, ds.visibility[i])
    assert ds.frame(-1).left.tobytes() == ds.frame(11).left.tobytes()
    assert len(list(ds.frames([1, 2]))) == 2
    assert ds.visible().shape == (12, 3)
    assert ds.path.exists() and ds.path.parent == cache_dir
    assert ds.path.with_suffix(".json").exists()
    with pytest.raises(IndexError, match="frame index"):
        ds.frame(12)
    with pytest.raises(TypeError, match="frame index must be an integer"):
        ds.frame(1.0)


def test_second_call_loads_the_cache_and_parameters_change_the_key(cache_dir, monkeypatch):
    a = make_dataset(6, 1, cache_dir=cache_dir, n_jobs=1, progress=False)
    calls = []
    monkeypatch.setattr("snakelab.dataset._dataset_chunk",
                        lambda *args, **kw: calls.append(1) or {})
    b = make_dataset(6, 1, cache_dir=cache_dir, n_jobs=1, progress=False)
    assert b.from_cache and not calls and b.key == a.key
    np.testing.assert_array_equal(a.visibility, b.visibility)
    monkeypatch.undo()
    keys = {a.key}
    for kwargs in ({"render_options": {"noise_sigma": 1.0}}, {"workspace": "wide"},
                   {"robot": Robot(disk_radius=0.004)}, {"n_frames": 7}, {"seed": 2}):
        args = {"n_frames": 6, "seed": 1, **kwargs}
        keys.add(make_dataset(**args, cache_dir=cache_dir, n_jobs=1, progress=False).key)
    assert len(keys) == 6
    assert a.manifest["render_options"]["noise_sigma"] == 0.0
    assert cache.manifest_key(a.manifest) == a.key


def test_smaller_data_set_is_a_prefix_and_two_workers_agree(cache_dir):
    small = make_dataset(5, 3, cache_dir=cache_dir, n_jobs=1, progress=False)
    big = make_dataset(9, 3, cache_dir=cache_dir, n_jobs=2, progress=False, chunk_size=3)
    np.testing.assert_array_equal(big.configs[:5], small.configs)
    np.testing.assert_array_equal(big.visibility[:5], small.visibility)
    assert big.frame(4).left.tobytes() == small.frame(4).left.tobytes()


def test_corrupt_dataset_cache_is_reported_and_rebuilt(cache_dir):
    a = make_dataset(4, 0, cache_dir=cache_dir, n_jobs=1, progress=False)
    a.path.write_bytes(b"broken")
    with pytest.warns(cache.CacheCorruptWarning, match=a.path.name):
        b = make_dataset(4, 0, cache_dir=cache_dir, n_jobs=1, progress=False)
    assert not b.from_cache
    np.testing.assert_array_equal(a.visibility, b.visibility)


def test_edited_dataset_arrays_behind_an_intact_manifest_are_reported_and_rebuilt(cache_dir):
    a = make_dataset(4, 0, cache_dir=cache_dir, n_jobs=1, progress=False)
    with np.load(a.path, allow_pickle=False) as z:
        members = {name: z[name] for name in z.files}
    members["targets"] = members["targets"] + 0.5  # edited targets, configs and manifest intact
    np.savez(a.path, **members)
    with pytest.warns(cache.CacheCorruptWarning, match=r"\['targets'\] do not match their stored digests"):
        b = make_dataset(4, 0, cache_dir=cache_dir, n_jobs=1, progress=False)
    assert not b.from_cache
    np.testing.assert_array_equal(b.targets, a.targets)
    c = make_dataset(4, 0, cache_dir=cache_dir, n_jobs=1, progress=False)  # the rebuilt file is good
    assert c.from_cache
    np.testing.assert_array_equal(c.targets, a.targets)


@pytest.mark.parametrize("kwargs, match", [
    ({"n_frames": 10**8}, r"n_frames must be an integer in \[1, 1000000\], got 100000000"),
    ({"chunk_size": 10**7}, r"chunk_size must be an integer in \[1, 10000\]"),
    ({"chunk_size": 0}, r"chunk_size must be an integer in \[1, 10000\]"),
    ({"n_jobs": 10**4}, r"n_jobs must be an integer in \[1, 64\]"),
    ({"render_options": {"blur_sigma": 1e4}}, r"blur_sigma must lie in \[0, 20\] px"),
    ({"robot": Robot(n_segments=50, colors=[(0, 0, 255)] * 50)},
     r"n_segments must be an integer in \[1, 20\]"),
])
def test_size_like_arguments_are_bounded(cache_dir, kwargs, match):
    args = {"n_frames": 3, "seed": 0, "cache_dir": cache_dir, "n_jobs": 1, "progress": False, **kwargs}
    with pytest.raises(ValueError, match=match):
        make_dataset(**args)
    assert not cache_dir.exists() or not any(cache_dir.iterdir())  # refused before any work
    with pytest.raises(ValueError, match=r"n must be an integer in \[1, 10000000\]"):
        sample_workspace(10**9, 0)


def test_empty_cache_dir_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match="cache_dir must be a folder path, got an empty string"):
        make_dataset(3, 0, cache_dir="", n_jobs=1, progress=False)
    assert not list(tmp_path.iterdir())


def test_env_var_chooses_the_cache_folder(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path / "env-cache"))
    ds = make_dataset(3, 0, n_jobs=1, progress=False)
    assert ds.path.parent == tmp_path / "env-cache"


def _fake_settle(robot, config, **options):
    """A stand-in for snakelab.physics.settle: the model shape sagging along -x."""
    shape = robot.shape(config)
    sag = options.get("sag", 0.0)
    centers = shape.disk_centers + sag * np.arange(shape.disk_centers.shape[1])[:, None] \
        * np.array([-1.0, 0.0, 0.0]) / shape.disk_centers.shape[1]
    tilt = kinematics.rot_y(-0.1 * sag / 0.003)
    rotations = tilt @ shape.end_rotations
    return RobotShape(centers, tilt @ shape.disk_frames, rotations, centers[:, -1])


@pytest.fixture
def fake_physics(monkeypatch):
    module = types.ModuleType("snakelab.physics")
    module.settle = _fake_settle
    monkeypatch.setitem(sys.modules, "snakelab.physics", module)
    monkeypatch.setattr(snakelab, "physics", module, raising=False)
    return module


def test_physics_shapes_are_cached_rendered_and_give_the_targets(cache_dir, fake_physics):
    ds = make_dataset(6, 2, shapes="physics", physics_options={"sag": 0.003}, cache_dir=cache_dir,
                      n_jobs=1, progress=False)
    robot = ds.robot
    settled = [_fake_settle(robot, c, sag=0.003) for c in ds.configs]
    np.testing.assert_allclose(ds.end_rotations, np.stack([s.end_rotations for s in settled]))
    np.testing.assert_allclose(ds.targets, kinematics.euler_zyx(ds.end_rotations))
    np.testing.assert_allclose(ds.commanded_targets, robot.euler_targets(ds.configs))
    assert np.abs(ds.targets - ds.commanded_targets).max() > 0.05
    f = ds.frame(3)
    g = render_shape(robot, ds.rig, settled[3], rng=frame_rng(2, 3))
    assert f.left.tobytes() == g.left.tobytes()
    np.testing.assert_array_equal(f.visible_pixels, ds.visibility[3])
    assert f.left.tobytes() != render_stereo(robot, ds.rig, ds.configs[3], rng=frame_rng(2, 3)).left.tobytes()
    # the settled shapes come back from the cache, and the options are part of the key
    again = make_dataset(6, 2, shapes="physics", physics_options={"sag": 0.003},
                         cache_dir=cache_dir, n_jobs=1, progress=False)
    assert again.from_cache
    np.testing.assert_array_equal(again.shape(3).disk_centers, settled[3].disk_centers)
    other = make_dataset(6, 2, shapes="physics", physics_options={"sag": 0.001},
                         cache_dir=cache_dir, n_jobs=1, progress=False)
    assert other.key != ds.key


def test_physics_settle_returning_garbage_is_a_clear_error(cache_dir, fake_physics, monkeypatch):
    monkeypatch.setattr(fake_physics, "settle", lambda robot, config, **kw: config)
    with pytest.raises(TypeError, match="physics.settle must return a RobotShape"):
        make_dataset(3, 0, shapes="physics", cache_dir=cache_dir, n_jobs=1, progress=False)


def test_make_dataset_bad_input(cache_dir):
    kw = {"cache_dir": cache_dir, "n_jobs": 1, "progress": False}
    with pytest.raises(ValueError, match=r"n_frames must be an integer in \[1, 1000000\]"):
        make_dataset(0, 0, **kw)
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        make_dataset(3, -2, **kw)
    with pytest.raises(ValueError, match="workspace must be one of"):
        make_dataset(3, 0, "huge", **kw)
    with pytest.raises(ValueError, match="shapes must be one of"):
        make_dataset(3, 0, shapes="fem", **kw)
    with pytest.raises(ValueError, match="unknown render option"):
        make_dataset(3, 0, render_options={"noise": 1}, **kw)
    with pytest.raises(ValueError, match="physics_options are only used"):
        make_dataset(3, 0, physics_options={"a": 1}, **kw)
    with pytest.raises(TypeError, match="rig must be"):
        make_dataset(3, 0, rig="rig", **kw)
    with pytest.raises(ValueError, match="n_jobs"):
        make_dataset(3, 0, cache_dir=cache_dir, n_jobs=0, progress=False)


def test_cli_generate(cache_dir, capsys):
    argv = ["generate", "--frames", "5", "--seed", "4", "--workspace", "wide", "--noise-sigma", "2",
            "--cache-dir", str(cache_dir), "--jobs", "1", "--no-progress"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "5 frames, wide workspace, model shapes, seed 4 (generated" in out
    assert str(cache_dir) in out and "segment 3" in out
    assert main(argv) == 0
    assert "loaded from cache" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["generate", "--frames", "0", "--cache-dir", str(cache_dir), "--no-progress"])
    assert "n_frames must be an integer in [1, 1000000]" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([])
