"""The cube models take the cube encoder's batches as they come (NumPy dtypes, terminal states) and refuse
bad configs by key."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from contactplan.config import ConfigError
from contactplan.models.feasibility import FeasibilityConfig
from contactplan.models.feasibility import build as build_feasibility
from contactplan.models.policy_value import PolicyValueConfig
from contactplan.models.policy_value import build as build_policy_value
from contactplan.problems.cube.encoding import N_MODES, CubeEncoder
from contactplan.problems.cube.problem import CubeProblem
from contactplan.registry import MODELS


def encoded_rollout(max_segments: int = 4) -> dict[str, torch.Tensor]:
    """The samples of one random rollout of a cube task, root to terminal, as the encoder writes them."""
    problem = CubeProblem(primitives=["S"])
    task = problem.sample_task(np.random.default_rng(0), primitives=["S"])
    rng = np.random.default_rng(1)
    state, states = task.root(), [task.root()]
    while not task.is_terminal(state) and task.actions(state):
        actions = task.actions(state)
        state = task.step(state, actions[rng.integers(len(actions))])
        states.append(state)
    arrays = CubeEncoder(max_segments=max_segments).encode_batch(task, states)
    return {k: torch.from_numpy(v) for k, v in arrays.items()}


def test_policy_value_and_feasibility_run_on_encoder_batches():
    batch = encoded_rollout()
    assert batch["mode_ids"].dtype == torch.int16 and batch["n_modes"][0] == 0
    assert (batch["n_modes"] == 4).any(), "the rollout is longer than the window"
    torch.manual_seed(0)
    pv, feas = build_policy_value().eval(), build_feasibility().eval()
    with torch.no_grad():
        out, logit = pv(batch), feas(batch)["feasible_logit"]
    b = batch["legal"].shape[0]
    assert out["policy_logits"].shape == (b, N_MODES) and out["value"].shape == (b,)
    assert logit.shape == (b,) and torch.isfinite(logit).all() and torch.isfinite(out["value"]).all()
    legal = batch["legal"]
    assert torch.isneginf(out["policy_logits"][~legal]).all()
    assert torch.isfinite(out["policy_logits"][legal]).all()
    # the terminal state has no legal mode: its logits are all -inf, its value is still defined
    assert not legal[-1].any() and torch.isneginf(out["policy_logits"][-1]).all()


def test_an_empty_sequence_axis_uses_the_learned_initial_state():
    torch.manual_seed(0)
    model = build_policy_value(rnn="lstm", rnn_layers=2).eval()
    batch = model.example_batch(3)
    root = {**batch, "n_modes": torch.zeros(3, dtype=torch.long)}
    with torch.no_grad():
        padded = model(root)
        empty = model({**root, "mode_ids": root["mode_ids"][:, :0]})
    for key in padded:
        torch.testing.assert_close(empty[key], padded[key])


@pytest.mark.parametrize(
    ("params", "key"),
    [
        ({"rnn_hidden": 0}, "rnn_hidden"),
        ({"rnn_layers": 1.5}, "rnn_layers"),
        ({"rnn": "transformer"}, "rnn"),
        ({"mlp_widths": [32, 0]}, "mlp_widths"),
        ({"trunk_widths": [True]}, "trunk_widths"),
        ({"dropout": 1.0}, "dropout"),
        ({"n_modes": -1}, "n_modes"),
    ],
)
@pytest.mark.parametrize("config", [PolicyValueConfig, FeasibilityConfig])
def test_bad_values_are_refused_with_their_key(config, params: dict, key: str):
    with pytest.raises(ConfigError) as err:
        config(**params)
    assert err.value.key == key
    with pytest.raises(ConfigError, match=rf"^method\.model\.{key}[ \[]"):
        MODELS.build({"name": config().name, **params}, path="method.model")


def test_widths_given_as_lists_become_tuples_and_the_config_hashes():
    cfg = PolicyValueConfig(mlp_widths=[8, 8], trunk_widths=[])
    assert cfg.mlp_widths == (8, 8) and cfg.trunk_widths == ()
    assert hash(cfg) == hash(PolicyValueConfig(mlp_widths=(8, 8), trunk_widths=()))
    with pytest.raises(ConfigError, match="method.model.hidden is not a key here"):
        MODELS.build({"name": "policy_value", "hidden": 3}, path="method.model")


def test_the_rnn_reads_the_last_rnn_window_modes_only():
    torch.manual_seed(0)
    model = build_policy_value(rnn_window=3).eval()
    batch = model.example_batch(4)
    n = batch["n_modes"]
    assert int(n[1]) > 3
    older, newer = batch["mode_ids"].clone(), batch["mode_ids"].clone()
    older[1, int(n[1]) - 4] = (older[1, int(n[1]) - 4] + 1) % N_MODES  # outside the window
    newer[1, int(n[1]) - 3] = (newer[1, int(n[1]) - 3] + 1) % N_MODES  # its first mode
    with torch.no_grad():
        out = model(batch)["value"]
        assert torch.equal(model({**batch, "mode_ids": older})["value"], out)
        assert not torch.equal(model({**batch, "mode_ids": newer})["value"][1], out[1])
    # a window at least as long as every row reads them all, as no window does
    wide = build_policy_value(rnn_window=50).eval()
    whole = build_policy_value(rnn_window=None).eval()
    whole.load_state_dict(wide.state_dict())
    with torch.no_grad():
        torch.testing.assert_close(whole(batch)["value"], wide(batch)["value"])
