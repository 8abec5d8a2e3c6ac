"""Behaviour of the two-finger platform: model files, FK/IK, link penetration and the reachability filter."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from contactplan.geometry import quat_to_matrix
from contactplan.robots import assets
from contactplan.robots.two_fingers import TIP_FRAME, TwoFingerPlatform

HALF = np.full(3, 0.05)  # the 0.1 m cube
# Surface centres in the object frame: 0 +x, 1 -x, 2 +y, 3 -y, 4 top (+z).
FACES = np.array([[0.05, 0, 0], [-0.05, 0, 0], [0, 0.05, 0], [0, -0.05, 0], [0, 0, 0.05]])
OPPOSITE = {0: 1, 1: 0, 2: 3, 3: 2}
CONF = Path(__file__).resolve().parents[2] / "conf" / "robot" / "two_fingers.yaml"


def cube_pose(x: float = 0.0, y: float = 0.0, z: float = 0.05, yaw_deg: float = 0.0) -> np.ndarray:
    half = np.deg2rad(yaw_deg) / 2
    return np.array([x, y, z, 0.0, 0.0, np.sin(half), np.cos(half)])


def pivot_pose(x: float, y: float, yaw_deg: float, angle_deg: float) -> np.ndarray:
    """The cube pivoted by angle_deg about its bottom edge along the (yawed) y axis, as SPEC's P primitive."""
    half_edge, th = 0.05, np.deg2rad(abs(angle_deg)) + np.pi / 4
    dx = np.sign(angle_deg) * (half_edge - np.cos(th) * np.sqrt(2) * half_edge)
    dz = np.sin(th) * np.sqrt(2) * half_edge - half_edge
    yaw = np.deg2rad(yaw_deg)
    centre = np.array([x + np.cos(yaw) * dx, y + np.sin(yaw) * dx, 0.05 + dz])
    qz = np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
    half = np.deg2rad(angle_deg) / 2
    qy = np.array([0.0, np.sin(half), 0.0, np.cos(half)])
    # Hamilton product qz * qy, [x, y, z, w]
    v = qz[3] * qy[:3] + qy[3] * qz[:3] + np.cross(qz[:3], qy[:3])
    return np.r_[centre, v, qz[3] * qy[3] - qz[:3] @ qy[:3]]


@pytest.fixture(scope="module")
def robot() -> TwoFingerPlatform:
    return TwoFingerPlatform()


def test_urdfs_are_found() -> None:
    urdf = assets.fingerpro_urdf()
    assert urdf.is_file() and urdf.name == "fingerpro.urdf"
    assert urdf.is_relative_to(assets.robot_properties_fingers_root())
    assert TIP_FRAME in urdf.read_text()
    solo = assets.solo12_urdf()
    assert solo.is_file() and solo.is_relative_to(assets.example_robot_data_share())


def test_numpy_kinematics_match_pinocchio(robot: TwoFingerPlatform) -> None:
    import pinocchio as pin

    rng = np.random.default_rng(0)
    for finger, model in enumerate(robot.models):
        data = model.createData()
        for q in rng.uniform(robot.lower_limits, robot.upper_limits, size=(5, 3)):
            pin.framesForwardKinematics(model, data, q)
            expected = data.oMf[robot.tip_frame_ids[finger]].translation
            np.testing.assert_allclose(robot.tip_position(finger, q), expected, atol=1e-12)


def test_fingers_face_each_other(robot: TwoFingerPlatform) -> None:
    tips = np.array([robot.tip_position(f, robot.q_nominal[f]) for f in range(robot.n_fingers)])
    assert tips[0, 1] > 0.02 and tips[1, 1] < -0.02  # finger 0 works from +y, finger 1 from -y
    assert np.all(tips[:, 2] > 0.1)  # above the resting cube


