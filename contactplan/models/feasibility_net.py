"""FeasibilityNet: cube search state + goal -> the logit that the contact sequence is dynamically feasible."""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor, nn

from contactplan.config import configure
from contactplan.models.cube_state_encoder import CubeStateEncoder, mlp, random_batch
from contactplan.models.feasibility import FeasibilityConfig


class FeasibilityNet(nn.Module):
    """The feasibility classifier C_φ(s) of the cube search (paper sec. 3.2): logistic regression on the
    same state encoding as the policy-value network.

    With the default config it has 11 457 trainable parameters (checked by
    ``tests/contracts/test_models.py``).

    Inputs: the batch dict of :class:`~contactplan.models.cube_state_encoder.CubeStateEncoder` (other keys,
    such as ``legal``, are ignored).

    Outputs:
        feasible_logit: (B,) the logit of P(feasible); ``sigmoid`` of it is the probability (train with
            ``binary_cross_entropy_with_logits`` and a ``pos_weight`` for the rare feasible samples).
    """

    def __init__(self, cfg: FeasibilityConfig | None = None, **params: Any) -> None:
        super().__init__()
        self.config = configure(FeasibilityConfig, cfg, params)
        self.encoder = CubeStateEncoder(self.config)
        self.trunk, width = mlp(self.encoder.out_dim, self.config.trunk_widths, self.config.dropout)
        self.head = nn.Linear(width, 1)

    def forward(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        return {"feasible_logit": self.head(self.trunk(self.encoder(batch))).squeeze(-1)}

    def output_shapes(self, batch_size: int) -> dict[str, tuple[int, ...]]:
        """The shape of each output for a batch of ``batch_size`` states."""
        return {"feasible_logit": (batch_size,)}

    def example_batch(
        self, batch_size: int = 4, *, generator: torch.Generator | None = None
    ) -> dict[str, Tensor]:
        """A random input batch (S = 8; row 0 at the root)."""
        return random_batch(
            batch_size, n_modes=self.config.n_modes, goal_dim=self.config.goal_dim, generator=generator
        )
