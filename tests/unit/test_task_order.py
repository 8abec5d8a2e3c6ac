"""Tasks sharing one robot do not influence each other: reachability and plans do not depend on task order."""

from __future__ import annotations

import numpy as np
import pytest

from contactplan.jobs.trials import task_seed
from contactplan.problems.cube.problem import CubeProblem
from contactplan.robots.two_fingers import TwoFingerPlatform
from contactplan.searchers.mcts import MCTS
from contactplan.solvers.object_admm import ObjectADMM

# (group, trial, primitives) of seeded tasks drawn as the benchmark draws them. ("L+P", 34) and ("P", 5)
# each have a face at the edge of the collision margin in a few segments: a finger reaching it from
# another posture (the IK stops within 0.1 mm, wherever it started) may go 0.03 m deep or just under.
# With warm starts carried over from one task to the next, ("L+P", 34) fresh and after ("S", 8), or
# ("P", 5) fresh and after ("L", 0), disagreed on that face, and the search for ("L+P", 34) took
# another path.
TASKS = [
    (6, 34, ["L", "P"]),
    (4, 5, ["P"]),
    (0, 8, ["S"]),
    (5, 0, ["S", "R"]),
    (7, 40, ["SC", "R"]),
    (2, 4, ["R"]),
    (1, 0, ["L"]),
    (3, 3, ["SC"]),
]
SHUFFLED = [6, 1, 2, 0, 3, 5, 7, 4]  # a permutation of TASKS' indices


def draw(problem: CubeProblem, index: int):
    g, t, prims = TASKS[index]
    seq = task_seed(0, g, t)
    return problem.sample_task(
        np.random.default_rng(seq), seed=int(seq.generate_state(1)[0]), primitives=prims
    )


def all_reach(task) -> np.ndarray:
    """(segments, F, S) reachable surfaces of every segment, asked in order as a search asks."""
    return np.array([task.reachable(s) for s in range(task.n_segments)])


@pytest.fixture(scope="module")
def fresh_reach() -> list[np.ndarray]:
    """Each task's reachable sets, evaluated first on a robot of its own."""
    return [all_reach(draw(CubeProblem(robot=TwoFingerPlatform()), i)) for i in range(len(TASKS))]


@pytest.mark.parametrize("order", [list(range(len(TASKS))), SHUFFLED], ids=["in_order", "shuffled"])
def test_reachable_sets_do_not_depend_on_earlier_tasks(fresh_reach, order: list[int]) -> None:
    problem = CubeProblem(robot=TwoFingerPlatform())  # one robot for all tasks, as in the benchmark job
    for i in order:
        np.testing.assert_array_equal(all_reach(draw(problem, i)), fresh_reach[i], err_msg=f"task {TASKS[i]}")


def test_segments_asked_out_of_order_give_the_same_sets(fresh_reach) -> None:
    problem = CubeProblem(robot=TwoFingerPlatform())
    for i in (0, 1):
        task = draw(problem, i)
        backwards = [task.reachable(s) for s in reversed(range(task.n_segments))][::-1]
        np.testing.assert_array_equal(np.array(backwards), fresh_reach[i], err_msg=f"task {TASKS[i]}")
        with pytest.raises(IndexError, match="segment"):
            task.reachable(task.n_segments)


@pytest.mark.parametrize(("before", "after"), [(2, 0), (6, 1)])
def test_these_tasks_tell_a_carried_over_warm_start(fresh_reach, before: int, after: int) -> None:
    """The tasks above still catch the defect: one warm start shared by two tasks changes the second's sets.

    If this fails, a change elsewhere (task sampling, IK) has moved these tasks off the collision margin
    and the order tests above no longer test anything: pick tasks that are on it again.
    """
    problem = CubeProblem(robot=TwoFingerPlatform())
    robot, box, shared = problem.robot, problem.box, {}
    reach = []
    for i in (before, after):
        task = draw(problem, i)
        reach = [
            np.logical_and.reduce(
                [
                    robot.reachable(task.trajectory.pose[t], box.centers, box.half_size, warm_start=shared)
                    for t in task.trajectory.segment_steps(seg)
                ]
            )
            for seg in range(task.n_segments)
        ]
    assert not np.array_equal(np.array(reach), fresh_reach[after])


def test_robot_reachable_without_warm_start_is_history_free() -> None:
    robot = TwoFingerPlatform()
    problem = CubeProblem(robot=robot)
    task = draw(problem, 1)
    box, pose = task.box, task.trajectory.pose[0]
    first = robot.reachable(pose, box.centers, box.half_size)
    for t in draw(problem, 6).trajectory.pose:  # ("L", 0): see TASKS
        robot.reachable(t, box.centers, box.half_size)
    np.testing.assert_array_equal(robot.reachable(pose, box.centers, box.half_size), first)


def plan_all(order: list[int]) -> dict[int, tuple[str, tuple, int]]:
    problem = CubeProblem(robot=TwoFingerPlatform())
    searcher, solver = MCTS(budget=20, time_limit_s=1e6), ObjectADMM()
    out = {}
    for i in order:
        g, t, _ = TASKS[i]
        # the search's generator belongs to the task, not to its place in the run
        rng = np.random.default_rng(task_seed(0, 10_000 + g, t))
        result = searcher.search(draw(problem, i), solver, rng=rng)
        out[i] = (result.status, result.state, result.n_checks)
    return out


def test_shuffled_task_order_gives_identical_plans() -> None:
    in_order = plan_all(list(range(len(TASKS))))
    shuffled = plan_all(SHUFFLED)
    assert any(status == "found" for status, _, _ in in_order.values())
    for i in range(len(TASKS)):
        assert shuffled[i] == in_order[i], f"task {TASKS[i]}"
