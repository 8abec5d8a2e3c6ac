"""Job ``stones_collect``: demonstrations for the locomotion policies (paper Appendix B), as dataset shards.

The stepping-stone twin of job ``collect`` (the cube's search data): the same shard format
(``contactplan.learning.shards``), one shard per unit of work, so that an interrupted collection resumes
where it stopped and a multirun over ``job.shard`` / ``job.n_shards`` (joblib on one machine, submitit on
a cluster) writes into one dataset with no two processes on one file.
"""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from omegaconf import DictConfig

from contactplan.config import ConfigError, at_least, counts, make_config, one_of, require
from contactplan.jobs.locomotion import build_locomotion, search_widening
from contactplan.jobs.trials import Trial, TrialRunner, task_seed
from contactplan.registry import JOBS

log = logging.getLogger(__name__)

DATASETS = ("multigoal", "multimod", "recovery")
# The multimod plans (paper sec. 4.1.1): grid moves (d_x, d_y) of the whole stance, one per jump, from the
# start to the diagonal goal two nodes ahead and two to the left: straight then left, left then straight.
MULTIMOD_PLANS = [[[1, 0], [1, 0], [0, 1], [0, 1]], [[0, 1], [0, 1], [1, 0], [1, 0]]]


@dataclass(frozen=True, kw_only=True)
class StonesCollectJobConfig:
    """Job ``stones_collect``: perturbed physics executions of stepping-stone plans, a sample before each
    jump (``contactplan.problems.stepping_stones.encoding``: base-frame stones, feet, base velocity, goal;
    target the next two stances), only from executions that reach the goal.

    ``dataset``:
    ``multigoal``: ``n_maps`` seeded maps of the problem config, maps ``first_map`` to ``first_map + n_maps
    - 1`` (a later run with ``first_map`` = the earlier ``n_maps`` adds new maps to the same dataset; the
    paper: N_removed = 12, alpha = 0), on
    each ``n_goals`` goals drawn among the valid ones, for each goal up to ``n_paths`` distinct plans of the
    method's search (each search after the first excludes the plans found, so it finds another; at most
    ``path_searches`` searches per goal), each plan executed ``n_repeats`` times with a perturbation. One
    shard per (map, goal). The paper: 80 maps, 8 goals, 3 paths, 5 repeats.
    ``multimod``: one map (the problem config's; the experiment removes no stone), the goal
    ``multimod_goal`` grid nodes from the start, the plans of ``multimod_plans`` (grid moves of the whole
    stance per jump, after the in-place start jumps), each executed ``n_repeats`` times. One shard per plan.
    ``recovery`` (ours, not the paper's): the maps, goals and plans of ``multigoal``, each plan executed
    ``n_repeats`` times while ``removed_per_jump`` of its stones (not the start's, not the goal's, not under
    the feet) vanish before every jump, as in the dynamic environment of sec. 4.1.2; whenever a stone of
    the plan followed is gone, the method searches again from the current stance
    (``jobs.locomotion.ReplanningExpert``) and the run follows the new plan. The samples' targets are the
    stances the run then takes, their stone masks the stones left: demonstrations of how to react when
    the planned footholds vanish. One shard per (map, goal); its meta lists each run's removals.

    Perturbation of each execution: the initial base position by U(-base_offset, base_offset) in x and y,
    its velocity by U(-base_velocity, base_velocity) m/s (linear) and U(-base_spin, base_spin) rad/s
    (angular) per axis, each contact point within a disc of ``foothold_offset`` m about its stone's centre.
    """

    reads: ClassVar[tuple[str, ...]] = ("problem", "robot", "method", "simulator", "checker")
    name: str = "stones_collect"
    dataset: str = "multigoal"
    dataset_dir: str = "outputs/datasets/stones/multigoal"  # relative to the working directory
    n_maps: int = 10
    first_map: int = 0  # the index of the first map (map m draws from the seed and m)
    n_goals: int = 4
    n_paths: int = 3
    path_searches: int = 5
    n_repeats: int = 3
    multimod_goal: list[int] = field(default_factory=lambda: [2, 2])
    multimod_plans: list[list[list[int]]] = field(default_factory=lambda: [list(p) for p in MULTIMOD_PLANS])
    base_offset: float = 0.01  # m
    base_velocity: float = 0.05  # m/s
    base_spin: float = 0.1  # rad/s
    foothold_offset: float = 0.015  # m (stone radius 0.044)
    # how the executor learns the plan: all (from the start) or two (the next two stances at each stance
    # start, as the policy planner gives them: the recorded states are those the policy meets)
    reveal: str = "two"
    removed_per_jump: int = 2  # recovery: stones of the plan removed before every jump
    shard: int = 0  # this run does the units u with u % n_shards == shard
    n_shards: int = 1
    progress: bool = True
    objective: str | None = None  # the metric a sweep optimises (returned by the run)

    def __post_init__(self) -> None:
        one_of(self, "dataset", DATASETS)
        one_of(self, "reveal", ("all", "two"))
        counts(self, "n_maps", "n_goals", "n_paths", "path_searches", "n_repeats", "n_shards")
        at_least(
            self,
            0,
            "shard",
            "first_map",
            "removed_per_jump",
            "base_offset",
            "base_velocity",
            "base_spin",
            "foothold_offset",
        )
        require(
            self.dataset != "recovery" or self.reveal == "two",
            "reveal",
            "must be two for dataset recovery (its expert reveals the next two stances, as a policy does)",
        )
        require(self.shard < self.n_shards, "shard", f"must be in [0, n_shards = {self.n_shards})")
        require(bool(self.dataset_dir), "dataset_dir", "is empty: give the dataset folder")
        ok = len(self.multimod_goal) == 2 and all(isinstance(g, int) for g in self.multimod_goal)
        require(
            ok, "multimod_goal", f"must be 2 integers (grid nodes in x and y), got {self.multimod_goal!r}"
        )
        for i, plan in enumerate(self.multimod_plans):
            ok = len(plan) >= 1 and all(len(m) == 2 and all(isinstance(c, int) for c in m) for m in plan)
            require(ok, f"multimod_plans.{i}", f"must be a list of [d_x, d_y] grid moves, got {plan!r}")
            total = np.sum(np.asarray(plan), axis=0).tolist()
            require(
                total == list(self.multimod_goal),
                f"multimod_plans.{i}",
                f"moves sum to {total}, not to multimod_goal = {list(self.multimod_goal)}",
            )


