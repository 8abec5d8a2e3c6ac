"""A tiny SearchProblem for searcher tests: choose n bits; only the target sequence is feasible."""

from __future__ import annotations

import time

from contactplan.problems.base import Evaluation, SearchResult

Bits = tuple[int, ...]


class ToyBits:
    """Choose ``n`` bits one at a time (actions 0 and 1); a complete sequence is terminal.

    The solver argument is ignored. ``evaluate`` records every call in ``checks`` so that tests can count
    distinct and repeated checks. The reward of a terminal state is ``2 * matching_bits / n - 1`` (1 for the
    target); ``target=None`` makes every sequence infeasible. Prefixes in ``dead`` have no actions.
    """

    def __init__(self, n: int = 3, target: Bits | None = (1, 0, 1), dead: frozenset[Bits] = frozenset()):
        self.n = n
        self.target = target
        self.dead = dead
        self.checks: list[Bits] = []

    def root(self) -> Bits:
        return ()

    def actions(self, state: Bits) -> tuple[int, ...]:
        if len(state) >= self.n or state in self.dead:
            return ()
        return (0, 1)

    def step(self, state: Bits, action: int) -> Bits:
        return (*state, action)

    def is_terminal(self, state: Bits) -> bool:
        return len(state) == self.n

    def shaped_reward(self, state: Bits) -> float:
        return 0.0

    def _matches(self, state: Bits) -> int:
        if self.target is None:
            return 0
        return sum(a == b for a, b in zip(state, self.target, strict=False))

    def evaluate(self, state: Bits, solver: object) -> Evaluation:
        assert self.is_terminal(state), f"evaluate() called on a non-terminal state {state}"
        self.checks.append(state)
        return Evaluation(reward=2.0 * self._matches(state) / self.n - 1.0, feasible=state == self.target)


class ToyPlanner:
    """A solver that plans contacts itself (like the MIQP): enumerates ToyBits sequences in order.

    Searchers that leave the discrete choice to the solver (``direct``) call ``plan``; the others pass it to
    ``problem.evaluate``, which ignores it.
    """

    def plan(self, problem: ToyBits, *, time_limit_s: float | None = None) -> SearchResult:
        t0 = time.perf_counter()
        frontier, best = [problem.root()], None
        while frontier:
            state = frontier.pop()
            if problem.is_terminal(state):
                ev = problem.evaluate(state, self)
                if best is None or ev.reward > best[1].reward:
                    best = (state, ev)
                if ev.feasible:
                    break
                continue
            frontier.extend(problem.step(state, a) for a in reversed(problem.actions(state)))
        found = best is not None and best[1].feasible
        return SearchResult(
            status="found" if found else "no_plan",
            state=best[0] if best else None,
            evaluation=best[1] if best else None,
            n_checks=len(set(problem.checks)),
            n_iterations=max(len(problem.checks), 1),
            time_s=time.perf_counter() - t0,
            stopped_by="found" if found else "exhausted",
        )