def test_ik_reaches_a_reachable_target(robot: TwoFingerPlatform) -> None:
    target = np.array([0.03, 0.08, 0.12])
    q, err = robot.inverse_kinematics(0, target, q0=robot.q_nominal[0])
    assert err <= robot.ik_tolerance
    assert np.all(q >= robot.lower_limits) and np.all(q <= robot.upper_limits)
    np.testing.assert_allclose(robot.tip_position(0, q), target, atol=err + 1e-9)
    assert np.linalg.norm(robot.tip_position(0, q) - target) == pytest.approx(err, abs=1e-9)


def test_ik_warm_start_and_seeds(robot: TwoFingerPlatform) -> None:
    target = np.array([-0.03, -0.07, 0.1])
    q_a, err_a = robot.inverse_kinematics(1, target)
    q_b, err_b = robot.inverse_kinematics(1, target + 0.002)  # from the cached solution
    assert err_a <= robot.ik_tolerance and err_b <= robot.ik_tolerance
    assert np.linalg.norm(q_b - q_a) < 0.1
    # A start at the joint limits far from the answer still succeeds (the seeds take over).
    _, err_c = robot.inverse_kinematics(1, target, q0=robot.upper_limits)
    assert err_c <= robot.ik_tolerance


def test_unreachable_target_is_reported(robot: TwoFingerPlatform) -> None:
    target = np.array([1.0, 0.0, 0.05])
    q, err = robot.inverse_kinematics(0, target)
    assert err > 0.5
    assert np.all(q >= robot.lower_limits) and np.all(q <= robot.upper_limits)
    pose = np.array([1.0, 0.0, 0.05, 0, 0, 0, 1.0])
    assert not robot.reachable(pose, FACES, HALF).any()


def test_reach_at_yaw_zero(robot: TwoFingerPlatform) -> None:
    reach = robot.reachable(cube_pose(), FACES, HALF)
    assert reach.shape == (2, 5) and reach.dtype == bool
    # finger 0 (on +y): +y face and top, never the -y face; finger 1 mirrored.
    assert reach[0, 2] and reach[0, 4] and not reach[0, 3]
    assert reach[1, 3] and reach[1, 4] and not reach[1, 2]


def test_face_turned_away_needs_the_links_inside_the_cube(robot: TwoFingerPlatform) -> None:
    pose = cube_pose()
    q, err = robot.inverse_kinematics(0, FACES[3] + pose[:3], q0=robot.q_nominal[0])
    assert err > robot.ik_tolerance or robot.link_penetration(0, q, pose, HALF) > robot.collision_depth


def test_link_penetration(robot: TwoFingerPlatform) -> None:
    pose = cube_pose()
    assert robot.link_penetration(0, robot.q_nominal[0], cube_pose(x=0.5), HALF) == 0.0
    # A finger stretched straight down from 0.32 m passes through the whole cube.
    down = np.zeros(3)
    assert robot.link_points(0, down)[:, 2].min() < 0.05
    assert robot.link_penetration(0, down, cube_pose(*robot.link_points(0, down)[-1, :2]), HALF) > 0.03
    assert robot.link_penetration(0, robot.q_nominal[0], pose, HALF) >= 0.0


def test_reachable_agrees_with_ik_and_penetration(robot: TwoFingerPlatform) -> None:
    pose = cube_pose(0.04, -0.03, 0.08, 30.0)
    reach = robot.reachable(pose, FACES, HALF)
    rot = quat_to_matrix(pose[3:])
    for finger in range(2):
        for s, point in enumerate(FACES):
            q, err = robot.inverse_kinematics(finger, rot @ point + pose[:3], q0=robot.q_nominal[finger])
            ok = err <= robot.ik_tolerance and robot.link_penetration(finger, q, pose, HALF) <= 0.03
            assert ok == reach[finger, s], (finger, s)


