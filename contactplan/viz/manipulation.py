"""Plots of manipulation plans: desired motion, finger contacts and forces over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from contactplan.plan import load_plan, manipulation_residuals

SURFACE_NAMES = ["+x", "-x", "+y", "-y", "top"]


def plot_plan(plan_path: str | Path, png_path: str | Path) -> Path:
    """Draw a plan file: object position, finger surfaces per step, finger force norms, residuals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plan = load_plan(plan_path)
    dt = plan["task"]["dt"]
    pose = np.array(plan["trajectory"]["pose"])
    t = np.arange(len(pose)) * dt
    n_fingers = len(plan["contacts"][0])
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for k, label in enumerate("xyz"):
        axes[0].plot(t, pose[:, k], label=label)
    axes[0].set_ylabel("position [m]")
    axes[0].legend(loc="upper left", ncol=3)
    for i in range(n_fingers):
        surf = [c[i]["surface"] for c in plan["contacts"]]
        y = np.array([np.nan if s is None else s for s in surf], dtype=float)
        axes[1].step(t, y + 0.1 * i, where="post", label=f"finger {i}", lw=2)
        force = np.array([np.linalg.norm(c[i]["force"]) if c[i]["force"] else 0.0 for c in plan["contacts"]])
        axes[2].step(t, force, where="post", label=f"finger {i}")
    axes[1].set_yticks(range(len(SURFACE_NAMES)), SURFACE_NAMES)
    axes[1].set_ylabel("surface")
    axes[1].legend(loc="upper left")
    axes[2].set_ylabel("|force| [N]")
    axes[2].legend(loc="upper left")
    ef, et = manipulation_residuals(plan)
    axes[3].semilogy(t, np.maximum(ef, 1e-9), label="force [N]")
    axes[3].semilogy(t, np.maximum(et, 1e-9), label="torque [N·m]")
    axes[3].set_ylabel("residual")
    axes[3].set_xlabel("time [s]")
    axes[3].legend(loc="upper left")
    rep = plan["reported"]
    fig.suptitle(
        f"{'+'.join(plan['task']['primitives'])}: {'feasible' if rep['feasible'] else 'infeasible'}, "
        f"{rep['solve_time_s']:.3f} s ({rep['planner']})"
    )
    fig.tight_layout()
    png_path = Path(png_path)
    png_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png_path, dpi=90)
    plt.close(fig)
    return png_path
