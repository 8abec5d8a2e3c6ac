"""Job ``benchmark``: N seeded trials per task group: tables of success, time and errors."""

from __future__ import annotations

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
from contactplan.jobs.trials import Trial, TrialRunner, log_tables, task_seed, write_table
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
    comp = build_components(cfg)
    box = comp.problem.box
    if cfg.get("task_file"):
        tasks = load_task_file(cfg.task_file, comp.problem)
        work = [
            Trial(f"task_file/{i:03d}", {"task": "task_file", "trial": i}, tasks[i])
            for i in range(len(tasks))
        ]
    else:
        work = [
            Trial(f"{'+'.join(prims)}/{t:03d}", {"task": "+".join(prims), "trial": t}, (g, list(prims)))
            for g, prims in enumerate(cfg.job.tasks)
            for t in range(int(cfg.trials))
        ]
    order = {trial.key: i for i, trial in enumerate(work)}

    def run_one(trial: Trial) -> dict[str, Any]:
        if isinstance(trial.payload, tuple):
            g, prims = trial.payload
            seq = task_seed(cfg.seed, g, trial.columns["trial"])
            seed = int(seq.generate_state(1)[0])
            task = comp.problem.sample_task(np.random.default_rng(seq), seed=seed, primitives=prims)
        else:
            task = trial.payload
        # the searcher's generator: the trial's place in the run and its number (as before the runner)
        rng = np.random.default_rng(task_seed(cfg.seed, 10_000 + order[trial.key], trial.columns["trial"]))
        plan_path = run_dir / "plans" / trial.columns["task"] / f"trial_{trial.columns['trial']:03d}.json"
        return plan_task(
            task, comp, rng, force_tol=cfg.job.force_tol, torque_tol=cfg.job.torque_tol, plan_path=plan_path
        )

    runner = TrialRunner(
        run_dir,
        config=cfg,
        logger=logger,
        desc="benchmark",
        progress=cfg.job.progress,
    )
    rows = runner.run(
        work, run_one, describe=lambda r: f"{r['status']} in {r['time_s']:.3f} s, {r['checks']} checks"
    )
    write_table(rows, TRIAL_COLUMNS, run_dir / "trials")
    names = list(dict.fromkeys(r["task"] for r in rows))
    inertia = float(box.inertia[0, 0])
    summary = [summarise(n, [r for r in rows if r["task"] == n], box.mass, inertia) for n in names]
    md = write_table(summary, SUMMARY_COLUMNS, run_dir / "summary")
    timing = [timing_summary(n, [r for r in rows if r["task"] == n]) for n in names]
    md += "\nWhere the time goes (median seconds per trial):\n\n"
    md += write_table(timing, TIMING_COLUMNS, run_dir / "timing")
    print(md, end="")
    log_tables(
        logger,
        "benchmark",
        [
            ("summary", SUMMARY_COLUMNS, summary),
            ("timing", TIMING_COLUMNS, timing),
            ("trials", TRIAL_COLUMNS, rows),
        ],
    )
    metrics: dict[str, float] = {}
    for s in summary:
        for c in SUMMARY_COLUMNS[1:]:
            metrics[f"{s['task']}/{c}"] = float(s[c])
    metrics["all/success_rate"] = float(np.mean([r["success"] for r in rows]))
    metrics["all/time_mean_s"] = float(np.mean([r["time_s"] for r in rows]))
    metrics["all/valid_rate"] = float(np.mean([r["valid"] for r in rows if r["status"] == "found"] or [0.0]))
    return {k: v for k, v in metrics.items() if np.isfinite(v)}
