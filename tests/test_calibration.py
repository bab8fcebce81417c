"""A rig from an OpenCV stereo calibration, and the calibration files cv2.FileStorage writes."""

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from snakelab.calibration_files import read_calibration, write_calibration
from snakelab.camera import OPENCV_KEYS, PinholeCamera, StereoRig

DIST = np.array([-0.21, 0.08, 0.0012, -0.0007, -0.01])


def distorted_rig():
    rig = StereoRig.default().moved(rotation=[0.02, -0.01, 0.03], translation=[0.003, 0.0, -0.002])
    K2 = rig.right.K.copy()
    K2[0, 0] *= 1.01
    K2[0, 2] += 3.0
    return StereoRig(PinholeCamera(rig.left.K, DIST, rig.image_size, rig.left.R, rig.left.t),
                     PinholeCamera(K2, DIST * 0.7, rig.image_size, rig.right.R, rig.right.t))


def workspace_points(n=50, seed=0):
    return np.random.default_rng(seed).uniform([-0.04, -0.04, 0.0], [0.04, 0.04, 0.09], (n, 3))


def test_to_opencv_is_the_right_camera_seen_from_the_left():
    rig = distorted_rig()
    c = rig.to_opencv()
    assert set(c) == set(OPENCV_KEYS)
    X = workspace_points()
    X_left = rig.left.to_camera(X)
    # the oracle: cv2.projectPoints of left-camera coordinates through R, T and the right intrinsics
    uv, _ = cv2.projectPoints(X_left, cv2.Rodrigues(c["R"])[0], c["T"], c["K2"], c["D2"])
    np.testing.assert_allclose(uv.reshape(-1, 2), rig.right.project(X), atol=1e-6)
    again = StereoRig.from_opencv(**c)
    np.testing.assert_allclose(again.left.R, np.eye(3))
    np.testing.assert_allclose(again.project(X_left)[1], rig.right.project(X), atol=1e-6)
    np.testing.assert_allclose(again.project(X_left)[0], rig.left.project(X), atol=1e-6)
    assert again.baseline == pytest.approx(rig.baseline)


def test_placed_moves_the_world_frame_to_the_base():
    rig = distorted_rig()
    seen = StereoRig.from_opencv(**rig.to_opencv()).placed(rig.left.R, rig.left.t)
    X = workspace_points(seed=1)
    for a, b in zip(seen.project(X), rig.project(X), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-6)
    # an arbitrary frame: placed(Rb, tb) then placed(Rb^T, -Rb^T tb) is the identity
    Rb = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix()
    tb = np.array([0.01, -0.02, 0.3])
    back = rig.placed(Rb, tb).placed(Rb.T, -Rb.T @ tb)
    for a, b in zip(back.project(X), rig.project(X), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-6)


def test_the_calibration_cv2_stereo_calibrate_finds_is_the_rigs():
    rig = distorted_rig()
    board = np.stack(np.meshgrid(np.arange(7), np.arange(5)), -1).reshape(-1, 2) * 0.006
    board = np.column_stack([board - board.mean(0), np.zeros(len(board))]).astype(np.float32)
    obj, img_l, img_r = [], [], []
    for i, rv in enumerate(([0.2, 0.1, 0.0], [-0.3, 0.2, 0.4], [0.1, -0.4, -0.3], [0.5, 0.0, 1.0])):
        X = board @ Rotation.from_rotvec(rv).as_matrix().T + [0.004 * i, 0.0, 0.04]
        uv_l, uv_r = rig.project(X)
        obj.append(board)
        img_l.append(uv_l.astype(np.float32))
        img_r.append(uv_r.astype(np.float32))
    c = rig.to_opencv()
    out = cv2.stereoCalibrate(obj, img_l, img_r, c["K1"], c["D1"], c["K2"], c["D2"], rig.image_size,
                              flags=cv2.CALIB_FIX_INTRINSIC)
    R, T = out[5], out[6]
    np.testing.assert_allclose(R, c["R"], atol=1e-4)
    np.testing.assert_allclose(T.ravel(), c["T"], atol=1e-5)


