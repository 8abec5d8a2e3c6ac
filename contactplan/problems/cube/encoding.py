"""Cube states -> the arrays the learned models take (paper sec. 3.2; SPEC "Tree search", learned guidance).

The only place that knows both the cube problem and the model inputs: a model never sees a
:class:`~contactplan.problems.cube.problem.CubeTask`, and this module never imports torch (NumPy only).

A state is the tuple of modes chosen for the segments so far; a mode gives each of the 2 fingers a surface
index 0..4 or FREE (-1). One sample (:meth:`CubeEncoder.encode`) holds:

- ``modes`` (W, 2) int8: the surface of each finger in the last W = ``max_segments`` chosen modes, oldest
  first, left-aligned, padded with -2 (FREE stays -1);
- ``mode_ids`` (W,) int16: :func:`mode_index` of those modes, padded with -1 (what an embedding reads);
- ``n_modes`` () int16: how many rows of the window are valid (0 at the root, at most W);
- ``pose`` (7,) float32: the desired object pose [x, y, z, qx, qy, qz, qw] (world frame, m, unit quaternion
  with qw >= 0) at the first step of the next segment (the last step of the motion at a terminal state);
- ``goal`` (6 H,) float32: the intermediate goals λ_h(t) = q(t + h) ⊖ q(t) = log6(T(t)⁻¹ T(t + h)), one per
  horizon h of ``goal_horizon`` (H of them, in that order): the SE(3) log of the desired pose h segments
  later relative to ``pose``, a body twist in the frame of ``pose``, translation first (m) then rotation
  (rad); t + h is clipped at the last step of the motion. SPEC's goal is the one of h = 1 alone; a first
  static segment of a primitive then sees a zero goal (the object rests), so longer horizons tell the
  model which motion its contacts are made for.
  Both poses are taken at the first step of a segment (step k·d of segment k, the step whose dynamics its
  mode must balance). A primitive reaches its key pose at its last step, the last of its last segment, so
  with d > 1 the pose at the first step of that segment is still d − 1 steps short of it; from the first
  step of a primitive, h = static + moving segments lands on the next key pose (the first step of the next
  primitive, or the last step of the motion by the clipping);
- ``progress`` () float32: segments done / total segments (0 at the root, 1 at a terminal state);
- ``legal`` (31,) bool: which of :data:`MODES` ``task.actions(state)`` allows next (all False at a terminal
  state); the mask of the policy head.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from contactplan.geometry import log6, pose_to_matrix
from contactplan.problems.cube.modes import FREE, Mode, all_modes

N_FINGERS = 2
N_SURFACES = 5
MODES: tuple[Mode, ...] = all_modes(N_FINGERS, N_SURFACES)  # fixed order: itertools.product over -1..4
N_MODES = 31
assert len(MODES) == N_MODES
#: One segment ahead (SPEC's goal), into the motion of the primitive (past its 3 static segments), one whole
#: primitive ahead (static + moving segments: the next key pose from a primitive's first segment).
DEFAULT_GOAL_HORIZONS = (1, 4, 10)
PAD_SURFACE = -2  # padding in ``modes`` (FREE = -1 is a real value)
PAD_MODE_ID = -1  # padding in ``mode_ids``

_INDEX: dict[Mode, int] = {m: i for i, m in enumerate(MODES)}
_MODE_ARRAY = np.array(MODES, dtype=np.int8)  # (31, 2)


def mode_index(mode: Sequence[int]) -> int:
    """Position 0..30 of ``mode`` (a pair of surface ids, FREE = -1) in :data:`MODES`."""
    try:
        return _INDEX[mode]  # type: ignore[index]  # the usual case: a tuple of ints
    except (KeyError, TypeError):
        pass
    key = tuple(int(s) for s in mode)
    try:
        return _INDEX[key]
    except KeyError:
        raise ValueError(
            f"{key!r} is not a mode of {N_FINGERS} fingers on {N_SURFACES} surfaces "
            f"(each finger {FREE} = FREE or 0..{N_SURFACES - 1}, no surface shared)"
        ) from None


def index_mode(i: int) -> Mode:
    """The mode at position ``i`` (0..30) of :data:`MODES`."""
    i = int(i)
    if not 0 <= i < N_MODES:
        raise IndexError(f"a mode index is in 0..{N_MODES - 1}, got {i}")
    return MODES[i]


def legal_mask(actions: Iterable[Sequence[int]]) -> np.ndarray:
    """(31,) bool mask of the modes in ``actions`` (e.g. ``task.actions(state)``)."""
    mask = np.zeros(N_MODES, dtype=bool)
    for a in actions:
        mask[mode_index(a)] = True
    return mask


def _as_mask(legal: np.ndarray | Iterable[Sequence[int]]) -> np.ndarray:
    """A (31,) bool mask, or a collection of legal modes, as a (31,) bool mask."""
    if isinstance(legal, np.ndarray) and legal.dtype == bool:
        if legal.shape != (N_MODES,):
            raise ValueError(f"a legal mask is ({N_MODES},) bool, got shape {legal.shape}")
        return legal
    return legal_mask(legal)


def action_prior(
    scores: np.ndarray, legal: np.ndarray | Iterable[Sequence[int]], *, logits: bool = False
) -> dict[Mode, float]:
    """The prior over the legal next modes: ``{mode: probability}``, legal modes only, in :data:`MODES` order.

    Args:
        scores: (31,) one value per mode of :data:`MODES`: probabilities (>= 0, any scale) or, with
            ``logits=True``, unnormalised log-probabilities (a softmax is taken over the legal modes).
        legal: (31,) bool mask (``encode(...)["legal"]``) or the legal modes themselves
            (``task.actions(state)``).

    Illegal modes get no mass (they are absent). Where the legal modes carry no usable mass (all zero, or
    non-finite scores), the prior is uniform over them. No legal mode (a terminal state): ``{}``.
    """
    scores = np.asarray(scores, dtype=np.float64)
    if scores.shape != (N_MODES,):
        raise ValueError(f"scores are one value per mode, shape ({N_MODES},), got {scores.shape}")
    mask = _as_mask(legal)
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return {}
    s = scores[idx]
    if logits:
        usable = np.isfinite(s) | (s == -np.inf)  # -inf: no mass; NaN or +inf: unusable
        if np.all(usable) and np.any(s > -np.inf):
            p = np.exp(s - s.max())
        else:
            p = np.zeros_like(s)
    else:
        if np.any(s < 0):
            raise ValueError("probabilities must be >= 0 (pass logits=True for log-probabilities)")
        p = s if np.all(np.isfinite(s)) else np.zeros_like(s)
    total = p.sum()
    if not np.isfinite(total) or total <= 0:
        p, total = np.ones_like(s), float(idx.size)
    p = p / total
    return {MODES[i]: float(pi) for i, pi in zip(idx, p, strict=True)}


def policy_target(
    visits: Mapping[Sequence[int], int], legal: np.ndarray | Iterable[Sequence[int]]
) -> np.ndarray:
    """(31,) float32: the visit counts of the next modes normalised over the legal ones (the policy target).

    ``visits`` maps a mode to its visit count (modes absent count 0); a count on an illegal mode or a
    negative count is refused (ValueError). No visits at all: uniform over the legal modes. No legal mode
    (a terminal state): all zeros.
    """
    mask = _as_mask(legal)
    counts = np.zeros(N_MODES, dtype=np.float64)
    for mode, n in visits.items():
        i = mode_index(mode)
        n = float(n)
        if n < 0 or not np.isfinite(n):
            raise ValueError(f"visit count of {tuple(mode)!r} must be finite and >= 0, got {n}")
        if n > 0 and not mask[i]:
            raise ValueError(f"mode {tuple(mode)!r} has {n:g} visits but is not legal here")
        counts[i] = n
    total = counts.sum()
    if total > 0:
        return (counts / total).astype(np.float32)
    n_legal = int(mask.sum())
    return (mask / n_legal).astype(np.float32) if n_legal else np.zeros(N_MODES, dtype=np.float32)


@dataclass(frozen=True)
class CubeEncoder:
    """Encodes cube search states for the policy-value network and the feasibility classifier.

    Args:
        max_segments: W, the longest window of chosen modes a model sees; a state with more segments keeps
            its last W modes.
        goal_horizon: h (segments) of the intermediate goal λ(t) = q(t + h) ⊖ q(t), or a tuple of horizons
            (one goal each, concatenated); SPEC: one segment ahead; default :data:`DEFAULT_GOAL_HORIZONS`.

    See the module docstring for each field, its frame and units; :meth:`fields` lists dtypes and shapes.
    """

    max_segments: int = 20
    goal_horizon: int | tuple[int, ...] = DEFAULT_GOAL_HORIZONS

    def __post_init__(self) -> None:
        h = self.goal_horizon
        horizons = tuple(h) if isinstance(h, (list, tuple)) else (h,)
        for key, values in (("max_segments", (self.max_segments,)), ("goal_horizon", horizons)):
            for value in values:
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                    raise ValueError(f"{key} must be an integer >= 1 (or a list of them), got {value!r}")
        if not horizons:
            raise ValueError("goal_horizon must name at least one horizon")
        object.__setattr__(self, "horizons", tuple(int(v) for v in horizons))

    @property
    def goal_dim(self) -> int:
        """Width of the ``goal`` field: 6 per horizon."""
        return 6 * len(self.horizons)  # type: ignore[attr-defined]

    # --------------------------------------------------------------- layout
    def fields(self) -> dict[str, tuple[np.dtype, tuple[int, ...]]]:
        """Field -> (dtype, shape of one sample) of what :meth:`encode` returns (a batch adds axis 0)."""
        W = self.max_segments
        return {
            "modes": (np.dtype(np.int8), (W, N_FINGERS)),
            "mode_ids": (np.dtype(np.int16), (W,)),
            "n_modes": (np.dtype(np.int16), ()),
            "pose": (np.dtype(np.float32), (7,)),
            "goal": (np.dtype(np.float32), (self.goal_dim,)),
            "progress": (np.dtype(np.float32), ()),
            "legal": (np.dtype(bool), (N_MODES,)),
        }

    # --------------------------------------------------------------- per task
    def segment_poses(self, task: Any) -> tuple[np.ndarray, np.ndarray]:
        """The ``pose`` (S + 1, 7) and ``goal`` (S + 1, 6 H) of a state with 0..S chosen modes (S segments).

        Row k: the desired pose at step min(k·d, T − 1) (world frame) and, per horizon h, log6(T(t)⁻¹ T(t'))
        with t' = min((k + h)·d, T − 1), the body twist [v (m), ω (rad)] in the frame of that pose.
        """
        tr = task.trajectory
        d, n_steps, n_seg = tr.contact_duration, tr.n_steps, task.n_segments
        k = np.arange(n_seg + 1)
        t_now = np.minimum(k * d, n_steps - 1)
        t_goals = [np.minimum((k + h) * d, n_steps - 1) for h in self.horizons]  # type: ignore[attr-defined]
        poses = np.asarray(tr.pose, dtype=np.float64)
        mats = {t: pose_to_matrix(poses[t]) for t in np.unique(np.concatenate([t_now, *t_goals]))}
        goals = np.zeros((n_seg + 1, self.goal_dim))
        for j, t_goal in enumerate(t_goals):
            for row, (a, b) in enumerate(zip(t_now, t_goal, strict=True)):
                if a != b and not np.array_equal(poses[a], poses[b]):
                    goals[row, 6 * j : 6 * j + 6] = log6(np.linalg.inv(mats[a]) @ mats[b])
        return poses[t_now], goals

    def _check_task(self, task: Any) -> None:
        n_fingers, n_surfaces = getattr(task, "n_fingers", None), task.box.n_surfaces
        if (n_fingers, n_surfaces) != (N_FINGERS, N_SURFACES):
            raise ValueError(
                f"CubeEncoder encodes {N_FINGERS} fingers on {N_SURFACES} surfaces, "
                f"the task has {n_fingers} fingers and {n_surfaces} surfaces"
            )

    # --------------------------------------------------------------- samples
    def encode(self, task: Any, state: Sequence[Mode]) -> dict[str, np.ndarray]:
        """One sample of ``state`` (a tuple of modes) of ``task`` (a CubeTask), fields as in :meth:`fields`.

        Every value is an ndarray; ``n_modes`` and ``progress`` are 0-d arrays.
        """
        return {k: v[0, ...] for k, v in self.encode_batch(task, [state]).items()}

    def encode_batch(self, task: Any, states: Sequence[Sequence[Mode]]) -> dict[str, np.ndarray]:
        """The samples of ``states`` of one ``task``, stacked along a new axis 0 (B = len(states))."""
        self._check_task(task)
        states = list(states)
        n_seg, W, B = task.n_segments, self.max_segments, len(states)
        out = {k: np.empty((B, *shape), dtype=dt) for k, (dt, shape) in self.fields().items()}
        if B == 0:
            return out
        seg_pose, seg_goal = self.segment_poses(task)
        ids = np.full((B, W), PAD_MODE_ID, dtype=np.int16)
        lengths = np.empty(B, dtype=np.int64)
        for b, state in enumerate(states):
            n = len(state)
            if n > n_seg:
                raise ValueError(f"a state has at most {n_seg} modes (segments), got {n}")
            lengths[b] = n
            window = state[max(0, n - W) :]
            if window:
                ids[b, : len(window)] = [mode_index(m) for m in window]
            out["legal"][b] = legal_mask(task.actions(tuple(tuple(m) for m in state)))
        valid = ids >= 0
        out["mode_ids"] = ids
        out["modes"] = np.where(
            valid[..., None], _MODE_ARRAY[np.maximum(ids, 0)], np.int8(PAD_SURFACE)
        ).astype(np.int8)
        out["n_modes"] = np.minimum(lengths, W).astype(np.int16)
        out["pose"] = seg_pose[lengths].astype(np.float32)
        out["goal"] = seg_goal[lengths].astype(np.float32)
        out["progress"] = (lengths / n_seg).astype(np.float32)
        return out
