"""Executing a cube contact plan with the two fingers in physics: references, make/break motions, loop."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from contactplan.config import at_least, positive, require
from contactplan.controllers.impedance import ImpedanceController
from contactplan.controllers.wrench_distribution import WrenchDistribution, WrenchDistributionConfig
from contactplan.geometry import exp3, log3, quat_to_matrix
from contactplan.robots.two_fingers import TIP_RADIUS

if TYPE_CHECKING:
    from contactplan.robots.two_fingers import TwoFingerPlatform
    from contactplan.simulators.finger_scene import FingerSimulator

MODES = ("open_loop", "closed_loop")
_REST_TOL = 1e-9  # a sample whose desired velocities and accelerations are below this is at rest
_GRACE_S = 0.03  # s: a tip touching the cube this close to a planned contact is not an unplanned contact
_SLIP_SETTLE_S = 0.05  # s: slip is measured from this long after a contact starts


class PlanExecutionError(ValueError):
    """A plan that cannot be executed (wrong format, broken rules such as forces outside the cone)."""


# ------------------------------------------------------------------------------------------------ config
@dataclass(frozen=True, kw_only=True)
class ExecutionConfig:
    """How a plan is executed (``job.execution``): timing, make/break motions, closed-loop gains."""

    approach_s: float = 1.0  # s, before the first step: the fingers go from home to their first surfaces
    rest_pause_s: float = 0.4  # s, added at each step where the desired object is at rest (mode held)
    hold_s: float = 0.5  # s, after the last step, its mode held; the final errors are measured then
    clearance: float = 0.03  # m, stand-off of make/break motions from the cube's surfaces
    retreat_fraction: float = 0.2  # share of a free window spent retreating along the normal
    approach_fraction: float = 0.3  # share of a free window spent approaching along the normal
    home_offset: list[float] = field(default_factory=lambda: [0.0, 0.14, -0.18])  # m, tip home from its
    # finger's base in the finger's yawed frame (clear of the cube anywhere in the task range)
    kp_position: float = 100.0  # 1/s^2, closed loop: object position feedback (times the mass)
    kd_position: float = 20.0  # 1/s
    kp_orientation: float = 100.0  # 1/s^2, orientation feedback (times the inertia)
    kd_orientation: float = 20.0  # 1/s
    ki_position: float = 1000.0  # 1/s^3, closed loop: integral of the position error (times the mass)
    ki_orientation: float = 1000.0  # 1/s^3, integral of the orientation error (times the inertia)
    integral_limit: float = 4.0  # N, bound of the integral force (and of the integral moment times 5 cm)
    distribution: WrenchDistributionConfig = field(default_factory=WrenchDistributionConfig)
    sample_rate_hz: float = 50.0  # object pose samples written to the plan's execution section
    frame_every_s: float = 0.1  # s between rendered frames (where frames are asked for)
    frame_size: list[int] = field(default_factory=lambda: [320, 240])  # pixels, width and height

    def __post_init__(self) -> None:
        at_least(self, 0, "rest_pause_s", "hold_s", "kp_position", "kd_position")
        at_least(self, 0, "kp_orientation", "kd_orientation", "ki_position", "ki_orientation")
        at_least(self, 0, "integral_limit")
        positive(self, "approach_s", "clearance", "sample_rate_hz", "frame_every_s")
        for key in ("retreat_fraction", "approach_fraction"):
            value = getattr(self, key)
            require(0 <= value < 0.5, key, f"must be in [0, 0.5), got {value}")
        ok = len(self.home_offset) == 3 and all(math.isfinite(v) for v in self.home_offset)
        require(ok, "home_offset", f"must be [x, y, z] (m), got {self.home_offset}")
        ok = len(self.frame_size) == 2 and all(int(v) >= 16 for v in self.frame_size)
        require(ok, "frame_size", f"must be [width, height] >= 16 pixels, got {self.frame_size}")


@dataclass(frozen=True, kw_only=True)
class SuccessConfig:
    """When an execution succeeds (``job.success``): final pose near the goal, on the ground where planned."""

    position_tol: float = 0.01  # m, final cube position within this of the goal
    orientation_tol_deg: float = 10.0  # deg, final orientation within this of the goal
    ground_tol: float = 0.005  # m, a corner that the plan keeps on the ground rises at most this

    def __post_init__(self) -> None:
        positive(self, "position_tol", "orientation_tol_deg", "ground_tol")


# ------------------------------------------------------------------------------------------------ the plan
@dataclass
class ExecutionPlan:
    """The arrays of a manipulation plan that its execution needs (T steps, F = 2 fingers; SI, see the
    plan format: points and normals object frame, forces and motion world frame)."""

    dt: float
    pose: np.ndarray  # (T, 7)
    R: np.ndarray  # (T, 3, 3)
    v: np.ndarray  # (T, 3)
    w: np.ndarray  # (T, 3)
    a: np.ndarray  # (T, 3)
    dw: np.ndarray  # (T, 3)
    surfaces: np.ndarray  # (T, F) surface id, -1 free
    points: np.ndarray  # (T, F, 3) object frame
    forces: np.ndarray  # (T, F, 3) world frame, on the object
    normals: dict[int, np.ndarray]  # surface id -> (3,) inward normal, object frame
    tangents: dict[int, np.ndarray]  # surface id -> (2, 3), object frame
    size: np.ndarray
    mass: float
    inertia: np.ndarray  # (3, 3) object frame
    mu: float
    mu_env: float
    ground_points: list[np.ndarray]  # per step, (C_t, 3) corners on the ground, object frame
    goal_pose: np.ndarray
    primitives: list[str]

    @property
    def n_steps(self) -> int:
        return len(self.pose)

    @classmethod
    def from_plan(cls, plan: dict) -> ExecutionPlan:
        """The execution arrays of a plan dict, after the independent check of every rule of its format.

        Raises:
            PlanExecutionError: the plan is not a manipulation plan of two fingers, or breaks a rule of its
                format (the message lists the first violations, e.g. ``[coulomb cone]``).
        """
        from contactplan.plans import MANIPULATION_SCHEMA, check_plan

        schema = plan.get("schema") if isinstance(plan, dict) else None
        if schema != MANIPULATION_SCHEMA:
            raise PlanExecutionError(
                f"the plan's schema id is {schema!r}: only {MANIPULATION_SCHEMA!r} plans (two fingers and a "
                "cube) can be executed"
            )
        violations = check_plan(plan)
        if violations:
            raise PlanExecutionError(
                f"the plan breaks {len(violations)} rule(s) of docs/manipulation_plan.md and is not "
                f"executed: {'; '.join(violations[:5])}"
            )
        traj, obj = plan["trajectory"], plan["object"]
        pose = np.asarray(traj["pose"], dtype=float)
        T = len(pose)
        n_fingers = len(plan["contacts"][0])
        if n_fingers != 2:
            raise PlanExecutionError(f"the plan has {n_fingers} fingers; the platform has 2")
        surfaces = np.full((T, 2), -1, dtype=int)
        points = np.zeros((T, 2, 3))
        forces = np.zeros((T, 2, 3))
        for t, step in enumerate(plan["contacts"]):
            for i, c in enumerate(step):
                if c.get("surface") is not None:
                    surfaces[t, i] = int(c["surface"])
                    points[t, i] = c["point"]
                    forces[t, i] = c["force"]
        ground = [
            np.asarray([c["point"] for c in step], dtype=float).reshape(-1, 3)
            for step in plan["environment_contacts"]
        ]
        return cls(
            dt=float(plan["task"]["dt"]),
            pose=pose,
            R=np.array([quat_to_matrix(p[3:]) for p in pose]),
            v=np.asarray(traj["linear_velocity"], dtype=float),
            w=np.asarray(traj["angular_velocity"], dtype=float),
            a=np.asarray(traj["linear_acceleration"], dtype=float),
            dw=np.asarray(traj["angular_acceleration"], dtype=float),
            surfaces=surfaces,
            points=points,
            forces=forces,
            normals={int(s["id"]): np.asarray(s["normal"], dtype=float) for s in plan["surfaces"]},
            tangents={int(s["id"]): np.asarray(s["tangents"], dtype=float) for s in plan["surfaces"]},
            size=np.asarray(obj["size"], dtype=float),
            mass=float(obj["mass"]),
            inertia=np.asarray(obj["inertia"], dtype=float),
            mu=float(obj["mu"]),
            mu_env=float(obj["mu_env"]),
            ground_points=ground,
            goal_pose=np.asarray(plan["task"]["goal_pose"], dtype=float),
            primitives=list(plan["task"]["primitives"]),
        )


# ------------------------------------------------------------------------------------------------ timing
class Timeline:
    """Execution time (s from the start) against plan steps.

    The run starts with ``approach_s`` (the object at rest at step 0, the fingers going to their first
    surfaces); each step k where the desired object is at rest gets a pause of ``rest_pause_s`` in which its
    mode is held (make/break motions need time that a 0.1 s step does not give); between step k and k + 1
    the plan's ``dt`` runs at the plan's speed; after the last step its mode is held for ``hold_s``.
    ``start[k]`` is where step k (its pause) begins, ``move[k]`` where the motion to step k + 1 begins.
    """

    def __init__(self, plan: ExecutionPlan, cfg: ExecutionConfig) -> None:
        T = plan.n_steps
        rest = (
            (np.linalg.norm(plan.v, axis=1) <= _REST_TOL)
            & (np.linalg.norm(plan.w, axis=1) <= _REST_TOL)
            & (np.linalg.norm(plan.a, axis=1) <= _REST_TOL)
            & (np.linalg.norm(plan.dw, axis=1) <= _REST_TOL)
        )
        self.rest = rest
        self.start = np.zeros(T)
        self.move = np.zeros(T)
        t = cfg.approach_s
        for k in range(T):
            self.start[k] = t
            t += cfg.rest_pause_s if rest[k] and k < T - 1 else 0.0
            self.move[k] = t
            t += plan.dt if k < T - 1 else cfg.hold_s
        self.end = t
        self.dt = plan.dt

    def locate(self, t: float) -> tuple[int, float, bool]:
        """(k, u, moving) at time t: before step 0 k = -1; in step k's pause u = 0 and moving False; between
        k and k + 1 u in [0, 1) and moving True; in the final hold k = T - 1 and moving False."""
        if t < self.start[0]:
            return -1, 0.0, False
        k = int(np.searchsorted(self.start, t, side="right") - 1)
        if k >= len(self.start) - 1 or t < self.move[k]:
            return k, 0.0, False
        return k, min((t - self.move[k]) / self.dt, 1.0), True


def _hermite(u: float) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite basis (h00, h10, h01, h11) at u and its derivative in u."""
    u2, u3 = u * u, u * u * u
    h = np.array([2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, -2 * u3 + 3 * u2, u3 - u2])
    dh = np.array([6 * u2 - 6 * u, 3 * u2 - 4 * u + 1, -6 * u2 + 6 * u, 3 * u2 - 2 * u])
    return h, dh


