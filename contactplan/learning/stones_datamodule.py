"""The Lightning data module over a dataset of stepping-stone samples (``job=collect``'s stones shards)."""

from __future__ import annotations

import logging
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import lightning.pytorch as pl
import numpy as np
import torch
from torch import Tensor
from torch.utils.data import DataLoader, IterableDataset

from contactplan.learning.datamodule import TensorRows, split_tasks
from contactplan.learning.shards import ShardDataset

log = logging.getLogger(__name__)

__all__ = ["STONES_FIELDS", "StoneBatches", "StonesDataModule", "drop_stones", "permute_stones"]

#: The fields a locomotion model or its loss reads, and their torch dtypes (``map`` etc. are left out).
STONES_FIELDS: dict[str, torch.dtype] = {
    "stones": torch.float32,
    "stone_mask": torch.bool,
    "state": torch.float32,
    "goal": torch.float32,
    "target": torch.float32,
    "target_index": torch.long,
}
#: The bookkeeping fields that name a run (one perturbed execution of one plan), in order.
RUN_FIELDS = ("map", "goal_id", "path", "repeat")


def map_group(map_id: int) -> str:
    """The split group of the samples of map ``map_id`` (``map<id>``; a checkpoint's ``train_groups``)."""
    return f"map{int(map_id)}"


def permute_stones(batch: dict[str, Tensor], perm: Tensor) -> dict[str, Tensor]:
    """``batch`` with its stones in the order ``perm`` (N,): ``stones`` and ``stone_mask`` reordered along
    N, ``target_index`` remapped so that it points at the same stones."""
    out = dict(batch)
    out["stones"] = batch["stones"][:, perm]
    out["stone_mask"] = batch["stone_mask"][:, perm]
    if "target_index" in batch:
        inverse = torch.empty_like(perm)
        inverse[perm] = torch.arange(len(perm))
        out["target_index"] = inverse[batch["target_index"]]
    return out


#: A stone this close (m, 3-D, base frame) to a foot's contact point or to a goal stone is never dropped
#: by :func:`drop_stones` (a stone's radius plus the demonstrations' 1.5 cm contact perturbation, rounded).
KEEP_RADIUS = 0.06


def drop_stones(batch: dict[str, Tensor], p: float, generator: torch.Generator) -> dict[str, Tensor]:
    """``batch`` with each available stone masked out with probability ``p``, but for the stones that the
    demonstration needs: the target stones (``target_index``) and those within :data:`KEEP_RADIUS` of a
    foot (``state[:, :12]``) or of a goal stone (``goal``).

    An augmentation of the stepping-stone demonstrations: the next two stances stay a valid plan on the
    reduced map (no foothold of theirs is taken and a stone removed is one obstacle fewer), and the policy
    learns that the stones it does not step on can be missing, as they are in unseen maps and in the
    dynamic environments. Positions are unchanged (a masked stone is ignored by every model)."""
    stones = batch["stones"]
    b, n, _ = stones.shape
    needed = torch.zeros((b, n), dtype=torch.bool)
    needed.scatter_(1, batch["target_index"].reshape(b, -1), True)
    anchors = torch.cat([batch["state"][:, :12].reshape(b, 4, 3), batch["goal"].reshape(b, 4, 3)], dim=1)
    near = torch.cdist(stones, anchors).min(dim=-1).values < KEEP_RADIUS  # (B, N)
    drop = (torch.rand((b, n), generator=generator) < p) & ~needed & ~near
    out = dict(batch)
    out["stone_mask"] = batch["stone_mask"] & ~drop
    return out


