"""The stepping-stone plan format: its independent checker and the one writer of its files."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from contactplan.plans.io import OptionalKey, plain
from contactplan.plans.parse import Malformed, as_array

__all__ = [
    "STEPPING_STONES_SCHEMA",
    "REQUIRED_KEYS",
    "DYNAMICS_TOL",
    "FEET",
    "check_stepping_stones_plan",
    "reported_values",
    "stepping_stones_plan",
]

STEPPING_STONES_SCHEMA = "contactplan.stepping_stones_plan/1"

# Tolerances of the checker. The format page fixes the 1 cm, 0.35 m, 0.02 s and 0.1 m ones; the others only
# absorb rounding.
CONE_REL_SLACK = 1e-9  # numerical slack of every friction cone, relative to max(1 N, |f|)
STONE_Z_TOL_M = 0.01  # page: a stance foot is within 1 cm of its stone top
STANCE_STILL_TOL_M = 1e-3  # a stance foot stays still (no tolerance on the page; 1 mm as for fingers)
SWING_FORCE_TOL_N = 1e-6  # a swing foot carries zero force
MAX_STEP_XY_M = 0.35  # page: no foot moves more than 0.35 m in xy from one stance to the next
BASE_GAP_S = 0.02  # page: execution.base at 50 Hz or faster
GOAL_XY_TOL_M = 0.1  # page: last base position within 0.1 m (xy) of the mean goal stone centre
DYNAMICS_TOL = 1e-3  # default tolerance of the centroidal dynamics (SPEC.md: ADMM exits below 1e-3)
TIME_TOL_S = 1e-9  # knot times increase by knot_dt up to this (absolute, s)

FEET = ("FL", "FR", "HL", "HR")

# Required keys (see ``io.load_plan``): a dict maps key -> spec of its value; None accepts any value;
# OptionalKey(spec) may be absent.
REQUIRED_KEYS: dict[str, Any] = {
    "schema": None,
    "terrain": {
        "seed": None,
        "stones": None,
        "radius": None,
        "removed": None,
        "params": {"spacing": None, "alpha_xy": None, "alpha_h": None, "n_removed": None},
    },
    "robot": {"name": None, "mass": None, "feet": None},
    "start": None,
    "goal": None,
    "gait": {"name": None, "period": None, "stance_fraction": None, "knot_dt": None, "mu": None},
    "jumps": None,
    "centroidal": OptionalKey(
        {
            "time": None,
            "com": None,
            "com_velocity": None,
            "angular_momentum": None,
            "contact": None,
            "feet": None,
            "forces": None,
        }
    ),
    "execution": OptionalKey(
        {
            "simulator": None,
            "dt": None,
            "success": None,
            "duration_s": None,
            "base": None,
            "final_feet_stones": None,
        }
    ),
    "reported": {"found": None, "solve_time_s": None, "dynamic_checks": None, "planner": None},
}


# --------------------------------------------------------------------------------------------------------
# The checker
# --------------------------------------------------------------------------------------------------------


def _cross2(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _segments_intersect(
    p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray, eps: float = 1e-12
) -> bool:
    """Whether the xy segments p1-p2 and q1-q2 intersect (touching counts)."""
    d1, d2 = _cross2(q1, q2, p1), _cross2(q1, q2, p2)
    d3, d4 = _cross2(p1, p2, q1), _cross2(p1, p2, q2)
    if ((d1 > eps and d2 < -eps) or (d1 < -eps and d2 > eps)) and (
        (d3 > eps and d4 < -eps) or (d3 < -eps and d4 > eps)
    ):
        return True

    def on_segment(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> bool:
        return bool(
            min(a[0], b[0]) - eps <= c[0] <= max(a[0], b[0]) + eps
            and min(a[1], b[1]) - eps <= c[1] <= max(a[1], b[1]) + eps
        )

    return bool(
        (abs(d1) <= eps and on_segment(q1, q2, p1))
        or (abs(d2) <= eps and on_segment(q1, q2, p2))
        or (abs(d3) <= eps and on_segment(p1, p2, q1))
        or (abs(d4) <= eps and on_segment(p1, p2, q2))
    )


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs of True as (first, last + 1)."""
    runs, start = [], None
    for k, on in enumerate(list(mask) + [False]):
        if on and start is None:
            start = k
        elif not on and start is not None:
            runs.append((start, k))
            start = None
    return runs


