"""Checker ``physics``: a stepping-stone plan is feasible when Solo12 executes it in the simulator."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

from contactplan.config import configure
from contactplan.controllers.gait import JumpGait
from contactplan.controllers.locomotion import ExecutionConfig
from contactplan.controllers.whole_body import WholeBodyConfig
from contactplan.registry import CHECKERS


@dataclass(frozen=True, kw_only=True)
class PhysicsCheckConfig(ExecutionConfig):
    """Parameters of :class:`PhysicsCheck` (``checker=physics``): the gait, the whole-body gains and the
    execution keys of ``controllers.locomotion.ExecutionConfig``."""

    name: str = "physics"
    gait: JumpGait = field(default_factory=JumpGait)
    # Swing feet track world targets from the measured base pose (the controller's own default is off).
    controller: WholeBodyConfig = field(default_factory=lambda: WholeBodyConfig(swing_world=True))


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
        execution = {f.name: getattr(cfg, f.name) for f in fields(ExecutionConfig)}
        self.executor = JumpMPCExecutor(
            ExecutionConfig(**execution),
            robot=robot,
            simulator=simulator,
            controller=WholeBodyController(cfg.controller, robot=robot),
            gait=self.gait,
        )

    def check(self, terrain: Any, jumps: list[tuple[int, int, int, int]], solver: Any) -> Any:
        """Execute ``jumps`` on ``terrain``; the result has ``feasible``, ``score`` and ``time_s``."""
        return self.executor.run(terrain, jumps, solver)
