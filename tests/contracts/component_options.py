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
