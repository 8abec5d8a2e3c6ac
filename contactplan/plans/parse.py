"""Reading a plan's numbers for the checkers: arrays of a given shape, 3-vectors, too-broken plans."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["Malformed", "as_array", "vec3"]


class Malformed(Exception):
    """A plan whose structure is too broken to check its rules (the message starts with a rule tag)."""


def as_array(value: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    """``value`` as a finite float array of ``shape``; a leading -1 in ``shape`` accepts any length.

    Raises:
        Malformed: ``[shape]`` (not numbers, wrong shape) or ``[finite]`` (NaN, inf), naming ``name``.
    """
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise Malformed(f"[shape] {name}: not an array of numbers ({err})") from err
    if a.shape != shape and not (
        len(shape) > 0 and shape[0] == -1 and a.shape[1:] == shape[1:] and a.ndim == len(shape)
    ):
        want = "x".join("T" if s == -1 else str(s) for s in shape)
        raise Malformed(f"[shape] {name}: expected shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise Malformed(f"[finite] {name}: contains NaN or inf")
    return a


def vec3(value: Any) -> np.ndarray | None:
    """``value`` as a finite (3,) array, or None when it is not 3 finite numbers."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        return None
    return a
