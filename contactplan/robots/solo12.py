"""Solo12, the 12-DoF quadruped of the stepping-stone problem: pinocchio model, foot kinematics and IK."""

from __future__ import annotations

import struct
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from math import acos, atan2, cos, pi, sin, sqrt
from pathlib import Path
from typing import Any

import numpy as np

from contactplan.config import at_least, configure, one_of, positive, require
from contactplan.geometry import unit_quat_matrix
from contactplan.registry import ROBOTS
from contactplan.robots.assets import example_robot_data_share, solo12_urdf

FEET = ("FL", "FR", "HL", "HR")
"""Foot order of every (4, ...) array: front left, front right, hind left, hind right."""
FOOT_LINKS = tuple(f"{foot}_FOOT" for foot in FEET)
"""URDF links (and pinocchio frames) of the feet; each frame origin is the centre of the foot sphere."""
LEG_JOINTS = ("HAA", "HFE", "KFE")
"""Joints of one leg, hip to knee: hip abduction/adduction (x axis), hip and knee flexion (y axis)."""

IK_METHODS = ("closed_form", "newton")
"""``robot.ik_method`` values: the closed-form leg solution, or damped Newton iterations (the former IK)."""

_PACKAGE_PREFIX = "package://"
_TWO_PI = 2.0 * pi
_IK_MAX_STEP_RAD = 0.5  # largest joint change of one damped Newton step


def _srdf_path() -> Path:
    return (
        example_robot_data_share()
        / "example-robot-data"
        / "robots"
        / "solo_description"
        / "srdf"
        / "solo.srdf"
    )


def _read_srdf_state(path: Path, state: str) -> tuple[np.ndarray | None, dict[str, float]]:
    """Root pose (7,) or None and the joint values (rad) of one ``group_state`` of an SRDF."""
    root = ET.parse(path).getroot()
    names = []
    for group_state in root.iter("group_state"):
        names.append(group_state.get("name"))
        if group_state.get("name") != state:
            continue
        base, joints = None, {}
        for joint in group_state.iter("joint"):
            values = [float(x) for x in joint.get("value", "").split()]
            if len(values) == 7:
                base = np.array(values)
            elif len(values) == 1:
                joints[joint.get("name")] = values[0]
        return base, joints
    raise ValueError(f"robot.standing_state '{state}' is not a group_state of {path}; available: {names}")


def _stl_vertices(path: Path) -> np.ndarray:
    """(V, 3) vertices of a binary or ASCII STL file, in the file's units."""
    data = path.read_bytes()
    if len(data) >= 84:
        n = struct.unpack("<I", data[80:84])[0]
        if len(data) == 84 + 50 * n:
            facets = np.frombuffer(
                data[84:], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
            )
            return facets["v"].reshape(-1, 3).astype(float)
    words = data.decode("ascii", errors="replace").split()
    verts = [words[i + 1 : i + 4] for i, w in enumerate(words) if w == "vertex"]
    if not verts:
        raise ValueError(f"{path} is not an STL file with vertices")
    return np.array(verts, dtype=float)


def _resolve_package(uri: str) -> Path:
    if uri.startswith(_PACKAGE_PREFIX):
        return example_robot_data_share() / uri[len(_PACKAGE_PREFIX) :]
    return Path(uri)


def _foot_radius_from_urdf(tree: ET.ElementTree) -> float:
    """Distance (m) from a foot frame down to the lowest point of its collision geometry.

    A ``<sphere>`` gives its radius (minus the z offset of its origin); a mesh gives minus the smallest z of
    its vertices (the Solo12 foot mesh is a rounded shell of radius 0.016 m centred on the frame).
    """
    radii = []
    for link in tree.getroot().iter("link"):
        if link.get("name") not in FOOT_LINKS:
            continue
        for collision in link.iter("collision"):
            origin = collision.find("origin")
            z0 = float(origin.get("xyz", "0 0 0").split()[2]) if origin is not None else 0.0
            geometry = collision.find("geometry")
            sphere = geometry.find("sphere") if geometry is not None else None
            mesh = geometry.find("mesh") if geometry is not None else None
            if sphere is not None:
                radii.append(float(sphere.get("radius")) - z0)
            elif mesh is not None:
                scale = [float(s) for s in mesh.get("scale", "1 1 1").split()]
                verts = _stl_vertices(_resolve_package(mesh.get("filename")))
                radii.append(-(verts[:, 2] * scale[2] + z0).min())
    if len(radii) != len(FOOT_LINKS) or min(radii) <= 0:
        raise ValueError(f"could not read a foot radius from the collision geometry of {FOOT_LINKS}")
    return float(np.mean(radii))


