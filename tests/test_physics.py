"""Tests of snakelab.physics: settled shapes against the constant-curvature model, statics
oracles (moment balance at every joint, an independent energy minimisation), loads,
contact, determinism and argument errors (the sweeps over loads are in
test_experiments_physics.py)."""

import json
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from snakelab import experiments, kinematics, physics
from snakelab.robot import Robot, RobotShape

ROBOT = Robot()
NO_GRAVITY = (0.0, 0.0, 0.0)
EI = physics.DEFAULT_BENDING_STIFFNESS
MASS = physics.DEFAULT_DISK_MASS


def config(bends_deg, deltas_deg):
    """A configuration from bending angles ``theta0 - theta_L`` and planes, in degrees."""
    return np.stack([kinematics.THETA0 - np.radians(bends_deg), np.radians(deltas_deg)], -1)


BENT = config([35, 25, 40], [20, 140, -60])
COPLANAR = config([30, 20, 35], [0, 0, 0])


def deg(x):
    return np.degrees(x)


# ---------------------------------------------------------------- oracles

def joint_moment_residual(result, robot, configs, gravity, tip, mass=MASS, stiffness=EI):
    """Spring torque minus the in-plane moment of all distal loads, at every joint [N m].

    Segment ``k`` bends about its plane normal ``[sin(delta), cos(delta), 0]`` in its base
    frame (the previous end disk): the rotation that takes the base axis towards the
    bending direction. Every load distal to a pivot (disk weights, tip load) has a moment
    about it; the joint spring ``k (a - a_rest)`` balances that moment's component along
    the normal.
    """
    shape = result.shape
    n_seg, n = robot.n_segments, robot.n_disks
    ds = np.asarray(robot.segment_lengths) / n
    gravity, tip = np.asarray(gravity, float), np.asarray(tip, float)
    weights = mass * gravity
    points = shape.disk_centers.reshape(-1, 3)
    tip_point = shape.end_positions[-1]
    out = np.empty((n_seg, n))
    base_R = np.eye(3)
    for k in range(n_seg):
        bend, delta = kinematics.THETA0 - configs[k, 0], configs[k, 1]
        axis = base_R @ np.array([np.sin(delta), np.cos(delta), 0.0])
        angles = np.concatenate([[0.0], result.disk_angles[k]])
        for i in range(n):
            frame = shape.disk_frames[k, i]
            pivot = shape.disk_centers[k, i] - result.pivot_offsets[k] * frame[:, 2]
            distal = points[k * n + i:]
            moment = np.sum(np.cross(distal - pivot, weights), axis=0)
            moment += np.cross(tip_point - pivot, tip)
            spring = stiffness / ds[k] * (angles[i + 1] - angles[i] - bend / n)
            out[k, i] = spring - moment @ axis
        base_R = shape.end_rotations[k]
    return out


def energy_oracle(robot, configs, gravity, tip, mass=MASS, stiffness=EI):
    """Settled end rotations by minimising the potential energy with SciPy.

    Built independently of the physics module: homogeneous transforms step along each
    segment (``h`` up the disk axis, a bend about the plane normal, ``h`` up again), the
    energy is springs + weights + tip load, BFGS finds its minimum.
    """
    n_seg, n = robot.n_segments, robot.n_disks
    phi = kinematics.THETA0 - configs[:, 0]
    delta = configs[:, 1]
    rest = phi / n
    ds = np.asarray(robot.segment_lengths) / n
    h = np.where(np.abs(rest) < 1e-9, ds / 2, ds / np.where(rest == 0, 1, rest) * np.tan(rest / 2))
    k = stiffness / ds

    def transform(R=None, p=(0, 0, 0)):
        T = np.eye(4)
        T[:3, :3] = np.eye(3) if R is None else R
        T[:3, 3] = p
        return T

    def geometry(x):
        bends = x.reshape(n_seg, n)
        T = np.eye(4)
        points, ends = [], []
        for s in range(n_seg):
            Rz = kinematics.rot_z(-delta[s])
            for j in range(n):
                T = (T @ transform(p=(0, 0, h[s])) @ transform(Rz @ kinematics.rot_y(bends[s, j]) @ Rz.T)
                     @ transform(p=(0, 0, h[s])))
                points.append(T[:3, 3])
            ends.append(T[:3, :3].copy())
        return np.array(points), np.array(ends)

    def energy(x):
        points, _ = geometry(x)
        bends = x.reshape(n_seg, n)
        springs = 0.5 * np.sum(k[:, None] * (bends - rest[:, None]) ** 2)
        return springs - mass * np.sum(points @ gravity) - points[-1] @ tip

    x0 = np.repeat(rest, n)
    res = minimize(energy, x0, method="BFGS", options={"gtol": 1e-11, "maxiter": 3000})
    return geometry(res.x)[1]


