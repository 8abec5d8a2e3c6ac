"""Appends the ``conf/`` folder of every installed ``contactplan.plugins`` package to Hydra's search path."""

from __future__ import annotations

import importlib.util
from importlib.metadata import entry_points
from pathlib import Path

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin

ENTRY_POINT_GROUP = "contactplan.plugins"  # same as contactplan.plugins.ENTRY_POINT_GROUP


def plugin_conf_dirs() -> list[tuple[str, Path]]:
    """``(entry point name, <plugin package>/conf)`` for each installed plugin that has a conf folder.

    The plugin's package is located with ``importlib.util.find_spec`` on its top-level package, which
    does not import it: composing a config must stay cheap and must not run plugin code.
    """
    found: list[tuple[str, Path]] = []
    seen: set[Path] = set()
    for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        top = ep.module.split(".")[0]
        try:
            spec = importlib.util.find_spec(top)
        except (ImportError, ValueError):
            spec = None
        if spec is None or not spec.submodule_search_locations:
            continue
        for location in spec.submodule_search_locations:
            conf = Path(location) / "conf"
            if conf.is_dir() and conf.resolve() not in seen:
                seen.add(conf.resolve())
                found.append((ep.name, conf))
    return found


class ContactplanSearchPathPlugin(SearchPathPlugin):
    """Makes plugin YAMLs (e.g. ``conf/searcher/random_shooting.yaml``) selectable as group options."""

    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        for name, conf in plugin_conf_dirs():
            search_path.append(provider=f"contactplan-plugin-{name}", path=f"file://{conf}")
