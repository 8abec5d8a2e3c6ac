"""Find the YAML option of a registered component in conf/ or an installed plugin's conf/."""

from __future__ import annotations

from pathlib import Path

import pytest
from omegaconf import DictConfig, OmegaConf

from hydra_plugins.contactplan_searchpath.searchpath import plugin_conf_dirs

REPO = Path(__file__).resolve().parents[2]


def component_yaml(group: str, name: str) -> DictConfig:
    """The option of ``group`` whose ``name:`` is ``name`` (the file of the same stem first)."""
    roots = [REPO / "conf", *(conf for _, conf in plugin_conf_dirs())]
    paths = [p for root in roots for p in sorted((root / group).glob("*.yaml"))]
    for path in sorted(paths, key=lambda p: p.stem != name):
        node = OmegaConf.load(path)
        if node.get("name") == name:
            return node
    pytest.fail(f"{group} '{name}' has no YAML option")


def composed_option(group: str, name: str) -> DictConfig:
    """The ``group`` node of the root config composed with option ``name`` (its own defaults applied)."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        root = compose(config_name="config")
        prefix = "" if group in root else "+"
        return compose(config_name="config", overrides=[f"{prefix}{group}={name}"])[group]


def build_problem(name: str):
    """Problem ``name`` from its YAML, with the runtime dependencies it declares (``runtime_dependencies``:
    group -> option, e.g. the stepping-stone problem's dynamic checker) built from theirs."""
    from contactplan.registry import ALL_REGISTRIES, PROBLEMS

    deps = {
        group: ALL_REGISTRIES[group].build(composed_option(group, option))
        for group, option in getattr(PROBLEMS.get(name), "runtime_dependencies", {}).items()
    }
    return PROBLEMS.build(component_yaml("problem", name), **deps)
