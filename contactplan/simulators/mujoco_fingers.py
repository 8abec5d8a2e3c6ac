"""Two FingerPro fingers and a cube on the ground in MuJoCo (both URDFs merged and rebuilt with MjSpec)."""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from contactplan.config import at_least, configure, one_of, positive, require
from contactplan.geometry import unit_quat_matrix
from contactplan.registry import SIMULATORS
from contactplan.robots.two_fingers import JOINT_NAMES
from contactplan.simulators.finger_scene import (
    CubeScene,
    FingerContact,
    FingerSceneState,
    check_finger_torque,
    check_reset,
    finger_urdf_text,
)
from contactplan.simulators.mujoco_sim import _import_mujoco
from contactplan.simulators.offscreen import OFFSCREEN_SIZE, MuJoCoOffscreen

if TYPE_CHECKING:
    from contactplan.robots.two_fingers import TwoFingerPlatform

log = logging.getLogger(__name__)

_PREFIXES = ("f0_", "f1_")
# Collision bitmasks: a geom pair collides when (contype1 & conaffinity2) or (contype2 & conaffinity1).
# Each finger collides with the cube, the ground and the other finger, never with itself.
_SCENE_BIT, _FINGER_BITS = 1, (2, 4)


def _rpy(rot: np.ndarray) -> str:
    from scipy.spatial.transform import Rotation

    return " ".join(repr(float(a)) for a in Rotation.from_matrix(rot).as_euler("xyz"))


def two_finger_urdf(robot: TwoFingerPlatform) -> str:
    """One URDF holding both fingers (links ``f0_*`` and ``f1_*``) fixed to a massless ``platform`` link at
    the world placements of ``robot.root_placements``."""
    root = ET.Element("robot", name="two_fingerpro")
    platform = ET.SubElement(root, "link", name="platform")
    inertial = ET.SubElement(platform, "inertial")
    ET.SubElement(inertial, "mass", value="0")
    ET.SubElement(inertial, "inertia", ixx="0", ixy="0", ixz="0", iyy="0", iyz="0", izz="0")
    for prefix, placement in zip(_PREFIXES, robot.root_placements, strict=True):
        finger = ET.fromstring(finger_urdf_text(prefix=prefix))
        for child in list(finger):
            if child.tag in ("link", "joint"):
                root.append(child)
        joint = ET.SubElement(root, "joint", name=f"{prefix}mount", type="fixed")
        ET.SubElement(joint, "parent", link="platform")
        ET.SubElement(joint, "child", link=f"{prefix}base_link")
        xyz = " ".join(repr(float(v)) for v in placement[:3, 3])
        ET.SubElement(joint, "origin", xyz=xyz, rpy=_rpy(placement[:3, :3]))
    return ET.tostring(root, encoding="unicode")


@dataclass(frozen=True, kw_only=True)
class MuJoCoFingersConfig:
    """Parameters of :class:`MuJoCoFingers` (``simulator=mujoco_fingers``)."""

    name: str = "mujoco_fingers"
    dt: float = 1e-3  # s, 1 kHz
    torque_limit: float = 5.0  # N.m, joint torques are clipped to +- this
    solref: tuple[float, float] = (0.005, 1.0)  # contact time constant (s, >= 2 dt) and damping ratio
    integrator: str = "implicitfast"  # euler | implicitfast | implicit | rk4
    cone: str = "elliptic"  # pyramidal | elliptic
    impratio: float = 10.0  # frictional-to-normal constraint impedance ratio (> 1: less creep)
    joint_damping: float = 0.0  # N.m.s/rad, viscous damping of each finger joint (the URDF has none)
    noslip_iterations: int = 0  # iterations of MuJoCo's no-slip solver after the main one (0: off)

    def __post_init__(self) -> None:
        positive(self, "dt", "torque_limit", "impratio")
        at_least(self, 0, "noslip_iterations")
        require(self.joint_damping >= 0, "joint_damping", f"must be >= 0, got {self.joint_damping}")
        ref = tuple(self.solref)
        ok = len(ref) == 2 and all(np.isfinite(ref)) and ref[0] >= 2 * self.dt and ref[1] > 0
        require(ok, "solref", f"must be [time constant >= 2 dt (s), damping ratio > 0], got {list(ref)}")
        one_of(self, "integrator", ("euler", "implicitfast", "implicit", "rk4"))
        one_of(self, "cone", ("pyramidal", "elliptic"))


