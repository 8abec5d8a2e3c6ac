"""The cube encoder: shapes and dtypes, the mode window, legal masks, the goal, priors and targets."""

import numpy as np
import pytest

from contactplan.geometry import log6, pose_to_matrix
from contactplan.problems.cube.encoding import (
    MODES,
    N_MODES,
    CubeEncoder,
    action_prior,
    index_mode,
    legal_mask,
    mode_index,
    policy_target,
)
from contactplan.problems.cube.modes import FREE, all_modes
from contactplan.problems.cube.problem import CubeProblem


def make_task(primitives, seed=0, **kwargs):
    problem = CubeProblem(primitives=list(primitives), **kwargs)
    return problem.sample_task(np.random.default_rng(seed), primitives=list(primitives))


def rollout(task, rng, n=None):
    """The states of one random rollout from the root (root included), at most ``n`` steps."""
    state, states = task.root(), [task.root()]
    while not task.is_terminal(state) and (n is None or len(state) < n):
        actions = task.actions(state)
        if not actions:
            break
        state = task.step(state, actions[rng.integers(len(actions))])
        states.append(state)
    return states


def check_fields(enc, sample, batch=None):
    fields = enc.fields()
    assert set(sample) == set(fields)
    for key, (dtype, shape) in fields.items():
        value = sample[key]
        assert isinstance(value, np.ndarray), key
        assert value.dtype == dtype, key
        assert value.shape == ((batch,) if batch is not None else ()) + shape, key


def test_modes_are_fixed_and_index_round_trips():
    assert N_MODES == 31 and MODES == all_modes() and len(set(MODES)) == N_MODES
    for i, m in enumerate(MODES):
        assert mode_index(m) == i and index_mode(i) == m
    assert mode_index([0, FREE]) == mode_index((0, FREE))
    with pytest.raises(ValueError):
        mode_index((1, 1))  # a shared surface
    with pytest.raises(IndexError):
        index_mode(N_MODES)


