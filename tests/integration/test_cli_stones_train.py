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


def test_an_interrupted_training_resumes_to_the_uninterrupted_model(tmp_path: Path, dataset: Path):
    """A run stopped by SIGTERM after its first epoch, rerun into its directory, goes on from its last
    checkpoint and ends with the weights and curves of a run that was never stopped; a rerun there with
    another training config is refused, naming the key."""
    import csv
    import os
    import signal
    import subprocess
    import sys
    import time

    from conftest import REPO

    from contactplan.learning.checkpoint import load_checkpoint

    overrides = [
        "+experiment=stones_train_diffusion",
        f"job.dataset_dir={dataset}",
        "job.max_epochs=4",
        "job.batch_size=4",
        "job.progress=false",
        "logger=none",
        "job.model.widths=[16,32]",
        "job.model.n_groups=4",
        "job.warmup_steps=2",
    ]
    whole = run_contactplan(*overrides, run_dir=tmp_path / "whole")
    stopped = tmp_path / "stopped"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "WANDB_MODE": "offline"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "contactplan", f"hydra.run.dir={stopped}", *overrides],
        cwd=REPO,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    last = stopped / "lightning" / "checkpoints" / "last.ckpt"
    while not last.exists() and proc.poll() is None:
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)  # Lightning stops at the next batch
    assert proc.wait(timeout=300) != 0, "the run ended before it was stopped: make its epochs longer"
    assert not (stopped / "checkpoints" / "unet1d.pt").exists()

    refused = run_contactplan(*overrides, "job.lr=0.01", run_dir=stopped, check=False)
    assert refused.returncode != 0 and "job.lr" in refused.stderr + refused.stdout

    resumed = run_contactplan(*overrides, run_dir=stopped)
    assert "resuming" in resumed.stderr + resumed.stdout
    assert resumed.metrics["train/epochs"] == whole.metrics["train/epochs"] == 4.0
    a, _ = load_checkpoint(tmp_path / "whole" / "checkpoints" / "unet1d.pt")
    b, _ = load_checkpoint(stopped / "checkpoints" / "unet1d.pt")
    for (name, x), (_, y) in zip(a.state_dict().items(), b.state_dict().items(), strict=True):
        assert torch.equal(x, y), name

    def val_losses(run: Path) -> list[tuple[str, str]]:
        with open(run / "lightning" / "metrics.csv", newline="") as fh:
            return [(r["epoch"], r["val/loss"]) for r in csv.DictReader(fh) if r.get("val/loss")]

    assert val_losses(stopped) == val_losses(tmp_path / "whole")
    assert [e for e, _ in val_losses(stopped)] == ["0", "1", "2", "3"]
