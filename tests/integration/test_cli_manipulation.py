"""CLI runs of the manipulation jobs: plan files that validate, benchmark tables, task files, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import run_contactplan

from contactplan.plans import check_manipulation_plan, load_plan

pytestmark = pytest.mark.slow


def test_default_run_writes_a_plan_that_validates(tmp_path: Path):
    run = run_contactplan(run_dir=tmp_path / "r")
    assert run.metrics["plan/found"] == 1.0 and run.metrics["plan/valid"] == 1.0
    plan = load_plan(tmp_path / "r" / "plans" / "task_000.json")
    assert check_manipulation_plan(plan, force_tol=0.005, torque_tol=5e-4) == []
    assert (tmp_path / "r" / "plots" / "task_000.png").stat().st_size > 10_000
    assert (tmp_path / "r" / "plots" / "task_000_frames.png").stat().st_size > 10_000
    assert "| found | True |" in run.stdout  # the summary table: found and valid


def test_another_seed_plans_another_task(tmp_path: Path):
    a = run_contactplan("seed=1", "job.plot=false", run_dir=tmp_path / "a")
    b = run_contactplan("seed=2", "job.plot=false", run_dir=tmp_path / "b")
    pa, pb = (load_plan(p / "plans" / "task_000.json") for p in (tmp_path / "a", tmp_path / "b"))
    assert pa["task"]["initial_pose"] != pb["task"]["initial_pose"]
    assert a.metrics["plan/found"] == b.metrics["plan/found"] == 1.0


def test_benchmark_writes_tables_and_metrics(tmp_path: Path):
    run = run_contactplan(
        "+experiment=manip_primitives", "trials=2", "job.progress=false", run_dir=tmp_path / "r"
    )
    for prim in ("S", "L", "R", "SC", "P"):
        assert run.metrics[f"{prim}/success_rate"] == 1.0
        assert run.metrics[f"{prim}/force_err_mean_N"] <= 0.005
        assert run.metrics[f"{prim}/torque_err_mean_Nm"] <= 5e-4
        for trial in (0, 1):
            plan = load_plan(tmp_path / "r" / "plans" / prim / f"trial_{trial:03d}.json")
            assert check_manipulation_plan(plan, force_tol=0.005, torque_tol=5e-4) == []
    summary = (tmp_path / "r" / "summary.md").read_text()
    assert "force_err_mean_mps2" in summary and summary.count("\n") == 7
    assert (tmp_path / "r" / "summary.csv").exists() and (tmp_path / "r" / "trials.csv").exists()


def test_task_file_plans_every_task(tmp_path: Path):
    tasks = [
        {"key_poses": [[0, 0, 0.05, 0, 0, 0, 1], [0, 0.06, 0.05, 0, 0, 0, 1]], "contact_duration": 1},
        {
            "key_poses": [[0.01, 0, 0.05, 0, 0, 0, 1], [0.01, 0, 0.05, 0, 0, 0.3826834, 0.9238795]],
            "contact_duration": 1,
        },
    ]
    path = tmp_path / "tasks.json"
    path.write_text(json.dumps(tasks))
    run = run_contactplan(f"task_file={path}", "job.plot=false", run_dir=tmp_path / "r")
    assert run.metrics["plan/tasks"] == 2.0 and run.metrics["plan/found"] == 1.0
    plans = [load_plan(tmp_path / "r" / "plans" / f"task_{i:03d}.json") for i in range(2)]
    assert [p["task"]["primitives"] for p in plans] == [["S"], ["R"]]
    assert plans[0]["task"]["seed"] is None


def test_a_task_without_a_plan_is_a_result(tmp_path: Path):
    run = run_contactplan(
        "problem.primitives=[L]",
        "problem.mu=0.05",
        "method.searcher.budget=3",
        "job.plot=false",
        run_dir=tmp_path / "r",
    )
    assert run.metrics["plan/found"] == 0.0
    assert "no_plan" in (tmp_path / "r" / "plan_summary.md").read_text()


@pytest.mark.parametrize(
    "overrides, key",
    [
        (["problem.primitives=[X]"], "problem.primitives"),
        (["problem.mass=-1"], "problem.mass"),
        (["problem.contact_duration=3", "problem.horizon=29"], "problem.horizon"),
        (["method.searcher.budget=0"], "method.searcher.budget"),
        (["+experiment=manip_primitives", "job.tasks=[[S],[Q]]"], "job.tasks"),
    ],
)
def test_bad_input_is_refused_at_start_naming_the_key(tmp_path: Path, overrides, key):
    run = run_contactplan(*overrides, run_dir=tmp_path / "r", check=False)
    assert run.returncode != 0
    assert key in run.stderr, run.stderr
    assert not (tmp_path / "r" / "metrics.json").exists()


def test_a_task_file_that_does_not_parse_names_the_file(tmp_path: Path):
    path = tmp_path / "broken.json"
    path.write_text("[{not json")
    run = run_contactplan(f"task_file={path}", run_dir=tmp_path / "r", check=False)
    assert run.returncode != 0 and "broken.json" in run.stderr


def test_sequence_stats_measures_random_sequences(tmp_path: Path):
    run = run_contactplan(
        "job=sequence_stats", "trials=1", "job.sequences=5", "job.tasks=[[S]]", run_dir=tmp_path / "r"
    )
    assert 0.0 <= run.metrics["S/feasible_fraction"] <= 1.0
    assert run.metrics["S/ms_per_iteration"] > 0
    assert (tmp_path / "r" / "sequence_stats.md").exists()
