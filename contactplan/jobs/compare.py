"""Job ``compare``: several planning methods on the same seeded tasks, one table in the paper's layout."""

from __future__ import annotations

import logging
import re
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from omegaconf import DictConfig

from contactplan.config import ConfigError, at_least, check_method, positive, require
from contactplan.jobs.manipulation import (
    SUMMARY_COLUMNS,
    Components,
    build_components,
    describe_row,
    plan_task,
    summarise,
)
from contactplan.jobs.trials import Trial, TrialRunner, log_tables, markdown_table, task_seed, write_table
from contactplan.problems.cube.motion import check_primitives
from contactplan.registry import JOBS

log = logging.getLogger(__name__)

TRIAL_COLUMNS = [
    "method",
    "group",
    "trial",
    "seed",
    "status",
    "stopped_by",
    "valid",
    "time_s",
    "checks",
    "force_error",
    "torque_error",
    "force_error_max",
    "torque_error_max",
    "sequence",
    "success_common",
    "plan_file",
    "error",
]

# The numeric table (table.csv): the benchmark's summary columns with the method in front.
TABLE_COLUMNS = [
    "task",
    "method",
    "label",
    *SUMMARY_COLUMNS[1:],
    "force_tol",
    "torque_tol",
    "success_rate_common",
    "common_force_tol",
    "common_torque_tol",
]

# The paper's layout (table.md): time over all trials, errors over the successful ones; the paper's error
# columns are the residuals divided by the mass and the inertia (m/s², rad/s²), the N and N·m ones follow;
# "plan bound" is the bound on a plan's mean residuals under which the method's plans count as valid (the
# paper's reading of the MIQP lifts it); the last column judges every method at the job's common bound.
PAPER_COLUMNS = [
    "task",
    "method",
    "trials",
    "success",
    "time mean [s]",
    "time worst [s]",
    "error mean [m/s², rad/s²]",
    "error worst [m/s², rad/s²]",
    "error mean [N, N·m]",
    "error worst [N, N·m]",
    "plan bound [N, N·m]",
    "success at common bound [N, N·m]",
]

_SAFE_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")


@dataclass
class Method:
    """One row kind of the table: a searcher and a solver (and a model), with its own plan tolerances.

    Attributes:
        key: the method's key under ``job.methods`` (also its folder under ``plans/``).
        label: its name in the table (``label:``, else the key).
        index: its position in ``job.methods`` (the order of the table's rows).
        node: the method's config node (``searcher``, ``solver``, optional ``model``).
        force_tol: bound on a plan's mean force residual for it to be valid, N.
        torque_tol: bound on a plan's mean torque residual, N·m.
    """

    key: str
    label: str
    index: int
    node: Any
    force_tol: float
    torque_tol: float


def parse_methods(methods: Any, *, force_tol: float, torque_tol: float) -> list[Method]:
    """Check ``job.methods`` (each a method node, ``MethodConfig``) and return its methods in order.

    Args:
        methods: mapping key -> method node.
        force_tol: the job's bound on the mean force residual of a valid plan, N (a method may set its own).
        torque_tol: the job's bound on the mean torque residual, N·m.

    Raises:
        ConfigError: no methods, a key that cannot be a folder name, a bad method; names the full key.
    """
    if not isinstance(methods, Mapping) or not methods:
        raise ConfigError("job.methods", "is empty: e.g. defaults /method@job.methods.mcts_u: mcts_u")
    out = []
    for i, (key, node) in enumerate(methods.items()):
        where = f"job.methods.{key}"
        if not _SAFE_NAME.match(str(key)):
            raise ConfigError(where, "is not a folder name: letters, digits, '_', '-' or '.'")
        method = check_method(node, path=where)
        ftol = force_tol if method.force_tol is None else method.force_tol
        ttol = torque_tol if method.torque_tol is None else method.torque_tol
        out.append(Method(str(key), method.label or str(key), i, node, ftol, ttol))
    return out


