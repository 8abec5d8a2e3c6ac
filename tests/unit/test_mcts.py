"""MCTS on the toy problem: it finds the known plan within budget, never re-checks, says which limit
ended it, and a search that ends on a count is the same search every time."""

import numpy as np
import pytest
from toy_problem import ToyBits

from contactplan.config import ConfigError
from contactplan.searchers.mcts import MCTS, MCTSConfig


@pytest.mark.parametrize(("selection", "backup"), [("ucb", "mean"), ("puct", "mean"), ("ucb", "max")])
def test_finds_the_only_feasible_sequence(selection, backup):
    problem = ToyBits(n=6, target=(1, 0, 1, 1, 0, 0))
    result = MCTS(budget=64, selection=selection, exploration=0.5, backup=backup).search(
        problem, None, rng=np.random.default_rng(0)
    )
    assert result.status == "found" and result.state == (1, 0, 1, 1, 0, 0)
    assert result.stopped_by == "found"
    assert len(problem.checks) == len(set(problem.checks)) == result.n_checks


def test_budget_counts_distinct_checks_and_ends_in_no_plan():
    problem = ToyBits(n=5, target=None)
    result = MCTS(budget=7).search(problem, None, rng=np.random.default_rng(0))
    assert result.status == "no_plan" and result.n_checks == 7 == len(set(problem.checks))
    assert result.stopped_by == "budget"


def test_exhausted_tree_stops_without_a_plan():
    problem = ToyBits(n=3, target=None)
    result = MCTS(budget=100).search(problem, None, rng=np.random.default_rng(0))
    assert result.status == "no_plan" and result.n_checks == 8  # all 2^3 sequences, once each
    assert result.stopped_by == "exhausted"


def test_a_search_that_ends_on_its_iteration_limit_says_so():
    problem = ToyBits(n=12, target=None)
    result = MCTS(budget=10_000, max_iterations=25).search(problem, None, rng=np.random.default_rng(0))
    assert result.status == "no_plan" and result.stopped_by == "max_iterations"
    assert result.n_iterations == 25 and result.n_checks <= 25
    assert result.state in problem.checks  # the best plan checked


def test_the_wall_clock_ends_a_search_and_says_so():
    result = MCTS(budget=10_000, time_limit_s=1e-9).search(
        ToyBits(n=12, target=None), None, rng=np.random.default_rng(0)
    )
    assert result.stopped_by == "time_limit" and result.status == "no_plan"


def test_a_search_bound_by_a_count_is_the_same_twice():
    # a generous wall clock: the iteration limit ends both runs, so they are the same search
    runs = []
    for _ in range(2):
        problem = ToyBits(n=10, target=(1,) * 10)
        search = MCTS(budget=10_000, max_iterations=40, time_limit_s=600.0, exploration=0.3)
        runs.append((search.search(problem, None, rng=np.random.default_rng(3)), problem.checks))
    (a, checks_a), (b, checks_b) = runs
    assert a.stopped_by == b.stopped_by == "max_iterations"
    assert (a.status, a.state, a.n_checks, a.n_iterations) == (b.status, b.state, b.n_checks, b.n_iterations)
    assert checks_a == checks_b


def test_a_plan_found_on_the_last_check_of_the_budget_is_found():
    on_the_last = 0
    for seed in range(8):
        result = MCTS(budget=2).search(ToyBits(n=1, target=(1,)), None, rng=np.random.default_rng(seed))
        assert result.status == "found" and result.stopped_by == "found"
        on_the_last += result.n_checks == 2
    assert on_the_last > 0, "no seed found the plan on the last check: the test shows nothing"


def test_guided_search_beats_a_budget_that_random_draws_rarely_meet():
    # the reward counts matching bits, so UCB climbs to the target faster than the 2^10 blind draws
    problem = ToyBits(n=10, target=(1,) * 10)
    result = MCTS(budget=300, exploration=0.3).search(problem, None, rng=np.random.default_rng(0))
    assert result.status == "found"


