"""MIQP baseline: McCormick envelopes, true errors of its plan files, fixed contacts, node and time limits."""

import importlib.util
import time

import numpy as np
import pytest

from contactplan.config import ConfigError
from contactplan.plans import check_manipulation_plan, manipulation_residuals
from contactplan.problems.cube.modes import FREE
from contactplan.problems.cube.problem import CubeProblem, plan_json
from contactplan.searchers.direct import DirectSearch
from contactplan.solvers.miqp import MIQP, MIQPConfig, mccormick_envelope
from contactplan.solvers.object_admm import ObjectADMM

FORCE_TOL, TORQUE_TOL = 0.005, 5e-4
X_EDGES, Y_EDGES = np.linspace(-0.05, 0.05, 5), np.linspace(-10.0, 10.0, 3)


def _static_task():
    """An S primitive of zero length: the box rests for T = 10 steps (the ground alone can hold it)."""
    problem = CubeProblem(primitives=["S"], primitive_ranges={"S": {"dy": [0.0, 0.0]}})
    return problem.sample_task(np.random.default_rng(0), seed=0)


def _slide_task():
    return CubeProblem(primitives=["S"]).sample_task(np.random.default_rng(0), seed=0)


def _plan_file(task, sol, status):
    return plan_json(task, sol, planner="direct+miqp", solve_time_s=1.0, feasible=status == "found")


def test_mccormick_envelope_contains_the_product_and_is_tight_at_cell_corners():
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-0.05, 0.05, 500), rng.uniform(-10.0, 10.0, 500)
    low, high = mccormick_envelope(x, y, X_EDGES, Y_EDGES)
    assert np.all(low <= x * y + 1e-12) and np.all(x * y <= high + 1e-12)
    cx, cy = np.meshgrid(X_EDGES, Y_EDGES)
    low, high = mccormick_envelope(cx.ravel(), cy.ravel(), X_EDGES, Y_EDGES)
    assert np.allclose(low, cx.ravel() * cy.ravel()) and np.allclose(high, cx.ravel() * cy.ravel())
    # a relaxation, not the product: at a cell centre the envelope is dx·dy/2 wide
    low, high = mccormick_envelope(np.array([0.0125]), np.array([5.0]), X_EDGES, Y_EDGES)
    assert np.isclose(high[0] - low[0], 0.025 * 10.0 / 2)


def test_plan_on_a_slide_reports_the_true_errors_of_its_plan_file_and_keeps_the_rules():
    task = _slide_task()
    solver = MIQP()  # first feasible solution, as in the paper
    result = solver.plan(task)
    assert result.evaluation is not None and result.state is not None
    sol = result.evaluation.solution
    assert sol.status == "solution"
    # the MIQP enforced Euler on its relaxed torque ...
    assert np.max(sol.relaxed_torque_residual) <= 1e-5
    # ... but reports the true residuals of its f and r, the plan file's own
    plan = _plan_file(task, sol, result.status)
    ef, et = manipulation_residuals(plan)
    assert np.allclose(ef, sol.force_residual, atol=1e-9) and np.allclose(et, sol.torque_residual, atol=1e-9)
    assert plan["reported"]["force_error"] == pytest.approx(ef.mean(), abs=1e-9)
    assert result.status == ("found" if sol.converged else "no_plan")
    # its first solution is what ended the solve (the paper's setting)
    assert result.stopped_by == ("found" if sol.converged else "first_solution")
    assert sol.converged == bool(ef.max() <= FORCE_TOL and et.max() <= TORQUE_TOL)
    violations = check_manipulation_plan(plan, force_tol=FORCE_TOL, torque_tol=TORQUE_TOL)
    assert all("[force residual]" in v or "[torque residual]" in v for v in violations), violations
    # the chosen modes obey the search's transition rules (no robot: every surface is reachable)
    state = ()
    for mode in result.state:
        assert mode in task.actions(state)
        state = task.step(state, mode)
    stats = result.stats
    assert stats["n_binaries"] > 0 and stats["n_constraints"] > stats["n_variables"] > stats["n_binaries"]
    assert result.time_s >= stats["build_s"] + stats["solve_s"] > 0


def test_plan_finds_a_feasible_plan_that_passes_the_independent_check():
    task = _static_task()
    result = MIQP(first_feasible=False, time_limit_s=30.0).plan(task)
    assert result.status == "found"
    sol = result.evaluation.solution
    assert sol.force_residual.max() <= FORCE_TOL and sol.torque_residual.max() <= TORQUE_TOL
    plan = _plan_file(task, sol, result.status)
    assert check_manipulation_plan(plan, force_tol=FORCE_TOL, torque_tol=TORQUE_TOL) == []
    ef, et = manipulation_residuals(plan)
    assert np.allclose(ef, sol.force_residual, atol=1e-9) and np.allclose(et, sol.torque_residual, atol=1e-9)


def test_fixed_contacts_agree_with_the_admm():
    task = _static_task()
    admm, miqp = ObjectADMM(), MIQP(first_feasible=False)
    free = task.step_surfaces(((FREE, FREE),) * task.n_segments)
    assert admm.solve(task.dynamics, free).converged
    sol = miqp.solve(task.dynamics, free)
    assert sol.converged and np.array_equal(sol.surfaces, free)
    # through the search interface, with the same verdict twice
    ev = task.evaluate(((FREE, FREE),) * task.n_segments, miqp)
    assert ev.feasible and ev.reward == 1.0
    # a lift with no finger is impossible for both
    lift = CubeProblem(primitives=["L"]).sample_task(np.random.default_rng(2))
    none = lift.step_surfaces(((FREE, FREE),) * lift.n_segments)
    assert not admm.solve(lift.dynamics, none).converged
    sol = miqp.solve(lift.dynamics, none)
    assert not sol.converged and sol.force_residual.max() > 1.0
    ev = lift.evaluate(((FREE, FREE),) * lift.n_segments, miqp)
    assert not ev.feasible and 0.0 <= ev.reward < 1.0


