"""The cube manipulation problem: which finger touches which surface in each segment of a desired motion."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from contactplan.config import at_least, configure, one_of, positive, require
from contactplan.geometry import pose_to_matrix
from contactplan.problems.base import Evaluation
from contactplan.problems.cube.box import Box
from contactplan.problems.cube.dynamics import ObjectDynamics, object_dynamics
from contactplan.problems.cube.modes import FREE, Mode, successors
from contactplan.problems.cube.motion import (
    DEFAULT_RANGES,
    PRIMITIVE_PARAMETERS,
    DesiredTrajectory,
    check_primitives,
    classify_primitive,
    desired_trajectory,
    sample_key_poses,
)
from contactplan.problems.cube.rollout import integration_reward, segment_tracking_errors
from contactplan.registry import PROBLEMS


@dataclass
class CubeTask:
    """One planning task: a desired motion of the box; implements the SearchProblem protocol.

    A state is the tuple of modes chosen for the segments so far (a mode gives each finger a surface
    index or FREE); the root is the empty tuple, with both fingers free before the first segment.
    A state is terminal when every segment has a mode; the solver then checks it.
    ``timing`` adds up, over the search, the seconds spent in reachability checks (``reachability_s``,
    the robot's IK and collision tests) and in each phase of the solver (``solver_<phase>_s``).
    """

    box: Box
    trajectory: DesiredTrajectory
    dynamics: ObjectDynamics
    primitives: list[str]
    seed: int | None
    robot: Any = None
    n_fingers: int = 2
    reward_scale: float = 0.5
    reward: str = "residual"
    timing: dict[str, float] = field(default_factory=dict, repr=False)
    _reach: dict[int, np.ndarray] = field(default_factory=dict, repr=False)
    _reach_warm_start: dict = field(default_factory=dict, repr=False)  # the robot's, for this task only
    _can_break: np.ndarray | None = field(default=None, repr=False)
    _actions: dict[tuple[int, Mode], tuple[Mode, ...]] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        zero_acc = self.trajectory.zero_acceleration()
        d = self.trajectory.contact_duration
        self._can_break = zero_acc[::d]  # at the first step of each segment

    # --------------------------------------------------------------- SearchProblem
    @property
    def n_segments(self) -> int:
        return self.trajectory.n_segments

    def root(self) -> tuple[Mode, ...]:
        return ()

    def is_terminal(self, state: tuple[Mode, ...]) -> bool:
        return len(state) >= self.n_segments

    def actions(self, state: tuple[Mode, ...]) -> Sequence[Mode]:
        """The modes allowed next: the transition rules from the last mode, filtered by reachability in
        the next segment (they depend on the segment and the last mode only: cached on those)."""
        if self.is_terminal(state):
            return ()
        seg = len(state)
        prev = state[-1] if state else (FREE,) * self.n_fingers
        key = (seg, prev)
        hit = self._actions.get(key)
        if hit is None:
            reach = self.reachable(seg)
            hit = self._actions[key] = tuple(
                m
                for m in successors(prev, bool(self._can_break[seg]), self.box.n_surfaces)
                if all(s == FREE or reach[i, s] for i, s in enumerate(m))
            )
        return list(hit)

    def step(self, state: tuple[Mode, ...], action: Mode) -> tuple[Mode, ...]:
        return (*state, action)

    def shaped_reward(self, state: tuple[Mode, ...]) -> float:
        return 0.0

    def evaluate(self, state: tuple[Mode, ...], solver: Any) -> Evaluation:
        """Check the complete sequence with ``solver`` (e.g. ObjectADMM).

        Reward: 1 for a feasible plan; else, with ``reward: residual``, the mean over steps of
        exp(−e_t / reward_scale) with e_t = ‖force residual‖ + ‖torque residual‖ / (half edge) (N), a partial
        credit for the steps that balance; with ``reward: integration`` the reference code's reward of the
        object rolled forward under the planned wrench (``rollout.integration_reward``).
        """
        sol = solver.solve(self.dynamics, self.step_surfaces(state))
        for key, value in sol.stats.items():
            self.timing[f"solver_{key}"] = self.timing.get(f"solver_{key}", 0.0) + value
        if sol.converged:
            reward = 1.0
        elif self.reward == "integration":
            reward = integration_reward(segment_tracking_errors(self.trajectory, self.dynamics, sol))
        else:
            e = sol.force_residual + sol.torque_residual / (self.box.size[0] / 2)
            e = np.where(np.isfinite(e), e, np.inf)
            reward = float(np.mean(np.exp(-e / self.reward_scale)))
        return Evaluation(reward=reward, feasible=sol.converged, solution=sol, time_s=sol.time_s)

    # --------------------------------------------------------------- helpers
    def step_surfaces(self, state: Sequence[Mode]) -> np.ndarray:
        """(T, F) surface per step and finger (FREE = -1) of a complete state."""
        if len(state) != self.n_segments:
            raise ValueError(f"a complete plan has {self.n_segments} modes, got {len(state)}")
        return np.repeat(np.array(state, dtype=int), self.trajectory.contact_duration, axis=0)

    def reachable(self, segment: int) -> np.ndarray:
        """(F, S) which surfaces each finger reaches at every step of ``segment`` (all without a robot).

        The answer depends on this task alone: the robot's IK sweeps the task's steps in order from the
        first one, warm-started within the task only (``robot.reachable(..., warm_start=)``), so neither
        other tasks planned on the same robot before nor the order in which segments are asked change it.
        Asking for a segment first computes the earlier ones not yet computed (a search asks for them in
        order, so this costs nothing there).
        """
        if not 0 <= segment < self.n_segments:
            raise IndexError(f"segment must be in 0..{self.n_segments - 1}, got {segment}")
        if segment not in self._reach:
            t0 = time.perf_counter()
            for seg in range(len(self._reach), segment + 1):  # _reach holds segments 0..len-1
                ok = np.ones((self.n_fingers, self.box.n_surfaces), dtype=bool)
                if self.robot is not None:
                    for t in self.trajectory.segment_steps(seg):
                        ok &= self.robot.reachable(
                            self.trajectory.pose[t],
                            self.box.centers,
                            self.box.half_size,
                            warm_start=self._reach_warm_start,
                        )
                self._reach[seg] = ok
            self.timing["reachability_s"] = self.timing.get("reachability_s", 0.0) + time.perf_counter() - t0
        return self._reach[segment]


@dataclass(frozen=True, kw_only=True)
class CubeProblemConfig:
    """Parameters of :class:`CubeProblem` (``problem=cube``; paper sec. 5, SPEC "Manipulation"). m, kg, s."""

    name: str = "cube"
    size: tuple[float, float, float] = (0.1, 0.1, 0.1)  # m, box edges
    mass: float = 0.5  # kg
    mu: float = 0.8  # finger-object friction
    mu_env: float = 0.8  # object-ground friction (the reference code used 0.5)
    gravity: float = 9.81  # m/s^2
    surface_margin: float = 0.8  # an 8 cm square contact surface on each 10 cm face
    dt: float = 0.1  # s per step
    contact_duration: int = 1  # d: steps each mode lasts
    horizon: int | None = None  # optional check: T = n_primitives * (static_modes + moving_modes) * d
    primitives: list[str] = field(default_factory=lambda: ["S"])  # concatenated: [SC, SC]
    static_modes: int = 3
    moving_modes: int = 7
    # Uniform ranges of each primitive's parameters (relative to the current pose); unnamed ones keep
    # motion.DEFAULT_RANGES (S: dy +-0.10 m; SC: dx, dy +-0.05 m, yaw +-45 deg; R: yaw +-90 deg;
    # L: dz 0-0.10 m; P: pitch 0-45 deg).
    primitive_ranges: dict[str, dict[str, Any]] = field(default_factory=dict)  # prim -> param -> [lo, hi]
    initial_xy_range: float = 0.05  # m
    initial_yaw_range_deg: float = 90.0
    xy_bound: float = 0.08  # m, goals kept within +-xy_bound
    reward_scale: float = 0.5  # N: partial credit exp(-residual / scale) per step of an infeasible plan
    reward: str = "residual"  # residual | integration (the reference code's roll-forward reward)

    def __post_init__(self) -> None:
        positive(self, "mass", "mu", "gravity", "dt")
        at_least(self, 0, "mu_env", "static_modes", "initial_xy_range", "initial_yaw_range_deg")
        at_least(self, 1, "contact_duration", "moving_modes")
        ok = len(self.size) == 3 and all(s > 0 for s in self.size)
        require(ok, "size", f"must be 3 edge lengths > 0 (m), got {list(self.size)}")
        ok = 0 < self.surface_margin <= 1
        require(ok, "surface_margin", f"must be in (0, 1], got {self.surface_margin}")
        check_primitives(self.primitives, "primitives")
        one_of(self, "reward", ("residual", "integration"))
        per_primitive = (self.static_modes + self.moving_modes) * self.contact_duration
        if self.horizon is not None:
            require(
                self.horizon % self.contact_duration == 0,
                "horizon",
                f"= {self.horizon} is not a multiple of contact_duration = {self.contact_duration}",
            )
            require(
                self.horizon == per_primitive * len(self.primitives),
                "horizon",
                f"= {self.horizon} does not match {len(self.primitives)} primitive(s) of "
                f"(static_modes + moving_modes) * contact_duration = {per_primitive} steps",
            )
        for prim, bounds_of in self.primitive_ranges.items():
            check_primitives([prim], "primitive_ranges")
            for key, bounds in bounds_of.items():
                allowed = PRIMITIVE_PARAMETERS[prim]
                where = f"primitive_ranges.{prim}.{key}"
                require(key in allowed, where, f"is not a parameter of {prim}; allowed: {', '.join(allowed)}")
                ok = (
                    isinstance(bounds, Sequence)
                    and len(bounds) == 2
                    and all(isinstance(b, (int, float)) for b in bounds)
                    and bounds[0] <= bounds[1]
                )
                require(ok, where, f"must be [low, high], got {bounds!r}")


@PROBLEMS.register("cube", config=CubeProblemConfig)
class CubeProblem:
    """Two fingers and a box on a plane: draws or reads tasks and builds a :class:`CubeTask` for each.

    Units: m, kg, s, N; poses [x, y, z, qx, qy, qz, qw] in the world frame (z up, ground at z = 0).
    """

    def __init__(self, cfg: CubeProblemConfig | None = None, *, robot: Any = None, **params: Any) -> None:
        cfg = configure(CubeProblemConfig, cfg, params)
        self.cfg = cfg
        self.box = Box(
            size=tuple(float(s) for s in cfg.size),
            mass=cfg.mass,
            mu=cfg.mu,
            mu_env=cfg.mu_env,
            gravity=cfg.gravity,
            surface_margin=cfg.surface_margin,
        )
        self.primitives = list(cfg.primitives)
        ranges = {k: dict(v) for k, v in DEFAULT_RANGES.items()}
        for prim, bounds_of in cfg.primitive_ranges.items():
            for key, bounds in bounds_of.items():
                ranges[prim][key] = (float(bounds[0]), float(bounds[1]))
        self.ranges = ranges
        self.dt, self.contact_duration = cfg.dt, cfg.contact_duration
        self.static_modes, self.moving_modes = cfg.static_modes, cfg.moving_modes
        self.initial_xy_range, self.initial_yaw_range_deg = cfg.initial_xy_range, cfg.initial_yaw_range_deg
        self.xy_bound, self.reward_scale = cfg.xy_bound, cfg.reward_scale
        self.reward = cfg.reward
        self.robot = robot

    def sample_task(
        self, rng: np.random.Generator, *, seed: int | None = None, primitives: Sequence[str] | None = None
    ) -> CubeTask:
        """Draw the initial pose and each primitive's goal from ``rng``."""
        primitives = check_primitives(primitives or self.primitives)
        key_poses = sample_key_poses(
            rng,
            primitives,
            self.box,
            ranges=self.ranges,
            initial_xy_range=self.initial_xy_range,
            initial_yaw_range_deg=self.initial_yaw_range_deg,
            xy_bound=self.xy_bound,
        )
        return self.task(key_poses, primitives=primitives, seed=seed)

    def task(
        self,
        key_poses: np.ndarray,
        *,
        primitives: Sequence[str] | None = None,
        contact_duration: int | None = None,
        seed: int | None = None,
    ) -> CubeTask:
        """The task through given key poses (K + 1, 7): the initial pose, then one pose per primitive."""
        key_poses = np.asarray(key_poses, dtype=float)
        d = self.contact_duration if contact_duration is None else int(contact_duration)
        traj = desired_trajectory(
            key_poses,
            dt=self.dt,
            contact_duration=d,
            static_modes=self.static_modes,
            moving_modes=self.moving_modes,
        )
        if primitives is None:
            mats = [pose_to_matrix(p) for p in key_poses]
            primitives = [classify_primitive(a, b) for a, b in zip(mats[:-1], mats[1:], strict=True)]
        names = check_primitives(primitives, "task.primitives")
        return CubeTask(
            box=self.box,
            trajectory=traj,
            dynamics=object_dynamics(self.box, traj),
            primitives=names,
            seed=seed,
            robot=self.robot,
            reward_scale=self.reward_scale,
            reward=self.reward,
        )


def plan_json(
    task: CubeTask,
    solution: Any,
    *,
    planner: str,
    solve_time_s: float,
    feasible: bool,
    force_tol: float | None = None,
    torque_tol: float | None = None,
    reported: Mapping[str, Any] | None = None,
) -> dict:
    """The plan of ``solution`` for ``task`` in the manipulation plan format, written by
    :func:`contactplan.plans.manipulation_plan` (forces world frame, points object frame).

    ``reported.force_error`` / ``torque_error`` are the means over steps of the solver's true residuals
    (N, N·m); ``*_max`` the worst step; ``force_tol`` / ``torque_tol`` the bounds the plan is judged by,
    where given; ``reported`` adds keys after ``solver_iterations``.
    """
    from contactplan.plans import manipulation_plan

    tr, box, dyn = task.trajectory, task.box, task.dynamics
    return manipulation_plan(
        primitives=task.primitives,
        seed=task.seed,
        dt=tr.dt,
        contact_duration=tr.contact_duration,
        key_poses=tr.key_poses,
        size=box.size,
        mass=box.mass,
        inertia=box.inertia,
        mu=box.mu,
        mu_env=box.mu_env,
        gravity=[0.0, 0.0, -box.gravity],
        surfaces=box.surfaces_json(),
        pose=tr.pose,
        linear_velocity=tr.v,
        angular_velocity=tr.w,
        linear_acceleration=tr.a,
        angular_acceleration=tr.dw,
        finger_surfaces=solution.surfaces,  # FREE (-1) for a free finger
        finger_points=solution.points,
        finger_forces=solution.forces,
        env_points=box.corners,
        env_forces=solution.env_forces,
        env_active=dyn.env_active,
        env_slide=dyn.env_slide,
        feasible=feasible,
        force_residual=solution.force_residual,
        torque_residual=solution.torque_residual,
        solve_time_s=solve_time_s,
        planner=planner,
        force_tol=force_tol,
        torque_tol=torque_tol,
        reported={"solver_iterations": int(solution.iterations), **(reported or {})},
    )
