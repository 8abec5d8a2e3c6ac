"""Checker ``centroidal``: a stepping-stone plan is feasible when the centroidal ADMM solves it whole."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from contactplan.config import configure, positive, require
from contactplan.controllers.gait import JumpGait
from contactplan.registry import CHECKERS


@dataclass
class CentroidalCheckResult:
    """The offline centroidal check of a whole plan: the ADMM converged on every knot (and the legs reach).

    Attributes:
        feasible: the ADMM's dynamics violation is below its tolerance and, with a leg reach, every stance
            foot stays within it of its hip.
        score: in [0, 1], 1 / (1 + violation / tol): partial credit for the search.
        solution: the ``CentroidalSolution`` of the whole plan (K + 1 states, K forces).
        time_s: wall time of the check.
        reason: "" when feasible, else what failed ("centroidal ADMM ..." or "leg reach: ...").
        stats: ADMM iterations, dynamics violation, the largest hip-to-foot distance in stance (m).
    """

    feasible: bool
    score: float
    solution: Any
    time_s: float
    stats: dict[str, float] = field(default_factory=dict)
    reason: str = ""


@dataclass(frozen=True, kw_only=True)
class CentroidalCheckConfig:
    """Parameters of :class:`CentroidalCheck` (``checker=centroidal``)."""

    name: str = "centroidal"
    gait: JumpGait = field(default_factory=JumpGait)
    mass: float = 2.5  # kg, used only when no robot is built
    # m, largest hip-to-foot distance of a stance foot along the planned CoM path (null: not checked);
    # Solo12's thigh and shank are 0.16 m each
    leg_reach: float | None = None
    # m, the FL hip (HFE joint) from the CoM, level base (example-robot-data Solo12 standing); the other
    # legs mirror it (FR: -y, HL: -x, HR: -x -y)
    hip_offset: tuple[float, float, float] = (0.1946, 0.1014, 0.024)

    def __post_init__(self) -> None:
        positive(self, "mass")
        reach = self.leg_reach
        require(reach is None or reach > 0, "leg_reach", f"must be > 0 m or null, got {reach!r}")
        ok = len(self.hip_offset) == 3 and all(np.isfinite(self.hip_offset))
        require(ok, "hip_offset", f"must be 3 finite lengths (x, y, z), m, got {list(self.hip_offset)}")


@CHECKERS.register("centroidal", config=CentroidalCheckConfig)
class CentroidalCheck:
    """A plan is feasible when the centroidal ADMM finds forces for the whole jump sequence at once.

    Much cheaper than :class:`PhysicsCheck` (no simulation), and weaker: it ignores the whole-body
    tracking and, without ``leg_reach``, the legs' kinematics; with it, every stance foot must stay within
    ``leg_reach`` of its hip (the CoM of the solution plus ``hip_offset`` mirrored per leg, base level)
    at every knot. Used for fast ablations and as the gate in front of the physics check
    (``problem.gate``); plan files carry the same whole-plan solution.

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
        self.leg_reach = cfg.leg_reach
        hx, hy, hz = cfg.hip_offset
        self._hips = np.array([[hx, hy, hz], [hx, -hy, hz], [-hx, hy, hz], [-hx, -hy, hz]])  # FL FR HL HR

    def check(
        self, terrain: Any, jumps: list[tuple[int, int, int, int]], solver: Any
    ) -> CentroidalCheckResult:
        t0 = time.perf_counter()
        footholds = terrain.stones[np.asarray(jumps, dtype=int)]
        problem = self.gait.plan_problem(footholds, x0=self.gait.rest_state(footholds), mass=self.mass)
        sol = solver.solve(problem)
        tol = float(getattr(solver, "tol", 1e-3))
        viol = float(sol.dynamics_violation) if np.isfinite(sol.dynamics_violation) else np.inf
        feasible = bool(sol.converged)
        reason = "" if feasible else f"centroidal ADMM: dynamics violation {viol:.2e} > {tol:.0e}"
        # hip-to-foot distance of every stance foot at every knot (the CoM of the knot, base level)
        hips = sol.x[:-1, None, :3] + self._hips[None]  # (K, 4, 3)
        reach = np.where(problem.contact, np.linalg.norm(problem.feet - hips, axis=-1), 0.0)
        worst = float(reach.max()) if np.all(np.isfinite(reach)) else np.inf
        if feasible and self.leg_reach is not None and worst > self.leg_reach:
            k, n = np.unravel_index(int(np.argmax(reach)), reach.shape)
            feasible = False
            reason = (
                f"leg reach: {('FL', 'FR', 'HL', 'HR')[n]} foot {worst:.3f} m from its hip at "
                f"t = {k * problem.dt:.2f} s (> {self.leg_reach} m)"
            )
        return CentroidalCheckResult(
            feasible=feasible,
            score=1.0 / (1.0 + viol / tol),
            solution=sol,
            time_s=time.perf_counter() - t0,
            stats={"iterations": float(sol.iterations), "dynamics_violation": viol, "leg_reach_m": worst},
            reason=reason,
        )
