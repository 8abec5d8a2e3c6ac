"""UNet1D: Diffusion Policy's conditional U-Net1D over the 8 foot targets, conditioned by attention over the
stones; DDPM training schedule and DDIM sampling from diffusers."""

from __future__ import annotations

import math
from typing import Any

import torch
from torch import Tensor, nn

from contactplan.config import configure
from contactplan.models.mlp_inputs import N_TARGETS, random_stones_batch
from contactplan.models.unet1d import UNet1DConfig

#: The query tokens of the conditioning attention: [state, goal] as 10 points of 3 (4 feet, the linear and
#: the angular velocity, 4 goal stones).
QUERY_TOKENS = 10


class SinusoidalPosEmb(nn.Module):
    """(B,) timesteps -> (B, dim) sinusoidal embedding (Vaswani et al.; half sines, half cosines)."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        half = dim // 2
        scale = math.log(10000) / (half - 1)
        self.register_buffer("freqs", torch.exp(-scale * torch.arange(half)), persistent=False)

    def forward(self, t: Tensor) -> Tensor:
        x = t.float().unsqueeze(-1) * self.freqs
        return torch.cat([x.sin(), x.cos()], dim=-1)


class Conv1dBlock(nn.Sequential):
    """Conv1d -> GroupNorm -> Mish (length kept)."""

    def __init__(self, c_in: int, c_out: int, kernel: int, groups: int) -> None:
        super().__init__(
            nn.Conv1d(c_in, c_out, kernel, padding=kernel // 2), nn.GroupNorm(groups, c_out), nn.Mish()
        )


class ConditionalResidualBlock1D(nn.Module):
    """Two conv blocks; FiLM (a per-channel scale and bias, computed by the U-Net's FiLM layer from the
    conditioning vector) after the first; a 1x1 convolution on the skip path when the width changes."""

    def __init__(self, c_in: int, c_out: int, kernel: int, groups: int, dropout: float) -> None:
        super().__init__()
        self.first = Conv1dBlock(c_in, c_out, kernel, groups)
        self.second = Conv1dBlock(c_out, c_out, kernel, groups)
        self.dropout = nn.Dropout(dropout) if dropout > 0 else nn.Identity()
        self.skip = nn.Conv1d(c_in, c_out, 1) if c_in != c_out else nn.Identity()
        self.c_out = c_out

    def forward(self, x: Tensor, film: Tensor) -> Tensor:
        """``x`` (B, c_in, L) and this block's FiLM parameters ``film`` (B, 2 c_out): scales, then biases."""
        scale, bias = film.unsqueeze(-1).split(self.c_out, dim=1)
        out = scale * self.first(x) + bias
        return self.second(self.dropout(out)) + self.skip(x)


