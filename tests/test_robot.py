"""snakelab.robot: the 3D geometry of a configuration agrees with the kinematics chain."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from snakelab import kinematics as kin
from snakelab.robot import DEFAULT_COLORS_BGR, Robot, RobotShape

HALF_PI = np.pi / 2


def random_configs(rng, shape, n_seg=3):
    return np.stack([HALF_PI - rng.uniform(0, np.pi, shape + (n_seg,)),
                     rng.uniform(-np.pi, np.pi, shape + (n_seg,))], -1)


def test_defaults():
    robot = Robot()
    assert robot.n_segments == 3 and robot.segment_lengths == (0.03, 0.03, 0.03)
    assert robot.colors == DEFAULT_COLORS_BGR[:3]
    assert robot.total_length == pytest.approx(0.09)
    np.testing.assert_allclose(robot.disk_fractions(), np.arange(1, 9) / 8)
    with pytest.raises(dataclasses.FrozenInstanceError):
        robot.n_disks = 3


def test_shape_is_consistent_with_chain():
    robot = Robot(segment_lengths=(0.03, 0.025, 0.02))
    configs = random_configs(np.random.default_rng(0), (20,))
    shape = robot.shape(configs)
    assert isinstance(shape, RobotShape)
    assert shape.disk_centers.shape == (20, 3, 8, 3)
    assert shape.disk_frames.shape == (20, 3, 8, 3, 3)
    assert shape.end_rotations.shape == (20, 3, 3, 3) and shape.end_positions.shape == (20, 3, 3)
    np.testing.assert_array_equal(shape.base_position, np.zeros(3))
    R0k = kin.chain(configs)
    np.testing.assert_allclose(shape.end_rotations, R0k, atol=1e-14)
    np.testing.assert_allclose(robot.end_rotations(configs), R0k, atol=0)
    np.testing.assert_allclose(shape.disk_frames[..., -1, :, :], R0k, atol=1e-14)
    np.testing.assert_allclose(shape.disk_centers[..., -1, :], shape.end_positions, atol=0)
    np.testing.assert_allclose(robot.euler_targets(configs), kin.euler_zyx(R0k), atol=0)
    np.testing.assert_allclose(robot.euler_targets(configs).reshape(-1, 3),
                               Rotation.from_matrix(R0k.reshape(-1, 3, 3)).as_euler("ZYX"),
                               atol=1e-10)


def test_end_positions_chain_each_segment_tip_through_the_previous_frame():
    robot = Robot(segment_lengths=(0.03, 0.025, 0.02))
    configs = random_configs(np.random.default_rng(1), (10,))
    shape = robot.shape(configs)
    p, R = np.zeros((10, 3)), np.broadcast_to(np.eye(3), (10, 3, 3))
    for k in range(3):
        tip = kin.tip_position(configs[:, k, 0], configs[:, k, 1], robot.segment_lengths[k])
        p = p + np.einsum("nij,nj->ni", R, tip)
        R = R @ kin.segment_rotation(configs[:, k, 0], configs[:, k, 1])
        np.testing.assert_allclose(shape.end_positions[:, k], p, atol=1e-15)


def test_disk_frames_are_rotations():
    shape = Robot().shape(random_configs(np.random.default_rng(2), (5,)))
    F = shape.disk_frames
    np.testing.assert_allclose(F @ np.swapaxes(F, -1, -2), np.broadcast_to(np.eye(3), F.shape),
                               atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(F), 1.0, atol=1e-14)


def test_straight_robot_has_disks_every_L_over_n_disks():
    robot = Robot(n_disks=6)
    configs = np.stack([np.full(3, HALF_PI), np.array([0.3, -2.0, 1.0])], -1)
    shape = robot.shape(configs)
    centers = shape.disk_centers.reshape(-1, 3)
    step = 0.03 / 6
    np.testing.assert_allclose(centers[:, :2], 0.0, atol=1e-17)
    np.testing.assert_allclose(centers[:, 2], step * np.arange(1, 19), rtol=1e-14)
    spacing = np.linalg.norm(np.diff(np.vstack([shape.base_position, centers]), axis=0), axis=-1)
    np.testing.assert_allclose(spacing, step, rtol=1e-12)
    np.testing.assert_allclose(shape.end_rotations, np.broadcast_to(np.eye(3), (3, 3, 3)),
                               atol=1e-15)


def test_bent_segment_disks_are_equally_spaced_on_the_arc():
    robot = Robot(n_segments=1, n_disks=8)
    phi = 1.3
    shape = robot.shape([[HALF_PI - phi, 0.7]])
    centers = np.vstack([np.zeros(3), shape.disk_centers[0]])
    chords = np.linalg.norm(np.diff(centers, axis=0), axis=-1)
    np.testing.assert_allclose(chords, 2 * (0.03 / phi) * np.sin(phi / 8 / 2), rtol=1e-12)


def test_shape_batches_over_leading_axes():
    robot = Robot()
    configs = random_configs(np.random.default_rng(3), (2, 4))
    shape = robot.shape(configs)
    assert shape.disk_centers.shape == (2, 4, 3, 8, 3)
    one = robot.shape(configs[1, 2])
    assert one.disk_centers.shape == (3, 8, 3)
    np.testing.assert_allclose(shape.disk_centers[1, 2], one.disk_centers, atol=1e-16)
    np.testing.assert_allclose(shape.disk_frames[1, 2], one.disk_frames, atol=1e-15)


def test_shape_on_a_dense_arc_grid():
    robot = Robot(n_segments=2, colors=DEFAULT_COLORS_BGR[2:4])
    configs = random_configs(np.random.default_rng(4), (), n_seg=2)
    s = np.linspace(0, 1, 51)
    dense = robot.shape(configs, s=s)
    assert dense.disk_centers.shape == (2, 51, 3)
    np.testing.assert_allclose(dense.disk_centers[0, 0], 0.0, atol=0)
    np.testing.assert_allclose(dense.disk_centers[1, 0], dense.end_positions[0], atol=1e-16)
    np.testing.assert_allclose(dense.end_positions, robot.shape(configs).end_positions, atol=0)


@pytest.mark.parametrize("kwargs, exc, match", [
    (dict(n_segments=0), ValueError, r"n_segments must be an integer in \[1, 253\]"),
    (dict(n_segments=10**6), ValueError, r"n_segments must be an integer in \[1, 253\]"),
    (dict(n_segments=2.0), TypeError, "n_segments must be an integer"),
    (dict(n_segments=True), TypeError, "n_segments must be an integer"),
    (dict(segment_lengths=(0.03, 0.02)), ValueError, "segment_lengths must be one or 3"),
    (dict(segment_lengths=-0.03), ValueError, "segment_lengths must be .* positive"),
    (dict(segment_lengths=(0.03, np.nan, 0.03)), ValueError, "segment_lengths"),
    (dict(segment_lengths="long"), ValueError, "segment_lengths"),
    (dict(n_disks=1), ValueError, r"n_disks must be an integer in \[2, 200\]"),
    (dict(n_disks=10**7), ValueError, r"n_disks must be an integer in \[2, 200\]"),
    (dict(disk_radius=0.0), ValueError, "disk_radius must be a positive length"),
    (dict(disk_thickness=np.inf), ValueError, "disk_thickness must be a positive length"),
    (dict(pitch_radius="x"), ValueError, "pitch_radius must be a positive length"),
    (dict(pitch_radius=0.005), ValueError, "pitch_radius must be smaller than disk_radius"),
    (dict(colors=((0, 0, 255),)), ValueError, "colors must be 3 BGR triples"),
    (dict(colors=((0, 0, 256), (0, 0, 0), (1, 1, 1))), ValueError, "values in 0..255"),
    (dict(colors="red"), ValueError, "colors must be 3 BGR triples"),
    (dict(n_segments=7), ValueError, "give colors explicitly"),
])
def test_robot_validation(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        Robot(**kwargs)


@pytest.mark.parametrize("configs, match", [
    (np.zeros((2, 2)), r"configs must have shape \(\.\.\., 3, 2\)"),
    (np.zeros((3, 3)), r"configs must have shape \(\.\.\., n, 2\)"),
    (np.full((3, 2), np.nan), "configs must be finite"),
    (np.array([[2.0, 0.0]] * 3), r"configs\[\.\.\., 0\] \(theta_L\) must lie in"),
])
def test_bad_configs_are_rejected(configs, match):
    robot = Robot()
    with pytest.raises(ValueError, match=match):
        robot.shape(configs)
    with pytest.raises(ValueError, match=match):
        robot.euler_targets(configs)


def test_bad_arc_grid_is_rejected():
    robot = Robot()
    configs = np.tile([HALF_PI, 0.0], (3, 1))
    with pytest.raises(ValueError, match="s must be a 1-D array"):
        robot.shape(configs, s=np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"s must lie in \[0, 1\]"):
        robot.shape(configs, s=[0.5, 1.2])


# ------------------------------------------------------------ the robot drawn (snakelab.plotting.kinematics)

def test_drawn_robot_matches_its_shape():
    import matplotlib.pyplot as plt

    from snakelab.plotting import kinematics as pk
    from snakelab.style import segment_color

    robot = Robot()
    config = random_configs(np.random.default_rng(5), ())
    fig = plt.figure()
    try:
        ax = pk.new_3d_axes(fig)
        shape = pk.draw_robot(ax, robot, config, n_arc=25)
        np.testing.assert_allclose(shape.end_positions, robot.shape(config).end_positions)
        backbones = [ln for ln in ax.get_lines() if ln.get_label().startswith("segment")]
        assert [ln.get_label() for ln in backbones] == ["segment 1", "segment 2", "segment 3"]
        for k, ln in enumerate(backbones):
            assert ln.get_color() == segment_color(k, robot.colors)
            x, y, z = ln.get_data_3d()
            np.testing.assert_allclose([x[-1], y[-1], z[-1]], shape.end_positions[k] * 1e3)
        assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("x [mm]", "y [mm]", "z [mm]")
        spans = [np.ptp(lim) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
        np.testing.assert_allclose(spans, spans[0])  # equal aspect
        with pytest.raises(ValueError, match="config must be one configuration"):
            pk.draw_robot(ax, robot, np.stack([config, config]))
    finally:
        plt.close(fig)


def test_explorer_renders_once_and_redraws():
    from snakelab.plotting import kinematics as pk

    robot = Robot(n_segments=2, colors=DEFAULT_COLORS_BGR[:2])
    explorer = pk.robot_explorer(robot, [[HALF_PI, 0.0], [0.5, 1.0]])
    image = explorer.image
    first = image.value
    assert first[:8] == b"\x89PNG\r\n\x1a\n"
    explorer.controls["theta_L1"].value = 10.0  # theta_L1 [deg]
    assert image.value != first
    assert "Output" not in repr(explorer.widget)  # nothing routed through an Output widget
