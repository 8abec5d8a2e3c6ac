"""Checker ``centroidal``: a stepping-stone plan is feasible when the centroidal ADMM solves it whole."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from contactplan.config import at_least, configure, positive, require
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
    # m, least clearance between a leg (thigh and shank, 2-link IK in the vertical plane of the foot, knees
    # pointing inwards) and any stone but the foot's own, at every stance knot (null: not checked)
    leg_clearance: float | None = None
    leg_lengths: tuple[float, float] = (0.16, 0.16)  # m, thigh and shank of Solo12
    leg_offset_y: float = 0.169  # m, the leg plane from the CoM (y; the foot's lateral place standing)
    leg_radius: float = 0.015  # m, the legs' half thickness
    foot_radius: float = 0.016  # m, the foot sphere (its centre above the contact point)

    def __post_init__(self) -> None:
        positive(self, "mass")
        reach = self.leg_reach
        require(reach is None or reach > 0, "leg_reach", f"must be > 0 m or null, got {reach!r}")
        ok = len(self.leg_lengths) == 2 and all(v > 0 for v in self.leg_lengths)
        require(ok, "leg_lengths", f"must be 2 lengths > 0 (thigh, shank), m, got {list(self.leg_lengths)}")
        at_least(self, 0, "leg_radius", "foot_radius")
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
        sx, sy = np.array([1, 1, -1, -1]), np.array([1, -1, 1, -1])  # FL FR HL HR
        self._hips = np.stack([sx * hx, sy * hy, np.full(4, hz)], axis=1)
        self._leg_hips = np.stack([sx * hx, sy * cfg.leg_offset_y, np.full(4, hz)], axis=1)
        self._knee_dir = -sx  # knees point inwards: front knees back (-x), hind knees forward (+x)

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
        stats = {"iterations": float(sol.iterations), "dynamics_violation": viol, "leg_reach_m": worst}
        if self.cfg.leg_clearance is not None and feasible:
            clear, k, n, stone = self.leg_clearance(terrain, sol.x[:-1, :3], problem.feet, problem.contact)
            stats["leg_clearance_m"] = clear
            if clear < self.cfg.leg_clearance:
                feasible = False
                reason = (
                    f"leg clearance: the {('FL', 'FR', 'HL', 'HR')[n]} leg {clear:.3f} m from stone {stone} "
                    f"at t = {k * problem.dt:.2f} s (< {self.cfg.leg_clearance} m)"
                )
        return CentroidalCheckResult(
            feasible=feasible,
            score=1.0 / (1.0 + viol / tol),
            solution=sol,
            time_s=time.perf_counter() - t0,
            stats=stats,
            reason=reason,
        )

    def stance_legs_ok(self, terrain: Any, stances: Any) -> bool:
        """Whether each stance of ``stances`` ((S, 4) stone ids), held at rest (the CoM ``com_height`` above
        the stance's centre, base level), keeps every foot within ``leg_reach`` of its hip and every leg
        ``leg_clearance`` from the other stones (the checks that are configured). The static, solver-free
        part of :meth:`check`: what the policy planner asks of a candidate's stances (microseconds, no ADMM).
        """
        feet = terrain.stones[np.asarray(stances, dtype=int)]  # (S, 4, 3)
        com = feet.mean(axis=1) + np.array([0.0, 0.0, self.gait.com_height])  # (S, 3)
        if self.leg_reach is not None:
            reach = np.linalg.norm(feet - (com[:, None] + self._hips[None]), axis=-1)
            if float(reach.max()) > self.leg_reach:
                return False
        if self.cfg.leg_clearance is not None:
            clear = self.leg_clearance(terrain, com, feet, np.ones(feet.shape[:2], dtype=bool))[0]
            return clear >= self.cfg.leg_clearance
        return True

    def leg_clearance(
        self, terrain: Any, com: np.ndarray, feet: np.ndarray, contact: np.ndarray
    ) -> tuple[float, int, int, int]:
        """The least clearance (m) between a stance leg and a stone other than its foot's, over the knots.

        Each stance leg is a thigh and a shank (``leg_lengths``) from its hip (``com`` (K, 3) + the hip
        offset, base level, in the vertical plane of the foot) to the foot sphere's centre (``feet``
        (K, 4, 3) contact points, world frame), knee inwards; points along both segments are tested against
        every available stone (a vertical cylinder of the terrain's radius + ``leg_radius``): the clearance
        of a point is the larger of its horizontal gap to the cylinder and its height above the stone top,
        negative inside. Returns (clearance, knot, foot, stone); (inf, -1, -1, -1) without stance legs.
        """
        l1, l2 = self.cfg.leg_lengths
        ks, ns = np.nonzero(contact)
        if ks.size == 0:
            return np.inf, -1, -1, -1
        hip = com[ks] + self._leg_hips[ns]  # (M, 3)
        foot = feet[ks, ns] + np.array([0.0, 0.0, self.cfg.foot_radius])
        v = foot - hip
        d = np.clip(np.linalg.norm(v, axis=1), 1e-9, l1 + l2 - 1e-9)
        u = v / d[:, None]
        # the knee: thigh and shank meet on the side of knee_dir (x) in the plane of u and x
        a = (d * d + l1 * l1 - l2 * l2) / (2 * d)
        h = np.sqrt(np.maximum(l1 * l1 - a * a, 0.0))
        ex = np.zeros_like(u)
        ex[:, 0] = self._knee_dir[ns]
        perp = ex - (ex * u).sum(axis=1, keepdims=True) * u
        perp /= np.maximum(np.linalg.norm(perp, axis=1, keepdims=True), 1e-9)
        knee = hip + a[:, None] * u + h[:, None] * perp
        t = np.linspace(0.0, 1.0, 9)[None, :, None]
        pts = np.concatenate(
            [hip[:, None] + t * (knee - hip)[:, None], knee[:, None] + 0.8 * t * (foot - knee)[:, None]],
            axis=1,
        )  # (M, P, 3): the shank stops short of the foot, which stands on its stone
        ids = np.nonzero(terrain.available)[0]
        tops = terrain.stones[ids]  # (S, 3)
        gap_xy = np.linalg.norm(pts[:, :, None, :2] - tops[None, None, :, :2], axis=-1)
        gap_xy -= terrain.radius + self.cfg.leg_radius
        gap_z = pts[:, :, None, 2] - tops[None, None, :, 2]
        clear = np.maximum(gap_xy, gap_z)  # (M, P, S)
        own = np.linalg.norm(feet[ks, ns][:, None, :2] - tops[None, :, :2], axis=-1) < 1e-6  # (M, S)
        clear = np.where(own[:, None, :], np.inf, clear).min(axis=1)  # (M, S)
        m, s = np.unravel_index(int(np.argmin(clear)), clear.shape)
        return float(clear[m, s]), int(ks[m]), int(ns[m]), int(ids[s])
