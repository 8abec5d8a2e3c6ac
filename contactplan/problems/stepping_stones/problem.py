"""The stepping-stone search problem: which 4 stones Solo12 jumps to next, from the start to the goal."""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from contactplan.config import at_least, configure, one_of, positive, require
from contactplan.problems.base import Evaluation
from contactplan.problems.stepping_stones.terrain import (
    TERRAIN_KEYS,
    Stance,
    Terrain,
    TerrainParams,
    check_terrain_params,
    generate_terrain,
    legs_cross,
    load_terrain,
    terrain_json,
)
from contactplan.registry import PROBLEMS

log = logging.getLogger(__name__)

__all__ = ["SteppingStonesProblem", "SteppingStonesTask", "plan_json", "shaping"]

State = tuple[Stance, ...]
TERMINAL_REWARDS = ("binary", "shaped")
_ELLIPSE_SLACK = 1e-9  # a stone exactly on an ellipse (alpha = 0 grids) counts as inside


def shaping(x: float | np.ndarray) -> float | np.ndarray:
    """The reward shaping of eq. 2: sigma(x) = sigmoid(5 (x - 1)), mapping [0, 1] to [0.0067, 0.5]."""
    return 1.0 / (1.0 + np.exp(-5.0 * (np.asarray(x, dtype=float) - 1.0)))


