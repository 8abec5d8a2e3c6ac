"""Random-shooting baseline searcher: random legal complete contact sequences, each checked once."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from contactplan.problems.base import Evaluation, SearchProblem, SearchResult, State
from contactplan.registry import SEARCHERS


@SEARCHERS.register("random_shooting")
class RandomShooting:
    """Draw random legal complete sequences until one is feasible or a budget runs out.

    Each draw starts at ``problem.root()`` and follows uniformly random ``problem.actions(state)`` with
    ``problem.step`` until ``problem.is_terminal``; a state with no actions is a dead end and the draw
    restarts from the root. Each distinct terminal state is checked once with ``problem.evaluate``;
    repeats are served from a cache and cost no budget.

    Args:
        budget: most distinct complete sequences checked by the solver (>= 1).
        time_limit_s: wall-clock limit of one search in s, checks included (> 0).
        max_draws: most sequences drawn, dead ends and repeats included (>= 1).
        model: the learned guidance every searcher is given; random shooting draws without it.
    """

    def __init__(
        self,
        *,
        budget: int = 100,
        time_limit_s: float = 60.0,
        max_draws: int = 10000,
        model: Any = None,
    ) -> None:
        if int(budget) != budget or budget < 1:
            raise ValueError(f"searcher.budget must be an integer >= 1, got {budget!r}")
        if not time_limit_s > 0:
            raise ValueError(f"searcher.time_limit_s must be > 0, got {time_limit_s!r}")
        if int(max_draws) != max_draws or max_draws < 1:
            raise ValueError(f"searcher.max_draws must be an integer >= 1, got {max_draws!r}")
        self.budget = int(budget)
        self.time_limit_s = float(time_limit_s)
        self.max_draws = int(max_draws)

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
        stop = "max_draws"
        while draws < self.max_draws:
            if n_checks >= self.budget:
                stop = "budget"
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
                "stopped_by_" + stop: 1.0,
            },
        )
