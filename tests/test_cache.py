"""Tests of snakelab.cache: atomic writes, manifest checks, corrupt files, resumable chunks."""

import json
from pathlib import Path

import numpy as np
import pytest

import snakelab
from snakelab import cache
from snakelab.cache import (
    CacheCorruptError,
    CacheCorruptWarning,
    build_chunked,
    canonical_manifest,
    chunk_dir,
    load_arrays,
    load_or_build,
    manifest_key,
    save_arrays,
)

MANIFEST = {"n": 10, "seed": 3, "opts": {"sigma": 1.5, "range": (0.5, 2.0)}}


def _arrays():
    return {"x": np.arange(10.0), "m": np.eye(3, dtype=np.int32)}


def test_round_trip_with_manifest_and_sidecar(tmp_path):
    path = tmp_path / "a.npz"
    save_arrays(path, _arrays(), MANIFEST)
    out = load_arrays(path, MANIFEST)
    assert set(out) == {"x", "m"}
    np.testing.assert_array_equal(out["x"], np.arange(10.0))
    assert out["m"].dtype == np.int32
    assert cache.read_manifest(path) == canonical_manifest(MANIFEST)
    assert json.loads((tmp_path / "a.json").read_text()) == canonical_manifest(MANIFEST)
    # the stored file loads with allow_pickle=False (no object arrays inside)
    with np.load(path, allow_pickle=False) as z:
        assert set(z.files) == {"x", "m", cache.MANIFEST_KEY, cache.DIGEST_KEY}
    assert load_arrays(tmp_path / "missing.npz", MANIFEST) is None
    assert load_arrays(path, {**MANIFEST, "n": 11}) is None


def test_object_arrays_and_bad_names_are_refused(tmp_path):
    with pytest.raises(TypeError, match="dtype object"):
        save_arrays(tmp_path / "o.npz", {"x": np.array([{"a": 1}], dtype=object)}, MANIFEST)
    with pytest.raises(ValueError, match="array names"):
        save_arrays(tmp_path / "o.npz", {"not a name": np.zeros(2)}, MANIFEST)
    with pytest.raises(TypeError, match="JSON-serialisable"):
        save_arrays(tmp_path / "o.npz", _arrays(), {"f": object()})
    assert not list(tmp_path.iterdir())


def test_write_is_atomic_when_interrupted(tmp_path, monkeypatch):
    path = tmp_path / "a.npz"
    save_arrays(path, _arrays(), MANIFEST)
    before = path.read_bytes()

    def failing_savez(f, **arrays):
        f.write(b"PK partial garbage")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez", failing_savez)
    with pytest.raises(KeyboardInterrupt):
        save_arrays(path, {"x": np.zeros(3)}, {"other": 1})
    assert path.read_bytes() == before                # the old file is intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "a.npz"]  # no temp file


def test_load_or_build_builds_once_and_rebuilds_on_a_changed_manifest(tmp_path):
    path = tmp_path / "a.npz"
    calls = []

    def build():
        calls.append(1)
        return {"x": np.full(4, len(calls), dtype=float)}

    first = load_or_build(path, MANIFEST, build)
    again = load_or_build(path, MANIFEST, build)
    assert len(calls) == 1
    np.testing.assert_array_equal(first["x"], again["x"])
    changed = load_or_build(path, {**MANIFEST, "seed": 4}, build)
    assert len(calls) == 2 and changed["x"][0] == 2
    assert cache.read_manifest(path)["seed"] == 4


