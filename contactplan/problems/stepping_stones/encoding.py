"""What a locomotion policy sees and outputs (paper Appendix B, SPEC "Learning"), in the robot's base frame.

A sample is taken from the simulator state at the start of a stance, before the jump that ends it:

- ``stones`` (N, 3) float32: every stone top centre of the map, base frame, m (N = the map's stones);
- ``stone_mask`` (N,) bool: True where the stone is available (removed stones keep their place, masked);
- ``state`` (18,) float32: the 4 foot contact points (FL, FR, HL, HR; xyz each, base frame, m), then the
  base's linear velocity (m/s) and angular velocity (rad/s), base frame;
- ``goal`` (12,) float32: the 4 goal stones (FL, FR, HL, HR), base frame, m;
- ``target`` (8, 3) float32: the stones of the next two stances (rows 0-3 the next one, 4-7 the one after;
  FL, FR, HL, HR each), base frame, m; ``target_index`` (8,) int64: their stone ids.

The base frame B has its origin at the base (pinocchio's free-flyer placement, ``q[:3]``) and its axes
those of the base: p_B = R^T (p_W - q[:3]) with R the base orientation (``q[3:7]``, x y z w). Pinocchio's
free-flyer velocity ``v[:6]`` is already in B.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from contactplan.geometry import unit_quat_matrix

__all__ = [
    "N_TARGETS",
    "STATE_DIM",
    "DemonstrationRecorder",
    "encode_sample",
    "project_to_distinct_stones",
    "project_to_stones",
    "target_stances",
    "to_world",
]

#: Rows of a target: 4 feet of each of the next two stances.
N_TARGETS = 8
#: Width of ``state``: 4 feet xyz, base linear and angular velocity.
STATE_DIM = 18


def _base(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R (3, 3) world-from-base rotation, p (3,) base origin, world) of configuration ``q``."""
    x, y, z, w = (float(c) for c in q[3:7])
    n = np.sqrt(x * x + y * y + z * z + w * w)
    return unit_quat_matrix((x / n, y / n, z / n, w / n)), np.asarray(q[:3], dtype=float)


def encode_sample(
    terrain: Any, q: np.ndarray, v: np.ndarray, feet: np.ndarray, goal: Sequence[int]
) -> dict[str, np.ndarray]:
    """The policy's input at state (q, v): ``stones``, ``stone_mask``, ``state``, ``goal`` (module docstring).

    Args:
        terrain: the map (``stones`` (N, 3) top centres, world, m; ``available`` (N,) bool).
        q, v: (19,) and (18,) Solo12 state in pinocchio conventions.
        feet: (4, 3) foot contact points, world, m (``robot.foot_positions(q)``).
        goal: the 4 goal stone ids (FL, FR, HL, HR).
    """
    rot, origin = _base(q)
    stones = (np.asarray(terrain.stones, dtype=float) - origin) @ rot
    feet_b = (np.asarray(feet, dtype=float) - origin) @ rot
    state = np.concatenate([feet_b.reshape(-1), np.asarray(v[:6], dtype=float)])
    return {
        "stones": stones.astype(np.float32),
        "stone_mask": np.asarray(terrain.available, dtype=bool).copy(),
        "state": state.astype(np.float32),
        "goal": stones[np.asarray(goal, dtype=int)].reshape(-1).astype(np.float32),
    }


def target_stances(jumps: Sequence[Sequence[int]], stance: int) -> list[tuple[int, ...]]:
    """The two stances after ``stance`` in a plan: ``jumps[stance + 1]`` and ``jumps[stance + 2]``, the last
    stance repeated where the plan ends before (one jump from the goal the target is the goal twice)."""
    last = len(jumps) - 1
    if not 0 <= stance < last:
        raise ValueError(f"stance {stance} has no jump after it in a plan of {len(jumps)} stances")
    return [tuple(int(i) for i in jumps[min(stance + k, last)]) for k in (1, 2)]


