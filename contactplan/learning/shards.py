"""Datasets of search samples as folders of shards: one ``.npz`` of arrays and one ``.json`` entry each."""

from __future__ import annotations

import hashlib
import json
import logging
import operator
import os
import re
import socket
import time
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

log = logging.getLogger(__name__)

__all__ = [
    "FORMAT_VERSION",
    "DamagedShardError",
    "FieldSpec",
    "ShardDataset",
    "cleanup_partial",
    "dataset_manifest",
    "read_shard",
    "shard_exists",
    "write_shard",
]

#: Version of the manifest entry written beside each shard (``"version"`` in the ``.json``).
FORMAT_VERSION = 1

# A shard or field name: no path separators, no leading dot (hidden files and temporary files start
# with one, so a shard name can never be mistaken for a write in progress).
_NAME = re.compile(r"[A-Za-z0-9_\-][A-Za-z0-9_.\-]*")
_TMP_PREFIX = ".tmp-"
_SHA256 = re.compile(r"[0-9a-f]{64}")
_ENTRY_KEYS = ("version", "name", "n_samples", "fields", "sha256", "n_bytes", "meta")
_CHUNK = 1 << 20


class DamagedShardError(ValueError):
    """A shard whose files are missing, truncated, unparsable or disagree with its manifest entry.

    The message names the file and what is wrong with it; ``path`` holds the file.
    """

    def __init__(self, path: Path, problem: str) -> None:
        super().__init__(f"damaged shard file {path}: {problem}")
        self.path = Path(path)
        self.problem = problem


class FieldSpec(NamedTuple):
    """What one field holds per sample: its dtype and the shape after the sample axis."""

    dtype: np.dtype
    shape: tuple[int, ...]


# --------------------------------------------------------------------------------------------- writing


def write_shard(
    root: Path, name: str, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any] | None = None
) -> Path:
    """Write one shard into a dataset folder, atomically.

    The arrays go to ``root/<name>.npz`` (uncompressed, no pickles) and the manifest entry to
    ``root/<name>.json``; each is written under a temporary name (``.tmp-<name>-<host>-<pid>.npz`` /
    ``.json``) and renamed when complete, the ``.npz`` first, so that a file under a final name is always
    complete and the shard counts only once its ``.json`` is in place. Writers of different shards need no
    coordination: each shard has its own entry and there is no shared file.

    Args:
        root: the dataset folder; created if missing.
        name: the shard name: letters, digits, ``_``, ``-`` and ``.``, not starting with ``.``.
        arrays: field name -> array of shape ``(N, ...)``, one row per sample along axis 0, the same ``N``
            (which may be 0) for every field. Any fixed-size dtype (numbers, bool, fixed-width strings);
            object and structured dtypes are refused. Field names follow the rule for shard names.
        meta: JSON-serialisable information stored in the entry (seed, problem, search settings, ...).

    Returns:
        The path of the ``.npz``.

    Raises:
        ValueError: a bad name, no arrays, a 0-d array, unequal first dimensions or an unsupported dtype.
        TypeError: ``meta`` is not JSON-serialisable.
        FileExistsError: a complete shard of this name is already in ``root`` (a resumed collection
            skips the shards that :func:`shard_exists` reports).
    """
    root = Path(root)
    _check_name(name, "shard name")
    columns = _check_arrays(name, arrays)
    n_samples = next(iter(columns.values())).shape[0]
    meta_dict = dict(meta) if meta is not None else {}
    try:
        json.dumps(meta_dict)
    except (TypeError, ValueError) as error:
        raise TypeError(f"shard {name!r}: meta is not JSON-serialisable: {error}") from error

    npz_path, json_path = _paths(root, name)
    if shard_exists(root, name):
        raise FileExistsError(f"shard {name!r} already exists: {json_path} (remove it to write it again)")
    if json_path.exists():
        # Only a sidecar damaged after it was written gets here; the shard is written again from scratch.
        log.warning("replacing damaged shard %s: %s", json_path, _damage(root, name))

    root.mkdir(parents=True, exist_ok=True)
    tag = f"{_TMP_PREFIX}{name}-{_host()}-{os.getpid()}"
    tmp_npz, tmp_json = root / f"{tag}.npz", root / f"{tag}.json"
    renamed_npz = False
    try:
        with open(tmp_npz, "wb") as fh:
            with zipfile.ZipFile(fh, mode="w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
                for field, array in columns.items():
                    with zf.open(f"{field}.npy", mode="w", force_zip64=True) as member:
                        np.lib.format.write_array(member, array, allow_pickle=False)
            fh.flush()
            os.fsync(fh.fileno())
        entry = {
            "version": FORMAT_VERSION,
            "name": name,
            "n_samples": int(n_samples),
            "fields": {f: [a.dtype.str, list(a.shape[1:])] for f, a in columns.items()},
            "sha256": _sha256(tmp_npz),
            "n_bytes": tmp_npz.stat().st_size,
            "meta": meta_dict,
        }
        with open(tmp_json, "w", encoding="utf-8") as fh:
            json.dump(entry, fh, indent=2)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp_npz, npz_path)
        renamed_npz = True
        os.replace(tmp_json, json_path)
    except BaseException:
        # A failed write leaves nothing behind; a killed one leaves temporary files (cleanup_partial)
        # and at most a complete .npz with no .json, which is not a shard and is replaced by the rerun.
        for leftover in (tmp_npz, tmp_json, *((npz_path,) if renamed_npz else ())):
            leftover.unlink(missing_ok=True)
        raise
    _fsync_dir(root)
    return npz_path


