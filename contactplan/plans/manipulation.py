"""The manipulation plan format: its residuals, its independent checker and the one writer of its files."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from contactplan.plans.io import OptionalKey, plain
from contactplan.plans.parse import Malformed, as_array, vec3

__all__ = [
    "MANIPULATION_SCHEMA",
    "REQUIRED_KEYS",
    "manipulation_residuals",
    "check_manipulation_plan",
    "is_feasible_plan",
    "reported_values",
    "manipulation_plan",
]

MANIPULATION_SCHEMA = "contactplan.manipulation_plan/1"

# Tolerances of the checker. The format page fixes the 1 mm and 1 % ones; the others only absorb the
# rounding of numbers that a planner computes exactly (a plan written with repr floats round-trips exactly).
POINT_NORMAL_TOL_M = 1e-3  # page: a contact point lies within 1 mm of its surface along the normal
STICK_TOL_M = 1e-3  # page: a sticking contact point does not move on its surface, up to 1 mm
GROUND_TOL_M = 1e-3  # environment points: box corners (object frame) on the ground plane (world), 1 mm
SLIDE_REL_TOL = 0.01  # page: a sliding force lies on the mu_env cone boundary within 1 %
GEOM_TOL = 1e-6  # surface geometry: unit normals/tangents, centre on a face, extents inside the face (m)
HALF_EXTENT_TOL_M = 1e-9  # slack on the in-surface offset of a contact point against half_extents
ZERO_ACCEL_TOL = 1e-6  # a "zero" desired acceleration at a break: |a| (m/s^2) and |alpha| (rad/s^2)
CONE_REL_SLACK = 1e-9  # numerical slack of every friction cone, relative to max(1 N, |f|)
FREE_FORCE_TOL_N = 1e-9  # a free finger's force, when not null, must be zero up to this
MIN_SLIDE_SPEED = 1e-9  # m/s: below this the sliding direction of a "slide" contact is undefined
QUAT_NORM_TOL = 1e-6  # quaternions must be unit up to this

PRIMITIVES = ("S", "SC", "R", "L", "P")

# Required keys (see ``io.load_plan``): a dict maps key -> spec of its value; [spec] is a list whose every
# item follows spec; None accepts any value.
_CONTACT = {"surface": None, "point": None, "force": None}
_ENV_CONTACT = {"point": None, "force": None, "mode": None}
_SURFACE = {"id": None, "center": None, "normal": None, "tangents": None, "half_extents": None}
REQUIRED_KEYS: dict[str, Any] = {
    "schema": None,
    "task": {
        "primitives": None,
        "seed": None,
        "dt": None,
        "contact_duration": None,
        "initial_pose": None,
        "goal_pose": None,
        "key_poses": None,
    },
    "object": {"size": None, "mass": None, "inertia": None, "mu": None, "mu_env": None, "gravity": None},
    "surfaces": [_SURFACE],
    "trajectory": {
        "pose": None,
        "linear_velocity": None,
        "angular_velocity": None,
        "linear_acceleration": None,
        "angular_acceleration": None,
    },
    "contacts": [[_CONTACT]],
    "environment_contacts": [[_ENV_CONTACT]],
    "reported": {
        "feasible": None,
        "force_error": None,
        "torque_error": None,
        "solve_time_s": None,
        "planner": None,
    },
    # optional: the physics runs of the plan, one entry per simulator and execution mode
    "execution": OptionalKey(
        [{"simulator": None, "mode": None, "dt": None, "success": None, "object": None}]
    ),
}
EXECUTION_MODES = ("open_loop", "closed_loop")
OBJECT_GAP_S = 0.02  # page: execution[].object sampled at 50 Hz or faster
EXEC_POSITION_TOL_M = 0.01  # page: a successful run ends within 1 cm ...
EXEC_ORIENTATION_TOL_DEG = 10.0  # ... and 10 deg of the goal pose (unless the run records its own bounds)


# --------------------------------------------------------------------------------------------------------
# Rotation maths (own implementation: the checker shares no code with the planners)
# --------------------------------------------------------------------------------------------------------


def _quat_to_rot(q: np.ndarray) -> np.ndarray:
    """Rotation matrices from quaternions ``[x, y, z, w]`` (normalised here).

    Args:
        q: (..., 4) quaternions.

    Returns:
        (..., 3, 3) rotation matrices R such that v_world = R v_object.
    """
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r = np.empty(q.shape[:-1] + (3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - z * w)
    r[..., 0, 2] = 2 * (x * z + y * w)
    r[..., 1, 0] = 2 * (x * y + z * w)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - x * w)
    r[..., 2, 0] = 2 * (x * z - y * w)
    r[..., 2, 1] = 2 * (y * z + x * w)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def _box_corners(size: np.ndarray) -> np.ndarray:
    """(8, 3) corners of a box centred at the origin, object frame, m."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    return signs * (np.asarray(size, dtype=float) / 2.0)


