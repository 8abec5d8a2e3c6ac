"""The training objective of the cube feasibility classifier: class-balanced BCE on the labelled rows."""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from contactplan.learning.objective import SupervisedObjective

__all__ = ["FeasibilityObjective"]


class FeasibilityObjective(SupervisedObjective):
    """Trains a classifier (output ``feasible_logit``) on the feasibility labels of search samples.

    loss = BCE-with-logits over the labelled rows (``feasible`` 0 / 1; unlabelled -1 rows are ignored),
    positives weighted by ``pos_weight`` (negatives / positives of the training split: class-balanced).
    Logs ``<stage>/loss`` per epoch, and ``<stage>/accuracy``, ``<stage>/balanced_accuracy`` (mean of the
    true-positive and true-negative rates, from the epoch's counts at threshold 0.5), stage train / val.

    Args:
        model: the nn.Module (``MODELS.build`` of ``feasibility``).
        pos_weight: the weight of the positive class in the BCE.
        lr: Adam's learning rate.
        weight_decay: Adam's L2 weight decay.
    """

    def __init__(
        self, model: nn.Module, *, pos_weight: float = 1.0, lr: float = 1e-3, weight_decay: float = 0.0
    ) -> None:
        if not pos_weight > 0:
            raise ValueError(f"pos_weight must be > 0, got {pos_weight!r}")
        super().__init__(model, lr=lr, weight_decay=weight_decay, pos_weight=float(pos_weight))
        self.register_buffer("pos_weight", torch.tensor(float(pos_weight)), persistent=False)
        self._counts: dict[str, Tensor] = {}

    def _step(self, batch: dict[str, Tensor], stage: str) -> Tensor:
        logits = self.model(batch)["feasible_logit"]
        labels = batch["feasible"]
        rows = labels >= 0
        n = int(rows.sum())
        if n == 0:  # no labelled row: nothing to learn from this batch
            return 0.0 * logits.sum()
        y = labels[rows].float()
        loss = F.binary_cross_entropy_with_logits(logits[rows], y, pos_weight=self.pos_weight)
        self.log(f"{stage}/loss", loss, on_step=False, on_epoch=True, batch_size=n, prog_bar=True)
        predicted = logits[rows].detach() > 0
        truth = y > 0.5
        counts = torch.stack(
            [(predicted & truth).sum(), truth.sum(), (~predicted & ~truth).sum(), (~truth).sum()]
        ).double()
        self._counts[stage] = self._counts.get(stage, torch.zeros(4, dtype=torch.float64)) + counts.cpu()
        return loss

    def _epoch_end(self, stage: str) -> None:
        counts = self._counts.pop(stage, None)
        if counts is None:
            return
        tp, pos, tn, neg = counts.tolist()
        rates = [r for r in (tp / pos if pos else None, tn / neg if neg else None) if r is not None]
        self.log(f"{stage}/accuracy", (tp + tn) / (pos + neg))
        self.log(f"{stage}/balanced_accuracy", sum(rates) / len(rates))

    def on_train_epoch_end(self) -> None:
        self._epoch_end("train")

    def on_validation_epoch_end(self) -> None:
        self._epoch_end("val")

    def on_train_epoch_start(self) -> None:
        self._counts.pop("train", None)

    def on_validation_epoch_start(self) -> None:
        self._counts.pop("val", None)
