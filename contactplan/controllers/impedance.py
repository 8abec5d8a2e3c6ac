"""Fingertip impedance control of the two fingers (paper eq. 3) with gravity compensation."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from contactplan.config import configure, require

if TYPE_CHECKING:
    from contactplan.robots.two_fingers import TwoFingerPlatform


def _gains(values: Any, key: str, *, positive: bool) -> np.ndarray:
    g = np.asarray(values, dtype=float).reshape(-1)
    ok = g.shape == (3,) and bool(np.all(np.isfinite(g))) and bool(np.all(g > 0 if positive else g >= 0))
    require(
        ok, key, f"must be 3 {'positive' if positive else 'non-negative'} gains [x, y, z], got {values!r}"
    )
    return g


@dataclass(frozen=True, kw_only=True)
class ImpedanceConfig:
    """Gains of :class:`ImpedanceController` (``job.controller``); the same for every primitive and finger."""

    stiffness: list[float] = field(default_factory=lambda: [300.0, 300.0, 300.0])  # N/m, K (diagonal, world)
    damping: list[float] = field(default_factory=lambda: [8.0, 8.0, 8.0])  # N.s/m, D (diagonal, world)
    gravity_compensation: bool = True  # add the torques that hold the links against gravity

    def __post_init__(self) -> None:
        _gains(self.stiffness, "stiffness", positive=True)
        _gains(self.damping, "damping", positive=False)


class ImpedanceController:
    """tau = J^T (K (r_c - r) + D (rdot_c - rdot) + f_c) + g(q) for each fingertip (paper eq. 3).

    r is the fingertip (``TIP_FRAME``, the centre of the tip sphere) in the world frame, J its translational
    Jacobian (3, 3), g(q) the gravity torques of the finger's links (``TwoFingerPlatform.gravity_torque``).
    The references come from the plan: r_c is where the tip centre should be (on a contact: the planned
    contact point moved out by the tip radius along the surface normal), rdot_c its velocity and f_c the
    planned force that the finger applies to the object. All vectors are world frame, SI units.

    Args:
        cfg: the gains (``ImpedanceConfig``; or its keys as keywords).
        robot: the two-finger platform (kinematics and link masses).
    """

    def __init__(
        self, cfg: ImpedanceConfig | None = None, *, robot: TwoFingerPlatform, **params: Any
    ) -> None:
        cfg = configure(ImpedanceConfig, cfg, params)
        self.cfg = cfg
        self.robot = robot
        self.K = np.diag(_gains(cfg.stiffness, "stiffness", positive=True))
        self.D = np.diag(_gains(cfg.damping, "damping", positive=False))

    def tip_state(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tip positions (2, 3) m, tip velocities (2, 3) m/s and Jacobians (2, 3, 3), world frame."""
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        tips, vels, jacs = np.empty((2, 3)), np.empty((2, 3)), np.empty((2, 3, 3))
        for i in range(2):
            tips[i], jacs[i] = self.robot.tip_jacobian(i, q[i])
            vels[i] = jacs[i] @ dq[i]
        return tips, vels, jacs

    def torques(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        r_c: np.ndarray,
        rdot_c: np.ndarray,
        f_c: np.ndarray,
        *,
        tip_state: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """Joint torques of eq. 3 for both fingers.

        Args:
            q, dq: (2, 3) joint positions (rad) and velocities (rad/s).
            r_c: (2, 3) desired tip positions, world frame, m.
            rdot_c: (2, 3) desired tip velocities, world frame, m/s.
            f_c: (2, 3) feed-forward forces of the tips on the object, world frame, N (zero when free).
            tip_state: ``tip_state(q, dq)`` when the caller already has it (saves recomputing it).

        Returns:
            (2, 3) joint torques, N.m.

        Raises:
            ValueError: an argument is not a finite (2, 3) array (named).
        """
        args = {"q": q, "dq": dq, "r_c": r_c, "rdot_c": rdot_c, "f_c": f_c}
        for name, value in args.items():
            a = np.asarray(value, dtype=float)
            if a.shape != (2, 3) or not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must be a finite (2, 3) array, got shape {a.shape}")
        q = np.asarray(q, dtype=float)
        tips, vels, jacs = self.tip_state(q, dq) if tip_state is None else tip_state
        force = (np.asarray(r_c) - tips) @ self.K.T + (np.asarray(rdot_c) - vels) @ self.D.T + np.asarray(f_c)
        tau = np.einsum("fij,fi->fj", jacs, force)  # J^T F per finger
        if self.cfg.gravity_compensation:
            tau += np.array([self.robot.gravity_torque(i, q[i]) for i in range(2)])
        return tau
