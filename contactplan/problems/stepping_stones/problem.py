"""The stepping-stone search problem: which 4 stones Solo12 jumps to next, from the start to the goal."""

from __future__ import annotations

import dataclasses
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
from contactplan.problems.stepping_stones.reach import StanceGraph, unreachable_reason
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
REWARDS = ("graph", "euclidean")  # the goal distance of the ranking and the shaped reward
GATES = ("off", "enforce", "audit")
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
    reward: str = "graph"
    prune_unreachable: bool = True
    jump_cost: float = 0.0
    twist_cost: float = 0.0
    max_extra_jumps: int | None = None
    graph_scale: str = "start"
    gate: str = "off"
    gate_budget: int | None = 0
    gate_fallback: int | None = None
    prune_failed: int | None = None
    checker: Any = None
    robot: Any = None
    gate_checker: Any = None
    timing: dict[str, float] = field(default_factory=dict, repr=False)
    checks_run: int = field(default=0, repr=False)  # dynamic checks so far (for the progress log)
    gate_rejections: int = field(default=0, repr=False)
    #: one entry per checked plan: jumps, the gate's verdict (None: no gate) and the checker's (None: not run)
    check_log: list[dict[str, Any]] = field(default_factory=list, repr=False)
    _successors: dict[Stance, tuple[Stance, ...]] = field(default_factory=dict, repr=False)
    _hops: dict[Stance, np.ndarray] = field(default_factory=dict, repr=False)
    _rewards: dict[Stance, float] = field(default_factory=dict, repr=False)
    _graph: StanceGraph | None = field(default=None, repr=False)
    _evaluated: dict[tuple[Stance, ...], Evaluation] = field(default_factory=dict, repr=False)
    #: states (plan prefixes) that failed in physics: terminal and infeasible (``prune_failed``)
    failed_prefixes: set[State] = field(default_factory=set, repr=False)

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
        if self.failed_prefixes and state in self.failed_prefixes:
            return True
        return not self.actions(state)

    def actions(self, state: State) -> Sequence[Stance]:
        """The ranked successors of the last stance (:meth:`successors`); with ``prune_unreachable``, only
        those from which the goal is at most ``horizon - n_jumps(state) - 1`` jumps away (:meth:`horizon`)."""
        if self.at_goal(state) or self.n_jumps(state) >= self.max_jumps:
            return ()
        stance = tuple(state[-1])
        succ = self.successors(stance)
        if not self.prune_unreachable or not succ:
            return succ
        left = self.horizon() - self.n_jumps(state) - 1
        hops = self._hops[stance]
        if hops.max() <= left:
            return succ
        return tuple(a for a, h in zip(succ, hops, strict=True) if h <= left)

    def step(self, state: State, action: Stance) -> State:
        return (*state, tuple(int(s) for s in action))

    def widen_horizon(self) -> bool:
        """Allow plans one jump longer (``max_extra_jumps`` + 1) where the horizon is below ``max_jumps``;
        False when it cannot grow. A search run again after this re-checks no plan (``evaluate``)."""
        if self.max_extra_jumps is None or not self.prune_unreachable or self.horizon() >= self.max_jumps:
            return False
        self.max_extra_jumps += 1
        return True

    def horizon(self) -> int:
        """The most jumps a plan may take: ``max_jumps``, and with ``max_extra_jumps`` at most that many
        more than the fewest jumps from the start to the goal (the stance graph's)."""
        if self.max_extra_jumps is None or not self.prune_unreachable:
            return self.max_jumps
        fewest = self.graph.of(self.terrain.start)[0]
        if not math.isfinite(fewest):
            return self.max_jumps
        return min(self.max_jumps, int(fewest) + self.max_extra_jumps)

    def shaped_reward(self, state: State) -> float:
        """sigma(1 - D / D_max) with sigma of eq. 2, in (0, 1): 0.5 at the goal.

        ``reward: euclidean`` is eq. 2 without W: D the mean over feet of |c_foot - g_foot| (stone top
        centres, 3-D, m), D_max the largest distance between two available stones. ``graph``: D the
        distance along the stones (:class:`StanceGraph`: the shortest jump sequence to the goal, each jump
        weighted by the mean 3-D length of its foot moves), D_max the largest such distance on the map; a
        stance cut off from the goal scores sigma(0).
        """
        stance = state[-1]
        reward = self._rewards.get(stance)
        if reward is None:  # MCTS's greedy expansion scores every sibling at every visit: cache per stance
            if self.reward == "graph":
                x = 1.0 - self.goal_distance(stance) / self._graph_scale()
                reward = float(shaping(max(x, 0.0)))
            else:
                reward = float(shaping(1.0 - self.goal_distance(stance) / self.d_max))
            self._rewards[stance] = reward
        return reward

    def evaluate(self, state: State, solver: Any) -> Evaluation:
        """Dynamic feasibility of a terminal state.

        A state whose last stance is not the goal (horizon reached or dead end) scores -W, infeasible,
        without a check. At the goal, with ``gate: enforce`` the gate (the whole-plan centroidal ADMM and
        the legs' reach, ``gate_checker``) judges the full stance list (:meth:`jump_list`) first and a plan
        it rejects never reaches the checker; then ``checker.check(terrain, jumps, solver)``: reward W if
        feasible, else -W (``terminal_reward: binary``) or W * sigma(score) (``shaped``, with the partial
        progress ``score`` in [0, 1] of whichever check rejected it). ``gate: audit`` runs both on every
        plan and the checker decides. Each check is recorded in ``check_log``.

        Raises:
            RuntimeError: the task has no checker.
        """
        if not self.at_goal(state):  # a dead end, the horizon or a prefix that failed in physics
            return Evaluation(
                reward=-self.reward_weight, feasible=False, solution=None, time_s=0.0, checked=False
            )
        if self.checker is None:
            raise RuntimeError(
                "problem.stepping_stones has no dynamic checker: build it with checker=... "
                "(an object with check(terrain, jumps, solver))"
            )
        jumps = self.jump_list(state)
        done = self._evaluated.get(tuple(jumps))
        if done is not None:  # checked by an earlier search of this map (a wider horizon): no new check
            return dataclasses.replace(done, time_s=0.0, checked=False)
        ev = self._check(state, jumps, solver)
        self._evaluated[tuple(jumps)] = ev
        return ev

    def exclude(self, jumps: Sequence[Stance]) -> None:
        """Make the plan ``jumps`` (``jump_list`` of a state) evaluate as infeasible, unchecked: a search of
        this task then looks for another plan (the distinct plans of the demonstrations)."""
        key = tuple(tuple(int(i) for i in stance) for stance in jumps)
        self._evaluated[key] = Evaluation(
            reward=-self.reward_weight, feasible=False, solution=None, checked=False
        )

    def _check(self, state: State, jumps: list[Stance], solver: Any) -> Evaluation:
        entry: dict[str, Any] = {"jumps": jumps, "gate": None, "gate_reason": "", "feasible": None}
        self.check_log.append(entry)
        t0 = time.perf_counter()
        if self.gate != "off" and self.gate_checker is not None:
            g = self.gate_checker.check(self.terrain, jumps, solver)
            entry.update(gate=bool(g.feasible), gate_reason=getattr(g, "reason", ""), gate_s=g.time_s)
            entry.update({f"gate_{k}": v for k, v in (getattr(g, "stats", None) or {}).items()})
            self.timing["gate_s"] = self.timing.get("gate_s", 0.0) + float(g.time_s)
            overruled = self.gate_fallback is not None and self.gate_rejections >= self.gate_fallback
            if not g.feasible and self.gate == "enforce" and not overruled:
                self.checks_run += 1
                self.gate_rejections += 1
                log.info(
                    "dynamic check %d: %d jumps, rejected by the gate (%s) in %.3f s",
                    self.checks_run,
                    len(state),
                    entry["gate_reason"],
                    g.time_s,
                )
                # the first gate_budget rejections do not count against the search's check budget
                free = self.gate_budget is None or self.gate_rejections <= self.gate_budget
                return Evaluation(
                    reward=self._failure_reward(g),
                    feasible=False,
                    solution=g,
                    time_s=float(g.time_s),
                    checked=not free,
                )
        t1 = time.perf_counter()
        result = self.checker.check(self.terrain, jumps, solver)
        wall = time.perf_counter() - t1
        self.timing["checker_s"] = self.timing.get("checker_s", 0.0) + wall
        for key, value in (getattr(result, "stats", None) or {}).items():
            if isinstance(value, (int, float)):
                self.timing[f"checker_{key}"] = self.timing.get(f"checker_{key}", 0.0) + float(value)
        feasible = bool(result.feasible)
        entry.update(feasible=feasible, reason=getattr(result, "reason", ""), check_s=wall)
        if not feasible:
            self._prune_failed(state, result)
        reward = self.reward_weight if feasible else self._failure_reward(result)
        time_s = float(getattr(result, "time_s", wall)) + (t1 - t0)
        self.checks_run += 1
        # one line per dynamic check: a search spends seconds on each, and the run shows where it stands
        why = "" if feasible else f" ({getattr(result, 'reason', '') or 'no reason given'})"
        verdict = "feasible" if feasible else "infeasible"
        log.info(
            "dynamic check %d: %d jumps, %s%s in %.2f s", self.checks_run, len(state), verdict, why, wall
        )
        return Evaluation(reward=reward, feasible=feasible, solution=result, time_s=time_s)

    def _prune_failed(self, state: State, result: Any) -> None:
        """With ``prune_failed`` = k, a plan that failed in physics at stance j of its jump list (the
        checker's ``failed_stance``: the stance it stood on or flew to) makes its prefix through stance
        j + k terminal and infeasible: the rollout up to the failure depends on the stances up to j and,
        through the MPC's look-ahead, on the next ones, so every plan that shares that prefix would repeat
        it (k = 0 assumes the look-ahead does not change the failure; larger k prunes less). The prefix
        keeps at least one searched stance. The search's tree marks it exhausted (``pruned_prefix``)."""
        failed = getattr(result, "failed_stance", None)
        if self.prune_failed is None or failed is None:
            return
        # jump list index j is state index j - start_repeats + 1 (the start repeats open the list)
        length = max(int(failed) + self.prune_failed - self.start_repeats + 2, 2)
        if length < len(state):
            self.failed_prefixes.add(tuple(state[:length]))

    def pruned_prefix(self, state: State) -> int | None:
        """Length of the shortest prefix of ``state`` that a physics failure made terminal (None: none)."""
        for length in range(2, len(state) + 1):
            if tuple(state[:length]) in self.failed_prefixes:
                return length
        return None

    def _failure_reward(self, result: Any) -> float:
        if self.terminal_reward != "shaped":
            return -self.reward_weight
        score = float(getattr(result, "score", 0.0))
        score = min(max(score, 0.0), 1.0) if math.isfinite(score) else 0.0
        return self.reward_weight * float(shaping(score))

    # --------------------------------------------------------------- helpers
    def jump_list(self, state: State) -> list[Stance]:
        """The stances the robot takes: ``[start] * start_repeats + state[1:]`` (first = start)."""
        return [self.terrain.start] * self.start_repeats + [tuple(int(s) for s in st) for st in state[1:]]

    @property
    def graph(self) -> StanceGraph:
        """The map's stance graph with every stance's distance to the goal (built at first use, timed in
        ``timing["reach_s"]``).

        Raises:
            ValueError: no ``stance_tolerance`` (the graph is built over the stances that keep the shape).
        """
        if self._graph is None:
            if self.stance_tolerance is None:
                raise ValueError(
                    "the stance graph needs problem.stance_tolerance (the shape rule bounds the stances); "
                    "with stance_tolerance=null use reward=euclidean prune_unreachable=false"
                )
            t0 = time.perf_counter()
            self._graph = StanceGraph(
                self.terrain,
                foot_axes=self._foot_axes,
                centre_axes=self._centre_axes,
                nominal_offsets=self._nominal_offsets,
                stance_tolerance=self.stance_tolerance,
                jump_cost=self.jump_cost,
                twist_cost=self.twist_cost,
            )
            self.timing["reach_s"] = self.timing.get("reach_s", 0.0) + time.perf_counter() - t0
        return self._graph

    def _graph_scale(self) -> float:
        """D_max of the graph reward, m: the start's distance to the goal (``graph_scale: start``), so
        that the reward climbs from sigma(0) at the start to sigma(1) at the goal, or the largest distance
        on the map (``map``, as eq. 2's d_max)."""
        if self.graph_scale == "start":
            d = self.graph.of(self.terrain.start)[1]
            if math.isfinite(d) and d > 0:
                return d
        return self.graph.dist_max

    def unreachable_reason(self) -> str:
        """Why the goal cannot be reached within ``max_jumps`` jumps under the pruning rules, or "" (a plan
        may exist). Always "" without ``prune_unreachable`` (no stance graph is built)."""
        if not self.prune_unreachable:
            return ""
        return unreachable_reason(self.graph, max_jumps=self.max_jumps)

    def euclidean_distance(self, stance: Sequence[int]) -> float:
        """Mean over feet of |stone - goal stone| (3-D stone top centres), m (eq. 2)."""
        return float(np.linalg.norm(self._xyz[list(stance)] - self._goal_xyz, axis=1).mean())

    def goal_distance(self, stance: Sequence[int]) -> float:
        """The distance that ranks stances and shapes the reward, m: along the stones (``reward: graph``,
        inf for a stance cut off from the goal) or in a straight line (``euclidean``)."""
        if self.reward == "graph":
            return self.graph.of(stance)[1]
        return self.euclidean_distance(stance)

    def successors(self, stance: Stance) -> tuple[Stance, ...]:
        """The pruned next stances from ``stance`` (cached), closest to the goal first.

        Per foot, the available stones inside the ellipse of semi-axes (e_x, e_y) * (scale + alpha_xy / 2)
        about its stone; of their combinations, those whose 4-foot centre moves inside the ellipse
        (d_step, ratio * d_step) (axes along x, y), on 4 different stones, with legs not crossing, other
        than ``stance`` itself, and (with ``stance_tolerance``) each foot within that distance (xy) of its
        nominal place (±e_x, ±e_y) about the stance centre. With ``prune_unreachable`` those from which no
        jumps lead to the goal within the horizon are dropped. Then the best ``keep_fraction`` (rounded up,
        at least 1) by :meth:`goal_distance` are kept, and with ``prune_unreachable`` also the one fewest
        jumps from the goal, so that a plan within the horizon stays in the tree whenever one exists.
        """
        stance = tuple(int(s) for s in stance)
        if stance in self._successors:
            return self._successors[stance]
        if self.prune_unreachable or self.reward == "graph":
            graph = self.graph  # built once per map (timed apart, as reach_s)
        combos = self._kinematic_successors(stance)
        t0 = time.perf_counter()
        hops = np.zeros(combos.shape[0])
        if self.prune_unreachable and combos.shape[0]:
            hops, dist = graph.lookup(combos)
            ok = hops <= self.max_jumps - 1
            combos, hops, dist = combos[ok], hops[ok], dist[ok]
        if combos.shape[0]:
            if self.reward == "graph":
                key = graph.lookup(combos)[1] if not self.prune_unreachable else dist
            else:  # eq. 2's distance: the mean over feet of |stone - goal stone| (3-D)
                key = np.linalg.norm(self._xyz[combos] - self._goal_xyz[None], axis=2).mean(axis=1)
            order = np.argsort(key, kind="stable")
            n_keep = max(1, math.ceil(combos.shape[0] * self.keep_fraction - 1e-9))
            kept = order[:n_keep]
            if self.prune_unreachable:
                fewest = int(np.lexsort((key, hops))[0])
                if fewest not in set(kept.tolist()):
                    kept = np.append(kept, fewest)
            combos, hops = combos[kept], hops[kept]
        result = tuple(map(tuple, combos.tolist()))
        self._successors[stance] = result  # type: ignore[assignment]
        self._hops[stance] = hops
        self.timing["pruning_s"] = self.timing.get("pruning_s", 0.0) + time.perf_counter() - t0
        return result  # type: ignore[return-value]

    def valid_jump(self, stance: Sequence[int], nxt: Sequence[int]) -> bool:
        """Whether the jump from ``stance`` to ``nxt`` obeys the expansion's kinematic rules (see
        :meth:`successors`: each foot in its ellipse, the centre move, four available and different stones,
        legs not crossing, the stance's shape), on the stones available now (a map whose stones are removed
        while the robot moves); staying in place is valid."""
        a, b = [int(i) for i in stance], [int(i) for i in nxt]
        if a == b:
            return True
        xy = self._xyz[:, :2]
        if len(set(b)) != 4 or not self.terrain.available[b].all():
            return False
        if (((xy[b] - xy[a]) / self._foot_axes) ** 2).sum(axis=1).max() > 1.0 + _ELLIPSE_SLACK:
            return False
        move = (xy[b].mean(axis=0) - xy[a].mean(axis=0)) / self._centre_axes
        if (move**2).sum() > 1.0 + _ELLIPSE_SLACK or bool(legs_cross(xy[b][None])[0]):
            return False
        if self.stance_tolerance is not None:
            off = xy[b] - xy[b].mean(axis=0) - self._nominal_offsets
            return bool(np.all(np.linalg.norm(off, axis=-1) <= self.stance_tolerance))
        return True

    def next_stances(self, stance: Sequence[int]) -> np.ndarray:
        """(M, 4) every stance one jump from ``stance`` under the expansion's kinematic rules (those of
        :meth:`valid_jump`, staying excluded) on the stones available now (a map whose stones are removed
        while the robot moves)."""
        combos = self._kinematic_successors(tuple(int(i) for i in stance))
        return combos[self.terrain.available[combos].all(axis=1)] if combos.shape[0] else combos

    def _kinematic_successors(self, stance: Stance) -> np.ndarray:
        """(M, 4) every next stance that the pruning rules allow (before ranking), timed as pruning."""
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
        self.timing["pruning_s"] = self.timing.get("pruning_s", 0.0) + time.perf_counter() - t0
        return combos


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
    # goal distance of the ranking and the shaped reward: graph (along the stones) | euclidean (eq. 2)
    reward: str = "graph"
    prune_unreachable: bool = True  # drop stances from which the goal is beyond the horizon; report maps
    # a plan goes to the checker only if the whole-plan centroidal ADMM and the legs' reach pass
    # (enforce); audit: both judge every plan, the checker decides (measures their agreement); off
    gate: str = "enforce"
    # m, hip-to-foot distance the gate allows in stance (null: off; the legs are 0.32 m long)
    gate_leg_reach: float | None = 0.31
    # m, least leg-to-stone clearance the gate allows in stance (null: not checked; CentroidalCheckConfig)
    # (the benchmark's gate.md: its confusion matrix against physics)
    gate_leg_clearance: float | None = 0.03
    # gate rejections per map that do not count against the search's budget of checks (they take ms);
    # later ones do, so that a search whose plans the gate all rejects still ends on its budget (0: all)
    gate_budget: int | None = 0
    # after this many gate rejections on a map, plans the gate rejects go to the checker as well: the
    # gate's leg model is an approximation, and physics decides where it rejects everything (null: never;
    # 10 chosen on seeds 6-8 of the benchmark, README)
    gate_fallback: int | None = 10
    # after a plan fails in physics at stance j, the plans sharing its stances through j + prune_failed
    # are pruned (null: none; SteppingStonesTask._prune_failed)
    prune_failed: int | None = 0
    jump_cost: float = 0.1  # m added to each jump's length in the graph distance: fewer jumps first
    twist_cost: float = 2.0  # weight of a jump's twist (feet moving unevenly) in the graph distance
    # plans at most this many jumps longer than the fewest from the start (null: up to max_jumps)
    max_extra_jumps: int | None = 0
    graph_scale: str = "start"  # D_max of the graph reward: the start's distance (start) | the map's (map)

    def __post_init__(self) -> None:
        super().__post_init__()
        positive(self, "foot_ellipse_scale", "d_step", "centre_ellipse_ratio", "reward_weight")
        tol = self.stance_tolerance
        require(tol is None or tol > 0, "stance_tolerance", f"must be > 0 m or null, got {tol!r}")
        ok = 0 < self.keep_fraction <= 1
        require(ok, "keep_fraction", f"must be in (0, 1], got {self.keep_fraction}")
        at_least(self, 1, "max_jumps", "start_repeats")
        one_of(self, "terminal_reward", TERMINAL_REWARDS)
        one_of(self, "reward", REWARDS)
        one_of(self, "gate", GATES)
        one_of(self, "graph_scale", ("start", "map"))
        at_least(self, 0, "jump_cost", "twist_cost")
        gb = self.gate_budget
        require(gb is None or gb >= 0, "gate_budget", f"must be >= 0 or null, got {gb!r}")
        gf = self.gate_fallback
        require(gf is None or gf >= 0, "gate_fallback", f"must be >= 0 (rejections) or null, got {gf!r}")
        pf = self.prune_failed
        require(pf is None or pf >= 0, "prune_failed", f"must be >= 0 (stances) or null, got {pf!r}")
        extra = self.max_extra_jumps
        require(extra is None or extra >= 0, "max_extra_jumps", f"must be >= 0 or null, got {extra!r}")
        reach = self.gate_leg_reach
        require(reach is None or reach > 0, "gate_leg_reach", f"must be > 0 m or null, got {reach!r}")
        require(
            tol is not None or (self.reward == "euclidean" and not self.prune_unreachable),
            "stance_tolerance",
            "is null, but reward=graph and prune_unreachable need it (the stance graph is built over the "
            "stances that keep their shape); with stance_tolerance=null set reward=euclidean "
            "prune_unreachable=false",
        )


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

    Goal distance (``reward``): ``graph`` measures it along the stones, on the map's stance graph
    (``reach.StanceGraph``: every stance that keeps the shape, every jump between them): the shortest jump
    sequence to the goal, each jump weighted by the mean 3-D length of its foot moves plus ``jump_cost``;
    ``euclidean`` is eq. 2's straight line. With ``prune_unreachable`` the stance graph also gives each
    stance's fewest jumps to the goal: successors from which the goal is beyond the horizon are pruned (the
    horizon: ``max_jumps``, and at most ``max_extra_jumps`` more than the fewest from the start), and a map
    whose goal no plan reaches is reported by :meth:`SteppingStonesTask.unreachable_reason`.

    Reward: a non-terminal state scores sigma(1 - D / D_max) with sigma(x) = sigmoid(5 (x - 1)): with
    ``reward: euclidean`` eq. 2 without W (D the mean over feet of |c - g|, D_max the largest distance
    between available stones); with ``graph`` D the graph distance and D_max the start's (``graph_scale:
    start``) or the map's largest (``map``). A terminal state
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
        reward: "graph" (goal distance along the stones) or "euclidean" (eq. 2), for ranking and reward.
        prune_unreachable: prune stances beyond the horizon, report maps whose goal no plan reaches.
        jump_cost: m added to each jump's length in the graph distance (fewer jumps rank first).
        twist_cost: weight of a jump's twist in the graph distance (``reach.jump_weights``).
        max_extra_jumps: plans at most this many jumps longer than the fewest from the start (None: up to
            ``max_jumps``); 0 (default) searches the plans of fewest jumps only, which execute best.
        graph_scale: D_max of the graph reward, "start" or "map".
        gate: "enforce": a plan goes to the checker only if the whole-plan centroidal ADMM converges on it
            and every stance foot stays within ``gate_leg_reach`` of its hip (``checkers/centroidal.py``
            on the checker's gait); "audit": both judge every plan and the checker decides (to measure
            their agreement); "off".
        gate_leg_reach: m, the gate's hip-to-foot limit (None: the ADMM alone).
        gate_budget: gate rejections per map that do not count against the searcher's budget of checks
            (None: none counts; the searcher's other limits end the search).
        gate_leg_clearance: m, the least clearance between a stance leg and another stone that the gate
            allows (None: not checked; ``CentroidalCheck.leg_clearance``).
        gate_fallback: after this many gate rejections on a map, the plans the gate rejects go to the
            checker too (None: never).
        prune_failed: after a plan fails in physics at stance j (the stance it stood on or flew to), the
            plans that share its stances through j + prune_failed are pruned (None: off).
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
            "reward": cfg.reward,
            "prune_unreachable": cfg.prune_unreachable,
            "jump_cost": cfg.jump_cost,
            "twist_cost": cfg.twist_cost,
            "max_extra_jumps": cfg.max_extra_jumps,
            "graph_scale": cfg.graph_scale,
            "gate": cfg.gate,
            "gate_budget": cfg.gate_budget,
            "gate_fallback": cfg.gate_fallback,
            "prune_failed": cfg.prune_failed,
        }
        self.checker, self.robot = checker, robot
        self.gate_checker = _gate_checker(checker, robot, cfg) if cfg.gate != "off" else None

    def sample_task(self, rng: np.random.Generator, *, seed: int | None = None) -> SteppingStonesTask:
        """Draw a terrain, its removed stones and a goal from ``rng``."""
        return self.task(generate_terrain(rng=rng, seed=seed, **self.terrain_params))

    def task(self, terrain: Terrain) -> SteppingStonesTask:
        """The search task on a given terrain (its own start and goal)."""
        return SteppingStonesTask(
            terrain=terrain,
            checker=self.checker,
            robot=self.robot,
            gate_checker=self.gate_checker,
            **self.search_params,
        )

    def load_task(self, path: str | os.PathLike) -> SteppingStonesTask:
        """The task on a terrain file or a plan file (see ``load_terrain``)."""
        return self.task(load_terrain(path))


def _gate_checker(checker: Any, robot: Any, cfg: SteppingStonesConfig) -> Any:
    """The gate in front of ``checker``: the whole-plan centroidal check with the legs' reach, on the
    checker's own gait (None where the checker has no gait, or is that centroidal check already)."""
    from contactplan.checkers.centroidal import CentroidalCheck

    gait = getattr(checker, "gait", None)
    if gait is None or isinstance(checker, CentroidalCheck):
        return None
    return CentroidalCheck(
        robot=robot, gait=gait, leg_reach=cfg.gate_leg_reach, leg_clearance=cfg.gate_leg_clearance
    )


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
