"""Flat registries that map a config `name:` to the class or function that builds a component."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any


class Registry:
    """A named table of builders (classes or functions) of one kind of component.

    ``@SOLVERS.register("object_admm", config=ObjectADMMConfig)`` adds a builder and its typed config (a
    dataclass, see ``contactplan.config``); ``SOLVERS.build(node, path=..., **deps)`` checks the node against
    that dataclass (unknown keys, types, values; errors name ``path``) and calls ``builder(config, **deps)``.
    A builder registered without a config (an older plugin) gets the node's keys as keyword arguments.
    """

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._builders: dict[str, Callable[..., Any]] = {}
        self._configs: dict[str, type | None] = {}

    def register(
        self, name: str, *, config: type | None = None
    ) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
        def add(builder: Callable[..., Any]) -> Callable[..., Any]:
            if name in self._builders and self._builders[name] is not builder:
                raise KeyError(f"{self.kind} '{name}' is registered twice")
            self._builders[name] = builder
            self._configs[name] = config
            return builder

        return add

    def config_of(self, name: str) -> type | None:
        """The typed config dataclass of component ``name`` (None if it registered none)."""
        self.get(name)
        return self._configs.get(name)

    def names(self) -> list[str]:
        return sorted(self._builders)

    def get(self, name: str) -> Callable[..., Any]:
        if name not in self._builders:
            raise KeyError(
                f"unknown {self.kind} '{name}'; registered {self.kind}s: {', '.join(self.names()) or 'none'}"
            )
        return self._builders[name]

    def build(self, cfg: Mapping[str, Any], *, path: str | None = None, **deps: Any) -> Any:
        """Build the component named by ``cfg["name"]`` from its config node and the runtime ``deps``.

        Args:
            cfg: the component's config node (``name:`` and its parameters).
            path: the node's key in the run config, for error messages (default: the registry's kind).
            **deps: runtime dependencies (a robot, a model, ...), passed as keyword arguments.
        """
        from contactplan.config import ConfigError, make_config

        path = path or self.kind
        params = _plain(cfg)
        if "name" not in params:
            raise KeyError(f"{path} has no 'name' key; registered {self.kind}s: {', '.join(self.names())}")
        name = params["name"]
        builder = self.get(name)
        config = self._configs.get(name)
        if config is not None:
            built = make_config(config, params, path=path)
            try:
                return builder(built, **deps)
            except ConfigError as err:  # a check of the builder's (a file's contents): the key in full
                if err.key == path or err.key.startswith(f"{path}."):
                    raise
                raise err.under(path) from None
        params.pop("name")
        try:
            return builder(**params, **deps)
        except TypeError as err:
            raise TypeError(f"{path} ({self.kind} '{name}'): {err}") from err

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