@pytest.mark.parametrize("kwargs", [{"max_segments": 0}, {"goal_horizon": 0}, {"max_segments": 2.5}])
def test_bad_encoder_settings_are_refused(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        CubeEncoder(**kwargs)


def test_other_finger_counts_are_refused():
    import dataclasses

    task = dataclasses.replace(make_task(["S"]), n_fingers=3)
    with pytest.raises(ValueError, match="2 fingers on 5 surfaces"):
        CubeEncoder().encode(task, task.root())


def test_fields_match_what_encode_returns():
    task = make_task(["SC"])
    enc = CubeEncoder(max_segments=4, goal_horizon=2)
    states = rollout(task, np.random.default_rng(0))
    assert task.is_terminal(states[-1])
    for state in (states[0], states[3], states[-1]):
        check_fields(enc, enc.encode(task, state))
    batch = enc.encode_batch(task, states)
    check_fields(enc, batch, batch=len(states))
    for b, state in enumerate(states):
        one = enc.encode(task, state)
        for key in one:
            np.testing.assert_array_equal(batch[key][b], one[key])
    check_fields(enc, enc.encode_batch(task, []), batch=0)


def test_root_is_empty_and_padded():
    task = make_task(["S"])
    enc = CubeEncoder(max_segments=5)
    x = enc.encode(task, task.root())
    assert x["n_modes"] == 0 and x["progress"] == 0.0
    assert np.all(x["modes"] == -2) and np.all(x["mode_ids"] == -1)
    np.testing.assert_array_equal(x["legal"], legal_mask(task.actions(task.root())))
    assert {MODES[i] for i in np.flatnonzero(x["legal"])} == set(task.actions(task.root()))
    np.testing.assert_allclose(x["pose"], task.trajectory.key_poses[0], atol=1e-6)


def test_window_keeps_the_last_modes():
    task = make_task(["SC", "SC"], contact_duration=3)
    enc = CubeEncoder(max_segments=3)
    states = rollout(task, np.random.default_rng(1), n=7)
    for state in states:
        x = enc.encode(task, state)
        kept = state[-3:] if state else ()
        assert x["n_modes"] == len(kept)
        np.testing.assert_array_equal(x["mode_ids"][: len(kept)], [mode_index(m) for m in kept])
        np.testing.assert_array_equal(x["modes"][: len(kept)], np.array(kept, dtype=int).reshape(-1, 2))
        assert np.all(x["mode_ids"][len(kept) :] == -1) and np.all(x["modes"][len(kept) :] == -2)
        assert x["progress"] == pytest.approx(len(state) / task.n_segments)
        d = task.trajectory.contact_duration
        np.testing.assert_allclose(x["pose"], task.trajectory.pose[len(state) * d], atol=1e-6)
    assert len(states[-1]) == 7 and enc.encode(task, states[-1])["n_modes"] == 3


@pytest.mark.parametrize("primitives", [["S"], ["SC"], ["L"], ["P"], ["SC", "L"]])
def test_legal_matches_the_task_along_rollouts(primitives):
    enc = CubeEncoder(max_segments=6)
    for seed in range(3):
        task = make_task(primitives, seed=seed)
        rng = np.random.default_rng(seed)
        states = rollout(task, rng)
        batch = enc.encode_batch(task, states)
        for b, state in enumerate(states):
            allowed = set(task.actions(state))
            assert {MODES[i] for i in np.flatnonzero(batch["legal"][b])} == allowed
        assert task.is_terminal(states[-1])
        assert not batch["legal"][-1].any() and batch["progress"][-1] == 1.0


@pytest.mark.parametrize("d", [1, 3])
def test_goal_is_zero_while_the_motion_is_static(d):
    task = make_task(["SC"], seed=2, contact_duration=d)  # 3 static segments, then 7 moving
    for h in (1, 2):
        x = CubeEncoder(goal_horizon=h).encode(task, task.root())
        np.testing.assert_array_equal(x["goal"], np.zeros(6))
    x = CubeEncoder(goal_horizon=1).encode(task, ((FREE, FREE),))
    np.testing.assert_array_equal(x["goal"], np.zeros(6))
    assert np.any(CubeEncoder(goal_horizon=3).encode(task, task.root())["goal"] != 0)  # into the motion


@pytest.mark.parametrize("primitive", ["S", "SC", "L", "P"])
@pytest.mark.parametrize("d", [1, 3])
def test_goal_over_a_whole_primitive_is_the_log_of_the_key_poses(primitive, d):
    task = make_task([primitive], seed=3, contact_duration=d)
    k0, k1 = (pose_to_matrix(p) for p in task.trajectory.key_poses)
    expected = log6(np.linalg.inv(k0) @ k1)
    assert np.linalg.norm(expected) > 1e-3
    x = CubeEncoder(goal_horizon=10).encode(task, task.root())  # step 10 d, clipped at the last one
    np.testing.assert_allclose(x["goal"], expected, atol=1e-5)
    state = ((FREE, FREE),) * 2  # the last static segment is next
    x = CubeEncoder(goal_horizon=50).encode(task, state)  # clipped at the end of the motion
    np.testing.assert_allclose(x["goal"], expected, atol=1e-5)
    if d == 1:  # step 2 is the key pose at rest, step 9 the next key pose: no clipping
        x = CubeEncoder(goal_horizon=7).encode(task, state)
        np.testing.assert_allclose(x["goal"], expected, atol=1e-5)


@pytest.mark.parametrize("d", [1, 3])
def test_goal_of_a_chain_spans_each_primitive(d):
    task = make_task(["SC", "L"], seed=4, contact_duration=d)
    k = [pose_to_matrix(p) for p in task.trajectory.key_poses]
    enc = CubeEncoder(goal_horizon=10)
    x = enc.encode_batch(task, [(), ((FREE, FREE),) * 10, ((FREE, FREE),) * 15])
    # step 10 d is the first (static) step of the second primitive: the first key pose, no clipping
    np.testing.assert_allclose(x["goal"][0], log6(np.linalg.inv(k[0]) @ k[1]), atol=1e-5)
    np.testing.assert_allclose(x["goal"][1], log6(np.linalg.inv(k[1]) @ k[2]), atol=1e-5)
    np.testing.assert_allclose(x["pose"][1], task.trajectory.key_poses[1], atol=1e-6)
    T15 = pose_to_matrix(task.trajectory.pose[15 * d])
    np.testing.assert_allclose(x["goal"][2], log6(np.linalg.inv(T15) @ k[2]), atol=1e-5)


def test_action_prior_is_a_distribution_over_legal_modes():
    rng = np.random.default_rng(0)
    for _ in range(20):
        legal = rng.random(N_MODES) < 0.4
        legal[rng.integers(N_MODES)] = True
        logits = rng.normal(size=N_MODES) * 3
        prior = action_prior(logits, legal, logits=True)
        assert set(prior) == {MODES[i] for i in np.flatnonzero(legal)}
        assert sum(prior.values()) == pytest.approx(1.0)
        e = np.exp(logits[legal] - logits[legal].max())
        np.testing.assert_allclose(list(prior.values()), e / e.sum(), rtol=1e-9)
        probs = rng.random(N_MODES)
        prior = action_prior(probs, legal)
        assert sum(prior.values()) == pytest.approx(1.0)
        np.testing.assert_allclose(list(prior.values()), probs[legal] / probs[legal].sum())
    legal = np.zeros(N_MODES, dtype=bool)
    legal[[0, 5]] = True
    probs = np.zeros(N_MODES)
    probs[1] = 1.0  # all mass on an illegal mode: uniform over the legal ones
    assert action_prior(probs, legal) == {MODES[0]: 0.5, MODES[5]: 0.5}
    assert action_prior(probs, [MODES[0], MODES[5]]) == {MODES[0]: 0.5, MODES[5]: 0.5}
    assert action_prior(probs, np.zeros(N_MODES, dtype=bool)) == {}
    with pytest.raises(ValueError, match="logits=True"):
        action_prior(-np.ones(N_MODES), legal)
    with pytest.raises(ValueError):
        action_prior(np.ones(5), legal)


def test_policy_target_round_trips_through_the_prior():
    task = make_task(["SC"])
    enc = CubeEncoder()
    state = rollout(task, np.random.default_rng(2), n=4)[-1]
    x = enc.encode(task, state)
    actions = list(task.actions(state))
    visits = {m: i + 1 for i, m in enumerate(actions)}
    target = policy_target(visits, x["legal"])
    assert target.dtype == np.float32 and target.shape == (N_MODES,)
    assert target.sum() == pytest.approx(1.0) and np.all(target[~x["legal"]] == 0)
    total = sum(visits.values())
    prior = action_prior(target, x["legal"])
    assert prior.keys() == set(actions)
    for m, n in visits.items():
        assert prior[m] == pytest.approx(n / total, rel=1e-6)
        assert target[mode_index(m)] == pytest.approx(n / total)
    uniform = policy_target({}, x["legal"])
    np.testing.assert_allclose(uniform[x["legal"]], 1 / len(actions))
    assert uniform.sum() == pytest.approx(1.0)
    assert not policy_target({}, np.zeros(N_MODES, dtype=bool)).any()
    illegal = MODES[int(np.flatnonzero(~x["legal"])[0])]
    with pytest.raises(ValueError, match="not legal"):
        policy_target({illegal: 3}, x["legal"])


def test_several_goal_horizons_are_the_single_goals_side_by_side():
    task = make_task(["SC", "L"], seed=4, contact_duration=3)
    states = rollout(task, np.random.default_rng(3))
    both = CubeEncoder(goal_horizon=(1, 4, 10)).encode_batch(task, states)
    assert both["goal"].shape == (len(states), 18)
    for j, h in enumerate((1, 4, 10)):
        one = CubeEncoder(goal_horizon=h).encode_batch(task, states)
        np.testing.assert_array_equal(both["goal"][:, 6 * j : 6 * j + 6], one["goal"])
    # a first static segment sees no motion one segment ahead, but the horizons past it do
    root = CubeEncoder(goal_horizon=(1, 4, 10)).encode(task, task.root())["goal"]
    assert not root[:6].any() and np.abs(root[6:12]).max() > 0 and np.abs(root[12:]).max() > 0