def clearance(result, robot, obstacle):
    """Smallest signed distance [m] of the disks' bending-plane cross-sections outside it."""
    shape = result.shape
    a = np.linspace(-robot.disk_radius, robot.disk_radius, 9)
    b = np.array([-robot.disk_thickness / 2, robot.disk_thickness / 2])
    pts = []
    for k in range(robot.n_segments):
        normal = result.planes[k][:, 2]
        for j in range(robot.n_disks):
            tangent = shape.disk_frames[k, j][:, 2]
            lateral = np.cross(tangent, normal)
            pts.append(shape.disk_centers[k, j] + a[:, None, None] * lateral
                       + b[None, :, None] * tangent)
    return float(np.min(obstacle.contains(np.concatenate([p.reshape(-1, 3) for p in pts]))))


# ---------------------------------------------------------------- no loads: constant curvature

config_strategy = st.lists(st.tuples(st.floats(0.0, np.pi), st.floats(-np.pi, np.pi)),
                           min_size=3, max_size=3)


@settings(max_examples=25)
@given(config_strategy)
def test_unloaded_equals_constant_curvature(rows):
    cfg = np.array([[kinematics.THETA0 - b, d] for b, d in rows])
    shape = physics.settle(ROBOT, cfg, gravity=NO_GRAVITY)
    ideal = ROBOT.shape(cfg)
    assert np.max(deg(kinematics.rotation_angle(ideal.end_rotations, shape.end_rotations))) < 0.1
    np.testing.assert_allclose(shape.end_rotations, ideal.end_rotations, atol=1e-9)
    np.testing.assert_allclose(shape.disk_centers, ideal.disk_centers, atol=1e-9)
    np.testing.assert_allclose(shape.disk_frames, ideal.disk_frames, atol=1e-9)
    np.testing.assert_allclose(shape.end_positions, ideal.end_positions, atol=1e-9)


def test_settle_returns_the_layout_of_robot_shape():
    shape = physics.settle(ROBOT, BENT)
    ideal = ROBOT.shape(BENT)
    assert isinstance(shape, RobotShape)
    for name in ("disk_centers", "disk_frames", "end_rotations", "end_positions", "base_position"):
        assert getattr(shape, name).shape == getattr(ideal, name).shape, name
    np.testing.assert_allclose(shape.end_rotations, shape.disk_frames[:, -1])
    np.testing.assert_allclose(shape.end_positions, shape.disk_centers[:, -1])
    R = shape.disk_frames
    np.testing.assert_allclose(np.swapaxes(R, -1, -2) @ R, np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)


def test_massless_robot_and_a_robot_in_free_fall_do_not_bend():
    ideal = ROBOT.shape(BENT).end_rotations
    for opts in ({"disk_mass": 0.0}, {"gravity": NO_GRAVITY, "tip_load": [0.0, 0.0, 0.0]}):
        shape = physics.settle(ROBOT, BENT, **opts)
        assert np.max(deg(kinematics.rotation_angle(ideal, shape.end_rotations))) < 1e-6


# ---------------------------------------------------------------- statics oracles

@pytest.mark.parametrize("gravity, tip", [((0, 0, -9.81), (0, 0, 0)),
                                          ((0, 0, -9.81), (0, 0, -0.1)),
                                          ((4.0, -3.0, -8.0), (0.05, 0.1, -0.02))])
def test_every_joint_balances_the_in_plane_moment_of_its_distal_loads(gravity, tip):
    result = physics.settle_detailed(ROBOT, BENT, gravity=gravity, tip_load=list(tip))
    assert result.converged
    residual = joint_moment_residual(result, ROBOT, BENT, gravity, tip)
    # the loads' moments are 1e-3..1e-2 N m; the balance holds to a few 1e-7 N m
    assert np.max(np.abs(residual)) < 2e-6
    assert np.max(deg(result.model_error())) > 0.2  # the loads really bent it


