"""Job ``train``: a cube model (policy-value network or feasibility classifier) on a search dataset, or a
locomotion policy (mlp, pointer_net, unet1d) on a stepping-stone dataset."""

from __future__ import annotations

import csv
import logging
import math
import signal
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from omegaconf import DictConfig

from contactplan.config import (
    ConfigError,
    at_least,
    check_component,
    counts,
    make_config,
    one_of,
    positive,
    require,
)
from contactplan.jobs.trials import NEUTRAL_KEYS, check_resume
from contactplan.registry import JOBS, MODELS

log = logging.getLogger(__name__)

LOSSES = ("policy_value", "feasibility", "stance_regression", "pointer", "diffusion")
#: The losses of the locomotion policies: they read a stepping-stone dataset (StonesDataModule).
STONES_LOSSES = ("stance_regression", "pointer", "diffusion")
#: The loss of each model when ``job.loss`` is not given.
MODEL_LOSS = {
    "policy_value": "policy_value",
    "feasibility": "feasibility",
    "mlp": "stance_regression",
    "pointer_net": "pointer",
    "unet1d": "diffusion",
}
#: The rows each loss trains on (SPEC: the classifier on all nodes, the network on positive nodes only).
LOSS_SUBSET = {"policy_value": "feasible", "feasibility": "all"}
#: ``contactplan.learning.datamodule.SUBSETS`` (not imported here: a config check imports no Lightning).
SUBSETS = ("all", "labelled", "feasible")
#: The run config a training run keeps (``train.config.json``) and a rerun into its directory must repeat to
#: resume from its last checkpoint; the keys that do not change the trained model may differ.
FINGERPRINT_FILE = "train.config.json"
RESUME_NEUTRAL_KEYS = (*NEUTRAL_KEYS, "job.export", "job.export_dtype")
#: ``contactplan.learning.datamodule.POLICY_FIELDS``.
POLICY_FIELDS = ("policy", "policy_plans")


