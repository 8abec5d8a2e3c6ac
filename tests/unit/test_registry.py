"""The Registry: register, get, build, names, and its error messages."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from contactplan.registry import ALL_REGISTRIES, JOBS, LOGGERS, SEARCHERS, Registry


def make() -> Registry:
    reg = Registry("widget")

    @reg.register("box")
    class Box:
        def __init__(self, *, size: float = 1.0, colour: str = "red", dep=None) -> None:
            self.size, self.colour, self.dep = size, colour, dep

    return reg


def test_register_get_names():
    reg = make()
    assert reg.names() == ["box"]
    assert "box" in reg and "crate" not in reg
    assert reg.get("box").__name__ == "Box"


def test_build_passes_config_keys_and_runtime_deps():
    reg = make()
    box = reg.build({"name": "box", "size": 2.5}, dep="solver")
    assert (box.size, box.colour, box.dep) == (2.5, "red", "solver")


def test_build_from_dictconfig_resolves_interpolations():
    reg = make()
    cfg = OmegaConf.create({"base": 3.0, "w": {"name": "box", "size": "${base}"}})
    assert reg.build(cfg.w).size == 3.0


def test_unknown_name_lists_the_registered_ones():
    reg = make()
    with pytest.raises(KeyError, match=r"unknown widget 'crate'.*box"):
        reg.build({"name": "crate"})


def test_missing_name_key():
    with pytest.raises(KeyError, match="no 'name' key"):
        make().build({"size": 1.0})


def test_wrong_key_names_the_component():
    with pytest.raises(TypeError, match=r"widget 'box'.*weight"):
        make().build({"name": "box", "weight": 1.0})


def test_registering_another_builder_under_a_taken_name_fails():
    reg = make()
    with pytest.raises(KeyError, match="registered twice"):
        reg.register("box")(lambda: None)


def test_registering_the_same_builder_again_is_allowed():
    reg = Registry("widget")

    def f():
        return 1

    reg.register("f")(f)
    reg.register("f")(f)
    assert reg.names() == ["f"]


def test_all_registries_are_keyed_by_kind():
    assert ALL_REGISTRIES["searcher"] is SEARCHERS
    assert ALL_REGISTRIES["job"] is JOBS and ALL_REGISTRIES["logger"] is LOGGERS
    kinds = {"problem", "searcher", "solver", "simulator", "model", "job", "logger", "robot", "checker"}
    assert set(ALL_REGISTRIES) == kinds
    assert all(kind == reg.kind for kind, reg in ALL_REGISTRIES.items())


# Suffixes that keep a module from shadowing the third-party package of the same name (mujoco, wandb).
NAME_SUFFIXES = {"simulator": "_sim", "logger": "_logger"}


def test_every_component_lives_in_the_file_named_as_its_key():
    """Name = place: ``@SOLVERS.register("object_admm")`` is in ``.../object_admm.py`` (plugins too); a
    problem is a package named as its key; simulators and loggers may add their suffix."""
    import inspect
    from pathlib import Path

    from contactplan import plugins

    plugins.load_all()
    misplaced = []
    for kind, registry in ALL_REGISTRIES.items():
        for name in registry.names():
            path = Path(inspect.getfile(registry.get(name)))
            allowed = {name, name + NAME_SUFFIXES.get(kind, "\0")}
            if path.stem not in allowed and not (path.stem == kind and path.parent.name == name):
                misplaced.append(f"{kind} '{name}' in {path.parent.name}/{path.name}")
    assert not misplaced, misplaced