@dataclass(eq=False)
class SteppingStonesTask:
    """One terrain with its start and goal; implements the SearchProblem protocol.

    A state is the tuple of stances so far, each a 4-tuple of stone ids (FL, FR, HL, HR); the root is
    ``(terrain.start,)``; an action is the next stance (a jump of all four feet). See
    :class:`SteppingStonesProblem` for the pruning and the reward. ``timing`` adds up, over the search, the
    seconds spent in pruning (``pruning_s``), in the dynamic checker (``checker_s``) and in each phase the
    checker reports in a ``stats`` dict (``checker_<phase>_s``).
    """

    # the search parameters come from the problem's config (SteppingStonesConfig holds their defaults)
    terrain: Terrain
    foot_ellipse_scale: float
    d_step: float
    centre_ellipse_ratio: float
    stance_tolerance: float | None
    keep_fraction: float
    max_jumps: int
    start_repeats: int
    reward_weight: float
    terminal_reward: str
    checker: Any = None
    robot: Any = None
    timing: dict[str, float] = field(default_factory=dict, repr=False)
    checks_run: int = field(default=0, repr=False)  # dynamic checks so far (for the progress log)
    _successors: dict[Stance, tuple[Stance, ...]] = field(default_factory=dict, repr=False)
    _rewards: dict[Stance, float] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        ter = self.terrain
        self._xyz = ter.stones
        self._ids = np.nonzero(ter.available)[0]
        self._goal_xyz = ter.stones[list(ter.goal)]  # (4, 3)
        self._foot_axes = np.array(ter.spacing) * (self.foot_ellipse_scale + ter.alpha_xy / 2)
        self._centre_axes = np.array([self.d_step, self.centre_ellipse_ratio * self.d_step])
        ex, ey = ter.spacing
        self._nominal_offsets = np.array([[ex, ey], [ex, -ey], [-ex, ey], [-ex, -ey]])  # FL, FR, HL, HR
        avail = ter.stones[self._ids]
        diff = avail[:, None, :] - avail[None, :, :]
        self.d_max = float(np.sqrt((diff**2).sum(axis=-1).max())) if len(avail) > 1 else 1.0

    # --------------------------------------------------------------- SearchProblem
    def root(self) -> State:
        return (self.terrain.start,)

    def at_goal(self, state: State) -> bool:
        """Whether the last stance is the goal, foot by foot."""
        return tuple(state[-1]) == self.terrain.goal

    def n_jumps(self, state: State) -> int:
        """Jumps searched so far (the start stance is not a jump)."""
        return len(state) - 1

    def is_terminal(self, state: State) -> bool:
        if self.at_goal(state) or self.n_jumps(state) >= self.max_jumps:
            return True
        return not self.successors(state[-1])

    def actions(self, state: State) -> Sequence[Stance]:
        if self.at_goal(state) or self.n_jumps(state) >= self.max_jumps:
            return ()
        return self.successors(state[-1])

    def step(self, state: State, action: Stance) -> State:
        return (*state, tuple(int(s) for s in action))

    def shaped_reward(self, state: State) -> float:
        """Eq. 2 without W: sigma(mean over feet of 1 - |c_foot - g_foot| / d_max), in (0, 1).

        c and g are stone top centres (world frame, 3-D, m); d_max is the largest distance between two
        available stones.
        """
        stance = state[-1]
        reward = self._rewards.get(stance)
        if reward is None:  # MCTS's greedy expansion scores every sibling at every visit: cache per stance
            reward = float(shaping(1.0 - self.goal_distance(stance) / self.d_max))
            self._rewards[stance] = reward
        return reward

    def evaluate(self, state: State, solver: Any) -> Evaluation:
        """Dynamic feasibility of a terminal state.

        A state whose last stance is not the goal (horizon reached or dead end) scores -W, infeasible,
        without a check. At the goal, ``checker.check(terrain, jumps, solver)`` runs on the full stance list
        (:meth:`jump_list`); reward W if feasible, else -W (``terminal_reward: binary``) or W * sigma(score)
        (``shaped``, with the checker's partial progress ``score`` in [0, 1]).

        Raises:
            RuntimeError: the task has no checker.
        """
        if not self.at_goal(state):
            return Evaluation(
                reward=-self.reward_weight, feasible=False, solution=None, time_s=0.0, checked=False
            )
        if self.checker is None:
            raise RuntimeError(
                "problem.stepping_stones has no dynamic checker: build it with checker=... "
                "(an object with check(terrain, jumps, solver))"
            )
        t0 = time.perf_counter()
        result = self.checker.check(self.terrain, self.jump_list(state), solver)
        wall = time.perf_counter() - t0
        self.timing["checker_s"] = self.timing.get("checker_s", 0.0) + wall
        for key, value in (getattr(result, "stats", None) or {}).items():
            if isinstance(value, (int, float)):
                self.timing[f"checker_{key}"] = self.timing.get(f"checker_{key}", 0.0) + float(value)
        feasible = bool(result.feasible)
        if feasible:
            reward = self.reward_weight
        elif self.terminal_reward == "shaped":
            score = float(getattr(result, "score", 0.0))
            score = min(max(score, 0.0), 1.0) if math.isfinite(score) else 0.0
            reward = self.reward_weight * float(shaping(score))
        else:
            reward = -self.reward_weight
        time_s = float(getattr(result, "time_s", wall))
        self.checks_run += 1
        # one line per dynamic check: a search spends seconds on each, and the run shows where it stands
        why = "" if feasible else f" ({getattr(result, 'reason', '') or 'no reason given'})"
        verdict = "feasible" if feasible else "infeasible"
        log.info(
            "dynamic check %d: %d jumps, %s%s in %.2f s", self.checks_run, len(state), verdict, why, wall
        )
        return Evaluation(reward=reward, feasible=feasible, solution=result, time_s=time_s)

    # --------------------------------------------------------------- helpers
    def jump_list(self, state: State) -> list[Stance]:
        """The stances the robot takes: ``[start] * start_repeats + state[1:]`` (first = start)."""
        return [self.terrain.start] * self.start_repeats + [tuple(int(s) for s in st) for st in state[1:]]

    def goal_distance(self, stance: Sequence[int]) -> float:
        """Mean over feet of |stone - goal stone| (3-D stone top centres), m."""
        return float(np.linalg.norm(self._xyz[list(stance)] - self._goal_xyz, axis=1).mean())

    def successors(self, stance: Stance) -> tuple[Stance, ...]:
        """The pruned next stances from ``stance`` (cached), closest to the goal first.

        Per foot, the available stones inside the ellipse of semi-axes (e_x, e_y) * (scale + alpha_xy / 2)
        about its stone; of their combinations, those whose 4-foot centre moves inside the ellipse
        (d_step, ratio * d_step) (axes along x, y), on 4 different stones, with legs not crossing, other
        than ``stance`` itself, and (with ``stance_tolerance``) each foot within that distance (xy) of its
        nominal place (±e_x, ±e_y) about the stance centre; then the best ``keep_fraction`` (rounded up, at
        least 1) by goal distance.
        """
        stance = tuple(int(s) for s in stance)
        if stance in self._successors:
            return self._successors[stance]
        t0 = time.perf_counter()
        xy = self._xyz[:, :2]
        cur = xy[list(stance)]  # (4, 2)
        per_foot = []
        for j in range(4):
            d = (xy[self._ids] - cur[j]) / self._foot_axes
            per_foot.append(self._ids[(d**2).sum(axis=1) <= 1.0 + _ELLIPSE_SLACK])
        # Centre move and distinct stones on the (n_FL, n_FR, n_HL, n_HR) grid of combinations (broadcast).
        shape = [len(c) for c in per_foot]
        move = np.zeros((*shape, 2))
        for j, ids in enumerate(per_foot):
            axes = [1, 1, 1, 1]
            axes[j] = len(ids)
            move = move + (xy[ids] / 4).reshape(*axes, 2)
        move = (move - cur.mean(axis=0)) / self._centre_axes
        keep = (move**2).sum(axis=-1) <= 1.0 + _ELLIPSE_SLACK
        grid_ids = [
            ids.reshape([len(ids) if k == j else 1 for k in range(4)]) for j, ids in enumerate(per_foot)
        ]
        for a, b in ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)):
            keep &= grid_ids[a] != grid_ids[b]
        idx = np.nonzero(keep)
        combos = np.stack([per_foot[j][idx[j]] for j in range(4)], axis=1)  # (M, 4)
        stay = np.all(combos == np.array(stance), axis=1)
        combos = combos[~stay]
        combos = combos[~legs_cross(xy[combos])]
        if self.stance_tolerance is not None and combos.shape[0]:
            # Solo12 keeps its stance shape: each foot near its nominal place about the stance centre.
            feet = xy[combos]  # (M, 4, 2)
            off = feet - feet.mean(axis=1, keepdims=True) - self._nominal_offsets
            combos = combos[np.all(np.linalg.norm(off, axis=-1) <= self.stance_tolerance, axis=1)]
        if combos.shape[0]:
            # Goal distance: the mean over feet of |stone - goal stone| (3-D).
            dist = np.linalg.norm(self._xyz[combos] - self._goal_xyz[None], axis=2).mean(axis=1)
            order = np.argsort(dist, kind="stable")
            n_keep = max(1, math.ceil(combos.shape[0] * self.keep_fraction - 1e-9))
            combos = combos[order[:n_keep]]
        result = tuple(map(tuple, combos.tolist()))
        self._successors[stance] = result  # type: ignore[assignment]
        self.timing["pruning_s"] = self.timing.get("pruning_s", 0.0) + time.perf_counter() - t0
        return result  # type: ignore[return-value]


