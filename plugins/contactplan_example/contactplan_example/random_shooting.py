"""Random-shooting baseline searcher: random legal complete contact sequences, each checked once."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from contactplan.config import configure, counts, positive
from contactplan.problems.base import Evaluation, SearchProblem, SearchResult, State
from contactplan.registry import SEARCHERS


@dataclass(frozen=True, kw_only=True)
class RandomShootingConfig:
    """Parameters of :class:`RandomShooting` (``searcher: random_shooting``).

    ``budget`` and ``max_draws`` are deterministic limits (the same seed gives the same plan on any
    machine); ``time_limit_s`` is the safety net.
    """

    name: str = "random_shooting"
    budget: int = 100  # most distinct complete sequences checked by the solver
    max_draws: int = 10000  # most sequences drawn (repeats and dead ends count)
    time_limit_s: float = 60.0  # s, wall clock of one search, checks included

    def __post_init__(self) -> None:
        counts(self, "budget", "max_draws")
        positive(self, "time_limit_s")


@SEARCHERS.register("random_shooting", config=RandomShootingConfig)
class RandomShooting:
    """Draw random legal complete sequences until one is feasible or a budget runs out.

    Each draw starts at ``problem.root()`` and follows uniformly random ``problem.actions(state)`` with
    ``problem.step`` until ``problem.is_terminal``; a state with no actions is a dead end and the draw
    restarts from the root. Each distinct terminal state is checked once with ``problem.evaluate``;
    repeats are served from a cache and cost no budget. ``SearchResult.stopped_by`` is "found", "budget",
    "max_draws" or "time_limit".

    Args:
        cfg: the parameters (or give them as keywords: ``RandomShooting(budget=50)``).
        model: the learned guidance every searcher is given; random shooting draws without it.
    """

    def __init__(self, cfg: RandomShootingConfig | None = None, *, model: Any = None, **params: Any) -> None:
        cfg = configure(RandomShootingConfig, cfg, params)
        self.cfg = cfg
        self.budget = cfg.budget
        self.time_limit_s = float(cfg.time_limit_s)
        self.max_draws = cfg.max_draws

    def _draw(self, problem: SearchProblem, rng: np.random.Generator) -> State | None:
        """One random walk from the root: a terminal state, or None at a dead end."""
        state = problem.root()
        while not problem.is_terminal(state):
            actions = problem.actions(state)
            if len(actions) == 0:
                return None
            state = problem.step(state, actions[int(rng.integers(len(actions)))])
        return state

    def search(self, problem: SearchProblem, solver: Any, *, rng: Any = None) -> SearchResult:
        """Search ``problem``; ``rng`` is a numpy Generator (a fresh one when None)."""
        rng = rng if rng is not None else np.random.default_rng()
        start = time.perf_counter()
        checked: dict[State, Evaluation] = {}
        best_state: State | None = None
        best: Evaluation | None = None
        draws = dead_ends = repeats = n_checks = 0
        check_time = 0.0
        while True:
            if n_checks >= self.budget:
                stop = "budget"
                break
            if draws >= self.max_draws:
                stop = "max_draws"
                break
            if time.perf_counter() - start >= self.time_limit_s:
                stop = "time_limit"
                break
            draws += 1
            state = self._draw(problem, rng)
            if state is None:
                dead_ends += 1
                continue
            if state in checked:
                repeats += 1
                continue
            t = time.perf_counter()
            evaluation = problem.evaluate(state, solver)
            check_time += time.perf_counter() - t
            checked[state] = evaluation
            n_checks += evaluation.checked  # decisions made without the solver do not use the budget
            if best is None or (evaluation.feasible, evaluation.reward) > (best.feasible, best.reward):
                best_state, best = state, evaluation
            if evaluation.feasible:
                stop = "found"
                break
        found = best is not None and best.feasible
        return SearchResult(
            status="found" if found else "no_plan",
            state=best_state,
            evaluation=best,
            n_checks=n_checks,
            n_iterations=draws,
            time_s=time.perf_counter() - start,
            stats={
                "dead_ends": float(dead_ends),
                "cache_hits": float(repeats),
                "check_time_s": check_time,
            },
            stopped_by=stop,
        )
