"""The parameters of the cube-state encoder that the cube models share (no torch here)."""

from __future__ import annotations

from dataclasses import dataclass

from contactplan.config import counts, one_of, require

POSE_DIM = 7  # desired object pose [x, y, z, qx, qy, qz, qw]: m, unit quaternion
TWIST_DIM = 6  # one intermediate goal λ_h: a body twist, m then rad


@dataclass(frozen=True, kw_only=True)
class CubeStateConfig:
    """Encoder of a cube search state (``contactplan.models.cube_state_encoder.CubeStateEncoder``).

    Attributes:
        n_modes: size of the contact-mode vocabulary (the policy's actions; 31 for 2 fingers, 5 surfaces).
        goal_dim: width of the ``goal`` input, 6 per horizon of the encoder's ``goal_horizon`` (18: the three
            horizons 1, 4, 10 of ``job=collect``'s default; SPEC's single horizon: 6).
        embed_dim: width of the mode-id embedding.
        rnn: ``gru`` or ``lstm``, run over the chosen modes, oldest first.
        rnn_hidden: hidden width of the recurrent network (its last hidden state encodes the sequence).
        rnn_layers: stacked recurrent layers.
        rnn_window: the RNN reads the last this many chosen modes (null: the encoder's whole window). The
            next mode depends on the recent ones (the transition rules, a contact held), and the RNN's time
            per call grows with the steps it runs: a rollout calls it once per segment.
        length_scale: m; positions and goal translations are divided by it before the MLP (the cube's
            edge: they are then O(1), like the quaternion and the rotations in rad).
        progress_input: feed ``progress`` (segments done / total) to the MLP. Off by default, as in the
            paper's network: on a chain longer than the training tasks a progress value means another phase.
        mlp_widths: hidden widths of the MLP over [pose (7), goal (goal_dim)(, progress (1))].
        trunk_widths: hidden widths of the MLP over [sequence code, state code] before the heads (or none).
        dropout: dropout probability after each hidden layer (and between recurrent layers), in [0, 1).
    """

    n_modes: int = 31
    goal_dim: int = 18
    length_scale: float = 0.1  # m
    progress_input: bool = False
    embed_dim: int = 16
    rnn: str = "gru"
    rnn_hidden: int = 64
    rnn_layers: int = 1
    rnn_window: int | None = 5
    mlp_widths: tuple[int, ...] = (64, 64)
    trunk_widths: tuple[int, ...] = (128,)
    dropout: float = 0.0

    def __post_init__(self) -> None:
        counts(self, "n_modes", "embed_dim", "rnn_hidden", "rnn_layers")
        ok = self.goal_dim >= TWIST_DIM and self.goal_dim % TWIST_DIM == 0
        why = f"must be a positive multiple of {TWIST_DIM} (one twist per horizon), got {self.goal_dim}"
        require(ok, "goal_dim", why)
        if self.rnn_window is not None:
            counts(self, "rnn_window")
        require(self.length_scale > 0, "length_scale", f"must be > 0 (m), got {self.length_scale!r}")
        one_of(self, "rnn", ("gru", "lstm"))
        for key in ("mlp_widths", "trunk_widths"):
            widths = getattr(self, key)
            ok = isinstance(widths, (list, tuple)) and all(
                isinstance(w, int) and not isinstance(w, bool) and w >= 1 for w in widths
            )
            require(ok, key, f"must be a list of integers >= 1, got {widths!r}")
            object.__setattr__(self, key, tuple(widths))  # OmegaConf gives lists; a frozen config hashes
        require(0.0 <= self.dropout < 1.0, "dropout", f"must be in [0, 1), got {self.dropout!r}")

    @property
    def state_dim(self) -> int:
        """Width of the MLP's input [pose, goal(, progress)]."""
        return POSE_DIM + self.goal_dim + int(self.progress_input)
