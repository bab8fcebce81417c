"""Tests of snakelab.io: stereo pairs and labels on disk, with clear errors for bad files."""

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from snakelab import io
from snakelab.dataset import sample_workspace
from snakelab.robot import Robot


def _image(value=100, size=(6, 4)):
    return np.full((size[1], size[0], 3), value, np.uint8)


def _write_pairs(folder, n, size=(6, 4), names=None, right_names=None):
    names = names or [f"f{i:02d}.png" for i in range(n)]
    right_names = right_names or names
    for side, files in (("L", names), ("R", right_names)):
        (folder / side).mkdir(exist_ok=True)
        for i, name in enumerate(files):
            assert cv2.imwrite(str(folder / side / name), _image(10 * i, size))
    return folder / "L", folder / "R"


# ---------------------------------------------------------------- images and folders

def test_read_image_is_bgr_uint8_and_grey_images_become_bgr(tmp_path):
    colour = np.zeros((3, 5, 3), np.uint8)
    colour[..., 2] = 200  # red in BGR
    cv2.imwrite(str(tmp_path / "c.png"), colour)
    cv2.imwrite(str(tmp_path / "g.png"), np.full((3, 5), 77, np.uint8))
    np.testing.assert_array_equal(io.read_image(tmp_path / "c.png"), colour)
    grey = io.read_image(tmp_path / "g.png")
    assert grey.shape == (3, 5, 3) and grey.dtype == np.uint8 and np.all(grey == 77)


def test_a_missing_or_unreadable_image_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such image file.*nope.png"):
        io.read_image(tmp_path / "nope.png")
    (tmp_path / "broken.png").write_bytes(b"not an image at all")
    with pytest.raises(ValueError, match=r"broken.png is not a readable image \(PNG or JPEG expected\)"):
        io.read_image(tmp_path / "broken.png")
    (tmp_path / "empty.jpg").write_bytes(b"")
    with pytest.raises(ValueError, match="empty.jpg is not a readable image"):
        io.read_image(tmp_path / "empty.jpg")
    with pytest.raises(ValueError, match="is not an image file"):
        io.read_image(tmp_path)


def test_image_files_are_sorted_and_filtered_by_suffix(tmp_path):
    for name in ("b.PNG", "a.jpg", "c.jpeg", "notes.txt", "d.bmp"):
        (tmp_path / name).write_bytes(b"x")
    assert [p.name for p in io.image_files(tmp_path)] == ["a.jpg", "b.PNG", "c.jpeg"]
    with pytest.raises(FileNotFoundError, match="no such image folder"):
        io.image_files(tmp_path / "missing")
    with pytest.raises(ValueError, match="is not a folder"):
        io.image_files(tmp_path / "a.jpg")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="holds no image"):
        io.image_files(tmp_path / "empty")


def test_pairs_from_folders_match_by_frame_in_frame_order(tmp_path):
    left, right = _write_pairs(tmp_path, 3, names=["2.png", "0.png", "1.png"],
                               right_names=["r2.png", "r0.png", "r1.png"])
    files = io.pairs_from_folders(left, right)
    assert [p.name for p in files.left] == ["0.png", "1.png", "2.png"]
    assert [p.name for p in files.right] == ["r0.png", "r1.png", "r2.png"]
    lefts, rights = files.read_all()
    # image i was written with value 10 * i under the i-th name of each list
    assert [int(x[0, 0, 0]) for x in lefts] == [10, 20, 0]
    assert [int(x[0, 0, 0]) for x in rights] == [10, 20, 0]


def test_left_and_right_counts_that_differ_are_an_error(tmp_path):
    left, right = _write_pairs(tmp_path, 3)
    (right / "f02.png").unlink()
    with pytest.raises(ValueError, match=r"L holds 3 images but .*R holds 2"):
        io.pairs_from_folders(left, right)
    with pytest.raises(ValueError, match="3 left and 2 right"):
        io.StereoFiles(("a", "b", "c"), ("a", "b"))
    with pytest.raises(ValueError, match="at least one pair"):
        io.StereoFiles((), ())


