"""Checkpoints of trained models that reload without Hydra or Lightning: the registry name, the model's
plain-dict config, its state dict and free metadata, in one torch file."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import torch
from torch import nn

__all__ = ["FORMAT", "CheckpointError", "load_checkpoint", "model_config_of", "save_checkpoint"]

#: The ``format`` key of a contactplan model checkpoint.
FORMAT = "contactplan.model/1"
_KEYS = ("format", "model", "config", "state_dict", "meta")


class CheckpointError(ValueError):
    """A checkpoint file that is missing, damaged or not a contactplan model checkpoint (names the file)."""

    def __init__(self, path: Path, problem: str) -> None:
        super().__init__(f"checkpoint {path}: {problem}")
        self.path = Path(path)
        self.problem = problem


def model_config_of(model: nn.Module) -> dict[str, Any]:
    """The plain-dict config of a registered model (its ``config`` dataclass), ``name`` included."""
    config = getattr(model, "config", None)
    if not dataclasses.is_dataclass(config):
        raise TypeError(f"{type(model).__name__} has no dataclass .config; give model_config explicitly")
    return dataclasses.asdict(config)


def save_checkpoint(
    path: str | Path,
    *,
    model_name: str,
    model_config: dict[str, Any],
    model: nn.Module,
    meta: dict[str, Any] | None = None,
    dtype: torch.dtype | None = None,
) -> Path:
    """Write ``{"format", "model", "config", "state_dict", "meta"}`` to ``path``, atomically (a temporary
    file beside it, then a rename), creating its folder.

    Args:
        path: the file (``<run_dir>/checkpoints/<model>.pt`` by convention).
        model_name: the model's registry name (``MODELS.get(model_name)`` rebuilds it).
        model_config: the builder's keyword parameters (plain values: numbers, strings, lists, tuples).
        model: the trained module; its state dict is stored on the CPU.
        meta: plain, JSON-like information (dataset, epochs, metrics).
        dtype: store the floating-point tensors in this dtype (e.g. ``torch.float16``: half the file; the
            model loads them back into its own dtype); None: as they are.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": FORMAT,
        "model": str(model_name),
        "config": dict(model_config),
        "state_dict": {
            k: v.detach().cpu().to(dtype if dtype is not None and v.is_floating_point() else v.dtype).clone()
            for k, v in model.state_dict().items()
        },
        "meta": dict(meta or {}),
    }
    tmp = path.with_name(f".tmp-{path.name}-{os.getpid()}")
    try:
        torch.save(payload, tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def load_checkpoint(path: str | Path) -> tuple[nn.Module, dict[str, Any]]:
    """The model of a checkpoint, rebuilt by ``MODELS.get(name)(**config)`` with its weights loaded, in eval
    mode, and the checkpoint's ``meta``.

    Raises:
        CheckpointError: the file is missing, not a torch file, not of format ``contactplan.model/1``, names
            an unregistered model, or its state dict does not fit the rebuilt model.
    """
    from contactplan import plugins
    from contactplan.registry import MODELS

    path = Path(path)
    if not path.is_file():
        raise CheckpointError(path, "the file does not exist")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # any failure to decode is damage, reported by its file
        raise CheckpointError(path, f"not a readable torch file ({type(err).__name__}: {err})") from err
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        raise CheckpointError(path, f"format {found!r}, expected {FORMAT!r}")
    missing = [k for k in _KEYS if k not in payload]
    if missing:
        raise CheckpointError(path, f"missing keys {missing}")
    plugins.load_all()
    name = payload["model"]
    if name not in MODELS:
        raise CheckpointError(path, f"model {name!r} is not registered ({', '.join(MODELS.names())})")
    try:
        model = MODELS.get(name)(**payload["config"])
        model.load_state_dict(payload["state_dict"])
    except Exception as err:
        raise CheckpointError(path, f"does not rebuild model {name!r} ({type(err).__name__}: {err})") from err
    model.eval()
    return model, payload["meta"]
