"""What every job of seeded trials shares: the seed of each trial and the tables of results."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np


def task_seed(seed: int, group: int, trial: int) -> np.random.SeedSequence:
    """The seed of trial ``trial`` of task group ``group``: every draw of a run follows from ``seed``."""
    return np.random.SeedSequence([int(seed), int(group), int(trial)])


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