def test_a_time_limit_too_short_is_no_plan_with_its_time():
    task = _slide_task()
    result = MIQP().plan(task, time_limit_s=0.01)
    assert result.status == "no_plan" and result.evaluation is None and result.state is None
    assert result.stopped_by == "time_limit"
    assert 0.0 < result.time_s < 5.0 and result.stats["build_s"] > 0
    # a limit that the build fits in but the branch and bound does not
    solver = MIQP()
    sol = solver.solve_model(solver.build(task), time_limit_s=0.05)
    assert sol.status == "time_limit" and sol.stopped_by == "time_limit"
    assert not sol.converged and sol.stats["solve_s"] < 2.0


def _no_root_solution() -> dict:
    """SCIP parameters under which the root finds no solution of the slide quickly: no primal heuristics,
    no presolve, no root cuts (so that a node limit of a few nodes binds, in well under a second)."""
    import pyscipopt

    params = {
        k: -1 for k in pyscipopt.Model().getParams() if k.startswith("heuristics/") and k.endswith("/freq")
    }
    params.update({"presolving/maxrounds": 0, "separating/maxroundsroot": 0})
    return params


def test_a_node_limit_ends_the_solve_and_says_so_the_same_way_twice():
    task = _slide_task()
    solver = MIQP(node_limit=2, scip_params=_no_root_solution(), time_limit_s=600.0)
    runs = [DirectSearch().search(task, solver, rng=np.random.default_rng(0)) for _ in range(2)]
    for result in runs:
        assert result.status == "no_plan" and result.evaluation is None and result.state is None
        assert result.stopped_by == "node_limit" and result.n_iterations == 2
    assert runs[0].stats["nodes"] == runs[1].stats["nodes"] == 2


def test_direct_search_hands_the_task_to_the_solver():
    task = _slide_task()
    direct = DirectSearch(time_limit_s=0.01)
    result = direct.search(task, MIQP(), rng=np.random.default_rng(0))
    assert result.status == "no_plan" and result.time_s > 0 and result.stopped_by == "time_limit"
    with pytest.raises(ValueError, match="searcher 'direct' needs a solver that plans contacts"):
        direct.search(task, ObjectADMM(), rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="model"):
        DirectSearch(model=object())
    with pytest.raises(ConfigError, match="^time_limit_s "):
        DirectSearch(time_limit_s=0.0)


def test_a_plan_judged_at_lifted_bounds_records_them_and_checks_valid_through_the_cli(tmp_path, capsys):
    # Table 1 judges the MIQP's plans at 1000 N / 1000 N·m (conf/experiment/table1.yaml); the plan check
    # with no options must judge the plan file by the same bounds and say so.
    from contactplan.jobs.manipulation import Components, plan_task
    from contactplan.plans.__main__ import main

    comp = Components(None, DirectSearch(), MIQP(force_tol=1000.0, torque_tol=1000.0), planner="direct+miqp")
    path = tmp_path / "plan.json"
    row = plan_task(
        _slide_task(), comp, np.random.default_rng(0), force_tol=1000.0, torque_tol=1000.0, plan_path=path
    )
    assert row["success"] and row["valid"]
    assert row["force_error"] > FORCE_TOL  # a plan the default bounds would reject
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "plan.json: OK" in out and "force_tol = 1000 N (plan), torque_tol = 1000 N·m (plan)" in out
    assert main(["check", str(path), f"--force-tol={FORCE_TOL}", f"--torque-tol={TORQUE_TOL}"]) == 1
    assert "INVALID" in capsys.readouterr().out


@pytest.mark.skipif(importlib.util.find_spec("gurobipy") is not None, reason="gurobipy is installed")
def test_gurobi_backend_without_gurobipy_is_a_clear_error():
    with pytest.raises(ConfigError, match="^backend .*gurobipy"):
        MIQP(backend="gurobi")


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"backend": "highs"}, "backend"),
        ({"big_m": 0.0}, "big_m"),
        ({"location_intervals": 0}, "location_intervals"),
        ({"cone_sides": 2}, "cone_sides"),
        ({"time_limit_s": -1.0}, "time_limit_s"),
        ({"node_limit": 0}, "node_limit"),
        ({"node_limit": 2.5}, "node_limit"),
        ({"threads": True}, "threads"),
    ],
)
def test_bad_values_are_refused_naming_the_bare_key(kwargs, key):
    with pytest.raises(ConfigError, match=f"^{key} ") as err:
        MIQP(**kwargs)
    assert err.value.key == key
    with pytest.raises(ConfigError, match=f"^{key} "):
        MIQPConfig(**kwargs)


def test_a_backend_that_crashes_natively_is_a_status_not_a_dead_process():
    import os

    from contactplan.solvers.miqp import _isolated

    x, status, nodes, objective, stopped_by = _isolated(lambda model, limit: os._exit(3), None, 1.0)
    assert x is None and status == stopped_by == "crashed (3)" and nodes == 0 and np.isnan(objective)
    ok = (np.ones(2), "solution", 5, 1.0, "first_solution")
    x, status, _, _, stopped_by = _isolated(lambda model, limit: ok, None, 1.0)
    assert status == "solution" and stopped_by == "first_solution" and x.tolist() == [1.0, 1.0]
    # A child that hangs after a native abort is killed once the limit and the grace period have passed.
    x, status, _, _, _ = _isolated(lambda model, limit: time.sleep(60), None, 0.1, grace_s=0.2)
    assert x is None and status.startswith("crashed")
