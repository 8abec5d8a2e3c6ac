"""The stones batch that the three locomotion policies share (mlp, pointer_net, unet1d): sizes and a
random example batch."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import torch

#: The feet, in the order of every (4, 3) block: front left, front right, hind left, hind right.
FEET = ("FL", "FR", "HL", "HR")
#: ``state``: the 4 feet (12, m, base frame), the base linear (3, m/s) and angular (3, rad/s) velocity.
STATE_DIM = 18
#: ``goal``: the 4 goal stones (12, m, base frame).
GOAL_DIM = 12
#: ``target`` rows: the stones of the next two stances, 4 feet each.
N_TARGETS = 8


def random_stones_batch(
    batch_size: int,
    *,
    n_stones: int = 81,
    generator: torch.Generator | None = None,
    n_masked: int = 12,
) -> dict[str, torch.Tensor]:
    """A random batch with the fields of the stones dataset (positions in m, base frame).

    ``stones`` (B, N, 3) on a jittered 9-column grid about the robot; ``stone_mask`` (B, N) bool with
    ``n_masked`` stones removed per row (never a target); ``state`` (B, 18); ``goal`` (B, 12);
    ``target`` (B, 8, 3) and ``target_index`` (B, 8) long: 8 available stones of the row.
    """
    import torch

    g = generator
    cols = 9
    rows = -(-n_stones // cols)
    ix = torch.arange(n_stones) % cols
    iy = torch.arange(n_stones) // cols
    grid = torch.stack([0.2 * (ix - cols // 2), 0.15 * (iy - rows // 2), torch.full((n_stones,), -0.24)], -1)
    stones = grid + 0.02 * torch.randn(batch_size, n_stones, 3, generator=g)
    n_masked = min(n_masked, max(n_stones - 1, 0))
    order = torch.argsort(torch.rand(batch_size, n_stones, generator=g), dim=1)
    mask = torch.ones(batch_size, n_stones, dtype=torch.bool)
    mask.scatter_(1, order[:, :n_masked], False)
    # targets among the available stones (with repeats when fewer than 8 are available)
    avail = order[:, n_masked:]
    pick = torch.randint(0, avail.shape[1], (batch_size, N_TARGETS), generator=g)
    target_index = torch.gather(avail, 1, pick)
    target = torch.gather(stones, 1, target_index.unsqueeze(-1).expand(-1, -1, 3))
    feet = target[:, :4].reshape(batch_size, 12) + 0.01 * torch.randn(batch_size, 12, generator=g)
    velocity = 0.3 * torch.randn(batch_size, 6, generator=g)
    goal = stones[:, :4].reshape(batch_size, 12) + torch.tensor([0.3, 0.0, 0.0]).repeat(4)
    return {
        "stones": stones.float(),
        "stone_mask": mask,
        "state": torch.cat([feet, velocity], 1).float(),
        "goal": goal.float(),
        "target": target.float(),
        "target_index": target_index.long(),
    }
