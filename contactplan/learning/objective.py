"""What the supervised training objectives share: a LightningModule around one model, whose training and
validation steps are one ``_step(batch, stage)`` and whose optimiser is one torch optimiser class."""

from __future__ import annotations

from typing import Any, ClassVar

import lightning.pytorch as pl
import torch
from torch import Tensor, nn

__all__ = ["SupervisedObjective"]


class SupervisedObjective(pl.LightningModule):
    """Base of an objective: ``model`` (its state dict is this module's under ``model.``), ``lr`` and
    ``weight_decay`` of the optimiser ``optimizer`` (a class attribute: Adam or AdamW), and the objective's
    own hyperparameters (recorded with them). A subclass writes ``_step(batch, stage)`` (stage ``train`` or
    ``val``), which logs its metrics and returns the loss."""

    optimizer: ClassVar[type[torch.optim.Optimizer]] = torch.optim.Adam

    def __init__(self, model: nn.Module, *, lr: float, weight_decay: float, **hyperparameters: float) -> None:
        super().__init__()
        self.model = model
        self.lr, self.weight_decay = float(lr), float(weight_decay)
        self.save_hyperparameters({"lr": self.lr, "weight_decay": self.weight_decay, **hyperparameters})

    def forward(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        return self.model(batch)

    def _step(self, batch: dict[str, Tensor], stage: str) -> Tensor:
        raise NotImplementedError

    def training_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor:
        return self._step(batch, "train")

    def validation_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor:
        return self._step(batch, "val")

    def configure_optimizers(self) -> Any:
        return self.optimizer(self.model.parameters(), lr=self.lr, weight_decay=self.weight_decay)
