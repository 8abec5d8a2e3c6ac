"""Solo12's closed-form leg kinematics against pinocchio: forward kinematics, Jacobians, drift and IK."""

from __future__ import annotations

import numpy as np
import pytest

from contactplan.geometry import unit_quat_matrix as quat_matrix
from contactplan.robots.solo12 import Solo12


@pytest.fixture(scope="module")
def robot() -> Solo12:
    return Solo12()


def _random_q(robot: Solo12, rng: np.random.Generator, spread: float = 0.6) -> np.ndarray:
    q = robot.standing_configuration()
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] += rng.uniform(-spread, spread, 12)
    return q


def test_forward_kinematics_and_jacobians_match_pinocchio(robot: Solo12) -> None:
    import pinocchio as pin

    rng = np.random.default_rng(0)
    data = robot.new_data()
    for _ in range(20):
        q = _random_q(robot, rng)
        feet, jac = robot.legs.forward(q[7:].reshape(4, 3))
        rot = quat_matrix(q[3:7])
        centres = robot.foot_positions(q, data) + robot.foot_radius * np.array([0.0, 0.0, 1.0])
        np.testing.assert_allclose(q[:3] + feet @ rot.T, centres, atol=1e-12)
        world = robot.foot_jacobians(q, data)  # (4, 3, 18), world-aligned
        for k in range(4):
            np.testing.assert_allclose(rot @ jac[k], world[k, :, 6 + 3 * k : 9 + 3 * k], atol=1e-12)
        # the other legs' joints do not move this foot
        assert np.abs(world[0, :, 9:]).max() == 0.0
    del pin


def test_drift_is_pinocchio_classical_acceleration_at_zero_joint_acceleration(robot: Solo12) -> None:
    import pinocchio as pin

    rng = np.random.default_rng(1)
    data = robot.new_data()
    for _ in range(10):
        q = _random_q(robot, rng)
        v = np.zeros(18)
        v[6:] = rng.normal(scale=5.0, size=12)  # the base at rest: the legs' own drift
        _, _, drift = robot.legs.forward(q[7:].reshape(4, 3), v[6:].reshape(4, 3))
        pin.forwardKinematics(robot.model, data, q, v, np.zeros(18))
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        expected = np.array(
            [
                pin.getFrameClassicalAcceleration(robot.model, data, f, lwa).linear
                for f in robot.foot_frame_ids
            ]
        )
        np.testing.assert_allclose(drift @ quat_matrix(q[3:7]).T, expected, atol=1e-9)


def test_closed_form_ik_reaches_random_targets_on_the_standing_branch(robot: Solo12) -> None:
    rng = np.random.default_rng(2)
    q_stand = robot.standing_configuration()
    for _ in range(50):
        q = q_stand.copy()
        q[:3] += rng.uniform(-0.05, 0.05, 3)
        axis = rng.normal(size=3)
        angle = rng.uniform(-0.3, 0.3)
        q[3:7] = np.concatenate([np.sin(angle / 2) * axis / np.linalg.norm(axis), [np.cos(angle / 2)]])
        q[7:] += rng.uniform(-0.4, 0.4, 12)
        targets = robot.foot_positions(q)
        joints, err = robot.inverse_kinematics(q[:7], targets, return_error=True)
        # the same configuration: one solution per leg on the knee's branch (front knees back, hind forward)
        np.testing.assert_allclose(joints, q[7:], atol=1e-9)
        assert err.max() < 1e-12
        assert np.all(np.sign(joints[2::3]) == [-1, -1, 1, 1])


def test_closed_form_ik_agrees_with_the_newton_iterations(robot: Solo12) -> None:
    newton = Solo12(ik_method="newton")
    rng = np.random.default_rng(3)
    q = robot.standing_configuration()
    for _ in range(10):
        targets = robot.foot_positions(q) + rng.uniform(-0.03, 0.03, (4, 3))
        a = robot.inverse_kinematics(q[:7], targets)
        b = newton.inverse_kinematics(q[:7], targets, q0=q[7:])
        np.testing.assert_allclose(a, b, atol=1e-4)


def test_out_of_reach_targets_stretch_the_leg_towards_them(robot: Solo12) -> None:
    q = robot.standing_configuration()
    targets = robot.foot_positions(q)
    targets[1, 2] -= 0.5  # front right: 0.5 m lower, beyond the 0.32 m leg
    joints, err = robot.inverse_kinematics(q[:7], targets, return_error=True)
    assert np.all(np.isfinite(joints))
    assert joints[5] == pytest.approx(0.0, abs=1e-6)  # knee straight
    assert err[1] > 0.1 and err[[0, 2, 3]].max() < 1e-12
    q[7:] = joints
    foot = robot.foot_positions(q)[1]
    hip_to_target = targets[1] - foot
    # the stretched leg points at the target: the remaining error is along the leg
    assert np.linalg.norm(hip_to_target) == pytest.approx(err[1], abs=1e-9)