@pytest.mark.parametrize(
    "key, value",
    [
        ("budget", 0),
        ("budget", 2.5),
        ("max_iterations", 0),
        ("selection", "greedy"),
        ("unvisited", "first"),
        ("time_limit_s", 0.0),
        ("backup", "median"),
        ("exploration", -0.1),
        ("rollout_depth", -1),
    ],
)
def test_bad_parameters_are_refused_naming_the_bare_key(key, value):
    with pytest.raises(ConfigError, match=f"^{key} ") as err:
        MCTS(**{key: value})
    assert err.value.key == key
    with pytest.raises(ConfigError, match=f"^{key} "):
        MCTSConfig(**{key: value})


def test_config_or_keywords_not_both():
    cfg = MCTSConfig(budget=7)
    assert MCTS(cfg).budget == 7 and MCTS(budget=7).cfg == cfg
    with pytest.raises(TypeError, match="not both"):
        MCTS(cfg, budget=8)


class _OracleModel:
    """A stand-in for learned guidance: puts the prior on the target bit and values states by agreement."""

    def __init__(self, target):
        self.target = target
        self.calls = 0

    def predict(self, problem, state, actions):
        self.calls += 1
        want = self.target[len(state)]
        priors = [0.98 if a == want else 0.02 / (len(actions) - 1) for a in actions]
        value = sum(a == b for a, b in zip(state, self.target, strict=False)) / len(self.target)
        return priors, value


def test_puct_follows_the_model_prior_to_the_plan_in_one_check():
    target = (0, 1, 1, 0, 1, 0, 0, 1)
    problem = ToyBits(n=8, target=target)
    model = _OracleModel(target)
    result = MCTS(budget=50, selection="puct", exploration=1.0, rollout_depth=0, model=model).search(
        problem, None, rng=np.random.default_rng(0)
    )
    assert result.status == "found" and result.n_checks == 1 and model.calls >= len(target)


def test_without_a_model_the_same_search_needs_more_checks():
    target = (0, 1, 1, 0, 1, 0, 0, 1)
    problem = ToyBits(n=8, target=target)
    result = MCTS(budget=255, selection="puct", exploration=1.0).search(
        problem, None, rng=np.random.default_rng(0)
    )
    assert result.status == "found" and result.n_checks > 1


class _UncheckedZeros(ToyBits):
    """Sequences that start with 0 are decided without the solver (``checked=False``), like stepping-stone
    plans that do not reach the goal."""

    def evaluate(self, state, solver):
        ev = super().evaluate(state, solver)
        ev.checked = state[0] == 1
        return ev


def test_decisions_without_the_solver_do_not_use_the_budget():
    unchecked_seen = 0
    for seed in range(10):
        problem = _UncheckedZeros(n=3, target=None)
        result = MCTS(budget=1).search(problem, None, rng=np.random.default_rng(seed))
        # The search goes on past unchecked decisions and stops at its first real check.
        assert result.status == "no_plan" and result.n_checks == 1
        assert problem.checks[-1][0] == 1 and all(s[0] == 0 for s in problem.checks[:-1])
        unchecked_seen += len(problem.checks) - 1
    assert unchecked_seen > 0, "no seed made an unchecked decision: the test shows nothing"


def test_collection_searches_on_after_the_first_plan_and_keeps_its_trace():
    """stop_at_first=False checks until the budget (Appendix B's search data); the trace holds the tree
    (visits add up to the iterations) and every check."""
    problem = ToyBits(n=4, target=(1, 0, 1, 1))
    first = MCTS(budget=16, max_iterations=10_000).search(problem, None, rng=np.random.default_rng(0))
    assert first.status == "found" and first.trace is None
    problem = ToyBits(n=4, target=(1, 0, 1, 1))
    mcts = MCTS(budget=16, max_iterations=10_000, stop_at_first=False, keep_trace=True)
    result = mcts.search(problem, None, rng=np.random.default_rng(0))
    assert result.status == "found" and result.state == (1, 0, 1, 1)
    assert result.stopped_by == "exhausted" and result.n_checks == 16 > first.n_checks
    assert set(result.trace.checks) == set(problem.checks) and len(result.trace.checks) == 16
    root = result.trace.root
    assert 0 < root.visits <= result.n_iterations  # an iteration on an exhausted branch backs up nothing
    assert sum(c.visits for c in root.children.values()) == root.visits  # every backup passes a child
