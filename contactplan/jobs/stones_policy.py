"""Job ``stones_policy``: the paper's locomotion learning experiments (sec. 4.1) with trained policies.

``multimod`` (sec. 4.1.1, Fig. 3), ``static_env`` and ``dynamic_env`` (sec. 4.1.2) and ``policy_latency``;
each writes its tables (``.csv`` / ``.md``), plots and the plan files of the runs (stepping-stone format,
checked by the independent plan check). Policies are checkpoints of ``job=train`` (``mlp``,
``pointer_net``, ``unet1d``) run by ``searcher=policy``; the reference plans come from the run's method
(MCTS).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from omegaconf import DictConfig

from contactplan.config import ConfigError, at_least, counts, make_config, one_of, require
from contactplan.jobs.locomotion import (
    LocomotionComponents,
    ReplanningExpert,
    StoneRemover,
    build_locomotion,
    plan_stones_task,
    stones_plan_file,
)
from contactplan.jobs.stones_collect import MULTIMOD_PLANS, shifted_stance
from contactplan.jobs.trials import task_seed, write_table
from contactplan.registry import JOBS
from contactplan.searchers.policy import CHOOSE, ON_INVALID, PROJECTIONS

log = logging.getLogger(__name__)

EXPERIMENTS = ("multimod", "static_env", "dynamic_env", "policy_latency")
#: dynamic_env's row of the method itself (job.mcts_replan): MCTS searching again whenever stones vanish
MCTS_REPLAN = "MCTS (re-plan)"
DEFAULT_POLICIES = {"Diffusion": "checkpoints/stones_unet1d_multigoal.pt"}


@dataclass(frozen=True, kw_only=True)
class StonesPolicyJobConfig:
    """Job ``stones_policy``: ``experiment`` with the trained ``policies`` (table label: checkpoint; a label
    set to null is left out).

    ``multimod``: ``runs`` seeded runs per policy from the start to the diagonal goal ``multimod_goal`` of
    the multimod map (no stone removed, alpha = 0): which of the two demonstrated plans
    (``multimod_plans``) each run follows, or which way it moves first; the Fig. 3 plot.
    ``static_env``: ``n_maps`` maps of the problem config drawn from the run's seed (unseen: the training
    data uses another), on each up to ``n_goals`` goals that the method (MCTS) solves, each run once by
    each policy; ``train_replays`` goals of the training data (``train_dataset``) on maps that every policy
    trained on (its checkpoint's training split) replayed once, a plan being new when it is none of the
    goal's training plans; the corner goal (of those replayed, the one farthest from its start) replayed
    ``runs`` times: successes and distinct plans.
    ``dynamic_env``: ``dynamic_maps`` maps with a diagonal goal that MCTS solves, ``dynamic_trials`` runs
    each; before every jump ``removed_per_jump`` stones of MCTS's plan (not under the feet, not the goal)
    are removed: they vanish from the simulated scene, are masked for the policy and are never a foothold
    after (a foot on one is off the stones). A run at the goal writes its plan file on the map as the run
    began (``reported.removed_before_calls``: the stones taken before each call) and succeeds where that
    file passes the plan check, as in static_env. With ``mcts_replan`` the method itself is a row too: it
    follows its plan and searches again from the current stance whenever a stone of the plan vanishes.
    The diffusion policies sample with ``sampling_steps[0]`` DDIM steps (15, the paper's, by default) in
    every experiment but ``policy_latency``, which measures, per step count of ``sampling_steps``, the
    p50 / p95 time of one policy call (batch 1, one torch thread) over ``latency_repeats`` calls on
    recorded inputs, eager and TorchScript, and success on ``latency_goals`` of the static unseen goals.
    """

    reads: ClassVar[tuple[str, ...]] = ("problem", "robot", "method", "simulator", "checker")
    name: str = "stones_policy"
    experiment: str = "static_env"
    policies: dict[str, str | None] = field(default_factory=lambda: dict(DEFAULT_POLICIES))
    # DDIM steps of the diffusion policies: the first in every experiment, each one in policy_latency
    sampling_steps: list[int] = field(default_factory=lambda: [15, 5, 2])
    max_calls: int = 12  # policy calls per run at most
    # samples per policy call, a kinematically valid one kept by `choose` (searcher=policy's candidates;
    # 1: the paper's planner)
    candidates: int = 1
    # with candidates > 1, prefer those whose stances pass the gate's leg reach and clearance at rest
    # (searcher=policy's check_legs)
    check_legs: bool = True
    # with candidates > 1 and none valid: stay (jump in place, draw again), closest or first_jump
    # (searcher=policy's on_invalid)
    on_invalid: str = "stay"
    # among the valid candidates: nearest (least projection error) or sampled (the first drawn)
    # (searcher=policy's choose)
    choose: str = "nearest"
    # distinct (the four feet of a stance onto four different stones, nearest in sum, each within the plan
    # format's step where it can), stone (each foot onto its nearest stone alone, the paper's literally)
    # or stance (searcher=policy's projection)
    projection: str = "distinct"
    # 1 (a policy call before every jump, the paper's) or 2 (both predicted stances executed, a call every
    # other jump; searcher=policy's stances_per_call)
    stances_per_call: int = 1
    # diffusion policies: the sampler moves the denoised stances onto the available stones at every DDIM
    # step but the last (searcher=policy's snap; the MLP and the Pointer-Net have no such steps)
    snap: bool = False
    runs: int = 20
    multimod_goal: list[int] = field(default_factory=lambda: [2, 2])
    multimod_plans: list[list[list[int]]] = field(default_factory=lambda: [list(p) for p in MULTIMOD_PLANS])
    n_maps: int = 20
    n_goals: int = 2
    goal_attempts: int = 6  # goals tried per map to find n_goals that MCTS solves
    train_dataset: str = "outputs/datasets/stones/multigoal"
    train_replays: int = 20
    dynamic_maps: int = 5
    dynamic_trials: int = 10
    removed_per_jump: int = 2
    # dynamic_env: also the method itself, searching again from the current stance whenever a stone of its
    # plan vanishes (ReplanningExpert; the row MCTS_REPLAN)
    mcts_replan: bool = False
    latency_repeats: int = 100
    latency_goals: int = 10
    progress: bool = True
    objective: str | None = None  # the metric a sweep optimises (returned by the run)

    def __post_init__(self) -> None:
        one_of(self, "experiment", EXPERIMENTS)
        one_of(self, "on_invalid", ON_INVALID)
        one_of(self, "choose", CHOOSE)
        one_of(self, "projection", PROJECTIONS)
        one_of(self, "stances_per_call", (1, 2))
        # a label set to null is left out (job.policies.MLP=null: a run without it)
        object.__setattr__(self, "policies", {k: v for k, v in self.policies.items() if v is not None})
        alone = self.experiment == "dynamic_env" and self.mcts_replan  # MCTS's row needs no policy
        require(len(self.policies) >= 1 or alone, "policies", "is empty: give {label: checkpoint file}")
        for label, path in self.policies.items():
            require(
                bool(path), f"policies.{label}", "is empty: give a checkpoint file (or null to leave it out)"
            )
        ok = len(self.sampling_steps) >= 1 and all(isinstance(k, int) and k >= 1 for k in self.sampling_steps)
        require(ok, "sampling_steps", f"must be integers >= 1, got {list(self.sampling_steps)!r}")
        counts(self, "max_calls", "candidates", "runs", "n_maps", "n_goals", "goal_attempts", "dynamic_maps")
        counts(self, "dynamic_trials", "latency_repeats", "latency_goals")
        at_least(self, 0, "train_replays", "removed_per_jump")


def _policy_comp(
    comp: LocomotionComponents, label: str, checkpoint: str, job: Any, steps: int | None = None
) -> Any:
    """The components with ``checkpoint``'s policy as searcher, sampling with ``steps`` DDIM steps (None:
    ``job.sampling_steps[0]``)."""
    from contactplan.searchers.policy import PolicySearch

    try:
        searcher = PolicySearch(
            checkpoint=checkpoint,
            sampling_steps=job.sampling_steps[0] if steps is None else steps,
            max_calls=job.max_calls,
            candidates=job.candidates,
            check_legs=job.check_legs,
            on_invalid=job.on_invalid,
            choose=job.choose,
            projection=job.projection,
            stances_per_call=job.stances_per_call,
        )
    except (ValueError, OSError) as err:
        raise ConfigError(f"job.policies.{label}", str(err)) from err
    if job.snap and hasattr(searcher.model, "nearest_stones"):
        searcher.cfg = dataclasses.replace(searcher.cfg, snap=True)
    return dataclasses.replace(
        comp, searcher=searcher, planner=f"policy {label}+{type(comp.solver).__name__}"
    )


def canonical(jumps: list) -> tuple:
    """A plan without its in-place start jumps: the stances from the first one that is not the start."""
    stances = [tuple(int(i) for i in s) for s in jumps]
    k = next((i for i, s in enumerate(stances) if s != stances[0]), len(stances))
    return tuple(stances[k:])


def _episode(task: Any, comp: Any, rng: np.random.Generator) -> tuple[dict, dict, Any]:
    """One policy run on ``task``: (its row, its plan dict or {}, the execution or None)."""
    keep: dict[str, Any] = {}
    row, plan = plan_stones_task(task, comp, rng, keep=keep)
    result = keep.get("result")
    stats = result.stats if result is not None else {}
    for key in (
        "policy_calls",
        "latency_ms_median",
        "latency_ms_p95",
        "projection_mm_mean",
        "projection_mm_max",
    ):
        row[key] = stats.get(key, float("nan"))
    execution = result.evaluation.solution if result is not None and result.evaluation is not None else None
    jumps = list(getattr(execution, "jumps", []) or [])
    if execution is not None and not getattr(execution, "success", True):  # why it failed, not "not at goal"
        detail = getattr(execution, "detail", "")
        row["reason"] = execution.reason + (f" ({detail})" if detail else "")
    row["plan"] = " ".join("-".join(str(i) for i in s) for s in canonical(jumps)) if jumps else ""
    return row, plan, execution


def _save(plan: dict, path: Path) -> str:
    from contactplan.plans import save_plan

    if not plan:
        return ""
    save_plan(plan, path)
    return str(path)


def _unseen_goals(comp: Any, cfg: DictConfig, job: Any, run_dir: Path, maps: range) -> list[tuple]:
    """(task, MCTS row, MCTS plan) of up to ``n_goals`` goals per map that the method solves, the maps
    drawn from the run's seed (SeedSequence([seed, 0, m]), the goals' order from [seed, 1, m])."""
    from contactplan.problems.stepping_stones.terrain import goal_candidates, terrain_with_goal

    out = []
    for m in maps:
        seq = task_seed(cfg.seed, 0, m)
        base = comp.problem.sample_task(
            np.random.default_rng(seq), seed=int(seq.generate_state(1)[0])
        ).terrain
        params = comp.problem.terrain_params
        goals = goal_candidates(
            base.stones[:, :2],
            base.available,
            base.nominal_stance(base.start_centre),
            goal_distance=params["goal_distance"],
            goal_tolerance=params["goal_tolerance"],
        )
        order = np.random.default_rng(task_seed(cfg.seed, 1, m)).permutation(len(goals))
        solved = 0
        for g in order[: job.goal_attempts]:
            task = comp.problem.task(terrain_with_goal(base, goals[g]))
            row, plan = plan_stones_task(
                task, comp, np.random.default_rng(task_seed(cfg.seed, 2, m * 100 + int(g)))
            )
            if row["success"]:
                row.update(map=m, goal=list(task.terrain.goal))
                _save(plan, run_dir / "plans" / "mcts" / f"map{m:03d}_goal{int(g)}.json")
                out.append((comp.problem.task(task.terrain), row, plan))
                solved += 1
                if solved >= job.n_goals:
                    break
    return out


def _call_summary(rows: list[dict]) -> dict[str, float]:
    """The policy calls of ``rows`` (runs): projection error mean and max (mm) and median latency (ms)."""
    return {
        "projection_mm_mean": float(np.nanmean([r["projection_mm_mean"] for r in rows])),
        "projection_mm_max": float(np.nanmax([r["projection_mm_max"] for r in rows])),
        "latency_ms_median": float(np.nanmedian([r["latency_ms_median"] for r in rows])),
    }


def _metrics(experiment: str, summary: list[dict], keys: tuple[str, ...]) -> dict[str, float]:
    """The numbers of a summary table as ``<experiment>/<key values>/<column>`` (e.g.
    ``static_env/Diffusion/unseen/success_rate``); empty cells are left out."""
    return {
        "/".join([experiment, *(str(s[k]) for k in keys), column]): float(v)
        for s in summary
        for column, v in s.items()
        if column not in keys and isinstance(v, (int, float))
    }


def _multimod(job: Any, cfg: DictConfig, comp: Any, run_dir: Path) -> tuple[list[dict], dict[str, float]]:
    from contactplan.problems.stepping_stones.terrain import terrain_with_goal

    seq = task_seed(cfg.seed, 0, 0)
    base = comp.problem.sample_task(np.random.default_rng(seq), seed=int(seq.generate_state(1)[0])).terrain
    start = base.start
    demos = []
    for moves in job.multimod_plans:
        stances = [start]
        for move in moves:
            stances.append(shifted_stance(base, stances[-1], move))
        demos.append(tuple(stances[1:]))
    terrain = terrain_with_goal(base, demos[0][-1])
    rows, paths, summary = [], {}, []
    for label, checkpoint in job.policies.items():
        pcomp = _policy_comp(comp, label, checkpoint, job)
        paths[label] = []
        for r in range(job.runs):
            task = comp.problem.task(terrain)
            row, plan, execution = _episode(task, pcomp, np.random.default_rng(task_seed(cfg.seed, 7, r)))
            jumps = canonical(getattr(execution, "jumps", []) or [])
            first = (
                np.asarray(terrain.stones[list(jumps[0])][:, :2].mean(0) - terrain.start_centre)
                if jumps
                else None
            )
            mode = next((f"plan {i}" for i, d in enumerate(demos) if jumps == d), "other")
            row.update(
                policy=label,
                run=r,
                mode=mode,
                first_move="" if first is None else ("straight" if abs(first[0]) > abs(first[1]) else "left"),
                plan_file=_save(plan, run_dir / "plans" / label / f"run_{r:02d}.json"),
            )
            rows.append(row)
            if execution is not None:
                paths[label].append(np.asarray(execution.base)[:, 1:4])
        mine = [r for r in rows if r["policy"] == label]
        ok = [r for r in mine if r["success"]]
        summary.append(
            {
                "policy": label,
                "runs": len(mine),
                "success": len(ok),
                "straight_first": sum(r["first_move"] == "straight" for r in ok),
                "left_first": sum(r["first_move"] == "left" for r in ok),
                **{f"plan_{i}": sum(r["mode"] == f"plan {i}" for r in ok) for i in range(len(demos))},
                "other_plans": sum(r["mode"] == "other" for r in ok),
                "distinct_plans": len({r["plan"] for r in ok}),
                **_call_summary(mine),
            }
        )
    columns = list(summary[0])
    md = write_table(summary, columns, run_dir / "multimod")
    log.info("multimod\n%s", md)
    _plot_paths(terrain, paths, run_dir / "multimod_paths.png")
    return rows, _metrics("multimod", summary, ("policy",))


def _plot_paths(terrain: Any, paths: dict[str, list[np.ndarray]], out: Path) -> Path:
    """Fig. 3: the base x-y path of every run per policy, start stones circled red, goal stones green; the
    marker size grows with the base height."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    fig, axes = plt.subplots(1, len(paths), figsize=(4.2 * len(paths), 4.0), squeeze=False)
    stones = terrain.stones
    lo = np.minimum(stones[list(terrain.start), :2].min(0), stones[list(terrain.goal), :2].min(0)) - 0.25
    hi = np.maximum(stones[list(terrain.start), :2].max(0), stones[list(terrain.goal), :2].max(0)) + 0.25
    for ax, (label, runs) in zip(axes[0], paths.items(), strict=True):
        for i in np.flatnonzero(terrain.available):
            ax.add_patch(Circle(tuple(stones[i, :2]), terrain.radius, color="0.85"))
        for ids, colour in ((terrain.start, "red"), (terrain.goal, "green")):
            for i in ids:
                ax.add_patch(Circle(tuple(stones[i, :2]), terrain.radius, fill=False, ec=colour, lw=2))
        for path in runs:
            ax.plot(path[:, 0], path[:, 1], lw=0.8, alpha=0.6)
            ax.scatter(
                path[:, 0], path[:, 1], s=40 * np.clip(path[:, 2] - path[:, 2].min(), 0, None) + 1, alpha=0.3
            )
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_title(f"{label} ({len(runs)} runs)")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _training_maps(job: Any, dataset_seed: int | None) -> set[str] | None:
    """The map groups (``stones_datamodule.map_group``) that every policy of ``job.policies`` trained on,
    from its checkpoint's ``train_groups``; None where no policy's data was split by map (then every map
    of the dataset is one). A policy trained on data of another collection seed than ``dataset_seed`` is
    an error: its map ids name other maps."""
    from contactplan.learning.checkpoint import CheckpointError, load_checkpoint

    maps: set[str] | None = None
    for label, checkpoint in job.policies.items():
        try:
            meta = load_checkpoint(checkpoint)[1]
        except CheckpointError as err:
            raise ConfigError(f"job.policies.{label}", str(err)) from err
        if meta.get("split_by") != "map":
            continue
        trained_seed = meta.get("dataset_meta", {}).get("seed")
        if trained_seed != dataset_seed:
            raise ConfigError(
                f"job.policies.{label}",
                f"trained on data of collection seed {trained_seed}, job.train_dataset is of seed "
                f"{dataset_seed}: its map ids name other maps",
            )
        mine = set(meta.get("train_groups", []))
        maps = mine if maps is None else maps & mine
    return maps


