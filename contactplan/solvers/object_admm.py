"""Biconvex ADMM over contact locations and forces that checks one finger contact sequence on an object."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from contactplan.config import at_least, configure, positive, require
from contactplan.geometry import skew
from contactplan.problems.cube.dynamics import ObjectDynamics
from contactplan.registry import SOLVERS

FREE = -1
CONE_MARGIN = 1e-6  # relative: forces are projected onto cones of friction coefficient μ (1 − margin)


@dataclass
class ObjectSolution:
    """Contact forces and locations for one contact sequence.

    Attributes:
        surfaces: (T, F) surface index per step and finger, -1 where the finger is free.
        points: (T, F, 3) contact points, object frame (NaN where free); constant over a contact run.
        forces: (T, F, 3) finger forces on the object, world frame, N (zero where free).
        env_forces: (T, C, 3) ground forces at the bottom corners, world frame, N (zero where inactive).
        force_residual, torque_residual: (T,) ‖Σf − f_des‖ (N) and ‖Σ r×f − τ_des‖ (N·m) per step.
        converged: both residuals are below the solver tolerances at every step.
        iterations: ADMM iterations run.
        primal_residual, dual_residual: the last ADMM residuals (weighted dynamics and consensus).
        time_s: wall time of the solve.
    """

    surfaces: np.ndarray
    points: np.ndarray
    forces: np.ndarray
    env_forces: np.ndarray
    force_residual: np.ndarray
    torque_residual: np.ndarray
    converged: bool
    iterations: int
    primal_residual: float
    dual_residual: float
    time_s: float
    stats: dict[str, float] = field(default_factory=dict)


@dataclass
class _TaskSetup:
    """Per-task matrices, built once and reused by every candidate sequence of that task."""

    dyn: ObjectDynamics
    env_cols: np.ndarray  # (T, 6, 3C) weighted wrench of the ground force variables
    target: np.ndarray  # (T, 6) weighted desired wrench
    env_kind: np.ndarray  # (T, C) 0 inactive, 1 stick, 2 slide


@dataclass(frozen=True, kw_only=True)
class ObjectADMMConfig:
    """Parameters of :class:`ObjectADMM` (``solver=object_admm``)."""

    name: str = "object_admm"
    rho: float = 1.0  # dynamics penalty
    sigma: float = 1.0  # consensus penalty (forces <-> friction sets)
    max_iters: int = 300
    force_tol: float = 1e-3  # N, worst step of the Newton residual for convergence
    torque_tol: float = 1e-4  # N·m, worst step of the Euler residual
    force_max: float = 10.0  # N, bound on each finger force norm
    regularization: float = 1e-3  # weight of the force regularisation
    location_prox: float = 1e-3  # proximal weight of the location step
    torque_scale: float = 0.05  # m, weight of torque rows (1 / half edge)
    check_every: int = 5  # iterations between residual checks
    stall_checks: int = 6  # give up after this many checks without a gain of 1 - stall_ratio
    stall_ratio: float = 0.95

    def __post_init__(self) -> None:
        positive(self, "rho", "sigma", "force_tol", "torque_tol", "force_max", "torque_scale")
        at_least(self, 1, "max_iters", "check_every", "stall_checks")
        require(0 < self.stall_ratio <= 1, "stall_ratio", f"must be in (0, 1], got {self.stall_ratio}")
        at_least(self, 0, "regularization", "location_prox")


@SOLVERS.register("object_admm", config=ObjectADMMConfig)
class ObjectADMM:
    """ADMM over finger contact locations u and forces λ for a fixed contact sequence.

    The Newton-Euler equations at each step t, in the object frame,
        Σ_i C_k λ_ti + Σ_c G_tc φ_tc = F_t,     Σ_i (c_k + T_k u_r) × C_k λ_ti + Σ_c p_c × G_tc φ_tc = τ_t,
    are bilinear in the locations u (one 2-vector per contact run r, sticking contact) and the forces.
    C_k = [t1 t2 n] maps a local finger force λ = (λ_t1, λ_t2, λ_n) of surface k to the object frame;
    φ are the ground forces (world frame for sticking corners, one normal magnitude for sliding ones).
    The splitting alternates three convex blocks with scaled duals y (dynamics) and w (consensus):
        x-step: per-step linear solve of min ρ/2‖W(A(u)x − b) + y‖² + σ/2‖x − z + w‖²  (batched over t)
        z-step: exact projection onto the friction sets K (Coulomb cone ∩ ‖f‖ ≤ f_max for fingers,
                the μ_e cone for sticking corners, f_n ≥ 0 on the kinetic-friction ray for sliding ones)
        u-step: box-constrained QP (proxsuite) in u with |u| ≤ the surface half extents
    and stops when the true residuals of (u, z) — forces in K, points on the surfaces — are below
    ``force_tol`` (N) and ``torque_tol`` (N·m) at every step. W scales torque rows by 1/``torque_scale``.
    """

    problems: ClassVar[tuple[str, ...]] = ("cube",)  # the problems whose tasks this solver checks

    def __init__(self, cfg: ObjectADMMConfig | None = None, **params: Any) -> None:
        cfg = configure(ObjectADMMConfig, cfg, params)
        self.cfg = cfg
        self.rho, self.sigma = cfg.rho, cfg.sigma
        self.max_iters, self.check_every = cfg.max_iters, cfg.check_every
        self.force_tol, self.torque_tol = cfg.force_tol, cfg.torque_tol
        self.force_max = cfg.force_max
        self.regularization = cfg.regularization
        self.location_prox = cfg.location_prox
        self.torque_scale = cfg.torque_scale
        self.stall_checks, self.stall_ratio = cfg.stall_checks, cfg.stall_ratio
        self._setup: _TaskSetup | None = None
        self._qps: dict[int, object] = {}

    # ------------------------------------------------------------------ set-up
    def _task(self, dyn: ObjectDynamics) -> _TaskSetup:
        if self._setup is not None and self._setup.dyn is dyn:
            return self._setup
        T, C = dyn.env_active.shape
        corners = dyn.box.corners
        Rt = dyn.R.transpose(0, 2, 1)  # world -> object
        cols = np.zeros((T, 6, 3 * C))
        for c in range(C):
            stick = dyn.env_active[:, c] & ~dyn.env_slide[:, c]
            slide = dyn.env_active[:, c] & dyn.env_slide[:, c]
            force = np.where(stick[:, None, None], Rt, 0.0)  # (T, 3, 3)
            slide_dir = np.einsum("tij,tj->ti", Rt, dyn.env_slide_force[:, c])
            force[:, :, 0] = np.where(slide[:, None], slide_dir, force[:, :, 0])
            cols[:, :3, 3 * c : 3 * c + 3] = force
            cols[:, 3:, 3 * c : 3 * c + 3] = skew(corners[c]) @ force / self.torque_scale
        kind = np.where(dyn.env_active, np.where(dyn.env_slide, 2, 1), 0)
        target = dyn.wrench.copy()
        target[:, 3:] /= self.torque_scale
        self._setup = _TaskSetup(dyn=dyn, env_cols=cols, target=target, env_kind=kind)
        return self._setup

    def _box_qp(self, H: np.ndarray, g: np.ndarray, bound: np.ndarray) -> np.ndarray:
        """min ½ uᵀHu + gᵀu s.t. |u| ≤ bound, H positive definite.

        A primal active-set method: most location steps have no active bound and take one Cholesky
        solve; if the bounds set is not optimal within a few passes the warm proxsuite solver answers.
        """
        u = np.linalg.solve(H, -g)
        fixed = np.abs(u) > bound
        if not fixed.any():
            return u
        u[fixed] = np.clip(u[fixed], -bound[fixed], bound[fixed])
        for _ in range(4):
            free = ~fixed
            H_free = H[free]
            rhs = -g[free] - H_free[:, fixed] @ u[fixed]
            u[free] = np.linalg.solve(H_free[:, free], rhs)
            over = free & (np.abs(u) > bound)
            if over.any():
                u[over] = np.clip(u[over], -bound[over], bound[over])
                fixed |= over
                continue
            grad = H @ u + g  # KKT: a variable at its upper bound needs grad <= 0, at its lower grad >= 0
            wrong = fixed & (np.sign(u) * grad > 0)
            if not wrong.any():
                return u
            fixed &= ~wrong
        return self._box_qp_proxsuite(H, g, bound)

    def _box_qp_proxsuite(self, H: np.ndarray, g: np.ndarray, bound: np.ndarray) -> np.ndarray:
        import proxsuite

        n = len(g)
        qp = self._qps.get(n)
        if qp is None:
            qp = proxsuite.proxqp.dense.QP(n, 0, 0, True)
            qp.settings.eps_abs = 1e-9
            qp.settings.verbose = False
            self._qps[n] = qp
            qp.init(H, g, None, None, None, None, None, -bound, bound)
        else:
            qp.update(H=H, g=g, l_box=-bound, u_box=bound)
        qp.solve()
        return np.clip(np.asarray(qp.results.x), -bound, bound)

    # ------------------------------------------------------------------ projections
    @staticmethod
    def _project(v: np.ndarray, mu: np.ndarray, radius: np.ndarray, ray: np.ndarray) -> np.ndarray:
        """Project force blocks v (T, K, 3) = (t1, t2, n) onto {‖(t1, t2)‖ ≤ μ n, ‖v‖ ≤ radius}.

        ``mu`` and ``radius`` (T, K) per block; a radius of 0 forces the block to zero (a free finger or
        an inactive corner). Where ``ray`` (T, K) is set the block is a sliding corner whose only
        variable is the first entry, kept >= 0. For a cone and a ball centred at its apex, projecting
        onto the cone then onto the ball gives the projection onto their intersection.
        """
        t = np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2)
        n = v[..., 2]
        n_edge = np.maximum(mu * t + n, 0.0) / (1.0 + mu * mu)
        inside = t <= mu * n
        scale_t = np.where(inside, 1.0, mu * n_edge / np.maximum(t, 1e-300))
        n_new = np.where(inside, n, n_edge)
        out = np.empty_like(v)
        out[..., 0] = v[..., 0] * scale_t
        out[..., 1] = v[..., 1] * scale_t
        out[..., 2] = n_new
        norm = np.sqrt(np.sum(out * out, axis=-1))
        out *= np.minimum(1.0, radius / np.maximum(norm, 1e-300))[..., None]
        if ray.any():
            out[ray, 0] = np.maximum(v[ray, 0], 0.0)
            out[ray, 1:] = 0.0
        return out

    # ------------------------------------------------------------------ solve
    def solve(self, dyn: ObjectDynamics, surfaces: np.ndarray) -> ObjectSolution:
        """Find forces and locations for the finger contact sequence ``surfaces`` (T, F) on task ``dyn``."""
        t0 = time.perf_counter()
        setup = self._task(dyn)
        box = dyn.box
        surfaces = np.asarray(surfaces, dtype=int)
        T, F = surfaces.shape
        if T != dyn.n_steps:
            raise ValueError(f"contact sequence has {T} steps, the task {dyn.n_steps}")
        on = surfaces != FREE
        k = np.where(on, surfaces, 0)
        frames = np.where(on[..., None, None], box.contact_frames[k], 0.0)  # (T, F, 3, 3)
        centers = box.centers[k]  # (T, F, 3)
        tangents = box.tangents[k].transpose(0, 1, 3, 2)  # (T, F, 3, 2)
        run = _contact_runs(surfaces)  # (T, F), -1 where free
        n_runs = int(run.max()) + 1
        run_extent = np.zeros((max(n_runs, 1), 2))
        for r in range(n_runs):
            t_r, i_r = np.argwhere(run == r)[0]
            run_extent[r] = box.half_extents[surfaces[t_r, i_r]]
        bound = run_extent[:n_runs].reshape(-1)
        cols = 2 * np.maximum(run, 0)  # first u column of each (step, finger)

        n = 3 * F + setup.env_cols.shape[2]
        rho, sigma, L = self.rho, self.sigma, self.torque_scale
        b = setup.target
        u = np.zeros((n_runs, 2))
        x = np.zeros((T, n))
        z = np.zeros((T, n))
        y = np.zeros((T, 6))
        w = np.zeros((T, n))
        A = np.zeros((T, 6, n))
        A[:, :, 3 * F :] = setup.env_cols
        for i in range(F):
            A[:, :3, 3 * i : 3 * i + 3] = frames[:, i]
        eye = np.eye(n)
        n_env = setup.env_kind.shape[1]
        # project onto slightly narrower cones so that rounding in the frame changes of the reported forces
        # can never put a force outside the true cone
        mu = (1.0 - CONE_MARGIN) * np.concatenate(
            [np.full((T, F), box.mu), np.full((T, n_env), box.mu_env)], axis=1
        )
        radius = np.concatenate(
            [np.where(on, self.force_max, 0.0), np.where(setup.env_kind > 0, np.inf, 0.0)], axis=1
        )
        ray = np.concatenate([np.zeros((T, F), dtype=bool), setup.env_kind == 2], axis=1)
        shrink = sigma / (sigma + self.regularization)

        def points(u: np.ndarray) -> np.ndarray:
            uu = np.where(run[..., None] >= 0, u[np.maximum(run, 0)] if n_runs else 0.0, 0.0)
            return centers + np.einsum("tfij,tfj->tfi", tangents, uu)

        def fill_torque_rows(p: np.ndarray) -> None:
            for i in range(F):
                A[:, 3:, 3 * i : 3 * i + 3] = skew(p[:, i]) @ frames[:, i] / L

        fill_torque_rows(points(u))
        clock = time.perf_counter
        t_force = t_proj = t_loc = 0.0
        t_setup = clock() - t0
        best, stalled, it = np.inf, 0, 0
        primal = dual = np.inf
        ef = et = np.full(T, np.inf)
        for it in range(1, self.max_iters + 1):
            # x-step: per-step regularised least squares
            c0 = clock()
            At = A.transpose(0, 2, 1)
            M = rho * At @ A + sigma * eye
            rhs = rho * np.einsum("tij,tj->ti", At, b - y) + sigma * (z - w)
            x = np.linalg.solve(M, rhs[..., None])[..., 0]
            # z-step: projection onto the friction sets
            c1 = clock()
            z_old = z
            z = self._project(shrink * (x + w).reshape(T, -1, 3), mu, radius, ray).reshape(T, n)
            # u-step: locations from the torque rows, forces fixed
            c2 = clock()
            if n_runs:
                u = self._location_step(x, A, b, y, frames, tangents, on, cols, n_runs, u, bound)
            fill_torque_rows(points(u))
            c3 = clock()
            t_force, t_proj, t_loc = t_force + c1 - c0, t_proj + c2 - c1, t_loc + c3 - c2
            # dual updates
            h = np.einsum("tij,tj->ti", A, x) - b
            y = y + h
            w = w + x - z
            if it % self.check_every == 0 or it == self.max_iters:
                primal = float(np.sqrt(np.sum(h * h) + np.sum((x - z) ** 2)))
                dual = float(sigma * np.sqrt(np.sum((z - z_old) ** 2)))
                res = np.einsum("tij,tj->ti", A, z) - b
                ef = np.linalg.norm(res[:, :3], axis=1)
                et = np.linalg.norm(res[:, 3:], axis=1) * L
                if ef.max() <= self.force_tol and et.max() <= self.torque_tol:
                    break
                score = ef.max() + et.max() / L
                if score < self.stall_ratio * best:
                    best, stalled = score, 0
                else:
                    stalled += 1
                    if stalled >= self.stall_checks:
                        break
        converged = bool(ef.max() <= self.force_tol and et.max() <= self.torque_tol)
        p = points(u)
        forces_obj = np.einsum("tfij,tfj->tfi", frames, z[:, : 3 * F].reshape(T, F, 3))
        forces = np.einsum("tij,tfj->tfi", dyn.R, forces_obj)
        env = z[:, 3 * F :].reshape(T, -1, 3)
        env_forces = np.where(
            (setup.env_kind == 2)[..., None],
            env[..., :1] * dyn.env_slide_force,
            np.where((setup.env_kind == 1)[..., None], env, 0.0),
        )
        return ObjectSolution(
            surfaces=surfaces,
            points=np.where(on[..., None], p, np.nan),
            forces=np.where(on[..., None], forces, 0.0),
            env_forces=env_forces,
            force_residual=ef,
            torque_residual=et,
            converged=converged and bool(np.all(np.isfinite(z))),
            iterations=it,
            primal_residual=primal,
            dual_residual=dual,
            time_s=time.perf_counter() - t0,
            stats={
                "setup_s": t_setup,
                "force_step_s": t_force,
                "projection_s": t_proj,
                "location_qp_s": t_loc,
            },
        )

    def _location_step(self, x, A, b, y, frames, tangents, on, cols, n_runs, u_prev, bound) -> np.ndarray:
        """Box QP in the run locations u (R, 2) with the forces x fixed: the torque rows are affine in u.

        With f the object-frame finger force, the torque of a point c + T u is c × f − [f]× T u, so the
        torque rows read g0 + B u with B (T, 3, 2R) scattering −[f]× T / L into the columns of each run.
        """
        T, F = on.shape
        L = self.torque_scale
        n = 2 * n_runs
        f_obj = np.einsum("tfij,tfj->tfi", frames, x[:, : 3 * F].reshape(T, F, 3))
        Bf = -np.einsum("tfij,tfjk->tfik", skew(f_obj), tangents) / L  # (T, F, 3, 2)
        B = np.zeros((T, 3, n))
        t_on, f_on = np.nonzero(on)
        c = cols[t_on, f_on]  # first column of each active (step, finger)
        B[t_on, :, c] = Bf[t_on, f_on, :, 0]
        B[t_on, :, c + 1] = Bf[t_on, f_on, :, 1]
        u_vec = u_prev.reshape(n)
        # torque residual at the current u, less its u part: the model's constant term
        g0 = np.einsum("tij,tj->ti", A[:, 3:], x) - b[:, 3:] + y[:, 3:] - B @ u_vec
        H = self.rho * np.einsum("tki,tkj->ij", B, B) + self.location_prox * np.eye(n)
        g = self.rho * np.einsum("tki,tk->i", B, g0) - self.location_prox * u_vec
        return self._box_qp(H, g, bound).reshape(n_runs, 2)


def _contact_runs(surfaces: np.ndarray) -> np.ndarray:
    """(T, F) index of the contact run (longest stretch on one surface) of each step, -1 where free."""
    T, F = surfaces.shape
    run = np.full((T, F), -1)
    r = -1
    for i in range(F):
        for t in range(T):
            s = surfaces[t, i]
            if s == FREE:
                continue
            if t == 0 or surfaces[t - 1, i] != s:
                r += 1
            run[t, i] = r
    return run
