"""The Pointer-Network locomotion policy: 8 pointers into the available stones (paper App. B)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from contactplan.config import configure, counts, require
from contactplan.models.mlp import check_dropout, check_widths
from contactplan.registry import MODELS

if TYPE_CHECKING:
    import torch


@dataclass(frozen=True, kw_only=True)
class PointerNetConfig:
    """Parameters of :class:`~contactplan.models.pointer_net_module.PointerNet` (``model=pointer_net``).

    Attributes:
        hidden: hidden width of the encoder and decoder LSTMs.
        layers: stacked layers of each LSTM.
        attention_hidden: width of the additive attention.
        embed_widths: widths of the MLP (PReLU) that embeds [state, goal] (30) into the encoder's initial
            hidden state; the last must equal ``hidden``.
        dropout: dropout between the stacked LSTM layers, in [0, 1).
    """

    name: str = "pointer_net"
    hidden: int = 32
    layers: int = 2
    attention_hidden: int = 32
    embed_widths: tuple[int, ...] = (16, 32)
    dropout: float = 0.0

    def __post_init__(self) -> None:
        counts(self, "hidden", "layers", "attention_hidden")
        check_widths(self, "embed_widths", empty=False)
        last = self.embed_widths[-1]
        require(last == self.hidden, "embed_widths", f"must end with hidden ({self.hidden}), got {last}")
        check_dropout(self)


@MODELS.register("pointer_net", config=PointerNetConfig)
def build(cfg: PointerNetConfig | None = None, **params: Any) -> torch.nn.Module:
    """A :class:`~contactplan.models.pointer_net_module.PointerNet` from its config or keyword parameters
    (torch is imported here)."""
    from contactplan.models.pointer_net_module import PointerNet

    return PointerNet(configure(PointerNetConfig, cfg, params))
