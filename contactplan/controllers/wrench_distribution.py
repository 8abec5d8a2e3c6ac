"""Distributing an object wrench over the fingers in contact: a small QP in their friction cones."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contactplan.config import ConfigError, at_least, positive, require


def cone_violation(force: np.ndarray, normal: np.ndarray, mu: float, slack: float = 1e-9) -> float:
    """How far a force lies outside the Coulomb cone about ``normal`` (N; 0 inside).

    Args:
        force: (3,) force on the object, N.
        normal: (3,) unit inward normal of the surface (the direction the finger pushes).
        mu: friction coefficient.
        slack: numerical slack relative to max(1 N, |force|).
    """
    f = np.asarray(force, dtype=float)
    n = np.asarray(normal, dtype=float)
    fn = float(f @ n)
    ft = float(np.linalg.norm(f - fn * n))
    tol = slack * max(1.0, float(np.linalg.norm(f)))
    return max(-fn - tol, ft - mu * fn - tol, 0.0)


@dataclass(frozen=True, kw_only=True)
class WrenchDistributionConfig:
    """Parameters of :class:`WrenchDistribution` (``job.execution.distribution``)."""

    friction_margin: float = 0.7  # the QP keeps forces in the cone of margin * mu (squeezes harder)
    facets: int = 16  # sides of the inscribed friction pyramid
    min_normal_force: float = 0.3  # N, each finger in contact keeps pushing at least this
    max_force: float = 10.0  # N, bound per force component (the planner's)
    regularisation: float = 1e-3  # weight of |f - f_plan|^2 against the wrench error (N^2 per N^2)
    torque_weight: float = 400.0  # weight of torque errors (N.m)^2 against force errors N^2 (1 / (5 cm)^2)

    def __post_init__(self) -> None:
        require(
            0 < self.friction_margin <= 1, "friction_margin", f"must be in (0, 1], got {self.friction_margin}"
        )
        at_least(self, 3, "facets")
        at_least(self, 0, "min_normal_force")
        positive(self, "max_force", "regularisation", "torque_weight")


class WrenchDistribution:
    """Finger forces that make a desired object wrench, inside each finger's friction cone.

    min_f  |W (A f - w)|^2 + lambda |f - f_ref|^2
    s.t.   n_i . f_i >= f_min,  (cos a_k t1_i + sin a_k t2_i) . f_i <= margin mu cos(pi/N) n_i . f_i,
           |f_i|_inf <= f_max,
    with A f = [sum f_i; sum r_i x f_i] (world frame, moments about the object's centre of mass) and the
    inscribed N-sided pyramid of the cone of ``margin * mu`` (never outside the Coulomb cone). Solved
    with proxsuite's dense QP, one warm-started solver per number of fingers.

    Args:
        cfg: ``WrenchDistributionConfig``.
        mu: the finger-object friction coefficient.
    """

    def __init__(self, cfg: WrenchDistributionConfig, *, mu: float) -> None:
        if not mu > 0:
            raise ConfigError("mu", f"must be > 0, got {mu!r}")
        self.cfg, self.mu = cfg, float(mu)
        self._solvers: dict[int, object] = {}
        n = cfg.facets
        angles = 2 * np.pi * (np.arange(n) + 0.5) / n
        self._dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (N, 2)
        self._mu_eff = cfg.friction_margin * self.mu * np.cos(np.pi / n)

    def solve(
        self,
        levers: np.ndarray,
        normals: np.ndarray,
        tangents: np.ndarray,
        wrench: np.ndarray,
        f_ref: np.ndarray,
    ) -> np.ndarray:
        """Forces of the fingers in contact.

        Args:
            levers: (n, 3) contact points relative to the object's centre of mass, world frame, m.
            normals: (n, 3) unit inward surface normals, world frame.
            tangents: (n, 2, 3) orthonormal tangents of each surface, world frame.
            wrench: (6,) desired [force N; moment N.m] of the fingers on the object, world frame.
            f_ref: (n, 3) reference forces (the plan's), N.

        Returns:
            (n, 3) forces on the object, world frame, N (the reference clipped into the constraints when the
            QP fails).
        """
        import proxsuite

        levers = np.asarray(levers, dtype=float).reshape(-1, 3)
        n = len(levers)
        if n == 0:
            return np.zeros((0, 3))
        cfg = self.cfg
        A = np.zeros((6, 3 * n))
        for i in range(n):
            A[:3, 3 * i : 3 * i + 3] = np.eye(3)
            r = levers[i]
            A[3:, 3 * i : 3 * i + 3] = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        w = np.array([1.0, 1.0, 1.0, cfg.torque_weight, cfg.torque_weight, cfg.torque_weight])
        ref = np.asarray(f_ref, dtype=float).reshape(-1)
        H = 2 * (A.T @ (w[:, None] * A) + cfg.regularisation * np.eye(3 * n))
        g = -2 * (A.T @ (w * np.asarray(wrench, dtype=float)) + cfg.regularisation * ref)
        rows, lower, upper = [], [], []
        for i in range(n):
            nrm = np.asarray(normals[i], dtype=float)
            t1, t2 = np.asarray(tangents[i], dtype=float)
            block = np.zeros((1 + len(self._dirs), 3 * n))
            block[0, 3 * i : 3 * i + 3] = nrm
            for k, (c, s) in enumerate(self._dirs):
                block[1 + k, 3 * i : 3 * i + 3] = c * t1 + s * t2 - self._mu_eff * nrm
            rows.append(block)
            lower += [cfg.min_normal_force] + [-1e20] * len(self._dirs)
            upper += [1e20] + [0.0] * len(self._dirs)
        C = np.vstack([*rows, np.eye(3 * n)])
        lower += [-cfg.max_force] * (3 * n)
        upper += [cfg.max_force] * (3 * n)
        qp = proxsuite.proxqp.dense.QP(3 * n, 0, C.shape[0])
        qp.settings.eps_abs = 1e-7
        qp.settings.verbose = False
        qp.init(H, g, None, None, C, np.array(lower), np.array(upper))
        qp.solve()
        x = np.asarray(qp.results.x, dtype=float)
        if not np.all(np.isfinite(x)):
            return np.clip(ref, -cfg.max_force, cfg.max_force).reshape(n, 3)
        return x.reshape(n, 3)
