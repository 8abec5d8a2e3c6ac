"""Plots of manipulation plans: desired motion, finger contacts and forces over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from contactplan.geometry import quat_to_matrix
from contactplan.plans import load_plan, manipulation_residuals

SURFACE_NAMES = ["+x", "-x", "+y", "-y", "top"]


def _pyplot():
    """matplotlib.pyplot on the file-only Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, png_path: str | Path) -> Path:
    png_path = Path(png_path)
    png_path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(png_path, dpi=90)
    _pyplot().close(fig)
    return png_path


def plot_plan(plan_path: str | Path, png_path: str | Path) -> Path:
    """Draw a plan file: object position, finger surfaces per step, finger force norms, residuals."""
    plt = _pyplot()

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
    return _save(fig, png_path)


_BOX_EDGES = [(0, 1), (0, 2), (1, 3), (2, 3), (4, 5), (4, 6), (5, 7), (6, 7), (0, 4), (1, 5), (2, 6), (3, 7)]


def plot_plan_frames(
    plan_path: str | Path, png_path: str | Path, *, n_frames: int = 5, robot=None, force_scale: float = 0.01
) -> Path:
    """A strip of 3-D snapshots of a plan: the box at evenly spaced steps, finger contact points with
    their forces (arrows, ``force_scale`` m per N), ground forces, the goal pose dashed. With ``robot``
    (a finger platform with ``inverse_kinematics`` and ``link_points``) the fingers are drawn too, at the
    IK solution of each contact point. World frame, m.
    """
    plt = _pyplot()

    plan = load_plan(plan_path)
    size = np.array(plan["object"]["size"])
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * size / 2
    poses = np.array(plan["trajectory"]["pose"])
    steps = np.unique(np.linspace(0, len(poses) - 1, n_frames).round().astype(int))
    goal = np.array(plan["task"]["goal_pose"])
    fig = plt.figure(figsize=(3.2 * len(steps), 3.6))
    colors = ["tab:blue", "tab:orange", "tab:green"]
    for k, t in enumerate(steps):
        ax = fig.add_subplot(1, len(steps), k + 1, projection="3d")
        for pose, style in ((goal, "k--"), (poses[t], "k-")):
            R = quat_to_matrix(pose[3:])
            world = corners @ R.T + pose[:3]
            for a, b in _BOX_EDGES:
                ax.plot(*world[[a, b]].T, style, lw=0.8 if style == "k--" else 1.4)
        R, c = quat_to_matrix(poses[t][3:]), poses[t][:3]
        for i, contact in enumerate(plan["contacts"][t]):
            if contact["surface"] is None:
                continue
            p = R @ np.array(contact["point"]) + c
            f = np.array(contact["force"])
            ax.scatter(*p, color=colors[i % 3], s=25)
            ax.quiver(*(p - f * force_scale), *(f * force_scale), color=colors[i % 3])
            if robot is not None:
                q, _ = robot.inverse_kinematics(i, p)
                links = robot.link_points(i, q)  # samples along the link capsules
                ax.scatter(*links.T, color=colors[i % 3], s=4, alpha=0.5)
        for env in plan["environment_contacts"][t]:
            p = R @ np.array(env["point"]) + c
            f = np.array(env["force"])
            ax.quiver(*p, *(f * force_scale), color="tab:red", lw=0.8)
        lim = 0.15
        ax.set(xlim=(-lim, lim), ylim=(-lim, lim), zlim=(0, 2 * lim), xticks=[], yticks=[], zticks=[])
        ax.set_box_aspect((1, 1, 1))
        ax.set_title(f"t = {t * plan['task']['dt']:.1f} s", fontsize=9)
    fig.suptitle("box (solid), goal (dashed), finger forces (blue, orange), ground forces (red)", fontsize=9)
    return _save(fig, png_path)
