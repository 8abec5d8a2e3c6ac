"""The stance graph: distances along the stones, detours, horizon pruning and unreachable maps."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from contactplan.problems.stepping_stones.problem import SteppingStonesProblem
from contactplan.problems.stepping_stones.reach import foot_hops
from contactplan.problems.stepping_stones.terrain import generate_terrain
from contactplan.searchers.mcts import MCTS

# 9 x 9 grid, id = i_x * 9 + i_y; the start (50, 48, 32, 30): front feet on row 5, hind feet on row 3,
# left feet on column 5, right feet on column 3.
START = (50, 48, 32, 30)
TWO_ROWS_AHEAD = tuple(s + 18 for s in START)


class AnyPlan:
    """A dynamic check that accepts every plan (the search's geometry is under test); records the calls."""

    def __init__(self) -> None:
        self.calls: list[list] = []

    def check(self, terrain, jumps, solver):
        self.calls.append(list(jumps))
        return dataclasses.make_dataclass("R", ["feasible", "score", "time_s"])(True, 1.0, 0.0)


def _flat(removed=(), goal=TWO_ROWS_AHEAD):
    """An alpha = 0 map with hand-picked removed stones and goal."""
    ter = generate_terrain(rng=np.random.default_rng(0), n_removed=0)
    assert ter.start == START
    return dataclasses.replace(ter, removed=np.array(removed, dtype=int), n_removed=len(removed), goal=goal)


def test_graph_distance_follows_the_straight_line_on_a_free_map():
    task = SteppingStonesProblem(jump_cost=0.0).task(_flat())
    hops, dist = task.graph.of(START)
    # one row (0.19 m) per jump at most: two jumps, every foot 0.38 m, as the crow flies
    assert hops == 2 and dist == pytest.approx(0.38)
    assert dist == pytest.approx(task.euclidean_distance(START))
    costly = SteppingStonesProblem(jump_cost=0.1).task(_flat())
    assert costly.graph.of(START) == pytest.approx((2, 0.38 + 2 * 0.1))
    assert task.graph.of(TWO_ROWS_AHEAD) == (0.0, 0.0)
    assert task.unreachable_reason() == ""
    # the graph's jumps are the problem's successors (two implementations of the same rules)
    every = SteppingStonesProblem(keep_fraction=1.0, prune_unreachable=False, reward="euclidean")
    for stance in (START, TWO_ROWS_AHEAD, (59, 57, 41, 39)):
        expected = set(map(tuple, every.task(_flat())._kinematic_successors(stance).tolist()))
        assert set(map(tuple, task.graph.successors_of(stance).tolist())) == expected


BLOCKED_ROW = [6 * 9 + j for j in range(2, 9)]  # row 6 removed but for columns 0 and 1


def test_a_wall_in_front_makes_the_graph_distance_a_detour():
    task = SteppingStonesProblem().task(_flat(BLOCKED_ROW))
    hops, dist = task.graph.of(START)
    straight = task.euclidean_distance(START)
    assert 2 < hops < np.inf and dist > straight + 0.1  # round the wall, longer than the straight line
    assert task.unreachable_reason() == ""
    # the graph distance ranks first a jump sideways towards the gap; eq. 2 one towards the wall
    side = (49, 47, 31, 29)  # one column to the right (towards columns 0 and 1)
    hind_up = (50, 48, 41, 39)  # the hind feet one row ahead: closer as the crow flies, not round the wall
    assert task.successors(START)[0] == side
    assert task.goal_distance(side) < task.goal_distance(hind_up)
    assert task.euclidean_distance(hind_up) < task.euclidean_distance(side)
    paper = SteppingStonesProblem(reward="euclidean").task(_flat(BLOCKED_ROW))
    assert paper.successors(START)[0] == hind_up


def test_mcts_solves_the_detour_with_the_graph_distance():
    checker = AnyPlan()
    task = SteppingStonesProblem(checker=checker).task(_flat(BLOCKED_ROW))
    search = MCTS(budget=50, rollout_depth=1, unvisited="greedy", exploration=0.5, max_iterations=20_000)
    result = search.search(task, None, rng=np.random.default_rng(0))
    assert result.status == "found" and len(checker.calls) == 1  # the first plan at the goal
    jumps = checker.calls[0]
    assert jumps[-1] == TWO_ROWS_AHEAD
    removed = set(BLOCKED_ROW)
    assert not any(set(st) & removed for st in jumps)
    # max_extra_jumps = 0: no more jumps than the fewest the graph allows
    assert len(jumps) - task.start_repeats == task.graph.of(START)[0] == task.horizon()


def test_the_straight_line_reward_alone_does_not_find_the_detour():
    """The paper's setting (eq. 2, no reachability pruning) on the same map: nothing within the budget."""
    checker = AnyPlan()
    problem = SteppingStonesProblem(checker=checker, reward="euclidean", prune_unreachable=False)
    search = MCTS(budget=50, rollout_depth=1, unvisited="greedy", exploration=0.5, max_iterations=5_000)
    result = search.search(problem.task(_flat(BLOCKED_ROW)), None, rng=np.random.default_rng(0))
    assert result.status == "no_plan" and result.stopped_by == "max_iterations" and checker.calls == []


def test_every_action_keeps_the_goal_within_the_horizon():
    task = SteppingStonesProblem(max_jumps=11, max_extra_jumps=None).task(_flat(BLOCKED_ROW))
    assert task.graph.of(START)[0] == 10 and task.horizon() == 11
    assert SteppingStonesProblem(max_extra_jumps=0).task(_flat(BLOCKED_ROW)).horizon() == 10
    rng = np.random.default_rng(0)
    for _ in range(20):  # random descents
        state = task.root()
        while not task.is_terminal(state):
            acts = task.actions(state)
            left = 11 - task.n_jumps(state) - 1
            assert all(task.graph.of(a)[0] <= left for a in acts)
            state = task.step(state, acts[int(rng.integers(len(acts)))])
        assert task.at_goal(state)  # every descent ends at the goal: nothing else is left in the tree


def test_a_moat_is_reported_unreachable_at_once():
    moat = [6 * 9 + j for j in range(9)]  # row 6: no foot of row 5 reaches row 7
    checker = AnyPlan()
    task = SteppingStonesProblem(checker=checker).task(_flat(moat))
    why = task.unreachable_reason()
    assert "foot FL cannot reach its goal stone 68 from stone 50" in why
    assert foot_hops(task.graph, 50, 68) == np.inf and foot_hops(task.graph, 50, 59) == np.inf
    result = MCTS(budget=50, rollout_depth=1, unvisited="greedy").search(
        task, None, rng=np.random.default_rng(0)
    )
    assert result.status == "no_plan" and result.stopped_by == "exhausted" and result.n_iterations <= 2
    assert checker.calls == []


def test_a_goal_beyond_the_horizon_is_unreachable_with_its_jump_count():
    task = SteppingStonesProblem(max_jumps=1).task(_flat())
    assert task.unreachable_reason() == "the goal is 2 jumps away, more than problem.max_jumps = 1"
    assert not task.actions(task.root())
    assert SteppingStonesProblem(max_jumps=2).task(_flat()).unreachable_reason() == ""


def test_the_euclidean_reward_is_eq_2_and_the_graph_reward_follows_the_stones():
    paper = SteppingStonesProblem(reward="euclidean").task(_flat(BLOCKED_ROW))
    graph = SteppingStonesProblem(reward="graph").task(_flat(BLOCKED_ROW))
    state = paper.root()
    eq2 = 1 / (1 + np.exp(-5 * (1 - paper.euclidean_distance(START) / paper.d_max - 1)))
    assert paper.shaped_reward(state) == pytest.approx(eq2)
    assert graph.shaped_reward(state) < graph.shaped_reward((*state, (49, 47, 31, 29)))
    assert graph.shaped_reward((*state, TWO_ROWS_AHEAD)) == pytest.approx(0.5)


def test_graph_reward_without_the_shape_rule_is_refused_naming_the_key():
    with pytest.raises(ValueError, match="^stance_tolerance .*reward=euclidean prune_unreachable=false"):
        SteppingStonesProblem(stance_tolerance=None)
    SteppingStonesProblem(stance_tolerance=None, reward="euclidean", prune_unreachable=False)
    with pytest.raises(ValueError, match="^reward "):
        SteppingStonesProblem(reward="manhattan")
    with pytest.raises(ValueError, match="^gate "):
        SteppingStonesProblem(gate="sometimes")


def test_when_every_plan_of_fewest_jumps_fails_the_horizon_grows_by_one():
    from contactplan.jobs.locomotion import search_widening

    class LongPlansOnly(AnyPlan):
        def check(self, terrain, jumps, solver):
            out = super().check(terrain, jumps, solver)
            out.feasible = len(jumps) - 2 > 2  # a jump in place or a detour: 3 jumps or more
            return out

    checker = LongPlansOnly()
    task = SteppingStonesProblem(checker=checker).task(_flat())
    assert task.horizon() == 2
    comp = dataclasses.make_dataclass("C", ["searcher", "solver"])(
        MCTS(budget=50, rollout_depth=1, unvisited="greedy"), None
    )
    result = search_widening(task, comp, np.random.default_rng(0))
    assert result.status == "found" and task.horizon() == 3 and result.stats["rounds"] == 2
    assert len(checker.calls) == result.n_checks == len({tuple(map(tuple, c)) for c in checker.calls})
    assert comp.searcher.budget == 50  # restored


def test_a_widened_search_whose_plans_all_failed_reports_its_last_plan_at_the_goal():
    # Every plan fails on its first searched stance (a leg strike at landing, say): with the failures
    # pruned, every plan of fewest jumps goes in a few checks, and the wider round's plans start with the
    # same pruned stances, so it checks none. The result is still a plan at the goal, with its failure.
    from contactplan.jobs.locomotion import search_widening

    class FailsOnFirstStance(AnyPlan):
        def check(self, terrain, jumps, solver):
            super().check(terrain, jumps, solver)
            return dataclasses.make_dataclass("R", ["feasible", "score", "time_s", "failed_stance"])(
                False, 0.0, 0.0, 2
            )

    checker = FailsOnFirstStance()
    task = SteppingStonesProblem(checker=checker, prune_failed=0).task(_flat())
    comp = dataclasses.make_dataclass("C", ["searcher", "solver"])(
        MCTS(budget=50, rollout_depth=1, unvisited="greedy"), None
    )
    result = search_widening(task, comp, np.random.default_rng(0))
    assert result.status == "no_plan" and result.stats["rounds"] >= 2
    assert len({c[2] for c in checker.calls}) == len(checker.calls) < 50  # each first stance once
    assert task.at_goal(result.state) and not result.evaluation.feasible


def test_a_twisted_jump_costs_more_than_a_rigid_one():
    from contactplan.problems.stepping_stones.reach import jump_weights

    ter = _flat()
    xyz = ter.stones
    rigid = jump_weights(xyz[[list(START)]], xyz[[[59, 57, 41, 39]]], twist_cost=1.0)  # all one row ahead
    twisted = jump_weights(xyz[[list(START)]], xyz[[[59, 48, 32, 39]]], twist_cost=1.0)  # FL and HR only
    assert rigid[0] == pytest.approx(0.19)  # no twist: the length alone
    assert twisted[0] == pytest.approx(0.095 + 0.095)  # half the feet 0.19 m; each foot 0.095 off the mean
    plain = SteppingStonesProblem(twist_cost=0.0).task(_flat())
    costly = SteppingStonesProblem(twist_cost=2.0).task(_flat())
    assert costly.graph.of((59, 48, 32, 39))[1] - plain.graph.of((59, 48, 32, 39))[1] > 0.1
    assert costly.graph.of(START) == plain.graph.of(START)  # the straight plan has no twist