@dataclass(frozen=True, kw_only=True)
class SteppingStonesConfig(TerrainParams):
    """Parameters of :class:`SteppingStonesProblem` (``problem=stepping_stones``): the terrain
    (``TerrainParams``) and the search (SPEC.md "Search"); see the problem's Args."""

    name: str = "stepping_stones"
    foot_ellipse_scale: float = 1.1  # per-foot reach: ellipse (e_x, e_y) * (scale + alpha_xy / 2)
    d_step: float = 0.25  # m: the 4-foot centre moves inside the ellipse (d_step, ratio * d_step)
    centre_ellipse_ratio: float = 0.65
    stance_tolerance: float | None = 0.12  # m, each foot within this of its nominal place (null: off)
    keep_fraction: float = 1.0 / 3.0  # the best third by goal distance (rounded up, at least 1)
    max_jumps: int = 12  # horizon: searched jumps after which a state not at the goal scores -W unchecked
    start_repeats: int = 2  # the checked plan opens with the start stance this many times
    reward_weight: float = 1.0  # W
    terminal_reward: str = "binary"  # binary (+-W from the check) | shaped (W * sigma(score) if infeasible)

    def __post_init__(self) -> None:
        super().__post_init__()
        positive(self, "foot_ellipse_scale", "d_step", "centre_ellipse_ratio", "reward_weight")
        tol = self.stance_tolerance
        require(tol is None or tol > 0, "stance_tolerance", f"must be > 0 m or null, got {tol!r}")
        ok = 0 < self.keep_fraction <= 1
        require(ok, "keep_fraction", f"must be in (0, 1], got {self.keep_fraction}")
        at_least(self, 1, "max_jumps", "start_repeats")
        one_of(self, "terminal_reward", TERMINAL_REWARDS)


