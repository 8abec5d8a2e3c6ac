"""Logger ``wandb``: a Weights & Biases run in the run directory, offline by default."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from contactplan.config import configure, one_of
from contactplan.registry import LOGGERS

WANDB_MODES = ("offline", "online", "disabled")


@dataclass(frozen=True, kw_only=True)
class WandbLoggerConfig:
    """Parameters of :class:`WandbLogger` (``logger=wandb``)."""

    name: str = "wandb"
    project: str = "contactplan"
    mode: str = "offline"  # offline (default: no login, no network) | online | disabled
    tags: list[str] = field(default_factory=list)
    group: str | None = None  # run group, e.g. one sweep
    init: dict[str, Any] = field(default_factory=dict)  # more keyword arguments of wandb.init (entity, notes)

    def __post_init__(self) -> None:
        one_of(self, "mode", WANDB_MODES)


@LOGGERS.register("wandb", config=WandbLoggerConfig)
class WandbLogger:
    """Weights & Biases run written into the run directory; offline by default, no login needed.

    Offline runs land in ``<run_dir>/wandb/offline-run-*`` and are uploaded later with ``wandb sync``.

    Args:
        cfg: project, mode, tags, group and further ``wandb.init`` arguments (``WandbLoggerConfig``; or its
            keys as keywords).
        run_dir: the run directory; wandb's ``dir``.
        config: the resolved run config as a plain dict (stored as the wandb run config).
    """

    def __init__(
        self, cfg: WandbLoggerConfig | None = None, *, run_dir: Path, config: dict, **params: Any
    ) -> None:
        cfg = configure(WandbLoggerConfig, cfg, params)
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        # wandb reads these at import and init; offline runs must never wait on a network or a login.
        os.environ.setdefault("WANDB_SILENT", "true")
        import wandb  # lazy: 0.5 s of imports that `--help` and `logger=none` runs do not need

        self._wandb = wandb
        self._run = wandb.init(
            project=cfg.project,
            mode=cfg.mode,
            dir=str(self.run_dir),
            config=config,
            tags=list(cfg.tags),
            group=cfg.group,
            reinit="create_new",
            **cfg.init,
        )
        self._finished = False

    @property
    def run_path(self) -> Path:
        """The folder of this wandb run (``<run_dir>/wandb/offline-run-*`` when offline)."""
        return Path(self._run.dir).parent

    def log_metrics(self, metrics: dict[str, float], step: int | None = None) -> None:
        self._run.log(dict(metrics), step=step)
        if step is None:
            # Final metrics (as __main__ logs them) are the run's summary.
            self._run.summary.update(dict(metrics))

    def log_table(self, key: str, columns: list[str], rows: list[list]) -> None:
        self._run.log({key: self._wandb.Table(columns=list(columns), data=[list(r) for r in rows])})

    def log_image(self, key: str, path: str | os.PathLike) -> None:
        self._run.log({key: self._wandb.Image(str(path))})

    def finish(self) -> None:
        if not self._finished:
            self._finished = True
            self._run.finish()
            # finish() can return before wandb's service has closed the run's .wandb file; teardown waits
            # for it, so the offline run is complete on disk when the process (or a test) goes on.
            self._wandb.teardown()
