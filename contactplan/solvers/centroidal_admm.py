"""Biconvex ADMM over the centroidal state and the foot forces of a quadruped (BiConMP-style)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from math import hypot
from typing import ClassVar

import numpy as np

from contactplan.config import configure, counts, require
from contactplan.geometry import skew
from contactplan.registry import SOLVERS

N_FEET = 4
_SCALAR_ROWS = 16  # project_cone_box loops over at most this many rows in plain floats
_BISECTION_STEPS = 48  # halvings of [0, f_z max] in the exact cone ∩ box projection (≈ 4e-15 relative)


@dataclass
class CentroidalProblem:
    """One centroidal trajectory-optimisation problem over K force knots (K + 1 states).

    Attributes:
        dt: knot step, s.
        mass: robot mass, kg.
        mu: Coulomb friction coefficient of the true cone ‖f_xy‖ ≤ μ f_z about +z (world frame).
        x0: (9,) initial state [c (m), ċ (m/s), L/m (m²/s)], world frame, centroidal momentum about the CoM.
        contact: (K, 4) bool, foot n (FL, FR, HL, HR) in stance during knot k (its force acts over
            [t_k, t_k+1)).
        feet: (K, 4, 3) contact points r_{k,n}, world frame, m (only stance entries matter).
        x_ref: (K + 1, 9) reference states that the cost tracks (x_ref[0] is ignored).
        force_max: (3,) bounds per foot, N: |f_x| ≤ force_max[0], |f_y| ≤ force_max[1],
            0 ≤ f_z ≤ force_max[2].
        com_box: m, |c_xy − centre_xy| ≤ com_box and com_z_min ≤ c_z − centre_z ≤ com_box, where the centre
            is the mean of the stance contact points at that knot (of all four feet during a flight knot,
            whose positions are the next stance's).
        gravity: m/s², along −z.
        com_z_min: m, lowest CoM height above the contact centre (keeps the CoM above the feet).
        momentum_weight: (K + 1,) factors of the solver's momentum tracking weight per state (entry 0
            ignored), or None for 1 everywhere: a planned angular momentum (x_ref[:, 6:]) that matters,
            e.g. at take-off, is weighted up there.
    """

    dt: float
    mass: float
    mu: float
    x0: np.ndarray
    contact: np.ndarray
    feet: np.ndarray
    x_ref: np.ndarray
    force_max: np.ndarray
    com_box: float = 0.45
    gravity: float = 9.81
    com_z_min: float = 0.05
    momentum_weight: np.ndarray | None = None

    def __post_init__(self) -> None:
        for key in ("dt", "mass", "mu", "com_box", "gravity"):
            value = float(getattr(self, key))
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"CentroidalProblem.{key} must be a finite number > 0, got {value}")
            setattr(self, key, value)
        self.com_z_min = float(self.com_z_min)
        if not -self.com_box < self.com_z_min < self.com_box:
            raise ValueError(
                f"CentroidalProblem.com_z_min must lie in (-com_box, com_box), got {self.com_z_min}"
            )
        self.contact = np.asarray(self.contact, dtype=bool)
        if self.contact.ndim != 2 or self.contact.shape[1] != N_FEET or self.contact.shape[0] < 1:
            raise ValueError(
                f"CentroidalProblem.contact must be (K, 4) booleans, got shape {self.contact.shape}"
            )
        K = self.contact.shape[0]
        for key, shape in (
            ("x0", (9,)),
            ("feet", (K, N_FEET, 3)),
            ("x_ref", (K + 1, 9)),
            ("force_max", (3,)),
        ):
            value = np.asarray(getattr(self, key), dtype=float)
            if value.shape != shape:
                raise ValueError(f"CentroidalProblem.{key} must have shape {shape}, got {value.shape}")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"CentroidalProblem.{key} must be finite")
            setattr(self, key, value)
        if self.momentum_weight is not None:
            w = np.asarray(self.momentum_weight, dtype=float)
            if w.shape != (K + 1,) or not np.all(np.isfinite(w)) or np.any(w < 0):
                raise ValueError(
                    f"CentroidalProblem.momentum_weight must be (K + 1,) = ({K + 1},) finite factors >= 0, "
                    f"got shape {w.shape}"
                )
            self.momentum_weight = w
        if np.any(self.force_max < 0):
            raise ValueError(f"CentroidalProblem.force_max must be >= 0, got {self.force_max}")

    @property
    def n_knots(self) -> int:
        """K, the number of force knots (transitions)."""
        return self.contact.shape[0]

    def com_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper CoM bounds (K, 3) of states x_1 .. x_K, m, world frame.

        State x_{k+1} is bounded about the contact centre of knot k (the last force knot for x_K).
        """
        cnt = self.contact[..., None]
        n = cnt.sum(axis=1)
        centre = np.where(n > 0, (self.feet * cnt).sum(axis=1) / np.maximum(n, 1), self.feet.mean(axis=1))
        lo = centre + np.array([-self.com_box, -self.com_box, self.com_z_min])
        hi = centre + self.com_box
        return lo, hi


