"""The learned guide of the cube search (paper sec. 3.2; SPEC "Tree search", learned guidance).

A guide is no network: it is the encoder (:class:`~contactplan.problems.cube.encoding.CubeEncoder`) and the
trained networks loaded from their checkpoints, behind the one method the tree search calls,
``predict(problem, state, actions) -> (priors, value)`` (``MCTS(model=...)``). The policy-value network gives
the priors (a softmax over the legal modes) and the value; the feasibility classifier, if given, gates it:
where P(feasible) < ``feasibility_threshold`` the state gets a uniform prior and value 0, as in MCTS^U. The
gate never removes a child, so the search stays complete (it only stops favouring that branch).

Registry convention: a model whose config names checkpoint files (``*_checkpoint`` keys) is such a guide
and not an ``nn.Module``; the network contract (``tests/contracts/test_models.py``) covers the others.

torch is imported when a guide is built, never when this module is imported.
"""

from __future__ import annotations

import time
from collections.abc import Hashable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from contactplan.config import ConfigError, counts, positive, require
from contactplan.problems.cube.encoding import CubeEncoder, legal_mask, mode_index
from contactplan.registry import MODELS

HINT = "train one: +experiment=manip_train_policy_value"


@dataclass(frozen=True, kw_only=True)
class CubeGuideConfig:
    """Parameters of :class:`CubeGuide` (``model=cube_guide``).

    Attributes:
        policy_value_checkpoint: the policy-value network's checkpoint (``job=train`` writes
            ``<run_dir>/checkpoints/policy_value.pt``); required (null is refused when the config is built);
            a relative path is taken from the working directory, else from the repository root
            (:func:`checkpoint_path`).
        feasibility_checkpoint: the feasibility classifier's checkpoint, or null: no gate.
        feasibility_threshold: P(feasible) below it gates the state (uniform prior, value 0), in (0, 1].
        rollout_feasibility: in a rollout, weight each next mode's prior by the classifier's P(feasible) of
            the state it leads to (:meth:`CubeGuide.rollout_priors`); off: the policy's priors alone.
        max_segments, goal_horizon: the :class:`CubeEncoder` of the networks; null: the one recorded in the
            policy-value checkpoint (``job=train`` records its dataset's); a value that differs from the
            recorded one is refused.
        torch_threads: ``torch.set_num_threads`` when the guide is built (one evaluation is a batch of one:
            more threads do not help).
    """

    name: str = "cube_guide"
    policy_value_checkpoint: str | None = None
    feasibility_checkpoint: str | None = None
    feasibility_threshold: float = 0.5
    rollout_feasibility: bool = True  # rollout priors weighted by the classifier's P(feasible) of each child
    max_segments: int | None = None
    goal_horizon: list[int] | None = None
    torch_threads: int = 1

    def __post_init__(self) -> None:
        counts(self, "torch_threads")
        if self.max_segments is not None:
            counts(self, "max_segments")
        h = self.goal_horizon
        if h is not None:
            ok = isinstance(h, (list, tuple)) and len(h) >= 1
            ok = ok and all(isinstance(v, int) and v >= 1 for v in h)
            require(ok, "goal_horizon", f"must be a list of integers >= 1, got {h!r}")
            object.__setattr__(self, "goal_horizon", list(h))
        positive(self, "feasibility_threshold")
        t = self.feasibility_threshold
        require(t <= 1, "feasibility_threshold", f"must be in (0, 1], got {t!r}")
        require(self.policy_value_checkpoint is not None, "policy_value_checkpoint", f"is required ({HINT})")
        for key in ("policy_value_checkpoint", "feasibility_checkpoint"):
            path = getattr(self, key)
            if path is not None:
                require(checkpoint_path(path).is_file(), key, f"file {path} does not exist")


#: The repository root when contactplan runs from a checkout (where ``checkpoints/`` is kept).
REPO_ROOT = Path(__file__).resolve().parents[2]


def checkpoint_path(path: str | Path) -> Path:
    """``path`` (``~`` expanded); a relative path that does not exist from the working directory is taken
    from the repository root (the shipped ``checkpoints/...`` work from any working directory)."""
    p = Path(path).expanduser()
    if p.is_absolute() or p.exists():
        return p
    return REPO_ROOT / p