class LegKinematics:
    """Closed-form kinematics of Solo12's four 3-DoF legs in the base frame, all legs at once.

    Each leg is HAA (about the base x axis, at ``hip``), HFE and KFE (both about y) with only lateral (y)
    offsets between them and links of ``l1`` (thigh) and ``l2`` (shank) along −z: the foot sphere centre in
    the base frame is ``hip + Rx(q1) (x', d, z')`` with the planar ``x' = −l1 sin q2 − l2 sin(q2 + q3)``,
    ``z' = −l1 cos q2 − l2 cos(q2 + q3)`` and ``d`` the sum of the lateral offsets. The constants are read
    from the pinocchio model, which must have this structure (checked). Arrays are (4, ...) in ``FEET``
    order, joints (4, 3) as (HAA, HFE, KFE), lengths in m, angles in rad.

    Attributes:
        hip: (4, 3) HAA joint origins in the base frame, m.
        lateral: (4,) d, m (+ for left legs).
        l1, l2: (4,) thigh and shank lengths, m.
        knee_sign: (4,) sign of the knee angle of the standing posture's branch (front −, hind +).
    """

    def __init__(self, model: Any, joint_ids: Sequence[int], foot_frames: Sequence[int], knee_sign) -> None:
        hip, lateral, l1, l2 = [], [], [], []
        for leg, fid in enumerate(foot_frames):
            haa, hfe, kfe = joint_ids[3 * leg : 3 * leg + 3]
            kinds = tuple(model.joints[j].shortname() for j in (haa, hfe, kfe))
            frame = model.frames[fid]
            places = [model.jointPlacements[j] for j in (haa, hfe, kfe)] + [frame.placement]
            t_hfe, t_kfe, t_foot = (np.asarray(pl.translation) for pl in places[1:])
            ok = (
                kinds == ("JointModelRX", "JointModelRY", "JointModelRY")
                and int(frame.parentJoint) == kfe
                and all(np.allclose(pl.rotation, np.eye(3)) for pl in places)
                and np.allclose([t_hfe[0], t_hfe[2], t_kfe[0], t_foot[0]], 0.0)
            )
            if not ok:
                raise ValueError("the Solo12 model's legs are not HAA(x)-HFE(y)-KFE(y) chains with y offsets")
            hip.append(np.asarray(places[0].translation))
            lateral.append(t_hfe[1] + t_kfe[1] + t_foot[1])
            l1.append(-t_kfe[2])
            l2.append(-t_foot[2])
        self.hip = np.array(hip)
        self.lateral, self.l1, self.l2 = np.array(lateral), np.array(l1), np.array(l2)
        self.knee_sign = np.where(np.asarray(knee_sign, dtype=float) < 0, -1.0, 1.0)

        self._hip = [tuple(float(x) for x in h) for h in self.hip]
        self._consts = [
            (float(self.lateral[k]), float(self.l1[k]), float(self.l2[k]), float(self.knee_sign[k]))
            for k in range(4)
        ]

    # Scalar code, one leg per call: a controller runs these 1000 times a second, and on 3-vectors plain
    # floats are several times faster than NumPy (whose per-call overhead dominates such small arrays).
    def leg_forward(self, k: int, q1: float, q2: float, q3: float) -> tuple[float, ...]:
        """Foot centre (x, y, z) and Jacobian J (row-major, 9 entries) of leg k, base frame: a 12-tuple."""
        d, l1, l2, _ = self._consts[k]
        hx, hy, hz = self._hip[k]
        c1, s1 = cos(q1), sin(q1)
        s23, c23 = sin(q2 + q3), cos(q2 + q3)
        x = -l1 * sin(q2) - l2 * s23
        z = -l1 * cos(q2) - l2 * c23
        return (
            hx + x,
            hy + d * c1 - z * s1,
            hz + d * s1 + z * c1,
            0.0,
            z,
            -l2 * c23,
            -d * s1 - z * c1,
            x * s1,
            -l2 * s23 * s1,
            d * c1 - z * s1,
            -x * c1,
            l2 * s23 * c1,
        )

    def leg_drift(
        self, k: int, q1: float, q2: float, q3: float, w1: float, w2: float, w3: float
    ) -> tuple[float, float, float]:
        """J̇ q̇ of leg k (base frame, m/s²): the foot's acceleration relative to the base at zero q̈."""
        d, l1, l2, _ = self._consts[k]
        c1, s1 = cos(q1), sin(q1)
        s23, c23 = sin(q2 + q3), cos(q2 + q3)
        x = -l1 * sin(q2) - l2 * s23
        z = -l1 * cos(q2) - l2 * c23
        w23 = w2 + w3
        # the planar velocity and its derivative at q̈ = 0, then through Rx(q1)
        xd = z * w2 - l2 * c23 * w3
        zd = -x * w2 + l2 * s23 * w3
        xdd = zd * w2 + l2 * s23 * w23 * w3
        zdd = -xd * w2 + l2 * c23 * w23 * w3
        w11 = w1 * w1
        return (
            xdd,
            -d * c1 * w11 - zdd * s1 - 2.0 * zd * c1 * w1 + z * s1 * w11,
            -d * s1 * w11 + zdd * c1 - 2.0 * zd * s1 * w1 - z * c1 * w11,
        )

    def leg_inverse(self, k: int, x: float, y: float, z: float) -> tuple[float, float, float]:
        """Joint angles (q1, q2, q3) of leg k that put its foot centre at (x, y, z), base frame.

        The knee keeps the branch of ``knee_sign``; an unreachable target gets the nearest posture (the leg
        stretched towards it, or the foot on the HAA circle of radius ``lateral``).
        """
        d, l1, l2, sign = self._consts[k]
        hx, hy, hz = self._hip[k]
        px, py, pz = x - hx, y - hy, z - hz
        zp = -sqrt(max(py * py + pz * pz - d * d, 0.0))
        q1 = atan2(pz, py) - atan2(zp, d)
        c3 = (px * px + zp * zp - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        q3 = sign * acos(min(max(c3, -1.0), 1.0))
        q2 = atan2(-px, -zp) - atan2(l2 * sin(q3), l1 + l2 * cos(q3))
        return (q1 + pi) % _TWO_PI - pi, (q2 + pi) % _TWO_PI - pi, q3

    # Whole-robot (4, ...) arrays, for code outside a control loop.
    def forward(self, joints: np.ndarray, joint_velocities: np.ndarray | None = None):
        """Foot centres (4, 3), Jacobians (4, 3, 3) and, given joint velocities, the drift J̇ q̇ (4, 3).

        Args:
            joints: (4, 3) leg joint angles, rad.
            joint_velocities: (4, 3) rad/s, or None.

        Returns:
            (feet, jac) or (feet, jac, drift), all in the base frame (m, m/rad, m/s²): the foot centre's
            velocity relative to the base is ``jac @ qdot`` and its acceleration ``jac @ qddot + drift``.
        """
        joints = np.asarray(joints, dtype=float).reshape(4, 3).tolist()
        out = np.array([self.leg_forward(k, *joints[k]) for k in range(4)])
        feet, jac = out[:, :3], out[:, 3:].reshape(4, 3, 3)
        if joint_velocities is None:
            return feet, jac
        w = np.asarray(joint_velocities, dtype=float).reshape(4, 3).tolist()
        drift = np.array([self.leg_drift(k, *joints[k], *w[k]) for k in range(4)])
        return feet, jac, drift

    def inverse(self, targets: np.ndarray) -> np.ndarray:
        """(4, 3) joint angles that put each foot centre at ``targets`` (4, 3, base frame, m); see
        :meth:`leg_inverse`."""
        t = np.asarray(targets, dtype=float).reshape(4, 3).tolist()
        return np.array([self.leg_inverse(k, *t[k]) for k in range(4)])


@dataclass(frozen=True, kw_only=True)
class Solo12Config:
    """Parameters of :class:`Solo12` (``robot=solo12``); see its Args."""

    name: str = "solo12"
    torque_limit: float = 10.0  # N.m per joint (the URDF's 1000 N.m are placeholders)
    joint_velocity_limit: float = 30.0  # rad/s, checked by controllers
    foot_radius: float | None = None  # m; None reads it from the foot collision geometry (0.016 m)
    standing_state: str = "standing"  # SRDF group_state: standing (HAA +-0.1 rad) or straight_standing
    ik_method: str = "closed_form"  # closed_form (exact, per leg) | newton (damped Newton iterations)
    ik_tolerance: float = 1e-5  # m, newton: foot IK stops below this error
    ik_max_iters: int = 30  # newton: damped Newton iterations per IK call
    ik_damping: float = 1e-6  # m^2, newton: Levenberg-Marquardt damping

    def __post_init__(self) -> None:
        positive(self, "torque_limit", "joint_velocity_limit", "ik_tolerance", "ik_damping")
        at_least(self, 1, "ik_max_iters")
        one_of(self, "ik_method", IK_METHODS)
        radius = self.foot_radius
        require(radius is None or radius > 0, "foot_radius", f"must be > 0 (m) or null, got {radius!r}")


@ROBOTS.register("solo12", config=Solo12Config)
class Solo12:
    """Solo12 (ODRI open quadruped, ``example-robot-data`` model) loaded with pinocchio.

    Conventions (pinocchio free flyer): ``q`` (19,) = [x, y, z, qx, qy, qz, qw, 12 joint angles] with the
    base position in the world frame (m) and the base orientation as a unit quaternion (scalar last);
    ``v`` (18,) = [base linear velocity (m/s), base angular velocity (rad/s), both in the BASE frame,
    12 joint velocities (rad/s)]. Joints are in pinocchio's order ``joint_names``: FL, FR, HL, HR legs,
    each HAA, HFE, KFE. World frame: z up, the floor at z = 0.

    A foot is a sphere of radius ``foot_radius`` centred on its ``<leg>_FOOT`` frame. The plan's foot
    positions are *contact points*: the sphere centre minus ``foot_radius`` along the world z axis, i.e.
    the point where the foot touches a horizontal surface. All (4, ...) arrays follow ``FEET``.

    The ``example-robot-data`` URDF weighs 2.500 kg (the sum of its link masses); its joint limits
    (+-10 rad, 1000 N.m, 1000 rad/s) are placeholders, so torque and velocity limits are set here.

    Args:
        torque_limit: largest joint torque, N.m (the reference controller clipped at 10).
        joint_velocity_limit: largest joint speed, rad/s (checked by controllers, not enforced by the sims).
        foot_radius: radius of the foot sphere, m; None reads it from the feet's URDF collision geometry
            (a sphere's radius, or the depth of a mesh below the foot frame: 0.016 m for Solo12).
        standing_state: the SRDF ``group_state`` used as standing posture ("standing": HAA +-0.1 rad;
            "straight_standing": HAA 0, feet exactly on the (0.19, 0.147) m stone grid).
        ik_method: "closed_form" (default): the exact per-leg solution of :class:`LegKinematics`, the knee
            on the standing posture's branch; "newton": damped Newton iterations from the previous answer
            (the former IK, kept for comparison).
        ik_tolerance: newton: IK stops once every foot is this close to its target, m.
        ik_max_iters: newton: damped Newton iterations of one IK call.
        ik_damping: newton: Levenberg-Marquardt damping of the IK step, m^2.

    Attributes:
        model: the pinocchio model (free-flyer root, nq = 19, nv = 18).
        data: a pinocchio data of ``model`` owned by this object (``new_data()`` makes others).
        mass: total mass, kg.
        foot_frame_ids: the 4 pinocchio frame ids of ``FOOT_LINKS``.
        legs: the closed-form leg kinematics (:class:`LegKinematics`).
        joint_names: the 12 actuated joints in pinocchio order.
        q_standing: (19,) the SRDF standing configuration (base at the SRDF height).
        last_ik_error: (4,) foot errors of the last ``inverse_kinematics`` call, m.
    """

    FEET = FEET
    FOOT_LINKS = FOOT_LINKS
    nq = 19
    nv = 18
    n_joints = 12

    def __init__(self, cfg: Solo12Config | None = None, **params: Any) -> None:
        cfg = configure(Solo12Config, cfg, params)
        self.cfg = cfg
        import pinocchio as pin

        self.urdf_path = solo12_urdf()
        self._urdf_tree = ET.parse(self.urdf_path)
        self.model = pin.buildModelFromUrdf(str(self.urdf_path), pin.JointModelFreeFlyer())
        if self.model.nq != self.nq or self.model.nv != self.nv:
            raise ValueError(f"unexpected Solo12 model: nq={self.model.nq}, nv={self.model.nv}")
        self.data = self.model.createData()
        self.mass = float(pin.computeTotalMass(self.model))
        self.joint_names = tuple(self.model.names[j] for j in range(2, self.model.njoints))
        expected = tuple(f"{foot}_{joint}" for foot in FEET for joint in LEG_JOINTS)
        if self.joint_names != expected:
            raise ValueError(f"unexpected Solo12 joint order {self.joint_names}, expected {expected}")
        self.foot_frame_ids = tuple(int(self.model.getFrameId(name)) for name in FOOT_LINKS)
        if any(fid >= self.model.nframes for fid in self.foot_frame_ids):
            raise ValueError(f"the Solo12 URDF lacks one of the foot frames {FOOT_LINKS}")

        self.torque_limit = cfg.torque_limit
        self.joint_velocity_limit = cfg.joint_velocity_limit
        self.foot_radius = (
            cfg.foot_radius if cfg.foot_radius is not None else _foot_radius_from_urdf(self._urdf_tree)
        )
        self.ik_tolerance, self.ik_max_iters, self.ik_damping = (
            cfg.ik_tolerance,
            cfg.ik_max_iters,
            cfg.ik_damping,
        )

        self.standing_state = cfg.standing_state
        base, joints = _read_srdf_state(_srdf_path(), cfg.standing_state)
        self.q_standing = np.array(pin.neutral(self.model))
        if base is not None:
            self.q_standing[:7] = base
        for name, value in joints.items():
            if name in self.joint_names:
                self.q_standing[7 + self.joint_names.index(name)] = value
        self._last_ik = self.q_standing[7:].copy()  # warm start of inverse_kinematics
        self.last_ik_error = np.zeros(4)  # (4,) m, foot errors of the last inverse_kinematics call
        self._pin = pin
        self._lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._ez = np.array([0.0, 0.0, 1.0])
        self._ik_eye = self.ik_damping * np.eye(3)[None]
        self.ik_method = cfg.ik_method
        joint_ids = [int(self.model.getJointId(name)) for name in self.joint_names]
        self.legs = LegKinematics(self.model, joint_ids, self.foot_frame_ids, self.q_standing[9::3])

    # ------------------------------------------------------------------ helpers
    def new_data(self) -> Any:
        """A fresh pinocchio data of ``model`` (one per thread or per controller)."""
        return self.model.createData()

    def _check_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be a finite ({self.nq},) configuration, got shape {q.shape}")
        return q

    def _feet_centres(self, data: Any) -> np.ndarray:
        return np.array([data.oMf[fid].translation for fid in self.foot_frame_ids])

    # ------------------------------------------------------------------ kinematics
    def standing_configuration(
        self, base_xy: Sequence[float] = (0.0, 0.0), ground_z: float = 0.0
    ) -> np.ndarray:
        """The SRDF standing posture with level base, placed so that the feet touch z = ``ground_z``.

        Args:
            base_xy: (2,) world xy of the base frame, m.
            ground_z: height of the ground under the feet, m.

        Returns:
            (19,) configuration; every foot contact point lies at z = ``ground_z``.
        """
        xy = np.asarray(base_xy, dtype=float)
        if xy.shape != (2,) or not np.all(np.isfinite(xy)) or not np.isfinite(ground_z):
            raise ValueError(
                f"base_xy must be finite (2,) and ground_z finite, got {base_xy!r}, {ground_z!r}"
            )
        q = self.q_standing.copy()
        q[:2] = xy
        q[2] = 0.0
        q[3:7] = (0.0, 0.0, 0.0, 1.0)
        feet = self.foot_positions(q)
        q[2] = ground_z - feet[:, 2].mean()
        return q

    def foot_positions(self, q: np.ndarray, data: Any | None = None) -> np.ndarray:
        """Foot contact points: the foot sphere centres minus ``foot_radius`` along world z.

        Args:
            q: (19,) configuration.
            data: optional pinocchio data to use (default: ``self.data``).

        Returns:
            (4, 3) world positions, m, in ``FEET`` order.
        """
        data = self.data if data is None else data
        self._pin.framesForwardKinematics(self.model, data, self._check_q(q))
        return self._feet_centres(data) - self.foot_radius * self._ez

    def com(self, q: np.ndarray) -> np.ndarray:
        """(3,) world position of the centre of mass, m."""
        return np.array(self._pin.centerOfMass(self.model, self.data, self._check_q(q)))

    def foot_jacobians(self, q: np.ndarray, data: Any | None = None) -> np.ndarray:
        """Translational Jacobians of the foot sphere centres.

        Args:
            q: (19,) configuration.
            data: optional pinocchio data to use (default: ``self.data``).

        Returns:
            (4, 3, 18): world-frame linear velocity (m/s) of each foot centre per unit of pinocchio's
            ``v`` (base columns act on the base-frame velocities). Its transpose maps a world force (N) at
            the foot to generalised forces.
        """
        pin = self._pin
        data = self.data if data is None else data
        pin.computeJointJacobians(self.model, data, self._check_q(q))
        pin.updateFramePlacements(self.model, data)
        return np.array(
            [pin.getFrameJacobian(self.model, data, fid, self._lwa)[:3] for fid in self.foot_frame_ids]
        )

    def inverse_kinematics(
        self,
        base_pose: np.ndarray,
        feet: np.ndarray,
        *,
        q0: np.ndarray | None = None,
        return_error: bool = False,
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Joint angles that put each foot contact point at its target for a given base pose.

        ``ik_method = "closed_form"``: the exact solution of each leg (:meth:`LegKinematics.inverse`),
        front knees back and hind knees forward as in the standing posture; an unreachable target gets the
        leg stretched towards it. ``"newton"``: per-leg damped Newton (Levenberg-Marquardt) on the four
        independent 3x3 leg problems at once, started from ``q0`` or else from the previous call's answer
        (the standing posture at first). No joint limits apply (the URDF's are placeholders).

        Args:
            base_pose: (7,) [x, y, z, qx, qy, qz, qw] of the base in the world (m; unit quaternion).
            feet: (4, 3) target contact points in the world frame, m.
            q0: optional (12,) starting joint angles of the Newton iterations, rad (closed form: unused).
            return_error: also return the error report.

        Returns:
            joints (12,) rad; with ``return_error`` a tuple (joints, error) where error (4,) is the remaining
            distance (m) of each foot contact point to its target (above ``ik_tolerance``: out of reach).
            The error of the last call is also kept in ``last_ik_error``.
        """
        pin = self._pin
        pose = np.asarray(base_pose, dtype=float)
        targets = np.asarray(feet, dtype=float)
        if pose.shape != (7,) or not np.all(np.isfinite(pose)) or np.linalg.norm(pose[3:]) < 1e-9:
            raise ValueError(f"base_pose must be a finite (7,) [x, y, z, qx, qy, qz, qw], got {base_pose!r}")
        if targets.shape != (4, 3) or not np.all(np.isfinite(targets)):
            raise ValueError(f"feet must be finite (4, 3) world positions (m), got shape {targets.shape}")
        q = np.empty(self.nq)
        q[:3] = pose[:3]
        q[3:7] = pose[3:] / np.linalg.norm(pose[3:])
        if q0 is None:
            q[7:] = self._last_ik
        else:
            start = np.asarray(q0, dtype=float)
            if start.shape != (12,) or not np.all(np.isfinite(start)):
                raise ValueError(f"q0 must be finite (12,) joint angles (rad), got shape {start.shape}")
            q[7:] = start
        targets = targets + self.foot_radius * self._ez
        if self.ik_method == "closed_form":
            rot = unit_quat_matrix(q[3:7])
            local = (targets - q[:3]) @ rot  # base frame
            joints = self.legs.inverse(local)
            feet, _ = self.legs.forward(joints)
            err = np.linalg.norm(feet - local, axis=1)
            self._last_ik = joints.reshape(12)
            self.last_ik_error = err
            return (self._last_ik.copy(), err) if return_error else self._last_ik.copy()
        data, model, lwa, frames = self.data, self.model, self._lwa, self.foot_frame_ids
        tol2 = self.ik_tolerance**2
        for it in range(self.ik_max_iters + 1):
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            e = targets - np.array([data.oMf[fid].translation for fid in frames])
            err2 = np.einsum("ij,ij->i", e, e)
            if err2.max() <= tol2 or it == self.ik_max_iters:
                break
            jac = np.array(
                [
                    pin.getFrameJacobian(model, data, fid, lwa)[:3, 6 + 3 * k : 9 + 3 * k]
                    for k, fid in enumerate(frames)
                ]
            )  # (4, 3, 3): each foot against its own leg's joints
            jt = np.swapaxes(jac, 1, 2)
            dq = np.linalg.solve(jt @ jac + self._ik_eye, jt @ e[:, :, None]).reshape(12)
            largest = np.abs(dq).max()
            if largest > _IK_MAX_STEP_RAD:
                dq *= _IK_MAX_STEP_RAD / largest
            q[7:] += dq
        err = np.sqrt(err2)
        self._last_ik = q[7:].copy()
        self.last_ik_error = err
        return (q[7:].copy(), err) if return_error else q[7:].copy()

    def set_ik_start(self, joints: np.ndarray) -> None:
        """Set the (12,) joint angles (rad) from which the next ``inverse_kinematics`` call starts."""
        joints = np.asarray(joints, dtype=float)
        if joints.shape != (12,) or not np.all(np.isfinite(joints)):
            raise ValueError(f"joints must be finite (12,) joint angles (rad), got shape {joints.shape}")
        self._last_ik = joints.copy()

    # ------------------------------------------------------------------ simulator support
    def simulation_urdf(self) -> str:
        """The URDF text that the simulators load.

        Differences from the shipped file: each foot's collision geometry is a ``<sphere>`` of
        ``foot_radius`` on the foot frame (the contact model of the plan), ``package://`` mesh URIs are
        absolute paths, and PyBullet's ``<contact>`` blocks (restitution 0.5) are removed: the simulators
        set friction and restitution themselves.
        """
        root = ET.fromstring(ET.tostring(self._urdf_tree.getroot()))
        for link in root.iter("link"):
            for contact in link.findall("contact"):
                link.remove(contact)
            if link.get("name") in FOOT_LINKS:
                for collision in link.findall("collision"):
                    link.remove(collision)
                collision = ET.SubElement(link, "collision")
                ET.SubElement(collision, "origin", {"xyz": "0 0 0", "rpy": "0 0 0"})
                geometry = ET.SubElement(collision, "geometry")
                ET.SubElement(geometry, "sphere", {"radius": repr(self.foot_radius)})
        for mesh in root.iter("mesh"):
            mesh.set("filename", str(_resolve_package(mesh.get("filename", "")).resolve()))
        return ET.tostring(root, encoding="unicode")
