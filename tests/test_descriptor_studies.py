"""The descriptor chapter's studies (snakelab.experiments.descriptor_studies): real renders, small sizes."""

import json

import numpy as np
import pytest

from snakelab import descriptors as D
from snakelab.camera import StereoRig
from snakelab.experiments import descriptor_studies as S
from snakelab.render import render_stereo
from snakelab.robot import Robot
from snakelab.segmentation import ColorSegmenter

RENDER = {"background": "bench", "noise_sigma": 3.0}
CONFIG = np.array([[np.pi / 2 - 0.5, 0.3], [np.pi / 2 - 0.7, 2.0], [np.pi / 2 - 0.6, -1.0]])


@pytest.fixture(scope="module")
def scene():
    robot, rig = Robot(), StereoRig.default()
    frame = render_stereo(robot, rig, CONFIG, 0, **RENDER)
    return robot, rig, ColorSegmenter(segment_colors=robot.colors).fit(frame.left), frame


def _ellipse(n=200, a=30.0, b=10.0):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.c_[a * np.cos(t), b * np.sin(t)] + 100


def test_centre_noise_change_is_zero_without_noise_grows_with_it_and_repeats_by_seed():
    pts = _ellipse()
    assert S.centre_noise_change(pts, noise_px=0.0) == 0.0
    small, large = (S.centre_noise_change(pts, noise_px=s, rng=3) for s in (0.5, 3.0))
    assert 0 < small < large
    assert S.centre_noise_change(pts, noise_px=0.5, rng=3) == small
    with pytest.raises(ValueError, match="noise_px"):
        S.centre_noise_change(pts, noise_px=-1.0)
    with pytest.raises(ValueError, match="n_trials"):
        S.centre_noise_change(pts, n_trials=0)


def test_smoothing_buys_stability_against_centre_noise(scene):
    robot, rig, seg, _ = scene
    r = S.smoothing_tradeoff(robot, rig, CONFIG, seg, sigmas=(0.0, 1.0, 4.0), n_trials=20, render_options=RENDER)
    assert r["sigmas"] == [0.0, 1.0, 4.0]
    assert r["noise_change"][0] > r["noise_change"][1] > r["noise_change"][2] > 0
    assert all(t > 0 for t in r["turn_change"])
    np.testing.assert_allclose(r["ratio"], np.array(r["turn_change"]) / np.array(r["noise_change"]))
    json.dumps(r)


def test_a_longer_lens_lowers_the_percent_difference(scene):
    robot, rig, _, _ = scene
    configs = np.stack([CONFIG, CONFIG + [[0.1, 0.5], [0.0, -0.4], [0.1, 0.2]]])
    r = S.stability_variants(robot, rig, configs, render_options=RENDER, n_trials=30,
                             noise_levels=(0.5, 1.0, 2.0))
    assert list(r) == ["default (floor, bin votes)", "sub-bin votes", "2x focal length",
                       "2x focal length, sub-bin votes", "exclude empty bins"]
    assert r["default (floor, bin votes)"]["views"] == 6
    assert r["2x focal length"]["pd_0.5px"] < r["default (floor, bin votes)"]["pd_0.5px"]
    with pytest.raises(ValueError, match="focal_factor"):
        S.stability_variants(robot, rig, configs, focal_factor=0.0)


def test_the_empty_bin_rule_decides_the_percent_difference_of_a_centre_outside_the_outline():
    t = np.linspace(0.2, np.pi - 0.2, 150)          # a bent arc: its median centre lies off the points
    pts = np.c_[40 * np.cos(t), 40 * np.sin(t)] + 100
    r = S.empty_bin_rules(pts, n_trials=40, noise_levels=(0.5, 2.0))
    assert r["floor at 1 vote (default)"]["n_empty_ref"] > 0
    assert r["exclude only empty bins"]["pd_2px"] > 2 * r["floor at 1 vote (default)"]["pd_2px"]
    assert r["floor at 0.1 vote"]["pd_2px"] > r["floor at 1 vote (default)"]["pd_2px"]


