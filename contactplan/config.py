"""Typed configs: the error that names a config key, value checks, and validation of a composed config.

Every registered component declares a frozen, keyword-only dataclass of its parameters (its defaults stand
there and nowhere else) and registers it with its builder: ``@SOLVERS.register("object_admm",
config=ObjectADMMConfig)``. The dataclasses are stored in Hydra's ConfigStore as ``schema/<kind>/<name>``
and each YAML option starts from its schema (``defaults: [/schema/solver/object_admm@_here_]``), so that a
wrong key or type in a YAML file or on the command line fails while Hydra composes. ``make_config`` checks
a node once more when the component is built, with the node's full key path: this also catches keys that
Hydra's ``+key=value`` adds past a schema, and the values that ``__post_init__`` refuses.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from typing import Any, TypeVar

C = TypeVar("C")


class ConfigError(ValueError):
    """A config value or key that is not allowed.

    Attributes:
        key: the key's path (``rho`` where a dataclass raises it; ``job.methods.mcts_u.solver.rho`` once
            ``make_config`` has placed it).
        message: what is wrong, without the key.
    """

    def __init__(self, key: str, message: str) -> None:
        self.key, self.message = key, message
        super().__init__(f"{key} {message}")

    def under(self, prefix: str | None) -> ConfigError:
        """The same error with its key placed under ``prefix``."""
        if not prefix:
            return self
        return ConfigError(f"{prefix}.{self.key}" if self.key else prefix, self.message)


def require(ok: bool, key: str, message: str) -> None:
    """Raise ``ConfigError(key, message)`` unless ``ok``."""
    if not ok:
        raise ConfigError(key, message)


def positive(cfg: Any, *keys: str) -> None:
    """Each of ``keys`` of ``cfg`` is a number > 0."""
    for key in keys:
        value = getattr(cfg, key)
        require(value is not None and value > 0, key, f"must be > 0, got {value!r}")


def at_least(cfg: Any, minimum: float, *keys: str) -> None:
    """Each of ``keys`` of ``cfg`` is a number >= ``minimum``."""
    for key in keys:
        value = getattr(cfg, key)
        require(value is not None and value >= minimum, key, f"must be >= {minimum}, got {value!r}")


def counts(cfg: Any, *keys: str) -> None:
    """Each of ``keys`` of ``cfg`` is an integer >= 1 (not a bool, not 2.5): iterations, budgets, trials."""
    for key in keys:
        value = getattr(cfg, key)
        ok = isinstance(value, int) and not isinstance(value, bool) and value >= 1
        require(ok, key, f"must be an integer >= 1, got {value!r}")


def one_of(cfg: Any, key: str, allowed: Iterable[Any]) -> None:
    """``cfg.<key>`` is one of ``allowed``."""
    allowed = tuple(allowed)
    value = getattr(cfg, key)
    require(value in allowed, key, f"must be one of {', '.join(map(str, allowed))}, got {value!r}")


def _unlock(node: Any) -> None:
    """Clear the read-only flag that OmegaConf puts on frozen dataclasses, at every level."""
    from omegaconf import DictConfig, ListConfig, OmegaConf

    OmegaConf.set_readonly(node, None)
    if isinstance(node, DictConfig):
        for key in node.keys():
            child = node._get_node(key)
            if isinstance(child, (DictConfig, ListConfig)):
                _unlock(child)
    elif isinstance(node, ListConfig):
        for i in range(len(node)):
            child = node._get_node(i)
            if isinstance(child, (DictConfig, ListConfig)):
                _unlock(child)


def schema_node(cls: type) -> Any:
    """``cls`` as an OmegaConf node that YAML files and overrides may change (typed, not read-only)."""
    from omegaconf import OmegaConf

    node = OmegaConf.structured(cls)
    _unlock(node)
    return node


def make_config(cls: type[C], node: Mapping[str, Any] | C | None, *, path: str) -> C:
    """The dataclass ``cls`` from a config node: unknown keys, wrong types and bad values are refused.

    Args:
        cls: a dataclass whose ``__post_init__`` raises ``ConfigError`` with the bare field name.
        node: a mapping (DictConfig or dict) of some of ``cls``'s fields, an instance of ``cls`` (returned as
            it is), or None (the defaults).
        path: the node's full key in the run config (``job.methods.mcts_u.solver``), put before every key
            an error names.

    Raises:
        ConfigError: the message names the full key, e.g. ``job.methods.mcts_u.solver.rho must be > 0``.
    """
    from omegaconf import DictConfig, OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    if isinstance(node, cls):
        return node
    if node is None:
        node = {}
    if isinstance(node, DictConfig):
        try:
            node = OmegaConf.to_container(node, resolve=True)
        except OmegaConfBaseException as err:
            raise ConfigError(_join(path, err.full_key), _first_line(err.msg)) from err
    if not isinstance(node, Mapping):
        raise ConfigError(path, f"must be a mapping of {cls.__name__} keys, got {node!r}")
    # nested configs first, so that a value check of theirs names its own path (checker.gait.period)
    for f in dataclasses.fields(cls):
        sub = _dataclass_type(cls, f.name)
        if sub is not None and isinstance(node.get(f.name), Mapping):
            make_config(sub, node[f.name], path=_join(path, f.name))
    try:
        merged = OmegaConf.merge(schema_node(cls), node)
        # a mapping-valued key given in the node replaces its default rather than joining it, so that a
        # composed node from which a key was deleted (~job.settings.randomised) does not get it back
        for f in dataclasses.fields(cls):
            if f.name in node and isinstance(node[f.name], Mapping) and _dataclass_type(cls, f.name) is None:
                merged[f.name] = node[f.name]
        return OmegaConf.to_object(merged)  # type: ignore[return-value]
    except ConfigError as err:
        raise err.under(path) from None
    except OmegaConfBaseException as err:
        key = err.full_key
        message = _first_line(err.msg)
        if message.startswith("Key '") and " not in " in message:
            # nested configs were checked first: an unknown key here is one of cls's own
            message = f"is not a key here; allowed: {', '.join(f.name for f in dataclasses.fields(cls))}"
        raise ConfigError(_join(path, key), message) from None


def _dataclass_type(owner: type, field_name: str) -> type | None:
    import typing

    hint = typing.get_type_hints(owner).get(field_name)
    return hint if dataclasses.is_dataclass(hint) else None


def _join(path: str, key: Any) -> str:
    key = "" if key is None else str(key)
    return f"{path}.{key}" if path and key else (path or key)


def _first_line(message: str) -> str:
    return str(message).strip().splitlines()[0] if message else ""


def register_schemas(*, typed: bool = True) -> None:
    """Store every registered component's config dataclass as ``schema/<kind>/<name>`` in Hydra's
    ConfigStore (the YAML options name them in their defaults lists); call after ``plugins.load_all()``.

    Args:
        typed: False stores empty nodes under the same names, for ``--help``: Hydra copies the whole store
            once per group option it lists, which the typed nodes make take seconds; the help then shows the
            options and a config without defaults (``--cfg job`` prints them).
    """
    from hydra.core.config_store import ConfigStore

    from contactplan.registry import ALL_REGISTRIES

    store = ConfigStore.instance()
    for kind, registry in ALL_REGISTRIES.items():
        for name in registry.names():
            cls = registry.config_of(name)
            if cls is not None:
                store.store(group=f"schema/{kind}", name=name, node=schema_node(cls) if typed else {})
    from contactplan.controllers.gait import JumpGait

    for group, name, cls in (
        ("schema/gait", "jump", JumpGait),
        ("schema", "method", MethodConfig),
        ("schema", "run", RunConfig),
    ):
        store.store(group=group, name=name, node=schema_node(cls) if typed else {})


@dataclasses.dataclass(frozen=True, kw_only=True)
class MethodConfig:
    """A method: what one row of a results table compares (``conf/method/``).

    Attributes:
        label: its name in tables (None: the method's key).
        searcher: the searcher's config node (``name:`` and its parameters).
        solver: the solver's config node.
        model: the model's config node, or None for an untrained method.
        force_tol: N, bound on a plan's mean force residual for it to count as valid (None: the job's).
        torque_tol: N·m, bound on a plan's mean torque residual (None: the job's).
    """

    label: str | None = None
    searcher: Any = None
    solver: Any = None
    model: Any = None
    force_tol: float | None = None
    torque_tol: float | None = None

    def __post_init__(self) -> None:
        for part in ("searcher", "solver"):
            node = getattr(self, part)
            require(isinstance(node, Mapping) and "name" in node, part, f"must be a {part} node with name:")
        for key in ("force_tol", "torque_tol"):
            value = getattr(self, key)
            require(value is None or value > 0, key, f"must be > 0 or null, got {value!r}")


@dataclasses.dataclass(frozen=True, kw_only=True)
class RunConfig:
    """The run config's own keys (``conf/config.yaml``); the group nodes are checked by their registries.

    Attributes:
        name: the run's name, a folder of ``outputs/<job>/``.
        seed: every draw of the run follows from it (>= 0).
        trials: seeded trials per task group, for the jobs that run trials (>= 1).
        task_file: a file of tasks to plan instead of drawn ones (the jobs that read one).
        threads: BLAS / OpenMP / torch threads of the process (>= 1); several runs on one machine each take 1.
    """

    name: str = "default"
    seed: int = 0
    trials: int = 1
    task_file: str | None = None
    threads: int = 1
    job: Any = None
    problem: Any = None
    robot: Any = None
    method: Any = None
    checker: Any = None
    simulator: Any = None
    logger: Any = None

    def __post_init__(self) -> None:
        at_least(self, 0, "seed")
        at_least(self, 1, "trials", "threads")


def configure(cls: type[C], cfg: C | None, params: Mapping[str, Any]) -> C:
    """A component's config from Python: ``cfg`` itself, or one made from ``params`` (keyword values, nested
    configs as dicts), checked as a config node is.

    Components take ``Component(cfg)`` or ``Component(key=value, ...)``; giving both is an error.
    """
    if cfg is not None:
        if params:
            raise TypeError(f"give a {cls.__name__} or keyword parameters, not both: {', '.join(params)}")
        if not isinstance(cfg, cls):
            raise TypeError(f"expected a {cls.__name__}, got {type(cfg).__name__}")
        return cfg
    return make_config(cls, dict(params), path="")


# Overrides of these never reach a job: Hydra's own settings and the experiment / sweep deltas.
_NOT_JOB_KEYS = {"hydra", "experiment", "sweep"}


def override_root_key(override: str) -> str | None:
    """The run-config key an override changes: ``+job.methods.a.solver.rho=3`` -> ``job``,
    ``method/searcher=random_shooting`` -> ``method``, ``searcher@method.searcher=x`` -> ``method``;
    None for Hydra's and the experiment/sweep groups, and for deletions (``~problem``: taking out what a
    job does not read is never refused)."""
    if override.startswith("~"):
        return None
    key = override.split("=", 1)[0].lstrip("+")
    if "@" in key:
        key = key.split("@", 1)[1]
    root = key.replace("/", ".").split(".", 1)[0]
    return None if root in _NOT_JOB_KEYS or root.startswith("hydra") else root


def check_method(node: Any, *, path: str) -> MethodConfig:
    """A method node (``method`` or ``job.methods.<key>``) and its searcher, solver and model nodes."""
    from contactplan.registry import MODELS, SEARCHERS, SOLVERS

    method = make_config(MethodConfig, node, path=path)
    for part, registry in (("searcher", SEARCHERS), ("solver", SOLVERS), ("model", MODELS)):
        sub = getattr(method, part)
        if sub is not None:
            check_component(registry, sub, path=f"{path}.{part}")
    return method


def check_component(registry: Any, node: Any, *, path: str) -> Any:
    """A component node against its registered config (the name must be registered)."""
    if not isinstance(node, Mapping) or "name" not in node:
        raise ConfigError(path, f"must be a {registry.kind} node with name:, got {node!r}")
    cls = registry.config_of(str(node["name"]))
    return make_config(cls, node, path=path) if cls is not None else node


def check_run_config(cfg: Any, *, overrides: Iterable[str] | None = ()) -> RunConfig:
    """Check a whole composed run config before anything runs.

    The run's own keys (``RunConfig``), the job's node (its registered config, methods included), every
    component group it composes, and the command line: an override of a key that the chosen job does not
    read (its config's ``reads``) is refused rather than silently ignored.

    Returns:
        The run's own keys, checked (``RunConfig``; its group nodes as they are).

    Raises:
        ConfigError: naming the full key.
    """
    from contactplan.registry import ALL_REGISTRIES, JOBS

    run = make_config(RunConfig, cfg, path="")
    job_node = cfg.get("job")
    if not isinstance(job_node, Mapping) or "name" not in job_node:
        raise ConfigError("job", "must be a job node with name:")
    job = check_component(JOBS, job_node, path="job")
    for key, method in (getattr(job, "methods", None) or {}).items():
        check_method(method, path=f"job.methods.{key}")
    reads = set(getattr(type(job), "reads", ())) | {"job", "name", "seed", "threads", "logger"}
    for override in overrides or ():
        root = override_root_key(override)
        if root is not None and root not in reads:
            raise ConfigError(
                override.split("=", 1)[0].lstrip("+~"),
                f"is not read by job '{job_node['name']}' (it reads: {', '.join(sorted(reads))})",
            )
    for group in ("problem", "robot", "checker", "simulator", "logger"):
        node = cfg.get(group)
        if node is not None and group in reads:
            check_component(ALL_REGISTRIES[group], node, path=group)
    if cfg.get("method") is not None and "method" in reads:
        check_method(cfg.method, path="method")
    return run
