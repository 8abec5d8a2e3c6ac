"""Stepping-stone terrains: a randomised grid of cylinders, the start stance, a sampled goal, JSON files."""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from contactplan.config import configure, positive, require

__all__ = [
    "FEET",
    "NOMINAL_OFFSETS",
    "TERRAIN_SCHEMA",
    "Terrain",
    "TerrainFormatError",
    "TerrainParams",
    "TERRAIN_KEYS",
    "check_terrain_params",
    "generate_terrain",
    "goal_candidates",
    "legs_cross",
    "load_terrain",
    "save_terrain",
    "terrain_json",
    "terrain_with_goal",
]

FEET = ("FL", "FR", "HL", "HR")
# Nominal stance in grid steps about the robot's centre: front = +x, left = +y (FL, FR, HL, HR).
NOMINAL_OFFSETS = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]])
TERRAIN_SCHEMA = "contactplan.stepping_stones_terrain/1"
GOAL_ATTEMPTS = 100  # redraws of the removed stones before giving up on a goal
_SEG_EPS = 1e-12  # m^2: cross products below this count as collinear (as in contactplan.plans)

Stance = tuple[int, int, int, int]


class TerrainFormatError(ValueError):
    """A terrain (or plan) file that cannot be read as a terrain; the message names the file and the key."""


@dataclass(eq=False)
class Terrain:
    """A stepping-stone map: cylinders standing on the floor z = 0, world frame (x front, y left, z up), m.

    Stone ids follow the grid: ``id = i_x * n_y + i_y`` with x increasing with ``i_x`` and y with ``i_y``,
    the grid centred on the origin (for 9 x 9, stone 40 is at (0, 0)).

    Attributes:
        stones: (N, 3) stone top centres, removed stones included; ``stones[:, 2] == heights``.
        heights: (N,) stone heights above the floor.
        radius: stone top radius.
        removed: sorted (R,) int ids of removed stones (never footholds).
        spacing: grid spacing (e_x, e_y).
        grid: (n_x, n_y) stones per axis, N = n_x * n_y.
        alpha_xy: centre randomisation in [0, 1] (shift U(-a, a) * (spacing / 2 - radius) per axis).
        alpha_h: height randomisation in [0, 1] (height h * (1 + U(-a_h, a_h))).
        n_removed: number of removed stones asked for when the map was drawn.
        seed: the task seed, or None.
        start: start stones (FL, FR, HL, HR).
        goal: goal stones (FL, FR, HL, HR).
    """

    stones: np.ndarray
    heights: np.ndarray
    radius: float
    removed: np.ndarray
    spacing: tuple[float, float]
    grid: tuple[int, int]
    alpha_xy: float
    alpha_h: float
    n_removed: int
    seed: int | None
    start: Stance
    goal: Stance

    def __post_init__(self) -> None:
        self.stones = np.asarray(self.stones, dtype=float)
        self.heights = np.asarray(self.heights, dtype=float)
        self.removed = np.unique(np.asarray(self.removed, dtype=int).reshape(-1))
        self.radius = float(self.radius)
        self.spacing = (float(self.spacing[0]), float(self.spacing[1]))
        self.grid = (int(self.grid[0]), int(self.grid[1]))
        self.alpha_xy, self.alpha_h = float(self.alpha_xy), float(self.alpha_h)
        self.n_removed = int(self.n_removed)
        self.seed = None if self.seed is None else int(self.seed)
        n = self.grid[0] * self.grid[1]
        if self.stones.shape != (n, 3):
            raise ValueError(
                f"terrain.stones must be (N, 3) with N = n_x * n_y = {n}, got {self.stones.shape}"
            )
        if self.heights.shape != (n,):
            raise ValueError(f"terrain.heights must be ({n},), got {self.heights.shape}")
        if not np.allclose(self.stones[:, 2], self.heights, atol=1e-9, rtol=0.0):
            raise ValueError("terrain.heights must equal stones[:, 2] (cylinders stand on the floor z = 0)")
        if not np.all(np.isfinite(self.stones)):
            raise ValueError("terrain.stones must be finite")
        if self.removed.size and (self.removed[0] < 0 or self.removed[-1] >= n):
            raise ValueError(f"terrain.removed holds ids outside [0, {n})")
        self.start = self._stance(self.start, "start")
        self.goal = self._stance(self.goal, "goal")

    def _stance(self, stance: Sequence[int], name: str) -> Stance:
        ids = tuple(int(s) for s in stance)
        if len(ids) != 4:
            raise ValueError(f"terrain.{name} must list 4 stone ids (FL, FR, HL, HR), got {list(stance)}")
        n = self.n_stones
        for foot, s in zip(FEET, ids, strict=True):
            if not 0 <= s < n:
                raise ValueError(f"terrain.{name}: foot {foot} stone {s} is not an id in [0, {n})")
            if s in set(self.removed.tolist()):
                raise ValueError(f"terrain.{name}: foot {foot} stone {s} is removed")
        if len(set(ids)) != 4:
            raise ValueError(f"terrain.{name}: the four feet need four different stones, got {list(ids)}")
        return ids  # type: ignore[return-value]

    @property
    def n_stones(self) -> int:
        return self.stones.shape[0]

    @property
    def available(self) -> np.ndarray:
        """(N,) bool: the stone is a possible foothold (not removed)."""
        mask = np.ones(self.n_stones, dtype=bool)
        mask[self.removed] = False
        return mask

    @property
    def start_centre(self) -> np.ndarray:
        """(2,) xy mean of the 4 start stones, m."""
        return self.stones[list(self.start), :2].mean(axis=0)

    @property
    def goal_centre(self) -> np.ndarray:
        """(2,) xy mean of the 4 goal stones, m."""
        return self.stones[list(self.goal), :2].mean(axis=0)

    def grid_xy(self) -> np.ndarray:
        """(N, 2) nominal (unshifted) xy of every grid node, m."""
        return grid_nodes(self.grid, self.spacing)

    def nominal_stance(self, centre: np.ndarray) -> np.ndarray:
        """(4, 2) nominal foot xy (FL, FR, HL, HR) of a robot centred at ``centre`` (2,), m."""
        return np.asarray(centre, dtype=float)[None, :] + NOMINAL_OFFSETS * np.array(self.spacing)