@dataclass(frozen=True, kw_only=True)
class TrainJobConfig:
    """Job ``train``: the model of ``model`` (a model node with ``name:``) trained by the objective ``loss``
    on the shards of ``dataset_dir`` (``job=collect``'s output), split by task.

    ``loss``: ``policy_value`` (policy cross-entropy against ``policy_target`` + ``value_weight`` * value
    MSE, on the feasible rows) or
    ``feasibility`` (class-balanced BCE on the labelled rows), both on a cube dataset (Adam; SPEC's recipe:
    batch 128, 300 epochs); or, on a stepping-stone dataset split by map (StonesDataModule; the stones
    reshuffled every batch when ``shuffle_stones``), ``stance_regression`` (MSE of the 8 foot targets),
    ``pointer`` (cross-entropy of the 8 pointers) or ``diffusion`` (DDPM ε-MSE with an EMA of the weights,
    ``ema_decay``; a cosine learning rate after ``warmup_steps``; the EMA model is the checkpoint's; the
    model's ``target_low`` / ``target_high`` are set to the training targets' range ± ``target_margin``
    m), all with AdamW. None: the model's (``MODEL_LOSS``). ``max_steps`` -1: no step limit. ``patience``:
    early stopping on ``val/loss`` after that many epochs without improvement (None: train all
    ``max_epochs``). ``limit_val_batches``: Lightning's (a fraction or a number of batches). The best model
    by ``val/loss`` is written to ``checkpoints/<model>.pt``.
    """

    reads: ClassVar[tuple[str, ...]] = ()
    name: str = "train"
    model: Any = None  # the model node (name: and its parameters), built by MODELS with path job.model
    loss: str | None = None  # policy_value | feasibility | stance_regression | pointer | diffusion
    dataset_dir: str = "outputs/datasets/cube"
    # the stepping-stone losses: more datasets of the same collection seed trained on with dataset_dir (e.g.
    # the recovery demonstrations beside the multigoal ones); their maps are split with dataset_dir's
    extra_dataset_dirs: list[str] = field(default_factory=list)
    extra_dataset_repeats: int = 1  # each training sample of extra_dataset_dirs this many times per epoch
    subset: str | None = None  # all | labelled | feasible (None: the loss's: feasible / all)
    # the policy target (loss policy_value): policy_plans, the next modes of the feasible checked plans below
    # the state; policy, the normalised visit counts (SPEC, the paper's)
    policy_target: str = "policy_plans"
    val_fraction: float = 0.2  # of the tasks (shards), held out whole
    batch_size: int = 128
    max_epochs: int = 300
    max_steps: int = -1
    lr: float = 1e-3
    weight_decay: float = 0.0
    value_weight: float = 1.0
    limit_val_batches: Any = 1.0
    patience: int | None = None  # stop after this many epochs without a better val/loss (None: never)
    accelerator: str = "cpu"
    # also write the best model here (e.g. checkpoints/cube_policy_value.pt, the one the shipped methods
    # use); relative to the working directory; null: only <run_dir>/checkpoints/<model>.pt
    export: str | None = None
    # the float dtype of the exported tensors: float16 halves the file (the shipped unet1d: 5 MB), and the
    # model loads them back into float32
    export_dtype: str = "float32"
    num_workers: int = 0
    progress: bool = True
    objective: str | None = None  # the metric a sweep optimises (returned by the run)
    # the locomotion policies' losses (stance_regression, pointer, diffusion)
    shuffle_stones: bool = True  # a new random order of the stones in every training batch
    # the probability that a training batch masks each stone the demonstration does not need (not a target
    # stone, not under a foot, not a goal stone: learning/stones_datamodule.drop_stones); 0: none (the paper)
    stone_dropout: float = 0.0
    warmup_steps: int = 100  # diffusion: linear warm-up of the learning rate, then a cosine to 0
    ema_decay: float = 0.995  # diffusion: the EMA's beta
    target_margin: float = 0.02  # diffusion: m added on each side of the training targets' range

    def __post_init__(self) -> None:
        if not isinstance(self.model, Mapping) or "name" not in self.model:
            raise ConfigError("model", "must be a model node with name: (e.g. model@job.model=policy_value)")
        try:
            check_component(MODELS, self.model, path="model")
        except KeyError as err:
            raise ConfigError("model.name", str(err.args[0])) from None
        if self.loss is None:
            require(
                self.model["name"] in MODEL_LOSS,
                "loss",
                f"is not given and model {self.model['name']!r} has no default loss "
                f"({', '.join(MODEL_LOSS)} have); one of {', '.join(LOSSES)}",
            )
            object.__setattr__(self, "loss", MODEL_LOSS[self.model["name"]])
        one_of(self, "loss", LOSSES)
        if self.subset is not None:
            one_of(self, "subset", SUBSETS)
        one_of(self, "policy_target", POLICY_FIELDS)
        one_of(self, "export_dtype", ("float32", "float16", "bfloat16"))
        require(
            0.0 < self.val_fraction < 1.0, "val_fraction", f"must be in (0, 1), got {self.val_fraction!r}"
        )
        counts(self, "batch_size", "max_epochs", "extra_dataset_repeats")
        if self.patience is not None:
            counts(self, "patience")
        require(
            self.max_steps == -1 or self.max_steps >= 1,
            "max_steps",
            f"must be -1 or >= 1, got {self.max_steps!r}",
        )
        positive(self, "lr")
        require(
            0.0 <= self.stone_dropout < 1.0,
            "stone_dropout",
            f"must be in [0, 1), got {self.stone_dropout!r}",
        )
        at_least(self, 0, "weight_decay", "value_weight", "num_workers", "warmup_steps", "target_margin")
        require(0.0 < self.ema_decay < 1.0, "ema_decay", f"must be in (0, 1), got {self.ema_decay!r}")
        v = self.limit_val_batches
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0
        ok = ok and (isinstance(v, int) or v <= 1.0)
        require(
            ok, "limit_val_batches", f"must be a fraction in (0, 1] or a number of batches >= 1, got {v!r}"
        )
        require(bool(self.dataset_dir), "dataset_dir", "is empty: give the dataset folder")
        require(
            not self.extra_dataset_dirs or self.loss in STONES_LOSSES,
            "extra_dataset_dirs",
            f"is for the stepping-stone losses ({', '.join(STONES_LOSSES)}), not loss {self.loss!r}",
        )