def to_world(q: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(..., 3) base-frame points of configuration ``q`` in the world frame, m."""
    rot, origin = _base(q)
    return np.asarray(points, dtype=float) @ rot.T + origin


def project_to_stones(terrain: Any, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each point (world, m) onto the nearest available stone top centre (3-D distance).

    Args:
        terrain: the map (``stones``, ``available``).
        points: (K, 3) points, world frame, m.

    Returns:
        (ids (K,) int stone ids, errors (K,) distances to them, m).
    """
    avail = np.flatnonzero(terrain.available)
    tops = np.asarray(terrain.stones, dtype=float)[avail]
    d = np.linalg.norm(np.asarray(points, dtype=float)[:, None, :] - tops[None, :, :], axis=-1)
    best = np.argmin(d, axis=1)
    return avail[best], d[np.arange(len(best)), best]


def project_to_distinct_stones(
    terrain: Any, stances: np.ndarray, previous: np.ndarray | None = None, max_step: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Each predicted stance onto four different available stones, of least summed 3-D distance, each
    foot within ``max_step`` (xy) of where it stands before where that can be.

    The assignment of the stance's 4 feet to the available stones (a 4 x N linear assignment); where each
    foot's nearest stone is another one and within its step, that is the answer, the same as
    :func:`project_to_stones`. Otherwise no two feet share a stone (no stance can: the plan format refuses
    it), and a stone beyond a foot's step costs 100 m more: the fewest feet beyond their step first, then
    the least distance.

    Args:
        terrain: the map (``stones``, ``available``; at least 4 available).
        stances: (K, 4, 3) predicted foot positions (FL, FR, HL, HR), world frame, m.
        previous: (K, 4, 3) or (4, 3): the stones the feet leave (world, m); None: no step bound.
        max_step: the longest step, m, in xy (the plan format's ``MAX_STEP_XY_M``); None: no bound.

    Returns:
        (ids (K, 4) int stone ids, errors (K, 4) distances to them, m).
    """
    from scipy.optimize import linear_sum_assignment

    avail = np.flatnonzero(terrain.available)
    if avail.size < 4:
        raise ValueError(f"the map has {avail.size} available stones: a stance needs four different ones")
    tops = np.asarray(terrain.stones, dtype=float)[avail]
    d = np.linalg.norm(np.asarray(stances, dtype=float)[:, :, None, :] - tops[None, None], axis=-1)
    cost = d
    if previous is not None and max_step is not None:
        prev = np.broadcast_to(np.asarray(previous, dtype=float), d.shape[:2] + (3,))
        step = np.linalg.norm(prev[:, :, None, :2] - tops[None, None, :, :2], axis=-1)
        cost = d + 100.0 * (step > max_step + 1e-12)
    cols = np.argmin(cost, axis=2)
    for k in range(len(d)):
        if len(set(cols[k].tolist())) < 4:
            _, cols[k] = linear_sum_assignment(cost[k])
    errors = np.take_along_axis(d, cols[..., None], axis=2)[..., 0]
    return avail[cols], errors


class DemonstrationRecorder:
    """An ``on_stance`` hook of ``JumpMPCExecutor.run`` that records a sample before each jump of a fixed
    plan (not in its last stance) and changes nothing: the input at the state of the stance's start, the
    target the plan's next two stances (:func:`target_stances`).

    With ``plan`` given, the executor starts from the first stance alone and the recorder reveals the plan
    two stances at a time (at each stance start it returns the next two), as the policy planner does: the
    MPC then sees the horizon it will see under the policy, and the recorded states are the policy's.

    Args:
        terrain: the map executed; robot: Solo12 (its ``foot_positions``).
        plan: the stances to reveal (None: the executor has the whole plan and nothing is returned).

    Attributes:
        samples: one dict per recorded stance (the fields of the module docstring plus ``jump`` (), the
            stance's index in the plan).
    """

    def __init__(self, terrain: Any, robot: Any, plan: Sequence[Sequence[int]] | None = None) -> None:
        self.terrain, self.robot = terrain, robot
        self.plan = None if plan is None else [tuple(int(i) for i in s) for s in plan]
        self.samples: list[dict[str, np.ndarray]] = []

    def __call__(self, stance: int, q: np.ndarray, v: np.ndarray, jumps: list) -> list | None:
        plan = jumps if self.plan is None else self.plan
        if stance >= len(plan) - 1:  # the last stance: no jump after it
            return None
        sample = encode_sample(self.terrain, q, v, self.robot.foot_positions(q), self.terrain.goal)
        index = np.array(target_stances(plan, stance), dtype=np.int64).reshape(-1)
        rot, origin = _base(q)
        target = (np.asarray(self.terrain.stones, dtype=float)[index] - origin) @ rot
        sample.update(
            target=target.astype(np.float32), target_index=index, jump=np.array(stance, dtype=np.int32)
        )
        self.samples.append(sample)
        return None if self.plan is None else self.plan[stance + 1 : stance + 3]
