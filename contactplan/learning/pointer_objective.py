"""The training objective of the Pointer-Network policy: cross-entropy of each of the 8 pointers."""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from contactplan.learning.objective import SupervisedObjective

__all__ = ["PointerObjective"]


class PointerObjective(SupervisedObjective):
    """Trains a model with output ``logits`` (B, 8, N) (masked: -inf at removed stones) against the
    batch's ``target_index`` (B, 8), with teacher forcing (the batch's ``target_index`` feeds the decoder).

    loss = mean over the 8 pointers of the cross-entropy of the masked logits. Logs per epoch
    ``<stage>/loss``; ``<stage>/accuracy_<i>`` (i = 0..7: the fraction of rows whose pointer i is right),
    ``<stage>/pointer_accuracy`` (their mean) and ``<stage>/accuracy`` (rows with all 8 right). In training
    these come from the teacher-forced logits; in validation from greedy decoding (``model.sample``: each
    pointer fed the previous prediction, as the planner uses it). AdamW.

    Args:
        model: the nn.Module (``MODELS.build`` of ``pointer_net``).
        lr: AdamW's learning rate.
        weight_decay: AdamW's decoupled weight decay.
    """

    optimizer = torch.optim.AdamW

    def __init__(self, model: nn.Module, *, lr: float = 1e-3, weight_decay: float = 0.0) -> None:
        super().__init__(model, lr=lr, weight_decay=weight_decay)

    def _step(self, batch: dict[str, Tensor], stage: str) -> Tensor:
        logits = self.model(batch)["logits"]
        target = batch["target_index"]
        loss = F.cross_entropy(logits.flatten(0, 1), target.flatten())
        n = int(target.shape[0])
        self.log(f"{stage}/loss", loss, on_step=False, on_epoch=True, batch_size=n, prog_bar=True)
        if stage == "train":
            predicted = logits.detach().argmax(-1)
        else:
            # the validation batches' stones are in a fixed random order already: decode in that order
            predicted = self.model.sample(batch, shuffle=False)["indices"]
        right = (predicted == target).float()
        for i in range(right.shape[1]):
            self.log(f"{stage}/accuracy_{i}", right[:, i].mean(), on_step=False, on_epoch=True, batch_size=n)
        self.log(f"{stage}/pointer_accuracy", right.mean(), on_step=False, on_epoch=True, batch_size=n)
        whole = right.min(1).values.mean()
        self.log(f"{stage}/accuracy", whole, on_step=False, on_epoch=True, batch_size=n)
        return loss
