"""What the execution of cube plans refuses and checks: plan formats, forces outside the cone, the plan file's
execution section, the wrench distribution and the timing of a plan."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from contactplan.controllers.cube_execution import (
    ExecutionConfig,
    ExecutionPlan,
    PlanExecutionError,
    Timeline,
    desired_object,
    push_out,
)
from contactplan.controllers.wrench_distribution import (
    WrenchDistribution,
    WrenchDistributionConfig,
    cone_violation,
)
from contactplan.plans import MANIPULATION_SCHEMA, PlanFormatError, check_plan, load_plan

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"


@pytest.fixture
def plan() -> dict:
    return json.loads((FIXTURES / "manipulation_plan_slide.json").read_text())


def test_a_stepping_stone_plan_is_refused_naming_the_format() -> None:
    stones = json.loads((FIXTURES / "stepping_stones_plan_forward.json").read_text())
    with pytest.raises(
        PlanExecutionError, match="schema id .*stepping_stones.*only 'contactplan.manipulation"
    ):
        ExecutionPlan.from_plan(stones)
    with pytest.raises(PlanFormatError, match="schema id"):
        load_plan(FIXTURES / "stepping_stones_plan_forward.json", schema=MANIPULATION_SCHEMA)


def test_a_plan_whose_force_leaves_the_cone_is_refused(plan: dict) -> None:
    ExecutionPlan.from_plan(plan)  # the fixture is valid
    bad = copy.deepcopy(plan)
    bad["contacts"][4][0]["force"] = [5.0, 0.0, 4.5]  # tangential 4.5 N > 0.8 * 5 N on surface 1 (normal +x)
    with pytest.raises(PlanExecutionError, match=r"step 4, finger 0 \(surface 1\): \[coulomb cone\]"):
        ExecutionPlan.from_plan(bad)


def test_a_plan_with_three_fingers_is_refused(plan: dict) -> None:
    bad = copy.deepcopy(plan)
    for step in bad["contacts"]:
        step.append({"surface": None, "point": None, "force": None})
    with pytest.raises(PlanExecutionError, match="3 fingers"):
        ExecutionPlan.from_plan(bad)


def _run(plan: dict, **changes) -> dict:
    goal = plan["task"]["goal_pose"]
    times = np.arange(0.0, 2.0, 0.02)
    obj = [[t, *goal] for t in times]
    run = {"simulator": "pybullet", "mode": "closed_loop", "dt": 0.001, "success": True, "object": obj}
    run.update(changes)
    return run


def test_the_execution_section_is_checked(plan: dict) -> None:
    ok = copy.deepcopy(plan)
    ok["execution"] = [_run(plan), _run(plan, mode="open_loop", success=False)]
    assert check_plan(ok) == []
    far = copy.deepcopy(plan)
    moved = [[row[0], row[1] + 0.05, *row[2:]] for row in _run(plan)["object"]]
    far["execution"] = [_run(plan, object=moved)]
    assert any("[execution goal]" in v and "5.00 cm" in v for v in check_plan(far))
    far["execution"][0]["success"] = False  # a failed run may end anywhere
    assert check_plan(far) == []
    bad = copy.deepcopy(plan)
    bad["execution"] = [_run(plan, mode="teleop"), _run(plan, object=_run(plan)["object"][::2])]
    found = check_plan(bad)
    assert any("[execution mode]" in v for v in found)
    assert any("[object rate]" in v for v in found)


def test_the_distribution_stays_in_the_cones_and_makes_a_feasible_wrench() -> None:
    dist = WrenchDistribution(WrenchDistributionConfig(), mu=0.8)
    # two fingers on opposite faces (x = +-5 cm) holding the cube against gravity: squeeze plus lift
    levers = np.array([[0.05, 0.0, 0.0], [-0.05, 0.0, 0.0]])
    normals = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    tangents = np.array([[[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]])
    wrench = np.array([0.0, 0.0, 4.905, 0.0, 0.0, 0.0])
    f_ref = np.array([[-3.1, 0.0, 2.45], [3.1, 0.0, 2.45]])  # on the cone boundary of mu = 0.8
    f = dist.solve(levers, normals, tangents, wrench, f_ref)
    np.testing.assert_allclose(f.sum(axis=0), wrench[:3], atol=5e-3)
    np.testing.assert_allclose(np.cross(levers, f).sum(axis=0), 0.0, atol=1e-4)
    for i in range(2):  # inside the cone of margin * mu: it squeezes harder than the plan
        assert cone_violation(f[i], normals[i], 0.7 * 0.8) <= 1e-6
        assert f[i] @ normals[i] > 3.1


def test_the_timeline_pauses_at_rest_and_the_reference_meets_the_samples(plan: dict) -> None:
    exec_plan = ExecutionPlan.from_plan(plan)
    cfg = ExecutionConfig()
    timeline = Timeline(exec_plan, cfg)
    assert timeline.start[0] == pytest.approx(cfg.approach_s)
    rest = timeline.rest
    for k in range(exec_plan.n_steps - 1):
        pause = timeline.move[k] - timeline.start[k]
        assert pause == pytest.approx(cfg.rest_pause_s if rest[k] else 0.0)
        # the reference at the end of the motion from k to k + 1 is sample k + 1, with its velocity
        p, R, v, _ = desired_object(exec_plan, k, 1.0, True)
        np.testing.assert_allclose(p, exec_plan.pose[k + 1, :3], atol=1e-12)
        np.testing.assert_allclose(R, exec_plan.R[k + 1], atol=1e-9)
        np.testing.assert_allclose(v, exec_plan.v[k + 1], atol=1e-9)
    assert timeline.end == pytest.approx(timeline.move[-1] + cfg.hold_s)


def test_push_out_keeps_paths_clear_of_the_cube() -> None:
    half = np.full(3, 0.05)
    for p in (np.array([0.0, 0.03, 0.03]), np.array([0.05, 0.05, 0.0]), np.zeros(3)):
        q = push_out(p, half, 0.04)
        d = np.abs(q) - half
        assert np.linalg.norm(np.maximum(d, 0.0)) + min(d.max(), 0.0) == pytest.approx(0.04, abs=1e-6)
    far = np.array([0.0, 0.2, 0.0])
    np.testing.assert_array_equal(push_out(far, half, 0.04), far)


def test_the_distribution_never_pulls_and_an_unknown_mode_is_refused(plan: dict) -> None:
    dist = WrenchDistribution(WrenchDistributionConfig(), mu=0.8)
    normal = np.array([[0.0, -1.0, 0.0]])  # a finger on the +y face pushes along -y
    tangents = np.array([[[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]])
    pull = np.array([0.0, 3.0, 0.0, 0.0, 0.0, 0.0])  # asks for +y: only a pull could make it
    f = dist.solve(np.array([[0.0, 0.05, 0.0]]), normal, tangents, pull, np.zeros((1, 3)))
    assert f[0] @ normal[0] == pytest.approx(WrenchDistributionConfig().min_normal_force, abs=1e-4)
    assert cone_violation(f[0], normal[0], 0.8) == 0.0
    from contactplan.controllers.cube_execution import PlanExecutor, SuccessConfig
    from contactplan.controllers.impedance import ImpedanceController
    from contactplan.robots.two_fingers import TwoFingerPlatform

    robot = TwoFingerPlatform()
    executor = PlanExecutor(robot, ImpedanceController(robot=robot), ExecutionConfig(), SuccessConfig())
    with pytest.raises(ValueError, match="mode must be one of open_loop, closed_loop"):
        executor.run(ExecutionPlan.from_plan(plan), sim=None, mode="teleop", simulator_name="none")
