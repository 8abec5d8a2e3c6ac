"""Checker ``physics``: a stepping-stone plan is feasible when Solo12 executes it in the simulator."""

from __future__ import annotations

from typing import Any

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
