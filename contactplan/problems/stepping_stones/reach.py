"""Where Solo12 can jump on a stepping-stone map: the stance graph, and each stance's distance to the goal."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from contactplan.problems.stepping_stones.terrain import FEET, Terrain, legs_cross

__all__ = ["StanceGraph", "foot_hops", "jump_weights", "unreachable_reason"]

_ELLIPSE_SLACK = 1e-9  # a stone exactly on an ellipse (alpha = 0 grids) counts as inside


class StanceGraph:
    """The jumps of SPEC.md "Search" between every stance of a map, and each stance's distance to the goal.

    Nodes are the stances (FL, FR, HL, HR stone ids) that obey the shape rules: four different available
    stones, legs not crossing, each foot within ``stance_tolerance`` (xy) of its nominal place
    ``nominal_offsets`` about the stance centre; plus the start, which may break them. An edge s -> t is a
    jump: each foot moves to a stone inside the ellipse of semi-axes ``foot_axes`` about its stone (or stays),
    the 4-foot centre moves inside the ellipse ``centre_axes`` (axes along x, y), t != s, and t is not the
    start unless the start obeys the shape rules: exactly the successors that
    ``SteppingStonesTask.successors`` enumerates before ranking.

    ``hops[i]`` is the fewest jumps from stance i to the goal, ``dist[i]`` the shortest path to the goal with
    each jump weighted by :func:`jump_weights` (the mean over feet of its 3-D length, plus ``jump_cost``
    and ``twist_cost`` times how unevenly the feet move, m): the distance along
    the stones (with ``jump_cost = 0`` never shorter than the straight-line distance of eq. 2; a cost per
    jump prefers plans of fewer jumps among those of one length); both ``inf`` where no jumps lead to the
    goal.

    Args:
        terrain: the map with its start and goal (stone top centres, world frame, m).
        foot_axes: (2,) semi-axes of the per-foot reach ellipse, m.
        centre_axes: (2,) semi-axes of the centre-move ellipse, m.
        nominal_offsets: (4, 2) nominal foot xy about the stance centre (FL, FR, HL, HR), m.
        stance_tolerance: m (the shape rule bounds the number of stances: a few hundred on 9 x 9 maps).
        jump_cost: m added to every jump's length.
        twist_cost: weight of a jump's twist (:func:`jump_weights`) added to its length.
    """

    def __init__(
        self,
        terrain: Terrain,
        *,
        foot_axes: Sequence[float],
        centre_axes: Sequence[float],
        nominal_offsets: np.ndarray,
        stance_tolerance: float,
        jump_cost: float = 0.0,
        twist_cost: float = 0.0,
    ) -> None:
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import dijkstra

        self.terrain = terrain
        self.foot_axes = np.asarray(foot_axes, dtype=float)
        self.centre_axes = np.asarray(centre_axes, dtype=float)
        self.nominal_offsets = np.asarray(nominal_offsets, dtype=float)
        self.stance_tolerance = float(stance_tolerance)
        xy, xyz = terrain.stones[:, :2], terrain.stones
        avail = terrain.available
        d = (xy[None, :, :] - xy[:, None, :]) / self.foot_axes
        #: (N, N) bool: a foot on stone a reaches stone b in one jump (b available; a == b included)
        self.reach = ((d**2).sum(axis=-1) <= 1.0 + _ELLIPSE_SLACK) & avail[None, :]
        shaped = self._shaped_stances(xy, avail)
        start = np.asarray(terrain.start, dtype=np.int64)
        start_shaped = bool(np.any(np.all(shaped == start, axis=1)))
        nodes = shaped if start_shaped else np.vstack([shaped, start[None]])
        self.stances = nodes  # (M, 4)
        n = terrain.n_stones
        self._base = np.array([n**3, n**2, n, 1], dtype=np.int64)
        self._index = {int(c): i for i, c in enumerate(nodes @ self._base)}
        # Edges: every foot reaches its next stone, the centre moves inside its ellipse, no stay.
        adj = np.ones((len(nodes), len(nodes)), dtype=bool)
        for j in range(4):
            adj &= self.reach[nodes[:, j][:, None], nodes[:, j][None, :]]
        centre = xy[nodes].mean(axis=1)
        move = (centre[None, :, :] - centre[:, None, :]) / self.centre_axes
        adj &= (move**2).sum(axis=-1) <= 1.0 + _ELLIPSE_SLACK
        np.fill_diagonal(adj, False)
        if not start_shaped:
            adj[:, -1] = False  # the start breaks the shape rules: no jump lands on it
        self._adj = adj
        a, b = np.nonzero(adj)
        self.n_edges = len(a)
        w = jump_weights(xyz[nodes[a]], xyz[nodes[b]], jump_cost=jump_cost, twist_cost=twist_cost)
        goal = self._index.get(int(np.asarray(terrain.goal, dtype=np.int64) @ self._base))
        self.goal_in_graph = goal is not None
        if goal is None:  # the goal breaks the shape rules: no jump lands on it
            self.hops = np.full(len(nodes), np.inf)
            self.dist = np.full(len(nodes), np.inf)
        else:
            # distances *to* the goal: from the goal on the reversed graph (s -> t stored as t -> s)
            rev = csr_matrix((w, (b, a)), shape=adj.shape)
            self.dist = dijkstra(rev, directed=True, indices=goal)
            self.hops = dijkstra(rev, directed=True, indices=goal, unweighted=True)
        finite = self.dist[np.isfinite(self.dist)]
        #: the largest finite distance to the goal, m (1 where only the goal is finite)
        self.dist_max = float(finite.max()) if finite.size and finite.max() > 0 else 1.0

    def _shaped_stances(self, xy: np.ndarray, avail: np.ndarray) -> np.ndarray:
        """(M, 4) every stance of available, different stones with uncrossed legs and the stance shape."""
        tol = self.stance_tolerance
        u = xy[None, :, :] - self.nominal_offsets[:, None, :]  # (4, N, 2): the centre if foot j stood on s
        ids = np.nonzero(avail)[0]
        found = []
        for a in ids:
            # every foot's implied centre lies within tol of the true one, so within 2 tol of FL's
            near = [ids[np.linalg.norm(u[j, ids] - u[0, a], axis=1) <= 2 * tol] for j in (1, 2, 3)]
            if any(c.size == 0 for c in near):
                continue
            grids = np.meshgrid(np.array([a]), *near, indexing="ij")
            found.append(np.stack([g.reshape(-1) for g in grids], axis=1))
        if not found:
            return np.zeros((0, 4), dtype=np.int64)
        quads = np.concatenate(found).astype(np.int64)
        feet = xy[quads]
        off = feet - feet.mean(axis=1, keepdims=True) - self.nominal_offsets
        keep = np.all(np.linalg.norm(off, axis=-1) <= tol, axis=1)
        srt = np.sort(quads, axis=1)
        keep &= np.all(srt[:, 1:] != srt[:, :-1], axis=1)
        quads = quads[keep]
        return quads[~legs_cross(xy[quads])]

    @property
    def n_stances(self) -> int:
        return len(self.stances)

    def lookup(self, stances: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(hops (M,), dist (M,)) of stances (M, 4); ``inf`` for stances outside the graph."""
        stances = np.asarray(stances, dtype=np.int64).reshape(-1, 4)
        rows = np.fromiter(
            (self._index.get(int(c), -1) for c in stances @ self._base), dtype=np.int64, count=len(stances)
        )
        safe = np.maximum(rows, 0)
        return np.where(rows >= 0, self.hops[safe], np.inf), np.where(rows >= 0, self.dist[safe], np.inf)

    def of(self, stance: Sequence[int]) -> tuple[float, float]:
        """(hops, dist) of one stance."""
        hops, dist = self.lookup(np.array([tuple(int(s) for s in stance)]))
        return float(hops[0]), float(dist[0])

    def successors_of(self, stance: Sequence[int]) -> np.ndarray:
        """(E, 4) the stances one jump from ``stance`` (a node of the graph), in node order."""
        i = self._index[int(np.asarray(stance, dtype=np.int64) @ self._base)]
        return self.stances[self._adj[i]]


