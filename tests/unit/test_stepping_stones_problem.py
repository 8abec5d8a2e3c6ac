"""The stepping-stone search problem: pruning, reward (eq. 2), dynamic checks, MCTS on it, plan files."""

import dataclasses
import itertools
import math

import numpy as np
import pytest

from contactplan.plans import check_stepping_stones_plan, load_plan, save_plan
from contactplan.problems.stepping_stones.problem import SteppingStonesProblem, plan_json, shaping
from contactplan.problems.stepping_stones.terrain import load_terrain
from contactplan.registry import PROBLEMS
from contactplan.searchers.mcts import MCTS
from contactplan.viz.stepping_stones import plot_terrain

GAIT = {"name": "jump", "period": 0.5, "stance_fraction": 0.4, "knot_dt": 0.05, "mu": 0.8}


@dataclasses.dataclass
class CheckResult:
    feasible: bool
    score: float
    time_s: float = 0.0


class StepChecker:
    """A geometric stand-in for the dynamic check: feasible iff no foot moves more than ``bound`` (xy, m)."""

    def __init__(self, bound: float) -> None:
        self.bound, self.calls = bound, []

    def check(self, terrain, jumps, solver):
        self.calls.append(list(jumps))
        xy = terrain.stones[:, :2]
        step = max(
            np.linalg.norm(xy[list(b)] - xy[list(a)], axis=1).max() for a, b in itertools.pairwise(jumps)
        )
        return CheckResult(feasible=bool(step <= self.bound), score=0.6)


def _task(seed=0, **kwargs):
    """A task with SPEC.md's pruning alone unless ``stance_tolerance`` is given (the rules under test);
    without the shape rule there is no stance graph: eq. 2's distance and no reachability pruning."""
    kwargs.setdefault("stance_tolerance", None)
    if kwargs["stance_tolerance"] is None:
        kwargs.setdefault("reward", "euclidean")
        kwargs.setdefault("prune_unreachable", False)
    return SteppingStonesProblem(**kwargs).sample_task(np.random.default_rng(seed), seed=seed)


def _brute_force(task, stance):
    """The pruning written out stone by stone (no vectorisation), crossing legs not yet removed."""
    ter = task.terrain
    xy = ter.stones[:, :2]
    axes = np.array(ter.spacing) * (task.foot_ellipse_scale + ter.alpha_xy / 2)
    per_foot = [
        [
            s
            for s in range(ter.n_stones)
            if ter.available[s] and (((xy[s] - xy[f]) / axes) ** 2).sum() <= 1 + 1e-9
        ]
        for f in stance
    ]
    out = []
    for combo in itertools.product(*per_foot):
        move = xy[list(combo)].mean(axis=0) - xy[list(stance)].mean(axis=0)
        if (move[0] / task.d_step) ** 2 + (move[1] / (0.65 * task.d_step)) ** 2 > 1 + 1e-9:
            continue
        if len(set(combo)) < 4 or tuple(combo) == tuple(stance):
            continue
        out.append(tuple(combo))
    return out


def _crosses(xy):
    """Whether the legs cross (xy, touching counts): an orientation test written independently."""

    def ccw(a, b, c):
        return (c[1] - a[1]) * (b[0] - a[0]) - (b[1] - a[1]) * (c[0] - a[0])

    def meet(p1, p2, q1, q2):
        return ccw(p1, p2, q1) * ccw(p1, p2, q2) <= 0 and ccw(q1, q2, p1) * ccw(q1, q2, p2) <= 0

    fl, fr, hl, hr = xy
    return meet(fl, hl, fr, hr) or meet(fl, fr, hl, hr)


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"keep_fraction": 0.0}, "problem.keep_fraction"),
        ({"keep_fraction": 1.5}, "problem.keep_fraction"),
        ({"max_jumps": 0}, "problem.max_jumps"),
        ({"start_repeats": 0}, "problem.start_repeats"),
        ({"terminal_reward": "dense"}, "problem.terminal_reward"),
        ({"d_step": -0.1}, "problem.d_step"),
        ({"foot_ellipse_scale": 0}, "problem.foot_ellipse_scale"),
        ({"reward_weight": 0}, "problem.reward_weight"),
        ({"radius": 0.08}, "problem.radius"),
        ({"n_removed": 200}, "problem.n_removed"),
    ],
)
def test_bad_values_are_refused_naming_the_key(kwargs, key):
    with pytest.raises(ValueError, match=f"^{key} "):
        PROBLEMS.build({"name": "stepping_stones", **kwargs}, path="problem")
    with pytest.raises(ValueError, match=f"^{key.removeprefix('problem.')} "):
        SteppingStonesProblem(**kwargs)


