"""Stepping-stone terrains: every parameter is respected, goals follow the rules, files round-trip."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from contactplan.problems.stepping_stones.terrain import (
    NOMINAL_OFFSETS,
    TerrainFormatError,
    generate_terrain,
    goal_candidates,
    grid_nodes,
    legs_cross,
    load_terrain,
    save_terrain,
    terrain_with_goal,
)

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "stepping_stones_plan_forward.json"

CASES = [
    # grid, spacing, radius, height, alpha_xy, alpha_h, n_removed, seed
    ((9, 9), (0.19, 0.147), 0.044, 0.10, 0.0, 0.0, 9, 0),
    ((9, 9), (0.19, 0.147), 0.044, 0.10, 0.5, 0.25, 9, 1),
    ((9, 9), (0.19, 0.147), 0.044, 0.10, 1.0, 0.5, 12, 2),
    ((7, 11), (0.21, 0.16), 0.03, 0.15, 0.7, 0.1, 20, 3),
]


@pytest.mark.parametrize(("grid", "spacing", "radius", "height", "a_xy", "a_h", "n_removed", "seed"), CASES)
def test_every_parameter_is_respected(grid, spacing, radius, height, a_xy, a_h, n_removed, seed):
    dist, tol = (0.28, 0.42), 0.07
    t = generate_terrain(
        rng=np.random.default_rng(seed),
        grid=grid,
        spacing=spacing,
        radius=radius,
        height=height,
        alpha_xy=a_xy,
        alpha_h=a_h,
        n_removed=n_removed,
        goal_distance=dist,
        goal_tolerance=tol,
        seed=seed,
    )
    n = grid[0] * grid[1]
    assert t.stones.shape == (n, 3) and t.heights.shape == (n,) and t.grid == grid and t.seed == seed
    assert t.radius == radius and t.spacing == spacing and (t.alpha_xy, t.alpha_h) == (a_xy, a_h)
    np.testing.assert_array_equal(t.stones[:, 2], t.heights)
    # Shift bounded by alpha * (spacing / 2 - r) per axis, about the grid centred on the origin.
    shift = t.stones[:, :2] - grid_nodes(grid, spacing)
    bound = a_xy * (np.array(spacing) / 2 - radius)
    assert np.all(np.abs(shift) <= bound + 1e-12)
    assert np.all((t.heights >= height * (1 - a_h) - 1e-12) & (t.heights <= height * (1 + a_h) + 1e-12))
    if a_xy > 0:  # the randomisation is used, not just bounded
        assert np.all(np.abs(shift).max(axis=0) > 0.5 * bound)
    if a_h > 0:
        assert np.ptp(t.heights) > height * a_h
    # Neighbouring stones never overlap.
    gaps = np.linalg.norm(t.stones[:, None, :2] - t.stones[None, :, :2], axis=-1) + 1e3 * np.eye(n)
    assert gaps.min() >= 2 * radius - 1e-12
    # Exactly n_removed removed, never a start stone.
    assert t.removed.size == n_removed == len(set(t.removed.tolist())) and t.n_removed == n_removed
    assert np.all(np.diff(t.removed) > 0) and not set(t.start) & set(t.removed.tolist())
    assert t.available.sum() == n - n_removed
    # The start stance: the nominal stance about the centre node, at the nominal height.
    centre = grid_nodes(grid, spacing)[((grid[0] - 1) // 2) * grid[1] + (grid[1] - 1) // 2]
    np.testing.assert_allclose(t.stones[list(t.start), :2], centre + NOMINAL_OFFSETS * np.array(spacing))
    np.testing.assert_allclose(t.start_centre, centre)
    # The goal: 4 distinct available stones, legs not crossing, centre at the asked distance, each stone
    # within tol of the nominal stance translated to that centre.
    goal = list(t.goal)
    assert (
        len(set(goal)) == 4 and not set(goal) & set(t.removed.tolist()) and not legs_cross(t.stones[goal, :2])
    )
    shift = t.goal_centre - t.start_centre
    assert dist[0] <= np.linalg.norm(shift) <= dist[1]
    translated = t.stones[list(t.start), :2] + shift
    assert np.all(np.linalg.norm(t.stones[goal, :2] - translated, axis=1) <= tol + 1e-12)


def test_grid_convention_matches_the_plan_fixture():
    plan = json.loads(FIXTURE.read_text())
    t = generate_terrain(rng=np.random.default_rng(0), n_removed=0)
    np.testing.assert_allclose(t.stones, np.array(plan["terrain"]["stones"]), atol=1e-12)
    assert list(t.start) == plan["start"] == [50, 48, 32, 30]
    np.testing.assert_allclose(t.stones[40], [0.0, 0.0, 0.1])
    np.testing.assert_allclose(t.stones[[50, 48]], [[0.19, 0.147, 0.1], [0.19, -0.147, 0.1]])


def test_seeded_terrains_repeat_and_differ():
    kw = {"alpha_xy": 0.5, "alpha_h": 0.2, "n_removed": 9}
    a = generate_terrain(rng=np.random.default_rng(5), **kw)
    b = generate_terrain(rng=np.random.default_rng(5), **kw)
    c = generate_terrain(rng=np.random.default_rng(6), **kw)
    np.testing.assert_array_equal(a.stones, b.stones)
    np.testing.assert_array_equal(a.removed, b.removed)
    assert a.goal == b.goal
    assert not np.array_equal(a.stones, c.stones) and not np.array_equal(a.removed, c.removed)


def test_goals_are_drawn_among_all_valid_quadruples():
    """On a regular grid with nothing removed the 12 grid translations in [0.28, 0.42] m are the goals."""
    t = generate_terrain(rng=np.random.default_rng(0), n_removed=0)
    quads = goal_candidates(
        t.stones[:, :2],
        t.available,
        t.nominal_stance(t.start_centre),
        goal_distance=(0.28, 0.42),
        goal_tolerance=0.07,
    )
    steps = {
        tuple(np.round((t.stones[q, :2].mean(axis=0) - t.start_centre) / t.spacing).astype(int))
        for q in quads
    }
    expected = {(2, 0), (-2, 0), (0, 2), (0, -2)} | {(sx, sy) for sx in (-1, 1) for sy in (-2, 2)}
    expected |= {(sx, sy) for sx in (-2, 2) for sy in (-1, 1)}
    assert len(quads) == 12 and steps == expected
    drawn = {generate_terrain(rng=np.random.default_rng(s), n_removed=0).goal for s in range(200)}
    assert drawn == {tuple(int(i) for i in q) for q in quads}


def test_goal_stones_are_never_removed_ones():
    rng = np.random.default_rng(11)
    for _ in range(30):
        t = generate_terrain(rng=rng, n_removed=40, alpha_xy=0.4)
        assert not set(t.goal) & set(t.removed.tolist())


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"radius": 0.0735}, "problem.radius"),
        ({"radius": 0.1}, "problem.radius"),
        ({"n_removed": 74}, "problem.n_removed"),
        ({"n_removed": -1}, "problem.n_removed"),
        ({"alpha_xy": 1.5}, "problem.alpha_xy"),
        ({"alpha_h": -0.1}, "problem.alpha_h"),
        ({"alpha_h": 1.0}, "problem.alpha_h"),
        ({"goal_distance": (0.42, 0.28)}, "problem.goal_distance"),
        ({"goal_distance": (0.0, 0.3)}, "problem.goal_distance"),
        ({"goal_tolerance": 0.0}, "problem.goal_tolerance"),
        ({"grid": (2, 9)}, "problem.grid"),
        ({"spacing": (0.19, -0.1)}, "problem.spacing"),
        ({"height": 0.0}, "problem.height"),
    ],
)
def test_bad_parameters_are_refused_naming_the_key(kwargs, key):
    from contactplan.registry import PROBLEMS

    with pytest.raises(ValueError, match=f"^{key.removeprefix('problem.')} "):
        generate_terrain(rng=np.random.default_rng(0), **kwargs)
    with pytest.raises(ValueError, match=f"^{key} "):
        PROBLEMS.build({"name": "stepping_stones", **kwargs}, path="problem")


def test_an_impossible_goal_is_an_error_naming_the_parameters():
    with pytest.raises(ValueError, match="goal_distance") as err:
        generate_terrain(rng=np.random.default_rng(0), goal_distance=(1.5, 1.6))
    assert "n_removed" in str(err.value) and "goal_tolerance" in str(err.value)


def test_legs_cross():
    t = generate_terrain(rng=np.random.default_rng(0), n_removed=0)
    stance = t.stones[list(t.start), :2]
    assert not legs_cross(stance)
    assert legs_cross(stance[[1, 0, 2, 3]])  # FL and FR swapped: FL-HL meets FR-HR
    assert legs_cross(stance[[2, 1, 0, 3]])  # FL and HL swapped: FL-FR meets HL-HR
    assert legs_cross(np.stack([stance, stance[[1, 0, 2, 3]]])).tolist() == [False, True]


def test_terrain_with_goal_checks_the_goal():
    t = generate_terrain(rng=np.random.default_rng(0), n_removed=9)
    t = dataclasses.replace(t, removed=np.array([0, 40, 80]))
    new = terrain_with_goal(t, (77, 75, 59, 57))
    assert new.goal == (77, 75, 59, 57) != t.goal and new.stones is t.stones
    free = [int(i) for i in np.nonzero(t.available)[0]]
    removed = int(t.removed[0])
    with pytest.raises(ValueError, match="goal"):
        terrain_with_goal(t, (removed, *[s for s in free if s != removed][:3]))
    with pytest.raises(ValueError, match="goal"):
        terrain_with_goal(t, (48, 50, 32, 30))  # FL and FR swapped: legs cross
    with pytest.raises(ValueError, match="goal"):
        terrain_with_goal(t, (50, 50, 32, 30))


def test_save_load_round_trip(tmp_path):
    t = generate_terrain(rng=np.random.default_rng(4), alpha_xy=0.6, alpha_h=0.3, n_removed=10, seed=4)
    path = save_terrain(t, tmp_path / "maps" / "map.json")
    data = json.loads(path.read_text())
    assert set(data["terrain"]) == {"seed", "stones", "radius", "removed", "params", "heights", "grid"}
    assert set(data["terrain"]["params"]) == {"spacing", "alpha_xy", "alpha_h", "n_removed"}
    back = load_terrain(path)
    for f in dataclasses.fields(t):
        a, b = getattr(t, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
        else:
            assert a == b, f.name


def test_a_plan_file_reads_as_a_map():
    t = load_terrain(FIXTURE)
    assert t.grid == (9, 9) and t.start == (50, 48, 32, 30) and t.goal == (77, 75, 59, 57)
    assert t.removed.tolist() == [0, 40, 80] and t.seed == 7 and t.radius == 0.044
    np.testing.assert_array_equal(t.heights, t.stones[:, 2])


def _damaged(tmp_path, edit) -> Path:
    data = json.loads(FIXTURE.read_text())
    edit(data)
    path = tmp_path / "damaged.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (lambda d: d["terrain"]["params"].pop("alpha_h"), "terrain.params.alpha_h"),
        (lambda d: d["terrain"].pop("radius"), "terrain.radius"),
        (lambda d: d.pop("goal"), "goal"),
        (lambda d: d["terrain"].update(stones=[[0.0, 1.0]] * 81), "terrain.stones"),
        (lambda d: d.update(start=[50, 48, 32]), "terrain.start"),
        (lambda d: d["terrain"].update(removed=[50]), "terrain.start"),
    ],
)
def test_a_damaged_file_names_the_file_and_the_key(tmp_path, edit, key):
    path = _damaged(tmp_path, edit)
    with pytest.raises(TerrainFormatError, match=key) as err:
        load_terrain(path)
    assert str(path) in str(err.value)


def test_a_file_that_does_not_parse_names_the_file(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"terrain": [1, 2')
    with pytest.raises(TerrainFormatError, match="not a JSON file") as err:
        load_terrain(path)
    assert str(path) in str(err.value)
