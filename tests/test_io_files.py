"""Stereo sets on disk: pairing left and right images by frame, and labels written where they
are read back."""

import cv2
import numpy as np
import pytest

from snakelab import io


def _write_folder(folder, names, values):
    folder.mkdir(parents=True)
    for name, v in zip(names, values, strict=True):
        cv2.imwrite(str(folder / f"{name}.png"), np.full((2, 3, 3), v, np.uint8))


def test_folders_named_differently_pair_by_frame_number_not_by_sorted_name(tmp_path):
    _write_folder(tmp_path / "L", [f"f{i}" for i in range(40)], range(40))
    _write_folder(tmp_path / "R", [f"f{i:03d}" for i in range(40)], range(40))
    files = io.pairs_from_folders(tmp_path / "L", tmp_path / "R")
    for i in range(len(files)):
        left, right = files.pair(i)
        assert left[0, 0, 0] == right[0, 0, 0] == i  # the same frame, in frame order


def test_camera_prefixes_and_suffixes_are_not_part_of_the_frame_key(tmp_path):
    _write_folder(tmp_path / "L", [f"cam1_{i:04d}" for i in (3, 1, 2)], (3, 1, 2))
    _write_folder(tmp_path / "R", [f"{i}_right" for i in (2, 3, 1)], (2, 3, 1))
    files = io.pairs_from_folders(tmp_path / "L", tmp_path / "R")
    assert [p.name for p in files.left] == ["cam1_0001.png", "cam1_0002.png", "cam1_0003.png"]
    assert [p.name for p in files.right] == ["1_right.png", "2_right.png", "3_right.png"]


def test_folders_whose_frame_names_do_not_match_are_refused_naming_one(tmp_path):
    _write_folder(tmp_path / "L", [f"f{i}" for i in range(4)], range(4))
    _write_folder(tmp_path / "R", [f"f{i}" for i in (0, 1, 2, 7)], range(4))
    with pytest.raises(ValueError, match=r"f3\.png \(frame 3\) has no image of frame 3 in .*R") as exc:
        io.pairs_from_folders(tmp_path / "L", tmp_path / "R")
    assert "frame key" in str(exc.value)


def test_folders_with_names_but_no_shared_key_are_refused(tmp_path):
    _write_folder(tmp_path / "L", ["apple", "pear"], (1, 2))
    _write_folder(tmp_path / "R", ["plum", "kiwi"], (1, 2))
    with pytest.raises(ValueError, match="cannot pair"):
        io.pairs_from_folders(tmp_path / "L", tmp_path / "R")


def test_exported_layout_still_pairs_in_order(tmp_path):
    image = np.zeros((2, 3, 3), np.uint8)
    csv_path = io.write_stereo_set(tmp_path, [image] * 12, [image] * 12, np.zeros((12, 1, 3)))
    files = io.pairs_from_folders(tmp_path / "left", tmp_path / "right")
    assert files == io.pairs_from_csv(csv_path)


def test_labels_written_in_another_folder_hold_paths_relative_to_the_csv(tmp_path, monkeypatch):
    image = np.zeros((2, 3, 3), np.uint8)
    src = tmp_path / "data" / "set"
    io.write_stereo_set(src, [image] * 2, [image] * 2, np.zeros((2, 1, 3)))
    monkeypatch.chdir(tmp_path / "data")  # image paths given relative to the working directory
    lefts = ["set/left/frame_000000.png", "set/left/frame_000001.png"]
    rights = ["set/right/frame_000000.png", "set/right/frame_000001.png"]
    out = io.write_labels(tmp_path / "out" / "deep" / "pred.csv", lefts, rights, np.zeros((2, 1, 3)))
    assert out.read_text().splitlines()[1].startswith("../../data/set/left/frame_000000.png,")
    monkeypatch.chdir(tmp_path)
    back = io.pairs_from_csv(out)
    assert [p.resolve() for p in back.left] == [(src / "left" / f"frame_00000{i}.png").resolve() for i in (0, 1)]
    assert back.pair(1)[0].shape == (2, 3, 3)
