"""fit / predict / evaluate with --calibration FILE (cv2.FileStorage) and --robot FILE, end to end."""

import json

import cv2
import pytest
from test_cli import assert_one_clear_line, snakelab
from test_cli_own_robot import COLORS, ok

from snakelab import persistence
from snakelab.calibration_files import write_calibration
from snakelab.camera import StereoRig


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    root = tmp_path_factory.mktemp("calibrated")
    cache = str(root / "cache")
    ok(snakelab("export", "--frames", "30", "--out", "train", "--cache-dir", cache, "--no-progress", cwd=root))
    ok(snakelab("export", "--frames", "4", "--seed", "5", "--out", "test", "--cache-dir", cache, "--no-progress",
                cwd=root))
    c = StereoRig.default().to_opencv()  # the exported set's cameras, as OpenCV's stereo_calib sample saves them
    fs = cv2.FileStorage(str(root / "stereo.yml"), cv2.FILE_STORAGE_WRITE)
    for key, name in (("K1", "M1"), ("D1", "D1"), ("K2", "M2"), ("D2", "D2"), ("R", "R")):
        fs.write(name, c[key])
    fs.write("T", c["T"].reshape(3, 1) * 1000.0)  # millimetres
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.release()
    (root / "robot.json").write_text(json.dumps({"n_segments": 3, "segment_lengths": 0.03, "disk_radius": 0.0045}))
    fit = ok(snakelab("fit", "train/labels.csv", "--colors", COLORS, "--model", "m", "--calibration", "stereo.yml",
                      "--t-scale", "1e-3", "--robot", "robot.json", "--no-progress", cwd=root, timeout=300))
    return root, fit


def test_fit_places_the_base_and_saves_the_refiner(work):
    root, fit = work
    assert "calibrated: the robot's base placed in the rig from 20 frames" in fit.stdout
    header = persistence.read_header(root / "m.skops")
    assert header["kind"] == "snakelab.pipeline.StereoPipeline"


def test_predict_and_evaluate_refine_with_a_recalibrated_rig(work):
    root, _ = work
    write_calibration(root / "again.xml", StereoRig.default())
    pred = ok(snakelab("predict", "--model", "m", "--labels", "test/labels.csv", "--out", "pred.csv",
                       "--calibration", "again.xml", "--no-progress", cwd=root, timeout=300))
    assert "4 frames -> pred.csv" in pred.stdout
    ev = ok(snakelab("evaluate", "test/labels.csv", "--model", "m", "--no-progress", cwd=root, timeout=300))
    assert "4 frames, 3 segments" in ev.stdout


def test_calibration_errors_are_one_clear_line(work):
    root, _ = work
    run = snakelab("fit", "train/labels.csv", "--colors", COLORS, "--model", "m2", "--robot", "robot.json",
                   "--no-progress", cwd=root)
    assert_one_clear_line(run, 2, "--robot", "--calibration")
    run = snakelab("evaluate", "test/labels.csv", "--model", "m", "--calibration", "stereo.yml", "--no-progress",
                   cwd=root)
    assert_one_clear_line(run, 2, "T must be the translation", "millimetres")
    run = snakelab("evaluate", "test/labels.csv", "--model", "m", "--calibration", "missing.yml", cwd=root)
    assert_one_clear_line(run, 1, "missing.yml")
