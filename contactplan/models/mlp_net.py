"""StonesMLP: the flattened map (removed stones zeroed), the state and the goal -> 8 foot targets."""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor, nn

from contactplan.config import configure
from contactplan.models.mlp import MLPConfig
from contactplan.models.mlp_inputs import GOAL_DIM, N_TARGETS, STATE_DIM, random_stones_batch


class StonesMLP(nn.Module):
    """The MLP baseline of the locomotion policies (paper App. B, "MLP parameters").

    Input: concat(stones * stone_mask flattened (3 N), state (18), goal (12)); with N = 81 that is
    273 -> 64, 4 x (64 -> 64), -> 24, LeakyReLU after each hidden layer: 35 736 trainable parameters with
    the default config (checked by ``tests/contracts/test_models.py``). It reads the stones in the order
    given, so it needs exactly ``n_stones`` of them.

    Inputs (batch dict, positions in m in the robot's base frame): ``stones`` (B, N, 3), ``stone_mask``
    (B, N) bool (False: removed, fed as zeros), ``state`` (B, 18), ``goal`` (B, 12); other keys are
    ignored.

    Outputs:
        targets: (B, 8, 3) the stones of the next two stances (rows 0-3: stance +1 FL, FR, HL, HR; rows
            4-7: stance +2), m, base frame.
    """

    def __init__(self, cfg: MLPConfig | None = None, **params: Any) -> None:
        super().__init__()
        self.config = configure(MLPConfig, cfg, params)
        c = self.config
        layers: list[nn.Module] = []
        width = 3 * c.n_stones + STATE_DIM + GOAL_DIM
        for w in c.widths:
            layers += [nn.Linear(width, w), nn.LeakyReLU(c.negative_slope)]
            if c.dropout > 0:
                layers.append(nn.Dropout(c.dropout))
            width = w
        layers.append(nn.Linear(width, 3 * N_TARGETS))
        self.net = nn.Sequential(*layers)

    def forward(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        stones, mask = batch["stones"], batch["stone_mask"]
        if stones.shape[1] != self.config.n_stones:
            raise ValueError(f"the MLP reads n_stones = {self.config.n_stones} stones, got {stones.shape[1]}")
        flat = (stones * mask.unsqueeze(-1).to(stones.dtype)).flatten(1)
        x = torch.cat([flat, batch["state"], batch["goal"]], dim=1)
        return {"targets": self.net(x).view(-1, N_TARGETS, 3)}

    @torch.no_grad()
    def sample(
        self, batch: dict[str, Tensor], *, generator: torch.Generator | None = None, steps: int | None = None
    ) -> dict[str, Tensor]:
        """The policy's next two stances: ``targets`` (B, 8, 3), m, base frame (deterministic; the
        generator and steps are not used)."""
        return {"targets": self.forward(batch)["targets"]}

    def output_shapes(self, batch_size: int) -> dict[str, tuple[int, ...]]:
        """The shape of each output for a batch of ``batch_size`` samples."""
        return {"targets": (batch_size, N_TARGETS, 3)}

    def example_batch(
        self, batch_size: int = 4, *, generator: torch.Generator | None = None
    ) -> dict[str, Tensor]:
        """A random training batch of ``n_stones`` stones (some removed)."""
        return random_stones_batch(batch_size, n_stones=self.config.n_stones, generator=generator)
