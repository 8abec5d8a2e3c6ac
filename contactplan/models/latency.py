"""Wall-clock latency of a policy's ``sample`` call (p50 / p95 in ms), and the runtimes a diffusion model's
denoising network can run in: its eager PyTorch module, a TorchScript trace, or ONNX Runtime."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # torch is imported where it is used: the searcher config reads RUNTIMES without it
    import torch

__all__ = ["RUNTIMES", "denoiser", "measure_latency"]

# how a diffusion model's per-step network runs: its own module, a frozen TorchScript trace, or an ONNX
# Runtime session of the graph exported by torch.onnx (dynamo)
RUNTIMES = ("eager", "torchscript", "onnxruntime")

Denoiser = Callable[["torch.Tensor", "torch.Tensor"], "torch.Tensor"]


def denoiser(model: Any, batch: dict[str, torch.Tensor], runtime: str) -> Denoiser | None:
    """The denoising network of a diffusion model in ``runtime``, at ``batch``'s size; it takes the place of
    ``model.unet`` in ``model.sample(..., unet=...)`` and gives its samples to float precision.

    Args:
        model: a diffusion policy (``condition``, ``films``, ``unet``), left unchanged (set to eval).
        batch: an input of the batch size to build for.
        runtime: one of :data:`RUNTIMES`. ``eager``: None (the model's own ``unet``). ``torchscript``:
            ``torch.jit.trace``, frozen and optimised for inference. ``onnxruntime``: the step exported by
            ``torch.onnx.export(dynamo=True)`` and run by an ONNX Runtime CPU session with
            ``torch.get_num_threads()`` intra-op threads (set at build time).
    """
    if runtime not in RUNTIMES:
        raise ValueError(f"runtime {runtime!r} is not one of {RUNTIMES}")
    if runtime == "eager":
        return None
    import torch

    from contactplan.models.mlp_inputs import N_TARGETS

    class Step(torch.nn.Module):
        """``model.unet`` as a module of its own: the convolutions of one denoising step, given its FiLM
        parameters (``x`` (B, 8, model.input_channels), ``films`` (B, F)) -> ε (B, 8, 3)."""

        def __init__(self) -> None:
            super().__init__()
            self.model = model

        def forward(self, x: torch.Tensor, films: torch.Tensor) -> torch.Tensor:
            return self.model.unet(x, films)

    model.eval()
    step = Step().eval()
    with torch.no_grad():
        b = batch["stones"].shape[0]
        films = model.films(model.condition(batch), torch.zeros(b, dtype=torch.long))
        noisy = torch.zeros(b, N_TARGETS, model.input_channels)
        if runtime == "torchscript":
            traced = torch.jit.trace(step, (noisy, films), check_trace=False)
            return torch.jit.optimize_for_inference(torch.jit.freeze(traced))
        return _onnxruntime_step(step, noisy, films)


def _onnxruntime_step(step: torch.nn.Module, noisy: torch.Tensor, films: torch.Tensor) -> Denoiser:
    import onnxruntime as ort
    import torch

    # the exporter and its graph passes log a line per op set skipped and per initializer merged
    quiet = [logging.getLogger(name) for name in ("torch.onnx", "onnxscript", "onnx_ir")]
    levels = [logger.level for logger in quiet]
    for logger in quiet:
        logger.setLevel(logging.ERROR)
    try:
        program = torch.onnx.export(step, (noisy, films), dynamo=True, verbose=False)
    finally:
        for logger, level in zip(quiet, levels, strict=True):
            logger.setLevel(level)
    options = ort.SessionOptions()
    options.intra_op_num_threads = torch.get_num_threads()
    options.inter_op_num_threads = 1
    session = ort.InferenceSession(
        program.model_proto.SerializeToString(), options, providers=["CPUExecutionProvider"]
    )
    x_name, films_name = (i.name for i in session.get_inputs())

    def run(x: torch.Tensor, f: torch.Tensor) -> torch.Tensor:
        out = session.run(None, {x_name: x.detach().numpy(), films_name: f.detach().numpy()})[0]
        return torch.from_numpy(out)

    return run


def measure_latency(
    model: Any,
    batch: dict[str, torch.Tensor],
    *,
    steps: int | None = None,
    repeats: int = 50,
    warmup: int = 5,
    threads: int | None = 1,
    runtime: str = "eager",
) -> dict[str, float]:
    """Time ``repeats`` calls of ``model.sample(batch, steps=steps)`` after ``warmup`` calls.

    Args:
        model: a policy with ``sample(batch, *, generator, steps)``; eval mode is set.
        batch: its input (batch size 1 for the planner's per-jump call).
        steps: sampling steps (diffusion models; None: the model's default).
        repeats, warmup: timed and untimed calls.
        threads: ``torch.set_num_threads`` for the measurement (restored afterwards); None: unchanged.
        runtime: the denoiser's runtime (:func:`denoiser`; diffusion models only), built before the timing.

    Returns:
        ``p50_ms``, ``p95_ms``, ``mean_ms`` (wall-clock per call) and ``threads``.
    """
    import torch

    old = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(int(threads))
    try:
        model.eval()
        kwargs: dict[str, Any] = {"steps": steps}
        if runtime != "eager":
            kwargs["unet"] = denoiser(model, batch, runtime)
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

    import torch

    from contactplan import plugins
    from contactplan.registry import MODELS

    plugins.load_all()
    n_steps = int(sys.argv[1]) if len(sys.argv) > 1 else 15
    n_repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 50
    for name in ("mlp", "pointer_net", "unet1d"):
        net = MODELS.get(name)().eval()
        one = net.example_batch(1, generator=torch.Generator().manual_seed(0))
        for runtime in RUNTIMES if hasattr(net, "unet") else ("eager",):
            r = measure_latency(net, one, steps=n_steps, repeats=n_repeats, runtime=runtime)
            print(
                f"{name:>12} {runtime:<12}: p50 {r['p50_ms']:.2f} ms, p95 {r['p95_ms']:.2f} ms "
                f"({n_steps} steps where it has steps, batch 1, 1 thread)"
            )