@pytest.mark.parametrize("damage", ["truncate", "garbage", "flip"])
def test_corrupt_file_is_reported_and_rebuilt(tmp_path, damage):
    path = tmp_path / "a.npz"
    save_arrays(path, {"x": np.arange(5000.0)}, MANIFEST)
    raw = bytearray(path.read_bytes())
    if damage == "truncate":
        raw = raw[: len(raw) // 2]
    elif damage == "garbage":
        raw = bytearray(b"not a zip file at all")
    else:  # flip bytes inside the array data: the zip CRC check catches it
        for i in range(2000, 2010):
            raw[i] ^= 0xFF
    path.write_bytes(bytes(raw))
    with pytest.raises(CacheCorruptError, match="a.npz"):
        load_arrays(path, MANIFEST)
    with pytest.warns(CacheCorruptWarning, match=r"a\.npz.*rebuilding"):
        out = load_or_build(path, MANIFEST, lambda: {"x": np.arange(3.0)})
    np.testing.assert_array_equal(out["x"], np.arange(3.0))
    np.testing.assert_array_equal(load_arrays(path, MANIFEST)["x"], np.arange(3.0))


def _square_chunk(start, stop):
    i = np.arange(start, stop)
    return {"sq": i**2, "pair": np.stack([i, -i], axis=1)}


def test_build_chunked_concatenates_in_order(tmp_path):
    out = build_chunked(tmp_path / "c.npz", MANIFEST, 23, _square_chunk, chunk_size=5, n_jobs=1,
                        progress=False)
    np.testing.assert_array_equal(out["sq"], np.arange(23) ** 2)
    assert out["pair"].shape == (23, 2)
    assert len(list(chunk_dir(tmp_path / "c.npz").glob("chunk-*.npz"))) == 5


def test_build_chunked_with_two_workers_matches_one(tmp_path):
    def chunk(start, stop):  # a closure: pickled by value for the joblib workers
        return {"v": np.sqrt(np.arange(start, stop, dtype=float))}

    one = build_chunked(tmp_path / "one.npz", MANIFEST, 40, chunk, chunk_size=7, n_jobs=1,
                        progress=False)
    two = build_chunked(tmp_path / "two.npz", MANIFEST, 40, chunk, chunk_size=7, n_jobs=2,
                        progress=False)
    np.testing.assert_array_equal(one["v"], two["v"])


def test_interrupted_build_resumes_without_recomputing_finished_chunks(tmp_path):
    path = tmp_path / "c.npz"
    calls = []

    def flaky(start, stop):
        calls.append(start)
        if start == 20:
            raise RuntimeError("simulated interruption")
        return _square_chunk(start, stop)

    with pytest.raises(RuntimeError, match="simulated interruption"):
        build_chunked(path, MANIFEST, 40, flaky, chunk_size=10, n_jobs=1, progress=False)
    assert calls == [0, 10, 20]
    assert len(list(chunk_dir(path).glob("chunk-*.npz"))) == 2

    calls.clear()
    out = load_or_build(path, MANIFEST, lambda: build_chunked(
        path, MANIFEST, 40, lambda a, b: (calls.append(a), _square_chunk(a, b))[1],
        chunk_size=10, n_jobs=1, progress=False))
    assert calls == [20, 30]  # only the missing chunks
    np.testing.assert_array_equal(out["sq"], np.arange(40) ** 2)
    assert not chunk_dir(path).exists()  # cleaned up once the final file is written
    # chunks of other parameters are never reused
    calls.clear()
    build_chunked(path, {**MANIFEST, "seed": 9}, 40, lambda a, b: (calls.append(a),
                  _square_chunk(a, b))[1], chunk_size=10, n_jobs=1, progress=False)
    assert calls == [0, 10, 20, 30]


def test_corrupt_chunk_is_reported_and_recomputed(tmp_path):
    path = tmp_path / "c.npz"
    build_chunked(path, MANIFEST, 20, _square_chunk, chunk_size=10, n_jobs=1, progress=False)
    bad = sorted(chunk_dir(path).glob("chunk-*.npz"))[1]
    bad.write_bytes(b"broken")
    calls = []
    with pytest.warns(CacheCorruptWarning, match=bad.name):
        out = build_chunked(path, MANIFEST, 20, lambda a, b: (calls.append(a), _square_chunk(a, b))[1],
                            chunk_size=10, n_jobs=1, progress=False)
    assert calls == [10]
    np.testing.assert_array_equal(out["sq"], np.arange(20) ** 2)


def test_bad_chunks_and_arguments_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="leading axis 5"):
        build_chunked(tmp_path / "c.npz", MANIFEST, 5, lambda a, b: {"v": np.zeros(3)},
                      chunk_size=5, n_jobs=1, progress=False)
    with pytest.raises(ValueError, match=r"n_items must be an integer in \[1, 10000000\]"):
        build_chunked(tmp_path / "c.npz", MANIFEST, 0, _square_chunk, progress=False)
    with pytest.raises(ValueError, match="n_jobs"):
        build_chunked(tmp_path / "c.npz", MANIFEST, 5, _square_chunk, n_jobs=0, progress=False)
    # size-like arguments have upper bounds too: an absurd size is refused before any work
    with pytest.raises(ValueError, match=r"n_items must be an integer in \[1, 10000000\], got 10000000000"):
        build_chunked(tmp_path / "c.npz", MANIFEST, 10**10, _square_chunk, progress=False)
    with pytest.raises(ValueError, match=r"chunk_size must be an integer in \[1, 100000\]"):
        build_chunked(tmp_path / "c.npz", MANIFEST, 5, _square_chunk, chunk_size=10**9, progress=False)
    with pytest.raises(ValueError, match=r"n_jobs must be an integer in \[1, 64\]"):
        build_chunked(tmp_path / "c.npz", MANIFEST, 5, _square_chunk, n_jobs=10**5, progress=False)
    with pytest.raises(TypeError, match="manifest must be a dict"):
        load_or_build(tmp_path / "c.npz", [1, 2], dict)


