"""The training objective of the diffusion policy: DDPM ε-MSE, AdamW, cosine schedule, EMA weights."""

from __future__ import annotations

from typing import Any

import lightning.pytorch as pl
import torch
from torch import Tensor, nn
from torch.nn import functional as F

__all__ = ["DiffusionObjective"]


class DiffusionObjective(pl.LightningModule):
    """Trains an ε-prediction model (``model.normalise``, ``model.noise_scheduler``, ``model.condition``,
    ``model.denoise``: :class:`~contactplan.models.unet1d_net.UNet1D`) on the batch's ``target``.

    Each step normalises the targets to [-1, 1], draws t ~ U{0, T-1} and ε ~ N(0, I), noises them with
    diffusers' ``DDPMScheduler.add_noise`` and regresses ε (MSE). AdamW; the learning rate warms up
    linearly for ``warmup_steps`` then follows a cosine to 0 at ``total_steps``
    (``diffusers.optimization.get_cosine_schedule_with_warmup``, stepped every optimiser step). An EMA of
    the weights (``ema_pytorch.EMA``) is updated after every step; validation runs the EMA model at
    noise and timesteps drawn from a generator seeded by the batch index (the same every epoch), and the
    EMA model (:attr:`ema_model`) is the one to export. Logs ``<stage>/loss`` per epoch and
    ``train/lr``.

    Args:
        model: the nn.Module (``MODELS.build`` of ``unet1d``).
        lr: AdamW's peak learning rate.
        weight_decay: AdamW's decoupled weight decay.
        warmup_steps: optimiser steps of linear warm-up.
        total_steps: optimiser steps of the whole run (the cosine's length).
        ema_decay: the EMA's β (ema_pytorch's ``beta``).
        ema_update_after_step: steps before the EMA starts following (it copies the weights until then).
    """

    def __init__(
        self,
        model: nn.Module,
        *,
        lr: float = 1e-4,
        weight_decay: float = 1e-6,
        warmup_steps: int = 100,
        total_steps: int = 10_000,
        ema_decay: float = 0.995,
        ema_update_after_step: int = 10,
    ) -> None:
        super().__init__()
        from ema_pytorch import EMA

        self.model = model
        self.lr, self.weight_decay = float(lr), float(weight_decay)
        self.warmup_steps, self.total_steps = int(warmup_steps), max(int(total_steps), 1)
        self.ema = EMA(
            model,
            beta=float(ema_decay),
            update_after_step=int(ema_update_after_step),
            update_every=1,
            include_online_model=False,
        )
        self.save_hyperparameters(
            {
                "lr": self.lr,
                "weight_decay": self.weight_decay,
                "warmup_steps": self.warmup_steps,
                "total_steps": self.total_steps,
                "ema_decay": float(ema_decay),
                "ema_update_after_step": int(ema_update_after_step),
            }
        )

    @property
    def ema_model(self) -> nn.Module:
        """The EMA weights' copy of the model (what validation uses and the checkpoint exports)."""
        return self.ema.ema_model

    def forward(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        return self.model(batch)

    def epsilon_loss(
        self, model: nn.Module, batch: dict[str, Tensor], generator: torch.Generator | None = None
    ) -> Tensor:
        """ε-MSE of ``model`` on ``batch`` at random timesteps and noise (from ``generator`` if given)."""
        x0 = model.normalise(batch["target"])
        b = x0.shape[0]
        device = x0.device
        steps = model.noise_scheduler.config.num_train_timesteps
        t = torch.randint(0, steps, (b,), generator=generator, device="cpu").to(device)
        noise = torch.randn(x0.shape, generator=generator, device="cpu").to(device)
        noisy = model.noise_scheduler.add_noise(x0, noise, t)
        eps = model.denoise(noisy, t, model.condition(batch), batch)
        return F.mse_loss(eps, noise)

    def training_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor:
        loss = self.epsilon_loss(self.model, batch)
        n = int(batch["target"].shape[0])
        self.log("train/loss", loss, on_step=False, on_epoch=True, batch_size=n, prog_bar=True)
        self.log("train/lr", self.optimizers().param_groups[0]["lr"], on_step=False, on_epoch=True)
        return loss

    def on_train_batch_end(self, outputs: Any, batch: Any, batch_idx: int) -> None:
        self.ema.update()

    def validation_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor:
        generator = torch.Generator().manual_seed(10_007 + batch_idx)
        loss = self.epsilon_loss(self.ema_model, batch, generator)
        n = int(batch["target"].shape[0])
        self.log("val/loss", loss, on_step=False, on_epoch=True, batch_size=n, prog_bar=True)
        return loss

    def configure_optimizers(self) -> Any:
        from diffusers.optimization import get_cosine_schedule_with_warmup

        optimiser = torch.optim.AdamW(self.model.parameters(), lr=self.lr, weight_decay=self.weight_decay)
        schedule = get_cosine_schedule_with_warmup(optimiser, self.warmup_steps, self.total_steps)
        return {"optimizer": optimiser, "lr_scheduler": {"scheduler": schedule, "interval": "step"}}