@dataclass
class CentroidalSolution:
    """The solver's trajectory for one :class:`CentroidalProblem`.

    Attributes:
        x: (K + 1, 9) states [c (m), ċ (m/s), L/m (m²/s)], world frame; x[0] is the problem's x0.
        forces: (K, 4, 3) ground reaction forces f, N, world frame; exactly 0 for swing feet, every stance
            force in the cone ‖f_xy‖ ≤ μ f_z and the bounds of the problem.
        converged: the dynamics violation is below the solver tolerance (never true with NaN).
        iterations: ADMM iterations run.
        dynamics_violation: max over transitions of the three residual norms of the semi-implicit scheme
            (m/s, m, m²/s), as ``schemas/stepping_stones_plan.md`` defines them.
        time_s: wall time of the solve, s.
        stats: counters (cost, residual history length, FISTA iterations, box-QP fallbacks, ...).
        dual: (K, 9) scaled ADMM dual of the dynamics (pass the solution back as ``warm_start``).
    """

    x: np.ndarray
    forces: np.ndarray
    converged: bool
    iterations: int
    dynamics_violation: float
    time_s: float
    stats: dict = field(default_factory=dict)
    dual: np.ndarray | None = None

    def shifted(self, n: int = 1, *, x_tail: np.ndarray | None = None) -> CentroidalSolution:
        """This solution advanced by n knots: the warm start of the horizon that starts n knots later.

        States, forces and duals move n knots earlier; the last n forces repeat the last one and their duals
        are zero. The last n states are ``x_tail`` (n, 9), best the new problem's ``x_ref[-n:]``: repeating
        the final state instead (the default) leaves a tail that violates the dynamics, and in an MPC along a
        jump plan it tripled the ADMM iterations of the warm-started solves.
        """
        if int(n) != n or n < 0:
            raise ValueError(f"n must be an integer >= 0, got {n}")
        K = self.forces.shape[0]
        n = min(int(n), K)
        tail = np.repeat(self.x[-1:], n, axis=0)
        if x_tail is not None:
            tail = np.asarray(x_tail, dtype=float)
            if tail.shape != (n, 9):
                raise ValueError(f"x_tail must have shape {(n, 9)}, got {tail.shape}")
        x = np.concatenate([self.x[n:], tail], axis=0)
        forces = np.concatenate([self.forces[n:], np.repeat(self.forces[-1:], n, axis=0)], axis=0)
        dual = None
        if self.dual is not None:
            dual = np.concatenate([self.dual[n:], np.zeros((n, self.dual.shape[1]))], axis=0)
        return CentroidalSolution(
            x=x,
            forces=forces,
            converged=False,
            iterations=0,
            dynamics_violation=float("nan"),
            time_s=0.0,
            stats={},
            dual=dual,
        )


def project_cone_box(v: np.ndarray, mu: float, bounds: np.ndarray) -> np.ndarray:
    """Euclidean projection of forces onto {‖(f_x, f_y)‖ ≤ μ f_z, |f_x| ≤ a, |f_y| ≤ b, 0 ≤ f_z ≤ c}.

    Exact: where neither the projection onto the cone lies in the box nor the projection onto the box
    lies in the cone, the answer minimises the convex function φ(z) = dist²((f_x, f_y), disc(μz) ∩ [−a, a] ×
    [−b, b]) + (z − f_z)² over z ∈ [0, c] (partial minimisation of the distance over the convex set), whose
    derivative is monotone: bisection on it, with the 2-D projection onto disc ∩ rectangle in closed form.
    Every returned point lies in the set whatever the bisection's precision.

    Args:
        v: (..., 3) forces (any unit; world frame, z the contact normal).
        mu: friction coefficient μ ≥ 0.
        bounds: (3,) (a, b, c) >= 0 in the unit of v.

    Returns:
        (..., 3) the projections.
    """
    v = np.asarray(v, dtype=float)
    a, b, c = (float(x) for x in bounds)
    flat = v.reshape(-1, 3)
    x, y, z = flat[:, 0], flat[:, 1], flat[:, 2]
    t = np.sqrt(x * x + y * y)
    outside = (t > mu * z) | (z > c) | (np.abs(x) > a) | (np.abs(y) > b)
    if not outside.any():  # most forces of an iteration: nothing to do
        return v.copy()
    result = flat.copy()
    rows = np.nonzero(outside)[0]
    if len(rows) <= _SCALAR_ROWS:
        # A few rows (the usual case in the ADMM's force step): plain floats beat NumPy's per-call cost.
        hard = []
        for i, (x0, y0, z0), r in zip(rows.tolist(), flat[rows].tolist(), t[rows].tolist(), strict=True):
            p = _project_row(x0, y0, z0, r, mu, a, b, c)
            if p is None:
                hard.append(i)
            else:
                result[i] = p
        if hard:
            result[hard] = _project_outside(flat[hard], t[hard], mu, a, b, c)
    else:
        result[rows] = _project_outside(flat[rows], t[rows], mu, a, b, c)
    return result.reshape(v.shape)


