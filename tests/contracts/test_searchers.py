"""Every registered searcher builds from its YAML and solves the toy problem without double checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf
from toy_problem import ToyBits

from contactplan import plugins
from contactplan.problems.base import SearchResult
from contactplan.registry import SEARCHERS
from hydra_plugins.contactplan_searchpath.searchpath import plugin_conf_dirs

REPO = Path(__file__).resolve().parents[2]

plugins.load_all()
NAMES = SEARCHERS.names()


def searcher_yaml(name: str):
    roots = [REPO / "conf", *(conf for _, conf in plugin_conf_dirs())]
    for root in roots:
        for path in sorted((root / "searcher").glob("*.yaml")):
            node = OmegaConf.load(path)
            if node.get("name") == name and path.stem == name:
                return node
    for root in roots:
        for path in sorted((root / "searcher").glob("*.yaml")):
            node = OmegaConf.load(path)
            if node.get("name") == name:
                return node
    pytest.fail(f"searcher '{name}' has no YAML option")


def build(name: str):
    return SEARCHERS.build(searcher_yaml(name), model=None)


@pytest.mark.parametrize("name", NAMES)
def test_finds_the_only_feasible_sequence(name: str):
    problem = ToyBits(n=3, target=(1, 0, 1))
    result = build(name).search(problem, None, rng=np.random.default_rng(0))
    assert isinstance(result, SearchResult)
    assert result.status == "found"
    assert result.state == (1, 0, 1)
    assert result.evaluation is not None and result.evaluation.feasible
    assert result.n_checks == len(set(problem.checks)) <= 8
    assert len(problem.checks) == len(set(problem.checks)), "a sequence was checked twice"
    assert result.time_s >= 0 and result.n_iterations >= 1


@pytest.mark.parametrize("name", NAMES)
def test_no_feasible_sequence_is_a_result_not_a_crash(name: str):
    problem = ToyBits(n=3, target=None)
    result = build(name).search(problem, None, rng=np.random.default_rng(1))
    assert result.status == "no_plan"
    assert result.evaluation is None or not result.evaluation.feasible
    assert len(problem.checks) == len(set(problem.checks)) == result.n_checks <= 8


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_result(name: str):
    a = build(name).search(ToyBits(n=4, target=(0, 1, 1, 0)), None, rng=np.random.default_rng(5))
    b = build(name).search(ToyBits(n=4, target=(0, 1, 1, 0)), None, rng=np.random.default_rng(5))
    assert (a.status, a.state, a.n_checks, a.n_iterations) == (b.status, b.state, b.n_checks, b.n_iterations)
