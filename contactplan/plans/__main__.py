"""CLI: ``python -m contactplan.plans check FILE...``, the independent check of plan files."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from contactplan.plans.check import BOUND_UNITS, DEFAULT_BOUNDS, check_plan, check_reported, plan_bounds
from contactplan.plans.io import PlanFormatError, load_plan

_DESCRIPTION = (
    "Checks plan files against every rule of their format page (docs/manipulation_plan.md, "
    "docs/stepping_stones_plan.md). Each file is judged by the residual bounds it records "
    "(reported.force_tol / torque_tol / dynamics_tol: the bounds its job judged it by), else by the "
    "defaults below; an option given here overrides both. The bound used is printed for every file."
)


def _describe(bounds: dict[str, tuple[float, str]]) -> str:
    return ", ".join(f"{k} = {f'{v:g} {BOUND_UNITS[k]}'.strip()} ({src})" for k, (v, src) in bounds.items())


def main(argv: Sequence[str] | None = None) -> int:
    """CLI: ``check FILE... [--force-tol N] [--torque-tol NM] [--dynamics-tol TOL]``.

    Returns:
        0 when every file is valid, 1 when any is invalid or unreadable.
    """
    parser = argparse.ArgumentParser(prog="python -m contactplan.plans", description=_DESCRIPTION)
    sub = parser.add_subparsers(dest="command", required=True)
    chk = sub.add_parser("check", help="check plan files against every rule of their format page")
    chk.add_argument("files", nargs="+", metavar="FILE")
    chk.add_argument(
        "--force-tol",
        type=float,
        default=None,
        help=f"bound on the mean force residual, N (manipulation; default: the plan's, else "
        f"{DEFAULT_BOUNDS['force_tol']:g})",
    )
    chk.add_argument(
        "--torque-tol",
        type=float,
        default=None,
        help=f"bound on the mean torque residual, N·m (default: the plan's, else "
        f"{DEFAULT_BOUNDS['torque_tol']:g})",
    )
    chk.add_argument(
        "--dynamics-tol",
        type=float,
        default=None,
        help=f"bound on each centroidal residual (stepping stones; default: the plan's, else "
        f"{DEFAULT_BOUNDS['dynamics_tol']:g})",
    )
    args = parser.parse_args(argv)
    for name in ("force_tol", "torque_tol", "dynamics_tol"):
        value = getattr(args, name)
        if value is not None and not value > 0:
            parser.error(f"--{name.replace('_', '-')} must be positive, got {value}")
    status = 0
    for file in args.files:
        try:
            plan = load_plan(file)
            bounds = plan_bounds(
                plan, force_tol=args.force_tol, torque_tol=args.torque_tol, dynamics_tol=args.dynamics_tol
            )
        except PlanFormatError as err:
            print(f"{file}: ERROR {err}")
            status = 1
            continue
        violations = check_plan(plan, **{k: v for k, (v, _) in bounds.items()})
        if violations:
            status = 1
            print(f"{file}: INVALID ({len(violations)} violations; bounds: {_describe(bounds)})")
            for line in violations:
                print(f"  {line}")
        else:
            print(f"{file}: OK (bounds: {_describe(bounds)})")
        for line in check_reported(plan):
            print(f"  warning: {line}")
    return status


if __name__ == "__main__":
    sys.exit(main())
