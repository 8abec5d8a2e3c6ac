"""Collection of cube search data from the CLI: shards per task, a rerun resumes, sharded multiruns with the
joblib and submitit (local executor) launchers write one dataset."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import run_contactplan

pytestmark = pytest.mark.slow

TINY = ["+experiment=manip_collect", "method.searcher.budget=8", "job.progress=false"]


def _manifest(root: Path) -> list[str]:
    from contactplan.learning.shards import dataset_manifest

    return [entry["name"] for entry in dataset_manifest(root)]


def test_collect_writes_a_shard_per_task_and_a_rerun_resumes(tmp_path: Path):
    data = tmp_path / "data"
    # SC+SC: a group the experiment's job.group_trials does not name, so trials decides for both groups
    args = [*TINY, "trials=2", "job.tasks=[[S],[SC,SC]]", f"job.dataset_dir={data}"]
    run = run_contactplan(*args, run_dir=tmp_path / "r")
    assert run.metrics["collect/tasks_run"] == 4.0 and run.metrics["collect/samples"] > 0
    assert _manifest(data) == sorted(["S_t00000", "S_t00001", "SC-SC_t00000", "SC-SC_t00001"])
    from contactplan.learning.shards import ShardDataset

    dataset = ShardDataset(data)
    assert len(dataset) == run.metrics["collect/samples"]
    sample = dataset[0]
    assert sample["policy"].shape == (31,) and abs(float(sample["policy"].sum()) - 1.0) < 1e-5
    assert not sample["policy"][~sample["legal"]].any()  # visits only on legal modes
    assert set(dataset.arrays("feasible").tolist()) <= {-1, 0, 1}
    # the plan target: the next modes of the feasible checked plans, where some plan below was feasible
    feasible, plans = dataset.arrays("feasible"), dataset.arrays("policy_plans")
    legal = dataset.arrays("legal")
    np.testing.assert_allclose(plans[feasible == 1].sum(1), 1.0, atol=1e-5)
    assert not plans[feasible != 1].any() and not plans[~legal].any()
    checked, below = dataset.arrays("checked"), dataset.arrays("feasible_below")
    assert ((checked > 0) == (feasible >= 0)).all() and ((below > 0) == (feasible == 1)).all()
    root = int(np.flatnonzero(dataset.arrays("n_modes") == 0)[0])  # the root's prefix is in every check
    assert checked[root] == len(ShardDataset(data / "checks", shards=[dataset.locate(root)[0] + "_checks"]))
    checks = ShardDataset(data / "checks", shards=["S_t00000_checks"])
    assert 1 <= len(checks) <= 8
    # a second run into another run directory finds every shard and adds nothing
    again = run_contactplan(*args, run_dir=tmp_path / "r2")
    assert again.metrics["collect/tasks_run"] == 0.0
    rows = [json.loads(line) for line in (tmp_path / "r2" / "trials.jsonl").read_text().splitlines()]
    assert {r["status"] for r in rows} == {"exists"}
    # killed between its two writes: the checks shard is there, the samples shard not; the rerun redoes it
    for suffix in (".npz", ".json"):
        (data / f"S_t00001{suffix}").unlink()
    third = run_contactplan(*args, run_dir=tmp_path / "r3")
    assert third.metrics["collect/tasks_run"] == 1.0 and "S_t00001" in _manifest(data)


@pytest.mark.parametrize("launcher", ["joblib", "submitit_local"])
def test_a_sharded_multirun_writes_one_dataset(tmp_path: Path, launcher: str):
    data = tmp_path / "data"
    args = [
        "--multirun",  # before every override; logger=none given, so that the runner adds nothing before it
        "logger=none",
        *TINY,
        "trials=2",
        "job.tasks=[[S]]",
        f"job.dataset_dir={data}",
        f"hydra/launcher={launcher}",
        "job.shard=0,1",
        "job.n_shards=2",
        f"hydra.sweep.dir={tmp_path / 'sweep'}",
    ]
    if launcher == "submitit_local":
        args += ["hydra.launcher.timeout_min=10", "hydra.launcher.cpus_per_task=1"]
    else:
        args += ["hydra.launcher.n_jobs=2"]
    run_contactplan(*args, run_dir=tmp_path / "unused")
    assert _manifest(data) == ["S_t00000", "S_t00001"]