def test_distortion_is_what_cv2_undistort_points_removes():
    cam = distorted_rig().left
    X = workspace_points(seed=2)
    uv = cam.project(X)
    xn = cv2.undistortPoints(uv.reshape(-1, 1, 2), cam.K, cam.dist,
                             criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12))
    Xc = cam.to_camera(X)
    np.testing.assert_allclose(xn.reshape(-1, 2), Xc[:, :2] / Xc[:, 2:], atol=1e-7)
    pinhole = PinholeCamera(cam.K, None, cam.image_size, cam.R, cam.t).project(X)
    assert np.max(np.linalg.norm(uv - pinhole, axis=1)) > 1.0  # the distortion is not negligible


@pytest.mark.parametrize("suffix", [".yml", ".xml", ".json"])
def test_calibration_file_round_trip(tmp_path, suffix):
    rig = distorted_rig()
    path = tmp_path / f"stereo{suffix}"
    write_calibration(path, rig)
    again = read_calibration(path)
    for key, value in rig.to_opencv().items():
        np.testing.assert_allclose(np.ravel(again.to_opencv()[key]), np.ravel(value), atol=1e-12)


def test_reads_the_files_of_opencvs_stereo_calib_sample(tmp_path):
    rig = distorted_rig()
    c = rig.to_opencv()
    fs = cv2.FileStorage(str(tmp_path / "intrinsics.yml"), cv2.FILE_STORAGE_WRITE)
    fs.write("M1", c["K1"])
    fs.write("D1", c["D1"].reshape(1, -1))
    fs.write("M2", c["K2"])
    fs.write("D2", c["D2"].reshape(1, -1))
    fs.release()
    fs = cv2.FileStorage(str(tmp_path / "extrinsics.xml"), cv2.FILE_STORAGE_WRITE)
    fs.write("R", c["R"])
    fs.write("T", (c["T"] * 1000.0).reshape(3, 1))  # the board was measured in millimetres
    fs.write("R1", np.eye(3))
    fs.release()
    got = read_calibration(tmp_path / "intrinsics.yml", tmp_path / "extrinsics.xml", image_size=(640, 480),
                           t_scale=1e-3)
    X = rig.left.to_camera(workspace_points(seed=3))
    np.testing.assert_allclose(got.project(X)[1], StereoRig.from_opencv(**c).project(X)[1], atol=1e-6)
    with pytest.raises(ValueError, match="no image size"):
        read_calibration(tmp_path / "intrinsics.yml", tmp_path / "extrinsics.xml", t_scale=1e-3)
    with pytest.raises(ValueError, match=r"T must be the translation.*millimetres"):
        read_calibration(tmp_path / "intrinsics.yml", tmp_path / "extrinsics.xml", image_size=(640, 480))
    with pytest.raises(ValueError, match="no R .*looked for R, rotation"):
        read_calibration(tmp_path / "intrinsics.yml", image_size=(640, 480))


def test_bad_calibration_arguments_are_named(tmp_path):
    with pytest.raises(ValueError, match="must end in one of"):
        read_calibration(tmp_path / "stereo.txt")
    with pytest.raises(FileNotFoundError, match="no calibration file"):
        read_calibration(tmp_path / "missing.yml")
    (tmp_path / "junk.yml").write_text("this: [is not: closed\n")
    with pytest.raises(ValueError, match="cv2.FileStorage can read"):
        read_calibration(tmp_path / "junk.yml")
    with pytest.raises(TypeError, match="rig must be"):
        write_calibration(tmp_path / "a.yml", "rig")
    c = StereoRig.default().to_opencv()
    with pytest.raises(ValueError, match="R must be a proper rotation"):
        StereoRig.from_opencv(**{**c, "R": c["R"] * 1.1})
    with pytest.raises(ValueError, match="dist must hold"):
        StereoRig.from_opencv(**{**c, "D1": np.zeros(6)})
