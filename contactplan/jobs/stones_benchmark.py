"""Job ``stones_benchmark``: seeded stepping-stone maps per setting, searched and executed; tables."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from omegaconf import DictConfig

from contactplan.config import make_config, require
from contactplan.jobs.locomotion import TIMING_COLUMNS, build_locomotion, plan_stones_task
from contactplan.jobs.stones_plan import PLAN_COLUMNS, plan_folder
from contactplan.jobs.trials import Trial, TrialRunner, log_tables, task_seed, write_table
from contactplan.plans import save_plan
from contactplan.registry import JOBS

log = logging.getLogger(__name__)


TRIAL_COLUMNS = ["setting", "trial", *PLAN_COLUMNS, "plan_file"]
SUMMARY_COLUMNS = [
    "setting",
    "maps",
    "success_rate",
    "time_median_s",
    "time_worst_s",
    "checks_median",
    "checks_worst",
    "jumps_median",
    "peak_torque_worst_Nm",
]


@dataclass(frozen=True, kw_only=True)
class StonesBenchmarkJobConfig:
    """Job ``stones_benchmark``: ``trials`` seeded maps per setting (a setting: problem overrides)."""

    reads: ClassVar[tuple[str, ...]] = ("problem", "robot", "method", "checker", "simulator", "trials")
    name: str = "stones_benchmark"
    progress: bool = True
    settings: dict[str, dict[str, Any]] = field(
        default_factory=lambda: {
            "alpha0": {"alpha_xy": 0.0, "alpha_h": 0.0},
            "randomised": {"alpha_xy": 0.5, "alpha_h": 0.2},
        }
    )
    objective: str | None = None  # the metric a sweep optimises (returned by the run)

    def __post_init__(self) -> None:
        require(bool(self.settings), "settings", "is empty: map setting names to problem overrides")


@JOBS.register("stones_benchmark", config=StonesBenchmarkJobConfig)
def stones_benchmark_job(cfg: DictConfig, *, run_dir: Path, logger: Any) -> dict[str, float]:
    """``trials`` seeded maps per setting of ``job.settings`` (problem overrides, e.g. α): search + execution.

    Map t of setting g is drawn from SeedSequence([seed, g, t]). Writes ``trials.{csv,md,jsonl}``,
    ``summary.{csv,md}``, ``timing.{csv,md}`` (where the time goes) and ``plans/<setting>/trial_XXX.json``
    (``rejected/<setting>/trial_XXX.json`` for a plan that breaks a rule of the plan format; the trial's
    ``plan_file`` says which). A map counts as solved when its row's ``success`` holds. Metrics per setting S:
    ``S/success_rate``, ``S/time_median_s``, ``S/time_worst_s``, ``S/checks_median``, ``S/checks_worst``.
    """
    job = make_config(StonesBenchmarkJobConfig, cfg.job, path="job")
    settings = job.settings
    comps = {name: build_locomotion(cfg, overrides or {}) for name, overrides in settings.items()}
    work = [
        Trial(f"{setting}/{t:03d}", {"setting": setting, "trial": t}, g)
        for g, setting in enumerate(settings)
        for t in range(int(cfg.trials))
    ]

    def run_one(trial: Trial) -> dict[str, Any]:
        g, setting, t = trial.payload, trial.columns["setting"], trial.columns["trial"]
        comp = comps[setting]
        seq = task_seed(cfg.seed, g, t)
        task = comp.problem.sample_task(np.random.default_rng(seq), seed=int(seq.generate_state(1)[0]))
        row, plan = plan_stones_task(task, comp, np.random.default_rng(task_seed(cfg.seed, 1000 + g, t)))
        row["plan_file"] = ""
        if plan:
            rel = Path(plan_folder(row)) / setting / f"trial_{t:03d}.json"
            save_plan(plan, run_dir / rel)
            row["plan_file"] = str(rel)
            if not row["valid"]:
                log.warning("%s map %d breaks the plan format: %s", setting, t, row["violations"])
        return row

    runner = TrialRunner(
        run_dir,
        config=cfg,
        logger=logger,
        desc="stones_benchmark",
        progress=job.progress,
    )
    rows = runner.run(
        work,
        run_one,
        describe=lambda r: (
            f"{r['status']} in {r['time_s']:.2f} s, {r['checks']} checks, "
            + ("success" if r["success"] else f"failure: {r.get('reason') or 'no reason given'}")
        ),
    )
    summary = [_summary(name, [r for r in rows if r["setting"] == name]) for name in settings]
    metrics = {f"{s['setting']}/{k}": float(v) for s in summary for k, v in s.items() if k != "setting"}
    write_table(rows, TRIAL_COLUMNS, run_dir / "trials")
    md = write_table(summary, SUMMARY_COLUMNS, run_dir / "summary")
    timing = [_timing_summary(name, [r for r in rows if r["setting"] == name]) for name in settings]
    write_table(timing, TIMING_COLUMNS, run_dir / "timing")
    log.info("summary\n%s", md)
    log_tables(
        logger,
        "stones_benchmark",
        [
            ("summary", SUMMARY_COLUMNS, summary),
            ("timing", TIMING_COLUMNS, timing),
            ("trials", TRIAL_COLUMNS, rows),
        ],
    )
    return {k: v for k, v in metrics.items() if np.isfinite(v)}


def _timing_summary(setting: str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Medians over the maps of a setting of the per-search time split (s; MPC: ms per solve)."""
    out: dict[str, Any] = {"setting": setting, "time_median_s": float(np.median([r["time_s"] for r in rows]))}
    for key in TIMING_COLUMNS[2:]:
        values = np.array([r[key] for r in rows], dtype=float)
        out[key] = float(np.median(values[np.isfinite(values)])) if np.isfinite(values).any() else np.nan
    return out


def _summary(setting: str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Success = the row's ``success``: a feasible plan found that passes the independent plan check (with
    the physics checker: executed to the goal); jumps and torques over those maps, times and checks over
    all maps."""
    times = np.array([r["time_s"] for r in rows])
    checks = np.array([r["checks"] for r in rows])
    ok = [r for r in rows if r["success"]]
    return {
        "setting": setting,
        "maps": len(rows),
        "success_rate": len(ok) / len(rows),
        "time_median_s": float(np.median(times)),
        "time_worst_s": float(times.max()),
        "checks_median": float(np.median(checks)),
        "checks_worst": float(checks.max()),
        "jumps_median": float(np.median([r["jumps"] for r in ok])) if ok else float("nan"),
        "peak_torque_worst_Nm": float(max((r.get("peak_torque_Nm", np.nan) for r in ok), default=np.nan)),
    }
