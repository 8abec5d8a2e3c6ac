"""Dataset shards: round trips, interrupted and concurrent writes, damaged files, mismatched fields."""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from contactplan.learning import shards as shards_module
from contactplan.learning.shards import (
    DamagedShardError,
    FieldSpec,
    ShardDataset,
    cleanup_partial,
    dataset_manifest,
    read_shard,
    shard_exists,
    write_shard,
)

S = 5  # contacts per mode


def sample_arrays(n: int, seed: int) -> dict[str, np.ndarray]:
    """Fields like those of MCTS samples: contact modes, features, action masks, visit counts."""
    rng = np.random.default_rng(seed)
    return {
        "modes": rng.integers(-1, 8, size=(n, S, 2), dtype=np.int8),
        "features": rng.standard_normal((n, 31)).astype(np.float32),
        "mask": rng.random((n, 7)) < 0.5,
        "value": rng.standard_normal(n),  # float64, no tail
        "visits": rng.integers(0, 1000, size=(n, 7), dtype=np.int64),
    }


def tmp_files(root: Path) -> list[Path]:
    return sorted(p for p in root.iterdir() if p.name.startswith(".tmp-"))


def assert_same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert set(a) == set(b)
    for field in a:
        assert a[field].dtype == b[field].dtype, field
        assert a[field].shape == b[field].shape, field
        np.testing.assert_array_equal(a[field], b[field], err_msg=field)


# ------------------------------------------------------------------------------------------ round trip


