"""Top-view plots of stepping-stone terrains and the footholds of a plan."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from contactplan.problems.stepping_stones.terrain import FEET, Terrain

FOOT_COLOURS = ("tab:red", "tab:blue", "tab:orange", "tab:green")  # FL, FR, HL, HR
# Small xy offsets (fractions of the radius) so that the four feet's paths stay apart where they share stones.
_FOOT_NUDGE = np.array([[0.25, 0.25], [0.25, -0.25], [-0.25, 0.25], [-0.25, -0.25]])


def plot_terrain(
    terrain: Terrain,
    path: str | Path,
    *,
    jumps: Sequence[Sequence[int]] | None = None,
    title: str | None = None,
) -> Path:
    """Draws the terrain from above (world frame, x right, y up, m) as a PNG.

    Stones are circles of their radius coloured by height; removed stones are grey crosses; start stones
    have a black ring, goal stones a gold star. With ``jumps`` (stances of stone ids, FL, FR, HL, HR), each
    foot's footholds are joined in order in its colour and numbered by stance.

    Args:
        terrain: the map.
        path: PNG file to write (parent folders are created).
        jumps: optional plan, (J, 4) stone ids.
        title: optional figure title.

    Returns:
        The path written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    stones, r = terrain.stones, terrain.radius
    avail = terrain.available
    fig, ax = plt.subplots(figsize=(8, 7))
    ids = np.nonzero(avail)[0]
    circles = PatchCollection([Circle(tuple(stones[i, :2]), r) for i in ids], cmap="viridis", alpha=0.8)
    circles.set_array(terrain.heights[ids])
    ax.add_collection(circles)
    fig.colorbar(circles, ax=ax, shrink=0.7, label="stone height [m]")
    rem = terrain.removed
    if rem.size:
        ax.scatter(stones[rem, 0], stones[rem, 1], marker="x", s=60, c="0.6", label="removed")
        for i in rem:
            ax.add_patch(Circle(tuple(stones[i, :2]), r, fill=False, ec="0.75", ls="--"))
    start = list(terrain.start)
    for i in start:
        ax.add_patch(Circle(tuple(stones[i, :2]), r * 1.15, fill=False, ec="k", lw=2))
    ax.plot([], [], "o", mfc="none", mec="k", mew=2, label="start")
    goal = list(terrain.goal)
    ax.scatter(stones[goal, 0], stones[goal, 1], marker="*", s=220, c="gold", ec="k", zorder=4, label="goal")
    if jumps is not None:
        plan = np.asarray(jumps, dtype=int).reshape(-1, 4)
        for j, (foot, colour) in enumerate(zip(FEET, FOOT_COLOURS, strict=True)):
            xy = stones[plan[:, j], :2] + _FOOT_NUDGE[j] * r
            ax.plot(xy[:, 0], xy[:, 1], "-o", color=colour, ms=4, lw=1.5, label=foot, zorder=5)
            stances: dict[int, list[str]] = {}  # one label per stone: "0,1" where the foot stays
            for k, stone in enumerate(plan[:, j]):
                stances.setdefault(int(stone), []).append(str(k))
            for stone, ks in stances.items():
                x, y = stones[stone, :2] + _FOOT_NUDGE[j] * r
                ax.annotate(
                    ",".join(ks), (x, y), textcoords="offset points", xytext=(3, 3), fontsize=7, color=colour
                )
    ax.set_aspect("equal")
    pad = 2 * r
    ax.set_xlim(stones[:, 0].min() - pad, stones[:, 0].max() + pad)
    ax.set_ylim(stones[:, 1].min() - pad, stones[:, 1].max() + pad)
    ax.set_xlabel("x [m] (front)")
    ax.set_ylabel("y [m] (left)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=7, fontsize=8)
    ax.set_title(title or f"stepping stones (seed {terrain.seed})")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
