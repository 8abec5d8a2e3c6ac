"""Pieces of the locomotion learning experiments: plans without their in-place start, the stone remover of
the dynamic environment."""

import numpy as np
import pytest

from contactplan.jobs.locomotion import StoneRemover
from contactplan.jobs.stones_policy import canonical
from contactplan.problems.stepping_stones.encoding import encode_sample
from contactplan.problems.stepping_stones.terrain import generate_terrain, terrain_with_goal


def test_a_plan_is_compared_without_its_in_place_start_jumps():
    s, a, b = (1, 2, 3, 4), (5, 6, 7, 8), (9, 10, 11, 12)
    assert canonical([s, s, a, b]) == (a, b) == canonical([s, a, b])
    assert canonical([s, s]) == ()


def test_the_remover_takes_stones_of_the_plan_never_under_the_feet_and_masks_them():
    terrain = generate_terrain(rng=np.random.default_rng(1), n_removed=0)
    start = terrain.start
    here = tuple(i + 9 for i in start)  # the stance the robot stands on now
    candidates = set(start) | set(here) | {10, 11, 12, 13, 14}
    seen = []

    def policy(stance, q, v, jumps):
        # what the policy sees at this call: the mask after the removal
        q0 = np.zeros(19)
        q0[2], q0[6] = 0.3, 1.0  # base 0.3 m up, level
        seen.append(encode_sample(terrain, q0, np.zeros(18), np.zeros((4, 3)), terrain.goal)["stone_mask"])
        return None

    remover = StoneRemover(policy, terrain, candidates, 2, np.random.default_rng(0))
    jumps = [start, here]
    remover(1, np.zeros(19), np.zeros(18), jumps)
    remover(1, np.zeros(19), np.zeros(18), jumps)
    removed = [s for call in remover.removed for s in call]
    assert [len(call) for call in remover.removed] == [2, 2] and len(set(removed)) == 4
    assert not set(removed) & set(here)  # never a stone under the current stance
    assert set(removed) <= candidates
    assert not seen[-1][removed].any() and seen[0].sum() == terrain.n_stones - 2
    # on the goal nothing more is removed
    remover(2, np.zeros(19), np.zeros(18), [start, here, terrain.goal])
    assert len(remover.removed) == 2


def test_jumps_follow_the_search_rules_on_the_stones_left():
    from contactplan.problems.stepping_stones.problem import SteppingStonesProblem

    terrain = generate_terrain(rng=np.random.default_rng(1), n_removed=0)
    task = SteppingStonesProblem(n_removed=0).task(terrain)
    start = terrain.start
    ahead = tuple(i + 9 for i in start)  # one row forward
    assert task.valid_jump(start, start) and task.valid_jump(start, ahead)
    assert not task.valid_jump(start, (ahead[0], ahead[0], ahead[2], ahead[3]))  # two feet on one stone
    assert not task.valid_jump(start, (ahead[1], ahead[0], ahead[2], ahead[3]))  # legs crossed
    assert not task.valid_jump(start, tuple(i + 27 for i in start))  # three rows: beyond the ellipses
    terrain.removed = np.array([ahead[0]])
    assert not task.valid_jump(start, ahead)  # a stone removed since


def _row_ahead():
    """A full map, its task, the start stance, the stance one row ahead and that stance with FL and FR
    swapped (legs crossed)."""
    from contactplan.problems.stepping_stones.problem import SteppingStonesProblem

    terrain = generate_terrain(rng=np.random.default_rng(1), n_removed=0)
    task = SteppingStonesProblem(n_removed=0).task(terrain)
    ahead = tuple(i + 9 for i in terrain.start)
    return terrain, task, terrain.start, ahead, (ahead[1], ahead[0], ahead[2], ahead[3])


def _standing(terrain):
    """A stand-in robot with its feet on the start stones, and a level base 0.3 m up (q: pinocchio's
    free-flyer configuration, identity quaternion): the base frame is the world frame shifted up."""

    class Robot:
        def foot_positions(self, q):
            return terrain.stones[list(terrain.start)]

    q = np.zeros(19)
    q[2], q[6] = 0.3, 1.0
    return Robot(), q


def _planner(model, terrain, task, robot, candidates: int, **options):
    """A PolicyPlanner of ``model`` under the task's kinematic rules, 3 calls at most, no noise generator."""
    from contactplan.searchers.policy import PolicyPlanner

    return PolicyPlanner(
        model,
        terrain,
        robot,
        generator=None,
        steps=None,
        max_calls=3,
        candidates=candidates,
        valid_jump=task.valid_jump,
        **options,
    )


