"""Solo12 model (mass, feet, standing pose, IK, Jacobians) and the whole-body controller's kinematics."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from component_options import composed_option

from contactplan.controllers.whole_body import WholeBodyController
from contactplan.registry import ROBOTS
from contactplan.robots.assets import solo12_urdf
from contactplan.robots.solo12 import FEET, FOOT_LINKS, Solo12

CONF = Path(__file__).resolve().parents[2] / "conf" / "robot" / "solo12.yaml"
G = 9.81


@pytest.fixture(scope="module")
def robot() -> Solo12:
    return Solo12()


def _random_quat(rng: np.random.Generator, max_angle: float) -> np.ndarray:
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = rng.uniform(-max_angle, max_angle)
    return np.concatenate([np.sin(angle / 2) * axis, [np.cos(angle / 2)]])


def test_mass_is_the_sum_of_the_urdf_link_masses(robot: Solo12) -> None:
    masses = [float(m.get("value")) for m in ET.parse(solo12_urdf()).getroot().iter("mass")]
    assert robot.mass == pytest.approx(sum(masses), abs=1e-9)
    # example-robot-data 5.0.0's Solo12 weighs 2.50 kg (not the 2.98 kg quoted in STACK.md).
    assert robot.mass == pytest.approx(2.50, abs=0.01)


def test_model_layout_and_feet(robot: Solo12) -> None:
    assert (robot.model.nq, robot.model.nv) == (19, 18)
    assert robot.FEET == FEET == ("FL", "FR", "HL", "HR")
    assert [robot.model.frames[fid].name for fid in robot.foot_frame_ids] == list(FOOT_LINKS)
    assert robot.joint_names[:3] == ("FL_HAA", "FL_HFE", "FL_KFE")
    assert robot.joint_names[-1] == "HR_KFE"
    # The foot radius is read from the foot collision mesh (a 16 mm rounded shell on the foot frame).
    assert robot.foot_radius == pytest.approx(0.016, abs=5e-4)
    # SRDF "standing": HAA +-0.1, HFE +-0.8, KFE -+1.6 rad.
    np.testing.assert_allclose(robot.q_standing[7:10], [0.1, 0.8, -1.6])
    np.testing.assert_allclose(robot.q_standing[16:19], [-0.1, -0.8, 1.6])


@pytest.mark.parametrize("ground_z", [0.0, 0.1, -0.05])
def test_standing_configuration_puts_the_feet_on_the_ground(robot: Solo12, ground_z: float) -> None:
    q = robot.standing_configuration(base_xy=(0.3, -0.2), ground_z=ground_z)
    feet = robot.foot_positions(q)
    np.testing.assert_allclose(feet[:, 2], ground_z, atol=1e-9)
    np.testing.assert_allclose(q[:2], [0.3, -0.2])
    # Nominal feet of the SRDF "standing" pose: (+-0.1946, +-0.1689) m around the base.
    np.testing.assert_allclose(np.abs(feet[:, :2] - q[:2]), [[0.1946, 0.1689]] * 4, atol=2e-4)
    assert np.sign(feet[:, 0] - q[0]).tolist() == [1, 1, -1, -1]
    assert np.sign(feet[:, 1] - q[1]).tolist() == [1, -1, 1, -1]
    assert q[2] - ground_z == pytest.approx(0.2319, abs=1e-3)
    # The sphere centres are one radius above the contact points.
    robot.foot_positions(q)
    centres = np.array([robot.data.oMf[fid].translation for fid in robot.foot_frame_ids])
    np.testing.assert_allclose(centres[:, 2] - ground_z, robot.foot_radius, atol=1e-9)


def test_straight_standing_matches_the_stone_grid() -> None:
    straight = Solo12(standing_state="straight_standing")
    feet = straight.foot_positions(straight.standing_configuration())
    # SPEC's stone grid is (0.19, 0.147): the straight-standing feet are within 5 mm of it.
    np.testing.assert_allclose(np.abs(feet[:, :2]), [[0.19, 0.147]] * 4, atol=5e-3)


def test_com_is_between_the_feet(robot: Solo12) -> None:
    q = robot.standing_configuration(base_xy=(0.1, 0.2))
    com = robot.com(q)
    assert np.linalg.norm(com[:2] - q[:2]) < 0.01
    assert 0.1 < com[2] < q[2]


def test_ik_round_trip_on_random_reachable_targets(robot: Solo12) -> None:
    rng = np.random.default_rng(0)
    q_stand = robot.standing_configuration()
    for _ in range(30):
        q = q_stand.copy()
        q[:3] += rng.uniform(-0.05, 0.05, 3)
        q[3:7] = _random_quat(rng, 0.2)
        q[7:] += rng.uniform(-0.3, 0.3, 12)
        targets = robot.foot_positions(q)
        joints, err = robot.inverse_kinematics(q[:7], targets, q0=q_stand[7:], return_error=True)
        q_ik = q.copy()
        q_ik[7:] = joints
        assert np.abs(robot.foot_positions(q_ik) - targets).max() < 1e-3
        assert err.max() < 1e-3
        np.testing.assert_allclose(robot.last_ik_error, err)


def test_ik_reports_an_unreachable_target(robot: Solo12) -> None:
    q = robot.standing_configuration()
    targets = robot.foot_positions(q)
    targets[0] += [0.0, 0.0, -0.3]  # 30 cm below the front-left foot: beyond the 0.32 m leg
    joints, err = robot.inverse_kinematics(q[:7], targets, q0=q[7:], return_error=True)
    assert err[0] > 0.1
    assert err[1:].max() < 1e-4
    assert np.all(np.isfinite(joints))


def test_foot_jacobians_match_finite_differences(robot: Solo12) -> None:
    import pinocchio as pin

    rng = np.random.default_rng(1)
    q = robot.standing_configuration()
    q[3:7] = _random_quat(rng, 0.5)
    q[7:] += rng.uniform(-0.3, 0.3, 12)
    jac = robot.foot_jacobians(q)
    assert jac.shape == (4, 3, 18)
    eps = 1e-6
    numeric = np.empty((4, 3, 18))
    centres = robot.foot_positions(q)
    for i in range(18):
        dv = np.zeros(18)
        dv[i] = eps
        numeric[:, :, i] = (robot.foot_positions(pin.integrate(robot.model, q, dv)) - centres) / eps
    np.testing.assert_allclose(jac, numeric, atol=1e-5)


def test_simulation_urdf_has_sphere_feet_and_absolute_meshes(robot: Solo12) -> None:
    root = ET.fromstring(robot.simulation_urdf())
    for link in root.iter("link"):
        if link.get("name") in FOOT_LINKS:
            spheres = [s for c in link.iter("collision") for s in c.iter("sphere")]
            assert len(spheres) == 1
            assert float(spheres[0].get("radius")) == pytest.approx(robot.foot_radius)
    for mesh in root.iter("mesh"):
        path = Path(mesh.get("filename"))
        assert path.is_absolute() and path.is_file()
    assert not list(root.iter("contact"))


def test_yaml_builds_the_robot() -> None:

    built = ROBOTS.build(composed_option("robot", "solo12"))
    assert isinstance(built, Solo12)
    assert built.torque_limit == 10.0


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"torque_limit": -1.0}, "torque_limit"),
        ({"joint_velocity_limit": 0.0}, "joint_velocity_limit"),
        ({"foot_radius": -0.01}, "foot_radius"),
        ({"standing_state": "crouching"}, "standing_state"),
        ({"ik_max_iters": 0}, "ik_max_iters"),
    ],
)
def test_bad_robot_options_name_the_key(kwargs: dict, key: str) -> None:
    with pytest.raises(ValueError, match=key):
        Solo12(**kwargs)


def test_bad_ik_input_names_the_parameter(robot: Solo12) -> None:
    q = robot.standing_configuration()
    with pytest.raises(ValueError, match="feet"):
        robot.inverse_kinematics(q[:7], np.zeros((3, 3)))
    with pytest.raises(ValueError, match="base_pose"):
        robot.inverse_kinematics(q[:3], robot.foot_positions(q))


# ---------------------------------------------------------------------- whole-body controller
def test_controller_references_are_consistent(robot: Solo12) -> None:
    """The joint velocity targets move the feet at the requested velocities (world frame)."""
    q = robot.standing_configuration()
    feet = robot.foot_positions(q) + [0.01, -0.005, 0.02]
    feet_vel = np.array([[0.1, 0.0, 0.3], [0.0, 0.0, 0.0], [-0.05, 0.02, 0.0], [0.0, 0.0, -0.2]])
    base_pose = q[:7].copy()
    base_pose[:3] += [0.005, 0.0, -0.01]
    wbc = WholeBodyController(robot=robot)
    wbc.reset(q)
    base_vel = np.array([0.2, -0.1, 0.05])
    wbc.torques(
        q,
        np.zeros(18),
        base_pose=base_pose,
        base_velocity=base_vel,
        feet=feet,
        feet_velocity=feet_vel,
        contact=np.array([False, True, True, True]),
        forces=np.zeros((4, 3)),
    )
    np.testing.assert_allclose(robot.foot_positions(wbc.q_des), feet, atol=1e-4)
    np.testing.assert_allclose(wbc.q_des[:7], base_pose)
    np.testing.assert_allclose(wbc.v_des[:3], base_vel)  # level base: base frame = world frame
    np.testing.assert_allclose(
        np.einsum("kij,j->ki", robot.foot_jacobians(wbc.q_des), wbc.v_des), feet_vel, atol=1e-6
    )


def test_controller_feedforward_is_gravity_minus_contact_forces(robot: Solo12) -> None:
    """At the target posture and at rest the torques are g(q) - sum J^T f over the stance feet only."""
    import pinocchio as pin

    q = robot.standing_configuration()
    feet = robot.foot_positions(q)
    forces = np.tile([0.5, -0.3, robot.mass * G / 4], (4, 1))
    contact = np.array([True, True, False, True])
    wbc = WholeBodyController(robot=robot)
    wbc.reset(q)
    tau = wbc.torques(q, np.zeros(18), base_pose=q[:7], feet=feet, contact=contact, forces=forces)
    jac = robot.foot_jacobians(q)
    gravity = pin.computeGeneralizedGravity(robot.model, robot.new_data(), q)
    expected = gravity[6:] - sum(jac[k, :, 6:].T @ forces[k] for k in range(4) if contact[k])
    np.testing.assert_allclose(tau, expected, atol=1e-6)
    # A stance leg's torques hold m g / 4 (about 1 N.m at the knee); the swing leg only carries itself.
    assert np.abs(tau[6:9]).max() < 0.1 < np.abs(tau[9:12]).max()


def test_controller_clips_and_reports_the_peak(robot: Solo12) -> None:
    q = robot.standing_configuration()
    wbc = WholeBodyController(robot=robot, kp_stance=100.0)
    wbc.reset(q)
    feet = robot.foot_positions(q) + [0.0, 0.0, 0.05]  # 5 cm away: a large PD error
    tau = wbc.torques(
        q, np.zeros(18), com=robot.com(q), feet=feet, contact=np.ones(4, bool), forces=np.zeros((4, 3))
    )
    assert np.abs(tau).max() == pytest.approx(robot.torque_limit)
    assert wbc.peak_torque > robot.torque_limit
    assert wbc.saturated_steps == 1
    wbc.reset(q)
    assert wbc.peak_torque == 0.0


def test_controller_names_bad_inputs(robot: Solo12) -> None:
    q = robot.standing_configuration()
    wbc = WholeBodyController(robot=robot)
    feet = robot.foot_positions(q)
    common = dict(feet=feet, contact=np.ones(4, bool), forces=np.zeros((4, 3)))
    with pytest.raises(ValueError, match="com or base_pose"):
        wbc.torques(q, np.zeros(18), **common)
    with pytest.raises(ValueError, match="forces"):
        wbc.torques(
            q, np.zeros(18), com=robot.com(q), feet=feet, contact=np.ones(4, bool), forces=np.zeros(4)
        )
    bad = np.full((4, 3), np.nan)
    with pytest.raises(ValueError, match="feet_velocity"):
        wbc.torques(q, np.zeros(18), com=robot.com(q), feet_velocity=bad, **common)
    with pytest.raises(ValueError, match="kp_swing"):
        WholeBodyController(robot=robot, kp_swing=-1.0)
