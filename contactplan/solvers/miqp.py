"""MIQP baseline (Aceituno-Cabezas & Rodriguez, RSS 2020): it chooses the cube's finger contacts itself."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from contactplan.config import ConfigError, configure, one_of, positive, require
from contactplan.problems.base import Evaluation, SearchResult
from contactplan.problems.cube.dynamics import ObjectDynamics
from contactplan.registry import SOLVERS
from contactplan.solvers.object_admm import ObjectSolution

if TYPE_CHECKING:
    from contactplan.problems.cube.problem import CubeTask

log = logging.getLogger(__name__)

FREE = -1
BACKENDS = ("scip", "gurobi")
# The torque products r_j f_l (j != l) whose differences make r x f: torque_x = w_yz - w_zy, ...
_CROSS = ((1, 2, 2, 1), (2, 0, 0, 2), (0, 1, 1, 0))
# Forces returned to the caller are pulled inside cones narrower by this (relative) so that the solver's
# feasibility tolerance (1e-6 absolute) cannot put a reported force outside the true Coulomb cone.
CONE_MARGIN = 1e-6


def mccormick_rows(x_lo: float, x_hi: float, y_lo: float, y_hi: float) -> tuple[np.ndarray, np.ndarray]:
    """The four McCormick inequalities of w = x·y on the box [x_lo, x_hi] × [y_lo, y_hi].

    Returns:
        ``(coef, rhs)``: coef (4, 3) over (x, y, w) and rhs (4,), each row read ``coef @ (x, y, w) <= rhs``.
        The rows are the two under-estimators w >= x_lo y + y_lo x − x_lo y_lo,
        w >= x_hi y + y_hi x − x_hi y_hi and the two over-estimators w <= x_hi y + y_lo x − x_hi y_lo,
        w <= x_lo y + y_hi x − x_lo y_hi.
    """
    coef = np.array(
        [
            [y_lo, x_lo, -1.0],
            [y_hi, x_hi, -1.0],
            [-y_lo, -x_hi, 1.0],
            [-y_hi, -x_lo, 1.0],
        ]
    )
    rhs = np.array([x_lo * y_lo, x_hi * y_hi, -x_hi * y_lo, -x_lo * y_hi])
    return coef, rhs


def mccormick_envelope(
    x: np.ndarray, y: np.ndarray, x_edges: np.ndarray, y_edges: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The interval of w that the piecewise McCormick relaxation allows at (x, y).

    Each point selects the cell of the partitions ``x_edges`` (n_x + 1,) and ``y_edges`` (n_y + 1,) that
    contains it (as the model's binary interval selectors do) and applies that cell's four rows of
    :func:`mccormick_rows`.

    Args:
        x, y: (N,) points inside the partitioned box.
        x_edges, y_edges: increasing interval edges.

    Returns:
        ``(low, high)``, each (N,): the relaxation's bounds on w; x·y lies between them and they meet at the
        corners of the cells.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    a = np.clip(np.searchsorted(x_edges, x, side="right") - 1, 0, len(x_edges) - 2)
    b = np.clip(np.searchsorted(y_edges, y, side="right") - 1, 0, len(y_edges) - 2)
    low, high = np.empty_like(x), np.empty_like(x)
    for n in range(len(x)):
        coef, rhs = mccormick_rows(x_edges[a[n]], x_edges[a[n] + 1], y_edges[b[n]], y_edges[b[n] + 1])
        bound = (rhs - coef[:, 0] * x[n] - coef[:, 1] * y[n]) / coef[:, 2]  # rows 0-1: w >= ; rows 2-3: w <=
        low[n], high[n] = bound[:2].max(), bound[2:].min()
    return low, high


class _Builder:
    """Variables (bounds, integrality) and sparse linear rows ``lo <= a @ x <= hi`` of a MIQP."""

    def __init__(self) -> None:
        self.lb: list[float] = []
        self.ub: list[float] = []
        self.binary: list[bool] = []
        self.rows: list[tuple[np.ndarray, np.ndarray]] = []
        self.lo: list[float] = []
        self.hi: list[float] = []

    def var(self, shape: tuple[int, ...], lb: Any, ub: Any, *, binary: bool = False) -> np.ndarray:
        n = int(np.prod(shape))
        start = len(self.lb)
        self.lb.extend(np.broadcast_to(np.asarray(lb, dtype=float), shape).ravel().tolist())
        self.ub.extend(np.broadcast_to(np.asarray(ub, dtype=float), shape).ravel().tolist())
        self.binary.extend([binary] * n)
        return np.arange(start, start + n).reshape(shape)

    def row(self, cols: Any, vals: Any, lo: float = -math.inf, hi: float = math.inf) -> None:
        self.rows.append((np.asarray(cols, dtype=np.int64).ravel(), np.asarray(vals, dtype=float).ravel()))
        self.lo.append(float(lo))
        self.hi.append(float(hi))


@dataclass(eq=False)
class MIQPModel:
    """A built MIQP, independent of the backend that solves it.

    Variables x (n,) with bounds ``lb``/``ub`` and integrality ``binary``; linear rows ``lo <= A x <= hi``
    (A as ``rows``: per row the column indices and coefficients); objective ``newton_penalty · ‖x[e]‖²``.
    The index arrays map the unknowns to positions in x (K blocks of constant contact assignment,
    T steps, F fingers, S surfaces, C corners, object frame unless said otherwise):

    Attributes:
        dyn: the task's Newton-Euler data.
        block: (T,) block of each step; a block is one segment of d steps (contacts free) or one run of a
            constant mode (contacts fixed).
        fixed: (K, F) the imposed surface per block (FREE = -1) or None when the MIQP chooses them.
        b: (K, F, S) binary: finger i on surface s in block k.
        r: (K, F, 3) contact point, m (one per block: sticking inside a block).
        r_sel: (K, F, 3, n_loc) binary location-interval selectors.
        lam: (T, F, 3) finger force in the surface frame (t1, t2, n), N.
        f: (T, F, 3) finger force, object frame, N.
        f_sel: (T, F, 3, n_force) binary force-interval selectors.
        w: (T, F, 3, 3) McCormick variable of r_j f_l (j != l; -1 on the diagonal), N·m.
        env: (T, C, 3) ground forces: a sticking corner's world-frame force, a sliding corner's normal
            magnitude in entry 0 (world force = that times ``dyn.env_slide_force``), zero when inactive.
        env_obj: (T, C, 3, 3) the object-frame force of the corner per unit of each entry of ``env``.
        e: (T, 3) Newton residual Σ f + Σ env − f_des, N (penalised).
        newton_penalty: weight of ‖e‖² in the objective.
        stats: build time and model size (variables, binaries, constraints).
    """

    dyn: ObjectDynamics
    block: np.ndarray
    fixed: np.ndarray | None
    lb: np.ndarray
    ub: np.ndarray
    binary: np.ndarray
    rows: list[tuple[np.ndarray, np.ndarray]]
    lo: np.ndarray
    hi: np.ndarray
    b: np.ndarray
    r: np.ndarray
    r_sel: np.ndarray
    lam: np.ndarray
    f: np.ndarray
    f_sel: np.ndarray
    w: np.ndarray
    env: np.ndarray
    env_obj: np.ndarray
    e: np.ndarray
    newton_penalty: float
    stats: dict[str, float] = field(default_factory=dict)

    @property
    def n_variables(self) -> int:
        return len(self.lb)

    @property
    def n_binaries(self) -> int:
        return int(self.binary.sum())

    @property
    def n_constraints(self) -> int:
        return len(self.lo)


@dataclass
class MIQPSolution(ObjectSolution):
    """An :class:`ObjectSolution` from the MIQP, with what the relaxation leaves behind.

    ``forces``/``points`` are the MIQP's own f and r (pulled onto the surfaces and into the true cones by at
    most the solver's feasibility tolerance) and ``force_residual``/``torque_residual`` their TRUE residuals,
    as ``contactplan.plans.manipulation_residuals`` computes them from a plan file. ``iterations`` counts
    branch-and-bound nodes; ``primal_residual``/``dual_residual`` are NaN (no ADMM).

    Attributes:
        status: "solution" (a solution came back), "infeasible", "node_limit" / "time_limit" (none within
            the limit), or the backend's own status word when it stopped otherwise.
        stopped_by: what ended the backend's solve: "first_solution" (``first_feasible``), "optimal",
            "infeasible", "node_limit", "time_limit", or the backend's word ("crashed (...)", ...).
        relaxed_torque_residual: (T,) ‖Σ τ(w) + env torque − τ_des‖ with the McCormick variables w, N·m
            (the Euler equation the MIQP imposed; NaN without a solution).
        mccormick_gap: (T,) max over fingers and products |w_jl − r_j f_l|, N·m.
        objective: newton_penalty · Σ‖e‖² of the solution.
    """

    status: str = ""
    stopped_by: str = ""
    relaxed_torque_residual: np.ndarray | None = None
    mccormick_gap: np.ndarray | None = None
    objective: float = math.nan


# SCIP's status words -> MIQPSolution.stopped_by (others pass through as they are)
_SCIP_STOPS = {
    "sollimit": "first_solution",
    "bestsollimit": "first_solution",
    "optimal": "optimal",
    "infeasible": "infeasible",
    "inforunbd": "infeasible",
    "nodelimit": "node_limit",
    "totalnodelimit": "node_limit",
    "stallnodelimit": "node_limit",
    "timelimit": "time_limit",
}


@dataclass(frozen=True, kw_only=True)
class MIQPConfig:
    """Parameters of :class:`MIQP` (``solver: miqp``).

    ``node_limit`` is the deterministic limit of a solve (single-threaded SCIP visits the same nodes on any
    machine); ``time_limit_s`` is the safety net, and decides alone when ``node_limit`` is null.
    """

    name: str = "miqp"
    backend: str = "scip"  # scip (pyscipopt) | gurobi (needs gurobipy and a licence)
    node_limit: int | None = None  # branch-and-bound nodes (SCIP limits/totalnodes); null: no limit
    time_limit_s: float = 60.0  # s, wall clock of building and solving (plan) or of the solve (solve)
    big_m: float = 100.0  # force/location transforms, location on surface, complementarity, sticking
    location_intervals: int = 4  # McCormick partition of each contact coordinate over [-half size, half size]
    force_intervals: int = 2  # McCormick partition of each force coordinate over [-force_max, force_max]
    force_max: float = 10.0  # N, bound on each finger force norm (inner: f_n <= force_max / sqrt(1 + mu^2))
    newton_penalty: float = 1e4  # weight of |sum f - f_des|^2 in the objective
    cone_sides: int = 8  # sides of the friction pyramid inscribed in the Coulomb cone
    first_feasible: bool = True  # stop at the first solution (as the paper)
    force_tol: float = 5e-3  # N, worst step of the TRUE residuals for a feasible verdict
    torque_tol: float = 5e-4  # N·m, worst step
    env_force_max: float = 100.0  # N, bound on each ground force component
    threads: int = 1  # backend threads (SCIP parallel/maxnthreads and lp/threads)
    isolate: bool = True  # solve in a forked child: a native SCIP crash is a failed trial, not a dead run
    scip_params: dict[str, Any] = field(default_factory=dict)  # extra SCIP parameters: {limits/gap: 0.01}
    verbose: bool = False  # the backend's log on stdout

    def __post_init__(self) -> None:
        one_of(self, "backend", BACKENDS)
        positive(self, "time_limit_s", "big_m", "force_max", "newton_penalty", "force_tol", "torque_tol")
        positive(self, "env_force_max")
        for key, low in (
            ("location_intervals", 1),
            ("force_intervals", 1),
            ("cone_sides", 3),
            ("threads", 1),
        ):
            value = getattr(self, key)
            require(
                isinstance(value, int) and not isinstance(value, bool) and value >= low,
                key,
                f"must be an integer >= {low}, got {value!r}",
            )
        nodes = self.node_limit
        require(
            nodes is None or (isinstance(nodes, int) and not isinstance(nodes, bool) and nodes >= 1),
            "node_limit",
            f"must be an integer >= 1 or null, got {nodes!r}",
        )
        if self.backend == "gurobi":
            _check_gurobi()


@SOLVERS.register("miqp", config=MIQPConfig)
class MIQP:
    """The MIQP of Aceituno-Cabezas & Rodriguez (RSS 2020) on the cube task: contacts, forces and locations.

    Per block k (a contact segment of d steps) and finger i, binaries b[k, i, s] assign at most one surface
    to each finger and at most one finger to each surface (the cube's surfaces exclude the bottom face);
    between blocks the rules of ``problems/cube/modes.transition_allowed`` hold (at most one finger
    changes, a finger in contact stays or breaks, it breaks only where the desired acceleration at the
    first step of the new segment is zero; both fingers start free). With big-M = ``big_m``: the surface-
    frame force λ maps to the object-frame force f = [t1 t2 n]_s λ of the assigned surface, the contact
    point r lies on the assigned surface (within its half extents), a finger without contact has no force
    (complementarity), and a point does not move while its finger stays on a surface (sticking). The
    torque r × f is relaxed by piecewise McCormick envelopes: ``location_intervals`` intervals of each
    coordinate of r over [−half size, +half size], ``force_intervals`` of each coordinate of f over
    [−force_max, force_max], one binary selector per interval; the big-M of each envelope row is the
    smallest valid one (computed from the variable bounds). The ground corners are those of
    ``ObjectDynamics``: a sticking corner carries a world force in the μ_e pyramid, a sliding one a normal
    magnitude times ẑ − μ_e v̂. Newton: penalty ``newton_penalty``·‖Σf − f_des‖² (an epigraph constraint
    for SCIP); Euler: a hard equality on the relaxed torque.

    Friction is the ``cone_sides``-sided pyramid INSCRIBED in the Coulomb cone (half-planes at distance
    μ cos(π/n) f_n), so every force obeys the plan format's true cone. Force bound: the normal force is at
    most force_max / √(1 + μ²); with the tangential part inside the cone that gives ‖f‖ ≤ force_max, the
    ADMM's bound (a polyhedral inner bound of the ball ∩ cone that keeps every direction of the cone).
    The robot's kinematics (reachability) are not part of the MIQP, as in the paper.

    The result's feasibility is judged on the TRUE residuals of the returned f and r (not the relaxed
    torque): every step within ``force_tol`` (N) and ``torque_tol`` (N·m), as ``CubeTask.evaluate`` reads
    the ADMM's ``converged``.

    With ``isolate`` (the default) the backend solves in a forked child process, so that a native crash of
    SCIP is a failed trial ("crashed" status), not the end of a benchmark run.

    A solve stops at the first solution (``first_feasible``), at ``node_limit`` branch-and-bound nodes
    (deterministic) or at ``time_limit_s`` (the safety net); ``MIQPSolution.stopped_by`` and the search
    result's ``stopped_by`` say which.

    Two entry points: :meth:`plan` lets the MIQP choose the contacts (the baseline, ``searcher: direct``);
    :meth:`solve` fixes them (the solver interface that ``CubeTask.evaluate`` calls).
    """

    problems: ClassVar[tuple[str, ...]] = ("cube",)

    def __init__(self, cfg: MIQPConfig | None = None, **params: Any) -> None:
        cfg = configure(MIQPConfig, cfg, params)
        self.cfg = cfg
        self.backend = cfg.backend
        self.node_limit = cfg.node_limit
        self.time_limit_s, self.big_m = float(cfg.time_limit_s), float(cfg.big_m)
        self.location_intervals, self.force_intervals = cfg.location_intervals, cfg.force_intervals
        self.force_max, self.newton_penalty = float(cfg.force_max), float(cfg.newton_penalty)
        self.cone_sides, self.first_feasible = cfg.cone_sides, bool(cfg.first_feasible)
        self.force_tol, self.torque_tol = float(cfg.force_tol), float(cfg.torque_tol)
        self.env_force_max, self.threads = float(cfg.env_force_max), cfg.threads
        self.verbose, self.isolate = bool(cfg.verbose), bool(cfg.isolate)
        self.scip_params = dict(cfg.scip_params or {})

    # ------------------------------------------------------------------ entry points
    def solve(self, dyn: ObjectDynamics, surfaces: np.ndarray) -> MIQPSolution:
        """Forces and locations for the FIXED finger contact sequence ``surfaces`` (T, F) of task ``dyn``.

        The binaries of the contact assignment are fixed; the interval selectors stay free.
        """
        return self.solve_model(self.build(dyn, surfaces=surfaces))

    def plan(self, task: CubeTask, *, time_limit_s: float | None = None) -> SearchResult:
        """Choose contacts, forces and locations for ``task``: the MIQP baseline as a search result.

        ``time_limit_s`` (default: the solver's) covers building and solving. "found" when the returned
        plan's true residuals are within the tolerances; otherwise "no_plan", with the MIQP's solution as
        the evaluation where one came back (infeasible model or a limit: no evaluation). ``stopped_by``:
        "found", else the solve's (``MIQPSolution.stopped_by``: "first_solution" for a first solution
        outside the tolerances, "node_limit", "time_limit", "infeasible", ...).
        """
        t0 = time.perf_counter()
        limit = self.time_limit_s if time_limit_s is None else float(time_limit_s)
        if not limit > 0:
            raise ValueError(f"time_limit_s must be > 0, got {limit}")
        model = self.build(task)
        sol = self.solve_model(model, time_limit_s=limit - (time.perf_counter() - t0))
        for key in ("build_s", "solve_s", "extract_s"):
            task.timing[f"solver_{key}"] = task.timing.get(f"solver_{key}", 0.0) + sol.stats.get(key, 0.0)
        stats = dict(sol.stats)
        elapsed = time.perf_counter() - t0
        stats["check_time_s"] = elapsed
        has_solution = sol.status == "solution"
        state = None
        evaluation = None
        if has_solution:
            d = task.trajectory.contact_duration
            state = tuple(tuple(int(s) for s in sol.surfaces[k * d]) for k in range(task.n_segments))
            evaluation = Evaluation(
                reward=1.0 if sol.converged else 0.0, feasible=sol.converged, solution=sol, time_s=elapsed
            )
        return SearchResult(
            status="found" if sol.converged else "no_plan",
            state=state,
            evaluation=evaluation,
            n_checks=int(has_solution),
            n_iterations=max(1, sol.iterations),
            time_s=elapsed,
            stats=stats,
            stopped_by="found" if sol.converged else sol.stopped_by,
        )

    # ------------------------------------------------------------------ model
    def build(self, task: CubeTask | ObjectDynamics, *, surfaces: np.ndarray | None = None) -> MIQPModel:
        """Build the MIQP of ``task`` (free contacts), or of its dynamics with the contacts ``surfaces``.

        Args:
            task: a ``CubeTask`` (needed when the contacts are free: segments and breaking steps), or the
                task's ``ObjectDynamics`` when ``surfaces`` is given.
            surfaces: (T, F) imposed surface per step and finger (FREE = -1), or None.
        """
        t0 = time.perf_counter()
        if isinstance(task, ObjectDynamics):
            dyn, traj = task, None
        else:
            dyn, traj = task.dynamics, task.trajectory
        box = dyn.box
        T, S = dyn.n_steps, box.n_surfaces
        if surfaces is None:
            if traj is None:
                raise ValueError("task: free contacts need the CubeTask (segments), not only its dynamics")
            F = task.n_fingers
            d = traj.contact_duration
            block = np.arange(T) // d
            fixed = None
            can_break = traj.zero_acceleration()[::d]
        else:
            surfaces = np.asarray(surfaces, dtype=int)
            if surfaces.ndim != 2 or surfaces.shape[0] != T:
                raise ValueError(f"surfaces must have shape (T={T}, F), got {surfaces.shape}")
            if np.any((surfaces < FREE) | (surfaces >= S)):
                raise ValueError(f"surfaces must hold -1 (free) or a surface index below {S}")
            F = surfaces.shape[1]
            change = np.any(surfaces[1:] != surfaces[:-1], axis=1)
            block = np.concatenate([[0], np.cumsum(change)])
            starts = np.concatenate([[0], np.nonzero(change)[0] + 1])
            fixed = surfaces[starts]
            can_break = None
        K, C = int(block[-1]) + 1, box.corners.shape[0]
        M, fmax, mu = self.big_m, self.force_max, box.mu
        half = box.half_size
        n_loc, n_frc = self.location_intervals, self.force_intervals
        loc_edges = [np.linspace(-half[j], half[j], n_loc + 1) for j in range(3)]
        frc_edges = np.linspace(-fmax, fmax, n_frc + 1)
        fn_max = fmax / math.sqrt(1.0 + mu * mu)
        frames = box.contact_frames  # (S, 3, 3): object force = frame @ (t1, t2, n)
        normal_axis = np.argmax(np.abs(box.normals), axis=1)
        tangent_axis = np.argmax(np.abs(box.tangents), axis=2)  # (S, 2)
        sides = np.arange(self.cone_sides)
        cone_dirs = np.stack(
            [np.cos(2 * np.pi * sides / self.cone_sides), np.sin(2 * np.pi * sides / self.cone_sides)], 1
        )
        inscribed = math.cos(math.pi / self.cone_sides)

        B = _Builder()
        if fixed is None:
            b = B.var((K, F, S), 0.0, 1.0, binary=True)
        else:
            one = np.zeros((K, F, S))
            k_on, i_on = np.nonzero(fixed != FREE)
            one[k_on, i_on, fixed[k_on, i_on]] = 1.0
            b = B.var((K, F, S), one, one, binary=True)
        r = B.var((K, F, 3), -half, half)
        r_sel = B.var((K, F, 3, n_loc), 0.0, 1.0, binary=True)
        lam = B.var((T, F, 3), [-mu * fn_max, -mu * fn_max, 0.0], [mu * fn_max, mu * fn_max, fn_max])
        f = B.var((T, F, 3), -fmax, fmax)
        f_sel = B.var((T, F, 3, n_frc), 0.0, 1.0, binary=True)
        w = np.full((T, F, 3, 3), -1, dtype=np.int64)
        for j in range(3):
            for m in range(3):
                if j != m:
                    w[:, :, j, m] = B.var((T, F), -half[j] * fmax, half[j] * fmax)
        # ground corners: bounds encode inactive (0), sticking (3 world components), sliding (magnitude)
        kind = np.where(dyn.env_active, np.where(dyn.env_slide, 2, 1), 0)
        Gm = self.env_force_max
        env_lb = np.zeros((T, C, 3))
        env_ub = np.zeros((T, C, 3))
        stick, slide = kind == 1, kind == 2
        env_lb[stick] = [-Gm, -Gm, 0.0]
        env_ub[stick] = [Gm, Gm, Gm]
        env_ub[slide, 0] = Gm
        env = B.var((T, C, 3), env_lb, env_ub)
        Rt = dyn.R.transpose(0, 2, 1)
        env_obj = np.where(stick[..., None, None], Rt[:, None], 0.0)  # (T, C, 3 obj, 3 entries)
        slide_obj = np.einsum("tij,tcj->tci", Rt, dyn.env_slide_force)
        env_obj[..., 0] = np.where(slide[..., None], slide_obj, env_obj[..., 0])
        e = B.var((T, 3), -math.inf, math.inf)

        # contact assignment and transitions
        for k in range(K):
            for i in range(F):
                B.row(b[k, i], np.ones(S), hi=1.0)
            for s in range(S):
                B.row(b[k, :, s], np.ones(F), hi=1.0)
        if fixed is None:
            chg = B.var((K, F), 0.0, 1.0)
            for k in range(K):
                B.row(chg[k], np.ones(F), hi=1.0)  # at most one finger changes
                for i in range(F):
                    for s in range(S):
                        if k == 0:  # both fingers are free before the first segment
                            B.row([chg[k, i], b[k, i, s]], [1.0, -1.0], lo=0.0)
                            continue
                        prev, cur = b[k - 1, i, s], b[k, i, s]
                        B.row([chg[k, i], cur, prev], [1.0, -1.0, 1.0], lo=0.0)
                        B.row([chg[k, i], cur, prev], [1.0, 1.0, -1.0], lo=0.0)
                        if not can_break[k]:  # no removal under acceleration
                            B.row([cur, prev], [1.0, -1.0], lo=0.0)
                        for s2 in range(S):  # a finger in contact stays or breaks, never jumps
                            if s2 != s:
                                B.row([prev, b[k, i, s2]], [1.0, 1.0], hi=1.0)

        # contact points: on the assigned surface, sticking between blocks, interval selectors
        for k in range(K):
            for i in range(F):
                for s in range(S):
                    a = normal_axis[s]
                    c = box.centers[s, a]
                    B.row([r[k, i, a], b[k, i, s]], [1.0, M], hi=c + M)
                    B.row([r[k, i, a], b[k, i, s]], [-1.0, M], hi=-c + M)
                    for q in range(2):
                        j, ext = tangent_axis[s, q], box.half_extents[s, q]
                        B.row([r[k, i, j], b[k, i, s]], [1.0, M], hi=ext + M)
                        B.row([r[k, i, j], b[k, i, s]], [-1.0, M], hi=ext + M)
                    if k + 1 < K:
                        for j in range(3):
                            cols = [r[k + 1, i, j], r[k, i, j], b[k, i, s], b[k + 1, i, s]]
                            B.row(cols, [1.0, -1.0, M, M], hi=2 * M)
                            B.row(cols, [-1.0, 1.0, M, M], hi=2 * M)
                for j in range(3):
                    B.row(r_sel[k, i, j], np.ones(n_loc), lo=1.0, hi=1.0)
                    B.row([r[k, i, j], *r_sel[k, i, j]], [1.0, *(-loc_edges[j][:-1])], lo=0.0)
                    B.row([r[k, i, j], *r_sel[k, i, j]], [1.0, *(-loc_edges[j][1:])], hi=0.0)

        # forces: pyramid, complementarity, frame transform, interval selectors
        mu_in = mu * inscribed
        for t in range(T):
            k = block[t]
            for i in range(F):
                lt = lam[t, i]
                for q in range(self.cone_sides):
                    B.row(lt, [cone_dirs[q, 0], cone_dirs[q, 1], -mu_in], hi=0.0)
                B.row([lt[2], *b[k, i]], [1.0, *np.full(S, -fn_max)], hi=0.0)
                for j in range(3):
                    B.row([f[t, i, j], *b[k, i]], [1.0, *np.full(S, -fmax)], hi=0.0)
                    B.row([f[t, i, j], *b[k, i]], [-1.0, *np.full(S, -fmax)], hi=0.0)
                    for s in range(S):
                        cols = [f[t, i, j], *lt, b[k, i, s]]
                        B.row(cols, [1.0, *(-frames[s, j]), M], hi=M)
                        B.row(cols, [-1.0, *frames[s, j], M], hi=M)
                    B.row(f_sel[t, i, j], np.ones(n_frc), lo=1.0, hi=1.0)
                    B.row([f[t, i, j], *f_sel[t, i, j]], [1.0, *(-frc_edges[:-1])], lo=0.0)
                    B.row([f[t, i, j], *f_sel[t, i, j]], [1.0, *(-frc_edges[1:])], hi=0.0)

        # sticking ground corners: the μ_e pyramid in the world frame (z up)
        mu_env_in = box.mu_env * inscribed
        for t, c in zip(*np.nonzero(stick), strict=True):
            for q in range(self.cone_sides):
                B.row(env[t, c], [cone_dirs[q, 0], cone_dirs[q, 1], -mu_env_in], hi=0.0)

        # McCormick envelopes of w_jm = r_j f_m, per cell, relaxed unless both selectors pick it
        for j in range(3):
            for m in range(3):
                if j == m:
                    continue
                wb = half[j] * fmax
                for a in range(n_loc):
                    for c in range(n_frc):
                        coef, rhs = mccormick_rows(
                            loc_edges[j][a], loc_edges[j][a + 1], frc_edges[c], frc_edges[c + 1]
                        )
                        # the smallest valid big-M: the largest violation over the whole variable box
                        big = np.abs(coef[:, 0]) * half[j] + np.abs(coef[:, 1]) * fmax + wb + np.abs(rhs)
                        for t in range(T):
                            k = block[t]
                            for i in range(F):
                                cols = [
                                    r[k, i, j],
                                    f[t, i, m],
                                    w[t, i, j, m],
                                    r_sel[k, i, j, a],
                                    f_sel[t, i, m, c],
                                ]
                                for row in range(4):
                                    B.row(cols, [*coef[row], big[row], big[row]], hi=rhs[row] + 2 * big[row])
                for t in range(T):  # no contact, no torque (whatever the partition)
                    for i in range(F):
                        B.row([w[t, i, j, m], *b[block[t], i]], [1.0, *np.full(S, -wb)], hi=0.0)
                        B.row([w[t, i, j, m], *b[block[t], i]], [-1.0, *np.full(S, -wb)], hi=0.0)

        # Newton (penalised through e) and Euler (hard, relaxed torque)
        # p_c × (object-frame force per unit of each env entry): (T, C, 3 torque, 3 entries)
        lever = np.cross(box.corners[None, :, None, :], env_obj.transpose(0, 1, 3, 2)).transpose(0, 1, 3, 2)
        for t in range(T):
            for ax in range(3):
                cols = [e[t, ax], *f[t, :, ax], *env[t].ravel()]
                vals = [1.0, *np.full(F, -1.0), *(-env_obj[t, :, ax, :]).ravel()]
                B.row(cols, vals, lo=-dyn.wrench[t, ax], hi=-dyn.wrench[t, ax])
                j1, m1, j2, m2 = _CROSS[ax]
                cols = [*w[t, :, j1, m1], *w[t, :, j2, m2], *env[t].ravel()]
                vals = [*np.ones(F), *np.full(F, -1.0), *lever[t, :, ax, :].ravel()]
                B.row(cols, vals, lo=dyn.wrench[t, 3 + ax], hi=dyn.wrench[t, 3 + ax])

        model = MIQPModel(
            dyn=dyn,
            block=block,
            fixed=fixed,
            lb=np.array(B.lb),
            ub=np.array(B.ub),
            binary=np.array(B.binary, dtype=bool),
            rows=B.rows,
            lo=np.array(B.lo),
            hi=np.array(B.hi),
            b=b,
            r=r,
            r_sel=r_sel,
            lam=lam,
            f=f,
            f_sel=f_sel,
            w=w,
            env=env,
            env_obj=env_obj,
            e=e,
            newton_penalty=self.newton_penalty,
        )
        model.stats = {
            "build_s": time.perf_counter() - t0,
            "n_variables": float(model.n_variables),
            "n_binaries": float(model.n_binaries),
            "n_constraints": float(model.n_constraints),
        }
        log.info(
            "MIQP model (%s contacts): %d variables (%d binaries), %d linear constraints + 1 quadratic, "
            "built in %.3f s",
            "free" if fixed is None else "fixed",
            model.n_variables,
            model.n_binaries,
            model.n_constraints,
            model.stats["build_s"],
        )
        return model

    # ------------------------------------------------------------------ solve
    def solve_model(self, model: MIQPModel, *, time_limit_s: float | None = None) -> MIQPSolution:
        """Solve a built model with the backend; never raises for an infeasible model or a time limit.

        Args:
            model: from :meth:`build`.
            time_limit_s: wall-clock limit of the backend's solve (default: the solver's ``time_limit_s``);
                at or below zero nothing is solved and the status is "time_limit". ``node_limit`` applies
                as well.
        """
        t0 = time.perf_counter()
        limit = self.time_limit_s if time_limit_s is None else float(time_limit_s)
        stats = dict(model.stats)
        if limit <= 0:
            x, status, nodes, objective, stopped_by = None, "time_limit", 0, math.nan, "time_limit"
        else:
            backend = self._solve_scip if self.backend == "scip" else self._solve_gurobi
            x, status, nodes, objective, stopped_by = (
                _isolated(backend, model, limit) if self.isolate else backend(model, limit)
            )
        t1 = time.perf_counter()
        sol = self._extract(model, x)
        t2 = time.perf_counter()
        stats.update(solve_s=t1 - t0, extract_s=t2 - t1, nodes=float(nodes))
        sol.status, sol.stopped_by = status, stopped_by
        sol.iterations, sol.objective = int(nodes), objective
        sol.converged = bool(
            status == "solution"
            and np.all(np.isfinite(sol.force_residual))
            and np.all(np.isfinite(sol.torque_residual))
            and sol.force_residual.max() <= self.force_tol
            and sol.torque_residual.max() <= self.torque_tol
        )
        sol.time_s = stats["build_s"] + t2 - t0
        sol.stats = stats
        log.info(
            "MIQP %s (stopped by %s) after %.3f s (%d nodes); true residuals max %.3g N, %.3g N·m; "
            "feasible %s",
            status,
            stopped_by,
            stats["solve_s"],
            nodes,
            float(np.max(sol.force_residual)),
            float(np.max(sol.torque_residual)),
            sol.converged,
        )
        return sol

    def _solve_scip(self, model: MIQPModel, limit: float) -> tuple[np.ndarray | None, str, int, float, str]:
        import pyscipopt

        scip = pyscipopt.Model("contactplan_miqp")
        if not self.verbose:
            scip.hideOutput()
        inf = scip.infinity()
        x = [
            scip.addVar(
                lb=lb if np.isfinite(lb) else -inf,
                ub=ub if np.isfinite(ub) else inf,
                vtype="B" if is_bin else "C",
            )
            for lb, ub, is_bin in zip(
                model.lb.tolist(), model.ub.tolist(), model.binary.tolist(), strict=True
            )
        ]
        for (cols, vals), lo, hi in zip(model.rows, model.lo.tolist(), model.hi.tolist(), strict=True):
            expr = pyscipopt.quicksum(v * x[c] for c, v in zip(cols.tolist(), vals.tolist(), strict=True))
            if lo == hi:
                scip.addCons(expr == lo)
            else:
                if lo > -math.inf:
                    scip.addCons(expr >= lo)
                if hi < math.inf:
                    scip.addCons(expr <= hi)
        # SCIP takes a linear objective: minimise an epigraph variable of the Newton penalty
        z = scip.addVar(lb=0.0, ub=inf)
        scip.addCons(pyscipopt.quicksum(x[c] * x[c] for c in model.e.ravel().tolist()) <= z)
        scip.setObjective(self.newton_penalty * z, "minimize")
        scip.setParam("limits/time", max(limit, 1e-3))
        if self.node_limit is not None:
            scip.setParam("limits/totalnodes", int(self.node_limit))
        scip.setParam("parallel/maxnthreads", self.threads)
        scip.setParam("lp/threads", self.threads)
        if self.first_feasible:
            scip.setParam("limits/solutions", 1)
        for key, value in self.scip_params.items():
            scip.setParam(key, value)
        scip.optimize()
        raw = scip.getStatus()
        stopped_by = _SCIP_STOPS.get(raw, raw)
        nodes = int(scip.getNTotalNodes())
        if scip.getNSols() > 0:
            best = scip.getBestSol()
            values = np.array([scip.getSolVal(best, v) for v in x])
            return values, "solution", nodes, float(scip.getSolObjVal(best)), stopped_by
        status = stopped_by if stopped_by in ("infeasible", "node_limit", "time_limit") else raw
        return None, status, nodes, math.nan, stopped_by

    def _solve_gurobi(self, model: MIQPModel, limit: float) -> tuple[np.ndarray | None, str, int, float, str]:
        import gurobipy as gp
        from scipy import sparse

        rows = np.concatenate([np.full(len(c), n) for n, (c, _) in enumerate(model.rows)])
        cols = np.concatenate([c for c, _ in model.rows])
        vals = np.concatenate([v for _, v in model.rows])
        A = sparse.csr_matrix((vals, (rows, cols)), shape=(model.n_constraints, model.n_variables))
        env = gp.Env(empty=True)
        env.setParam("OutputFlag", int(self.verbose))
        env.start()
        try:
            grb = gp.Model("contactplan_miqp", env=env)
            vtype = np.where(model.binary, gp.GRB.BINARY, gp.GRB.CONTINUOUS)
            x = grb.addMVar(model.n_variables, lb=model.lb, ub=model.ub, vtype=vtype)
            lo_rows, hi_rows = np.isfinite(model.lo), np.isfinite(model.hi)
            grb.addMConstr(A[lo_rows], x, ">", model.lo[lo_rows])
            grb.addMConstr(A[hi_rows], x, "<", model.hi[hi_rows])
            e = x[model.e.ravel()]
            grb.setObjective(self.newton_penalty * (e @ e), gp.GRB.MINIMIZE)
            grb.Params.TimeLimit = max(limit, 1e-3)
            grb.Params.Threads = self.threads
            if self.node_limit is not None:
                grb.Params.NodeLimit = float(self.node_limit)
            if self.first_feasible:
                grb.Params.SolutionLimit = 1
            try:
                grb.optimize()
            except gp.GurobiError as err:  # e.g. a size-limited licence: a result, not a crash
                return None, f"gurobi error: {err}", 0, math.nan, f"gurobi error: {err}"
            nodes = int(grb.NodeCount)
            stopped_by = {
                gp.GRB.SOLUTION_LIMIT: "first_solution",
                gp.GRB.OPTIMAL: "optimal",
                gp.GRB.INFEASIBLE: "infeasible",
                gp.GRB.INF_OR_UNBD: "infeasible",
                gp.GRB.NODE_LIMIT: "node_limit",
                gp.GRB.TIME_LIMIT: "time_limit",
            }.get(grb.Status) or f"gurobi status {grb.Status}"
            if grb.SolCount > 0:
                return np.asarray(x.X), "solution", nodes, float(grb.ObjVal), stopped_by
            return None, stopped_by, nodes, math.nan, stopped_by
        finally:
            env.dispose()

    # ------------------------------------------------------------------ results
    def _extract(self, model: MIQPModel, x: np.ndarray | None) -> MIQPSolution:
        """Contacts, points, forces and TRUE residuals of a solution vector (zero forces without one)."""
        dyn, box = model.dyn, model.dyn.box
        T = dyn.n_steps
        K, F, S = model.b.shape
        C = box.corners.shape[0]
        blk = model.block
        if x is None:
            blocks = model.fixed if model.fixed is not None else np.full((K, F), FREE)
            surfaces = blocks[blk]
            nan = np.full(T, np.nan)
            return MIQPSolution(
                surfaces=surfaces,
                points=np.full((T, F, 3), np.nan),
                forces=np.zeros((T, F, 3)),
                env_forces=np.zeros((T, C, 3)),
                force_residual=np.full(T, np.inf),
                torque_residual=np.full(T, np.inf),
                converged=False,
                iterations=0,
                primal_residual=math.nan,
                dual_residual=math.nan,
                time_s=0.0,
                relaxed_torque_residual=nan,
                mccormick_gap=nan.copy(),
            )
        on_b = x[model.b] > 0.5  # (K, F, S)
        blocks = np.where(on_b.any(axis=2), np.argmax(on_b, axis=2), FREE)
        surfaces = blocks[blk]
        on = surfaces != FREE
        r_raw = x[model.r]  # (K, F, 3)
        f_raw = x[model.f]  # (T, F, 3)
        env_raw = x[model.env]  # (T, C, 3)

        # points: exactly on the assigned surface, one point per contact run (sticking)
        pts_b = np.full((K, F, 3), np.nan)
        normal_axis = np.argmax(np.abs(box.normals), axis=1)
        for i in range(F):
            for k in range(K):
                s = blocks[k, i]
                if s == FREE:
                    continue
                if k > 0 and blocks[k - 1, i] == s:
                    pts_b[k, i] = pts_b[k - 1, i]
                    continue
                offset = np.clip(
                    box.tangents[s] @ (r_raw[k, i] - box.centers[s]),
                    -box.half_extents[s],
                    box.half_extents[s],
                )
                p = box.centers[s] + box.tangents[s].T @ offset
                p[normal_axis[s]] = box.centers[s, normal_axis[s]]
                pts_b[k, i] = p
        points = pts_b[blk]

        # finger forces: the MIQP's f, inside the true cone and the norm bound
        f_obj = np.zeros((T, F, 3))
        mu = box.mu * (1.0 - CONE_MARGIN)
        for t in range(T):
            for i in range(F):
                s = surfaces[t, i]
                if s == FREE:
                    continue
                local = box.contact_frames[s].T @ f_raw[t, i]
                local[2] = max(local[2], 0.0)
                tn = math.hypot(local[0], local[1])
                if tn > mu * local[2]:
                    local[:2] *= mu * local[2] / tn
                norm = float(np.linalg.norm(local))
                if norm > self.force_max:
                    local *= self.force_max / norm
                f_obj[t, i] = box.contact_frames[s] @ local
        # ground forces: world frame, inside the μ_e cone (stick) or on the kinetic ray (slide)
        env_w = np.zeros((T, C, 3))
        mu_e = box.mu_env * (1.0 - CONE_MARGIN)
        for t in range(T):
            for c in range(C):
                if not dyn.env_active[t, c]:
                    continue
                if dyn.env_slide[t, c]:
                    env_w[t, c] = max(env_raw[t, c, 0], 0.0) * dyn.env_slide_force[t, c]
                    continue
                g = env_raw[t, c].copy()
                g[2] = max(g[2], 0.0)
                tn = math.hypot(g[0], g[1])
                if tn > mu_e * g[2]:
                    g[:2] *= mu_e * g[2] / tn
                env_w[t, c] = g

        forces = np.einsum("tij,tfj->tfi", dyn.R, f_obj)
        ef, et = true_residuals(dyn, np.nan_to_num(points), f_obj, env_w)

        # what the relaxation imposed: Euler on w, and the gap between w and r f
        w_val = np.where(model.w >= 0, x[np.maximum(model.w, 0)], 0.0)  # (T, F, 3, 3)
        tau_w = np.stack(
            [(w_val[:, :, j1, m1] - w_val[:, :, j2, m2]).sum(axis=1) for j1, m1, j2, m2 in _CROSS], 1
        )
        env_obj = np.einsum("tcij,tcj->tci", model.env_obj, env_raw)
        tau_env = np.cross(box.corners[None], env_obj).sum(axis=1)
        relaxed = np.linalg.norm(tau_w + tau_env - dyn.wrench[:, 3:], axis=1)
        prod = r_raw[blk][:, :, :, None] * f_raw[:, :, None, :]
        gap = np.where(model.w >= 0, np.abs(w_val - prod), 0.0).max(axis=(1, 2, 3))
        return MIQPSolution(
            surfaces=surfaces,
            points=np.where(on[..., None], points, np.nan),
            forces=np.where(on[..., None], forces, 0.0),
            env_forces=env_w,
            force_residual=ef,
            torque_residual=et,
            converged=False,
            iterations=0,
            primal_residual=math.nan,
            dual_residual=math.nan,
            time_s=0.0,
            relaxed_torque_residual=relaxed,
            mccormick_gap=gap,
        )


def true_residuals(
    dyn: ObjectDynamics, points: np.ndarray, forces_obj: np.ndarray, env_world: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per-step ‖Σf − f_des‖ (N) and ‖Σ r×f − τ_des‖ (N·m) of given contacts, as the plan checker has them.

    Args:
        dyn: the task's dynamics (desired wrench in the object frame).
        points: (T, F, 3) finger contact points, object frame, m (0 where free).
        forces_obj: (T, F, 3) finger forces, object frame, N (0 where free).
        env_world: (T, C, 3) ground forces at the bottom corners, world frame, N.

    Returns:
        ``(e_f, e_t)``, each (T,). Norms do not depend on the frame, so these equal the world-frame residuals
        of ``contactplan.plans.manipulation_residuals``.
    """
    env_obj = np.einsum("tji,tcj->tci", dyn.R, env_world)
    force = forces_obj.sum(axis=1) + env_obj.sum(axis=1)
    torque = np.cross(points, forces_obj).sum(axis=1) + np.cross(dyn.box.corners[None], env_obj).sum(axis=1)
    return (
        np.linalg.norm(force - dyn.wrench[:, :3], axis=1),
        np.linalg.norm(torque - dyn.wrench[:, 3:], axis=1),
    )


