"""The torch module that encodes a batch of cube search states into one feature vector per state."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from contactplan.models.cube_state_config import POSE_DIM, TWIST_DIM, CubeStateConfig

PAD_MODE_ID = -1  # padding of ``mode_ids`` (contactplan.problems.cube.encoding.PAD_MODE_ID)


def mlp(in_dim: int, widths: tuple[int, ...], dropout: float) -> tuple[nn.Sequential, int]:
    """Linear -> ReLU (-> Dropout) per width; returns the stack and its output width."""
    layers: list[nn.Module] = []
    for width in widths:
        layers += [nn.Linear(in_dim, width), nn.ReLU()]
        if dropout > 0:
            layers.append(nn.Dropout(dropout))
        in_dim = width
    return nn.Sequential(*layers), in_dim


class CubeStateEncoder(nn.Module):
    """[RNN over the chosen contact modes, MLP over (pose, goal[, progress])] -> (B, out_dim) features.

    The RNN reads the last ``rnn_window`` chosen modes of each row (all of them where null). Positions and
    goal translations enter the MLP divided by ``length_scale`` (m); ``progress`` only with
    ``progress_input`` (a chain longer than the training tasks has progress values that meant another
    phase of the motion there).

    The batch (``contactplan.problems.cube.encoding``):

    - ``mode_ids`` (B, S) integer: mode index 0..n_modes-1 of the chosen modes, oldest first, left-aligned,
      padded with -1 (any value past ``n_modes`` of its row is ignored);
    - ``n_modes`` (B,) integer: valid entries per row, 0..S (0 at the root: the learned initial state);
    - ``pose`` (B, 7) float: desired object pose [x, y, z (m), qx, qy, qz, qw], world frame;
    - ``goal`` (B, goal_dim) float: intermediate goals, one body twist (m, rad) per horizon;
    - ``progress`` (B,) float: segments done / total, in [0, 1].

    The sequence code is the top recurrent layer's output at step ``n_modes - 1`` of each row (the output at
    a step depends on earlier steps only, so padding never leaks in), or the top layer of the learned initial
    state where ``n_modes`` is 0.
    """

    def __init__(self, cfg: CubeStateConfig) -> None:
        super().__init__()
        self.n_modes = cfg.n_modes
        self.embed = nn.Embedding(cfg.n_modes + 1, cfg.embed_dim, padding_idx=cfg.n_modes)
        rnn_cls = {"gru": nn.GRU, "lstm": nn.LSTM}[cfg.rnn]
        self.rnn = rnn_cls(
            cfg.embed_dim,
            cfg.rnn_hidden,
            num_layers=cfg.rnn_layers,
            batch_first=True,
            dropout=cfg.dropout if cfg.rnn_layers > 1 else 0.0,
        )
        self.is_lstm = cfg.rnn == "lstm"
        self.h0 = nn.Parameter(torch.zeros(cfg.rnn_layers, 1, cfg.rnn_hidden))
        self.c0 = nn.Parameter(torch.zeros(cfg.rnn_layers, 1, cfg.rnn_hidden)) if self.is_lstm else None
        self.state_mlp, state_width = mlp(cfg.state_dim, cfg.mlp_widths, cfg.dropout)
        self.out_dim = cfg.rnn_hidden + state_width
        self.use_progress = cfg.progress_input
        self.window = cfg.rnn_window
        # lengths (m) in units of length_scale: positions and goal translations become O(1) like the rest
        scale = torch.ones(POSE_DIM + cfg.goal_dim)
        scale[:3] = 1.0 / cfg.length_scale
        for j in range(cfg.goal_dim // TWIST_DIM):
            scale[POSE_DIM + TWIST_DIM * j : POSE_DIM + TWIST_DIM * j + 3] = 1.0 / cfg.length_scale
        self.register_buffer("input_scale", scale, persistent=False)

    def forward(self, batch: dict[str, Tensor]) -> Tensor:
        """(B, out_dim) features of the batch's states."""
        ids = batch["mode_ids"].long()
        lengths = batch["n_modes"].long()
        b, s = ids.shape
        if self.window is not None and s > self.window:  # the last `window` valid modes of each row
            start = (lengths - self.window).clamp(min=0)
            cols = (start.unsqueeze(1) + torch.arange(self.window, device=ids.device)).clamp(max=s - 1)
            ids, lengths, s = ids.gather(1, cols), lengths.clamp(max=self.window), self.window
        valid = torch.arange(s, device=ids.device).unsqueeze(0) < lengths.unsqueeze(1)
        ids = torch.where(valid & (ids >= 0), ids, torch.full_like(ids, self.n_modes))
        h0 = self.h0.expand(-1, b, -1).contiguous()
        init = h0[-1]
        if s == 0:
            seq_code = init
        else:
            state = (h0, self.c0.expand(-1, b, -1).contiguous()) if self.is_lstm else h0
            out, _ = self.rnn(self.embed(ids), state)  # (B, S, H)
            last = (lengths - 1).clamp(min=0, max=s - 1)
            at_last = out.gather(1, last.view(b, 1, 1).expand(-1, 1, out.shape[-1])).squeeze(1)
            seq_code = torch.where((lengths > 0).unsqueeze(1), at_last, init)
        state_in = torch.cat([batch["pose"].float(), batch["goal"].float()], dim=-1) * self.input_scale
        if self.use_progress:
            state_in = torch.cat([state_in, batch["progress"].float().unsqueeze(-1)], dim=-1)
        return torch.cat([seq_code, self.state_mlp(state_in)], dim=-1)


def random_batch(
    batch_size: int = 4,
    *,
    seq_len: int = 8,
    n_modes: int = 31,
    goal_dim: int = 3 * TWIST_DIM,
    generator: torch.Generator | None = None,
) -> dict[str, Tensor]:
    """A random batch of the encoder's input shapes, with the cases a model must handle.

    Row 0 has ``n_modes`` 0 (the root), row 1 the full ``seq_len``; every row has some illegal and at least
    one legal mode; padding is -1. Poses have unit quaternions.
    """
    g = generator
    lengths = torch.randint(0, seq_len + 1, (batch_size,), generator=g)
    lengths[0] = 0
    if batch_size > 1:
        lengths[1] = seq_len
    ids = torch.randint(0, n_modes, (batch_size, seq_len), generator=g)
    ids = torch.where(torch.arange(seq_len).unsqueeze(0) < lengths.unsqueeze(1), ids, PAD_MODE_ID)
    quat = torch.randn(batch_size, 4, generator=g)
    quat = quat / quat.norm(dim=-1, keepdim=True)
    quat = quat * torch.where(quat[:, 3:] < 0, -1.0, 1.0)
    pose = torch.cat([0.05 * torch.randn(batch_size, 3, generator=g), quat], dim=-1)
    legal = torch.rand(batch_size, n_modes, generator=g) < 0.5
    legal[:, 0] = False
    legal[torch.arange(batch_size), torch.randint(1, n_modes, (batch_size,), generator=g)] = True
    return {
        "mode_ids": ids,
        "n_modes": lengths,
        "pose": pose,
        "goal": 0.1 * torch.randn(batch_size, goal_dim, generator=g),
        "progress": torch.rand(batch_size, generator=g),
        "legal": legal,
    }
