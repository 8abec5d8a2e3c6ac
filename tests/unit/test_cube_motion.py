"""Desired motions: primitive ranges, pivot keeps its edge, lifts leave the ground, horizons, seeds."""

import numpy as np
import pytest

from contactplan.geometry import pose_to_matrix
from contactplan.problems.cube.box import Box
from contactplan.problems.cube.dynamics import object_dynamics
from contactplan.problems.cube.motion import (
    PRIMITIVES,
    classify_primitive,
    desired_trajectory,
    primitive_transform,
    sample_key_poses,
)

BOX = Box()


def _corners_z(traj):
    return np.einsum("tij,cj->tci", traj.R, BOX.corners)[..., 2] + traj.position[:, None, 2]


@pytest.mark.parametrize("prim", PRIMITIVES)
def test_sampled_tasks_stay_in_bounds_and_are_named_back(prim):
    rng = np.random.default_rng(1)
    for _ in range(20):
        poses = sample_key_poses(rng, [prim], BOX)
        assert np.all(np.abs(poses[:, :2]) <= 0.08 + 1e-12)
        assert classify_primitive(pose_to_matrix(poses[0]), pose_to_matrix(poses[1])) == prim


def test_other_seeds_give_other_tasks():
    a = sample_key_poses(np.random.default_rng(0), ["SC"], BOX)
    b = sample_key_poses(np.random.default_rng(1), ["SC"], BOX)
    assert not np.allclose(a, b)


def test_pivot_keeps_its_edge_on_the_ground():
    poses = sample_key_poses(np.random.default_rng(3), ["P"], BOX)
    traj = desired_trajectory(poses)
    z = _corners_z(traj)
    # corners 2, 3 are the +x bottom edge
    assert np.allclose(z[:, 2:], 0.0, atol=1e-9)
    assert np.all(z[-1, :2] > 0.001)
    dyn = object_dynamics(BOX, traj)
    assert dyn.env_active[:, 2:].all() and not dyn.env_slide[:, 2:].any()


def test_lift_leaves_the_ground_and_static_modes_stick():
    T = np.eye(4)
    T[2, 3] = 0.05
    lift = T @ primitive_transform("L", {"dz": 0.08}, BOX.half_size)
    traj = desired_trajectory(np.stack([np.r_[0, 0, 0.05, 0, 0, 0, 1.0], np.r_[lift[:3, 3], 0, 0, 0, 1.0]]))
    dyn = object_dynamics(BOX, traj)
    assert dyn.env_active[:3].all() and not dyn.env_slide[:3].any()
    assert not dyn.env_active[4:].any()


@pytest.mark.parametrize("d", [1, 3])
def test_horizon_is_ten_segments_of_d_steps_per_primitive(d):
    poses = sample_key_poses(np.random.default_rng(0), ["SC", "SC"], BOX)
    traj = desired_trajectory(poses, contact_duration=d)
    assert traj.n_steps == 20 * d and traj.n_segments == 20
    zero = traj.zero_acceleration()
    # each primitive: static segments and its last step have zero acceleration, the motion does not
    assert zero[: 3 * d].all() and zero[10 * d - 1] and not zero[3 * d : 10 * d - 1].any()
    assert np.allclose(traj.pose[10 * d - 1], poses[1], atol=1e-9)


def test_desired_wrench_of_a_box_at_rest_is_its_weight():
    traj = desired_trajectory(np.stack([np.r_[0, 0, 0.05, 0, 0, 0, 1.0]] * 2))
    dyn = object_dynamics(BOX, traj)
    assert np.allclose(dyn.wrench, [0, 0, BOX.mass * BOX.gravity, 0, 0, 0])
