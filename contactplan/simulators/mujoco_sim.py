"""Solo12 on stepping stones in MuJoCo (the URDF rebuilt with MjSpec: free joint, motors, floor, stones)."""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from math import sqrt
from typing import TYPE_CHECKING, Any

import numpy as np

from contactplan.config import configure, one_of, positive, require
from contactplan.geometry import unit_quat_matrix
from contactplan.registry import SIMULATORS
from contactplan.simulators.base import Contact, check_scene, check_state, check_stone_indices, check_torque
from contactplan.simulators.offscreen import OFFSCREEN_SIZE, MuJoCoOffscreen

if TYPE_CHECKING:
    from contactplan.robots.solo12 import Solo12

log = logging.getLogger(__name__)

_INTEGRATORS = ("euler", "implicitfast", "implicit", "rk4")
_CONES = ("pyramidal", "elliptic")


def _import_mujoco() -> Any:
    # Headless machines have no display for MuJoCo's default GLFW context: prefer EGL there. This only
    # matters for render(); it must be decided before mujoco is first imported.
    if "mujoco" not in sys.modules and not os.environ.get("DISPLAY"):
        os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    return mujoco


@dataclass(frozen=True, kw_only=True)
class MuJoCoConfig:
    """Parameters of :class:`MuJoCoSimulator` (``simulator=mujoco``)."""

    name: str = "mujoco"
    dt: float = 1e-3  # s, 1 kHz
    friction: float = 0.8  # sliding friction of every contact
    solref: tuple[float, float] = (0.005, 1.0)  # contact time constant (s, >= 2 dt) and damping ratio
    integrator: str = "implicitfast"  # euler | implicitfast | implicit | rk4
    cone: str = "elliptic"  # pyramidal | elliptic

    def __post_init__(self) -> None:
        positive(self, "dt", "friction")
        ref = tuple(self.solref)
        ok = len(ref) == 2 and all(np.isfinite(ref)) and ref[0] >= 2 * self.dt and ref[1] > 0
        require(ok, "solref", f"must be [time constant >= 2 dt (s), damping ratio > 0], got {list(ref)}")
        one_of(self, "integrator", _INTEGRATORS)
        one_of(self, "cone", _CONES)


