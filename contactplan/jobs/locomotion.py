"""What the stepping-stone jobs share: building the components, planning one map into a plan file."""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from contactplan.jobs.trials import search_columns
from contactplan.plans import check_stepping_stones_plan
from contactplan.problems.stepping_stones.problem import plan_json
from contactplan.registry import CHECKERS, PROBLEMS, ROBOTS, SEARCHERS, SIMULATORS, SOLVERS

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
    robot = ROBOTS.build(cfg.robot, path="robot")
    simulator = (
        SIMULATORS.build(cfg.simulator, path="simulator") if cfg.get("simulator") is not None else None
    )
    checker = CHECKERS.build(cfg.checker, path="checker", robot=robot, simulator=simulator)
    problem_cfg = OmegaConf.merge(cfg.problem, problem_overrides or {})
    problem = PROBLEMS.build(problem_cfg, path="problem", robot=robot, checker=checker)
    solver = SOLVERS.build(cfg.method.solver, path="method.solver")
    searcher = SEARCHERS.build(cfg.method.searcher, path="method.searcher", model=None)
    return LocomotionComponents(
        robot,
        simulator,
        checker,
        problem,
        searcher,
        solver,
        planner=f"{cfg.method.searcher.name}+{cfg.method.solver.name}",
        simulator_name=cfg.simulator.name if cfg.get("simulator") is not None else None,
    )


def plan_stones_task(
    task: Any, comp: LocomotionComponents, rng: np.random.Generator, *, keep: dict | None = None
) -> tuple[dict, dict]:
    """Search one map; return (a table row, the plan dict in the stepping-stone format, or {} when none).

    ``keep``, where given, receives the search's ``SearchResult`` under ``"result"`` (None for an
    unreachable map): e.g. the execution of a plan that did not reach the goal.

    The row's ``success`` needs the search's verdict (``found``), the independent check of every rule of
    the plan format (``valid``; ``violations`` holds the first broken rules) and, where the checker
    executed the plan in physics, that execution's success (``exec_success``). A plan that is not
    ``valid`` is written under ``rejected/`` by the jobs, never with the plans.
    """
    t0 = time.perf_counter()
    # The stance graph (built once per map, in a few tens of ms) says first whether any plan can reach
    # the goal within the horizon: a map that no plan can solve is reported at once, with the reason.
    why = task.unreachable_reason()
    before = time.perf_counter() - t0
    if why:
        row = {
            "seed": task.terrain.seed,
            "status": "unreachable",
            "stopped_by": "unreachable",
            "time_s": before,
            "checks": 0,
            "iterations": 0,
            "check_time_s": 0.0,
            **_time_split(task.timing, before),
            **_check_counts(task),
            "found": False,
            "success": False,
            "exec_success": None,
            "valid": False,
            "jumps": 0,
            "reason": f"unreachable: {why}",
            "total_time_s": before,
        }
        log.info("map seed %s is unreachable: %s", task.terrain.seed, why)
        if keep is not None:
            keep["result"] = None
        return row, {}
    result = search_widening(task, comp, rng)
    if keep is not None:
        keep["result"] = result
    row: dict[str, Any] = {
        "seed": task.terrain.seed,
        **search_columns(result),
    }
    row["time_s"] = result.time_s + before  # the reachability test is part of the time to a plan
    row.update(_time_split(task.timing, row["time_s"]))
    row.update(_check_counts(task))
    ev = result.evaluation
    if result.state is None or ev is None or not task.at_goal(result.state):
        row.update(
            found=False, success=False, exec_success=None, valid=False, jumps=0, reason="no plan at the goal"
        )
        return row, {}
    execution = ev.solution
    # the stances executed (a policy plans them as it goes), else the search's plan
    jumps = [tuple(s) for s in getattr(execution, "jumps", None) or task.jump_list(result.state)]
    plan, violations = stones_plan_file(
        task,
        comp,
        jumps,
        execution,
        {
            "found": result.status == "found",
            "solve_time_s": result.time_s,
            "dynamic_checks": result.n_checks,
            "planner": comp.planner,
            "status": result.status,
        },
    )
    if violations and result.status == "found":
        log.warning(
            "plan of map seed %s breaks the plan format: %s", task.terrain.seed, "; ".join(violations[:5])
        )
    # Only a physics check executes the plan; the centroidal check has no execution to report.
    exec_success = bool(execution.success) if hasattr(execution, "base") else None
    detail = getattr(execution, "detail", "")
    row.update(
        found=result.status == "found",
        # As for the cube (jobs/manipulation.py): the search's verdict, the independent check of the plan
        # file, and where the plan was executed, the execution to the goal.
        success=result.status == "found" and not violations and exec_success is not False,
        exec_success=exec_success,
        valid=not violations,
        jumps=len(jumps) - 1,
        # a plan that executed (or was not executed) but breaks a rule of the format fails by that rule
        reason=f"plan format: {violations[0]}"
        if violations and exec_success is not False
        else getattr(execution, "reason", "") + (f" ({detail})" if detail else ""),
        peak_torque_Nm=getattr(execution, "peak_torque", float("nan")),
        total_time_s=time.perf_counter() - t0,
        violations="; ".join(violations[:3]),
    )
    return row, plan