def test_the_yaml_builds_the_registered_problem():
    from component_options import composed_option

    problem = PROBLEMS.build(composed_option("problem", "stepping_stones"))
    assert isinstance(problem, SteppingStonesProblem)
    defaults = SteppingStonesProblem()
    assert (
        problem.terrain_params == defaults.terrain_params and problem.search_params == defaults.search_params
    )


@pytest.mark.parametrize(("alpha_xy", "seed"), [(0.0, 0), (0.6, 1)])
def test_pruning_follows_the_rules(alpha_xy, seed):
    task = _task(seed, alpha_xy=alpha_xy, n_removed=12)
    ter = task.terrain
    root = task.root()
    # The first stance (the start, then its successors) from which some combination crosses its legs.
    for stance in (ter.start, *task.actions(root)):
        candidates = _brute_force(task, stance)
        crossing = [c for c in candidates if _crosses(ter.stones[list(c), :2])]
        if crossing:
            break
    legal = [c for c in candidates if c not in crossing]
    assert crossing and legal  # both kinds exist: the filter is exercised
    state = root if stance == ter.start else (*root, stance)
    actions = task.actions(state)
    assert len(actions) == max(1, math.ceil(len(legal) / 3))
    assert set(actions) <= set(legal)
    assert stance not in actions and all(len(set(a)) == 4 for a in actions)
    assert not set(itertools.chain(*actions)) & set(ter.removed.tolist())
    # The kept third is the closest to the goal, in order.
    goal = ter.stones[list(ter.goal)]
    dist = {c: np.linalg.norm(ter.stones[list(c)] - goal, axis=1).mean() for c in legal}
    kept = [dist[a] for a in actions]
    assert kept == sorted(kept) and max(kept) <= min(dist[c] for c in legal if c not in actions) + 1e-12
    # The independent plan checker agrees: every action is a legal jump from the start.
    for a in actions:
        reported = {"found": True, "solve_time_s": 0, "dynamic_checks": 0, "planner": "t"}
        plan = plan_json(task, [ter.start, stance, a], reported=reported, robot_mass=2.98, gait=GAIT)
        plan["goal"] = list(a)
        assert check_stepping_stones_plan(plan) == []
    assert task.actions(state) is actions  # cached per stance


def test_pruning_drops_removed_and_shared_stones():
    task = _task(0, n_removed=0, keep_fraction=1.0)
    start = task.terrain.start
    fl_front, between = 59, 49  # in front of FL (50); between FL (50) and FR (48)
    assert any(a[0] == fl_front for a in task.successors(start))
    ter = dataclasses.replace(task.terrain, removed=np.array([fl_front]))
    cut = SteppingStonesProblem(keep_fraction=1.0).task(ter)
    every = cut.successors(start)
    assert every and all(fl_front not in a for a in every)
    # FL and FR each reach the stone between them, but never both at once.
    assert any(a[0] == between for a in every) and any(a[1] == between for a in every)
    assert all(len(set(a)) == 4 for a in every)
    axes = np.array(ter.spacing) * 1.1
    xy = ter.stones[:, :2]
    assert all(np.sum(((xy[between] - xy[f]) / axes) ** 2) <= 1 for f in (50, 48))  # both feet's ellipses


def test_keep_fraction_one_keeps_every_legal_stance():
    task = _task(2, keep_fraction=1.0)
    legal = [
        c for c in _brute_force(task, task.terrain.start) if not _crosses(task.terrain.stones[list(c), :2])
    ]
    assert set(task.actions(task.root())) == set(legal)


def test_reward_is_in_0_1_and_grows_towards_the_goal():
    task = _task(3, alpha_xy=0.4, alpha_h=0.2)
    root = task.root()
    rewards = [task.shaped_reward(task.step(root, a)) for a in task.actions(root)]
    assert all(0.0 < r < 1.0 and isinstance(r, float) for r in rewards)
    assert rewards == sorted(rewards, reverse=True)  # actions are ordered closest to the goal first
    at_goal = task.shaped_reward((*root, task.terrain.goal))
    assert at_goal == pytest.approx(0.5) and at_goal > max(rewards) > task.shaped_reward(root)
    assert shaping(0.0) == pytest.approx(1 / (1 + math.exp(5)))


def test_d_max_ignores_removed_stones():
    task = _task(0, n_removed=0)
    ter = dataclasses.replace(task.terrain, removed=np.array([0, 8, 72, 80]))  # the four corners
    cut = SteppingStonesProblem().task(ter)
    free = ter.stones[ter.available]
    expected = max(np.linalg.norm(a - b) for a in free for b in free)
    assert cut.d_max == pytest.approx(expected) and cut.d_max < task.d_max


