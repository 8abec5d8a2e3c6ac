"""contactplan.__main__.run() with a throwaway job: metrics.json, objective, error messages."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from contactplan import __main__ as main_mod
from contactplan.registry import JOBS, LOGGERS


class RecordingLogger:
    instances: list[RecordingLogger] = []

    def __init__(self, *, run_dir: Path, config: dict, **options) -> None:
        self.config, self.logged, self.finished = config, [], False
        RecordingLogger.instances.append(self)

    def log_metrics(self, metrics, step=None):
        self.logged.append(dict(metrics))

    def log_table(self, key, columns, rows): ...

    def log_image(self, key, path): ...

    def finish(self):
        self.finished = True


def _job(cfg, *, run_dir, logger):
    if cfg.job.get("fail"):
        raise RuntimeError("job failed")
    (run_dir / "plan.json").write_text("{}")
    return {"echo/value": cfg.job.value, "echo/seed": cfg.seed, "echo/count": 3}


@pytest.fixture
def registered(monkeypatch):
    # Copies of the tables, so that the throwaway job and logger vanish after the test.
    monkeypatch.setattr(JOBS, "_builders", {**JOBS._builders, "cp_test_echo": _job})
    monkeypatch.setattr(LOGGERS, "_builders", {**LOGGERS._builders, "cp_test_recording": RecordingLogger})
    RecordingLogger.instances.clear()


def _cfg(**job):
    job = {"name": "cp_test_echo", "value": 1.5, **job}
    return OmegaConf.create({"seed": 7, "name": "t", "job": job, "logger": {"name": "cp_test_recording"}})


def test_run_writes_metrics_and_logs_them(tmp_path, registered):
    assert main_mod.run(_cfg(), run_dir=tmp_path) is None
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics == {"echo/count": 3.0, "echo/seed": 7.0, "echo/value": 1.5}
    assert list(metrics) == sorted(metrics)
    assert (tmp_path / "plan.json").exists() and (tmp_path / "config.yaml").exists()
    (logger,) = RecordingLogger.instances
    assert logger.logged == [metrics] and logger.finished
    assert logger.config["job"]["value"] == 1.5


def test_run_returns_the_objective(tmp_path, registered):
    assert main_mod.run(_cfg(objective="echo/value"), run_dir=tmp_path) == 1.5


def test_an_unknown_objective_names_the_metrics(tmp_path, registered):
    with pytest.raises(KeyError, match=r"job.objective 'echo/nope'.*echo/value"):
        main_mod.run(_cfg(objective="echo/nope"), run_dir=tmp_path)


def test_the_logger_is_finished_when_the_job_fails(tmp_path, registered):
    with pytest.raises(RuntimeError, match="job failed"):
        main_mod.run(_cfg(fail=True), run_dir=tmp_path)
    (logger,) = RecordingLogger.instances
    assert logger.finished and not (tmp_path / "metrics.json").exists()


def test_an_unknown_job_fails_before_a_logger_starts(tmp_path, registered):
    cfg = _cfg()
    cfg.job.name = "no_such_job"
    with pytest.raises(KeyError, match="unknown job 'no_such_job'"):
        main_mod.run(cfg, run_dir=tmp_path)
    assert RecordingLogger.instances == []


def test_a_non_numeric_metric_is_refused(tmp_path, registered, monkeypatch):
    monkeypatch.setitem(JOBS._builders, "cp_test_echo", lambda cfg, *, run_dir, logger: {"a": "high"})
    with pytest.raises(TypeError, match="non-numeric metric 'a'"):
        main_mod.run(_cfg(), run_dir=tmp_path)


def test_one_line_error_message():
    try:
        raise KeyError("unknown searcher 'foo'; registered searchers: mcts")
    except KeyError as err:
        line = main_mod._one_line(err)
    assert "\n" not in line
    assert line.startswith("contactplan: error: KeyError: unknown searcher 'foo'; registered searchers: mcts")
