"""CLI runs of the stepping-stone jobs with the offline centroidal check: plan files, map files, bad input."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import run_contactplan

from contactplan.plans import check_stepping_stones_plan, load_plan
from contactplan.problems.stepping_stones.terrain import generate_terrain, save_terrain

pytestmark = pytest.mark.slow

CENTROIDAL = ("+experiment=stones_plan", "checker=centroidal", "job.frames=false")


def test_stones_plan_writes_a_plan_that_validates(tmp_path: Path):
    run = run_contactplan(*CENTROIDAL, "seed=3", run_dir=tmp_path / "r")
    m = run.metrics
    assert m["plan/found"] == 1.0 and m["plan/valid"] == 1.0 and m["plan/dynamic_checks"] >= 1
    assert m["plan/success"] == 1.0 and not (tmp_path / "r" / "rejected").exists()
    assert np.isnan(m["exec/success"])  # no physics check, no execution to report
    plan = load_plan(tmp_path / "r" / "plans" / "plan.json")
    assert check_stepping_stones_plan(plan, dynamics_tol=1e-3) == []
    assert plan["terrain"]["seed"] == 3 and plan["jumps"][0] == plan["jumps"][1] == plan["start"]
    assert plan["jumps"][-1] == plan["goal"]
    assert plan["reported"]["dynamic_checks"] == m["plan/dynamic_checks"]
    assert (tmp_path / "r" / "terrain.png").stat().st_size > 10_000
    # the search says where it stands: one log line per dynamic check
    assert "dynamic check 1: " in (tmp_path / "r" / "contactplan.log").read_text()


def test_a_map_file_is_planned_on_and_a_damaged_one_is_refused(tmp_path: Path):
    terrain = generate_terrain(rng=np.random.default_rng(5), seed=None, n_removed=4)
    save_terrain(terrain, tmp_path / "map.json")
    run = run_contactplan(*CENTROIDAL, f"task_file={tmp_path / 'map.json'}", run_dir=tmp_path / "ok")
    plan = load_plan(tmp_path / "ok" / "plans" / "plan.json")
    assert plan["terrain"]["removed"] == [int(r) for r in terrain.removed]
    assert plan["goal"] == list(terrain.goal) and run.metrics["plan/found"] == 1.0

    data = json.loads((tmp_path / "map.json").read_text())
    del data["terrain"]["radius"]
    (tmp_path / "bad.json").write_text(json.dumps(data))
    bad = run_contactplan(
        *CENTROIDAL, f"task_file={tmp_path / 'bad.json'}", run_dir=tmp_path / "bad", check=False
    )
    assert bad.returncode == 1 and "radius" in bad.stderr and "bad.json" in bad.stderr


def test_an_unreachable_goal_is_reported_unreachable(tmp_path: Path):
    # A whole row of stones removed between the start (front feet on row 5) and a goal two rows ahead:
    # no foot reaches across 0.38 m, so no plan exists.
    terrain = generate_terrain(rng=np.random.default_rng(0), n_removed=0)
    gap = [6 * 9 + j for j in range(9)]
    goal = tuple(s + 18 for s in terrain.start)
    terrain = dataclasses.replace(terrain, removed=np.array(gap), goal=goal, n_removed=len(gap))
    save_terrain(terrain, tmp_path / "gap.json")
    run = run_contactplan(
        *CENTROIDAL,
        f"task_file={tmp_path / 'gap.json'}",
        "method.searcher.time_limit_s=5",
        "problem.max_jumps=4",
        run_dir=tmp_path / "r",
    )
    assert run.metrics["plan/found"] == 0.0 and run.metrics["plan/dynamic_checks"] == 0.0
    assert not (tmp_path / "r" / "plans" / "plan.json").exists()
    # reported at once, with the reason (the stance graph), before any search
    table = (tmp_path / "r" / "plan.md").read_text()
    assert "unreachable" in table and "foot FL cannot reach its goal stone" in table
    assert run.metrics["plan/unreachable"] == 1.0


def test_stones_benchmark_writes_tables_per_setting(tmp_path: Path):
    run = run_contactplan(
        "+experiment=stones_benchmark", "checker=centroidal", "trials=2", run_dir=tmp_path / "r"
    )
    for setting in ("alpha0", "randomised"):
        assert run.metrics[f"{setting}/success_rate"] == 1.0
        assert run.metrics[f"{setting}/maps"] == 2.0
        for t in range(2):
            plan = load_plan(tmp_path / "r" / "plans" / setting / f"trial_{t:03d}.json")
            assert check_stepping_stones_plan(plan) == []
    rows = [json.loads(line) for line in (tmp_path / "r" / "trials.jsonl").read_text().splitlines()]
    assert len(rows) == 4 and len({r["seed"] for r in rows}) == 4
    assert all(r["success"] and r["plan_file"].startswith("plans") for r in rows)
    assert "success_rate" in (tmp_path / "r" / "summary.md").read_text()
    assert "mpc_ms_per_solve" in (tmp_path / "r" / "timing.md").read_text()
    assert "reach_s" in (tmp_path / "r" / "timing.md").read_text()
    assert "unreachable" in (tmp_path / "r" / "summary.md").read_text()
    assert "gate_agreement" in (tmp_path / "r" / "gate.md").read_text()  # no gate before this checker
    assert all(r["tree_s"] >= 0 and r["pruning_s"] > 0 for r in rows)


@pytest.mark.parametrize("simulator", ["pybullet", "mujoco"])
def test_stones_plan_finds_and_executes_a_plan_in_physics(tmp_path: Path, simulator: str):
    run = run_contactplan("+experiment=stones_plan", f"simulator={simulator}", run_dir=tmp_path / "r")
    m = run.metrics
    assert m["plan/found"] == 1.0 and m["exec/success"] == 1.0 and m["plan/valid"] == 1.0
    assert m["plan/success"] == 1.0
    assert 0 < m["exec/peak_torque_Nm"] <= 10.0  # within the robot's torque limit
    plan = load_plan(tmp_path / "r" / "plans" / "plan.json")
    assert check_stepping_stones_plan(plan) == []
    ex = plan["execution"]
    assert ex["simulator"] == simulator and ex["success"] and ex["final_feet_stones"] == plan["goal"]
    if (tmp_path / "r" / "frames.png").exists():  # offscreen rendering where the machine has it
        assert (tmp_path / "r" / "frames.gif").stat().st_size > 10_000
