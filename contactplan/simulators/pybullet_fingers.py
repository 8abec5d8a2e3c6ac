"""Two FingerPro fingers and a cube on the ground in PyBullet (DIRECT mode, torque-controlled joints)."""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from contactplan.config import at_least, configure, positive, require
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
from contactplan.simulators.offscreen import PyBulletOffscreen
from contactplan.simulators.pybullet_sim import _quiet_c_output

if TYPE_CHECKING:
    from contactplan.robots.two_fingers import TwoFingerPlatform


def _matrix_to_xyzw(rot: np.ndarray) -> list[float]:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(rot).as_quat().tolist()  # (x, y, z, w)


@dataclass(frozen=True, kw_only=True)
class PyBulletFingersConfig:
    """Parameters of :class:`PyBulletFingers` (``simulator=pybullet_fingers``)."""

    name: str = "pybullet_fingers"
    dt: float = 1e-3  # s, 1 kHz
    torque_limit: float = 5.0  # N.m, joint torques are clipped to +- this
    solver_iterations: int = 100  # constraint-solver iterations per step
    contact_erp: float = 0.2  # error reduction of contact constraints
    joint_damping: float = 0.0  # N.m.s/rad, viscous damping of each finger joint (the URDF has none)

    def __post_init__(self) -> None:
        positive(self, "dt", "torque_limit")
        at_least(self, 1, "solver_iterations")
        at_least(self, 0, "joint_damping")
        require(0.0 < self.contact_erp <= 1.0, "contact_erp", f"must be in (0, 1], got {self.contact_erp}")


