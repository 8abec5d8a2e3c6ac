"""Job ``benchmark``: N seeded trials per task group: tables of success, time and errors."""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from omegaconf import DictConfig

from contactplan.config import positive
from contactplan.jobs.manipulation import (
    SUMMARY_COLUMNS,
    TIMING_COLUMNS,
    build_components,
    load_task_file,
    plan_task,
    summarise,
    timing_summary,
)
from contactplan.jobs.trials import task_seed, write_table
from contactplan.problems.cube.motion import check_primitives
from contactplan.registry import JOBS

log = logging.getLogger(__name__)

TRIAL_COLUMNS = [
    "task",
    "trial",
    "seed",
    "status",
    "stopped_by",
    "valid",
    "time_s",
    "checks",
    "check_time_s",
    "force_error",
    "torque_error",
    "force_error_max",
    "torque_error_max",
    "sequence",
    "plan_file",
]


@dataclass(frozen=True, kw_only=True)
class BenchmarkJobConfig:
    """Job ``benchmark``: ``trials`` seeded tasks per group of ``tasks`` (concatenated primitives)."""

    reads: ClassVar[tuple[str, ...]] = ("problem", "robot", "method", "trials", "task_file")
    name: str = "benchmark"
    tasks: list[list[str]] = field(default_factory=lambda: [["S"], ["L"], ["R"], ["SC"], ["P"]])
    force_tol: float = 0.005  # N, mean force residual for a plan to count as valid (plan format)
    torque_tol: float = 0.0005  # N·m, mean torque residual
    progress: bool = True
    objective: str | None = None  # the metric a sweep optimises (returned by the run)

    def __post_init__(self) -> None:
        positive(self, "force_tol", "torque_tol")
        for i, group in enumerate(self.tasks):
            check_primitives(list(group), f"tasks.{i}")


@JOBS.register("benchmark", config=BenchmarkJobConfig)
def benchmark_job(cfg: DictConfig, *, run_dir: Path, logger: Any) -> dict[str, float]:
    """Run ``trials`` tasks of each group of ``job.tasks`` (a group is a list of concatenated primitives).

    Task t of group g is drawn from SeedSequence([seed, g, t]); with ``task_file`` its tasks form one
    group instead. Writes ``trials.{csv,md}``, ``summary.{csv,md}``, ``timing.{csv,md}`` and
    ``plans/<group>/trial_XXX.json``.
    Metrics per group G: ``G/success_rate``, ``G/time_mean_s``, ``G/time_worst_s``, ``G/force_err_mean_N``,
    ... (the summary columns), plus ``all/success_rate`` and ``all/time_mean_s``.
    """
    trials = int(cfg.trials)
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    groups = [list(g) for g in cfg.job.tasks]
    if not groups and not cfg.get("task_file"):
        raise ValueError("job.tasks is empty and no task_file is given")
    comp = build_components(cfg)
    box = comp.problem.box
    work: list[tuple[str, int, Any]] = []
    if cfg.get("task_file"):
        work = [("task_file", i, task) for i, task in enumerate(load_task_file(cfg.task_file, comp.problem))]
    else:
        for g, prims in enumerate(groups):
            name = "+".join(prims)
            for t in range(trials):
                seq = task_seed(cfg.seed, g, t)
                rng = np.random.default_rng(seq)
                work.append(
                    (
                        name,
                        t,
                        comp.problem.sample_task(rng, seed=int(seq.generate_state(1)[0]), primitives=prims),
                    )
                )
    rows: list[dict[str, Any]] = []
    from tqdm import tqdm

    for name, t, task in tqdm(work, desc="benchmark", unit="task", disable=not cfg.job.progress):
        rng = np.random.default_rng(task_seed(cfg.seed, 10_000 + len(rows), t))
        plan_path = run_dir / "plans" / name / f"trial_{t:03d}.json"
        row = plan_task(
            task, comp, rng, force_tol=cfg.job.force_tol, torque_tol=cfg.job.torque_tol, plan_path=plan_path
        )
        row.update(task=name, trial=t)
        rows.append(row)
        # keep what is done on disk as it comes, so an interrupted benchmark loses nothing
        with open(run_dir / "trials.jsonl", "a") as fh:
            fh.write(json.dumps({k: v for k, v in row.items() if k != "plan_file"}, default=float) + "\n")
    write_table(rows, TRIAL_COLUMNS, run_dir / "trials")
    names = list(dict.fromkeys(r["task"] for r in rows))
    inertia = float(box.inertia[0, 0])
    summary = [summarise(n, [r for r in rows if r["task"] == n], box.mass, inertia) for n in names]
    md = write_table(summary, SUMMARY_COLUMNS, run_dir / "summary")
    timing = [timing_summary(n, [r for r in rows if r["task"] == n]) for n in names]
    md += "\nWhere the time goes (median seconds per trial):\n\n"
    md += write_table(timing, TIMING_COLUMNS, run_dir / "timing")
    print(md, end="")
    logger.log_table("benchmark/summary", SUMMARY_COLUMNS, [[s[c] for c in SUMMARY_COLUMNS] for s in summary])
    logger.log_table("benchmark/trials", TRIAL_COLUMNS, [[r.get(c, "") for c in TRIAL_COLUMNS] for r in rows])
    metrics: dict[str, float] = {}
    for s in summary:
        for c in SUMMARY_COLUMNS[1:]:
            metrics[f"{s['task']}/{c}"] = float(s[c])
    metrics["all/success_rate"] = float(np.mean([r["success"] for r in rows]))
    metrics["all/time_mean_s"] = float(np.mean([r["time_s"] for r in rows]))
    metrics["all/valid_rate"] = float(np.mean([r["valid"] for r in rows if r["status"] == "found"] or [0.0]))
    return {k: v for k, v in metrics.items() if np.isfinite(v)}
