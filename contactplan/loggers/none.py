"""Logger ``none``: the job's metrics go to ``metrics.json`` only."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from contactplan.registry import LOGGERS


@LOGGERS.register("none")
class NullLogger:
    """A logger that records nothing (the job's metrics still go to ``metrics.json``).

    Args:
        run_dir: the run directory.
        config: the resolved run config as a plain dict.
    """

    def __init__(self, *, run_dir: Path, config: dict, **options: Any) -> None:
        if options:
            raise TypeError(f"logger 'none' takes no options, got: {', '.join(sorted(options))}")
        self.run_dir = Path(run_dir)
        self.config = config
        self.metrics: dict[str, float] = {}

    def log_metrics(self, metrics: dict[str, float], step: int | None = None) -> None:
        self.metrics.update(metrics)

    def log_table(self, key: str, columns: list[str], rows: list[list]) -> None:
        pass

    def log_image(self, key: str, path: str | os.PathLike) -> None:
        pass

    def finish(self) -> None:
        pass
