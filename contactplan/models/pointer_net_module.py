"""PointerNet: an LSTM encoder over the available stones, an LSTM decoder, 8 additive-attention pointers."""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor, nn
from torch.nn.utils.rnn import pack_padded_sequence, pad_packed_sequence

from contactplan.config import configure
from contactplan.models.mlp_inputs import GOAL_DIM, N_TARGETS, STATE_DIM, random_stones_batch
from contactplan.models.pointer_net import PointerNetConfig


class PointerNet(nn.Module):
    """The Pointer-Network policy (Vinyals et al. 2015; paper App. B, "Pointer-Network parameters").

    * [state, goal] (30) -> MLP (30 -> 16 -> 32, PReLU after each layer) -> the encoder's initial hidden
      state h_0 (the same for each of its layers; c_0 = 0).
    * Encoder: LSTM (input 3, 2 layers, hidden 32) over the available stones only, in the order given
      (removed stones are moved behind the available ones, keeping their order, and packed away: they
      change nothing). Its final (h, c) start the decoder.
    * Decoder: LSTM (input 3, 2 layers, hidden 32); its input at pointer i is the position of the stone
      pointed at i - 1 (``target_index`` when the batch has it: teacher forcing; else the arg-max: greedy),
      at pointer 0 a learned 3-vector.
    * Pointer i: u_j = vᵀ tanh(W₁ e_j + W₂ d_i) over the encoder outputs e_j (Vinyals' eq. 3: W₁, W₂
      32 x 32 without bias, v of 32), -inf at removed stones. A stone may be pointed at more than once
      (a foot that stays).

    With the default config this has 29 493 trainable parameters (checked by
    ``tests/contracts/test_models.py``): encoder 13 184, decoder 13 184, attention 2 080, MLP 1 040, two
    PReLU 2, start input 3. The paper states 31 521; no combination of these parts with the stated sizes
    that we tried (decoder inputs of 3 or 32, attention biases, per-channel PReLU, an output layer on the
    MLP, single LSTM biases) gives exactly 31 521 without an extra layer that the paper does not describe,
    so this is the closest faithful reading (2 028 fewer, 6.4 %).

    The encoder reads the stones in order, so a model trained on shuffled orders (the stones data module's)
    is given them in a random order by :meth:`sample` too (``shuffle``).

    Inputs (batch dict, positions in m in the base frame): ``stones`` (B, N, 3), any N; ``stone_mask``
    (B, N) bool (True: available; at least one per row); ``state`` (B, 18); ``goal`` (B, 12); optional
    ``target_index`` (B, 8) long (teacher forcing).

    Outputs:
        logits: (B, 8, N) pointer logits over the stones, -inf at removed stones (rows 0-3: stance +1
            FL, FR, HL, HR; rows 4-7: stance +2).
    """

    def __init__(self, cfg: PointerNetConfig | None = None, **params: Any) -> None:
        super().__init__()
        self.config = configure(PointerNetConfig, cfg, params)
        c = self.config
        layers: list[nn.Module] = []
        width = STATE_DIM + GOAL_DIM
        for w in c.embed_widths:
            layers += [nn.Linear(width, w), nn.PReLU()]
            width = w
        self.embed = nn.Sequential(*layers)
        dropout = c.dropout if c.layers > 1 else 0.0
        self.encoder = nn.LSTM(3, c.hidden, c.layers, batch_first=True, dropout=dropout)
        self.decoder = nn.LSTM(3, c.hidden, c.layers, batch_first=True, dropout=dropout)
        self.start = nn.Parameter(torch.zeros(3))
        self.w_ref = nn.Linear(c.hidden, c.attention_hidden, bias=False)
        self.w_query = nn.Linear(c.hidden, c.attention_hidden, bias=False)
        self.v = nn.Parameter(torch.empty(c.attention_hidden).uniform_(-0.1, 0.1))

    def _encode(self, batch: dict[str, Tensor]) -> tuple[Tensor, tuple[Tensor, Tensor], Tensor]:
        """Encoder outputs (B, N, hidden) at the stones' own positions (zeros at removed stones), the final
        (h, c), and the attention keys W₁ e (B, N, attention_hidden)."""
        stones, mask = batch["stones"], batch["stone_mask"].bool()
        b, n, _ = stones.shape
        lengths = mask.sum(1)
        if (lengths == 0).any():
            raise ValueError("pointer_net: a row has no available stone")
        order = torch.argsort((~mask).to(torch.int8), dim=1, stable=True)  # available first, in order
        seq = torch.gather(stones, 1, order.unsqueeze(-1).expand(-1, -1, 3))
        h0 = self.embed(torch.cat([batch["state"], batch["goal"]], 1))
        h0 = h0.unsqueeze(0).expand(self.config.layers, -1, -1).contiguous()
        packed = pack_padded_sequence(seq, lengths.cpu(), batch_first=True, enforce_sorted=False)
        out, state = self.encoder(packed, (h0, torch.zeros_like(h0)))
        out, _ = pad_packed_sequence(out, batch_first=True, total_length=n)
        enc = torch.zeros_like(out).scatter(1, order.unsqueeze(-1).expand_as(out), out)
        return enc, state, self.w_ref(enc)

    def _pointer(self, keys: Tensor, query: Tensor, mask: Tensor) -> Tensor:
        u = torch.tanh(keys + self.w_query(query).unsqueeze(1)) @ self.v
        return u.masked_fill(~mask, float("-inf"))

    def _decode(self, batch: dict[str, Tensor], teacher: Tensor | None) -> tuple[Tensor, Tensor]:
        stones, mask = batch["stones"], batch["stone_mask"].bool()
        _, state, keys = self._encode(batch)
        x = self.start.expand(stones.shape[0], 1, 3)
        logits, picks = [], []
        for i in range(N_TARGETS):
            out, state = self.decoder(x, state)
            li = self._pointer(keys, out[:, 0], mask)
            pick = teacher[:, i] if teacher is not None else li.argmax(-1)
            logits.append(li)
            picks.append(pick)
            x = torch.gather(stones, 1, pick.view(-1, 1, 1).expand(-1, 1, 3))
        return torch.stack(logits, 1), torch.stack(picks, 1)

    def forward(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        teacher = batch.get("target_index")
        return {"logits": self._decode(batch, None if teacher is None else teacher.long())[0]}

    @torch.no_grad()
    def sample(
        self,
        batch: dict[str, Tensor],
        *,
        generator: torch.Generator | None = None,
        steps: int | None = None,
        shuffle: bool = True,
    ) -> dict[str, Tensor]:
        """Greedy decoding (``target_index`` is not read): ``indices`` (B, 8) long into ``stones`` and
        ``targets`` (B, 8, 3), their positions (m, base frame).

        ``shuffle``: decode on the stones in a random order (drawn from ``generator``; the indices come
        back in the batch's order), the kind of order the training batches have: the encoder reads the
        stones in order, and a caller's order (e.g. row by row of the map) is not one it was trained on.
        Deterministic given ``generator`` (``steps`` is not used)."""
        stones = batch["stones"]
        inputs = {k: v for k, v in batch.items() if k != "target_index"}
        perm = None
        if shuffle:
            perm = torch.randperm(stones.shape[1], generator=generator).to(stones.device)
            inputs["stones"], inputs["stone_mask"] = stones[:, perm], batch["stone_mask"][:, perm]
        _, idx = self._decode(inputs, None)
        if perm is not None:
            idx = perm[idx]
        targets = torch.gather(stones, 1, idx.unsqueeze(-1).expand(-1, -1, 3))
        return {"targets": targets, "indices": idx}

    def output_shapes(self, batch_size: int, n_stones: int = 81) -> dict[str, tuple[int, ...]]:
        """The shape of each output for a batch of ``batch_size`` maps of ``n_stones`` stones (the example
        batch's 81)."""
        return {"logits": (batch_size, N_TARGETS, n_stones)}

    def example_batch(
        self, batch_size: int = 4, *, generator: torch.Generator | None = None, n_stones: int = 81
    ) -> dict[str, Tensor]:
        """A random training batch (``target_index`` included: teacher forcing)."""
        return random_stones_batch(batch_size, n_stones=n_stones, generator=generator)