def _training_goals(job: Any, seed: int) -> list[tuple[Any, set, str]]:
    """(terrain with its goal, its training plans (canonical), shard) of ``train_replays`` seeded goals of
    ``train_dataset`` on maps that every policy trained on (its checkpoint's training split: a goal of a
    validation map is no training goal)."""
    from contactplan.learning.shards import dataset_manifest
    from contactplan.learning.stones_datamodule import map_group
    from contactplan.problems.stepping_stones.terrain import load_terrain

    root = Path(job.train_dataset)
    if not root.is_dir():
        raise ConfigError(
            "job.train_dataset",
            f"{root} does not exist: collect it (make policies, or +experiment=stones_collect_multigoal) "
            "or set job.train_replays=0",
        )
    entries = [e for e in dataset_manifest(root) if e.get("meta", {}).get("terrain_file")]
    if not entries:
        raise ConfigError("job.train_dataset", f"{root} has no stones_collect shards with their maps")
    maps = _training_maps(job, entries[0]["meta"].get("seed"))
    if maps is not None:
        entries = [e for e in entries if map_group(e["meta"]["map"]) in maps]
        if not entries:
            raise ConfigError(
                "job.train_dataset",
                f"{root} holds no goal on a map that every policy of job.policies trained on",
            )
    order = np.random.default_rng(task_seed(seed, 5, 0)).permutation(len(entries))
    out = []
    for i in order[: job.train_replays]:
        meta = entries[i]["meta"]
        terrain = load_terrain(root / meta["terrain_file"])
        out.append((terrain, {canonical(p) for p in meta["plans"]}, entries[i]["name"]))
    return out


