"""A learned locomotion policy in place of the search: it picks the next two stances before every jump while
the robot moves (paper sec. 3.1 and 4.1), executed in physics with the same MPC and whole-body control."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from contactplan.config import configure, require
from contactplan.models.latency import RUNTIMES
from contactplan.plans.stepping_stones import MAX_STEP_XY_M
from contactplan.problems.base import Evaluation, SearchResult
from contactplan.registry import SEARCHERS

#: searcher.on_invalid's choices (see PolicySearchConfig)
ON_INVALID = ("stay", "closest", "first_jump")
#: searcher.choose's choices (see PolicySearchConfig)
CHOOSE = ("nearest", "sampled")
#: searcher.projection's choices (see PolicySearchConfig)
PROJECTIONS = ("distinct", "stone", "stance")

__all__ = ["PolicyPlanner", "PolicySearch", "PolicySearchConfig"]


@dataclass(frozen=True, kw_only=True)
class PolicySearchConfig:
    """Parameters of :class:`PolicySearch` (``searcher: policy``).

    ``checkpoint``: a trained locomotion model (``job=train`` of ``mlp``, ``pointer_net`` or ``unet1d``;
    a relative path is taken from the working directory, else from the repository root).
    ``sampling_steps``: DDIM steps of a diffusion model (None: the model's own, 15).
    ``max_calls``: policy calls (jumps planned) at most; a plan not at the goal after them fails.
    ``candidates``: samples drawn per call (one batched call); the planner keeps one whose two jumps
    obey the search's kinematic rules (``task.valid_jump``), by ``choose``, the smallest projection error
    where none does. 1: the paper's planner (one sample, projected).
    ``choose``: among the candidates that obey the rules, nearest (the smallest projection error) or
    sampled (the first in draw order: rejection sampling, a draw of the policy's distribution restricted
    to legal jumps, which keeps its modes; nearest favours the stances the model lands closest to).
    ``check_legs``: with candidates > 1, prefer among those the ones whose two stances, held at rest, also
    pass the gate's leg reach and clearance (``CentroidalCheck.stance_legs_ok``; no solver).
    """

    name: str = "policy"
    checkpoint: str = "checkpoints/stones_unet1d_multigoal.pt"
    sampling_steps: int | None = None
    max_calls: int = 12
    candidates: int = 1
    choose: str = "nearest"
    check_legs: bool = True
    # with candidates > 1 and none whose two jumps obey the jump rules: stay (jump in place; the next call
    # draws again, within max_calls), closest (execute the one of least projection error) or first_jump
    # (the one of least error whose first jump obeys them, holding that stance as its second; none: stay)
    on_invalid: str = "stay"
    # distinct: each predicted stance's four feet onto four different available stones, each within the
    # plan format's 0.35 m step of its stone before where it can, of least summed distance (the paper's
    # nearest stone per foot unless two feet would share one or a foot would step too far, stances the
    # plan format refuses); stone: each foot onto its nearest stone alone (the paper's, literally);
    # stance: each predicted stance onto the nearest whole stance one jump away under the search's
    # kinematic rules
    projection: str = "distinct"
    # stances executed per call: 1, the paper's (a call before every jump, the second stance a preview the
    # next call replaces); 2, both predicted stances (a call every other jump, as a diffusion policy
    # executes its action chunk; the MPC then sees no stance after the second: it plans to stand there).
    # A call is made anyway where a stone of the kept stance has vanished.
    stances_per_call: int = 1
    # s of wall time after which the planner stops asking (the plan ends where it is); the safety net of
    # max_calls, the deterministic limit; null: none
    time_limit_s: float | None = None
    # how a diffusion model's denoising network runs (built once per batch size; the same samples to float
    # precision): eager (its PyTorch module), torchscript (a frozen trace), onnxruntime (an ONNX Runtime
    # session of its torch.onnx export; the fastest in policy_latency)
    runtime: str = "onnxruntime"
    # a diffusion model's sampler moves the predicted stances onto the nearest available stones at every
    # DDIM step but the last (UNet1D.sample's snap; false: the paper's sampler)
    snap: bool = False

    def __post_init__(self) -> None:
        require(bool(self.checkpoint), "checkpoint", "is empty: give a trained model's checkpoint file")
        steps = self.sampling_steps
        ok = steps is None or (isinstance(steps, int) and steps >= 1)
        require(ok, "sampling_steps", f"must be an integer >= 1 or null, got {steps!r}")
        require(isinstance(self.max_calls, int) and self.max_calls >= 1, "max_calls", "must be >= 1")
        require(isinstance(self.candidates, int) and self.candidates >= 1, "candidates", "must be >= 1")
        require(
            self.stances_per_call in (1, 2),
            "stances_per_call",
            f"must be 1 or 2, got {self.stances_per_call!r}",
        )
        limit = self.time_limit_s
        require(limit is None or limit > 0, "time_limit_s", f"must be > 0 or null, got {limit!r}")
        require(
            self.on_invalid in ON_INVALID,
            "on_invalid",
            f"must be one of {ON_INVALID}, got {self.on_invalid!r}",
        )
        require(self.choose in CHOOSE, "choose", f"must be one of {CHOOSE}, got {self.choose!r}")
        require(
            self.projection in PROJECTIONS,
            "projection",
            f"must be one of {PROJECTIONS}, got {self.projection!r}",
        )
        require(self.runtime in RUNTIMES, "runtime", f"must be one of {RUNTIMES}, got {self.runtime!r}")


class PolicyPlanner:
    """The ``on_stance`` hook of ``JumpMPCExecutor.run`` that asks a model for the next two stances.

    At the start of each stance (before its jump) the state is encoded in the base frame
    (``problems/stepping_stones/encoding.py``), the model samples the 8 next foot positions (``sample``:
    base frame, m), they are mapped to the world and each projected onto the nearest available stone (a
    pointer network's chosen stones are taken as they are). The plan ends where a stance is the goal.

    Args:
        model: a locomotion model with ``sample(batch, generator=..., steps=...)``.
        terrain: the map; robot: Solo12; generator: the torch generator of the model's noise.
        steps: DDIM steps (None: the model's); max_calls: policy calls at most.
        candidates: samples per call, in one batch; valid_jump: ``valid_jump(stance, next)`` of the task
            (the search's kinematic rules), by which the planner picks among the candidates; legs_ok:
            ``legs_ok(stances)`` ((2, 4) stone ids; None: not asked), preferred among the valid ones;
            on_invalid: where no candidate's two jumps obey the rules, "closest" takes the one of least
            projection error, "stay" jumps in place (the next call draws again), "first_jump" takes the
            one of least error whose first jump obeys them and holds that stance as its second (the next
            call plans past it; none: stay); choose: among the valid ones, "nearest" (least projection
            error) or "sampled" (the first drawn; see PolicySearchConfig); next_stances:
            ``next_stances(stance)`` of the task ((M, 4) the stances one jump away), given: each
            predicted stance is projected onto the nearest of those as a whole instead of foot by foot.
        distinct: each predicted stance's feet go to four different stones, each within the plan format's
            step (``MAX_STEP_XY_M``) of its stone before where it can (``project_to_distinct_stones``),
            instead of each foot to its nearest (ignored with ``next_stances``).
        deadline: ``time.perf_counter()`` after which it asks no more (None: no wall-clock limit).
        denoiser: ``denoiser(batch)``: the network a diffusion model's ``sample`` steps with (``unet=``;
            e.g. :meth:`PolicySearch.denoiser`'s), None: the model's own.
        snap: a diffusion model's sampler moves its denoised stances onto the available stones at every
            step but the last (``UNet1D.sample``'s ``snap``).
        stances_per_call: 1 (a call at every stance) or 2 (both stances of a call are executed: at the
            stance after a call the plan is kept, unless a stone of its next stance is no longer available
            or the call jumped in place).

    Attributes:
        calls: one dict per call: ``stance`` (its index), ``latency_ms`` (the model's sample call),
            ``projection_m`` (8,) distances of the chosen predictions to their stones, ``stances`` (the
            two), ``valid`` (whether a candidate obeyed the kinematic rules; None with one candidate).
    """

    def __init__(
        self,
        model: Any,
        terrain: Any,
        robot: Any,
        *,
        generator: Any,
        steps: int | None,
        max_calls: int,
        candidates: int = 1,
        valid_jump: Any = None,
        legs_ok: Any = None,
        on_invalid: str = "closest",
        choose: str = "nearest",
        next_stances: Any = None,
        deadline: float | None = None,
        denoiser: Any = None,
        snap: bool = False,
        distinct: bool = False,
        stances_per_call: int = 1,
    ) -> None:
        self.model, self.terrain, self.robot = model, terrain, robot
        self.snap, self.distinct, self.stances_per_call = snap, distinct, stances_per_call
        self.generator, self.steps, self.max_calls = generator, steps, max_calls
        self.candidates, self.valid_jump, self.deadline = candidates, valid_jump, deadline
        self.legs_ok, self.on_invalid, self.denoiser = legs_ok, on_invalid, denoiser
        self.next_stances, self.choose = next_stances, choose
        self.calls: list[dict[str, Any]] = []

    def __call__(self, stance: int, q: np.ndarray, v: np.ndarray, jumps: list) -> list | None:
        import torch

        from contactplan.problems.stepping_stones.encoding import (
            encode_sample,
            project_to_distinct_stones,
            project_to_stones,
            to_world,
        )

        terrain = self.terrain
        if tuple(jumps[stance]) == tuple(terrain.goal):
            return None  # on the goal: it stands
        if len(self.calls) >= self.max_calls or (
            self.deadline is not None and time.perf_counter() > self.deadline
        ):
            return None  # the plan ends where it is (not at the goal: a failure)
        if self.stances_per_call == 2 and self._keeps(stance, jumps):
            return None  # the last call's second stance comes next, as planned
        sample = encode_sample(terrain, q, v, self.robot.foot_positions(q), terrain.goal)
        k = self.candidates
        batch = {
            key: torch.from_numpy(np.repeat(np.asarray(v)[None], k, axis=0)) for key, v in sample.items()
        }
        unet = self.denoiser(batch) if self.denoiser is not None else None  # built once, not timed
        extra = {} if unet is None else {"unet": unet}
        if self.snap:
            extra["snap"] = True
        t0 = time.perf_counter()
        out = self.model.sample(batch, generator=self.generator, steps=self.steps, **extra)
        latency = 1e3 * (time.perf_counter() - t0)
        world = to_world(q, out["targets"].double().numpy().reshape(-1, 3)).reshape(k, 8, 3)
        now = tuple(int(i) for i in jumps[stance])
        if "indices" in out:
            ids = out["indices"].numpy().astype(int)
            errors = np.linalg.norm(world - terrain.stones[ids], axis=-1)
        elif self.next_stances is not None:
            ids, errors = self._project_stances(now, world)
        elif self.distinct:  # the first stance from the stones under the feet, the second from the first
            stones = terrain.stones
            ids1, err1 = project_to_distinct_stones(terrain, world[:, :4], stones[list(now)], MAX_STEP_XY_M)
            ids2, err2 = project_to_distinct_stones(terrain, world[:, 4:], stones[ids1], MAX_STEP_XY_M)
            ids, errors = np.hstack([ids1, ids2]), np.hstack([err1, err2])
        else:
            flat_ids, flat_err = project_to_stones(terrain, world.reshape(-1, 3))
            ids, errors = flat_ids.reshape(k, 8), flat_err.reshape(k, 8)
        order = np.argsort(errors.sum(axis=1), kind="stable")
        best, valid, held = int(order[0]), None, False
        if self.valid_jump is not None and k > 1:
            pool = order if self.choose == "nearest" else range(k)  # the order in which candidates are taken
            ok = [
                i
                for i in pool
                if self.valid_jump(now, ids[i, :4]) and self.valid_jump(ids[i, :4], ids[i, 4:])
            ]
            valid = bool(ok)
            if not ok and self.on_invalid == "first_jump":
                ok = [i for i in pool if self.valid_jump(now, ids[i, :4])]
                held = bool(ok)
                for i in ok:  # its second stance: the first held (the next call plans from there)
                    ids[i, 4:], errors[i, 4:] = ids[i, :4], errors[i, :4]
            if ok and self.legs_ok is not None:
                ok = [i for i in ok if self.legs_ok(ids[i].reshape(2, 4))] or ok
            best = int(ok[0]) if ok else best
        first, second = tuple(int(i) for i in ids[best, :4]), tuple(int(i) for i in ids[best, 4:])
        if valid is False and self.on_invalid != "closest" and not held:
            first = second = now  # jump in place and ask again
        self.calls.append(
            {
                "stance": stance,
                "latency_ms": latency,
                "projection_m": errors[best],
                "stances": [first, second],
                "valid": valid,
            }
        )
        return [first] if first == tuple(terrain.goal) else [first, second]

    def _keeps(self, stance: int, jumps: list) -> bool:
        """Whether the last call, made at the stance before, planned the stance after this one (a second
        stance it did not jump in place for) and its stones are all still available."""
        if not self.calls or self.calls[-1]["stance"] != stance - 1 or len(jumps) <= stance + 1:
            return False
        first, second = self.calls[-1]["stances"]
        moved = first != tuple(int(i) for i in jumps[stance - 1]) or second != first
        return moved and bool(self.terrain.available[list(jumps[stance + 1])].all())

    def _project_stances(self, now: tuple[int, ...], world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each candidate's two stances ((K, 8, 3) world predictions) projected onto whole stances: the
        first onto the stance one jump from ``now`` (``next_stances``, or ``now`` itself) whose 4 stones are
        nearest in sum, the second likewise from the first. Returns ids (K, 8) and the distances (K, 8), m.
        """
        stones = self.terrain.stones
        ids = np.empty(world.shape[:2], dtype=int)
        for c, pred in enumerate(world):
            stance = now
            for half in (slice(0, 4), slice(4, 8)):
                # staying is a jump too (the demonstrations open with jumps in place)
                options = np.vstack([np.asarray(stance)[None], self.next_stances(stance)])
                cost = np.linalg.norm(stones[options] - pred[half][None], axis=-1).sum(axis=1)
                stance = tuple(int(i) for i in options[int(np.argmin(cost))])
                ids[c, half] = stance
        return ids, np.linalg.norm(world - stones[ids], axis=-1)


@SEARCHERS.register("policy", config=PolicySearchConfig)
class PolicySearch:
    """A trained policy that plans while the robot executes (no tree): one closed-loop physics run of the
    task's physics checker whose stances come from :class:`PolicyPlanner`.

    ``search`` returns "found" when the robot stood on the goal stones (the checker's success test) with
    the goal the plan's last stance; ``state`` every stance executed (``evaluation.solution`` is the
    execution; its ``jumps`` the same stances), ``n_checks`` 1 (the execution), ``n_iterations`` the policy
    calls. ``stats``: ``policy_calls``, ``latency_ms_median`` / ``_p95``, ``projection_mm_mean`` / ``_max``.
    ``stopped_by``: "found", "max_calls" (not at the goal after them), "time_limit" or "execution" (the
    physics run failed: ``evaluation.solution.reason``). The model's noise comes from ``rng``.
    """

    #: the problems it plans for (it needs their encoder and a physics checker)
    problems: ClassVar[tuple[str, ...]] = ("stepping_stones",)

    def __init__(self, cfg: PolicySearchConfig | None = None, *, model: Any = None, **params: Any) -> None:
        from contactplan.learning.checkpoint import load_checkpoint
        from contactplan.models.cube_guide import checkpoint_path

        cfg = configure(PolicySearchConfig, cfg, params)
        if model is not None:
            raise ValueError("searcher 'policy' takes its model from checkpoint (method.model must be null)")
        self.cfg = cfg
        self.model, self.meta = load_checkpoint(checkpoint_path(cfg.checkpoint))
        if cfg.snap and not hasattr(self.model, "nearest_stones"):
            raise ValueError(
                f"searcher.snap is true, but searcher.checkpoint {cfg.checkpoint} holds a "
                f"{type(self.model).__name__}, not a diffusion model (snap moves the denoised stances of "
                "unet1d's sampler onto the stones)"
            )
        self._denoisers: dict[int, Any] = {}
        if not callable(getattr(self.model, "sample", None)):
            raise ValueError(
                f"searcher.checkpoint {cfg.checkpoint}: model {type(self.model).__name__} has no sample() "
                "(a locomotion policy: mlp, pointer_net or unet1d)"
            )

    def denoiser(self, batch: dict[str, Any]) -> Any:
        """The denoising network of a diffusion model in ``runtime`` at ``batch``'s size (built on first
        use), or None (``runtime`` eager, or a model without one: mlp, pointer_net)."""
        if self.cfg.runtime == "eager" or not hasattr(self.model, "unet"):
            return None
        size = int(batch["stones"].shape[0])
        if size not in self._denoisers:
            from contactplan.models.latency import denoiser

            self._denoisers[size] = denoiser(self.model, batch, self.cfg.runtime)
        return self._denoisers[size]

    def legs_check(self, problem: Any, terrain: Any = None) -> Any:
        """``legs_ok(stances)`` of the task's gate on ``terrain`` (None: the task's; its available stones
        are the obstacles), or None (``check_legs`` off or no gate checker)."""
        gate = getattr(problem, "gate_checker", None)
        if not self.cfg.check_legs or gate is None or not hasattr(gate, "stance_legs_ok"):
            return None
        terrain = problem.terrain if terrain is None else terrain
        return lambda stances: gate.stance_legs_ok(terrain, stances)

    def planner(self, task: Any, robot: Any, generator: Any, *, legs_ok: Any = None) -> PolicyPlanner:
        """The planner of one run on ``task``'s terrain with this searcher's model and settings: the task's
        kinematic rules (``valid_jump``) and, with ``projection=stance``, its stances one jump away;
        ``legs_ok``: the leg test among candidates (:meth:`legs_check`; None: not asked)."""
        return PolicyPlanner(
            self.model,
            task.terrain,
            robot,
            generator=generator,
            steps=self.cfg.sampling_steps,
            max_calls=self.cfg.max_calls,
            candidates=self.cfg.candidates,
            valid_jump=getattr(task, "valid_jump", None),
            legs_ok=legs_ok,
            on_invalid=self.cfg.on_invalid,
            choose=self.cfg.choose,
            next_stances=task.next_stances if self.cfg.projection == "stance" else None,
            denoiser=self.denoiser,
            snap=self.cfg.snap,
            distinct=self.cfg.projection == "distinct",
            stances_per_call=self.cfg.stances_per_call,
        )

    def search(self, problem: Any, solver: Any, *, rng: np.random.Generator) -> SearchResult:
        import torch

        executor = getattr(problem.checker, "executor", None)
        if executor is None or not hasattr(problem, "terrain"):
            raise ValueError(
                "searcher 'policy' plans stepping-stone tasks executed in physics (problem=stepping_stones, "
                f"checker=physics); got {type(problem).__name__} with {type(problem.checker).__name__}"
            )
        terrain = problem.terrain
        generator = torch.Generator().manual_seed(int(rng.integers(2**62)))
        planner = self.planner(problem, executor.robot, generator, legs_ok=self.legs_check(problem))
        t0 = time.perf_counter()
        if self.cfg.time_limit_s is not None:
            planner.deadline = t0 + self.cfg.time_limit_s
        with torch.inference_mode():
            result = executor.run(terrain, [terrain.start], solver, on_stance=planner, goal=terrain.goal)
        wall = time.perf_counter() - t0
        problem.timing["checker_s"] = problem.timing.get("checker_s", 0.0) + wall
        for key, value in result.stats.items():
            problem.timing[f"checker_{key}"] = problem.timing.get(f"checker_{key}", 0.0) + float(value)
        jumps = [tuple(s) for s in result.jumps]
        at_goal = jumps[-1] == tuple(terrain.goal)
        found = bool(result.success) and at_goal
        latency = [c["latency_ms"] for c in planner.calls]
        errors = np.concatenate([c["projection_m"] for c in planner.calls]) if planner.calls else np.zeros(0)
        stats = {
            "policy_calls": float(len(planner.calls)),
            "latency_ms_median": float(np.median(latency)) if latency else float("nan"),
            "latency_ms_p95": float(np.percentile(latency, 95)) if latency else float("nan"),
            "projection_mm_mean": 1e3 * float(errors.mean()) if errors.size else float("nan"),
            "projection_mm_max": 1e3 * float(errors.max()) if errors.size else float("nan"),
            "check_time_s": wall,
        }
        reward = problem.reward_weight if found else -problem.reward_weight
        if found:
            stop = "found"
        elif not at_goal and len(planner.calls) >= self.cfg.max_calls:
            stop = "max_calls"  # the policy did not reach the goal in its calls
        elif not at_goal and planner.deadline is not None and time.perf_counter() > planner.deadline:
            stop = "time_limit"
        else:
            stop = "execution"  # the physics run failed (evaluation.solution.reason says how)
        return SearchResult(
            status="found" if found else "no_plan",
            state=tuple(jumps),
            evaluation=Evaluation(reward=reward, feasible=found, solution=result, time_s=wall),
            n_checks=1,
            n_iterations=max(len(planner.calls), 1),
            time_s=wall,
            stats=stats,
            stopped_by=stop,
        )
