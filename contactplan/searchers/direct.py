"""No tree: the solver chooses the contacts itself (the MIQP baseline) and the searcher only times it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from contactplan.config import configure, require
from contactplan.problems.base import SearchProblem, SearchResult
from contactplan.registry import SEARCHERS


@dataclass(frozen=True, kw_only=True)
class DirectSearchConfig:
    """Parameters of :class:`DirectSearch` (``searcher: direct``; pair it with ``solver: miqp``).

    The solver's own limits decide when it stops (the MIQP: ``node_limit``, and ``time_limit_s`` as the
    safety net); this one only replaces the solver's wall clock.
    """

    name: str = "direct"
    time_limit_s: float | None = None  # s, model building and solving together; null: the solver's own

    def __post_init__(self) -> None:
        limit = self.time_limit_s
        require(limit is None or limit > 0, "time_limit_s", f"must be > 0 or null, got {limit!r}")


@SEARCHERS.register("direct", config=DirectSearchConfig)
class DirectSearch:
    """Hands the whole task to a solver that plans contacts itself, e.g. ``solver: miqp``.

    ``search`` calls ``solver.plan(problem, time_limit_s=time_limit_s)`` (None: the solver's own limit, e.g.
    ``solver.time_limit_s``) and returns its
    :class:`SearchResult` ("found", or "no_plan" for an infeasible model, a limit or a plan whose true
    residuals exceed the solver's tolerances), whose ``stopped_by`` is the solver's (e.g. "node_limit",
    "time_limit", "infeasible"). It draws nothing from ``rng``.
    """

    requires_planning_solver: ClassVar[bool] = True  # the solver must have ``plan(problem, time_limit_s=)``

    def __init__(self, cfg: DirectSearchConfig | None = None, *, model: Any = None, **params: Any) -> None:
        cfg = configure(DirectSearchConfig, cfg, params)
        if model is not None:
            raise ValueError("searcher 'direct' takes no model (model must be null): the solver plans alone")
        self.cfg = cfg
        self.time_limit_s = None if cfg.time_limit_s is None else float(cfg.time_limit_s)

    def search(self, problem: SearchProblem, solver: Any, *, rng: np.random.Generator) -> SearchResult:
        plan = getattr(solver, "plan", None)
        if not callable(plan):
            raise ValueError(
                "searcher 'direct' needs a solver that plans contacts itself, e.g. miqp; got "
                f"{type(solver).__name__}, which has no plan(problem, time_limit_s=...) method"
            )
        return plan(problem, time_limit_s=self.time_limit_s)
