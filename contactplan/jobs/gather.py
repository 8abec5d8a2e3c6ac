"""Job ``gather``: one multirun folder's sub-runs in tables: runs, shards merged, ablations over seeds."""

from __future__ import annotations

import json
import logging
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from omegaconf import DictConfig

from contactplan.jobs.compare import (
    TRIAL_COLUMNS,
    sorted_trials,
    summarise_methods,
    table_metrics,
    write_comparison,
)
from contactplan.jobs.trials import markdown_table, read_trials, write_table
from contactplan.registry import JOBS

log = logging.getLogger(__name__)

SHARD_KEYS = ("job.shard",)  # overrides that split one configuration's trials between sub-runs
SEED_KEYS = ("seed",)  # overrides that repeat one configuration (an ablation's medians run over these)
COMPARE_FIELDS = ("method", "method_index", "label", "group", "group_index", "trial", "mass_kg")


@dataclass
class SubRun:
    """One run of a multirun folder.

    Attributes:
        name: its folder relative to the multirun folder.
        overrides: its command-line overrides (``.hydra/overrides.yaml``), key -> value as written.
        metrics: its ``metrics.json``, or None when the run did not finish (missing).
        trials: the rows of its ``trials.jsonl`` (``compare`` runs), or None without one.
    """

    name: str
    overrides: dict[str, str]
    metrics: dict[str, float] | None
    trials: list[dict[str, Any]] | None = None


