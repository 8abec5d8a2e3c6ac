"""What the manipulation jobs share: building the components, planning one task, tables of results."""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from contactplan.jobs.trials import search_columns
from contactplan.plans import check_manipulation_plan, manipulation_residuals, save_plan
from contactplan.problems.cube.motion import check_primitives
from contactplan.problems.cube.problem import CubeTask, plan_json
from contactplan.registry import MODELS, PROBLEMS, ROBOTS, SEARCHERS, SOLVERS

log = logging.getLogger(__name__)


@dataclass
class Components:
    problem: Any
    searcher: Any
    solver: Any
    planner: str


def build_components(
    cfg: DictConfig, *, method: Any = None, method_path: str = "method", problem: Any = None
) -> Components:
    """Build robot, problem, solver and searcher from their config groups (fails early on bad values).

    Args:
        cfg: the run's config: ``robot``, ``problem`` and, unless ``method`` is given, ``method``.
        method: a method node (``searcher``, ``solver``, optional ``model``; one method of a comparison)
            used instead of the config's ``method``.
        method_path: the method node's key in the run config, for error messages.
        problem: an already built problem to share between methods (then ``robot`` is not built again).
    """
    if problem is None:
        robot = ROBOTS.build(cfg.robot, path="robot") if cfg.get("robot") is not None else None
        problem = PROBLEMS.build(cfg.problem, path="problem", robot=robot)
    node = cfg.method if method is None else method
    solver = SOLVERS.build(node.solver, path=f"{method_path}.solver")
    model = MODELS.build(node.model, path=f"{method_path}.model") if node.get("model") else None
    searcher = SEARCHERS.build(node.searcher, path=f"{method_path}.searcher", model=model)
    return Components(problem, searcher, solver, planner=f"{node.searcher.name}+{node.solver.name}")


def load_task_file(path: str | Path, problem: Any) -> list[CubeTask]:
    """Tasks from a JSON list of {"key_poses": [[x, y, z, qx, qy, qz, qw], ...], "contact_duration": d}."""
    path = Path(path)
    try:
        entries = json.loads(path.read_text())
    except FileNotFoundError as err:
        raise ValueError(f"task_file {path} does not exist") from err
    except json.JSONDecodeError as err:
        raise ValueError(f"task_file {path} is not JSON: {err}") from err
    if not isinstance(entries, list) or not entries:
        raise ValueError(f"task_file {path} must hold a non-empty JSON list of tasks")
    tasks = []
    for i, entry in enumerate(entries):
        where = f"task_file {path}, task {i}"
        if not isinstance(entry, dict) or "key_poses" not in entry:
            raise ValueError(f"{where}: each task is an object with 'key_poses' (and 'contact_duration')")
        raw = entry["key_poses"]
        if not isinstance(raw, list) or len(raw) < 2:
            raise ValueError(
                f"{where}: key_poses must be a list of at least 2 poses [x, y, z, qx, qy, qz, qw]"
            )
        for k, pose in enumerate(raw):
            if (
                not isinstance(pose, list)
                or len(pose) != 7
                or not all(isinstance(v, (int, float)) for v in pose)
            ):
                raise ValueError(
                    f"{where}: key_poses[{k}] must be 7 numbers [x, y, z, qx, qy, qz, qw], got {pose!r}"
                )
        poses = np.asarray(raw, dtype=float)
        d = entry.get("contact_duration", problem.contact_duration)
        if not isinstance(d, int) or d < 1:
            raise ValueError(f"{where}: contact_duration must be an integer >= 1, got {d!r}")
        prims = entry.get("primitives")
        if prims is not None:
            check_primitives(prims, f"{where}: primitives")
        try:
            tasks.append(problem.task(poses, primitives=prims, contact_duration=d, seed=None))
        except ValueError as err:
            raise ValueError(f"{where}: {err}") from err
    return tasks