def _project_row(
    x: float, y: float, z: float, t: float, mu: float, a: float, b: float, c: float
) -> tuple[float, float, float] | None:
    """:func:`_project_outside` of one row where the cone's or the box's projection is the answer (the
    same floats), None where it needs the bisection."""
    if t <= mu * z:
        kx, ky, kz = x, y, z
    else:
        kz = max(mu * t + z, 0.0) / (1.0 + mu * mu)
        scale = mu * kz / max(t, 1e-300)
        kx, ky = x * scale, y * scale
    if abs(kx) <= a and abs(ky) <= b and kz <= c:
        return kx, ky, kz
    bx, by, bz = min(max(x, -a), a), min(max(y, -b), b), min(max(z, 0.0), c)
    if hypot(bx, by) <= mu * bz:
        return bx, by, bz
    return None


def _within(f: np.ndarray, a: float, b: float, c: float) -> bool:
    """Every row of f (N, 3) within |f_x| <= a, |f_y| <= b, f_z <= c."""
    top = np.abs(f).max(axis=0)
    return bool(top[0] <= a and top[1] <= b and f[:, 2].max() <= c)


def _project_outside(v: np.ndarray, t: np.ndarray, mu: float, a: float, b: float, c: float) -> np.ndarray:
    """:func:`project_cone_box` of rows v (N, 3) outside the set, with t = ‖v_xy‖ (N,)."""
    # cone projection (closed form for the second-order cone of slope mu)
    z = v[:, 2]
    inside = t <= mu * z
    z_edge = np.maximum(mu * t + z, 0.0) / (1.0 + mu * mu)
    kz = np.where(inside, z, z_edge)
    scale = np.where(inside, 1.0, mu * z_edge / np.maximum(t, 1e-300))
    cone = v * scale[:, None]
    cone[:, 2] = kz
    if _within(cone, a, b, c):
        return cone  # the usual case in the ADMM: the friction cone alone is active
    sx, sy = np.sign(v[:, 0]), np.sign(v[:, 1])
    x, y = np.abs(v[:, 0]), np.abs(v[:, 1])
    kx, ky = x * scale, y * scale
    cone_ok = (kx <= a) & (ky <= b) & (kz <= c)
    # box projection
    bx, by, bz = np.minimum(x, a), np.minimum(y, b), np.clip(z, 0.0, c)
    box_ok = np.hypot(bx, by) <= mu * bz
    ox = np.where(cone_ok, kx, bx)
    oy = np.where(cone_ok, ky, by)
    oz = np.where(cone_ok, kz, bz)
    slow = ~(cone_ok | box_ok)
    if np.any(slow):
        xs, ys, zs = x[slow], y[slow], z[slow]
        ts = np.hypot(xs, ys)

        def disc_box(r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            """Projection of (xs, ys) >= 0 onto disc(r) ∩ [0, a] × [0, b] and the disc's multiplier."""
            qx, qy = np.minimum(xs, a), np.minimum(ys, b)
            in_disc = np.hypot(qx, qy) <= r
            f = r / np.maximum(ts, 1e-300)
            dx, dy = xs * f, ys * f
            on_arc = ~in_disc & (dx <= a) & (dy <= b)
            side_x = ~in_disc & ~on_arc & (dx > a)  # the arc meets x = a; y free
            # otherwise the arc meets y = b and x is free
            wx = np.sqrt(np.maximum(r * r - b * b, 0.0))
            wy = np.sqrt(np.maximum(r * r - a * a, 0.0))
            px = np.select([in_disc, on_arc, side_x], [qx, dx, np.full_like(r, a)], wx)
            py = np.select([in_disc, on_arc, side_x], [qy, dy, wy], np.full_like(r, b))
            lam = np.select(
                [in_disc, on_arc, side_x],
                [np.zeros_like(r), ts / np.maximum(r, 1e-300) - 1.0, (ys - py) / np.maximum(py, 1e-300)],
                (xs - px) / np.maximum(px, 1e-300),
            )
            return px, py, lam

        lo = np.zeros_like(zs)
        hi = np.full_like(zs, c)
        _, _, lam_c = disc_box(mu * hi)
        top = (hi - zs) - lam_c * mu * mu * hi <= 0.0  # φ'(c) ≤ 0: the top face z = c
        for _ in range(_BISECTION_STEPS):
            mid = 0.5 * (lo + hi)
            _, _, lam = disc_box(mu * mid)
            up = (mid - zs) - lam * mu * mu * mid < 0.0
            lo = np.where(up, mid, lo)
            hi = np.where(up, hi, mid)
        zz = np.where(top, c, 0.5 * (lo + hi))
        px, py, _ = disc_box(mu * zz)
        ox[slow], oy[slow], oz[slow] = px, py, zz
    return np.stack([sx * ox, sy * oy, oz], axis=1)


def dynamics_residuals(
    x: np.ndarray,
    forces: np.ndarray,
    contact: np.ndarray,
    feet: np.ndarray,
    *,
    dt: float,
    mass: float,
    gravity: float,
) -> np.ndarray:
    """Per-transition residual norms (K, 3) of the semi-implicit centroidal scheme.

    Columns: velocity ‖ċ_{k+1} − ċ_k − dt(Σf/m − g ẑ)‖ (m/s), position ‖c_{k+1} − c_k − dt ċ_{k+1}‖ (m),
    momentum ‖(L/m)_{k+1} − (L/m)_k − dt Σ (r − c_k) × f/m‖ (m²/s); sums over stance feet.

    Args:
        x: (K + 1, 9) states [c, ċ, L/m]; forces: (K, 4, 3) N; contact: (K, 4) bool; feet: (K, 4, 3) m.
    """
    F = forces * contact[..., None] / mass
    c, v, lm = x[:, :3], x[:, 3:6], x[:, 6:]
    acc = F.sum(axis=1) - np.array([0.0, 0.0, gravity])
    torque = np.cross(feet - c[:-1, None, :], F).sum(axis=1)
    r_v = np.linalg.norm(v[1:] - v[:-1] - dt * acc, axis=1)
    r_c = np.linalg.norm(c[1:] - c[:-1] - dt * v[1:], axis=1)
    r_l = np.linalg.norm(lm[1:] - lm[:-1] - dt * torque, axis=1)
    return np.stack([r_v, r_c, r_l], axis=1)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """u × v over the last axis (3,), without np.cross's axis handling (a hot path)."""
    ux, uy, uz = u[..., 0], u[..., 1], u[..., 2]
    vx, vy, vz = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx], axis=-1)


