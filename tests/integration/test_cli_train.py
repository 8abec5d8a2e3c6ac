"""Training from the CLI: job=train on a tiny dataset writes its metrics, a contactplan checkpoint that
reloads without Hydra, Lightning's CSV curves and curves.png; logger=wandb adds an offline wandb run."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
import torch
from conftest import run_contactplan
from cube_samples import write_synthetic

pytestmark = pytest.mark.slow

SMOKE = ["job.max_steps=8", "job.batch_size=16", "job.limit_val_batches=1", "job.progress=false"]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_synthetic(tmp_path_factory.mktemp("data"), tasks=6, rows=30)


def test_train_policy_value_writes_metrics_a_checkpoint_and_curves(tmp_path: Path, dataset: Path):
    from contactplan.learning.checkpoint import load_checkpoint

    run = run_contactplan("job=train", f"job.dataset_dir={dataset}", *SMOKE, run_dir=tmp_path / "r")
    m = run.metrics
    assert m["train/steps"] == 8.0 and m["train/epochs"] >= 2 and m["model/parameters"] == 42784.0
    for key in ("val/loss", "val/policy_kl", "val/value_mse", "val/top1", "train/loss"):
        assert key in m and m[key] == m[key], key  # present and not NaN
    model, meta = load_checkpoint(tmp_path / "r" / "checkpoints" / "policy_value.pt")
    assert meta["loss"] == "policy_value" and meta["subset"] == "feasible"
    assert len(meta["val_tasks"]) == 1 and len(meta["train_tasks"]) == 5
    assert m["val/loss"] == pytest.approx(meta["metrics"]["val/loss"])
    batch = model.example_batch(3)
    assert model(batch)["policy_logits"].shape == (3, 31)
    with open(tmp_path / "r" / "lightning" / "metrics.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    columns = list(rows[0])
    assert "val/loss" in columns and "train/loss" in columns
    epochs = [int(row["epoch"]) for row in rows if row["val/loss"]]
    assert epochs == sorted(set(epochs))  # one validation per epoch (the best model's check is not logged)
    assert (tmp_path / "r" / "curves.png").stat().st_size > 1000


def test_train_the_classifier_by_experiment_with_a_wandb_run(tmp_path: Path, dataset: Path):
    from contactplan.learning.checkpoint import load_checkpoint

    run = run_contactplan(
        "+experiment=manip_train_feasibility",
        f"job.dataset_dir={dataset}",
        *SMOKE,
        "logger=wandb",
        run_dir=tmp_path / "r",
    )
    m = run.metrics
    assert 0.0 <= m["val/balanced_accuracy"] <= 1.0 and "val/accuracy" in m
    model, meta = load_checkpoint(tmp_path / "r" / "checkpoints" / "feasibility.pt")
    assert meta["loss"] == "feasibility" and meta["pos_weight"] > 0
    assert model(model.example_batch(2))["feasible_logit"].shape == (2,)
    assert list((tmp_path / "r" / "wandb").glob("offline-run-*/run-*.wandb"))
    assert (tmp_path / "r" / "curves.png").exists()


def test_train_refuses_a_bad_key_and_a_missing_dataset(tmp_path: Path):
    bad = run_contactplan("job=train", "job.loss=mse", run_dir=tmp_path / "a", check=False)
    assert bad.returncode == 1 and "job.loss must be one of" in bad.stderr
    missing = run_contactplan(
        "job=train", f"job.dataset_dir={tmp_path / 'none'}", run_dir=tmp_path / "b", check=False
    )
    assert missing.returncode != 0 and "does not exist" in missing.stderr


def test_a_multirun_over_learning_rates(tmp_path: Path, dataset: Path):
    sweep = tmp_path / "sweep"
    run_contactplan(
        "--multirun",
        "logger=none",
        "job=train",
        f"job.dataset_dir={dataset}",
        *SMOKE,
        "job.lr=0.001,0.01",
        f"hydra.sweep.dir={sweep}",
        run_dir=tmp_path / "unused",
    )
    checkpoints = sorted(sweep.glob("*/checkpoints/policy_value.pt"))
    assert len(checkpoints) == 2
    assert not torch.equal(
        *(torch.load(p, weights_only=True)["state_dict"]["value_head.bias"] for p in checkpoints)
    )


def test_a_model_whose_goal_width_is_not_the_datasets_is_refused_with_its_key(tmp_path: Path, dataset: Path):
    run = run_contactplan(
        "job=train",
        f"job.dataset_dir={dataset}",
        "job.model.goal_dim=6",
        *SMOKE,
        run_dir=tmp_path / "r",
        check=False,
    )
    assert run.returncode != 0
    assert "job.model.goal_dim = 6 but the goals of" in run.stderr and "18 wide" in run.stderr
