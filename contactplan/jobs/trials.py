"""What every job of seeded trials shares: the seed of each trial, the trial runner, the result tables."""

from __future__ import annotations

import csv
import json
import logging
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

log = logging.getLogger(__name__)

TRIALS_FILE = "trials.jsonl"
FINGERPRINT_FILE = "trials.config.json"

# Keys of the run config that do not change a trial's result: a rerun into the same run directory may
# change them (more trials, a logger, no progress bar) and still resume.
NEUTRAL_KEYS = ("trials", "threads", "logger", "name", "job.progress", "job.objective")


def task_seed(seed: int, group: int, trial: int) -> np.random.SeedSequence:
    """The seed of trial ``trial`` of task group ``group``: every draw of a run follows from ``seed``."""
    return np.random.SeedSequence([int(seed), int(group), int(trial)])


def search_columns(result: Any) -> dict[str, Any]:
    """The columns of a trial row that every planning job takes from its ``SearchResult``."""
    return {
        "status": result.status,
        "stopped_by": result.stopped_by,  # the limit that ended the search, or "found"
        "time_s": result.time_s,
        "checks": result.n_checks,
        "iterations": result.n_iterations,
        "check_time_s": result.stats.get("check_time_s", float("nan")),
        # the learned guide's encoding and network time, where the search has a model
        **({"model_time_s": result.stats["model_time_s"]} if "model_time_s" in result.stats else {}),
    }


def write_table(rows: list[dict[str, Any]], columns: list[str], path_stem: Path) -> str:
    """Write rows as ``<stem>.csv`` and ``<stem>.md``; return the Markdown."""
    path_stem.parent.mkdir(parents=True, exist_ok=True)
    with open(path_stem.with_suffix(".csv"), "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    md = markdown_table(rows, columns)
    path_stem.with_suffix(".md").write_text(md)
    return md


def markdown_table(rows: list[dict[str, Any]], columns: list[str]) -> str:
    """Rows as a Markdown table of ``columns`` (floats to 4 significant digits, NaN as '—')."""
    md = "| " + " | ".join(columns) + " |\n|" + "---|" * len(columns) + "\n"
    for row in rows:
        md += "| " + " | ".join(_fmt(row.get(c, "")) for c in columns) + " |\n"
    return md


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        if np.isnan(value):
            return "—"
        return f"{value:.4g}" if abs(value) >= 1e-3 or value == 0 else f"{value:.2e}"
    return str(value)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"a trial row holds a {type(value).__name__}, which has no JSON form: {value!r}")


def read_trials(path: Path) -> list[dict[str, Any]]:
    """The rows of a ``trials.jsonl`` (one JSON object per line; undefined numbers are ``NaN``).

    A last line cut short (the run was killed while writing it) is dropped with a warning: that trial is
    run again. Any other line that does not parse is an error naming the file and the line.
    """
    lines = path.read_text().splitlines()
    rows = []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError as err:
            if i == len(lines) - 1:
                log.warning(
                    "%s: the last line is incomplete (an interrupted write); its trial runs again", path
                )
                continue
            raise ValueError(f"{path} line {i + 1} is not JSON: {err}") from err
    return rows


def config_fingerprint(config: Any, neutral: Sequence[str] = NEUTRAL_KEYS) -> dict[str, Any]:
    """The part of a run config (a mapping or a DictConfig, resolved here) that decides the run's results
    (all but the ``neutral`` keys, dotted)."""
    from omegaconf import DictConfig, OmegaConf

    if isinstance(config, DictConfig):
        config = OmegaConf.to_container(config, resolve=True)
    out = json.loads(json.dumps(config, default=str))
    for key in neutral:
        node = out
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.get(part, {}) if isinstance(node, dict) else {}
        if isinstance(node, dict):
            node.pop(leaf, None)
    return out


def check_resume(
    run_dir: Path,
    config: Any,
    *,
    fingerprint_file: str,
    resuming: bool,
    what: str,
    neutral: Sequence[str] = NEUTRAL_KEYS,
) -> None:
    """The guard of a rerun into a run directory that holds part of a run's results.

    A fresh run (``resuming`` false) writes its config's fingerprint (:func:`config_fingerprint`) to
    ``run_dir/fingerprint_file``; a resuming one compares its own with it and raises ValueError naming the
    keys that differ (``what``: what the directory holds, for the message).
    """
    fingerprint = config_fingerprint(config, neutral)
    path = Path(run_dir) / fingerprint_file
    if resuming and path.exists():
        changed = _differences(json.loads(path.read_text()), fingerprint)
        if changed:
            raise ValueError(
                f"{run_dir} holds {what} of another config ({', '.join(changed[:5])} differ): "
                "choose a new hydra.run.dir, or rerun with the same config to resume"
            )
    else:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(fingerprint, indent=1, sort_keys=True) + "\n")


