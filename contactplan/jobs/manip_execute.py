"""Job ``manip_execute``: plan cube tasks (or read plan files), execute them with two fingers in physics."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from omegaconf import DictConfig, OmegaConf

from contactplan.config import ConfigError, check_component, make_config, positive, require
from contactplan.controllers.cube_execution import (
    MODES,
    ExecutionConfig,
    ExecutionPlan,
    PlanExecutionError,
    PlanExecutor,
    SuccessConfig,
)
from contactplan.controllers.impedance import ImpedanceConfig, ImpedanceController
from contactplan.jobs.manipulation import build_components, plan_task
from contactplan.jobs.trials import Trial, TrialRunner, log_tables, markdown_table, task_seed, write_table
from contactplan.plans import MANIPULATION_SCHEMA, load_plan, save_plan
from contactplan.problems.cube.motion import check_primitives
from contactplan.registry import JOBS, SIMULATORS

log = logging.getLogger(__name__)

TRIAL_COLUMNS = [
    "task",
    "trial",
    "seed",
    "simulator",
    "mode",
    "status",
    "success",
    "final_pos_err_cm",
    "final_ori_err_deg",
    "track_pos_err_mean_cm",
    "track_pos_err_max_cm",
    "track_ori_err_mean_deg",
    "tip_track_err_mm",
    "slip_max_mm",
    "unplanned_contact_s",
    "unplanned_kinds",
    "missed_contact_s",
    "ground_lift_max_mm",
    "peak_torque_Nm",
    "duration_s",
    "wall_s",
    "reason",
    "sequence",
    "plan_file",
]
SUMMARY_COLUMNS = [
    "simulator",
    "mode",
    "task",
    "plans",
    "success_rate",
    "final_pos_err_mean_cm",
    "final_ori_err_mean_deg",
    "track_pos_err_mean_cm",
    "tip_track_err_mean_mm",
    "slip_max_mm",
    "with_unplanned_contact",
    "unplanned_contact_mean_s",
    "ground_lift_max_mm",
    "peak_torque_max_Nm",
]


@dataclass(frozen=True, kw_only=True)
class ManipExecuteJobConfig:
    """Job ``manip_execute``: ``trials`` planned tasks per group of ``tasks`` (or ``plan_files``), each plan
    executed in every simulator of ``simulators`` in every mode of ``modes``."""

    reads: ClassVar[tuple[str, ...]] = ("problem", "robot", "method", "trials")
    name: str = "manip_execute"
    tasks: list[list[str]] = field(default_factory=lambda: [["S"], ["SC"], ["R"], ["L"], ["P"]])
    modes: list[str] = field(default_factory=lambda: ["open_loop", "closed_loop"])
    # simulator nodes by the label used in tables and metrics (each a `simulator` option: name + parameters)
    simulators: dict[str, Any] = field(
        default_factory=lambda: {
            "pybullet": {"name": "pybullet_fingers"},
            "mujoco": {"name": "mujoco_fingers"},
        }
    )
    plan_files: list[str] = field(
        default_factory=list
    )  # manipulation plan files to execute instead of planning
    force_tol: float = 0.005  # N, mean force residual for a plan to count as valid (plan format)
    torque_tol: float = 0.0005  # N·m
    controller: ImpedanceConfig = field(default_factory=ImpedanceConfig)
    execution: ExecutionConfig = field(default_factory=ExecutionConfig)
    success: SuccessConfig = field(default_factory=SuccessConfig)
    frames: int = 1  # the first this many trials of each group render frames (PNG strip + GIF)
    progress: bool = True
    objective: str | None = None  # the metric a sweep optimises (returned by the run)

    def __post_init__(self) -> None:
        positive(self, "force_tol", "torque_tol")
        require(self.frames >= 0, "frames", f"must be >= 0, got {self.frames}")
        for i, group in enumerate(self.tasks):
            check_primitives(list(group), f"tasks.{i}")
        require(bool(self.modes), "modes", f"must list one or more of {', '.join(MODES)}")
        for mode in self.modes:
            require(mode in MODES, "modes", f"must list modes among {', '.join(MODES)}, got {mode!r}")
        require(bool(self.simulators), "simulators", "must hold at least one simulator node")


def _plain(node: Any) -> Any:
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node


def _sequence(plan: dict) -> str:
    """The plan's modes per step as 'f0/f1' with '-' for a free finger."""
    out = []
    for step in plan["contacts"]:
        out.append("/".join("-" if c.get("surface") is None else str(c["surface"]) for c in step))
    return " ".join(out)


