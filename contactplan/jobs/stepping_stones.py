"""Jobs ``stones_plan`` and ``stones_benchmark``: Solo12 plans on stepping stones, checked in physics."""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from contactplan.jobs.trials import task_seed, write_table
from contactplan.plan import check_stepping_stones_plan, save_plan
from contactplan.problems.stepping_stones.problem import plan_json
from contactplan.registry import CHECKERS, JOBS, PROBLEMS, ROBOTS, SEARCHERS, SIMULATORS, SOLVERS

log = logging.getLogger(__name__)


@dataclass
class LocomotionComponents:
    robot: Any
    simulator: Any
    checker: Any
    problem: Any
    searcher: Any
    solver: Any
    planner: str
    simulator_name: str | None


def build_locomotion(cfg: DictConfig, problem_overrides: dict | None = None) -> LocomotionComponents:
    """Robot, simulator, dynamic checker, problem, solver and searcher from their config groups."""
    robot = ROBOTS.build(cfg.robot)
    simulator = SIMULATORS.build(cfg.simulator) if cfg.get("simulator") is not None else None
    checker = CHECKERS.build(cfg.checker, robot=robot, simulator=simulator)
    problem_cfg = OmegaConf.merge(cfg.problem, problem_overrides or {})
    problem = PROBLEMS.build(problem_cfg, robot=robot, checker=checker)
    solver = SOLVERS.build(cfg.solver)
    searcher = SEARCHERS.build(cfg.searcher, model=None)
    return LocomotionComponents(
        robot,
        simulator,
        checker,
        problem,
        searcher,
        solver,
        planner=f"{cfg.searcher.name}+{cfg.solver.name}",
        simulator_name=cfg.simulator.name if cfg.get("simulator") is not None else None,
    )


def plan_stones_task(task: Any, comp: LocomotionComponents, rng: np.random.Generator) -> tuple[dict, dict]:
    """Search one map; return (a table row, the plan dict in the stepping-stone format, or {} when none)."""
    t0 = time.perf_counter()
    result = comp.searcher.search(task, comp.solver, rng=rng)
    row: dict[str, Any] = {
        "seed": task.terrain.seed,
        "status": result.status,
        "time_s": result.time_s,
        "checks": result.n_checks,
        "iterations": result.n_iterations,
        "check_time_s": result.stats.get("check_time_s", float("nan")),
    }
    row.update(_time_split(task.timing, result.time_s))
    ev = result.evaluation
    if result.state is None or ev is None or not task.at_goal(result.state):
        row.update(found=False, exec_success=None, valid=False, jumps=0, reason="no plan at the goal")
        return row, {}
    jumps = task.jump_list(result.state)
    execution = ev.solution
    centroidal = _centroidal_section(comp, task, jumps)
    plan = plan_json(
        task,
        jumps,
        centroidal=centroidal,
        execution=_execution_section(execution, comp) if hasattr(execution, "base") else None,
        reported={
            "found": result.status == "found",
            "solve_time_s": result.time_s,
            "dynamic_checks": result.n_checks,
            "planner": comp.planner,
            "status": result.status,
            "dynamics_residual": float(centroidal["dynamics_residual"]),
        },
        robot_mass=float(comp.robot.mass),
        gait=_gait_section(comp.checker.gait),
    )
    violations = check_stepping_stones_plan(plan, dynamics_tol=float(comp.solver.tol))
    if violations and result.status == "found":
        log.warning(
            "plan of map seed %s breaks the plan format: %s", task.terrain.seed, "; ".join(violations[:5])
        )
    row.update(
        found=result.status == "found",
        # Only a physics check executes the plan; the centroidal check has no execution to report.
        exec_success=bool(execution.success) if hasattr(execution, "base") else None,
        valid=not violations,
        jumps=len(jumps) - 1,
        reason=getattr(execution, "reason", ""),
        peak_torque_Nm=getattr(execution, "peak_torque", float("nan")),
        total_time_s=time.perf_counter() - t0,
        violations="; ".join(violations[:3]),
    )
    return row, plan


TIMING_COLUMNS = [
    "setting",
    "time_median_s",
    "tree_s",
    "pruning_s",
    "sim_s",
    "mpc_s",
    "wbc_s",
    "mpc_ms_per_solve",
]