class _CachedEncoder(CubeEncoder):
    """A :class:`CubeEncoder` that keeps ``segment_poses`` of the tasks it has seen (by ``id``, holding the
    task so that the id is not reused; the last ``keep`` tasks)."""

    keep = 8

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "_poses", {})

    def segment_poses(self, task: Any) -> tuple[np.ndarray, np.ndarray]:
        cache: dict[int, tuple[Any, tuple[np.ndarray, np.ndarray]]] = self._poses  # type: ignore[attr-defined]
        hit = cache.get(id(task))
        if hit is not None and hit[0] is task:
            return hit[1]
        poses = super().segment_poses(task)
        if len(cache) >= self.keep:
            cache.pop(next(iter(cache)))
        cache[id(task)] = (task, poses)
        return poses


class CubeGuide:
    """Priors and values for :class:`~contactplan.searchers.mcts.MCTS` from the trained cube networks.

    Attributes:
        policy_value: the policy-value network (eval mode), ``feasibility``: the classifier or None.
        encoder: the state encoder (``segment_poses`` cached per task).
        stats: ``calls`` (predictions), ``gated`` (those the classifier gated), ``net_time_s`` (encoding and
            network time of all calls, s).
    """

    def __init__(
        self,
        cfg: CubeGuideConfig,
        policy_value: Any,
        feasibility: Any = None,
        *,
        encoding: dict[str, int] | None = None,
    ) -> None:
        self.cfg = cfg
        self.policy_value, self.feasibility = policy_value, feasibility
        self.threshold = float(cfg.feasibility_threshold)
        enc = dict(encoding or {})
        for key in ("max_segments", "goal_horizon"):
            if getattr(cfg, key) is not None:
                enc[key] = getattr(cfg, key)
            require(key in enc, key, "is not recorded in the policy-value checkpoint: give it")
        self.encoder = _CachedEncoder(
            max_segments=int(enc["max_segments"]), goal_horizon=tuple(enc["goal_horizon"])
        )
        for key, net in (("policy_value_checkpoint", policy_value), ("feasibility_checkpoint", feasibility)):
            width = getattr(getattr(net, "config", None), "goal_dim", None)
            require(
                net is None or width is None or width == self.encoder.goal_dim,
                key,
                f"holds a network of goal_dim = {width}, the encoder's goal_horizon "
                f"{list(self.encoder.horizons)} gives {self.encoder.goal_dim}",
            )
        self.stats = {"calls": 0, "states": 0, "gated": 0, "net_time_s": 0.0}

    def _batch(
        self, problem: Any, states: Sequence[Hashable], actions: Sequence[Sequence[Any]]
    ) -> dict[str, Any]:
        import torch

        sample = self.encoder.encode_batch(problem, list(states))
        # the children MCTS will make, in any case
        sample["legal"] = np.stack([legal_mask(a) for a in actions])
        dtypes = {"mode_ids": torch.long, "n_modes": torch.long, "legal": torch.bool}
        return {
            k: torch.from_numpy(np.ascontiguousarray(sample[k])).to(dtypes.get(k, torch.float32))
            for k in ("mode_ids", "n_modes", "pose", "goal", "progress", "legal")
        }

    def p_feasible(self, problem: Any, state: Hashable, actions: Sequence[Any]) -> float | None:
        """The classifier's P(feasible) of ``state`` (None without a classifier)."""
        if self.feasibility is None:
            return None
        import torch

        with torch.inference_mode():
            logit = self.feasibility(self._batch(problem, [state], [actions]))["feasible_logit"]
        return float(torch.sigmoid(logit[0]))

    def predict(self, problem: Any, state: Hashable, actions: Sequence[Any]) -> tuple[list[float], float]:
        """Priors aligned with ``actions`` (summing to 1) and the value of ``state`` of ``problem`` (a
        CubeTask); uniform and 0 where the classifier gates the state."""
        return self.predict_batch(problem, [state], [actions])[0]

    def rollout_priors(self, problem: Any, state: Hashable, actions: Sequence[Any]) -> list[float]:
        """The priors over ``actions`` for a rollout step: the policy-value network's, no gate (a rollout
        from a state the classifier doubts still follows the policy). With ``rollout_feasibility`` and a
        classifier, each prior is weighted by the classifier's P(feasible) of the state the action leads to
        (the state and its children encoded once, one call per network), so that a rollout steers clear of
        the moves the classifier knows to fail."""
        import torch

        actions = list(actions)
        if not actions:
            return []
        weigh = self.cfg.rollout_feasibility and self.feasibility is not None
        with self._timed(problem, len(actions) if weigh else 1):
            children = [problem.step(state, a) for a in actions] if weigh else []
            batch = self._batch(problem, [state, *children], [actions, *map(problem.actions, children)])
            with torch.inference_mode():
                logits = self.policy_value(_rows(batch, 0, 1))["policy_logits"][0].double()
                priors = self._priors(logits, actions)
                if weigh:
                    logit = self.feasibility(_rows(batch, 1, None))["feasible_logit"].double()
                    w = priors * torch.sigmoid(logit)
                    priors = w / w.sum() if w.sum() > 0 else priors
            return priors.tolist()

    def predict_batch(
        self, problem: Any, states: Sequence[Hashable], actions: Sequence[Sequence[Any]]
    ) -> list[tuple[list[float], float]]:
        """:meth:`predict` of several states of one task in one call per network."""
        import torch

        actions = [list(a) for a in actions]
        out: list[tuple[list[float], float]] = [([], 0.0)] * len(states)
        todo = [i for i, a in enumerate(actions) if a]
        if not todo:
            return out
        with self._timed(problem, len(todo)):
            batch = self._batch(problem, [states[i] for i in todo], [actions[i] for i in todo])
            with torch.inference_mode():
                gated = torch.zeros(len(todo), dtype=torch.bool)
                if self.feasibility is not None:
                    gated = torch.sigmoid(self.feasibility(batch)["feasible_logit"].double()) < self.threshold
                    self.stats["gated"] += int(gated.sum())
                net = self.policy_value(batch)
            logits, values = net["policy_logits"].double(), net["value"].double()
            for row, i in enumerate(todo):
                n = len(actions[i])
                if gated[row]:
                    out[i] = ([1.0 / n] * n, 0.0)
                else:
                    out[i] = (self._priors(logits[row], actions[i]).tolist(), float(values[row]))
        return out

    @staticmethod
    def _priors(logits: Any, actions: Sequence[Any]) -> Any:
        """The softmax of a row of mode logits over ``actions`` (uniform where it is not finite)."""
        import torch

        priors = torch.softmax(logits[torch.as_tensor([mode_index(a) for a in actions])], dim=0)
        if not torch.isfinite(priors).all():
            priors = torch.full((len(actions),), 1.0 / len(actions), dtype=torch.float64)
        return priors

    @contextmanager
    def _timed(self, problem: Any, n_states: int) -> Iterator[None]:
        """Count one call over ``n_states`` states and add its time to ``stats["net_time_s"]``, less the
        reachability checks it triggered (the task counts those in ``timing["reachability_s"]``)."""
        timing = getattr(problem, "timing", {})
        reach0, t0 = timing.get("reachability_s", 0.0), time.perf_counter()
        self.stats["calls"] += 1
        self.stats["states"] += n_states
        try:
            yield
        finally:
            reach = timing.get("reachability_s", 0.0) - reach0
            self.stats["net_time_s"] += time.perf_counter() - t0 - reach


