"""Training the locomotion policies from the CLI: each stones_train_* experiment on a tiny synthetic dataset
writes its metrics and a contactplan checkpoint that reloads without Hydra and samples."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from conftest import run_contactplan
from stones_samples import write_stones

pytestmark = pytest.mark.slow

SMOKE = ["job.max_epochs=1", "job.batch_size=32", "job.progress=false", "logger=none"]
# experiment, model, its loss, tiny overrides, validation metrics
CASES = [
    ("stones_train_mlp", "mlp", "stance_regression", ["job.model.widths=[16,16]"], ["val/error_mm"]),
    ("stones_train_pointer_net", "pointer_net", "pointer", [], ["val/accuracy", "val/pointer_accuracy"]),
    (
        "stones_train_diffusion",
        "unet1d",
        "diffusion",
        ["job.model.widths=[16,32]", "job.model.n_groups=4", "job.warmup_steps=2"],
        [],
    ),
]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_stones(tmp_path_factory.mktemp("stones"), maps=4, samples=30)


@pytest.mark.parametrize(("experiment", "model_name", "loss", "tiny", "metrics"), CASES)
def test_each_stones_experiment_writes_a_checkpoint_that_reloads(
    tmp_path: Path, dataset: Path, experiment: str, model_name: str, loss: str, tiny: list, metrics: list
):
    from contactplan.learning.checkpoint import load_checkpoint

    run = run_contactplan(
        f"+experiment={experiment}", f"job.dataset_dir={dataset}", *SMOKE, *tiny, run_dir=tmp_path / "r"
    )
    m = run.metrics
    assert m["train/epochs"] == 1.0 and m["train/samples"] + m["val/samples"] == 120.0
    for key in ("val/loss", "train/loss", *metrics):
        assert key in m and m[key] == m[key], key  # present and not NaN
    model, meta = load_checkpoint(tmp_path / "r" / "checkpoints" / f"{model_name}.pt")
    assert meta["loss"] == loss and meta["split_by"] == "map" and meta["n_stones"] == 81
    assert m["val/loss"] == pytest.approx(meta["metrics"]["val/loss"])
    assert m["model/parameters"] == sum(p.numel() for p in model.parameters())
    if loss == "diffusion":  # the normalisation box comes from the training targets, with the margin
        low, high = meta["target_range"]
        assert list(model.config.target_low) == pytest.approx(low) and meta["ema"] is True
        assert all(hi - lo > 0.04 for lo, hi in zip(low, high, strict=True))
    batch = model.example_batch(2, generator=torch.Generator().manual_seed(0))
    out = model.sample(batch, generator=torch.Generator().manual_seed(0))
    assert out["targets"].shape == (2, 8, 3) and torch.isfinite(out["targets"]).all()