def test_manifest_key_and_canonical_form():
    a = {"b": 1, "a": (1.0, 2.0), "c": np.float64(0.1), "d": np.int64(3), "e": np.array([1, 2])}
    b = {"e": [1, 2], "d": 3, "c": 0.1, "a": [1.0, 2.0], "b": 1}
    assert canonical_manifest(a) == b
    assert manifest_key(a) == manifest_key(b)
    assert manifest_key({"x": 1}) != manifest_key({"x": 2})
    assert len(manifest_key(a)) == 16


def test_default_cache_dir_is_the_repo_data_folder_or_the_env_var(tmp_path, monkeypatch):
    monkeypatch.delenv(cache.ENV_VAR, raising=False)
    monkeypatch.chdir(tmp_path)
    repo = Path(snakelab.__file__).resolve().parent.parent
    assert cache.default_cache_dir() == repo / "data" / "cache"
    assert cache.resolve_cache_dir(None) == repo / "data" / "cache"
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path / "elsewhere"))
    assert cache.resolve_cache_dir(None) == tmp_path / "elsewhere"
    assert cache.resolve_cache_dir(tmp_path / "x") == tmp_path / "x"
    with pytest.raises(TypeError, match="cache_dir must be a folder path"):
        cache.resolve_cache_dir(3)


@pytest.mark.parametrize("blank", ["", "   "])
def test_an_empty_cache_dir_is_refused_not_the_current_directory(tmp_path, monkeypatch, blank):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match="cache_dir must be a folder path, got an empty string"):
        cache.resolve_cache_dir(blank)
    assert not list(tmp_path.iterdir())


