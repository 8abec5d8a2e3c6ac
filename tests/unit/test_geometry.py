"""SE(3) helpers: pose round trips, quintic scaling, screw-motion derivatives against finite differences."""

import numpy as np
import pytest

from contactplan.geometry import exp3, matrix_to_pose, pose_to_matrix, quintic, screw_motion, skew


def test_pose_round_trip_and_bad_pose():
    pose = np.array([0.1, -0.2, 0.05, 0.0, 0.0, np.sin(0.3), np.cos(0.3)])
    assert np.allclose(matrix_to_pose(pose_to_matrix(pose)), pose)
    with pytest.raises(ValueError, match="unit-norm"):
        pose_to_matrix(np.array([0, 0, 0, 0, 0, 0, 2.0]))


def test_quintic_boundary_values():
    s, ds, dds = quintic(np.array([0.0, 0.5, 1.0]))
    assert np.allclose(s, [0, 0.5, 1]) and np.allclose(ds[[0, 2]], 0) and np.allclose(dds, 0)


def test_skew_is_cross_product():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 5, 3))
    assert np.allclose(np.einsum("kij,kj->ki", skew(a), b), np.cross(a, b))


def test_screw_motion_derivatives_match_finite_differences():
    T0 = np.eye(4)
    T0[:3, 3] = [0.02, -0.01, 0.05]
    T1 = np.eye(4)
    T1[:3, :3] = exp3(np.array([0.1, -0.4, 0.7]))
    T1[:3, 3] = [0.07, 0.03, 0.09]
    tau = np.linspace(0.0, 1.0, 2001)
    duration = 0.7
    m = screw_motion(T0, T1, tau, duration)
    h = duration * (tau[1] - tau[0])
    p = m["T"][:, :3, 3]
    assert np.allclose(m["T"][-1], T1, atol=1e-9)
    assert np.allclose(np.gradient(p, h, axis=0)[5:-5], m["v"][5:-5], atol=1e-5)
    assert np.allclose(np.gradient(m["v"], h, axis=0)[5:-5], m["a"][5:-5], atol=1e-4)
    assert np.allclose(np.gradient(m["w"], h, axis=0)[5:-5], m["dw"][5:-5], atol=1e-4)
    # angular velocity from the rotation: Ṙ Rᵀ = [ω]×
    R = m["T"][:, :3, :3]
    Rdot = np.gradient(R, h, axis=0)
    W = np.einsum("kij,klj->kil", Rdot, R)
    assert np.allclose(W[100:-100, 2, 1], m["w"][100:-100, 0], atol=1e-5)
