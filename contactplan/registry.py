"""Flat registries that map a config `name:` to the class or function that builds a component."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any


class Registry:
    """A named table of builders (classes or functions) of one kind of component.

    ``@SOLVERS.register("object_admm")`` adds a builder; ``SOLVERS.build(cfg, **deps)`` calls it
    with the config node's keys (all but ``name``) plus the runtime dependencies as keyword arguments.
    """

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._builders: dict[str, Callable[..., Any]] = {}

    def register(self, name: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
        def add(builder: Callable[..., Any]) -> Callable[..., Any]:
            if name in self._builders and self._builders[name] is not builder:
                raise KeyError(f"{self.kind} '{name}' is registered twice")
            self._builders[name] = builder
            return builder

        return add

    def names(self) -> list[str]:
        return sorted(self._builders)

    def get(self, name: str) -> Callable[..., Any]:
        if name not in self._builders:
            raise KeyError(
                f"unknown {self.kind} '{name}'; registered {self.kind}s: {', '.join(self.names()) or 'none'}"
            )
        return self._builders[name]

    def build(self, cfg: Mapping[str, Any], **deps: Any) -> Any:
        """Build the component named by ``cfg["name"]`` from the other keys of ``cfg`` and ``deps``."""
        params = _plain(cfg)
        if "name" not in params:
            raise KeyError(f"{self.kind} config has no 'name' key; registered: {', '.join(self.names())}")
        name = params.pop("name")
        builder = self.get(name)
        try:
            return builder(**params, **deps)
        except TypeError as err:
            raise TypeError(f"{self.kind} '{name}': {err}") from err

    def __contains__(self, name: str) -> bool:
        return name in self._builders


def _plain(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """A plain dict copy of a mapping (OmegaConf nodes are resolved to containers)."""
    try:
        from omegaconf import DictConfig, OmegaConf
    except ImportError:  # pragma: no cover - omegaconf is a dependency
        return dict(cfg)
    if isinstance(cfg, DictConfig):
        return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
    return dict(cfg)


PROBLEMS = Registry("problem")
SEARCHERS = Registry("searcher")
SOLVERS = Registry("solver")
SIMULATORS = Registry("simulator")
MODELS = Registry("model")
JOBS = Registry("job")
LOGGERS = Registry("logger")
ROBOTS = Registry("robot")
CHECKERS = Registry("checker")

ALL_REGISTRIES: dict[str, Registry] = {
    r.kind: r for r in (PROBLEMS, SEARCHERS, SOLVERS, SIMULATORS, MODELS, JOBS, LOGGERS, ROBOTS, CHECKERS)
}
