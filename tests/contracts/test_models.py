"""Every registered model builds from its YAML, maps its example batch to its documented outputs, trains,
round-trips through a checkpoint without Hydra, and has the parameter count written down here."""

from __future__ import annotations

import dataclasses
import sys

import pytest
import torch
from component_options import composed_option

from contactplan import plugins
from contactplan.models import count_parameters, summary
from contactplan.registry import MODELS

plugins.load_all()


# The networks: a model whose config names checkpoint files (``*_checkpoint``) is a guide built from trained
# networks, not an nn.Module (contactplan/models/cube_guide.py); its own tests cover it.
def _is_guide(name: str) -> bool:
    config = MODELS.config_of(name)
    keys = [f.name for f in dataclasses.fields(config)] if dataclasses.is_dataclass(config) else []
    return any(key.endswith("_checkpoint") for key in keys)


NAMES = [name for name in MODELS.names() if not _is_guide(name)]
B = 4

# Trainable parameters of each model with its YAML's config (computed once with count_parameters and written
# down; each model's class docstring states the same number).
PARAMETER_COUNTS = {
    "policy_value": 42_784,
    "feasibility": 11_457,
    "mlp": 35_736,  # the paper's 35 736
    "pointer_net": 29_493,  # the paper states 31 521: PointerNet's docstring says why
    "unet1d": 2_639_187,  # the paper states 2 639 207: UNet1D's docstring says why
}
# Some other configs of the same models: (name, parameters, count).
OTHER_COUNTS = [
    ("policy_value", {"rnn": "lstm", "rnn_layers": 2, "rnn_hidden": 32}, 37_856),
    ("policy_value", {"goal_dim": 6, "progress_input": True}, 42_080),  # the previous inputs
    ("policy_value", {"embed_dim": 8, "mlp_widths": [], "trunk_widths": []}, 17_408),
    ("feasibility", {"rnn": "lstm", "trunk_widths": [16, 16]}, 10_193),
    ("feasibility", {"goal_dim": 6, "progress_input": True}, 11_105),
    ("mlp", {"n_stones": 9, "widths": [16]}, 1_336),
    ("pointer_net", {"hidden": 16, "embed_widths": [16]}, 8_596),
    ("unet1d", {"widths": [32, 64, 128]}, 725_779),  # the reference code's widths
    ("unet1d", {"local_stones": 3}, 2_641_491),  # 9 more input channels: 9 x 64 x (3 + 1) weights
]

# Masked logits: the output key and the batch mask that sets -inf where it is False (broadcast over the
# middle axes: a pointer net's (B, 8, N) logits are masked by the (B, N) available stones).
MASKED_OUTPUTS = {"policy_logits": "legal", "logits": "stone_mask"}


def build(name: str, **params) -> torch.nn.Module:
    torch.manual_seed(0)
    node = composed_option("model", name)
    for key, value in params.items():
        node[key] = value
    return MODELS.build(node, path="method.model")


def batch_of(model: torch.nn.Module, seed: int = 0) -> dict[str, torch.Tensor]:
    return model.example_batch(B, generator=torch.Generator().manual_seed(seed))


@pytest.mark.parametrize("name", NAMES)
def test_yaml_config_builds_a_module_with_its_config(name: str):
    model = build(name)
    assert isinstance(model, torch.nn.Module)
    cfg = model.config
    assert dataclasses.is_dataclass(cfg) and cfg.name == name
    assert isinstance(cfg, MODELS.config_of(name))


@pytest.mark.parametrize("name", NAMES)
def test_example_batch_gives_the_documented_outputs(name: str):
    model = build(name).eval()
    batch = batch_of(model)
    assert all(isinstance(v, torch.Tensor) and v.shape[0] == B for v in batch.values())
    if "n_modes" in batch:  # a sequence batch covers the root (no mode chosen yet) and padding
        assert (batch["n_modes"] == 0).any() and (batch["mode_ids"] == -1).any()
    with torch.no_grad():
        out = model(batch)
    shapes = model.output_shapes(B)
    assert set(out) == set(shapes)
    for key, shape in shapes.items():
        assert tuple(out[key].shape) == shape, key
        assert out[key].dtype == torch.float32, key
    masked = [key for key in out if key in MASKED_OUTPUTS]
    for key in masked:
        logits, legal = out[key], batch[MASKED_OUTPUTS[key]].bool()
        assert (~legal).any() and legal.any(dim=-1).all()
        while legal.dim() < logits.dim():
            legal = legal.unsqueeze(1)
        legal = legal.expand_as(logits)
        assert torch.isneginf(logits[~legal]).all() and torch.isfinite(logits[legal]).all()
        probs = torch.softmax(logits, dim=-1)
        assert (probs[~legal] == 0).all()
        assert torch.allclose(probs.sum(-1), torch.ones(logits.shape[:-1]))
    assert all(torch.isfinite(v).all() for k, v in out.items() if k not in masked)
    if "value" in out:
        assert ((out["value"] >= -1) & (out["value"] <= 1)).all()