def _collapse(seq: Sequence[int]) -> list[int]:
    return [s for k, s in enumerate(seq) if k == 0 or s != seq[k - 1]]


def _stepping_centroidal(
    plan: dict, stones: np.ndarray, jumps: list, dynamics_tol: float, out: list[str]
) -> None:
    cen = plan["centroidal"]
    try:
        time = as_array(cen["time"], (-1,), "centroidal.time")
        k_n = time.shape[0]
        com = as_array(cen["com"], (k_n, 3), "centroidal.com")
        vel = as_array(cen["com_velocity"], (k_n, 3), "centroidal.com_velocity")
        mom = as_array(cen["angular_momentum"], (k_n, 3), "centroidal.angular_momentum")
        feet = as_array(cen["feet"], (k_n, 4, 3), "centroidal.feet")
        forces = as_array(cen["forces"], (k_n, 4, 3), "centroidal.forces")
        contact = np.asarray(cen["contact"])
        if contact.shape != (k_n, 4) or contact.dtype != bool:
            raise Malformed(f"[shape] centroidal.contact: expected K x 4 booleans, got shape {contact.shape}")
        dt = float(plan["gait"]["knot_dt"])
        mu = float(plan["gait"]["mu"])
        mass = float(plan["robot"]["mass"])
        radius = float(plan["terrain"]["radius"])
    except (Malformed, KeyError, TypeError, ValueError) as err:
        out.append(f"centroidal: {err}")
        return
    if k_n == 0:
        out.append("centroidal: [shape] no knots")
        return
    if abs(time[0]) > TIME_TOL_S or np.any(np.abs(np.diff(time) - dt) > TIME_TOL_S + 1e-9 * dt):
        out.append(f"centroidal: [knot times] times must start at 0 and increase by knot_dt = {dt}")

    # Which stone each stance phase stands on.
    jumps_a = np.asarray(jumps, dtype=int)
    sync = bool(np.all(contact == contact[:, :1]))
    for i, foot in enumerate(FEET):
        phases = _runs(contact[:, i])
        if sync:
            if len(phases) != len(jumps):
                out.append(
                    f"foot {foot}: [stance phases] {len(phases)} stance phases in centroidal, "
                    f"{len(jumps)} stances "
                    "in jumps (all feet land together: one to one)"
                )
                targets = [None] * len(phases)
            else:
                targets = list(jumps_a[:, i])
        else:
            # Not a jump gait: each phase stands on the nearest stone; the foot's sequence of stones must
            # follow jumps (consecutive repeats merged).
            targets = []
            for k0, _ in phases:
                targets.append(int(np.argmin(np.linalg.norm(stones[:, :2] - feet[k0, i, :2], axis=1))))
            if _collapse(targets) != _collapse(list(jumps_a[:, i])):
                out.append(f"foot {foot}: [stance phases] stones of the stance phases do not follow jumps")
        for (k0, k1), stone in zip(phases, targets, strict=True):
            where = f"knots {k0}-{k1 - 1}, foot {foot}"
            if stone is not None:
                top = stones[stone]
                dxy = np.linalg.norm(feet[k0:k1, i, :2] - top[:2], axis=1)
                dz = np.abs(feet[k0:k1, i, 2] - top[2])
                if np.any(dxy > radius + 1e-9) or np.any(dz > STONE_Z_TOL_M):
                    out.append(
                        f"{where}: [foot on stone] stance foot not on stone {stone} "
                        f"(xy {dxy.max():.4f} m vs radius "
                        f"{radius}, z {dz.max():.4f} m vs 1 cm)"
                    )
            drift = np.linalg.norm(feet[k0:k1, i] - feet[k0, i], axis=1).max()
            if drift > STANCE_STILL_TOL_M:
                out.append(
                    f"{where}: [foot still] stance foot moves {drift * 1e3:.3f} mm during its stance (> 1 mm)"
                )
    for k in range(k_n):
        for i, foot in enumerate(FEET):
            f = forces[k, i]
            if not contact[k, i]:
                if np.linalg.norm(f) > SWING_FORCE_TOL_N:
                    out.append(
                        f"knot {k}, foot {foot}: [swing force] swing foot carries {np.linalg.norm(f):.3g} N"
                    )
                continue
            slack = CONE_REL_SLACK * max(1.0, float(np.linalg.norm(f)))
            if f[2] < -slack or np.linalg.norm(f[:2]) > mu * f[2] + slack:
                out.append(
                    f"knot {k}, foot {foot}: [friction cone] force {f.round(6).tolist()} N outside the "
                    f"cone mu = {mu} "
                    "about +z"
                )

    if not mass > 0:
        out.append(f"[robot] mass must be positive, got {mass}")
        return
    g = np.array([0.0, 0.0, -9.81])
    res = _centroidal_residuals(com, vel, mom, feet, forces, contact, dt, mass, g)
    for name, r in zip(("velocity", "position", "angular momentum / m"), res, strict=True):
        for k in np.nonzero(r > dynamics_tol)[0]:
            out.append(
                f"knots {k}-{k + 1}: [centroidal dynamics] {name} residual {r[k]:.3g} "
                f"> tolerance {dynamics_tol:g}"
            )


