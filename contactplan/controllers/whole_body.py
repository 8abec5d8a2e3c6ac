"""Whole-body control of Solo12: IK joint targets, RNEA with planned forces as feed-forward, joint PD."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from contactplan.config import at_least, configure

if TYPE_CHECKING:
    from contactplan.robots.solo12 import Solo12

_LEVEL = np.array([0.0, 0.0, 0.0, 1.0])  # identity quaternion (x, y, z, w)
_JAC_DAMPING = 1e-8  # m^2, damping of the per-leg velocity and acceleration solves (bias < 1e-5 relative)
_ZERO3 = np.zeros(3)
_EZ = np.array([0.0, 0.0, 1.0])
_EYE3 = np.eye(3)
_ZERO18 = np.zeros(18)
_ZERO_FEET = np.zeros((4, 3))


def _quat_matrix(quat: np.ndarray) -> np.ndarray:
    x, y, z, w = quat
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _shaped(name: str, value: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    out = np.asarray(value, dtype=float)
    if out.shape != shape:
        raise ValueError(f"{name} must be a {shape} array, got shape {out.shape}")
    return out


_INPUTS = (
    "q",
    "v",
    "feet",
    "contact",
    "forces",
    "com",
    "com_velocity",
    "com_acceleration",
    "base_pose",
    "base_velocity",
    "base_acceleration",
    "base_angular_velocity",
    "feet_velocity",
    "feet_acceleration",
)


def _raise_non_finite(scope: dict) -> None:
    """Name the input that made the torques non-finite (checked only then: this is the hot loop)."""
    for name in _INPUTS:
        value = scope.get(name)
        if value is not None and not np.all(np.isfinite(np.asarray(value, dtype=float))):
            raise ValueError(f"{name} must be finite, got {value!r}")
    raise ValueError("the torques are not finite: IK or inverse dynamics diverged (check the references)")


@dataclass(frozen=True, kw_only=True)
class WholeBodyConfig:
    """Gains and options of :class:`WholeBodyController` (see its Args)."""

    kp_stance: float = 6.0  # N.m/rad, joint PD of stance legs
    kd_stance: float = 0.15  # N.m.s/rad
    kp_swing: float = 4.0  # N.m/rad, joint PD of swing legs
    kd_swing: float = 0.08  # N.m.s/rad
    feedforward: bool = True  # RNEA / contact-force feed-forward (False: pure joint PD)
    swing_world: bool = False  # swing feet track world targets from the measured base pose

    def __post_init__(self) -> None:
        at_least(self, 0, "kp_stance", "kd_stance", "kp_swing", "kd_swing")


class WholeBodyController:
    """Joint torques that track a base (or CoM) reference and foot trajectories on Solo12.

    Per call: the desired base pose is given, or derived from a desired CoM (the base placed so that the
    robot's CoM, with its current posture, lands on it); joint targets come from ``robot.inverse_kinematics``
    on the desired base pose and foot contact points; desired joint velocities and accelerations from the
    foot Jacobians at the target configuration (per leg, ``J_leg qdot = xdot_foot - J_base v_base``, the
    acceleration with the J-dot v drift). Then

        tau = [RNEA(q, v, a_des) - sum_stance J_foot(q)^T f]_joints + kp (q_des - q) + kd (v_des - v),

    clipped to the robot's torque limit, with the planned contact forces f as feed-forward and separate PD
    gains for stance and swing legs. All world quantities are in the world frame (z up), SI units.

    Args:
        cfg: the gains and options below (``WholeBodyConfig``; or its keys as keywords).
        robot: the Solo12 model; the controller keeps its own pinocchio data.
        kp_stance, kd_stance: joint PD gains of a stance leg, N.m/rad and N.m.s/rad.
        kp_swing, kd_swing: joint PD gains of a swing leg, N.m/rad and N.m.s/rad.
        feedforward: add the RNEA / contact-force feed-forward (False: pure joint PD, for tests).
        swing_world: swing legs track their world-frame foot targets from the *measured* base pose and
            velocity (the IK target is that leg posture seen from the desired base). In flight the base
            cannot be steered, and a pitched base would otherwise land the front and hind feet at different
            times. False: every leg is placed relative to the desired base.

    Attributes:
        peak_torque: largest |tau| (N.m) asked for since ``reset``, before clipping.
        saturated_steps: number of calls since ``reset`` in which a torque was clipped.
        last_ik_error: (4,) foot IK errors (m) of the last call.
        q_des, v_des: (19,) and (18,) target configuration and velocity of the last call.
    """

    def __init__(self, cfg: WholeBodyConfig | None = None, *, robot: Solo12, **params: Any) -> None:
        import pinocchio as pin

        cfg = configure(WholeBodyConfig, cfg, params)
        self.robot = robot
        self.kp_stance, self.kd_stance = cfg.kp_stance, cfg.kd_stance
        self.kp_swing, self.kd_swing = cfg.kp_swing, cfg.kd_swing
        self.feedforward, self.swing_world = cfg.feedforward, cfg.swing_world
        self._pin = pin
        self._model = robot.model
        self._data = robot.new_data()  # measured state
        self._data_des = robot.new_data()  # target state
        self._lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._frames = robot.foot_frame_ids
        self._damping = _JAC_DAMPING * np.eye(3)[None]
        self.reset()

    def reset(self, q: np.ndarray | None = None) -> None:
        """Forget the peak torque and, given a (19,) configuration, start the IK from its joints."""
        self.peak_torque = 0.0
        self.saturated_steps = 0
        self.last_ik_error = np.zeros(4)
        if q is not None:
            q = np.asarray(q, dtype=float)
            if q.shape != (19,):
                raise ValueError(f"q must be a (19,) configuration, got shape {q.shape}")
            self.robot.set_ik_start(q[7:])
        self.q_des = self.robot.q_standing.copy()
        self.v_des = np.zeros(18)

    def _foot_jacobians(self, data: object) -> np.ndarray:
        """(4, 3, 18) world-aligned foot Jacobians from ``data`` after computeJointJacobians."""
        pin = self._pin
        return np.array([pin.getFrameJacobian(self._model, data, fid, self._lwa)[:3] for fid in self._frames])

    def torques(
        self,
        q: np.ndarray,
        v: np.ndarray,
        *,
        feet: np.ndarray,
        contact: np.ndarray,
        forces: np.ndarray,
        com: np.ndarray | None = None,
        com_velocity: np.ndarray | None = None,
        com_acceleration: np.ndarray | None = None,
        base_pose: np.ndarray | None = None,
        base_velocity: np.ndarray | None = None,
        base_acceleration: np.ndarray | None = None,
        base_angular_velocity: np.ndarray | None = None,
        feet_velocity: np.ndarray | None = None,
        feet_acceleration: np.ndarray | None = None,
    ) -> np.ndarray:
        """Joint torques for the measured state and the references.

        Give either ``com`` (the base orientation is then level, yaw 0, unless ``base_pose`` is also given,
        whose orientation is used) or ``base_pose``.

        Args:
            q: (19,) measured configuration, v: (18,) measured velocity (pinocchio conventions).
            feet: (4, 3) desired foot contact points, world, m.
            contact: (4,) True for a stance foot.
            forces: (4, 3) planned contact forces, world, N (read for stance feet only).
            com, com_velocity, com_acceleration: (3,) desired CoM, world, m, m/s, m/s^2.
            base_pose: (7,) desired base [x, y, z, qx, qy, qz, qw], world.
            base_velocity, base_acceleration: (3,) desired base linear velocity and acceleration, world
                (default: the CoM's, else zero).
            base_angular_velocity: (3,) desired base angular velocity, world, rad/s (default zero).
            feet_velocity, feet_acceleration: (4, 3) desired foot velocities and accelerations, world.

        Returns:
            (12,) joint torques, N.m, within +-``robot.torque_limit``.
        """
        pin, model, robot = self._pin, self._model, self.robot
        q, v = _shaped("q", q, (19,)), _shaped("v", v, (18,))
        feet, forces = _shaped("feet", feet, (4, 3)), _shaped("forces", forces, (4, 3))
        stance = _shaped("contact", contact, (4,)).astype(bool)
        feet_vel = _ZERO_FEET if feet_velocity is None else _shaped("feet_velocity", feet_velocity, (4, 3))
        feet_acc = (
            _ZERO_FEET
            if feet_acceleration is None
            else _shaped("feet_acceleration", feet_acceleration, (4, 3))
        )
        if com is None and base_pose is None:
            raise ValueError("give com or base_pose: the controller needs a base reference")
        lin_vel = base_velocity if base_velocity is not None else com_velocity
        lin_acc = base_acceleration if base_acceleration is not None else com_acceleration
        lin_vel = _ZERO3 if lin_vel is None else _shaped("base_velocity", lin_vel, (3,))
        lin_acc = _ZERO3 if lin_acc is None else _shaped("base_acceleration", lin_acc, (3,))
        ang_vel = (
            _ZERO3
            if base_angular_velocity is None
            else _shaped("base_angular_velocity", base_angular_velocity, (3,))
        )

        # Measured state: forward kinematics and foot Jacobians, then the CoM from those kinematics.
        data = self._data
        pin.computeJointJacobians(model, data, q)
        jac = self._foot_jacobians(data)  # (4, 3, 18) at the measured configuration

        # Desired base pose: given, or placed so that the CoM (current posture) lands on ``com``.
        if base_pose is not None:
            pose = _shaped("base_pose", base_pose, (7,))
            quat = pose[3:] / np.linalg.norm(pose[3:])
            rot_des = _quat_matrix(quat)
        else:
            quat, rot_des = _LEVEL, _EYE3
        if com is not None:
            com_world = pin.centerOfMass(model, data, pin.KinematicLevel.POSITION, False)
            com_local = data.oMi[1].rotation.T @ (com_world - q[:3])
            position = _shaped("com", com, (3,)) - rot_des @ com_local
        else:
            position = pose[:3]

        # Joint targets by IK; robot.data then holds the Jacobians at the target configuration.
        q_des = self.q_des
        q_des[:3], q_des[3:7] = position, quat
        feet_ik = feet
        swing = ~stance
        if self.swing_world and swing.any():
            # A swing foot follows its world target from the measured base pose (in flight the base cannot
            # be brought to the desired one): the same leg posture, seen from the desired base.
            rot = data.oMi[1].rotation
            lift = robot.foot_radius * _EZ
            feet_ik = feet.copy()
            feet_ik[swing] = position + ((feet[swing] + lift - q[:3]) @ rot) @ rot_des.T - lift
        q_des[7:] = robot.inverse_kinematics(q_des[:7], feet_ik)
        self.last_ik_error = robot.last_ik_error
        jac_des = self._foot_jacobians(robot.data)
        # Joint velocities and accelerations per leg: J_leg qdot_leg = xdot_foot - J_base v_base, solved
        # in the damped least-squares sense (one inverse for both).
        v_des = self.v_des
        v_des[:3], v_des[3:6] = rot_des.T @ lin_vel, rot_des.T @ ang_vel
        legs = np.array([jac_des[k, :, 6 + 3 * k : 9 + 3 * k] for k in range(4)])  # (4, 3, 3)
        legs_t = np.swapaxes(legs, 1, 2)
        pinv = np.linalg.inv(legs_t @ legs + self._damping) @ legs_t  # (4, 3, 3)
        rhs = feet_vel - jac_des[:, :, :6] @ v_des[:6]
        if self.swing_world and swing.any():
            # Swing legs: the foot's world velocity given the measured base motion (measured Jacobians).
            legs_m = np.array([jac[k, :, 6 + 3 * k : 9 + 3 * k] for k in range(4)])[swing]
            legs_mt = np.swapaxes(legs_m, 1, 2)
            rhs_m = feet_vel[swing] - jac[swing, :, :6] @ v[:6]
            pinv = pinv.copy()
            pinv[swing] = np.linalg.inv(legs_mt @ legs_m + self._damping) @ legs_mt
            rhs[swing] = rhs_m
        v_des[6:] = (pinv @ rhs[:, :, None]).reshape(12)

        if self.feedforward:
            a_des = np.zeros(18)
            a_des[:3] = rot_des.T @ lin_acc
            # Foot acceleration drift J-dot v at the target (classical acceleration with zero a).
            data_des = self._data_des
            pin.forwardKinematics(model, data_des, q_des, v_des, _ZERO18)
            drift = np.array(
                [
                    pin.getFrameClassicalAcceleration(model, data_des, fid, self._lwa).linear
                    for fid in self._frames
                ]
            )
            rhs = feet_acc - jac_des[:, :, :6] @ a_des[:6] - drift
            a_des[6:] = (pinv @ rhs[:, :, None]).reshape(12)
            f = forces * stance[:, None]
            tau_ff = pin.rnea(model, data, q, v, a_des)[6:] - np.einsum("kij,ki->j", jac[:, :, 6:], f)
        else:
            tau_ff = np.zeros(12)

        stance3 = np.repeat(stance, 3)
        kp = np.where(stance3, self.kp_stance, self.kp_swing)
        kd = np.where(stance3, self.kd_stance, self.kd_swing)
        tau = tau_ff + kp * (q_des[7:] - q[7:]) + kd * (v_des[6:] - v[6:])
        if not np.all(np.isfinite(tau)):
            _raise_non_finite(locals())
        peak = float(np.abs(tau).max())
        self.peak_torque = max(self.peak_torque, peak)
        limit = robot.torque_limit
        if peak > limit:
            self.saturated_steps += 1
            tau = np.clip(tau, -limit, limit)
        return tau