def test_settled_shape_matches_an_independent_energy_minimisation():
    gravity, tip = np.array([2.0, -1.0, -9.5]), np.array([0.0, 0.03, -0.08])
    shape = physics.settle(ROBOT, BENT, gravity=gravity, tip_load=tip)
    oracle = energy_oracle(ROBOT, BENT, gravity, tip)
    err = deg(kinematics.rotation_angle(oracle, shape.end_rotations))
    assert np.max(err) < 0.01
    assert np.max(deg(kinematics.rotation_angle(ROBOT.end_rotations(BENT), oracle))) > 1.0


def test_coplanar_loads_leave_no_neglected_moments():
    result = physics.settle_detailed(ROBOT, COPLANAR, tip_load=[0.05, 0.0, -0.05])
    in_plane, out_of_plane, torsion = result.base_moments.T
    assert np.all(np.abs(in_plane) > 1e-4)
    np.testing.assert_allclose(out_of_plane, 0.0, atol=1e-12)
    np.testing.assert_allclose(torsion, 0.0, atol=1e-12)
    # and the non-coplanar robot reports what the planar model neglects
    bent = physics.settle_detailed(ROBOT, BENT)
    assert np.max(np.abs(bent.base_moments[:, 1:])) > 1e-5


# ---------------------------------------------------------------- loads

def test_default_gravity_bends_modestly_and_a_tip_load_clearly_more():
    gravity = deg(physics.settle_detailed(ROBOT, BENT).model_error())
    loaded = deg(physics.settle_detailed(ROBOT, BENT, tip_load=0.1).model_error())
    assert 0.2 < gravity.max() < 5.0
    assert loaded.max() > 2 * gravity.max()


@pytest.mark.parametrize("gravity", [(0, 0, -9.81), (0, 0, 9.81)])
def test_gravity_along_the_straight_robot_does_not_bend_it(gravity):
    straight = config([0, 0, 0], [30, -100, 170])
    for tip in (0.0, [0.0, 0.0, 0.1]):
        result = physics.settle_detailed(ROBOT, straight, gravity=gravity, tip_load=tip)
        ideal = ROBOT.shape(straight)
        assert np.max(deg(result.model_error())) < 1e-6
        np.testing.assert_allclose(result.shape.disk_centers, ideal.disk_centers, atol=1e-9)


def test_sideways_gravity_bends_a_straight_robot_the_way_it_pulls():
    straight = config([0, 0, 0], [0, 0, 0])  # bending plane x-z
    shape = physics.settle(ROBOT, straight, gravity=(9.81, 0.0, 0.0))
    tip_tangent = shape.end_rotations[-1][:, 2]
    assert tip_tangent[0] > 0.01 and abs(tip_tangent[1]) < 1e-12


def test_joint_limits_bound_every_joint():
    cfg, load, limit = config([120, 60, 0], [0, 0, 0]), [-0.6, 0.0, 0.0], 0.3
    free = physics.settle_detailed(ROBOT, cfg, tip_load=load)
    limited = physics.settle_detailed(ROBOT, cfg, tip_load=load, joint_limit=limit)

    def joints(result):
        return np.diff(np.concatenate([np.zeros((3, 1)), result.disk_angles], axis=1), axis=1)

    assert free.converged and limited.converged
    assert np.max(np.abs(joints(free))) > limit + 0.01
    assert np.max(np.abs(joints(limited))) < limit + 2e-3
    assert np.max(deg(kinematics.rotation_angle(free.shape.end_rotations,
                                             limited.shape.end_rotations))) > 0.5


def test_disk_rims_limit_is_where_neighbouring_disks_touch():
    ds = ROBOT.segment_lengths[0] / ROBOT.n_disks
    half_gap = (ds - ROBOT.disk_thickness) / 2
    limit = physics._check_joint_limit("disks", ROBOT)
    # rims at radius r, faces half a thickness from the mid-plane pivot: they meet when
    # the half-bend tilts the face by the half gap over the radius
    np.testing.assert_allclose(limit, 2 * np.arctan(half_gap / ROBOT.disk_radius))
    assert 25 < np.degrees(limit[0]) < 35


# ---------------------------------------------------------------- contact

def side_sphere():
    """A sphere pressing 1 mm into the side of the straight robot's second segment."""
    straight = config([0, 0, 0], [0, 0, 0])
    radius = 0.010
    center = (ROBOT.disk_radius + radius - 0.001, 0.0, 0.045)
    return straight, physics.SphereObstacle(center, radius)


