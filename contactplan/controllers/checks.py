"""Dynamic checks of a stepping-stone contact plan: in physics (MPC + whole body) or centroidal only."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from contactplan.controllers.gait import JumpGait
from contactplan.registry import CHECKERS

CONTROLLER_DEFAULTS = {"swing_world": True}
"""Whole-body controller parameters of the physics check, under those that the config gives."""


@CHECKERS.register("physics")
class PhysicsCheck:
    """A plan is feasible when Solo12 executes it in the simulator (the paper's dynamic check).

    Jump-gait MPC on the centroidal ADMM (the search's ``solver``) and whole-body control, 1 kHz, with the
    success test of SPEC.md (``controllers/locomotion.py``).

    Args:
        robot: Solo12 (``robots/solo12.py``).
        simulator: a ``simulators/`` backend.
        gait: the jump gait parameters (``controllers.gait.JumpGait`` fields).
        controller: the whole-body controller's parameters (``controllers.whole_body``), over
            ``CONTROLLER_DEFAULTS``.
        replan_period, success_checks, check_period, stone_margin, min_base_height, extra_time, leg_drop,
            half_knot_lead, acceleration_feedforward, landing_blend: see ``JumpMPCExecutor``.
    """

    def __init__(
        self,
        *,
        robot: Any,
        simulator: Any,
        gait: dict | None = None,
        controller: dict | None = None,
        replan_period: float = 0.05,
        success_checks: int = 15,
        check_period: float = 0.025,
        stone_margin: float = 0.01,
        min_base_height: float = 0.08,
        extra_time: float = 0.5,
        leg_drop: float = 0.22,
        half_knot_lead: bool = True,
        acceleration_feedforward: bool = True,
        landing_blend: float = 0.05,
    ) -> None:
        from contactplan.controllers.locomotion import JumpMPCExecutor
        from contactplan.controllers.whole_body import WholeBodyController

        if robot is None or simulator is None:
            raise ValueError(
                "checker 'physics' needs a robot and a simulator (robot=solo12, simulator=pybullet|mujoco)"
            )
        self.gait = JumpGait(**(gait or {}))
        self.executor = JumpMPCExecutor(
            robot=robot,
            simulator=simulator,
            controller=WholeBodyController(robot=robot, **{**CONTROLLER_DEFAULTS, **(controller or {})}),
            gait=self.gait,
            replan_period=replan_period,
            success_checks=success_checks,
            check_period=check_period,
            stone_margin=stone_margin,
            min_base_height=min_base_height,
            extra_time=extra_time,
            leg_drop=leg_drop,
            half_knot_lead=half_knot_lead,
            acceleration_feedforward=acceleration_feedforward,
            landing_blend=landing_blend,
        )

    def check(self, terrain: Any, jumps: list[tuple[int, int, int, int]], solver: Any) -> Any:
        """Execute ``jumps`` on ``terrain``; the result has ``feasible``, ``score`` and ``time_s``."""
        return self.executor.run(terrain, jumps, solver)


@dataclass
class CentroidalCheckResult:
    """The offline centroidal check of a whole plan: the ADMM converged on every knot.

    Attributes:
        feasible: the ADMM's dynamics violation is below its tolerance.
        score: in [0, 1], 1 / (1 + violation / tol): partial credit for the search.
        solution: the ``CentroidalSolution`` of the whole plan (K + 1 states, K forces).
        time_s: wall time of the check.
    """

    feasible: bool
    score: float
    solution: Any
    time_s: float
    stats: dict[str, float] = field(default_factory=dict)


@CHECKERS.register("centroidal")
class CentroidalCheck:
    """A plan is feasible when the centroidal ADMM finds forces for the whole jump sequence at once.

    Much cheaper than :class:`PhysicsCheck` (no simulation), and weaker: it ignores the legs' kinematics
    and the whole-body tracking. Used for fast ablations; plan files carry the same whole-plan solution.

    Args:
        robot: Solo12 (for its mass); None uses ``mass``.
        gait: the jump gait parameters.
        mass: kg, used when no robot is given.
    """

    def __init__(
        self, *, robot: Any = None, simulator: Any = None, gait: dict | None = None, mass: float = 2.5
    ) -> None:
        del simulator  # accepted so that every checker builds from the same dependencies
        if mass <= 0:
            raise ValueError(f"checker.mass must be > 0 kg, got {mass}")
        self.gait = JumpGait(**(gait or {}))
        self.mass = float(robot.mass) if robot is not None else float(mass)

    def check(
        self, terrain: Any, jumps: list[tuple[int, int, int, int]], solver: Any
    ) -> CentroidalCheckResult:
        t0 = time.perf_counter()
        footholds = terrain.stones[np.asarray(jumps, dtype=int)]
        sol = self.gait.plan_centroidal(
            footholds, x0=self.gait.rest_state(footholds), mass=self.mass, solver=solver
        )
        tol = float(getattr(solver, "tol", 1e-3))
        viol = float(sol.dynamics_violation) if np.isfinite(sol.dynamics_violation) else np.inf
        return CentroidalCheckResult(
            feasible=bool(sol.converged),
            score=1.0 / (1.0 + viol / tol),
            solution=sol,
            time_s=time.perf_counter() - t0,
            stats={"iterations": float(sol.iterations), "dynamics_violation": viol},
        )
