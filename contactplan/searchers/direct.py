"""No tree: the solver chooses the contacts itself (the MIQP baseline) and the searcher only times it."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from contactplan.problems.base import SearchProblem, SearchResult
from contactplan.registry import SEARCHERS


@SEARCHERS.register("direct")
class DirectSearch:
    """Hands the whole task to a solver that plans contacts itself, e.g. ``solver: miqp``.

    ``search`` calls ``solver.plan(problem, time_limit_s=time_limit_s)`` (None: the solver's own limit, e.g.
    ``solver.time_limit_s``) and returns its
    :class:`SearchResult` ("found", or "no_plan" for an infeasible model, a time limit or a plan whose true
    residuals exceed the solver's tolerances). It draws nothing from ``rng``.
    """

    requires_planning_solver: ClassVar[bool] = True  # the solver must have ``plan(problem, time_limit_s=)``

    def __init__(self, *, time_limit_s: float | None = None, model: Any = None) -> None:
        if time_limit_s is not None and not time_limit_s > 0:
            raise ValueError(f"searcher.time_limit_s must be > 0 or null, got {time_limit_s}")
        if model is not None:
            raise ValueError("searcher 'direct' takes no model (model must be null): the solver plans alone")
        self.time_limit_s = None if time_limit_s is None else float(time_limit_s)

    def search(self, problem: SearchProblem, solver: Any, *, rng: np.random.Generator) -> SearchResult:
        plan = getattr(solver, "plan", None)
        if not callable(plan):
            raise ValueError(
                "searcher 'direct' needs a solver that plans contacts itself, e.g. miqp; got "
                f"{type(solver).__name__}, which has no plan(problem, time_limit_s=...) method"
            )
        return plan(problem, time_limit_s=self.time_limit_s)
