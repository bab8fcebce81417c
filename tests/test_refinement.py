"""Analysis by synthesis: the robot model's outline against both images' segment edges."""

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from snakelab import kinematics, persistence
from snakelab.camera import StereoRig
from snakelab.metrics import geodesic_errors
from snakelab.refinement import (
    EdgeMaps,
    RefinementWarning,
    Refiner,
    estimate_base_pose,
    held_out_estimates,
    learned_prior,
    outline_points,
    refine_configuration,
)
from snakelab.render import render_stereo
from snakelab.robot import Robot
from snakelab.segmentation import sobel_edge_points

ROBOT = Robot()
TRUTH = np.array([[[1.2, 0.4], [1.1, -2.0], [1.0, 2.5]], [[1.4, 1.0], [1.3, 0.5], [1.25, -1.0]],
                  [[1.1, -0.5], [1.35, 2.0], [1.2, 1.0]], [[1.3, 2.5], [1.0, 1.0], [1.3, -2.5]]])


def edges_of(frame):
    return ([sobel_edge_points(m) for m in frame.masks_left], [sobel_edge_points(m) for m in frame.masks_right])


def perturbed(configs, amount, seed=0):
    b = kinematics.bend_vectors(configs)
    return kinematics.configurations_from_bend(b + np.random.default_rng(seed).normal(0.0, amount, b.shape))


def errors_deg(configs, truth):
    return np.rad2deg(geodesic_errors(ROBOT.euler_targets(configs), ROBOT.euler_targets(truth)))


@pytest.fixture(scope="module")
def wide():
    rig = StereoRig.default(baseline=0.2)
    return rig, render_stereo(ROBOT, rig, TRUTH, rng=0)


@pytest.fixture(scope="module")
def narrow():
    rig = StereoRig.default()
    return rig, render_stereo(ROBOT, rig, TRUTH, rng=0)


def test_the_outline_lies_on_the_rendered_masks_outline(narrow):
    rig, frames = narrow
    for cfg, f in zip(TRUTH, frames, strict=True):
        maps = EdgeMaps.from_points(edges_of(f))
        uv = outline_points(ROBOT, rig, cfg)
        d = np.concatenate([maps.sample(c, k, uv[c][k]) for c in range(2) for k in range(3)])
        assert np.nanmedian(np.abs(d)) < 0.7  # px
        moved = outline_points(ROBOT, rig.moved(translation=[0.001, 0.0, 0.0]), cfg)  # 1 mm: about 3 px
        d = np.concatenate([maps.sample(c, k, moved[c][k]) for c in range(2) for k in range(3)])
        assert np.nanmedian(np.abs(d)) > 1.5


def test_the_distance_maps_are_exact_and_bit_reproducible(narrow):
    rig, frames = narrow
    points = edges_of(frames[0])
    maps = EdgeMaps.from_points(points)
    for offset in range(1, 4):  # the same pixels in buffers of another alignment
        buf = [[np.empty(p.size + offset)[offset:].reshape(p.shape) for p in cam] for cam in points]
        for cam, src in zip(buf, points, strict=True):
            for dst, p in zip(cam, src, strict=True):
                dst[:] = p
        again = EdgeMaps.from_points(buf)
        for a, b in zip(maps.maps, again.maps, strict=True):
            for u, v in zip(a, b, strict=True):
                np.testing.assert_array_equal(u, v)
    mask = np.zeros((60, 60), bool)
    mask[20:40, 20:40] = True  # its band's outer pixels run along x = 19: pixel (10, 10) is 9 sqrt 2 px from (19, 19)
    square = EdgeMaps.from_points([[sobel_edge_points(mask)], [sobel_edge_points(mask)]])
    assert square.sample(0, 0, np.array([[10.0, 10.0]]))[0] == np.float32(np.sqrt(162.0) + 0.5)  # + half the band


def test_a_known_configuration_is_recovered_from_a_perturbed_start(wide):
    rig, frames = wide
    for i, (cfg, f) in enumerate(zip(TRUTH, frames, strict=True)):
        start = perturbed(cfg, 0.02, seed=i)
        res = refine_configuration(ROBOT, rig, EdgeMaps.from_points(edges_of(f)), start)
        before, after = errors_deg(start, cfg), errors_deg(res.configs, cfg)
        assert res.converged
        assert after.max() < min(0.8, 0.5 * before.max()), (before, after)
        assert np.all(res.residuals < 0.8) and np.all(res.residuals <= res.start_residuals + 0.05)


