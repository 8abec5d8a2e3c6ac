"""The centroidal ADMM: the exact cone ∩ box projection, dynamics and friction of its solutions, warm starts,
and a whole-plan solution that passes the plan checker."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from contactplan.config import ConfigError, make_config
from contactplan.controllers.gait import JumpGait
from contactplan.plans import check_stepping_stones_plan, stepping_stones_plan
from contactplan.solvers.centroidal_admm import (
    CentroidalADMM,
    CentroidalADMMConfig,
    CentroidalProblem,
    plan_section,
    project_cone_box,
)

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "stepping_stones_plan_forward.json"
MASS = 2.98
G = 9.81
NOMINAL = np.array([[0.19, 0.147, 0.0], [0.19, -0.147, 0.0], [-0.19, 0.147, 0.0], [-0.19, -0.147, 0.0]])


def residuals(x, forces, contact, feet, dt, mass):
    """The schema's three residual norms per transition, written out independently of the solver."""
    out = []
    for k in range(forces.shape[0]):
        c, v, lm = x[k, :3], x[k, 3:6], x[k, 6:]
        c1, v1, lm1 = x[k + 1, :3], x[k + 1, 3:6], x[k + 1, 6:]
        total = np.zeros(3)
        moment = np.zeros(3)
        for n in range(4):
            if contact[k, n]:
                total += forces[k, n]
                moment += np.cross(feet[k, n] - c, forces[k, n])
        r_v = np.linalg.norm(v1 - v - dt * (total / mass + np.array([0.0, 0.0, -G])))
        r_c = np.linalg.norm(c1 - c - dt * v1)
        r_l = np.linalg.norm(lm1 - lm - dt * moment / mass)
        out.append((r_v, r_c, r_l))
    return np.array(out)


def assert_friction(sol, problem):
    f = sol.forces
    swing = ~problem.contact
    assert np.all(f[swing] == 0.0)
    st = f[problem.contact]
    fmax = problem.force_max
    assert np.all(st[:, 2] >= 0.0)
    assert np.all(np.linalg.norm(st[:, :2], axis=1) <= problem.mu * st[:, 2] * (1 + 1e-12) + 1e-12)
    assert np.all(np.abs(st) <= fmax * (1 + 1e-12))


def standing_problem(K=10, height=0.27):
    feet = np.broadcast_to(NOMINAL + [0, 0, 0.1], (K, 4, 3)).copy()
    x0 = np.zeros(9)
    x0[:3] = [0.0, 0.0, 0.1 + height]
    gait = JumpGait()
    return CentroidalProblem(
        dt=0.05,
        mass=MASS,
        mu=0.8,
        x0=x0,
        contact=np.ones((K, 4), dtype=bool),
        feet=feet,
        x_ref=np.tile(x0, (K + 1, 1)),
        force_max=gait.force_max(MASS),
    )


def test_standing_still_carries_the_weight_with_no_motion():
    problem = standing_problem()
    sol = CentroidalADMM().solve(problem)
    assert sol.converged and sol.dynamics_violation < 1e-3
    # to the dynamics tolerance: a velocity residual of 1e-3 m/s over dt = 0.05 s is 0.02 m/s² per kg
    weight = np.tile([0, 0, MASS * G], (10, 1))
    np.testing.assert_allclose(sol.forces.sum(axis=1), weight, atol=MASS * 1e-3 / 0.05)
    np.testing.assert_allclose(sol.forces[..., :2], 0.0, atol=1e-9)
    np.testing.assert_allclose(sol.x[:, 6:], 0.0, atol=1e-9)  # zero angular momentum
    np.testing.assert_allclose(sol.x, problem.x_ref, atol=1e-3)
    assert_friction(sol, problem)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_problem_satisfies_dynamics_cones_and_bounds(seed):
    rng = np.random.default_rng(seed)
    K, mu = 16, 0.6  # mu < 1: the reference C++ fixed mu at 1
    contact = rng.random((K, 4)) < 0.85
    contact[:4] = True
    feet = NOMINAL + rng.uniform(-0.03, 0.03, (K, 4, 3))
    x0 = np.zeros(9)
    x0[:3] = [0.0, 0.0, 0.27]
    x0[3:6] = rng.uniform(-0.2, 0.2, 3)
    t = 0.05 * np.arange(K + 1)
    x_ref = np.zeros((K + 1, 9))
    x_ref[:, 0] = 0.04 * np.sin(3 * t)
    x_ref[:, 1] = 0.03 * np.sin(2 * t)
    x_ref[:, 2] = 0.27 + 0.02 * np.sin(4 * t)
    problem = CentroidalProblem(
        dt=0.05,
        mass=MASS,
        mu=mu,
        x0=x0,
        contact=contact,
        feet=feet,
        x_ref=x_ref,
        force_max=JumpGait().force_max(MASS),
    )
    sol = CentroidalADMM().solve(problem)
    assert sol.converged
    res = residuals(sol.x, sol.forces, contact, feet, 0.05, MASS)
    assert res.max() < 1e-3
    assert sol.dynamics_violation == pytest.approx(res.max(), rel=1e-6)
    assert_friction(sol, problem)
    np.testing.assert_array_equal(sol.x[0], x0)