def desired_object(plan: ExecutionPlan, k: int, u: float, moving: bool) -> tuple[np.ndarray, ...]:
    """Desired (position (3,), R (3, 3), v (3,), w (3,)) of the object, world frame, at (k, u) of a
    ``Timeline``: cubic Hermite between samples in position and in the angle about the step's rotation
    axis (the primitives turn about a fixed axis), the samples' velocities as end slopes."""
    k0 = max(k, 0)
    if not moving:
        return plan.pose[k0, :3].copy(), plan.R[k0].copy(), np.zeros(3), np.zeros(3)
    h, dh = _hermite(u)
    dt = plan.dt
    p0, p1 = plan.pose[k0, :3], plan.pose[k0 + 1, :3]
    v0, v1 = plan.v[k0], plan.v[k0 + 1]
    pos = h[0] * p0 + h[1] * dt * v0 + h[2] * p1 + h[3] * dt * v1
    vel = (dh[0] * p0 + dh[1] * dt * v0 + dh[2] * p1 + dh[3] * dt * v1) / dt
    R0 = plan.R[k0]
    phi = log3(R0.T @ plan.R[k0 + 1])
    theta = float(np.linalg.norm(phi))
    if theta < 1e-12:
        return pos, R0.copy(), vel, np.zeros(3)
    axis_b = phi / theta
    axis_w = R0 @ axis_b
    s0, s1 = float(plan.w[k0] @ axis_w), float(plan.w[k0 + 1] @ axis_w)
    sigma = h[1] * dt * s0 + h[2] * theta + h[3] * dt * s1
    dsigma = (dh[1] * dt * s0 + dh[2] * theta + dh[3] * dt * s1) / dt
    return pos, R0 @ exp3(axis_b * sigma), vel, axis_w * dsigma


