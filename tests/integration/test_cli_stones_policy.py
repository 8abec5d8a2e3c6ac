"""Locomotion learning from the command line: demonstrations, a trained policy, and an experiment whose plan
files pass the independent plan check."""

from __future__ import annotations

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