def summarise_methods(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The table: one row per task group and method (groups, then methods, in their run order).

    Each row holds ``summarise``'s columns (success rate and time over all trials, errors over the
    successful ones) for one method on one group, plus ``method`` and ``label``. A trial that ended in
    an error counts as a failure with the time it ran.

    Args:
        rows: trial rows with ``method``, ``method_index``, ``label``, ``group``, ``group_index``,
            ``time_s``, ``success``, ``checks``, ``force_error``, ``torque_error`` (N, N·m), ``mass_kg``
            and ``inertia_kgm2`` (the object's, to scale the errors as the paper's tables do), and the
            method's plan bounds ``force_tol`` and ``torque_tol`` (N, N·m).
    """
    groups = sorted({(r["group_index"], r["group"]) for r in rows})
    methods = sorted({(r["method_index"], r["method"], r["label"]) for r in rows})
    table = []
    for _, group in groups:
        for _, method, label in methods:
            sel = [r for r in rows if r["group"] == group and r["method"] == method]
            if not sel:
                continue
            s = summarise(group, sel, float(sel[0]["mass_kg"]), float(sel[0]["inertia_kgm2"]))
            common = [r.get("success_common") for r in sel]
            s.update(
                method=method,
                label=label,
                force_tol=sel[0].get("force_tol", np.nan),
                torque_tol=sel[0].get("torque_tol", np.nan),
                success_rate_common=np.nan if None in common else float(np.mean(common)),
                common_force_tol=sel[0].get("common_force_tol", np.nan),
                common_torque_tol=sel[0].get("common_torque_tol", np.nan),
            )
            table.append(s)
    return table


def table_metrics(rows: list[dict[str, Any]], table: list[dict[str, Any]]) -> dict[str, float]:
    """Metrics ``<method>/<group>/<column>`` of every table row, and ``<method>/all/...`` over groups."""
    metrics: dict[str, float] = {}
    for s in table:
        for c in [*SUMMARY_COLUMNS[1:], "success_rate_common"]:
            metrics[f"{s['method']}/{s['task']}/{c}"] = float(s[c])
    for method in dict.fromkeys(r["method"] for r in rows):
        sel = [r for r in rows if r["method"] == method]
        metrics[f"{method}/all/success_rate"] = float(np.mean([bool(r["success"]) for r in sel]))
        metrics[f"{method}/all/time_mean_s"] = float(np.mean([r["time_s"] for r in sel]))
        metrics[f"{method}/all/errors"] = float(sum(r["status"] == "error" for r in sel))
    metrics["all/trials"] = float(len(rows))
    return {k: v for k, v in metrics.items() if np.isfinite(v)}


def _pair(a: float, b: float, fmt: str) -> str:
    if not (np.isfinite(a) and np.isfinite(b)):
        return "—"
    return f"{a:{fmt}}, {b:{fmt}}"


def paper_rows(table: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The table's rows as the paper prints them: 2 decimals (so values <= 0.005 read 0.00), errors paired."""
    out = []
    for s in table:
        out.append(
            {
                "task": s["task"],
                "method": s["label"],
                "trials": s["trials"],
                "success": f"{100 * s['success_rate']:.0f}%",
                "time mean [s]": f"{s['time_mean_s']:.2f}",
                "time worst [s]": f"{s['time_worst_s']:.2f}",
                "error mean [m/s², rad/s²]": _pair(
                    s["force_err_mean_mps2"], s["torque_err_mean_radps2"], ".2f"
                ),
                "error worst [m/s², rad/s²]": _pair(
                    s["force_err_worst_mps2"], s["torque_err_worst_radps2"], ".2f"
                ),
                "error mean [N, N·m]": _pair(s["force_err_mean_N"], s["torque_err_mean_Nm"], ".2e"),
                "error worst [N, N·m]": _pair(s["force_err_worst_N"], s["torque_err_worst_Nm"], ".2e"),
                "plan bound [N, N·m]": _pair(float(s["force_tol"]), float(s["torque_tol"]), ".3g"),
                "success at common bound [N, N·m]": (
                    "—"
                    if not np.isfinite(s["success_rate_common"])
                    else f"{100 * s['success_rate_common']:.0f}% at "
                    + _pair(float(s["common_force_tol"]), float(s["common_torque_tol"]), ".3g")
                ),
            }
        )
    return out


def write_comparison(
    rows: list[dict[str, Any]], out_dir: Path, *, header: str = ""
) -> tuple[str, list[dict]]:
    """Write ``table.md`` (the paper's layout, after ``header``) and ``table.csv`` (numbers) in ``out_dir``.

    Returns:
        The Markdown, and the table rows (``summarise_methods``).
    """
    table = summarise_methods(rows)
    write_table(table, TABLE_COLUMNS, out_dir / "table")
    md = markdown_table(paper_rows(table), PAPER_COLUMNS)
    if header:
        md = header.rstrip("\n") + "\n\n" + md
    (out_dir / "table.md").write_text(md)
    return md, table


