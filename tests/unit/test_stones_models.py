"""The locomotion policies (mlp, pointer_net, unet1d): masking, any number of stones, the common sample()
interface, DDIM sampling against diffusers' scheduler and on a two-mode toy distribution, latency."""

from __future__ import annotations

import pytest
import torch

from contactplan import plugins
from contactplan.registry import MODELS

plugins.load_all()


def _model(name: str, **params) -> torch.nn.Module:
    torch.manual_seed(0)
    model = MODELS.get(name)(**params).eval()
    if name == "unet1d":  # its output layer starts at zero: give it some output
        with torch.no_grad():
            model.final[1].weight.normal_(0, 0.1)
    return model


def _batch(model: torch.nn.Module, b: int = 4, seed: int = 0, **kwargs) -> dict[str, torch.Tensor]:
    return model.example_batch(b, generator=torch.Generator().manual_seed(seed), **kwargs)


def _moved(batch: dict[str, torch.Tensor], row: int, stone: int) -> dict[str, torch.Tensor]:
    stones = batch["stones"].clone()
    stones[row, stone] += torch.tensor([0.3, -0.2, 0.1])
    return {**batch, "stones": stones}


def _a_stone(batch: dict[str, torch.Tensor], row: int, available: bool) -> int:
    return int(torch.nonzero(batch["stone_mask"][row] == available)[0])


def test_the_mlp_zeroes_removed_stones():
    model = _model("mlp")
    batch = _batch(model)
    with torch.no_grad():
        out = model(batch)["targets"]
        masked = model(_moved(batch, 1, _a_stone(batch, 1, False)))["targets"]
        available = model(_moved(batch, 1, _a_stone(batch, 1, True)))["targets"]
    assert torch.equal(masked, out)
    assert not torch.allclose(available[1], out[1]) and torch.equal(available[0], out[0])
    with pytest.raises(ValueError, match="n_stones"):
        model(_batch(_model("pointer_net"), n_stones=30))


def test_the_pointer_net_never_points_at_a_removed_stone_and_ignores_it():
    model = _model("pointer_net")
    batch = _batch(model, b=6)
    batch["stone_mask"][:] = True
    picked = model.sample(batch)["indices"]
    # remove the stone each row's first pointer chose: it is never chosen again, its logits are -inf
    mask = batch["stone_mask"].clone()
    mask[torch.arange(6), picked[:, 0]] = False
    removed = {**batch, "stone_mask": mask}
    again = model.sample(removed)
    assert (mask.gather(1, again["indices"])).all()
    with torch.no_grad():
        logits = model(removed)["logits"]
    assert torch.isneginf(logits[~mask.unsqueeze(1).expand_as(logits)]).all()
    assert torch.equal(
        again["targets"], removed["stones"].gather(1, again["indices"].unsqueeze(-1).expand(-1, -1, 3))
    )
    # a removed stone's position changes nothing (it is not encoded)
    with torch.no_grad():
        moved = model(_moved(removed, 2, int(picked[2, 0])))["logits"]
        other = model(_moved(removed, 2, _a_stone(removed, 2, True)))["logits"]
    torch.testing.assert_close(moved, logits)
    assert not torch.allclose(other[2][torch.isfinite(other[2])], logits[2][torch.isfinite(logits[2])])


def test_the_unet_conditioning_ignores_removed_stones():
    model = _model("unet1d")
    batch = _batch(model)
    with torch.no_grad():
        cond = model.condition(batch)
        masked = model.condition(_moved(batch, 3, _a_stone(batch, 3, False)))
        available = model.condition(_moved(batch, 3, _a_stone(batch, 3, True)))
    assert cond.shape == (4, 30)
    torch.testing.assert_close(masked, cond)
    assert not torch.allclose(available[3], cond[3]) and torch.equal(available[:3], cond[:3])


@pytest.mark.parametrize("name", ["pointer_net", "unet1d"])
def test_any_number_of_stones(name: str):
    model = _model(name)
    for n in (20, 81, 100):
        batch = _batch(model, b=3, n_stones=n)
        out = model.sample(batch, generator=torch.Generator().manual_seed(0))
        assert out["targets"].shape == (3, 8, 3) and torch.isfinite(out["targets"]).all()
        if name == "pointer_net":
            assert out["indices"].shape == (3, 8) and int(out["indices"].max()) < n
            assert model(batch)["logits"].shape == (3, 8, n)


