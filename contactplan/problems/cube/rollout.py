"""The reference code's integration test of a plan: roll the object forward under the planned wrench."""

from __future__ import annotations

import numpy as np

from contactplan.geometry import exp3, log3
from contactplan.problems.cube.dynamics import ObjectDynamics
from contactplan.problems.cube.motion import DesiredTrajectory

ACCEPT_ERROR_M = 0.03


def segment_tracking_errors(traj: DesiredTrajectory, dyn: ObjectDynamics, solution) -> np.ndarray:
    """Per segment, start at the desired state of its first step and integrate the object under the
    planned contact forces (fingers + ground) and gravity for d steps (semi-implicit Euler on SE(3));
    return err = ‖p_end − p_des‖ + 0.1 ‖log3(R_endᵀ R_des)‖ (m) against the desired pose one step past it.

    Returns:
        (n_segments,) errors; the last segment is compared with the final desired pose after d − 1 steps.
    """
    box, dt, d = dyn.box, traj.dt, traj.contact_duration
    g = np.array([0.0, 0.0, -box.gravity])
    forces = solution.forces.sum(axis=1) + solution.env_forces.sum(axis=1)  # (T, 3) world
    lever_f = np.einsum("tij,tfj->tfi", traj.R, np.nan_to_num(solution.points))
    lever_e = np.einsum("tij,cj->tci", traj.R, box.corners)
    torques = np.cross(lever_f, solution.forces).sum(axis=1) + np.cross(lever_e, solution.env_forces).sum(
        axis=1
    )
    errors = []
    T = traj.n_steps
    for seg in range(traj.n_segments):
        t0 = seg * d
        t_end = min(t0 + d, T - 1)
        p, R = traj.position[t0].copy(), traj.R[t0].copy()
        v, w = traj.v[t0].copy(), traj.w[t0].copy()
        for t in range(t0, t_end):
            I_w = R @ box.inertia @ R.T
            a = forces[t] / box.mass + g
            alpha = np.linalg.solve(I_w, torques[t] - np.cross(w, I_w @ w))
            v, w = v + dt * a, w + dt * alpha
            p, R = p + dt * v, exp3(dt * w) @ R
        errors.append(
            np.linalg.norm(p - traj.position[t_end]) + 0.1 * np.linalg.norm(log3(R.T @ traj.R[t_end]))
        )
    return np.array(errors)


def integration_reward(errors: np.ndarray, accept: float = ACCEPT_ERROR_M) -> float:
    """Reference reward: mean over segments of (e^{accept − err} − 1) / (e^{accept} − 1), clipped at −1."""
    r = (np.exp(accept - errors) - 1.0) / (np.exp(accept) - 1.0)
    return float(np.mean(np.maximum(r, -1.0)))
