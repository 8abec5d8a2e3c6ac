"""Solo12 on stepping stones in PyBullet (DIRECT mode, torque-controlled joints)."""

from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import sys
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from contactplan.config import at_least, configure, positive, require
from contactplan.geometry import unit_quat_matrix
from contactplan.registry import SIMULATORS
from contactplan.simulators.base import Contact, check_scene, check_state, check_stone_indices, check_torque
from contactplan.simulators.offscreen import PyBulletOffscreen

if TYPE_CHECKING:
    from contactplan.robots.solo12 import Solo12


_FLOOR_HALF = 10.0  # m, half the side of the floor slab
_COMPOUND_MAX = 16  # shapes of one createCollisionShapeArray (PyBullet's MAX_COMPOUND_COLLISION_SHAPES)


@contextlib.contextmanager
def _quiet_c_output() -> Iterator[None]:
    """Send what C code prints to stdout and stderr (file descriptors 1 and 2) to /dev/null: pybullet
    prints its build time on import and ``argv[0]=`` on each connection into the run's output. C's buffers
    are flushed before the descriptors come back, so nothing leaks out later. Python errors still raise."""
    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    try:
        with open(os.devnull, "w") as null:
            for fd in saved:
                os.dup2(null.fileno(), fd)
            try:
                yield
            finally:
                libc.fflush(None)
    finally:
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)


@dataclass(frozen=True, kw_only=True)
class PyBulletConfig:
    """Parameters of :class:`PyBulletSimulator` (``simulator=pybullet``)."""

    name: str = "pybullet"
    dt: float = 1e-3  # s, 1 kHz
    friction: float = 0.8  # Coulomb coefficient of every contact
    restitution: float = 0.0  # inelastic contacts
    solver_iterations: int = 50  # constraint-solver iterations per step
    contact_erp: float = 0.2  # error reduction of contact constraints

    def __post_init__(self) -> None:
        positive(self, "dt", "friction")
        require(0.0 <= self.restitution <= 1.0, "restitution", f"must be in [0, 1], got {self.restitution}")
        at_least(self, 1, "solver_iterations")
        require(0.0 < self.contact_erp <= 1.0, "contact_erp", f"must be in (0, 1], got {self.contact_erp}")