def shifted_stance(terrain: Any, stance: tuple[int, ...], move: list[int]) -> tuple[int, ...]:
    """``stance`` moved by ``move`` = (d_x, d_y) grid nodes (ids are ``i_x * n_y + i_y``).

    Raises:
        ValueError: a foot leaves the grid.
    """
    n_x, n_y = terrain.grid
    out = []
    for stone in stance:
        i, j = divmod(int(stone), n_y)
        i, j = i + move[0], j + move[1]
        if not (0 <= i < n_x and 0 <= j < n_y):
            raise ValueError(f"the move {move} takes stone {stone} off the {n_x} x {n_y} grid")
        out.append(i * n_y + j)
    return tuple(out)


def _perturbation(job: StonesCollectJobConfig, rng: np.random.Generator, n_stances: int) -> Any:
    from contactplan.controllers.locomotion import Perturbation

    base = np.zeros(3)
    base[:2] = rng.uniform(-job.base_offset, job.base_offset, size=2)
    vel = np.concatenate(
        [rng.uniform(-job.base_velocity, job.base_velocity, 3), rng.uniform(-job.base_spin, job.base_spin, 3)]
    )
    radius = job.foothold_offset * np.sqrt(rng.uniform(size=(n_stances, 4)))  # uniform on the disc
    angle = rng.uniform(0.0, 2.0 * np.pi, size=(n_stances, 4))
    offsets = np.zeros((n_stances, 4, 3))
    offsets[..., 0], offsets[..., 1] = radius * np.cos(angle), radius * np.sin(angle)
    return Perturbation(base_offset=base, base_velocity=vel, foothold_offsets=offsets)


