"""Plan files: the two formats (manipulation, stepping stones), their writers, readers and checkers."""

from contactplan.plans.check import DEFAULT_BOUNDS, check_plan, check_reported, plan_bounds
from contactplan.plans.io import PlanFormatError, load_plan, save_plan
from contactplan.plans.manipulation import (
    MANIPULATION_SCHEMA,
    check_manipulation_plan,
    is_feasible_plan,
    manipulation_plan,
    manipulation_residuals,
)
from contactplan.plans.stepping_stones import (
    DYNAMICS_TOL,
    STEPPING_STONES_SCHEMA,
    check_stepping_stones_plan,
    stepping_stones_plan,
)

__all__ = [
    "MANIPULATION_SCHEMA",
    "STEPPING_STONES_SCHEMA",
    "DYNAMICS_TOL",
    "DEFAULT_BOUNDS",
    "PlanFormatError",
    "save_plan",
    "load_plan",
    "manipulation_plan",
    "manipulation_residuals",
    "check_manipulation_plan",
    "is_feasible_plan",
    "stepping_stones_plan",
    "check_stepping_stones_plan",
    "plan_bounds",
    "check_plan",
    "check_reported",
]
