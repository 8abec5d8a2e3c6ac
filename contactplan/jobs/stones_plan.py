"""Job ``stones_plan``: plan and execute one stepping-stone map; the plan file, a top view and frames."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from omegaconf import DictConfig

from contactplan.config import positive
from contactplan.jobs.locomotion import (
    LocomotionComponents,
    build_locomotion,
    load_or_sample_task,
    plan_stones_task,
)
from contactplan.jobs.trials import task_seed, write_table
from contactplan.plans import save_plan
from contactplan.registry import JOBS

log = logging.getLogger(__name__)


PLAN_COLUMNS = [
    "seed",
    "status",
    "success",
    "found",
    "exec_success",
    "valid",
    "time_s",
    "checks",
    "physics_checks",
    "gate_rejected",
    "stopped_by",
    "jumps",
    "reason",
    "peak_torque_Nm",
]


@dataclass(frozen=True, kw_only=True)
class StonesPlanJobConfig:
    """Job ``stones_plan``: one stepping-stone map from ``seed`` (or ``task_file``)."""

    reads: ClassVar[tuple[str, ...]] = ("problem", "robot", "method", "checker", "simulator", "task_file")
    name: str = "stones_plan"
    frames: bool = True  # replay the plan with the simulator's offscreen renderer into frames.png
    frame_every_s: float = 0.25  # s between frames of the strip
    objective: str | None = None  # the metric a sweep optimises (returned by the run)

    def __post_init__(self) -> None:
        positive(self, "frame_every_s")


@JOBS.register("stones_plan", config=StonesPlanJobConfig)
def stones_plan_job(cfg: DictConfig, *, run_dir: Path, logger: Any) -> dict[str, float]:
    """Plan and execute one map drawn from ``seed`` (or ``task_file``, a map file or a plan file).

    Writes ``plans/plan.json`` (the stepping-stone plan format; ``rejected/plan.json`` for a plan that
    breaks a rule of the format), ``terrain.png`` (top view with the footholds), ``frames.png`` (a strip of
    the executed motion from the simulator's offscreen renderer, where one exists) and ``plan.{md,csv}``.
    Metrics: ``plan/success`` (found, valid and, with the physics check, executed to the goal: see
    ``plan_stones_task``), ``plan/found``, ``plan/valid``, ``exec/success``, ``plan/solve_time_s``,
    ``plan/dynamic_checks``, ``plan/jumps``, ``exec/peak_torque_Nm``, ``plan/unreachable`` (1: no plan can
    reach the goal under the pruning rules; the table's ``reason`` says why, and no search ran).
    """
    from contactplan.viz.stepping_stones import plot_terrain

    comp = build_locomotion(cfg)
    task = load_or_sample_task(cfg, comp, task_seed(cfg.seed, 0, 0), int(cfg.seed))
    rng = np.random.default_rng(task_seed(cfg.seed, 1, 0))
    log.info("map seed %s: start %s, goal %s", task.terrain.seed, task.terrain.start, task.terrain.goal)
    row, plan = plan_stones_task(task, comp, rng)
    write_table([row], PLAN_COLUMNS, run_dir / "plan")
    plot_terrain(
        task.terrain, run_dir / "terrain.png", jumps=plan.get("jumps"), title=f"map seed {task.terrain.seed}"
    )
    if plan:
        save_plan(plan, run_dir / plan_folder(row) / "plan.json")
        if cfg.job.frames and hasattr(comp.checker, "executor"):
            _frame_strip(comp, task, plan["jumps"], run_dir / "frames.png", cfg.job.frame_every_s)
    log.info(
        "%s in %.2f s after %d dynamic checks; execution %s",
        row["status"],
        row["time_s"],
        row["checks"],
        {True: "succeeded", None: "not run (no physics check)"}.get(
            row["exec_success"], f"failed ({row.get('reason')})"
        ),
    )
    if plan and not row["valid"]:
        log.warning("the plan breaks the plan format, written to rejected/: %s", row["violations"])
    return {
        "plan/success": float(row["success"]),
        "plan/found": float(row["found"]),
        "plan/unreachable": float(row["status"] == "unreachable"),
        "exec/success": float("nan") if row["exec_success"] is None else float(row["exec_success"]),
        "plan/valid": float(row["valid"]),
        "plan/solve_time_s": float(row["time_s"]),
        "plan/dynamic_checks": float(row["checks"]),
        "plan/jumps": float(row["jumps"]),
        "exec/peak_torque_Nm": float(row.get("peak_torque_Nm", float("nan"))),
    }


def plan_folder(row: dict[str, Any]) -> str:
    """Where a planned map's file goes in the run directory: ``plans``, or ``rejected`` when the plan
    breaks a rule of the plan format (so that ``plans/`` only ever holds valid plans)."""
    return "plans" if row["valid"] else "rejected"


def _frame_strip(comp: LocomotionComponents, task: Any, jumps: list, path: Path, every_s: float) -> None:
    """Replay the plan with offscreen rendering (the simulation is deterministic) and save a frame strip."""
    from contactplan.viz.frames import save_frame_strip

    result = comp.checker.executor.run(
        task.terrain, [tuple(j) for j in jumps], comp.solver, frame_every_s=every_s
    )
    if not result.frames:
        log.info("the %s simulator has no offscreen renderer here: no frames.png", comp.simulator_name)
        return
    save_frame_strip(result.frames, path)
