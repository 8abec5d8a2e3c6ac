"""The goal-conditioned policy-value network that guides MCTS on the cube (paper sec. 3.2, Fig. 2 right)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from contactplan.config import configure
from contactplan.models.cube_state_config import CubeStateConfig
from contactplan.registry import MODELS

if TYPE_CHECKING:
    import torch


@dataclass(frozen=True, kw_only=True)
class PolicyValueConfig(CubeStateConfig):
    """Parameters of :class:`~contactplan.models.policy_value_net.PolicyValueNet` (``model=policy_value``);
    the encoder's parameters are :class:`~contactplan.models.cube_state_config.CubeStateConfig`'s."""

    name: str = "policy_value"


@MODELS.register("policy_value", config=PolicyValueConfig)
def build(cfg: PolicyValueConfig | None = None, **params: Any) -> torch.nn.Module:
    """A :class:`~contactplan.models.policy_value_net.PolicyValueNet` from its config or keyword parameters
    (``build(**dataclasses.asdict(cfg))`` rebuilds a checkpoint's network; torch is imported here)."""
    from contactplan.models.policy_value_net import PolicyValueNet

    return PolicyValueNet(configure(PolicyValueConfig, cfg, params))