def test_an_image_of_another_size_is_an_error_naming_it(tmp_path):
    left, right = _write_pairs(tmp_path, 3)
    cv2.imwrite(str(right / "f01.png"), _image(5, size=(8, 4)))
    files = io.pairs_from_folders(left, right)
    files.pair(0)
    with pytest.raises(ValueError, match=r"f01.png is 8 x 4 px, the other images are 6 x 4 px"):
        files.read_all()
    with pytest.raises(ValueError, match=r"f00.png is 6 x 4 px, the other images are 8 x 2 px"):
        files.pair(0, (8, 2))


def test_chunks_read_everything_in_order(tmp_path):
    files = io.pairs_from_folders(*_write_pairs(tmp_path, 5))
    chunks = list(files.chunks(2))
    assert [len(a) for a, _ in chunks] == [2, 2, 1]
    assert [int(x[0, 0, 0]) for a, _ in chunks for x in a] == [0, 10, 20, 30, 40]
    with pytest.raises(ValueError, match=r"size must be an integer in \[1, 100000\]"):
        next(files.chunks(0))


# ---------------------------------------------------------------- CSV files

def test_pairs_from_csv_are_relative_to_the_csv(tmp_path):
    _write_pairs(tmp_path, 2)
    (tmp_path / "sub").mkdir()
    csv_path = tmp_path / "sub" / "set.csv"
    csv_path.write_text(f"left,right,extra\n../L/f00.png,../R/f00.png,x\n{tmp_path / 'L/f01.png'},"
                        "../R/f01.png,y\n")
    files = io.pairs_from_csv(csv_path)
    lefts, rights = files.read_all()
    assert [int(x[0, 0, 0]) for x in lefts] == [0, 10]


@pytest.mark.parametrize("text, message", [
    ("", "is empty"),
    ("left,seg1_alpha\na.png,1\n", "has no 'right' column"),
    ("left,right\n", "has a header but no frame"),
    ("left,right\na.png\n", "line 2: 1 cells, the header has 2"),
    ("left,right\na.png,\n", "line 2: the 'right' cell is empty"),
    ("left,right,left\na,b,c\n", "repeats a column name"),
])
def test_malformed_csv_files_are_clear_errors(tmp_path, text, message):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ValueError, match=message):
        io.pairs_from_csv(p)