def shard_exists(root: Path, name: str) -> bool:
    """Whether ``root`` holds a complete shard ``name``.

    Complete means: the ``.json`` is present and parses as this shard's entry, and the ``.npz`` is present
    with the size that the entry records. The checksum is not computed here (:func:`read_shard` does).

    Args:
        root: the dataset folder.
        name: the shard name.

    Returns:
        True for a complete shard; False when either file is missing or the entry does not parse.
    """
    return _damage(Path(root), name) is None


def cleanup_partial(root: Path, *, stale_after_s: float = 600.0) -> list[Path]:
    """Remove the temporary files of shard writes that were interrupted (``.tmp-*.npz`` / ``.tmp-*.json``).

    A temporary file written on this host by a process that is no longer running is removed at once; one
    whose writer is still running is kept. On a folder shared between hosts (a SLURM multirun) the writer
    of a file from another host cannot be checked, so such a file (or one whose name does not say its
    writer) is removed only once it has not been modified for ``stale_after_s`` seconds.

    Args:
        root: the dataset folder; a missing folder has nothing to remove.
        stale_after_s: age in seconds after which a temporary file of an unknown writer is removed.

    Returns:
        The removed paths, sorted.
    """
    root = Path(root)
    if not root.is_dir():
        return []
    host, now, removed = _host(), time.time(), []
    for path in sorted(root.iterdir()):
        if not (path.name.startswith(_TMP_PREFIX) and path.suffix in (".npz", ".json") and path.is_file()):
            continue
        parts = path.stem.rsplit("-", 2)
        if len(parts) == 3 and parts[1] == host and parts[2].isdigit():
            if _pid_alive(int(parts[2])):
                continue
        else:
            try:
                if now - path.stat().st_mtime < stale_after_s:
                    continue
            except FileNotFoundError:  # its writer renamed it meanwhile
                continue
        try:
            path.unlink()
        except FileNotFoundError:
            continue
        removed.append(path)
    return removed


# --------------------------------------------------------------------------------------------- reading


def dataset_manifest(root: Path) -> list[dict[str, Any]]:
    """The manifest of a dataset: every shard's entry (the union of the ``.json`` sidecars), sorted by name.

    Each entry is ``{"version", "name", "n_samples", "fields": {field: [dtype str, [tail shape]]},
    "sha256", "n_bytes", "meta"}``. Temporary files of writes in progress are not shards and are left out.

    Args:
        root: the dataset folder; it must hold only shards.

    Returns:
        The entries, sorted by ``name``.

    Raises:
        FileNotFoundError: ``root`` is not a folder.
        DamagedShardError: a sidecar does not parse as a shard entry.
    """
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"dataset folder {root} does not exist")
    entries = []
    for path in root.glob("*.json"):
        if path.name.startswith("."):
            continue
        entries.append(_load_entry(path, path.stem))
    return sorted(entries, key=lambda entry: entry["name"])