def jump_weights(
    a: np.ndarray, b: np.ndarray, *, jump_cost: float = 0.0, twist_cost: float = 0.0
) -> np.ndarray:
    """(E,) the graph weight of jumps from feet ``a`` to feet ``b`` (E, 4, 3), m.

    The mean over feet of |b - a| (3-D), plus ``jump_cost``, plus ``twist_cost`` times the twist: the mean
    over feet of |(b - a) - mean over feet of (b - a)| in xy, zero for a rigid translation of the stance;
    a jump that moves some feet and not others (a stretched, sheared or twisted landing) costs more.
    """
    move = b - a
    length = np.linalg.norm(move, axis=-1).mean(axis=-1)
    dev = move[..., :2] - move[..., :2].mean(axis=-2, keepdims=True)
    twist = np.linalg.norm(dev, axis=-1).mean(axis=-1)
    return length + float(jump_cost) + float(twist_cost) * twist


def foot_hops(graph: StanceGraph, source: int, target: int) -> float:
    """Fewest one-foot jumps from stone ``source`` to stone ``target`` over available stones (inf: none)."""
    seen = np.zeros(graph.reach.shape[0], dtype=bool)
    seen[source] = True
    frontier, level = seen.copy(), 0
    while not seen[target]:
        nxt = graph.reach[frontier].any(axis=0) & ~seen
        if not nxt.any():
            return math.inf
        seen |= nxt
        frontier, level = nxt, level + 1
    return float(level)


def unreachable_reason(graph: StanceGraph, *, max_jumps: int) -> str:
    """Why no plan of at most ``max_jumps`` jumps leads from the start to the goal ("" when one does)."""
    ter = graph.terrain
    hops, _ = graph.of(ter.start)
    if hops <= max_jumps:
        return ""
    if not graph.goal_in_graph:
        return (
            f"the goal stance {list(ter.goal)} breaks the stance shape (feet within problem."
            f"stance_tolerance = {graph.stance_tolerance} m of their nominal places, legs not crossing)"
        )
    ax, ay = graph.foot_axes
    for foot, s, g in zip(FEET, ter.start, ter.goal, strict=True):
        if not math.isfinite(foot_hops(graph, int(s), int(g))):
            return (
                f"foot {foot} cannot reach its goal stone {g} from stone {s}: no chain of available stones "
                f"within its reach (ellipse {ax:.3f} x {ay:.3f} m) joins them (removed stones cut it off)"
            )
    if math.isfinite(hops):
        return f"the goal is {int(hops)} jumps away, more than problem.max_jumps = {max_jumps}"
    cx, cy = graph.centre_axes
    return (
        "every foot reaches its goal stone alone, but no sequence of stances takes the four there together "
        f"(centre moves within {cx:.3f} x {cy:.3f} m, feet within {graph.stance_tolerance} m of their "
        "nominal places, legs not crossing)"
    )
