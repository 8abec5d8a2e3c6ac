"""A stepping-stone map is solved only when its plan also passes the independent plan check; else rejected."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

import contactplan.jobs.locomotion as locomotion
import contactplan.jobs.stones_benchmark as stones_benchmark
import contactplan.jobs.stones_plan as stones_plan
from contactplan.checkers.centroidal import CentroidalCheck
from contactplan.jobs.locomotion import LocomotionComponents, plan_stones_task
from contactplan.loggers.none import NullLogger
from contactplan.problems.stepping_stones.problem import SteppingStonesProblem
from contactplan.robots.solo12 import Solo12
from contactplan.searchers.mcts import MCTS
from contactplan.solvers.centroidal_admm import CentroidalADMM

BROKEN = "stance 2, foot FL: [step length] moves 0.400 m in xy (> 0.35 m)"


@pytest.fixture(scope="module")
def comp() -> LocomotionComponents:
    """The stones_plan components with the offline centroidal check (no physics), built without Hydra."""
    robot = Solo12()
    checker = CentroidalCheck(robot=robot)
    return LocomotionComponents(
        robot=robot,
        simulator=None,
        checker=checker,
        problem=SteppingStonesProblem(robot=robot, checker=checker),
        searcher=MCTS(
            budget=50, rollout_depth=1, unvisited="greedy", backup="mean", exploration=0.5, time_limit_s=60.0
        ),
        solver=CentroidalADMM(),
        planner="mcts+centroidal_admm",
        simulator_name=None,
    )


@pytest.fixture
def broken_rule(monkeypatch: pytest.MonkeyPatch) -> None:
    """The independent plan check reports one broken rule for every plan."""
    monkeypatch.setattr(locomotion, "check_stepping_stones_plan", lambda plan, **_: [BROKEN])


def _built(monkeypatch: pytest.MonkeyPatch, module, comp: LocomotionComponents) -> None:
    monkeypatch.setattr(module, "build_locomotion", lambda cfg, overrides=None: comp)


def _task(comp: LocomotionComponents, seed: int = 3):
    return comp.problem.sample_task(np.random.default_rng(seed), seed=seed)


def test_a_found_plan_that_passes_the_check_is_a_success(comp: LocomotionComponents) -> None:
    row, plan = plan_stones_task(_task(comp), comp, np.random.default_rng(0))
    assert row["found"] and row["valid"] and row["success"]
    assert row["exec_success"] is None  # the centroidal check executes nothing
    assert plan["jumps"][-1] == plan["goal"]


def test_a_found_plan_that_breaks_a_rule_is_no_success(comp: LocomotionComponents, broken_rule) -> None:
    row, plan = plan_stones_task(_task(comp), comp, np.random.default_rng(0))
    assert row["found"]  # the search's own verdict
    assert not row["valid"] and not row["success"]
    assert BROKEN in row["violations"] and plan  # the plan is still returned, to be filed as rejected
    assert row["reason"] == f"plan format: {BROKEN}"  # the rule it fails by, not the search's "found"


def test_no_plan_is_no_success(comp: LocomotionComponents) -> None:
    task = _task(comp)
    task.max_jumps = 1  # the goal is 2-3 jumps away: never reached
    row, plan = plan_stones_task(task, comp, np.random.default_rng(0))
    assert plan == {} and row["success"] is False and row["found"] is False


def test_the_benchmark_does_not_count_a_rejected_plan(
    comp: LocomotionComponents, broken_rule, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    _built(monkeypatch, stones_benchmark, comp)
    cfg = OmegaConf.create({"seed": 0, "trials": 1, "job": {"settings": {"alpha0": {}}}})
    metrics = stones_benchmark.stones_benchmark_job(
        cfg, run_dir=tmp_path, logger=NullLogger(run_dir=tmp_path, config={})
    )
    assert metrics["alpha0/success_rate"] == 0.0
    assert (tmp_path / "rejected" / "alpha0" / "trial_000.json").is_file()
    assert not (tmp_path / "plans").exists()
    (row,) = [json.loads(line) for line in (tmp_path / "trials.jsonl").read_text().splitlines()]
    assert row["found"] is True and row["valid"] is False and row["success"] is False
    assert row["plan_file"] == str(Path("rejected") / "alpha0" / "trial_000.json")
    assert "success" in (tmp_path / "trials.md").read_text()


def test_stones_plan_reports_no_success_and_files_the_plan_as_rejected(
    comp: LocomotionComponents, broken_rule, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    _built(monkeypatch, stones_plan, comp)
    cfg = OmegaConf.create({"seed": 3, "task_file": None, "job": {"frames": False, "frame_every_s": 0.25}})
    metrics = stones_plan.stones_plan_job(
        cfg, run_dir=tmp_path, logger=NullLogger(run_dir=tmp_path, config={})
    )
    assert metrics["plan/found"] == 1.0 and metrics["plan/valid"] == 0.0
    assert (tmp_path / "rejected" / "plan.json").is_file()
    assert not (tmp_path / "plans" / "plan.json").exists()
    assert metrics["plan/success"] == 0.0