# ------------------------------------------------------------------------------------------------ motions
def _box_sdf(p: np.ndarray, half: np.ndarray) -> float:
    dx, dy, dz = abs(p[0]) - half[0], abs(p[1]) - half[1], abs(p[2]) - half[2]
    outside = math.sqrt(max(dx, 0.0) ** 2 + max(dy, 0.0) ** 2 + max(dz, 0.0) ** 2)
    return outside + min(max(dx, dy, dz), 0.0)


def push_out(p: np.ndarray, half: np.ndarray, distance: float) -> np.ndarray:
    """``p`` (object frame) moved out along the ray from the centre until it is ``distance`` from the box."""
    if _box_sdf(p, half) >= distance:
        return p
    norm = float(np.linalg.norm(p))
    direction = p / norm if norm > 1e-9 else np.array([0.0, 0.0, 1.0])
    lo, hi = 0.0, float(np.linalg.norm(half)) + distance + 1.0
    for _ in range(24):  # 1 m / 2^24: well below a micrometre
        mid = 0.5 * (lo + hi)
        if _box_sdf(direction * mid, half) < distance:
            lo = mid
        else:
            hi = mid
    return direction * hi


class FreeMotion:
    """A make/break motion of one fingertip in the object frame: retreat along the left surface's normal,
    go around the cube at ``clearance``, approach the next surface along its normal (minimum-jerk timing).

    Args:
        start: (3,) tip centre where the window begins, object frame, m.
        start_normal: (3,) outward normal of the surface the tip leaves, or None (it starts free).
        target: (3,) tip centre on the next contact, object frame, or None (park after the retreat).
        target_normal: (3,) outward normal of the next surface (with ``target``).
        t0, t1: the window, s of execution time.
        half: (3,) half edges of the cube, m.
        cfg: the execution settings (clearance and fractions).
    """

    def __init__(
        self,
        start: np.ndarray,
        start_normal: np.ndarray | None,
        target: np.ndarray | None,
        target_normal: np.ndarray | None,
        t0: float,
        t1: float,
        half: np.ndarray,
        cfg: ExecutionConfig,
    ) -> None:
        self.t0, self.t1, self.half = t0, max(t1, t0 + 1e-6), half
        self.distance = TIP_RADIUS + cfg.clearance  # of the tip centre from the box
        out = start + cfg.clearance * start_normal if start_normal is not None else start
        self.fr = cfg.retreat_fraction if start_normal is not None else 0.0
        if target is None:
            self.fa = 0.0
            self.points = [start, out, out, out]
            return
        near = target + cfg.clearance * target_normal
        self.fa = cfg.approach_fraction
        transit = [out]
        if start_normal is not None and float(start_normal @ target_normal) < -0.5:
            top = np.array([0.0, 0.0, half[2] + self.distance])  # opposite faces: over the top
            transit.append(top)
        transit.append(near)
        self.points = [start, *transit, target]
        self._transit = np.array(transit)
        lengths = np.linalg.norm(np.diff(self._transit, axis=0), axis=1)
        self._cum = np.concatenate([[0.0], np.cumsum(lengths)])

    @staticmethod
    def _min_jerk(s: float) -> float:
        s = min(max(s, 0.0), 1.0)
        return s * s * s * (10 - 15 * s + 6 * s * s)

    def position(self, t: float) -> np.ndarray:
        """Tip centre (3,) at execution time t, object frame."""
        u = (t - self.t0) / (self.t1 - self.t0)
        start, out = self.points[0], self.points[1]
        if self.fr > 0 and u < self.fr:
            return start + self._min_jerk(u / self.fr) * (out - start)
        if self.fa == 0.0 and len(self.points) == 4 and np.all(self.points[1] == self.points[-1]):
            return out.copy()
        if u >= 1.0 - self.fa:
            near, target = self.points[-2], self.points[-1]
            return near + self._min_jerk((u - (1.0 - self.fa)) / self.fa) * (target - near)
        s = self._min_jerk((u - self.fr) / max(1.0 - self.fr - self.fa, 1e-9))
        total = self._cum[-1]
        if total < 1e-12:
            return self._transit[0].copy()
        d = s * total
        j = min(int(np.searchsorted(self._cum, d, side="right") - 1), len(self._transit) - 2)
        frac = (d - self._cum[j]) / max(self._cum[j + 1] - self._cum[j], 1e-12)
        p = self._transit[j] + frac * (self._transit[j + 1] - self._transit[j])
        return push_out(p, self.half, self.distance)


