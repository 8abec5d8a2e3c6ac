"""Every YAML option composes as an override of config.yaml; registry groups and registries match."""

from __future__ import annotations

from pathlib import Path

import pytest
from component_options import NESTED, option_overrides
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from contactplan import plugins
from contactplan.registry import ALL_REGISTRIES
from hydra_plugins.contactplan_searchpath.searchpath import plugin_conf_dirs

REPO = Path(__file__).resolve().parents[2]
CONF = REPO / "conf"
HYDRA_OWN = {"hydra"}


def conf_roots() -> list[Path]:
    return [CONF, *(conf for _, conf in plugin_conf_dirs())]


def options() -> list[tuple[str, str, Path]]:
    """``(group, option, file)`` for each YAML directly in a group folder of conf/ or a plugin's conf/."""
    found = []
    for root in conf_roots():
        for group_dir in sorted(p for p in root.iterdir() if p.is_dir() and p.name not in HYDRA_OWN):
            for yaml in sorted(group_dir.glob("*.yaml")):
                found.append((group_dir.name, yaml.stem, yaml))
    return found


def default_groups() -> set[str]:
    groups = set()
    for entry in OmegaConf.load(CONF / "config.yaml").defaults:
        if isinstance(entry, str):
            continue
        for key in entry:
            if not str(key).startswith(("override ", "/schema")):
                groups.add(str(key))
    return groups


OPTIONS = options()


def _compose(overrides: list[str]):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


def test_the_root_config_composes_and_names_every_registry_group():
    cfg = _compose([])
    for group in default_groups():
        assert group in cfg, group
        if group in ALL_REGISTRIES:
            assert "name" in cfg[group], group
    assert cfg.seed == 0 and cfg.name == "default" and cfg.trials == 1


@pytest.mark.parametrize(("group", "option", "path"), OPTIONS, ids=[f"{g}/{o}" for g, o, _ in OPTIONS])
def test_option_composes_and_names_registered_components(group: str, option: str, path: Path):
    cfg = _compose(option_overrides(group, option, default_groups()))
    plugins.load_all()
    for kind, registry in ALL_REGISTRIES.items():
        node = OmegaConf.select(cfg, NESTED.get(kind, (kind,))[0])
        if node is None:
            continue
        assert "name" in node, f"{path}: the composed '{kind}' node has no name: key"
        assert node.name in registry, (
            f"{path}: {kind} '{node.name}' is not registered; registered: {', '.join(registry.names())}"
        )


def yaml_names(group: str) -> set[str]:
    names = set()
    for g, _, path in OPTIONS:
        if g == group:
            name = OmegaConf.load(path).get("name")
            if name is not None:
                names.add(name)
    return names


def _registered() -> list[tuple[str, str]]:
    plugins.load_all()
    return [(kind, name) for kind, reg in sorted(ALL_REGISTRIES.items()) for name in reg.names()]


@pytest.mark.parametrize(("kind", "name"), _registered(), ids=[f"{k}:{n}" for k, n in _registered()])
def test_every_registered_name_has_a_yaml_option(kind: str, name: str):
    assert name in yaml_names(kind), (
        f"{kind} '{name}' is registered but no conf/{kind}/*.yaml (or plugin conf/) has name: {name}"
    )


def test_group_options_of_registry_groups_carry_a_name():
    for group, _, path in OPTIONS:
        if group in ALL_REGISTRIES:
            node = OmegaConf.load(path)
            assert "name" in node, f"{path} has no name: key (the registry key)"