def _differences(a: Any, b: Any, path: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for key in sorted(set(a) | set(b)):
            out += _differences(a.get(key), b.get(key), f"{path}.{key}" if path else str(key))
        return out
    return [] if a == b else [path or "(root)"]


@dataclass
class Trial:
    """One trial of a job: ``key`` names it uniquely in its run (``S/003`` or ``SC+L/003/mcts_u``);
    ``columns`` go into its row (group, trial, method, ...); ``payload`` is what the job needs to run it."""

    key: str
    columns: dict[str, Any] = field(default_factory=dict)
    payload: Any = None


class TrialRunner:
    """Runs a job's trials one by one and keeps each result on disk as it comes.

    Every finished trial is one line of ``<run_dir>/trials.jsonl`` (flushed and synced), so an interrupted
    run loses nothing. A rerun into the same run directory (``hydra.run.dir=<it>``) skips the trials already
    there, says so, and runs the rest; it refuses to resume when the run config differs in a key that
    changes results (``trials.config.json`` holds the first run's). Each row's numbers go to the logger
    (``trial/<column>``, step = the trial's index), with a progress bar (tqdm) and one log line per trial.

    Args:
        run_dir: the run directory.
        config: the run config (a DictConfig or a plain dict), for the resume check.
        logger: the run's logger (``log_metrics``).
        desc: the progress bar's label (the job's name).
        progress: show the progress bar.
    """

    def __init__(self, run_dir: Path, *, config: Any, logger: Any, desc: str, progress: bool = True) -> None:
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / TRIALS_FILE
        self.logger, self.desc, self.progress = logger, desc, progress
        self.run_dir.mkdir(parents=True, exist_ok=True)
        check_resume(
            self.run_dir,
            config,
            fingerprint_file=FINGERPRINT_FILE,
            resuming=self.path.exists(),
            what="trials",
        )

    def run(
        self,
        trials: Sequence[Trial],
        run_one: Callable[[Trial], dict[str, Any]],
        *,
        describe: Callable[[dict[str, Any]], str] | None = None,
    ) -> list[dict[str, Any]]:
        """Run each trial not yet in ``trials.jsonl``; return every trial's row in the order of ``trials``.

        Args:
            trials: the trials of this run, keys unique.
            run_one: the trial's result columns (``trial.columns`` and ``trial_key`` are added).
            describe: a short text of a row for the log line (default: its status).
        """
        keys = [t.key for t in trials]
        if len(set(keys)) != len(keys):
            raise ValueError(f"{self.desc}: trial keys are not unique")
        done = {r["trial_key"]: r for r in read_trials(self.path)} if self.path.exists() else {}
        todo = [t for t in trials if t.key not in done]
        if done:
            log.info(
                "%s: %d of %d trials are already in %s (a rerun resumes): running the other %d",
                self.desc,
                len(trials) - len(todo),
                len(trials),
                self.path,
                len(todo),
            )
        from tqdm import tqdm

        describe = describe or (lambda row: str(row.get("status", "")))
        index = {t.key: i for i, t in enumerate(trials)}
        with (
            open(self.path, "a") as fh,
            tqdm(total=len(todo), desc=self.desc, unit="trial", disable=not self.progress) as bar,
        ):
            for trial in todo:
                row = {**trial.columns, **run_one(trial), "trial_key": trial.key}
                fh.write(json.dumps(row, default=_json_default) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
                done[trial.key] = row
                numbers = {
                    f"trial/{k}": float(v)
                    for k, v in row.items()
                    if isinstance(v, (int, float, np.number)) and not isinstance(v, bool)
                }
                self.logger.log_metrics(numbers, step=index[trial.key])
                log.info("%s %s: %s", self.desc, trial.key, describe(row))
                bar.update()
        return [done[k] for k in keys]


def log_tables(
    logger: Any, prefix: str, tables: Iterable[tuple[str, list[str], list[dict[str, Any]]]]
) -> None:
    """Give the logger each ``(name, columns, rows)`` table as ``<prefix>/<name>``."""
    for name, columns, rows in tables:
        logger.log_table(f"{prefix}/{name}", columns, [[row.get(c, "") for c in columns] for row in rows])