def _brute_projection(v, mu, bounds):
    from scipy.optimize import minimize

    a, b, c = bounds
    cons = [
        {"type": "ineq", "fun": lambda p: mu * p[2] - np.hypot(p[0], p[1])},
    ]
    box = [(-a, a), (-b, b), (0.0, c)]
    best = None
    for start in (np.zeros(3) + [0, 0, c / 2], np.clip(v, [-a, -b, 0], [a, b, c]) * [0.5, 0.5, 1.0]):
        r = minimize(
            lambda p: np.sum((p - v) ** 2),
            start,
            jac=lambda p: 2 * (p - v),
            bounds=box,
            constraints=cons,
            method="SLSQP",
            options={"ftol": 1e-14, "maxiter": 500},
        )
        if best is None or r.fun < best.fun:
            best = r
    return best.x


@pytest.mark.parametrize("mu", [0.5, 0.8, 1.4])
def test_projection_onto_cone_and_box_is_the_euclidean_projection(mu):
    rng = np.random.default_rng(int(mu * 10))
    bounds = np.array([0.6, 0.9, 1.0])
    v = rng.normal(0.0, 1.0, (80, 3)) * [1.0, 1.0, 1.2] + [0, 0, 0.4]
    p = project_cone_box(v, mu, bounds)
    # in the set
    assert np.all(np.hypot(p[:, 0], p[:, 1]) <= mu * p[:, 2] * (1 + 1e-12) + 1e-15)
    assert np.all(np.abs(p[:, :2]) <= bounds[:2] + 1e-15) and np.all((p[:, 2] >= 0) & (p[:, 2] <= bounds[2]))
    # the hard case is covered: neither the cone projection is in the box nor the box projection in the cone
    box_p = np.clip(v, [-bounds[0], -bounds[1], 0], bounds)
    box_in_cone = np.hypot(box_p[:, 0], box_p[:, 1]) <= mu * box_p[:, 2]
    assert np.sum(~box_in_cone & (np.abs(v - p).max(axis=1) > 1e-9)) > 10
    for i in range(v.shape[0]):
        ref = _brute_projection(v[i], mu, bounds)
        # SLSQP may end slightly outside the cone (near the apex): allow for its own violation
        slack = max(0.0, np.hypot(ref[0], ref[1]) - mu * ref[2]) + max(0.0, -ref[2])
        d_ours, d_ref = np.linalg.norm(p[i] - v[i]), np.linalg.norm(ref - v[i])
        assert d_ours <= d_ref + 1e-7 + 10 * slack, (v[i], p[i], ref)
        np.testing.assert_allclose(p[i], ref, atol=2e-4)
    # variational inequality (v − p)·(q − p) <= 0 against points q of the set, spread and near p
    spread = rng.uniform([-bounds[0], -bounds[1], 0], bounds, (4000, 3))
    for i in range(v.shape[0]):
        q = np.vstack([spread, p[i] + rng.normal(0.0, 1e-3, (400, 3))])
        q = q[(np.hypot(q[:, 0], q[:, 1]) <= mu * q[:, 2]) & np.all(np.abs(q) <= bounds, axis=1)]
        assert np.max((q - p[i]) @ (v[i] - p[i])) <= 1e-9