@JOBS.register("manip_execute", config=ManipExecuteJobConfig)
def manip_execute_job(cfg: DictConfig, *, run_dir: Path, logger: Any) -> dict[str, float]:
    """Plan ``trials`` tasks per group of ``job.tasks`` (or read ``job.plan_files``) and execute every plan
    in each simulator of ``job.simulators`` and each mode of ``job.modes``.

    Writes ``plans/<group>/trial_XXX.json`` (with an ``execution`` list: one entry per simulator and mode),
    ``trials.{csv,md}``, ``execution.{csv,md}`` (per simulator, mode and primitive), ``success.md`` (success
    rates side by side) and ``frames/<group>/trial_XXX_<simulator>_<mode>.{png,gif}``.
    Metrics: ``<mode>/<group>/success_rate`` (over the simulators),
    ``<simulator>/<mode>/<group>/success_rate``
    and ``.../final_pos_err_mean_cm``, ``plan/<group>/found_rate``.
    """
    from contactplan.simulators.finger_scene import CubeScene
    from contactplan.viz.frames import save_frame_strip

    job = make_config(ManipExecuteJobConfig, _plain(cfg.job), path="job")
    sim_nodes = {}
    for label, node in job.simulators.items():
        sim_nodes[label] = _plain(node)
        check_component(SIMULATORS, sim_nodes[label], path=f"job.simulators.{label}")
    comp = build_components(cfg)
    robot, box = comp.problem.robot, comp.problem.box
    if robot is None:
        raise ConfigError("robot", "manip_execute needs the two-finger robot (robot=two_fingers)")
    executor = PlanExecutor(
        robot, ImpedanceController(job.controller, robot=robot), job.execution, job.success
    )

    if job.plan_files:
        groups = ["plan_files"]
        sources: dict[tuple[int, int], Any] = {(0, i): Path(p) for i, p in enumerate(job.plan_files)}
        n_trials = {0: len(job.plan_files)}
    else:
        groups = ["+".join(g) for g in job.tasks]
        sources = {}
        n_trials = {g: int(cfg.trials) for g in range(len(groups))}
    work = [
        Trial(
            f"{groups[g]}/{t:03d}/{label}/{mode}",
            {"task": groups[g], "trial": t, "simulator": label, "mode": mode},
            (g, t),
        )
        for g in range(len(groups))
        for t in range(n_trials[g])
        for label in sim_nodes
        for mode in job.modes
    ]
    plans: dict[tuple[int, int], tuple[dict | None, Path | None, Any]] = {}

    def plan_of(g: int, t: int) -> tuple[dict | None, Path | None, Any]:
        if (g, t) in plans:
            return plans[(g, t)]
        path = run_dir / "plans" / groups[g] / f"trial_{t:03d}.json"
        seed = None
        if path.exists():  # a resumed run executes the plan it made before
            plan = load_plan(path, schema=MANIPULATION_SCHEMA)
            seed = plan["task"].get("seed")
        elif (g, t) in sources:
            plan = load_plan(sources[(g, t)], schema=MANIPULATION_SCHEMA)
            plan.pop("execution", None)
            save_plan(plan, path)
            seed = plan["task"].get("seed")
        else:
            seq = task_seed(cfg.seed, g, t)
            seed = int(seq.generate_state(1)[0])
            task = comp.problem.sample_task(np.random.default_rng(seq), seed=seed, primitives=job.tasks[g])
            rng = np.random.default_rng(task_seed(cfg.seed, 10_000 + g, t))
            row = plan_task(
                task,
                comp,
                rng,
                force_tol=job.force_tol,
                torque_tol=job.torque_tol,
                plan_path=path,
                rejected_path=run_dir / "rejected" / groups[g] / f"trial_{t:03d}.json",
            )
            plan = load_plan(path) if row["success"] else None
        plans[(g, t)] = (plan, path if plan is not None else None, seed)
        return plans[(g, t)]

    sims: dict[str, Any] = {}

    def simulator(label: str) -> Any:
        if label not in sims:
            sims[label] = SIMULATORS.build(sim_nodes[label], path=f"job.simulators.{label}")
            scene = CubeScene(size=tuple(box.size), mass=box.mass, mu=box.mu, mu_env=box.mu_env)
            sims[label].load(robot, scene)
        return sims[label]

    def run_one(trial: Trial) -> dict[str, Any]:
        g, t = trial.payload
        label, mode = trial.columns["simulator"], trial.columns["mode"]
        plan, path, seed = plan_of(g, t)
        row: dict[str, Any] = {"seed": seed, "success": False}
        if plan is None:
            return {**row, "status": "no_plan", "reason": "no valid plan found"}
        row.update(sequence=_sequence(plan), plan_file=str(path.relative_to(run_dir)))
        try:
            exec_plan = ExecutionPlan.from_plan(plan)
        except PlanExecutionError as err:
            return {**row, "status": "refused", "reason": str(err)}
        sim = simulator(label)
        result = executor.run(exec_plan, sim, mode=mode, simulator_name=label, frames=t < job.frames)
        if result.frames:
            save_frame_strip(
                result.frames, run_dir / "frames" / groups[g] / f"trial_{t:03d}_{label}_{mode}.png"
            )
        entry = {"simulator_name": sim_nodes[label]["name"], **result.section(job.success, sim.dt)}
        entry["simulator"] = label
        runs = [e for e in plan.get("execution", []) if (e["simulator"], e["mode"]) != (label, mode)]
        plan["execution"] = [*runs, entry]
        save_plan(plan, path)
        kinds = ", ".join(f"{k} {v:.3f} s" for k, v in sorted(result.unplanned_contacts.items()))
        row.update(
            status="executed",
            success=result.success,
            final_pos_err_cm=100 * result.final_position_error_m,
            final_ori_err_deg=result.final_orientation_error_deg,
            track_pos_err_mean_cm=100 * result.tracking_position_error_mean_m,
            track_pos_err_max_cm=100 * result.tracking_position_error_max_m,
            track_ori_err_mean_deg=result.tracking_orientation_error_mean_deg,
            tip_track_err_mm=1000 * result.tip_tracking_error_mean_m,
            slip_max_mm=1000 * result.slip_max_m,
            unplanned_contact_s=result.unplanned_contact_s,
            unplanned_kinds=kinds,
            missed_contact_s=result.missed_contact_s,
            ground_lift_max_mm=1000 * result.ground_lift_max_m,
            peak_torque_Nm=result.peak_torque_Nm,
            duration_s=result.duration_s,
            wall_s=result.wall_time_s,
            reason=result.reason(job.success),
        )
        return row

    runner = TrialRunner(run_dir, config=cfg, logger=logger, desc="manip_execute", progress=job.progress)
    try:
        rows = runner.run(
            work,
            run_one,
            describe=lambda r: f"{r['status']}: {r.get('reason', '')}",
        )
    finally:
        for sim in sims.values():
            sim.close()
    write_table(rows, TRIAL_COLUMNS, run_dir / "trials")
    summary = []
    for label in sim_nodes:
        for mode in job.modes:
            for name in groups:
                sel = [
                    r
                    for r in rows
                    if r["simulator"] == label
                    and r["mode"] == mode
                    and r["task"] == name
                    and r["status"] == "executed"
                ]
                summary.append(_summarise(label, mode, name, sel))
    md = write_table(summary, SUMMARY_COLUMNS, run_dir / "execution")
    side = _side_by_side(summary, list(sim_nodes), job.modes, groups)
    (run_dir / "success.md").write_text(side)
    print(side + "\n" + md, end="")
    log_tables(
        logger, "manip_execute", [("execution", SUMMARY_COLUMNS, summary), ("trials", TRIAL_COLUMNS, rows)]
    )
    metrics: dict[str, float] = {}
    for s in summary:
        key = f"{s['simulator']}/{s['mode']}/{s['task']}"
        metrics[f"{key}/success_rate"] = s["success_rate"]
        metrics[f"{key}/final_pos_err_mean_cm"] = s["final_pos_err_mean_cm"]
        metrics[f"{key}/plans"] = float(s["plans"])
    for mode in job.modes:
        for name in groups:
            sel = [r for r in rows if r["mode"] == mode and r["task"] == name and r["status"] == "executed"]
            metrics[f"{mode}/{name}/success_rate"] = (
                float(np.mean([r["success"] for r in sel])) if sel else np.nan
            )
    for g, name in enumerate(groups):
        found = [plans[(g, t)][0] is not None for t in range(n_trials[g]) if (g, t) in plans]
        if not found:  # a resumed run that planned nothing new: read the rows
            found = [r["status"] != "no_plan" for r in rows if r["task"] == name]
        metrics[f"plan/{name}/found_rate"] = float(np.mean(found)) if found else np.nan
    return {k: float(v) for k, v in metrics.items() if np.isfinite(v)}