def test_write_read_round_trip(tmp_path: Path) -> None:
    arrays = sample_arrays(6, seed=0)
    path = write_shard(tmp_path, "shard-000", arrays, meta={"seed": 0, "problem": "cube"})
    assert path == tmp_path / "shard-000.npz"
    assert shard_exists(tmp_path, "shard-000")
    assert tmp_files(tmp_path) == []

    assert_same(read_shard(tmp_path, "shard-000"), arrays)

    entry = json.loads((tmp_path / "shard-000.json").read_text())
    assert entry["name"] == "shard-000"
    assert entry["n_samples"] == 6
    assert entry["meta"] == {"seed": 0, "problem": "cube"}
    assert entry["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
    assert entry["fields"] == {
        "modes": ["|i1", [S, 2]],
        "features": ["<f4", [31]],
        "mask": ["|b1", [7]],
        "value": ["<f8", []],
        "visits": ["<i8", [7]],
    }
    assert dataset_manifest(tmp_path) == [entry]


def test_zero_sample_shard_is_recorded(tmp_path: Path) -> None:
    write_shard(tmp_path, "empty", sample_arrays(0, seed=0))
    assert json.loads((tmp_path / "empty.json").read_text())["n_samples"] == 0
    read = read_shard(tmp_path, "empty")
    assert read["modes"].shape == (0, S, 2) and read["modes"].dtype == np.int8
    assert read["features"].shape == (0, 31)


def test_dataset_indexes_across_shards(tmp_path: Path) -> None:
    parts = {"b": sample_arrays(4, seed=1), "a": sample_arrays(3, seed=2), "c": sample_arrays(0, seed=3)}
    for name, arrays in parts.items():
        write_shard(tmp_path, name, arrays, meta={"seed": name})
    order = ["a", "b", "c"]  # sorted by name, whatever the order of writing

    ds = ShardDataset(tmp_path)
    assert len(ds) == 7
    assert [entry["name"] for entry in ds.shards] == order
    assert list(ds.offsets) == [0, 3, 7, 7]
    assert ds.fields["modes"] == FieldSpec(np.dtype(np.int8), (S, 2))
    assert ds.fields["value"] == FieldSpec(np.dtype(np.float64), ())
    for field in parts["a"]:
        expected = np.concatenate([parts[n][field] for n in order], axis=0)
        np.testing.assert_array_equal(ds.arrays(field), expected)
        assert ds.arrays(field).dtype == expected.dtype

    # The last sample of shard a, the first of shard b, and negative indices.
    for i, (shard, row) in {2: ("a", 2), 3: ("b", 0), 6: ("b", 3), -1: ("b", 3), -7: ("a", 0)}.items():
        sample = ds[i]
        assert ds.locate(i) == (shard, row)
        assert set(sample) == set(ds.fields)
        for field, spec in ds.fields.items():
            assert sample[field].shape == spec.shape and sample[field].dtype == spec.dtype
            np.testing.assert_array_equal(sample[field], parts[shard][field][row])
    for bad in (7, -8):
        with pytest.raises(IndexError):
            ds[bad]
    with pytest.raises(KeyError, match="unknown field 'nope'"):
        ds.arrays("nope")

    # A chosen subset, in the given order.
    sub = ShardDataset(tmp_path, shards=["b", "a"])
    assert len(sub) == 7 and sub.locate(0) == ("b", 0)
    np.testing.assert_array_equal(sub[4]["features"], parts["a"]["features"][0])
    with pytest.raises(FileNotFoundError, match="'zz'"):
        ShardDataset(tmp_path, shards=["a", "zz"])
    with pytest.raises(ValueError, match="more than once"):
        ShardDataset(tmp_path, shards=["a", "a"])


def test_empty_or_missing_folder_is_refused(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="does not exist"):
        ShardDataset(tmp_path / "nowhere")
    with pytest.raises(ValueError, match="no shards"):
        ShardDataset(tmp_path)


# ------------------------------------------------------------------------------------------ validation


@pytest.mark.parametrize("name", ["", ".hidden", "../up", "a/b", "a b", "é", ".tmp-x-host-1"])
def test_bad_shard_names_are_refused(tmp_path: Path, name: str) -> None:
    with pytest.raises(ValueError, match="bad shard name"):
        write_shard(tmp_path, name, sample_arrays(2, seed=0))
    assert not tmp_path.exists() or list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("arrays", "match"),
    [
        ({}, "at least one array"),
        ({"a": np.zeros(3), "b": np.zeros((4, 2))}, "number of samples"),
        ({"a": np.float32(1.0)}, "0-d"),
        ({"a": np.array([{}, {}], dtype=object)}, "dtype object"),
        ({"a/b": np.zeros(3)}, "bad field name"),
    ],
)
def test_bad_arrays_are_refused(tmp_path: Path, arrays: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        write_shard(tmp_path, "s", arrays)
    assert not shard_exists(tmp_path, "s")


def test_unserialisable_meta_writes_nothing(tmp_path: Path) -> None:
    with pytest.raises(TypeError, match="meta"):
        write_shard(tmp_path, "s", sample_arrays(2, seed=0), meta={"array": np.zeros(2)})
    assert not tmp_path.exists() or list(tmp_path.iterdir()) == []


def test_refuses_to_overwrite(tmp_path: Path) -> None:
    first = sample_arrays(3, seed=0)
    write_shard(tmp_path, "s", first)
    with pytest.raises(FileExistsError, match=str(tmp_path / "s.json")):
        write_shard(tmp_path, "s", sample_arrays(3, seed=1))
    assert_same(read_shard(tmp_path, "s"), first)
    assert tmp_files(tmp_path) == []


# ------------------------------------------------------------------------------------- interrupted writes


def test_failed_rename_of_the_entry_leaves_no_shard(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real_replace = os.replace

    def failing_replace(src, dst):
        if str(dst).endswith(".json"):
            raise OSError("disk full")
        real_replace(src, dst)

    monkeypatch.setattr(shards_module.os, "replace", failing_replace)
    with pytest.raises(OSError, match="disk full"):
        write_shard(tmp_path, "s", sample_arrays(3, seed=0))
    assert not shard_exists(tmp_path, "s")
    assert list(tmp_path.iterdir()) == []  # neither the final names nor temporary files
    assert dataset_manifest(tmp_path) == []

    monkeypatch.setattr(shards_module.os, "replace", real_replace)
    arrays = sample_arrays(3, seed=0)
    write_shard(tmp_path, "s", arrays)
    assert_same(read_shard(tmp_path, "s"), arrays)


def _killed_writer(root: Path, name: str) -> None:
    """Write a shard in a child process that dies (no clean-up) when it renames the entry."""
    real_replace = os.replace

    def die_on_entry(src, dst):
        if str(dst).endswith(".json"):
            os._exit(3)
        real_replace(src, dst)

    shards_module.os.replace = die_on_entry
    write_shard(root, name, sample_arrays(4, seed=0))


@pytest.fixture
def fork() -> multiprocessing.context.BaseContext:
    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("needs the fork start method")
    return multiprocessing.get_context("fork")


def test_killed_writer_leaves_no_shard_and_cleanup_removes_leftovers(tmp_path: Path, fork) -> None:
    child = fork.Process(target=_killed_writer, args=(tmp_path, "s"))
    child.start()
    child.join(timeout=60)
    assert child.exitcode == 3

    leftovers = tmp_files(tmp_path)
    assert [p.suffix for p in leftovers] == [".json"]  # the complete .npz was renamed, its entry was not
    assert not (tmp_path / "s.json").exists()
    assert not shard_exists(tmp_path, "s")
    assert dataset_manifest(tmp_path) == []
    with pytest.raises(FileNotFoundError, match="s.json"):
        read_shard(tmp_path, "s")

    # The resumed collection writes it; the clean-up removes the dead writer's temporary file.
    arrays = sample_arrays(4, seed=0)
    write_shard(tmp_path, "s", arrays)
    assert cleanup_partial(tmp_path) == leftovers
    assert tmp_files(tmp_path) == []
    assert_same(read_shard(tmp_path, "s"), arrays)
    assert cleanup_partial(tmp_path) == []


def test_cleanup_keeps_writes_in_progress(tmp_path: Path) -> None:
    host = shards_module._host()
    live = tmp_path / f".tmp-s1-{host}-{os.getpid()}.npz"  # this process: a write in progress
    other_host = tmp_path / ".tmp-s2-elsewhere-123.npz"
    unnamed = tmp_path / ".tmp-s3.json"
    shard = tmp_path / "keep.npz"
    for path in (live, other_host, unnamed, shard):
        path.write_bytes(b"partial")

    assert cleanup_partial(tmp_path) == []  # writers unknown and the files are fresh
    old = time.time() - 3600
    for path in (live, other_host, unnamed):
        os.utime(path, (old, old))
    assert cleanup_partial(tmp_path) == sorted([other_host, unnamed])
    assert live.exists() and shard.exists()
    assert cleanup_partial(tmp_path / "missing") == []


# ------------------------------------------------------------------------------------------ damaged shards


@pytest.fixture
def written(tmp_path: Path) -> Path:
    write_shard(tmp_path, "a", sample_arrays(5, seed=0))
    write_shard(tmp_path, "b", sample_arrays(5, seed=1))
    return tmp_path


def test_flipped_bytes_are_refused(written: Path) -> None:
    npz = written / "b.npz"
    data = bytearray(npz.read_bytes())
    data[len(data) // 2] ^= 0xFF
    npz.write_bytes(bytes(data))
    assert shard_exists(written, "b")  # same size: only the checksum can tell
    for load in (lambda: read_shard(written, "b"), lambda: ShardDataset(written)):
        with pytest.raises(DamagedShardError, match="sha256") as info:
            load()
        assert str(npz) in str(info.value) and info.value.path == npz


def test_truncated_npz_is_refused(written: Path) -> None:
    npz = written / "a.npz"
    npz.write_bytes(npz.read_bytes()[:-100])
    assert not shard_exists(written, "a")
    with pytest.raises(DamagedShardError, match="truncated") as info:
        read_shard(written, "a")
    assert str(npz) in str(info.value)
    with pytest.raises(DamagedShardError, match=str(npz)):
        ShardDataset(written)
    assert len(ShardDataset(written, shards=["b"])) == 5


def test_missing_npz_is_refused(written: Path) -> None:
    (written / "a.npz").unlink()
    assert not shard_exists(written, "a")
    assert [e["name"] for e in dataset_manifest(written)] == ["a", "b"]  # listed, so never skipped
    with pytest.raises(DamagedShardError, match="missing") as info:
        ShardDataset(written)
    assert info.value.path == written / "a.npz"


def test_edited_sample_count_is_refused(written: Path) -> None:
    entry_path = written / "a.json"
    entry = json.loads(entry_path.read_text())
    entry["n_samples"] = 4
    entry_path.write_text(json.dumps(entry))
    with pytest.raises(DamagedShardError, match="n_samples 4") as info:
        read_shard(written, "a")
    assert str(entry_path) in str(info.value)


def test_edited_dtype_is_refused(written: Path) -> None:
    entry_path = written / "a.json"
    entry = json.loads(entry_path.read_text())
    entry["fields"]["features"] = ["<f8", [31]]
    entry_path.write_text(json.dumps(entry))
    with pytest.raises(DamagedShardError, match="'features'") as info:
        read_shard(written, "a")
    assert info.value.path == entry_path


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("{not json", "not a readable JSON"),
        ("[1, 2]", "not a JSON object"),
        ('{"name": "a"}', "missing keys"),
        ("", "not a readable JSON"),
    ],
)
def test_unparsable_entry_is_refused(written: Path, text: str, match: str) -> None:
    entry_path = written / "a.json"
    entry_path.write_text(text)
    assert not shard_exists(written, "a")
    for load in (
        lambda: read_shard(written, "a"),
        lambda: dataset_manifest(written),
        lambda: ShardDataset(written),
    ):
        with pytest.raises(DamagedShardError, match=match) as info:
            load()
        assert str(entry_path) in str(info.value)


def test_entry_naming_another_shard_is_refused(written: Path) -> None:
    (written / "c.json").write_text((written / "a.json").read_text())
    with pytest.raises(DamagedShardError, match="names shard 'a', expected 'c'"):
        dataset_manifest(written)


def test_damaged_shard_is_rewritten_by_a_resumed_collection(written: Path, caplog) -> None:
    (written / "a.npz").unlink()
    arrays = sample_arrays(2, seed=9)
    with caplog.at_level("WARNING", logger="contactplan.learning.shards"):
        write_shard(written, "a", arrays)
    assert "replacing damaged shard" in caplog.text and "a.npz" in caplog.text
    assert_same(read_shard(written, "a"), arrays)


# ------------------------------------------------------------------------------------------ fields


@pytest.mark.parametrize(
    "change",
    [
        {"features": np.zeros((3, 30), np.float32)},  # another tail shape
        {"features": np.zeros((3, 31), np.float64)},  # another dtype
        {"extra": np.zeros(3, np.int8)},  # another field
    ],
)
def test_shards_with_different_fields_are_refused(tmp_path: Path, change: dict) -> None:
    write_shard(tmp_path, "first", sample_arrays(3, seed=0))
    write_shard(tmp_path, "second", {**sample_arrays(3, seed=1), **change})
    with pytest.raises(ValueError, match="shards 'first' and 'second'") as info:
        ShardDataset(tmp_path)
    assert "different fields" in str(info.value)
    assert next(iter(change)) in str(info.value)


# ------------------------------------------------------------------------------------------ concurrency


def _collect(root: Path, names: list[str]) -> None:
    for name in names:
        write_shard(root, name, sample_arrays(3, seed=int(name.split("-")[1])), meta={"pid": os.getpid()})


def test_concurrent_writers_give_the_union(tmp_path: Path, fork) -> None:
    groups = [[f"shard-{i}" for i in range(k, 12, 3)] for k in range(3)]
    workers = [fork.Process(target=_collect, args=(tmp_path, names)) for names in groups]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join(timeout=120)
    assert [w.exitcode for w in workers] == [0, 0, 0]

    manifest = dataset_manifest(tmp_path)
    assert [e["name"] for e in manifest] == sorted(f"shard-{i}" for i in range(12))
    assert len({e["meta"]["pid"] for e in manifest}) == 3
    assert tmp_files(tmp_path) == []
    ds = ShardDataset(tmp_path)
    assert len(ds) == 36
    name, row = ds.locate(20)
    np.testing.assert_array_equal(
        ds[20]["modes"], sample_arrays(3, seed=int(name.split("-")[1]))["modes"][row]
    )


def test_import_does_not_load_torch() -> None:
    code = "import sys, contactplan.learning.shards; sys.exit('torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
