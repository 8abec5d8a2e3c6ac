"""Wall-clock latency of a policy's ``sample`` call (p50 / p95 in ms), eager and with a traced denoiser."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import torch

__all__ = ["measure_latency", "traced_unet"]


def traced_unet(model: Any, batch: dict[str, torch.Tensor]) -> Any:
    """``torch.jit.trace`` of ``model.unet`` (a diffusion model's convolutions of one step, given the
    step's FiLM parameters) at ``batch``'s size, frozen for inference; it takes the place of ``model.unet``
    in ``model.sample(..., unet=...)``.

    Args:
        model: a diffusion policy (``condition``, ``films``, ``unet``), left unchanged.
        batch: an input of the batch size to trace at.
    """
    model.eval()
    with torch.no_grad():
        b = batch["stones"].shape[0]
        films = model.films(model.condition(batch), torch.zeros(b, dtype=torch.long))
        noisy = torch.zeros(b, 8, 3)

        class _Step(torch.nn.Module):
            def __init__(self) -> None:
                super().__init__()
                self.model = model

            def forward(self, x: torch.Tensor, f: torch.Tensor) -> torch.Tensor:
                return self.model.unet(x, f)

        traced = torch.jit.trace(_Step().eval(), (noisy, films), check_trace=False)
        return torch.jit.optimize_for_inference(torch.jit.freeze(traced))


def measure_latency(
    model: Any,
    batch: dict[str, torch.Tensor],
    *,
    steps: int | None = None,
    repeats: int = 50,
    warmup: int = 5,
    threads: int | None = 1,
    traced: bool = False,
) -> dict[str, float]:
    """Time ``repeats`` calls of ``model.sample(batch, steps=steps)`` after ``warmup`` calls.

    Args:
        model: a policy with ``sample(batch, *, generator, steps)``; eval mode is set.
        batch: its input (batch size 1 for the planner's per-jump call).
        steps: sampling steps (diffusion models; None: the model's default).
        repeats, warmup: timed and untimed calls.
        threads: ``torch.set_num_threads`` for the measurement (restored afterwards); None: unchanged.
        traced: sample with :func:`traced_unet` (diffusion models only).

    Returns:
        ``p50_ms``, ``p95_ms``, ``mean_ms`` (wall-clock per call) and ``threads``.
    """
    old = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(int(threads))
    try:
        model.eval()
        kwargs: dict[str, Any] = {"steps": steps}
        if traced:
            kwargs["unet"] = traced_unet(model, batch)
        times = []
        with torch.inference_mode():
            for i in range(warmup + repeats):
                generator = torch.Generator().manual_seed(i)
                start = time.perf_counter()
                model.sample(batch, generator=generator, **kwargs)
                if i >= warmup:
                    times.append(1e3 * (time.perf_counter() - start))
    finally:
        torch.set_num_threads(old)
    t = np.asarray(times)
    return {
        "p50_ms": float(np.percentile(t, 50)),
        "p95_ms": float(np.percentile(t, 95)),
        "mean_ms": float(t.mean()),
        "threads": float(torch.get_num_threads() if threads is None else threads),
    }


if __name__ == "__main__":  # python -m contactplan.models.latency [steps] [repeats]
    import sys

    from contactplan import plugins
    from contactplan.registry import MODELS

    plugins.load_all()
    n_steps = int(sys.argv[1]) if len(sys.argv) > 1 else 15
    n_repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 50
    for name in ("mlp", "pointer_net", "unet1d"):
        net = MODELS.get(name)().eval()
        one = net.example_batch(1, generator=torch.Generator().manual_seed(0))
        for label, tr in [("eager", False), *([("traced", True)] if hasattr(net, "unet") else [])]:
            r = measure_latency(net, one, steps=n_steps, repeats=n_repeats, traced=tr)
            print(
                f"{name:>12} {label:<12}: p50 {r['p50_ms']:.2f} ms, p95 {r['p95_ms']:.2f} ms "
                f"({n_steps} steps where it has steps, batch 1, 1 thread)"
            )