@PROBLEMS.register("stepping_stones", config=SteppingStonesConfig)
class SteppingStonesProblem:
    """Solo12 jumping on stepping stones (paper sec. 4.1, SPEC.md "Locomotion"): draws or reads terrains.

    Frames and units: world frame, x front, y left, z up, the floor at z = 0; lengths in m. Stones are
    cylinders of radius ``radius`` on a grid of spacing (e_x, e_y) centred on the origin, ids
    ``i_x * n_y + i_y`` (see :mod:`contactplan.problems.stepping_stones.terrain`); feet in the order FL, FR,
    HL, HR. The robot starts on the nominal stance about the grid centre.

    Search (SPEC.md "Search"): a state is the sequence of stances; an action the next stance. Pruning: per
    foot, available stones inside the ellipse (e_x, e_y) * (foot_ellipse_scale + alpha_xy / 2) about its
    stone; the 4-foot centre moves inside the ellipse (d_step, centre_ellipse_ratio * d_step); four
    different stones; legs not crossing (FL-HL vs FR-HR and FL-FR vs HL-HR, xy); staying in place excluded;
    the best ``keep_fraction`` (rounded up, at least 1) by goal distance kept, closest first.

    Reward: a non-terminal state scores eq. 2 without W, sigma(mean over feet of 1 - |c - g| / d_max) with
    sigma(x) = sigmoid(5 (x - 1)) and d_max the largest distance between available stones. A terminal state
    is the goal, or ``max_jumps`` searched jumps, or a stance without successors; only the goal is checked:
    the checker gets ``[start] * start_repeats + searched stances`` and the reward is +W (feasible) or -W
    (``binary``) / W * sigma(score) (``shaped``); any other terminal state scores -W unchecked.

    Args:
        grid: (n_x, n_y) stones per axis.
        spacing: (e_x, e_y) grid spacing, m.
        radius: stone top radius, m.
        height: nominal stone height, m.
        alpha_xy: stone centre randomisation in [0, 1].
        alpha_h: stone height randomisation in [0, 1).
        n_removed: stones removed per map (never start stones).
        goal_distance: (d_min, d_max) from the start centre to the goal centre, m.
        goal_tolerance: goal stones within this of a translated nominal stance, m.
        foot_ellipse_scale: per-foot reach ellipse (e_x, e_y) * (scale + alpha_xy / 2).
        d_step: the centre's longitudinal reach per jump, m.
        centre_ellipse_ratio: lateral / longitudinal semi-axis of the centre ellipse.
        stance_tolerance: m, each foot of a next stance within this (xy) of its nominal place about the
            stance centre, (±e_x, ±e_y) for FL, FR, HL, HR; None: no shape filter (SPEC.md's pruning alone
            lets stances stretch to 0.57 m, which Solo12 cannot execute).
        keep_fraction: fraction of the pruned stances kept, by goal distance, in (0, 1].
        max_jumps: horizon: searched jumps after which a state not at the goal is terminal and infeasible
            (12 by default: the goal is 2-3 jumps away, 12 leaves room for detours around removed stones).
        start_repeats: how many times the start stance opens the checked jump list (>= 1).
        reward_weight: W.
        terminal_reward: "binary" (+-W) or "shaped" (W * sigma(score) for an infeasible goal plan).
        checker: the dynamic feasibility check, ``check(terrain, jumps, solver)`` returning an object with
            ``feasible``, ``score`` and ``time_s`` (runtime dependency).
        robot: the robot model (runtime dependency, kept for the checker; unused by the search).
    """

    # What a run without a full config builds for it (contract tests): the offline centroidal check.
    runtime_dependencies: ClassVar[dict[str, str]] = {"checker": "centroidal"}

    def __init__(
        self,
        cfg: SteppingStonesConfig | None = None,
        *,
        checker: Any = None,
        robot: Any = None,
        **params: Any,
    ) -> None:
        cfg = configure(SteppingStonesConfig, cfg, params)
        self.cfg = cfg
        self.terrain_params = check_terrain_params(**{k: getattr(cfg, k) for k in TERRAIN_KEYS})
        self.search_params = {
            "foot_ellipse_scale": cfg.foot_ellipse_scale,
            "d_step": cfg.d_step,
            "centre_ellipse_ratio": cfg.centre_ellipse_ratio,
            "stance_tolerance": cfg.stance_tolerance,
            "keep_fraction": cfg.keep_fraction,
            "max_jumps": cfg.max_jumps,
            "start_repeats": cfg.start_repeats,
            "reward_weight": cfg.reward_weight,
            "terminal_reward": cfg.terminal_reward,
        }
        self.checker, self.robot = checker, robot

    def sample_task(self, rng: np.random.Generator, *, seed: int | None = None) -> SteppingStonesTask:
        """Draw a terrain, its removed stones and a goal from ``rng``."""
        return self.task(generate_terrain(rng=rng, seed=seed, **self.terrain_params))

    def task(self, terrain: Terrain) -> SteppingStonesTask:
        """The search task on a given terrain (its own start and goal)."""
        return SteppingStonesTask(
            terrain=terrain, checker=self.checker, robot=self.robot, **self.search_params
        )

    def load_task(self, path: str | os.PathLike) -> SteppingStonesTask:
        """The task on a terrain file or a plan file (see ``load_terrain``)."""
        return self.task(load_terrain(path))


