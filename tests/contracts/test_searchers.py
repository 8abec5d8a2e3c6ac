"""Every registered searcher builds from its YAML and solves the toy problem without double checks.

The solver given is a toy planner: tree searchers pass it to the problem (which ignores it), searchers
that leave the discrete choice to the solver (``direct``) call its ``plan``."""

from __future__ import annotations

import numpy as np
import pytest
from component_options import composed_option
from toy_problem import ToyBits, ToyPlanner

from contactplan import plugins
from contactplan.problems.base import SearchResult
from contactplan.registry import SEARCHERS

plugins.load_all()
# A searcher that plans for named problems only (``problems``: e.g. the locomotion policy, which encodes
# stepping-stone states) has its own tests; the others solve any search problem, the toy one here.
NAMES = [name for name in SEARCHERS.names() if getattr(SEARCHERS.get(name), "problems", None) is None]
# SearchResult.stopped_by words that a search on the toy problem may end with
STOPS = {"found", "exhausted", "budget", "max_iterations", "max_draws", "time_limit"}


def build(name: str):
    return SEARCHERS.build(composed_option("searcher", name), model=None)


@pytest.mark.parametrize("name", NAMES)
def test_finds_the_only_feasible_sequence(name: str):
    problem = ToyBits(n=3, target=(1, 0, 1))
    result = build(name).search(problem, ToyPlanner(), rng=np.random.default_rng(0))
    assert isinstance(result, SearchResult)
    assert result.status == "found"
    assert result.state == (1, 0, 1)
    assert result.evaluation is not None and result.evaluation.feasible
    assert result.n_checks == len(set(problem.checks)) <= 8
    assert len(problem.checks) == len(set(problem.checks)), "a sequence was checked twice"
    assert result.time_s >= 0 and result.n_iterations >= 1
    assert result.stopped_by == "found"


@pytest.mark.parametrize("name", NAMES)
def test_no_feasible_sequence_is_a_result_not_a_crash(name: str):
    problem = ToyBits(n=3, target=None)
    result = build(name).search(problem, ToyPlanner(), rng=np.random.default_rng(1))
    assert result.status == "no_plan"
    assert result.evaluation is None or not result.evaluation.feasible
    assert len(problem.checks) == len(set(problem.checks)) == result.n_checks <= 8
    # the limit that ended it (a searcher may not know that it has seen every sequence)
    assert result.stopped_by in STOPS and result.stopped_by != "found"


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_result(name: str):
    a = build(name).search(ToyBits(n=4, target=(0, 1, 1, 0)), ToyPlanner(), rng=np.random.default_rng(5))
    b = build(name).search(ToyBits(n=4, target=(0, 1, 1, 0)), ToyPlanner(), rng=np.random.default_rng(5))
    assert (a.status, a.state, a.n_checks, a.n_iterations, a.stopped_by) == (
        b.status,
        b.state,
        b.n_checks,
        b.n_iterations,
        b.stopped_by,
    )
