"""Find the YAML option of a registered component in conf/ or an installed plugin's conf/."""

from __future__ import annotations

from pathlib import Path

import pytest
from omegaconf import DictConfig, OmegaConf

from hydra_plugins.contactplan_searchpath.searchpath import plugin_conf_dirs

REPO = Path(__file__).resolve().parents[1]


# Groups selected inside another node, not at the root: (package, overrides that compose that node).
NESTED = {
    "searcher": ("method.searcher", []),
    "solver": ("method.solver", []),
    "model": ("method.model", []),
    "gait": ("checker.gait", ["+checker=centroidal"]),
}
# Nested groups that no option lists in its defaults (a method has no model until one is added).
APPENDED = {"model"}


def option_file(group: str, name: str) -> str:
    """The stem of the option of ``group`` whose ``name:`` is ``name`` (the file of the same stem first)."""
    roots = [REPO / "conf", *(conf for _, conf in plugin_conf_dirs())]
    paths = [p for root in roots for p in sorted((root / group).glob("*.yaml"))]
    for path in sorted(paths, key=lambda p: p.stem != name):
        if OmegaConf.load(path).get("name") == name:
            return path.stem
    pytest.fail(f"{group} '{name}' has no YAML option")


def option_overrides(group: str, option: str, root_groups: set[str]) -> list[str]:
    """The overrides that select ``option`` of ``group`` where the configs use it."""
    if group in NESTED:
        package, base = NESTED[group]
        prefix = "+" if group in APPENDED else ""
        return [*base, f"{prefix}{group}@{package}={option}"]
    prefix = "" if group in root_groups else "+"
    return [f"{prefix}{group}={option}"]


def composed_option(group: str, name: str) -> DictConfig:
    """The ``group`` node whose ``name:`` is ``name``, composed as a run composes it (schema, defaults)."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        root = compose(config_name="config")
        selected = {key for key, value in root.items() if value is not None}
        overrides = option_overrides(group, option_file(group, name), selected)
        cfg = compose(config_name="config", overrides=overrides)
    return OmegaConf.select(cfg, NESTED.get(group, (group,))[0])


def build_problem(name: str):
    """Problem ``name`` from its YAML, with the runtime dependencies it declares (``runtime_dependencies``:
    group -> option, e.g. the stepping-stone problem's dynamic checker) built from theirs."""
    from contactplan.registry import ALL_REGISTRIES, PROBLEMS

    deps = {
        group: ALL_REGISTRIES[group].build(composed_option(group, option))
        for group, option in getattr(PROBLEMS.get(name), "runtime_dependencies", {}).items()
    }
    return PROBLEMS.build(composed_option("problem", name), **deps)