def test_projection_of_a_few_rows_equals_the_batched_one():
    # A few rows at a time take the plain-float path (the ADMM's usual case), many the NumPy one.
    rng = np.random.default_rng(3)
    bounds = np.array([0.6, 0.9, 1.0])
    v = rng.normal(0.0, 1.0, (300, 3)) * [1.0, 1.0, 1.2] + [0, 0, 0.4]
    batched = project_cone_box(v, 0.8, bounds)
    by_three = np.concatenate([project_cone_box(v[i : i + 3], 0.8, bounds) for i in range(0, len(v), 3)])
    np.testing.assert_allclose(by_three, batched, rtol=0, atol=1e-15)


def test_projection_keeps_points_inside_and_maps_below_the_polar_cone_to_zero():
    bounds = np.array([2.0, 2.0, 5.0])
    inside = np.array([[0.3, -0.2, 1.0], [0.0, 0.0, 4.9]])
    np.testing.assert_array_equal(project_cone_box(inside, 0.8, bounds), inside)
    np.testing.assert_allclose(project_cone_box(np.array([[0.1, 0.0, -3.0]]), 0.8, bounds), 0.0, atol=1e-15)
    # above the top of the box with the cone inactive: clipped in z only
    np.testing.assert_allclose(project_cone_box(np.array([[0.5, 0.5, 9.0]]), 0.8, bounds), [[0.5, 0.5, 5.0]])


def test_periodic_jump_in_place_converges_with_ballistic_flights():
    gait = JumpGait()
    stance = NOMINAL + [0.0, 0.0, 0.1]
    footholds = np.stack([stance] * 3)
    x0 = np.zeros(9)
    x0[:3] = [0.0, 0.0, 0.1 + gait.com_height]
    problem = gait.centroidal_problem(footholds, t0=0.0, x0=x0, mass=MASS)
    assert problem.n_knots == 20
    sol = CentroidalADMM().solve(problem)
    assert sol.converged
    assert residuals(sol.x, sol.forces, problem.contact, problem.feet, 0.05, MASS).max() < 1e-3
    assert_friction(sol, problem)
    flight = ~problem.contact.any(axis=1)
    assert flight.sum() == 12 and np.all(sol.forces[flight] == 0)
    assert sol.x[:, 2].max() > x0[2] + 0.05  # it really jumps
    # during stance the feet carry more than the weight on average (they launch the next flight)
    assert sol.forces[~flight].sum(axis=1)[:, 2].mean() > 2 * MASS * G


def test_warm_start_returns_the_same_answer_in_fewer_iterations():
    gait = JumpGait()
    footholds = np.stack([NOMINAL + [0.0, 0.0, 0.1]] * 3)
    x0 = np.zeros(9)
    x0[:3] = [0.0, 0.0, 0.1 + gait.com_height]
    problem = gait.centroidal_problem(footholds, t0=0.0, x0=x0, mass=MASS)
    solver = CentroidalADMM(tol=1e-5, max_iters=3000)
    cold = solver.solve(problem)
    warm = solver.solve(problem, warm_start=cold)
    assert cold.converged and warm.converged
    assert warm.iterations < cold.iterations
    np.testing.assert_allclose(warm.x, cold.x, atol=1e-3)
    np.testing.assert_allclose(warm.forces, cold.forces, atol=2e-2 * MASS)
    with pytest.raises(ValueError, match="warm_start"):
        short = gait.centroidal_problem(footholds, t0=0.0, x0=x0, mass=MASS, n_knots=10)
        solver.solve(short, warm_start=cold)


def test_shifted_solution_moves_knots_and_takes_a_tail():
    problem = standing_problem(K=6)
    sol = CentroidalADMM().solve(problem)
    tail = np.full((2, 9), 7.0)
    sh = sol.shifted(2, x_tail=tail)
    np.testing.assert_array_equal(sh.x[:5], sol.x[2:])
    np.testing.assert_array_equal(sh.x[5:], tail)
    np.testing.assert_array_equal(sh.forces[:4], sol.forces[2:])
    np.testing.assert_array_equal(sh.dual[4:], 0.0)
    with pytest.raises(ValueError, match="x_tail"):
        sol.shifted(1, x_tail=tail)