def _time_split(timing: dict[str, float], total: float) -> dict[str, float]:
    """Where one search's time went, s: the tree (selection, rollouts, backups), the pruning of expansions,
    and inside the physics checks the simulator steps, the MPC solves and the whole-body controller."""
    check = timing.get("checker_s", 0.0)
    replans = timing.get("checker_replans", 0.0)
    return {
        "tree_s": total - check - timing.get("pruning_s", 0.0),
        "pruning_s": timing.get("pruning_s", 0.0),
        "sim_s": timing.get("checker_sim_s", 0.0),
        "mpc_s": timing.get("checker_mpc_s", 0.0),
        "wbc_s": timing.get("checker_wbc_s", 0.0),
        "mpc_ms_per_solve": 1e3 * timing.get("checker_mpc_s", 0.0) / replans if replans else float("nan"),
    }


def _gait_section(gait: Any) -> dict:
    return {
        "name": "jump",
        "period": gait.period,
        "stance_fraction": gait.stance_fraction,
        "knot_dt": gait.knot_dt,
        "mu": gait.mu,
        "com_height": gait.com_height,
        "swing_height": gait.swing_height,
    }


def _centroidal_section(comp: LocomotionComponents, task: Any, jumps: list) -> dict:
    """The whole plan's centroidal solution in the plan format (knots every gait.knot_dt), from rest."""
    from contactplan.solvers.centroidal_admm import plan_section

    gait = comp.checker.gait
    footholds = task.terrain.stones[np.asarray(jumps, dtype=int)]
    problem = gait.plan_problem(footholds, x0=gait.rest_state(footholds), mass=float(comp.robot.mass))
    sol = comp.solver.solve(problem)
    if not sol.converged:
        log.warning(
            "the whole-plan centroidal solve did not converge (violation %.2e)", sol.dynamics_violation
        )
    out = plan_section(problem, sol)
    out["dynamics_residual"] = float(sol.dynamics_violation)
    out["converged"] = bool(sol.converged)
    return out


def _execution_section(execution: Any, comp: LocomotionComponents) -> dict:
    return {
        "simulator": comp.simulator_name,
        "dt": comp.simulator.dt,
        "success": bool(execution.success),
        "duration_s": float(execution.duration_s),
        "base": np.asarray(execution.base).tolist(),
        "final_feet_stones": list(execution.final_feet_stones),
        "reason": execution.reason,
        "peak_torque_Nm": float(execution.peak_torque),
        "stats": {k: float(v) for k, v in execution.stats.items()},
    }


def _task(cfg: DictConfig, comp: LocomotionComponents, seq: np.random.SeedSequence, seed: int) -> Any:
    if cfg.get("task_file"):
        return comp.problem.load_task(cfg.task_file)
    return comp.problem.sample_task(np.random.default_rng(seq), seed=seed)


PLAN_COLUMNS = [
    "seed",
    "status",
    "found",
    "exec_success",
    "valid",
    "time_s",
    "checks",
    "jumps",
    "reason",
    "peak_torque_Nm",
]


@JOBS.register("stones_plan")
def stones_plan_job(cfg: DictConfig, *, run_dir: Path, logger: Any) -> dict[str, float]:
    """Plan and execute one map drawn from ``seed`` (or ``task_file``, a map file or a plan file).

    Writes ``plans/plan.json`` (the stepping-stone plan format), ``terrain.png`` (top view with the
    footholds), ``frames.png`` (a strip of the executed motion from the simulator's offscreen renderer,
    where one exists) and ``plan.{md,csv}``. Metrics: ``plan/found``, ``exec/success``,
    ``plan/solve_time_s``, ``plan/dynamic_checks``, ``plan/jumps``, ``exec/peak_torque_Nm``.
    """
    from contactplan.viz.stepping_stones import plot_terrain

    comp = build_locomotion(cfg)
    task = _task(cfg, comp, task_seed(cfg.seed, 0, 0), int(cfg.seed))
    rng = np.random.default_rng(task_seed(cfg.seed, 1, 0))
    log.info("map seed %s: start %s, goal %s", task.terrain.seed, task.terrain.start, task.terrain.goal)
    row, plan = plan_stones_task(task, comp, rng)
    write_table([row], PLAN_COLUMNS, run_dir / "plan")
    plot_terrain(
        task.terrain, run_dir / "terrain.png", jumps=plan.get("jumps"), title=f"map seed {task.terrain.seed}"
    )
    if plan:
        save_plan(plan, run_dir / "plans" / "plan.json")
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
    return {
        "plan/found": float(row["found"]),
        "exec/success": float("nan") if row["exec_success"] is None else float(row["exec_success"]),
        "plan/valid": float(row["valid"]),
        "plan/solve_time_s": float(row["time_s"]),
        "plan/dynamic_checks": float(row["checks"]),
        "plan/jumps": float(row["jumps"]),
        "exec/peak_torque_Nm": float(row.get("peak_torque_Nm", float("nan"))),
    }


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