def _rows(batch: dict[str, Any], start: int, stop: int | None) -> dict[str, Any]:
    return {k: v[start:stop] for k, v in batch.items()}


@MODELS.register("cube_guide", config=CubeGuideConfig)
def build(cfg: CubeGuideConfig | None = None, **params: Any) -> CubeGuide:
    """A :class:`CubeGuide` from its config: loads the checkpoints (torch is imported here)."""
    import torch

    from contactplan.config import configure

    cfg = configure(CubeGuideConfig, cfg, params)
    torch.set_num_threads(cfg.torch_threads)
    policy_value, encoding = _load(cfg, "policy_value_checkpoint", ("policy_logits", "value"))
    feasibility = None
    if cfg.feasibility_checkpoint is not None:
        feasibility, other = _load(cfg, "feasibility_checkpoint", ("feasible_logit",))
        if encoding and other and other != encoding:
            raise ConfigError(
                "feasibility_checkpoint",
                f"was trained with the encoding {other}, the policy-value network with {encoding}",
            )
    return CubeGuide(cfg, policy_value, feasibility, encoding=encoding)


def _load(cfg: CubeGuideConfig, key: str, outputs: tuple[str, ...]) -> tuple[Any, dict[str, int] | None]:
    """The network of checkpoint ``cfg.<key>`` and the encoding it records; a ConfigError naming ``key`` if
    it lacks ``outputs`` or records an encoding that ``cfg`` contradicts."""
    from contactplan.learning.checkpoint import load_checkpoint

    path = getattr(cfg, key)
    net, meta = load_checkpoint(checkpoint_path(path))
    shapes = net.output_shapes(1) if hasattr(net, "output_shapes") else {}
    kind = type(net).__name__
    require(set(outputs) <= set(shapes), key, f"{path} holds a {kind}, which has no {', '.join(outputs)}")
    encoding = meta.get("encoding") if isinstance(meta, dict) else None
    for field_name, value in (encoding or {}).items():
        given = getattr(cfg, field_name, None)
        require(
            given is None or given == value,
            field_name,
            f"= {given} but {path} was trained with {field_name} = {value}",
        )
    return net, encoding
