"""Synthetic cube search samples with the fields of job collect (for the learning tests)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from contactplan.learning.shards import write_shard

N_MODES = 31
SEGMENTS = 20


def synthetic_task(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    """``n`` rows with the fields of job collect; row 0 a root, the last row terminal (no legal mode); the
    value and the feasibility label are functions of the goal (learnable), 20 % of rows unlabelled."""
    lengths = rng.integers(0, 6, n)
    lengths[0] = 0
    ids = np.full((n, SEGMENTS), -1, dtype=np.int16)
    modes = np.full((n, SEGMENTS, 2), -1, dtype=np.int8)
    for i, k in enumerate(lengths):
        ids[i, :k] = rng.integers(0, N_MODES, k)
    legal = rng.random((n, N_MODES)) < 0.4
    legal[np.arange(n), rng.integers(0, N_MODES, n)] = True
    legal[-1] = False
    visits = rng.integers(0, 5, (n, N_MODES)) * legal
    visits[np.arange(n), np.argmax(legal, axis=1)] += legal.any(axis=1)
    total = visits.sum(1, keepdims=True)
    policy = np.where(total > 0, visits / np.maximum(total, 1), 0.0).astype(np.float32)
    progress = rng.random(n)
    goal = (0.1 * rng.normal(size=(n, 18))).astype(np.float32)  # horizons 1, 4, 10
    feasible = np.where(rng.random(n) < 0.2, -1, goal[:, 0] > 0.025).astype(np.int8)
    first_legal = np.argmax(legal, axis=1)
    plans = np.zeros((n, N_MODES), dtype=np.float32)
    plans[np.arange(n), first_legal] = (feasible == 1) & legal.any(axis=1)  # feasible plans' next mode
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    return {
        "modes": modes,
        "mode_ids": ids,
        "n_modes": lengths.astype(np.int16),
        "pose": np.concatenate([0.05 * rng.normal(size=(n, 3)), quat], axis=1).astype(np.float32),
        "goal": goal,
        "progress": progress.astype(np.float32),
        "legal": legal,
        "policy": policy,
        "policy_plans": plans,
        "value": np.tanh(10.0 * goal[:, 0]).astype(np.float32),  # learnable from the inputs
        "visits": total[:, 0].astype(np.int32),
        "checked": np.where(feasible >= 0, 3, 0).astype(np.int32),
        "feasible_below": np.where(feasible == 1, 1, 0).astype(np.int32),
        "feasible": feasible,
    }


def write_synthetic(root: Path, *, tasks: int = 10, rows: int = 20, seed: int = 0) -> Path:
    rng = np.random.default_rng(seed)
    for t in range(tasks):
        group = "SC-SC" if t % 2 else "SC-L"
        meta = {"group": group.replace("-", "+"), "trial": t, "task_seed": int(rng.integers(1 << 31))}
        write_shard(root, f"{group}_t{t:05d}", synthetic_task(rng, rows), meta=meta)
    return root
