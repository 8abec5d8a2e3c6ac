"""Every registered problem draws tasks that follow the SearchProblem protocol; every solver checks the
sequences of the problems it declares, deterministically, and reports what the search needs."""

from __future__ import annotations

import numpy as np
import pytest
from component_options import build_problem, composed_option

from contactplan import plugins
from contactplan.problems.base import Evaluation
from contactplan.registry import PROBLEMS, SOLVERS

plugins.load_all()


def _random_terminal(task, rng):
    state = task.root()
    while not task.is_terminal(state):
        actions = task.actions(state)
        assert actions, f"dead end at {state}"
        state = task.step(state, actions[int(rng.integers(len(actions)))])
    return state


@pytest.mark.parametrize("name", PROBLEMS.names())
def test_problem_draws_tasks_that_follow_the_protocol(name: str):
    problem = build_problem(name)
    rng = np.random.default_rng(0)
    task = problem.sample_task(rng)
    root = task.root()
    assert not task.is_terminal(root) and len(task.actions(root)) > 0
    child = task.step(root, task.actions(root)[0])
    assert child != root and hash(child) is not None
    assert isinstance(task.shaped_reward(child), float)
    other = problem.sample_task(np.random.default_rng(1))
    assert other is not task


@pytest.mark.parametrize("name", SOLVERS.names())
def test_solver_checks_sequences_of_its_problems(name: str):
    solver = SOLVERS.build(composed_option("solver", name))
    assert getattr(solver, "problems", ()), f"solver '{name}' declares no problems it solves"
    for problem_name in solver.problems:
        problem = build_problem(problem_name)
        rng = np.random.default_rng(3)
        task = problem.sample_task(rng)
        for _ in range(5):
            state = _random_terminal(task, rng)
            ev = task.evaluate(state, solver)
            again = task.evaluate(state, solver)
            assert isinstance(ev, Evaluation) and isinstance(ev.feasible, bool)
            assert -1.0 <= ev.reward <= 1.0 and ev.time_s >= 0
            assert (ev.reward, ev.feasible) == (again.reward, again.feasible)  # same sequence, same verdict
            assert ev.feasible == (ev.reward == 1.0)
