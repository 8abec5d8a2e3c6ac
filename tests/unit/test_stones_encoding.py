"""The locomotion policy's samples: base-frame features of a known state, masking, targets, projection."""

import itertools

import numpy as np
import pytest

from contactplan.problems.stepping_stones.encoding import (
    DemonstrationRecorder,
    encode_sample,
    project_to_distinct_stones,
    project_to_stones,
    target_stances,
    to_world,
)
from contactplan.problems.stepping_stones.terrain import generate_terrain


def yaw_quaternion(angle: float) -> np.ndarray:
    return np.array([0.0, 0.0, np.sin(angle / 2), np.cos(angle / 2)])


@pytest.fixture
def terrain():
    return generate_terrain(rng=np.random.default_rng(4), n_removed=12, alpha_xy=0.5)


def state(base, quat, lin=(0.0, 0.0, 0.0), ang=(0.0, 0.0, 0.0)):
    q = np.zeros(19)
    q[:3], q[3:7] = base, quat
    v = np.zeros(18)
    v[:3], v[3:6] = lin, ang
    return q, v


def test_a_base_turned_a_quarter_left_sees_the_world_turned_a_quarter_right(terrain):
    base = np.array([0.3, -0.2, 0.35])
    q, v = state(base, yaw_quaternion(np.pi / 2), lin=(0.4, 0.0, 0.1), ang=(0.0, 0.0, 1.5))
    feet = terrain.stones[list(terrain.start)]
    out = encode_sample(terrain, q, v, feet, terrain.goal)
    # a point 1 m ahead of the base in the world (+x) lies 1 m to the base's right (-y)
    rel = terrain.stones - base
    expected = np.stack([rel[:, 1], -rel[:, 0], rel[:, 2]], axis=1)
    np.testing.assert_allclose(out["stones"], expected, atol=1e-6)
    np.testing.assert_allclose(out["state"][:12].reshape(4, 3), expected[list(terrain.start)], atol=1e-6)
    np.testing.assert_allclose(out["state"][12:], [0.4, 0.0, 0.1, 0.0, 0.0, 1.5], atol=1e-7)  # base frame
    np.testing.assert_allclose(out["goal"].reshape(4, 3), expected[list(terrain.goal)], atol=1e-6)
    assert out["stones"].dtype == np.float32 and out["state"].shape == (18,) and out["goal"].shape == (12,)
    # and back: the base-frame stones map to the world
    np.testing.assert_allclose(to_world(q, out["stones"]), terrain.stones, atol=1e-6)


def test_removed_stones_are_masked_in_place(terrain):
    q, v = state([0.0, 0.0, 0.3], [0.0, 0.0, 0.0, 1.0])
    out = encode_sample(terrain, q, v, np.zeros((4, 3)), terrain.goal)
    assert out["stones"].shape == (terrain.n_stones, 3)
    assert not out["stone_mask"][terrain.removed].any()
    assert out["stone_mask"].sum() == terrain.n_stones - len(terrain.removed)
    # a removed stone keeps its position (masked, not moved)
    r = int(terrain.removed[0])
    np.testing.assert_allclose(out["stones"][r], terrain.stones[r] - [0.0, 0.0, 0.3], atol=1e-6)


def test_targets_are_the_next_two_stances_and_the_goal_repeats_at_the_end():
    jumps = [(1, 2, 3, 4), (1, 2, 3, 4), (5, 6, 7, 8), (9, 10, 11, 12)]
    assert target_stances(jumps, 0) == [(1, 2, 3, 4), (5, 6, 7, 8)]
    assert target_stances(jumps, 2) == [(9, 10, 11, 12), (9, 10, 11, 12)]
    with pytest.raises(ValueError, match="no jump after it"):
        target_stances(jumps, 3)


def test_projection_picks_the_nearest_available_stone_and_reports_the_distance(terrain):
    removed = int(terrain.removed[0])
    free = int(np.flatnonzero(terrain.available)[0])
    points = np.stack([terrain.stones[free] + [0.01, 0.0, 0.0], terrain.stones[removed]])
    ids, err = project_to_stones(terrain, points)
    assert ids[0] == free and err[0] == pytest.approx(0.01)
    # a point on a removed stone goes to an available neighbour, never to the removed stone
    assert ids[1] != removed and terrain.available[ids[1]]
    nearest = np.linalg.norm(terrain.stones[terrain.available] - terrain.stones[removed], axis=1).min()
    assert err[1] == pytest.approx(nearest)


