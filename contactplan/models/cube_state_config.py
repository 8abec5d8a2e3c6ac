"""The parameters of the cube-state encoder that the cube models share (no torch here)."""

from __future__ import annotations

from dataclasses import dataclass

from contactplan.config import counts, one_of, require

POSE_DIM = 7  # desired object pose [x, y, z, qx, qy, qz, qw]: m, unit quaternion
GOAL_DIM = 6  # intermediate goal λ: a body twist, m then rad
STATE_DIM = POSE_DIM + GOAL_DIM + 1  # [pose, goal, progress]


@dataclass(frozen=True, kw_only=True)
class CubeStateConfig:
    """Encoder of a cube search state (``contactplan.models.cube_state_encoder.CubeStateEncoder``).

    Attributes:
        n_modes: size of the contact-mode vocabulary (the policy's actions; 31 for 2 fingers, 5 surfaces).
        embed_dim: width of the mode-id embedding.
        rnn: ``gru`` or ``lstm``, run over the chosen modes, oldest first.
        rnn_hidden: hidden width of the recurrent network (its last hidden state encodes the sequence).
        rnn_layers: stacked recurrent layers.
        mlp_widths: hidden widths of the MLP over [pose (7), goal (6), progress (1)]; empty: the 14 inputs.
        trunk_widths: hidden widths of the MLP over [sequence code, state code] before the heads (or none).
        dropout: dropout probability after each hidden layer (and between recurrent layers), in [0, 1).
    """

    n_modes: int = 31
    embed_dim: int = 16
    rnn: str = "gru"
    rnn_hidden: int = 64
    rnn_layers: int = 1
    mlp_widths: tuple[int, ...] = (64, 64)
    trunk_widths: tuple[int, ...] = (128,)
    dropout: float = 0.0

    def __post_init__(self) -> None:
        counts(self, "n_modes", "embed_dim", "rnn_hidden", "rnn_layers")
        one_of(self, "rnn", ("gru", "lstm"))
        for key in ("mlp_widths", "trunk_widths"):
            widths = getattr(self, key)
            ok = isinstance(widths, (list, tuple)) and all(
                isinstance(w, int) and not isinstance(w, bool) and w >= 1 for w in widths
            )
            require(ok, key, f"must be a list of integers >= 1, got {widths!r}")
            object.__setattr__(self, key, tuple(widths))  # OmegaConf gives lists; a frozen config hashes
        require(0.0 <= self.dropout < 1.0, "dropout", f"must be in [0, 1), got {self.dropout!r}")
