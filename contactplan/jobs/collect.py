"""Job ``collect``: search data of cube tasks (visited states, visits, values, feasibility) as shards."""

from __future__ import annotations

import logging
from collections.abc import Hashable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from omegaconf import DictConfig

from contactplan.config import ConfigError, at_least, counts, make_config, require
from contactplan.jobs.manipulation import build_components
from contactplan.jobs.trials import Trial, TrialRunner, task_seed
from contactplan.problems.cube.encoding import DEFAULT_GOAL_HORIZONS
from contactplan.problems.cube.motion import check_primitives
from contactplan.registry import JOBS

log = logging.getLogger(__name__)

# Appendix B: motions of one and two primitives (the learned guide is then tested on longer chains).
DEFAULT_TASKS = [["SC", "SC"], ["SC", "L"], ["SC", "P"], ["L", "P"], ["L"], ["P"]]


@dataclass(frozen=True, kw_only=True)
class CollectJobConfig:
    """Job ``collect``: ``trials`` seeded tasks per group of ``tasks`` (``group_trials`` for some), searched
    by the method with its tree kept (``method.searcher.keep_trace``), every visited state (and every prefix
    of a checked plan) a sample of the dataset in ``dataset_dir``.

    One shard per task (``<group>_<trial>``), so a collection that is interrupted resumes where it stopped
    (a task whose shard exists is skipped), and a multirun over ``shard`` / ``n_shards`` (joblib on one
    machine, submitit on a cluster) writes into the same dataset with no two processes on one file.
    """

    reads: ClassVar[tuple[str, ...]] = ("problem", "robot", "method", "trials")
    name: str = "collect"
    tasks: list[list[str]] = field(default_factory=lambda: [list(g) for g in DEFAULT_TASKS])
    # trials of a group ("L+P": 75) instead of the run's trials (SPEC's data: 200 SC+SC, 50 SC+L, 50 SC+P);
    # entries for groups that are not in tasks are unused
    group_trials: dict[str, int] = field(default_factory=dict)
    dataset_dir: str = "outputs/datasets/cube"  # the dataset folder (relative to the working directory)
    shard: int = 0  # this run does the tasks t with t % n_shards == shard
    n_shards: int = 1
    max_segments: int = 20  # the mode window a model sees (the encoder's max_segments)
    # segments ahead of each intermediate goal lambda_h(t), one twist each (SPEC: [1], one segment; a first
    # static segment then sees no motion); the models' goal_dim is 6 per horizon
    goal_horizon: list[int] = field(default_factory=lambda: list(DEFAULT_GOAL_HORIZONS))
    min_visits: int = 1  # a visited state with fewer visits is not a sample
    progress: bool = True
    objective: str | None = None  # the metric a sweep optimises (returned by the run)

    def __post_init__(self) -> None:
        for i, group in enumerate(self.tasks):
            check_primitives(list(group), f"tasks.{i}")
        counts(self, "n_shards", "max_segments", "min_visits")
        for group, n in self.group_trials.items():  # a group not in tasks is allowed (and unused)
            where = f"group_trials.{group}"
            check_primitives(str(group).split("+"), where)
            require(isinstance(n, int) and n >= 1, where, f"must be an integer >= 1, got {n!r}")
        ok = len(self.goal_horizon) >= 1 and all(isinstance(h, int) and h >= 1 for h in self.goal_horizon)
        require(ok, "goal_horizon", f"must be a list of integers >= 1, got {list(self.goal_horizon)!r}")
        at_least(self, 0, "shard")
        ok = self.shard < self.n_shards
        require(ok, "shard", f"must be in [0, n_shards = {self.n_shards}), got {self.shard}")
        require(bool(self.dataset_dir), "dataset_dir", "is empty: give the dataset folder")


def _children(node: Any) -> dict[Hashable, Any]:
    return node.children or {}


def _value_target(node: Any) -> float:
    """SPEC's value target: sum over the children of p * Q, p the normalised visit counts."""
    visited = [c for c in node.children.values() if c.visits]
    total = sum(c.visits for c in visited)
    return sum(c.visits * c.q for c in visited) / total if total else float(node.q)