def read_shard(root: Path, name: str) -> dict[str, np.ndarray]:
    """Read one shard's arrays and check them against its manifest entry.

    Args:
        root: the dataset folder.
        name: the shard name.

    Returns:
        Field name -> array of shape ``(n_samples, *tail)`` with the dtype that the entry records.

    Raises:
        FileNotFoundError: the shard has no ``.json`` (it was never completed).
        DamagedShardError: the entry does not parse, the ``.npz`` is missing, truncated or unreadable, its
            sha256 differs from the entry's, or its fields, dtypes, shapes or sample count differ.
    """
    root = Path(root)
    _check_name(name, "shard name")
    npz_path, json_path = _paths(root, name)
    if not json_path.exists():
        raise FileNotFoundError(f"no shard {name!r} in {root}: {json_path} does not exist")
    return _read_checked(npz_path, json_path, _load_entry(json_path, name))


class ShardDataset:
    """The samples of several shards as one map-style dataset (NumPy arrays; a torch DataLoader can wrap it).

    All shards are read and checked when the dataset is built and their arrays concatenated per field
    (eager: meant for datasets of up to a few hundred MB). Sample ``i`` lies in shard ``k`` where
    ``offsets[k] <= i < offsets[k + 1]``.

    Attributes:
        root: the dataset folder.
        shards: the manifest entries of the shards used, in the order of their samples.
        fields: field name -> :class:`FieldSpec` (dtype, per-sample shape), the same for every shard.
        offsets: cumulative sample counts, shape ``(n_shards + 1,)``, int64, starting at 0.
    """

    def __init__(self, root: Path, *, shards: Sequence[str] | None = None) -> None:
        """Read and check the shards.

        Args:
            root: the dataset folder.
            shards: names of the shards to use, in this order; all shards of the folder, sorted by name,
                when None.

        Raises:
            FileNotFoundError: ``root`` is missing or a named shard has no ``.json``.
            ValueError: no shards, a name given twice, or two shards whose fields differ (naming both).
            DamagedShardError: a shard fails the checks of :func:`read_shard`.
        """
        self.root = Path(root)
        if shards is None:
            entries = dataset_manifest(self.root)
        else:
            if isinstance(shards, str):
                raise TypeError("shards must be a sequence of shard names, not a single string")
            names = list(shards)
            duplicated = sorted({n for n in names if names.count(n) > 1})
            if duplicated:
                raise ValueError(f"shards named more than once: {duplicated}")
            entries = []
            for shard in names:
                _check_name(shard, "shard name")
                json_path = _paths(self.root, shard)[1]
                if not json_path.exists():
                    raise FileNotFoundError(f"no shard {shard!r} in {self.root}: {json_path} does not exist")
                entries.append(_load_entry(json_path, shard))
        if not entries:
            raise ValueError(f"no shards in dataset folder {self.root}")

        first = entries[0]
        for entry in entries[1:]:
            if entry["fields"] != first["fields"]:
                raise ValueError(
                    f"shards {first['name']!r} and {entry['name']!r} in {self.root} have different fields: "
                    f"{_fields_diff(first['fields'], entry['fields'])}"
                )
        self.shards: list[dict[str, Any]] = entries
        self.fields: dict[str, FieldSpec] = {
            field: FieldSpec(np.dtype(dtype), tuple(tail)) for field, (dtype, tail) in first["fields"].items()
        }
        self.offsets = np.cumsum([0] + [entry["n_samples"] for entry in entries], dtype=np.int64)

        parts: dict[str, list[np.ndarray]] = {field: [] for field in self.fields}
        for entry in entries:
            npz_path, json_path = _paths(self.root, entry["name"])
            for field, array in _read_checked(npz_path, json_path, entry).items():
                parts[field].append(array)
        self._arrays = {field: np.concatenate(chunks, axis=0) for field, chunks in parts.items()}

    def __len__(self) -> int:
        return int(self.offsets[-1])

    def __getitem__(self, index: int) -> dict[str, np.ndarray]:
        """One sample: field name -> array of the field's per-sample shape (a view; copy to modify)."""
        i = operator.index(index)
        n = len(self)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError(f"sample index {index} out of range for a dataset of {n} samples")
        return {field: array[i] for field, array in self._arrays.items()}

    def arrays(self, field: str) -> np.ndarray:
        """All samples of one field, concatenated over the shards: shape ``(len(self), *tail)``.

        Raises:
            KeyError: an unknown field (the message lists the fields).
        """
        if field not in self._arrays:
            raise KeyError(f"unknown field {field!r}; the dataset has {sorted(self._arrays)}")
        return self._arrays[field]

    def locate(self, index: int) -> tuple[str, int]:
        """The shard that holds sample ``index`` and the sample's row in it."""
        i = operator.index(index)
        if i < 0:
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError(f"sample index {index} out of range for a dataset of {len(self)} samples")
        k = int(np.searchsorted(self.offsets, i, side="right")) - 1
        return self.shards[k]["name"], i - int(self.offsets[k])

    def __repr__(self) -> str:
        return f"ShardDataset({str(self.root)!r}, shards={len(self.shards)}, samples={len(self)})"


