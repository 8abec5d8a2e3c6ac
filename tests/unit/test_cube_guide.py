"""The learned guide (models/cube_guide.py): priors and values from checkpoints, the feasibility gate, PUCT on
a confident prior, completeness under a wrong gate, and method=learned_mcts composing and building."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from toy_problem import ToyBits

from contactplan import plugins
from contactplan.config import ConfigError, check_method
from contactplan.jobs.manipulation import build_components
from contactplan.learning.checkpoint import save_checkpoint
from contactplan.models.cube_guide import CubeGuide, CubeGuideConfig
from contactplan.problems.cube.problem import CubeProblem
from contactplan.registry import MODELS
from contactplan.searchers.mcts import MCTS

REPO = Path(__file__).resolve().parents[2]
SMALL = {"embed_dim": 4, "rnn_hidden": 8, "mlp_widths": [8], "trunk_widths": [8]}

plugins.load_all()


ENCODING = {"max_segments": 20, "goal_horizon": [1, 4, 10]}  # what job=train records from the dataset


def _save(tmp_path: Path, name: str, *, infeasible: bool = False, encoding=ENCODING, **params) -> str:
    torch.manual_seed(0)
    net = MODELS.get(name)(**SMALL, **params)
    if infeasible:
        with torch.no_grad():
            net.head.weight.zero_()
            net.head.bias.fill_(-50.0)
    path = tmp_path / f"{name}{'_no' if infeasible else ''}{'_' if params or not encoding else ''}.pt"
    meta = {"encoding": encoding} if encoding else None
    save_checkpoint(path, model_name=name, model_config=dataclasses.asdict(net.config), model=net, meta=meta)
    return str(path)


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory) -> dict[str, str]:
    root = tmp_path_factory.mktemp("ckpt")
    return {
        "policy_value": _save(root, "policy_value"),
        "feasibility": _save(root, "feasibility"),
        "infeasible": _save(root, "feasibility", infeasible=True),
    }


@pytest.fixture(scope="module")
def task():
    return CubeProblem(primitives=["SC"]).sample_task(np.random.default_rng(0), primitives=["SC"])


def guide(**params) -> CubeGuide:
    return MODELS.build({"name": "cube_guide", **params}, path="method.model")


def test_priors_sum_to_one_aligned_with_the_actions(checkpoints, task):
    g = guide(policy_value_checkpoint=checkpoints["policy_value"])
    state = task.root()
    for _ in range(3):
        actions = list(task.actions(state))
        priors, value = g.predict(task, state, actions)
        assert len(priors) == len(actions) and math.isclose(sum(priors), 1.0, rel_tol=1e-9)
        assert all(p > 0 for p in priors) and math.isfinite(value) and -1 <= value <= 1
        backwards, value_2 = g.predict(task, state, actions[::-1])  # aligned with the given order
        np.testing.assert_allclose(backwards, priors[::-1], rtol=1e-9)
        assert value_2 == value
        state = task.step(state, actions[0])
    assert g.stats["calls"] == 6 and g.stats["gated"] == 0 and g.stats["net_time_s"] > 0
    assert len(g.encoder._poses) == 1  # segment poses computed once for the task


def test_the_gate_gives_uniform_priors_and_value_zero(checkpoints, task):
    actions = list(task.actions(task.root()))
    gated = guide(
        policy_value_checkpoint=checkpoints["policy_value"], feasibility_checkpoint=checkpoints["infeasible"]
    )
    assert gated.p_feasible(task, task.root(), actions) < 1e-6
    priors, value = gated.predict(task, task.root(), actions)
    assert priors == [1.0 / len(actions)] * len(actions) and value == 0.0
    assert gated.stats["gated"] == 1
    # the same classifier under a threshold it passes leaves the network's answer
    fresh = guide(
        policy_value_checkpoint=checkpoints["policy_value"],
        feasibility_checkpoint=checkpoints["feasibility"],
        feasibility_threshold=1e-9,
    )
    ungated = guide(policy_value_checkpoint=checkpoints["policy_value"])
    assert fresh.predict(task, task.root(), actions) == ungated.predict(task, task.root(), actions)


def test_config_checks_name_their_keys(checkpoints, tmp_path):
    with pytest.raises(ConfigError, match=r"^method\.model\.policy_value_checkpoint is required") as err:
        guide()
    assert "+experiment=manip_train_policy_value" in str(err.value)
    missing = tmp_path / "nope.pt"
    with pytest.raises(ConfigError, match=rf"^method\.model\.feasibility_checkpoint file {missing} does not"):
        guide(policy_value_checkpoint=checkpoints["policy_value"], feasibility_checkpoint=str(missing))
    with pytest.raises(ConfigError, match=r"^method\.model\.feasibility_threshold"):
        guide(policy_value_checkpoint=checkpoints["policy_value"], feasibility_threshold=0)
    with pytest.raises(ConfigError, match=r"policy_value_checkpoint .*holds a FeasibilityNet"):
        guide(policy_value_checkpoint=checkpoints["feasibility"])
    assert CubeGuideConfig(policy_value_checkpoint=checkpoints["policy_value"]).feasibility_checkpoint is None


def test_the_encoding_comes_from_the_checkpoint_and_must_match_the_networks(checkpoints, tmp_path):
    g = guide(policy_value_checkpoint=checkpoints["policy_value"])
    assert g.encoder.max_segments == 20 and g.encoder.horizons == (1, 4, 10) and g.encoder.goal_dim == 18
    with pytest.raises(
        ConfigError, match=r"^method\.model\.goal_horizon = \[1\] but .* goal_horizon = \[1, 4"
    ):
        guide(policy_value_checkpoint=checkpoints["policy_value"], goal_horizon=[1])
    bare = _save(tmp_path, "policy_value", encoding=None)
    with pytest.raises(ConfigError, match=r"^method\.model\.max_segments is not recorded"):
        guide(policy_value_checkpoint=bare)
    narrow = _save(
        tmp_path, "policy_value", goal_dim=6, encoding={"max_segments": 20, "goal_horizon": [1, 4]}
    )
    with pytest.raises(
        ConfigError, match=r"policy_value_checkpoint holds a network of goal_dim = 6, .* gives 12"
    ):
        guide(policy_value_checkpoint=narrow)


def test_rollout_priors_weigh_the_policy_by_the_classifier_of_each_child(checkpoints, task):
    plain = guide(policy_value_checkpoint=checkpoints["policy_value"])
    gated = guide(
        policy_value_checkpoint=checkpoints["policy_value"], feasibility_checkpoint=checkpoints["feasibility"]
    )
    actions = list(task.actions(task.root()))
    priors, _ = plain.predict(task, task.root(), actions)
    np.testing.assert_allclose(plain.rollout_priors(task, task.root(), actions), priors)  # no classifier
    weighted = np.array(gated.rollout_priors(task, task.root(), actions))
    p = np.array(
        [gated.p_feasible(task, task.step(task.root(), a), list(task.actions((a,)))) for a in actions]
    )
    np.testing.assert_allclose(weighted, np.array(priors) * p / np.sum(np.array(priors) * p), rtol=1e-5)
    assert (
        gated.stats["net_time_s"] > 0 and gated.stats["calls"] == 1 and gated.stats["states"] == len(actions)
    )


class _Fake:
    """A stand-in for a guide (not the cube guide): prior ~1 on the target's next bit, or uniform; value 0."""

    def __init__(self, target, *, confident: bool = True):
        self.target, self.confident = target, confident
        self.calls = 0

    def predict(self, problem, state, actions):
        self.calls += 1
        if not self.confident:
            return [1.0 / len(actions)] * len(actions), 0.0
        want = self.target[len(state)]
        return [0.999 if a == want else 0.001 for a in actions], 0.0