# --------------------------------------------------------------------------------------------------------
# Residuals and the checker
# --------------------------------------------------------------------------------------------------------


class _Manip:
    """The arrays of a manipulation plan, parsed once."""

    def __init__(self, plan: dict) -> None:
        for key in ("task", "object", "surfaces", "trajectory", "contacts", "environment_contacts"):
            if key not in plan:
                raise Malformed(f"[keys] missing required key '{key}'")
        task, obj, traj = plan["task"], plan["object"], plan["trajectory"]
        try:
            self.dt = float(task["dt"])
            self.d = task["contact_duration"]
            self.mass = float(obj["mass"])
            self.mu = float(obj["mu"])
            self.mu_env = float(obj["mu_env"])
            self.size = as_array(obj["size"], (3,), "object.size")
            self.inertia = as_array(obj["inertia"], (3, 3), "object.inertia")
            self.gravity = as_array(obj["gravity"], (3,), "object.gravity")
            self.initial_pose = as_array(task["initial_pose"], (7,), "task.initial_pose")
            self.pose = as_array(traj["pose"], (-1, 7), "trajectory.pose")
            self.T = self.pose.shape[0]
            self.v = as_array(traj["linear_velocity"], (self.T, 3), "trajectory.linear_velocity")
            self.w = as_array(traj["angular_velocity"], (self.T, 3), "trajectory.angular_velocity")
            self.a = as_array(traj["linear_acceleration"], (self.T, 3), "trajectory.linear_acceleration")
            self.alpha = as_array(
                traj["angular_acceleration"], (self.T, 3), "trajectory.angular_acceleration"
            )
        except KeyError as err:
            raise Malformed(f"[keys] missing required key {err}") from err
        except (TypeError, ValueError) as err:
            raise Malformed(f"[shape] a scalar of task/object is not a number ({err})") from err
        if self.T < 1:
            raise Malformed("[lengths] trajectory.pose is empty (T = 0)")
        self.R = _quat_to_rot(self.pose[:, 3:])
        self.c = self.pose[:, :3]
        self.contacts = plan["contacts"]
        self.env = plan["environment_contacts"]
        for name, lst in (("contacts", self.contacts), ("environment_contacts", self.env)):
            if not isinstance(lst, list) or len(lst) != self.T:
                n = len(lst) if isinstance(lst, list) else type(lst).__name__
                raise Malformed(f"[lengths] {name} has {n} steps, trajectory.pose has T = {self.T}")
            for t, step in enumerate(lst):
                if not isinstance(step, list):
                    raise Malformed(f"[lengths] {name}[{t}] is not a list")
        self.n_fingers = len(self.contacts[0])
        for t, step in enumerate(self.contacts):
            if len(step) != self.n_fingers:
                raise Malformed(
                    f"step {t}: [finger count] {len(step)} fingers, step 0 has {self.n_fingers} "
                    "(the number of fingers is the same at every step)"
                )


def _finger_wrench_terms(m: _Manip, *, strict: bool) -> tuple[np.ndarray, np.ndarray]:
    """Finger points (T, F, 3, object frame) and forces (T, F, 3, world), zero for free fingers."""
    p = np.zeros((m.T, m.n_fingers, 3))
    f = np.zeros((m.T, m.n_fingers, 3))
    for t, step in enumerate(m.contacts):
        for i, entry in enumerate(step):
            if not isinstance(entry, dict) or entry.get("surface") is None:
                continue
            pi, fi = vec3(entry.get("point")), vec3(entry.get("force"))
            if pi is None or fi is None:
                if strict:
                    raise ValueError(f"contacts[{t}][{i}]: point and force must be 3 finite numbers")
                continue
            p[t, i], f[t, i] = pi, fi
    return p, f


