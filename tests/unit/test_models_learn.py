"""The policy-value network learns a toy target policy and value from its inputs (a test that can fail)."""

from __future__ import annotations

import torch

from contactplan.models.cube_state_encoder import random_batch
from contactplan.models.policy_value import build

N_MODES = 31


def toy_targets(batch: dict[str, torch.Tensor], table: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Target policy: softmax of ``table[last mode id]`` over the legal modes (row n_modes for the root);
    target value: a function of the pose and the goal (the model's inputs; progress is not one)."""
    n = batch["n_modes"]
    last = batch["mode_ids"].gather(1, (n - 1).clamp(min=0).unsqueeze(1)).squeeze(1)
    last = torch.where(n > 0, last, N_MODES)
    logits = table[last].masked_fill(~batch["legal"], float("-inf"))
    value = torch.tanh(20.0 * batch["pose"][:, 0] - 0.5 + 3.0 * batch["goal"][:, 0])
    return torch.softmax(logits, dim=-1), value


def kl(target: torch.Tensor, logits: torch.Tensor) -> torch.Tensor:
    """Mean KL(target || softmax(logits)) over rows, with 0 log 0 = 0 at the masked (illegal) modes."""
    log_q = torch.log_softmax(logits, dim=-1)
    terms = torch.where(target > 0, target * (torch.log(target.clamp(min=1e-30)) - log_q), 0.0)
    return terms.sum(-1).mean()


def test_policy_value_net_learns_a_policy_of_the_last_mode_and_a_value():
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(0)
    table = 2.0 * torch.randn(N_MODES + 1, N_MODES, generator=g)
    train = random_batch(1024, seq_len=8, generator=g)
    test = random_batch(256, seq_len=8, generator=g)
    train_p, train_v = toy_targets(train, table)
    test_p, test_v = toy_targets(test, table)

    model = build()
    optimiser = torch.optim.Adam(model.parameters(), lr=3e-3)
    with torch.no_grad():
        out = model(test)
        kl_before, mse_before = kl(test_p, out["policy_logits"]).item(), ((out["value"] - test_v) ** 2).mean()
    for _ in range(200):
        rows = torch.randint(0, 1024, (128,), generator=g)
        out = model({k: v[rows] for k, v in train.items()})
        loss = kl(train_p[rows], out["policy_logits"]) + ((out["value"] - train_v[rows]) ** 2).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    model.eval()
    with torch.no_grad():
        out = model(test)
        kl_after, mse_after = kl(test_p, out["policy_logits"]).item(), ((out["value"] - test_v) ** 2).mean()
    assert kl_before > 0.5, kl_before
    assert kl_after < 0.1, (kl_before, kl_after)
    assert mse_after < 0.1 * mse_before, (mse_before, mse_after)
