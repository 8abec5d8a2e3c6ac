"""Whole-body control of Solo12: IK joint targets, RNEA with planned forces as feed-forward, joint PD."""

from __future__ import annotations

from dataclasses import dataclass
from math import isfinite, sqrt
from typing import TYPE_CHECKING, Any

import numpy as np

from contactplan.config import at_least, configure

if TYPE_CHECKING:
    from contactplan.robots.solo12 import Solo12

_LEVEL = np.array([0.0, 0.0, 0.0, 1.0])  # identity quaternion (x, y, z, w)
_JAC_DAMPING = 1e-8  # m^2, damping of the per-leg velocity and acceleration solves (bias < 1e-5 relative)
_ZERO3 = np.zeros(3)
_EZ = np.array([0.0, 0.0, 1.0])
_ZERO_FEET = np.zeros((4, 3))


_IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


def _rotation(x: float, y: float, z: float, w: float) -> tuple[float, ...]:
    """Row-major 9-tuple rotation of the quaternion (x, y, z, w), normalised here."""
    n = 1.0 / sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x * n, y * n, z * n, w * n
    return (
        1 - 2 * (y * y + z * z),
        2 * (x * y - z * w),
        2 * (x * z + y * w),
        2 * (x * y + z * w),
        1 - 2 * (x * x + z * z),
        2 * (y * z - x * w),
        2 * (x * z - y * w),
        2 * (y * z + x * w),
        1 - 2 * (x * x + y * y),
    )


def _r(R: tuple, x: float, y: float, z: float, row: int) -> float:
    """Row ``row`` of R (x, y, z)."""
    i = 3 * row
    return R[i] * x + R[i + 1] * y + R[i + 2] * z


def _rt(R: tuple, x: float, y: float, z: float) -> tuple[float, float, float]:
    """R^T (x, y, z) for a row-major 9-tuple R."""
    return (
        R[0] * x + R[3] * y + R[6] * z,
        R[1] * x + R[4] * y + R[7] * z,
        R[2] * x + R[5] * y + R[8] * z,
    )


def _mv(M: tuple, x: float, y: float, z: float) -> tuple[float, float, float]:
    """M (x, y, z) for a row-major 3 x 3 M (any sequence of 9 floats)."""
    return (
        M[0] * x + M[1] * y + M[2] * z,
        M[3] * x + M[4] * y + M[5] * z,
        M[6] * x + M[7] * y + M[8] * z,
    )