# ------------------------------------------------------------------------------------------------ geometry


def grid_nodes(grid: Sequence[int], spacing: Sequence[float]) -> np.ndarray:
    """(n_x * n_y, 2) xy of the grid nodes centred on the origin, ordered by ``id = i_x * n_y + i_y``."""
    n_x, n_y = int(grid[0]), int(grid[1])
    ix, iy = np.meshgrid(np.arange(n_x), np.arange(n_y), indexing="ij")
    x = (ix.reshape(-1) - (n_x - 1) / 2) * float(spacing[0])
    y = (iy.reshape(-1) - (n_y - 1) / 2) * float(spacing[1])
    return np.stack([x, y], axis=1)


def start_stance(grid: Sequence[int]) -> Stance:
    """The nominal start stance (FL, FR, HL, HR) about the centre node ((n_x - 1) // 2, (n_y - 1) // 2)."""
    n_y = int(grid[1])
    c_x, c_y = (int(grid[0]) - 1) // 2, (n_y - 1) // 2
    return tuple(int((c_x + dx) * n_y + c_y + dy) for dx, dy in NOMINAL_OFFSETS)  # type: ignore[return-value]


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (
        b[..., 0] - o[..., 0]
    )


def _on_segment(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    lo, hi = np.minimum(a, b) - _SEG_EPS, np.maximum(a, b) + _SEG_EPS
    return np.all((lo <= c) & (c <= hi), axis=-1)


def segments_intersect(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """(...,) whether xy segments p1-p2 and q1-q2 intersect, touching included; inputs (..., 2), m."""
    d1, d2 = _cross(q1, q2, p1), _cross(q1, q2, p2)
    d3, d4 = _cross(p1, p2, q1), _cross(p1, p2, q2)
    proper = (((d1 > _SEG_EPS) & (d2 < -_SEG_EPS)) | ((d1 < -_SEG_EPS) & (d2 > _SEG_EPS))) & (
        ((d3 > _SEG_EPS) & (d4 < -_SEG_EPS)) | ((d3 < -_SEG_EPS) & (d4 > _SEG_EPS))
    )
    # Touching needs a zero cross product: rare, so the bounding-box tests run on those pairs only.
    out = proper
    for d, (a, b, c) in ((d1, (q1, q2, p1)), (d2, (q1, q2, p2)), (d3, (p1, p2, q1)), (d4, (p1, p2, q2))):
        near = np.abs(d) <= _SEG_EPS
        if np.any(near):
            a, b, c = (np.broadcast_to(v, near.shape + (2,))[near] for v in (a, b, c))
            out = out.copy() if out is proper else out
            out[near] |= _on_segment(a, b, c)
    return out


def legs_cross(xy: np.ndarray) -> np.ndarray:
    """(...,) whether the legs of stances ``xy`` (..., 4, 2) (FL, FR, HL, HR, m) cross.

    Crossing: segment FL-HL meets FR-HR, or FL-FR meets HL-HR (xy plane, touching counts, as in the plan
    checker).
    """
    xy = np.asarray(xy, dtype=float)
    fl, fr, hl, hr = xy[..., 0, :], xy[..., 1, :], xy[..., 2, :], xy[..., 3, :]
    return segments_intersect(fl, hl, fr, hr) | segments_intersect(fl, fr, hl, hr)


# ------------------------------------------------------------------------------------------------ generation


@dataclass(frozen=True, kw_only=True)
class TerrainParams:
    """The terrain of SPEC.md "Terrain" (the defaults of every map): world frame, lengths in m.

    Attributes:
        grid: (n_x, n_y) stones per axis, each >= 3.
        spacing: (e_x, e_y) grid spacing, m.
        radius: stone top radius, m, < min(spacing) / 2.
        height: nominal stone height h, m.
        alpha_xy: centre shift U(-a, a) * (spacing / 2 - radius) per axis, a in [0, 1].
        alpha_h: height h * (1 + U(-a_h, a_h)), a_h in [0, 1).
        n_removed: stones removed per map (never the start stones), at most N - 8.
        goal_distance: (d_min, d_max) from the start centre to the goal centre (xy), m.
        goal_tolerance: each goal stone within this of the translated nominal stance, m.
    """

    grid: tuple[int, int] = (9, 9)
    spacing: tuple[float, float] = (0.19, 0.147)
    radius: float = 0.044
    height: float = 0.10
    alpha_xy: float = 0.0
    alpha_h: float = 0.0
    n_removed: int = 9
    goal_distance: tuple[float, float] = (0.28, 0.42)
    goal_tolerance: float = 0.07

    def __post_init__(self) -> None:
        grid, spacing = tuple(self.grid), tuple(self.spacing)
        ok = len(grid) == 2 and all(int(g) == g and g >= 3 for g in grid)
        require(ok, "grid", f"must be two integers >= 3 (n_x, n_y), got {list(grid)}")
        ok = len(spacing) == 2 and all(float(s) > 0 for s in spacing)
        require(ok, "spacing", f"must be two positive lengths (e_x, e_y) in m, got {list(spacing)}")
        require(
            0 < self.radius < min(spacing) / 2,
            "radius",
            f"= {self.radius} must be in (0, min(spacing) / 2 = {min(spacing) / 2}): neighbouring stones "
            "would overlap",
        )
        positive(self, "height", "goal_tolerance")
        require(0.0 <= self.alpha_xy <= 1.0, "alpha_xy", f"must be in [0, 1], got {self.alpha_xy}")
        require(
            0.0 <= self.alpha_h < 1.0,
            "alpha_h",
            f"must be in [0, 1) so that every stone has a positive height, got {self.alpha_h}",
        )
        n = int(grid[0]) * int(grid[1])
        require(
            0 <= self.n_removed <= n - 8,
            "n_removed",
            f"must be an integer in [0, N - 8 = {n - 8}] (the 4 start stones stay and a goal needs 4 more), "
            f"got {self.n_removed}",
        )
        d = tuple(self.goal_distance)
        ok = len(d) == 2 and 0 < d[0] <= d[1]
        require(ok, "goal_distance", f"must be [d_min, d_max] with 0 < d_min <= d_max (m), got {list(d)}")


TERRAIN_KEYS = tuple(f.name for f in fields(TerrainParams))


def check_terrain_params(**params: Any) -> dict[str, Any]:
    """The terrain parameters (``TerrainParams`` keys, defaults for the others), checked, as plain values.

    Raises:
        ConfigError: naming the key and the allowed values.
    """
    p = configure(TerrainParams, None, params)
    return {
        "grid": (int(p.grid[0]), int(p.grid[1])),
        "spacing": (float(p.spacing[0]), float(p.spacing[1])),
        "radius": float(p.radius),
        "height": float(p.height),
        "alpha_xy": float(p.alpha_xy),
        "alpha_h": float(p.alpha_h),
        "n_removed": int(p.n_removed),
        "goal_distance": (float(p.goal_distance[0]), float(p.goal_distance[1])),
        "goal_tolerance": float(p.goal_tolerance),
    }


def goal_candidates(
    stones_xy: np.ndarray,
    available: np.ndarray,
    nominal: np.ndarray,
    *,
    goal_distance: Sequence[float],
    goal_tolerance: float,
) -> np.ndarray:
    """Every stone quadruple that is a valid goal (SPEC.md "Goals").

    A quadruple Q (FL, FR, HL, HR) is a goal when, with t the xy translation from the nominal start stance
    to Q's centre (the mean of the 4 stones), ``d_min <= |t| <= d_max``, each stone lies within
    ``goal_tolerance`` of its foot in the nominal stance translated by t, no stone is removed, the 4 stones
    differ and the legs do not cross.

    Args:
        stones_xy: (N, 2) stone xy, m, world frame.
        available: (N,) bool, not removed.
        nominal: (4, 2) nominal start stance xy (FL, FR, HL, HR), m.
        goal_distance: (d_min, d_max), m.
        goal_tolerance: m.

    Returns:
        (M, 4) int stone ids, in lexicographic order; M may be 0.
    """
    d_min, d_max = float(goal_distance[0]), float(goal_distance[1])
    tol = float(goal_tolerance)
    # u[j, s]: displacement of foot j from its nominal position if it stood on stone s.
    u = stones_xy[None, :, :] - nominal[:, None, :]  # (4, N, 2)
    ok = np.asarray(available, dtype=bool)
    r0 = np.linalg.norm(u[0], axis=1)
    # |u_FL - t| <= tol and d_min <= |t| <= d_max bound |u_FL|; the feet of one goal lie within 2 tol of
    # each other.
    first = np.nonzero(ok & (r0 >= d_min - tol) & (r0 <= d_max + tol))[0]
    found = []
    for a in first:
        near = [np.nonzero(ok & (np.linalg.norm(u[j] - u[0, a], axis=1) <= 2 * tol))[0] for j in (1, 2, 3)]
        if any(c.size == 0 for c in near):
            continue
        grids = np.meshgrid(np.array([a]), *near, indexing="ij")
        found.append(np.stack([g.reshape(-1) for g in grids], axis=1))
    if not found:
        return np.zeros((0, 4), dtype=int)
    quads = np.concatenate(found)
    disp = u[np.arange(4)[None, :], quads]  # (M, 4, 2)
    t = disp.mean(axis=1)
    dist = np.linalg.norm(t, axis=1)
    keep = (dist >= d_min) & (dist <= d_max)
    keep &= np.all(np.linalg.norm(disp - t[:, None, :], axis=2) <= tol, axis=1)
    srt = np.sort(quads, axis=1)
    keep &= np.all(srt[:, 1:] != srt[:, :-1], axis=1)
    keep &= ~legs_cross(stones_xy[quads])
    quads = quads[keep]
    return quads[np.lexsort(quads.T[::-1])] if quads.size else quads


def generate_terrain(
    *,
    rng: np.random.Generator,
    seed: int | None = None,
    **params: Any,
) -> Terrain:
    """Draws a terrain and a goal (SPEC.md "Terrain", "Goals").

    Each stone centre is shifted by U(-alpha_xy, alpha_xy) * (spacing / 2 - radius) per axis and its height
    drawn as height * (1 + U(-alpha_h, alpha_h)); the 4 start stones (the nominal stance about the grid
    centre) keep their nominal position and height, as in the reference code, so that the robot starts in
    its nominal standing pose. ``n_removed`` stones, never start stones, are removed. The goal is drawn
    uniformly among all valid quadruples (:func:`goal_candidates`); where there is none, the removed stones
    are drawn again (up to 100 times).

    Args:
        rng: the random generator (every draw comes from it).
        seed: recorded in the terrain (the task seed); does not seed anything.
        **params: ``TerrainParams`` keys (grid, spacing, radius, height, alpha_xy, alpha_h, n_removed,
            goal_distance, goal_tolerance); the others keep its defaults.

    Returns:
        The terrain with its start and goal.

    Raises:
        ValueError: a bad parameter (naming it), or no goal found after 100 draws of the removed stones
            (naming n_removed, goal_distance and goal_tolerance).
    """
    p = check_terrain_params(**params)
    n = p["grid"][0] * p["grid"][1]
    spacing_a = np.array(p["spacing"])
    start = start_stance(p["grid"])
    xy = grid_nodes(p["grid"], p["spacing"])
    shift = rng.uniform(-p["alpha_xy"], p["alpha_xy"], size=(n, 2)) * (spacing_a / 2 - p["radius"])
    heights = p["height"] * (1.0 + rng.uniform(-p["alpha_h"], p["alpha_h"], size=n))
    start_ids = list(start)
    shift[start_ids] = 0.0
    heights[start_ids] = p["height"]
    xy = xy + shift
    stones = np.column_stack([xy, heights])
    nominal = xy[start_ids].mean(axis=0)[None, :] + NOMINAL_OFFSETS * spacing_a
    candidates = np.setdiff1d(np.arange(n), start_ids)
    for _ in range(GOAL_ATTEMPTS):
        removed = np.sort(rng.choice(candidates, size=p["n_removed"], replace=False))
        available = np.ones(n, dtype=bool)
        available[removed] = False
        goals = goal_candidates(
            xy, available, nominal, goal_distance=p["goal_distance"], goal_tolerance=p["goal_tolerance"]
        )
        if goals.shape[0]:
            goal = goals[int(rng.integers(goals.shape[0]))]
            return Terrain(
                stones=stones,
                heights=heights,
                radius=p["radius"],
                removed=removed,
                spacing=p["spacing"],
                grid=p["grid"],
                alpha_xy=p["alpha_xy"],
                alpha_h=p["alpha_h"],
                n_removed=p["n_removed"],
                seed=seed,
                start=start,
                goal=tuple(int(g) for g in goal),
            )
    raise ValueError(
        f"no goal after {GOAL_ATTEMPTS} draws of the removed stones: no 4 available stones within "
        f"problem.goal_tolerance={p['goal_tolerance']} of a nominal stance at problem.goal_distance="
        f"{list(p['goal_distance'])} from the start with problem.n_removed={p['n_removed']} "
        f"(grid {list(p['grid'])}, spacing {list(p['spacing'])})"
    )


def terrain_with_goal(terrain: Terrain, goal: Sequence[int]) -> Terrain:
    """A copy of ``terrain`` with another goal (FL, FR, HL, HR stone ids).

    Raises:
        ValueError: naming ``goal``: not 4 distinct valid ids, a removed stone, or crossing legs.
    """
    new = dataclasses.replace(terrain, goal=tuple(int(g) for g in goal))
    if bool(legs_cross(new.stones[list(new.goal), :2])):
        raise ValueError(f"terrain.goal {list(new.goal)}: the legs cross (FL-HL / FR-HR or FL-FR / HL-HR)")
    return new


# ------------------------------------------------------------------------------------------------ files

_REQUIRED = ("seed", "stones", "radius", "removed", "params")
_REQUIRED_PARAMS = ("spacing", "alpha_xy", "alpha_h", "n_removed")


def terrain_json(terrain: Terrain) -> dict[str, Any]:
    """The ``terrain`` object of plan and terrain files (schemas/stepping_stones_plan.md) + heights, grid."""
    return {
        "seed": terrain.seed,
        "stones": terrain.stones.tolist(),
        "radius": terrain.radius,
        "removed": [int(r) for r in terrain.removed],
        "params": {
            "spacing": list(terrain.spacing),
            "alpha_xy": terrain.alpha_xy,
            "alpha_h": terrain.alpha_h,
            "n_removed": terrain.n_removed,
        },
        "heights": terrain.heights.tolist(),
        "grid": list(terrain.grid),
    }


def save_terrain(terrain: Terrain, path: str | os.PathLike) -> Path:
    """Writes ``terrain`` as JSON (atomically): ``{"schema", "terrain": {...}, "start", "goal"}``."""
    from contactplan.plans import save_plan  # the atomic JSON writer, shared with plan files

    data = {
        "schema": TERRAIN_SCHEMA,
        "terrain": terrain_json(terrain),
        "start": list(terrain.start),
        "goal": list(terrain.goal),
    }
    return save_plan(data, path)


def _infer_grid(stones: np.ndarray) -> tuple[int, int]:
    """(n_x, n_y) of a grid in id order: y increases along a row (shifts stay below spacing / 2 - r)."""
    drops = np.nonzero(np.diff(stones[:, 1]) < 0)[0]
    n_y = int(drops[0]) + 1 if drops.size else stones.shape[0]
    if stones.shape[0] % n_y:
        raise ValueError(f"{stones.shape[0]} stones do not form rows of {n_y}")
    return stones.shape[0] // n_y, n_y


def load_terrain(path: str | os.PathLike) -> Terrain:
    """Reads a terrain file written by :func:`save_terrain`, or a stepping-stone plan file used as a map.

    ``heights`` defaults to ``stones[:, 2]`` and ``grid`` is inferred from the stone order where a file
    (a plan written by another tool) lacks them.

    Raises:
        TerrainFormatError: naming the file and the key (unreadable, not JSON, missing key, bad value).
    """
    file = str(path)
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as err:
        raise TerrainFormatError(f"{file}: cannot read the terrain file: {err}") from err
    except json.JSONDecodeError as err:
        raise TerrainFormatError(f"{file}: not a JSON file ({err})") from err
    if not isinstance(data, dict):
        raise TerrainFormatError(f"{file}: a terrain file must be a JSON object, got {type(data).__name__}")
    for key in ("terrain", "start", "goal"):
        if key not in data:
            raise TerrainFormatError(f"{file}: missing required key '{key}'")
    ter = data["terrain"]
    if not isinstance(ter, dict):
        raise TerrainFormatError(f"{file}: 'terrain' must be a JSON object")
    for key in _REQUIRED:
        if key not in ter:
            raise TerrainFormatError(f"{file}: missing required key 'terrain.{key}'")
    params = ter["params"]
    if not isinstance(params, dict):
        raise TerrainFormatError(f"{file}: 'terrain.params' must be a JSON object")
    for key in _REQUIRED_PARAMS:
        if key not in params:
            raise TerrainFormatError(f"{file}: missing required key 'terrain.params.{key}'")
    try:
        stones = np.asarray(ter["stones"], dtype=float)
        if stones.ndim != 2 or stones.shape[1] != 3:
            raise ValueError(f"terrain.stones must be N x 3, got shape {stones.shape}")
        heights = np.asarray(ter["heights"], dtype=float) if "heights" in ter else stones[:, 2].copy()
        try:
            grid = tuple(ter["grid"]) if "grid" in ter else _infer_grid(stones)
        except ValueError as err:
            raise ValueError(f"terrain.grid is missing and cannot be inferred: {err}") from err
        return Terrain(
            stones=stones,
            heights=heights,
            radius=ter["radius"],
            removed=ter["removed"],
            spacing=tuple(params["spacing"]),
            grid=grid,
            alpha_xy=params["alpha_xy"],
            alpha_h=params["alpha_h"],
            n_removed=params["n_removed"],
            seed=ter["seed"],
            start=data["start"],
            goal=data["goal"],
        )
    except (TypeError, ValueError, IndexError) as err:
        raise TerrainFormatError(f"{file}: {err}") from err