def _static_env(job: Any, cfg: DictConfig, comp: Any, run_dir: Path) -> tuple[list[dict], dict[str, float]]:
    replays = _training_goals(job, cfg.seed) if job.train_replays else []  # before the searches: its errors
    unseen = _unseen_goals(comp, cfg, job, run_dir, range(job.n_maps))
    rows: list[dict] = []
    for label, checkpoint in job.policies.items():
        pcomp = _policy_comp(comp, label, checkpoint, job)
        for k, (task, ref, _) in enumerate(unseen):
            row, plan, _ = _episode(task, pcomp, np.random.default_rng(task_seed(cfg.seed, 8, k)))
            row.update(policy=label, split="unseen", map=ref["map"], goal=ref["goal"], new="")
            row["plan_file"] = _save(plan, run_dir / "plans" / label / "unseen" / f"goal_{k:03d}.json")
            rows.append(row)
        for k, (terrain, known, shard) in enumerate(replays):
            row, plan, _ = _episode(
                comp.problem.task(terrain), pcomp, np.random.default_rng(task_seed(cfg.seed, 9, k))
            )
            new = (
                bool(row["success"])
                and tuple(tuple(int(i) for i in s.split("-")) for s in row["plan"].split()) not in known
            )
            row.update(policy=label, split="train", map=shard, goal=list(terrain.goal), new=new)
            row["plan_file"] = _save(plan, run_dir / "plans" / label / "train" / f"{shard}.json")
            rows.append(row)
        if replays:  # the corner goal: the replayed goal farthest from its start
            far = max(replays, key=lambda r: float(np.linalg.norm(r[0].goal_centre - r[0].start_centre)))
            terrain, known, shard = far
            for r in range(job.runs):
                row, plan, _ = _episode(
                    comp.problem.task(terrain), pcomp, np.random.default_rng(task_seed(cfg.seed, 10, r))
                )
                row.update(policy=label, split="corner", map=shard, goal=list(terrain.goal), new="")
                row["plan_file"] = _save(plan, run_dir / "plans" / label / "corner" / f"run_{r:02d}.json")
                rows.append(row)
    summary = []
    for label in job.policies:
        for split in ("unseen", "train", "corner"):
            mine = [r for r in rows if r["policy"] == label and r["split"] == split]
            if not mine:
                continue
            ok = [r for r in mine if r["success"]]
            summary.append(
                {
                    "policy": label,
                    "split": split,
                    "goals_or_runs": len(mine),
                    "success_rate": len(ok) / len(mine),
                    "new_plans": (sum(bool(r["new"]) for r in ok) / len(ok))
                    if split == "train" and ok
                    else "",
                    "distinct_plans": len({r["plan"] for r in ok}),
                    **_call_summary(mine),
                }
            )
    md = write_table(summary, list(summary[0]), run_dir / "static_env")
    log.info("static_env (%d unseen goals that MCTS solved)\n%s", len(unseen), md)
    return rows, _metrics("static_env", summary, ("policy", "split"))