def tip_plane():
    """A wall 2 mm inside the tip of a robot bent in one plane."""
    tip = ROBOT.shape(COPLANAR).end_positions[-1]
    return COPLANAR, physics.PlaneObstacle((tip[0] - 0.002, 0.0, 0.0), (-1.0, 0.0, 0.0))


@pytest.mark.parametrize("scenario", [side_sphere, tip_plane])
def test_obstacle_changes_the_shape_without_being_penetrated(scenario):
    cfg, obstacle = scenario()
    free = physics.settle_detailed(ROBOT, cfg)
    touched = physics.settle_detailed(ROBOT, cfg, obstacle=obstacle.to_dict())
    assert touched.converged
    assert clearance(free, ROBOT, obstacle) < -5e-4  # the free robot would penetrate it
    assert clearance(touched, ROBOT, obstacle) > -2e-5
    assert np.max(np.abs(deg(touched.model_error() - free.model_error()))) > 0.5
    # frictionless contact pushes the disks out of the obstacle
    assert len(touched.contact_forces) > 0
    for point, force in zip(touched.contact_points, touched.contact_forces, strict=True):
        eps = 1e-6
        grad = np.array([(obstacle.contains(point + eps * e) - obstacle.contains(point - eps * e))
                         / (2 * eps) for e in np.eye(3)])
        assert force @ grad > 0.9 * np.linalg.norm(force)


def test_obstacle_out_of_reach_changes_nothing():
    far = physics.SphereObstacle((0.2, 0.2, 0.2), 0.01)
    shape = physics.settle(ROBOT, BENT, obstacle=far)
    ideal = physics.settle(ROBOT, BENT)
    assert np.max(deg(kinematics.rotation_angle(ideal.end_rotations, shape.end_rotations))) < 1e-3


def test_contact_reaction_reaches_the_proximal_segments():
    cfg, obstacle = side_sphere()
    touched = physics.settle_detailed(ROBOT, cfg, obstacle=obstacle)
    assert set(touched.contact_segments.tolist()) == {1}
    assert deg(touched.model_error()[0]) > 0.5  # segment 1 gives way to the push on segment 2


def test_obstacle_forms_round_trip_through_json():
    for obstacle in (physics.SphereObstacle((0.01, 0.0, 0.05), 0.004),
                     physics.PlaneObstacle((0.0, 0.0, 0.08), (0.0, 0.0, -2.0))):
        data = json.loads(json.dumps(obstacle.to_dict()))
        assert physics.as_obstacle(data) == obstacle
    assert physics.PlaneObstacle((0, 0, 0.08), (0, 0, -2.0)).normal == (0.0, 0.0, -1.0)


# ---------------------------------------------------------------- determinism, speed guard

def test_settle_is_deterministic():
    cfg, obstacle = tip_plane()
    for opts in ({"tip_load": 0.1}, {"obstacle": obstacle.to_dict()}):
        a = physics.settle(ROBOT, cfg, **opts)
        b = physics.settle(ROBOT, cfg, **opts)
        assert np.array_equal(a.disk_centers, b.disk_centers)
        assert np.array_equal(a.disk_frames, b.disk_frames)


def test_settle_warns_when_the_chain_does_not_come_to_rest():
    with pytest.warns(RuntimeWarning, match="did not come to rest"):
        physics.settle(ROBOT, BENT, tip_load=0.2, max_steps=20)


def test_history_records_the_relaxation():
    result = physics.settle_detailed(ROBOT, BENT, tip_load=0.1, record_every=2)
    assert result.history_steps[0] == 0 and result.history_steps[-1] == result.steps
    assert np.all(np.diff(result.history_steps) > 0)
    np.testing.assert_allclose(result.history_angles[0], result.commanded_angles)
    np.testing.assert_allclose(result.history_angles[-1], result.disk_angles)
    np.testing.assert_allclose(result.plane_centers(result.history_angles[0]),
                               result.plane_centers(result.commanded_angles))


# ---------------------------------------------------------------- helpers

@given(st.lists(st.floats(-3, 3), min_size=3, max_size=3),
       st.lists(st.floats(-3, 3), min_size=3, max_size=3))
