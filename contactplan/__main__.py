"""Command line: ``python -m contactplan [+experiment=NAME] [group=option] [key=value ...]``."""

from __future__ import annotations

import json
import logging
import os
import sys
import traceback
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from contactplan.config import ConfigError
from contactplan.plugins import PluginError

log = logging.getLogger("contactplan")

# What a bad config raises while components are built and validated: unknown names (KeyError), wrong
# keys (TypeError), impossible values (ValueError), missing or mistyped keys (OmegaConf errors), and a
# plugin that does not load.
CONFIG_ERRORS: tuple[type[BaseException], ...] = (
    ConfigError,
    KeyError,
    ValueError,
    TypeError,
    OmegaConfBaseException,
    PluginError,
)


def run(cfg: DictConfig, *, run_dir: Path, overrides: list[str] | None = None) -> float | None:
    """Check the config, load the plugins, build the logger, run the job named by ``cfg.job.name`` and
    write ``metrics.json``.

    Args:
        cfg: the composed run config.
        run_dir: the run directory.
        overrides: the command line's overrides (``key=value``), to refuse keys the job does not read.

    Returns:
        The metric named by ``cfg.job.objective`` (the sweep objective), or None when it is not set.
    """
    from contactplan import plugins
    from contactplan.config import check_run_config
    from contactplan.registry import JOBS, LOGGERS
    from contactplan.threads import limit_threads

    plugins.load_all()
    run_config = check_run_config(cfg, overrides=overrides)  # every key and value, before anything runs
    limit_threads(run_config.threads)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    config: dict[str, Any] = OmegaConf.to_container(cfg, resolve=True)  # type: ignore[assignment]
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(config))
    job_name = cfg.job.name
    job = JOBS.get(job_name)  # an unknown job fails before any logger starts
    logger = LOGGERS.build(cfg.logger, path="logger", run_dir=run_dir, config=config)
    try:
        log.info("job %s, run directory %s", job_name, run_dir)
        raw = job(cfg, run_dir=run_dir, logger=logger)
        metrics = _as_metrics(raw, job_name)
        (run_dir / "metrics.json").write_text(json.dumps(metrics, sort_keys=True, indent=2) + "\n")
        logger.log_metrics(metrics)
    finally:
        logger.finish()
    objective = cfg.job.get("objective")
    if objective is None:
        return None
    if objective not in metrics:
        raise KeyError(
            f"job.objective '{objective}' is not a metric of job '{job_name}'; "
            f"its metrics: {', '.join(sorted(metrics)) or 'none'}"
        )
    return metrics[objective]


def _as_metrics(raw: Any, job_name: str) -> dict[str, float]:
    if not isinstance(raw, dict):
        raise TypeError(f"job '{job_name}' must return dict[str, float], got {type(raw).__name__}")
    metrics: dict[str, float] = {}
    for key, value in raw.items():
        try:
            metrics[str(key)] = float(value)
        except (TypeError, ValueError) as err:
            raise TypeError(f"job '{job_name}' returned a non-numeric metric {key!r}={value!r}") from err
    return metrics


def _one_line(err: BaseException) -> str:
    if isinstance(err, KeyError) and len(err.args) == 1 and isinstance(err.args[0], str):
        text = err.args[0]  # str(KeyError) would wrap the message in quotes
    else:
        text = str(err)
    text = " ".join(text.split())
    where = ""
    frames = traceback.extract_tb(err.__traceback__)
    if frames and not isinstance(err, ConfigError):  # a config error names its key; no place in the code
        last = frames[-1]
        where = f" [{'/'.join(Path(last.filename).parts[-2:])}:{last.lineno}]"
    return f"contactplan: error: {type(err).__name__}: {text}{where}"


def _log_to_files(message: str, err: BaseException) -> None:
    """Put the full traceback into the run's log file only; the terminal gets one line."""
    record = logging.LogRecord(
        "contactplan", logging.ERROR, __file__, 0, message, None, (type(err), err, err.__traceback__)
    )
    for handler in logging.getLogger().handlers:
        if isinstance(handler, logging.FileHandler):
            handler.handle(record)


@hydra.main(version_base="1.3", config_path="pkg://contactplan.conf", config_name="config")
def main(cfg: DictConfig) -> float | None:
    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    try:
        return run(cfg, run_dir=run_dir, overrides=list(hydra_cfg.overrides.task))
    except CONFIG_ERRORS as err:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        message = _one_line(err)
        _log_to_files(message, err)
        print(f"{message} (set HYDRA_FULL_ERROR=1 for the full traceback)", file=sys.stderr)
        sys.exit(1)


def cli() -> None:
    """Entry point of ``python -m contactplan`` and of the ``contactplan`` console script.

    The components' typed configs go into Hydra's ConfigStore before Hydra composes (the YAML options
    start from them), so the plugins are loaded first; a plugin that fails to load is one line.
    """
    from contactplan import plugins
    from contactplan.config import register_schemas

    try:
        plugins.load_all()
    except PluginError as err:
        print(_one_line(err), file=sys.stderr)
        sys.exit(1)
    register_schemas(typed=not {"--help", "-h", "--hydra-help"} & set(sys.argv[1:]))
    main()


if __name__ == "__main__":
    cli()
