"""Learned models: plain ``nn.Module``s (tensors in, tensors out), one registered builder per file."""

from __future__ import annotations

from typing import Any


def count_parameters(model: Any, *, trainable_only: bool = True) -> int:
    """The number of (trainable) scalar parameters of a ``torch.nn.Module``."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad or not trainable_only)


def summary(model: Any, batch: Any = None, *, depth: int = 3) -> str:
    """A table of ``model``'s layers and parameter counts (torchinfo's, with output shapes if ``batch`` is
    given; a plain per-module listing where torchinfo is not installed).

    Args:
        model: a ``torch.nn.Module`` whose ``forward`` takes one argument (a batch dict of tensors).
        batch: an input for one forward pass (e.g. ``model.example_batch(4)``), or None.
        depth: how many levels of submodules to list.
    """
    try:
        import torchinfo
    except ImportError:
        lines = [f"{type(model).__name__}: {count_parameters(model):,} trainable parameters"]
        for name, module in model.named_modules():
            if name and name.count(".") < depth:
                n = sum(p.numel() for p in module.parameters(recurse=True))
                lines.append(f"{'  ' * (name.count('.') + 1)}{name} ({type(module).__name__}): {n:,}")
        return "\n".join(lines)
    stats = torchinfo.summary(
        model,
        input_data=None if batch is None else [batch],
        depth=depth,
        verbose=0,
        col_names=("output_size", "num_params") if batch is not None else ("num_params",),
    )
    return str(stats)
