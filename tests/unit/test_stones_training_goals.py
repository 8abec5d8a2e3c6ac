"""static_env's training replays: the goals replayed are goals of maps that every evaluated policy trained
on (its checkpoint's training split), never of its validation maps, and a policy trained on data of
another collection seed is refused by its config key."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from stones_samples import synthetic_map

from contactplan import plugins
from contactplan.config import ConfigError

plugins.load_all()

SEED = 3000  # the collection seed of the synthetic dataset


def _dataset(root: Path, maps: int = 6, goals: int = 3) -> Path:
    """``maps`` x ``goals`` shards, each with its map file and one training plan, as job stones_collect
    writes them."""
    from contactplan.learning.shards import write_shard
    from contactplan.problems.stepping_stones.terrain import generate_terrain, save_terrain

    rng = np.random.default_rng(0)
    for m in range(maps):
        for g in range(goals):
            terrain = generate_terrain(rng=np.random.default_rng(10 * m + g), seed=None, n_removed=4)
            name = f"map{m:03d}_goal{g}"
            save_terrain(terrain, root / "terrains" / f"{name}.json")
            meta = {
                "seed": SEED,
                "map": m,
                "terrain_file": f"terrains/{name}.json",
                "plans": [[list(terrain.start), list(terrain.goal)]],
            }
            write_shard(root, name, synthetic_map(rng, m, 5), meta=meta)
    return root


def _checkpoint(path: Path, train_maps: list[int], seed: int = SEED) -> str:
    from contactplan.learning.checkpoint import model_config_of, save_checkpoint
    from contactplan.registry import MODELS

    model = MODELS.get("mlp")()
    meta = {
        "split_by": "map",
        "train_groups": [f"map{m}" for m in train_maps],
        "dataset_meta": {"seed": seed},
    }
    save_checkpoint(path, model_name="mlp", model_config=model_config_of(model), model=model, meta=meta)
    return str(path)


def _job(root: Path, policies: dict[str, str], replays: int = 50) -> SimpleNamespace:
    return SimpleNamespace(train_dataset=str(root), train_replays=replays, policies=policies)


def test_replays_are_goals_of_maps_every_policy_trained_on(tmp_path: Path):
    from contactplan.jobs.stones_policy import _training_goals

    root = _dataset(tmp_path / "data")
    a = _checkpoint(tmp_path / "a.pt", [0, 1, 2, 4])
    b = _checkpoint(tmp_path / "b.pt", [1, 2, 3, 4, 5])
    replays = _training_goals(_job(root, {"A": a, "B": b}), seed=0)
    shards = sorted(shard for _, _, shard in replays)
    assert shards == [f"map{m:03d}_goal{g}" for m in (1, 2, 4) for g in range(3)]  # all 9, none other
    for terrain, plans, _ in replays:  # each with its own training plan (the start's jump left out)
        assert plans == {(tuple(terrain.goal),)}

    alone = _training_goals(_job(root, {"A": a}, replays=4), seed=0)
    assert len(alone) == 4 and all(int(shard[3:6]) in (0, 1, 2, 4) for _, _, shard in alone)


def test_replays_from_another_collection_seed_or_no_shared_map_name_the_key(tmp_path: Path):
    from contactplan.jobs.stones_policy import _training_goals

    root = _dataset(tmp_path / "data", maps=3, goals=1)
    other_seed = _checkpoint(tmp_path / "s.pt", [0, 1], seed=SEED + 1)
    with pytest.raises(ConfigError, match=r"job\.policies\.B.*seed 3001.*seed 3000"):
        _training_goals(_job(root, {"A": _checkpoint(tmp_path / "a.pt", [0]), "B": other_seed}), seed=0)
    disjoint = {"A": _checkpoint(tmp_path / "a.pt", [0]), "B": _checkpoint(tmp_path / "b.pt", [1, 2])}
    with pytest.raises(ConfigError, match=r"job\.train_dataset.*no goal on a map"):
        _training_goals(_job(root, disjoint), seed=0)
