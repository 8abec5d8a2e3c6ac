"""The classifier that screens out infeasible cube contact sequences for MCTS (paper sec. 3.2)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from contactplan.config import configure
from contactplan.models.cube_state_config import CubeStateConfig
from contactplan.registry import MODELS

if TYPE_CHECKING:
    import torch


@dataclass(frozen=True, kw_only=True)
class FeasibilityConfig(CubeStateConfig):
    """Parameters of :class:`~contactplan.models.feasibility_net.FeasibilityNet` (``model=feasibility``);
    the encoder's parameters are :class:`~contactplan.models.cube_state_config.CubeStateConfig`'s."""

    name: str = "feasibility"
    rnn_hidden: int = 32
    mlp_widths: tuple[int, ...] = (32, 32)
    trunk_widths: tuple[int, ...] = (64,)


@MODELS.register("feasibility", config=FeasibilityConfig)
def build(cfg: FeasibilityConfig | None = None, **params: Any) -> torch.nn.Module:
    """A :class:`~contactplan.models.feasibility_net.FeasibilityNet` from its config or keyword parameters
    (``build(**dataclasses.asdict(cfg))`` rebuilds a checkpoint's network; torch is imported here)."""
    from contactplan.models.feasibility_net import FeasibilityNet

    return FeasibilityNet(configure(FeasibilityConfig, cfg, params))