@SIMULATORS.register("mujoco", config=MuJoCoConfig)
class MuJoCoSimulator(MuJoCoOffscreen):
    """MuJoCo physics of Solo12 on a floor and cylindrical stones.

    The model is built with ``mujoco.MjSpec`` from ``Solo12.simulation_urdf`` (sphere feet of
    ``foot_radius``; static links such as the feet kept as bodies): a free joint on ``base_link``, one
    motor per actuated joint (control = torque, N.m, limited to the robot's torque limit), the floor plane
    z = 0 and one cylinder per stone. Robot geoms collide with the floor and the stones but never with
    each other; URDF visual geoms do not collide. States follow pinocchio's conventions (see
    ``Simulator``): MuJoCo's quaternion is (w, x, y, z) and its free-joint linear velocity is in the world
    frame; both are converted here.

    Args:
        dt: time step, s (1e-3: 1 kHz).
        friction: sliding friction coefficient of every contact.
        solref: MuJoCo contact (time constant s, damping ratio); the time constant must be >= 2 dt.
        integrator: "euler", "implicitfast", "implicit" or "rk4".
        cone: friction cone, "pyramidal" or "elliptic".
    """

    def __init__(self, cfg: MuJoCoConfig | None = None, **params: Any) -> None:
        cfg = configure(MuJoCoConfig, cfg, params)
        self.cfg = cfg
        self.dt, self.friction = cfg.dt, cfg.friction
        self.solref = tuple(cfg.solref)
        self.integrator, self.cone = cfg.integrator, cfg.cone
        self.time = 0.0
        self.robot: Solo12 | None = None
        self.model: Any = None
        self.data: Any = None
        self._renderers: dict[tuple[int, int], Any] = {}
        self._render_failed = False

    # ------------------------------------------------------------------ scene
    def _build_spec(
        self, robot: Solo12, xy: np.ndarray, h: np.ndarray, radius: float, kept: list[int]
    ) -> Any:
        mj = self._mj
        urdf = robot.simulation_urdf()
        compiler = '<mujoco><compiler strippath="false" discardvisual="false" fusestatic="false"/></mujoco>'
        head, sep, tail = urdf.partition(">")  # after the opening <robot ...> tag
        spec = mj.MjSpec.from_string(head + sep + compiler + tail)
        spec.option.timestep = self.dt
        spec.option.integrator = getattr(mj.mjtIntegrator, f"mjINT_{self.integrator.upper()}")
        spec.option.cone = getattr(mj.mjtCone, f"mjCONE_{self.cone.upper()}")
        spec.visual.global_.offwidth, spec.visual.global_.offheight = OFFSCREEN_SIZE

        friction = [self.friction, 0.005, 0.0001]
        for geom in spec.geoms:
            if geom.contype or geom.conaffinity:  # a URDF collision geom (visual geoms have 0 and 0)
                geom.contype, geom.conaffinity = 1, 0  # touches the scene (conaffinity 1), never the robot
                geom.friction = friction
                geom.solref = self.solref
                geom.condim = 3
        spec.body("base_link").add_freejoint(name="root")
        for name in robot.joint_names:
            act = spec.add_actuator(name=name, target=name, trntype=mj.mjtTrn.mjTRN_JOINT)
            act.ctrllimited = mj.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = [-robot.torque_limit, robot.torque_limit]

        world = spec.worldbody
        world.add_light(pos=[0.0, 0.0, 3.0], dir=[0.0, 0.0, -1.0], type=mj.mjtLightType.mjLIGHT_DIRECTIONAL)
        common = dict(contype=0, conaffinity=1, friction=friction, solref=self.solref, condim=3)
        world.add_geom(
            name="floor",
            type=mj.mjtGeom.mjGEOM_PLANE,
            size=[0.0, 0.0, 0.05],
            rgba=[0.85, 0.85, 0.8, 1.0],
            **common,
        )
        for i in kept:
            world.add_geom(
                name=f"stone_{i}",
                type=mj.mjtGeom.mjGEOM_CYLINDER,
                size=[radius, float(h[i]) / 2, 0.0],
                pos=[float(xy[i, 0]), float(xy[i, 1]), float(h[i]) / 2],
                rgba=[0.55, 0.55, 0.6, 1.0],
                **common,
            )
        return spec

    def load(
        self, robot: Solo12, *, stones: np.ndarray, heights: np.ndarray, radius: float, removed: Sequence[int]
    ) -> None:
        """Build and compile the scene (see ``Simulator.load``); a second call replaces the previous one."""
        self._mj = mj = _import_mujoco()
        xy, h, radius, kept = check_scene(stones, heights, radius, removed)
        self.close()
        self.robot = robot
        self.model = m = self._build_spec(robot, xy, h, radius, kept).compile()
        self.data = mj.MjData(m)

        self._qadr = np.array([m.joint(name).qposadr[0] for name in robot.joint_names])
        self._vadr = np.array([m.joint(name).dofadr[0] for name in robot.joint_names])
        root = m.joint("root")
        self._root_q, self._root_v = int(root.qposadr[0]), int(root.dofadr[0])
        if list(self._qadr) != list(range(7, 19)) or self._root_q != 0:
            log.debug("MuJoCo joint layout differs from pinocchio's; mapped by name")
        self._link_body = {m.body(b).name: b for b in range(1, m.nbody)}
        self._foot_of_body = {self._link_body[name]: k for k, name in enumerate(robot.FOOT_LINKS)}
        self._floor_geom = m.geom("floor").id
        self._stone_of_geom = {m.geom(f"stone_{i}").id: i for i in kept}
        self._n_stones = len(xy)
        self._force = np.zeros(6)
        # Index maps of state() (MuJoCo's free-joint quaternion is w first) and contacts().
        r, rv = self._root_q, self._root_v
        self._q_index = np.concatenate([np.arange(r, r + 3), [r + 4, r + 5, r + 6, r + 3], self._qadr])
        self._v_index = np.concatenate([np.arange(rv, rv + 6), self._vadr])
        self._geom_body = m.geom_bodyid.tolist()
        self._body_name = [m.body(b).name for b in range(m.nbody)]
        self._geom_scene = {self._floor_geom: ("floor", None)}
        self._geom_scene.update({g: ("stone", i) for g, i in self._stone_of_geom.items()})
        self.reset(robot.standing_configuration(), np.zeros(18))

    def remove_stones(self, stones: Sequence[int]) -> None:
        """Take ``stones`` out of the scene (see ``Simulator.remove_stones``): their geoms stop colliding and
        are hidden (a compiled model keeps its geoms)."""
        self._require()
        gone = check_stone_indices(stones, self._n_stones, "stones")
        m = self.model
        for g, i in list(self._stone_of_geom.items()):
            if i in gone:
                m.geom_conaffinity[g] = 0
                m.geom_rgba[g, 3] = 0.0
                del self._stone_of_geom[g]
                del self._geom_scene[g]

    def _require(self) -> Any:
        if self.model is None or self.robot is None:
            raise RuntimeError("MuJoCoSimulator: call load() first")
        return self.data

    # ------------------------------------------------------------------ state
    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Set the state (pinocchio conventions, see ``Simulator.reset``) and the time to 0."""
        d = self._require()
        q, v = check_state(q, v)
        self._mj.mj_resetData(self.model, d)
        r, rv = self._root_q, self._root_v
        d.qpos[r : r + 3] = q[:3]
        d.qpos[r + 3 : r + 7] = (q[6], q[3], q[4], q[5])
        d.qpos[self._qadr] = q[7:]
        d.qvel[rv : rv + 3] = unit_quat_matrix(q[3:7]) @ v[:3]  # MuJoCo: world-frame linear velocity
        d.qvel[rv + 3 : rv + 6] = v[3:6]  # MuJoCo: body-frame angular velocity, as pinocchio
        d.qvel[self._vadr] = v[6:]
        self._mj.mj_forward(self.model, d)
        self.time = 0.0

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q (19,), v (18,)) in pinocchio conventions."""
        d = self._require()
        # One gather each (index maps built in load), then the quaternion and the base velocity in
        # scalars: this runs at every step, where NumPy calls on 3- and 4-vectors cost more than the math.
        q = d.qpos[self._q_index]
        v = d.qvel[self._v_index]
        x, y, z, w = q[3:7].tolist()
        n = 1.0 / sqrt(x * x + y * y + z * z + w * w)
        x, y, z, w = x * n, y * n, z * n, w * n
        q[3:7] = (x, y, z, w)
        a, b, c = v[:3].tolist()  # world frame; to the base frame: R^T (a, b, c)
        v[0] = (1 - 2 * (y * y + z * z)) * a + 2 * (x * y + z * w) * b + 2 * (x * z - y * w) * c
        v[1] = 2 * (x * y - z * w) * a + (1 - 2 * (x * x + z * z)) * b + 2 * (y * z + x * w) * c
        v[2] = 2 * (x * z + y * w) * a + 2 * (y * z - x * w) * b + (1 - 2 * (x * x + y * y)) * c
        return q, v

    def step(self, tau: np.ndarray) -> None:
        """Apply (12,) joint torques (N.m, clipped to the robot's limit) for one step of ``dt``."""
        d = self._require()
        d.ctrl[:] = check_torque(tau, self.robot.torque_limit)
        self._mj.mj_step(self.model, d)
        self.time += self.dt

    def contacts(self) -> list[Contact]:
        """Every robot contact with the floor or a stone (at MuJoCo's point between the two surfaces)."""
        d = self._require()
        n = d.ncon
        if n == 0:
            return []
        # The contact arrays at once (d.contact[i] builds an object per contact, at every step).
        geoms = d.contact.geom[:n].tolist()
        positions = d.contact.pos[:n]
        body_of, scene_of = self._geom_body, self._geom_scene
        out = []
        for i, (g1, g2) in enumerate(geoms):
            robot_body, scene_geom = (body_of[g2], g1) if body_of[g1] == 0 else (body_of[g1], g2)
            if scene_geom in scene_of:
                out.append(self._contact(i, robot_body, scene_geom, positions[i]))
        return out

    def non_foot_contact(self) -> Contact | None:
        """The first contact of a robot link other than a foot with the floor or a stone, or None (see
        ``Simulator.non_foot_contact``)."""
        d = self._require()
        n = d.ncon
        if n == 0:
            return None
        body_of, scene_of, feet = self._geom_body, self._geom_scene, self._foot_of_body
        for i, (g1, g2) in enumerate(d.contact.geom[:n].tolist()):
            robot_body, scene_geom = (body_of[g2], g1) if body_of[g1] == 0 else (body_of[g1], g2)
            if robot_body not in feet and scene_geom in scene_of:
                return self._contact(i, robot_body, scene_geom, d.contact.pos[i])
        return None

    def _contact(self, i: int, robot_body: int, scene_geom: int, position: np.ndarray) -> Contact:
        """The ``Contact`` of MuJoCo contact ``i`` between ``robot_body`` and a floor or stone geom."""
        self._mj.mj_contactForce(self.model, self.data, i, self._force)
        kind, stone = self._geom_scene[scene_geom]
        return Contact(
            link=self._body_name[robot_body],
            foot=self._foot_of_body.get(robot_body),
            body=kind,
            stone=stone,
            position=np.array(position, dtype=float),
            normal_force=float(max(self._force[0], 0.0)),
        )

    def link_positions(self, links: Sequence[str]) -> np.ndarray:
        """(L, 3) world positions of the named URDF link frames (MuJoCo bodies), m."""
        d = self._require()
        self._mj.mj_kinematics(self.model, d)
        out = []
        for name in links:
            if name not in self._link_body:
                raise ValueError(f"links: unknown link '{name}'; known: {sorted(self._link_body)}")
            out.append(d.xpos[self._link_body[name]].copy())
        return np.asarray(out, dtype=float)
