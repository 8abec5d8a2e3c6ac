"""Checking a plan of either format: the bounds it is judged by, its rules, and its reported values."""

from __future__ import annotations

import math
from typing import Any

from contactplan.plans.io import PlanFormatError
from contactplan.plans.manipulation import MANIPULATION_SCHEMA, check_manipulation_plan
from contactplan.plans.manipulation import reported_values as _manipulation_reported
from contactplan.plans.stepping_stones import (
    DYNAMICS_TOL,
    STEPPING_STONES_SCHEMA,
    check_stepping_stones_plan,
)
from contactplan.plans.stepping_stones import reported_values as _stepping_reported

__all__ = ["DEFAULT_BOUNDS", "BOUND_UNITS", "plan_bounds", "check_plan", "check_reported"]

# Where neither the command line nor the plan gives a bound: the plan job's bounds (conf/job/plan.yaml) and
# the centroidal ADMM's exit tolerance.
DEFAULT_BOUNDS = {"force_tol": 0.005, "torque_tol": 0.0005, "dynamics_tol": DYNAMICS_TOL}
BOUND_UNITS = {"force_tol": "N", "torque_tol": "N·m", "dynamics_tol": ""}  # dynamics: m/s, m and m²/s
_BOUND_KEYS = {
    MANIPULATION_SCHEMA: ("force_tol", "torque_tol"),
    STEPPING_STONES_SCHEMA: ("dynamics_tol",),
}


def plan_bounds(
    plan: dict,
    *,
    force_tol: float | None = None,
    torque_tol: float | None = None,
    dynamics_tol: float | None = None,
) -> dict[str, tuple[float, str]]:
    """The bounds a plan is checked against, each with where it comes from.

    A bound given here wins ("command line"); else the one the plan records in ``reported`` (the bound its
    job judged it by, "plan"); else :data:`DEFAULT_BOUNDS` ("default"). Manipulation plans have
    ``force_tol`` (N) and ``torque_tol`` (N·m) on the mean residuals; stepping-stone plans ``dynamics_tol``
    on every centroidal residual.

    Returns:
        ``{name: (value, source)}`` for the bounds of the plan's format (empty for an unknown schema).

    Raises:
        PlanFormatError: a bound recorded in the plan is not a positive number.
    """
    given = {"force_tol": force_tol, "torque_tol": torque_tol, "dynamics_tol": dynamics_tol}
    reported = plan.get("reported") if isinstance(plan.get("reported"), dict) else {}
    out: dict[str, tuple[float, str]] = {}
    schema = plan.get("schema")
    for key in _BOUND_KEYS.get(schema, ()) if isinstance(schema, str) else ():
        if given[key] is not None:
            out[key] = (float(given[key]), "command line")
        elif key in reported:
            value = reported[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < math.inf:
                raise PlanFormatError(f"reported.{key} must be a positive number, got {value!r}")
            out[key] = (float(value), "plan")
        else:
            out[key] = (DEFAULT_BOUNDS[key], "default")
    return out


def check_plan(
    plan: dict,
    *,
    force_tol: float | None = None,
    torque_tol: float | None = None,
    dynamics_tol: float | None = None,
) -> list[str]:
    """Checks a plan of either format (chosen by its ``schema`` id) against every rule of its format page.

    A bound left out is the plan's recorded one, else the default (see :func:`plan_bounds`).

    Returns:
        Human-readable violations; empty when the plan is valid.

    Raises:
        PlanFormatError: a bound recorded in the plan is not a positive number.
    """
    schema = plan.get("schema")
    bounds = {
        k: v
        for k, (v, _) in plan_bounds(
            plan, force_tol=force_tol, torque_tol=torque_tol, dynamics_tol=dynamics_tol
        ).items()
    }
    if schema == MANIPULATION_SCHEMA:
        return check_manipulation_plan(plan, **bounds)
    if schema == STEPPING_STONES_SCHEMA:
        return check_stepping_stones_plan(plan, **bounds)
    return [f"[schema] unknown schema id {schema!r}, expected one of {sorted(_BOUND_KEYS)}"]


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
    rep: Any = plan.get("reported", {})
    try:
        if plan.get("schema") == MANIPULATION_SCHEMA:
            values = _manipulation_reported(plan)
        elif plan.get("schema") == STEPPING_STONES_SCHEMA:
            values = _stepping_reported(plan)
        else:
            values = {}
    except (ValueError, KeyError, TypeError, IndexError):
        return []
    out = []
    for key, value in values.items():
        if key in rep and isinstance(rep[key], (int, float)):
            if abs(rep[key] - value) > abs_tol + rel_tol * abs(value):
                out.append(f"[reported {key}] reported {rep[key]:.6g}, recomputed {value:.6g}")
    return out
