"""Job ``stones_benchmark``: seeded stepping-stone maps per setting, searched and executed; tables."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from omegaconf import DictConfig

from contactplan.config import at_least, make_config, require
from contactplan.jobs.locomotion import (
    CHECK_COUNT_COLUMNS,
    TIMING_COLUMNS,
    audit_gate,
    build_locomotion,
    plan_stones_task,
)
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
    "unreachable",
    "time_p95_s",
    "time_limit_no_checks",
]
GATE_COLUMNS = ["setting", *CHECK_COUNT_COLUMNS, "gate_agreement", "gate_precision"]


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
    # plans per map that the gate rejected and that are then run in physics too, after the search and
    # outside its time, so that the gate's confusion matrix counts its false rejections
    gate_audit: int = 2

    def __post_init__(self) -> None:
        require(bool(self.settings), "settings", "is empty: map setting names to problem overrides")
        at_least(self, 0, "gate_audit")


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
        if job.gate_audit:
            row.update(audit_gate(task, comp, job.gate_audit))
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
    gate = [_gate_summary(name, [r for r in rows if r["setting"] == name]) for name in settings]
    gate_md = write_table(gate, GATE_COLUMNS, run_dir / "gate")
    metrics.update(
        {f"{g['setting']}/gate_agreement": float(g["gate_agreement"]) for g in gate},
    )
    log.info("summary\n%s", md)
    log.info("gate (centroidal ADMM + leg reach) against the checker, plans counted\n%s", gate_md)
    log_tables(
        logger,
        "stones_benchmark",
        [
            ("summary", SUMMARY_COLUMNS, summary),
            ("timing", TIMING_COLUMNS, timing),
            ("gate", GATE_COLUMNS, gate),
            ("trials", TRIAL_COLUMNS, rows),
        ],
    )
    return {k: v for k, v in metrics.items() if np.isfinite(v)}


def _gate_summary(setting: str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The gate's confusion matrix against the checker over every checked plan of a setting (audited
    rejections included); agreement over the plans both judged, precision = P(check pass | gate pass)."""
    out: dict[str, Any] = {"setting": setting}
    for key in CHECK_COUNT_COLUMNS:
        out[key] = int(sum(int(r.get(key, 0) or 0) for r in rows))
    both = sum(out[k] for k in CHECK_COUNT_COLUMNS if not k.endswith("not_run"))
    agree = out["gate_pass_check_pass"] + out["gate_fail_check_fail"]
    passed = out["gate_pass_check_pass"] + out["gate_pass_check_fail"]
    out["gate_agreement"] = agree / both if both else float("nan")
    out["gate_precision"] = out["gate_pass_check_pass"] / passed if passed else float("nan")
    return out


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
        "unreachable": sum(r["status"] == "unreachable" for r in rows),
        "time_p95_s": float(np.percentile(times, 95)),
        # the failure this benchmark must never show: a search that ran out of time without one check
        "time_limit_no_checks": sum(r["stopped_by"] == "time_limit" and not r["checks"] for r in rows),
    }