@pytest.mark.parametrize("name", ["mlp", "pointer_net", "unet1d"])
def test_sample_gives_targets_and_is_deterministic_given_the_generator(name: str):
    model = _model(name)
    batch = {k: v for k, v in _batch(model, b=2).items() if k not in ("target", "target_index")}
    a = model.sample(batch, generator=torch.Generator().manual_seed(1))
    b = model.sample(batch, generator=torch.Generator().manual_seed(1))
    assert a["targets"].shape == (2, 8, 3) and not a["targets"].requires_grad
    for key in a:
        assert torch.equal(a[key], b[key])
    if name == "unet1d":
        c = model.sample(batch, generator=torch.Generator().manual_seed(2))
        assert not torch.equal(a["targets"], c["targets"])
        low, high = torch.tensor(model.config.target_low), torch.tensor(model.config.target_high)
        assert ((a["targets"] >= low - 1e-5) & (a["targets"] <= high + 1e-5)).all()  # x0 clipped to [-1, 1]


def test_ddim_sampling_equals_diffusers_scheduler_steps():
    from diffusers import DDIMScheduler

    model = _model("unet1d", widths=[16, 32], n_groups=4)
    batch = _batch(model, b=3)
    for steps in (15, 7):
        got = model.sample(batch, generator=torch.Generator().manual_seed(5), steps=steps)["targets"]
        scheduler = DDIMScheduler(**model.scheduler_config())
        scheduler.set_timesteps(steps)
        x = torch.randn((3, 8, 3), generator=torch.Generator().manual_seed(5))
        with torch.no_grad():
            cond = model.condition(batch)
            for t in scheduler.timesteps:
                eps = model.denoise(x, torch.full((3,), int(t), dtype=torch.long), cond)
                x = scheduler.step(eps, t, x).prev_sample
        torch.testing.assert_close(got, model.unnormalise(x), atol=1e-5, rtol=1e-5)