def _dynamic_env(job: Any, cfg: DictConfig, comp: Any, run_dir: Path) -> tuple[list[dict], dict[str, float]]:
    import torch

    goals = []
    m = 0
    while len(goals) < job.dynamic_maps and m < 10 * job.dynamic_maps:
        for task, _, plan in _unseen_goals(comp, cfg, job, run_dir, range(1000 + m, 1001 + m)):
            d = task.terrain.goal_centre - task.terrain.start_centre
            ex, ey = task.terrain.spacing
            if abs(d[0]) >= 0.9 * ex and abs(d[1]) >= 0.9 * ey:  # diagonal: both axes at least a node
                goals.append((task, plan))
                break
        m += 1
    if not goals:
        raise RuntimeError("dynamic_env: MCTS solved no diagonal goal on the maps tried")
    executor = comp.checker.executor
    # MCTS's own row: the searches run on components of their own (their checks reset a simulator)
    search_comp = build_locomotion(cfg) if job.mcts_replan else None
    labels = [*job.policies, *([MCTS_REPLAN] if job.mcts_replan else [])]
    rows = []
    for label in labels:
        pcomp = None if label == MCTS_REPLAN else _policy_comp(comp, label, job.policies[label], job)
        for g, (task, plan) in enumerate(goals):
            # the stones MCTS's plan steps on, but for the start and the goal: those that get removed
            stones = {int(i) for stance in plan["jumps"] for i in stance}
            stones -= set(task.terrain.start) | set(task.terrain.goal)
            for t in range(job.dynamic_trials):
                terrain = dataclasses.replace(task.terrain, removed=task.terrain.removed.copy())
                rng = np.random.default_rng(task_seed(cfg.seed, 11, g * 1000 + t))
                planner_seed = int(rng.integers(2**62))  # then the removals: the same draws for every row
                if pcomp is None:
                    first = [tuple(int(i) for i in s) for s in plan["jumps"]]
                    planner: Any = ReplanningExpert(
                        search_comp, terrain, first, np.random.default_rng(planner_seed)
                    )
                else:
                    # the task on the stones left as they are removed: its rules, among the stones left
                    planner = pcomp.searcher.planner(
                        comp.problem.task(terrain),
                        comp.robot,
                        torch.Generator().manual_seed(planner_seed),
                        legs_ok=pcomp.searcher.legs_check(task, terrain),
                    )
                remover = StoneRemover(planner, terrain, stones, job.removed_per_jump, rng)
                t0 = time.perf_counter()
                with torch.inference_mode():
                    result = executor.run(
                        terrain, [terrain.start], comp.solver, on_stance=remover, goal=terrain.goal
                    )
                wall = time.perf_counter() - t0  # the closed-loop run: the plan is made as it goes
                at_goal = bool(result.success) and tuple(result.jumps[-1]) == tuple(terrain.goal)
                run_plan, violations = {}, []
                if at_goal:  # its plan file, on the map as the run began (the stones removed on the way in
                    # reported.removed_before_calls: the stones taken before each policy call)
                    run_plan, violations = stones_plan_file(
                        task,
                        comp,
                        [tuple(int(i) for i in s) for s in result.jumps],
                        result,
                        {
                            "found": True,
                            "solve_time_s": wall,
                            "planner": label,
                            "status": "found",
                            "dynamic_checks": 1,
                            "removed_before_calls": remover.removed,
                        },
                    )
                # as in static_env: a run at the goal whose stances break the plan format fails by it
                success = at_goal and not violations
                reason = getattr(planner, "failure", "") or result.reason
                if at_goal and violations:
                    reason = f"plan format: {violations[0]}"
                path = run_dir / "plans" / label / "dynamic" / f"goal_{g}_trial_{t:02d}.json"
                calls = getattr(planner, "calls", None)  # MCTS steps on the stones: no projection
                errors = np.concatenate([c["projection_m"] for c in calls]) if calls else np.zeros(1)
                rows.append(
                    {
                        "policy": label,
                        "goal": g,
                        "trial": t,
                        "success": success,
                        # MCTS's row: a run that ends where a search found no plan says why
                        "reason": reason,
                        "jumps": len(result.jumps) - 1,
                        "removed": sum(len(r) for r in remover.removed),
                        "plan": " ".join("-".join(str(i) for i in s) for s in canonical(result.jumps)),
                        "projection_mm_mean": 1e3 * float(errors.mean()),
                        "projection_mm_max": 1e3 * float(errors.max()),
                        "searches": getattr(planner, "searches", ""),
                        "plan_file": _save(run_plan, path),
                    }
                )
    summary = []
    for label in labels:
        mine = [r for r in rows if r["policy"] == label]
        summary.append(
            {
                "policy": label,
                "goals": len(goals),
                "trials": len(mine),
                "success_rate": sum(r["success"] for r in mine) / len(mine),
                "removed_per_trial": float(np.mean([r["removed"] for r in mine])),
                "distinct_plans": len({r["plan"] for r in mine if r["success"]}),
            }
        )
    md = write_table(summary, list(summary[0]), run_dir / "dynamic_env")
    log.info("dynamic_env\n%s", md)
    return rows, _metrics("dynamic_env", summary, ("policy",))


