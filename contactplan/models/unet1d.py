"""The diffusion locomotion policy: a conditional U-Net1D denoises the next two stances (paper App. B)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from contactplan.config import configure, counts, one_of, require
from contactplan.models.mlp import check_dropout, check_widths
from contactplan.registry import MODELS

if TYPE_CHECKING:
    import torch


def _box(cfg: Any, key: str) -> None:
    value = getattr(cfg, key)
    ok = isinstance(value, (list, tuple)) and len(value) == 3
    ok = ok and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    require(ok, key, f"must be 3 numbers (x, y, z in m), got {value!r}")
    object.__setattr__(cfg, key, tuple(float(v) for v in value))


@dataclass(frozen=True, kw_only=True)
class UNet1DConfig:
    """Parameters of :class:`~contactplan.models.unet1d_net.UNet1D` (``model=unet1d``).

    Attributes:
        widths: channel widths of the U-Net's levels (the paper's 64/128/256; the reference code's 32/64/128).
        kernel_size: of the 1-D convolutions (odd).
        n_groups: GroupNorm groups of every convolution block (each width must be a multiple).
        step_embed_dim: width of the sinusoidal timestep embedding (and of its MLP's output).
        dropout: dropout inside each residual block (between its two convolutions), in [0, 1).
        num_train_timesteps: T of the DDPM schedule.
        beta_schedule: diffusers' beta schedule name (``squaredcos_cap_v2``: the squared cosine).
        sampling_steps: DDIM steps of ``sample`` by default.
        local_stones: k; with k > 0 each noisy target also gets its offsets to its k nearest available
            stones as 3 k more input channels of the U-Net, so that the denoiser sees which stones lie where
            it is heading and which are gone (0: the paper's U-Net, which sees the stones only through the
            pooled conditioning attention).
        target_low, target_high: m, base frame; the box that maps each coordinate of a target to [-1, 1]
            (``job=train`` sets it from the training split with a margin; it travels in the checkpoint).
    """

    name: str = "unet1d"
    widths: tuple[int, ...] = (64, 128, 256)
    kernel_size: int = 3
    n_groups: int = 8
    step_embed_dim: int = 32
    dropout: float = 0.0
    num_train_timesteps: int = 50
    beta_schedule: str = "squaredcos_cap_v2"
    sampling_steps: int = 15
    local_stones: int = 0
    target_low: tuple[float, ...] = (-0.6, -0.5, -0.45)
    target_high: tuple[float, ...] = (0.9, 0.5, 0.0)

    def __post_init__(self) -> None:
        check_widths(self, "widths", empty=False)
        counts(self, "kernel_size", "n_groups", "step_embed_dim", "num_train_timesteps", "sampling_steps")
        ok = isinstance(self.local_stones, int) and not isinstance(self.local_stones, bool)
        require(
            ok and self.local_stones >= 0,
            "local_stones",
            f"must be an integer >= 0, got {self.local_stones!r}",
        )
        require(self.kernel_size % 2 == 1, "kernel_size", f"must be odd, got {self.kernel_size}")
        bad = [w for w in self.widths if w % self.n_groups]
        why = f"must be multiples of n_groups ({self.n_groups}), got {list(self.widths)}"
        require(not bad, "widths", why)
        require(self.step_embed_dim % 2 == 0, "step_embed_dim", f"must be even, got {self.step_embed_dim}")
        one_of(self, "beta_schedule", ("squaredcos_cap_v2", "linear", "scaled_linear"))
        require(
            self.sampling_steps <= self.num_train_timesteps,
            "sampling_steps",
            f"must be <= num_train_timesteps ({self.num_train_timesteps}), got {self.sampling_steps}",
        )
        _box(self, "target_low")
        _box(self, "target_high")
        ok = all(lo < hi for lo, hi in zip(self.target_low, self.target_high, strict=True))
        require(ok, "target_high", f"must exceed target_low per coordinate, got {self.target_high}")
        check_dropout(self)


@MODELS.register("unet1d", config=UNet1DConfig)
def build(cfg: UNet1DConfig | None = None, **params: Any) -> torch.nn.Module:
    """A :class:`~contactplan.models.unet1d_net.UNet1D` from its config or keyword parameters (torch and
    diffusers are imported here)."""
    from contactplan.models.unet1d_net import UNet1D

    return UNet1D(configure(UNet1DConfig, cfg, params))