@dataclass
class _Shape:
    """Set-ups shared by every problem of one (K, contact pattern): index maps and constant blocks."""

    K: int
    band_index: np.ndarray  # flat indices into the (18, 9K) upper band storage
    band_take: np.ndarray  # which entries of the concatenated block values go there
    diag_index: tuple[np.ndarray, np.ndarray]  # dense (row, col) of the diagonal blocks
    off_index: tuple[np.ndarray, np.ndarray]  # dense (row, col) of the upper off-diagonal blocks


@dataclass(frozen=True, kw_only=True)
class CentroidalADMMConfig:
    """Parameters of :class:`CentroidalADMM` (``solver: centroidal_admm``); its one limit, ``max_iters``, is
    deterministic (no wall clock)."""

    name: str = "centroidal_admm"
    rho: float = 5e4  # penalty on the dynamics residual (m, m/s, (L/m)/moment_scale in m/s)
    max_iters: int = 100  # ADMM iterations at most
    tol: float = 1e-3  # dynamics violation for convergence (m/s, m, m²/s)
    # 1/m², CoM tracking per axis (was 1e3, 1e3, 1e4): under the force bounds a weaker height tracking lets
    # the jump gait's CoM sag below its reference at every landing, and a front knee reaches the stone
    # behind in the crouch; a weaker x, y tracking lets the CoM drift off the stance centre until a foot
    # unloads and slides off its stone (README "The MPC's CoM-tracking weights").
    weight_com: tuple[float, float, float] = (3e3, 3e3, 3e4)
    weight_com_velocity: tuple[float, float, float] = (10.0, 10.0, 10.0)  # s²/m², on ċ − ċ_ref
    weight_momentum: tuple[float, float, float] = (100.0, 100.0, 100.0)  # s²/m⁴, on L/m (reference: zero)
    terminal_factor: float = 10.0  # multiplier of the three tracking weights on the last state
    weight_force: float = 1e-2  # s⁴/m², regularisation of each mass-normalised foot force
    moment_scale: float = 0.25  # m, lever arm that scales the momentum rows of the residual
    fista_iters: int = 10  # FISTA iterations at most per F-step (knots with active friction limits)
    fista_tol: float = 1e-3  # m/s², FISTA stops when no mass-normalised force moves more

    def __post_init__(self) -> None:
        for key in ("rho", "tol", "terminal_factor", "weight_force", "moment_scale", "fista_tol"):
            value = getattr(self, key)
            require(
                isinstance(value, (int, float)) and bool(np.isfinite(value)) and value > 0,
                key,
                f"must be a finite number > 0, got {value!r}",
            )
        counts(self, "max_iters", "fista_iters")
        for key in ("weight_com", "weight_com_velocity", "weight_momentum"):
            value = getattr(self, key)
            try:
                arr = np.asarray(value, dtype=float)
            except (TypeError, ValueError):
                arr = np.full(0, np.nan)
            require(
                arr.shape == (3,) and bool(np.all(np.isfinite(arr))) and not bool(np.any(arr < 0)),
                key,
                f"must be 3 finite numbers >= 0, got {value!r}",
            )
            object.__setattr__(self, key, tuple(float(v) for v in arr))  # a list from a YAML file