def _recorded_inputs(comp: Any, tasks: list, n: int) -> list[dict]:
    """``n`` policy inputs (batch 1 tensors) from the start states of ``tasks``' maps (a robot standing on
    its start stones, at rest), cycling over them."""
    import torch

    from contactplan.problems.stepping_stones.encoding import encode_sample

    executor = comp.checker.executor
    out = []
    for k in range(n):
        terrain = tasks[k % len(tasks)].terrain
        q, v = executor.initial_state(terrain.stones[list(terrain.start)])
        sample = encode_sample(terrain, q, v, comp.robot.foot_positions(q), terrain.goal)
        out.append({key: torch.from_numpy(np.asarray(val))[None] for key, val in sample.items()})
    return out


def _policy_latency(
    job: Any, cfg: DictConfig, comp: Any, run_dir: Path
) -> tuple[list[dict], dict[str, float]]:
    import torch

    from contactplan.models.latency import RUNTIMES, measure_latency

    unseen = _unseen_goals(comp, cfg, job, run_dir, range(job.n_maps))[: job.latency_goals]
    if not unseen:
        raise RuntimeError("policy_latency: MCTS solved no goal on the maps tried")
    inputs = _recorded_inputs(comp, [t for t, _, _ in unseen], 1)
    rows: list[dict] = []
    summary = []
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the success runs too: the policy's calls as timed
    try:
        for label, checkpoint in job.policies.items():
            for steps in job.sampling_steps:
                pcomp = _policy_comp(comp, label, checkpoint, job, steps)
                model = pcomp.searcher.model
                timing = {}
                # eager, and for a diffusion model its denoising network in each runtime
                for runtime in RUNTIMES if model.config.name == "unet1d" else ("eager",):
                    t = measure_latency(
                        model, inputs[0], steps=steps, repeats=job.latency_repeats, runtime=runtime
                    )
                    timing.update({f"{runtime}_p50_ms": t["p50_ms"], f"{runtime}_p95_ms": t["p95_ms"]})
                results = []
                for k, (task, _, _) in enumerate(unseen):
                    task = comp.problem.task(task.terrain)
                    row, plan, _ = _episode(task, pcomp, np.random.default_rng(task_seed(cfg.seed, 12, k)))
                    row.update(policy=label, steps=steps, goal=k)
                    row["plan_file"] = _save(
                        plan, run_dir / "plans" / label / f"steps_{steps}" / f"goal_{k:03d}.json"
                    )
                    rows.append(row)
                    results.append(row["success"])
                summary.append(
                    {"policy": label, "steps": steps, **timing, "success_rate": float(np.mean(results))}
                )
    finally:
        torch.set_num_threads(threads)
    md = write_table(summary, list(summary[0]), run_dir / "policy_latency")
    log.info("policy_latency (one torch thread, batch 1; success on %d unseen goals)\n%s", len(unseen), md)
    return rows, _metrics("policy_latency", summary, ("policy", "steps"))