def test_a_narrow_rig_moves_only_what_it_sees_with_the_prior(narrow):
    rig, frames = narrow
    before, after = [], []
    for i, (cfg, f) in enumerate(zip(TRUTH, frames, strict=True)):
        start = perturbed(cfg, 0.015, seed=10 + i)
        res = refine_configuration(ROBOT, rig, EdgeMaps.from_points(edges_of(f)), start, prior_sigma=0.01)
        before.append(errors_deg(start, cfg))
        after.append(errors_deg(res.configs, cfg))
    assert np.median(after) < 0.8 * np.median(before)


def test_distractor_pixels_do_not_pull_it(wide):
    rig, frames = wide
    cfg, f = TRUTH[0], frames[0]
    start = perturbed(cfg, 0.01, seed=3)
    clean = refine_configuration(ROBOT, rig, EdgeMaps.from_points(edges_of(f)), start)
    left, right = (list(e) for e in edges_of(f))
    for k, masks in enumerate((f.masks_left, f.masks_right)):
        ys, xs = np.nonzero(masks[2])
        blob = np.zeros_like(masks[2])  # a disk of the distal colour, 25 px beside the segment
        cy, cx = int(ys.mean()), int(xs.max()) + 25
        yy, xx = np.ogrid[:blob.shape[0], :blob.shape[1]]
        blob[(yy - cy) ** 2 + (xx - cx) ** 2 < 12 ** 2] = True
        (left, right)[k][2] = np.vstack([(left, right)[k][2], sobel_edge_points(blob)])
    dirty = refine_configuration(ROBOT, rig, EdgeMaps.from_points((left, right)), start)
    np.testing.assert_allclose(dirty.configs, clean.configs, atol=1e-6)


def test_non_convergence_and_poor_fits_are_nan_with_a_warning(narrow):
    rig, frames = narrow
    edges = [edges_of(f) for f in frames]
    E = ROBOT.euler_targets(TRUTH)
    refiner = Refiner(StereoRig.from_opencv(**rig.to_opencv())).fit(edges, E)
    start = ROBOT.euler_targets(perturbed(TRUTH, 0.02))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        good, res = refiner.refine_many(start, edges)
    assert np.all(np.isfinite(good)) and np.all(res <= refiner.max_residual_)
    refiner.max_nfev = 2
    with pytest.warns(RefinementWarning, match=r"did not converge in frame\(s\) 5, 6, 7, 8"):
        out, _ = refiner.refine_many(start, edges, first_frame=5)
    assert np.isnan(out).all()
    refiner.max_nfev = 60
    refiner.rig_ = refiner.rig_.moved(rotation=[0.0, 0.0, np.deg2rad(2.0)])  # the rig was bumped
    with pytest.warns(RefinementWarning, match="outline residual above"):
        out, res = refiner.refine_many(start, edges)
    assert np.isnan(out).any() and np.nanmax(res) > refiner.max_residual_
    nan_start = start.copy()
    nan_start[1, 2] = np.nan  # a segment without an estimate: the frame is left as it is
    out, res = Refiner(refiner.rig, base_pose=(refiner.base_pose_.rotation, refiner.base_pose_.translation)
                       ).fit(edges, E).refine_many(nan_start, edges)
    assert np.array_equal(out[1], nan_start[1], equal_nan=True) and np.isnan(res[1]).all()


def test_a_calibration_that_no_longer_fits_is_flagged_at_fit(narrow):
    rig, frames = narrow
    edges = [edges_of(f) for f in frames]
    E = ROBOT.euler_targets(TRUTH)
    c = rig.to_opencv()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        good = Refiner(StereoRig.from_opencv(**c)).fit(edges, E)
    assert good.label_fit_ > 0.9
    turn = Rotation.from_euler("y", 0.5, degrees=True).as_matrix()  # the right camera 0.5 deg off, focal 1 % long
    K1, K2 = c["K1"].copy(), c["K2"].copy()
    for K in (K1, K2):
        K[[0, 1], [0, 1]] *= 1.01
    off = StereoRig.from_opencv(K1, c["D1"], K2, c["D2"], turn @ c["R"], turn @ c["T"], c["image_size"])
    with pytest.warns(RefinementWarning, match="the calibration no longer fits the images"):
        bad = Refiner(off).fit(edges, E)
    assert bad.label_fit_ < 0.85


