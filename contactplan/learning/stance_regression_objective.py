"""The training objective of the MLP locomotion policy: MSE of the 8 predicted foot targets."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from contactplan.learning.objective import SupervisedObjective

__all__ = ["StanceRegressionObjective", "foot_error_mm"]


def foot_error_mm(predicted: Tensor, target: Tensor) -> Tensor:
    """Mean Euclidean distance (mm) between predicted and target feet, (B, 8, 3) each, in m."""
    return 1e3 * (predicted - target).norm(dim=-1).mean()


class StanceRegressionObjective(SupervisedObjective):
    """Trains a model with output ``targets`` (B, 8, 3) against the batch's ``target`` (B, 8, 3), m.

    loss = MSE over all coordinates (m²). Logs ``<stage>/loss`` and ``<stage>/error_mm`` (mean per-foot
    distance) per epoch, stage train / val. AdamW.

    Args:
        model: the nn.Module (``MODELS.build`` of ``mlp``).
        lr: AdamW's learning rate.
        weight_decay: AdamW's decoupled weight decay.
    """

    optimizer = torch.optim.AdamW

    def __init__(self, model: nn.Module, *, lr: float = 1e-3, weight_decay: float = 0.0) -> None:
        super().__init__(model, lr=lr, weight_decay=weight_decay)

    def _step(self, batch: dict[str, Tensor], stage: str) -> Tensor:
        predicted = self.model(batch)["targets"]
        loss = torch.nn.functional.mse_loss(predicted, batch["target"])
        n = int(predicted.shape[0])
        self.log(f"{stage}/loss", loss, on_step=False, on_epoch=True, batch_size=n, prog_bar=True)
        error = foot_error_mm(predicted.detach(), batch["target"])
        self.log(f"{stage}/error_mm", error, on_step=False, on_epoch=True, batch_size=n)
        return loss
