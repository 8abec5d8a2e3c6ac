"""Job ``sequence_stats``: how hard a task family is — the solver on random legal contact sequences."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from omegaconf import DictConfig

from contactplan.config import at_least
from contactplan.jobs.manipulation import build_components
from contactplan.jobs.trials import task_seed, write_table
from contactplan.problems.cube.motion import check_primitives
from contactplan.registry import JOBS

log = logging.getLogger(__name__)

COLUMNS = [
    "task",
    "tasks",
    "sequences",
    "feasible_fraction",
    "iters_feasible_median",
    "iters_infeasible_median",
    "ms_feasible_median",
    "ms_infeasible_median",
    "ms_per_iteration",
]


def random_sequence(task: Any, rng: np.random.Generator) -> tuple | None:
    """A uniformly drawn legal complete state (a random walk through ``task.actions``), None at a dead end."""
    state = task.root()
    while not task.is_terminal(state):
        actions = task.actions(state)
        if not actions:
            return None
        state = task.step(state, actions[int(rng.integers(len(actions)))])
    return state


@dataclass(frozen=True, kw_only=True)
class SequenceStatsJobConfig:
    """Job ``sequence_stats``: the solver on random legal contact sequences of seeded tasks."""

    reads: ClassVar[tuple[str, ...]] = ("problem", "robot", "method", "trials")
    name: str = "sequence_stats"
    tasks: list[list[str]] = field(default_factory=lambda: [["S"], ["L"], ["R"], ["SC"], ["P"]])
    sequences: int = 100  # random legal sequences per task
    objective: str | None = None  # the metric a sweep optimises (returned by the run)

    def __post_init__(self) -> None:
        at_least(self, 1, "sequences")
        for i, group in enumerate(self.tasks):
            check_primitives(list(group), f"tasks.{i}")


@JOBS.register("sequence_stats", config=SequenceStatsJobConfig)
def sequence_stats_job(cfg: DictConfig, *, run_dir: Path, logger: Any) -> dict[str, float]:
    """For ``trials`` tasks of each group of ``job.tasks``, solve ``job.sequences`` random legal sequences.

    Reports the fraction that is feasible (what a blind search can expect), and the solver's iterations
    and time on feasible and infeasible sequences. Writes ``sequence_stats.{md,csv}``.
    """
    n_seq = int(cfg.job.sequences)
    if n_seq < 1:
        raise ValueError(f"job.sequences must be >= 1, got {n_seq}")
    groups = [list(g) for g in cfg.job.tasks]
    comp = build_components(cfg)
    rows = []
    for g, prims in enumerate(groups):
        feasible, iters, times = [], [], []
        for t in range(int(cfg.trials)):
            rng = np.random.default_rng(task_seed(cfg.seed, g, t))
            task = comp.problem.sample_task(rng, primitives=prims)
            for _ in range(n_seq):
                state = random_sequence(task, rng)
                if state is None:
                    continue
                sol = comp.solver.solve(task.dynamics, task.step_surfaces(state))
                feasible.append(sol.converged)
                iters.append(sol.iterations)
                times.append(sol.time_s)
        ok, it, ms = np.array(feasible), np.array(iters), 1e3 * np.array(times)
        rows.append(
            {
                "task": "+".join(prims),
                "tasks": int(cfg.trials),
                "sequences": len(ok),
                "feasible_fraction": float(ok.mean()),
                "iters_feasible_median": float(np.median(it[ok])) if ok.any() else float("nan"),
                "iters_infeasible_median": float(np.median(it[~ok])) if (~ok).any() else float("nan"),
                "ms_feasible_median": float(np.median(ms[ok])) if ok.any() else float("nan"),
                "ms_infeasible_median": float(np.median(ms[~ok])) if (~ok).any() else float("nan"),
                "ms_per_iteration": float(ms.sum() / it.sum()),
            }
        )
    md = write_table(rows, COLUMNS, run_dir / "sequence_stats")
    print(md, end="")
    logger.log_table("sequence_stats", COLUMNS, [[r[c] for c in COLUMNS] for r in rows])
    metrics = {f"{r['task']}/{c}": float(r[c]) for r in rows for c in COLUMNS[3:]}
    return {k: v for k, v in metrics.items() if np.isfinite(v)}