def sorted_trials(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Trial rows in the table's order: group, trial, method."""
    return sorted(rows, key=lambda r: (r["group_index"], r["trial"], r["method_index"]))


def run_trial(
    method: Method,
    comp: Components,
    cfg: DictConfig,
    group: int,
    prims: list[str],
    trial: int,
    run_dir: Path,
) -> dict[str, Any]:
    """One method on trial ``trial`` of group ``group``; an exception is a row with status "error".

    The task is drawn again for each method from the same seed (a task caches reachability and times,
    which must not carry over from one method to the next); the searcher's generator is the one the
    ``benchmark`` job gives the same trial, so a method here reproduces its benchmark run.
    """
    name = "+".join(prims)
    seq = task_seed(cfg.seed, group, trial)
    seed = int(seq.generate_state(1)[0])
    base = {
        "method": method.key,
        "label": method.label,
        "method_index": method.index,
        "group": name,
        "group_index": group,
        "trial": trial,
        "seed": seed,
        "mass_kg": float(comp.problem.box.mass),
        "inertia_kgm2": float(comp.problem.box.inertia[0, 0]),
        "force_tol": method.force_tol,
        "torque_tol": method.torque_tol,
        "common_force_tol": float(cfg.job.force_tol),
        "common_torque_tol": float(cfg.job.torque_tol),
        "error": "",
    }
    rel = Path(method.key) / name / f"trial_{trial:03d}.json"
    t0 = time.perf_counter()
    try:
        task = comp.problem.sample_task(np.random.default_rng(seq), seed=seed, primitives=prims)
        rng = np.random.default_rng(task_seed(cfg.seed, 10_000 + group * int(cfg.trials) + trial, trial))
        row = plan_task(
            task,
            comp,
            rng,
            force_tol=method.force_tol,
            torque_tol=method.torque_tol,
            plan_path=run_dir / "plans" / rel,
            rejected_path=run_dir / "rejected" / rel,
        )
    except Exception as err:  # one method failing on one task must not stop the others
        log.exception("method %s, group %s, trial %d failed", method.key, name, trial)
        row = {
            "status": "error",
            "stopped_by": "error",
            "success": False,
            "valid": False,
            "time_s": time.perf_counter() - t0,
            "checks": 0,
            "force_error": np.nan,
            "torque_error": np.nan,
            "force_error_max": np.nan,
            "torque_error_max": np.nan,
            "plan_file": "",
            "error": f"{type(err).__name__}: {err}",
        }
    else:
        if row["plan_file"]:
            row["plan_file"] = str(Path("plans" if row["valid"] else "rejected") / rel)
        limit = cfg.job.time_limit_s
        if limit is not None and row["success"] and row["time_s"] > float(limit):
            row.update(success=False, status="time_limit", stopped_by="job.time_limit_s")
    # Every method judged at the job's bound too, so that the table compares like with like: the plan
    # passed every rule at the method's own bound, and its mean residuals are within the common one.
    row["success_common"] = bool(
        row["success"]
        and row["force_error"] <= base["common_force_tol"]
        and row["torque_error"] <= base["common_torque_tol"]
    )
    row.pop("primitives", None)
    return {**base, **row}


@dataclass(frozen=True, kw_only=True)
class CompareJobConfig:
    """Job ``compare``: every method of ``methods`` on the same seeded tasks; one table.

    ``methods`` maps a method key (its folder under ``plans/``) to a method node (``conf/method/``), e.g.
    ``defaults: [/method@job.methods.mcts_u: mcts_u]`` in an experiment file.
    """

    reads: ClassVar[tuple[str, ...]] = ("problem", "robot", "trials")
    name: str = "compare"
    tasks: list[list[str]] = field(default_factory=lambda: [["S"], ["L"], ["R"], ["SC"], ["P"]])
    methods: dict[str, Any] = field(default_factory=dict)
    force_tol: float = 0.005  # N, mean force residual for a plan to count as valid (a method may set its own)
    torque_tol: float = 0.0005  # N·m, mean torque residual
    time_limit_s: float | None = None  # s: a plan found later counts as a failure (null: the searchers')
    shard: int = 0  # this run does the trials t with t % n_shards == shard
    n_shards: int = 1
    progress: bool = True
    objective: str | None = None  # the metric a sweep optimises (returned by the run)

    def __post_init__(self) -> None:
        positive(self, "force_tol", "torque_tol")
        at_least(self, 1, "n_shards")
        require(
            0 <= self.shard < self.n_shards,
            "shard",
            f"must be in [0, n_shards = {self.n_shards}), got {self.shard}",
        )
        require(
            self.time_limit_s is None or self.time_limit_s > 0,
            "time_limit_s",
            f"must be > 0 or null, got {self.time_limit_s}",
        )
        require(
            bool(self.methods), "methods", "is empty: give methods, e.g. /method@job.methods.mcts_u: mcts_u"
        )

        for i, group in enumerate(self.tasks):
            check_primitives(list(group), f"tasks.{i}")


@JOBS.register("compare", config=CompareJobConfig)
def compare_job(cfg: DictConfig, *, run_dir: Path, logger: Any) -> dict[str, float]:
    """Run every method of ``job.methods`` on the same ``trials`` tasks of each group of ``job.tasks``.

    Task t of group g is drawn from SeedSequence([seed, g, t]), as in ``benchmark``; with ``job.n_shards``
    = n this run does the trials t with t % n == ``job.shard`` (``gather`` merges the shards). Writes
    ``trials.jsonl`` (one line per method and trial as it finishes), ``trials.{csv,md}``, ``table.md``
    (the paper's layout), ``table.csv`` (the numbers), ``time_per_method.png``, the valid plans in
    ``plans/<method>/<group>/trial_XXX.json`` and those that break a rule of the plan format in
    ``rejected/``. A trial counts as a success when the method found a plan that passes the plan check
    (with the method's ``force_tol`` / ``torque_tol``) within ``job.time_limit_s`` (when set).

    Metrics: ``<method>/<group>/success_rate``, ``.../time_mean_s``, ``.../time_worst_s``,
    ``.../force_err_mean_N``, ... (the benchmark's summary columns), ``<method>/all/success_rate``,
    ``<method>/all/time_mean_s``, ``<method>/all/errors`` and ``all/trials``.
    """

    from contactplan.viz.tables import plot_time_per_method

    trials = int(cfg.trials)
    groups = [list(g) for g in cfg.job.tasks]
    shard, n_shards = int(cfg.job.shard), int(cfg.job.n_shards)
    methods = parse_methods(cfg.job.methods, force_tol=cfg.job.force_tol, torque_tol=cfg.job.torque_tol)
    # every method is built before any trial runs, so that a bad method config fails at start
    comps: dict[str, Components] = {}
    problem = None
    for m in methods:
        comps[m.key] = build_components(
            cfg, method=m.node, method_path=f"job.methods.{m.key}", problem=problem
        )
        problem = comps[m.key].problem
    work = [
        Trial(f"{'+'.join(groups[g])}/{t:03d}/{m.key}", {"shard": shard}, (g, t, m))
        for g in range(len(groups))
        for t in range(trials)
        if t % n_shards == shard
        for m in methods
    ]
    if not work:
        raise ConfigError(
            "job.shard", f"= {shard} of job.n_shards = {n_shards} has no trials (trials = {trials})"
        )
    log.info(
        "compare: %d methods (%s) on %d tasks (shard %d of %d)",
        len(methods),
        ", ".join(m.key for m in methods),
        len(work) // len(methods),
        shard,
        n_shards,
    )

    def run_one(trial: Trial) -> dict[str, Any]:
        g, t, m = trial.payload
        return run_trial(m, comps[m.key], cfg, g, groups[g], t, run_dir)

    runner = TrialRunner(
        run_dir,
        config=cfg,
        logger=logger,
        desc="compare",
        progress=cfg.job.progress,
    )
    rows = runner.run(work, run_one, describe=lambda r: f"{r['method']}: {describe_row(r)}")
    write_table(sorted_trials(rows), TRIAL_COLUMNS, run_dir / "trials")
    md, table = write_comparison(rows, run_dir)
    print(md, end="")
    png = plot_time_per_method(rows, run_dir / "time_per_method.png")
    log_tables(logger, "compare", [("table", TABLE_COLUMNS, table), ("trials", TRIAL_COLUMNS, rows)])
    logger.log_image("compare/time_per_method", png)
    return table_metrics(rows, table)