def test_the_planner_keeps_the_candidate_that_obeys_the_rules():
    import torch

    terrain, task, start, ahead, crossed = _row_ahead()

    class TwoCandidates:  # row 0: crossed legs (exactly on the stones), row 1: valid with 5 mm of error
        def sample(self, batch, *, generator=None, steps=None):
            stones = batch["stones"][0]
            rows = [[*crossed, *crossed], [*ahead, *ahead]][: len(batch["stones"])]
            targets = torch.stack([stones[list(r)] for r in rows])
            targets[1:] += 0.005
            return {"targets": targets}

    robot, q = _standing(terrain)
    for candidates, expected in ((2, ahead), (1, crossed)):
        planner = _planner(TwoCandidates(), terrain, task, robot, candidates)
        out = planner(0, q, np.zeros(18), [start])
        assert out == [expected, expected]
        # one candidate: the paper's planner takes it as projected, with no test of the rules
        assert planner.calls[0]["valid"] is (None if candidates == 1 else True)


def test_among_valid_candidates_nearest_takes_the_least_error_and_sampled_the_first_drawn():
    """Two legal candidates: drawn first the row ahead 5 mm off its stones, then the start exactly (a jump
    in place). nearest takes the start (no error), sampled the row ahead (the first legal draw)."""
    import torch

    terrain, task, start, ahead, _ = _row_ahead()

    class TwoLegal:
        def sample(self, batch, *, generator=None, steps=None):
            stones = batch["stones"][0]
            targets = torch.stack([stones[list(s + s)] for s in (ahead, start)])
            targets[0] += 0.005
            return {"targets": targets}

    robot, q = _standing(terrain)
    for choose, expected in (("nearest", start), ("sampled", ahead)):
        planner = _planner(TwoLegal(), terrain, task, robot, 2, choose=choose)
        assert planner(0, q, np.zeros(18), [start]) == [expected, expected], choose
        assert planner.calls[0]["valid"] is True


def test_with_no_valid_candidate_the_planner_stays_takes_the_closest_or_holds_a_legal_first_jump():
    """Every candidate crossing its legs: stay jumps in place, closest takes it, first_jump stays (no
    legal first jump). Candidates whose first jump (one row ahead) is legal and whose second crosses the
    legs: stay jumps in place, first_jump goes one row ahead and holds that stance."""
    import torch

    terrain, task, start, ahead, crossed = _row_ahead()

    def model(stances):
        class Fixed:  # every candidate predicts the same 8 stones
            def sample(self, batch, *, generator=None, steps=None):
                stones = batch["stones"][0]
                return {"targets": torch.stack([stones[list(stances)]] * len(batch["stones"]))}

        return Fixed()

    robot, q = _standing(terrain)
    cases = (
        ("stay", crossed + crossed, [start, start]),
        ("closest", crossed + crossed, [crossed, crossed]),
        ("first_jump", crossed + crossed, [start, start]),
        ("stay", ahead + crossed, [start, start]),
        ("first_jump", ahead + crossed, [ahead, ahead]),
    )
    for on_invalid, predicted, expected in cases:
        planner = _planner(model(predicted), terrain, task, robot, 3, on_invalid=on_invalid)
        assert planner(0, q, np.zeros(18), [start]) == expected, (on_invalid, predicted)
        assert planner.calls[0]["valid"] is False


def test_stance_projection_lands_on_a_whole_stance_one_jump_away():
    """Predictions 6 cm off the row ahead, the FL foot halfway to its neighbour: foot by foot, FL may land
    on the wrong stone; projected as a stance, both stances are legal jumps and the first is the row ahead."""
    from contactplan.problems.stepping_stones.problem import SteppingStonesProblem
    from contactplan.searchers.policy import PolicyPlanner

    terrain = generate_terrain(rng=np.random.default_rng(1), n_removed=0)
    task = SteppingStonesProblem(n_removed=0).task(terrain)
    start = terrain.start
    ahead = tuple(i + 9 for i in start)

    class Off:
        def sample(self, batch, *, generator=None, steps=None):
            stones = batch["stones"][0]
            targets = stones[list(ahead + ahead)].clone()
            targets[0, 1] += 0.07  # FL halfway towards the next stone in y (base frame = world here)
            return {"targets": targets[None]}

    robot, q = _standing(terrain)
    planner = PolicyPlanner(
        Off(), terrain, robot, generator=None, steps=None, max_calls=3, next_stances=task.next_stances
    )
    first, second = planner(0, q, np.zeros(18), [start])
    assert first == ahead and task.valid_jump(start, first) and task.valid_jump(first, second)
    assert any(tuple(s) == ahead for s in task.next_stances(start))
    terrain.removed = np.append(terrain.removed, ahead[0]).astype(int)  # a stone of it removed: never used
    assert not any(ahead[0] in s for s in task.next_stances(start))