def test_local_stones_are_the_offsets_to_the_nearest_available_stones():
    model = _model("unet1d", widths=[16, 32], n_groups=4, local_stones=2)
    low, high = torch.tensor(model.config.target_low), torch.tensor(model.config.target_high)
    stones = torch.tensor([[[0.30, 0.0, -0.2], [0.10, 0.0, -0.2], [0.20, 0.05, -0.2], [0.5, 0.3, -0.2]]])
    point = torch.tensor([0.21, 0.0, -0.2])
    noisy = model.normalise(point).expand(1, 8, 3)
    batch = {"stones": stones, "stone_mask": torch.tensor([[True, True, False, True]])}
    x = model.unet_input(noisy, batch)
    assert x.shape == (1, 8, 3 + 6) == (1, 8, model.input_channels)
    torch.testing.assert_close(x[..., :3], noisy)
    scale = 2.0 / (high - low)
    # stone 2 is the nearest but removed: stone 0 (0.09 m away), then stone 1 (0.11 m), for every target
    expected = torch.cat([(stones[0, 0] - point) * scale, (stones[0, 1] - point) * scale])
    torch.testing.assert_close(x[0, :, 3:], expected.expand(8, 6))
    # fewer available stones than k: the missing offsets are zero
    one = {**batch, "stone_mask": torch.tensor([[False, True, False, False]])}
    x = model.unet_input(noisy, one)
    torch.testing.assert_close(x[0, 0, 3:6], (stones[0, 1] - point) * scale)
    assert torch.equal(x[0, 0, 6:], torch.zeros(3))
    with pytest.raises(ValueError, match="local_stones = 2"):
        model.unet_input(noisy)
    # a removed stone's position changes nothing; an available one's does
    full = model.example_batch(2, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        eps = model(full)["eps"]
        assert torch.equal(model(_moved(full, 1, _a_stone(full, 1, False)))["eps"], eps)
    from contactplan.config import ConfigError

    with pytest.raises(ConfigError, match="local_stones"):
        _model("unet1d", local_stones=-1)


def test_snapped_sampling_denoises_from_available_stones_only():
    model = _model("unet1d", widths=[16, 32], n_groups=4)
    batch = _batch(model, b=3)
    points = model.unnormalise(torch.rand(3, 8, 3) * 2 - 1)
    snapped = model.nearest_stones(points, batch)
    stones, mask = batch["stones"], batch["stone_mask"]
    for row in range(3):  # each point lands on the available stone nearest to it, never on a removed one
        d = torch.cdist(points[row], stones[row]).masked_fill(~mask[row], float("inf"))
        torch.testing.assert_close(snapped[row], stones[row][d.argmin(1)])
    # the sampler's x0 of every step but the last is moved onto the stones: where the stones that the
    # plain samples aim at are removed, the snapped samples lie closer to the stones left
    gen = lambda: torch.Generator().manual_seed(1)  # noqa: E731
    plain = model.sample(batch, generator=gen())["targets"]
    nearest = torch.cdist(plain, stones).argmin(-1)  # the stones the plain samples aim at, (3, 8)
    aimed = torch.zeros_like(mask)
    aimed.scatter_(1, nearest, True)
    removed = {**batch, "stone_mask": mask & ~aimed}

    def error(targets):
        d = torch.cdist(targets, stones).masked_fill(~removed["stone_mask"].unsqueeze(1), float("inf"))
        return d.min(-1).values.mean()

    snap = model.sample(removed, generator=gen(), snap=True)["targets"]
    assert error(snap) < error(model.sample(removed, generator=gen())["targets"])
    assert torch.equal(model.sample(removed, generator=gen(), snap=True)["targets"], snap)


@pytest.mark.parametrize("local_stones", [0, 2])
@pytest.mark.parametrize("runtime", ["torchscript", "onnxruntime"])
def test_each_denoiser_runtime_gives_the_eager_samples(runtime, local_stones):
    from contactplan.models.latency import denoiser, measure_latency

    model = _model("unet1d", widths=[16, 32], n_groups=4, local_stones=local_stones)
    for p in model.parameters():  # the zero-initialised last layer would make every step the same
        p.data.normal_(0.0, 0.1)
    batch = _batch(model, b=2)
    eager = model.sample(batch, generator=torch.Generator().manual_seed(3))["targets"]
    step = denoiser(model, batch, runtime)
    other = model.sample(batch, generator=torch.Generator().manual_seed(3), unet=step)["targets"]
    another = model.sample(batch, generator=torch.Generator().manual_seed(4))["targets"]
    assert not torch.allclose(eager, another)  # the steps matter: a wrong denoiser would show
    torch.testing.assert_close(other, eager, atol=1e-5, rtol=1e-5)
    r = measure_latency(model, batch, steps=3, repeats=3, warmup=1, runtime=runtime)
    assert 0 < r["p50_ms"] <= r["p95_ms"] and r["threads"] == 1.0


def test_an_unknown_runtime_is_refused():
    from contactplan.models.latency import denoiser

    model = _model("unet1d", widths=[16, 32], n_groups=4)
    with pytest.raises(ValueError, match="runtime 'tensorrt' is not one of"):
        denoiser(model, _batch(model, b=1), "tensorrt")


def test_ddim_reproduces_a_two_mode_distribution():
    """A small U-Net trained on targets whose x is +a or -a for all 8 feet (p = 1/2 each; y = z = 0; the same
    condition for all) samples both modes in about equal shares (its EMA weights, as the job exports), the 8
    feet of a sample in one mode, close to it."""
    from contactplan.learning.diffusion_objective import DiffusionObjective

    torch.manual_seed(0)
    a, b = 0.5, 64
    model = MODELS.get("unet1d")(
        widths=[16, 32], n_groups=4, step_embed_dim=16, target_low=[-1, -1, -1], target_high=[1, 1, 1]
    )
    objective = DiffusionObjective(model, lr=3e-3, warmup_steps=20, total_steps=800, ema_decay=0.99)
    optimiser = objective.configure_optimizers()
    opt, sched = optimiser["optimizer"], optimiser["lr_scheduler"]["scheduler"]
    one = _batch(model, b=1)
    batch = {k: one[k].expand(b, *one[k].shape[1:]) for k in ("stones", "stone_mask", "state", "goal")}
    g = torch.Generator().manual_seed(1)
    for _ in range(800):
        sign = torch.where(torch.rand(b, generator=g) < 0.5, -1.0, 1.0)
        target = torch.zeros(b, 8, 3)
        target[..., 0] = (a * sign).view(-1, 1)
        loss = objective.epsilon_loss(model, {**batch, "target": target}, g)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        objective.ema.update()
    ema = objective.ema_model.eval()
    many = {k: v[:1].expand(200, *v.shape[1:]) for k, v in batch.items()}
    samples = ema.sample(many, generator=torch.Generator().manual_seed(2))["targets"]
    x = samples[..., 0]
    share = float((x.mean(1) > 0).float().mean())
    one_mode = float(((x > 0).all(1) | (x < 0).all(1)).float().mean())
    mode = torch.zeros_like(samples)
    mode[..., 0] = a * torch.sign(x.mean(1)).view(-1, 1)
    error = (samples - mode).abs().amax(dim=(1, 2))  # the worst coordinate of each sample
    assert 0.35 <= share <= 0.65, share
    assert one_mode >= 0.95, one_mode
    assert float(error.median()) < 0.1 * a, error


def test_the_pointer_net_samples_on_a_random_order_of_the_stones_and_maps_the_indices_back():
    from contactplan.learning.stones_datamodule import permute_stones

    model = _model("pointer_net")
    batch = {k: v for k, v in _batch(model, b=5).items() if k != "target_index"}
    got = model.sample(batch, generator=torch.Generator().manual_seed(7))
    perm = torch.randperm(81, generator=torch.Generator().manual_seed(7))
    by_hand = model.sample(permute_stones(batch, perm), shuffle=False)
    assert torch.equal(got["indices"], perm[by_hand["indices"]])
    assert torch.equal(got["targets"], by_hand["targets"])
    assert not torch.equal(
        got["indices"], model.sample(batch, generator=torch.Generator().manual_seed(8))["indices"]
    )