def test_rotation_angle_is_the_geodesic_distance(a, b):
    Ra, Rb = Rotation.from_rotvec(a), Rotation.from_rotvec(b)
    expected = (Ra.inv() * Rb).magnitude()
    got = kinematics.rotation_angle(Ra.as_matrix(), Rb.as_matrix())
    assert got == pytest.approx(expected, abs=1e-9)


def test_plane_chain_puts_unloaded_disks_on_the_arc():
    bend, n = np.radians(70.0), ROBOT.n_disks
    rest = bend / n
    h = physics._pivot_offsets(rest, ROBOT.segment_lengths[0] / n)
    pts = physics.plane_chain(rest * np.arange(1, n + 1)[None], np.array([h]))[0]
    arc, _ = kinematics.backbone(kinematics.THETA0 - bend, 0.0, ROBOT.disk_fractions(),
                                 ROBOT.segment_lengths[0])
    np.testing.assert_allclose(pts, arc[:, [0, 2]], atol=1e-12)


# ---------------------------------------------------------------- bad input

@pytest.mark.parametrize("kwargs, error, match", [
    ({"robot": "robot"}, TypeError, "robot must be"),
    ({"configs": np.stack([BENT, BENT])}, ValueError, "ONE configuration"),
    ({"configs": BENT[:2]}, ValueError, "3-segment"),
    ({"configs": config([200, 0, 0], [0, 0, 0])}, ValueError, "theta_L"),
    ({"gravity": (0, -9.81)}, ValueError, "gravity must be a 3-vector"),
    ({"gravity": (0, 0, np.nan)}, ValueError, "gravity must be finite"),
    ({"tip_load": -0.1}, ValueError, "tip_load must be >= 0"),
    ({"tip_load": [1, 2]}, ValueError, "tip_load must be"),
    ({"bending_stiffness": 0.0}, ValueError, "bending_stiffness must be > 0"),
    ({"bending_stiffness": [1e-3, 1e-3]}, ValueError, "bending_stiffness must be one value or 3"),
    ({"disk_mass": -1e-3}, ValueError, "disk_mass must be >= 0"),
    ({"joint_limit": "rims"}, ValueError, "joint_limit must be None"),
    ({"joint_limit": 0.01}, ValueError, "beyond joint_limit"),
    ({"joint_limit": 4.0}, ValueError, "joint_limit must be > 0 and < pi"),
    ({"max_steps": 0}, ValueError, "max_steps must be"),
    ({"obstacle": [0, 0, 0.05]}, TypeError, "obstacle must be None"),
    ({"obstacle": {"type": "cube"}}, ValueError, "'sphere' or 'plane'"),
    ({"obstacle": {"type": "sphere", "center": [0, 0, 0.05]}}, ValueError, "exactly the keys"),
    ({"obstacle": {"type": "sphere", "center": [0, 0, 0.05], "radius": -1}}, ValueError,
     "obstacle radius must be > 0"),
    ({"obstacle": {"type": "sphere", "center": [0.006, 0, 0], "radius": 0.003}}, ValueError,
     "fixed base disk"),
    ({"obstacle": {"type": "plane", "point": [0, 0, 0], "normal": [0, 0, 0]}}, ValueError,
     "non-zero"),
    ({"record_every": 0}, ValueError, "record_every must be"),
    # size-like options are bounded to physically meaningful ranges (a huge value is refused, not run)
    ({"max_steps": 10**9}, ValueError, r"max_steps must be an integer in \[1, 100000\]"),
    ({"record_every": 10**7}, ValueError, r"record_every must be an integer in \[1, 6000\]"),
    ({"gravity": (0, 0, -1e4)}, ValueError, "gravity must have a magnitude <= 100 m/s"),
    ({"tip_load": 50.0}, ValueError, "tip_load must be >= 0 and <= 10 N"),
    ({"tip_load": [0, 0, -50.0]}, ValueError, "tip_load must have a magnitude <= 10 N"),
    ({"bending_stiffness": 1e3}, ValueError, r"bending_stiffness must lie in \[1e-06, 1\]"),
    ({"bending_stiffness": 1e-9}, ValueError, r"bending_stiffness must lie in \[1e-06, 1\]"),
    ({"disk_mass": 5.0}, ValueError, r"disk_mass must lie in \[0, 0.05\]"),
    ({"obstacle": {"type": "sphere", "center": [0, 0, 9.0], "radius": 5.0}}, ValueError,
     "obstacle radius must be > 0 and <= 1 m"),
    ({"robot": Robot(n_segments=6, n_disks=200)}, ValueError, "at most 1000 disks"),
])
def test_bad_input_is_rejected_with_a_named_argument(kwargs, error, match):
    args = {"robot": ROBOT, "configs": BENT}
    args.update(kwargs)
    robot, cfg = args.pop("robot"), args.pop("configs")
    with pytest.raises(error, match=match):
        physics.settle_detailed(robot, cfg, **args)


