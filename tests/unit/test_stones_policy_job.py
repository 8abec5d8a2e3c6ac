"""Pieces of the locomotion learning experiments: plans without their in-place start, the stone remover of
the dynamic environment."""

import numpy as np

from contactplan.jobs.stones_policy import StoneRemover, canonical
from contactplan.problems.stepping_stones.encoding import encode_sample
from contactplan.problems.stepping_stones.terrain import generate_terrain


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