def test_non_convergence_is_reported_not_raised():
    gait = JumpGait()
    footholds = np.stack([NOMINAL + [0.0, 0.0, 0.1]] * 3)
    x0 = np.zeros(9)
    x0[:3] = [0.0, 0.0, 0.1 + gait.com_height]
    x0[3:6] = [3.0, 0.0, -4.0]  # far from anything the forces can absorb in one iteration
    problem = gait.centroidal_problem(footholds, t0=0.0, x0=x0, mass=MASS)
    sol = CentroidalADMM(max_iters=1).solve(problem)
    assert not sol.converged and sol.iterations == 1 and sol.dynamics_violation >= 1e-3
    assert_friction(sol, problem)
    # The same cap for one call (an MPC's), the solver's own limit unchanged.
    solver = CentroidalADMM()
    capped = solver.solve(problem, max_iters=1)
    assert not capped.converged and capped.iterations == 1
    np.testing.assert_allclose(capped.forces, sol.forces)
    assert solver.solve(problem).iterations > 1


def test_a_planned_momentum_is_carried_through_the_flight():
    gait = JumpGait()
    footholds = np.stack([NOMINAL + [0.0, 0.0, 0.1]] * 3)
    x0 = gait.rest_state(footholds)
    momentum = np.array([[0.003, -0.002, 0.0], [0.0, 0.0, 0.0]])  # L/m through the first flight, m^2/s
    solver = CentroidalADMM()
    plain = gait.centroidal_problem(footholds, t0=0.0, x0=x0, mass=MASS, momentum=momentum)
    weighted = gait.centroidal_problem(
        footholds, t0=0.0, x0=x0, mass=MASS, momentum=momentum, momentum_weight=100.0
    )
    # States at t = 0.1 .. 0.45 s: the last 0.1 s of stance 0 (take-off at 0.2 s) and its flight.
    carry = np.arange(2, 10)
    np.testing.assert_allclose(plain.x_ref[carry, 6:], np.tile(momentum[0], (8, 1)))
    assert not plain.x_ref[[0, 1, 10, 11], 6:].any()  # zero before the lead and after the landing
    assert plain.momentum_weight is not None and set(plain.momentum_weight[carry]) == {1.0}
    assert set(weighted.momentum_weight[carry]) == {100.0} and weighted.momentum_weight[1] == 1.0
    for problem in (plain, weighted):
        sol = solver.solve(problem)
        assert sol.converged
        # The flight carries the planned momentum (it cannot change in flight: no contact).
        assert np.abs(sol.x[4:10, 6:] - momentum[0]).max() < 0.15 * np.abs(momentum[0]).max()
    # Without the plan the momentum stays at zero through the flight.
    zero = solver.solve(gait.centroidal_problem(footholds, t0=0.0, x0=x0, mass=MASS))
    assert np.abs(zero.x[4:10, 6:]).max() < 1e-4


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"rho": 0.0}, "rho"),
        ({"rho": float("inf")}, "rho"),
        ({"max_iters": 0}, "max_iters"),
        ({"fista_iters": 1.5}, "fista_iters"),
        ({"weight_com": (1.0, 2.0)}, "weight_com"),
        ({"weight_momentum": (1.0, -2.0, 0.0)}, "weight_momentum"),
    ],
)
def test_bad_solver_parameters_name_the_bare_key(kwargs, key):
    with pytest.raises(ConfigError, match=f"^{key} ") as err:
        CentroidalADMM(**kwargs)
    assert err.value.key == key
    with pytest.raises(ConfigError, match=f"^{key} "):
        CentroidalADMMConfig(**kwargs)


def test_the_config_and_the_keywords_build_the_same_solver():
    cfg = make_config(CentroidalADMMConfig, {"name": "centroidal_admm", "max_iters": 7}, path="method.solver")
    assert cfg == CentroidalADMMConfig(max_iters=7)
    solver = CentroidalADMM(cfg)
    assert solver.max_iters == 7 and solver.weight_com.tolist() == [3e3, 3e3, 3e4]
    with pytest.raises(ConfigError, match="^method.solver.rho "):
        make_config(CentroidalADMMConfig, {"rho": -1.0}, path="method.solver")