def test_distinct_projection_gives_four_stones_of_least_summed_distance(terrain):
    avail = np.flatnonzero(terrain.available)
    a, b = terrain.stones[avail[0]], terrain.stones[avail[5]]
    # first stance: four feet near four different stones (each foot's nearest), as project_to_stones;
    # second: all four feet on stone a, so each foot alone would land on a
    apart = terrain.stones[list(terrain.start)] + [0.005, -0.003, 0.0]
    crowded = np.stack([a + [0.02, 0.0, 0.0], a, a - [0.01, 0.0, 0.0], b])
    ids, err = project_to_distinct_stones(terrain, np.stack([apart, crowded]))
    alone, alone_err = project_to_stones(terrain, apart)
    np.testing.assert_array_equal(ids[0], alone)
    np.testing.assert_allclose(err[0], alone_err)
    assert len(set(ids[1].tolist())) == 4 and terrain.available[ids[1]].all()
    np.testing.assert_allclose(err[1], np.linalg.norm(crowded - terrain.stones[ids[1]], axis=1))
    # no other choice of four different available stones is nearer in sum (brute force over the four
    # stones nearest to each foot: an optimum uses no other)
    dist = np.linalg.norm(crowded[:, None] - terrain.stones[avail][None], axis=-1)
    near = np.unique(avail[np.argsort(dist, axis=1)[:, :4]])
    best = min(
        np.linalg.norm(crowded - terrain.stones[list(c)], axis=1).sum()
        for c in itertools.permutations(near.tolist(), 4)
    )
    assert err[1].sum() == pytest.approx(best)
    assert ids[1, 3] == avail[5]  # the foot alone near b keeps b


def test_distinct_projection_keeps_each_foot_within_its_step_where_it_can(terrain):
    from contactplan.plans.stepping_stones import MAX_STEP_XY_M

    start = terrain.stones[list(terrain.start)]
    far = start + [0.45, 0.0, 0.0]  # every foot 0.45 m ahead: its nearest stones lie beyond the step
    free, _ = project_to_stones(terrain, far)
    assert (np.linalg.norm(terrain.stones[free, :2] - start[:, :2], axis=1) > MAX_STEP_XY_M).any()
    ids, err = project_to_distinct_stones(terrain, far[None], start, MAX_STEP_XY_M)
    steps = np.linalg.norm(terrain.stones[ids[0], :2] - start[:, :2], axis=1)
    assert (steps <= MAX_STEP_XY_M + 1e-12).all() and len(set(ids[0].tolist())) == 4
    np.testing.assert_allclose(err[0], np.linalg.norm(far - terrain.stones[ids[0]], axis=1))
    # each foot on the available stone nearest its prediction among those within its step (here they
    # differ, so no assignment is needed)
    avail = np.flatnonzero(terrain.available)
    for j in range(4):
        within = avail[np.linalg.norm(terrain.stones[avail, :2] - start[j, :2], axis=1) <= MAX_STEP_XY_M]
        nearest = within[np.argmin(np.linalg.norm(terrain.stones[within] - far[j], axis=1))]
        assert ids[0, j] == nearest
    # without a step bound it is the foot-by-foot projection again
    np.testing.assert_array_equal(project_to_distinct_stones(terrain, far[None])[0][0], free)


def test_the_recorder_writes_base_frame_targets_of_the_plan(terrain):
    class Robot:
        def foot_positions(self, q):
            return terrain.stones[list(terrain.start)]

    jumps = [terrain.start, terrain.start, terrain.goal]
    recorder = DemonstrationRecorder(terrain, Robot())
    q, v = state([0.1, 0.0, 0.3], yaw_quaternion(0.3))
    assert recorder(1, q, v, jumps) is None  # it never changes the plan
    (sample,) = recorder.samples
    assert list(sample["target_index"]) == [*terrain.goal, *terrain.goal]
    np.testing.assert_allclose(
        to_world(q, sample["target"]), terrain.stones[[*terrain.goal, *terrain.goal]], atol=1e-6
    )
    assert int(sample["jump"]) == 1


def test_a_revealing_recorder_gives_the_plan_two_stances_at_a_time(terrain):
    """With ``plan``, each stance start returns the plan's next two stances (the executor began with the
    first alone) and records the same targets as a recorder that saw the whole plan."""

    class Robot:
        def foot_positions(self, q):
            return terrain.stones[list(terrain.start)]

    middle = tuple(int(i) for i in np.asarray(terrain.start) + 9)
    plan = [terrain.start, terrain.start, middle, terrain.goal]
    revealing, whole = (
        DemonstrationRecorder(terrain, Robot(), plan=plan),
        DemonstrationRecorder(terrain, Robot()),
    )
    q, v = state([0.1, 0.0, 0.3], yaw_quaternion(0.3))
    jumps = [terrain.start]
    for s in range(len(plan)):
        ahead = revealing(s, q, v, jumps)
        assert whole(s, q, v, plan) is None
        if s == len(plan) - 1:
            assert ahead is None  # on the goal: nothing after it
            break
        assert ahead == plan[s + 1 : s + 3]
        jumps = jumps[: s + 1] + ahead
    assert len(revealing.samples) == len(whole.samples) == 3
    for a, b in zip(revealing.samples, whole.samples, strict=True):
        np.testing.assert_array_equal(a["target_index"], b["target_index"])
