"""Synthetic stepping-stone samples with the fields of job collect's stones shards (for the learning tests).

Each map is a jittered 9 x 9 grid (spacing 0.2 m in x, 0.15 m in y, about 0.24 m below the base); the feet
stand on a 2 x 2 block of stones; the next two stances are the same block one and two columns forward, the
goal three columns forward: the targets are a function of the inputs (learnable). A few stones that are no
foot, target or goal are removed (masked). Positions are in the base frame (m).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from contactplan.learning.shards import write_shard

COLS = ROWS = 9
N_STONES = COLS * ROWS
DX, DY, DEPTH = 0.2, 0.15, 0.24  # m


def _stance(col: int, row: int) -> np.ndarray:
    """The stone indices of FL, FR, HL, HR on the 2 x 2 block whose hind right stone is (col, row): front
    is the larger column, left the larger row."""
    block = np.array([[1, 1], [1, 0], [0, 1], [0, 0]])
    return (row + block[:, 1]) * COLS + col + block[:, 0]


def synthetic_map(
    rng: np.random.Generator, map_id: int, n: int, *, n_removed: int = 6
) -> dict[str, np.ndarray]:
    """``n`` samples on one random map, with the fields of a stones shard."""
    col, row = np.meshgrid(np.arange(COLS), np.arange(ROWS))
    world = np.stack([DX * col.ravel(), DY * row.ravel(), np.zeros(N_STONES)], 1)
    world[:, :2] += rng.uniform(-0.02, 0.02, (N_STONES, 2))
    world[:, 2] += rng.uniform(-0.01, 0.01, N_STONES)
    out: dict[str, list[np.ndarray]] = {k: [] for k in ("stones", "stone_mask", "state", "goal", "target")}
    out["target_index"] = []
    for _ in range(n):
        c0, r0 = rng.integers(0, COLS - 4), rng.integers(0, ROWS - 1)
        feet, goal = _stance(c0, r0), _stance(c0 + 3, r0)
        target_index = np.concatenate([_stance(c0 + 1, r0), _stance(c0 + 2, r0)])
        base = world[feet].mean(0) + np.array([0.0, 0.0, DEPTH]) + rng.normal(0, 0.005, 3)
        stones = world - base
        keep = np.setdiff1d(np.arange(N_STONES), np.concatenate([feet, goal, target_index]))
        mask = np.ones(N_STONES, dtype=bool)
        mask[rng.choice(keep, n_removed, replace=False)] = False
        state = np.concatenate([(stones[feet] + rng.normal(0, 0.003, (4, 3))).ravel(), rng.normal(0, 0.2, 6)])
        out["stones"].append(stones)
        out["stone_mask"].append(mask)
        out["state"].append(state)
        out["goal"].append(stones[goal].ravel())
        out["target"].append(stones[target_index])
        out["target_index"].append(target_index)
    arrays = {
        "stones": np.asarray(out["stones"], dtype=np.float32),
        "stone_mask": np.asarray(out["stone_mask"]),
        "state": np.asarray(out["state"], dtype=np.float32),
        "goal": np.asarray(out["goal"], dtype=np.float32),
        "target": np.asarray(out["target"], dtype=np.float32),
        "target_index": np.asarray(out["target_index"], dtype=np.int64),
    }
    for key, value in (("map", map_id), ("goal_id", 0)):
        arrays[key] = np.full(n, value, dtype=np.int32)
    arrays["path"] = np.zeros(n, dtype=np.int32)
    arrays["repeat"] = (np.arange(n) // 5).astype(np.int32)  # 5 samples (jumps) per perturbed run
    arrays["jump"] = (np.arange(n) % 5).astype(np.int32)
    return arrays


def write_stones(
    root: Path, *, maps: int = 5, samples: int = 40, seed: int = 0, collection_seed: int | None = None
) -> Path:
    """A dataset of ``maps`` shards (one per map) of ``samples`` samples each in ``root``; with
    ``collection_seed``, the shards' meta names it as job collect's ``seed``."""
    rng = np.random.default_rng(seed)
    for m in range(maps):
        meta = {"n_stones": N_STONES, "frame": "base"}
        if collection_seed is not None:
            meta["seed"] = collection_seed
        write_shard(root, f"map{m:03d}", synthetic_map(rng, m, samples), meta=meta)
    return root