def execute_demonstrations(
    comp: Any, terrain: Any, plans: list[list[tuple[int, ...]]], job: StonesCollectJobConfig, rng: Any
) -> tuple[dict[str, np.ndarray], list[dict[str, Any]]]:
    """``job.n_repeats`` perturbed executions of each plan; the samples of those that reach the goal.

    Returns:
        (the samples stacked per field, with int32 ``path``, ``repeat`` and ``jump``; empty when no
        execution succeeded), one row per execution (path, repeat, success, reason, samples).
    """
    from contactplan.problems.stepping_stones.encoding import DemonstrationRecorder

    executor = comp.checker.executor
    kept: list[dict[str, np.ndarray]] = []
    runs = []
    for p, jumps in enumerate(plans):
        for r in range(job.n_repeats):
            revealed = job.reveal == "two"
            recorder = DemonstrationRecorder(terrain, comp.robot, plan=jumps if revealed else None)
            result = executor.run(
                terrain,
                jumps[:1] if revealed else jumps,
                comp.solver,
                on_stance=recorder,
                perturbation=_perturbation(job, rng, len(jumps)),
                goal=jumps[-1],
            )
            runs.append({"path": p, "repeat": r, "success": bool(result.success), "reason": result.reason})
            if result.success:
                for sample in recorder.samples:
                    kept.append(
                        {**sample, "path": np.int32(p), "repeat": np.int32(r), "jump": sample["jump"]}
                    )
            runs[-1]["samples"] = len(recorder.samples) if result.success else 0
    return _stacked(kept), runs


