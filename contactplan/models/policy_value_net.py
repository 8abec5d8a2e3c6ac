"""PolicyValueNet: cube search state + goal -> masked mode logits and a value in [-1, 1]."""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor, nn

from contactplan.config import configure
from contactplan.models.cube_state_encoder import CubeStateEncoder, mlp, random_batch
from contactplan.models.policy_value import PolicyValueConfig


class PolicyValueNet(nn.Module):
    """The policy-value network p_θ(s, λ), v_θ(s, λ) of the cube search (paper sec. 3.2, Fig. 2 right).

    A recurrent encoding of the chosen contact modes, concatenated with an MLP encoding of [pose, goal,
    progress] (:class:`~contactplan.models.cube_state_encoder.CubeStateEncoder`), a trunk MLP, then two
    heads. With the default config it has 42 784 trainable parameters (checked by
    ``tests/contracts/test_models.py``).

    Inputs: the batch dict of ``CubeStateEncoder`` plus ``legal`` (B, n_modes) bool, the modes allowed next.

    Outputs:
        policy_logits: (B, n_modes) logits over the next mode, -inf where ``legal`` is False (so that
            ``log_softmax`` gives probability 0 there); a row with no legal mode (a terminal state) is all
            -inf and has no policy.
        value: (B,) the value, tanh-squashed into [-1, 1].
    """

    def __init__(self, cfg: PolicyValueConfig | None = None, **params: Any) -> None:
        super().__init__()
        self.config = configure(PolicyValueConfig, cfg, params)
        self.encoder = CubeStateEncoder(self.config)
        self.trunk, width = mlp(self.encoder.out_dim, self.config.trunk_widths, self.config.dropout)
        self.policy_head = nn.Linear(width, self.config.n_modes)
        self.value_head = nn.Linear(width, 1)

    def forward(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        features = self.trunk(self.encoder(batch))
        logits = self.policy_head(features).masked_fill(~batch["legal"].bool(), float("-inf"))
        return {"policy_logits": logits, "value": torch.tanh(self.value_head(features).squeeze(-1))}

    def output_shapes(self, batch_size: int) -> dict[str, tuple[int, ...]]:
        """The shape of each output for a batch of ``batch_size`` states."""
        return {"policy_logits": (batch_size, self.config.n_modes), "value": (batch_size,)}

    def example_batch(
        self, batch_size: int = 4, *, generator: torch.Generator | None = None
    ) -> dict[str, Tensor]:
        """A random input batch (S = 8; row 0 at the root, some illegal modes in every row)."""
        return random_batch(
            batch_size, n_modes=self.config.n_modes, goal_dim=self.config.goal_dim, generator=generator
        )