def test_distinct_projection_puts_two_feet_predicted_on_one_stone_on_two_stones():
    """FL and FR both predicted on FL's stone of the row ahead: foot by foot the stance repeats a stone
    (which the plan format refuses); with ``distinct`` FR goes to the next nearest stone."""
    from contactplan.searchers.policy import PolicyPlanner

    terrain = generate_terrain(rng=np.random.default_rng(1), n_removed=0)
    start = terrain.start
    ahead = tuple(i + 9 for i in start)

    class Crowded:
        def sample(self, batch, *, generator=None, steps=None):
            stones = batch["stones"][0]
            targets = stones[list(ahead + ahead)].clone()
            targets[1] = targets[5] = targets[0]  # FR on FL's stone, in both stances
            return {"targets": targets[None]}

    robot, q = _standing(terrain)
    for distinct in (False, True):
        planner = PolicyPlanner(
            Crowded(), terrain, robot, generator=None, steps=None, max_calls=3, distinct=distinct
        )
        first, second = planner(0, q, np.zeros(18), [start])
        assert first == second and first[0] == ahead[0] and first[2:] == ahead[2:]
        assert (first[1] == ahead[0]) is not distinct, distinct
    # FR's stone: the nearest to FL's stone, and the error it reports is that distance
    others = [i for i in np.flatnonzero(terrain.available) if i != ahead[0]]
    gaps = np.linalg.norm(terrain.stones[others] - terrain.stones[ahead[0]], axis=1)
    assert planner.calls[0]["projection_m"][1] == pytest.approx(gaps.min())


def test_with_two_stances_per_call_the_planner_asks_every_other_stance():
    """A model that walks one row per stance: with stances_per_call=2 the stance after a call keeps the
    call's second stance (no call), unless one of its stones has vanished; 1 asks at every stance."""
    import torch

    from contactplan.searchers.policy import PolicyPlanner

    base = generate_terrain(rng=np.random.default_rng(1), n_removed=0)
    rows = [tuple(i + 9 * k for i in base.start) for k in range(4)]
    terrain = terrain_with_goal(base, rows[3])
    start = terrain.start

    class Walk:  # the next two rows ahead of the stance the feet stand on
        def sample(self, batch, *, generator=None, steps=None):
            feet = batch["state"][0, :12].reshape(4, 3)
            stones = batch["stones"][0]
            k = int(torch.argmin(torch.linalg.norm(stones[[r[0] for r in rows]] - feet[0], dim=1)))
            return {"targets": stones[list(rows[k + 1] + rows[k + 2])][None]}

    class Robot:
        def __init__(self):
            self.at = 0

        def foot_positions(self, q):
            return terrain.stones[list(rows[self.at])]

    q = np.zeros(19)
    q[2], q[6] = 0.3, 1.0
    for per_call, asked in ((1, [0, 1]), (2, [0])):
        robot = Robot()
        planner = PolicyPlanner(
            Walk(), terrain, robot, generator=None, steps=None, max_calls=5, stances_per_call=per_call
        )
        jumps = [start] + planner(0, q, np.zeros(18), [start])
        assert jumps == rows[:3]
        robot.at = 1
        ahead = planner(1, q, np.zeros(18), jumps)
        assert [c["stance"] for c in planner.calls] == asked
        assert ahead == (None if per_call == 2 else [rows[2], rows[3]])
    # a stone of the kept stance vanishes: the planner asks again
    terrain.removed = np.append(terrain.removed, rows[2][0]).astype(int)
    assert planner(1, q, np.zeros(18), jumps) is not None
    assert [c["stance"] for c in planner.calls] == [0, 1]


def test_the_planner_prefers_the_candidate_whose_legs_pass():
    """Two candidates that both obey the jump rules: the closer one fails ``legs_ok``, so the other is kept;
    with no valid candidate passing, the legs test is not what decides."""
    import torch

    from contactplan.searchers.policy import PolicyPlanner

    terrain = generate_terrain(rng=np.random.default_rng(1), n_removed=0)
    start = terrain.start
    ahead, further = tuple(i + 9 for i in start), tuple(i + 18 for i in start)

    class TwoCandidates:  # row 0: exactly on the stones, row 1: 5 mm off
        def sample(self, batch, *, generator=None, steps=None):
            stones = batch["stones"][0]
            targets = torch.stack([stones[list(ahead + further)], stones[list(ahead + ahead)]])
            targets[1] += 0.005
            return {"targets": targets}

    robot, q = _standing(terrain)
    for legs_ok, expected in ((lambda s: tuple(s[1]) != further, [ahead, ahead]), (None, [ahead, further])):
        planner = PolicyPlanner(
            TwoCandidates(),
            terrain,
            robot,
            generator=None,
            steps=None,
            max_calls=3,
            candidates=2,
            valid_jump=lambda a, b: True,
            legs_ok=legs_ok,
        )
        assert planner(0, q, np.zeros(18), [start]) == expected


