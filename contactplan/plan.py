"""Plan files: JSON writing and loading, and an independent check of every rule of the format pages."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "MANIPULATION_SCHEMA",
    "STEPPING_STONES_SCHEMA",
    "PlanFormatError",
    "save_plan",
    "load_plan",
    "manipulation_residuals",
    "check_manipulation_plan",
    "is_feasible_plan",
    "check_stepping_stones_plan",
    "check_plan",
    "check_reported",
    "main",
]

MANIPULATION_SCHEMA = "contactplan.manipulation_plan/1"
STEPPING_STONES_SCHEMA = "contactplan.stepping_stones_plan/1"

# Tolerances of the checker. The format pages fix the 1 mm, 1 cm and 1 % ones; the others only absorb the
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
STONE_Z_TOL_M = 0.01  # page: a stance foot is within 1 cm of its stone top
STANCE_STILL_TOL_M = 1e-3  # a stance foot stays still (no tolerance on the page; 1 mm as for fingers)
SWING_FORCE_TOL_N = 1e-6  # a swing foot carries zero force
MAX_STEP_XY_M = 0.35  # page: no foot moves more than 0.35 m in xy from one stance to the next
BASE_GAP_S = 0.02  # page: execution.base at 50 Hz or faster
GOAL_XY_TOL_M = 0.1  # page: last base position within 0.1 m (xy) of the mean goal stone centre
DYNAMICS_TOL = 1e-3  # default tolerance of the centroidal dynamics (SPEC.md: ADMM exits below 1e-3)
TIME_TOL_S = 1e-9  # knot times increase by knot_dt up to this (absolute, s)

PRIMITIVES = ("S", "SC", "R", "L", "P")
FEET = ("FL", "FR", "HL", "HR")


class PlanFormatError(ValueError):
    """A plan file that cannot be read as a plan: not JSON, wrong schema id, missing key, NaN."""


class _Optional:
    """Marks an optional key in a required-keys specification."""

    def __init__(self, spec: Any) -> None:
        self.spec = spec


# Required keys: a dict maps key -> spec of its value; [spec] is a list whose every item follows spec;
# None accepts any value.
_CONTACT = {"surface": None, "point": None, "force": None}
_ENV_CONTACT = {"point": None, "force": None, "mode": None}
_SURFACE = {"id": None, "center": None, "normal": None, "tangents": None, "half_extents": None}
_MANIPULATION_KEYS: dict[str, Any] = {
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
}
_STEPPING_KEYS: dict[str, Any] = {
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
    "centroidal": _Optional(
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
    "execution": _Optional(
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
_SCHEMAS: dict[str, dict[str, Any]] = {
    MANIPULATION_SCHEMA: _MANIPULATION_KEYS,
    STEPPING_STONES_SCHEMA: _STEPPING_KEYS,
}


# --------------------------------------------------------------------------------------------------------
# Writing and loading
# --------------------------------------------------------------------------------------------------------


def _join(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def _to_jsonable(obj: Any, path: str) -> Any:
    """Converts numpy values to plain Python, refusing NaN and infinities with the key path."""
    if isinstance(obj, np.ndarray):
        obj = obj.tolist()
    elif isinstance(obj, np.generic):
        obj = obj.item()
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, int):
        return obj
    if isinstance(obj, float):
        if not math.isfinite(obj):
            raise ValueError(
                f"plan value at '{path or '<root>'}' is {obj!r}: JSON plan files refuse NaN and inf"
            )
        return obj
    if isinstance(obj, dict):
        out = {}
        for key, value in obj.items():
            if not isinstance(key, str):
                raise TypeError(f"plan key {key!r} at '{path or '<root>'}' is not a string")
            out[key] = _to_jsonable(value, _join(path, key))
        return out
    if isinstance(obj, (list, tuple)):
        return [_to_jsonable(value, _join(path, i)) for i, value in enumerate(obj)]
    raise TypeError(
        f"plan value at '{path or '<root>'}' has type {type(obj).__name__}, not JSON-serialisable"
    )


def save_plan(plan: dict, path: str | os.PathLike) -> Path:
    """Writes a plan as JSON, atomically.

    Numpy arrays and scalars become lists and Python numbers. The file is written to a temporary name in the
    same folder and renamed, so a reader never sees a partial file. Parent folders are created.

    Args:
        plan: the plan (any JSON-like mapping; its content is not checked here, see ``check_plan``).
        path: destination file.

    Returns:
        The path written.

    Raises:
        ValueError: a value is NaN or infinite (the message names its key path, such as
            ``contacts[2][0].force[1]``).
        TypeError: a value is not JSON-serialisable.
    """
    data = _to_jsonable(plan, "")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(data, f, indent=1, allow_nan=False)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _check_keys(value: Any, spec: Any, path: str, file: str) -> None:
    if isinstance(spec, _Optional):
        spec = spec.spec
    if spec is None:
        return
    if isinstance(spec, dict):
        if not isinstance(value, dict):
            raise PlanFormatError(f"{file}: '{path}' must be a JSON object, got {type(value).__name__}")
        for key, sub in spec.items():
            sub_path = _join(path, key)
            if key not in value:
                if isinstance(sub, _Optional):
                    continue
                raise PlanFormatError(f"{file}: missing required key '{sub_path}'")
            _check_keys(value[key], sub, sub_path, file)
    elif isinstance(spec, list):
        if not isinstance(value, list):
            raise PlanFormatError(f"{file}: '{path}' must be a JSON list, got {type(value).__name__}")
        for i, item in enumerate(value):
            _check_keys(item, spec[0], _join(path, i), file)


def _find_nonfinite(value: Any, path: str) -> str | None:
    if isinstance(value, float) and not math.isfinite(value):
        return path or "<root>"
    if isinstance(value, dict):
        items = value.items()
    elif isinstance(value, list):
        items = enumerate(value)
    else:
        return None
    for key, sub in items:
        found = _find_nonfinite(sub, _join(path, key))
        if found:
            return found
    return None


def load_plan(path: str | os.PathLike, *, schema: str | None = None) -> dict:
    """Reads a plan file and checks its schema id and required keys (not the rules: see ``check_plan``).

    Args:
        path: a JSON plan file.
        schema: if given, the schema id the file must have; otherwise either known schema.

    Returns:
        The plan as a dict (JSON types: lists, floats, ints, None).

    Raises:
        PlanFormatError: naming the file and the problem (unreadable, not JSON, not an object, wrong or
            missing schema id, missing required key with its path such as ``task.initial_pose``, NaN).
    """
    file = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise PlanFormatError(f"{file}: cannot read the plan file: {err}") from err
    try:
        plan = json.loads(text)
    except json.JSONDecodeError as err:
        raise PlanFormatError(f"{file}: not a JSON file ({err})") from err
    if not isinstance(plan, dict):
        raise PlanFormatError(f"{file}: a plan must be a JSON object, got {type(plan).__name__}")
    if "schema" not in plan:
        raise PlanFormatError(f"{file}: missing required key 'schema' (one of {sorted(_SCHEMAS)})")
    found = plan["schema"]
    allowed = [schema] if schema is not None else sorted(_SCHEMAS)
    if found not in allowed or found not in _SCHEMAS:
        raise PlanFormatError(f"{file}: schema id {found!r} is not one of {allowed}")
    _check_keys(plan, _SCHEMAS[found], "", file)
    bad = _find_nonfinite(plan, "")
    if bad:
        raise PlanFormatError(f"{file}: non-finite number (NaN or inf) at '{bad}'")
    return plan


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
# Manipulation plans
# --------------------------------------------------------------------------------------------------------


class _Malformed(Exception):
    """A plan whose structure is too broken to check its rules."""


def _arr(value: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise _Malformed(f"[shape] {name}: not an array of numbers ({err})") from err
    if a.shape != shape and not (
        len(shape) > 0 and shape[0] == -1 and a.shape[1:] == shape[1:] and a.ndim == len(shape)
    ):
        want = "x".join("T" if s == -1 else str(s) for s in shape)
        raise _Malformed(f"[shape] {name}: expected shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise _Malformed(f"[finite] {name}: contains NaN or inf")
    return a


def _vec3(value: Any) -> np.ndarray | None:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        return None
    return a


class _Manip:
    """The arrays of a manipulation plan, parsed once."""

    def __init__(self, plan: dict) -> None:
        for key in ("task", "object", "surfaces", "trajectory", "contacts", "environment_contacts"):
            if key not in plan:
                raise _Malformed(f"[keys] missing required key '{key}'")
        task, obj, traj = plan["task"], plan["object"], plan["trajectory"]
        try:
            self.dt = float(task["dt"])
            self.d = task["contact_duration"]
            self.mass = float(obj["mass"])
            self.mu = float(obj["mu"])
            self.mu_env = float(obj["mu_env"])
            self.size = _arr(obj["size"], (3,), "object.size")
            self.inertia = _arr(obj["inertia"], (3, 3), "object.inertia")
            self.gravity = _arr(obj["gravity"], (3,), "object.gravity")
            self.initial_pose = _arr(task["initial_pose"], (7,), "task.initial_pose")
            self.pose = _arr(traj["pose"], (-1, 7), "trajectory.pose")
            self.T = self.pose.shape[0]
            self.v = _arr(traj["linear_velocity"], (self.T, 3), "trajectory.linear_velocity")
            self.w = _arr(traj["angular_velocity"], (self.T, 3), "trajectory.angular_velocity")
            self.a = _arr(traj["linear_acceleration"], (self.T, 3), "trajectory.linear_acceleration")
            self.alpha = _arr(traj["angular_acceleration"], (self.T, 3), "trajectory.angular_acceleration")
        except KeyError as err:
            raise _Malformed(f"[keys] missing required key {err}") from err
        except (TypeError, ValueError) as err:
            raise _Malformed(f"[shape] a scalar of task/object is not a number ({err})") from err
        if self.T < 1:
            raise _Malformed("[lengths] trajectory.pose is empty (T = 0)")
        self.R = _quat_to_rot(self.pose[:, 3:])
        self.c = self.pose[:, :3]
        self.contacts = plan["contacts"]
        self.env = plan["environment_contacts"]
        for name, lst in (("contacts", self.contacts), ("environment_contacts", self.env)):
            if not isinstance(lst, list) or len(lst) != self.T:
                n = len(lst) if isinstance(lst, list) else type(lst).__name__
                raise _Malformed(f"[lengths] {name} has {n} steps, trajectory.pose has T = {self.T}")
            for t, step in enumerate(lst):
                if not isinstance(step, list):
                    raise _Malformed(f"[lengths] {name}[{t}] is not a list")
        self.n_fingers = len(self.contacts[0])
        for t, step in enumerate(self.contacts):
            if len(step) != self.n_fingers:
                raise _Malformed(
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
            pi, fi = _vec3(entry.get("point")), _vec3(entry.get("force"))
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
            pj = _vec3(entry.get("point")) if isinstance(entry, dict) else None
            fj = _vec3(entry.get("force")) if isinstance(entry, dict) else None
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
    except _Malformed as err:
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
            center = _arr(s["center"], (3,), "center")
            normal = _arr(s["normal"], (3,), "normal")
            tangents = _arr(s["tangents"], (2, 3), "tangents")
            half = _arr(s["half_extents"], (2,), "half_extents")
        except _Malformed as err:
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
    """Checks a manipulation plan against every rule of ``schemas/manipulation_plan.md``.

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
    except _Malformed as err:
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
            key_poses = _arr(task["key_poses"], (len(prims) + 1, 7), "task.key_poses")
            if np.any(np.abs(key_poses[0] - m.initial_pose) > GEOM_TOL):
                out.append("[task] key_poses[0] must be the initial pose")
            if np.any(np.abs(key_poses[-1] - _arr(task["goal_pose"], (7,), "task.goal_pose")) > GEOM_TOL):
                out.append("[task] key_poses[-1] (the pose after the last primitive) must be the goal pose")
        except _Malformed as err:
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
                    fv = _vec3(f)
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
            p, f = _vec3(entry.get("point")), _vec3(entry.get("force"))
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
            p, f, mode = _vec3(entry.get("point")), _vec3(entry.get("force")), entry.get("mode")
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


