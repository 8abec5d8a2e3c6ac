"""Monte-Carlo tree search over discrete contact choices, generic over a SearchProblem."""

from __future__ import annotations

import math
import time
from collections.abc import Hashable
from dataclasses import dataclass
from typing import Any

import numpy as np

from contactplan.config import at_least, configure, counts, one_of, positive, require
from contactplan.problems.base import Evaluation, SearchProblem, SearchResult, SearchTrace
from contactplan.registry import SEARCHERS


@dataclass(eq=False)
class Node:
    """A tree node: a state, its children by action, and the statistics of the edge that leads to it."""

    state: Hashable
    parent: Node | None = None
    prior: float = 1.0
    visits: int = 0
    value_sum: float = 0.0
    value_max: float = -math.inf  # max backup: a leaf's rollout value, else the max over visited children
    children: dict[Hashable, Node] | None = None  # None until expanded
    exhausted: bool = False  # every complete plan below has been checked (or it is a dead end)
    # the model's (priors aligned with problem.actions(state), value) of this state, predicted in one batch
    # with its siblings when its parent was expanded (None without a model, or not predicted yet)
    guide: tuple[list[float], float] | None = None

    @property
    def q(self) -> float:
        return self.value_sum / self.visits if self.visits else 0.0


@dataclass(frozen=True, kw_only=True)
class MCTSConfig:
    """Parameters of :class:`MCTS` (``searcher: mcts``; MCTS^U without a model).

    The search stops at the first of: a feasible plan, ``budget`` checks, ``max_iterations`` iterations,
    ``time_limit_s``, a fully explored tree (``SearchResult.stopped_by`` says which). The two counts are
    deterministic: a run that ends on one of them gives the same plan on any machine; the wall clock is the
    safety net (size it above what the counts take).
    """

    name: str = "mcts"
    budget: int = 100  # distinct complete plans checked by the solver (unchecked decisions are free)
    max_iterations: int = 100_000  # selection-expansion-rollout-backup iterations (the time limit's twin)
    time_limit_s: float = 60.0  # s, wall clock of one search, checks included
    selection: str = "ucb"  # ucb (eq. 1) | puct
    exploration: float = 0.5  # c of UCB (eq. 1) or PUCT
    rollout_depth: int | None = None  # null: roll out to a complete plan; k: k random actions, shaped reward
    unvisited: str = "random"  # random | greedy (the highest shaped reward first)
    backup: str = "mean"  # mean (eq. 1) | max: a child scores the max over its children, recursively
    # uniform: rollout actions drawn uniformly from the legal ones; model: drawn from the model's priors
    # (falls back to uniform without a model)
    rollout_policy: str = "uniform"
    rollout_temperature: float = 1.0  # model rollouts draw from priors^(1 / T), renormalised; T -> 0: arg-max
    # False: go on after the first feasible plan until a limit (collection of search data, Appendix B:
    # MCTS^U checks 200 candidate sequences); the result is then the best feasible plan found
    stop_at_first: bool = True
    keep_trace: bool = False  # return the tree and every check in SearchResult.trace (collection)

    def __post_init__(self) -> None:
        counts(self, "budget", "max_iterations")
        positive(self, "time_limit_s")
        one_of(self, "selection", ("ucb", "puct"))
        one_of(self, "unvisited", ("random", "greedy"))
        one_of(self, "backup", ("mean", "max"))
        one_of(self, "rollout_policy", ("uniform", "model"))
        positive(self, "rollout_temperature")
        at_least(self, 0, "exploration")
        depth = self.rollout_depth
        require(depth is None or depth >= 0, "rollout_depth", f"must be >= 0 or null, got {depth!r}")


