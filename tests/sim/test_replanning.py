"""The expert of the recovery demonstrations and of MCTS's dynamic-environment row: it follows its plan and,
when a stone of the plan vanishes, searches again from the stance the robot stands on."""

from __future__ import annotations

import numpy as np
import pytest
from component_options import REPO
from hydra import compose, initialize_config_dir

from contactplan.jobs.locomotion import ReplanningExpert, build_locomotion
from contactplan.problems.stepping_stones.terrain import generate_terrain, terrain_with_goal

pytestmark = pytest.mark.sim

ROW = 9  # stone id step of one grid row (+x) on the 9 x 9 map


@pytest.fixture(scope="module")
def cfg():
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return compose(
            config_name="config",
            overrides=["+experiment=stones_collect_recovery", "method.searcher.budget=10"],
        )


def test_a_vanished_stone_of_the_plan_is_searched_around(cfg) -> None:
    comp, search_comp = build_locomotion(cfg), build_locomotion(cfg)  # the run's and the searches' simulators
    try:
        base = generate_terrain(rng=np.random.default_rng(0), n_removed=0)
        start = tuple(base.start)
        terrain = terrain_with_goal(base, tuple(i + 2 * ROW for i in start))
        plan = [start, start, tuple(i + ROW for i in start), terrain.goal]
        gone = plan[2][0]  # the FL stone of the first forward stance
        expert = ReplanningExpert(search_comp, terrain, plan, np.random.default_rng(0))

        def remove_then_ask(stance, q, v, jumps):
            if stance == 1:
                terrain.removed = np.union1d(terrain.removed, [gone]).astype(int)
            return expert(stance, q, v, jumps)

        result = comp.checker.executor.run(
            terrain, plan[:1], comp.solver, on_stance=remove_then_ask, goal=terrain.goal
        )
        assert expert.searches == 1 and expert.failed == 0  # one search, at stance 1, and it found a plan
        assert result.success and tuple(result.jumps[-1]) == terrain.goal, result.reason
        assert all(gone not in stance for stance in result.jumps[2:])  # never stepped on after it vanished
        assert expert.plan == [tuple(s) for s in result.jumps]
        # a sample before every jump; from stance 1 on the stone is masked and no target stands on it
        assert [int(s["jump"]) for s in expert.samples] == list(range(len(result.jumps) - 1))
        for sample in expert.samples[1:]:
            assert not sample["stone_mask"][gone] and gone not in sample["target_index"]
        assert expert.samples[0]["stone_mask"][gone] and gone in expert.samples[0]["target_index"]
    finally:
        comp.simulator.close()
        search_comp.simulator.close()