def _centroidal_residuals(com, vel, mom, feet, forces, contact, dt, mass, g) -> tuple[np.ndarray, ...]:
    """Per-transition residuals (K-1,) of the semi-implicit centroidal scheme: m/s, m, m^2/s."""
    f = forces * contact[..., None]
    total = f[:-1].sum(axis=1)
    moment = np.cross(feet[:-1] - com[:-1, None, :], f[:-1]).sum(axis=1)
    r_vel = np.linalg.norm(vel[1:] - vel[:-1] - dt * (total / mass + g), axis=1)
    r_pos = np.linalg.norm(com[1:] - com[:-1] - dt * vel[1:], axis=1)
    r_mom = np.linalg.norm(mom[1:] - mom[:-1] - dt * moment, axis=1) / mass
    return r_vel, r_pos, r_mom


def check_stepping_stones_plan(plan: dict, *, dynamics_tol: float = DYNAMICS_TOL) -> list[str]:
    """Checks a stepping-stone plan against the rules of ``docs/stepping_stones_plan.md``.

    Footholds valid and not removed; ``jumps`` from ``start`` to ``goal``; four different stones per stance;
    legs not crossing (xy); steps of at most 0.35 m (xy); where ``centroidal`` is given: knot times, stance
    feet on their stone (xy within radius, z within 1 cm) and still (1 mm), zero swing forces, Coulomb cones
    about +z, and the semi-implicit centroidal dynamics; where ``execution`` succeeded: the final stones and
    the final base position (0.1 m), base samples at 50 Hz or faster.

    Args:
        plan: a stepping-stone plan dict.
        dynamics_tol: the planner's tolerance on each centroidal residual (m/s, m, m^2/s).

    Returns:
        Human-readable violations, each naming the stance/knot, the foot and the rule; empty when valid.
    """
    out: list[str] = []
    if plan.get("schema") != STEPPING_STONES_SCHEMA:
        out.append(f"[schema] schema id is {plan.get('schema')!r}, expected {STEPPING_STONES_SCHEMA!r}")
    try:
        stones = as_array(plan["terrain"]["stones"], (-1, 3), "terrain.stones")
        removed = set(plan["terrain"]["removed"])
        start, goal, jumps = plan["start"], plan["goal"], plan["jumps"]
    except (Malformed, KeyError, TypeError) as err:
        return out + [f"[shape] {err}"]
    if list(plan.get("robot", {}).get("feet", FEET)) != list(FEET):
        out.append(f"[feet order] robot.feet must be {list(FEET)}")
    n_s = stones.shape[0]

    def valid_stance(stance: Any, name: str) -> bool:
        if not isinstance(stance, list) or len(stance) != 4:
            out.append(f"{name}: [stance] must list 4 stone ids (FL, FR, HL, HR)")
            return False
        ok = True
        for foot, s in zip(FEET, stance, strict=True):
            if not isinstance(s, int) or isinstance(s, bool) or not 0 <= s < n_s:
                out.append(f"{name}, foot {foot}: [stone id] {s!r} is not a stone index in [0, {n_s})")
                ok = False
            elif s in removed:
                out.append(f"{name}, foot {foot}: [removed stone] stone {s} is removed, never a foothold")
        return ok

    ok_start, ok_goal = valid_stance(start, "start"), valid_stance(goal, "goal")
    if not isinstance(jumps, list) or not jumps:
        return out + ["[jumps] jumps must be a non-empty list of stances"]
    ok_jumps = [valid_stance(s, f"stance {k}") for k, s in enumerate(jumps)]
    if jumps[0] != start:
        out.append(f"stance 0: [start] jumps[0] {jumps[0]} is not start {start}")
    if jumps[-1] != goal:
        out.append(f"stance {len(jumps) - 1}: [goal] jumps[-1] {jumps[-1]} is not goal {goal}")
    for k, stance in enumerate(jumps):
        if not ok_jumps[k]:
            continue
        if len(set(stance)) != 4:
            out.append(
                f"stance {k}: [distinct stones] the four feet must stand on four different stones: {stance}"
            )
        xy = stones[stance, :2]
        if _segments_intersect(xy[0], xy[2], xy[1], xy[3]) or _segments_intersect(xy[0], xy[1], xy[2], xy[3]):
            out.append(f"stance {k}: [legs cross] segments FL-HL / FR-HR or FL-FR / HL-HR intersect (xy)")
        if k > 0 and ok_jumps[k - 1]:
            moves = np.linalg.norm(xy - stones[jumps[k - 1], :2], axis=1)
            for foot, dist in zip(FEET, moves, strict=True):
                if dist > MAX_STEP_XY_M + 1e-12:
                    out.append(f"stance {k}, foot {foot}: [step length] moves {dist:.3f} m in xy (> 0.35 m)")
    if not (ok_start and ok_goal and all(ok_jumps)):
        return out

    if "centroidal" in plan:
        _stepping_centroidal(plan, stones, jumps, dynamics_tol, out)

    ex = plan.get("execution")
    if ex is not None:
        try:
            base = as_array(ex["base"], (-1, 8), "execution.base")
        except (Malformed, KeyError) as err:
            return out + [f"execution: {err}"]
        if base.shape[0] and np.any(np.diff(base[:, 0]) > BASE_GAP_S + 1e-9):
            out.append(
                "execution: [base rate] execution.base gaps exceed 0.02 s (sampled at 50 Hz or faster)"
            )
        if base.shape[0] > 1 and np.any(np.diff(base[:, 0]) <= 0):
            out.append("execution: [base rate] execution.base times must increase")
        if ex.get("success") is True:
            if ex.get("final_feet_stones") != goal:
                out.append(
                    f"execution: [final stones] final_feet_stones {ex.get('final_feet_stones')} "
                    f"!= goal {goal}"
                )
            if base.shape[0] == 0:
                out.append("execution: [final base] no base samples")
            else:
                centre = stones[goal, :2].mean(axis=0)
                dist = float(np.linalg.norm(base[-1, 1:3] - centre))
                if dist > GOAL_XY_TOL_M:
                    out.append(
                        f"execution: [final base] last base position {dist:.3f} m (xy) from the goal centre"
                    )
    return out