def test_turn_sweep_starts_at_zero_and_has_floors_from_re_rendering(scene):
    robot, rig, seg, _ = scene
    r = S.descriptor_turn_sweep(robot, rig, CONFIG, seg, turns_deg=(0.0, 5.0, 30.0), n_nuisance=2,
                                render_options=RENDER)
    assert r["segment"] == 3 and r["names"] == ["radial histogram", "HoG"] and r["dims"] == [240, 648]
    for name in r["names"]:
        assert r["change"][name][0] == 0.0            # same render as the reference
        assert r["change"][name][2] > r["change"][name][1] > 0
        assert r["floor"][name] > 0 and 0 <= r["turn_at_floor"][name] <= 30
    assert np.shape(r["radial_left"]) == (3, 120) and np.shape(r["hog_left"]) == (3, 324)
    json.dumps(r)


def test_segmentation_gap_is_the_median_relative_change_per_segment():
    H_ref = np.ones((5, 2, 4))
    H = H_ref.copy()
    H[:, 1] *= 1.5
    H[0, 0] = np.nan
    np.testing.assert_allclose(S.segmentation_gap(H, H_ref), [0.0, 0.5])
    with pytest.raises(ValueError, match="same|shape"):
        S.segmentation_gap(H[:, :1], H_ref)


def test_turn_sweep_descriptors_are_the_frame_descriptors(scene):
    robot, rig, seg, frame = scene
    r = S.descriptor_turn_sweep(robot, rig, CONFIG, seg, turns_deg=(0.0,), n_nuisance=1, render_options=RENDER)
    (_, el), (_, er) = seg.masks_and_edges(frame.left), seg.masks_and_edges(frame.right)
    np.testing.assert_allclose(r["radial_left"][0], D.frame_descriptors(el, er)[2][:120])


# ---------------------------------------------------------------- K-means masks against exact ones

def test_mask_traits_count_votes_per_camera_and_a_flat_histogram_is_not_rough():
    flat = np.ones((2, 1, 16))                               # 8 votes per camera
    spiky = np.zeros((2, 1, 16))
    spiky[:, :, [0, 8]] = 8.0                                # the same 8 votes, one bin per camera
    r = S.mask_traits(np.concatenate([flat, 2 * flat], 1), np.concatenate([spiky, flat], 1))
    assert r["edge_pixel_ratio"] == [1.0, 2.0]
    assert r["roughness"][0] == 0.0 and r["roughness_reference"][0] == 2.0    # up 8 and down 8, per 8 votes
    assert r["roughness"][1] == r["roughness_reference"][1] == 0.0


def test_mask_traits_skip_unseen_segments_and_reject_mismatched_shapes():
    H = np.ones((3, 2, 8))
    H[0, 1] = np.nan
    assert S.mask_traits(H, H)["edge_pixel_ratio"] == [1.0, 1.0]
    with pytest.raises(ValueError, match="H_reference"):
        S.mask_traits(H, H[:, :1])


def test_cross_segmentation_with_the_same_descriptors_is_the_matched_error_and_a_shift_costs():
    rng = np.random.default_rng(1)
    E = rng.uniform(-1.0, 1.0, (80, 3, 3))
    H = np.tanh(E @ rng.normal(size=(3, 12)))
    same = S.cross_segmentation(H, H, E, n_permutations=2, seed=3)
    assert same["matched_deg"] == same["crossed_deg"]
    shifted = S.cross_segmentation(H, H + 0.5, E, n_permutations=2, seed=3)
    assert shifted["matched_deg"] == same["matched_deg"]
    assert all(c > m for m, c in zip(shifted["matched_deg"], shifted["crossed_deg"], strict=True))
    with pytest.raises(ValueError, match="H_other"):
        S.cross_segmentation(H, H[:, :2], E)
