"""MCTS on the toy problem and on small cube tasks: it finds the known plan within budget, never re-checks."""

import numpy as np
import pytest
from toy_problem import ToyBits

from contactplan.searchers.mcts import MCTS


@pytest.mark.parametrize("selection", ["ucb", "puct"])
def test_finds_the_only_feasible_sequence(selection):
    problem = ToyBits(n=6, target=(1, 0, 1, 1, 0, 0))
    result = MCTS(budget=64, selection=selection, exploration=0.5).search(
        problem, None, rng=np.random.default_rng(0)
    )
    assert result.status == "found" and result.state == (1, 0, 1, 1, 0, 0)
    assert len(problem.checks) == len(set(problem.checks)) == result.n_checks


def test_budget_counts_distinct_checks_and_ends_in_no_plan():
    problem = ToyBits(n=5, target=None)
    result = MCTS(budget=7).search(problem, None, rng=np.random.default_rng(0))
    assert result.status == "no_plan" and result.n_checks == 7 == len(set(problem.checks))


def test_exhausted_tree_stops_without_a_plan():
    problem = ToyBits(n=3, target=None)
    result = MCTS(budget=100).search(problem, None, rng=np.random.default_rng(0))
    assert result.status == "no_plan" and result.n_checks == 8  # all 2^3 sequences, once each


def test_guided_search_beats_a_budget_that_random_draws_rarely_meet():
    # the reward counts matching bits, so UCB climbs to the target faster than the 2^10 blind draws
    problem = ToyBits(n=10, target=(1,) * 10)
    result = MCTS(budget=300, exploration=0.3).search(problem, None, rng=np.random.default_rng(0))
    assert result.status == "found"


@pytest.mark.parametrize("key, value", [("budget", 0), ("selection", "greedy"), ("time_limit_s", 0.0)])
def test_bad_parameters_are_refused(key, value):
    with pytest.raises(ValueError, match=f"searcher.{key}"):
        MCTS(**{key: value})
