"""Kept for old commands and imports: ``python -m contactplan.plan check FILE...`` and
``from contactplan.plan import ...`` forward to :mod:`contactplan.plans`, where plan files now live."""

from __future__ import annotations

import sys

from contactplan.plans import *  # noqa: F403
from contactplan.plans import __all__ as _plans_all
from contactplan.plans.__main__ import main

__all__ = [*_plans_all, "main"]

if __name__ == "__main__":
    sys.exit(main())