@pytest.mark.parametrize("name", NAMES)
def test_rows_are_independent_and_padding_is_ignored(name: str):
    model = build(name).eval()
    batch = batch_of(model, seed=1)
    with torch.no_grad():
        out = model(batch)
        one = model({k: v[2:3] for k, v in batch.items()})
        for key in out:
            torch.testing.assert_close(one[key], out[key][2:3])
        if "mode_ids" in batch:
            ids, n = batch["mode_ids"].clone(), batch["n_modes"]
            past = torch.arange(ids.shape[1]).unsqueeze(0) >= n.unsqueeze(1)
            ids[past] = 5  # a real mode id where the row has none
            scrambled = model({**batch, "mode_ids": ids})
            for key in out:
                torch.testing.assert_close(scrambled[key], out[key])
            changed = batch["mode_ids"].clone()
            last = int(n[1]) - 1  # row 1 has a full sequence: its last mode is read in any window
            changed[1, last] = (changed[1, last] + 1) % model.config.n_modes
            moved = model({**batch, "mode_ids": changed})
            assert any(not torch.equal(moved[key][1], out[key][1]) for key in out)


def surrogate_loss(out: dict[str, torch.Tensor], targets: dict[str, torch.Tensor]) -> torch.Tensor:
    """Mean squared distance of every finite output entry to a fixed target (any model's outputs)."""
    total = 0.0
    for key, value in out.items():
        finite = torch.isfinite(value)
        total = total + ((value[finite] - targets[key][finite]) ** 2).mean()
    return total


@pytest.mark.parametrize("name", NAMES)
def test_two_optimiser_steps_decrease_the_loss_on_a_fixed_batch(name: str):
    model = build(name).train()
    batch = batch_of(model, seed=2)
    g = torch.Generator().manual_seed(3)
    targets = {k: 0.5 * torch.randn(v.shape, generator=g) for k, v in model(batch).items()}
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-3)
    losses = []
    for _ in range(3):
        loss = surrogate_loss(model(batch), targets)
        losses.append(loss.item())
        optimiser.zero_grad()
        loss.backward()
        assert all(p.grad is None or torch.isfinite(p.grad).all() for p in model.parameters())
        optimiser.step()
    assert losses[2] < losses[1] < losses[0], losses


@pytest.mark.parametrize("name", NAMES)
def test_state_dict_and_config_dict_round_trip_without_hydra(name: str, tmp_path):
    model = build(name, dropout=0.1).eval()  # a non-default value must come back too
    with torch.no_grad():
        for p in model.parameters():
            p.add_(0.01 * torch.randn_like(p))  # not the values a fresh build with seed 0 gives
    path = tmp_path / f"{name}.pt"
    torch.save({"state_dict": model.state_dict(), "config": dataclasses.asdict(model.config)}, path)
    checkpoint = torch.load(path, weights_only=True)
    config = checkpoint["config"]
    rebuilt = MODELS.get(config["name"])(**config)
    assert rebuilt.config == model.config
    rebuilt.load_state_dict(checkpoint["state_dict"])
    rebuilt.eval()
    batch = batch_of(model, seed=4)
    with torch.no_grad():
        a, b = model(batch), rebuilt(batch)
    for key in a:
        assert torch.equal(a[key], b[key]), key


@pytest.mark.parametrize("name", NAMES)
def test_parameter_count_of_the_yaml_config_is_written_down(name: str):
    model = build(name)
    n = count_parameters(model)
    assert name in PARAMETER_COUNTS, f"model '{name}': write down its parameter count ({n}) in this test"
    assert n == PARAMETER_COUNTS[name]
    assert f"{n:,}".replace(",", " ") in (type(model).__doc__ or ""), "the class docstring states the count"
    assert f"{n:,}" in summary(model, batch_of(model))


@pytest.mark.parametrize(("name", "params", "count"), OTHER_COUNTS)
def test_parameter_counts_of_other_configs(name: str, params: dict, count: int):
    assert count_parameters(build(name, **params)) == count


@pytest.mark.parametrize("name", NAMES)
def test_summary_without_torchinfo_lists_the_modules(name: str, monkeypatch):
    model = build(name)
    monkeypatch.setitem(sys.modules, "torchinfo", None)  # an import of it now fails
    text = summary(model, batch_of(model))
    assert f"{count_parameters(model):,} trainable parameters" in text
    assert all(child in text for child, _ in model.named_children())