TARGET = (0, 1, 1, 0, 1, 0, 0, 1)


def _search(model, budget=255, seed=0, **params):
    problem = ToyBits(n=len(TARGET), target=TARGET)
    result = MCTS(budget=budget, selection="puct", exploration=0.5, model=model, **params).search(
        problem, None, rng=np.random.default_rng(seed)
    )
    return result, problem


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rollouts_drawn_from_a_confident_prior_check_the_target_first(seed):
    result, problem = _search(_Fake(TARGET), seed=seed, rollout_policy="model")
    assert result.status == "found" and problem.checks == [TARGET]  # the first rollout is the plan
    uniform, _ = _search(_Fake(TARGET), seed=seed)  # uniform rollouts: the tree has to walk down
    assert uniform.n_checks > 1


def test_children_are_predicted_in_one_batch_per_expansion():
    class Batched(_Fake):
        def __init__(self, target):
            super().__init__(target)
            self.batches: list[int] = []

        def predict_batch(self, problem, states, actions):
            self.batches.append(len(states))
            return [self.predict(problem, s, a) for s, a in zip(states, actions, strict=True)]

    model = Batched(TARGET)
    result, _ = _search(model, seed=0)
    assert result.status == "found"
    assert model.batches[0] == 1  # the root alone, then its two children together, and so on
    assert set(model.batches[1:]) == {2} and "model_time_s" not in result.stats  # a model without stats


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_puct_follows_a_confident_prior_with_fewer_checks(seed):
    guided, _ = _search(_Fake(TARGET), seed=seed)
    uniform, _ = _search(_Fake(TARGET, confident=False), seed=seed)
    assert guided.status == "found" and uniform.status == "found"
    assert guided.n_checks < uniform.n_checks
    assert guided.n_checks <= len(TARGET)  # at most one rollout check per level on the way down


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_gated_target_branch_is_still_found_within_the_budget(seed):
    # the prior points away from the target everywhere off it; on it, uniform and value 0 (the gate)
    wrong = tuple(1 - b for b in TARGET)

    class Misleading:
        def predict(self, problem, state, actions):
            if tuple(state) == TARGET[: len(state)]:
                return [0.5, 0.5], 0.0
            want = wrong[len(state)]
            return [0.999 if a == want else 0.001 for a in actions], 1.0

    result, problem = _search(Misleading(), budget=2 ** len(TARGET), seed=seed)
    assert result.status == "found"
    assert len(set(problem.checks)) == len(problem.checks) == result.n_checks <= 2 ** len(TARGET)