def test_bad_problem_fields_name_the_field():
    good = standing_problem(K=3)
    fields = {
        k: getattr(good, k) for k in ("dt", "mass", "mu", "x0", "contact", "feet", "x_ref", "force_max")
    }
    for key, bad in (("mass", -1.0), ("x0", np.zeros(8)), ("feet", np.full((3, 4, 3), np.nan)), ("mu", 0.0)):
        with pytest.raises(ValueError, match=key):
            CentroidalProblem(**{**fields, key: bad})


def _plan_with_centroidal():
    plan = json.loads(FIXTURE.read_text())
    gait = JumpGait(**{k: plan["gait"][k] for k in ("period", "stance_fraction", "knot_dt", "mu")})
    stones = np.asarray(plan["terrain"]["stones"])
    footholds = stones[np.asarray(plan["jumps"])]  # (S, 4, 3) contact points on the stone tops
    x0 = np.zeros(9)
    x0[:3] = footholds[0].mean(axis=0) + [0.0, 0.0, gait.com_height]
    mass = plan["robot"]["mass"]
    problem = gait.plan_problem(footholds, x0=x0, mass=mass)
    sol = gait.plan_centroidal(footholds, x0=x0, mass=mass, solver=CentroidalADMM())
    plan = stepping_stones_plan(  # the fixture's plan, its execution left out, with this solution
        terrain=plan["terrain"],
        start=plan["start"],
        goal=plan["goal"],
        jumps=plan["jumps"],
        robot_mass=mass,
        gait=plan["gait"],
        reported=plan["reported"],
        centroidal=plan_section(problem, sol),
    )
    return plan, problem, sol


def test_whole_plan_solution_in_the_schema_layout_passes_the_plan_checker():
    plan, problem, sol = _plan_with_centroidal()
    assert sol.converged
    cen = plan["centroidal"]
    K = problem.n_knots
    assert np.asarray(cen["com"]).shape == (K + 1, 3) and np.asarray(cen["forces"]).shape == (K + 1, 4, 3)
    assert np.all(np.asarray(cen["forces"])[-1] == 0.0)
    assert check_stepping_stones_plan(plan) == []
    # the checker does look at these numbers: a force that breaks the dynamics is reported
    broken = copy.deepcopy(plan)
    k = int(np.nonzero(problem.contact[:, 0])[0][2])
    broken["centroidal"]["forces"][k][0][2] += 5.0
    assert any("[centroidal dynamics]" in v for v in check_stepping_stones_plan(broken))


def test_com_box_holds_where_the_reference_leaves_it():
    K = 10
    feet = np.broadcast_to(NOMINAL, (K, 4, 3)).copy()
    x0 = np.zeros(9)
    x0[2] = 0.27
    x_ref = np.tile(x0, (K + 1, 1))
    x_ref[:, 0] = np.linspace(0.0, 0.4, K + 1)  # leaves the box |c_x − centre_x| <= 0.3 at the end
    x_ref[:, 2] = 0.27 + np.linspace(0.0, 0.1, K + 1)  # and its top c_z <= centre_z + 0.3
    fields = dict(dt=0.05, mass=MASS, mu=0.8, x0=x0, contact=np.ones((K, 4), dtype=bool), feet=feet)
    fields.update(x_ref=x_ref, force_max=JumpGait().force_max(MASS))
    boxed = CentroidalProblem(**fields, com_box=0.3)
    sol = CentroidalADMM().solve(boxed)
    assert sol.converged and sol.stats["box_qps"] > 0
    lo, hi = boxed.com_bounds()
    assert np.all(sol.x[1:, :3] <= hi + 1e-9) and np.all(sol.x[1:, :3] >= lo - 1e-9)
    assert residuals(sol.x, sol.forces, boxed.contact, feet, 0.05, MASS).max() < 1e-3
    assert_friction(sol, boxed)
    free = CentroidalADMM().solve(CentroidalProblem(**fields, com_box=1.0))
    assert free.x[-1, 0] > 0.3 + 0.02 and free.stats["box_qps"] == 0  # the box above did bind