def test_a_cache_dir_that_is_a_file_is_a_clear_error(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(NotADirectoryError, match="cache_dir .*file.* is a file, not a folder"):
        cache.resolve_cache_dir(tmp_path / "file")


def test_an_installed_package_caches_in_the_user_cache_not_beside_itself(tmp_path, monkeypatch):
    # a wheel install: site-packages/snakelab with no pyproject.toml or data/ beside it
    site = tmp_path / "site-packages"
    (site / "snakelab").mkdir(parents=True)
    monkeypatch.setattr(cache, "_PACKAGE_DIR", site / "snakelab")
    monkeypatch.delenv(cache.ENV_VAR, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.default_cache_dir() == tmp_path / "xdg" / "snakelab"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache.default_cache_dir() == tmp_path / "home" / ".cache" / "snakelab"


# ---------------------------------------------------------------- edited arrays: a member changed on disk is caught

def _rewrite(path, **changes):
    """Rewrite an .npz with some members replaced and everything else (manifest, digests) kept."""
    with np.load(path, allow_pickle=False) as z:
        members = {name: z[name] for name in z.files}
    members.update(changes)
    np.savez(path, **members)


def test_an_edited_array_behind_an_intact_manifest_is_reported_and_rebuilt(tmp_path):
    path = tmp_path / "a.npz"
    save_arrays(path, _arrays(), MANIFEST)
    edited = np.arange(10.0)
    edited[3] = 99.0
    _rewrite(path, x=edited)  # a valid zip, valid CRCs, the same manifest
    with np.load(path, allow_pickle=False) as z:  # the manifest alone still looks right
        assert json.loads(str(z[cache.MANIFEST_KEY])) == canonical_manifest(MANIFEST)
    with pytest.raises(CacheCorruptError, match=r"array\(s\) \['x'\] do not match their stored digests"):
        load_arrays(path, MANIFEST)
    calls = []
    with pytest.warns(CacheCorruptWarning, match="a.npz"):
        out = load_or_build(path, MANIFEST, lambda: (calls.append(1), _arrays())[1])
    assert calls == [1]
    np.testing.assert_array_equal(out["x"], np.arange(10.0))
    np.testing.assert_array_equal(load_arrays(path, MANIFEST)["x"], np.arange(10.0))  # rebuilt file is good


@pytest.mark.parametrize("change", ["dtype", "shape", "extra", "missing", "no digests"])
def test_every_kind_of_array_edit_is_found(tmp_path, change):
    path = tmp_path / "a.npz"
    save_arrays(path, _arrays(), MANIFEST)
    with np.load(path, allow_pickle=False) as z:
        members = {name: z[name] for name in z.files}
    if change == "dtype":
        members["m"] = members["m"].astype(np.int64)
    elif change == "shape":
        members["x"] = members["x"].reshape(2, 5)
    elif change == "extra":
        members["y"] = np.zeros(2)
    elif change == "missing":
        del members["m"]
    else:
        del members[cache.DIGEST_KEY]  # a file written before digests existed
    np.savez(path, **members)
    with pytest.raises(CacheCorruptError):
        load_arrays(path, MANIFEST)


def test_reserved_names_and_digests():
    with pytest.raises(ValueError, match="array names"):
        cache._check_arrays({cache.DIGEST_KEY: np.zeros(1)})
    a = np.arange(6.0).reshape(2, 3)
    assert cache.array_digest(a) == cache.array_digest(a.copy(order="F"))  # values, not layout
    assert cache.array_digest(a) != cache.array_digest(a.T)
    assert cache.array_digest(np.zeros(0)) != cache.array_digest(np.zeros((0, 2)))


def test_caches_and_saved_objects_share_one_canonical_json_and_one_digest(tmp_path):
    """A manifest keys a cache file and is checked in a ``.skops`` archive by the same two helpers."""
    import zipfile

    from snakelab import persistence
    from snakelab._files import canonical_json, members_digest

    manifest = {"b": (1, 2), "a": np.float64(0.5)}
    path = persistence.save({"w": np.arange(3.0)}, tmp_path / "w", manifest=manifest)
    header = persistence.read_header(path)
    assert header["manifest"] == canonical_manifest(manifest)
    with zipfile.ZipFile(path) as z:
        members = {name: z.read(name) for name in z.namelist() if name != persistence.HEADER}
    assert header["digest"] == members_digest(members, canonical_json(manifest))
    assert cache.manifest_key(manifest) == members_digest({}, canonical_json(manifest))[:16]
    a = np.arange(6, dtype=np.int16).reshape(2, 3)
    assert cache.array_digest(a) == members_digest({"<i2(2, 3)": a.tobytes()})
