"""Plan files on disk: the atomic JSON writer, the reader with its key check, and their errors."""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["PlanFormatError", "OptionalKey", "save_plan", "load_plan", "plain"]


class PlanFormatError(ValueError):
    """A plan file that cannot be read as a plan: not JSON, wrong schema id, missing key, NaN."""


class OptionalKey:
    """Marks an optional key in a required-keys specification (see ``REQUIRED_KEYS`` of the formats)."""

    def __init__(self, spec: Any) -> None:
        self.spec = spec


def _schemas() -> dict[str, dict[str, Any]]:
    """Schema id -> required keys, of every plan format (imported here: the formats import this module)."""
    from contactplan.plans import manipulation, stepping_stones

    return {
        manipulation.MANIPULATION_SCHEMA: manipulation.REQUIRED_KEYS,
        stepping_stones.STEPPING_STONES_SCHEMA: stepping_stones.REQUIRED_KEYS,
    }


def join(path: str, key: str | int) -> str:
    """The key path of ``key`` below ``path``: ``contacts[2][0].force``."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def plain(value: Any) -> Any:
    """Numpy arrays and scalars (nested in mappings, lists and tuples) as plain Python lists and numbers."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def _to_jsonable(obj: Any, path: str) -> Any:
    """Converts numpy values to plain Python, refusing NaN and infinities with the key path."""
    if isinstance(obj, np.ndarray):
        obj = obj.tolist()
    elif isinstance(obj, np.generic):
        obj = obj.item()
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, int):
        return obj
    if isinstance(obj, float):
        if not math.isfinite(obj):
            raise ValueError(
                f"plan value at '{path or '<root>'}' is {obj!r}: JSON plan files refuse NaN and inf"
            )
        return obj
    if isinstance(obj, dict):
        out = {}
        for key, value in obj.items():
            if not isinstance(key, str):
                raise TypeError(f"plan key {key!r} at '{path or '<root>'}' is not a string")
            out[key] = _to_jsonable(value, join(path, key))
        return out
    if isinstance(obj, (list, tuple)):
        return [_to_jsonable(value, join(path, i)) for i, value in enumerate(obj)]
    raise TypeError(
        f"plan value at '{path or '<root>'}' has type {type(obj).__name__}, not JSON-serialisable"
    )


def save_plan(plan: dict, path: str | os.PathLike) -> Path:
    """Writes a plan as JSON, atomically.

    Numpy arrays and scalars become lists and Python numbers. The file is written to a temporary name in the
    same folder and renamed, so a reader never sees a partial file. Parent folders are created.

    Args:
        plan: the plan (any JSON-like mapping; its content is not checked here, see ``check_plan``).
        path: destination file.

    Returns:
        The path written.

    Raises:
        ValueError: a value is NaN or infinite (the message names its key path, such as
            ``contacts[2][0].force[1]``).
        TypeError: a value is not JSON-serialisable.
    """
    data = _to_jsonable(plan, "")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(data, f, indent=1, allow_nan=False)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _check_keys(value: Any, spec: Any, path: str, file: str) -> None:
    """Required keys: a dict maps key -> spec of its value; [spec] is a list whose every item follows spec;
    None accepts any value; OptionalKey(spec) may be absent."""
    if isinstance(spec, OptionalKey):
        spec = spec.spec
    if spec is None:
        return
    if isinstance(spec, dict):
        if not isinstance(value, dict):
            raise PlanFormatError(f"{file}: '{path}' must be a JSON object, got {type(value).__name__}")
        for key, sub in spec.items():
            sub_path = join(path, key)
            if key not in value:
                if isinstance(sub, OptionalKey):
                    continue
                raise PlanFormatError(f"{file}: missing required key '{sub_path}'")
            _check_keys(value[key], sub, sub_path, file)
    elif isinstance(spec, list):
        if not isinstance(value, list):
            raise PlanFormatError(f"{file}: '{path}' must be a JSON list, got {type(value).__name__}")
        for i, item in enumerate(value):
            _check_keys(item, spec[0], join(path, i), file)


def _find_nonfinite(value: Any, path: str) -> str | None:
    if isinstance(value, float) and not math.isfinite(value):
        return path or "<root>"
    if isinstance(value, dict):
        items = value.items()
    elif isinstance(value, list):
        items = enumerate(value)
    else:
        return None
    for key, sub in items:
        found = _find_nonfinite(sub, join(path, key))
        if found:
            return found
    return None


def load_plan(path: str | os.PathLike, *, schema: str | None = None) -> dict:
    """Reads a plan file and checks its schema id and required keys (not the rules: see ``check_plan``).

    Args:
        path: a JSON plan file.
        schema: if given, the schema id the file must have; otherwise either known schema.

    Returns:
        The plan as a dict (JSON types: lists, floats, ints, None).

    Raises:
        PlanFormatError: naming the file and the problem (unreadable, not JSON, not an object, wrong or
            missing schema id, missing required key with its path such as ``task.initial_pose``, NaN).
    """
    schemas = _schemas()
    file = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise PlanFormatError(f"{file}: cannot read the plan file: {err}") from err
    try:
        plan = json.loads(text)
    except json.JSONDecodeError as err:
        raise PlanFormatError(f"{file}: not a JSON file ({err})") from err
    if not isinstance(plan, dict):
        raise PlanFormatError(f"{file}: a plan must be a JSON object, got {type(plan).__name__}")
    if "schema" not in plan:
        raise PlanFormatError(f"{file}: missing required key 'schema' (one of {sorted(schemas)})")
    found = plan["schema"]
    allowed = [schema] if schema is not None else sorted(schemas)
    if found not in allowed or found not in schemas:
        raise PlanFormatError(f"{file}: schema id {found!r} is not one of {allowed}")
    _check_keys(plan, schemas[found], "", file)
    bad = _find_nonfinite(plan, "")
    if bad:
        raise PlanFormatError(f"{file}: non-finite number (NaN or inf) at '{bad}'")
    return plan