def plan_task(
    task: CubeTask,
    comp: Components,
    rng: np.random.Generator,
    *,
    force_tol: float,
    torque_tol: float,
    plan_path: Path | None,
    rejected_path: Path | None = None,
) -> dict[str, Any]:
    """Search one task, write its plan file, check the plan independently; return one row of results.

    The row's errors come from the plan file's own residual function (N, N·m); the ``valid`` flag is
    the independent check of every rule of the plan format, and ``success`` needs both the searcher's
    verdict and that check; ``violations`` holds the first broken rules. A plan that breaks a rule is
    written to ``rejected_path`` when one is given (so that ``plan_path`` only ever holds valid plans),
    else to ``plan_path``. The plan file records ``force_tol`` / ``torque_tol`` (``reported.*``), so that
    ``python -m contactplan.plans check`` judges it by the same bounds.
    """
    result = comp.searcher.search(task, comp.solver, rng=rng)
    row: dict[str, Any] = {
        "primitives": "+".join(task.primitives),
        "seed": task.seed,
        **search_columns(result),
    }
    reach = task.timing.get("reachability_s", 0.0)
    check = row["check_time_s"]
    model = row.get("model_time_s", 0.0)
    row.update(
        search_time_s=result.time_s - check - reach - model,
        reachability_time_s=reach,
        **{k: v for k, v in task.timing.items() if k.startswith("solver_")},
    )
    sol = result.evaluation.solution if result.evaluation is not None else None
    if sol is None:
        row.update(
            success=False,
            valid=False,
            force_error=np.nan,
            torque_error=np.nan,
            force_error_max=np.nan,
            torque_error_max=np.nan,
            plan_file="",
            violations="",
        )
        return row
    plan = plan_json(
        task,
        sol,
        planner=comp.planner,
        solve_time_s=result.time_s,
        feasible=result.status == "found",
        force_tol=force_tol,  # the bounds it is judged by below, recorded for `python -m contactplan.plans`
        torque_tol=torque_tol,
        reported={"n_checks": result.n_checks, "status": result.status},
    )
    ef, et = manipulation_residuals(plan)
    violations = check_manipulation_plan(plan, force_tol=force_tol, torque_tol=torque_tol)
    if result.status == "found" and violations:
        log.warning("plan of task seed %s breaks the plan format: %s", task.seed, "; ".join(violations[:5]))
    if violations and rejected_path is not None:
        plan_path = rejected_path
    if plan_path is not None:
        save_plan(plan, plan_path)
    row.update(
        success=result.status == "found" and not violations,
        valid=not violations,
        force_error=float(ef.mean()),
        torque_error=float(et.mean()),
        force_error_max=float(ef.max()),
        torque_error_max=float(et.max()),
        plan_file=str(plan_path.name) if plan_path is not None else "",
        sequence=_sequence_text(result.state) if result.state else "",
        violations="; ".join(violations[:3]),
    )
    return row


def describe_row(row: dict[str, Any]) -> str:
    """One trial row in a few words, for the log."""
    return f"{row['status']} in {row['time_s']:.3f} s, {row['checks']} checks"


def _sequence_text(state: tuple) -> str:
    """Modes as 'f0/f1' per segment with '-' for a free finger, e.g. '-/3 2/3 ...'."""
    return " ".join("/".join("-" if s < 0 else str(s) for s in mode) for mode in state)


SUMMARY_COLUMNS = [
    "task",
    "trials",
    "success_rate",
    "time_mean_s",
    "time_worst_s",
    "checks_mean",
    "force_err_mean_N",
    "force_err_worst_N",
    "torque_err_mean_Nm",
    "torque_err_worst_Nm",
    "force_err_mean_mps2",
    "force_err_worst_mps2",
    "torque_err_mean_radps2",
    "torque_err_worst_radps2",
]


def summarise(name: str, rows: list[dict[str, Any]], mass: float, inertia: float) -> dict[str, Any]:
    """One table row per task group: success rate, time (all trials), errors (successful trials only).

    Errors: the mean over trials of each plan's mean residual, and the worst trial's mean residual;
    the ``*_mps2`` and ``*_radps2`` columns divide by the mass and the inertia as the paper's tables do.
    """
    times = np.array([r["time_s"] for r in rows])
    ok = [r for r in rows if r["success"]]
    fe = np.array([r["force_error"] for r in ok]) if ok else np.array([np.nan])
    te = np.array([r["torque_error"] for r in ok]) if ok else np.array([np.nan])
    return {
        "task": name,
        "trials": len(rows),
        "success_rate": len(ok) / max(len(rows), 1),
        "time_mean_s": float(times.mean()),
        "time_worst_s": float(times.max()),
        "checks_mean": float(np.mean([r["checks"] for r in rows])),
        "force_err_mean_N": float(fe.mean()),
        "force_err_worst_N": float(fe.max()),
        "torque_err_mean_Nm": float(te.mean()),
        "torque_err_worst_Nm": float(te.max()),
        "force_err_mean_mps2": float(fe.mean() / mass),
        "force_err_worst_mps2": float(fe.max() / mass),
        "torque_err_mean_radps2": float(te.mean() / inertia),
        "torque_err_worst_radps2": float(te.max() / inertia),
    }


TIMING_COLUMNS = [
    "task",
    "time_median_s",
    "search_s",
    "model_s",
    "reachability_s",
    "solver_setup_s",
    "solver_force_step_s",
    "solver_projection_s",
    "solver_location_qp_s",
    "solver_other_s",
]


def timing_summary(name: str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Where one group's time goes: medians over trials of the seconds per trial in each part.

    search: the tree (selection, expansion, rollouts, backup) less the reachability checks and the model;
    model: the learned guide's encoding and network calls (0 without a model); reachability:
    IK and link-collision tests of the robot; solver_*: the ADMM's set-up, force step (batched linear
    solves), projection onto the friction sets, location QP, and the rest (residual checks, results).
    """

    def med(key: str) -> float:
        return float(np.median([r.get(key, 0.0) for r in rows]))

    phases = ["solver_setup_s", "solver_force_step_s", "solver_projection_s", "solver_location_qp_s"]
    other = [r["check_time_s"] - sum(r.get(k, 0.0) for k in phases) for r in rows]
    return {
        "task": name,
        "time_median_s": med("time_s"),
        "search_s": med("search_time_s"),
        "model_s": med("model_time_s"),
        "reachability_s": med("reachability_time_s"),
        **{k: med(k) for k in phases},
        "solver_other_s": float(np.median(other)),
    }