class StoneBatches(IterableDataset):
    """Batches (dicts) of a :class:`TensorRows`, each with one random permutation of its stones.

    Args:
        rows: the samples.
        batch_size: rows per batch (the last may be smaller).
        seed: the generator's seed.
        shuffle_rows: serve the rows in a random order (else in order).
        shuffle_stones: permute the N axis of each batch (:func:`permute_stones`).
        fixed: restart the generator at every pass (the same batches every epoch: validation); else it runs
            on, so that each epoch has new orders (deterministic for a seed).
        stone_dropout: the probability of :func:`drop_stones` per stone (0: none).
    """

    def __init__(
        self,
        rows: TensorRows,
        *,
        batch_size: int,
        seed: int,
        shuffle_rows: bool,
        shuffle_stones: bool,
        fixed: bool,
        stone_dropout: float = 0.0,
    ) -> None:
        super().__init__()
        self.rows, self.batch_size, self.seed = rows, int(batch_size), int(seed)
        self.shuffle_rows, self.shuffle_stones, self.fixed = shuffle_rows, shuffle_stones, fixed
        self.stone_dropout = float(stone_dropout)
        self.generator = torch.Generator().manual_seed(self.seed)

    def __len__(self) -> int:
        return -(-len(self.rows) // self.batch_size)

    def __iter__(self) -> Iterator[dict[str, Tensor]]:
        g = torch.Generator().manual_seed(self.seed) if self.fixed else self.generator
        n = len(self.rows)
        order = torch.randperm(n, generator=g) if self.shuffle_rows else torch.arange(n)
        n_stones = self.rows.tensors["stones"].shape[1]
        for start in range(0, n, self.batch_size):
            batch = self.rows[order[start : start + self.batch_size]]
            if self.shuffle_stones:
                batch = permute_stones(batch, torch.randperm(n_stones, generator=g))
            if self.stone_dropout > 0.0:
                batch = drop_stones(batch, self.stone_dropout, g)
            yield batch


class StonesDataModule(pl.LightningDataModule):
    """Train and validation batches of a stepping-stone dataset, split by map.

    The maps (field ``map``) are split by :func:`~contactplan.learning.datamodule.split_tasks` (seeded,
    ``val_fraction`` of them held out whole). A dataset of a single map (multimod) is split by run
    instead: the (shard, map, goal_id, path, repeat) groups, one perturbed execution each, so that no
    sample of a validation run is seen in training; ``split_by`` says which was used. Every training batch
    gets a new random order of its stones (SPEC: the order is shuffled every epoch; an LSTM over the
    stones depends on it); the validation batches one fixed-seed order each (the same every epoch).

    Several datasets (``extra_roots`` beside ``root``, e.g. the multigoal and the recovery demonstrations)
    are read as one: they must come from the same collection seed, so that a map id names the same map in
    each, and a map's samples go to the same split whichever dataset holds them.

    Args:
        root: the dataset folder.
        extra_roots: more dataset folders trained on with it (each read whole).
        extra_repeats: how many times each training sample of ``extra_roots`` is in the training set (an
            epoch then sees it so many times; validation: once).
        val_fraction: the fraction of maps (or runs) held out, in (0, 1).
        batch_size: rows per batch.
        seed: the split's and the shuffling's seed.
        shuffle_stones: permute the stones (training: each batch anew; validation: fixed).
        shards: the shard names to use (default: all).
        stone_dropout: :func:`drop_stones`'s probability in the training batches (validation: none).
    """

    def __init__(
        self,
        root: str | Path,
        *,
        extra_roots: Sequence[str | Path] = (),
        extra_repeats: int = 1,
        val_fraction: float = 0.2,
        batch_size: int = 64,
        seed: int = 0,
        shuffle_stones: bool = True,
        shards: Sequence[str] | None = None,
        stone_dropout: float = 0.0,
    ) -> None:
        super().__init__()
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size!r}")
        if not 0.0 <= stone_dropout < 1.0:
            raise ValueError(f"stone_dropout must be in [0, 1), got {stone_dropout!r}")
        self.root = Path(root)
        self.roots = [self.root, *(Path(r) for r in extra_roots)]
        if extra_repeats < 1:
            raise ValueError(f"extra_repeats must be >= 1, got {extra_repeats!r}")
        self.extra_repeats = int(extra_repeats)
        self.val_fraction = float(val_fraction)
        self.batch_size = int(batch_size)
        self.seed = int(seed)
        self.shuffle_stones = bool(shuffle_stones)
        self.stone_dropout = float(stone_dropout)
        self.shard_names = None if shards is None else list(shards)
        self.split_by = "map"
        self.train_groups: list[str] = []
        self.val_groups: list[str] = []
        self.meta: dict[str, Any] = {}
        self.train_set: TensorRows | None = None
        self.val_set: TensorRows | None = None
        self._train_batches: StoneBatches | None = None
        self._train_generator_state: Tensor | None = None  # a resumed fit's (load_state_dict), not yet used

    def state_dict(self) -> dict[str, Any]:
        """The training batches' generator (kept in Lightning's checkpoints: a resumed fit goes on with the
        orders, stone permutations and dropouts the uninterrupted one would draw)."""
        if self._train_batches is None:
            return {}
        return {"train_generator": self._train_batches.generator.get_state()}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self._train_generator_state = state_dict.get("train_generator")
        if self._train_batches is not None and self._train_generator_state is not None:
            self._train_batches.generator.set_state(self._train_generator_state)

    def setup(self, stage: str | None = None) -> None:
        if self.train_set is not None:
            return
        if self.shard_names is not None and len(self.roots) > 1:
            raise ValueError("shards selects shards of root alone: give no extra_roots with it")
        datasets = [ShardDataset(self.root, shards=self.shard_names)]
        datasets += [ShardDataset(root) for root in self.roots[1:]]
        for root, data in zip(self.roots, datasets, strict=True):
            missing = sorted({*STONES_FIELDS, "map"} - set(data.fields))
            if missing:
                raise ValueError(f"dataset {root} lacks the fields {missing} (has {sorted(data.fields)})")
        seeds = [data.shards[0]["meta"].get("seed") for data in datasets]
        if len(set(seeds)) > 1:
            listed = ", ".join(f"{root}: {seed}" for root, seed in zip(self.roots, seeds, strict=True))
            raise ValueError(
                f"datasets of different collection seeds ({listed}): their map ids name other maps"
            )

        def arrays(name: str) -> np.ndarray:
            return np.concatenate([data.arrays(name) for data in datasets])

        dataset = datasets[0]
        maps = arrays("map").astype(np.int64)
        if len(np.unique(maps)) >= 2:
            keys = np.array([map_group(m) for m in maps])
        else:
            if len(datasets) > 1:
                raise ValueError(f"datasets {self.roots} hold one map: a split by run reads one dataset")
            self.split_by = "run"
            lacking = [f for f in RUN_FIELDS if f not in dataset.fields]
            if lacking:
                raise ValueError(f"dataset {self.root}: one map and no fields {lacking} to split runs by")
            parts = np.stack([dataset.arrays(f).astype(np.int64) for f in RUN_FIELDS], 1)
            # the shard too: job collect writes one shard per plan, and each numbers its paths from 0
            shard = np.repeat([e["name"] for e in dataset.shards], np.diff(dataset.offsets))
            keys = np.array(
                [f"{name}-" + "-".join(map(str, row)) for name, row in zip(shard, parts, strict=True)]
            )
        groups = sorted({str(k) for k in keys})  # plain str: they go into checkpoints' meta
        self.train_groups, self.val_groups = split_tasks(groups, self.val_fraction, self.seed)
        in_val = np.isin(keys, self.val_groups)
        tensors = {
            f: torch.from_numpy(np.ascontiguousarray(arrays(f))).to(dtype)
            for f, dtype in STONES_FIELDS.items()
        }
        # the training rows; those of the extra datasets extra_repeats times (each epoch sees them so often)
        source = np.repeat(np.arange(len(datasets)), [len(data) for data in datasets])
        repeats = np.where(source > 0, self.extra_repeats, 1) * ~in_val
        train_rows = torch.from_numpy(np.repeat(np.arange(len(keys)), repeats))
        self.train_set = TensorRows({f: t[train_rows] for f, t in tensors.items()})
        self.val_set = TensorRows({f: t[torch.from_numpy(in_val)] for f, t in tensors.items()})
        self.meta = dict(dataset.shards[0]["meta"])
        log.info(
            "stones data %s: split by %s, %d train / %d val samples (%d / %d groups)",
            " + ".join(str(r) for r in self.roots),
            self.split_by,
            len(self.train_set),
            len(self.val_set),
            len(self.train_groups),
            len(self.val_groups),
        )

    @property
    def n_stones(self) -> int:
        """N, the stones per sample."""
        assert self.train_set is not None, "call setup() first"
        return int(self.train_set.tensors["stones"].shape[1])

    def target_range(self) -> tuple[list[float], list[float]]:
        """The per-coordinate min and max (x, y, z, m, base frame) of the training split's targets."""
        assert self.train_set is not None, "call setup() first"
        target = self.train_set.tensors["target"].reshape(-1, 3)
        return target.min(0).values.tolist(), target.max(0).values.tolist()

    def train_dataloader(self) -> DataLoader:
        assert self.train_set is not None, "call setup() first"
        if self._train_batches is None:  # one generator for the whole fit: every epoch new orders
            self._train_batches = StoneBatches(
                self.train_set,
                batch_size=self.batch_size,
                seed=self.seed,
                shuffle_rows=True,
                shuffle_stones=self.shuffle_stones,
                fixed=False,
                stone_dropout=self.stone_dropout,
            )
            if self._train_generator_state is not None:
                self._train_batches.generator.set_state(self._train_generator_state)
        return DataLoader(self._train_batches, batch_size=None)

    def val_dataloader(self) -> DataLoader:
        assert self.val_set is not None, "call setup() first"
        batches = StoneBatches(
            self.val_set,
            batch_size=self.batch_size,
            seed=self.seed + 1,
            shuffle_rows=False,
            shuffle_stones=self.shuffle_stones,
            fixed=True,
        )
        return DataLoader(batches, batch_size=None)
