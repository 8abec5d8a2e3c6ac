"""The interface between a discrete contact problem and a searcher (MCTS or any plugin)."""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

State = Hashable
Action = Hashable


@dataclass
class Evaluation:
    """The dynamic check of one complete contact sequence.

    Attributes:
        reward: terminal reward in [-1, 1] backed up by the search (1 for a feasible plan).
        feasible: the solver's verdict; only a feasible evaluation ends the search.
        solution: solver output (forces, locations, residuals, ...), problem-specific.
        time_s: wall time of the check.
        checked: False when the problem decided without running the solver (e.g. a stepping-stone plan
            that does not reach the goal); such evaluations do not count against a search's budget.
    """

    reward: float
    feasible: bool
    solution: Any = None
    time_s: float = 0.0
    checked: bool = True


class SearchProblem(Protocol):
    """A finite-horizon discrete decision problem over contact choices.

    States and actions are hashable; a state is typically the contact sequence chosen so far.
    """

    def root(self) -> State: ...

    def actions(self, state: State) -> Sequence[Action]:
        """Legal actions after the problem's filters (transition rules, kinematic pruning)."""

    def step(self, state: State, action: Action) -> State: ...

    def is_terminal(self, state: State) -> bool:
        """True when the state is a complete contact sequence that the solver can check."""

    def shaped_reward(self, state: State) -> float:
        """Reward of a non-terminal state (eq. 2 of the paper); 0 where the problem has none."""

    def evaluate(self, state: State, solver: Any) -> Evaluation:
        """Dynamic feasibility of a terminal state with ``solver``."""


@dataclass
class SearchResult:
    """What a searcher returns for one task.

    Attributes:
        status: "found" (a feasible plan), or "no_plan" (a limit, or the tree exhausted: ``stopped_by``).
        state: the feasible terminal state, or the best one checked, or None.
        evaluation: the evaluation of ``state``.
        n_checks: distinct complete plans checked by the solver (the budget unit; evaluations with
            ``checked=False`` are not counted).
        n_iterations: search iterations (selection-expansion-rollout-backup).
        time_s: wall time of the search, checks included.
        stats: extra counters (tree size, time in checks, cache hits, ...).
        stopped_by: what ended the search: "found" (a feasible plan), the deterministic limit that bound
            ("budget": checks, "max_iterations", "max_draws", "node_limit": branch-and-bound nodes), the
            wall clock ("time_limit"), "exhausted" (every plan was checked, or the solver proved that none
            is feasible), or the solver's own word ("crashed (...)", "error (...)"); "" from a searcher that
            does not say.
        trace: the tree and the checks, when the searcher was asked to keep them (else None).
    """

    status: str
    state: State | None
    evaluation: Evaluation | None
    n_checks: int
    n_iterations: int
    time_s: float
    stats: dict[str, float] = field(default_factory=dict)
    stopped_by: str = ""
    trace: SearchTrace | None = None


@dataclass
class SearchTrace:
    """What a search saw, kept when asked (``keep_trace``): the data a learned guide is trained on.

    Attributes:
        root: the root of the search tree (a searcher's node type: ``state``, ``visits``, ``q`` and
            ``children`` by action).
        checks: every complete state the solver checked, with its evaluation (feasible, reward).
    """

    root: Any
    checks: dict[State, Evaluation] = field(default_factory=dict)


class Searcher(Protocol):
    """A search over a :class:`SearchProblem`; built once, run once per task."""

    def search(self, problem: SearchProblem, solver: Any, *, rng: Any) -> SearchResult:
        """Search ``problem``, checking complete sequences with ``solver``; ``rng`` is a numpy Generator."""
