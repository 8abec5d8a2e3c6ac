"""The learning stack of the cube search: the data module (split by task, subsets), the two objectives
(smoke runs with max_steps, a loss that decreases), the contactplan checkpoint (round trip, damage)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from cube_samples import SEGMENTS, write_synthetic


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_synthetic(tmp_path_factory.mktemp("data"))


def _module(root: Path, **kwargs):
    from contactplan.learning.datamodule import CubeSearchDataModule

    data = CubeSearchDataModule(root, **kwargs)
    data.setup("fit")
    return data


def _shard_of(root: Path):
    from contactplan.learning.shards import ShardDataset

    ds = ShardDataset(root)
    return ds, [ds.locate(i)[0] for i in range(len(ds))]


def test_the_split_is_by_task_and_reproducible(dataset: Path):
    a = _module(dataset, val_fraction=0.3, seed=3)
    b = _module(dataset, val_fraction=0.3, seed=3)
    c = _module(dataset, val_fraction=0.3, seed=4)
    assert (a.train_tasks, a.val_tasks) == (b.train_tasks, b.val_tasks)
    assert len(a.val_tasks) == 3 and len(a.train_tasks) == 7
    assert not set(a.train_tasks) & set(a.val_tasks)
    assert (a.train_tasks, a.val_tasks) != (c.train_tasks, c.val_tasks)
    # every row of a validation task is in the validation set, none in training
    ds, shard = _shard_of(dataset)
    val_rows = [i for i, s in enumerate(shard) if s in a.val_tasks]
    assert len(a.val_set) == len(val_rows) and len(a.train_set) == len(ds) - len(val_rows)
    expected = torch.from_numpy(ds.arrays("value")[val_rows])
    assert torch.equal(a.val_set.tensors["value"], expected)
    # the same seed gives the same order of training batches
    first = [batch["value"] for batch in a.train_dataloader()]
    again = [batch["value"] for batch in b.train_dataloader()]
    assert all(torch.equal(x, y) for x, y in zip(first, again, strict=True))
    assert not torch.equal(torch.cat(first), a.train_set.tensors["value"])  # shuffled


def test_batches_have_the_model_dtypes(dataset: Path):
    data = _module(dataset, batch_size=16)
    batch = next(iter(data.train_dataloader()))
    assert batch["mode_ids"].dtype == torch.long and batch["mode_ids"].shape == (16, SEGMENTS)
    assert batch["n_modes"].dtype == torch.long and batch["legal"].dtype == torch.bool
    assert batch["pose"].dtype == torch.float32 and batch["progress"].shape == (16,)
    assert "modes" not in batch
    lengths = [len(b["value"]) for b in data.val_dataloader()]
    assert sum(lengths) == len(data.val_set) and max(lengths) <= 16


def test_the_feasible_subset_keeps_labelled_feasible_rows_with_a_legal_mode(dataset: Path):
    from contactplan.jobs.train import SUBSETS as JOB_SUBSETS
    from contactplan.learning.datamodule import SUBSETS

    assert JOB_SUBSETS == SUBSETS
    full = _module(dataset, subset="all", seed=1)
    feasible = _module(dataset, subset="feasible", seed=1)
    labelled = _module(dataset, subset="labelled", seed=1)
    for split in ("train_set", "val_set"):
        rows = getattr(feasible, split).tensors
        assert (rows["feasible"] == 1).all() and rows["legal"].any(-1).all()
        every = getattr(full, split).tensors
        wanted = (every["feasible"] == 1) & every["legal"].any(-1)
        assert len(rows["value"]) == int(wanted.sum()) > 0
        assert (getattr(labelled, split).tensors["feasible"] >= 0).all()
    assert (full.train_set.tensors["feasible"] == -1).any()  # the classifier's subset keeps them
    neg, pos = full.class_counts()
    assert full.pos_weight() == pytest.approx(neg / pos)


def test_a_split_with_too_few_tasks_is_refused(tmp_path: Path):
    from contactplan.learning.datamodule import split_tasks

    write_synthetic(tmp_path, tasks=1)
    with pytest.raises(ValueError, match="at least 2 shards"):
        _module(tmp_path)
    with pytest.raises(ValueError, match="val_fraction"):
        split_tasks(["a", "b"], 1.0, 0)


def _build(name: str, **params):
    from contactplan.registry import MODELS

    small = {"rnn_hidden": 16, "mlp_widths": [16], "trunk_widths": [32], "embed_dim": 8}
    return MODELS.get(name)(**{**small, **params})


def _objective(kind: str, data):
    from contactplan.learning.feasibility_objective import FeasibilityObjective
    from contactplan.learning.policy_value_objective import PolicyValueObjective

    if kind == "policy_value":
        return PolicyValueObjective(_build("policy_value"), lr=3e-3)
    return FeasibilityObjective(_build("feasibility"), pos_weight=data.pos_weight(), lr=3e-3)


def _trainer(tmp_path: Path, max_steps: int):
    import lightning.pytorch as pl
    from lightning.pytorch.loggers import CSVLogger

    return pl.Trainer(
        accelerator="cpu",
        max_steps=max_steps,
        max_epochs=1000,
        limit_val_batches=1,
        deterministic=True,
        enable_progress_bar=False,
        enable_model_summary=False,
        num_sanity_val_steps=0,
        logger=CSVLogger(tmp_path, name="csv", version=""),
        enable_checkpointing=False,
        log_every_n_steps=1,
    )


def _dataset_loss(objective, data) -> float:
    """The objective's mean loss over the whole training set, in eval mode; for the policy-value objective
    less the targets' entropy (KL instead of cross-entropy: 0 at a perfect fit)."""
    from contactplan.learning.policy_value_objective import policy_value_terms

    objective.eval()
    batch = data.train_set.tensors
    with torch.no_grad():
        out = objective(batch)
        if "feasible_logit" in out:
            rows = batch["feasible"] >= 0
            return torch.nn.functional.binary_cross_entropy_with_logits(
                out["feasible_logit"][rows], batch["feasible"][rows].float(), pos_weight=objective.pos_weight
            ).item()
        terms = policy_value_terms(out, batch)
        return (terms["policy_kl"] + objective.value_weight * terms["value_mse"]).item()


