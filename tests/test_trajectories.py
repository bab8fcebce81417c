"""Tests of snakelab.trajectories: bounded smooth motions inside the workspace, seeds and the cache,
scripted motions, and rendered sequences whose events change exactly their frames."""

import numpy as np
import pytest

from snakelab import kinematics
from snakelab import trajectories as M
from snakelab.dataset import max_bend
from snakelab.robot import Robot


@pytest.mark.parametrize("speed, accel", [(M.DEFAULT_MAX_SPEED, M.DEFAULT_MAX_ACCEL), (2.0, 0.5), (0.2, 20.0)])
def test_random_motions_keep_their_speed_and_acceleration_bounds_and_touch_one(speed, accel):
    traj = M.random_trajectory(240, 3, max_speed=speed, max_accel=accel)
    s = M.motion_statistics(traj)
    assert max(s["max_speed"]) <= speed * 1.01 and max(s["max_accel"]) <= accel * 1.02
    # the faster bound decides the time scale, so the motion reaches one of them
    assert max(s["max_speed"]) > 0.9 * speed or max(s["max_accel"]) > 0.75 * accel


def test_random_motions_stay_in_the_workspace_and_are_smooth():
    for workspace in ("standard", "wide"):
        traj = M.random_trajectory(300, 5, workspace=workspace)
        bend = kinematics.THETA0 - traj.configs[..., 0]
        assert bend.min() >= 0 and bend.max() <= max_bend(workspace) + 1e-12
    b = traj.bend
    jerk = np.linalg.norm(np.diff(b, 3, axis=0), axis=-1) * traj.fps ** 3
    accel = np.linalg.norm(np.diff(b, 2, axis=0), axis=-1) * traj.fps ** 2
    assert jerk.max() < 40 * accel.max()  # C2 spline: no steps in the acceleration


def test_same_seed_same_motion_other_seed_other_motion():
    a, b, c = M.random_trajectory(60, 1), M.random_trajectory(60, 1), M.random_trajectory(60, 2)
    assert a.configs.tobytes() == b.configs.tobytes() != c.configs.tobytes()
    assert not a.configs.flags.writeable


def test_trajectory_sets_are_cached_and_each_depends_on_its_own_index(tmp_path):
    first = M.make_trajectories(3, 50, seed=4, cache_dir=tmp_path)
    files = list(tmp_path.glob("trajectories-*.npz"))
    assert len(files) == 1
    again = M.make_trajectories(3, 50, seed=4, cache_dir=tmp_path)
    assert [t.configs.tobytes() for t in first] == [t.configs.tobytes() for t in again]
    fewer = M.make_trajectories(2, 50, seed=4, cache_dir=tmp_path)
    assert fewer[1].configs.tobytes() == first[1].configs.tobytes()  # trajectory i from (seed, i)
    slower = M.make_trajectories(1, 50, seed=4, cache_dir=tmp_path, max_speed=0.1)
    assert slower[0].configs.tobytes() != first[0].configs.tobytes()
    assert len(list(tmp_path.glob("trajectories-*.npz"))) == 3


def test_scripted_motions_do_what_they_say():
    sweep = M.bend_sweep(61, segment=2, bend=np.radians(40.0), delta=0.5)
    bend = np.degrees(kinematics.THETA0 - sweep.configs[:, 1, 0])
    assert bend[0] == pytest.approx(0.0, abs=1e-9) and bend[30] == pytest.approx(40.0)
    assert np.ptp(sweep.configs[:, [0, 2]], axis=0).max() == 0.0  # the others hold still
    turn = M.plane_rotation(121, segment=1, bend=np.radians(30.0), turns=1.0)
    delta = np.unwrap(turn.configs[:, 0, 1])
    assert delta[-1] - delta[0] == pytest.approx(2 * np.pi)
    assert np.allclose(kinematics.THETA0 - turn.configs[:, 0, 0], np.radians(30.0))
    assert turn.targets(Robot()).shape == (121, 3, 3)


def test_bad_motions_are_refused():
    with pytest.raises(ValueError, match="segment"):
        M.bend_sweep(30, segment=4)
    with pytest.raises(ValueError, match="max_speed"):
        M.random_trajectory(30, 0, max_speed=-1.0)
    with pytest.raises(ValueError, match="n_frames"):
        M.random_trajectory(1, 0)
    with pytest.raises(ValueError, match="base must have shape"):
        M.plane_rotation(30, base=np.zeros((2, 2)) + 1.0)


# ---------------------------------------------------------------- rendered sequences with events

@pytest.fixture(scope="module")
def short_motion():
    return M.bend_sweep(24, segment=2, bend=np.radians(30.0))