@SIMULATORS.register("pybullet_fingers", config=PyBulletFingersConfig)
class PyBulletFingers(PyBulletOffscreen):
    """PyBullet physics of the two-finger platform: the ground, a box and two fixed-base FingerPro fingers.

    Each finger is its own fixed-base body loaded from ``finger_urdf_text`` (tip collision: a 1 cm sphere)
    at the world placement that ``TwoFingerPlatform.root_placements`` gives, so that it stands exactly where
    the planner's kinematics put it; its joints are torque controlled (velocity motors off). PyBullet
    multiplies the friction coefficients of the two bodies of a contact, so the cube has friction 1, the
    tip ``scene.mu``, the ground ``scene.mu_env`` and the other links ``scene.mu_links``.

    Args:
        dt: time step, s (1e-3: 1 kHz).
        torque_limit: joint torques are clipped to +- this, N.m.
        solver_iterations: iterations of PyBullet's constraint solver per step.
        contact_erp: error reduction of contact constraints.
        joint_damping: viscous damping of each joint, N.m.s/rad.
    """

    _far_m = 5.0  # m, the far clipping plane of its frames (a 30 cm scene)

    def __init__(self, cfg: PyBulletFingersConfig | None = None, **params: Any) -> None:
        cfg = configure(PyBulletFingersConfig, cfg, params)
        self.cfg = cfg
        self.dt, self.torque_limit = cfg.dt, cfg.torque_limit
        self.time = 0.0
        self._client: Any = None
        self.robot: TwoFingerPlatform | None = None

    # ------------------------------------------------------------------ scene
    def load(self, robot: TwoFingerPlatform, scene: CubeScene) -> None:
        """Build the scene (see ``FingerSimulator.load``); a second call replaces the previous scene."""
        if self._client is None:
            with _quiet_c_output():
                import pybullet
                from pybullet_utils import bullet_client

                self._client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        import pybullet

        self._pb = pybullet
        p = self._client
        p.resetSimulation()
        p.setGravity(0.0, 0.0, -9.81)
        p.setTimeStep(self.dt)
        p.setPhysicsEngineParameter(
            numSolverIterations=self.cfg.solver_iterations,
            erp=self.cfg.contact_erp,
            contactERP=self.cfg.contact_erp,
        )
        self.robot, self.scene = robot, scene
        plane = p.createCollisionShape(pybullet.GEOM_PLANE)
        self._ground = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=plane)
        half = (np.asarray(scene.size, dtype=float) / 2).tolist()
        box = p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
        box_visual = p.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=(0.2, 0.5, 0.9, 1.0))
        self._cube = p.createMultiBody(
            baseMass=scene.mass,
            baseCollisionShapeIndex=box,
            baseVisualShapeIndex=box_visual,
            basePosition=[0.0, 0.0, half[2]],
        )
        p.changeDynamics(
            self._cube,
            -1,
            lateralFriction=1.0,
            restitution=0.0,
            linearDamping=0.0,
            angularDamping=0.0,
            localInertiaDiagonal=scene.inertia.tolist(),
        )
        p.changeDynamics(self._ground, -1, lateralFriction=scene.mu_env, restitution=0.0)

        fd, path = tempfile.mkstemp(suffix=".urdf", prefix="fingerpro_")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(finger_urdf_text())
            self._fingers = []
            for placement in robot.root_placements:
                body = p.loadURDF(
                    path,
                    basePosition=placement[:3, 3].tolist(),
                    baseOrientation=_matrix_to_xyzw(placement[:3, :3]),
                    useFixedBase=True,
                    flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                )
                self._fingers.append(body)
        finally:
            os.unlink(path)
        self._joints: list[list[int]] = []
        self._link_name: dict[tuple[int, int], str] = {}
        for body in self._fingers:
            of_name = {}
            for j in range(p.getNumJoints(body)):
                info = p.getJointInfo(body, j)
                of_name[info[1].decode()] = j
                self._link_name[(body, j)] = info[12].decode()
            self._link_name[(body, -1)] = p.getBodyInfo(body)[0].decode()
            missing = [n for n in JOINT_NAMES if n not in of_name]
            if missing:
                raise ValueError(f"the PyBullet finger model lacks the joints {missing}")
            self._joints.append([of_name[n] for n in JOINT_NAMES])
            for link in range(-1, p.getNumJoints(body)):
                tip = self._link_name[(body, link)] == "finger_tip_link"
                p.changeDynamics(
                    body,
                    link,
                    lateralFriction=scene.mu if tip else scene.mu_links,
                    restitution=0.0,
                    linearDamping=0.0,
                    angularDamping=0.0,
                    jointDamping=self.cfg.joint_damping,
                )
            p.setJointMotorControlArray(
                body, self._joints[-1], pybullet.VELOCITY_CONTROL, forces=[0.0] * len(JOINT_NAMES)
            )
        self._finger_of_body = {body: i for i, body in enumerate(self._fingers)}
        self.reset(robot.q_nominal, np.array([0.0, 0.0, half[2], 0.0, 0.0, 0.0, 1.0]))

    def _require(self) -> Any:
        if self._client is None or self.robot is None:
            raise RuntimeError("PyBulletFingers: call load() first")
        return self._client

    # ------------------------------------------------------------------ state
    def reset(self, q: np.ndarray, object_pose: np.ndarray) -> None:
        """Fingers at (2, 3) joint positions, the cube at a (7,) pose, everything at rest; time to 0."""
        p = self._require()
        q, pose = check_reset(q, object_pose)
        for i, body in enumerate(self._fingers):
            for k, j in enumerate(self._joints[i]):
                p.resetJointState(body, j, float(q[i, k]), 0.0)
        p.resetBasePositionAndOrientation(self._cube, pose[:3].tolist(), pose[3:].tolist())
        p.resetBaseVelocity(self._cube, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        self.time = 0.0

    def state(self) -> FingerSceneState:
        """Joint positions and velocities (2, 3) and the cube's pose and world-frame twist."""
        p = self._require()
        q = np.empty((2, 3))
        dq = np.empty((2, 3))
        for i, body in enumerate(self._fingers):
            for k, s in enumerate(p.getJointStates(body, self._joints[i])):
                q[i, k], dq[i, k] = s[0], s[1]
        pos, orn = p.getBasePositionAndOrientation(self._cube)
        lin, ang = p.getBaseVelocity(self._cube)
        return FingerSceneState(
            q=q,
            dq=dq,
            object_pose=np.array([*pos, *orn], dtype=float),
            object_velocity=np.asarray(lin, dtype=float),
            object_angular_velocity=np.asarray(ang, dtype=float),
        )

    def step(self, tau: np.ndarray) -> None:
        """Apply (2, 3) joint torques (N.m, clipped to ``torque_limit``) for one step of ``dt``."""
        p = self._require()
        tau = check_finger_torque(tau, self.torque_limit)
        for i, body in enumerate(self._fingers):
            p.setJointMotorControlArray(
                body, self._joints[i], self._pb.TORQUE_CONTROL, forces=tau[i].tolist()
            )
        p.stepSimulation()
        self.time += self.dt

    def contacts(self) -> list[FingerContact]:
        """Every contact of a finger link and of the cube with the ground (forces on the first body).

        Only points that touch (contact distance <= 0): PyBullet also reports a mesh's points a few mm
        apart, with no force, and a link 2 mm clear of the cube is no contact (as in MuJoCo)."""
        p = self._require()
        out = []
        names = {self._cube: "cube", self._ground: "ground"}
        for i, body in enumerate(self._fingers):
            names[body] = f"finger{i}"
        for i, body in enumerate(self._fingers):
            for c in p.getContactPoints(bodyA=body):
                other = names.get(c[2])
                if c[8] > 0.0 or other is None:
                    continue  # apart, or not a body of the scene
                if other == f"finger{i}" or (other == "finger0" and i == 1):
                    continue  # a finger against the other is listed once, from finger 0
                # c[7] is the normal on B pointing towards A: the force on A along it, plus friction
                force = np.asarray(c[7]) * c[9] + np.asarray(c[11]) * c[10] + np.asarray(c[13]) * c[12]
                out.append(
                    FingerContact(
                        finger=i,
                        link=self._link_name[(body, c[3])],
                        other=other,
                        position=np.asarray(c[5], dtype=float),
                        force=force,
                    )
                )
        for c in p.getContactPoints(bodyA=self._cube, bodyB=self._ground):
            if c[8] > 0.0:
                continue
            force = np.asarray(c[7]) * c[9] + np.asarray(c[11]) * c[10] + np.asarray(c[13]) * c[12]
            out.append(
                FingerContact(
                    finger=None, link="cube", other="ground", position=np.asarray(c[6]), force=force
                )
            )
        return out