def _compose(*overrides: str):
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return compose(config_name="config", overrides=["method=learned_mcts", *overrides])


def test_learned_mcts_composes_and_builds_with_its_checkpoints(checkpoints):
    cfg = _compose(
        f"method.model.policy_value_checkpoint={checkpoints['policy_value']}",
        f"method.model.feasibility_checkpoint={checkpoints['feasibility']}",
    )
    assert cfg.method.label == "MCTS (learned)" and cfg.method.model.name == "cube_guide"
    check_method(cfg.method, path="method")
    parts = build_components(cfg)
    assert isinstance(parts.searcher, MCTS) and isinstance(parts.searcher.model, CubeGuide)
    assert parts.searcher.selection == "puct" and parts.searcher.exploration == 0.5
    assert parts.searcher.model.feasibility is not None
    assert parts.planner == "mcts+object_admm"


def test_learned_mcts_without_a_checkpoint_names_the_key():
    cfg = _compose("method.model.policy_value_checkpoint=null")
    with pytest.raises(ConfigError, match=r"^method\.model\.policy_value_checkpoint is required"):
        check_method(cfg.method, path="method")
    with pytest.raises(ConfigError, match=r"^method\.model\.policy_value_checkpoint is required"):
        build_components(cfg)


def test_importing_the_guide_and_loading_plugins_imports_no_torch():
    code = (
        "import sys, contactplan, contactplan.plugins as p\n"
        "p.load_all()\n"
        "import contactplan.models.cube_guide\n"
        "from contactplan.registry import MODELS\n"
        "assert 'cube_guide' in MODELS.names(), MODELS.names()\n"
        "assert 'torch' not in sys.modules\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
