"""Sideways and diagonal jumps land level in PyBullet and MuJoCo: the flight's angular momentum is planned."""

from __future__ import annotations

import numpy as np
import pytest
from component_options import composed_option

import contactplan.checkers.physics  # noqa: F401  (registers "physics")
import contactplan.simulators.mujoco_sim  # noqa: F401  (registers "mujoco")
import contactplan.simulators.pybullet_sim  # noqa: F401  (registers "pybullet")
from contactplan.checkers.physics import PhysicsCheck
from contactplan.problems.stepping_stones.terrain import generate_terrain
from contactplan.registry import CHECKERS, SIMULATORS
from contactplan.robots.solo12 import Solo12
from contactplan.solvers.centroidal_admm import CentroidalADMM

pytestmark = pytest.mark.sim

ROW = 9  # stone id step of one grid row (+x, 0.19 m); +1 is one column (+y, 0.147 m)
PLANS = {
    "sideways": [1, 1],  # two jumps to the left
    "sideways_right": [-1, -1],
    "diagonal": [ROW + 1, ROW + 1],
    "zigzag": [ROW + 1, ROW - 1],  # forward-left, then forward-right
}


@pytest.fixture(scope="module")
def robot() -> Solo12:
    return Solo12()


@pytest.fixture(scope="module")
def terrain():
    return generate_terrain(rng=np.random.default_rng(0), n_removed=0)


@pytest.fixture(scope="module", params=["pybullet", "mujoco"])
def check(request: pytest.FixtureRequest, robot: Solo12) -> PhysicsCheck:
    simulator = SIMULATORS.build(composed_option("simulator", request.param))
    yield CHECKERS.build(composed_option("checker", "physics"), robot=robot, simulator=simulator)
    simulator.close()


def _jumps(start, steps):
    jumps = [tuple(start)] * 2
    for step in steps:
        jumps.append(tuple(i + step for i in jumps[-1]))
    return jumps


def _tilt(quat: np.ndarray) -> np.ndarray:
    """Angle (rad) between the base's z axis and the world's, of (N, 4) quaternions (x, y, z, w)."""
    x, y = quat[:, 0], quat[:, 1]
    return np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0))


def _landing_tilts(check: PhysicsCheck, result) -> np.ndarray:
    """Base tilt at each touch-down (the 50 Hz samples at s * period, s >= 1)."""
    t = result.base[:, 0]
    n = round(result.duration_s / check.gait.period)
    at = [int(np.argmin(np.abs(t - s * check.gait.period))) for s in range(1, min(n, 4))]
    return _tilt(result.base[at, 4:8])


@pytest.mark.parametrize("name", list(PLANS))
def test_sideways_and_diagonal_jumps_land_level(check: PhysicsCheck, terrain, name: str) -> None:
    jumps = _jumps(terrain.start, PLANS[name])
    result = check.check(terrain, jumps, CentroidalADMM())
    assert result.success, f"{result.reason}: {result.detail}"
    tilts = _landing_tilts(check, result)
    assert len(tilts) == 3
    # The flights with zero momentum landed 0.27-0.31 rad rolled (see the next test): now a few degrees
    # (at most 0.087 rad with the MPC's CoM-tracking weights (3e3, 3e3, 3e4), 0.068 with (1e3, 1e3, 1e4)).
    assert tilts.max() < 0.1, tilts
    assert _tilt(result.base[:, 4:8]).max() < 0.2


def test_without_the_planned_momentum_the_base_lands_rolled(check: PhysicsCheck, terrain) -> None:
    executor = check.executor
    try:
        executor.flight_momentum = False
        result = check.check(terrain, _jumps(terrain.start, PLANS["sideways"]), CentroidalADMM())
    finally:
        executor.flight_momentum = True
    assert _landing_tilts(check, result)[1:].min() > 0.2  # the two sideways flights
