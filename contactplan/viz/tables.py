"""Plots of comparison tables: planning time per task group and method."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from contactplan.viz.manipulation import _pyplot, _save


def plot_time_per_method(rows: list[dict[str, Any]], png_path: str | Path) -> Path:
    """Planning time of every trial per task group and method, log-scale, success rate over each bar.

    The bar is the mean time over all trials of a method on a group (failures count with their time);
    each trial is a dot, filled when it succeeded and hollow when it failed; the label over the bar is
    the success rate.

    Args:
        rows: trial rows with ``group``, ``group_index``, ``method``, ``method_index``, ``label``,
            ``time_s`` (s) and ``success``.
        png_path: where to write the PNG.

    Returns:
        The path of the PNG.

    Raises:
        ValueError: ``rows`` is empty.
    """
    if not rows:
        raise ValueError("rows is empty: nothing to plot")
    plt = _pyplot()
    groups = [g for _, g in sorted({(r["group_index"], r["group"]) for r in rows})]
    methods = sorted({(r["method_index"], r["method"], r["label"]) for r in rows})
    n = len(methods)
    width = 0.8 / n
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(groups) * max(n, 2)), 4.5))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    rng = np.random.default_rng(0)  # jitter of the dots only
    floor = 1e-3  # s: a time of 0 has no place on a log axis
    for j, (_, method, label) in enumerate(methods):
        color = colors[j % len(colors)]
        for i, group in enumerate(groups):
            sel = [r for r in rows if r["group"] == group and r["method"] == method]
            if not sel:
                continue
            x = i + (j - (n - 1) / 2) * width
            times = np.maximum([float(r["time_s"]) for r in sel], floor)
            ok = np.array([bool(r["success"]) for r in sel])
            ax.bar(x, times.mean(), width * 0.9, color=color, alpha=0.35, label=label if i == 0 else None)
            xs = x + rng.uniform(-0.25, 0.25, len(times)) * width
            ax.scatter(xs[ok], times[ok], s=14, color=color, zorder=3)
            ax.scatter(xs[~ok], times[~ok], s=14, facecolors="none", edgecolors=color, zorder=3)
            ax.annotate(
                f"{100 * ok.mean():.0f}%",
                (x, times.max()),
                xytext=(0, 4),
                textcoords="offset points",
                ha="center",
                fontsize=8,
            )
    ax.set_yscale("log")
    ax.set_xticks(range(len(groups)), groups)
    ax.set_xlabel("task")
    ax.set_ylabel("planning time [s]")
    ax.set_title("bar: mean time; dots: trials (hollow: failed); label: success rate", fontsize=9)
    ax.margins(y=0.15)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=min(n, 4), fontsize=8, frameon=False)
    return _save(fig, png_path)