def reported_values(plan: dict) -> dict[str, float]:
    """The values of ``reported`` that the checker recomputes: ``dynamics_residual``, the largest centroidal
    residual (where the plan has a ``centroidal`` section; else none).

    Raises:
        ValueError, KeyError, TypeError, IndexError: the plan is too malformed to compute it.
    """
    if "centroidal" not in plan:
        return {}
    cen = plan["centroidal"]
    res = _centroidal_residuals(
        np.asarray(cen["com"], float),
        np.asarray(cen["com_velocity"], float),
        np.asarray(cen["angular_momentum"], float),
        np.asarray(cen["feet"], float),
        np.asarray(cen["forces"], float),
        np.asarray(cen["contact"], bool),
        float(plan["gait"]["knot_dt"]),
        float(plan["robot"]["mass"]),
        np.array([0.0, 0.0, -9.81]),
    )
    return {"dynamics_residual": float(max((r.max() for r in res if r.size), default=0.0))}


# --------------------------------------------------------------------------------------------------------
# The writer
# --------------------------------------------------------------------------------------------------------

_TERRAIN_KEYS = ("seed", "stones", "radius", "removed", "params")
_GAIT_KEYS = ("name", "period", "stance_fraction", "knot_dt", "mu")
_REPORTED_KEYS = ("found", "solve_time_s", "dynamic_checks", "planner")
_STATE_KEYS = ("com", "com_velocity", "angular_momentum")
_KNOT_KEYS = ("contact", "feet", "forces")
_EXECUTION_KEYS = ("simulator", "dt", "success", "duration_s", "base", "final_feet_stones")


