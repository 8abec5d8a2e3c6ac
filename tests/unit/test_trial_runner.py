"""The trial runner: rows on disk as they come, a rerun resumes, another config is refused."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from contactplan.jobs.trials import Trial, TrialRunner, read_trials
from contactplan.loggers.none import NullLogger

CONFIG = {"seed": 0, "trials": 3, "job": {"name": "toy", "progress": False}, "method": {"budget": 5}}


def _runner(run_dir: Path, config: dict = CONFIG) -> TrialRunner:
    return TrialRunner(
        run_dir, config=config, logger=NullLogger(run_dir=run_dir, config={}), desc="toy", progress=False
    )


def _trials(n: int = 3) -> list[Trial]:
    return [Trial(f"g/{t:03d}", {"trial": t}, t) for t in range(n)]


def test_rows_come_back_in_trial_order_with_their_columns(tmp_path: Path):
    rows = _runner(tmp_path).run(_trials(), lambda t: {"status": "found", "value": t.payload * 1.5})
    assert [r["trial"] for r in rows] == [0, 1, 2] and [r["value"] for r in rows] == [0.0, 1.5, 3.0]
    assert [r["trial_key"] for r in read_trials(tmp_path / "trials.jsonl")] == ["g/000", "g/001", "g/002"]


def test_an_interrupted_run_resumes_without_losing_or_repeating_a_trial(tmp_path: Path):
    ran = []

    def flaky(trial: Trial) -> dict:
        if trial.payload == 2:
            raise KeyboardInterrupt  # the run is killed during its third trial
        ran.append(trial.key)
        return {"status": "found", "value": float("nan")}

    with pytest.raises(KeyboardInterrupt):
        _runner(tmp_path).run(_trials(), flaky)
    assert ran == ["g/000", "g/001"] and len(read_trials(tmp_path / "trials.jsonl")) == 2

    ran.clear()
    rows = _runner(tmp_path).run(_trials(), lambda t: ran.append(t.key) or {"status": "found", "value": 1.0})
    assert ran == ["g/002"]  # only the missing trial runs again
    assert [r["trial_key"] for r in rows] == ["g/000", "g/001", "g/002"]
    assert rows[0]["value"] != rows[0]["value"]  # NaN survives the file
    assert len(read_trials(tmp_path / "trials.jsonl")) == 3


def test_more_trials_or_another_logger_still_resume(tmp_path: Path):
    _runner(tmp_path).run(_trials(2), lambda t: {"status": "found"})
    more = {**CONFIG, "trials": 4, "logger": {"name": "wandb"}}
    ran = []
    _runner(tmp_path, more).run(_trials(4), lambda t: ran.append(t.key) or {"status": "found"})
    assert ran == ["g/002", "g/003"]


def test_a_rerun_under_a_config_that_changes_results_is_refused(tmp_path: Path):
    _runner(tmp_path).run(_trials(), lambda t: {"status": "found"})
    changed = {**CONFIG, "method": {"budget": 6}}
    with pytest.raises(ValueError, match=r"another config \(method\.budget differ"):
        _runner(tmp_path, changed)


def test_a_cut_last_line_is_redone_and_a_damaged_line_is_named(tmp_path: Path):
    _runner(tmp_path).run(_trials(2), lambda t: {"status": "found"})
    path = tmp_path / "trials.jsonl"
    path.write_text(path.read_text() + '{"trial_key": "g/002", "sta')  # killed while writing
    ran = []
    _runner(tmp_path).run(_trials(), lambda t: ran.append(t.key) or {"status": "found"})
    assert ran == ["g/002"]
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0], "{not json", *lines[1:]]) + "\n")
    with pytest.raises(ValueError, match=r"trials.jsonl line 2 is not JSON"):
        read_trials(path)


def test_rows_are_logged_per_trial(tmp_path: Path):
    class Recording(NullLogger):
        def log_metrics(self, metrics, step=None):
            self.logged = [*getattr(self, "logged", []), (step, metrics)]

    logger = Recording(run_dir=tmp_path, config={})
    runner = TrialRunner(tmp_path, config=CONFIG, logger=logger, desc="toy", progress=False)
    runner.run(_trials(2), lambda t: {"status": "found", "time_s": 0.5, "valid": True})
    assert logger.logged == [
        (0, {"trial/trial": 0.0, "trial/time_s": 0.5}),
        (1, {"trial/trial": 1.0, "trial/time_s": 0.5}),
    ]
    assert json.loads((tmp_path / "trials.config.json").read_text())["method"] == {"budget": 5}