def search_widening(task: Any, comp: LocomotionComponents, rng: np.random.Generator) -> Any:
    """Search ``task``; when the search checked every plan within the horizon and none passed, widen the
    horizon by one jump (``task.widen_horizon``) and search again on what is left of the budget (a plan
    checked before is not checked again). Returns one ``SearchResult`` over all the rounds; where none
    found a plan, its state is the last round's best plan at the goal (its check says why it failed),
    else the last round's best state."""
    searcher = comp.searcher
    budget = getattr(searcher, "budget", None)
    checks, iterations, elapsed, rounds, check_time = 0, 0, 0.0, 0, 0.0
    at_goal = None  # the latest round's result whose best state is a plan at the goal
    try:
        while True:
            result = searcher.search(task, comp.solver, rng=rng)
            if result.state is not None and task.at_goal(result.state):
                at_goal = result
            rounds += 1
            checks += result.n_checks
            iterations += result.n_iterations
            elapsed += result.time_s
            check_time += result.stats.get("check_time_s", 0.0)
            if result.status == "found" or result.stopped_by != "exhausted":
                break
            if budget is not None and checks >= budget or not task.widen_horizon():
                break
            log.info(
                "every plan of %d jumps checked (%d checks), none executes: up to %d jumps",
                task.horizon() - 1,
                checks,
                task.horizon(),
            )
            if budget is not None:
                searcher.budget = budget - checks
    finally:
        if budget is not None:
            searcher.budget = budget
    stats = {**result.stats, "rounds": float(rounds), "check_time_s": check_time}
    last_at_goal = result.state is not None and task.at_goal(result.state)
    if at_goal is not None and result.status != "found" and not last_at_goal:
        # a later round checked nothing new at the goal (its plans were checked or pruned before)
        result = dataclasses.replace(result, state=at_goal.state, evaluation=at_goal.evaluation)
    return dataclasses.replace(result, n_checks=checks, n_iterations=iterations, time_s=elapsed, stats=stats)


TIMING_COLUMNS = [
    "setting",
    "time_median_s",
    "tree_s",
    "pruning_s",
    "sim_s",
    "mpc_s",
    "wbc_s",
    "mpc_ms_per_solve",
    "reach_s",
    "gate_s",
    "physics_s",
    "physics_rtf",
]

#: per map, how the gate's verdicts compare with the checker's (gate / checker: pass, fail, not run)
CHECK_COUNT_COLUMNS = [
    "gate_pass_check_pass",
    "gate_pass_check_fail",
    "gate_fail_check_pass",
    "gate_fail_check_fail",
    "gate_fail_check_not_run",
]


def _time_split(timing: dict[str, float], total: float) -> dict[str, float]:
    """Where one search's time went, s: the tree (selection, rollouts, backups), the pruning of expansions,
    the stance graph (``reach_s``), the gate, and inside the checks (``physics_s``) the simulator steps,
    the MPC solves and the whole-body controller; ``physics_rtf``: simulated s per wall s of the checks,
    where the checker reports the simulated time."""
    check = timing.get("checker_s", 0.0)
    replans = timing.get("checker_replans", 0.0)
    simulated = timing.get("simulated_s", timing.get("checker_simulated_s"))
    other = check + timing.get("pruning_s", 0.0) + timing.get("reach_s", 0.0) + timing.get("gate_s", 0.0)
    return {
        "tree_s": total - other,
        "pruning_s": timing.get("pruning_s", 0.0),
        "sim_s": timing.get("checker_sim_s", 0.0),
        "mpc_s": timing.get("checker_mpc_s", 0.0),
        "wbc_s": timing.get("checker_wbc_s", 0.0),
        "mpc_ms_per_solve": 1e3 * timing.get("checker_mpc_s", 0.0) / replans if replans else float("nan"),
        "reach_s": timing.get("reach_s", 0.0),
        "gate_s": timing.get("gate_s", 0.0),
        "physics_s": check,
        "physics_rtf": simulated / check if simulated is not None and check > 0 else float("nan"),
    }