@dataclass
class Unit:
    """One configuration: the sub-runs that differ only in their shard, and its metrics.

    Attributes:
        key: the overrides that the sub-runs share, shard left out.
        runs: the sub-runs.
        metrics: recomputed from the merged trials (``compare`` runs), else the one sub-run's metrics.
        rows: the merged trial rows (empty without ``trials.jsonl``).
        notes: why the merged table may be incomplete (a missing sub-run, a missing shard, repeats).
    """

    key: dict[str, str]
    runs: list[SubRun]
    metrics: dict[str, float] | None = None
    rows: list[dict[str, Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def parse_overrides(lines: list[str]) -> dict[str, str]:
    """``["+experiment=table1", "seed=1"]`` -> ``{"experiment": "table1", "seed": "1"}`` (no "+")."""
    out = {}
    for line in lines:
        key, sep, value = str(line).partition("=")
        if not sep:
            raise ValueError(f"override {line!r} is not key=value")
        out[key.lstrip("+")] = value
    return out


def read_subrun(path: Path, sweep_dir: Path) -> SubRun:
    """Read one sub-run folder (one that holds ``.hydra/overrides.yaml``)."""
    import yaml

    name = path.relative_to(sweep_dir).as_posix()
    overrides = parse_overrides(yaml.safe_load((path / ".hydra" / "overrides.yaml").read_text()) or [])
    metrics_file = path / "metrics.json"
    try:
        metrics = json.loads(metrics_file.read_text()) if metrics_file.exists() else None
    except json.JSONDecodeError as err:
        raise ValueError(f"sub-run {name}: metrics.json is not JSON: {err}") from err
    trials = None
    jsonl = path / "trials.jsonl"
    if jsonl.exists():
        try:
            trials = [_restore(row) for row in read_trials(jsonl)]
        except ValueError as err:
            raise ValueError(f"sub-run {name}: {err}") from err
    return SubRun(name, overrides, metrics, trials)


def find_subruns(sweep_dir: Path, *, exclude: Path | None = None) -> list[SubRun]:
    """Every folder under ``sweep_dir`` with ``.hydra/overrides.yaml`` (but ``exclude`` and below), by name.

    Raises:
        ValueError: ``sweep_dir`` does not exist or holds no sub-run (naming ``job.sweep_dir``).
    """
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise ValueError(f"job.sweep_dir {sweep_dir} is not a folder")
    found = []
    for marker in sorted(sweep_dir.rglob(".hydra/overrides.yaml")):
        path = marker.parent.parent
        if path == sweep_dir:
            continue  # the multirun folder itself, if a run was ever made there
        if exclude is not None and (path == exclude or exclude in path.parents):
            continue
        found.append(read_subrun(path, sweep_dir))
    if not found:
        raise ValueError(f"job.sweep_dir {sweep_dir} holds no sub-run (no */.hydra/overrides.yaml)")
    return found


def _is_compare(rows: list[dict[str, Any]] | None) -> bool:
    return bool(rows) and all(all(k in r for k in COMPARE_FIELDS) for r in rows)


def _without(overrides: dict[str, str], keys: tuple[str, ...]) -> tuple[tuple[str, str], ...]:
    return tuple(sorted((k, v) for k, v in overrides.items() if k not in keys))


def merge_shards(runs: list[SubRun]) -> list[Unit]:
    """Group the sub-runs that differ only in ``job.shard`` into units and merge their trials.

    A unit's metrics are recomputed from all its trials with ``compare``'s functions when its sub-runs
    hold ``compare`` trials; otherwise a unit is one sub-run with its own metrics. A unit whose sub-run
    has no metrics.json, whose shards do not cover ``0 .. job.n_shards - 1``, or whose trials repeat
    (kept once, the first) carries a note.
    """
    groups: dict[tuple, list[SubRun]] = {}
    for run in runs:
        groups.setdefault(_without(run.overrides, SHARD_KEYS), []).append(run)
    units = []
    for key, members in groups.items():
        if len(members) > 1 and not all(_is_compare(r.trials) or r.metrics is None for r in members):
            # several runs of one configuration without mergeable trials: each stands alone
            units.extend(Unit(dict(key), [r], r.metrics) for r in members)
            continue
        unit = Unit(dict(key), members)
        seen: set[tuple] = set()
        for run in members:
            if run.metrics is None:
                unit.notes.append(f"sub-run {run.name} has no metrics.json (crashed or still running)")
            for row in run.trials if _is_compare(run.trials) else []:
                ident = (row["method"], row["group"], row["trial"])
                if ident in seen:
                    unit.notes.append(f"trial {ident} appears twice (sub-run {run.name}); kept once")
                    continue
                seen.add(ident)
                unit.rows.append(row)
        n_shards = {r.overrides.get("job.n_shards", "1") for r in members}
        shards = sorted(int(r.overrides.get("job.shard", "0")) for r in members)
        if len(n_shards) == 1 and shards != list(range(int(n_shards.pop()))):
            unit.notes.append(f"shards {shards} do not cover job.n_shards")
        if unit.rows:
            unit.metrics = table_metrics(unit.rows, summarise_methods(unit.rows))
        elif len(members) == 1:
            unit.metrics = members[0].metrics
        units.append(unit)
    return units


def _restore(row: dict[str, Any]) -> dict[str, Any]:
    """Runs before the trial runner wrote NaN as null: those numbers back to NaN, as compare computes them."""
    numeric = ("force_error", "torque_error", "force_error_max", "torque_error_max", "time_s")
    return {**row, **{k: np.nan for k in numeric if k in row and row[k] is None}}


def varying_keys(runs: list[SubRun], ignore: tuple[str, ...] = ()) -> list[str]:
    """The override keys whose value is not the same in every sub-run (a key some runs lack varies)."""
    keys = sorted({k for r in runs for k in r.overrides} - set(ignore))
    return [k for k in keys if len({r.overrides.get(k) for r in runs}) > 1]


def _label(key: dict[str, str], keys: list[str]) -> str:
    text = ",".join(f"{k}={key[k]}" for k in keys if k in key)
    return re.sub(r"[^A-Za-z0-9_.,=+-]", "_", text) or "all"


def ablation_rows(units: list[Unit], runs: list[SubRun]) -> list[dict[str, Any]]:
    """Metrics grouped by the overrides other than the seed (and shard): median, min, max over seeds.

    One row per metric and configuration (sorted by metric), with the configuration's varying overrides
    as columns, the seeds it ran, and the median, min and max of the metric over the seeds that have it.
    """
    config_keys = varying_keys(runs, ignore=SHARD_KEYS + SEED_KEYS)
    groups: dict[tuple, list[Unit]] = {}
    for unit in units:
        if unit.metrics is not None:
            groups.setdefault(_without(unit.key, SEED_KEYS), []).append(unit)
    out = []
    for key, members in groups.items():
        conf = dict(key)
        names = sorted({m for u in members for m in u.metrics})
        for metric in names:
            have = [u for u in members if metric in u.metrics]
            values = np.array([u.metrics[metric] for u in have], dtype=float)
            row: dict[str, Any] = {k: conf.get(k, "") for k in config_keys}
            row.update(
                metric=metric,
                seeds=" ".join(u.key.get("seed", "?") for u in have),
                n=len(values),
                median=float(np.median(values)),
                min=float(values.min()),
                max=float(values.max()),
            )
            out.append(row)
    # one metric's configurations side by side (a stable sort keeps the sweep's order among them)
    return sorted(out, key=lambda r: r["metric"])


def gather(sweep_dir: Path, out_dir: Path) -> dict[str, float]:
    """Tables of a multirun folder in ``out_dir``; see ``gather_job``. Returns the job's metrics."""
    sweep_dir, out_dir = Path(sweep_dir), Path(out_dir)
    runs = find_subruns(sweep_dir, exclude=out_dir)
    missing = [r.name for r in runs if r.metrics is None]
    for name in missing:
        log.warning("sub-run %s has no metrics.json: listed as missing", name)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "missing.txt").write_text("".join(f"{n}\n" for n in missing))

    # (a) one row per sub-run
    keys = sorted({k for r in runs for k in r.overrides})
    metric_names = sorted({m for r in runs for m in (r.metrics or {})})
    table = []
    for r in runs:
        row: dict[str, Any] = {
            "run": r.name,
            "status": "ok" if r.metrics is not None else "missing metrics.json",
        }
        row.update({k: r.overrides.get(k, "") for k in keys})
        row.update({m: (r.metrics or {}).get(m, float("nan")) for m in metric_names})
        table.append(row)
    write_table(table, ["run", "status", *keys, *metric_names], out_dir / "runs")
    # the Markdown shows the overrides that tell the runs apart; the shared ones once, above
    shown = varying_keys(runs)
    shared = [f"{k}={v}" for k, v in sorted(runs[0].overrides.items()) if k not in shown]
    md = f"{len(runs)} sub-runs of {sweep_dir}; shared overrides: {' '.join(shared) or 'none'}\n\n"
    md += markdown_table(table, ["run", "status", *shown, *metric_names])
    (out_dir / "runs.md").write_text(md)
    if missing:
        md += f"\nMissing (no metrics.json): {', '.join(missing)}\n"
        (out_dir / "runs.md").write_text(md)

    # (b) shards merged: one comparison table per configuration
    units = merge_shards(runs)
    merged = [u for u in units if u.rows]
    label_keys = varying_keys(runs, ignore=SHARD_KEYS)
    report = ""
    for unit in merged:
        where = out_dir if len(merged) == 1 else out_dir / "tables" / _label(unit.key, label_keys)
        where.mkdir(parents=True, exist_ok=True)
        header = f"Merged from {len(unit.runs)} sub-run(s): {', '.join(r.name for r in unit.runs)}."
        if unit.notes:
            header += "\n\nIncomplete: " + "; ".join(unit.notes) + "."
        rows = sorted_trials(unit.rows)
        write_table(rows, TRIAL_COLUMNS, where / "trials")
        text, _ = write_comparison(rows, where, header=header)
        report += f"## {_label(unit.key, label_keys)}\n\n{text}\n"
    if len(merged) > 1:
        (out_dir / "tables.md").write_text(report)

    # (c) ablation: the configurations' metrics over seeds
    if any(k in r.overrides for r in runs for k in SEED_KEYS):
        abl = ablation_rows(units, runs)
        columns = [
            *varying_keys(runs, ignore=SHARD_KEYS + SEED_KEYS),
            "metric",
            "seeds",
            "n",
            "median",
            "min",
            "max",
        ]
        report += "## Ablation (over seeds)\n\n" + write_table(abl, columns, out_dir / "ablation")
    print(md + "\n" + report, end="")

    metrics: dict[str, float] = {
        "gather/runs": float(len(runs)),
        "gather/missing": float(len(missing)),
        "gather/trials": float(sum(len(u.rows) for u in units)),
    }
    if len(merged) == 1 and merged[0].metrics:
        metrics.update(merged[0].metrics)
    return metrics


@dataclass(frozen=True, kw_only=True)
class GatherJobConfig:
    """Job ``gather``: the tables of a multirun folder."""

    reads: ClassVar[tuple[str, ...]] = ()
    name: str = "gather"
    sweep_dir: str | None = None  # the multirun folder (hydra.sweep.dir of the sweep)
    objective: str | None = None  # the metric a sweep optimises (returned by the run)


@JOBS.register("gather", config=GatherJobConfig)
def gather_job(cfg: DictConfig, *, run_dir: Path, logger: Any) -> dict[str, float]:
    """Read every sub-run of the multirun folder ``job.sweep_dir`` and write tables into ``run_dir``.

    Writes ``runs.{md,csv}`` (one row per sub-run: its overrides and metrics; one without metrics.json
    is listed as missing, also in ``missing.txt``); for ``compare`` sub-runs that differ only in
    ``job.shard``, the table recomputed from all their trials (``table.{md,csv}`` and ``trials.{csv,md}``,
    or one folder per configuration under ``tables/`` and ``tables.md`` when there are several); and,
    when the sweep varies ``seed``, ``ablation.{md,csv}``: each metric grouped by the other overrides,
    with its median, min and max over seeds.

    Metrics: ``gather/runs``, ``gather/missing``, ``gather/trials`` and, when there is one merged table,
    its metrics (as the ``compare`` job names them).
    """
    sweep_dir = cfg.job.get("sweep_dir")
    if not sweep_dir:
        raise ValueError("job.sweep_dir is not set: give the multirun folder, job.sweep_dir=<path>")
    return gather(Path(sweep_dir), Path(run_dir))
