"""Solo12 executes jump plans in PyBullet and MuJoCo: in place, forward and diagonal, and fails over a gap."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from component_options import composed_option

import contactplan.checkers.physics  # noqa: F401  (registers "physics")
import contactplan.simulators.mujoco_sim  # noqa: F401  (registers "mujoco")
import contactplan.simulators.pybullet_sim  # noqa: F401  (registers "pybullet")
from contactplan.checkers.physics import PhysicsCheck
from contactplan.controllers.gait import GRAVITY
from contactplan.problems.stepping_stones.terrain import generate_terrain
from contactplan.registry import CHECKERS, SIMULATORS
from contactplan.robots.solo12 import Solo12
from contactplan.solvers.centroidal_admm import CentroidalADMM

pytestmark = pytest.mark.sim

CONF = Path(__file__).resolve().parents[2] / "conf"
BACKENDS = ["pybullet", "mujoco"]
ROW = 9  # stone id step of one grid row (+x, 0.19 m) on the 9 x 9 map; +1 is one column (+y, 0.147 m)


@pytest.fixture(scope="module")
def robot() -> Solo12:
    return Solo12()


@pytest.fixture(scope="module")
def terrain():
    return generate_terrain(rng=np.random.default_rng(0), n_removed=0)


@pytest.fixture(scope="module", params=BACKENDS)
def check(request: pytest.FixtureRequest, robot: Solo12) -> PhysicsCheck:
    """The physics check as conf/checker/physics.yaml (with conf/gait/jump.yaml) builds it."""
    simulator = SIMULATORS.build(composed_option("simulator", request.param))
    yield CHECKERS.build(composed_option("checker", "physics"), robot=robot, simulator=simulator)
    simulator.close()


def _walk(start: tuple[int, ...], steps: list[int]) -> list[tuple[int, ...]]:
    """The plan of SPEC.md: the start stance twice (two jumps in place), then one jump per id step."""
    jumps = [tuple(start)] * 2
    for step in steps:
        jumps.append(tuple(i + step for i in jumps[-1]))
    return jumps


def test_jumps_in_place_and_stands(check: PhysicsCheck, terrain) -> None:
    jumps = [terrain.start] * 3
    result = check.check(terrain, jumps, CentroidalADMM())
    assert result.success, result.reason
    assert result.failed_stance is None
    assert result.stances_reached == 3 and result.final_feet_stones == list(terrain.start)
    # The flights are ballistic as planned: the CoM apex above the standing height is about g t_f^2 / 8
    # (11 cm for a 0.3 s flight); tracking the semi-implicit model's positions gave about 20 cm.
    flight = check.gait.flight_time
    rise = result.base[:, 3].max() - result.base[0, 3]
    assert rise == pytest.approx(GRAVITY * flight**2 / 8, abs=0.03)
    assert result.peak_torque < 5.0  # N.m, well under the 10 N.m limit (it saturated before)


@pytest.mark.parametrize("steps", [[ROW, ROW], [ROW + 1, ROW - 1]], ids=["forward", "diagonal"])
def test_short_plans_succeed(check: PhysicsCheck, terrain, steps: list[int]) -> None:
    jumps = _walk(terrain.start, steps)
    result = check.check(terrain, jumps, CentroidalADMM())
    assert result.success, result.reason
    assert result.final_feet_stones == list(jumps[-1])
    assert result.score == 1.0


def test_jump_into_a_gap_fails(check: PhysicsCheck, terrain) -> None:
    jumps = _walk(terrain.start, [ROW, ROW])
    # The same plan with the front-left foot's second forward stone removed from the map.
    gap = dataclasses.replace(terrain, removed=np.array([jumps[3][0]]))
    result = check.check(gap, jumps, CentroidalADMM())
    assert not result.success
    assert result.reason in ("non-foot contact", "foot below stones", "fell", "foot off its stone")
    assert result.stances_reached <= 3  # it never stands on the stance over the gap


def test_a_foot_off_its_stone_stops_the_run_at_once(check: PhysicsCheck, terrain) -> None:
    # Over the gap the front-left foot finds no stone top: the run stops a few checks after that
    # touch-down, before the foot falls to a third of the stone height (the check without the early stop).
    jumps = _walk(terrain.start, [ROW, ROW])
    gap = dataclasses.replace(terrain, removed=np.array([jumps[3][0]]))
    early = check.check(gap, jumps, CentroidalADMM())
    assert early.reason == "foot off its stone", early.detail
    assert "foot FL" in early.detail and f"stone {jumps[3][0]} in stance 3" in early.detail
    touchdown = 3 * check.gait.period
    assert touchdown < early.duration_s <= touchdown + 0.1
    assert early.failed_stance == 3  # the stance it landed on: the search prunes the plans through it
    executor = check.executor
    try:
        executor.stop_off_stone = False
        late = check.check(gap, jumps, CentroidalADMM())
    finally:
        executor.stop_off_stone = True
    assert not late.success and late.reason != "foot off its stone"
    assert late.duration_s > early.duration_s


def test_a_failed_run_leaves_nothing_behind(check: PhysicsCheck, terrain) -> None:
    # Checks run one after another on one robot and simulator: a run that ends in a fall must not change
    # the next one (the IK once kept the fallen robot's folded legs as the next run's starting posture).
    jumps = _walk(terrain.start, [ROW, ROW])
    fresh = check.check(terrain, jumps, CentroidalADMM())
    gap = dataclasses.replace(terrain, removed=np.array([jumps[3][0]]))
    assert not check.check(gap, jumps, CentroidalADMM()).success
    again = check.check(terrain, jumps, CentroidalADMM())
    assert fresh.success and again.success
    np.testing.assert_allclose(again.base[:, 1:], fresh.base[:, 1:], atol=1e-6)