def test_the_base_pose_is_found_from_labelled_frames(narrow):
    rig, frames = narrow
    calibrated = StereoRig.from_opencv(**rig.to_opencv())  # no world frame: the left camera's
    pose = estimate_base_pose(calibrated, ROBOT, TRUTH, [edges_of(f) for f in frames])
    angle = np.rad2deg(kinematics.rotation_angle(pose.rotation, rig.left.R))
    assert angle < 0.3 and np.linalg.norm(pose.translation - rig.left.t) < 5e-4
    assert pose.centroid_rms < 2e-3 and pose.outline_residual < 0.7 and pose.n_frames == 4
    with pytest.raises(ValueError, match="configs must be"):
        estimate_base_pose(calibrated, ROBOT, TRUTH[:2], [edges_of(f) for f in frames])


def test_the_learned_prior_is_the_estimators_error_spread(narrow):
    rig, frames = narrow
    edges = [edges_of(f) for f in frames]
    E = ROBOT.euler_targets(TRUTH)
    off = [0.004, 0.02, 0.05]  # [rad] per segment, along a bend-vector component: a Rayleigh median of 1.18 sigma
    rng = np.random.default_rng(1)
    configs = np.repeat(TRUTH, 300, axis=0)
    b = kinematics.bend_vectors(configs)
    noisy = kinematics.configurations_from_bend(b + rng.normal(0.0, 1.0, b.shape) * np.array(off)[:, None])
    refiner = Refiner(StereoRig.from_opencv(**rig.to_opencv()), prior_sigma="learned")
    refiner.fit(edges, E, estimates=ROBOT.euler_targets(noisy), estimates_true=ROBOT.euler_targets(configs))
    np.testing.assert_allclose(refiner.prior_sigma_, off, rtol=0.1)
    sample, estimates = held_out_estimates(lambda train, test: np.full((len(test), 3, 3), float(len(train))), 40)
    assert len(sample) == 8 and np.all(estimates == 32)  # refitted on the other 32 frames


def test_a_refiner_saves_and_loads(narrow, tmp_path):
    rig, frames = narrow
    edges = [edges_of(f) for f in frames]
    refiner = Refiner(StereoRig.from_opencv(**rig.to_opencv())).fit(edges, ROBOT.euler_targets(TRUTH))
    back = persistence.load(persistence.save(refiner, tmp_path / "refiner"), kind=Refiner)
    start = ROBOT.euler_targets(perturbed(TRUTH, 0.01))
    for a, b in zip(refiner.refine_many(start, edges), back.refine_many(start, edges), strict=True):
        np.testing.assert_array_equal(a, b)  # bit for bit
    np.testing.assert_array_equal(back.base_pose_.rotation, refiner.base_pose_.rotation)


def test_bad_refiner_arguments_are_named(narrow):
    rig, frames = narrow
    edges = [edges_of(f) for f in frames]
    E = ROBOT.euler_targets(TRUTH)
    with pytest.raises(TypeError, match="rig must be a snakelab.camera.StereoRig"):
        Refiner("rig.yml").fit(edges, E)
    with pytest.raises(TypeError, match="robot must be a snakelab.robot.Robot of 3 segments"):
        Refiner(rig, robot=Robot(n_segments=2)).fit(edges, E)
    with pytest.raises(ValueError, match="base_pose must be"):
        Refiner(rig, base_pose=np.eye(3)).fit(edges, E)
    with pytest.raises(ValueError, match="prior_sigma='learned' needs fit"):
        Refiner(rig, prior_sigma="learned").fit(edges, E)
    with pytest.raises(ValueError, match="estimates and E must be"):
        learned_prior(E[:2], E)
    with pytest.raises(ValueError, match="n must be at least 5"):
        held_out_estimates(lambda train, test: E[test], 4)
    with pytest.raises(ValueError, match="prior_sigma must be positive"):
        refine_configuration(ROBOT, rig, EdgeMaps.from_points(edges[0]), TRUTH[0], prior_sigma=-1.0)