def _require(value: Any, keys: Sequence[str], name: str) -> None:
    if not isinstance(value, Mapping):
        raise ValueError(f"stepping_stones_plan: {name} must be a mapping with keys {', '.join(keys)}")
    missing = [k for k in keys if k not in value]
    if missing:
        raise ValueError(
            f"stepping_stones_plan: {name} lacks the key(s) {', '.join(f'{name}.{k}' for k in missing)}"
        )


def _section(value: Mapping[str, Any] | None, keys: Sequence[str], name: str) -> dict[str, Any]:
    """The mapping as plain values, its required keys first (in the format page's order), then the rest."""
    _require(value, keys, name)
    return plain({**{k: value[k] for k in keys}, **value})


def _stance(stance: Sequence[int], name: str) -> list[int]:
    ids = [int(s) for s in stance]
    if len(ids) != 4:
        raise ValueError(
            f"stepping_stones_plan: {name} must be 4 stone ids (FL, FR, HL, HR), got {list(stance)}"
        )
    return ids


def _centroidal(value: Mapping[str, Any], knot_dt: float) -> dict[str, Any]:
    """The ``centroidal`` section: K + 1 knots from K + 1 states and K (or K + 1) contact/feet/forces."""
    _require(value, (*_STATE_KEYS, *_KNOT_KEYS), "centroidal")
    states = {k: np.asarray(value[k], dtype=float) for k in _STATE_KEYS}
    n = states["com"].shape[0]
    contact = np.asarray(value["contact"], dtype=bool)
    feet = np.asarray(value["feet"], dtype=float)
    forces = np.asarray(value["forces"], dtype=float)
    for key, a in (*states.items(), ("contact", contact), ("feet", feet), ("forces", forces)):
        want = (3,) if key in _STATE_KEYS else (4,) if key == "contact" else (4, 3)
        if a.shape[1:] != want:
            raise ValueError(
                f"stepping_stones_plan: centroidal.{key} must be (K, {', '.join(map(str, want))})"
            )
    for key, a in states.items():
        if a.shape[0] != n:
            raise ValueError(f"stepping_stones_plan: centroidal.{key} has {a.shape[0]} knots, com has {n}")
    lengths = {contact.shape[0], feet.shape[0], forces.shape[0]}
    if lengths == {n - 1}:
        # One transition fewer than states: the last knot repeats the contact and feet of the one before and
        # carries zero force (no transition follows it).
        contact = np.vstack([contact, contact[-1:]])
        feet = np.concatenate([feet, feet[-1:]], axis=0)
        forces = np.concatenate([forces, np.zeros((1, 4, 3))], axis=0)
    elif lengths != {n}:
        raise ValueError(
            f"stepping_stones_plan: centroidal.contact, feet and forces must have K = {n} knots (or K - 1 "
            f"transitions), got {sorted(lengths)}"
        )
    time = value["time"] if "time" in value else float(knot_dt) * np.arange(n)
    out = {
        "time": plain(np.asarray(time, dtype=float)),
        **{k: a.tolist() for k, a in states.items()},
        "contact": contact.tolist(),
        "feet": feet.tolist(),
        "forces": forces.tolist(),
    }
    out.update(plain({k: v for k, v in value.items() if k not in out}))
    return out