# --------------------------------------------------------------------------------------------- helpers


def _paths(root: Path, name: str) -> tuple[Path, Path]:
    return root / f"{name}.npz", root / f"{name}.json"


def _check_name(name: str, what: str) -> None:
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ValueError(f"bad {what} {name!r}: use letters, digits, '_', '-' and '.', not starting with '.'")


def _check_arrays(name: str, arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    if not isinstance(arrays, Mapping) or not arrays:
        raise ValueError(f"shard {name!r}: give at least one array (a mapping of field name -> array)")
    columns: dict[str, np.ndarray] = {}
    for field, value in arrays.items():
        _check_name(field, f"field name in shard {name!r}")
        array = np.asarray(value)
        if array.ndim == 0:
            raise ValueError(f"shard {name!r}: field {field!r} is 0-d; samples run along axis 0")
        if array.dtype.hasobject or array.dtype.names is not None or array.dtype.kind == "V":
            raise ValueError(
                f"shard {name!r}: field {field!r} has dtype {array.dtype}; use numeric, bool or "
                "fixed-width string arrays"
            )
        columns[field] = array
    lengths = {field: array.shape[0] for field, array in columns.items()}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"shard {name!r}: fields differ in their number of samples (axis 0): {lengths}")
    return columns


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def _load_entry(json_path: Path, name: str) -> dict[str, Any]:
    """Parse and check one sidecar; any problem is a DamagedShardError naming it."""
    try:
        entry = json.loads(json_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DamagedShardError(json_path, "the file is missing") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise DamagedShardError(json_path, f"not a readable JSON file ({error})") from error
    if not isinstance(entry, dict):
        raise DamagedShardError(json_path, "not a JSON object")
    missing = [key for key in _ENTRY_KEYS if key not in entry]
    if missing:
        raise DamagedShardError(json_path, f"missing keys {missing}")
    if entry["version"] != FORMAT_VERSION:
        raise DamagedShardError(json_path, f"version {entry['version']!r}, expected {FORMAT_VERSION}")
    if entry["name"] != name:
        raise DamagedShardError(json_path, f"names shard {entry['name']!r}, expected {name!r}")
    for key in ("n_samples", "n_bytes"):
        value = entry[key]
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise DamagedShardError(json_path, f"{key} is {value!r}, expected an integer >= 0")
    if not isinstance(entry["sha256"], str) or not _SHA256.fullmatch(entry["sha256"]):
        raise DamagedShardError(json_path, f"sha256 is {entry['sha256']!r}, expected 64 hex digits")
    if not isinstance(entry["meta"], dict):
        raise DamagedShardError(json_path, "meta is not a JSON object")
    fields = entry["fields"]
    if not isinstance(fields, dict) or not fields:
        raise DamagedShardError(json_path, "fields is not a non-empty JSON object")
    for field, spec in fields.items():
        ok = (
            isinstance(spec, list)
            and len(spec) == 2
            and isinstance(spec[0], str)
            and isinstance(spec[1], list)
        )
        ok = ok and all(isinstance(d, int) and not isinstance(d, bool) and d >= 0 for d in spec[1])
        if ok:
            try:
                np.dtype(spec[0])
            except TypeError:
                ok = False
        if not ok:
            raise DamagedShardError(
                json_path, f"field {field!r} is {spec!r}, expected [dtype string, [tail shape]]"
            )
    return entry


def _damage(root: Path, name: str) -> str | None:
    """What keeps shard ``name`` from being complete, or None when it is (no checksum)."""
    npz_path, json_path = _paths(root, name)
    if not json_path.exists():
        return f"{json_path} is missing"
    try:
        entry = _load_entry(json_path, name)
    except DamagedShardError as error:
        return str(error)
    try:
        size = npz_path.stat().st_size
    except FileNotFoundError:
        return f"{npz_path} is missing"
    if size != entry["n_bytes"]:
        return f"{npz_path} has {size} bytes, the entry records {entry['n_bytes']}"
    return None


def _read_checked(npz_path: Path, json_path: Path, entry: dict[str, Any]) -> dict[str, np.ndarray]:
    # Size and checksum failures are the .npz's; a disagreement past a matching checksum is the entry's.
    try:
        size = npz_path.stat().st_size
    except FileNotFoundError:
        raise DamagedShardError(npz_path, "the file is missing (its .json is present)") from None
    if size != entry["n_bytes"]:
        raise DamagedShardError(
            npz_path, f"{size} bytes, the entry records {entry['n_bytes']} (truncated or replaced)"
        )
    digest = _sha256(npz_path)
    if digest != entry["sha256"]:
        raise DamagedShardError(npz_path, f"sha256 {digest} differs from the entry's {entry['sha256']}")
    try:
        with np.load(npz_path, allow_pickle=False) as npz:
            arrays = {field: npz[field] for field in npz.files}
    except Exception as error:  # any failure to decode is damage, reported by its file
        raise DamagedShardError(npz_path, f"unreadable .npz ({type(error).__name__}: {error})") from error
    if set(arrays) != set(entry["fields"]):
        raise DamagedShardError(
            json_path, f"records fields {sorted(entry['fields'])}, but {npz_path.name} holds {sorted(arrays)}"
        )
    out = {}
    for field, (dtype, tail) in entry["fields"].items():
        array = arrays[field]
        expected = (entry["n_samples"], *tail)
        if array.dtype.str != dtype or array.shape != expected:
            raise DamagedShardError(
                json_path,
                f"records field {field!r} as {dtype} {expected} (n_samples {entry['n_samples']}), "
                f"but {npz_path.name} holds {array.dtype.str} {array.shape}",
            )
        out[field] = array
    return out


def _fields_diff(a: dict[str, list], b: dict[str, list]) -> str:
    problems = []
    for field in sorted(set(a) | set(b)):
        if field not in b:
            problems.append(f"{field!r} only in the first")
        elif field not in a:
            problems.append(f"{field!r} only in the second")
        elif a[field] != b[field]:
            problems.append(f"{field!r} is {a[field]} vs {b[field]}")
    return "; ".join(problems)


def _host() -> str:
    # Part of temporary names, parsed back by cleanup_partial: keep only characters that cannot be '-'.
    return re.sub(r"[^A-Za-z0-9]", "_", socket.gethostname()) or "host"


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    except OSError:
        return False
    return True


def _fsync_dir(root: Path) -> None:
    # Make the renames durable; not every platform or file system can open a directory.
    try:
        fd = os.open(root, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
