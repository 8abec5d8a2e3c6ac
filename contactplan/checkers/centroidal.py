"""Checker ``centroidal``: a stepping-stone plan is feasible when the centroidal ADMM solves it whole."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from contactplan.config import configure, positive
from contactplan.controllers.gait import JumpGait
from contactplan.registry import CHECKERS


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


@dataclass(frozen=True, kw_only=True)
class CentroidalCheckConfig:
    """Parameters of :class:`CentroidalCheck` (``checker=centroidal``)."""

    name: str = "centroidal"
    gait: JumpGait = field(default_factory=JumpGait)
    mass: float = 2.5  # kg, used only when no robot is built

    def __post_init__(self) -> None:
        positive(self, "mass")


@CHECKERS.register("centroidal", config=CentroidalCheckConfig)
class CentroidalCheck:
    """A plan is feasible when the centroidal ADMM finds forces for the whole jump sequence at once.

    Much cheaper than :class:`PhysicsCheck` (no simulation), and weaker: it ignores the legs' kinematics
    and the whole-body tracking. Used for fast ablations; plan files carry the same whole-plan solution.

    Args:
        cfg: the gait and the fallback mass (``CentroidalCheckConfig``; or its keys as keywords).
        robot: Solo12 (for its mass); None uses ``cfg.mass``.
    """

    def __init__(
        self,
        cfg: CentroidalCheckConfig | None = None,
        *,
        robot: Any = None,
        simulator: Any = None,
        **params: Any,
    ) -> None:
        del simulator  # accepted so that every checker builds from the same dependencies
        cfg = configure(CentroidalCheckConfig, cfg, params)
        self.cfg = cfg
        self.gait = cfg.gait
        self.mass = float(robot.mass) if robot is not None else cfg.mass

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
