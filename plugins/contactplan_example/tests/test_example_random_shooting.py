"""Tests of the random_shooting searcher on a tiny in-test problem."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from contactplan.config import ConfigError
from contactplan.problems.base import Evaluation
from contactplan_example.random_shooting import RandomShooting, RandomShootingConfig


class BitsProblem:
    """Choose ``n`` bits one at a time; only ``target`` is feasible. Prefixes in ``dead`` have no actions."""

    def __init__(self, n: int = 3, target: tuple[int, ...] | None = (1, 0, 1), dead: set | None = None):
        self.n, self.target, self.dead = n, target, dead or set()
        self.checks: list[tuple[int, ...]] = []

    def root(self):
        return ()

    def actions(self, state):
        if len(state) >= self.n or state in self.dead:
            return ()
        return (0, 1)

    def step(self, state, action):
        return (*state, action)

    def is_terminal(self, state):
        return len(state) == self.n

    def shaped_reward(self, state):
        return 0.0

    def evaluate(self, state, solver):
        self.checks.append(state)
        matches = 0 if self.target is None else sum(a == b for a, b in zip(state, self.target, strict=True))
        return Evaluation(reward=2.0 * matches / self.n - 1.0, feasible=state == self.target)


def test_finds_the_only_feasible_sequence():
    problem = BitsProblem()
    result = RandomShooting(budget=100).search(problem, None, rng=np.random.default_rng(0))
    assert result.status == "found"
    assert result.state == (1, 0, 1)
    assert result.evaluation.feasible
    assert result.n_checks == len(problem.checks) <= 8
    assert problem.checks[-1] == (1, 0, 1)
    assert result.stopped_by == "found"


def test_respects_budget_and_returns_best():
    problem = BitsProblem(n=6, target=None)  # nothing is feasible
    result = RandomShooting(budget=5).search(problem, None, rng=np.random.default_rng(1))
    assert result.status == "no_plan"
    assert result.n_checks == 5 == len(problem.checks)
    assert result.stopped_by == "budget"
    assert result.state in problem.checks
    assert result.evaluation is not None and not result.evaluation.feasible


def test_never_checks_a_sequence_twice():
    problem = BitsProblem(n=3, target=None)  # 8 sequences, none feasible
    result = RandomShooting(budget=100, max_draws=500).search(problem, None, rng=np.random.default_rng(2))
    assert result.status == "no_plan"
    assert len(problem.checks) == len(set(problem.checks)) == result.n_checks == 8
    assert result.n_iterations == 500
    assert result.stats["cache_hits"] == 500 - 8
    assert result.stopped_by == "max_draws"


def test_dead_ends_restart_from_the_root():
    problem = BitsProblem(n=3, target=(1, 1, 0), dead={(0,)})  # every walk through 0 dies
    result = RandomShooting(budget=100).search(problem, None, rng=np.random.default_rng(3))
    assert result.status == "found" and result.state == (1, 1, 0)
    assert all(s[0] == 1 for s in problem.checks)


def test_max_draws_stops_a_search_of_dead_ends():
    problem = BitsProblem(n=3, dead={()})  # the root itself has no actions
    result = RandomShooting(max_draws=20).search(problem, None, rng=np.random.default_rng(4))
    assert result.status == "no_plan" and result.state is None and result.evaluation is None
    assert result.n_checks == 0 and result.n_iterations == 20 and result.stats["dead_ends"] == 20
    assert result.stopped_by == "max_draws"


def test_the_wall_clock_ends_a_search_and_says_so():
    result = RandomShooting(time_limit_s=1e-9).search(BitsProblem(n=8), None, rng=np.random.default_rng(0))
    assert result.stopped_by == "time_limit" and result.status == "no_plan"


def test_same_seed_same_result():
    # the budget ends both runs well within a generous wall clock: the same search
    runs = [
        RandomShooting(budget=3, time_limit_s=600.0).search(
            BitsProblem(n=8, target=None), None, rng=np.random.default_rng(7)
        )
        for _ in range(2)
    ]
    assert runs[0].state == runs[1].state and runs[0].n_iterations == runs[1].n_iterations
    assert runs[0].stopped_by == runs[1].stopped_by == "budget"


@pytest.mark.parametrize(
    "kwargs",
    [{"budget": 0}, {"budget": -3}, {"budget": 2.5}, {"max_draws": 0}, {"time_limit_s": 0.0}],
)
def test_bad_values_name_the_bare_key(kwargs):
    (key,) = kwargs
    with pytest.raises(ConfigError, match=f"^{key} ") as err:
        RandomShooting(**kwargs)
    assert err.value.key == key
    with pytest.raises(ConfigError, match=f"^{key} "):
        RandomShootingConfig(**kwargs)


def test_accepts_runtime_deps():
    assert RandomShooting(budget=2, model=None).budget == 2
    assert RandomShooting(RandomShootingConfig(budget=2), model=None).budget == 2


def test_the_method_file_pairs_random_shooting_with_the_object_admm():
    conf = Path(__file__).resolve().parents[1] / "contactplan_example" / "conf"
    method = OmegaConf.load(conf / "method" / "random_shooting.yaml")
    assert method.label == "random shooting"
    assert {"/searcher@searcher": "random_shooting"} in method.defaults
    assert {"/solver@solver": "object_admm"} in method.defaults
    searcher = OmegaConf.load(conf / "searcher" / "random_shooting.yaml")
    assert searcher.name == "random_shooting"
    assert "/schema/searcher/random_shooting@_here_" in searcher.defaults