def _summarise(label: str, mode: str, name: str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    def mean(key: str) -> float:
        return float(np.mean([r[key] for r in rows])) if rows else float("nan")

    def worst(key: str) -> float:
        return float(np.max([r[key] for r in rows])) if rows else float("nan")

    return {
        "simulator": label,
        "mode": mode,
        "task": name,
        "plans": len(rows),
        "success_rate": float(np.mean([r["success"] for r in rows])) if rows else float("nan"),
        "final_pos_err_mean_cm": mean("final_pos_err_cm"),
        "final_ori_err_mean_deg": mean("final_ori_err_deg"),
        "track_pos_err_mean_cm": mean("track_pos_err_mean_cm"),
        "tip_track_err_mean_mm": mean("tip_track_err_mm"),
        "slip_max_mm": worst("slip_max_mm"),
        "with_unplanned_contact": int(sum(r["unplanned_contact_s"] > 0 for r in rows)),
        "unplanned_contact_mean_s": mean("unplanned_contact_s"),
        "ground_lift_max_mm": worst("ground_lift_max_mm"),
        "peak_torque_max_Nm": worst("peak_torque_Nm"),
    }


def _side_by_side(summary: list[dict[str, Any]], sims: list[str], modes: list[str], groups: list[str]) -> str:
    """Success rates (executed plans) with one column per simulator and mode, one row per task group."""
    columns = ["task", *[f"{s} {m}" for s in sims for m in modes], "plans"]
    table = []
    for name in groups:
        row: dict[str, Any] = {"task": name}
        for s in summary:
            if s["task"] == name:
                rate = s["success_rate"]
                row[f"{s['simulator']} {s['mode']}"] = (
                    "—" if not s["plans"] else f"{rate * 100:.0f} % ({round(rate * s['plans'])}/{s['plans']})"
                )
                row["plans"] = s["plans"]
        table.append(row)
    return (
        "Execution success (cube within the goal tolerances, on the ground where planned):\n\n"
        + markdown_table(table, columns)
    )
