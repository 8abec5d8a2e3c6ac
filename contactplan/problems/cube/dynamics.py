"""Newton-Euler data of the object along its desired motion: wrench and ground contacts per step."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contactplan.problems.cube.box import Box
from contactplan.problems.cube.motion import DesiredTrajectory


@dataclass(frozen=True, eq=False)
class ObjectDynamics:
    """What a contact-force solver needs for one task, per step t of the desired trajectory.

    The contact wrench at step t must equal ``wrench[t]`` = [Rᵀ(m a − m g); Rᵀ(I_w α + ω × I_w ω)]
    (object frame, N and N·m, torque about the centre of mass), where the sum runs over the finger
    contacts and the ground contacts.

    Attributes:
        box: the object.
        R: (T, 3, 3) object orientation (object -> world).
        wrench: (T, 6) desired contact wrench, object frame.
        env_active: (T, C) bottom corner c carries a ground contact (on the ground, not lifting off).
        env_slide: (T, C) the corner slides (else it sticks).
        env_slide_force: (T, C, 3) world-frame force of a sliding corner per newton of normal force,
            ẑ − μ_e v̂ with v̂ the corner's horizontal velocity direction (zero where not sliding).
    """

    box: Box
    R: np.ndarray
    wrench: np.ndarray
    env_active: np.ndarray
    env_slide: np.ndarray
    env_slide_force: np.ndarray

    @property
    def n_steps(self) -> int:
        return len(self.R)


def object_dynamics(
    box: Box,
    traj: DesiredTrajectory,
    *,
    ground_tol: float = 1e-3,
    velocity_tol: float = 1e-6,
) -> ObjectDynamics:
    """Desired wrenches and ground contacts of ``box`` moving along ``traj``.

    A bottom corner touches the ground when it lies within ``ground_tol`` (m) of the plane through the
    lowest corner at the initial pose and does not move up; it sticks when its speed is below
    ``velocity_tol`` (m/s), else it slides with kinetic friction μ_e opposite to its velocity.
    """
    m, g = box.mass, np.array([0.0, 0.0, -box.gravity])
    R = traj.R
    I_w = np.einsum("tij,jk,tlk->til", R, box.inertia, R)
    force_w = m * traj.a - m * g
    torque_w = np.einsum("tij,tj->ti", I_w, traj.dw) + np.cross(traj.w, np.einsum("tij,tj->ti", I_w, traj.w))
    wrench = np.concatenate(
        [np.einsum("tji,tj->ti", R, force_w), np.einsum("tji,tj->ti", R, torque_w)], axis=1
    )
    lever = np.einsum("tij,cj->tci", R, box.corners)  # (T, C, 3) world
    z = lever[..., 2] + traj.position[:, None, 2]
    ground = z[0].min()
    vel = traj.v[:, None, :] + np.cross(traj.w[:, None, :], lever)
    on_ground = (np.abs(z - ground) <= ground_tol) & (vel[..., 2] <= velocity_tol)
    horizontal = vel.copy()
    horizontal[..., 2] = 0.0
    speed = np.linalg.norm(horizontal, axis=-1)
    slide = on_ground & (np.linalg.norm(vel, axis=-1) > velocity_tol) & (speed > velocity_tol)
    direction = np.where(slide[..., None], horizontal / np.maximum(speed, 1e-300)[..., None], 0.0)
    slide_force = np.where(slide[..., None], np.array([0.0, 0.0, 1.0]) - box.mu_env * direction, 0.0)
    return ObjectDynamics(
        box=box, R=R, wrench=wrench, env_active=on_ground, env_slide=slide, env_slide_force=slide_force
    )