def stepping_stones_plan(
    *,
    terrain: Mapping[str, Any],
    start: Sequence[int],
    goal: Sequence[int],
    jumps: Sequence[Sequence[int]],
    robot_mass: float,
    gait: Mapping[str, Any],
    reported: Mapping[str, Any],
    robot_name: str = "solo12",
    centroidal: Mapping[str, Any] | None = None,
    execution: Mapping[str, Any] | None = None,
    dynamics_tol: float | None = None,
) -> dict:
    """A stepping-stone plan file (``docs/stepping_stones_plan.md``) from plain values: the one writer of it.

    World frame, SI units, feet in the order FL, FR, HL, HR. Each mapping is written with its required keys
    first and its extra keys after them.

    Args:
        terrain: ``seed``, ``stones`` (N_s, 3) stone top centres, ``radius`` (m), ``removed`` (ids),
            ``params`` (``spacing``, ``alpha_xy``, ``alpha_h``, ``n_removed``), and any extra keys.
        start, goal: the stone ids under the feet at the start, and those the feet must end on.
        jumps: every stance (4 stone ids), the repetitions of the start stance included.
        robot_mass: kg, the total mass the planner used.
        gait: ``name``, ``period`` (s), ``stance_fraction``, ``knot_dt`` (s), ``mu`` and any extra keys.
        reported: ``found``, ``solve_time_s``, ``dynamic_checks``, ``planner`` and any extra keys.
        robot_name: ``robot.name``.
        centroidal: optional trajectory-optimisation solution of the whole plan: ``com``,
            ``com_velocity`` (m/s), ``angular_momentum`` (N·m·s, about the CoM), each (K, 3) per knot;
            ``contact`` (bool), ``feet`` (m, contact points) and ``forces`` (N, zero for swing feet), each
            (K, 4[, 3]) per knot or (K - 1, 4[, 3]) per transition (then the last knot repeats the contact
            and feet of the one before and carries zero force); optional ``time`` (K,), else
            ``gait.knot_dt`` apart from 0; extra keys kept.
        execution: optional physics run: ``simulator``, ``dt`` (s), ``success``, ``duration_s``, ``base``
            (S, 8) ``[t, x, y, z, qx, qy, qz, qw]``, ``final_feet_stones``, and any extra keys.
        dynamics_tol: the bound on the centroidal residuals the plan was judged by (m/s, m, m²/s); written
            as ``reported.dynamics_tol`` where given, and used by ``python -m contactplan.plans check``
            unless its option overrides it.

    Returns:
        The plan as a dict of plain Python values (``save_plan`` writes it).

    Raises:
        ValueError: a section lacks a required key (named, e.g. ``gait.mu``), a stance is not 4 stone ids,
            the mass or the bound is not positive, or a centroidal array has the wrong shape.
    """
    if not robot_mass > 0:
        raise ValueError(f"stepping_stones_plan: robot_mass must be > 0 (kg), got {robot_mass}")
    gait_section = _section(gait, _GAIT_KEYS, "gait")
    plan: dict[str, Any] = {
        "schema": STEPPING_STONES_SCHEMA,
        "terrain": _section(terrain, _TERRAIN_KEYS, "terrain"),
        "robot": {"name": str(robot_name), "mass": float(robot_mass), "feet": list(FEET)},
        "start": _stance(start, "start"),
        "goal": _stance(goal, "goal"),
        "gait": gait_section,
        "jumps": [_stance(s, f"jumps[{k}]") for k, s in enumerate(jumps)],
    }
    if centroidal is not None:
        plan["centroidal"] = _centroidal(centroidal, gait_section["knot_dt"])
    if execution is not None:
        plan["execution"] = _section(execution, _EXECUTION_KEYS, "execution")
    plan["reported"] = _section(reported, _REPORTED_KEYS, "reported")
    if dynamics_tol is not None:
        if not (isinstance(dynamics_tol, (int, float, np.floating)) and 0 < dynamics_tol < float("inf")):
            raise ValueError(
                f"stepping_stones_plan: dynamics_tol must be a positive number, got {dynamics_tol!r}"
            )
        plan["reported"]["dynamics_tol"] = float(dynamics_tol)
    return plan