TRIAL_COLUMNS = ["setting", "trial", *PLAN_COLUMNS]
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


@JOBS.register("stones_benchmark")
def stones_benchmark_job(cfg: DictConfig, *, run_dir: Path, logger: Any) -> dict[str, float]:
    """``trials`` seeded maps per setting of ``job.settings`` (problem overrides, e.g. α): search + execution.

    Map t of setting g is drawn from SeedSequence([seed, g, t]). Writes ``trials.{csv,md,jsonl}``,
    ``summary.{csv,md}``, ``timing.{csv,md}`` (where the time goes) and ``plans/<setting>/trial_XXX.json``.
    Metrics per setting S:
    ``S/success_rate``, ``S/time_median_s``, ``S/time_worst_s``, ``S/checks_median``, ``S/checks_worst``.
    """
    trials = int(cfg.trials)
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    settings = OmegaConf.to_container(cfg.job.settings, resolve=True)
    if not isinstance(settings, dict) or not settings:
        raise ValueError(
            "job.settings must map setting names to problem overrides, e.g. {alpha0: {alpha_xy: 0}}"
        )
    rows: list[dict[str, Any]] = []
    summary: list[dict[str, Any]] = []
    metrics: dict[str, float] = {}
    jsonl = run_dir / "trials.jsonl"
    jsonl.parent.mkdir(parents=True, exist_ok=True)
    for g, (setting, overrides) in enumerate(settings.items()):
        comp = build_locomotion(cfg, overrides or {})
        group: list[dict[str, Any]] = []
        for t in range(trials):
            seq = task_seed(cfg.seed, g, t)
            task = comp.problem.sample_task(np.random.default_rng(seq), seed=int(seq.generate_state(1)[0]))
            rng = np.random.default_rng(task_seed(cfg.seed, 1000 + g, t))
            row, plan = plan_stones_task(task, comp, rng)
            row.update(setting=setting, trial=t)
            if plan:
                save_plan(plan, run_dir / "plans" / setting / f"trial_{t:03d}.json")
            with open(jsonl, "a") as fh:
                fh.write(json.dumps(row, default=float) + "\n")
            log.info(
                "%s map %d: %s in %.2f s, %d checks, execution %s",
                setting,
                t,
                row["status"],
                row["time_s"],
                row["checks"],
                row.get("reason", ""),
            )
            group.append(row)
        rows += group
        s = _summary(setting, group)
        summary.append(s)
        metrics.update({f"{setting}/{k}": float(v) for k, v in s.items() if k != "setting"})
    write_table(rows, TRIAL_COLUMNS, run_dir / "trials")
    md = write_table(summary, SUMMARY_COLUMNS, run_dir / "summary")
    timing = [_timing_summary(name, [r for r in rows if r["setting"] == name]) for name in settings]
    write_table(timing, TIMING_COLUMNS, run_dir / "timing")
    log.info("summary\n%s", md)
    return metrics


def _timing_summary(setting: str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Medians over the maps of a setting of the per-search time split (s; MPC: ms per solve)."""
    out: dict[str, Any] = {"setting": setting, "time_median_s": float(np.median([r["time_s"] for r in rows]))}
    for key in TIMING_COLUMNS[2:]:
        out[key] = float(np.nanmedian([r[key] for r in rows]))
    return out


def _summary(setting: str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Success = a feasible plan found (with the physics checker: executed to the goal); times and checks
    over all maps."""
    times = np.array([r["time_s"] for r in rows])
    checks = np.array([r["checks"] for r in rows])
    ok = [r for r in rows if r["found"]]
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