def state_labels(checks: dict[Hashable, Any]) -> dict[Hashable, np.ndarray]:
    """Per prefix of every checked complete state (a tuple of its first k modes, k < len): the statistics
    of the checked completions below it, as a (3 + 31,) float64 row: [checked, feasible, reward sum, then
    the count of feasible completions whose next mode is each of the 31 modes of ``encoding.MODES``]."""
    from contactplan.problems.cube.encoding import N_MODES, mode_index

    rows: dict[Hashable, np.ndarray] = {}
    for state, ev in checks.items():
        state = tuple(state)
        for k in range(len(state)):
            row = rows.get(state[:k])
            if row is None:
                row = rows[state[:k]] = np.zeros(3 + N_MODES)
            row[0] += 1
            row[2] += float(ev.reward)
            if ev.feasible:
                row[1] += 1
                row[3 + mode_index(state[k])] += 1
    return rows


def tree_samples(task: Any, root: Any, checks: dict[Hashable, Any], encoder: Any, *, min_visits: int) -> dict:
    """The samples of one search: every expanded state of the tree visited ``min_visits`` times, and every
    incomplete prefix of every checked complete state (the states a rollout passed through).

    Each sample is the encoder's fields of the state plus
    ``policy`` (31,) float32: the visit counts of its tree children normalised over the legal modes (SPEC's
    policy target; all zeros for a prefix outside the tree);
    ``policy_plans`` (31,) float32: the next modes of the feasible checked completions below it, normalised
    (all zeros where none was feasible): the modes that led to a feasible plan;
    ``value`` () float32: sum over the tree children of p * Q (SPEC); outside the tree the mean reward of
    the checked completions below it (the same Monte-Carlo estimate);
    ``visits`` () int32 (0 outside the tree); ``checked`` / ``feasible_below`` () int32: checked completions
    below it and how many were feasible;
    ``feasible`` () int8: 1 if a checked completion below it was feasible, 0 if every checked completion
    below it failed, -1 when none was checked.
    """
    from contactplan.problems.cube.encoding import N_MODES, policy_target

    labels = state_labels(checks)
    tree: dict[Hashable, Any] = {}
    stack = [root]
    while stack:
        node = stack.pop()
        kids = _children(node)
        stack.extend(kids.values())
        if kids and node.visits >= min_visits:
            tree[tuple(node.state)] = node
    states = sorted(set(tree) | set(labels), key=lambda s: (len(s), s))  # deterministic, parents first
    if not states:
        return {}
    out = encoder.encode_batch(task, states)
    zeros = np.zeros(N_MODES, dtype=np.float32)
    policy, plans, value = [], [], []
    for state, legal in zip(states, out["legal"], strict=True):
        node, row = tree.get(state), labels.get(state)
        if node is not None:
            policy.append(policy_target({a: c.visits for a, c in node.children.items()}, legal))
            value.append(_value_target(node))
        else:
            policy.append(zeros)
            value.append(row[2] / row[0])
        if row is not None and row[1] > 0:
            plans.append((row[3:] / row[1]).astype(np.float32))
        else:
            plans.append(zeros)
    out["policy"] = np.stack(policy)
    out["policy_plans"] = np.stack(plans)
    out["value"] = np.array(value, dtype=np.float32)
    out["visits"] = np.array([tree[s].visits if s in tree else 0 for s in states], dtype=np.int32)
    stats = np.array([labels[s][:2] if s in labels else (0, 0) for s in states], dtype=np.int64)
    out["checked"] = stats[:, 0].astype(np.int32)
    out["feasible_below"] = stats[:, 1].astype(np.int32)
    out["feasible"] = np.where(stats[:, 0] == 0, -1, stats[:, 1] > 0).astype(np.int8)
    return out