@pytest.mark.parametrize("kind", ["policy_value", "feasibility"])
def test_each_objective_fits_a_few_steps_and_logs_finite_metrics(kind: str, dataset: Path, tmp_path: Path):
    import lightning.pytorch as pl

    pl.seed_everything(0, verbose=False)
    data = _module(dataset, subset="feasible" if kind == "policy_value" else "all", batch_size=32)
    objective = _objective(kind, data)
    trainer = _trainer(tmp_path, max_steps=3)
    trainer.fit(objective, datamodule=data)
    assert trainer.global_step == 3
    (val,) = trainer.validate(objective, datamodule=data, verbose=False)
    keys = {
        "policy_value": ["val/loss", "val/policy_kl", "val/value_mse", "val/top1"],
        "feasibility": ["val/loss", "val/accuracy", "val/balanced_accuracy"],
    }[kind]
    for key in keys:
        assert np.isfinite(val[key]), (key, val)
    if kind == "feasibility":
        assert 0.0 <= val["val/balanced_accuracy"] <= 1.0
    assert (tmp_path / "csv" / "metrics.csv").exists()


@pytest.mark.parametrize("kind", ["policy_value", "feasibility"])
def test_the_loss_decreases_on_a_fixed_tiny_dataset(kind: str, dataset: Path, tmp_path: Path):
    import lightning.pytorch as pl

    pl.seed_everything(0, verbose=False)
    data = _module(dataset, subset="feasible" if kind == "policy_value" else "all", batch_size=32)
    objective = _objective(kind, data)
    before = _dataset_loss(objective, data)
    objective.train()
    _trainer(tmp_path, max_steps=50).fit(objective, datamodule=data)
    after = _dataset_loss(objective, data)
    assert np.isfinite(before) and np.isfinite(after)
    assert after < 0.8 * before, (before, after)