def plot_curves(metrics_csv: Path, out: Path, *, best_epoch: int | None = None) -> Path | None:
    """A PNG of the epoch curves in Lightning's CSV log: one panel per metric, train and val lines, and a
    dotted line at ``best_epoch`` (the checkpoint's) when given."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not metrics_csv.exists():
        return None
    with open(metrics_csv, newline="") as fh:
        rows = list(csv.DictReader(fh))
    series: dict[str, dict[str, list[tuple[float, float]]]] = {}
    for row in rows:
        epoch = row.get("epoch")
        if epoch in (None, ""):
            continue
        for key, value in row.items():
            if "/" not in key or value in (None, ""):
                continue
            stage, metric = key.split("/", 1)
            if stage in ("train", "val"):
                series.setdefault(metric, {}).setdefault(stage, []).append((float(epoch), float(value)))
    if not series:
        return None
    names = sorted(series, key=lambda m: (m != "loss", m))
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 2.8), squeeze=False)
    for ax, metric in zip(axes[0], names, strict=True):
        for stage, points in sorted(series[metric].items()):
            last: dict[float, float] = dict(points)  # one point per epoch (a re-validation overwrites)
            xs = sorted(last)
            ax.plot(xs, [last[x] for x in xs], marker="." if len(xs) < 30 else None, label=stage)
        if best_epoch is not None and best_epoch >= 0:
            ax.axvline(best_epoch, color="grey", linestyle=":", linewidth=1)
        ax.set_title(metric)
        ax.set_xlabel("epoch")
        ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def _rows_through_epoch(metrics_csv: Path, epoch: int) -> list[dict[str, str]]:
    """The rows of Lightning's CSV log up to and including ``epoch`` (a resumed run redoes the later ones)."""
    if not metrics_csv.exists():
        return []
    with open(metrics_csv, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return [r for r in rows if r.get("epoch") not in (None, "") and int(r["epoch"]) <= epoch]


def _prepend_rows(metrics_csv: Path, earlier: list[dict[str, str]]) -> None:
    """Write ``earlier`` rows before those of ``metrics_csv`` (the union of both headers)."""
    rows = []
    if metrics_csv.exists():
        with open(metrics_csv, newline="") as fh:
            rows = list(csv.DictReader(fh))
    columns = sorted({key for row in earlier + rows for key in row})
    with open(metrics_csv, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns)
        writer.writeheader()
        writer.writerows(earlier + rows)


def _fit(
    cfg: DictConfig,
    job: TrainJobConfig,
    objective: Any,
    data: Any,
    *,
    run_dir: Path,
    logger: Any,
    n_train: int,
) -> tuple[dict[str, float], dict[str, float], tuple[int, int, int, float]]:
    """Fit ``objective`` on ``data``, reload the best weights by ``val/loss`` into it and validate them.

    A run directory that holds an interrupted fit (its ``lightning/checkpoints/last.ckpt``, written after
    every epoch) resumes from it when the run config is the first run's (``train.config.json``; else a
    ValueError names the keys that differ): the model, optimiser, schedule, EMA, best checkpoint, data
    order and random generators (:class:`~contactplan.learning.random_state.RandomState`) go on as the
    uninterrupted fit's, and its CSV log keeps the epochs before. SIGTERM stops a fit at a batch's end
    with exit status 143.

    Returns:
        The last epoch's ``train/...`` metrics, the best model's ``val/...`` metrics and (epochs, steps,
        best epoch, fit time in s).
    """
    import lightning.pytorch as pl
    import torch
    from lightning.pytorch.callbacks import EarlyStopping, ModelCheckpoint
    from lightning.pytorch.loggers import CSVLogger, WandbLogger
    from lightning.pytorch.utilities.exceptions import SIGTERMException

    from contactplan.learning.random_state import RandomState

    last = run_dir / "lightning" / "checkpoints" / "last.ckpt"
    check_resume(
        run_dir,
        cfg,
        fingerprint_file=FINGERPRINT_FILE,
        resuming=last.exists(),
        what="a training run",
        neutral=RESUME_NEUTRAL_KEYS,
    )
    earlier: list[dict[str, str]] = []
    if last.exists():  # an interrupted run: go on from its last epoch (Lightning restores the whole state)
        done = int(torch.load(last, map_location="cpu", weights_only=False)["epoch"])
        earlier = _rows_through_epoch(run_dir / "lightning" / "metrics.csv", done)
        log.info("train: resuming %s after epoch %d (of %d)", run_dir, done, job.max_epochs)
    loggers: list[Any] = [CSVLogger(save_dir=str(run_dir), name="lightning", version="")]
    if cfg.logger.name == "wandb":
        # the run's wandb run, when the logger has one, so that the curves and the final metrics are one run
        run = getattr(logger, "_run", None)
        loggers.append(
            WandbLogger(
                save_dir=str(run_dir), offline=True, project=cfg.logger.get("project"), experiment=run
            )
        )
    best = ModelCheckpoint(
        dirpath=run_dir / "lightning" / "checkpoints",
        monitor="val/loss",
        mode="min",
        filename="best-{epoch}",
        save_last=True,
        auto_insert_metric_name=False,
    )
    callbacks: list[Any] = [best, RandomState()]
    if job.patience is not None:
        # judged after each validation only (a run cut by max_steps mid-epoch has no val/loss at its end)
        callbacks.append(
            EarlyStopping(
                monitor="val/loss", mode="min", patience=job.patience, check_on_train_epoch_end=False
            )
        )
    steps_per_epoch = math.ceil(n_train / job.batch_size)
    trainer = pl.Trainer(
        accelerator=job.accelerator,
        devices=1,
        max_epochs=job.max_epochs,
        max_steps=job.max_steps,
        limit_val_batches=job.limit_val_batches,
        deterministic=True,
        enable_progress_bar=job.progress,
        enable_model_summary=False,
        num_sanity_val_steps=0,
        logger=loggers,
        callbacks=callbacks,
        log_every_n_steps=max(1, min(50, steps_per_epoch)),
        default_root_dir=str(run_dir),
    )
    start = time.perf_counter()
    try:
        trainer.fit(objective, datamodule=data, ckpt_path=str(last) if last.exists() else None)
    except SIGTERMException:  # Lightning stopped at a batch's end; its exception would exit with status 0
        log.error(
            "train: stopped by SIGTERM in epoch %d; rerun with hydra.run.dir=%s to resume from %s",
            trainer.current_epoch,
            run_dir,
            last if last.exists() else "its start (no epoch finished)",
        )
        raise SystemExit(128 + signal.SIGTERM) from None
    time_s = time.perf_counter() - start
    if earlier:  # Lightning's CSV logger starts a new file: the epochs before the resume go first
        _prepend_rows(run_dir / "lightning" / "metrics.csv", earlier)
    train_metrics = {k: float(v) for k, v in trainer.callback_metrics.items() if k.startswith("train/")}
    epochs, steps = trainer.current_epoch, trainer.global_step

    best_path = best.best_model_path
    if best_path:
        state = torch.load(best_path, map_location="cpu", weights_only=False)
        objective.load_state_dict(state["state_dict"])
        best_epoch = int(state.get("epoch", -1))
    else:  # no validation ran (cannot happen with a val split; kept for safety)
        best_epoch = -1
    # the best model's validation metrics, by a trainer with no logger (they are not a point of the curves)
    checker = pl.Trainer(
        accelerator=job.accelerator,
        devices=1,
        limit_val_batches=job.limit_val_batches,
        deterministic=True,
        enable_progress_bar=False,
        enable_model_summary=False,
        enable_checkpointing=False,
        logger=False,
    )
    (val_metrics,) = checker.validate(objective, datamodule=data, verbose=False)
    val_metrics = {k: float(v) for k, v in val_metrics.items() if k.startswith("val/")}
    return train_metrics, val_metrics, (epochs, steps, best_epoch, time_s)


def _write_model(
    job: TrainJobConfig,
    run_dir: Path,
    *,
    model_name: str,
    config: dict[str, Any],
    model: Any,
    meta: dict[str, Any],
    metrics: dict[str, float],
    counts: tuple[int, int, int, int, int, int],
    time_s: float,
) -> dict[str, float]:
    """The end of a training run: the model's checkpoint in the run (and at ``job.export``, in
    ``job.export_dtype``), ``curves.png``, the summary log line, and the run's metrics.

    Args:
        counts: epochs, steps, best epoch, train rows, validation rows, trainable parameters.
    """
    import torch

    from contactplan.learning.checkpoint import save_checkpoint

    epochs, steps, best_epoch, n_train, n_val, n_params = counts
    ckpt = save_checkpoint(
        run_dir / "checkpoints" / f"{model_name}.pt",
        model_name=model_name,
        model_config=config,
        model=model,
        meta=meta,
    )
    figure = plot_curves(run_dir / "lightning" / "metrics.csv", run_dir / "curves.png", best_epoch=best_epoch)
    if job.export:
        path = save_checkpoint(
            job.export,
            model_name=model_name,
            model_config=config,
            model=model,
            meta={**meta, "run_dir": str(run_dir), "export_dtype": job.export_dtype},
            dtype=getattr(torch, job.export_dtype),
        )
        log.info("train: exported the best model to %s", path)
    log.info(
        "train: %d epochs, %d steps in %.1f s; best epoch %d, val/loss %.4f; %s%s",
        epochs,
        steps,
        time_s,
        best_epoch,
        metrics.get("val/loss", float("nan")),
        ckpt,
        f", {figure}" if figure else "",
    )
    return {
        **metrics,
        "train/epochs": float(epochs),
        "train/steps": float(steps),
        "train/best_epoch": float(best_epoch),
        "train/samples": float(n_train),
        "val/samples": float(n_val),
        "train/time_s": time_s,
        "model/parameters": float(n_params),
    }


@JOBS.register("train", config=TrainJobConfig)
def train_job(cfg: DictConfig, *, run_dir: Path, logger: Any) -> dict[str, float]:
    """Train ``job.model`` with the objective ``job.loss`` on ``job.dataset_dir``.

    A rerun into the directory of an interrupted run (``hydra.run.dir=<it>``, the same config) resumes it
    from its last epoch (:func:`_fit`).
    Writes Lightning's CSV log (``lightning/metrics.csv``; also the run's wandb run when ``logger=wandb``),
    its checkpoints (``lightning/checkpoints/``), the best model by ``val/loss`` as a contactplan checkpoint
    ``checkpoints/<model>.pt`` (``contactplan.learning.checkpoint.load_checkpoint``; also to ``job.export``
    where given) and ``curves.png``.
    Metrics: the last epoch's ``train/...``; the best model's ``val/loss`` and ``val/...``; ``train/epochs``,
    ``train/steps``, ``train/samples``, ``val/samples``, ``train/time_s``, ``model/parameters``.
    """
    import lightning.pytorch as pl

    from contactplan.learning.checkpoint import model_config_of
    from contactplan.learning.datamodule import CubeSearchDataModule
    from contactplan.learning.feasibility_objective import FeasibilityObjective
    from contactplan.learning.policy_value_objective import PolicyValueObjective

    job = make_config(TrainJobConfig, cfg.job, path="job")
    seed = int(cfg.seed)
    pl.seed_everything(seed, workers=True, verbose=False)
    if job.loss in STONES_LOSSES:
        return _train_stones(cfg, job, seed=seed, run_dir=run_dir, logger=logger)
    subset = job.subset or LOSS_SUBSET[job.loss]
    data = CubeSearchDataModule(
        job.dataset_dir,
        subset=subset,
        val_fraction=job.val_fraction,
        batch_size=job.batch_size,
        num_workers=job.num_workers,
        seed=seed,
        policy_field=job.policy_target,
    )
    data.setup("fit")
    model = MODELS.build(job.model, path="job.model")
    model_name = str(job.model["name"])
    goal_width = int(data.train_set.tensors["goal"].shape[1])
    goal_dim = getattr(getattr(model, "config", None), "goal_dim", goal_width)
    if goal_dim != goal_width:
        raise ConfigError(
            "job.model.goal_dim",
            f"= {goal_dim} but the goals of {job.dataset_dir} are {goal_width} wide "
            f"(its encoding: {data.encoding}); set job.model.goal_dim={goal_width}",
        )
    if job.loss == "policy_value":
        objective: pl.LightningModule = PolicyValueObjective(
            model, lr=job.lr, weight_decay=job.weight_decay, value_weight=job.value_weight
        )
    else:
        objective = FeasibilityObjective(
            model, pos_weight=data.pos_weight(), lr=job.lr, weight_decay=job.weight_decay
        )
    n_params = sum(p.numel() for p in model.parameters() if p.requires_grad)
    log.info(
        "train %s (%d parameters, loss %s) on %s: %d train rows of %d tasks, %d val rows of %d tasks",
        model_name,
        n_params,
        job.loss,
        job.dataset_dir,
        len(data.train_set),
        len(data.train_tasks),
        len(data.val_set),
        len(data.val_tasks),
    )

    train_metrics, val_metrics, (epochs, steps, best_epoch, time_s) = _fit(
        cfg, job, objective, data, run_dir=run_dir, logger=logger, n_train=len(data.train_set)
    )

    meta = {
        "loss": job.loss,
        "dataset_dir": str(Path(job.dataset_dir).resolve()),
        "train_tasks": data.train_tasks,
        "val_tasks": data.val_tasks,
        "subset": subset,
        "policy_target": job.policy_target,
        "encoding": data.encoding,
        "seed": seed,
        "epochs": epochs,
        "steps": steps,
        "best_epoch": best_epoch,
        "metrics": {**train_metrics, **val_metrics},
    }
    if job.loss == "feasibility":
        meta["pos_weight"] = data.pos_weight()
    return _write_model(
        job,
        run_dir,
        model_name=model_name,
        config=model_config_of(model),
        model=model,
        meta=meta,
        metrics={**train_metrics, **val_metrics},
        counts=(epochs, steps, best_epoch, len(data.train_set), len(data.val_set), n_params),
        time_s=time_s,
    )


def _train_stones(
    cfg: DictConfig, job: TrainJobConfig, *, seed: int, run_dir: Path, logger: Any
) -> dict[str, float]:
    """``train_job`` for the locomotion policies (losses :data:`STONES_LOSSES`) on a stepping-stone
    dataset; the same outputs and metrics (``val/...`` of the loss's objective)."""
    import dataclasses

    from omegaconf import OmegaConf

    from contactplan.learning.checkpoint import model_config_of
    from contactplan.learning.stones_datamodule import StonesDataModule

    data = StonesDataModule(
        job.dataset_dir,
        extra_roots=job.extra_dataset_dirs,
        extra_repeats=job.extra_dataset_repeats,
        val_fraction=job.val_fraction,
        batch_size=job.batch_size,
        seed=seed,
        shuffle_stones=job.shuffle_stones,
        stone_dropout=job.stone_dropout,
    )
    data.setup("fit")
    node = job.model if isinstance(job.model, dict) else OmegaConf.to_container(job.model, resolve=True)
    node = dict(node)
    config_cls = MODELS.config_of(str(node["name"]))
    fields = {f.name for f in dataclasses.fields(config_cls)} if config_cls is not None else set()
    target_range = None
    if {"target_low", "target_high"} <= fields:
        # the normalisation box of the targets: the training split's range, widened by the margin
        low, high = data.target_range()
        target_range = (
            [round(v - job.target_margin, 6) for v in low],
            [round(v + job.target_margin, 6) for v in high],
        )
        node["target_low"], node["target_high"] = target_range
    model = MODELS.build(node, path="job.model")
    model_name = str(node["name"])
    n_stones = getattr(model.config, "n_stones", data.n_stones)
    if n_stones != data.n_stones:
        raise ConfigError(
            "job.model.n_stones",
            f"= {n_stones} but the samples of {job.dataset_dir} have {data.n_stones} stones; "
            f"set job.model.n_stones={data.n_stones}",
        )
    steps_per_epoch = math.ceil(len(data.train_set) / job.batch_size)
    total_steps = job.max_steps if job.max_steps > 0 else job.max_epochs * steps_per_epoch
    if job.loss == "stance_regression":
        from contactplan.learning.stance_regression_objective import StanceRegressionObjective

        objective: Any = StanceRegressionObjective(model, lr=job.lr, weight_decay=job.weight_decay)
    elif job.loss == "pointer":
        from contactplan.learning.pointer_objective import PointerObjective

        objective = PointerObjective(model, lr=job.lr, weight_decay=job.weight_decay)
    else:
        from contactplan.learning.diffusion_objective import DiffusionObjective

        objective = DiffusionObjective(
            model,
            lr=job.lr,
            weight_decay=job.weight_decay,
            warmup_steps=job.warmup_steps,
            total_steps=total_steps,
            ema_decay=job.ema_decay,
        )
    n_params = sum(p.numel() for p in model.parameters() if p.requires_grad)
    log.info(
        "train %s (%d parameters, loss %s) on %s: %d train / %d val samples, split by %s (%d / %d)",
        model_name,
        n_params,
        job.loss,
        " + ".join([job.dataset_dir, *job.extra_dataset_dirs]),
        len(data.train_set),
        len(data.val_set),
        data.split_by,
        len(data.train_groups),
        len(data.val_groups),
    )
    train_metrics, val_metrics, (epochs, steps, best_epoch, time_s) = _fit(
        cfg, job, objective, data, run_dir=run_dir, logger=logger, n_train=len(data.train_set)
    )
    # the diffusion objective's EMA weights are the policy (what its validation measured)
    exported = getattr(objective, "ema_model", model)
    meta = {
        "loss": job.loss,
        "dataset_dir": str(Path(job.dataset_dir).resolve()),
        "extra_dataset_dirs": [str(Path(d).resolve()) for d in job.extra_dataset_dirs],
        "extra_dataset_repeats": job.extra_dataset_repeats,
        "dataset_meta": data.meta,
        "split_by": data.split_by,
        "train_groups": data.train_groups,
        "val_groups": data.val_groups,
        "n_stones": data.n_stones,
        "shuffle_stones": job.shuffle_stones,
        "stone_dropout": job.stone_dropout,
        "target_range": target_range,
        "ema": exported is not model,
        "seed": seed,
        "epochs": epochs,
        "steps": steps,
        "best_epoch": best_epoch,
        "metrics": {**train_metrics, **val_metrics},
    }
    return _write_model(
        job,
        run_dir,
        model_name=model_name,
        config=model_config_of(model),
        model=exported,
        meta=meta,
        metrics={**train_metrics, **val_metrics},
        counts=(epochs, steps, best_epoch, len(data.train_set), len(data.val_set), n_params),
        time_s=time_s,
    )
