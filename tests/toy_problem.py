"""A tiny SearchProblem for searcher tests: choose n bits; only the target sequence is feasible."""

from __future__ import annotations

from contactplan.problems.base import Evaluation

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