def test_terminal_states_and_evaluation():
    checker = StepChecker(bound=0.3)
    task = _task(1, checker=checker, max_jumps=3)
    root = task.root()
    assert not task.is_terminal(root)
    first = task.actions(root)[0]
    mid = task.step(root, first)
    assert not task.is_terminal(mid)
    ev = task.evaluate(mid, solver=None)
    assert (ev.reward, ev.feasible, checker.calls) == (-1.0, False, [])  # not at the goal: no check
    deep = (*root, first, first, first)
    assert task.is_terminal(deep) and task.actions(deep) == ()  # the horizon
    goal_state = (*root, first, task.terrain.goal)
    assert task.is_terminal(goal_state)
    ev = task.evaluate(goal_state, solver=None)
    assert checker.calls == [[task.terrain.start, task.terrain.start, first, task.terrain.goal]]
    assert task.jump_list(goal_state) == checker.calls[0]
    step = max(
        np.linalg.norm(task.terrain.stones[list(b), :2] - task.terrain.stones[list(a), :2], axis=1).max()
        for a, b in itertools.pairwise(checker.calls[0])
    )
    assert ev.feasible == (step <= 0.3) and ev.reward == (1.0 if ev.feasible else -1.0)
    assert ev.solution is not None and task.timing["checker_s"] >= 0


def test_shaped_terminal_reward_and_missing_checker():
    impossible = StepChecker(bound=0.0)
    task = _task(1, checker=impossible, terminal_reward="shaped")
    state = (task.root()[0], task.terrain.goal)
    ev = task.evaluate(state, solver=None)
    assert not ev.feasible and ev.reward == pytest.approx(float(shaping(0.6)))
    bare = _task(1)
    with pytest.raises(RuntimeError, match="no dynamic checker"):
        bare.evaluate(state, solver=None)


@pytest.mark.parametrize(("alpha_xy", "seed"), [(0.0, 0), (0.5, 4)])
def test_mcts_finds_the_goal_and_the_plan_validates(alpha_xy, seed, tmp_path):
    checker = StepChecker(bound=0.3)
    task = _task(seed, alpha_xy=alpha_xy, alpha_h=0.2, checker=checker)
    search = MCTS(budget=50, rollout_depth=1, unvisited="greedy", exploration=0.01, time_limit_s=60)
    result = search.search(task, None, rng=np.random.default_rng(seed))
    assert result.status == "found" and result.evaluation.feasible
    jumps = task.jump_list(result.state)
    assert jumps[:2] == [task.terrain.start] * 2 and jumps[-1] == task.terrain.goal
    assert checker.calls[-1] == jumps and len(checker.calls) <= result.n_checks
    reported = {
        "found": True,
        "solve_time_s": result.time_s,
        "dynamic_checks": len(checker.calls),
        "planner": "mcts",
    }
    plan = plan_json(task, jumps, reported=reported, robot_mass=2.98, gait=GAIT)
    assert check_stepping_stones_plan(plan) == []
    path = save_plan(plan, tmp_path / "plan.json")
    assert check_stepping_stones_plan(load_plan(path)) == []
    again = load_terrain(path)  # a plan file reads back as its map
    np.testing.assert_array_equal(again.stones, task.terrain.stones)
    assert (again.goal, again.grid) == (task.terrain.goal, task.terrain.grid)
    png = plot_terrain(task.terrain, tmp_path / "plan.png", jumps=jumps, title="test")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_stance_tolerance_keeps_the_stance_shape():
    loose = _task(3, alpha_xy=0.5, n_removed=0, keep_fraction=1.0)
    tight = _task(3, alpha_xy=0.5, n_removed=0, keep_fraction=1.0, stance_tolerance=0.12)
    start = loose.terrain.start
    nominal = np.array([[0.19, 0.147], [0.19, -0.147], [-0.19, 0.147], [-0.19, -0.147]])
    xy = loose.terrain.stones[:, :2]

    def worst(stance):
        feet = xy[list(stance)]
        return float(np.linalg.norm(feet - feet.mean(axis=0) - nominal, axis=1).max())

    assert set(tight.successors(start)) < set(loose.successors(start))
    assert all(worst(st) <= 0.12 for st in tight.successors(start))
    assert any(worst(st) > 0.12 for st in loose.successors(start))