def test_the_planner_asks_nothing_past_its_deadline():
    import time

    from contactplan.searchers.policy import PolicyPlanner

    terrain = generate_terrain(rng=np.random.default_rng(1), n_removed=0)

    class Never:
        def sample(self, batch, *, generator=None, steps=None):
            raise AssertionError("asked past the deadline")

    planner = PolicyPlanner(
        Never(), terrain, None, generator=None, steps=None, max_calls=5, deadline=time.perf_counter() - 1.0
    )
    assert planner(0, np.zeros(19), np.zeros(18), [terrain.start]) is None and planner.calls == []


def test_the_planner_builds_its_denoiser_once_per_batch_size(tmp_path):
    import torch

    from contactplan.learning.checkpoint import model_config_of, save_checkpoint
    from contactplan.models.unet1d import build
    from contactplan.searchers.policy import PolicySearch

    torch.manual_seed(0)
    model = build(widths=(16, 32), n_groups=4)
    for p in model.parameters():  # the zero-initialised last layer would make every step the same
        p.data.normal_(0.0, 0.1)
    path = save_checkpoint(
        tmp_path / "u.pt", model_name="unet1d", model_config=model_config_of(model), model=model
    )
    search = PolicySearch(checkpoint=str(path))
    batch = search.model.example_batch(3, generator=torch.Generator().manual_seed(1))
    eager = search.model.sample(batch, generator=torch.Generator().manual_seed(2), steps=5)["targets"]
    denoiser = search.denoiser(batch)
    assert denoiser is not None and search.denoiser(batch) is denoiser  # built once per batch size
    fast = search.model.sample(batch, generator=torch.Generator().manual_seed(2), steps=5, unet=denoiser)
    torch.testing.assert_close(fast["targets"], eager, rtol=1e-4, atol=1e-5)
    assert PolicySearch(checkpoint=str(path), runtime="eager").denoiser(batch) is None
    with pytest.raises(ValueError, match="runtime"):
        PolicySearch(checkpoint=str(path), runtime="tensorrt")


def test_snap_needs_a_diffusion_checkpoint(tmp_path):
    from contactplan.learning.checkpoint import model_config_of, save_checkpoint
    from contactplan.models.mlp import build
    from contactplan.searchers.policy import PolicySearch

    model = build()
    path = save_checkpoint(
        tmp_path / "m.pt", model_name="mlp", model_config=model_config_of(model), model=model
    )
    with pytest.raises(ValueError, match="^searcher.snap is true, .* not a diffusion model"):
        PolicySearch(checkpoint=str(path), snap=True)


def test_the_experiments_sample_with_the_first_step_count():
    from omegaconf import OmegaConf

    from contactplan.config import make_config
    from contactplan.jobs.locomotion import LocomotionComponents
    from contactplan.jobs.stones_policy import StonesPolicyJobConfig, _policy_comp

    job = make_config(StonesPolicyJobConfig, OmegaConf.create({"sampling_steps": [4, 2]}), path="job")
    comp = LocomotionComponents(None, None, None, None, None, object(), "mcts", None)
    checkpoint = "checkpoints/stones_unet1d_multimod.pt"
    assert _policy_comp(comp, "Diffusion", checkpoint, job).searcher.cfg.sampling_steps == 4
    assert _policy_comp(comp, "Diffusion", checkpoint, job, 2).searcher.cfg.sampling_steps == 2


@pytest.mark.parametrize(
    ("key", "value"),
    [("choose", "bogus"), ("on_invalid", "bogus"), ("projection", "bogus"), ("stances_per_call", 3)],
)
def test_a_bad_planner_choice_is_refused_by_its_job_key(key: str, value) -> None:
    from omegaconf import OmegaConf

    from contactplan.config import ConfigError, make_config
    from contactplan.jobs.stones_policy import StonesPolicyJobConfig

    with pytest.raises(ConfigError, match=f"^job.{key} must be one of"):
        make_config(StonesPolicyJobConfig, OmegaConf.create({key: value}), path="job")