def _damped_pinv(leg: tuple, lam: float) -> tuple[float, ...]:
    """(J^T J + lam I)^-1 J^T of the 3 x 3 Jacobian in ``leg[3:12]`` (row-major), as a row-major 9-tuple."""
    j0, j1, j2, j3, j4, j5, j6, j7, j8 = leg[3:12]
    a = j0 * j0 + j3 * j3 + j6 * j6 + lam  # M = J^T J + lam I, symmetric
    b = j0 * j1 + j3 * j4 + j6 * j7
    c = j0 * j2 + j3 * j5 + j6 * j8
    d = j1 * j1 + j4 * j4 + j7 * j7 + lam
    e = j1 * j2 + j4 * j5 + j7 * j8
    f = j2 * j2 + j5 * j5 + j8 * j8 + lam
    A, B, C = d * f - e * e, c * e - b * f, b * e - c * d  # cofactors
    D, E, F = a * f - c * c, b * c - a * e, a * d - b * b
    inv = 1.0 / (a * A + b * B + c * C)
    A, B, C, D, E, F = A * inv, B * inv, C * inv, D * inv, E * inv, F * inv
    # M^-1 = [[A, B, C], [B, D, E], [C, E, F]]; times J^T (rows of J^T are the columns of J)
    return (
        A * j0 + B * j1 + C * j2,
        A * j3 + B * j4 + C * j5,
        A * j6 + B * j7 + C * j8,
        B * j0 + D * j1 + E * j2,
        B * j3 + D * j4 + E * j5,
        B * j6 + D * j7 + E * j8,
        C * j0 + E * j1 + F * j2,
        C * j3 + E * j4 + F * j5,
        C * j6 + E * j7 + F * j8,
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
        feet_measured: (4, 3) foot contact points (world, m) at the configuration q of the last call.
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
        self.feet_measured = np.full((4, 3), np.nan)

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

        # Scalar code from here on: per leg everything is a 3-vector or a 3 x 3 matrix, on which plain
        # floats are several times faster than NumPy calls. Rotations are row-major 9-tuples.
        legs, r_foot, damping = robot.legs, robot.foot_radius, _JAC_DAMPING
        ql, vl = q.tolist(), v.tolist()
        px, py, pz = ql[0], ql[1], ql[2]
        R = _rotation(ql[3], ql[4], ql[5], ql[6])
        if base_pose is not None:
            pose = _shaped("base_pose", base_pose, (7,))
            quat = pose[3:] / np.linalg.norm(pose[3:])
            Rd = _rotation(*quat.tolist())
        else:
            quat, Rd = _LEVEL, _IDENTITY
        if com is not None:
            # The base placed so that the CoM, with the current posture, lands on ``com``.
            cw = pin.centerOfMass(model, self._data, q, False)
            dx, dy, dz = float(cw[0]) - px, float(cw[1]) - py, float(cw[2]) - pz
            lx, ly, lz = _rt(R, dx, dy, dz)
            cx, cy, cz = _shaped("com", com, (3,)).tolist()
            bx, by, bz = cx - _r(Rd, lx, ly, lz, 0), cy - _r(Rd, lx, ly, lz, 1), cz - _r(Rd, lx, ly, lz, 2)
        else:
            bx, by, bz = (float(x) for x in pose[:3])
        vx_b, vy_b, vz_b = _rt(Rd, *lin_vel.tolist())  # desired base velocities, base frame
        wx, wy, wz = _rt(Rd, *ang_vel.tolist())
        ax_b, ay_b, az_b = _rt(Rd, *lin_acc.tolist())
        mvx, mvy, mvz, mwx, mwy, mwz = vl[0:6]  # measured, base frame
        target, target_vel, target_acc = feet.tolist(), feet_vel.tolist(), feet_acc.tolist()
        force = forces.tolist()
        stance_l = stance.tolist()
        feedforward, world_swing = self.feedforward, self.swing_world
        joints_des, qd_des, qdd_des, tau_pd = [0.0] * 12, [0.0] * 12, [0.0] * 12, [0.0] * 12
        errors, measured = [0.0] * 4, [0.0] * 12
        for k in range(4):
            i = 3 * k
            q1, q2, q3 = ql[7 + i], ql[8 + i], ql[9 + i]
            mf = legs.leg_forward(k, q1, q2, q3)  # measured foot centre and Jacobian, base frame
            measured[i] = px + _r(R, mf[0], mf[1], mf[2], 0)
            measured[i + 1] = py + _r(R, mf[0], mf[1], mf[2], 1)
            measured[i + 2] = pz + _r(R, mf[0], mf[1], mf[2], 2) - r_foot
            tx, ty, tz = target[k]
            tz += r_foot
            from_desired = stance_l[k] or not world_swing
            if from_desired:
                lx, ly, lz = _rt(Rd, tx - bx, ty - by, tz - bz)
            else:
                # A swing foot follows its world target from the measured base pose (in flight the base
                # cannot be brought to the desired one): the same leg posture, seen from the desired base.
                lx, ly, lz = _rt(R, tx - px, ty - py, tz - pz)
            a1, a2, a3 = legs.leg_inverse(k, lx, ly, lz)
            df = legs.leg_forward(k, a1, a2, a3)  # at the target
            fx, fy, fz = df[0], df[1], df[2]
            errors[k] = sqrt((fx - lx) ** 2 + (fy - ly) ** 2 + (fz - lz) ** 2)
            joints_des[i], joints_des[i + 1], joints_des[i + 2] = a1, a2, a3
            # Joint velocities: J qdot = R^T xdot_foot - v_base - w x r, in damped least squares; swing
            # legs (swing_world) from the measured base motion and Jacobian.
            tvx, tvy, tvz = target_vel[k]
            if from_desired:
                J = df
                ex, ey, ez = _rt(Rd, tvx, tvy, tvz)
                ex -= vx_b + wy * fz - wz * fy
                ey -= vy_b + wz * fx - wx * fz
                ez -= vz_b + wx * fy - wy * fx
            else:
                J = mf
                ex, ey, ez = _rt(R, tvx, tvy, tvz)
                ex -= mvx + mwy * mf[2] - mwz * mf[1]
                ey -= mvy + mwz * mf[0] - mwx * mf[2]
                ez -= mvz + mwx * mf[1] - mwy * mf[0]
            P = _damped_pinv(J, damping)
            u1, u2, u3 = _mv(P, ex, ey, ez)
            qd_des[i], qd_des[i + 1], qd_des[i + 2] = u1, u2, u3
            if feedforward:
                # Foot acceleration at zero joint acceleration (pinocchio's classical acceleration at the
                # target with a = (a_lin, 0)): a_lin + w x v + w x (w x r) + 2 w x (J qdot) + Jdot qdot.
                gx, gy, gz = legs.leg_drift(k, a1, a2, a3, u1, u2, u3)
                rx, ry, rz = _mv(df[3:], u1, u2, u3)
                cx_, cy_, cz_ = wy * fz - wz * fy, wz * fx - wx * fz, wx * fy - wy * fx  # w x r
                hx, hy, hz = cx_ + 2.0 * rx, cy_ + 2.0 * ry, cz_ + 2.0 * rz
                gx += wy * vz_b - wz * vy_b + wy * hz - wz * hy
                gy += wz * vx_b - wx * vz_b + wz * hx - wx * hz
                gz += wx * vy_b - wy * vx_b + wx * hy - wy * hx
                tax, tay, taz = target_acc[k]
                ex, ey, ez = _rt(Rd, tax, tay, taz)
                ex, ey, ez = ex - ax_b - gx, ey - ay_b - gy, ez - az_b - gz
                if not from_desired:  # (as the world-frame solve with the measured Jacobian did)
                    ex, ey, ez = _rt(R, _r(Rd, ex, ey, ez, 0), _r(Rd, ex, ey, ez, 1), _r(Rd, ex, ey, ez, 2))
                qdd_des[i], qdd_des[i + 1], qdd_des[i + 2] = _mv(P, ex, ey, ez)
                if stance_l[k]:
                    # The planned contact force through the measured Jacobian: tau = J^T R^T f.
                    flx, fly, flz = _rt(R, *force[k])
                    tau_pd[i] -= mf[3] * flx + mf[6] * fly + mf[9] * flz
                    tau_pd[i + 1] -= mf[4] * flx + mf[7] * fly + mf[10] * flz
                    tau_pd[i + 2] -= mf[5] * flx + mf[8] * fly + mf[11] * flz
            kp, kd = (self.kp_stance, self.kd_stance) if stance_l[k] else (self.kp_swing, self.kd_swing)
            for j in range(i, i + 3):
                tau_pd[j] += kp * (joints_des[j] - ql[7 + j]) + kd * (qd_des[j] - vl[6 + j])

        q_des, v_des = self.q_des, self.v_des
        q_des[:3], q_des[3:7], q_des[7:] = (bx, by, bz), quat, joints_des
        v_des[:3], v_des[3:6], v_des[6:] = (vx_b, vy_b, vz_b), (wx, wy, wz), qd_des
        self.last_ik_error = np.array(errors)
        self.feet_measured = np.array(measured).reshape(4, 3)
        tau = np.array(tau_pd)
        if feedforward:
            a_des = np.array([ax_b, ay_b, az_b, 0.0, 0.0, 0.0, *qdd_des])
            tau += pin.rnea(model, self._data, q, v, a_des)[6:]
        peak = float(np.abs(tau).max())  # NaN or inf in any torque makes the peak non-finite
        if not isfinite(peak):
            _raise_non_finite(locals())
        self.peak_torque = max(self.peak_torque, peak)
        limit = robot.torque_limit
        if peak > limit:
            self.saturated_steps += 1
            tau = np.clip(tau, -limit, limit)
        return tau