def _check_gurobi() -> None:
    """Raise ConfigError (on ``backend``) unless gurobipy imports and its licence starts an environment."""
    try:
        import gurobipy as gp
    except ImportError as err:
        raise ConfigError(
            "backend",
            "'gurobi' needs gurobipy, which is not installed; use backend='scip' "
            "(pip install gurobipy for a size-limited licence)",
        ) from err
    try:
        env = gp.Env(empty=True)
        env.setParam("OutputFlag", 0)
        env.start()
        env.dispose()
    except gp.GurobiError as err:
        raise ConfigError("backend", f"'gurobi': gurobipy has no usable licence ({err})") from err


_ISOLATION_GRACE_S = 30.0  # s beyond the time limit before a silent backend child is killed


def _isolated(
    solve: Any, model: MIQPModel, limit: float, *, grace_s: float = _ISOLATION_GRACE_S
) -> tuple[np.ndarray | None, str, int, float, str]:
    """Run ``solve(model, limit)`` in a forked child process and return its result.

    SCIP can abort the whole process from native code (a glibc malloc assertion, reproducibly on one
    Table 2 task with 2 SC); in a child, such a crash becomes the status "crashed (<exit code>)", a failed
    trial, and the trials already computed stay. A child silent beyond the time limit plus a grace period
    is killed.
    """
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    receiver, sender = ctx.Pipe(duplex=False)

    def child() -> None:
        try:
            sender.send(solve(model, limit))
        except Exception as err:  # noqa: BLE001 - reported to the parent as a status word
            word = f"error ({type(err).__name__}: {err})"
            sender.send((None, word, 0, math.nan, word))
        finally:
            sender.close()

    proc = ctx.Process(target=child, daemon=True)
    proc.start()
    sender.close()
    result = None
    # A child that aborts in native code can also hang instead of exiting: wait for the time limit plus a
    # grace period, then kill it.
    if receiver.poll(limit + grace_s):
        try:
            result = receiver.recv()
        except EOFError:  # the child died without sending: a native crash
            result = None
    if result is None and proc.is_alive():
        proc.kill()
    proc.join()
    receiver.close()
    if result is None:
        log.warning("the MIQP backend crashed (exit code %s): no solution", proc.exitcode)
        return None, f"crashed ({proc.exitcode})", 0, math.nan, f"crashed ({proc.exitcode})"
    return result
