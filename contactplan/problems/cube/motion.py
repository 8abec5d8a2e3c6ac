"""Desired object motions: the primitives S, SC, R, L, P, their sampling, and the sampled trajectory."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from contactplan.config import ConfigError
from contactplan.geometry import exp3, log3, matrix_to_pose, pose_to_matrix, screw_motion
from contactplan.problems.cube.box import Box

PRIMITIVES = ("S", "SC", "R", "L", "P")

# The paper's ranges (Appendix B / SPEC.md); each value is [low, high], sampled uniformly.
DEFAULT_RANGES: dict[str, dict[str, tuple[float, float]]] = {
    "S": {"dy": (-0.10, 0.10)},
    "SC": {"dx": (-0.05, 0.05), "dy": (-0.05, 0.05), "yaw_deg": (-45.0, 45.0)},
    "R": {"yaw_deg": (-90.0, 90.0)},
    "L": {"dz": (0.0, 0.10)},
    "P": {"pitch_deg": (0.0, 45.0)},
}

# What each primitive's ranges may set (m, deg; relative to the current object frame).
PRIMITIVE_PARAMETERS: dict[str, tuple[str, ...]] = {
    **{p: ("dx", "dy", "dz", "yaw_deg") for p in ("S", "SC", "R", "L")},
    "P": ("pitch_deg",),
}


def check_primitives(primitives: Sequence[str], key: str = "problem.primitives") -> list[str]:
    """Validate a list of primitive names; raises ConfigError naming ``key`` and the allowed names.

    A string is refused rather than split into letters (``problem.primitives=SC`` on the command line is
    the string 'SC'; a list is ``problem.primitives=[SC]``).
    """
    if isinstance(primitives, str):
        raise ConfigError(
            key, f"must be a list of primitives, e.g. [{primitives}], got the string {primitives!r}"
        )
    primitives = list(primitives)
    if not primitives:
        raise ConfigError(key, f"is empty; give one or more of {', '.join(PRIMITIVES)}")
    for p in primitives:
        if p not in PRIMITIVES:
            raise ConfigError(key, f"has an unknown primitive {p!r}; allowed: {', '.join(PRIMITIVES)}")
    return primitives


def primitive_transform(primitive: str, params: Mapping[str, float], half_size: np.ndarray) -> np.ndarray:
    """(4, 4) transform of the goal pose relative to the current one, in the current object frame.

    S/SC/R/L move and turn about the centre of mass; P pivots about the bottom edge at +x (a rotation
    of ``pitch_deg`` about the object's y axis whose screw axis is that edge).
    """
    T = np.eye(4)
    if primitive == "P":
        l_x, l_z = half_size[0], half_size[2]
        th = np.deg2rad(params["pitch_deg"])
        T[:3, :3] = exp3(np.array([0.0, th, 0.0]))
        edge = np.array([l_x, 0.0, -l_z])
        T[:3, 3] = edge - T[:3, :3] @ edge  # the edge stays where it is
        return T
    T[:3, :3] = exp3(np.array([0.0, 0.0, np.deg2rad(params.get("yaw_deg", 0.0))]))
    T[:3, 3] = [params.get("dx", 0.0), params.get("dy", 0.0), params.get("dz", 0.0)]
    return T


def sample_key_poses(
    rng: np.random.Generator,
    primitives: Sequence[str],
    box: Box,
    *,
    ranges: Mapping[str, Mapping[str, Sequence[float]]] = DEFAULT_RANGES,
    initial_xy_range: float = 0.05,
    initial_yaw_range_deg: float = 90.0,
    xy_bound: float = 0.08,
    max_tries: int = 1000,
) -> np.ndarray:
    """Draw a task: the initial pose (resting on z = 0) then the pose after each primitive.

    Goals whose position leaves the square |x|, |y| <= ``xy_bound`` (m) are drawn again.

    Returns:
        (len(primitives) + 1, 7) poses [x, y, z, qx, qy, qz, qw], world frame.
    """
    primitives = check_primitives(primitives)
    T = np.eye(4)
    T[:2, 3] = rng.uniform(-initial_xy_range, initial_xy_range, size=2)
    T[2, 3] = box.half_size[2]
    T[:3, :3] = exp3(
        np.array([0.0, 0.0, np.deg2rad(rng.uniform(-initial_yaw_range_deg, initial_yaw_range_deg))])
    )
    poses = [matrix_to_pose(T)]
    for prim in primitives:
        for _ in range(max_tries):
            params = {k: rng.uniform(lo, hi) for k, (lo, hi) in ranges[prim].items()}
            T_next = T @ primitive_transform(prim, params, box.half_size)
            if np.all(np.abs(T_next[:2, 3]) <= xy_bound):
                break
        else:
            raise ValueError(
                f"no goal of primitive {prim} inside problem.xy_bound={xy_bound} in {max_tries} draws"
            )
        T = T_next
        poses.append(matrix_to_pose(T))
    return np.array(poses)


@dataclass(frozen=True)
class DesiredTrajectory:
    """The desired object motion sampled every ``dt``: T = n_primitives · (static + moving) · d samples.

    All arrays are world frame: ``pose`` (T, 7), ``R`` (T, 3, 3), ``position`` (T, 3), ``v``, ``w``
    (T, 3) linear (of the centre of mass) and angular velocity, ``a``, ``dw`` (T, 3) accelerations.
    ``segment_of_step`` (T,) gives the mode index (segment of d steps) of each step.
    """

    key_poses: np.ndarray
    dt: float
    contact_duration: int
    static_modes: int
    moving_modes: int
    pose: np.ndarray
    R: np.ndarray
    position: np.ndarray
    v: np.ndarray
    w: np.ndarray
    a: np.ndarray
    dw: np.ndarray

    @property
    def n_steps(self) -> int:
        return len(self.pose)

    @property
    def n_segments(self) -> int:
        return self.n_steps // self.contact_duration

    def segment_steps(self, segment: int) -> range:
        d = self.contact_duration
        return range(segment * d, (segment + 1) * d)

    def zero_acceleration(self, tol: float = 1e-9) -> np.ndarray:
        """(T,) True where the desired linear and angular accelerations vanish."""
        return (np.linalg.norm(self.a, axis=1) <= tol) & (np.linalg.norm(self.dw, axis=1) <= tol)


def desired_trajectory(
    key_poses: np.ndarray,
    *,
    dt: float = 0.1,
    contact_duration: int = 1,
    static_modes: int = 3,
    moving_modes: int = 7,
) -> DesiredTrajectory:
    """Sample the motion through ``key_poses`` (K + 1, 7): per primitive ``static_modes`` segments at rest,
    then ``moving_modes`` segments of screw motion with quintic time scaling, each segment d steps.

    The moving samples are τ = 1/M, 2/M, ..., 1 with M = moving_modes · d, over a duration M · dt, so
    that a primitive ends at its key pose with zero velocity and acceleration.
    """
    key_poses = np.asarray(key_poses, dtype=float)
    if key_poses.ndim != 2 or key_poses.shape[1] != 7 or len(key_poses) < 2:
        raise ValueError("key_poses must be (K + 1, 7): the initial pose then one pose per primitive")
    d = int(contact_duration)
    if d < 1:
        raise ValueError(f"problem.contact_duration must be >= 1, got {contact_duration}")
    if dt <= 0:
        raise ValueError(f"problem.dt must be > 0, got {dt}")
    n_static, n_moving = static_modes * d, moving_modes * d
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("T", "v", "w", "a", "dw")}
    for T0, T1 in zip(
        (pose_to_matrix(p) for p in key_poses[:-1]),
        (pose_to_matrix(p) for p in key_poses[1:]),
        strict=True,
    ):
        zeros = np.zeros((n_static, 3))
        parts["T"].append(np.repeat(T0[None], n_static, axis=0))
        for k in ("v", "w", "a", "dw"):
            parts[k].append(zeros)
        moving = screw_motion(T0, T1, np.arange(1, n_moving + 1) / n_moving, n_moving * dt)
        for k in parts:
            parts[k].append(moving[k])
    T = np.concatenate(parts["T"])
    return DesiredTrajectory(
        key_poses=key_poses,
        dt=float(dt),
        contact_duration=d,
        static_modes=static_modes,
        moving_modes=moving_modes,
        pose=np.array([matrix_to_pose(Ti) for Ti in T]),
        R=T[:, :3, :3].copy(),
        position=T[:, :3, 3].copy(),
        **{k: np.concatenate(parts[k]) for k in ("v", "w", "a", "dw")},
    )


def classify_primitive(T0: np.ndarray, T1: np.ndarray, tol: float = 1e-6) -> str:
    """Name the primitive that moves pose T0 to T1 (4, 4): P (pitch about y), L (lift), R (turn in place),
    S (slide along the object's y), else SC (slide and turn). Used for task files that give only poses."""
    rel = np.linalg.inv(T0) @ T1
    rot = log3(rel[:3, :3])
    if abs(rot[0]) > tol or abs(rot[1]) > tol:
        return "P"
    dx, dy, dz = rel[:3, 3]
    if abs(dz) > tol:
        return "L"
    if abs(rot[2]) > tol:
        return "R" if abs(dx) <= tol and abs(dy) <= tol else "SC"
    return "S" if abs(dx) <= tol else "SC"
