"""The jump gait of Solo12 on stepping stones: timing, CoM reference, swing feet and centroidal problems."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from contactplan.config import require
from contactplan.geometry import quintic
from contactplan.solvers.centroidal_admm import CentroidalProblem, CentroidalSolution

if TYPE_CHECKING:
    from contactplan.solvers.centroidal_admm import CentroidalADMM

GRAVITY = 9.81
_TIME_EPS = (
    1e-9  # s: knot times such as 3 * 0.05 carry rounding; phase boundaries are decided with this slack
)
_BELOW_ONE = float(np.nextafter(1.0, 0.0))


def _hermite(pa, va, pb, vb, tau, duration):
    """Cubic Hermite p(τ), ṗ(τ) on [0, duration] from (pa, va) to (pb, vb); arrays broadcast."""
    u = tau / duration
    u2, u3 = u * u, u * u * u
    pos = (2 * u3 - 3 * u2 + 1) * pa + (u3 - 2 * u2 + u) * duration * va + (-2 * u3 + 3 * u2) * pb
    pos = pos + (u3 - u2) * duration * vb
    vel = (6 * u2 - 6 * u) * pa / duration + (3 * u2 - 4 * u + 1) * va + (-6 * u2 + 6 * u) * pb / duration
    vel = vel + (3 * u2 - 2 * u) * vb
    return pos, vel


@dataclass(frozen=True, kw_only=True)
class JumpGait:
    """All four feet land and leave together: stance s on ``footholds[s]``, then a flight to stance s + 1.

    Stance s lasts t ∈ [s·T, s·T + stance_fraction·T), the flight to stance s + 1 until (s + 1)·T; the last
    stance is held forever (the robot stands on the goal). Knots are ``knot_dt`` apart; the force of knot k
    acts over [t_k, t_k + knot_dt), so a period has ``period / knot_dt`` knots of which
    ``stance_fraction · period / knot_dt`` are stance knots.

    Attributes:
        period: T, s, one stance and one flight.
        stance_fraction: share of the period in stance.
        knot_dt: s, knot step of the centroidal problems.
        com_height: m, nominal CoM height above the mean height of the stance stones (contact points).
        swing_height: m, swing-foot apex above the higher of the two stones.
        mu: friction coefficient of the planner's Coulomb cones.
        force_bounds: (x, y, z) factors of the per-foot force bounds, see :meth:`force_max`.
        horizon_stances: stances in one MPC horizon.
    """

    period: float = 0.5
    stance_fraction: float = 0.4
    knot_dt: float = 0.05
    # SPEC: 0.27; this URDF stands with its CoM 0.21 m above the feet; 0.25 measured best (README).
    com_height: float = 0.25
    swing_height: float = 0.045
    mu: float = 0.8
    force_bounds: tuple[float, float, float] = (0.15, 0.15, 0.3)
    horizon_stances: int = 2

    def __post_init__(self) -> None:
        for key in ("period", "knot_dt", "com_height", "mu"):
            value = getattr(self, key)
            require(math.isfinite(value) and value > 0, key, f"must be a finite number > 0, got {value}")
        require(
            0 < self.stance_fraction < 1, "stance_fraction", f"must lie in (0, 1), got {self.stance_fraction}"
        )
        ok = math.isfinite(self.swing_height) and self.swing_height >= 0
        require(ok, "swing_height", f"must be >= 0, got {self.swing_height}")
        per = self.period / self.knot_dt
        st = self.stance_fraction * per
        whole = abs(per - round(per)) <= 1e-9 * per and abs(st - round(st)) <= 1e-9 * per and round(st) >= 1
        require(
            whole,
            "period",
            f"({self.period}) and stance_fraction * period must be whole multiples of knot_dt "
            f"({self.knot_dt}), with at least one stance knot",
        )
        ok = len(self.force_bounds) == 3 and all(math.isfinite(b) and b > 0 for b in self.force_bounds)
        require(ok, "force_bounds", f"must be 3 numbers > 0, got {self.force_bounds}")
        ok = int(self.horizon_stances) == self.horizon_stances and self.horizon_stances >= 1
        require(ok, "horizon_stances", f"must be an integer >= 1, got {self.horizon_stances}")

    # ------------------------------------------------------------------ timing
    @property
    def stance_time(self) -> float:
        """s, duration of a stance."""
        return self.stance_fraction * self.period

    @property
    def flight_time(self) -> float:
        """s, duration of a flight."""
        return (1.0 - self.stance_fraction) * self.period

    @property
    def knots_per_period(self) -> int:
        return round(self.period / self.knot_dt)

    def duration(self, n_stances: int) -> float:
        """s, time of a plan of ``n_stances`` stances: n − 1 jumps and one period standing on the last one."""
        if int(n_stances) != n_stances or n_stances < 1:
            raise ValueError(f"n_stances must be an integer >= 1, got {n_stances}")
        return n_stances * self.period

    def phase(self, t: float, n_stances: int | None = None) -> tuple[int, bool, float]:
        """Where the gait is at time t.

        Args:
            t: s, time from the start of stance 0 (>= 0).
            n_stances: number of stances of the plan; from the last one on the robot stands forever
                (None: the schedule repeats without end).

        Returns:
            (stance index s, in_stance, phase): during stance s the phase runs over [0, 1) of the stance;
            during the flight from stance s to s + 1 over [0, 1) of the flight. In the last, held stance the
            phase grows as in any stance and stays just below 1 afterwards.
        """
        if not (math.isfinite(t) and t >= -_TIME_EPS):
            raise ValueError(f"t must be a finite time >= 0, got {t}")
        t = max(t, 0.0)
        s = int(math.floor((t + _TIME_EPS) / self.period))
        if n_stances is not None:
            if int(n_stances) != n_stances or n_stances < 1:
                raise ValueError(f"n_stances must be an integer >= 1, got {n_stances}")
            if s >= n_stances - 1:
                tau = t - (n_stances - 1) * self.period
                return n_stances - 1, True, min(max(tau / self.stance_time, 0.0), _BELOW_ONE)
        tau = t - s * self.period
        if tau < self.stance_time - _TIME_EPS:
            return s, True, min(max(tau / self.stance_time, 0.0), _BELOW_ONE)
        return s, False, min(max((tau - self.stance_time) / self.flight_time, 0.0), _BELOW_ONE)

    # ------------------------------------------------------------------ forces
    def force_max(self, mass: float) -> np.ndarray:
        """Per-foot force bounds (3,), N: |f_x| ≤ [0], |f_y| ≤ [1], 0 ≤ f_z ≤ [2].

        SPEC.md gives "(0.15, 0.15, 0.3)·m g". Read as newtons per foot these bounds cannot lift the robot:
        four feet give at most 4 · 0.3 m g = 1.2 m g, while a periodic jump needs m g / stance_fraction
        = 2.5 m g on average during a 40 % stance. The reference code applies m g to the mass-normalised
        force F = f/m, i.e. F ≤ factors · m g (m/s²), hence f ≤ factors · m² g. That reading is the one
        implemented: for Solo12 (2.98 kg) f_z ≤ 0.3 · 2.98² · 9.81 = 26.1 N per foot, 4 × 26.1 N = 3.6 m g.

        Args:
            mass: kg.
        """
        if not (math.isfinite(mass) and mass > 0):
            raise ValueError(f"mass must be a finite number > 0, got {mass}")
        return np.asarray(self.force_bounds, dtype=float) * mass * mass * GRAVITY

    # ------------------------------------------------------------------ schedule and reference
    def _check_footholds(self, footholds) -> np.ndarray:
        footholds = np.asarray(footholds, dtype=float)
        if footholds.ndim != 3 or footholds.shape[1:] != (4, 3) or footholds.shape[0] < 1:
            raise ValueError(f"footholds must be (S, 4, 3) contact points, got shape {footholds.shape}")
        if not np.all(np.isfinite(footholds)):
            raise ValueError("footholds must be finite")
        return footholds

    def schedule(self, t, n_stances: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`phase` of a plan of ``n_stances``: stance index (N,), in_stance (N,) and the
        time since the stance or flight began (N,) s, for times t (N,) s."""
        return self._schedule(t, n_stances)

    def _schedule(self, t: np.ndarray, n_stances: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`phase`: stance index (N,), in_stance (N,), time since the phase began (N,), s."""
        t = np.maximum(np.asarray(t, dtype=float), 0.0)
        s = np.floor((t + _TIME_EPS) / self.period).astype(int)
        s = np.minimum(s, n_stances - 1)
        tau = t - s * self.period
        held = s == n_stances - 1
        in_stance = held | (tau < self.stance_time - _TIME_EPS)
        since = np.where(in_stance, tau, tau - self.stance_time)
        return s, in_stance, since

    def com_reference(self, footholds, t) -> tuple[np.ndarray, np.ndarray]:
        """Reference CoM position and velocity at times t: (N, 3) m and (N, 3) m/s, world frame.

        Stance s has its CoM over the centre of its four contact points, com_height above their mean height.
        Flights are ballistic: xy at constant velocity and z a parabola under gravity, from the CoM at
        take-off to the CoM at landing. In xy the flights lie on the piecewise-linear path through the stance
        centres at mid-stance, and in z the CoM is at the nominal height at touch-down and take-off; within a
        stance both follow the cubic Hermite curve that joins the landing and the take-off position and
        velocity (so at mid-stance the CoM is |Δv_xy|·T_stance/8 from the centre where the horizontal speed
        changes). The robot starts at rest and comes to rest in its last stance.
        """
        footholds = self._check_footholds(footholds)
        t = np.atleast_1d(np.asarray(t, dtype=float))
        S = footholds.shape[0]
        centre = footholds.mean(axis=1)  # (S, 3)
        height = centre[:, 2] + self.com_height
        T, Ts, Tf = self.period, self.stance_time, self.flight_time
        mid = np.arange(S) * T + 0.5 * Ts
        slopes = np.zeros((S + 1, 2))  # xy velocity of the linear path before mid[0], between mids, after
        if S > 1:
            slopes[1:-1] = np.diff(centre[:, :2], axis=0) / T

        def linear_xy(time):
            pos = np.stack([np.interp(time, mid, centre[:, i]) for i in range(2)], axis=-1)
            seg = np.searchsorted(mid, time, side="right")
            return pos, slopes[seg]

        dh = np.diff(height) / Tf  # (S - 1,)
        v_takeoff = np.append(dh + 0.5 * GRAVITY * Tf, 0.0)  # (S,), 0: the last stance comes to rest
        v_landing = np.insert(dh - 0.5 * GRAVITY * Tf, 0, 0.0)  # (S,), 0: start at rest

        s, in_stance, since = self._schedule(t, S)
        pos = np.empty((t.shape[0], 3))
        vel = np.empty((t.shape[0], 3))
        # flights
        fl = ~in_stance
        if np.any(fl):
            p, v = linear_xy(t[fl])
            pos[fl, :2], vel[fl, :2] = p, v
            sf, tau = s[fl], since[fl]
            ddh = height[np.minimum(sf + 1, S - 1)] - height[sf]
            pos[fl, 2] = height[sf] + ddh * tau / Tf + 0.5 * GRAVITY * tau * (Tf - tau)
            vel[fl, 2] = ddh / Tf + 0.5 * GRAVITY * (Tf - 2 * tau)
        st = in_stance
        if np.any(st):
            ss = s[st]
            tau = np.minimum(since[st], Ts)  # the held last stance stays at its end point
            start = ss * T
            pa, va = linear_xy(start)
            pb, vb = linear_xy(start + Ts)
            first, last = ss == 0, ss == S - 1
            va[first] = 0.0
            pb[last], vb[last] = centre[ss[last], :2], 0.0
            p, v = _hermite(pa, va, pb, vb, tau[:, None], Ts)
            pos[st, :2], vel[st, :2] = p, v
            p, v = _hermite(height[ss], v_landing[ss], height[ss], v_takeoff[ss], tau, Ts)
            pos[st, 2], vel[st, 2] = p, v
            done = since[st] >= Ts
            vel_st = vel[st]
            vel_st[done] = 0.0
            vel[st] = vel_st
        return pos, vel

    def centroidal_problem(
        self,
        footholds,
        *,
        t0: float,
        x0: np.ndarray,
        mass: float,
        n_knots: int | None = None,
        gravity: float = GRAVITY,
        momentum: np.ndarray | None = None,
        momentum_weight: float = 1.0,
        momentum_lead: float = 0.1,
        reference: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> CentroidalProblem:
        """The centroidal problem of the horizon that starts at time t0 (knots t0, t0 + dt, ...).

        Args:
            footholds: (S, 4, 3) contact points of the stances, world frame, m (stance s = footholds[s]).
            t0: s, time of the first knot (from the start of stance 0).
            x0: (9,) current state [c (m), ċ (m/s), L/m (m²/s)], world frame.
            mass: kg.
            n_knots: K force knots; default horizon_stances · period / knot_dt.
            reference: the CoM reference (positions (K + 1, 3) m, velocities (K + 1, 3) m/s) at the knot
                times, when the caller has it (an MPC computes it once per run); default
                :meth:`com_reference`.
            momentum: (S − 1, 3) angular momentum / m (m²/s, world frame, about the CoM) to carry through
                each flight, or None (zero everywhere). The reference holds it over the flight and over the
                last ``momentum_lead`` s of the stance before its take-off, with the momentum weight there
                multiplied by ``momentum_weight``; after the landing it is zero again.

        Returns:
            A :class:`CentroidalProblem` whose contact and feet follow the schedule (a swing foot carries the
            position of its next stance; its force is zero), x_ref the :meth:`com_reference` with zero angular
            momentum, force bounds :meth:`force_max` and the gait's μ.
        """
        footholds = self._check_footholds(footholds)
        if n_knots is None:
            n_knots = self.horizon_stances * self.knots_per_period
        if int(n_knots) != n_knots or n_knots < 1:
            raise ValueError(f"n_knots must be an integer >= 1, got {n_knots}")
        if not (math.isfinite(t0) and t0 >= 0):
            raise ValueError(f"t0 must be a finite time >= 0, got {t0}")
        S = footholds.shape[0]
        times = t0 + self.knot_dt * np.arange(int(n_knots) + 1)
        s, in_stance, _ = self._schedule(times[:-1], S)
        contact = np.repeat(in_stance[:, None], 4, axis=1)
        feet = footholds[np.where(in_stance, s, np.minimum(s + 1, S - 1))]
        if reference is None:
            c, v = self.com_reference(footholds, times)
        else:
            c, v = reference
            if c.shape != (times.shape[0], 3) or v.shape != (times.shape[0], 3):
                raise ValueError(
                    f"reference must be two ({times.shape[0]}, 3) arrays, got {c.shape}, {v.shape}"
                )
        x_ref = np.zeros((times.shape[0], 9))
        x_ref[:, :3], x_ref[:, 3:6] = c, v
        weight = None
        if momentum is not None:
            momentum = np.asarray(momentum, dtype=float)
            if momentum.shape != (max(S - 1, 0), 3) or not np.all(np.isfinite(momentum)):
                raise ValueError(f"momentum must be finite (S - 1, 3) = ({S - 1}, 3), got {momentum.shape}")
            ks, kin, ksince = self._schedule(times, S)
            carry = (~kin) | (kin & (ks < S - 1) & (self.stance_time - ksince <= momentum_lead + _TIME_EPS))
            carry &= ks < S - 1
            if np.any(carry):
                x_ref[carry, 6:] = momentum[ks[carry]]
                weight = np.where(carry, float(momentum_weight), 1.0)
        return CentroidalProblem(
            dt=self.knot_dt,
            mass=mass,
            mu=self.mu,
            x0=np.asarray(x0, dtype=float),
            contact=contact,
            feet=feet,
            x_ref=x_ref,
            force_max=self.force_max(mass),
            gravity=gravity,
            momentum_weight=weight,
        )

    def rest_state(self, footholds) -> np.ndarray:
        """(9,) centroidal state at rest, the CoM ``com_height`` above the centre of the first stance."""
        footholds = self._check_footholds(footholds)
        x0 = np.zeros(9)
        x0[:3] = footholds[0].mean(axis=0) + np.array([0.0, 0.0, self.com_height])
        return x0

    def plan_problem(self, footholds, *, x0: np.ndarray, mass: float) -> CentroidalProblem:
        """The problem of the whole plan from t = 0: every stance and flight, then the last stance held for
        one period (K = S · period / knot_dt knots)."""
        footholds = self._check_footholds(footholds)
        n = footholds.shape[0] * self.knots_per_period
        return self.centroidal_problem(footholds, t0=0.0, x0=x0, mass=mass, n_knots=n)

    def plan_centroidal(
        self, footholds, *, x0: np.ndarray, mass: float, solver: CentroidalADMM
    ) -> CentroidalSolution:
        """Solve the whole plan at once (:meth:`plan_problem`): the offline feasibility check of a plan.

        Write it into a plan file with :func:`contactplan.solvers.centroidal_admm.plan_section` and
        :func:`contactplan.plans.stepping_stones_plan`.
        """
        return solver.solve(self.plan_problem(footholds, x0=x0, mass=mass))

    # ------------------------------------------------------------------ feet
    def swing_foot(self, p0, p1, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Swing-foot curve from p0 to p1 (world frame, m) at curve parameter s ∈ [0, 1].

        xy follows the quintic 10s³ − 15s⁴ + 6s⁵ from p0 to p1; z rises by a quintic to the apex
        max(p0_z, p1_z) + swing_height at s = ½ and falls by a quintic to p1_z; velocity and acceleration
        vanish at both ends (and the vertical ones at the apex).

        Args:
            p0, p1: (..., 3) lift-off and touch-down points.
            s: scalar or array that broadcasts with p0[..., 0].

        Returns:
            (pos, dpos/ds, d²pos/ds²), each (..., 3); divide by the flight time (or its square) for m/s
            (m/s²).
        """
        p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
        s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
        sig, dsig, ddsig = quintic(s)
        pos = p0 + (p1 - p0) * sig[..., None]
        vel = (p1 - p0) * dsig[..., None]
        acc = (p1 - p0) * ddsig[..., None]
        apex = np.maximum(p0[..., 2], p1[..., 2]) + self.swing_height
        rising = s < 0.5
        u = np.where(rising, 2 * s, 2 * s - 1)
        q, dq, ddq = quintic(u)
        z_from = np.where(rising, p0[..., 2], apex)
        z_to = np.where(rising, apex, p1[..., 2])
        pos[..., 2] = z_from + (z_to - z_from) * q
        vel[..., 2] = (z_to - z_from) * 2 * dq
        acc[..., 2] = (z_to - z_from) * 4 * ddq
        return pos, vel, acc

    def foot_trajectory(self, footholds, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`foot_targets` at many times at once: pos (N, 4, 3) m, vel (N, 4, 3) m/s, acc (N, 4, 3)
        m/s², contact (N, 4) bool, for times t (N,) s. A controller reads its references from these arrays
        instead of evaluating the gait at every step."""
        footholds = self._check_footholds(footholds)
        t = np.atleast_1d(np.asarray(t, dtype=float))
        S = footholds.shape[0]
        s, in_stance, since = self._schedule(t, S)
        pos = footholds[s].copy()
        vel = np.zeros_like(pos)
        acc = np.zeros_like(pos)
        fl = ~in_stance
        if np.any(fl):
            Tf = self.flight_time
            ph = np.clip(since[fl] / Tf, 0.0, _BELOW_ONE)
            p, v, a = self.swing_foot(footholds[s[fl]], footholds[s[fl] + 1], ph[:, None])
            pos[fl], vel[fl], acc[fl] = p, v / Tf, a / (Tf * Tf)
        contact = np.repeat(in_stance[:, None], 4, axis=1)
        return pos, vel, acc, contact

    def foot_targets(self, footholds, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Desired foot contact points at time t: pos (4, 3) m, vel (4, 3) m/s, acc (4, 3) m/s², contact (4,).

        Stance feet rest on their stone; in flight each foot follows :meth:`swing_foot` from its stance to
        the next, with the curve parameter the flight phase.
        """
        footholds = self._check_footholds(footholds)
        S = footholds.shape[0]
        s, in_stance, ph = self.phase(float(t), S)
        zeros = np.zeros((4, 3))
        if in_stance:
            return footholds[s].copy(), zeros, zeros.copy(), np.ones(4, dtype=bool)
        pos, vel, acc = self.swing_foot(footholds[s], footholds[s + 1], np.full(4, ph))
        Tf = self.flight_time
        return pos, vel / Tf, acc / (Tf * Tf), np.zeros(4, dtype=bool)