# ------------------------------------------------------------------------------------------------ results
@dataclass
class ExecutionResult:
    """What one execution measured (SI units unless named)."""

    simulator: str
    mode: str
    success: bool
    final_position_error_m: float
    final_orientation_error_deg: float
    tracking_position_error_mean_m: float
    tracking_position_error_max_m: float
    tracking_orientation_error_mean_deg: float
    tip_tracking_error_mean_m: float  # |r_c - r| over the planned contacts
    slip_max_m: float  # largest tangential drift of a tip on its surface during a planned contact
    unplanned_contact_s: float  # time with any unplanned contact (links on the cube, fingers, ground)
    unplanned_contacts: dict[str, float]  # seconds per kind
    missed_contact_s: float  # time a planned tip contact did not touch the cube
    ground_lift_max_m: float  # highest rise of a corner the plan keeps on the ground
    peak_torque_Nm: float
    duration_s: float
    wall_time_s: float
    object_samples: np.ndarray  # (S, 8) [t, x, y, z, qx, qy, qz, qw]
    frames: list[np.ndarray] = field(default_factory=list, repr=False)

    def reason(self, success_cfg: SuccessConfig) -> str:
        if self.success:
            return "reached the goal"
        why = []
        if self.final_position_error_m > success_cfg.position_tol:
            why.append(f"position error {self.final_position_error_m * 100:.1f} cm")
        if self.final_orientation_error_deg > success_cfg.orientation_tol_deg:
            why.append(f"orientation error {self.final_orientation_error_deg:.1f} deg")
        if self.ground_lift_max_m > success_cfg.ground_tol:
            why.append(f"left the ground by {self.ground_lift_max_m * 1000:.1f} mm")
        return ", ".join(why) or "failed"

    def section(self, success_cfg: SuccessConfig, dt: float) -> dict[str, Any]:
        """This run as an entry of the plan file's ``execution`` list (docs/manipulation_plan.md)."""
        return {
            "simulator": self.simulator,
            "mode": self.mode,
            "dt": float(dt),
            "success": bool(self.success),
            "duration_s": float(self.duration_s),
            "position_tol": success_cfg.position_tol,
            "orientation_tol_deg": success_cfg.orientation_tol_deg,
            "ground_tol": success_cfg.ground_tol,
            "final_position_error": float(self.final_position_error_m),
            "final_orientation_error_deg": float(self.final_orientation_error_deg),
            "ground_lift_max": float(self.ground_lift_max_m),
            "slip_max": float(self.slip_max_m),
            "unplanned_contact_s": float(self.unplanned_contact_s),
            "peak_torque_Nm": float(self.peak_torque_Nm),
            "object": self.object_samples,
        }