def is_feasible_plan(plan: dict, *, force_tol: float, torque_tol: float) -> bool:
    """Whether a manipulation plan passes ``check_manipulation_plan`` with these tolerances (N, N·m)."""
    return not check_manipulation_plan(plan, force_tol=force_tol, torque_tol=torque_tol)


# --------------------------------------------------------------------------------------------------------
# Stepping-stone plans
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
        time = _arr(cen["time"], (-1,), "centroidal.time")
        k_n = time.shape[0]
        com = _arr(cen["com"], (k_n, 3), "centroidal.com")
        vel = _arr(cen["com_velocity"], (k_n, 3), "centroidal.com_velocity")
        mom = _arr(cen["angular_momentum"], (k_n, 3), "centroidal.angular_momentum")
        feet = _arr(cen["feet"], (k_n, 4, 3), "centroidal.feet")
        forces = _arr(cen["forces"], (k_n, 4, 3), "centroidal.forces")
        contact = np.asarray(cen["contact"])
        if contact.shape != (k_n, 4) or contact.dtype != bool:
            raise _Malformed(
                f"[shape] centroidal.contact: expected K x 4 booleans, got shape {contact.shape}"
            )
        dt = float(plan["gait"]["knot_dt"])
        mu = float(plan["gait"]["mu"])
        mass = float(plan["robot"]["mass"])
        radius = float(plan["terrain"]["radius"])
    except (_Malformed, KeyError, TypeError, ValueError) as err:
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
    """Checks a stepping-stone plan against the rules of ``schemas/stepping_stones_plan.md``.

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
        stones = _arr(plan["terrain"]["stones"], (-1, 3), "terrain.stones")
        removed = set(plan["terrain"]["removed"])
        start, goal, jumps = plan["start"], plan["goal"], plan["jumps"]
    except (_Malformed, KeyError, TypeError) as err:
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
            base = _arr(ex["base"], (-1, 8), "execution.base")
        except (_Malformed, KeyError) as err:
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


# --------------------------------------------------------------------------------------------------------
# Dispatch, reported values, CLI
# --------------------------------------------------------------------------------------------------------


def check_plan(
    plan: dict, *, force_tol: float, torque_tol: float, dynamics_tol: float = DYNAMICS_TOL
) -> list[str]:
    """Checks a plan of either schema (chosen by its ``schema`` id); see the two ``check_*`` functions."""
    schema = plan.get("schema")
    if schema == MANIPULATION_SCHEMA:
        return check_manipulation_plan(plan, force_tol=force_tol, torque_tol=torque_tol)
    if schema == STEPPING_STONES_SCHEMA:
        return check_stepping_stones_plan(plan, dynamics_tol=dynamics_tol)
    return [f"[schema] unknown schema id {schema!r}, expected one of {sorted(_SCHEMAS)}"]


def check_reported(plan: dict, *, rel_tol: float = 1e-3, abs_tol: float = 1e-6) -> list[str]:
    """Compares the planner's reported errors with the recomputed ones (a consistency report, not a rule).

    Manipulation: ``reported.force_error`` / ``torque_error`` against the means of the residuals, and the
    optional ``force_error_max`` / ``torque_error_max`` against their maxima. Stepping stones: the optional
    ``reported.dynamics_residual`` against the largest centroidal residual.

    Args:
        plan: a plan of either schema.
        rel_tol: relative tolerance of the comparison.
        abs_tol: absolute tolerance of the comparison.

    Returns:
        One line per mismatch; empty when the reported values agree (or cannot be recomputed).
    """
    rep = plan.get("reported", {})
    pairs: list[tuple[str, float]] = []
    try:
        if plan.get("schema") == MANIPULATION_SCHEMA:
            e_f, e_t = manipulation_residuals(plan)
            pairs = [
                ("force_error", float(e_f.mean())),
                ("torque_error", float(e_t.mean())),
                ("force_error_max", float(e_f.max())),
                ("torque_error_max", float(e_t.max())),
            ]
        elif plan.get("schema") == STEPPING_STONES_SCHEMA and "centroidal" in plan:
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
            pairs = [("dynamics_residual", float(max((r.max() for r in res if r.size), default=0.0)))]
    except (ValueError, KeyError, TypeError, IndexError):
        return []
    out = []
    for key, value in pairs:
        if key in rep and isinstance(rep[key], (int, float)):
            if abs(rep[key] - value) > abs_tol + rel_tol * abs(value):
                out.append(f"[reported {key}] reported {rep[key]:.6g}, recomputed {value:.6g}")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """CLI: ``python -m contactplan.plan check FILE... [--force-tol N] [--torque-tol NM]``.

    Returns:
        0 when every file is valid, 1 when any is invalid or unreadable.
    """
    parser = argparse.ArgumentParser(prog="python -m contactplan.plan", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    chk = sub.add_parser("check", help="check plan files against every rule of their format page")
    chk.add_argument("files", nargs="+", metavar="FILE")
    chk.add_argument(
        "--force-tol", type=float, default=0.005, help="mean force residual bound, N (manipulation)"
    )
    chk.add_argument("--torque-tol", type=float, default=0.0005, help="mean torque residual bound, N·m")
    chk.add_argument("--dynamics-tol", type=float, default=DYNAMICS_TOL, help="centroidal residual bound")
    args = parser.parse_args(argv)
    status = 0
    for file in args.files:
        try:
            plan = load_plan(file)
        except PlanFormatError as err:
            print(f"{file}: ERROR {err}")
            status = 1
            continue
        violations = check_plan(
            plan, force_tol=args.force_tol, torque_tol=args.torque_tol, dynamics_tol=args.dynamics_tol
        )
        if violations:
            status = 1
            print(f"{file}: INVALID ({len(violations)} violations)")
            for line in violations:
                print(f"  {line}")
        else:
            print(f"{file}: OK")
        for line in check_reported(plan):
            print(f"  warning: {line}")
    return status


if __name__ == "__main__":
    sys.exit(main())
