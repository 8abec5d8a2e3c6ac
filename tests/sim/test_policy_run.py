"""A policy that plans as the robot moves: the executor asks it for the next two stances before every jump,
maps its base-frame output to the world, projects it onto the stones, and executes, in both simulators."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from component_options import composed_option

import contactplan.checkers.physics  # noqa: F401  (registers "physics")
import contactplan.simulators.mujoco_sim  # noqa: F401  (registers "mujoco")
import contactplan.simulators.pybullet_sim  # noqa: F401  (registers "pybullet")
from contactplan.problems.stepping_stones.terrain import generate_terrain, terrain_with_goal
from contactplan.registry import CHECKERS, SIMULATORS
from contactplan.robots.solo12 import Solo12
from contactplan.searchers.policy import PolicyPlanner
from contactplan.solvers.centroidal_admm import CentroidalADMM

pytestmark = pytest.mark.sim

ROW = 9  # stone id step of one grid row (+x) on the 9 x 9 map


class ScriptedPolicy:
    """Returns the stones of a fixed plan, read from the base-frame input (plus a few mm of noise), as a
    trained model's ``sample`` would: the planner must map them to the world and project them."""

    def __init__(self, plan: list[tuple[int, ...]], noise: float = 0.004) -> None:
        self.plan, self.noise, self.calls = plan, noise, 0

    def sample(self, batch, *, generator=None, steps=None):
        k = self.calls
        self.calls += 1
        nxt = [self.plan[min(k + j, len(self.plan) - 1)] for j in (1, 2)]
        index = torch.tensor([i for stance in nxt for i in stance])
        targets = batch["stones"][0, index] + self.noise * torch.randn(8, 3, generator=generator)
        return {"targets": targets[None]}


@pytest.fixture(scope="module")
def robot() -> Solo12:
    return Solo12()


@pytest.mark.parametrize("backend", ["pybullet", "mujoco"])
def test_a_two_jump_policy_run_reaches_the_goal(backend: str, robot: Solo12) -> None:
    simulator = SIMULATORS.build(composed_option("simulator", backend))
    try:
        check = CHECKERS.build(composed_option("checker", "physics"), robot=robot, simulator=simulator)
        base = generate_terrain(rng=np.random.default_rng(0), n_removed=0)
        goal = tuple(i + ROW for i in base.start)
        terrain = terrain_with_goal(base, goal)
        plan = [terrain.start, terrain.start, goal]  # a jump in place, then one row forward
        policy = ScriptedPolicy(plan)
        planner = PolicyPlanner(
            policy, terrain, robot, generator=torch.Generator().manual_seed(0), steps=None, max_calls=5
        )
        result = check.executor.run(terrain, [terrain.start], CentroidalADMM(), on_stance=planner)
        assert result.success, f"{result.reason} {result.detail}"
        assert result.jumps == plan  # the stances the policy gave, the plan ending at the goal
        assert [c["stance"] for c in planner.calls] == [0, 1]  # asked before each of the two jumps
        assert planner.calls[0]["stances"] == [terrain.start, goal]
        # the projection error is the noise of the scripted output (about 4 mm per axis), not more
        errors = np.concatenate([c["projection_m"] for c in planner.calls])
        assert 0.0 < errors.max() < 0.03
        assert result.stats["plan_s"] > 0.0
    finally:
        simulator.close()


def test_a_policy_that_never_reaches_the_goal_stops_at_its_call_limit(robot: Solo12) -> None:
    simulator = SIMULATORS.build(composed_option("simulator", "mujoco"))
    try:
        check = CHECKERS.build(composed_option("checker", "physics"), robot=robot, simulator=simulator)
        base = generate_terrain(rng=np.random.default_rng(0), n_removed=0)
        terrain = terrain_with_goal(base, tuple(i + ROW for i in base.start))
        in_place = ScriptedPolicy([terrain.start] * 10, noise=0.0)
        planner = PolicyPlanner(
            in_place, terrain, robot, generator=torch.Generator().manual_seed(0), steps=None, max_calls=2
        )
        result = check.executor.run(
            terrain, [terrain.start], CentroidalADMM(), on_stance=planner, goal=terrain.goal
        )
        assert len(planner.calls) == 2
        assert not result.success and result.jumps[-1] == terrain.start
    finally:
        simulator.close()


@pytest.mark.parametrize("backend", ["pybullet", "mujoco"])
def test_stones_a_hook_removes_leave_the_simulated_scene(backend: str, robot: Solo12) -> None:
    """A hook that removes the four stones under the feet at the start of stance 1 (as the dynamic
    environments remove stones): the run stops on a foot off its stone, and the stones are gone from the
    simulator too: the feet then sink below the stones' tops."""
    simulator = SIMULATORS.build(composed_option("simulator", backend))
    try:
        check = CHECKERS.build(composed_option("checker", "physics"), robot=robot, simulator=simulator)
        base = generate_terrain(rng=np.random.default_rng(0), n_removed=0)
        terrain = terrain_with_goal(base, tuple(i + ROW for i in base.start))
        start = tuple(terrain.start)

        def remove_start(stance, q, v, jumps):
            if stance == 1:
                terrain.removed = np.union1d(terrain.removed, start).astype(int)
            return None

        result = check.executor.run(terrain, [start, start, start], CentroidalADMM(), on_stance=remove_start)
        assert not result.success and result.reason == "foot off its stone", result.reason
        for _ in range(200):
            simulator.step(np.zeros(12))
        feet = robot.foot_positions(simulator.state()[0])
        assert (feet[:, 2] < terrain.heights[list(start)] - 0.03).all(), feet[:, 2]
    finally:
        simulator.close()


def test_the_policy_searcher_config_names_a_missing_checkpoint(tmp_path: Path) -> None:
    from contactplan.learning.checkpoint import CheckpointError
    from contactplan.searchers.policy import PolicySearch

    with pytest.raises(CheckpointError, match="does not exist"):
        PolicySearch(checkpoint=str(tmp_path / "none.pt"))