def rotation_angle_deg(R: np.ndarray) -> float:
    """Angle (deg) of a rotation matrix."""
    return float(np.degrees(np.linalg.norm(log3(R))))


# ------------------------------------------------------------------------------------------------ executor
class PlanExecutor:
    """Executes an ``ExecutionPlan`` in a ``FingerSimulator`` with the impedance controller.

    ``open_loop`` (the paper's): the references follow the desired object motion, the forces are the plan's.
    ``closed_loop``: the references follow the measured cube (a tip in contact stays on its planned point of
    the real cube), and the plan's finger wrench plus a PD wrench on the measured pose and twist error
    (``kp_* / kd_*``, times the mass and the world inertia) is distributed over the fingers in contact by
    ``WrenchDistribution`` (the friction cones, a minimum push). Free fingers follow ``FreeMotion`` windows.

    Args:
        robot: the platform (kinematics, gravity).
        controller: the eq. 3 impedance controller.
        cfg: ``ExecutionConfig``.
        success: ``SuccessConfig``.
    """

    def __init__(
        self,
        robot: TwoFingerPlatform,
        controller: ImpedanceController,
        cfg: ExecutionConfig,
        success: SuccessConfig,
    ) -> None:
        self.robot, self.controller, self.cfg, self.success = robot, controller, cfg, success

    def home_tips(self) -> np.ndarray:
        """(2, 3) world positions of the tips before a plan starts (``home_offset`` from each base)."""
        out = np.empty((2, 3))
        for i in range(2):
            yaw = np.deg2rad(self.robot.base_yaws_deg[i])
            c, s = np.cos(yaw), np.sin(yaw)
            rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            out[i] = self.robot.base_positions[i] + rot @ np.asarray(self.cfg.home_offset, dtype=float)
        return out

    def home_posture(self) -> np.ndarray:
        """(2, 3) joint positions that put the tips at ``home_tips`` (IK)."""
        tips = self.home_tips()
        return np.array(
            [self.robot.inverse_kinematics(i, tips[i], q0=self.robot.q_nominal[i])[0] for i in range(2)]
        )

    def run(
        self,
        plan: ExecutionPlan,
        sim: FingerSimulator,
        *,
        mode: str,
        simulator_name: str,
        frames: bool = False,
    ) -> ExecutionResult:
        """Reset the scene to the plan's first pose and execute the whole plan; measure as it goes."""
        import time as _time

        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        wall0 = _time.perf_counter()
        cfg = self.cfg
        timeline = Timeline(plan, cfg)
        half = plan.size / 2
        closed = mode == "closed_loop"
        dist = WrenchDistribution(cfg.distribution, mu=plan.mu) if closed else None
        sim.reset(self.home_posture(), plan.pose[0])
        T = plan.n_steps
        # free windows per finger: (t0, t1, index of the step before (or -1), index of the next contact or T)
        windows: list[list[tuple[float, float, int, int]]] = [[], []]
        for i in range(2):
            k = 0
            while k < T:
                if plan.surfaces[k, i] >= 0:
                    k += 1
                    continue
                a = k
                while k < T and plan.surfaces[k, i] < 0:
                    k += 1
                t0 = 0.0 if a == 0 else timeline.start[a]
                t1 = timeline.start[k] if k < T else timeline.end
                windows[i].append((t0, t1, a - 1, k))
            if plan.surfaces[0, i] >= 0:
                windows[i].insert(0, (0.0, timeline.start[0], -1, 0))
        motions: list[dict[int, FreeMotion]] = [{}, {}]

        n_ticks = int(round(timeline.end / sim.dt))
        sample_every = max(1, int(round(1.0 / (cfg.sample_rate_hz * sim.dt))))
        frame_every = max(1, int(round(cfg.frame_every_s / sim.dt)))
        samples, frame_list = [], []
        pos_err, ori_err, tip_err = [], [], []
        unplanned: dict[str, float] = {}
        unplanned_ticks = missed_ticks = 0
        lift_max = 0.0
        peak_tau = 0.0
        slip_max = 0.0
        slip_ref: list[np.ndarray | None] = [None, None]
        contact_since = [-1.0, -1.0]
        mass, inertia = plan.mass, plan.inertia
        int_p, int_r = np.zeros(3), np.zeros(3)  # closed loop: integrals of the pose errors (m s, rad s)
        zeros = np.zeros((2, 3))
        for tick in range(n_ticks + 1):
            t = tick * sim.dt
            st = sim.state()
            k, u, moving = timeline.locate(t)
            p_d, R_d, v_d, w_d = desired_object(plan, k, u, moving)
            p_m = st.object_pose[:3]
            R_m = quat_to_matrix(st.object_pose[3:])
            # the references follow the desired object in both modes (the fingertip springs then pull the
            # cube along its plan); the closed loop corrects the forces from the measured state
            p_x, R_x, v_x, w_x = p_d, R_d, v_d, w_d
            tip_state = self.controller.tip_state(st.q, st.dq)
            tips = tip_state[0]
            r_c, rdot_c, f_c = zeros.copy(), zeros.copy(), zeros.copy()
            in_contact: list[int] = []
            ks = max(k, 0)
            for i in range(2):
                sid = plan.surfaces[ks, i] if k >= 0 else -1
                if sid >= 0:
                    n_out = -plan.normals[sid]
                    p_obj = plan.points[ks, i] + TIP_RADIUS * n_out
                    if moving:
                        same = plan.surfaces[ks + 1, i] == sid
                        f_next = plan.forces[ks + 1, i] if same else np.zeros(3)
                        f = (1 - u) * plan.forces[ks, i] + u * f_next
                    else:
                        f = plan.forces[ks, i]
                    lever = R_x @ p_obj
                    r_c[i] = p_x + lever
                    rdot_c[i] = v_x + np.cross(w_x, lever)
                    f_c[i] = f
                    in_contact.append(i)
                    if contact_since[i] < 0:
                        contact_since[i] = t
                        slip_ref[i] = None
                    continue
                contact_since[i] = -1.0
                win = next(
                    j
                    for j, w in enumerate(windows[i])
                    if w[0] <= t + 1e-12 and (t < w[1] or w[1] >= timeline.end - 1e-12)
                )
                if win not in motions[i]:
                    t0, t1, before, after = windows[i][win]
                    start = R_x.T @ (tips[i] - p_x)
                    start_n = -plan.normals[plan.surfaces[before, i]] if before >= 0 else None
                    if after < T:
                        sid_next = plan.surfaces[after, i]
                        tgt_n = -plan.normals[sid_next]
                        target = plan.points[after, i] + TIP_RADIUS * tgt_n
                    else:
                        target, tgt_n = None, None
                    motions[i][win] = FreeMotion(start, start_n, target, tgt_n, t0, t1, half, cfg)
                motion = motions[i][win]
                h = 1e-3
                p_obj = motion.position(t)
                dp = (motion.position(t + h) - p_obj) / h
                lever = R_x @ p_obj
                r_c[i] = p_x + lever
                rdot_c[i] = v_x + np.cross(w_x, lever) + R_x @ dp
            if closed and in_contact:
                e_p, e_v = p_d - p_m, v_d - st.object_velocity
                e_r, e_w = R_m @ log3(R_m.T @ R_d), w_d - st.object_angular_velocity
                I_w = R_m @ inertia @ R_m.T
                int_p += e_p * sim.dt
                int_r += e_r * sim.dt
                f_int = _clip_norm(mass * cfg.ki_position * int_p, cfg.integral_limit)
                t_int = _clip_norm(I_w @ (cfg.ki_orientation * int_r), cfg.integral_limit * 0.05)
                f_fb = mass * (cfg.kp_position * e_p + cfg.kd_position * e_v) + f_int
                t_fb = I_w @ (cfg.kp_orientation * e_r + cfg.kd_orientation * e_w) + t_int
                # the planned contact points on the measured cube; the planned forces turned with it
                levers = np.array([R_m @ plan.points[ks, i] for i in in_contact])
                f_ref = f_c[in_contact] @ (R_m @ R_d.T).T
                wrench = np.concatenate(
                    [f_ref.sum(axis=0) + f_fb, np.cross(levers, f_ref).sum(axis=0) + t_fb]
                )
                normals = np.array([R_m @ plan.normals[plan.surfaces[ks, i]] for i in in_contact])
                tangents = np.array([plan.tangents[plan.surfaces[ks, i]] @ R_m.T for i in in_contact])
                f_c[in_contact] = dist.solve(levers, normals, tangents, wrench, f_ref)
            tau = self.controller.torques(st.q, st.dq, r_c, rdot_c, f_c, tip_state=tip_state)
            peak_tau = max(peak_tau, float(np.abs(tau).max()))

            # measurements
            pos_err.append(float(np.linalg.norm(p_m - p_d)))
            ori_err.append(rotation_angle_deg(R_d.T @ R_m))
            for i in in_contact:
                tip_err.append(float(np.linalg.norm(r_c[i] - tips[i])))
                if t - contact_since[i] >= _SLIP_SETTLE_S:
                    local = R_m.T @ (tips[i] - p_m)
                    n_obj = plan.normals[plan.surfaces[ks, i]]
                    tang = local - (local @ n_obj) * n_obj
                    if slip_ref[i] is None:
                        slip_ref[i] = tang
                    slip_max = max(slip_max, float(np.linalg.norm(tang - slip_ref[i])))
            touching_tip = [False, False]
            bad = set()
            for c in sim.contacts():
                if c.finger is None:
                    continue
                if c.other == "cube" and c.link == "finger_tip_link":
                    touching_tip[c.finger] = True
                    if c.finger not in in_contact and not self._near_contact(plan, timeline, c.finger, t):
                        bad.add("tip_off_plan")
                elif c.other == "cube":
                    bad.add("link_on_cube")
                elif c.other == "ground":
                    bad.add("finger_on_ground")
                else:
                    bad.add("finger_on_finger")
            for kind in bad:
                unplanned[kind] = unplanned.get(kind, 0.0) + sim.dt
            unplanned_ticks += bool(bad)
            missed_ticks += sum(
                1 for i in in_contact if not touching_tip[i] and t - contact_since[i] >= _SLIP_SETTLE_S
            )
            if k >= 0:
                grounded = _planned_on_ground(plan, ks, moving)
                if len(grounded):
                    heights = (grounded @ R_m.T + p_m)[:, 2]
                    lift_max = max(lift_max, float(heights.max()))
            if tick % sample_every == 0:
                samples.append([t, *st.object_pose])
            if frames and tick % frame_every == 0:
                image = sim.render(
                    width=int(cfg.frame_size[0]),
                    height=int(cfg.frame_size[1]),
                    target=np.array([p_m[0], p_m[1], 0.1]),
                    distance=0.55,
                    yaw=35.0,
                    pitch=-30.0,
                )
                if image is not None:
                    frame_list.append(image)
            if tick < n_ticks:
                sim.step(tau)

        final = sim.state().object_pose
        goal_R = quat_to_matrix(plan.goal_pose[3:])
        pos_final = float(np.linalg.norm(final[:3] - plan.goal_pose[:3]))
        ori_final = rotation_angle_deg(goal_R.T @ quat_to_matrix(final[3:]))
        ok = (
            pos_final <= self.success.position_tol
            and ori_final <= self.success.orientation_tol_deg
            and lift_max <= self.success.ground_tol
        )
        return ExecutionResult(
            simulator=simulator_name,
            mode=mode,
            success=bool(ok),
            final_position_error_m=pos_final,
            final_orientation_error_deg=ori_final,
            tracking_position_error_mean_m=float(np.mean(pos_err)),
            tracking_position_error_max_m=float(np.max(pos_err)),
            tracking_orientation_error_mean_deg=float(np.mean(ori_err)),
            tip_tracking_error_mean_m=float(np.mean(tip_err)) if tip_err else float("nan"),
            slip_max_m=slip_max,
            unplanned_contact_s=unplanned_ticks * sim.dt,
            unplanned_contacts=unplanned,
            missed_contact_s=missed_ticks * sim.dt,
            ground_lift_max_m=lift_max,
            peak_torque_Nm=peak_tau,
            duration_s=timeline.end,
            wall_time_s=_time.perf_counter() - wall0,
            object_samples=np.asarray(samples, dtype=float),
            frames=frame_list,
        )

    @staticmethod
    def _near_contact(plan: ExecutionPlan, timeline: Timeline, finger: int, t: float) -> bool:
        """Whether a planned contact of ``finger`` starts or ends within ``_GRACE_S`` of time t."""
        for dt in (-_GRACE_S, _GRACE_S):
            k, _, _ = timeline.locate(t + dt)
            if k >= 0 and plan.surfaces[k, finger] >= 0:
                return True
        return False


