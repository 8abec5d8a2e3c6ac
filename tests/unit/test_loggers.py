"""The loggers: `none` and a real offline wandb run in a temporary run directory."""

from __future__ import annotations

from pathlib import Path

import pytest

from contactplan import plugins
from contactplan.registry import LOGGERS


@pytest.fixture(autouse=True)
def _loaded():
    plugins.load_all()


def test_null_logger_accepts_everything_and_keeps_metrics(tmp_path: Path):
    logger = LOGGERS.build({"name": "none"}, run_dir=tmp_path, config={"seed": 0})
    logger.log_metrics({"plan/solve_time_s": 0.5}, step=0)
    logger.log_table("tasks", ["task", "ok"], [[0, 1.0]])
    logger.log_image("plot", tmp_path / "missing.png")
    logger.finish()
    assert logger.metrics == {"plan/solve_time_s": 0.5}
    assert list(tmp_path.iterdir()) == []


def test_null_logger_rejects_options(tmp_path: Path):
    with pytest.raises(ValueError, match=r"^logger\.project is not a key"):
        LOGGERS.build({"name": "none", "project": "x"}, run_dir=tmp_path, config={})


def test_wandb_logger_rejects_a_bad_mode(tmp_path: Path):
    with pytest.raises(ValueError, match="logger.mode"):
        LOGGERS.build({"name": "wandb", "mode": "sometimes"}, run_dir=tmp_path, config={})


def test_wandb_logger_runs_offline_into_the_run_dir(tmp_path: Path, monkeypatch):
    for var in ("WANDB_API_KEY", "WANDB_MODE", "WANDB_DIR"):
        monkeypatch.delenv(var, raising=False)
    home = tmp_path / "home"
    monkeypatch.setenv("WANDB_CONFIG_DIR", str(home / "config"))
    monkeypatch.setenv("WANDB_CACHE_DIR", str(home / "cache"))
    monkeypatch.setenv("WANDB_DATA_DIR", str(home / "data"))
    run_dir = tmp_path / "run"
    image = tmp_path / "dot.png"
    _write_png(image)
    logger = LOGGERS.build(
        {"name": "wandb", "project": "contactplan-test", "mode": "offline", "tags": ["test"]},
        run_dir=run_dir,
        config={"seed": 3, "searcher": {"name": "mcts"}},
    )
    try:
        logger.log_metrics({"train/loss": 1.0}, step=0)
        logger.log_table("tasks", ["task", "solve_time_s"], [[0, 0.25], [1, 0.5]])
        logger.log_image("plan", image)
        logger.log_metrics({"plan/success_rate": 0.75})
        assert logger._run.summary["plan/success_rate"] == 0.75
    finally:
        logger.finish()
    logger.finish()  # idempotent
    runs = list((run_dir / "wandb").glob("offline-run-*"))
    assert len(runs) == 1 and runs[0] == logger.run_path
    files = list(runs[0].glob("run-*.wandb"))
    assert len(files) == 1
    data = files[0].read_bytes()
    assert b"plan/success_rate" in data and b"contactplan-test" in data


def _write_png(path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(1, 1))
    ax.plot([0, 1], [0, 1])
    fig.savefig(path)
    plt.close(fig)
