"""The Lightning data module over a dataset of cube search samples (``job=collect``'s shards)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import lightning.pytorch as pl
import numpy as np
import torch
from torch import Tensor
from torch.utils.data import BatchSampler, DataLoader, RandomSampler, SequentialSampler

from contactplan.learning.shards import ShardDataset

__all__ = [
    "FIELD_DTYPES",
    "POLICY_FIELDS",
    "SUBSETS",
    "CubeSearchDataModule",
    "TensorRows",
    "select_rows",
    "split_tasks",
]

#: The fields a model or a loss reads, and their torch dtypes (the other fields of a shard are left out).
FIELD_DTYPES: dict[str, torch.dtype] = {
    "mode_ids": torch.long,
    "n_modes": torch.long,
    "pose": torch.float32,
    "goal": torch.float32,
    "progress": torch.float32,
    "legal": torch.bool,
    "policy": torch.float32,
    "value": torch.float32,
    "visits": torch.long,
    "feasible": torch.long,
}

#: ``all``: every row (the classifier; its loss ignores unlabelled rows); ``labelled``: feasible != -1;
#: ``feasible``: feasible == 1 and at least one legal mode (the policy-value net: positive nodes only).
SUBSETS = ("all", "labelled", "feasible")

#: The dataset fields that can serve as the policy target (``CubeSearchDataModule(policy_field=...)``).
POLICY_FIELDS = ("policy", "policy_plans")


class TensorRows(torch.utils.data.Dataset):
    """Rows of a dict of equally long tensors; ``rows[list of indices]`` is a whole batch (a dict)."""

    def __init__(self, tensors: dict[str, Tensor]) -> None:
        lengths = {len(t) for t in tensors.values()}
        if len(lengths) != 1:
            raise ValueError(f"tensors of different lengths: { {k: len(t) for k, t in tensors.items()} }")
        self.tensors = tensors
        self.n = lengths.pop()

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, index: Any) -> dict[str, Tensor]:
        index = torch.as_tensor(index, dtype=torch.long)
        return {key: t[index] for key, t in self.tensors.items()}


def split_tasks(names: Sequence[str], val_fraction: float, seed: int) -> tuple[list[str], list[str]]:
    """Split shard (task) names into train and validation, seeded: ``round(val_fraction * n)`` tasks (at
    least 1, at most n - 1) go to validation. Both lists come back sorted."""
    names = sorted(names)
    if len(names) < 2:
        raise ValueError(f"a split by task needs at least 2 shards, got {len(names)}")
    if not 0.0 < val_fraction < 1.0:
        raise ValueError(f"val_fraction must be in (0, 1), got {val_fraction!r}")
    n_val = min(max(1, round(val_fraction * len(names))), len(names) - 1)
    order = np.random.default_rng(np.random.SeedSequence([seed, 7741])).permutation(len(names))
    val = sorted(names[i] for i in order[:n_val])
    train = sorted(names[i] for i in order[n_val:])
    return train, val


def select_rows(arrays: dict[str, np.ndarray], subset: str) -> np.ndarray:
    """The row indices of ``subset`` (one of :data:`SUBSETS`) in a dict of field arrays."""
    n = len(next(iter(arrays.values())))
    if subset == "all":
        return np.arange(n)
    feasible = arrays["feasible"]
    if subset == "labelled":
        return np.flatnonzero(feasible >= 0)
    if subset == "feasible":
        return np.flatnonzero((feasible == 1) & arrays["legal"].any(axis=1))
    raise ValueError(f"unknown subset {subset!r}; one of {', '.join(SUBSETS)}")


def _tensors(dataset: ShardDataset, rows: np.ndarray, policy_field: str = "policy") -> dict[str, Tensor]:
    """The :data:`FIELD_DTYPES` tensors of ``rows``; the batch key ``policy`` holds ``policy_field``."""
    source = {f: policy_field if f == "policy" else f for f in FIELD_DTYPES}
    missing = sorted({src for src in source.values() if src not in dataset.fields})
    if missing:
        raise ValueError(f"dataset {dataset.root} lacks the fields {missing} (has {sorted(dataset.fields)})")
    return {
        f: torch.from_numpy(np.ascontiguousarray(dataset.arrays(source[f])[rows])).to(dtype)
        for f, dtype in FIELD_DTYPES.items()
    }


class CubeSearchDataModule(pl.LightningDataModule):
    """Train and validation batches of a cube search dataset, split by task (whole shards).

    Every shard of ``root`` is one task; ``split_tasks`` puts a seeded ``val_fraction`` of them in the
    validation set, so no state of a validation task is seen in training. The rows of ``subset`` are
    converted once to tensors (:data:`FIELD_DTYPES`) and served as dict batches: the training batches in
    a seeded random order (the same order for the same seed), the validation batches in order.

    Args:
        root: the dataset folder (its ``checks/`` subfolder is not read).
        subset: ``all`` | ``labelled`` | ``feasible`` (:data:`SUBSETS`).
        val_fraction: the fraction of tasks held out, in (0, 1).
        batch_size: rows per batch.
        num_workers: DataLoader workers (0: in the main process; the batches are slices of tensors).
        seed: the split's and the shuffling's seed.
        shards: the shard names to use (default: every shard of ``root``).
        policy_field: the dataset field served as the batch's ``policy`` target: ``policy`` (the normalised
            visit counts, SPEC) or ``policy_plans`` (the next modes of the feasible checked plans below).
    """

    def __init__(
        self,
        root: str | Path,
        *,
        subset: str = "all",
        val_fraction: float = 0.2,
        batch_size: int = 128,
        num_workers: int = 0,
        seed: int = 0,
        shards: Sequence[str] | None = None,
        policy_field: str = "policy",
    ) -> None:
        super().__init__()
        if subset not in SUBSETS:
            raise ValueError(f"unknown subset {subset!r}; one of {', '.join(SUBSETS)}")
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size!r}")
        self.root = Path(root)
        self.subset = subset
        self.val_fraction = float(val_fraction)
        self.batch_size = int(batch_size)
        self.num_workers = int(num_workers)
        self.seed = int(seed)
        self.shard_names = None if shards is None else list(shards)
        if policy_field not in POLICY_FIELDS:
            raise ValueError(f"unknown policy_field {policy_field!r}; one of {', '.join(POLICY_FIELDS)}")
        self.policy_field = policy_field
        self.encoding: dict[str, Any] | None = None
        self.train_tasks: list[str] = []
        self.val_tasks: list[str] = []
        self.train_set: TensorRows | None = None
        self.val_set: TensorRows | None = None

    def setup(self, stage: str | None = None) -> None:
        if self.train_set is not None:
            return
        dataset = ShardDataset(self.root, shards=self.shard_names)
        names = [entry["name"] for entry in dataset.shards]
        self.train_tasks, self.val_tasks = split_tasks(names, self.val_fraction, self.seed)
        val_names = set(self.val_tasks)
        shard_of_row = np.repeat(np.arange(len(names)), np.diff(dataset.offsets))
        in_val = np.isin(shard_of_row, [k for k, n in enumerate(names) if n in val_names])
        keep = np.zeros(len(dataset), dtype=bool)
        keep[select_rows({f: dataset.arrays(f) for f in ("feasible", "legal")}, self.subset)] = True
        train_rows, val_rows = np.flatnonzero(keep & ~in_val), np.flatnonzero(keep & in_val)
        for rows, split in ((train_rows, "training"), (val_rows, "validation")):
            if len(rows) == 0:
                raise ValueError(
                    f"dataset {self.root}: no {self.subset!r} rows in the {split} tasks "
                    f"({len(self.train_tasks)} train / {len(self.val_tasks)} val tasks)"
                )
        self.train_set = TensorRows(_tensors(dataset, train_rows, self.policy_field))
        self.val_set = TensorRows(_tensors(dataset, val_rows, self.policy_field))
        encodings = {json.dumps(e["meta"].get("encoding"), sort_keys=True) for e in dataset.shards}
        if len(encodings) > 1:
            raise ValueError(f"dataset {self.root}: shards of different encodings {sorted(encodings)}")
        self.encoding = json.loads(encodings.pop())

    def _loader(self, rows: TensorRows, *, shuffle: bool) -> DataLoader:
        if shuffle:
            sampler: Any = RandomSampler(rows, generator=torch.Generator().manual_seed(self.seed))
        else:
            sampler = SequentialSampler(rows)
        batches = BatchSampler(sampler, self.batch_size, drop_last=False)
        # batch_size=None: each index the sampler yields is a whole batch's list of rows
        return DataLoader(rows, sampler=batches, batch_size=None, num_workers=self.num_workers)

    def train_dataloader(self) -> DataLoader:
        assert self.train_set is not None, "call setup() first"
        return self._loader(self.train_set, shuffle=True)

    def val_dataloader(self) -> DataLoader:
        assert self.val_set is not None, "call setup() first"
        return self._loader(self.val_set, shuffle=False)

    def class_counts(self) -> tuple[int, int]:
        """(negatives, positives) among the labelled rows of the training split."""
        assert self.train_set is not None, "call setup() first"
        labels = self.train_set.tensors["feasible"]
        return int((labels == 0).sum()), int((labels == 1).sum())

    def pos_weight(self) -> float:
        """Class-balanced BCE weight of the positives: negatives / positives of the training split (1 when
        a class is missing)."""
        neg, pos = self.class_counts()
        return neg / pos if neg and pos else 1.0
