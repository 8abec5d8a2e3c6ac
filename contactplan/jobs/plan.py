"""Job ``plan``: plan the contacts of one cube task (or every task of a task file) and write its plan."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from omegaconf import DictConfig

from contactplan.config import positive
from contactplan.jobs.manipulation import build_components, describe_row, load_task_file, plan_task
from contactplan.jobs.trials import Trial, TrialRunner, task_seed, write_table
from contactplan.registry import JOBS

log = logging.getLogger(__name__)

PLAN_COLUMNS = [
    "primitives",
    "seed",
    "status",
    "valid",
    "time_s",
    "checks",
    "force_error",
    "torque_error",
    "force_error_max",
    "torque_error_max",
    "sequence",
    "plan_file",
]


@dataclass(frozen=True, kw_only=True)
class PlanJobConfig:
    """Job ``plan``: one task drawn from ``seed`` (or every task of ``task_file``)."""

    reads: ClassVar[tuple[str, ...]] = ("problem", "robot", "method", "task_file")
    name: str = "plan"
    force_tol: float = 0.005  # N, mean force residual for a plan to count as valid (plan format)
    torque_tol: float = 0.0005  # N·m, mean torque residual
    plot: bool = True  # plots/task_XXX.png and the 3-D frames
    objective: str | None = None  # the metric a sweep optimises (returned by the run)

    def __post_init__(self) -> None:
        positive(self, "force_tol", "torque_tol")


@JOBS.register("plan", config=PlanJobConfig)
def plan_job(cfg: DictConfig, *, run_dir: Path, logger: Any) -> dict[str, float]:
    """Plan one task drawn from ``seed`` (or each task of ``task_file``); write plans/, a table and plots
    (``plots/task_XXX.png`` over time, ``plots/task_XXX_frames.png`` 3-D snapshots with the fingers).

    Metrics: ``plan/found``, ``plan/valid``, ``plan/solve_time_s``, ``plan/checks``, ``plan/force_error_N``,
    ``plan/torque_error_Nm`` (means over the tasks of the run).
    """
    from contactplan.viz.manipulation import plot_plan, plot_plan_frames

    comp = build_components(cfg)
    if cfg.get("task_file"):
        tasks = load_task_file(cfg.task_file, comp.problem)
    else:
        rng = np.random.default_rng(task_seed(cfg.seed, 0, 0))
        tasks = [comp.problem.sample_task(rng, seed=int(cfg.seed))]

    def run_one(trial: Trial) -> dict[str, Any]:
        i = trial.columns["task"]
        rng = np.random.default_rng(task_seed(cfg.seed, 1, i))
        plan_path = run_dir / "plans" / f"task_{i:03d}.json"
        row = plan_task(
            trial.payload,
            comp,
            rng,
            force_tol=cfg.job.force_tol,
            torque_tol=cfg.job.torque_tol,
            plan_path=plan_path,
        )
        if cfg.job.plot and row["plan_file"]:
            png = plot_plan(plan_path, run_dir / "plots" / f"task_{i:03d}.png")
            frames = plot_plan_frames(
                plan_path, run_dir / "plots" / f"task_{i:03d}_frames.png", robot=comp.problem.robot
            )
            logger.log_image(f"plan/task_{i:03d}", png)
            logger.log_image(f"plan/task_{i:03d}_frames", frames)
        return row

    runner = TrialRunner(run_dir, config=cfg, logger=logger, desc="plan", progress=False)
    work = [Trial(f"task_{i:03d}", {"task": i}, task) for i, task in enumerate(tasks)]
    rows = runner.run(work, run_one, describe=lambda r: f"({r['primitives']}) {describe_row(r)}")
    md = write_table(rows, PLAN_COLUMNS, run_dir / "plan_summary")
    print(md, end="")
    logger.log_table("plan/summary", PLAN_COLUMNS, [[r.get(c, "") for c in PLAN_COLUMNS] for r in rows])
    found = [r for r in rows if r["status"] == "found"]
    metrics = {
        "plan/tasks": float(len(rows)),
        "plan/found": float(np.mean([r["status"] == "found" for r in rows])),
        "plan/valid": float(np.mean([r["valid"] for r in rows])),
        "plan/solve_time_s": float(np.mean([r["time_s"] for r in rows])),
        "plan/checks": float(np.mean([r["checks"] for r in rows])),
        "plan/force_error_N": float(np.mean([r["force_error"] for r in found])) if found else float("nan"),
        "plan/torque_error_Nm": float(np.mean([r["torque_error"] for r in found])) if found else float("nan"),
    }
    return {k: v for k, v in metrics.items() if np.isfinite(v)}