def _env_terms(m: _Manip, *, strict: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Environment contacts flattened: step index (N,), points (N, 3, object frame), forces (N, 3, world)."""
    steps, pts, frs = [], [], []
    for t, step in enumerate(m.env):
        for j, entry in enumerate(step):
            pj = vec3(entry.get("point")) if isinstance(entry, dict) else None
            fj = vec3(entry.get("force")) if isinstance(entry, dict) else None
            if pj is None or fj is None:
                if strict:
                    raise ValueError(
                        f"environment_contacts[{t}][{j}]: point and force must be 3 finite numbers"
                    )
                continue
            steps.append(t)
            pts.append(pj)
            frs.append(fj)
    return (
        np.asarray(steps, dtype=int),
        np.asarray(pts, dtype=float).reshape(-1, 3),
        np.asarray(frs, dtype=float).reshape(-1, 3),
    )


def _residuals(m: _Manip, *, strict: bool) -> tuple[np.ndarray, np.ndarray]:
    p, f = _finger_wrench_terms(m, strict=strict)
    env_t, env_p, env_f = _env_terms(m, strict=strict)
    # Sum of forces and of moments about the centre of mass, world frame.
    rp = np.einsum("tij,tfj->tfi", m.R, p)
    force = f.sum(axis=1)
    moment = np.cross(rp, f).sum(axis=1)
    if env_t.size:
        env_rp = np.einsum("nij,nj->ni", m.R[env_t], env_p)
        np.add.at(force, env_t, env_f)
        np.add.at(moment, env_t, np.cross(env_rp, env_f))
    inertia_w = m.R @ m.inertia @ np.swapaxes(m.R, 1, 2)
    iw = np.einsum("tij,tj->ti", inertia_w, m.w)
    ialpha = np.einsum("tij,tj->ti", inertia_w, m.alpha)
    e_f = np.linalg.norm(force + m.mass * m.gravity - m.mass * m.a, axis=1)
    e_t = np.linalg.norm(moment - (ialpha + np.cross(m.w, iw)), axis=1)
    return e_f, e_t


def manipulation_residuals(plan: dict) -> tuple[np.ndarray, np.ndarray]:
    """Per-step force and torque residuals of a manipulation plan, as its format page defines them.

    With R the orientation of ``trajectory.pose[t]`` (quaternion ``[x, y, z, w]``), m the mass, g the gravity,
    a, omega, alpha the desired accelerations and velocity (world frame) and I = R I_obj R^T:
    ``e_f(t) = |sum_i f_i + m g - m a(t)|`` and
    ``e_t(t) = |sum_i (R p_i) x f_i - (I alpha(t) + omega(t) x I omega(t))|``, the sums over the fingers that
    are not free and over the environment contacts of step t.

    Args:
        plan: a manipulation plan dict.

    Returns:
        ``(e_f, e_t)``, each of shape (T,), in N and N·m.

    Raises:
        ValueError: the plan is too malformed to compute them (shapes, lengths, missing keys).
    """
    try:
        m = _Manip(plan)
    except Malformed as err:
        raise ValueError(str(err)) from err
    return _residuals(m, strict=True)


def _faces(size: np.ndarray) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """The six faces of the box: (name, centre, inward normal), object frame."""
    out = []
    for k, axis in enumerate("xyz"):
        for s, sign in ((1, "+"), (-1, "-")):
            e = np.zeros(3)
            e[k] = 1.0
            out.append((f"{sign}{axis}", s * e * size[k] / 2.0, -s * e))
    return out


def _surface_checks(m: _Manip, surfaces: Any, out: list[str]) -> tuple[dict[Any, dict], set]:
    """Checks surface geometry; returns the surfaces by id and the ids on the bottom face."""
    by_id: dict[Any, dict] = {}
    bottom: set = set()
    if not isinstance(surfaces, list):
        out.append("[surface geometry] 'surfaces' is not a list")
        return by_id, bottom
    faces = _faces(m.size)
    r0 = _quat_to_rot(m.initial_pose[3:])
    # The bottom face: its inward normal points up when the object rests at task.initial_pose.
    bottom_face = max(faces, key=lambda fc: (r0 @ fc[2])[2])[0]
    for j, s in enumerate(surfaces):
        sid = s.get("id") if isinstance(s, dict) else None
        label = f"surface {sid!r} (surfaces[{j}])"
        if not isinstance(sid, int) or isinstance(sid, bool):
            out.append(f"{label}: [surface geometry] id must be an integer")
            continue
        if sid in by_id:
            out.append(f"{label}: [surface geometry] duplicate surface id")
            continue
        try:
            center = as_array(s["center"], (3,), "center")
            normal = as_array(s["normal"], (3,), "normal")
            tangents = as_array(s["tangents"], (2, 3), "tangents")
            half = as_array(s["half_extents"], (2,), "half_extents")
        except Malformed as err:
            out.append(f"{label}: {err}")
            continue
        ok = True
        if abs(np.linalg.norm(normal) - 1.0) > GEOM_TOL or np.any(
            np.abs(tangents @ tangents.T - np.eye(2)) > GEOM_TOL
        ):
            out.append(f"{label}: [surface geometry] normal must be unit and tangents an orthonormal pair")
            ok = False
        if np.any(np.abs(tangents @ normal) > GEOM_TOL):
            out.append(
                f"{label}: [surface geometry] tangents must lie in the face (orthogonal to the normal)"
            )
            ok = False
        if np.any(half <= 0):
            out.append(f"{label}: [surface geometry] half_extents must be positive")
            ok = False
        face = None
        for name, fc, fn in faces:
            if np.linalg.norm(normal - fn) <= GEOM_TOL and abs((center - fc) @ fn) <= GEOM_TOL:
                face = name
        if face is None:
            out.append(
                f"{label}: [surface geometry] centre {center.tolist()} with normal {normal.tolist()} "
                "is not on a "
                "face of the box with that face's inward normal"
            )
            ok = False
        elif ok:
            # The whole rectangle (hence every admissible contact point) must lie on the face.
            corners = center + np.array([[a, b] for a in (-1, 1) for b in (-1, 1)]) * half @ tangents
            if np.any(np.abs(corners) > m.size / 2.0 + GEOM_TOL):
                out.append(
                    f"{label}: [surface geometry] the surface rectangle extends beyond its face {face}"
                )
                ok = False
        if face == bottom_face:
            bottom.add(sid)
        by_id[sid] = {"center": center, "normal": normal, "tangents": tangents, "half": half, "ok": ok}
    return by_id, bottom


def check_manipulation_plan(
    plan: dict, *, force_tol: float, torque_tol: float, stick_speed_tol: float | None = None
) -> list[str]:
    """Checks a manipulation plan against every rule of ``docs/manipulation_plan.md``.

    Each violation names the step, the finger or environment contact and the rule, the rule as a tag in
    brackets (``[coulomb cone]``, ``[sticking]``, ...). Tolerances: 1 mm for a point along its surface normal,
    for sticking and for environment corners on the ground; 1 % for the slide boundary; the module constants
    for the rest (a zero desired acceleration at a break is ``|a|, |alpha| <= 1e-6``; friction cones have a
    slack of 1e-9 relative to max(1 N, |f|)). A run on a surface that touches the first or last step is still
    required to last ``contact_duration`` steps (the planner's segments are d steps long).

    Args:
        plan: a manipulation plan dict (as ``load_plan`` returns).
        force_tol: bound on the mean force residual, N.
        torque_tol: bound on the mean torque residual, N·m.
        stick_speed_tol: if given, a "stick" environment contact must also have a sliding speed
            ``|v + omega x R p|`` (xy, m/s) at most this (not a rule of the page; off by default).

    Returns:
        Human-readable violations; empty when the plan is valid.
    """
    out: list[str] = []
    if plan.get("schema") != MANIPULATION_SCHEMA:
        out.append(f"[schema] schema id is {plan.get('schema')!r}, expected {MANIPULATION_SCHEMA!r}")
    try:
        m = _Manip(plan)
    except Malformed as err:
        return out + [str(err)]

    # Task and object.
    task = plan["task"]
    d = m.d
    if not isinstance(d, int) or isinstance(d, bool) or d < 1:
        out.append(f"[task] contact_duration must be an integer >= 1, got {d!r}")
        d = 1
    if not m.dt > 0:
        out.append(f"[task] dt must be positive, got {m.dt}")
    prims = task.get("primitives")
    if not isinstance(prims, list) or any(p not in PRIMITIVES for p in prims):
        out.append(f"[task] primitives must be a list of {list(PRIMITIVES)}, got {prims!r}")
    else:
        try:
            key_poses = as_array(task["key_poses"], (len(prims) + 1, 7), "task.key_poses")
            if np.any(np.abs(key_poses[0] - m.initial_pose) > GEOM_TOL):
                out.append("[task] key_poses[0] must be the initial pose")
            if np.any(np.abs(key_poses[-1] - as_array(task["goal_pose"], (7,), "task.goal_pose")) > GEOM_TOL):
                out.append("[task] key_poses[-1] (the pose after the last primitive) must be the goal pose")
        except Malformed as err:
            out.append(f"[task] {err} (one key pose per primitive, plus the initial pose)")
    if not m.mass > 0 or np.any(m.size <= 0) or m.mu < 0 or m.mu_env < 0:
        out.append("[object] mass and size must be positive, mu and mu_env non-negative")
    if np.any(np.abs(m.inertia - m.inertia.T) > GEOM_TOL) or np.any(np.linalg.eigvalsh(m.inertia) <= 0):
        out.append("[object] inertia must be symmetric positive definite")
    for name, q in [("task.initial_pose", m.initial_pose[None, 3:]), ("trajectory.pose", m.pose[:, 3:])]:
        bad = np.nonzero(np.abs(np.linalg.norm(q, axis=1) - 1.0) > QUAT_NORM_TOL)[0]
        for t in bad:
            out.append(
                f"step {t}: [quaternion] {name} quaternion is not unit (norm {np.linalg.norm(q[t]):.6g})"
            )
    if not np.all(np.isfinite(m.R)):
        return out

    surfaces, bottom = _surface_checks(m, plan["surfaces"], out)

    # Finger contacts: per-step validity, cone, surface geometry.
    state: list[list[Any]] = []  # surface id per step and finger, None when free
    points = np.full((m.T, m.n_fingers, 3), np.nan)
    for t, step in enumerate(m.contacts):
        row: list[Any] = []
        seen: dict[Any, int] = {}
        for i, entry in enumerate(step):
            where = f"step {t}, finger {i}"
            if not isinstance(entry, dict):
                out.append(f"{where}: [contact entry] not an object")
                row.append(None)
                continue
            sid = entry.get("surface")
            if sid is None:
                row.append(None)
                if entry.get("point") is not None:
                    out.append(f"{where}: [free finger] a free finger (surface null) must have point null")
                f = entry.get("force")
                if f is not None:
                    fv = vec3(f)
                    if fv is None or np.linalg.norm(fv) > FREE_FORCE_TOL_N:
                        out.append(
                            f"{where}: [free finger] a free finger must have force null or zero, got {f!r}"
                        )
                continue
            if isinstance(sid, list):
                out.append(
                    f"{where}: [one surface per finger] a finger touches at most one surface, got {sid!r}"
                )
                row.append(None)
                continue
            if sid not in surfaces:
                out.append(f"{where}: [contact entry] unknown surface id {sid!r}")
                row.append(None)
                continue
            row.append(sid)
            where = f"step {t}, finger {i} (surface {sid})"
            if sid in seen:
                out.append(f"{where}: [one finger per surface] surface {sid} also holds finger {seen[sid]}")
            seen[sid] = i
            if sid in bottom:
                out.append(f"{where}: [bottom face] no finger touches the bottom face")
            p, f = vec3(entry.get("point")), vec3(entry.get("force"))
            if p is None or f is None:
                out.append(f"{where}: [contact entry] point and force must be 3 finite numbers")
                continue
            points[t, i] = p
            s = surfaces[sid]
            off = p - s["center"]
            tang = s["tangents"] @ off
            if np.any(np.abs(tang) > s["half"] + HALF_EXTENT_TOL_M):
                out.append(
                    f"{where}: [point on surface] in-surface offset {tang.round(6).tolist()} m exceeds "
                    f"half_extents {s['half'].tolist()}"
                )
            nd = abs(off @ s["normal"])
            if nd > POINT_NORMAL_TOL_M:
                out.append(
                    f"{where}: [point on surface] {nd * 1e3:.3f} mm from the surface along its normal "
                    "(> 1 mm)"
                )
            n_w = m.R[t] @ s["normal"]
            fn = f @ n_w
            ft = np.linalg.norm(f - fn * n_w)
            slack = CONE_REL_SLACK * max(1.0, float(np.linalg.norm(f)))
            if fn < -slack or ft > m.mu * fn + slack:
                out.append(
                    f"{where}: [coulomb cone] normal force {fn:.6g} N, tangential {ft:.6g} N > mu*fn = "
                    f"{m.mu * fn:.6g} N (the cone, not a pyramid)"
                )
        state.append(row)

    # Sticking, make/break and run lengths.
    for t in range(1, m.T):
        changed = [i for i in range(m.n_fingers) if state[t][i] != state[t - 1][i]]
        if len(changed) > 1:
            out.append(
                f"step {t}: [one change per step] fingers {changed} make or break contact at the same step "
                f"(at most one finger per step)"
            )
        for i in range(m.n_fingers):
            prev, cur = state[t - 1][i], state[t][i]
            if prev is not None and prev == cur:
                s = surfaces[cur]
                move = np.linalg.norm(s["tangents"] @ (points[t, i] - points[t - 1, i]))
                if np.isfinite(move) and move > STICK_TOL_M:
                    out.append(
                        f"step {t}, finger {i} (surface {cur}): [sticking] contact point moved "
                        f"{move * 1e3:.3f} mm "
                        f"on the surface since step {t - 1} (> 1 mm)"
                    )
            if prev is not None and cur != prev:
                acc, ang = np.linalg.norm(m.a[t]), np.linalg.norm(m.alpha[t])
                if acc > ZERO_ACCEL_TOL or ang > ZERO_ACCEL_TOL:
                    how = "leaves" if cur is None else f"moves to surface {cur} from"
                    out.append(
                        f"step {t}, finger {i} (surface {prev}): [break under acceleration] finger {how} "
                        "surface "
                        f"{prev} where the desired acceleration is not zero (|a| = {acc:.3g} m/s^2, "
                        f"|alpha| = {ang:.3g} rad/s^2)"
                    )
    for i in range(m.n_fingers):
        t0 = 0
        for t in range(1, m.T + 1):
            if t == m.T or state[t][i] != state[t0][i]:
                if state[t0][i] is not None and t - t0 < d:
                    out.append(
                        f"steps {t0}-{t - 1}, finger {i} (surface {state[t0][i]}): [contact duration] run of "
                        f"{t - t0} steps < contact_duration {d}"
                    )
                t0 = t

    # Environment contacts.
    corners = _box_corners(m.size)
    ground = float(np.min((corners @ _quat_to_rot(m.initial_pose[3:]).T)[:, 2] + m.initial_pose[2]))
    for t, step in enumerate(m.env):
        for j, entry in enumerate(step):
            where = f"step {t}, environment contact {j}"
            if not isinstance(entry, dict):
                out.append(f"{where}: [contact entry] not an object")
                continue
            p, f, mode = vec3(entry.get("point")), vec3(entry.get("force")), entry.get("mode")
            if p is None or f is None:
                out.append(f"{where}: [contact entry] point and force must be 3 finite numbers")
                continue
            if np.min(np.linalg.norm(corners - p, axis=1)) > GROUND_TOL_M:
                out.append(f"{where}: [env corner] point {p.tolist()} is not a corner of the box (1 mm)")
            rp = m.R[t] @ p
            height = m.c[t, 2] + rp[2] - ground
            if abs(height) > GROUND_TOL_M:
                out.append(
                    f"{where}: [env ground] point is {height * 1e3:.3f} mm from the ground plane (> 1 mm)"
                )
            fz, ft = f[2], f[:2]
            slack = CONE_REL_SLACK * max(1.0, float(np.linalg.norm(f)))
            vel = (m.v[t] + np.cross(m.w[t], rp))[:2]
            speed = float(np.linalg.norm(vel))
            if fz < -slack:
                out.append(f"{where}: [env force up] normal force {fz:.6g} N < 0")
            if mode == "stick":
                if np.linalg.norm(ft) > m.mu_env * max(fz, 0.0) + slack:
                    out.append(
                        f"{where}: [env stick cone] tangential {np.linalg.norm(ft):.6g} N > mu_env*fn = "
                        f"{m.mu_env * fz:.6g} N"
                    )
                if stick_speed_tol is not None and speed > stick_speed_tol:
                    out.append(f"{where}: [env stick speed] a sticking corner moves at {speed:.3g} m/s")
            elif mode == "slide":
                if speed <= MIN_SLIDE_SPEED:
                    out.append(
                        f"{where}: [env slide] sliding velocity is zero: the friction direction is undefined"
                    )
                    continue
                expected = -m.mu_env * max(fz, 0.0) * vel / speed
                err = np.linalg.norm(ft - expected)
                if err > SLIDE_REL_TOL * m.mu_env * max(fz, 0.0) + slack:
                    out.append(
                        f"{where}: [env slide] tangential force {ft.round(6).tolist()} N is not on the "
                        "mu_env cone boundary opposite to the sliding velocity "
                        f"(expected {expected.round(6).tolist()} N, "
                        f"within 1 %)"
                    )
            else:
                out.append(f"{where}: [env mode] mode must be 'stick' or 'slide', got {mode!r}")

    _execution_checks(plan, out)

    # Residuals.
    e_f, e_t = _residuals(m, strict=False)
    if e_f.mean() > force_tol:
        worst = int(np.argmax(e_f))
        out.append(
            f"[force residual] mean {e_f.mean():.6g} N > force_tol {force_tol:g} N (worst step {worst}: "
            f"{e_f[worst]:.6g} N)"
        )
    if e_t.mean() > torque_tol:
        worst = int(np.argmax(e_t))
        out.append(
            f"[torque residual] mean {e_t.mean():.6g} N·m > torque_tol {torque_tol:g} N·m "
            f"(worst step {worst}: "
            f"{e_t[worst]:.6g} N·m)"
        )
    return out


def _execution_checks(plan: dict, out: list[str]) -> None:
    """The rules of the optional ``execution`` list (docs/manipulation_plan.md, "Execution")."""
    runs = plan.get("execution")
    if runs is None:
        return
    if not isinstance(runs, list):
        out.append("execution: [execution] must be a list of runs")
        return
    try:
        goal = as_array(plan["task"]["goal_pose"], (7,), "task.goal_pose")
    except (Malformed, KeyError, TypeError):
        return
    seen = set()
    for j, run in enumerate(runs):
        where = f"execution[{j}]"
        if not isinstance(run, dict):
            out.append(f"{where}: [execution] not an object")
            continue
        mode, sim = run.get("mode"), run.get("simulator")
        if mode not in EXECUTION_MODES:
            out.append(f"{where}: [execution mode] mode must be one of {list(EXECUTION_MODES)}, got {mode!r}")
        if (sim, mode) in seen:
            out.append(f"{where}: [execution] a second run of simulator {sim!r} in mode {mode!r}")
        seen.add((sim, mode))
        dt = run.get("dt")
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not dt > 0:
            out.append(f"{where}: [execution] dt must be a positive number (s), got {dt!r}")
        try:
            obj = as_array(run.get("object"), (-1, 8), f"{where}.object")
        except Malformed as err:
            out.append(f"{where}: {err}")
            continue
        if obj.shape[0] > 1 and np.any(np.diff(obj[:, 0]) <= 0):
            out.append(f"{where}: [object rate] object sample times must increase")
        if obj.shape[0] > 1 and np.any(np.diff(obj[:, 0]) > OBJECT_GAP_S + 1e-9):
            out.append(
                f"{where}: [object rate] object sample gaps exceed 0.02 s (sampled at 50 Hz or faster)"
            )
        if run.get("success") is True:
            if obj.shape[0] == 0:
                out.append(f"{where}: [execution goal] a successful run has no object samples")
                continue
            pos_tol = run.get("position_tol", EXEC_POSITION_TOL_M)
            ori_tol = run.get("orientation_tol_deg", EXEC_ORIENTATION_TOL_DEG)
            last = obj[-1, 1:]
            dist = float(np.linalg.norm(last[:3] - goal[:3]))
            rel = _quat_to_rot(goal[3:]).T @ _quat_to_rot(last[3:])
            angle = float(np.degrees(np.arccos(np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0))))
            if dist > pos_tol + 1e-9 or angle > ori_tol + 1e-9:
                out.append(
                    f"{where}: [execution goal] success, but the last object sample is {dist * 100:.2f} cm "
                    f"and {angle:.2f} deg from the goal pose (bounds {pos_tol * 100:g} cm, {ori_tol:g} deg)"
                )


def is_feasible_plan(plan: dict, *, force_tol: float, torque_tol: float) -> bool:
    """Whether a manipulation plan passes ``check_manipulation_plan`` with these tolerances (N, N·m)."""
    return not check_manipulation_plan(plan, force_tol=force_tol, torque_tol=torque_tol)


def reported_values(plan: dict) -> dict[str, float]:
    """The values of ``reported`` that the checker recomputes: the mean and worst-step residuals (N, N·m).

    Raises:
        ValueError: the plan is too malformed to compute them.
    """
    e_f, e_t = manipulation_residuals(plan)
    return {
        "force_error": float(e_f.mean()),
        "torque_error": float(e_t.mean()),
        "force_error_max": float(e_f.max()),
        "torque_error_max": float(e_t.max()),
    }


# --------------------------------------------------------------------------------------------------------
# The writer
# --------------------------------------------------------------------------------------------------------


def _shape(value: Any, shape: tuple[int | None, ...], name: str, dtype: Any = float) -> np.ndarray:
    a = np.asarray(value, dtype=dtype)
    if a.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(a.shape, shape, strict=True)
    ):
        want = "x".join("?" if s is None else str(s) for s in shape)
        raise ValueError(f"manipulation_plan: {name} must have shape {want}, got {a.shape}")
    return a


def manipulation_plan(
    *,
    primitives: Sequence[str],
    seed: int | None,
    dt: float,
    contact_duration: int,
    key_poses: Any,
    size: Any,
    mass: float,
    inertia: Any,
    mu: float,
    mu_env: float,
    gravity: Any,
    surfaces: Sequence[Mapping[str, Any]],
    pose: Any,
    linear_velocity: Any,
    angular_velocity: Any,
    linear_acceleration: Any,
    angular_acceleration: Any,
    finger_surfaces: Any,
    finger_points: Any,
    finger_forces: Any,
    env_points: Any,
    env_forces: Any,
    env_active: Any,
    env_slide: Any,
    feasible: bool,
    force_residual: Any,
    torque_residual: Any,
    solve_time_s: float,
    planner: str,
    force_tol: float | None = None,
    torque_tol: float | None = None,
    reported: Mapping[str, Any] | None = None,
) -> dict:
    """A manipulation plan file (``docs/manipulation_plan.md``) from plain values: the one writer of it.

    T steps, F fingers, C candidate ground contacts (the box corners). Units SI; poses
    ``[x, y, z, qx, qy, qz, qw]``.

    Args:
        primitives, seed, dt, contact_duration: the task (``task.*``); dt in s, contact_duration in steps.
        key_poses: (P + 1, 7) the initial pose, then the pose after each primitive (world frame).
        size, mass, inertia, mu, mu_env, gravity: the object: (3,) m, kg, (3, 3) kg·m² (object frame,
            about the centre of mass), finger and ground friction coefficients, (3,) m/s².
        surfaces: the contact surfaces, each with ``id``, ``center``, ``normal`` (inward), ``tangents``,
            ``half_extents`` (object frame).
        pose, linear_velocity, angular_velocity, linear_acceleration, angular_acceleration: the desired
            motion, (T, 7) and (T, 3) each, world frame.
        finger_surfaces: (T, F) surface id per step and finger, negative for a free finger.
        finger_points: (T, F, 3) contact points, object frame (ignored for free fingers).
        finger_forces: (T, F, 3) forces on the object, world frame, N (ignored for free fingers).
        env_points: (C, 3) the ground contact candidates, object frame.
        env_forces: (T, C, 3) their forces on the object, world frame, N.
        env_active: (T, C) bool, the candidate touches the ground at that step.
        env_slide: (T, C) bool, it slides (else it sticks).
        feasible: the planner's verdict.
        force_residual, torque_residual: (T,) the planner's own residuals, N and N·m: ``reported`` holds
            their means (``force_error``, ``torque_error``) and maxima (``*_max``).
        solve_time_s: wall time from the task given to this plan found, s.
        planner: the searcher/solver names as in the config.
        force_tol, torque_tol: the bounds on the mean residuals that the plan was judged by (N, N·m);
            written as ``reported.force_tol`` / ``reported.torque_tol`` where given, and used by
            ``python -m contactplan.plans check`` unless its options override them.
        reported: extra keys of ``reported`` (solver iterations, status, ...).

    Returns:
        The plan as a dict of plain Python values (``save_plan`` writes it).

    Raises:
        ValueError: an array has the wrong shape (named), or a bound is not a positive number.
    """
    key_poses = _shape(key_poses, (len(primitives) + 1, 7), "key_poses")
    pose = _shape(pose, (None, 7), "pose")
    n_steps = pose.shape[0]
    surf = _shape(finger_surfaces, (n_steps, None), "finger_surfaces", dtype=int)
    n_fingers = surf.shape[1]
    points = _shape(finger_points, (n_steps, n_fingers, 3), "finger_points")
    forces = _shape(finger_forces, (n_steps, n_fingers, 3), "finger_forces")
    corners = _shape(env_points, (None, 3), "env_points")
    n_env = corners.shape[0]
    env_f = _shape(env_forces, (n_steps, n_env, 3), "env_forces")
    active = _shape(env_active, (n_steps, n_env), "env_active", dtype=bool)
    slide = _shape(env_slide, (n_steps, n_env), "env_slide", dtype=bool)
    e_f = _shape(force_residual, (n_steps,), "force_residual")
    e_t = _shape(torque_residual, (n_steps,), "torque_residual")
    contacts = [
        [
            {"surface": None, "point": None, "force": None}
            if surf[t, i] < 0
            else {"surface": int(surf[t, i]), "point": points[t, i].tolist(), "force": forces[t, i].tolist()}
            for i in range(n_fingers)
        ]
        for t in range(n_steps)
    ]
    env = [
        [
            {
                "point": corners[c].tolist(),
                "force": env_f[t, c].tolist(),
                "mode": "slide" if slide[t, c] else "stick",
            }
            for c in range(n_env)
            if active[t, c]
        ]
        for t in range(n_steps)
    ]
    rep: dict[str, Any] = {
        "feasible": bool(feasible),
        "force_error": float(np.mean(e_f)),
        "torque_error": float(np.mean(e_t)),
        "force_error_max": float(np.max(e_f)),
        "torque_error_max": float(np.max(e_t)),
        "solve_time_s": float(solve_time_s),
        "planner": str(planner),
    }
    rep.update(plain(dict(reported or {})))
    for name, tol in (("force_tol", force_tol), ("torque_tol", torque_tol)):
        if tol is None:
            continue
        if not (isinstance(tol, (int, float, np.floating)) and float(tol) > 0 and np.isfinite(tol)):
            raise ValueError(f"manipulation_plan: {name} must be a positive number, got {tol!r}")
        rep[name] = float(tol)
    return {
        "schema": MANIPULATION_SCHEMA,
        "task": {
            "primitives": [str(p) for p in primitives],
            "seed": plain(seed),
            "dt": plain(dt),
            "contact_duration": plain(contact_duration),
            "initial_pose": key_poses[0].tolist(),
            "goal_pose": key_poses[-1].tolist(),
            "key_poses": key_poses.tolist(),
        },
        "object": {
            "size": plain(list(size)),
            "mass": plain(mass),
            "inertia": _shape(inertia, (3, 3), "inertia").tolist(),
            "mu": plain(mu),
            "mu_env": plain(mu_env),
            "gravity": _shape(gravity, (3,), "gravity").tolist(),
        },
        "surfaces": [plain(dict(s)) for s in surfaces],
        "trajectory": {
            "pose": pose.tolist(),
            "linear_velocity": _shape(linear_velocity, (n_steps, 3), "linear_velocity").tolist(),
            "angular_velocity": _shape(angular_velocity, (n_steps, 3), "angular_velocity").tolist(),
            "linear_acceleration": _shape(linear_acceleration, (n_steps, 3), "linear_acceleration").tolist(),
            "angular_acceleration": _shape(
                angular_acceleration, (n_steps, 3), "angular_acceleration"
            ).tolist(),
        },
        "contacts": contacts,
        "environment_contacts": env,
        "reported": rep,
    }
