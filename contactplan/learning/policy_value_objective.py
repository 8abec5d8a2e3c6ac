"""The training objective of the cube policy-value network: visit-distribution cross-entropy + value MSE."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from contactplan.learning.objective import SupervisedObjective

__all__ = ["PolicyValueObjective", "policy_value_terms"]


def policy_value_terms(out: dict[str, Tensor], batch: dict[str, Tensor]) -> dict[str, Tensor]:
    """The loss terms of one batch (means over rows).

    ``policy_ce``: cross-entropy of the masked log-softmax against the target visit distribution, over the
    rows with a legal mode and a target (terminal rows have all logits -inf and no policy: dropped);
    ``policy_kl``: the same minus the target's entropy (0 when the policy matches); ``top1``: the fraction
    of those rows whose most likely mode is the most visited one; ``value_mse`` over all rows.
    """
    logits, target = out["policy_logits"], batch["policy"]
    rows = batch["legal"].any(-1) & (target.sum(-1) > 0)
    log_q = torch.log_softmax(logits[rows], dim=-1)
    p = target[rows]
    positive = p > 0
    ce = -torch.where(positive, p * log_q, 0.0).sum(-1)
    entropy = -torch.where(positive, p * torch.log(p.clamp(min=1e-30)), 0.0).sum(-1)
    if rows.any():
        policy_ce, policy_kl = ce.mean(), (ce - entropy).mean()
        top1 = (log_q.argmax(-1) == p.argmax(-1)).float().mean()
    else:  # no row with a policy: no policy gradient, but the graph stays connected
        policy_ce = policy_kl = logits.new_zeros(()) + 0.0 * out["value"].sum()
        top1 = logits.new_zeros(())
    value_mse = ((out["value"] - batch["value"]) ** 2).mean()
    return {
        "policy_ce": policy_ce,
        "policy_kl": policy_kl,
        "top1": top1,
        "value_mse": value_mse,
        "policy_rows": rows.sum(),
    }


class PolicyValueObjective(SupervisedObjective):
    """Trains a policy-value model (outputs ``policy_logits``, ``value``) on search samples.

    loss = policy cross-entropy (masked log-softmax vs normalised visits) + ``value_weight`` * value MSE.
    Logs ``<stage>/loss``, ``<stage>/policy_ce``, ``<stage>/policy_kl``, ``<stage>/value_mse`` and
    ``<stage>/top1`` (agreement of the arg-max with the most visited mode) per epoch, stage train / val.

    Args:
        model: the nn.Module (``MODELS.build`` of ``policy_value``); its state dict is this module's under
            ``model.``.
        lr: Adam's learning rate.
        weight_decay: Adam's L2 weight decay.
        value_weight: the weight of the value MSE in the loss.
    """

    def __init__(
        self, model: nn.Module, *, lr: float = 1e-3, weight_decay: float = 0.0, value_weight: float = 1.0
    ) -> None:
        super().__init__(model, lr=lr, weight_decay=weight_decay, value_weight=float(value_weight))
        self.value_weight = float(value_weight)

    def _step(self, batch: dict[str, Tensor], stage: str) -> Tensor:
        terms = policy_value_terms(self.model(batch), batch)
        loss = terms["policy_ce"] + self.value_weight * terms["value_mse"]
        n = int(batch["value"].shape[0])
        n_policy = max(int(terms["policy_rows"]), 1)
        self.log(f"{stage}/loss", loss, on_step=False, on_epoch=True, batch_size=n, prog_bar=True)
        self.log(f"{stage}/value_mse", terms["value_mse"], on_step=False, on_epoch=True, batch_size=n)
        for key in ("policy_ce", "policy_kl", "top1"):
            self.log(f"{stage}/{key}", terms[key], on_step=False, on_epoch=True, batch_size=n_policy)
        return loss