def plan_json(
    task: SteppingStonesTask,
    jumps: Sequence[Sequence[int]],
    *,
    centroidal: Mapping[str, Any] | None = None,
    execution: Mapping[str, Any] | None = None,
    reported: Mapping[str, Any],
    robot_mass: float,
    gait: Mapping[str, Any],
    dynamics_tol: float | None = None,
) -> dict:
    """The plan on ``task``'s terrain in the stepping-stone plan format, written by
    :func:`contactplan.plans.stepping_stones_plan` (see it for the sections; world frame, SI units).

    Args:
        task: the task planned (its terrain, start, goal and robot name).
        jumps: every stance (FL, FR, HL, HR stone ids), start repetitions included (``task.jump_list``).
        centroidal, execution, reported, gait, dynamics_tol: as ``stepping_stones_plan`` takes them.
        robot_mass: kg, the mass the planner used.

    Raises:
        ValueError: a section lacks a required key (named), or a stance is not 4 stone ids.
    """
    from contactplan.plans import stepping_stones_plan

    ter = task.terrain
    return stepping_stones_plan(
        terrain=terrain_json(ter),
        start=ter.start,
        goal=ter.goal,
        jumps=jumps,
        robot_name=getattr(task.robot, "name", "solo12"),
        robot_mass=robot_mass,
        gait=gait,
        centroidal=centroidal,
        execution=execution,
        reported=reported,
        dynamics_tol=dynamics_tol,
    )
