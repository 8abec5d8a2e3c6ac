"""The physics success test sees every simulator step: a shin strike or a low foot between checks fails."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from contactplan.controllers.gait import JumpGait
from contactplan.controllers.locomotion import JumpMPCExecutor
from contactplan.controllers.whole_body import WholeBodyController
from contactplan.problems.stepping_stones.terrain import generate_terrain
from contactplan.robots.solo12 import Solo12
from contactplan.simulators.base import Contact
from contactplan.simulators.mujoco_sim import MuJoCoSimulator
from contactplan.simulators.pybullet_sim import PyBulletSimulator

pytestmark = pytest.mark.sim

BACKENDS = {"pybullet": PyBulletSimulator, "mujoco": MuJoCoSimulator}
CHECK_PERIOD = 0.025  # s, 25 simulator steps: the checks of the goal stones fall on steps 0, 25, 50, ...
BETWEEN = 13  # a step count after which no check of the old test looked


class _Injecting:
    """A real simulator, except after ``at`` steps since the last reset: there ``contacts()`` adds a shin
    on stone ``stone`` (``shin=True``) or ``state()`` reports the base ``drop`` m lower (its feet with it)."""

    def __init__(self, sim: Any, *, at: int, stone: int, shin: bool = False, drop: float = 0.0) -> None:
        self._sim, self.at, self.stone, self.shin, self.drop = sim, at, stone, shin, drop
        self.steps = 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self._sim, name)

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        self._sim.reset(q, v)
        self.steps = 0

    def step(self, tau: np.ndarray) -> None:
        self._sim.step(tau)
        self.steps += 1

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        q, v = self._sim.state()
        if self.drop and self.steps == self.at:
            q = q.copy()
            q[2] -= self.drop
        return q, v

    def contacts(self) -> list[Contact]:
        out = list(self._sim.contacts())
        if self.shin and self.steps == self.at:
            out.append(Contact("FL_LOWER_LEG", None, "stone", self.stone, np.zeros(3), 1.0))
        return out

    def non_foot_contact(self) -> Contact | None:
        return next((c for c in self.contacts() if c.foot is None), None)


@pytest.fixture(scope="module")
def robot() -> Solo12:
    return Solo12()


@pytest.fixture(scope="module")
def terrain():
    return generate_terrain(rng=np.random.default_rng(0), n_removed=0)


def _executor(robot: Solo12, sim: Any) -> JumpMPCExecutor:
    return JumpMPCExecutor(
        robot=robot,
        simulator=sim,
        controller=WholeBodyController(robot=robot, swing_world=True),
        gait=JumpGait(),
        check_period=CHECK_PERIOD,
    )


@pytest.fixture(params=list(BACKENDS))
def backend(request: pytest.FixtureRequest):
    sim = BACKENDS[request.param]()
    yield sim
    sim.close()


def _run(robot: Solo12, terrain, sim: Any):
    from contactplan.solvers.centroidal_admm import CentroidalADMM

    executor = _executor(robot, sim)
    assert executor.check_steps == 25 and BETWEEN % executor.check_steps  # really between two checks
    return executor.run(terrain, [tuple(terrain.start)] * 3, CentroidalADMM())


def test_a_shin_strike_between_two_checks_fails(backend: Any, robot: Solo12, terrain) -> None:
    stone = int(terrain.start[0])
    result = _run(robot, terrain, _Injecting(backend, at=BETWEEN, stone=stone, shin=True))
    assert not result.success
    assert result.reason == "non-foot contact"
    # Seen at the step it happened (the contacts after step 13 are those of the state at t = 12 ms).
    assert result.duration_s == pytest.approx(BETWEEN * backend.dt)
    assert "FL_LOWER_LEG" in result.detail and f"stone {stone}" in result.detail
    assert "t = 0.012 s" in result.detail
    assert result.failed_stance == 0  # in the first stance


def test_a_foot_below_the_stones_between_two_checks_fails(backend: Any, robot: Solo12, terrain) -> None:
    # 0.1 m lower, the feet stand at the floor (under h/3 of the 0.1 m stones); the base stays above the
    # height of a fall, so that the feet are what the test sees.
    result = _run(robot, terrain, _Injecting(backend, at=BETWEEN, stone=0, drop=0.1))
    assert not result.success
    assert result.reason == "foot below stones", result.detail
    assert result.duration_s == pytest.approx((BETWEEN + 1) * backend.dt)
    assert "t = 0.013 s" in result.detail


def test_the_base_must_end_where_the_plan_format_wants_it(
    backend: Any, robot: Solo12, terrain, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Standing on the start stones succeeds (test_jump); with the plan format's tolerance on the final base
    # position (0.1 m) shrunk to 0 (the base stands microns from the stones' centre), the same run times
    # out and says where the base stood.
    import contactplan.controllers.locomotion as locomotion

    monkeypatch.setattr(locomotion, "GOAL_XY_TOL_M", 0.0)
    result = _run(robot, terrain, backend)
    assert not result.success and result.reason == "timeout" and result.failed_stance is None
    assert result.detail.startswith("feet on the goal stones, the base ") and "(> 0.0 m)" in result.detail
