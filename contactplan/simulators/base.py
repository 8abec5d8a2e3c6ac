"""The simulator interface: load a stepping-stone scene, reset, step with joint torques, read the state."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from contactplan.robots.solo12 import Solo12


@dataclass(frozen=True)
class Contact:
    """One contact point between a robot link and the scene.

    Attributes:
        link: URDF name of the robot link (``"FL_FOOT"``, ``"base_link"``, ...).
        foot: foot index 0..3 (``Solo12.FEET`` order) for a foot link, None for any other link.
        body: what the link touches: ``"floor"`` (the plane z = 0) or ``"stone"``.
        stone: index of the stone in the ``stones`` array given to ``load``, None on the floor.
        position: (3,) world position of the contact point, m.
        normal_force: magnitude of the normal contact force, N (>= 0).
    """

    link: str
    foot: int | None
    body: Literal["floor", "stone"]
    stone: int | None
    position: np.ndarray = field(repr=False)
    normal_force: float


@runtime_checkable
class Simulator(Protocol):
    """A physics simulator of Solo12 on a floor with cylindrical stepping stones.

    All states follow pinocchio's free-flyer conventions (see ``Solo12``): q (19,) = [base position in
    the world (m), base quaternion (qx, qy, qz, qw), 12 joint angles (rad)], v (18,) = [base linear and
    angular velocity in the BASE frame, 12 joint velocities], joints in ``Solo12.joint_names`` order.

    Attributes:
        dt: time step, s (1e-3: 1 kHz).
        time: simulated time since the last ``reset``, s.
    """

    dt: float
    time: float

    def load(
        self, robot: Solo12, *, stones: np.ndarray, heights: np.ndarray, radius: float, removed: Sequence[int]
    ) -> None:
        """Build the scene: the floor at z = 0 and one cylinder per stone not in ``removed``.

        Args:
            robot: the robot model to simulate.
            stones: (N, 2) or (N, 3) stone centres, world frame, m (only x and y are read).
            heights: (N,) height of each stone's top above the floor, m (> 0).
            radius: stone radius, m.
            removed: indices of stones that are left out of the scene.
        """
        ...

    def remove_stones(self, stones: Sequence[int]) -> None:
        """Take the stones ``stones`` (indices of ``load``'s ``stones``) out of the scene while it runs, the
        robot's state and the time unchanged: they no longer collide nor show (a stone that vanishes, as in
        the paper's dynamic environments). Stones already out are ignored."""
        ...

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Set the robot's state, (19,) and (18,) in pinocchio conventions, and the time to 0."""
        ...

    def step(self, tau: np.ndarray) -> None:
        """Apply (12,) joint torques (N.m, clipped to the robot's torque limit) for one time step."""
        ...

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The robot's (q (19,), v (18,)) in pinocchio conventions."""
        ...

    def contacts(self) -> list[Contact]:
        """Every contact point between the robot and the floor or a stone."""
        ...

    def non_foot_contact(self) -> Contact | None:
        """The first contact of a robot link other than a foot with the floor or a stone, or None: what a
        rollout's success test asks at every step (a knee or shin strike), without building every foot's
        contact as ``contacts`` does."""
        ...

    def link_positions(self, links: Sequence[str]) -> np.ndarray:
        """(L, 3) world positions of the frames of the named URDF links, m, as the simulator computes them."""
        ...

    def render(
        self, *, width: int, height: int, target: np.ndarray, distance: float, yaw: float, pitch: float
    ) -> np.ndarray | None:
        """An offscreen (height, width, 3) uint8 image, or None where the backend cannot render.

        Args:
            width, height: image size, pixels.
            target: (3,) world point the camera looks at, m.
            distance: camera distance to the target, m.
            yaw, pitch: camera angles, deg (yaw about world z, pitch negative looking down).
        """
        ...

    def close(self) -> None:
        """Release the backend's resources; the simulator cannot be used afterwards."""
        ...


def check_scene(
    stones: np.ndarray, heights: np.ndarray, radius: float, removed: Sequence[int]
) -> tuple[np.ndarray, np.ndarray, float, list[int]]:
    """Validate ``load``'s scene arguments.

    Returns:
        xy (N, 2) m, heights (N,) m, radius m, and the sorted indices of the stones that are kept.

    Raises:
        ValueError: naming the parameter that is malformed.
    """
    xy = np.asarray(stones, dtype=float)
    if xy.ndim != 2 or xy.shape[1] not in (2, 3) or not np.all(np.isfinite(xy)):
        raise ValueError(f"stones must be a finite (N, 2) or (N, 3) array (m), got shape {xy.shape}")
    h = np.asarray(heights, dtype=float).reshape(-1)
    if h.shape != (len(xy),) or not np.all(np.isfinite(h)) or np.any(h <= 0):
        raise ValueError(f"heights must be ({len(xy)},) positive stone heights (m), got {np.shape(heights)}")
    if not np.isfinite(radius) or radius <= 0:
        raise ValueError(f"radius must be > 0 (m), got {radius!r}")
    drop = check_stone_indices(removed, len(xy))
    kept = [i for i in range(len(xy)) if i not in drop]
    return xy[:, :2], h, float(radius), kept


def check_stone_indices(stones: Sequence[int], n: int, name: str = "removed") -> set[int]:
    """``stones`` as a set of indices of a scene of ``n`` stones; ValueError naming ``name`` otherwise."""
    drop = {int(i) for i in stones}
    if any(i < 0 or i >= n for i in drop):
        raise ValueError(f"{name} must hold stone indices in 0..{n - 1}, got {sorted(drop)}")
    return drop


def check_state(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(19,) q with a normalised quaternion and (18,) v, or ValueError naming ``q`` or ``v``."""
    q = np.array(q, dtype=float)
    v = np.array(v, dtype=float)
    if q.shape != (19,) or not np.all(np.isfinite(q)) or np.linalg.norm(q[3:7]) < 1e-9:
        raise ValueError(f"q must be a finite (19,) configuration with a non-zero quaternion, got {q.shape}")
    if v.shape != (18,) or not np.all(np.isfinite(v)):
        raise ValueError(f"v must be a finite (18,) velocity, got shape {v.shape}")
    q[3:7] /= np.linalg.norm(q[3:7])
    return q, v


def check_torque(tau: np.ndarray, limit: float) -> np.ndarray:
    """(12,) torques clipped to +-limit (N.m), or ValueError naming ``tau``."""
    tau = np.asarray(tau, dtype=float)
    if tau.shape != (12,):
        raise ValueError(f"tau must be finite (12,) joint torques (N.m), got shape {tau.shape}")
    top = np.abs(tau).max()  # NaN propagates: one reduction checks both finiteness and the limit
    if not top <= limit:
        if not np.isfinite(top):
            raise ValueError(f"tau must be finite (12,) joint torques (N.m), got {tau}")
        return np.clip(tau, -limit, limit)
    return tau