@JOBS.register("collect", config=CollectJobConfig)
def collect_job(cfg: DictConfig, *, run_dir: Path, logger: Any) -> dict[str, float]:
    """Search ``trials`` seeded tasks of each group of ``job.tasks`` and write their search data.

    Task t of group g is drawn from SeedSequence([seed, g, t]) as in ``benchmark``; its shard
    ``<group>_t<trial>`` in ``job.dataset_dir`` holds one row per visited state (``tree_samples``), and the
    shard ``<group>_t<trial>_checks`` in ``<dataset_dir>/checks`` every checked complete mode sequence
    (``modes`` (T, 2) int8, ``feasible`` bool, ``reward`` float32). Writes ``trials.jsonl`` / ``.md`` of the
    run. Metrics: ``collect/tasks``, ``collect/samples``, ``collect/feasible_fraction`` (of labelled samples),
    ``collect/checks_mean``.
    """
    from contactplan.learning.shards import shard_exists, write_shard
    from contactplan.problems.cube.encoding import CubeEncoder

    job = make_config(CollectJobConfig, cfg.job, path="job")
    if not cfg.method.searcher.get("keep_trace"):
        raise ConfigError("method.searcher.keep_trace", "must be true for job collect (it reads the tree)")
    comp = build_components(cfg)
    encoder = CubeEncoder(max_segments=job.max_segments, goal_horizon=tuple(job.goal_horizon))
    root = Path(job.dataset_dir)
    work = [
        Trial(f"{'+'.join(prims)}_t{t:05d}", {"task": "+".join(prims), "trial": t}, (g, list(prims)))
        for g, prims in enumerate(job.tasks)
        for t in range(job.group_trials.get("+".join(prims), int(cfg.trials)))
        if t % job.n_shards == job.shard
    ]
    if not work:
        raise ConfigError("job.shard", f"= {job.shard} of job.n_shards = {job.n_shards} has no tasks")

    def run_one(trial: Trial) -> dict[str, Any]:
        name = trial.key.replace("+", "-")
        if shard_exists(root, name):
            return {"status": "exists", "samples": 0, "checks": 0, "shard": name}
        g, prims = trial.payload
        seq = task_seed(cfg.seed, g, trial.columns["trial"])
        seed = int(seq.generate_state(1)[0])
        task = comp.problem.sample_task(np.random.default_rng(seq), seed=seed, primitives=prims)
        rng = np.random.default_rng(task_seed(cfg.seed, 10_000 + g, trial.columns["trial"]))
        result = comp.searcher.search(task, comp.solver, rng=rng)
        samples = tree_samples(
            task, result.trace.root, result.trace.checks, encoder, min_visits=job.min_visits
        )
        meta = {"group": trial.columns["task"], "trial": trial.columns["trial"], "task_seed": seed}
        checked = list(result.trace.checks.items())
        # written first; a run killed between the two writes left it, and the rerun keeps it
        if not shard_exists(root / "checks", f"{name}_checks"):
            modes = np.array([[list(m) for m in state] for state, _ in checked], dtype=np.int8)
            if not checked:  # keep the (N, segments, 2) shape of the other tasks' checks
                modes = np.zeros((0, task.n_segments, 2), dtype=np.int8)
            write_shard(
                root / "checks",
                f"{name}_checks",
                {
                    "modes": modes,
                    "feasible": np.array([bool(ev.feasible) for _, ev in checked], dtype=bool),
                    "reward": np.array([ev.reward for _, ev in checked], dtype=np.float32),
                },
                meta=meta,
            )
        if not samples:
            raise RuntimeError(f"task {trial.key}: the search visited no state (its root is terminal?)")
        encoding = {"max_segments": job.max_segments, "goal_horizon": list(job.goal_horizon)}
        write_shard(root, name, samples, meta={**meta, "encoding": encoding})
        labels = samples["feasible"] if samples else np.zeros(0)
        return {
            "status": result.status,
            "samples": len(labels),
            "labelled": int((labels >= 0).sum()),
            "feasible_samples": int((labels == 1).sum()),
            "checks": result.n_checks,
            "feasible_checks": int(sum(ev.feasible for _, ev in checked)),
            "time_s": result.time_s,
            "stopped_by": result.stopped_by,
            "shard": name,
        }

    runner = TrialRunner(
        run_dir,
        config=cfg,
        logger=logger,
        desc="collect",
        progress=job.progress,
    )
    rows = runner.run(
        work, run_one, describe=lambda r: f"{r['status']}, {r['samples']} samples, {r['checks']} checks"
    )
    new = [r for r in rows if r["status"] != "exists"]
    labelled = sum(r.get("labelled", 0) for r in new)
    log.info("collect: %d tasks run, %d already in %s", len(new), len(rows) - len(new), root)
    metrics = {
        "collect/tasks": float(len(rows)),
        "collect/tasks_run": float(len(new)),
        "collect/samples": float(sum(r["samples"] for r in new)),
        "collect/feasible_fraction": (
            sum(r.get("feasible_samples", 0) for r in new) / labelled if labelled else float("nan")
        ),
        "collect/checks_mean": float(np.mean([r["checks"] for r in new])) if new else float("nan"),
    }
    return {k: v for k, v in metrics.items() if np.isfinite(v)}