@SIMULATORS.register("pybullet", config=PyBulletConfig)
class PyBulletSimulator(PyBulletOffscreen):
    """PyBullet physics of Solo12 on a floor and cylindrical stones, one private DIRECT client per instance.

    The robot is the URDF of ``Solo12.simulation_urdf`` (sphere feet of ``foot_radius``); its 12 revolute
    joints are torque controlled (the default velocity motors are switched off) and have no damping;
    links have no self-collision. States follow pinocchio's conventions (see ``Simulator``): PyBullet's
    base pose is that of the base's inertial frame and its base velocity is world-frame, both are
    converted to and from the base link frame and pinocchio's base-frame velocities here.

    Args:
        dt: time step, s (1e-3: 1 kHz).
        friction: Coulomb friction coefficient of every robot link, the floor and the stones.
        restitution: restitution of every contact (0: inelastic).
        solver_iterations: iterations of PyBullet's constraint solver per step.
        contact_erp: error reduction of contact constraints (PyBullet's default 0.2).
    """

    def __init__(self, cfg: PyBulletConfig | None = None, **params: Any) -> None:
        cfg = configure(PyBulletConfig, cfg, params)
        self.cfg = cfg
        self.dt, self.friction, self.restitution = cfg.dt, cfg.friction, cfg.restitution
        self.solver_iterations, self.contact_erp = cfg.solver_iterations, cfg.contact_erp
        self.time = 0.0
        self._client: Any = None
        self.robot: Solo12 | None = None
        self._stone_visuals = False  # stones get visual shapes once an image is rendered
        self._stones_of_body: dict[int, list[tuple[int, float, float]]] = {}

    # ------------------------------------------------------------------ scene
    def load(
        self, robot: Solo12, *, stones: np.ndarray, heights: np.ndarray, radius: float, removed: Sequence[int]
    ) -> None:
        """Build the scene (see ``Simulator.load``); a second call replaces the previous scene.

        A second call with the same robot keeps the robot's body (reading its meshes is most of a load)
        and replaces the stones only; the robot is reset to its standing configuration either way.
        """
        xy, h, radius, kept = check_scene(stones, heights, radius, removed)
        if self._client is not None and self.robot is robot:
            for body in self._stones_of_body:
                self._client.removeBody(body)
            self._scene = (xy, h, radius)
            self._stones_of_body = {}
            for first in range(0, len(kept), _COMPOUND_MAX):
                self._add_stone_body(kept[first : first + _COMPOUND_MAX])
            self.reset(robot.standing_configuration(), np.zeros(18))
            return
        if self._client is None:
            with _quiet_c_output():
                import pybullet
                from pybullet_utils import bullet_client

                self._client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        import pybullet  # loaded above, quietly (a second import prints nothing)

        p = self._client
        p.resetSimulation()
        p.setGravity(0.0, 0.0, -9.81)
        p.setTimeStep(self.dt)
        p.setPhysicsEngineParameter(
            numSolverIterations=self.solver_iterations, erp=self.contact_erp, contactERP=self.contact_erp
        )
        self.robot = robot
        self._pb = pybullet

        # The floor is a 20 m x 20 m slab with its top at z = 0, not an infinite plane: a plane's bounding
        # box holds every link, so each step tested each link's mesh against it (a third of the step);
        # the slab's box ends at z = 0, and only links that come down to the floor reach the narrow phase.
        slab = p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[_FLOOR_HALF, _FLOOR_HALF, 0.05])
        self._floor = p.createMultiBody(
            baseMass=0.0, baseCollisionShapeIndex=slab, basePosition=(0.0, 0.0, -0.05)
        )
        # The stones in static bodies of up to 16 cylinders each (PyBullet's largest compound shape): one
        # body per stone made the collision broadphase a third of every step on the 81-stone map. A
        # contact names its stone by the nearest centre among its body's cylinders.
        self._scene = (xy, h, radius)
        self._stones_of_body = {}
        for first in range(0, len(kept), _COMPOUND_MAX):
            self._add_stone_body(kept[first : first + _COMPOUND_MAX])

        # loadURDF reads a file: write the simulation URDF (absolute mesh paths) to a temporary one.
        fd, path = tempfile.mkstemp(suffix=".urdf", prefix="solo12_")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(robot.simulation_urdf())
            q0 = robot.standing_configuration()
            self._robot_id = p.loadURDF(
                path,
                basePosition=q0[:3].tolist(),
                useFixedBase=False,
                flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
            )
        finally:
            os.unlink(path)

        rid = self._robot_id
        self._link_index = {p.getBodyInfo(rid)[0].decode(): -1}
        joint_of_name = {}
        for j in range(p.getNumJoints(rid)):
            info = p.getJointInfo(rid, j)
            joint_of_name[info[1].decode()] = j
            self._link_index[info[12].decode()] = j
        missing = [name for name in robot.joint_names if name not in joint_of_name]
        if missing:
            raise ValueError(f"the PyBullet model lacks the joints {missing}")
        self._joints = [joint_of_name[name] for name in robot.joint_names]  # pinocchio order -> PyBullet
        self._link_name = {index: name for name, index in self._link_index.items()}
        self._foot_of_link = {self._link_index[name]: k for k, name in enumerate(robot.FOOT_LINKS)}
        for link in range(-1, p.getNumJoints(rid)):
            p.changeDynamics(
                rid,
                link,
                lateralFriction=self.friction,
                restitution=self.restitution,
                linearDamping=0.0,
                angularDamping=0.0,
                jointDamping=0.0,
            )
        p.changeDynamics(self._floor, -1, lateralFriction=self.friction, restitution=self.restitution)
        # Torque control: the default velocity motors (max force 0) would otherwise hold the joints.
        p.setJointMotorControlArray(
            rid, self._joints, pybullet.VELOCITY_CONTROL, forces=[0.0] * len(self._joints)
        )
        dyn = p.getDynamicsInfo(rid, -1)
        self._base_inertial = (tuple(dyn[3]), tuple(dyn[4]))  # inertial frame in the base link frame
        self._base_inertial_inv = p.invertTransform(*self._base_inertial)
        # The calls of every step, bound to this client once (BulletClient binds them at each call).
        cid = p._client
        for name in (
            "getBasePositionAndOrientation",
            "getBaseVelocity",
            "multiplyTransforms",
            "getJointStates",
            "setJointMotorControlArray",
            "stepSimulation",
            "getContactPoints",
        ):
            setattr(self, f"_{name}", functools.partial(getattr(pybullet, name), physicsClientId=cid))
        self.reset(q0, np.zeros(18))

    def _add_stone_body(self, stones: Sequence[int]) -> None:
        """One static body of the cylinders of ``stones`` (at most ``_COMPOUND_MAX``)."""
        p, pybullet = self._client, self._pb
        xy, h, radius = self._scene
        n = len(stones)
        frames = [(float(xy[i, 0]), float(xy[i, 1]), float(h[i]) / 2) for i in stones]
        lengths = [float(h[i]) for i in stones]
        shape = p.createCollisionShapeArray(
            [pybullet.GEOM_CYLINDER] * n, radii=[radius] * n, lengths=lengths, collisionFramePositions=frames
        )
        if self._stone_visuals:
            visual = p.createVisualShapeArray(
                [pybullet.GEOM_CYLINDER] * n, radii=[radius] * n, lengths=lengths, visualFramePositions=frames
            )
            body = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape, baseVisualShapeIndex=visual)
            p.changeVisualShape(body, -1, rgbaColor=(0.6, 0.6, 0.6, 1.0))
        else:  # no image asked for yet: a visual shape doubles the body's creation time
            body = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape)
        p.changeDynamics(body, -1, lateralFriction=self.friction, restitution=self.restitution)
        self._stones_of_body[body] = [(i, f[0], f[1]) for i, f in zip(stones, frames, strict=True)]

    def render(
        self, *, width: int, height: int, target: np.ndarray, distance: float, yaw: float, pitch: float
    ) -> np.ndarray | None:
        """An offscreen image (see ``Simulator.render``); the first one gives the stones their visual
        shapes (the scene is built without them until an image is asked for)."""
        self._require()
        if not self._stone_visuals:
            self._stone_visuals = True
            self._rebuild_stone_bodies(set())
        return super().render(
            width=width, height=height, target=target, distance=distance, yaw=yaw, pitch=pitch
        )

    def remove_stones(self, stones: Sequence[int]) -> None:
        """Take ``stones`` out of the scene (see ``Simulator.remove_stones``): each static body that holds
        one is rebuilt from its other cylinders."""
        self._require()
        gone = check_stone_indices(stones, len(self._scene[0]), "stones")
        if gone:
            self._rebuild_stone_bodies(gone)

    def _rebuild_stone_bodies(self, gone: set[int]) -> None:
        """Rebuild the stone bodies without the stones ``gone``: those that hold one of them, or every body
        when ``gone`` is empty (to give them visual shapes)."""
        for body, members in list(self._stones_of_body.items()):
            if gone and gone.isdisjoint(i for i, _, _ in members):
                continue
            self._client.removeBody(body)
            del self._stones_of_body[body]
            rest = [i for i, _, _ in members if i not in gone]
            if rest:
                self._add_stone_body(rest)

    def _require(self) -> Any:
        if self._client is None or self.robot is None:
            raise RuntimeError("PyBulletSimulator: call load() first")
        return self._client

    # ------------------------------------------------------------------ state
    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Set the state (pinocchio conventions, see ``Simulator.reset``) and the time to 0."""
        p = self._require()
        q, v = check_state(q, v)
        rot = unit_quat_matrix(q[3:7])
        com_pos, com_orn = p.multiplyTransforms(q[:3].tolist(), q[3:7].tolist(), *self._base_inertial)
        omega = rot @ v[3:6]
        lin_com = rot @ v[:3] + np.cross(omega, np.asarray(com_pos) - q[:3])
        p.resetBasePositionAndOrientation(self._robot_id, com_pos, com_orn)
        p.resetBaseVelocity(self._robot_id, lin_com.tolist(), omega.tolist())
        for k, j in enumerate(self._joints):
            p.resetJointState(self._robot_id, j, float(q[7 + k]), float(v[6 + k]))
        self.time = 0.0

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q (19,), v (18,)) in pinocchio conventions."""
        self._require()
        rid = self._robot_id
        com_pos, com_orn = self._getBasePositionAndOrientation(rid)
        (lx, ly, lz), (wx, wy, wz) = self._getBaseVelocity(rid)
        pos, orn = self._multiplyTransforms(com_pos, com_orn, *self._base_inertial_inv)
        joints = self._getJointStates(rid, self._joints)
        # Scalars from here: this runs at every step, where NumPy calls on 3-vectors cost more than the
        # math. The base link's velocity from the inertial frame's: v = v_com + w x (p - p_com).
        dx, dy, dz = pos[0] - com_pos[0], pos[1] - com_pos[1], pos[2] - com_pos[2]
        lx, ly, lz = lx + wy * dz - wz * dy, ly + wz * dx - wx * dz, lz + wx * dy - wy * dx
        x, y, z, w = orn
        r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
        r10, r11, r12 = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
        r20, r21, r22 = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
        q = np.array([*pos, *orn, *(s[0] for s in joints)])
        v = np.array(
            [
                r00 * lx + r10 * ly + r20 * lz,
                r01 * lx + r11 * ly + r21 * lz,
                r02 * lx + r12 * ly + r22 * lz,
                r00 * wx + r10 * wy + r20 * wz,
                r01 * wx + r11 * wy + r21 * wz,
                r02 * wx + r12 * wy + r22 * wz,
                *(s[1] for s in joints),
            ]
        )
        return q, v

    def step(self, tau: np.ndarray) -> None:
        """Apply (12,) joint torques (N.m, clipped to the robot's limit) for one step of ``dt``."""
        self._require()
        tau = check_torque(tau, self.robot.torque_limit)
        self._setJointMotorControlArray(
            self._robot_id, self._joints, self._pb.TORQUE_CONTROL, forces=tau.tolist()
        )
        self._stepSimulation()
        self.time += self.dt

    def contacts(self) -> list[Contact]:
        """Every robot contact point with the floor or a stone; position on the scene body, world frame.

        Only points that touch (contact distance <= 0): PyBullet also reports points of its contact
        manifold a few mm apart (positive distance, no normal force), and a shin passing 2 mm above a
        stone is no contact (MuJoCo, with no geom margin, reports none either)."""
        self._require()
        stones, floor = self._stones_of_body, self._floor
        points = self._getContactPoints(bodyA=self._robot_id)
        return [self._contact(c) for c in points if c[8] <= 0.0 and (c[2] == floor or c[2] in stones)]

    def non_foot_contact(self) -> Contact | None:
        """The first contact of a robot link other than a foot with the floor or a stone, or None (see
        ``Simulator.non_foot_contact``; points that touch, as in :meth:`contacts`)."""
        self._require()
        feet, stones, floor = self._foot_of_link, self._stones_of_body, self._floor
        for c in self._getContactPoints(bodyA=self._robot_id):
            if c[8] <= 0.0 and c[3] not in feet and (c[2] == floor or c[2] in stones):
                return self._contact(c)
        return None

    def _contact(self, c: tuple) -> Contact:
        """The ``Contact`` of a PyBullet contact point of the robot (body A) with the floor or a stone."""
        body_b, link_a = c[2], c[3]
        if body_b == self._floor:
            kind, stone = "floor", None
        else:
            x, y = c[6][0], c[6][1]
            stone = min(self._stones_of_body[body_b], key=lambda e: (e[1] - x) ** 2 + (e[2] - y) ** 2)[0]
            kind = "stone"
        return Contact(
            link=self._link_name[link_a],
            foot=self._foot_of_link.get(link_a),
            body=kind,
            stone=stone,
            position=np.asarray(c[6], dtype=float),
            normal_force=float(c[9]),
        )

    def link_positions(self, links: Sequence[str]) -> np.ndarray:
        """(L, 3) world positions of the named URDF link frames, m (PyBullet's forward kinematics)."""
        p = self._require()
        out = []
        for name in links:
            if name not in self._link_index:
                raise ValueError(f"links: unknown link '{name}'; known: {sorted(self._link_index)}")
            index = self._link_index[name]
            if index == -1:
                out.append(self.state()[0][:3])
            else:
                out.append(p.getLinkState(self._robot_id, index, computeForwardKinematics=True)[4])
        return np.asarray(out, dtype=float)
