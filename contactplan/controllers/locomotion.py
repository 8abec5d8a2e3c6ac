"""Closed-loop execution of a stepping-stone plan in physics: jump-gait MPC, centroidal ADMM, whole body."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from contactplan.config import at_least, configure, positive, require
from contactplan.controllers.gait import JumpGait
from contactplan.plans.stepping_stones import GOAL_XY_TOL_M

log = logging.getLogger(__name__)


@dataclass
class ExecutionResult:
    """The physics run of one contact plan.

    Attributes:
        success: the test of SPEC.md passed (the feet stood on the goal stones for ``success_checks``
            consecutive checks, the base within the plan format's 0.1 m (xy) of the goal stones' centre;
            at no simulator step a non-foot contact or a foot below a third of the stone height).
        reason: "success", or why the run stopped: "non-foot contact", "foot below stones", "fell",
            "foot off its stone", "timeout", "controller". Every failure but "timeout" stops the run at the
            step (or check) where it became certain.
        detail: what stopped a failed run and when, e.g. "FL_LOWER_LEG touched stone 41 at t = 1.203 s";
            empty for a success, and for a timeout unless the feet ended on the goal with the base too far
            from its centre.
        feasible: same as ``success`` (the verdict the search reads).
        score: fraction of the plan's stances on which the robot stood as planned, in [0, 1].
        duration_s: simulated time, s.
        base: (N, 8) base samples [t, x, y, z, qx, qy, qz, qw] at 50 Hz, world frame.
        final_feet_stones: stone id under each foot (FL, FR, HL, HR) at the end, None where none.
        stances_reached: number of leading stances of the plan the robot stood on.
        peak_torque: largest |τ| commanded, N·m (after the robot's limit is applied).
        time_s: wall time of the run.
        stats: time split (sim_s, mpc_s, wbc_s), replans, share of converged MPC solves, ADMM iterations,
            the simulated time (simulated_s) and the real-time factor (simulated / wall time).
        frames: RGB frames (H, W, 3) uint8 from the simulator's offscreen renderer, when asked for.
        jumps: the stances executed (the plan given, as ``on_stance`` changed it).
        failed_stance: index in ``jumps`` of the stance a failed run was standing on or flying to when it
            stopped (None for a success or a timeout): the run up to its failure depends on the plan's
            stances up to this one and on the MPC's look-ahead beyond it.
    """

    success: bool
    reason: str
    score: float
    duration_s: float
    base: np.ndarray
    final_feet_stones: list[int | None]
    stances_reached: int
    peak_torque: float
    time_s: float
    stats: dict[str, float] = field(default_factory=dict)
    frames: list[np.ndarray] = field(default_factory=list)
    detail: str = ""
    jumps: list[tuple[int, int, int, int]] = field(default_factory=list)
    failed_stance: int | None = None

    @property
    def feasible(self) -> bool:
        return self.success


@dataclass(frozen=True, kw_only=True)
class ExecutionConfig:
    """Parameters of :class:`JumpMPCExecutor` (see its Args); the physics checker's config extends it."""

    replan_period: float = 0.05  # s between MPC solves
    success_checks: int = 15  # consecutive checks on the goal stones that make a success
    check_period: float = 0.025  # s between checks of the goal stones
    stone_margin: float = 0.01  # m beyond the stone radius that still counts as on the stone
    min_base_height: float = 0.08  # m above the lowest foothold under which the robot has fallen
    extra_time: float = 0.5  # s after the last landing and the checks before a timeout
    leg_drop: float = 0.22  # m, the largest CoM height above a swing foot's target (the legs' reach)
    half_knot_lead: bool = True  # MPC x0 / CoM reference half a knot ahead (semi-implicit positions)
    acceleration_feedforward: bool = True  # the planned forces' CoM acceleration enters the WBC
    landing_blend: float = 0.05  # s from the touch-down base orientation to level
    stop_off_stone: bool = True  # stop at once when a stance foot is off its planned stone
    off_stone_delay: float = 0.02  # s after a touch-down before a stance foot must be on its stone
    max_tilt: float = 1.0  # rad of base roll or pitch beyond which the robot has fallen
    mpc_max_iters: int | None = None  # ADMM iterations of one MPC solve at most (None: the solver's)
    flight_momentum: bool = True  # plan the angular momentum that each flight needs to land level
    # factor of the MPC's momentum weight where it is planned (1 lost 3 of 40 alpha = 1 plans in PyBullet)
    flight_momentum_weight: float = 20.0
    flight_momentum_lead: float = 0.1  # s before take-off from which the MPC tracks that momentum
    flight_spin_gain: float = 3.0  # factor of the base's feed-forward spin-up before take-off
    flight_momentum_gain: float = 3.0  # 1/1, feedback of the momentum error on that spin

    def __post_init__(self) -> None:
        positive(self, "replan_period", "check_period", "leg_drop", "max_tilt")
        at_least(self, 1, "success_checks")
        at_least(self, 0, "stone_margin", "extra_time", "landing_blend", "off_stone_delay")
        at_least(self, 0, "flight_momentum_weight", "flight_momentum_lead")
        at_least(self, 0, "flight_spin_gain", "flight_momentum_gain")
        ok = self.mpc_max_iters is None or (isinstance(self.mpc_max_iters, int) and self.mpc_max_iters >= 1)
        require(ok, "mpc_max_iters", f"must be an integer >= 1 or null, got {self.mpc_max_iters!r}")


class JumpMPCExecutor:
    """Executes a jump plan with MPC replanning on the centroidal ADMM and whole-body control.

    Every ``replan_period`` the centroidal problem of the next ``gait.horizon_stances`` stances is solved
    from the measured centroidal state (CoM, CoM velocity, angular momentum / m, world frame). Between
    replans the whole-body controller tracks the CoM motion that the planned forces give from the state
    measured at the replan (exact integration, see ``_ForceTrajectory``), with the planned forces as
    feed-forward and the gait's foot trajectories, at the simulator's rate (1 kHz).

    Args:
        cfg: the parameters below (``ExecutionConfig``; or its keys as keywords).
        robot: the Solo12 model (``contactplan.robots.solo12``).
        simulator: a ``contactplan.simulators`` backend.
        controller: the whole-body controller (``contactplan.controllers.whole_body``).
        gait: the jump gait (timing, heights, force bounds).
        replan_period: s between MPC solves (a multiple of the simulator step).
        success_checks: consecutive checks on the goal stones that make a success.
        check_period: s between two checks of the goal stones. Non-foot contacts, the feet's height and
            a fall are checked at every simulator step: a knee or shin strike lasts a few steps.
        stone_margin: m, a foot stands on a stone when its contact point is within radius + margin (xy)
            and 2 cm (z) of the stone top.
        min_base_height: m above the lowest stone top under which the robot has fallen.
        extra_time: s allowed after the last landing beyond the success checks before "timeout".
        leg_drop: m, the largest height of the CoM above a swing foot's target (the legs' comfortable reach).
        half_knot_lead: the model's positions lead its velocities by half a knot (semi-implicit Euler): the
            MPC starts from the CoM extrapolated half a knot ahead and tracks the gait's CoM reference half
            a knot later. False: the measured CoM and the reference at the knot times (24 randomised plans:
            13/24 successes in PyBullet against 20/24).
        acceleration_feedforward: give the WBC the CoM acceleration of the planned forces (the base
            acceleration of its inverse dynamics); False: zero.
        stop_off_stone: in a stance, ``off_stone_delay`` s or more after its touch-down, stop with "foot
            off its stone" when a foot's contact point is more than 2 cm below its planned stone's top (at
            every step) or farther than the stone radius plus the foot radius (xy) from its centre (at every
            check): no stone carries that foot, and it cannot stand on the plan's stones.
        off_stone_delay: s after a touch-down before its stance feet must stand on their stones.
        max_tilt: rad; a base rolled or pitched beyond it has fallen ("fell"), checked at every step.
        flight_momentum: in flight the angular momentum L about the CoM is constant, and the legs swinging
            from one stance to the next turn the base against it (about 0.3 rad of roll on a sideways jump
            with L = 0). Per flight the planned leg motion (IK of the gait's swing feet under a level base
            on the CoM reference) gives the legs' own momentum h(t); with L = mean h over the flight the
            base turns one way and back, and lands level. The MPC tracks L/m from ``flight_momentum_lead``
            s before take-off to the landing, with its momentum weight times ``flight_momentum_weight``;
            the whole-body controller turns the base into the take-off over the same time (see
            :class:`_SpinUp`). False: zero momentum planned, the base held level until take-off.
        flight_spin_gain: the base's angular velocity ramps to ``flight_spin_gain`` · I_G⁻¹ L at take-off
            (I_G the standing robot's locked inertia): the stance legs' joint PD tracks a base velocity
            loosely (gain 1 carried about a third of L into the flight).
        flight_momentum_gain: plus ``flight_momentum_gain`` · I_G⁻¹ (L_ramp − L_measured), the feedback on
            the measured centroidal momentum (the stance before it leaves some).
    """

    def __init__(
        self,
        cfg: ExecutionConfig | None = None,
        *,
        robot: Any,
        simulator: Any,
        controller: Any,
        gait: JumpGait,
        **params: Any,
    ) -> None:
        cfg = configure(ExecutionConfig, cfg, params) if not isinstance(cfg, ExecutionConfig) else cfg
        dt = simulator.dt
        for key in ("replan_period", "check_period"):
            ratio = getattr(cfg, key) / dt
            require(
                abs(ratio - round(ratio)) <= 1e-6,
                key,
                f"must be a positive multiple of the simulator step {dt}, got {getattr(cfg, key)}",
            )
        self.cfg = cfg
        self.robot, self.simulator, self.controller, self.gait = robot, simulator, controller, gait
        self.replan_steps = round(cfg.replan_period / dt)
        self.check_steps = round(cfg.check_period / dt)
        self.success_checks = cfg.success_checks
        self.stone_margin, self.min_base_height, self.extra_time = (
            cfg.stone_margin,
            cfg.min_base_height,
            cfg.extra_time,
        )
        self.leg_drop = cfg.leg_drop
        self.half_knot_lead = cfg.half_knot_lead
        self.acceleration_feedforward = cfg.acceleration_feedforward
        self.landing_blend = cfg.landing_blend
        self.stop_off_stone, self.off_stone_delay = cfg.stop_off_stone, cfg.off_stone_delay
        # |roll| or |pitch| > max_tilt  <=>  the base z axis's world z component < cos(max_tilt)
        self._min_up = float(np.cos(cfg.max_tilt))
        self.flight_momentum = cfg.flight_momentum
        self.mpc_max_iters = cfg.mpc_max_iters
        self.flight_momentum_weight, self.flight_momentum_lead = (
            cfg.flight_momentum_weight,
            cfg.flight_momentum_lead,
        )
        self.flight_momentum_gain = cfg.flight_momentum_gain
        self.flight_spin_gain = cfg.flight_spin_gain
        self._loaded_terrain: Any = None
        self._scene_removed: set[int] = set()  # the removed stones of the scene loaded

    def run(
        self,
        terrain: Any,
        jumps: list[tuple[int, int, int, int]],
        solver: Any,
        *,
        frame_every_s: float = 0.0,
        on_stance: StanceHook | None = None,
        perturbation: Perturbation | None = None,
        goal: Sequence[int] | None = None,
    ) -> ExecutionResult:
        """Execute ``jumps`` (stone ids per stance, FL FR HL HR; first start, last goal) on ``terrain``.

        Args:
            on_stance: called at the start of every stance s of the plan, its last included (t = s ·
                period, before the jump that ends it) as ``on_stance(s, q, v, jumps)`` with the simulator
                state (pinocchio conventions) and the plan so far; it returns None (the plan goes on, or
                ends at its last stance) or the stances that replace ``jumps[s + 1:]`` (a policy that plans
                the next jumps as the robot moves; an empty list ends the plan at stance s). The references
                of the gait, the MPC and the whole-body controller follow the new plan from that step on.
                Stones that the hook adds to ``terrain.removed`` leave the simulated scene at once.
            perturbation: offsets of the initial base state and of the contact points on their stones (see
                :class:`Perturbation`); None: none.
            goal: the stones of the success test (None: the plan's last stance, as ``on_stance`` leaves it).
        """
        import pinocchio as pin

        wall0 = time.perf_counter()
        robot, sim, gait = self.robot, self.simulator, self.gait
        jumps = [tuple(int(i) for i in stance) for stance in jumps]
        if self._loaded_terrain is not terrain or self._scene_removed != {int(i) for i in terrain.removed}:
            sim.load(
                robot,
                stones=terrain.stones,
                heights=terrain.heights,
                radius=terrain.radius,
                removed=terrain.removed,
            )
            self._loaded_terrain = terrain
            self._scene_removed = {int(i) for i in terrain.removed}
        offsets = None if perturbation is None else perturbation.foothold_offsets
        footholds = _footholds(terrain, jumps, offsets)  # (S, 4, 3) contact points on stone tops
        fixed_goal = None if goal is None else tuple(int(i) for i in goal)
        goal = fixed_goal or jumps[-1]
        q, v = self.initial_state(footholds[0])
        if perturbation is not None:  # the base moved, the feet on their contact points
            q[:3] += perturbation.base_offset
            q[7:] = robot.inverse_kinematics(q[:7], footholds[0], q0=q[7:])
            v[:6] += perturbation.base_velocity
        sim.reset(q, v)
        self.controller.reset(q)
        dt = sim.dt
        frame_steps = round(frame_every_s / dt) if frame_every_s > 0 else 0
        model, data = robot.model, robot.model.createData()
        mass = robot.mass
        low_z = float(np.min(terrain.heights)) / 3.0
        pin.ccrba(model, data, q, np.zeros(model.nv))  # data.Ig: the standing robot's locked inertia
        inertia = np.asarray(data.Ig.inertia).copy()

        plan = None
        traj: _ForceTrajectory | None = None
        plan_t0 = 0.0
        samples: list[list[float]] = []
        frames: list[np.ndarray] = []
        on_goal = 0
        reached = np.zeros(len(jumps), dtype=bool)
        peak = 0.0
        reason, detail = "timeout", ""
        off_centre = ""  # at the last check: the feet on the goal, the base too far from its centre
        success = False
        t_sim = t_mpc = t_wbc = 0.0
        solves = converged = 0
        iters: list[int] = []
        stones_now: list[int | None] = [None] * 4
        step = -1  # the step being taken (the last one taken once the loop ends)
        was_contact, touchdown_t, touchdown_quat = True, -np.inf, np.array([0.0, 0.0, 0.0, 1.0])
        feet_measured = getattr(self.controller, "feet_measured", None) is not None
        limit = robot.torque_limit
        block0 = 0
        n_knots = gait.horizon_stances * gait.knots_per_period
        knot_steps = round(gait.knot_dt / dt)
        exact = abs(gait.knot_dt / dt - knot_steps) < 1e-9 and self.replan_steps % knot_steps == 0
        period_steps = gait.period / dt
        decide = on_stance is not None and abs(period_steps - round(period_steps)) < 1e-9
        if on_stance is not None and not decide:
            raise ValueError(
                f"on_stance needs a gait period ({gait.period} s) that is a multiple of dt ({dt} s)"
            )
        period_steps = round(period_steps)
        t_plan = 0.0
        ref = self._references(footholds, dt, inertia)
        n_steps = ref.n_steps
        while step + 1 < n_steps:
            step += 1
            t = step * dt
            q, v = sim.state()
            stance_now = step // period_steps if decide else 0
            if decide and step % period_steps == 0 and stance_now < len(jumps):
                t0 = time.perf_counter()
                ahead = on_stance(stance_now, q, v, list(jumps))
                vanished = {int(i) for i in terrain.removed} - self._scene_removed
                if vanished:  # the hook removed stones: they leave the scene
                    sim.remove_stones(sorted(vanished))
                    self._scene_removed |= vanished
                if ahead is not None:
                    jumps = jumps[: stance_now + 1] + [tuple(int(i) for i in st) for st in ahead]
                    footholds = _footholds(terrain, jumps, offsets)  # stance i keeps offset i
                    goal = fixed_goal or jumps[-1]
                    reached = np.concatenate([reached, np.zeros(len(jumps), dtype=bool)])[: len(jumps)]
                    ref = self._references(footholds, dt, inertia)
                    n_steps = ref.n_steps
                t_plan += time.perf_counter() - t0
            if step % self.replan_steps == 0:
                t0 = time.perf_counter()
                hg = pin.computeCentroidalMomentum(model, data, q, v)
                c_meas, v_meas = data.com[0].copy(), data.vcom[0].copy()
                c_plan = c_meas.copy()
                if self.half_knot_lead:
                    # The model's positions lead its velocities by half a knot (see _ForceTrajectory).
                    h = 0.5 * gait.knot_dt
                    a_now = traj(t - plan_t0)[2] if traj is not None else np.zeros(3)
                    c_plan += h * v_meas + 0.5 * h * h * a_now
                x0 = np.concatenate([c_plan, v_meas, np.asarray(hg.angular) / mass])
                k0 = step // knot_steps if exact else None
                window = (
                    None if k0 is None else (ref.pos[k0 : k0 + n_knots + 1], ref.vel[k0 : k0 + n_knots + 1])
                )
                problem = gait.centroidal_problem(
                    footholds,
                    t0=t,
                    x0=x0,
                    mass=mass,
                    momentum=ref.momentum,
                    momentum_weight=self.flight_momentum_weight,
                    momentum_lead=self.flight_momentum_lead,
                    reference=window,
                )
                if self.half_knot_lead:
                    if k0 is None:
                        times_k = t + gait.knot_dt * np.arange(problem.x_ref.shape[0]) + 0.5 * gait.knot_dt
                        problem.x_ref[:, :3] = gait.com_reference(footholds, times_k)[0]
                    else:
                        problem.x_ref[:, :3] = ref.half[k0 : k0 + n_knots + 1]
                warm = None
                if plan is not None:
                    n = round(self.replan_steps * dt / gait.knot_dt)
                    warm = plan.shifted(n, x_tail=problem.x_ref[-n:]) if n else plan
                if self.mpc_max_iters is None:
                    plan = solver.solve(problem, warm_start=warm)
                else:
                    plan = solver.solve(problem, warm_start=warm, max_iters=self.mpc_max_iters)
                traj = _ForceTrajectory(
                    plan.forces,
                    mass=mass,
                    knot_dt=gait.knot_dt,
                    com=c_meas,
                    com_velocity=v_meas,
                    gravity=problem.gravity,
                )
                plan_t0 = t
                solves += 1
                converged += bool(plan.converged)
                iters.append(int(plan.iterations))
                t_mpc += time.perf_counter() - t0
                t0 = time.perf_counter()
                # The references of the steps until the next replan.
                block = slice(step, min(step + self.replan_steps, n_steps))
                com_b, vcom_b, acom_b, forces_b = traj.sample(ref.times[block] - plan_t0)
                feet_b = ref.feet[block].copy()
                feet_vel_b, feet_acc_b = ref.feet_vel[block].copy(), ref.feet_acc[block].copy()
                # In flight the CoM rises g·t_f²/8 (11 cm for 0.3 s) above lift-off: a swing curve fixed in
                # the world would ask the legs to stretch beyond their reach. Swing feet stay within
                # leg_drop below the CoM, and come down to the stone as the CoM does before touch-down.
                low = (com_b[:, 2] - self.leg_drop)[:, None]
                lifted = ~ref.contact[block] & (feet_b[..., 2] < low)
                feet_b[..., 2] = np.where(lifted, low, feet_b[..., 2])
                feet_vel_b[..., 2] = np.where(lifted, vcom_b[:, 2:3], feet_vel_b[..., 2])
                feet_acc_b[..., 2] = np.where(lifted, 0.0, feet_acc_b[..., 2])
                if not self.acceleration_feedforward:
                    acom_b = [None] * len(com_b)
                block0 = step
                t_wbc += time.perf_counter() - t0
            t0 = time.perf_counter()
            i = step - block0
            contact = ref.contact[step]
            pose = angular = None
            if ref.spin is not None and ref.spin.active[step]:
                pose = np.zeros(7)
                pose[3:] = ref.spin.quat[step]
                # The ramp's angular velocity plus feedback on the measured centroidal momentum.
                measured = np.asarray(pin.computeCentroidalMomentum(model, data, q, v).angular)
                angular = ref.spin.omega[step] + self.flight_momentum_gain * (
                    ref.spin.inertia_inv @ (ref.spin.momentum[step] - measured)
                )
            elif self.landing_blend > 0:
                lead = ref.lead_contact[step]
                if lead and not was_contact:
                    touchdown_quat, touchdown_t = q[3:7].copy(), t
                was_contact = lead
                w = (t - touchdown_t) / self.landing_blend
                if lead and w < 1.0:
                    # Bring the base from its touch-down orientation to level over landing_blend s.
                    pose = np.zeros(7)
                    pose[3:] = _slerp_level(touchdown_quat, w)
            tau = self.controller.torques(
                q,
                v,
                com=com_b[i],
                base_pose=pose,
                base_angular_velocity=angular,
                com_velocity=vcom_b[i],
                com_acceleration=acom_b[i],
                feet=feet_b[i],
                feet_velocity=feet_vel_b[i],
                feet_acceleration=feet_acc_b[i],
                contact=contact,
                forces=forces_b[i],
            )
            t_wbc += time.perf_counter() - t0
            top = float(np.abs(tau).max())
            if not np.isfinite(top):  # a NaN or inf torque makes the peak non-finite
                reason, detail = "controller", f"non-finite torques at t = {t:.3f} s"
                break
            if top > limit:
                tau = np.clip(tau, -limit, limit)
                top = limit
            peak = max(peak, top)
            t0 = time.perf_counter()
            sim.step(tau)
            t_sim += time.perf_counter() - t0
            if step % 20 == 0:
                samples.append([t, *q[:7]])
            if frame_steps and step % frame_steps == 0:
                frame = sim.render(width=320, height=240, target=q[:3], distance=0.9, yaw=45.0, pitch=-35.0)
                if frame is not None:
                    frames.append(frame)
            # The failures of SPEC.md's success test, at every step: a knee or shin strike lasts a few ms
            # and falls between two check instants. The contacts are those of the step just taken, which
            # the simulators resolve at the state q read before it.
            strike = sim.non_foot_contact()
            if strike is not None:
                reason = "non-foot contact"
                on = "the floor" if strike.stone is None else f"stone {strike.stone}"
                detail = f"{strike.link} touched {on} at t = {t:.3f} s"
                break
            # The controller computed the feet at this q (the same kinematics as robot.foot_positions).
            feet_now = self.controller.feet_measured if feet_measured else self._feet(q, data)
            if self.stop_off_stone and (feet_now[:, 2] < ref.lowest[step]).any():
                stance = int(ref.stance[step])
                off = self._off_stone(terrain, feet_now, footholds[stance], jumps[stance], stance, t)
                if off is not None:
                    reason, detail = "foot off its stone", off
                    break
            if feet_now[:, 2].min() < low_z:
                foot = int(np.argmin(feet_now[:, 2]))
                reason = "foot below stones"
                detail = (
                    f"foot {robot.FEET[foot]} at z = {feet_now[foot, 2]:.3f} m (< {low_z:.3f} m, a third of"
                    f" the lowest stone) at t = {t:.3f} s"
                )
                break
            fallen_z = ref.floor_z + self.min_base_height
            if q[2] < fallen_z:
                reason = "fell"
                detail = f"base at z = {q[2]:.3f} m (< {fallen_z:.3f} m) at t = {t:.3f} s"
                break
            qx, qy = q[3], q[4]
            up = 1.0 - 2.0 * (qx * qx + qy * qy)  # world z of the base z axis (unit quaternion)
            if up < self._min_up:
                reason = "fell"
                detail = f"base tilted {np.degrees(np.arccos(max(up, -1.0))):.0f} deg at t = {t:.3f} s"
                break
            if step % self.check_steps:
                continue
            stance, in_stance, _ = gait.phase(t, len(jumps))
            if ref.settled[step]:
                off = self._off_stone(terrain, feet_now, footholds[stance], jumps[stance], stance, t)
                if off is not None:
                    reason, detail = "foot off its stone", off
                    break
            # On the goal stones, every check_period.
            stones_now = self._stones_under(terrain, feet_now)
            if in_stance and tuple(stones_now) == tuple(jumps[stance]):
                reached[stance] = True
            feet_on_goal = set(stones_now) == set(goal) and None not in stones_now
            # the plan format's test of the final base position (contactplan.plans.stepping_stones)
            base_off = float(np.linalg.norm(q[:2] - terrain.stones[list(goal), :2].mean(axis=0)))
            on_goal = on_goal + 1 if feet_on_goal and base_off <= GOAL_XY_TOL_M else 0
            off_centre = (
                f"feet on the goal stones, the base {base_off:.3f} m (xy) from their centre"
                f" (> {GOAL_XY_TOL_M} m) at t = {t:.3f} s"
                if feet_on_goal and base_off > GOAL_XY_TOL_M
                else ""
            )
            if on_goal >= self.success_checks:
                success, reason = True, "success"
                break
        q, _ = sim.state()
        samples.append([(step + 1) * dt, *q[:7]])
        stones_now = self._stones_under(terrain, robot.foot_positions(q))
        leading = int(np.argmin(reached)) if not reached.all() else len(jumps)
        if reason == "timeout":
            detail = off_centre
        failed_stance = None
        if not success and reason != "timeout":
            s_fail, in_stance_fail, _ = gait.phase(t, len(jumps))
            failed_stance = int(s_fail) if in_stance_fail else min(int(s_fail) + 1, len(jumps) - 1)
        wall = time.perf_counter() - wall0
        return ExecutionResult(
            success=success,
            reason=reason,
            score=leading / len(jumps),
            duration_s=(step + 1) * dt,
            base=np.asarray(samples),
            final_feet_stones=stones_now,
            stances_reached=leading,
            peak_torque=peak,
            time_s=wall,
            stats={
                "sim_s": t_sim,
                "mpc_s": t_mpc,
                "wbc_s": t_wbc,
                "replans": float(solves),
                "mpc_converged_fraction": converged / max(solves, 1),
                "admm_iterations_median": float(np.median(iters)) if iters else 0.0,
                "real_time_factor": (step + 1) * dt / wall,
                # Simulated seconds of this rollout: the problem adds the stats of every check into the
                # task's timing (checker_simulated_s), from which a job's physics real-time factor follows.
                "simulated_s": (step + 1) * dt,
                # the on_stance calls (a policy's inference), s
                "plan_s": t_plan,
            },
            frames=frames,
            detail=detail,
            jumps=jumps,
            failed_stance=failed_stance,
        )

    def _references(self, footholds: np.ndarray, dt: float, inertia: np.ndarray) -> _References:
        """Everything of a run that depends on the plan and the time only, at every simulator step of the
        plan's duration: the feet's references, the CoM reference at the MPC's knots, the flight momenta and
        their spin-ups, and the off-stone test's lowest contact points (recomputed when ``on_stance``
        changes the plan)."""
        gait, n_stances = self.gait, footholds.shape[0]
        duration = gait.duration(n_stances) + self.success_checks * self.check_steps * dt + self.extra_time
        n_steps = int(np.ceil(duration / dt))
        times = dt * np.arange(n_steps)
        feet, feet_vel, feet_acc, contact = gait.foot_trajectory(footholds, times)
        momentum = self._flight_momentum(footholds) if self.flight_momentum and n_stances > 1 else None
        spin = None
        if momentum is not None:
            spin = _SpinUp(
                gait,
                times,
                n_stances,
                self.robot.mass * momentum,
                inertia,
                lead=max(self.flight_momentum_lead, dt),
                gain=self.flight_spin_gain,
            )
        # The CoM reference at every knot time of every horizon (replans fall on knots) and half a knot
        # later (half_knot_lead).
        n_knots = gait.horizon_stances * gait.knots_per_period
        knot_steps = max(round(gait.knot_dt / dt), 1)
        grid = gait.knot_dt * np.arange(n_steps // knot_steps + n_knots + 2)
        pos, vel = gait.com_reference(footholds, grid)
        half = gait.com_reference(footholds, grid + 0.5 * gait.knot_dt)[0]
        # Lowest contact point (m) of each foot on its planned stone at each step: 2 cm below the top in a
        # stance from off_stone_delay after its touch-down, -inf where the test does not apply.
        stance, in_stance, since = gait.schedule(times, n_stances)
        settled = in_stance & (since >= self.off_stone_delay - 1e-9) & self.stop_off_stone
        lowest = np.where(settled[:, None], footholds[stance, :, 2] - 0.02, -np.inf)
        return _References(
            n_steps=n_steps,
            times=times,
            feet=feet,
            feet_vel=feet_vel,
            feet_acc=feet_acc,
            contact=contact,
            lead_contact=contact[:, 0].tolist(),
            momentum=momentum,
            spin=spin,
            pos=pos,
            vel=vel,
            half=half,
            stance=stance,
            settled=settled,
            lowest=lowest,
            floor_z=float(np.min(footholds[..., 2])),
        )

    def initial_state(self, stance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Standing over the start stones: nominal base height above them, feet placed by IK, at rest."""
        robot = self.robot
        ground = float(stance[:, 2].mean())
        q = robot.standing_configuration(base_xy=tuple(stance[:, :2].mean(axis=0)), ground_z=ground)
        q = q.copy()
        # From the standing posture, not from the last IK answer: after a failed run that answer can be a
        # folded leg, and every later run would start on that branch.
        q[7:] = robot.inverse_kinematics(q[:7], stance, q0=q[7:])
        return q, np.zeros(robot.model.nv)

    def _feet(self, q: np.ndarray, data: Any) -> np.ndarray:
        """(4, 3) foot contact points, world, m, as ``robot.foot_positions`` (in a third of its time)."""
        import pinocchio as pin

        robot = self.robot
        pin.forwardKinematics(robot.model, data, q)
        centres = [pin.updateFramePlacement(robot.model, data, f).translation for f in robot.foot_frame_ids]
        feet = np.array(centres)
        feet[:, 2] -= robot.foot_radius
        return feet

    def _flight_momentum(self, footholds: np.ndarray, sample_dt: float = 0.01) -> np.ndarray:
        """(S − 1, 3) angular momentum / m (m²/s, world, about the CoM) that lands each flight level.

        The mean over the flight of the legs' momentum h(t) = A_G(q) [0, 0, qdot] (pinocchio's centroidal
        momentum with the base at rest), along the planned flight: a level base placed on the gait's CoM
        reference, the swing feet of the gait (within ``leg_drop`` below the CoM, as in the run) by IK,
        joint velocities by finite differences. See ``flight_momentum``.
        """
        import pinocchio as pin

        robot, gait = self.robot, self.gait
        model, data = robot.model, robot.new_data()
        stand = robot.q_standing.copy()
        stand[3:7] = (0.0, 0.0, 0.0, 1.0)
        offset = robot.com(stand) - stand[:3]  # CoM in the level base frame
        out = np.zeros((footholds.shape[0] - 1, 3))
        v = np.zeros(robot.model.nv)
        for s in range(footholds.shape[0] - 1):
            start = s * gait.period + gait.stance_time
            ts = start + sample_dt * np.arange(round(gait.flight_time / sample_dt))
            com = gait.com_reference(footholds, ts)[0]
            feet = gait.foot_trajectory(footholds, ts)[0]
            feet[..., 2] = np.maximum(feet[..., 2], (com[:, 2] - self.leg_drop)[:, None])
            q = np.tile(stand, (len(ts), 1))
            q[:, :3] = com - offset
            for i in range(len(ts)):
                q[i, 7:] = robot.inverse_kinematics(q[i, :7], feet[i])
            qdot = np.gradient(q[:, 7:], sample_dt, axis=0)
            h = np.zeros(3)
            for i in range(len(ts)):
                v[6:] = qdot[i]
                h += np.asarray(pin.computeCentroidalMomentum(model, data, q[i], v).angular)
            out[s] = h / len(ts)
        return out / robot.mass

    def _off_stone(
        self, terrain: Any, feet: np.ndarray, planned: np.ndarray, stones: Any, stance: int, t: float
    ) -> str | None:
        """What puts the first foot off its planned stone (it no longer stands on its top), or None.

        Args:
            feet: (4, 3) contact points, world, m.
            planned: (4, 3) the planned stones' top centres, world, m.
            stones, stance, t: the 4 planned stone ids, the stance's index in the plan and the time (s), for
                the message.
        """
        reach = terrain.radius + self.robot.foot_radius
        for k in range(4):
            gap = float(np.hypot(feet[k, 0] - planned[k, 0], feet[k, 1] - planned[k, 1]))
            drop = float(planned[k, 2] - feet[k, 2])
            if gap > reach:
                what = f"is {100 * (gap - terrain.radius):.1f} cm beside"
            elif drop > 0.02:
                what = f"is {100 * drop:.1f} cm below the top of"
            else:
                continue
            foot = self.robot.FEET[k]
            return f"foot {foot} {what} its stone {stones[k]} in stance {stance} at t = {t:.3f} s"
        return None

    def _stones_under(self, terrain: Any, feet: np.ndarray) -> list[int | None]:
        """The available stone under each foot contact point (xy within radius + margin, z within 2 cm)."""
        avail = np.flatnonzero(terrain.available)
        tops = terrain.stones[avail]
        d = np.linalg.norm(feet[:, None, :2] - tops[None, :, :2], axis=-1)  # (4, N)
        best = np.argmin(d, axis=1)
        out: list[int | None] = []
        for foot in range(4):
            j = best[foot]
            ok = d[foot, j] <= terrain.radius + self.stone_margin and abs(feet[foot, 2] - tops[j, 2]) <= 0.02
            out.append(int(avail[j]) if ok else None)
        return out


#: ``on_stance(s, q, v, jumps)`` of :meth:`JumpMPCExecutor.run`: None, or the stances after stance s.
StanceHook = Callable[
    [int, np.ndarray, np.ndarray, list[tuple[int, int, int, int]]], Sequence[Sequence[int]] | None
]


@dataclass(frozen=True)
class Perturbation:
    """Offsets of one execution from the nominal one (the perturbed runs of the demonstrations).

    Attributes:
        base_offset: (3,) m, world frame, added to the initial base position (the legs keep the feet on
            their contact points by IK).
        base_velocity: (6,) initial base linear (m/s) and angular (rad/s) velocity, base frame.
        foothold_offsets: (S, 4, 3) m, world frame, added to each planned contact point (a point inside its
            stone's top), or None. Row i belongs to stance i, whichever stance ``on_stance`` puts there;
            stances beyond S get none.
    """

    base_offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    base_velocity: np.ndarray = field(default_factory=lambda: np.zeros(6))
    foothold_offsets: np.ndarray | None = None


@dataclass
class _References:
    """The per-step references of one plan (see ``JumpMPCExecutor._references``)."""

    n_steps: int
    times: np.ndarray
    feet: np.ndarray
    feet_vel: np.ndarray
    feet_acc: np.ndarray
    contact: np.ndarray
    lead_contact: list[bool]
    momentum: np.ndarray | None
    spin: _SpinUp | None
    pos: np.ndarray
    vel: np.ndarray
    half: np.ndarray
    stance: np.ndarray
    settled: np.ndarray
    lowest: np.ndarray
    floor_z: float


def _footholds(terrain: Any, jumps: Sequence[Sequence[int]], offsets: np.ndarray | None) -> np.ndarray:
    """(S, 4, 3) contact points of the plan's stances, world, m: the stone tops' centres, plus ``offsets``
    ((S', 4, 3), S' <= S) on the first S' stances."""
    footholds = terrain.stones[np.asarray(jumps, dtype=int)].astype(float)
    if offsets is not None:
        n = min(len(offsets), len(footholds))
        footholds[:n] += offsets[:n]
    return footholds


def _slerp_level(quat: np.ndarray, w: float) -> np.ndarray:
    """(4,) unit quaternion (x, y, z, w) a fraction w in [0, 1] of the way from ``quat`` to identity."""
    q = quat / np.linalg.norm(quat)
    if q[3] < 0:
        q = -q
    angle = 2.0 * np.arccos(min(q[3], 1.0))
    if angle < 1e-9:
        return np.array([0.0, 0.0, 0.0, 1.0])
    axis = q[:3] / np.sin(0.5 * angle)
    half = 0.5 * (1.0 - w) * angle
    return np.concatenate([axis * np.sin(half), [np.cos(half)]])


class _SpinUp:
    """The base's turn into each take-off that carries a planned angular momentum into the flight.

    Over the last ``lead`` s of the stance before flight s, the momentum ramps linearly from 0 to L_s and
    the base's angular velocity to ``gain`` · I_G⁻¹ L_s (world frame); the base orientation is the integral
    of that velocity from level. Arrays per simulator step.

    Args:
        gait: the jump gait; times: (N,) s of the steps; n_stances: S.
        momentum: (S − 1, 3) L_s, kg m²/s, world frame, about the CoM.
        inertia: (3, 3) locked inertia I_G, kg m².
        lead: s; gain: factor of the feed-forward angular velocity.

    Attributes:
        active: (N,) list of bool, the steps of a spin-up.
        omega: (N, 3) base angular velocity, rad/s, world; quat: (N, 4) base orientation (x, y, z, w);
        momentum: (N, 3) the momentum ramp, kg m²/s; inertia_inv: (3, 3).
    """

    def __init__(self, gait, times, n_stances, momentum, inertia, *, lead: float, gain: float) -> None:
        s, in_stance, since = gait.schedule(times, n_stances)
        tau = since - (gait.stance_time - lead)
        active = in_stance & (s < n_stances - 1) & (tau >= 0.0)
        n = len(times)
        self.inertia_inv = np.linalg.inv(inertia)
        self.omega, self.momentum = np.zeros((n, 3)), np.zeros((n, 3))
        self.quat = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        if np.any(active):
            ramp = (tau[active] / lead)[:, None]
            target = momentum[s[active]]
            w_star = gain * target @ self.inertia_inv.T
            self.momentum[active] = target * ramp
            self.omega[active] = w_star * ramp
            theta = w_star * (0.5 * tau[active] ** 2 / lead)[:, None]  # rotation vector, rad
            angle = np.linalg.norm(theta, axis=1)
            axis = theta / np.maximum(angle, 1e-12)[:, None]
            self.quat[active] = np.concatenate(
                [axis * np.sin(0.5 * angle)[:, None], np.cos(0.5 * angle)[:, None]], axis=1
            )
        self.active = active.tolist()


class _ForceTrajectory:
    """The CoM motion that the plan's forces produce from the measured state, exactly integrated.

    The centroidal model integrates semi-implicitly (c_{k+1} = c_k + dt·ċ_{k+1}): read with forces held
    over a knot, its velocities are exact at the knots but its positions run half a knot ahead of the
    motion that these forces give (for a 0.05 s knot, 2.5 cm at 1 m/s). Integrating the forces from the
    measured state gives position, velocity and acceleration references that agree with each other and
    with the physics; the plan's own states are not tracked.

    Args:
        forces: (K, 4, 3) planned forces, N, world frame (zero for swing feet).
        mass: kg.
        knot_dt: s.
        com, com_velocity: (3,) measured CoM (m) and CoM velocity (m/s) at the plan's start, world frame.
        gravity: m/s², along −z.
    """

    def __init__(
        self,
        forces: np.ndarray,
        *,
        mass: float,
        knot_dt: float,
        com: np.ndarray,
        com_velocity: np.ndarray,
        gravity: float,
    ) -> None:
        self.forces = forces
        self.dt = knot_dt
        acc = forces.sum(axis=1) / mass  # (K, 3)
        acc[:, 2] -= gravity
        self.acc = acc
        vel = np.empty((acc.shape[0] + 1, 3))
        vel[0] = com_velocity
        vel[1:] = com_velocity + knot_dt * np.cumsum(acc, axis=0)
        pos = np.empty_like(vel)
        pos[0] = com
        pos[1:] = com + np.cumsum(knot_dt * vel[:-1] + 0.5 * knot_dt * knot_dt * acc, axis=0)
        self.vel, self.pos = vel, pos

    def sample(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`__call__` at times ``tau`` (N,) s at once: (N, 3), (N, 3), (N, 3), (N, 4, 3)."""
        k = np.minimum((np.asarray(tau) / self.dt + 1e-9).astype(int), self.acc.shape[0] - 1)
        s = (tau - k * self.dt)[:, None]
        a = self.acc[k]
        vel = self.vel[k] + s * a
        return self.pos[k] + s * self.vel[k] + 0.5 * s * s * a, vel, a, self.forces[k]

    def __call__(self, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """CoM (3,) m, velocity (3,) m/s, acceleration (3,) m/s², forces (4, 3) N, ``tau`` s after the start.

        Beyond the last knot the last force is held.
        """
        k = min(int(tau / self.dt + 1e-9), self.acc.shape[0] - 1)
        s = tau - k * self.dt
        a = self.acc[k]
        return self.pos[k] + s * self.vel[k] + 0.5 * s * s * a, self.vel[k] + s * a, a, self.forces[k]