@SOLVERS.register("centroidal_admm", config=CentroidalADMMConfig)
class CentroidalADMM:
    """ADMM over the centroidal states X and the mass-normalised foot forces F = f/m (BiConMP).

    Dynamics (world frame, x = [c, ċ, l = L/m]) for k = 0 .. K−1:
        ċ_{k+1} = ċ_k + dt(Σ_n cnt F_{k,n} − g ẑ),  c_{k+1} = c_k + dt ċ_{k+1},
        l_{k+1} = l_k + dt Σ_n cnt (r_{k,n} − c_k) × F_{k,n},
    bilinear through c_k × F; linear in F for fixed X and in X for fixed F.

    Scaling of the residual: ê_k = W e_k with W = diag(1, 1, 1/moment_scale) on the (position, velocity,
    momentum) rows, i.e. the residual in the units of the tolerance (m, m/s) with the momentum row
    (m²/s) divided by a lever arm so that it reads in m/s too. ρ = 5e4 then prices a violation at the
    tolerance (1e-3) at ρ/2·1e-6 = 0.025, the same order as a 5 mm CoM error at a tracking weight of
    1e3/m² (0.0125; the defaults are 3e3 in x, y and 3e4 in z): the dynamics dominate, yet the cost still
    shapes the trajectory. Measured on a K = 20 jump horizon (with the weights then, 1e3 / 1e4): rows
    scaled by 1/dt (rates) exit after 1–2 iterations on a trajectory whose tracking cost is 1.5 times
    higher; rows scaled by 0.3 need 56–74 iterations (cost 0.6 times); these units take 4–8.

    Each iteration:
        F-step: min_F Σ ½ w_f ‖F‖² + ρ/2 ‖ê(X, F) + P‖² s.t. F_{k,n} ∈ cone(μ) ∩ box, F = 0 for swing feet;
            decoupled per knot (12 variables, 6 rows): the unconstrained minimiser in closed form (a batched
            6 × 6 solve by the push-through identity); knots where it leaves the friction set run FISTA
            (momentum t_{k+1} = (1 + √(1 + 4 t_k²)) / 2) with the exact projection :func:`project_cone_box`.
        X-step: min_X Σ ½ ‖x_k − x_ref,k‖²_Q + ρ/2 ‖ê(X, F) + P‖² s.t. the CoM box; a block-tridiagonal SPD
            system solved in band form (LAPACK pbsv); where the unconstrained CoM leaves the box, the
            box-constrained QP is solved exactly (proxsuite).
        dual:   P += ê(X, F).
    It stops when the dynamics violation (max over transitions of the three unscaled residual norms,
    m/s, m, m²/s) is below ``tol`` or after ``max_iters``. Forces are returned in N (f = m F).

    Its parameters, defaults and units are :class:`CentroidalADMMConfig`; ``CentroidalADMM(cfg)`` or
    ``CentroidalADMM(rho=..., max_iters=...)``.
    """

    problems: ClassVar[tuple[str, ...]] = ("stepping_stones",)

    def __init__(self, cfg: CentroidalADMMConfig | None = None, **params: object) -> None:
        cfg = configure(CentroidalADMMConfig, cfg, params)
        self.cfg = cfg
        self.rho, self.max_iters, self.tol = float(cfg.rho), cfg.max_iters, float(cfg.tol)
        self.weight_com = np.asarray(cfg.weight_com, dtype=float)
        self.weight_com_velocity = np.asarray(cfg.weight_com_velocity, dtype=float)
        self.weight_momentum = np.asarray(cfg.weight_momentum, dtype=float)
        self.terminal_factor = float(cfg.terminal_factor)
        self.weight_force = float(cfg.weight_force)
        self.moment_scale = float(cfg.moment_scale)
        self.fista_iters, self.fista_tol = cfg.fista_iters, float(cfg.fista_tol)
        self._shapes: dict[tuple[int, bytes], _Shape] = {}
        self._box_qps: dict[int, object] = {}

    # ------------------------------------------------------------------ set-up
    def _shape(self, contact: np.ndarray) -> _Shape:
        key = (contact.shape[0], np.packbits(contact).tobytes())
        shape = self._shapes.get(key)
        if shape is not None:
            return shape
        K = contact.shape[0]
        u = 17  # upper bandwidth of a block-tridiagonal matrix of 9 x 9 blocks
        n = 9 * K
        a, b = np.meshgrid(np.arange(9), np.arange(9), indexing="ij")
        blocks = np.arange(K)[:, None, None]
        d_rows, d_cols = 9 * blocks + a, 9 * blocks + b
        o_rows, o_cols = 9 * blocks[:-1] + a, 9 * blocks[:-1] + 9 + b
        upper = d_rows <= d_cols
        band_d = (u + d_rows - d_cols) * n + d_cols
        band_o = (u + o_rows - o_cols) * n + o_cols
        band_index = np.concatenate([np.where(upper, band_d, -1).ravel(), band_o.ravel()])
        band_take = np.nonzero(band_index >= 0)[0]  # entries of [D.ravel(), U.ravel()] in the band
        shape = _Shape(
            K=K,
            band_index=band_index[band_take],
            band_take=band_take,
            diag_index=(d_rows.ravel(), d_cols.ravel()),
            off_index=(o_rows.ravel(), o_cols.ravel()),
        )
        if len(self._shapes) > 64:  # MPC horizons cycle through few patterns; bound the cache anyway
            self._shapes.clear()
        self._shapes[key] = shape
        return shape

    # ------------------------------------------------------------------ blocks
    def _weights(self, dt: float) -> np.ndarray:
        """(9,) residual row scales W (see the class docstring); the same for every dt."""
        return np.concatenate([np.ones(6), np.full(3, 1.0 / self.moment_scale)])

    def _scaled_residual(self, X, F, cnt, feet, dt, g, W) -> np.ndarray:
        """(K, 9) W e_k, rows (position, velocity, momentum) with F the mass-normalised forces (K, 4, 3)."""
        c, v, lm = X[:, :3], X[:, 3:6], X[:, 6:]
        Fc = F * cnt
        e = np.empty((X.shape[0] - 1, 9))
        e[:, :3] = c[1:] - c[:-1] - dt * v[1:]
        e[:, 3:6] = v[1:] - v[:-1] - dt * Fc.sum(axis=1)
        e[:, 5] += dt * g
        e[:, 6:] = lm[1:] - lm[:-1] - dt * _cross(feet - c[:-1, None, :], Fc).sum(axis=1)
        return e * W

    def _force_step(self, X, F_prev, P, cnt, feet, dt, g, W, bounds, mu, stats) -> np.ndarray:
        """Per-knot friction-constrained least squares in the mass-normalised forces (K, 4, 3)."""
        K = feet.shape[0]
        ell = self.moment_scale
        rho, wf = self.rho, self.weight_force
        c, v, lm = X[:, :3], X[:, 3:6], X[:, 6:]
        arm = (feet - c[:-1, None, :]) * cnt  # (K, 4, 3), zero for swing feet
        M = np.zeros((K, 6, 4, 3))
        M[:, :3] = np.eye(3)[None, :, None, :] * cnt[:, None, :, :]
        M[:, 3:] = skew(arm).transpose(0, 2, 1, 3) / ell
        M = M.reshape(K, 6, 12)
        d = np.empty((K, 6))
        w = W[3] * dt  # the F-rows are W e = w·(Δv/dt + g ẑ − ΣF, ...): fold w into ρ
        d[:, :3] = (v[1:] - v[:-1]) / dt + P[:, 3:6] / w
        d[:, 2] += g
        d[:, 3:] = (lm[1:] - lm[:-1]) / (dt * ell) + P[:, 6:] / w
        rho = rho * w * w
        MMt = M @ M.transpose(0, 2, 1)
        G = wf / rho * np.eye(6) + MMt
        F = (M.transpose(0, 2, 1) @ np.linalg.solve(G, d[..., None]))[..., 0].reshape(K, 4, 3)
        proj = project_cone_box(F, mu, bounds) * cnt
        moved = np.abs(proj - F).max(axis=(1, 2)) > 1e-12
        if np.any(moved):
            idx = np.nonzero(moved)[0]
            Ms, ds, cs = M[idx], d[idx], cnt[idx]
            L = wf + rho * np.linalg.eigvalsh(MMt[idx])[:, -1]
            step = (1.0 / L)[:, None]
            Fk = proj[idx].reshape(len(idx), 12)
            warm = F_prev[idx].reshape(len(idx), 12)

            # start from whichever of the projected closed form and the previous iterate is better
            def obj(z):
                r = np.einsum("kij,kj->ki", Ms, z) - ds
                return 0.5 * wf * (z * z).sum(axis=1) + 0.5 * rho * (r * r).sum(axis=1)

            Fk = np.where((obj(warm) < obj(Fk))[:, None], warm, Fk)
            y, t = Fk.copy(), 1.0
            its = 0
            for _ in range(self.fista_iters):
                its += 1
                r = np.einsum("kij,kj->ki", Ms, y) - ds
                grad = wf * y + rho * np.einsum("kji,kj->ki", Ms, r)
                Fn = (project_cone_box((y - step * grad).reshape(-1, 4, 3), mu, bounds) * cs).reshape(-1, 12)
                t_next = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
                delta = Fn - Fk
                y = Fn + ((t - 1.0) / t_next) * delta
                Fk, t = Fn, t_next
                if np.abs(delta).max() < self.fista_tol:
                    break
            stats["fista_iterations"] += its
            proj[idx] = Fk.reshape(-1, 4, 3)
        return proj

    def _state_step(self, problem, shape, F, P, cnt, W, lo, hi, Q, xr, stats) -> np.ndarray:
        """Tracking least squares in X = (x_1 .. x_K) under the linear dynamics for fixed F; (K + 1, 9)."""
        K, dt, g, rho = shape.K, problem.dt, problem.gravity, self.rho
        feet = problem.feet
        Fc = F * cnt
        S = Fc.sum(axis=1)  # (K, 3)
        tau = _cross(feet, Fc).sum(axis=1)  # Σ r × F
        # e_k = B x_{k+1} − A_k x_k − b_k
        B = np.eye(9)
        B[0:3, 3:6] = -dt * np.eye(3)
        A = np.broadcast_to(np.eye(9), (K, 9, 9)).copy()
        A[:, 6:, 0:3] = dt * skew(S)
        b = np.zeros((K, 9))
        b[:, 3:6] = dt * S
        b[:, 5] -= dt * g
        b[:, 6:] = dt * tau
        Bh = W[:, None] * B
        Ah = W[None, :, None] * A
        ch = W * b - P  # (K, 9)
        D = np.broadcast_to(rho * (Bh.T @ Bh), (K, 9, 9)).copy()
        D[:, np.arange(9), np.arange(9)] += Q
        D[:-1] += rho * Ah[1:].transpose(0, 2, 1) @ Ah[1:]
        U = -rho * Ah[1:].transpose(0, 2, 1) @ Bh  # (K−1, 9, 9): block (x_j, x_{j+1})
        rhs = Q * xr[1:] + rho * ch @ Bh
        rhs[0] += rho * Bh.T @ (Ah[0] @ problem.x0)
        rhs[:-1] -= rho * np.einsum("kji,kj->ki", Ah[1:], ch[1:])
        n = 9 * K
        ab = np.zeros(18 * n)
        ab[shape.band_index] = np.concatenate([D.reshape(-1), U.reshape(-1)])[shape.band_take]
        from scipy.linalg.lapack import dpbsv

        _, sol, info = dpbsv(ab.reshape(18, n), rhs.reshape(-1), lower=0, overwrite_ab=1, overwrite_b=0)
        if info != 0:  # not positive definite: only with non-finite inputs
            sol = np.full(n, np.nan)
        sol = sol.reshape(K, 9)
        com = sol[:, :3]
        if np.any(com < lo - 1e-12) or np.any(com > hi + 1e-12):
            H = np.zeros((n, n))
            H[shape.diag_index] = D.reshape(-1)
            H[shape.off_index] = U.reshape(-1)
            H[shape.off_index[1], shape.off_index[0]] = U.reshape(-1)
            sol = self._box_qp(H, rhs.reshape(-1), lo, hi, sol.reshape(-1)).reshape(K, 9)
            stats["box_qps"] += 1
        X = np.empty((K + 1, 9))
        X[0] = problem.x0
        X[1:] = sol
        return X

    def _box_qp(self, H, rhs, lo, hi, x_init) -> np.ndarray:
        """min ½ xᵀHx − rhsᵀx with the CoM entries of each state in [lo, hi] (exact, proxsuite)."""
        import proxsuite

        n = len(rhs)
        l_box = np.full((n // 9, 9), -1e20)
        u_box = np.full((n // 9, 9), 1e20)
        l_box[:, :3], u_box[:, :3] = lo, hi
        l_box, u_box = l_box.reshape(-1), u_box.reshape(-1)
        qp = self._box_qps.get(n)
        if qp is None:
            qp = proxsuite.proxqp.dense.QP(n, 0, 0, True)
            qp.settings.eps_abs = 1e-10
            qp.settings.verbose = False
            qp.init(H, -rhs, None, None, None, None, None, l_box, u_box)
            self._box_qps[n] = qp
        else:
            qp.update(H=H, g=-rhs, l_box=l_box, u_box=u_box)
        qp.solve(np.clip(x_init, l_box, u_box), None, None)
        x = np.asarray(qp.results.x, dtype=float)
        return np.clip(x, l_box, u_box)

    # ------------------------------------------------------------------ solve
    def solve(
        self,
        problem: CentroidalProblem,
        *,
        warm_start: CentroidalSolution | None = None,
        max_iters: int | None = None,
    ) -> CentroidalSolution:
        """Solve ``problem``; ``warm_start`` (same K, shifted by the caller) seeds states, forces and dual.

        ``max_iters`` caps the iterations of this call below the solver's own ``max_iters`` (an MPC that
        re-solves every knot from the last answer can stop early; the result says whether it converged).

        Without a warm start the states start from ``x_ref`` (with x0), the forces share gravity among the
        stance feet and the dual is zero. For an MPC, pass ``previous.shifted(n, x_tail=problem.x_ref[-n:])``.
        The X-step matrix depends on the forces (through c × F), so it is refactored at every iteration;
        what is reused across calls of one (K, contact pattern) are its band index maps.

        Raises:
            ValueError: ``warm_start`` has a different number of knots.
        """
        t_start = time.perf_counter()
        K, dt, g, m = problem.n_knots, problem.dt, problem.gravity, problem.mass
        shape = self._shape(problem.contact)
        cnt = problem.contact[..., None].astype(float)
        W = self._weights(dt)
        bounds = problem.force_max / m
        lo, hi = problem.com_bounds()
        q = np.concatenate([self.weight_com, self.weight_com_velocity, self.weight_momentum])
        Q = np.broadcast_to(q, (K, 9)).copy()  # diagonal tracking weights of x_1 .. x_K
        if problem.momentum_weight is not None:
            Q[:, 6:] *= problem.momentum_weight[1:, None]
        Q[-1] *= self.terminal_factor
        xr = problem.x_ref
        stats = {"fista_iterations": 0, "box_qps": 0}
        if warm_start is not None:
            if warm_start.x.shape != (K + 1, 9) or warm_start.forces.shape != (K, N_FEET, 3):
                raise ValueError(
                    f"warm_start must have K = {K} knots (x {(K + 1, 9)}, forces {(K, N_FEET, 3)}), "
                    f"got x {warm_start.x.shape}, forces {warm_start.forces.shape}"
                )
            X = np.array(warm_start.x, dtype=float)
            X[0] = problem.x0
            F = project_cone_box(np.asarray(warm_start.forces, dtype=float) / m, problem.mu, bounds) * cnt
            dual = warm_start.dual
            P = np.array(dual, dtype=float) if dual is not None and dual.shape == (K, 9) else np.zeros((K, 9))
            if not (np.all(np.isfinite(X)) and np.all(np.isfinite(F)) and np.all(np.isfinite(P))):
                X, F, P = self._cold(problem, cnt)
        else:
            X, F, P = self._cold(problem, cnt)
        violation, it = np.inf, 0
        limit = self.max_iters if max_iters is None else min(int(max_iters), self.max_iters)
        while it < limit:
            it += 1
            F = self._force_step(X, F, P, cnt, problem.feet, dt, g, W, bounds, problem.mu, stats)
            X = self._state_step(problem, shape, F, P, cnt, W, lo, hi, Q, xr, stats)
            e = self._scaled_residual(X, F, cnt, problem.feet, dt, g, W)
            P = P + e
            raw = e / W
            violation = float(
                max(
                    np.linalg.norm(raw[:, :3], axis=1).max(),
                    np.linalg.norm(raw[:, 3:6], axis=1).max(),
                    np.linalg.norm(raw[:, 6:], axis=1).max(),
                )
            )
            if not np.isfinite(violation) or violation < self.tol:
                break
        finite = bool(np.all(np.isfinite(X)) and np.all(np.isfinite(F)))
        if not finite:
            violation = float("nan")
        stats["cost"] = float(self._cost(X, F, xr, Q)) if finite else float("nan")
        return CentroidalSolution(
            x=X,
            forces=F * m,
            converged=bool(finite and violation < self.tol),
            iterations=it,
            dynamics_violation=violation,
            time_s=time.perf_counter() - t_start,
            stats=stats,
            dual=P,
        )

    def _cold(self, problem: CentroidalProblem, cnt: np.ndarray):
        """Initial X (the reference from x0), F (gravity shared among stance feet) and P = 0."""
        K = problem.n_knots
        X = np.array(problem.x_ref, dtype=float)
        X[0] = problem.x0
        n = cnt.sum(axis=1, keepdims=True)
        F = np.zeros((K, N_FEET, 3))
        F[..., 2] = (problem.gravity / np.maximum(n[..., 0], 1.0)) * cnt[..., 0]
        bounds = problem.force_max / problem.mass
        F = project_cone_box(F, problem.mu, bounds) * cnt
        return X, F, np.zeros((K, 9))

    def _cost(self, X, F, xr, Q) -> float:
        """The objective at (X, F), with Q (K, 9) the tracking weights of x_1 .. x_K."""
        err = X[1:] - xr[1:]
        w = Q
        return 0.5 * float((w * err * err).sum()) + 0.5 * self.weight_force * float((F * F).sum())


def plan_section(problem: CentroidalProblem, solution: CentroidalSolution) -> dict:
    """The solution as the ``centroidal`` argument of :func:`contactplan.plans.stepping_stones_plan`.

    K + 1 states (CoM, its velocity, angular momentum L = m · (L/m) in N·m·s) and the K transitions' contact,
    contact points and forces (N, zero for swing feet), world frame; the writer lays them out as knots.
    """
    return {
        "com": solution.x[:, :3],
        "com_velocity": solution.x[:, 3:6],
        "angular_momentum": problem.mass * solution.x[:, 6:],
        "contact": problem.contact,
        "feet": problem.feet,
        "forces": solution.forces * problem.contact[..., None],
    }