@SIMULATORS.register("mujoco_fingers", config=MuJoCoFingersConfig)
class MuJoCoFingers(MuJoCoOffscreen):
    """MuJoCo physics of the two-finger platform: a ground plane, a box with a free joint, two FingerPro.

    Both fingers come from ``finger_urdf_text`` (tip collision: a 1 cm sphere), merged into one URDF at the
    placements of ``TwoFingerPlatform.root_placements`` and compiled with ``mujoco.MjSpec``; one motor per
    joint (control = torque, N.m). MuJoCo takes the larger friction coefficient of the two geoms of a
    contact, so the cube has sliding friction 0, the tip ``scene.mu``, the ground ``scene.mu_env`` and the
    other links ``scene.mu_links``; contacts are condim 3 (no torsional friction), cones elliptic.

    Args:
        dt: time step, s (1e-3: 1 kHz).
        torque_limit: joint torques are clipped to +- this, N.m.
        solref: contact (time constant s, damping ratio); the time constant must be >= 2 dt.
        integrator: "euler", "implicitfast", "implicit" or "rk4".
        cone: friction cone, "pyramidal" or "elliptic".
        impratio: ratio of frictional to normal constraint impedance.
        joint_damping: viscous damping of each joint, N.m.s/rad.
        noslip_iterations: iterations of MuJoCo's no-slip solver (removes the creep of soft friction).
    """

    def __init__(self, cfg: MuJoCoFingersConfig | None = None, **params: Any) -> None:
        cfg = configure(MuJoCoFingersConfig, cfg, params)
        self.cfg = cfg
        self.dt, self.torque_limit = cfg.dt, cfg.torque_limit
        self.time = 0.0
        self.robot: TwoFingerPlatform | None = None
        self.model: Any = None
        self.data: Any = None
        self._renderers: dict[tuple[int, int], Any] = {}
        self._render_failed = False

    # ------------------------------------------------------------------ scene
    def _build_spec(self, robot: TwoFingerPlatform, scene: CubeScene) -> Any:
        mj = self._mj
        urdf = two_finger_urdf(robot)
        compiler = '<mujoco><compiler strippath="false" discardvisual="false" fusestatic="false"/></mujoco>'
        head, sep, tail = urdf.partition(">")
        spec = mj.MjSpec.from_string(head + sep + compiler + tail)
        spec.option.timestep = self.dt
        spec.option.integrator = getattr(mj.mjtIntegrator, f"mjINT_{self.cfg.integrator.upper()}")
        spec.option.cone = getattr(mj.mjtCone, f"mjCONE_{self.cfg.cone.upper()}")
        spec.option.impratio = self.cfg.impratio
        spec.option.noslip_iterations = int(self.cfg.noslip_iterations)
        spec.visual.global_.offwidth, spec.visual.global_.offheight = OFFSCREEN_SIZE
        solref = list(self.cfg.solref)
        for geom in spec.geoms:
            if not (geom.contype or geom.conaffinity):
                continue  # a visual geom
            body = geom.parent.name
            i = 0 if body.startswith(_PREFIXES[0]) else 1
            geom.contype = _FINGER_BITS[i]
            geom.conaffinity = _SCENE_BIT | _FINGER_BITS[1 - i]
            tip = body == f"{_PREFIXES[i]}finger_tip_link"
            geom.friction = [scene.mu if tip else scene.mu_links, 0.0, 0.0]
            geom.solref = solref
            geom.condim = 3
        for prefix in _PREFIXES:
            for name in JOINT_NAMES:
                joint = spec.joint(prefix + name)
                joint.damping = [self.cfg.joint_damping, 0.0, 0.0]  # MuJoCo 4: (3,) coefficients
                joint.armature = 0.0
                act = spec.add_actuator(
                    name=prefix + name, target=prefix + name, trntype=mj.mjtTrn.mjTRN_JOINT
                )
                act.ctrllimited = mj.mjtLimited.mjLIMITED_TRUE
                act.ctrlrange = [-self.torque_limit, self.torque_limit]
        world = spec.worldbody
        world.add_light(pos=[0.0, 0.0, 2.0], dir=[0.0, 0.0, -1.0], type=mj.mjtLightType.mjLIGHT_DIRECTIONAL)
        all_bits = _SCENE_BIT | _FINGER_BITS[0] | _FINGER_BITS[1]
        world.add_geom(
            name="ground",
            type=mj.mjtGeom.mjGEOM_PLANE,
            size=[0.0, 0.0, 0.05],
            rgba=[0.85, 0.85, 0.8, 1.0],
            contype=_SCENE_BIT,
            conaffinity=all_bits,
            friction=[scene.mu_env, 0.0, 0.0],
            solref=solref,
            condim=3,
        )
        half = np.asarray(scene.size, dtype=float) / 2
        cube = world.add_body(name="cube", pos=[0.0, 0.0, float(half[2])])
        cube.add_freejoint(name="cube_root")
        cube.add_geom(
            name="cube",
            type=mj.mjtGeom.mjGEOM_BOX,
            size=half.tolist(),
            rgba=[0.2, 0.5, 0.9, 1.0],
            mass=scene.mass,
            contype=_SCENE_BIT,
            conaffinity=all_bits,
            friction=[0.0, 0.0, 0.0],
            solref=solref,
            condim=3,
        )
        return spec

    def load(self, robot: TwoFingerPlatform, scene: CubeScene) -> None:
        """Build and compile the scene (see ``FingerSimulator.load``); a second call replaces the first."""
        self._mj = mj = _import_mujoco()
        self.close()
        self.robot, self.scene = robot, scene
        self.model = m = self._build_spec(robot, scene).compile()
        self.data = mj.MjData(m)
        self._qadr = np.array([[m.joint(p + n).qposadr[0] for n in JOINT_NAMES] for p in _PREFIXES])
        self._vadr = np.array([[m.joint(p + n).dofadr[0] for n in JOINT_NAMES] for p in _PREFIXES])
        self._act = np.array([[m.actuator(p + n).id for n in JOINT_NAMES] for p in _PREFIXES])
        root = m.joint("cube_root")
        self._cube_q, self._cube_v = int(root.qposadr[0]), int(root.dofadr[0])
        self._cube_geom, self._ground_geom = m.geom("cube").id, m.geom("ground").id
        self._cube_body = m.body("cube").id
        self._body_link: dict[int, tuple[int, str]] = {}
        for b in range(1, m.nbody):
            name = m.body(b).name
            for i, prefix in enumerate(_PREFIXES):
                if name.startswith(prefix):
                    self._body_link[b] = (i, name[len(prefix) :])
        self._force = np.zeros(6)
        self.reset(robot.q_nominal, np.array([0.0, 0.0, half_z(scene), 0.0, 0.0, 0.0, 1.0]))

    def _require(self) -> Any:
        if self.model is None or self.robot is None:
            raise RuntimeError("MuJoCoFingers: call load() first")
        return self.data

    # ------------------------------------------------------------------ state
    def reset(self, q: np.ndarray, object_pose: np.ndarray) -> None:
        """Fingers at (2, 3) joint positions, the cube at a (7,) pose, everything at rest; time to 0."""
        d = self._require()
        q, pose = check_reset(q, object_pose)
        self._mj.mj_resetData(self.model, d)
        d.qpos[self._qadr] = q
        c = self._cube_q
        d.qpos[c : c + 3] = pose[:3]
        d.qpos[c + 3 : c + 7] = (pose[6], pose[3], pose[4], pose[5])
        self._mj.mj_forward(self.model, d)
        self.time = 0.0

    def state(self) -> FingerSceneState:
        """Joint positions and velocities (2, 3) and the cube's pose and world-frame twist."""
        d = self._require()
        c, cv = self._cube_q, self._cube_v
        w, x, y, z = d.qpos[c + 3 : c + 7]
        quat = np.array([x, y, z, w]) / np.linalg.norm([x, y, z, w])
        return FingerSceneState(
            q=d.qpos[self._qadr].copy(),
            dq=d.qvel[self._vadr].copy(),
            object_pose=np.concatenate([d.qpos[c : c + 3], quat]),
            object_velocity=d.qvel[cv : cv + 3].copy(),
            # MuJoCo's free-joint angular velocity is in the body frame
            object_angular_velocity=unit_quat_matrix(quat) @ d.qvel[cv + 3 : cv + 6],
        )

    def step(self, tau: np.ndarray) -> None:
        """Apply (2, 3) joint torques (N.m, clipped to ``torque_limit``) for one step of ``dt``."""
        d = self._require()
        d.ctrl[self._act] = check_finger_torque(tau, self.torque_limit)
        self._mj.mj_step(self.model, d)
        self.time += self.dt

    def contacts(self) -> list[FingerContact]:
        """Every contact of a finger link and of the cube with the ground (forces on the first body)."""
        d = self._require()
        m = self.model
        out = []
        for k in range(d.ncon):
            con = d.contact[k]
            g1, g2 = int(con.geom1), int(con.geom2)
            b1, b2 = int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])
            self._mj.mj_contactForce(m, d, k, self._force)
            frame = np.asarray(con.frame, dtype=float).reshape(3, 3)  # rows: normal (geom1 -> geom2), t1, t2
            on_2 = frame.T @ self._force[:3]  # the force of geom1 on geom2, world frame
            pos = np.array(con.pos, dtype=float)
            fingers = [(b, s) for b, s in ((b1, -1.0), (b2, 1.0)) if b in self._body_link]
            if not fingers:
                if {g1, g2} == {self._cube_geom, self._ground_geom}:
                    sign = 1.0 if g2 == self._cube_geom else -1.0
                    out.append(FingerContact(None, "cube", "ground", pos, sign * on_2))
                continue
            body, sign = fingers[0]
            finger, link = self._body_link[body]
            other_body = b2 if body == b1 else b1
            other_geom = g2 if body == b1 else g1
            if other_body in self._body_link:
                other = f"finger{self._body_link[other_body][0]}"
                if finger == 1:
                    continue  # listed once, from finger 0
            elif other_geom == self._cube_geom:
                other = "cube"
            elif other_geom == self._ground_geom:
                other = "ground"
            else:
                continue
            out.append(FingerContact(finger, link, other, pos, sign * on_2))
        return out


def half_z(scene: CubeScene) -> float:
    """Height of the cube's centre when it rests on the ground, m."""
    return float(scene.size[2]) / 2