def test_a_missing_csv_and_a_missing_listed_image(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such CSV file"):
        io.read_labels(tmp_path / "labels.csv")
    p = tmp_path / "set.csv"
    p.write_text("left,right\nL/0.png,R/0.png\n")
    files = io.pairs_from_csv(p)  # the paths are checked when the images are read
    with pytest.raises(FileNotFoundError, match=r"no such image file: '.*L/0.png'"):
        files.read_all()


# ---------------------------------------------------------------- labels

@given(arrays(np.float64, st.tuples(st.integers(1, 4), st.integers(1, 3), st.just(3)),
              elements=st.floats(-179.0, 179.0)))
def test_labels_round_trip_through_the_csv(tmp_path_factory, E_deg):
    folder = tmp_path_factory.mktemp("labels")
    n = len(E_deg)
    left = [folder / "left" / f"{i}.png" for i in range(n)]
    right = [folder / "right" / f"{i}.png" for i in range(n)]
    p = io.write_labels(folder / "labels.csv", left, right, np.radians(E_deg))
    back = io.read_labels(p)
    np.testing.assert_allclose(np.degrees(back.euler), E_deg, rtol=0, atol=1e-9)
    assert back.configs is None and back.n_segments == E_deg.shape[1]
    assert p.read_text().splitlines()[1].startswith("left/0.png,right/0.png,")  # relative paths
    assert [x.name for x in back.files.left] == [x.name for x in left]


def test_configurations_are_converted_like_the_robot_does(tmp_path):
    robot = Robot()
    configs = sample_workspace(5, np.random.default_rng(3))
    cols = io.label_columns(3, "configuration")
    lines = ["left,right," + ",".join(cols)]
    for i, c in enumerate(np.degrees(configs)):
        lines.append(f"l{i}.png,r{i}.png," + ",".join(repr(float(v)) for v in c.ravel()))
    (tmp_path / "c.csv").write_text("\n".join(lines) + "\n")
    labels = io.read_labels(tmp_path / "c.csv")
    np.testing.assert_allclose(labels.euler, robot.euler_targets(configs), atol=1e-12)
    np.testing.assert_allclose(labels.configs, configs, atol=1e-12)


@pytest.mark.parametrize("header, row, message", [
    ("left,right,seg1_alpha,seg1_beta", "a,b,1,2", r"lacks the columns \['seg1_gamma'\]"),
    ("left,right,seg1_alpha,seg1_beta,seg1_gamma,seg3_alpha,seg3_beta,seg3_gamma", "a,b,1,2,3,4,5,6",
     r"lacks the columns \['seg2_alpha', 'seg2_beta', 'seg2_gamma'\]"),
    ("left,right,seg1_alpha,seg1_beta,seg1_gamma,seg1_theta", "a,b,1,2,3,4", "mixes Euler-angle and configuration"),
    ("left,right,other", "a,b,1", "has no angle columns"),
    ("left,right,seg1_alpha,seg1_beta,seg1_gamma", "a,b,1,x,3", "line 2: column seg1_beta must be a number"),
    ("left,right,seg1_alpha,seg1_beta,seg1_gamma", "a,b,1,,3", "line 2: column seg1_beta is empty"),
    ("left,right,seg1_alpha,seg1_beta,seg1_gamma", "a,b,1,inf,3", "column seg1_beta must be finite"),
    ("left,right,seg1_theta,seg1_delta", "a,b,120,0", "configurations are out of range"),
])
def test_malformed_labels_are_clear_errors(tmp_path, header, row, message):
    p = tmp_path / "labels.csv"
    p.write_text(f"{header}\n{row}\n")
    with pytest.raises(ValueError, match=message):
        io.read_labels(p)


def test_empty_cells_are_nan_when_allowed_and_written_for_nan(tmp_path):
    E = np.radians([[[1.0, 2.0, 3.0], [np.nan] * 3]])
    p = io.write_labels(tmp_path / "pred.csv", [tmp_path / "a.png"], [tmp_path / "b.png"], E)
    cells = p.read_text().splitlines()[1].split(",")
    assert cells[:2] == ["a.png", "b.png"] and cells[5:] == ["", "", ""]
    np.testing.assert_allclose([float(c) for c in cells[2:5]], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="column seg2_alpha is empty"):
        io.read_labels(p)
    back = io.read_labels(p, allow_missing=True)
    np.testing.assert_allclose(np.degrees(back.euler[0, 0]), [1.0, 2.0, 3.0])
    assert np.isnan(back.euler[0, 1]).all()


def test_write_labels_checks_its_input(tmp_path):
    with pytest.raises(ValueError, match=r"euler must have shape \(n_frames, n_seg, 3\)"):
        io.write_labels(tmp_path / "x.csv", ["a"], ["b"], np.zeros((1, 3)))
    with pytest.raises(ValueError, match="must be as long"):
        io.write_labels(tmp_path / "x.csv", ["a", "b"], ["b"], np.zeros((1, 1, 3)))
    assert not (tmp_path / "x.csv").exists()


def test_write_stereo_set_is_read_back_exactly(tmp_path):
    rng = np.random.default_rng(0)
    lefts = [rng.integers(0, 256, (8, 10, 3)).astype(np.uint8) for _ in range(3)]
    rights = [rng.integers(0, 256, (8, 10, 3)).astype(np.uint8) for _ in range(3)]
    E = rng.uniform(-1, 1, (3, 2, 3))
    p = io.write_stereo_set(tmp_path / "set", lefts, rights, E)
    labels = io.read_labels(p)
    got_l, got_r = labels.files.read_all()
    for a, b in zip(got_l + got_r, lefts + rights, strict=True):
        np.testing.assert_array_equal(a, b)  # PNG is lossless
    np.testing.assert_allclose(labels.euler, E, atol=1e-12)
    assert sorted(x.name for x in (tmp_path / "set" / "left").iterdir())[0] == "frame_000000.png"
    with pytest.raises(ValueError, match="suffix must be"):
        io.write_stereo_set(tmp_path / "other", lefts, rights, E, suffix=".bmp")