@JOBS.register("stones_policy", config=StonesPolicyJobConfig)
def stones_policy_job(cfg: DictConfig, *, run_dir: Path, logger: Any) -> dict[str, float]:
    """Run ``job.experiment`` (see ``StonesPolicyJobConfig``); writes ``<experiment>.{csv,md}``, the runs'
    rows (``runs.{csv,md}``), the plan files under ``plans/`` (MCTS's reference plans under ``plans/mcts``)
    and, for multimod, ``multimod_paths.png`` (Fig. 3). Metrics: ``<experiment>/<policy>/...``."""
    from contactplan.jobs.trials import log_tables

    job = make_config(StonesPolicyJobConfig, cfg.job, path="job")
    if cfg.checker.name != "physics":
        raise ConfigError(
            "checker", f"is {cfg.checker.name!r}: the policies run in physics (checker=physics)"
        )
    comp = build_locomotion(cfg)
    t0 = time.perf_counter()
    run = {
        "multimod": _multimod,
        "static_env": _static_env,
        "dynamic_env": _dynamic_env,
        "policy_latency": _policy_latency,
    }[job.experiment]
    rows, metrics = run(job, cfg, comp, run_dir)
    columns = [c for c in RUN_COLUMNS if any(c in r for r in rows)]
    write_table(rows, columns, run_dir / "runs")
    log_tables(logger, "stones_policy", [(job.experiment, columns, rows)])
    log.info("stones_policy %s: %d runs in %.0f s", job.experiment, len(rows), time.perf_counter() - t0)
    return {k: v for k, v in metrics.items() if np.isfinite(v)}


#: The columns of ``runs.{csv,md}``: one row per policy run (or dynamic trial).
RUN_COLUMNS = [
    "policy",
    "split",
    "steps",
    "run",
    "trial",
    "map",
    "goal",
    "success",
    "reason",
    "mode",
    "first_move",
    "new",
    "jumps",
    "removed",
    "searches",
    "policy_calls",
    "latency_ms_median",
    "projection_mm_mean",
    "projection_mm_max",
    "plan",
    "plan_file",
]
