"""Loads the built-in components and every installed ``contactplan.plugins`` entry point."""

from __future__ import annotations

import importlib
import logging
from importlib.metadata import EntryPoint, entry_points

log = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "contactplan.plugins"

# Importing a module registers its components; each must import (a typo here is an error, not a skip).
BUILTIN_MODULES: list[str] = [
    "contactplan.loggers.none",
    "contactplan.loggers.wandb_logger",
    "contactplan.problems.cube.problem",
    "contactplan.problems.stepping_stones.problem",
    "contactplan.robots.two_fingers",
    "contactplan.robots.solo12",
    "contactplan.simulators.pybullet_sim",
    "contactplan.simulators.mujoco_sim",
    "contactplan.simulators.pybullet_fingers",
    "contactplan.simulators.mujoco_fingers",
    "contactplan.searchers.mcts",
    "contactplan.searchers.direct",
    "contactplan.searchers.policy",
    "contactplan.solvers.object_admm",
    "contactplan.solvers.miqp",
    "contactplan.solvers.centroidal_admm",
    "contactplan.checkers.physics",
    "contactplan.checkers.centroidal",
    "contactplan.models.policy_value",
    "contactplan.models.feasibility",
    "contactplan.models.cube_guide",
    "contactplan.models.mlp",
    "contactplan.models.pointer_net",
    "contactplan.models.unet1d",
    "contactplan.jobs.plan",
    "contactplan.jobs.benchmark",
    "contactplan.jobs.sequence_stats",
    "contactplan.jobs.stones_plan",
    "contactplan.jobs.stones_benchmark",
    "contactplan.jobs.stones_collect",
    "contactplan.jobs.stones_policy",
    "contactplan.jobs.compare",
    "contactplan.jobs.gather",
    "contactplan.jobs.collect",
    "contactplan.jobs.train",
    "contactplan.jobs.manip_execute",
]


class PluginError(RuntimeError):
    """An installed plugin failed to load."""


_loaded = False


def plugin_entry_points() -> list[EntryPoint]:
    """The installed entry points of group ``contactplan.plugins``, sorted by name."""
    return sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda ep: ep.name)


def load_all(*, force: bool = False) -> list[str]:
    """Import the built-in modules, then load every plugin entry point (once per process).

    Args:
        force: load again even if already loaded (registration is idempotent for the same objects).

    Returns:
        The names of the plugins (entry points) that were loaded.

    Raises:
        PluginError: a plugin's entry point failed to load; the message names the plugin.
    """
    global _loaded
    eps = plugin_entry_points()
    if _loaded and not force:
        return [ep.name for ep in eps]
    for module in BUILTIN_MODULES:
        importlib.import_module(module)
    loaded = []
    for ep in eps:
        try:
            ep.load()
        except Exception as err:
            dist = getattr(ep.dist, "name", None) or "unknown distribution"
            raise PluginError(
                f"contactplan plugin '{ep.name}' ({ep.value}, from {dist}) failed to load: "
                f"{type(err).__name__}: {err}"
            ) from err
        loaded.append(ep.name)
        log.debug("loaded plugin %s (%s)", ep.name, ep.value)
    _loaded = True
    return loaded