def _check_counts(task: Any) -> dict[str, int]:
    """The row's counts of checked plans: by the checker (``physics_checks``), rejected by the gate, and
    the gate's verdicts against the checker's (:data:`CHECK_COUNT_COLUMNS`)."""
    out = dict.fromkeys(CHECK_COUNT_COLUMNS, 0)
    for entry in task.check_log:
        gate, ok = entry["gate"], entry["feasible"]
        if gate is None:
            continue
        check = "not_run" if ok is None else ("pass" if ok else "fail")
        out[f"gate_{'pass' if gate else 'fail'}_check_{check}"] += 1
    out["physics_checks"] = sum(e["feasible"] is not None for e in task.check_log)
    out["gate_rejected"] = sum(e["gate"] is False for e in task.check_log)
    return out


def audit_gate(task: Any, comp: LocomotionComponents, n: int) -> dict[str, int]:
    """Run the checker on up to ``n`` plans of ``task`` that the gate rejected (after the search, outside
    its time) so that the gate's false rejections are counted; returns the updated check counts."""
    audited = 0
    for entry in task.check_log:
        if audited >= n:
            break
        if entry["gate"] is False and entry["feasible"] is None:
            result = comp.checker.check(task.terrain, entry["jumps"], comp.solver)
            entry.update(feasible=bool(result.feasible), reason=getattr(result, "reason", ""), audit=True)
            audited += 1
    counts = _check_counts(task)
    return {"gate_audited": audited, **{k: counts[k] for k in CHECK_COUNT_COLUMNS}}


def stones_plan_file(
    task: Any, comp: LocomotionComponents, jumps: list, execution: Any, reported: dict
) -> tuple[dict, list[str]]:
    """The stepping-stone plan file of ``jumps`` on ``task``'s map (its centroidal solution from rest,
    ``execution`` where it is a physics run, ``reported`` with the dynamics residual added) and the rules
    of the format it breaks (``check_stepping_stones_plan``; empty: valid)."""
    gait = comp.checker.gait
    centroidal = _whole_plan_centroidal(comp, task, jumps)
    plan = plan_json(
        task,
        jumps,
        centroidal=centroidal,
        execution={
            "simulator": comp.simulator_name,
            "dt": comp.simulator.dt,
            "success": bool(execution.success),
            "duration_s": float(execution.duration_s),
            "base": execution.base,
            "final_feet_stones": list(execution.final_feet_stones),
            "reason": execution.reason,
            "peak_torque_Nm": float(execution.peak_torque),
            "stats": {k: float(v) for k, v in execution.stats.items()},
        }
        if hasattr(execution, "base")  # only a physics check executes the plan
        else None,
        reported={**reported, "dynamics_residual": float(centroidal["dynamics_residual"])},
        robot_mass=float(comp.robot.mass),
        gait={
            "name": "jump",
            "period": gait.period,
            "stance_fraction": gait.stance_fraction,
            "knot_dt": gait.knot_dt,
            "mu": gait.mu,
            "com_height": gait.com_height,
            "swing_height": gait.swing_height,
        },
        dynamics_tol=float(comp.solver.tol),
    )
    return plan, check_stepping_stones_plan(plan, dynamics_tol=float(comp.solver.tol))


def _whole_plan_centroidal(comp: LocomotionComponents, task: Any, jumps: list) -> dict:
    """The whole plan's centroidal solution from rest, as the plan writer takes it (``plan_section``)."""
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


def load_or_sample_task(
    cfg: DictConfig, comp: LocomotionComponents, seq: np.random.SeedSequence, seed: int
) -> Any:
    if cfg.get("task_file"):
        return comp.problem.load_task(cfg.task_file)
    return comp.problem.sample_task(np.random.default_rng(seq), seed=seed)


# ------------------------------------------------------------------------- the dynamic environment