def test_an_occlusion_hides_its_segment_in_its_frames_only(short_motion):
    occ = M.Occlusion(2, 10, 14, ramp=2)
    plain = M.render_sequence(short_motion, seed=1)
    seq = M.render_sequence(short_motion, seed=1, events=[occ])
    vis = np.array([f.visible_pixels[0] for f in seq])      # left camera, per segment
    ref = np.array([f.visible_pixels[0] for f in plain])
    assert np.all(vis[10:14, 1] < 0.2 * ref[10:14, 1])       # hidden (below the pipeline's 20 %)
    assert np.all(vis[10:14, [0, 2]] > 0.6 * ref[10:14, [0, 2]])  # the neighbours stay visible
    for i in list(range(0, 8)) + list(range(16, 24)):          # outside the ramps: the same bytes
        assert seq[i].left.tobytes() == plain[i].left.tobytes()
    assert seq[8].left.tobytes() != plain[8].left.tobytes()  # sliding in


def test_noise_bursts_and_brightness_changes_touch_only_their_frames(short_motion):
    plain = M.render_sequence(short_motion, seed=2, render_options={"noise_sigma": 2.0}, frames=[3, 5, 9])
    seq = M.render_sequence(short_motion, seed=2, render_options={"noise_sigma": 2.0}, frames=[3, 5, 9],
                            events=[M.NoiseBurst(5, 6, 25.0), M.BrightnessChange(9, 0.5)])
    assert seq[0].left.tobytes() == plain[0].left.tobytes()
    noise = lambda f: float(np.std(f.left[:40, :40].astype(float)))  # noqa: E731 (a plain background patch)
    assert noise(seq[1]) > 4 * noise(plain[1])
    assert seq[2].left.mean() == pytest.approx(0.5 * plain[2].left.mean(), rel=0.05)
    assert np.array_equal(seq[2].masks_left, plain[2].masks_left)  # the masks do not change


def test_bad_events_are_refused(short_motion):
    with pytest.raises(ValueError, match="Occlusion stop"):
        M.Occlusion(2, 10, 10)
    with pytest.raises(ValueError, match="Occlusion segment must be in 1..3"):
        M.render_sequence(short_motion, events=[M.Occlusion(5, 1, 3)], frames=[0])
    with pytest.raises(TypeError, match="events must be"):
        M.render_sequence(short_motion, events=["dark"], frames=[0])
    with pytest.raises(ValueError, match="brightness"):
        M.BrightnessChange(3, 9.0)
    assert M.events_manifest([M.Occlusion(1, 2, 4)])[0]["kind"] == "Occlusion"


# ---------------------------------------------------------------- the second generator

@pytest.mark.parametrize("kind", M.MOTION_KINDS)
def test_scripted_motions_stay_in_the_workspace_and_repeat_from_their_seed(kind):
    a, b = (M.scripted_motion(kind, 240, 5, speed=2.0) for _ in range(2))
    assert a.configs.tobytes() == b.configs.tobytes() and a.name == f"{kind} x2"
    bend = kinematics.THETA0 - a.configs[..., 0]
    assert np.all(bend >= -1e-12) and np.all(bend <= max_bend("standard") + 1e-9)
    assert np.all(np.isfinite(a.targets(Robot())))


def test_scripted_motion_speeds_scale_and_their_character_shows():
    def top_speed(t):
        return max(M.motion_statistics(t)["max_speed"])
    for kind in ("moves", "stops", "sweeps"):
        slow, fast = (M.scripted_motion(kind, 600, 2, speed=s) for s in (0.5, 4.0))
        assert top_speed(fast) == pytest.approx(8 * top_speed(slow), rel=0.15), kind
    still = M.scripted_motion("still", 50, 3, speed=8.0)
    assert top_speed(still) == 0.0
    b = kinematics.bend_vectors(M.scripted_motion("stops", 300, 4).configs)
    v = np.linalg.norm(np.diff(b, axis=0), axis=-1).max(axis=-1) * M.DEFAULT_FPS
    assert np.any(v[:-1] > np.radians(15.0)) and np.any(v < 1e-12)   # moving at 20 deg/s, and holding
    assert np.any((v[:-1] > np.radians(15.0)) & (v[1:] < 1e-12))     # a dead stop from one frame to the next
    m = kinematics.bend_vectors(M.scripted_motion("moves", 300, 4).configs)
    w = np.linalg.norm(np.diff(m, axis=0), axis=-1).max(axis=-1) * M.DEFAULT_FPS
    assert np.max(np.abs(np.diff(w))) < np.max(np.abs(np.diff(v)))    # minimum jerk: no velocity jump
    with pytest.raises(ValueError, match="kind must be one of"):
        M.scripted_motion("dance", 10, 0)
