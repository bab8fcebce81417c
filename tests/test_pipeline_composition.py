"""StereoPipeline as a composition of parts: a descriptor registered by one call, a preprocessing
step and a plain scikit-learn regressor each run through fit, predict, save and load."""

import cv2
import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.neighbors import KNeighborsRegressor

from snakelab import descriptors as D
from snakelab import persistence
from snakelab.camera import StereoRig
from snakelab.dataset import sample_workspace
from snakelab.estimation import PooledRegressor
from snakelab.pipeline import StereoPipeline
from snakelab.preprocess import StereoUndistort
from snakelab.render import render_stereo
from snakelab.robot import Robot

K = np.array([[520.0, 0.0, 320.0], [0.0, 520.0, 240.0], [0.0, 0.0, 1.0]])
DIST = np.array([-0.08, 0.02, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def rendered():
    robot = Robot()
    configs = sample_workspace(50, np.random.default_rng(7))
    frames = render_stereo(robot, StereoRig.default(), configs, rng=7)
    return [f.left for f in frames], [f.right for f in frames], robot.euler_targets(configs)


@pytest.fixture
def toy():
    """A descriptor of one module function and one registration: per camera, the edge points'
    count (times ``scale``) and mean position; removed from the registry afterwards."""
    def describe(seg, opts):
        out = np.full((seg.n_segments, 6), np.nan)
        for k, (pl, pr) in enumerate(zip(seg.points_left, seg.points_right, strict=True)):
            if len(pl) and len(pr):
                out[k] = [len(pl) * opts["scale"], *pl.mean(axis=0), len(pr) * opts["scale"], *pr.mean(axis=0)]
        return out

    def check(scale=1.0):
        if not scale > 0:
            raise ValueError(f"scale must be > 0, got {scale!r}")
        return {"scale": float(scale)}

    entry = D.register_descriptor(D.Descriptor("toy_pipe", "toy counts", check, lambda o: 6, describe))
    yield entry
    if "toy_pipe" in D.descriptor_names():
        D.DESCRIPTORS.remove("toy_pipe")


def _assert_same(a, b, lefts, rights):
    np.testing.assert_array_equal(a.predict_many(lefts, rights), b.predict_many(lefts, rights))
    np.testing.assert_array_equal(a.predict(lefts[0], rights[0]), b.predict(lefts[0], rights[0]))
    np.testing.assert_array_equal(a.descriptors_many(lefts, rights), b.descriptors_many(lefts, rights))


def test_a_registered_toy_descriptor_runs_through_fit_predict_save_and_load(rendered, toy, tmp_path):
    lefts, rights, E = rendered
    pipe = StereoPipeline(descriptor="toy_pipe", descriptor_options={"scale": 0.5}, estimator=KNeighborsRegressor(3),
                          max_novelty=None, stereo_check=False).fit(lefts[:40], rights[:40], E[:40])
    assert pipe.descriptor_options_ == {"scale": 0.5} and isinstance(pipe.estimator_, PooledRegressor)
    H = pipe.descriptors_many(lefts[40:], rights[40:])
    assert H.shape == (10, 3, 6) and np.isfinite(H).all()
    # the oracle: the toy's numbers from the segmenter's own edge points of that pair
    edges = pipe.segmenter_.segment_edges(lefts[40])
    for k, points in enumerate(edges.points):
        np.testing.assert_allclose(H[0, k, :3], [0.5 * len(points), *points.mean(axis=0)])
    np.testing.assert_array_equal(pipe.predict_many(lefts[40:], rights[40:]), pipe.estimator_.predict(H))
    path = pipe.save(tmp_path / "toy")
    assert persistence.read_header(path)["manifest"]["descriptor"] == "toy_pipe"
    back = StereoPipeline.load(path)
    _assert_same(pipe, back, lefts[40:], rights[40:])
    with pytest.raises(ValueError, match="scale must be > 0"):
        StereoPipeline(descriptor="toy_pipe", descriptor_options={"scale": -1.0}).fit(lefts[:5], rights[:5], E[:5])
    D.DESCRIPTORS.remove("toy_pipe")  # a pipeline whose descriptor is not registered cannot run its probe
    with pytest.raises(ValueError, match="cannot run its probe"):
        StereoPipeline.load(path)


def test_undistortion_moves_a_point_where_opencv_says(tmp_path):
    size = (160, 120)
    k = np.array([[150.0, 0.0, 80.0], [0.0, 150.0, 60.0], [0.0, 0.0, 1.0]])
    dist = np.array([-0.3, 0.08, 0.0, 0.0, 0.0])
    image = np.full((size[1], size[0], 3), 40, np.uint8)
    distorted = np.array([30.0, 25.0])
    cv2.circle(image, (int(distorted[0] * 16), int(distorted[1] * 16)), 3 * 16, (255, 255, 255), -1,
               cv2.LINE_AA, shift=4)
    step = StereoUndistort([k, k], [dist, dist]).fit([image], [image])
    left, right = step.transform(image, image)
    np.testing.assert_array_equal(left, right)
    weight = left[..., 0].astype(float) - 40
    ys, xs = np.mgrid[:size[1], :size[0]]
    centroid = np.array([(weight * xs).sum(), (weight * ys).sum()]) / weight.sum()
    expected = cv2.undistortPoints(distorted[None, None], k, dist, P=k)[0, 0]
    assert np.linalg.norm(centroid - expected) < 0.5 and np.linalg.norm(expected - distorted) > 3
    back = persistence.load(persistence.save(step, tmp_path / "step"), kind=StereoUndistort)
    np.testing.assert_array_equal(back.transform(image, image)[0], left)


def test_bad_steps_and_parameters_are_named():
    image = np.zeros((20, 30, 3), np.uint8)
    with pytest.raises(ValueError, match=r"dist_coeffs must hold one item per camera"):
        StereoUndistort([K, K], np.zeros((2, 3))).fit([image], [image])
    with pytest.raises(ValueError, match="interpolation must be one of"):
        StereoUndistort([K, K], np.zeros((2, 5)), interpolation="area").fit([image], [image])
    step = StereoUndistort([K, K], np.zeros((2, 5)))
    with pytest.raises(NotFittedError):
        step.transform(image, image)
    step.fit([image], [image])
    with pytest.raises(ValueError, match=r"left must have the fitted size \(width, height\) = \(30, 20\)"):
        step.transform(np.zeros((10, 30, 3), np.uint8), image)
    with pytest.raises(TypeError, match=r"preprocess must have transform\(left, right\)"):
        StereoPipeline(preprocess=object()).fit([image] * 2, [image] * 2, np.zeros((2, 3, 3)))


def test_a_preprocessing_step_is_what_the_segmenter_sees_and_travels_in_the_file(rendered, tmp_path):
    lefts, rights, E = rendered
    given = StereoUndistort([K, K], [DIST, DIST])
    pipe = StereoPipeline(method="paper", preprocess=given).fit(lefts[:40], rights[:40], E[:40])
    assert not hasattr(given, "image_size_") and pipe.preprocess_.image_size_ == (640, 480)  # fitted a clone
    step = clone(given).fit(lefts[:1], rights[:1])
    warped = [step.transform(a, b) for a, b in zip(lefts, rights, strict=True)]
    plain = StereoPipeline(method="paper").fit([w[0] for w in warped[:40]], [w[1] for w in warped[:40]], E[:40])
    np.testing.assert_array_equal(pipe.predict_many(lefts[40:], rights[40:]),
                                  plain.predict_many([w[0] for w in warped[40:]], [w[1] for w in warped[40:]]))
    assert not np.array_equal(pipe.descriptors_many(lefts[40:], rights[40:]),
                              StereoPipeline(method="paper").fit(lefts[:40], rights[:40], E[:40])
                              .descriptors_many(lefts[40:], rights[40:]))  # the step does change what is seen
    back = StereoPipeline.load(pipe.save(tmp_path / "undistorted"))
    assert isinstance(back.preprocess_, StereoUndistort)
    _assert_same(pipe, back, lefts[40:], rights[40:])