class UNet1D(nn.Module):
    """The diffusion policy (paper App. B, "U-Net1D parameters"; Chi et al.'s ConditionalUnet1D).

    ε-prediction over the 8 foot targets as a sequence of length 8 with 3 channels (x, y, z normalised to
    [-1, 1] by ``target_low``/``target_high``). Conditioning: one-head attention
    (``nn.MultiheadAttention``, embedding width 3) with [state, goal] as 10 query points of 3 (4 feet,
    linear and angular velocity, 4 goal stones) and the available stones as keys and values
    (``key_padding_mask``: removed stones are never attended to); its 10 x 3 outputs, flattened (30), are
    concatenated with the timestep's embedding (sinusoidal 32 -> MLP 128 -> 32) and feed FiLM in every
    residual block of the encoder, the middle and the decoder. Levels 64/128/256, two residual blocks per
    level, kernel 3, GroupNorm of 8 groups, strided convolutions down and transposed convolutions up, a
    final conv block and a 1x1 convolution to 3 channels.

    With the default config this has 2 639 187 trainable parameters (checked by
    ``tests/contracts/test_models.py``): the U-Net with a 62-wide conditioning vector has 2 639 139 and the
    attention 48. The paper states 2 639 207: only a 30-wide attention output fits it (each conditioning
    channel costs 3 584 parameters in the FiLM layers), which leaves 68 for the attention; a one-head
    attention of width 3 has 48, and we found no part the paper names that adds the other 20.

    With ``local_stones`` = k > 0 (not the paper's), the U-Net's input is the noisy targets and, per target,
    its offsets to its k nearest available stones (:meth:`unet_input`): 3 + 3 k channels.

    Inputs (batch dict, positions in m, base frame): ``stones`` (B, N, 3), any N; ``stone_mask`` (B, N)
    bool (True: available); ``state`` (B, 18); ``goal`` (B, 12); ``noisy`` (B, 8, 3) the noised,
    normalised targets; ``timestep`` (B,) long in [0, T).

    Outputs:
        eps: (B, 8, 3) the predicted noise.
    """

    def __init__(self, cfg: UNet1DConfig | None = None, **params: Any) -> None:
        super().__init__()
        self.config = c = configure(UNet1DConfig, cfg, params)
        self.attention = nn.MultiheadAttention(3, num_heads=1, batch_first=True)
        d = c.step_embed_dim
        self.step_encoder = nn.Sequential(
            SinusoidalPosEmb(d), nn.Linear(d, 4 * d), nn.Mish(), nn.Linear(4 * d, d)
        )
        cond_dim = d + 3 * QUERY_TOKENS
        #: channels of the U-Net's input (:meth:`unet_input`)
        self.input_channels = 3 + 3 * c.local_stones
        dims = [self.input_channels, *c.widths]
        levels = list(zip(dims[:-1], dims[1:], strict=True))
        k, g, p = c.kernel_size, c.n_groups, c.dropout
        self.down = nn.ModuleList()
        for i, (a, b) in enumerate(levels):
            last = i == len(levels) - 1
            self.down.append(
                nn.ModuleList(
                    [
                        ConditionalResidualBlock1D(a, b, k, g, p),
                        ConditionalResidualBlock1D(b, b, k, g, p),
                        nn.Identity() if last else nn.Conv1d(b, b, 3, 2, 1),
                    ]
                )
            )
        mid = c.widths[-1]
        self.mid = nn.ModuleList([ConditionalResidualBlock1D(mid, mid, k, g, p) for _ in range(2)])
        self.up = nn.ModuleList()
        for i, (a, b) in enumerate(reversed(levels[1:])):
            last = i == len(levels) - 1
            self.up.append(
                nn.ModuleList(
                    [
                        ConditionalResidualBlock1D(2 * b, a, k, g, p),
                        ConditionalResidualBlock1D(a, a, k, g, p),
                        nn.Identity() if last else nn.ConvTranspose1d(a, a, 4, 2, 1),
                    ]
                )
            )
        # the residual blocks in the order the U-Net runs them (a plain list: they are registered above)
        self._blocks: list[ConditionalResidualBlock1D] = [
            *(b for level in self.down for b in level[:2]),
            *self.mid,
            *(b for level in self.up for b in level[:2]),
        ]
        self.film_sizes = [2 * b.c_out for b in self._blocks]
        # the FiLM layers of all blocks as one (Mish, Linear(cond_dim, 2 c_out) per block, stacked): the
        # same parameters, one matrix product
        self.film = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, sum(self.film_sizes)))
        self.final = nn.Sequential(Conv1dBlock(c.widths[0], c.widths[0], k, g), nn.Conv1d(c.widths[0], 3, 1))
        # the output layer starts at zero (as in Ho et al.'s and Dhariwal & Nichol's diffusion U-Nets): the
        # first updates do not throw the prediction far off
        nn.init.zeros_(self.final[1].weight)
        nn.init.zeros_(self.final[1].bias)
        self.register_buffer("low", torch.tensor(c.target_low), persistent=False)
        self.register_buffer("high", torch.tensor(c.target_high), persistent=False)
        from diffusers import DDPMScheduler

        self.noise_scheduler = DDPMScheduler(**self.scheduler_config())
        self._ddim: dict[int, tuple[Tensor, Tensor, Tensor]] = {}

    # ------------------------------------------------------------------ schedule and normalisation

    def scheduler_config(self) -> dict[str, Any]:
        """The keyword arguments of diffusers' DDPMScheduler / DDIMScheduler for this model."""
        c = self.config
        return {
            "num_train_timesteps": c.num_train_timesteps,
            "beta_schedule": c.beta_schedule,
            "prediction_type": "epsilon",
            "clip_sample": True,
        }

    def normalise(self, targets: Tensor) -> Tensor:
        """(…, 3) m, base frame -> [-1, 1] per coordinate (inside the box)."""
        return 2.0 * (targets - self.low) / (self.high - self.low) - 1.0

    def unnormalise(self, x: Tensor) -> Tensor:
        """The inverse of :meth:`normalise`."""
        return (x + 1.0) * 0.5 * (self.high - self.low) + self.low

    # ------------------------------------------------------------------ network

    def condition(self, batch: dict[str, Tensor]) -> Tensor:
        """The attention conditioning (B, 30): [state, goal] as 10 query points attending to the available
        stones (a row with none gets zeros). Compute once per sampling call."""
        stones, mask = batch["stones"], batch["stone_mask"].bool()
        query = torch.cat([batch["state"], batch["goal"]], 1).view(-1, QUERY_TOKENS, 3)
        empty = ~mask.any(1)
        padding = ~mask & ~empty.unsqueeze(1)  # a row with no stone attends to all, then is zeroed
        out, _ = self.attention(query, stones, stones, key_padding_mask=padding, need_weights=False)
        return out.flatten(1).masked_fill(empty.unsqueeze(1), 0.0)

    def films(self, cond: Tensor, timestep: Tensor) -> Tensor:
        """The FiLM parameters of every residual block, concatenated: (…, Σ 2 c_out) from ``cond`` (…, 30)
        and ``timestep`` (…,) long."""
        return self.film(torch.cat([cond, self.step_encoder(timestep)], dim=-1))

    def unet(self, inputs: Tensor, films: Tensor) -> Tensor:
        """ε (B, 8, 3) given the U-Net's ``inputs`` (B, 8, :attr:`input_channels`) (:meth:`unet_input`) and
        the blocks' FiLM parameters ``films`` (B, Σ 2 c_out) (:meth:`films`)."""
        film = iter(films.split(self.film_sizes, dim=-1))
        x = inputs.transpose(1, 2)
        skips = []
        for first, second, down in self.down:
            x = second(first(x, next(film)), next(film))
            skips.append(x)
            x = down(x)
        for block in self.mid:
            x = block(x, next(film))
        for first, second, up in self.up:
            x = torch.cat([x, skips.pop()], dim=1)
            x = up(second(first(x, next(film)), next(film)))
        return self.final(x).transpose(1, 2)

    def unet_input(self, noisy: Tensor, batch: dict[str, Tensor] | None = None) -> Tensor:
        """The U-Net's input (B, 8, :attr:`input_channels`) for ``noisy`` (B, 8, 3) normalised targets: with
        ``local_stones`` = k > 0, each target followed by the offsets from it (unnormalised: m, base frame)
        to its k nearest available stones of ``batch`` (nearest first), each offset scaled as the targets
        are (2 / (high - low) per coordinate); an offset to no stone (fewer than k available) is zero."""
        k = self.config.local_stones
        if k == 0:
            return noisy
        if batch is None:
            raise ValueError(f"local_stones = {k}: the U-Net's input needs the batch's stones and stone_mask")
        stones, mask = batch["stones"], batch["stone_mask"].bool()
        point = self.unnormalise(noisy)
        offsets = stones.unsqueeze(1) - point.unsqueeze(2)  # (B, 8, N, 3)
        distance = offsets.square().sum(-1).masked_fill(~mask.unsqueeze(1), float("inf"))
        if distance.shape[-1] < k:  # fewer stones than k: pad with none
            distance = nn.functional.pad(distance, (0, k - distance.shape[-1]), value=float("inf"))
            offsets = nn.functional.pad(offsets, (0, 0, 0, k - offsets.shape[2]))
        nearest, index = distance.topk(k, dim=-1, largest=False)
        picked = offsets.gather(2, index.unsqueeze(-1).expand(-1, -1, -1, 3))
        picked = picked.masked_fill(torch.isinf(nearest).unsqueeze(-1), 0.0) * (2.0 / (self.high - self.low))
        return torch.cat([noisy, picked.flatten(2)], dim=-1)

    def denoise(
        self, noisy: Tensor, timestep: Tensor, cond: Tensor, batch: dict[str, Tensor] | None = None
    ) -> Tensor:
        """ε (B, 8, 3) of ``noisy`` (B, 8, 3) normalised targets at ``timestep`` (B,), ``cond`` (B, 30);
        ``batch``: the stones of :meth:`unet_input` (needed with ``local_stones`` > 0)."""
        return self.unet(self.unet_input(noisy, batch), self.films(cond, timestep))

    def forward(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        return {"eps": self.denoise(batch["noisy"], batch["timestep"], self.condition(batch), batch)}

    # ------------------------------------------------------------------ sampling

    def ddim_coefficients(self, steps: int) -> tuple[Tensor, Tensor, Tensor]:
        """The DDIM (η = 0) schedule of ``steps`` steps from diffusers' DDIMScheduler (same config as the
        training DDPM): timesteps (S,) long, ᾱ_t (S,) and ᾱ_prev (S,) float32 (kept per ``steps``)."""
        cached = self._ddim.get(steps)
        if cached is not None:
            return cached
        from diffusers import DDIMScheduler

        sched = DDIMScheduler(**self.scheduler_config())
        sched.set_timesteps(steps)
        ts = sched.timesteps.long()
        acp = sched.alphas_cumprod
        prev = ts - sched.config.num_train_timesteps // steps
        a_prev = torch.where(prev >= 0, acp[prev.clamp(min=0)], sched.final_alpha_cumprod)
        self._ddim[steps] = ts, acp[ts].float(), a_prev.float()
        return self._ddim[steps]

    @torch.no_grad()
    def sample(
        self,
        batch: dict[str, Tensor],
        *,
        generator: torch.Generator | None = None,
        steps: int | None = None,
        unet: Any = None,
        snap: bool = False,
    ) -> dict[str, Tensor]:
        """DDIM samples of the next two stances: ``targets`` (B, 8, 3), m, base frame.

        The update is diffusers' DDIMScheduler.step with η = 0 and x₀ clipped to [-1, 1], written out on
        coefficients precomputed from its ``alphas_cumprod`` (:meth:`ddim_coefficients`): the same numbers
        without the scheduler's per-step Python. The attention conditioning and the FiLM parameters of all
        steps are computed once per call (one batched pass over the FiLM layers), so that a step runs the
        convolutions only (and, with ``local_stones``, the nearest-stone search of :meth:`unet_input`).
        ``unet``: a replacement of :meth:`unet` with its signature (e.g.
        :func:`~contactplan.models.latency.denoiser`). Deterministic given ``generator`` (the initial
        noise).

        ``snap``: at every step but the last, each of the 8 points of the predicted x₀ moves to its nearest
        available stone of ``batch`` (``stones``, ``stone_mask``; 3-D, base frame) before the update, so
        that the later steps denoise from stances on stones that exist: a stone the network still aims at
        although it is masked (removed) is replaced by a neighbour, and the remaining steps fit the other
        feet to it. The last step's x₀ is the network's own (its distance to the stones stays measurable).
        """
        steps = int(steps or self.config.sampling_steps)
        stones = batch["stones"]
        b = stones.shape[0]
        ts, a_t, a_prev = self.ddim_coefficients(steps)
        cond = self.condition(batch)
        films = self.films(
            cond.unsqueeze(0).expand(len(ts), -1, -1), ts.to(stones.device).unsqueeze(1).expand(-1, b)
        )
        fn = unet or self.unet
        x = torch.randn((b, N_TARGETS, 3), generator=generator, dtype=stones.dtype, device=stones.device)
        last = len(ts) - 1
        for i, (at, ap) in enumerate(zip(a_t.tolist(), a_prev.tolist(), strict=True)):
            eps = fn(self.unet_input(x, batch), films[i])
            x0 = ((x - math.sqrt(1.0 - at) * eps) / math.sqrt(at)).clamp(-1.0, 1.0)
            if snap and i < last:
                x0 = self.normalise(self.nearest_stones(self.unnormalise(x0), batch)).clamp(-1.0, 1.0)
            x = math.sqrt(ap) * x0 + math.sqrt(1.0 - ap) * eps
        return {"targets": self.unnormalise(x)}

    @staticmethod
    def nearest_stones(points: Tensor, batch: dict[str, Tensor]) -> Tensor:
        """Each of ``points`` (B, P, 3), m, base frame, moved to its nearest available stone of ``batch``
        (3-D distance); a row without available stones keeps its points."""
        stones, mask = batch["stones"], batch["stone_mask"].bool()
        distance = (points.unsqueeze(2) - stones.unsqueeze(1)).square().sum(-1)  # (B, P, N)
        index = distance.masked_fill(~mask.unsqueeze(1), float("inf")).argmin(-1)
        nearest = stones.gather(1, index.unsqueeze(-1).expand(-1, -1, 3))
        return torch.where(mask.any(1).view(-1, 1, 1), nearest, points)

    def output_shapes(self, batch_size: int) -> dict[str, tuple[int, ...]]:
        """The shape of each output for a batch of ``batch_size`` samples."""
        return {"eps": (batch_size, N_TARGETS, 3)}

    def example_batch(
        self, batch_size: int = 4, *, generator: torch.Generator | None = None, n_stones: int = 81
    ) -> dict[str, Tensor]:
        """A random training batch with ``noisy`` (the normalised targets noised by the DDPM schedule) and
        ``timestep``."""
        batch = random_stones_batch(batch_size, n_stones=n_stones, generator=generator)
        t = torch.randint(0, self.config.num_train_timesteps, (batch_size,), generator=generator)
        noise = torch.randn(batch["target"].shape, generator=generator)
        noisy = self.noise_scheduler.add_noise(self.normalise(batch["target"]), noise, t)
        return {**batch, "noisy": noisy.float(), "timestep": t}
