"""Locomotion learning from the command line: demonstrations, a trained policy, and an experiment whose plan
files pass the independent plan check."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import run_contactplan

from contactplan.learning.shards import ShardDataset
from contactplan.plans import check_stepping_stones_plan, load_plan
from contactplan.problems.stepping_stones.terrain import load_terrain

pytestmark = [pytest.mark.sim, pytest.mark.slow]

STRAIGHT_THEN_LEFT = "[[[1,0],[1,0],[0,1],[0,1]]]"


def test_demonstrations_train_a_policy_that_walks_the_plan(tmp_path: Path) -> None:
    data = tmp_path / "multimod"
    run_contactplan(
        "+experiment=stones_collect_multimod",
        "job.n_repeats=3",
        f"job.multimod_plans={STRAIGHT_THEN_LEFT}",
        f"job.dataset_dir={data}",
        "job.progress=false",
        run_dir=tmp_path / "collect",
    )
    samples = ShardDataset(data)
    # 3 perturbed runs of the plan (2 in-place start stances, 4 jumps): a sample before each of 5 jumps
    assert len(samples) == 15
    row = samples[0]
    assert row["stones"].shape == (81, 3) and row["stone_mask"].all() and row["target"].shape == (8, 3)
    (meta,) = [json.loads(p.read_text())["meta"] for p in data.glob("*.json")]
    terrain = load_terrain(data / meta["terrain_file"])
    assert list(terrain.goal) == meta["plans"][0][-1]
    # the perturbations differ between the runs
    starts = np.stack([samples[i]["state"] for i in range(len(samples)) if int(samples[i]["jump"]) == 0])
    assert len(starts) == 3 and np.ptp(starts[:, 12:], axis=0).max() > 1e-3

    policy = tmp_path / "mlp.pt"
    run_contactplan(
        "+experiment=stones_train_mlp",
        f"job.dataset_dir={data}",
        "job.max_epochs=400",
        "job.patience=null",
        f"job.export={policy}",
        "job.progress=false",
        run_dir=tmp_path / "train",
    )
    run = run_contactplan(
        "+experiment=stones_multimod",
        f"job.policies.MLP={policy}",
        "job.policies.Pointer-Net=null",
        "job.policies.Diffusion=null",
        "job.policies.Diffusion-local=null",
        f"job.multimod_plans={STRAIGHT_THEN_LEFT}",
        "job.runs=1",
        run_dir=tmp_path / "eval",
    )
    summary = (run.run_dir / "multimod.csv").read_text().splitlines()
    assert summary[0].startswith("policy,runs,success")
    assert summary[1].startswith("MLP,1,1,1,0,1,"), summary  # it walks the demonstrated plan
    plan_file = run.run_dir / "plans" / "MLP" / "run_00.json"
    plan = load_plan(plan_file)
    assert check_stepping_stones_plan(plan, dynamics_tol=1e-3) == []
    assert plan["execution"]["success"] and plan["reported"]["planner"].startswith("policy MLP")
    assert (run.run_dir / "multimod_paths.png").stat().st_size > 0


def test_multigoal_demonstrations_start_at_first_map(tmp_path: Path) -> None:
    """``job.first_map`` adds maps to a dataset: a run of maps 7 and 8 works on those maps (the names and
    the terrains of map 7 and 8 of the seed), not on maps 0 and 1."""
    run = run_contactplan(
        "+experiment=stones_collect_multigoal",
        "job.first_map=7",
        "job.n_maps=2",
        "job.n_goals=1",
        "job.n_paths=1",
        "job.n_repeats=1",
        "method.searcher.budget=3",
        f"job.dataset_dir={tmp_path / 'd'}",
        "job.progress=false",
        run_dir=tmp_path / "collect",
    )
    rows = [json.loads(line) for line in (run.run_dir / "trials.jsonl").read_text().splitlines()]
    assert sorted(r["map"] for r in rows) == [7, 8]
    assert {p.stem for p in (tmp_path / "d").glob("*.npz")} <= {"map007_goal0", "map008_goal0"}


def test_recovery_demonstrations_step_around_the_stones_that_vanish(tmp_path: Path) -> None:
    """A recovery run (map 5 of the training seed, its first goal): stones of the plan vanish before every
    jump; each sample masks the stones gone by then and its targets stand on none of them."""
    data = tmp_path / "recovery"
    run_contactplan(
        "+experiment=stones_collect_recovery",
        "job.first_map=5",
        "job.n_maps=1",
        "job.n_goals=1",
        "job.n_repeats=2",
        f"job.dataset_dir={data}",
        "job.progress=false",
        run_dir=tmp_path / "collect",
    )
    (meta,) = [json.loads(p.read_text())["meta"] for p in data.glob("*.json")]
    assert meta["dataset"] == "recovery" and len(meta["executions"]) == 2
    samples = ShardDataset(data)
    assert len(samples) == sum(e["samples"] for e in meta["executions"]) > 0
    removed_in_plan = {i for e in meta["executions"] for take in e["removed"] for i in take}
    assert removed_in_plan and removed_in_plan <= {i for stance in meta["plans"][0] for i in stance}
    for i in range(len(samples)):
        row = samples[i]
        run = meta["executions"][int(row["repeat"])]
        assert run["success"]
        gone = [s for take in run["removed"][: int(row["jump"]) + 1] for s in take]
        assert not row["stone_mask"][gone].any()
        assert not set(gone) & set(row["target_index"].tolist())


def test_recovery_demonstrations_reveal_two_stances(tmp_path: Path) -> None:
    run = run_contactplan(
        "+experiment=stones_collect_recovery",
        "job.reveal=all",
        f"job.dataset_dir={tmp_path / 'd'}",
        run_dir=tmp_path / "run",
        check=False,
    )
    assert run.returncode != 0 and "job.reveal" in run.stderr


def test_demonstrations_need_the_physics_checker(tmp_path: Path) -> None:
    run = run_contactplan(
        "+experiment=stones_collect_multimod",
        "checker=centroidal",
        f"job.dataset_dir={tmp_path / 'd'}",
        run_dir=tmp_path / "run",
        check=False,
    )
    assert run.returncode != 0
    assert "checker" in run.stderr and "checker=physics" in run.stderr


def test_dynamic_env_runs_mcts_searching_again_as_stones_vanish(tmp_path: Path) -> None:
    """The dynamic environment with the shipped diffusion policy and MCTS's own row: every trial loses
    stones before its jumps and either reaches the goal or says why it stopped (a search that found no
    plan names the stance); a run at the goal writes a plan file, which passes the plan check where the
    run counts as a success."""
    run = run_contactplan(
        "+experiment=stones_dynamic_env",
        "job.mcts_replan=true",
        "job.policies.Diffusion-local=null",
        "job.dynamic_maps=1",
        "job.dynamic_trials=2",
        "job.progress=false",
        run_dir=tmp_path / "dyn",
    )
    summary = (run.run_dir / "dynamic_env.csv").read_text().splitlines()
    assert summary[0].startswith("policy,goals,trials,success_rate,removed_per_trial")
    assert summary[1].startswith("Diffusion,1,2,") and summary[2].startswith("MCTS (re-plan),1,2,")
    with (run.run_dir / "runs.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and any(row["plan_file"] for row in rows)
    for row in rows:
        assert int(row["removed"]) >= 2  # before the first jump
        if row["policy"] == "MCTS (re-plan)":
            assert int(row["searches"]) >= 1  # the first removal hits the plan
        assert row["success"] == "True" or row["reason"], row
        # a run at the goal writes its plan file, on the map as it began; a success is a valid one
        if row["plan_file"]:
            plan = load_plan(row["plan_file"])
            assert plan["jumps"][-1] == plan["goal"] and len(plan["reported"]["removed_before_calls"]) >= 1
            assert (check_stepping_stones_plan(plan, dynamics_tol=1e-3) == []) == (row["success"] == "True")
        else:
            assert row["success"] == "False"


def test_static_env_without_its_training_data_names_the_key_before_searching(tmp_path: Path) -> None:
    run = run_contactplan(
        "+experiment=stones_static_env",
        f"job.train_dataset={tmp_path / 'missing'}",
        run_dir=tmp_path / "run",
        check=False,
    )
    assert run.returncode != 0 and "job.train_dataset" in run.stderr and "job.train_replays=0" in run.stderr
    assert "dynamic check" not in run.stdout + run.stderr  # no MCTS search ran first