def test_the_policy_loss_drops_terminal_rows():
    from contactplan.learning.policy_value_objective import policy_value_terms

    legal = torch.tensor([[True, True, False], [False, False, False]])
    logits = torch.tensor([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]).masked_fill(~legal, float("-inf"))
    out = {"policy_logits": logits, "value": torch.zeros(2)}
    batch = {
        "legal": legal,
        "policy": torch.tensor([[0.5, 0.5, 0.0], [0.0, 0.0, 0.0]]),
        "value": torch.ones(2),
    }
    terms = policy_value_terms(out, batch)
    assert terms["policy_ce"].item() == pytest.approx(np.log(2.0))
    assert terms["policy_kl"].item() == pytest.approx(0.0, abs=1e-6)
    assert terms["value_mse"].item() == pytest.approx(1.0)
    assert int(terms["policy_rows"]) == 1


@pytest.mark.parametrize("name", ["policy_value", "feasibility"])
def test_a_checkpoint_round_trip_gives_equal_outputs(name: str, tmp_path: Path):
    from contactplan.learning.checkpoint import load_checkpoint, model_config_of, save_checkpoint

    torch.manual_seed(0)
    model = _build(name, rnn="lstm").eval()
    path = save_checkpoint(
        tmp_path / "checkpoints" / f"{name}.pt",
        model_name=name,
        model_config=model_config_of(model),
        model=model,
        meta={"epochs": 3},
    )
    assert [p.name for p in path.parent.iterdir()] == [f"{name}.pt"]  # no temporary file left
    loaded, meta = load_checkpoint(path)
    assert meta == {"epochs": 3} and type(loaded) is type(model) and not loaded.training
    batch = model.example_batch(6, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        expected, got = model(batch), loaded(batch)
    for key in expected:
        assert torch.equal(expected[key], got[key]), key


def test_a_damaged_or_foreign_checkpoint_is_refused_naming_the_path(tmp_path: Path):
    from contactplan.learning.checkpoint import (
        CheckpointError,
        load_checkpoint,
        model_config_of,
        save_checkpoint,
    )

    model = _build("policy_value")
    path = save_checkpoint(
        tmp_path / "m.pt", model_name="policy_value", model_config=model_config_of(model), model=model
    )
    damaged = tmp_path / "damaged.pt"
    damaged.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(CheckpointError, match=str(damaged)):
        load_checkpoint(damaged)
    foreign = tmp_path / "foreign.pt"
    torch.save({"state_dict": model.state_dict()}, foreign)
    with pytest.raises(CheckpointError, match=f"{foreign}.*format"):
        load_checkpoint(foreign)
    wrong = tmp_path / "wrong.pt"
    payload = torch.load(path, weights_only=True)
    payload["config"]["rnn_hidden"] = 8  # the weights no longer fit
    torch.save(payload, wrong)
    with pytest.raises(CheckpointError, match=f"{wrong}.*does not rebuild"):
        load_checkpoint(wrong)
    with pytest.raises(CheckpointError, match="does not exist"):
        load_checkpoint(tmp_path / "missing.pt")


def test_the_train_job_config_checks_its_keys():
    from contactplan.config import ConfigError, make_config
    from contactplan.jobs.train import TrainJobConfig

    node = {"name": "train", "model": {"name": "feasibility"}}
    assert make_config(TrainJobConfig, node, path="job").loss == "feasibility"
    with pytest.raises(ConfigError, match="job.model must be a model node"):
        make_config(TrainJobConfig, {"name": "train"}, path="job")
    with pytest.raises(ConfigError, match="job.model.rnn_hidden"):
        make_config(TrainJobConfig, {**node, "model": {"name": "feasibility", "rnn_hidden": 0}}, path="job")
    with pytest.raises(ConfigError, match="job.loss must be one of"):
        make_config(TrainJobConfig, {**node, "loss": "mse"}, path="job")
    with pytest.raises(ConfigError, match="job.val_fraction"):
        make_config(TrainJobConfig, {**node, "val_fraction": 0.0}, path="job")
    with pytest.raises(ConfigError, match="job.patience"):
        make_config(TrainJobConfig, {**node, "patience": 0}, path="job")
    with pytest.raises(ConfigError, match="job.limit_val_batches"):
        make_config(TrainJobConfig, {**node, "limit_val_batches": 1.5}, path="job")
