"""SE(3) helpers on pinocchio: poses as [x, y, z, qx, qy, qz, qw], screw interpolation, time scaling."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def _pin():
    import pinocchio as pin

    return pin


def pose_to_matrix(pose: np.ndarray) -> np.ndarray:
    """(7,) pose [x, y, z, qx, qy, qz, qw] -> (4, 4) homogeneous transform (frame -> world)."""
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (7,) or not np.all(np.isfinite(pose)):
        raise ValueError(f"a pose is 7 finite numbers [x, y, z, qx, qy, qz, qw], got {pose!r}")
    if abs(np.linalg.norm(pose[3:]) - 1.0) > 1e-6:
        raise ValueError(f"pose quaternion {pose[3:].tolist()} is not unit-norm")
    return _pin().XYZQUATToSE3(pose).homogeneous


def quat_to_matrix(quat_xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion [qx, qy, qz, qw] (normalised here); NumPy, for hot loops."""
    return unit_quat_matrix(np.asarray(quat_xyzw, dtype=float) / np.linalg.norm(quat_xyzw))


def unit_quat_matrix(quat_xyzw: Sequence[float]) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion [qx, qy, qz, qw], not normalised (the simulators' and the
    controller's per-step calls: their quaternions are unit already)."""
    x, y, z, w = quat_xyzw
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_pose(T: np.ndarray) -> np.ndarray:
    """(4, 4) homogeneous transform -> (7,) pose [x, y, z, qx, qy, qz, qw] with qw >= 0."""
    pin = _pin()
    pose = np.array(pin.SE3ToXYZQUAT(pin.SE3(np.asarray(T, dtype=float))))
    if pose[6] < 0:
        pose[3:] *= -1
    return pose


def log6(T: np.ndarray) -> np.ndarray:
    """SE(3) logarithm of a (4, 4) transform: the body twist [v, ω] (6,) with exp6(twist) = T."""
    pin = _pin()
    return np.array(pin.log6(pin.SE3(np.asarray(T, dtype=float))).vector)


def exp6(twist: np.ndarray) -> np.ndarray:
    """SE(3) exponential of a twist [v, ω] (6,) -> (4, 4) transform."""
    return _pin().exp6(np.asarray(twist, dtype=float)).homogeneous


def exp3(omega: np.ndarray) -> np.ndarray:
    """SO(3) exponential of a rotation vector (3,) (rad) -> (3, 3) rotation matrix."""
    return np.array(_pin().exp3(np.asarray(omega, dtype=float)))


def log3(R: np.ndarray) -> np.ndarray:
    """SO(3) logarithm of a (3, 3) rotation matrix -> rotation vector (3,) (rad)."""
    return np.array(_pin().log3(np.asarray(R, dtype=float)))


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices [v]× of vectors v (..., 3) -> (..., 3, 3), so that [v]× w = v × w."""
    v = np.asarray(v, dtype=float)
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def quintic(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic time scaling s = 10τ³ − 15τ⁴ + 6τ⁵ on τ ∈ [0, 1] and its derivatives ds/dτ, d²s/dτ²."""
    tau = np.asarray(tau, dtype=float)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = 30 * tau**2 - 60 * tau**3 + 30 * tau**4
    dds = 60 * tau - 180 * tau**2 + 120 * tau**3
    return s, ds, dds


def screw_motion(T0: np.ndarray, T1: np.ndarray, tau: np.ndarray, duration: float) -> dict[str, np.ndarray]:
    """Sample the screw motion T(τ) = T0 · exp6(s(τ) · log6(T0⁻¹ T1)) with quintic time scaling.

    Args:
        T0, T1: (4, 4) start and end poses (body -> world).
        tau: (K,) normalised times in [0, 1].
        duration: seconds that τ = 0 -> 1 takes.

    Returns:
        "T" (K, 4, 4) poses; world-frame "v" (K, 3) linear velocity of the body origin (the centre of mass),
        "w" (K, 3) angular velocity, "a" (K, 3) linear and "dw" (K, 3) angular acceleration (m, s, rad).
        With body twist ξ = (ν, ω_b): body velocity ṡ ξ, so a = R(ṡ² ω_b × ν + s̈ ν) and dw = R s̈ ω_b.
    """
    xi = log6(np.linalg.inv(T0) @ T1)
    nu, om = xi[:3], xi[3:]
    s, ds, dds = quintic(tau)
    sdot, sddot = ds / duration, dds / duration**2
    T = np.stack([T0 @ exp6(si * xi) for si in s])
    R = T[:, :3, :3]
    v = np.einsum("kij,j->ki", R, nu) * sdot[:, None]
    w = np.einsum("kij,j->ki", R, om) * sdot[:, None]
    a = (
        np.einsum("kij,j->ki", R, np.cross(om, nu)) * (sdot**2)[:, None]
        + np.einsum("kij,j->ki", R, nu) * sddot[:, None]
    )
    dw = np.einsum("kij,j->ki", R, om) * sddot[:, None]
    return {"T": T, "v": v, "w": w, "a": a, "dw": dw}
