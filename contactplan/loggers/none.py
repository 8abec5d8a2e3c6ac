"""Logger ``none``: the job's metrics go to ``metrics.json`` only."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from contactplan.registry import LOGGERS


@dataclass(frozen=True, kw_only=True)
class NullLoggerConfig:
    """``logger=none`` has no parameters."""

    name: str = "none"


@LOGGERS.register("none", config=NullLoggerConfig)
class NullLogger:
    """A logger that records nothing (the job's metrics still go to ``metrics.json``).

    Args:
        run_dir: the run directory.
        config: the resolved run config as a plain dict.
    """

    def __init__(self, cfg: NullLoggerConfig | None = None, *, run_dir: Path, config: dict) -> None:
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
