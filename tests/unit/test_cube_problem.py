"""The cube problem: bad config is refused; the search plans every primitive and the plans validate."""

import re

import numpy as np
import pytest

from contactplan.plans import check_manipulation_plan
from contactplan.problems.cube.modes import FREE
from contactplan.problems.cube.problem import CubeProblem, plan_json
from contactplan.searchers.mcts import MCTS
from contactplan.solvers.object_admm import ObjectADMM


@pytest.mark.parametrize(
    "kwargs, key",
    [
        ({"primitives": ["X"]}, "problem.primitives"),
        ({"mass": -0.5}, "problem.mass"),
        ({"contact_duration": 3, "horizon": 29}, "problem.horizon"),
        ({"mu": 0.0}, "problem.mu"),
        ({"contact_duration": 0}, "problem.contact_duration"),
        ({"primitive_ranges": {"R": {"yaw": [0, 1]}}}, "problem.primitive_ranges.R.yaw"),
        ({"primitive_ranges": {"L": {"dz": [0.1, 0.0]}}}, "problem.primitive_ranges.L.dz"),
    ],
)
def test_bad_values_are_refused_naming_the_key(kwargs, key):
    from contactplan.registry import PROBLEMS

    with pytest.raises(ValueError, match=f"^{re.escape(key)} "):
        PROBLEMS.build({"name": "cube", **kwargs}, path="problem")
    with pytest.raises(ValueError, match=f"^{re.escape(key.removeprefix('problem.'))} "):
        CubeProblem(**kwargs)


def test_custom_ranges_are_used():
    problem = CubeProblem(primitives=["L"], primitive_ranges={"L": {"dz": [0.05, 0.05]}})
    task = problem.sample_task(np.random.default_rng(0))
    assert np.isclose(task.trajectory.key_poses[1][2] - task.trajectory.key_poses[0][2], 0.05)


def test_actions_follow_the_rules():
    task = CubeProblem(primitives=["SC"]).sample_task(np.random.default_rng(0))
    first = task.actions(task.root())
    assert all(sum(s != FREE for s in m) <= 1 for m in first)  # fingers land one at a time
    state = ((0, FREE), (0, 1), (0, 1))
    moving = task.actions(state)  # segment 3 is under acceleration: nothing breaks
    assert set(moving) == {(0, 1)}


@pytest.mark.parametrize("prim", ["S", "SC", "R", "L", "P"])
def test_search_plans_each_primitive_and_the_plan_validates(prim):
    problem = CubeProblem(primitives=[prim])
    rng = np.random.default_rng(7)
    task = problem.sample_task(rng, seed=7)
    result = MCTS(budget=100).search(task, ObjectADMM(), rng=rng)
    assert result.status == "found"
    plan = plan_json(
        task, result.evaluation.solution, planner="mcts", solve_time_s=result.time_s, feasible=True
    )
    assert check_manipulation_plan(plan, force_tol=0.005, torque_tol=5e-4) == []


def test_low_friction_lift_has_no_plan():
    problem = CubeProblem(primitives=["L"], mu=0.05)
    rng = np.random.default_rng(0)
    result = MCTS(budget=5).search(problem.sample_task(rng), ObjectADMM(), rng=rng)
    assert result.status == "no_plan" and result.n_checks == 5 and result.evaluation.reward < 1


def test_a_task_file_pose_of_six_numbers_is_named(tmp_path):
    import json

    from contactplan.jobs.manipulation import load_task_file

    pose = [0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 1.0]
    path = tmp_path / "tasks.json"
    path.write_text(json.dumps([{"key_poses": [pose, pose[:6]], "contact_duration": 1}]))
    with pytest.raises(ValueError, match=r"task 0: key_poses\[1\] must be 7 numbers"):
        load_task_file(path, CubeProblem())