def test_max_backup_finds_a_plan_that_needs_a_detour():
    # Map 2 of the benchmark seeds: the two stones next to the HR goal stone are removed, so HR must come
    # round; about 170 stances per node. Max backup finds it in a few thousand iterations (the mean backup
    # had found nothing after 100 000: it goes breadth first on such wide trees).
    seq = np.random.SeedSequence([0, 0, 2])
    task = SteppingStonesProblem(
        checker=StepChecker(bound=0.3), stance_tolerance=None, reward="euclidean", prune_unreachable=False
    ).sample_task(np.random.default_rng(seq), seed=int(seq.generate_state(1)[0]))
    near = {task.terrain.goal[3] + 1, task.terrain.goal[3] + 9}  # the +y and +x neighbours of the HR goal
    assert near <= set(task.terrain.removed.tolist())
    search = MCTS(
        budget=50, rollout_depth=1, unvisited="greedy", exploration=0.05, backup="max", max_iterations=40_000
    )
    result = search.search(task, None, rng=np.random.default_rng(1))
    assert result.status == "found" and task.jump_list(result.state)[-1] == task.terrain.goal


def test_an_unreachable_goal_gives_no_plan():
    """Row i_x = 6 removed: the front feet (row 5) cannot reach row 7 (one row a jump at most)."""
    checker = StepChecker(bound=1.0)
    task = _task(0, n_removed=0)
    moat = np.arange(6 * 9, 7 * 9)
    ter = dataclasses.replace(task.terrain, removed=moat, n_removed=9, goal=(68, 66, 50, 48))
    problem = SteppingStonesProblem(max_jumps=3, checker=checker)
    blocked = problem.task(ter)
    result = MCTS(budget=20, rollout_depth=1, unvisited="greedy", exploration=0.01).search(
        blocked, None, rng=np.random.default_rng(0)
    )
    assert result.status == "no_plan" and checker.calls == []
    # The same goal without the moat is found.
    open_task = problem.task(dataclasses.replace(ter, removed=np.array([], dtype=int), n_removed=0))
    result = MCTS(budget=20, rollout_depth=1, unvisited="greedy", exploration=0.01).search(
        open_task, None, rng=np.random.default_rng(0)
    )
    assert result.status == "found"


def test_plan_json_names_missing_keys():
    task = _task(0)
    jumps = [task.terrain.start, task.terrain.start, task.terrain.goal]
    with pytest.raises(ValueError, match="reported.planner"):
        plan_json(
            task,
            jumps,
            reported={"found": True, "solve_time_s": 1, "dynamic_checks": 1},
            robot_mass=2.98,
            gait=GAIT,
        )
    with pytest.raises(ValueError, match="gait.mu"):
        gait = {k: v for k, v in GAIT.items() if k != "mu"}
        reported = {"found": True, "solve_time_s": 1, "dynamic_checks": 1, "planner": "x"}
        plan_json(task, jumps, reported=reported, robot_mass=2.98, gait=gait)


@dataclasses.dataclass
class FailedRun:
    feasible: bool
    score: float
    failed_stance: int | None
    time_s: float = 0.0


class FailsAtStance:
    """A stand-in for the physics check whose every run fails while landing on stance ``at`` of the jump
    list (the first searched stance for ``at`` = 2), as a leg striking the stone it lands on does."""

    def __init__(self, at: int) -> None:
        self.at, self.calls = at, []

    def check(self, terrain, jumps, solver):
        self.calls.append([tuple(s) for s in jumps])
        return FailedRun(feasible=False, score=0.0, failed_stance=self.at)


@pytest.mark.parametrize("prune_failed", [None, 0, 1])
def test_a_failure_prunes_every_plan_through_its_stance(prune_failed):
    # The stance graph's defaults (shape filter, graph reward, the fewest jumps): many plans share each
    # first stance (plans up to one jump longer than the fewest). A run that fails on stance j makes the
    # plans through j + prune_failed unsearched.
    checker = FailsAtStance(at=2)
    task = SteppingStonesProblem(prune_failed=prune_failed, gate="off", max_extra_jumps=1).sample_task(
        np.random.default_rng(3), seed=3
    )
    task.checker = checker
    search = MCTS(budget=40, rollout_depth=1, unvisited="greedy", exploration=0.5, time_limit_s=60)
    result = search.search(task, None, rng=np.random.default_rng(0))
    assert result.status == "no_plan" and checker.calls
    prefixes = [tuple(c[2 : 3 + (prune_failed or 0)]) for c in checker.calls]
    if prune_failed is None:  # the search keeps checking plans through stances that already failed
        assert len(set(prefixes)) < len(prefixes)
    else:
        assert len(set(prefixes)) == len(prefixes)  # no prefix checked twice
        assert all(task.is_terminal((task.terrain.start, *p)) for p in prefixes)
        if result.stopped_by == "exhausted":  # every first stance failed: nothing is left to search
            assert len(set(c[2] for c in checker.calls)) == len(task.actions(task.root()))
