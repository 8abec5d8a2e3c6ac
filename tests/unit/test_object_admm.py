"""Object ADMM: a feasible sequence converges to forces that satisfy the physics; impossible ones do not."""

import numpy as np
import pytest

from contactplan.plans import check_manipulation_plan, manipulation_residuals
from contactplan.problems.cube.problem import CubeProblem, plan_json
from contactplan.solvers.object_admm import ObjectADMM

FREE = -1


def _lift_task(dz=0.08, yaw=0.0):
    problem = CubeProblem(primitives=["L"])
    q = [0, 0, np.sin(yaw / 2), np.cos(yaw / 2)]
    return problem.task(np.array([[0.0, 0.0, 0.05, *q], [0.0, 0.0, 0.05 + dz, *q]]), primitives=["L"])


def _sequence(task, modes):
    return task.step_surfaces(tuple(modes))


def test_squeeze_lifts_the_cube_with_forces_in_the_cone_and_bounds():
    task = _lift_task()
    modes = [(0, FREE)] + [(0, 1)] * 9  # fingers on +x and -x: friction carries the weight
    solver = ObjectADMM()
    sol = solver.solve(task.dynamics, _sequence(task, modes))
    assert sol.converged
    assert sol.force_residual.max() <= solver.force_tol and sol.torque_residual.max() <= solver.torque_tol
    box = task.box
    for t in range(task.trajectory.n_steps):
        for i in range(2):
            s = sol.surfaces[t, i]
            if s == FREE:
                continue
            f_obj = task.trajectory.R[t].T @ sol.forces[t, i]
            fn = f_obj @ box.normals[s]
            ft = np.linalg.norm(f_obj - fn * box.normals[s])
            assert fn >= -1e-12 and ft <= box.mu * fn + 1e-9  # exact Coulomb cone
            assert np.linalg.norm(sol.forces[t, i]) <= solver.force_max + 1e-9
            offset = sol.points[t, i] - box.centers[s]
            assert np.all(np.abs(box.tangents[s] @ offset) <= box.half_extents[s] + 1e-12)
    # sticking: one point per contact run
    assert np.allclose(sol.points[1:, 1], sol.points[1, 1])
    # while lifted no ground force: the fingers carry m (g + a)
    lifted = ~task.dynamics.env_active.any(axis=1)
    assert lifted.any() and np.allclose(sol.env_forces[lifted], 0.0)


def test_solution_passes_the_independent_plan_check():
    task = _lift_task(yaw=0.4)
    sol = ObjectADMM().solve(task.dynamics, _sequence(task, [(0, FREE)] + [(0, 1)] * 9))
    plan = plan_json(task, sol, planner="test", solve_time_s=0.0, feasible=sol.converged)
    assert check_manipulation_plan(plan, force_tol=0.005, torque_tol=5e-4) == []
    ef, et = manipulation_residuals(plan)
    assert np.allclose(ef, sol.force_residual, atol=1e-9) and np.allclose(et, sol.torque_residual, atol=1e-9)


@pytest.mark.parametrize(
    "modes",
    [
        [(FREE, FREE)] * 10,  # nothing holds the cube up once it leaves the ground
        [(4, FREE)] * 10,  # pushing on the top face cannot lift
        [(0, FREE)] * 10,  # one side finger cannot lift by friction alone
    ],
)
def test_impossible_lifts_are_not_converged(modes):
    task = _lift_task()
    sol = ObjectADMM().solve(task.dynamics, _sequence(task, modes))
    assert not sol.converged
    assert sol.force_residual.max() > 1.0  # the weight is not carried


def test_cone_projection_lands_in_the_set_and_is_idempotent():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(200, 1, 3)) * 5
    mu = np.full((200, 1), 0.8)
    radius = np.full((200, 1), 4.0)
    ray = np.zeros((200, 1), dtype=bool)
    p = ObjectADMM._project(v, mu, radius, ray)
    t = np.linalg.norm(p[..., :2], axis=-1)
    assert np.all(t <= 0.8 * p[..., 2] + 1e-12) and np.all(np.linalg.norm(p, axis=-1) <= 4 + 1e-12)
    assert np.allclose(ObjectADMM._project(p, mu, radius, ray), p)
    # a projection is the nearest point: no sampled point of the set is closer
    samples = ObjectADMM._project(
        rng.normal(size=(2000, 1, 3)) * 3,
        np.full((2000, 1), 0.8),
        np.full((2000, 1), 4.0),
        np.zeros((2000, 1), dtype=bool),
    )[:, 0]
    for k in range(20):
        d_proj = np.linalg.norm(p[k, 0] - v[k, 0])
        assert np.all(np.linalg.norm(samples - v[k, 0], axis=1) >= d_proj - 1e-9)


def test_box_qp_matches_proxsuite():
    solver = ObjectADMM()
    rng = np.random.default_rng(1)
    for _ in range(20):
        A = rng.normal(size=(8, 8))
        H = A @ A.T + 0.1 * np.eye(8)
        g = rng.normal(size=8) * 2
        bound = np.full(8, 0.04)
        assert np.allclose(solver._box_qp(H, g, bound), solver._box_qp_proxsuite(H, g, bound), atol=1e-6)


@pytest.mark.parametrize("key, value", [("rho", 0.0), ("force_tol", -1.0), ("max_iters", 0)])
def test_bad_parameters_are_refused(key, value):
    with pytest.raises(ValueError, match=key):
        ObjectADMM(**{key: value})


def test_a_feasible_plan_tracks_the_motion_when_rolled_forward_and_an_infeasible_one_does_not():
    from contactplan.problems.cube.rollout import integration_reward, segment_tracking_errors

    task = _lift_task()
    good = ObjectADMM().solve(task.dynamics, _sequence(task, [(0, FREE)] + [(0, 1)] * 9))
    bad = ObjectADMM().solve(task.dynamics, _sequence(task, [(4, FREE)] * 10))
    err_good = segment_tracking_errors(task.trajectory, task.dynamics, good)
    err_bad = segment_tracking_errors(task.trajectory, task.dynamics, bad)
    # the feasible plan stays within the reference's 3 cm acceptance (what is left is the Euler step's error)
    assert err_good.max() < 0.01 and integration_reward(err_good) > 0.8
    assert err_bad.max() > 0.05 and integration_reward(err_bad) < 0


def test_reported_forces_are_strictly_inside_the_true_cones():
    task = _lift_task(yaw=0.7)
    sol = ObjectADMM().solve(task.dynamics, _sequence(task, [(0, FREE)] + [(0, 1)] * 9))
    box = task.box
    for t in range(task.trajectory.n_steps):
        R = task.trajectory.R[t]
        for i in range(2):
            s = sol.surfaces[t, i]
            if s == FREE or not np.any(sol.forces[t, i]):
                continue
            n_w = R @ box.normals[s]
            fn = sol.forces[t, i] @ n_w
            ft = np.linalg.norm(sol.forces[t, i] - fn * n_w)
            assert ft < box.mu * fn  # no tolerance: strictly inside
        for c, f in enumerate(sol.env_forces[t]):
            if task.dynamics.env_active[t, c] and not task.dynamics.env_slide[t, c] and f[2] > 0:
                assert np.hypot(f[0], f[1]) < box.mu_env * f[2]