def test_no_warnings_on_the_default_path():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        physics.settle(ROBOT, BENT, tip_load=0.05)


# ---------------------------------------------------------------- the data set's physics shapes

def test_physics_dataset_targets_are_the_settled_shapes(tmp_path):
    from snakelab.dataset import make_dataset

    common = {"n_frames": 4, "seed": 0, "shapes": "physics", "cache_dir": tmp_path,
              "n_jobs": 1, "progress": False}
    loaded = make_dataset(**common)
    gap = deg(kinematics.rotation_angle(loaded.robot.end_rotations(loaded.configs),
                                     loaded.end_rotations))
    assert gap.max() > 0.2  # gravity bends the true shapes away from the commands
    assert np.max(np.abs(deg(loaded.targets - loaded.commanded_targets))) > 0.1
    settled = physics.settle(loaded.robot, loaded.configs[2])
    np.testing.assert_allclose(loaded.end_rotations[2], settled.end_rotations, atol=1e-12)

    off = make_dataset(**common, physics_options={"gravity": [0.0, 0.0, 0.0], "tip_load": 0.0,
                                                  "obstacle": None})
    assert np.max(np.abs(deg(off.targets - off.commanded_targets))) < 0.1


def test_sphere_against_touches_the_commanded_rim_at_zero_depth():
    for side in (1, -1):
        obstacle = physics.sphere_against(ROBOT, BENT, segment=1, disk=3, radius=0.006, depth=0.0,
                                          side=side)
        shape = ROBOT.shape(BENT)
        gap = obstacle.contains(shape.disk_centers[1, 3])
        assert gap == pytest.approx(ROBOT.disk_radius, abs=1e-12)
    with pytest.raises(ValueError, match="side must be 1 or -1"):
        physics.sphere_against(ROBOT, BENT, side=0)
    with pytest.raises(ValueError, match=r"depth must lie in \[-0.01, 0.01\] m"):
        physics.sphere_against(ROBOT, BENT, depth=1.0)
    with pytest.raises(ValueError, match="radius must be > 0 and <= 1 m"):
        physics.sphere_against(ROBOT, BENT, radius=1e3)


# ---------------------------------------------------------------- figures (smoke)

def test_chapter_figures_draw_from_real_results():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from snakelab.plotting import physics as pp
    from snakelab.render import StereoFrame

    cfg, obstacle = side_sphere()
    result = physics.settle_detailed(ROBOT, cfg, obstacle=obstacle, record_every=10)
    axes = pp.plot_relaxation(result, ROBOT, n_snapshots=3)
    assert len(axes) == 3 and axes[1].get_xlabel() == "bending direction [mm]"
    fig, axes3d = pp.shapes_figure(ROBOT, [result])
    assert "model error" in axes3d[0].get_title()
    fig, ax = plt.subplots()
    err = experiments.model_error_sweep(ROBOT, BENT[None], "tip_load", [0.0, 0.1], progress=False)
    lines = pp.plot_model_error(ax, [0.0, 0.1], err, xlabel="tip load [N]")
    assert len(lines) == 3 and ax.get_ylabel() == "model orientation error [deg]"
    pp.plot_neglected_moments(ax, result.base_moments[None])
    masks_a = np.zeros((3, 4, 5), bool)
    masks_b = masks_a.copy()
    masks_a[0, 1, 1] = masks_b[0, 1, 1] = True
    masks_b[1, 2, 3] = True
    image = np.zeros((4, 5, 3), np.uint8)
    moved = pp.plot_mask_shift(ax, StereoFrame(image, image, masks_a, masks_a),
                               StereoFrame(image, image, masks_b, masks_b))
    assert moved == 1
    with pytest.raises(ValueError, match="record_every"):
        pp.plot_relaxation(physics.settle_detailed(ROBOT, BENT), ROBOT)
    plt.close("all")
