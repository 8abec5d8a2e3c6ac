"""The locomotion learning stack: the stones data module (split by map or run, stones reshuffled per batch
with the targets' indices remapped, target range) and the three objectives (the loss falls on a learnable
synthetic dataset, metrics logged)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from stones_samples import write_stones

from contactplan import plugins

plugins.load_all()


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_stones(tmp_path_factory.mktemp("stones"), maps=5, samples=40)


def _module(root: Path, **kwargs):
    from contactplan.learning.stones_datamodule import StonesDataModule

    data = StonesDataModule(root, **kwargs)
    data.setup("fit")
    return data


def _points_at_targets(batch: dict[str, torch.Tensor]) -> bool:
    picked = batch["stones"].gather(1, batch["target_index"].unsqueeze(-1).expand(-1, -1, 3))
    return torch.equal(picked, batch["target"]) and bool(
        batch["stone_mask"].gather(1, batch["target_index"]).all()
    )


def test_the_split_is_by_map_and_reproducible(dataset: Path):
    from contactplan.learning.shards import ShardDataset

    a = _module(dataset, val_fraction=0.4, seed=3)
    b = _module(dataset, val_fraction=0.4, seed=3)
    assert a.split_by == "map" and len(a.val_groups) == 2 and len(a.train_groups) == 3
    assert (a.train_groups, a.val_groups) == (b.train_groups, b.val_groups)
    assert not set(a.train_groups) & set(a.val_groups)
    ds = ShardDataset(dataset)
    val_maps = {int(g.removeprefix("map")) for g in a.val_groups}
    in_val = np.isin(ds.arrays("map"), list(val_maps))
    assert len(a.val_set) == int(in_val.sum()) and len(a.train_set) == int((~in_val).sum())
    assert torch.equal(a.val_set.tensors["target"], torch.from_numpy(ds.arrays("target")[in_val]))
    low, high = a.target_range()
    train_targets = ds.arrays("target")[~in_val].reshape(-1, 3)
    np.testing.assert_allclose(low, train_targets.min(0), rtol=0, atol=1e-6)
    np.testing.assert_allclose(high, train_targets.max(0), rtol=0, atol=1e-6)


def test_datasets_of_one_collection_seed_are_read_as_one_and_split_by_map(tmp_path: Path):
    """E.g. the multigoal and the recovery demonstrations of the same maps: every sample of both is used,
    and a map's samples fall into the same split whichever dataset holds them."""
    first = write_stones(tmp_path / "a", maps=5, samples=40, seed=0, collection_seed=7)
    second = write_stones(tmp_path / "b", maps=4, samples=10, seed=1, collection_seed=7)
    alone = _module(first, val_fraction=0.4, seed=3)
    both = _module(first, extra_roots=[second], val_fraction=0.4, seed=3)
    assert len(both.train_set) + len(both.val_set) == 5 * 40 + 4 * 10
    assert (both.train_groups, both.val_groups) == (alone.train_groups, alone.val_groups)
    val_maps = [int(g.removeprefix("map")) for g in both.val_groups]
    n_val = 40 * len(val_maps) + 10 * sum(m < 4 for m in val_maps)
    assert len(both.val_set) == n_val
    # the extra dataset's training samples three times over, validation unchanged
    tripled = _module(first, extra_roots=[second], extra_repeats=3, val_fraction=0.4, seed=3)
    n_extra_train = 10 * sum(m < 4 for m in range(5) if f"map{m}" in both.train_groups)
    assert len(tripled.train_set) == len(both.train_set) + 2 * n_extra_train
    assert len(tripled.val_set) == len(both.val_set)
    other = write_stones(tmp_path / "c", maps=2, samples=10, collection_seed=8)
    with pytest.raises(ValueError, match="different collection seeds"):
        _module(first, extra_roots=[other])


def test_training_batches_reshuffle_the_stones_and_keep_the_targets(dataset: Path):
    data = _module(dataset, batch_size=16, seed=1)
    first = list(data.train_dataloader())
    second = list(data.train_dataloader())  # the next epoch
    assert sum(len(batch["target"]) for batch in first) == len(data.train_set)
    for batch in first + second:
        assert batch["stone_mask"].dtype == torch.bool and batch["target_index"].dtype == torch.long
        assert _points_at_targets(batch)
    # each batch its own order of the stones, each epoch new orders; rows in a random order too
    assert not torch.equal(first[0]["stones"][:, :5], first[1]["stones"][:, :5])
    assert not torch.equal(first[0]["target_index"], second[0]["target_index"])
    # the same seed gives the same batches
    again = list(_module(dataset, batch_size=16, seed=1).train_dataloader())
    assert all(torch.equal(x["stones"], y["stones"]) for x, y in zip(first, again, strict=True))
    # validation: a fixed order, the same every epoch
    val = [list(data.val_dataloader()) for _ in range(2)]
    assert all(torch.equal(x["stones"], y["stones"]) for x, y in zip(*val, strict=True))
    assert all(_points_at_targets(batch) for batch in val[0])
    plain = _module(dataset, batch_size=16, seed=1, shuffle_stones=False)
    batch = next(iter(plain.val_dataloader()))
    assert torch.equal(batch["stones"], plain.val_set.tensors["stones"][:16])