def _clip_norm(v: np.ndarray, limit: float) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v if n <= limit else v * (limit / n)


def _planned_on_ground(plan: ExecutionPlan, k: int, moving: bool) -> np.ndarray:
    """(C, 3) corners (object frame) on the ground at step k and, while moving, also at step k + 1."""
    here = plan.ground_points[k]
    if not moving or len(here) == 0:
        return here
    there = plan.ground_points[k + 1]
    if len(there) == 0:
        return there
    keep = [p for p in here if np.min(np.linalg.norm(there - p, axis=1)) < 1e-6]
    return np.asarray(keep, dtype=float).reshape(-1, 3)


def pose_error(pose: np.ndarray, goal: np.ndarray) -> tuple[float, float]:
    """(position error m, orientation error deg) of a (7,) pose against a (7,) goal."""
    pos = float(np.linalg.norm(np.asarray(pose[:3]) - np.asarray(goal[:3])))
    ori = rotation_angle_deg(quat_to_matrix(goal[3:]).T @ quat_to_matrix(pose[3:]))
    return pos, ori


__all__ = [
    "MODES",
    "ExecutionConfig",
    "SuccessConfig",
    "ExecutionPlan",
    "ExecutionResult",
    "PlanExecutionError",
    "PlanExecutor",
    "Timeline",
    "FreeMotion",
    "desired_object",
    "push_out",
    "pose_error",
]
