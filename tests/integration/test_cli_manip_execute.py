"""CLI runs of job manip_execute: a planned slide executed in both simulators and both modes, resumed, and
refused inputs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import run_contactplan

from contactplan.plans import check_plan, load_plan

pytestmark = pytest.mark.slow

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
SMALL = [
    "+experiment=manip_execute",
    "trials=1",
    "job.tasks=[[S]]",
    "job.progress=false",
    "job.execution.frame_size=[96,72]",
    "job.execution.frame_every_s=0.5",
]


def test_a_planned_slide_runs_in_both_simulators_and_both_modes(tmp_path: Path) -> None:
    run = run_contactplan(*SMALL, run_dir=tmp_path / "r")
    for mode in ("open_loop", "closed_loop"):
        assert f"{mode}/S/success_rate" in run.metrics
        for sim in ("pybullet", "mujoco"):
            assert run.metrics[f"{sim}/{mode}/S/plans"] == 1.0
            assert (tmp_path / "r" / "frames" / "S" / f"trial_000_{sim}_{mode}.gif").stat().st_size > 1000
    assert run.metrics["plan/S/found_rate"] == 1.0
    plan = load_plan(tmp_path / "r" / "plans" / "S" / "trial_000.json")
    runs = {(e["simulator"], e["mode"]) for e in plan["execution"]}
    assert runs == {(s, m) for s in ("pybullet", "mujoco") for m in ("open_loop", "closed_loop")}
    assert check_plan(plan) == []  # the execution list follows its rules (a success ends at the goal)
    table = (tmp_path / "r" / "execution.md").read_text()
    assert table.count("\n") == 2 + 4  # header, rule, one row per simulator and mode
    assert "pybullet closed_loop" in (tmp_path / "r" / "success.md").read_text()
    # a rerun into the same directory resumes: nothing is executed again
    again = run_contactplan(*SMALL, run_dir=tmp_path / "r")
    assert "4 of 4 trials are already in" in again.stderr + again.stdout
    assert again.metrics == run.metrics


def test_plan_files_of_the_wrong_format_or_with_forces_outside_the_cone_are_refused(tmp_path: Path) -> None:
    stones = FIXTURES / "stepping_stones_plan_forward.json"
    bad = run_contactplan(
        "+experiment=manip_execute", f"job.plan_files=[{stones}]", run_dir=tmp_path / "a", check=False
    )
    assert bad.returncode != 0 and "is not one of ['contactplan.manipulation_plan/1']" in bad.stderr
    plan = json.loads((FIXTURES / "manipulation_plan_slide.json").read_text())
    plan["contacts"][4][0]["force"] = [5.0, 0.0, 4.5]
    path = tmp_path / "cone.json"
    path.write_text(json.dumps(plan))
    run = run_contactplan(
        "+experiment=manip_execute",
        f"job.plan_files=[{path}]",
        "~job.simulators.mujoco",
        "job.progress=false",
        run_dir=tmp_path / "b",
    )
    rows = [json.loads(line) for line in (tmp_path / "b" / "trials.jsonl").read_text().splitlines()]
    assert {r["status"] for r in rows} == {"refused"}
    assert all("[coulomb cone]" in r["reason"] for r in rows)
    assert "pybullet/closed_loop/plan_files/success_rate" not in run.metrics