@SEARCHERS.register("mcts", config=MCTSConfig)
class MCTS:
    """MCTS with UCB1 (eq. 1) or PUCT selection, expansion through the problem's filters, rollouts, backup.

    Each iteration: select down the tree (a node with unvisited children expands one of them first:
    ``unvisited: random`` draws it, ``greedy`` takes the one with the highest ``problem.shaped_reward``;
    PUCT scores unvisited children by their prior instead); expand the leaf; roll out with random legal
    actions for ``rollout_depth`` actions (None: to a complete plan); a complete plan is checked by the
    solver (cached: a plan is checked at most once and ``budget`` counts distinct checks), an incomplete
    one scores ``problem.shaped_reward``; back the value up. With a ``model`` (learned guidance) the
    priors and leaf value come from ``model.predict(problem, state, actions)``; without, the search is
    MCTS^U: uniform prior, value 0. Stops at the first feasible plan, at the budget, at ``max_iterations``,
    at the time limit, or when every plan has been checked; ``SearchResult.stopped_by`` says which
    ("found", "budget", "max_iterations", "time_limit", "exhausted").

    With a model, expanding a node predicts all its children in one batched call
    (``model.predict_batch(problem, states, actions)`` where the model has it), so that each child's
    priors and value are ready when it is expanded in turn; the leaf value of the simulated child is the
    max of its network value and its rollout (SPEC). ``rollout_policy: model`` draws the rollout's actions
    from the model's priors instead of uniformly (its ``rollout_priors(problem, state, actions)`` where it
    has one, else the priors of ``predict``; cached per state within a search).
    ``stats["model_time_s"]`` is the time spent in the model (its ``stats["net_time_s"]``, where it has it).

    ``backup: mean`` scores a child by the mean of the values backed up through it (eq. 1);
    ``backup: max`` by the max over its visited children, recursively (a leaf: its rollout value), so
    that a checked plan that failed lowers its prefixes. On wide trees (the stepping stones, about 170
    children per node) the mean backup tends to go breadth first: expanding a good child averages in its
    many poor children. Max reaches a goal-reaching plan sooner there, but after a plan fails its check it
    stays near it; with the physics check the mean found more plans (README "Results").
    """

    def __init__(self, cfg: MCTSConfig | None = None, *, model: Any = None, **params: Any) -> None:
        cfg = configure(MCTSConfig, cfg, params)
        self.cfg = cfg
        self.budget, self.max_iterations = cfg.budget, cfg.max_iterations
        self.time_limit_s = float(cfg.time_limit_s)
        self.selection, self.exploration = cfg.selection, float(cfg.exploration)
        self.rollout_depth, self.unvisited, self.backup = cfg.rollout_depth, cfg.unvisited, cfg.backup
        self.rollout_policy, self.rollout_temperature = cfg.rollout_policy, float(cfg.rollout_temperature)
        self.stop_at_first, self.keep_trace = cfg.stop_at_first, cfg.keep_trace
        self.model = model

    def search(self, problem: SearchProblem, solver: Any, *, rng: np.random.Generator) -> SearchResult:
        t0 = time.perf_counter()
        cache: dict[Hashable, Evaluation] = {}
        stats = {"check_time_s": 0.0, "cache_hits": 0.0, "nodes": 1.0, "dead_ends": 0.0}
        n_checks = 0  # evaluations that ran the solver (the budget unit)
        root = Node(problem.root())
        self._rollout_cache: dict[Hashable, tuple[list[Any], np.ndarray | None]] = {}  # state -> (actions, p)
        model_t0 = self._model_time()
        best: tuple[float, Hashable | None] = (-math.inf, None)
        found: Hashable | None = None
        it = 0
        pruned_prefix = getattr(problem, "pruned_prefix", None)  # optional: prefixes a check made terminal

        def check(state: Hashable) -> float:
            nonlocal best, found, n_checks
            if state in cache:
                stats["cache_hits"] += 1
                return cache[state].reward
            ev = problem.evaluate(state, solver)
            cache[state] = ev
            n_checks += ev.checked
            stats["check_time_s"] += ev.time_s
            if ev.reward > best[0]:
                best = (ev.reward, state)
            if ev.feasible and (found is None or ev.reward > cache[found].reward):
                found = state
            return ev.reward

        while True:
            stopped_by = self._stop(found, root, n_checks, it, time.perf_counter() - t0)
            if stopped_by:
                break
            it += 1
            node = self._select(root, problem, rng)
            evaluated = len(cache)
            if node.exhausted:  # every plan below it has been checked: nothing left to simulate there
                self._mark_exhausted(node.parent)
                continue
            if problem.is_terminal(node.state):
                value = check(node.state)
                node.exhausted = True
            else:
                leaf_value = self._expand(node, problem)
                stats["nodes"] += len(node.children or ())
                if not node.children:
                    stats["dead_ends"] += 1
                    node.exhausted = True
                    value = 0.0
                else:
                    child = self._first_visit(node, problem, rng)
                    value = self._rollout(child, problem, solver, rng, check)
                    if problem.is_terminal(child.state):
                        child.exhausted = True
                    if child.guide is not None:
                        value = max(value, float(child.guide[1]))
                    elif self.model is not None:
                        value = max(value, leaf_value)
                    node = child
            self._backup(node, value)
            if pruned_prefix is not None and len(cache) > evaluated:
                self._prune(node, pruned_prefix(node.state))

        if isinstance(getattr(self.model, "stats", None), dict):
            stats["model_time_s"] = self._model_time() - model_t0

        status = "found" if found is not None else "no_plan"
        state = found if found is not None else best[1]
        return SearchResult(
            status=status,
            state=state,
            evaluation=cache.get(state) if state is not None else None,
            n_checks=n_checks,
            n_iterations=it,
            time_s=time.perf_counter() - t0,
            stats=stats,
            stopped_by=stopped_by,
            trace=SearchTrace(root=root, checks=dict(cache)) if self.keep_trace else None,
        )

    def _stop(self, found: Hashable | None, root: Node, n_checks: int, it: int, elapsed_s: float) -> str:
        """Why the search stops before its next iteration ("" to go on); a plan found wins a tie, the wall
        clock comes last."""
        if found is not None and self.stop_at_first:
            return "found"
        if root.exhausted:
            return "exhausted"
        if n_checks >= self.budget:
            return "budget"
        if it >= self.max_iterations:
            return "max_iterations"
        if elapsed_s > self.time_limit_s:
            return "time_limit"
        return ""

    # ---------------------------------------------------------------- phases
    def _select(self, node: Node, problem: SearchProblem, rng: np.random.Generator) -> Node:
        """Descend while the node is expanded and all its (live) children have been visited."""
        while node.children:
            live = [c for c in node.children.values() if not c.exhausted]
            if not live:
                node.exhausted = True
                return node
            if self.selection == "ucb" and any(c.visits == 0 for c in live):
                return node  # expansion picks one of the unvisited children
            node = self._best_child(node, live)
        return node

    def _value(self, node: Node) -> float:
        if self.backup == "max":
            return node.value_max if node.visits else 0.0
        return node.q

    def _best_child(self, node: Node, live: list[Node]) -> Node:
        total = sum(c.visits for c in node.children.values())
        if self.selection == "ucb":
            log_n = math.log(max(total, 1))
            scores = [self._value(c) + self.exploration * math.sqrt(log_n / c.visits) for c in live]
        else:
            root_n = math.sqrt(1 + total)
            scores = [self._value(c) + self.exploration * c.prior * root_n / (1 + c.visits) for c in live]
        return live[int(np.argmax(scores))]

    def _expand(self, node: Node, problem: SearchProblem) -> float:
        """Add the children of ``node`` (once); return the model's value of the node (0 without a model).

        With a model, the children are predicted in one batch (their priors and values kept on them)."""
        if node.children is not None:
            return 0.0
        actions = list(problem.actions(node.state))
        priors, value = None, 0.0
        if self.model is not None and actions:
            if node.guide is None:
                (node.guide,) = self._predict(problem, [node.state], [actions])
            priors, value = node.guide
        node.children = {
            a: Node(
                problem.step(node.state, a),
                parent=node,
                prior=float(priors[i]) if priors is not None else 1.0 / len(actions),
            )
            for i, a in enumerate(actions)
        }
        if self.model is not None:
            kids = [c for c in node.children.values() if not problem.is_terminal(c.state)]
            kid_actions = [list(problem.actions(c.state)) for c in kids]
            guides = self._predict(problem, [c.state for c in kids], kid_actions)
            for kid, guide in zip(kids, guides, strict=True):
                kid.guide = guide
        return float(value)

    def _predict(
        self, problem: SearchProblem, states: list[Hashable], actions: list[list[Any]]
    ) -> list[tuple[list[float], float]]:
        """The model's (priors, value) of each state (a state with no action: no priors, value 0)."""
        todo = [i for i, a in enumerate(actions) if a]
        out: list[tuple[list[float], float]] = [([], 0.0)] * len(states)
        if not todo:
            return out
        if hasattr(self.model, "predict_batch"):
            preds = self.model.predict_batch(problem, [states[i] for i in todo], [actions[i] for i in todo])
        else:
            preds = [self.model.predict(problem, states[i], actions[i]) for i in todo]
        for i, (priors, value) in zip(todo, preds, strict=True):
            out[i] = (list(priors), float(value))
        return out

    def _model_time(self) -> float:
        stats = getattr(self.model, "stats", None)
        return float(stats.get("net_time_s", 0.0)) if isinstance(stats, dict) else 0.0

    def _first_visit(self, node: Node, problem: SearchProblem, rng: np.random.Generator) -> Node:
        """The child to simulate from: an unvisited one (random or greedy), else the best by selection."""
        live = [c for c in node.children.values() if not c.exhausted]
        fresh = [c for c in live if c.visits == 0]
        if self.selection == "puct" or not fresh:
            return self._best_child(node, live)
        if self.unvisited == "greedy":
            return max(fresh, key=lambda c: problem.shaped_reward(c.state))
        return fresh[int(rng.integers(len(fresh)))]

    def _rollout(
        self, node: Node, problem: SearchProblem, solver: Any, rng: np.random.Generator, check
    ) -> float:
        state, depth = node.state, 0
        guided = self.rollout_policy == "model" and self.model is not None
        while not problem.is_terminal(state) and (self.rollout_depth is None or depth < self.rollout_depth):
            if guided:
                actions, priors = self._rollout_priors(problem, state, node if depth == 0 else None)
            else:
                actions, priors = problem.actions(state), None
            if not actions:
                return 0.0
            pick = rng.choice(len(actions), p=priors) if priors is not None else rng.integers(len(actions))
            state = problem.step(state, actions[int(pick)])
            depth += 1
        if problem.is_terminal(state):
            return check(state)
        return float(problem.shaped_reward(state))

    def _rollout_priors(
        self, problem: SearchProblem, state: Hashable, node: Node | None
    ) -> tuple[list[Any], np.ndarray | None]:
        """The legal actions of ``state`` and the model's priors over them (normalised), cached per state;
        a node's own prediction is reused."""
        hit = self._rollout_cache.get(state)
        if hit is None:
            actions = list(problem.actions(state))
            if node is not None and node.guide is not None:
                priors = node.guide[0]
            elif len(actions) <= 1:  # nothing to choose (a held contact in a moving segment): no model call
                priors = [1.0] * len(actions)
            elif hasattr(self.model, "rollout_priors"):
                priors = self.model.rollout_priors(problem, state, actions)
            else:
                ((priors, _),) = self._predict(problem, [state], [actions])
            p = np.asarray(priors, dtype=float)
            if actions and p.size == len(actions) and p.sum() > 0:
                if self.rollout_temperature != 1.0:
                    logp = np.log(np.maximum(p, 1e-300)) / self.rollout_temperature
                    p = np.exp(logp - logp.max())
                p = p / p.sum()
            else:
                p = None
            hit = self._rollout_cache[state] = (actions, p)
        return hit

    def _backup(self, node: Node | None, value: float) -> None:
        while node is not None:
            node.visits += 1
            node.value_sum += value
            if self.backup == "max":
                seen = [c.value_max for c in (node.children or {}).values() if c.visits]
                node.value_max = max(seen) if seen else value
            if node.children and all(c.exhausted for c in node.children.values()):
                node.exhausted = True
            node = node.parent

    def _prune(self, node: Node, length: int | None) -> None:
        """Mark exhausted the node on the path to ``node`` whose state has ``length`` stances: a check
        showed that no plan through it can pass (the problem's ``pruned_prefix``); its ancestors follow
        when all their children are exhausted."""
        if length is None:
            return
        while node.parent is not None and len(node.state) > length:
            node = node.parent
        if len(node.state) == length and node.parent is not None:
            node.exhausted = True
            self._mark_exhausted(node.parent)

    @staticmethod
    def _mark_exhausted(node: Node | None) -> None:
        """Propagate exhaustion up from ``node`` while every child of a node is exhausted."""
        while node is not None and node.children and all(c.exhausted for c in node.children.values()):
            node.exhausted = True
            node = node.parent