class StoneRemover:
    """An ``on_stance`` hook around another (a policy planner or a :class:`ReplanningExpert`): before each
    of its calls it removes ``k`` stones drawn from ``candidates`` that are still available and not under
    the current stance (the terrain's ``removed`` grows in place, so the planner's mask, the projection,
    the success test and the simulated scene see it), then asks the planner. Nothing is removed once the
    robot stands on the goal. ``removed`` lists the stones taken before each call."""

    def __init__(self, planner: Any, terrain: Any, candidates: set, k: int, rng: np.random.Generator) -> None:
        self.planner, self.terrain, self.k, self.rng = planner, terrain, k, rng
        self.candidates = sorted(candidates)
        self.removed: list[list[int]] = []

    def __call__(self, stance: int, q: np.ndarray, v: np.ndarray, jumps: list) -> Any:
        if tuple(jumps[stance]) != tuple(self.terrain.goal):
            here = set(jumps[stance])
            avail = self.terrain.available
            pool = [s for s in self.candidates if avail[s] and s not in here]
            take = (
                [int(s) for s in self.rng.choice(pool, size=min(self.k, len(pool)), replace=False)]
                if pool
                else []
            )
            self.terrain.removed = np.union1d(self.terrain.removed, take).astype(int)
            self.removed.append(take)
        return self.planner(stance, q, v, jumps)


class ReplanningExpert:
    """An ``on_stance`` hook that follows a plan and searches again whenever stones vanish from under it:
    the expert of the recovery demonstrations and MCTS's own row in the dynamic environment.

    At the start of each stance s, when a stone of the plan's stances after s has been removed (the
    terrain's ``removed`` grows in place, e.g. by a :class:`StoneRemover` around this hook), the method's
    search (``search_widening``) runs on the stones left with the current stance as the start and the
    terrain's goal; the plan becomes the stances executed so far followed by the new search's. It then
    reveals the next two stances and records a sample, as :class:`DemonstrationRecorder` does (the
    target: the stances it reveals). A search that finds no plan ends the run where it stands (the hook
    returns no stance).

    The searches run on ``search_comp``, components of their own (their checker's simulator is another
    than the one executing this run, which the check of each searched plan would reset).

    Args:
        search_comp: :class:`LocomotionComponents` for the searches (``build_locomotion`` once more).
        terrain: the map executed (its ``removed`` read at every call).
        plan: the plan to follow first (its start stance first; executed from the start alone).
        rng: the searches' generator.

    Attributes:
        samples: the recorder's samples; searches, failed: searches run, and those that found no plan;
        search_s: their time, s; failure: why the last search found no plan ("" while none failed).
    """

    def __init__(
        self, search_comp: LocomotionComponents, terrain: Any, plan: list, rng: np.random.Generator
    ) -> None:
        from contactplan.problems.stepping_stones.encoding import DemonstrationRecorder

        self.comp, self.terrain, self.rng = search_comp, terrain, rng
        self.recorder = DemonstrationRecorder(terrain, search_comp.robot, plan=plan)
        self.searches, self.failed, self.search_s = 0, 0, 0.0
        self.failure = ""

    @property
    def samples(self) -> list[dict[str, np.ndarray]]:
        return self.recorder.samples

    @property
    def plan(self) -> list[tuple[int, ...]]:
        """The plan followed now (stances executed so far, then those it will take)."""
        return list(self.recorder.plan or [])

    def __call__(self, stance: int, q: np.ndarray, v: np.ndarray, jumps: list) -> list | None:
        plan = self.plan
        avail = self.terrain.available
        if stance < len(plan) - 1 and not all(avail[i] for st in plan[stance + 1 :] for i in st):
            ahead = self._search(tuple(int(i) for i in jumps[stance]))
            if ahead is None:
                return []
            self.recorder.plan = [tuple(int(i) for i in s) for s in jumps[: stance + 1]] + ahead
        return self.recorder(stance, q, v, jumps)

    def _search(self, stance: tuple[int, ...]) -> list[tuple[int, ...]] | None:
        """The stances after ``stance`` of a plan the search finds from it to the goal (None: none)."""
        terrain = dataclasses.replace(self.terrain, start=stance)  # removed copied as it is now
        task = self.comp.problem.task(terrain)
        self.searches += 1
        why = task.unreachable_reason()
        if why:
            self.failed += 1
            self.failure = f"re-plan at {list(stance)}: unreachable ({why})"
            return None
        result = search_widening(task, self.comp, self.rng)
        self.search_s += result.time_s
        if result.status != "found" or result.state is None or not task.at_goal(result.state):
            self.failed += 1
            rejected = sum(e["gate"] is False for e in task.check_log)
            self.failure = (
                f"re-plan at {list(stance)}: no plan ({result.stopped_by}; {result.n_checks} checks, "
                f"{rejected} rejected by the gate)"
            )
            return None
        return [tuple(int(i) for i in s) for s in result.state[1:]]
