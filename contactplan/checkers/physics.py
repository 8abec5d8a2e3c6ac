"""Checker ``physics``: a stepping-stone plan is feasible when Solo12 executes it in the simulator."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from contactplan.config import at_least, configure, positive
from contactplan.controllers.gait import JumpGait
from contactplan.controllers.whole_body import WholeBodyConfig
from contactplan.registry import CHECKERS


@dataclass(frozen=True, kw_only=True)
class PhysicsCheckConfig:
    """Parameters of :class:`PhysicsCheck` (``checker=physics``); the execution keys are those of
    ``controllers.locomotion.JumpMPCExecutor`` (see its Args)."""

    name: str = "physics"
    gait: JumpGait = field(default_factory=JumpGait)
    # Swing feet track world targets from the measured base pose (the controller's own default is off).
    controller: WholeBodyConfig = field(default_factory=lambda: WholeBodyConfig(swing_world=True))
    replan_period: float = 0.05  # s between MPC solves
    success_checks: int = 15  # consecutive checks on the goal stones that make a success
    check_period: float = 0.025  # s between checks
    stone_margin: float = 0.01  # m beyond the stone radius that still counts as on the stone
    min_base_height: float = 0.08  # m above the lowest foothold under which the robot has fallen
    extra_time: float = 0.5  # s after the last landing and the checks before a timeout
    leg_drop: float = 0.22  # m, the largest CoM height above a swing foot's target (the legs' reach)
    half_knot_lead: bool = True  # MPC x0 / CoM reference half a knot ahead (semi-implicit positions)
    acceleration_feedforward: bool = True  # the planned forces' CoM acceleration enters the WBC
    landing_blend: float = 0.05  # s from the touch-down base orientation to level

    def __post_init__(self) -> None:
        positive(self, "replan_period", "check_period", "leg_drop")
        at_least(self, 1, "success_checks")
        at_least(self, 0, "stone_margin", "extra_time", "landing_blend")


@CHECKERS.register("physics", config=PhysicsCheckConfig)
class PhysicsCheck:
    """A plan is feasible when Solo12 executes it in the simulator (the paper's dynamic check).

    Jump-gait MPC on the centroidal ADMM (the search's ``solver``) and whole-body control, 1 kHz, with the
    success test of SPEC.md (``controllers/locomotion.py``).

    Args:
        cfg: the gait, the whole-body gains and the execution parameters (``PhysicsCheckConfig``; or its
            keys as keywords).
        robot: Solo12 (``robots/solo12.py``).
        simulator: a ``simulators/`` backend.
    """

    def __init__(
        self, cfg: PhysicsCheckConfig | None = None, *, robot: Any, simulator: Any, **params: Any
    ) -> None:
        from contactplan.controllers.locomotion import JumpMPCExecutor
        from contactplan.controllers.whole_body import WholeBodyController

        if robot is None or simulator is None:
            raise ValueError(
                "checker 'physics' needs a robot and a simulator (robot=solo12, simulator=pybullet|mujoco)"
            )
        cfg = configure(PhysicsCheckConfig, cfg, params)
        self.cfg = cfg
        self.gait = cfg.gait
        self.executor = JumpMPCExecutor(
            robot=robot,
            simulator=simulator,
            controller=WholeBodyController(cfg.controller, robot=robot),
            gait=self.gait,
            replan_period=cfg.replan_period,
            success_checks=cfg.success_checks,
            check_period=cfg.check_period,
            stone_margin=cfg.stone_margin,
            min_base_height=cfg.min_base_height,
            extra_time=cfg.extra_time,
            leg_drop=cfg.leg_drop,
            half_knot_lead=cfg.half_knot_lead,
            acceleration_feedforward=cfg.acceleration_feedforward,
            landing_blend=cfg.landing_blend,
        )

    def check(self, terrain: Any, jumps: list[tuple[int, int, int, int]], solver: Any) -> Any:
        """Execute ``jumps`` on ``terrain``; the result has ``feasible``, ``score`` and ``time_s``."""
        return self.executor.run(terrain, jumps, solver)
