"""The MLP locomotion policy: all stones, state and goal -> the next two stances (paper App. B)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from contactplan.config import configure, counts, require
from contactplan.registry import MODELS

if TYPE_CHECKING:
    import torch


def check_widths(cfg: Any, key: str, *, empty: bool = True) -> None:
    """``cfg.<key>`` is a list of integers >= 1 (stored as a tuple: a frozen config hashes)."""
    widths = getattr(cfg, key)
    ok = isinstance(widths, (list, tuple)) and (empty or len(widths) > 0)
    ok = ok and all(isinstance(w, int) and not isinstance(w, bool) and w >= 1 for w in widths)
    require(ok, key, f"must be a list of integers >= 1, got {widths!r}")
    object.__setattr__(cfg, key, tuple(widths))


def check_dropout(cfg: Any) -> None:
    require(0.0 <= cfg.dropout < 1.0, "dropout", f"must be in [0, 1), got {cfg.dropout!r}")


@dataclass(frozen=True, kw_only=True)
class MLPConfig:
    """Parameters of :class:`~contactplan.models.mlp_net.StonesMLP` (``model=mlp``).

    Attributes:
        n_stones: N, the number of stones of a map (the input width is 3 N + 18 + 12; 81 on the paper's
            9 x 9 maps: 273).
        widths: hidden widths (the paper's: 64 then 4 x 64).
        negative_slope: of the LeakyReLU after each hidden layer.
        dropout: dropout probability after each hidden layer, in [0, 1).
    """

    name: str = "mlp"
    n_stones: int = 81
    widths: tuple[int, ...] = (64, 64, 64, 64, 64)
    negative_slope: float = 0.01
    dropout: float = 0.0

    def __post_init__(self) -> None:
        counts(self, "n_stones")
        check_widths(self, "widths")
        require(self.negative_slope >= 0, "negative_slope", f"must be >= 0, got {self.negative_slope!r}")
        check_dropout(self)


@MODELS.register("mlp", config=MLPConfig)
def build(cfg: MLPConfig | None = None, **params: Any) -> torch.nn.Module:
    """A :class:`~contactplan.models.mlp_net.StonesMLP` from its config or keyword parameters (torch is
    imported here)."""
    from contactplan.models.mlp_net import StonesMLP

    return StonesMLP(configure(MLPConfig, cfg, params))
