"""Logger ``wandb``: a Weights & Biases run in the run directory, offline by default."""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from contactplan.registry import LOGGERS

log = logging.getLogger(__name__)

WANDB_MODES = ("offline", "online", "disabled")


@LOGGERS.register("wandb")
class WandbLogger:
    """Weights & Biases run written into the run directory; offline by default, no login needed.

    Offline runs land in ``<run_dir>/wandb/offline-run-*`` and are uploaded later with ``wandb sync``.

    Args:
        run_dir: the run directory; wandb's ``dir``.
        config: the resolved run config as a plain dict (stored as the wandb run config).
        project: wandb project name.
        mode: "offline" (default), "online" (needs a login and a network) or "disabled".
        tags: run tags.
        group: run group (e.g. one sweep).
        **options: passed on to ``wandb.init`` (entity, notes, job_type, ...).
    """

    def __init__(
        self,
        *,
        run_dir: Path,
        config: dict,
        project: str = "contactplan",
        mode: str = "offline",
        tags: Sequence[str] = (),
        group: str | None = None,
        **options: Any,
    ) -> None:
        if mode not in WANDB_MODES:
            raise ValueError(f"logger.mode must be one of {', '.join(WANDB_MODES)}, got {mode!r}")
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        # wandb reads these at import and init; offline runs must never wait on a network or a login.
        os.environ.setdefault("WANDB_SILENT", "true")
        import wandb  # lazy: 0.5 s of imports that `--help` and `logger=none` runs do not need

        self._wandb = wandb
        self._run = wandb.init(
            project=project,
            mode=mode,
            dir=str(self.run_dir),
            config=config,
            tags=list(tags),
            group=group,
            reinit="create_new",
            **options,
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