def _stacked(kept: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The kept samples stacked per field ({} when none was kept)."""
    return {key: np.stack([s[key] for s in kept]) for key in kept[0]} if kept else {}


def execute_recovery(
    comp: Any,
    search_comp: Any,
    terrain: Any,
    plans: list[list[tuple[int, ...]]],
    job: StonesCollectJobConfig,
    rng: Any,
) -> tuple[dict[str, np.ndarray], list[dict[str, Any]]]:
    """``job.n_repeats`` perturbed executions of each plan in which ``job.removed_per_jump`` of the plan's
    stones vanish before every jump and the method searches again (``ReplanningExpert`` on
    ``search_comp``); the samples of those that reach the goal (``execute_demonstrations``' fields).

    Returns:
        (the samples stacked per field; empty when no execution succeeded), one row per execution (path,
        repeat, success, reason, samples, removed: the stones taken before each jump, searches).
    """
    import dataclasses

    from contactplan.jobs.locomotion import ReplanningExpert, StoneRemover

    executor = comp.checker.executor
    kept: list[dict[str, np.ndarray]] = []
    runs = []
    for p, jumps in enumerate(plans):
        pool = {int(i) for stance in jumps for i in stance} - set(terrain.start) - set(terrain.goal)
        for r in range(job.n_repeats):
            live = dataclasses.replace(terrain, removed=terrain.removed.copy())  # stones vanish from it
            expert = ReplanningExpert(search_comp, live, jumps, np.random.default_rng(rng.integers(2**62)))
            remover = StoneRemover(expert, live, pool, job.removed_per_jump, rng)
            # room for the stances of the plans searched again (a perturbation offsets stance i by row i)
            perturbation = _perturbation(job, rng, len(jumps) + 10)
            result = executor.run(
                live, jumps[:1], comp.solver, on_stance=remover, perturbation=perturbation, goal=terrain.goal
            )
            success = bool(result.success) and tuple(result.jumps[-1]) == tuple(terrain.goal)
            runs.append(
                {
                    "path": p,
                    "repeat": r,
                    "success": success,
                    "reason": expert.failure or result.reason,  # where a search found no plan, why
                    "samples": len(expert.samples) if success else 0,
                    "removed": remover.removed,
                    "searches": expert.searches,
                }
            )
            if success:
                for sample in expert.samples:
                    kept.append({**sample, "path": np.int32(p), "repeat": np.int32(r)})
    return _stacked(kept), runs


def find_paths(
    comp: Any, terrain: Any, job: StonesCollectJobConfig, seed: np.random.SeedSequence
) -> tuple[list[list[tuple[int, ...]]], dict[str, Any]]:
    """Up to ``job.n_paths`` distinct plans of the method's search on ``terrain`` (its goal) that executed
    in its check: each search after the first excludes the plans found before (``task.exclude``); a search
    that checked every plan within the horizon widens it by a jump, as the benchmark's does.

    Returns:
        (the plans, each the list of its stances, start repeats included; counters: searches, checks,
        search_s, and ``unreachable`` (the reason) where the stance graph has no path).
    """
    task = comp.problem.task(terrain)
    why = task.unreachable_reason()
    stats: dict[str, Any] = {"searches": 0, "checks": 0, "search_s": 0.0, "unreachable": why}
    if why:
        return [], stats
    plans: list[list[tuple[int, ...]]] = []
    for k in range(job.path_searches):
        if len(plans) >= job.n_paths:
            break
        rng = np.random.default_rng(
            np.random.SeedSequence([*np.atleast_1d(seed.entropy), *seed.spawn_key, k])
        )
        result = search_widening(task, comp, rng)
        stats["searches"] += 1
        stats["checks"] += result.n_checks
        stats["search_s"] += result.time_s
        if result.status != "found" or result.state is None or not task.at_goal(result.state):
            break  # every plan left failed or the budget ran out: another search finds no more
        jumps = task.jump_list(result.state)
        plans.append(jumps)
        task.exclude(jumps)
    return plans, stats


@JOBS.register("stones_collect", config=StonesCollectJobConfig)
def stones_collect_job(cfg: DictConfig, *, run_dir: Path, logger: Any) -> dict[str, float]:
    """Collect ``job.dataset`` into ``job.dataset_dir`` (see ``StonesCollectJobConfig``).

    Map m is drawn from SeedSequence([seed, 0, m]) and its goals from SeedSequence([seed, 1, m]); the
    searches and perturbations of (map m, goal g) from SeedSequence([seed, 2 + g, m]). Each shard's meta
    holds the map's seed, its goal, the plans executed, the executions' outcomes and ``terrain_file``, the
    map with its goal (``terrains/<shard>.json`` in the dataset, ``load_terrain`` reads it); the shards
    hold the fields of ``contactplan.problems.stepping_stones.encoding`` plus int32 ``map``, ``goal_id``,
    ``path``, ``repeat`` and ``jump``. Writes ``trials.jsonl`` / ``.md`` of the run. Metrics:
    ``collect/units``, ``collect/samples``, ``collect/plans``, ``collect/execution_success``.
    """
    from contactplan.learning.shards import shard_exists, write_shard
    from contactplan.problems.stepping_stones.terrain import goal_candidates, save_terrain, terrain_with_goal

    job = make_config(StonesCollectJobConfig, cfg.job, path="job")
    if cfg.checker.name != "physics":
        raise ConfigError(
            "checker", f"is {cfg.checker.name!r}: demonstrations are executions in physics (checker=physics)"
        )
    comp = build_locomotion(cfg)
    # the recovery runs search again while they execute: on components of their own (a check resets its
    # simulator, the one executing the run)
    search_comp = build_locomotion(cfg) if job.dataset == "recovery" else None
    root = Path(job.dataset_dir)
    if job.dataset == "multimod":
        units = [(0, 0, p) for p in range(len(job.multimod_plans))]
    else:
        map_ids = range(job.first_map, job.first_map + job.n_maps)
        units = [(m, g, None) for m in map_ids for g in range(job.n_goals)]
    work = [
        Trial(
            f"map{m:03d}_goal{g}" + ("" if p is None else f"_plan{p}"),
            {"map": m, "goal": g, "plan": -1 if p is None else p},
            (m, g, p),
        )
        for u, (m, g, p) in enumerate(units)
        if u % job.n_shards == job.shard
    ]
    if not work:
        raise ConfigError("job.shard", f"= {job.shard} of job.n_shards = {job.n_shards} has no work")
    maps: dict[int, Any] = {}

    def terrain_of(m: int) -> Any:
        if m not in maps:
            seq = task_seed(cfg.seed, 0, m)
            maps[m] = comp.problem.sample_task(np.random.default_rng(seq), seed=int(seq.generate_state(1)[0]))
        return maps[m].terrain

    def run_one(trial: Trial) -> dict[str, Any]:
        m, g, p = trial.payload
        name = trial.key
        if shard_exists(root, name):
            return {"status": "exists", "samples": 0, "plans": 0, "executions": 0, "successes": 0}
        terrain = terrain_of(m)
        seq = task_seed(cfg.seed, 2 + g, m)
        rng = np.random.default_rng(seq)
        stats: dict[str, Any] = {}
        if p is not None:  # multimod: the given plan to the diagonal goal
            start = terrain.start
            jumps = [start] * comp.problem.cfg.start_repeats
            for move in job.multimod_plans[p]:
                jumps.append(shifted_stance(terrain, jumps[-1], move))
            terrain = terrain_with_goal(terrain, jumps[-1])
            plans = [jumps]
            rng = np.random.default_rng(task_seed(cfg.seed, 2 + p, m))
        else:
            nominal = terrain.nominal_stance(terrain.start_centre[:2])
            params = comp.problem.terrain_params
            goals = goal_candidates(
                terrain.stones[:, :2],
                terrain.available,
                nominal,
                goal_distance=params["goal_distance"],
                goal_tolerance=params["goal_tolerance"],
            )
            goal_rng = np.random.default_rng(task_seed(cfg.seed, 1, m))
            order = goal_rng.permutation(len(goals))
            if g >= len(goals):
                return {"status": "no goal", "samples": 0, "plans": 0, "executions": 0, "successes": 0}
            terrain = terrain_with_goal(terrain, goals[order[g]])
            plans, stats = find_paths(comp, terrain, job, seq)
        if job.dataset == "recovery":
            samples, runs = execute_recovery(comp, search_comp, terrain, plans, job, rng)
        else:
            samples, runs = execute_demonstrations(comp, terrain, plans, job, rng)
        successes = sum(r["success"] for r in runs)
        failures = Counter(r["reason"] for r in runs if not r["success"])
        row = {
            "status": "unreachable" if stats.get("unreachable") else ("samples" if samples else "no samples"),
            "samples": int(len(samples["jump"])) if samples else 0,
            "plans": len(plans),
            "executions": len(runs),
            "successes": successes,
            "searches": stats.get("searches", 0),
            "checks": stats.get("checks", 0),
            "search_s": stats.get("search_s", 0.0),
            "failures": ", ".join(f"{n} {why}" for why, n in failures.most_common()),
        }
        if samples:
            n = len(samples["jump"])
            samples["map"] = np.full(n, m, dtype=np.int32)
            samples["goal_id"] = np.full(n, g, dtype=np.int32)
            samples["path"] = samples["path"].astype(np.int32)
            samples["repeat"] = samples["repeat"].astype(np.int32)
            samples["jump"] = samples["jump"].astype(np.int32)
            # the map with its goal beside the shard (written first: the shard marks the unit done)
            terrain_file = Path("terrains") / f"{name}.json"
            save_terrain(terrain, root / terrain_file)
            meta = {
                "dataset": job.dataset,
                "seed": int(cfg.seed),
                "terrain_file": str(terrain_file),
                "map": m,
                "terrain_seed": terrain.seed,
                "goal": list(terrain.goal),
                "plans": [[list(s) for s in plan] for plan in plans],
                "executions": runs,
                "n_stones": int(terrain.n_stones),
                "frame": "base",
            }
            write_shard(root, name, samples, meta=meta)
        return row

    runner = TrialRunner(run_dir, config=cfg, logger=logger, desc="stones_collect", progress=job.progress)
    rows = runner.run(
        work,
        run_one,
        describe=lambda r: (
            f"{r['status']}: {r['plans']} plans, {r['successes']}/{r['executions']} executions, "
            f"{r['samples']} samples"
        ),
    )
    new = [r for r in rows if r["status"] != "exists"]
    executions = sum(r["executions"] for r in new)
    log.info("stones_collect: %d units run, %d already in %s", len(new), len(rows) - len(new), root)
    metrics = {
        "collect/units": float(len(rows)),
        "collect/units_run": float(len(new)),
        "collect/samples": float(sum(r["samples"] for r in new)),
        "collect/plans": float(sum(r["plans"] for r in new)),
        "collect/execution_success": sum(r["successes"] for r in new) / executions if executions else np.nan,
    }
    return {k: v for k, v in metrics.items() if np.isfinite(v)}