@pytest.mark.parametrize(
    "pose",
    [
        cube_pose(yaw_deg=90.0),
        cube_pose(yaw_deg=-90.0),
        cube_pose(0.08, 0.08, 0.05, 45.0),
        cube_pose(-0.08, -0.08, 0.05, -45.0),
        cube_pose(0.08, -0.08, 0.15, 135.0),
        cube_pose(-0.08, 0.08, 0.15, -135.0),
        cube_pose(0.0, 0.0, 0.15, 0.0),
        pivot_pose(0.0, 0.0, 0.0, 45.0),
        pivot_pose(0.05, -0.05, 90.0, -45.0),
        pivot_pose(-0.08, 0.08, -135.0, 30.0),
    ],
)
def test_task_range_leaves_a_face_per_finger(robot: TwoFingerPlatform, pose: np.ndarray) -> None:
    reach = robot.reachable(pose, FACES, HALF)
    assert reach.any(axis=1).all()


@pytest.mark.parametrize("xy", [(0.0, 0.0), (0.08, 0.0), (-0.08, 0.08), (0.0, -0.08)])
@pytest.mark.parametrize("z", [0.05, 0.15])
def test_opposite_faces_for_a_squeeze(robot: TwoFingerPlatform, xy: tuple[float, float], z: float) -> None:
    reach = robot.reachable(cube_pose(*xy, z), FACES, HALF)
    assert any(reach[0, a] and reach[1, b] for a, b in OPPOSITE.items())


def test_registry_builds_from_yaml() -> None:
    from component_options import composed_option
    from omegaconf import OmegaConf

    from contactplan.registry import ROBOTS
    from contactplan.robots.two_fingers import TwoFingersConfig

    cfg = composed_option("robot", "two_fingers")
    assert cfg.name == "two_fingers"
    robot = ROBOTS.build(cfg)
    assert isinstance(robot, TwoFingerPlatform)
    np.testing.assert_allclose(robot.base_positions, OmegaConf.to_container(cfg.base_positions))
    assert robot.ik_tolerance == cfg.ik_tolerance and robot.collision_depth == cfg.collision_depth
    # The composed option is the typed config's defaults, key for key.
    assert OmegaConf.to_container(cfg) == dataclasses.asdict(TwoFingersConfig())


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"ik_tolerance": 0.0}, "robot.ik_tolerance"),
        ({"ik_damping": -1.0}, "robot.ik_damping"),
        ({"ik_max_iters": 0}, "robot.ik_max_iters"),
        ({"collision_depth": -0.01}, "robot.collision_depth"),
        ({"base_positions": [[0, 0, 0.3]]}, "robot.base_positions"),
        ({"base_yaws_deg": [0.0]}, "robot.base_yaws_deg"),
    ],
)
def test_bad_values_name_the_key(kwargs: dict, key: str) -> None:
    from contactplan.registry import ROBOTS

    with pytest.raises(ValueError, match=f"^{key} "):
        ROBOTS.build({"name": "two_fingers", **kwargs}, path="robot")


@pytest.mark.parametrize("angle", [-45.0, 30.0, 45.0])
def test_pivot_helper_keeps_an_edge_on_the_ground(angle: float) -> None:
    pose = pivot_pose(0.02, -0.03, 60.0, angle)
    corners = np.array(np.meshgrid(*[[-0.05, 0.05]] * 3)).reshape(3, -1).T
    z = (corners @ quat_to_matrix(pose[3:]).T + pose[:3])[:, 2]
    assert z.min() == pytest.approx(0.0, abs=1e-9)
    assert np.sum(np.abs(z) < 1e-9) == 2  # one bottom edge


def test_root_placements_put_the_urdf_where_the_kinematic_model_is():
    import pinocchio as pin

    from contactplan.robots.assets import fingerpro_urdf

    platform = TwoFingerPlatform()
    q = np.array([0.1, 0.7, -1.4])
    for i in range(platform.n_fingers):
        model = pin.buildModelFromUrdf(str(fingerpro_urdf()))
        data = model.createData()
        pin.framesForwardKinematics(model, data, q)
        tip_in_root = data.oMf[model.getFrameId(TIP_FRAME)].translation
        T = platform.root_placements[i]
        assert np.allclose(T[:3, :3] @ tip_in_root + T[:3, 3], platform.tip_position(i, q), atol=1e-9)