def test_stone_dropout_masks_only_the_stones_the_demonstration_does_not_need(dataset: Path):
    from contactplan.learning.stones_datamodule import KEEP_RADIUS

    data = _module(dataset, batch_size=64, seed=2, stone_dropout=0.5)
    dropped = kept_free = 0
    for batch in data.train_dataloader():
        mask = batch["stone_mask"]  # the data's mask with the dropout applied
        assert _points_at_targets(batch)  # the target stones stay available
        anchors = torch.cat([batch["state"][:, :12].reshape(-1, 4, 3), batch["goal"].reshape(-1, 4, 3)], 1)
        near = torch.cdist(batch["stones"], anchors).min(-1).values < KEEP_RADIUS
        assert batch["stone_mask"][near].all()  # the feet's and the goal's stones (never masked in the data)
        free = ~near
        free.scatter_(1, batch["target_index"], False)
        dropped += int((~mask & free).sum())
        kept_free += int((mask & free).sum())
    # about half the free stones of the data (a few masked in the data already) are dropped
    assert 0.4 < dropped / (dropped + kept_free) < 0.65
    # validation batches are never augmented
    val = next(iter(data.val_dataloader()))
    plain = next(iter(_module(dataset, batch_size=64, seed=2).val_dataloader()))
    assert torch.equal(val["stone_mask"], plain["stone_mask"])
    with pytest.raises(ValueError, match="stone_dropout"):
        _module(dataset, stone_dropout=1.0)


def test_a_dataset_of_one_map_is_split_by_run(tmp_path: Path):
    data = _module(write_stones(tmp_path, maps=1, samples=40), val_fraction=0.25)
    assert data.split_by == "run" and len(data.train_groups) == 6 and len(data.val_groups) == 2
    assert len(data.val_set) == 10 and len(data.train_set) == 30


def _objective(kind: str, data):
    from contactplan.learning.diffusion_objective import DiffusionObjective
    from contactplan.learning.pointer_objective import PointerObjective
    from contactplan.learning.stance_regression_objective import StanceRegressionObjective
    from contactplan.registry import MODELS

    torch.manual_seed(0)
    if kind == "stance_regression":
        return StanceRegressionObjective(MODELS.get("mlp")(), lr=3e-3)
    if kind == "pointer":
        return PointerObjective(MODELS.get("pointer_net")(), lr=1e-2)
    low, high = data.target_range()
    model = MODELS.get("unet1d")(widths=[16, 32], n_groups=4, target_low=low, target_high=high)
    return DiffusionObjective(model, lr=3e-3, warmup_steps=5, total_steps=60, ema_decay=0.9)


def _loss(kind: str, objective, data) -> float:
    """The objective's loss over the whole training set (stones in their stored order), eval mode; the
    diffusion ε-MSE at fixed noise and timesteps."""
    objective.eval()
    batch = data.train_set.tensors
    with torch.no_grad():
        if kind == "diffusion":
            return objective.epsilon_loss(objective.model, batch, torch.Generator().manual_seed(0)).item()
        out = objective(batch)
        if kind == "pointer":
            logits = out["logits"]
            return torch.nn.functional.cross_entropy(
                logits.flatten(0, 1), batch["target_index"].flatten()
            ).item()
        return torch.nn.functional.mse_loss(out["targets"], batch["target"]).item()


@pytest.mark.parametrize("kind", ["stance_regression", "pointer", "diffusion"])
def test_each_objective_lowers_its_loss_and_logs_its_metrics(kind: str, dataset: Path, tmp_path: Path):
    import lightning.pytorch as pl
    from lightning.pytorch.loggers import CSVLogger

    pl.seed_everything(0, verbose=False)
    data = _module(dataset, batch_size=32)
    objective = _objective(kind, data)
    before = _loss(kind, objective, data)
    trainer = pl.Trainer(
        accelerator="cpu",
        max_steps=60,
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
    objective.train()
    trainer.fit(objective, datamodule=data)
    after = _loss(kind, objective, data)
    assert np.isfinite(before) and after < 0.7 * before, (before, after)
    (val,) = trainer.validate(objective, datamodule=data, verbose=False)
    keys = {
        "stance_regression": ["val/loss", "val/error_mm"],
        "pointer": [
            "val/loss",
            "val/accuracy",
            "val/pointer_accuracy",
            *(f"val/accuracy_{i}" for i in range(8)),
        ],
        "diffusion": ["val/loss"],
    }[kind]
    for key in keys:
        assert np.isfinite(val[key]), (key, val)
    if kind == "pointer":
        assert 0.0 <= val["val/accuracy"] <= val["val/pointer_accuracy"] <= 1.0
    if kind == "diffusion":  # validation runs the EMA weights at fixed noise: the same value twice
        (again,) = trainer.validate(objective, datamodule=data, verbose=False)
        assert again["val/loss"] == val["val/loss"]
        ema = objective.ema_model
        assert any(
            not torch.equal(p, q) for p, q in zip(ema.parameters(), objective.model.parameters(), strict=True)
        )


def test_the_train_job_config_gives_each_model_its_loss():
    from contactplan.config import ConfigError, make_config
    from contactplan.jobs.train import TrainJobConfig

    for name, loss in (("mlp", "stance_regression"), ("pointer_net", "pointer"), ("unet1d", "diffusion")):
        assert make_config(TrainJobConfig, {"model": {"name": name}}, path="job").loss == loss
    with pytest.raises(ConfigError, match="job.ema_decay"):
        make_config(TrainJobConfig, {"model": {"name": "unet1d"}, "ema_decay": 1.0}, path="job")
    with pytest.raises(ConfigError, match="job.model.widths"):
        make_config(TrainJobConfig, {"model": {"name": "unet1d", "widths": [12, 24]}}, path="job")
