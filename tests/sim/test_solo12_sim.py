"""Solo12 in PyBullet and MuJoCo: state conventions, foot kinematics, contacts and standing under control."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from component_options import composed_option

import contactplan.simulators.mujoco_sim  # noqa: F401  (registers "mujoco")
import contactplan.simulators.pybullet_sim  # noqa: F401  (registers "pybullet")
from contactplan.controllers.whole_body import WholeBodyController
from contactplan.registry import SIMULATORS
from contactplan.robots.solo12 import Solo12
from contactplan.simulators.base import Simulator

pytestmark = pytest.mark.sim

CONF = Path(__file__).resolve().parents[2] / "conf" / "simulator"
BACKENDS = ["pybullet", "mujoco"]
# The nominal stance of SPEC.md: four 10 cm stones of radius 4.4 cm at (+-0.19, +-0.147) m.
STONES = np.array([[0.19, 0.147, 0.1], [0.19, -0.147, 0.1], [-0.19, 0.147, 0.1], [-0.19, -0.147, 0.1]])
RADIUS = 0.044


@pytest.fixture(scope="module")
def robot() -> Solo12:
    return Solo12()


def _build(name: str) -> Simulator:

    return SIMULATORS.build(composed_option("simulator", name))


@pytest.fixture(params=BACKENDS)
def sim(request: pytest.FixtureRequest, robot: Solo12) -> Simulator:
    simulator = _build(request.param)
    simulator.load(robot, stones=STONES, heights=STONES[:, 2], radius=RADIUS, removed=[])
    yield simulator
    simulator.close()


def _on_stones(robot: Solo12) -> np.ndarray:
    q = robot.standing_configuration(ground_z=0.1)
    q[7:] = robot.inverse_kinematics(q[:7], STONES, q0=robot.q_standing[7:])
    return q


def test_simulators_follow_the_protocol(sim: Simulator) -> None:
    assert isinstance(sim, Simulator)
    assert sim.dt == pytest.approx(1e-3)


def test_state_round_trip_and_foot_positions(sim: Simulator, robot: Solo12) -> None:
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = robot.standing_configuration(ground_z=0.6)  # in the air: nothing resolves contacts
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] += rng.uniform(-0.5, 0.5, 12)
        v = rng.normal(size=18)
        sim.reset(q, v)
        q_sim, v_sim = sim.state()
        if np.dot(q_sim[3:7], q[3:7]) < 0:  # q and -q are the same orientation
            q_sim[3:7] *= -1
        np.testing.assert_allclose(q_sim, q, atol=1e-6)
        np.testing.assert_allclose(v_sim, v, atol=1e-6)
        centres = robot.foot_positions(q) + [0.0, 0.0, robot.foot_radius]
        np.testing.assert_allclose(sim.link_positions(robot.FOOT_LINKS), centres, atol=1e-6)
        assert sim.time == 0.0


def test_velocity_convention_by_integration(sim: Simulator, robot: Solo12) -> None:
    """A base spinning about its own x axis while moving along its own y axis, in free fall, 20 ms."""
    import pinocchio as pin

    q = robot.standing_configuration(ground_z=0.6)
    half = np.deg2rad(30) / 2
    q[3:7] = [0.0, 0.0, np.sin(half), np.cos(half)]  # yawed 30 deg: base and world axes differ
    v = np.zeros(18)
    v[1], v[3] = 0.5, 2.0  # base-frame y velocity, base-frame x angular velocity
    sim.reset(q, v)
    for _ in range(20):
        sim.step(np.zeros(12))
    q_sim, _ = sim.state()
    expected = pin.integrate(robot.model, q, v * 0.02)
    np.testing.assert_allclose(q_sim[:2], expected[:2], atol=2e-3)  # x, y: no gravity effect
    rot_sim = pin.Quaternion(q_sim[6], *q_sim[3:6]).matrix()
    rot_exp = pin.Quaternion(expected[6], *expected[3:6]).matrix()
    assert np.linalg.norm(pin.log3(rot_sim.T @ rot_exp)) < 0.01


def test_contacts_name_the_stones_and_the_floor(robot: Solo12) -> None:
    for name in BACKENDS:
        sim = _build(name)
        # Two stones removed: the hind feet stand on the floor (the robot pitched, its base level by IK).
        sim.load(robot, stones=STONES, heights=STONES[:, 2], radius=RADIUS, removed=[2, 3])
        feet = STONES.copy()
        feet[2:, 2] = 0.0
        q = robot.standing_configuration(ground_z=0.05)
        q[7:] = robot.inverse_kinematics(q[:7], feet, q0=robot.q_standing[7:])
        sim.reset(q, np.zeros(18))
        for _ in range(5):
            sim.step(np.zeros(12))
        contacts = sim.contacts()
        by_foot = {c.foot: c for c in contacts}
        assert set(by_foot) == {0, 1, 2, 3}, name
        assert (by_foot[0].body, by_foot[0].stone, by_foot[1].stone) == ("stone", 0, 1), name
        assert (by_foot[2].body, by_foot[2].stone, by_foot[3].body) == ("floor", None, "floor"), name
        assert by_foot[3].link == "HR_FOOT"
        np.testing.assert_allclose(by_foot[3].position[:2], feet[3, :2], atol=0.01)
        assert all(c.normal_force >= 0 for c in contacts)
        sim.close()


def _feet_on_the_floor(sim: Simulator, robot: Solo12) -> set[int]:
    """Feet on the floor after 5 unactuated steps from standing on the four stones (their tops at
    z = 0.1 m, or the floor where a stone is out of the scene)."""
    sim.reset(_on_stones(robot), np.zeros(18))
    for _ in range(5):
        sim.step(np.zeros(12))
    return {c.foot for c in sim.contacts() if c.body == "floor"}


@pytest.mark.parametrize("name", BACKENDS)
def test_a_second_load_replaces_the_stones(robot: Solo12, name: str) -> None:
    sim = _build(name)
    sim.load(robot, stones=STONES, heights=STONES[:, 2], radius=RADIUS, removed=[])
    sim.step(np.zeros(12))
    sim.load(robot, stones=STONES, heights=STONES[:, 2], radius=RADIUS, removed=[2, 3])
    assert sim.time == 0.0
    q, _ = sim.state()
    np.testing.assert_allclose(q, robot.standing_configuration(), atol=1e-6)
    # the hind stones are gone: the hind feet, 10 cm above the floor, come down to it
    sim.reset(_on_stones(robot), np.zeros(18))
    for _ in range(200):
        sim.step(np.zeros(12))
    assert {2, 3} <= {c.foot for c in sim.contacts() if c.body == "floor"}
    sim.load(robot, stones=STONES, heights=STONES[:, 2], radius=RADIUS, removed=[])
    assert _feet_on_the_floor(sim, robot) == set()
    sim.close()


@pytest.mark.parametrize("name", BACKENDS)
def test_non_foot_contact_is_the_first_contact_of_another_link(robot: Solo12, name: str) -> None:
    sim = _build(name)
    sim.load(robot, stones=STONES, heights=STONES[:, 2], radius=RADIUS, removed=[0, 1, 2, 3])
    sim.reset(robot.standing_configuration(), np.zeros(18))
    sim.step(np.zeros(12))
    assert {c.foot for c in sim.contacts()} == {0, 1, 2, 3}
    assert sim.non_foot_contact() is None  # standing: only the feet touch the floor
    for _ in range(600):  # without torques Solo12 collapses onto its knees and base
        sim.step(np.zeros(12))
    others = [c for c in sim.contacts() if c.foot is None]
    strike = sim.non_foot_contact()
    assert others and strike is not None
    assert (strike.link, strike.body) == (others[0].link, others[0].body)
    np.testing.assert_allclose(strike.position, others[0].position)
    sim.close()


@pytest.mark.parametrize("name", BACKENDS)
def test_a_link_lifted_off_the_floor_is_no_contact(robot: Solo12, name: str) -> None:
    """Collapsed onto its knees, then lifted 3 mm at rest: no link touches (PyBullet keeps the manifold's
    points, at a positive distance and no force; they are no contact), and lowered back it touches."""
    sim = _build(name)
    sim.load(robot, stones=STONES, heights=STONES[:, 2], radius=RADIUS, removed=[0, 1, 2, 3])
    sim.reset(robot.standing_configuration(), np.zeros(18))
    for _ in range(600):
        sim.step(np.zeros(12))
    q, _ = sim.state()
    assert sim.non_foot_contact() is not None
    lifted = q.copy()
    lifted[2] += 0.003
    sim.reset(lifted, np.zeros(18))
    sim.step(np.zeros(12))
    assert sim.non_foot_contact() is None and sim.contacts() == []
    sim.reset(q, np.zeros(18))
    sim.step(np.zeros(12))
    assert sim.non_foot_contact() is not None
    sim.close()


def _stand(sim: Simulator, robot: Solo12, steps: int, controller: WholeBodyController | None) -> dict:
    q0 = _on_stones(robot)
    sim.reset(q0, np.zeros(18))
    if controller is not None:
        controller.reset(q0)
    com0 = robot.com(q0)
    forces = np.tile([0.0, 0.0, robot.mass * 9.81 / 4], (4, 1))
    heights, non_foot, stones_touched = [], 0, set()
    for i in range(steps):
        q, v = sim.state()
        tau = np.zeros(12)
        if controller is not None:
            tau = controller.torques(q, v, com=com0, feet=STONES, contact=np.ones(4, bool), forces=forces)
        sim.step(tau)
        if i % 50 == 0:
            heights.append(q[2] - q0[2])
            contacts = sim.contacts()
            non_foot += sum(c.foot is None for c in contacts)
            stones_touched |= {(c.foot, c.stone) for c in contacts}
    return {"dz": np.array(heights), "non_foot": non_foot, "stones": stones_touched, "q": sim.state()[0]}


def test_solo12_stands_on_four_stones_for_two_seconds(sim: Simulator, robot: Solo12) -> None:
    wbc = WholeBodyController(robot=robot)
    out = _stand(sim, robot, 2000, wbc)
    assert sim.time == pytest.approx(2.0)
    assert np.abs(out["dz"]).max() < 0.02
    assert out["non_foot"] == 0
    assert out["stones"] == {(0, 0), (1, 1), (2, 2), (3, 3)}
    assert wbc.peak_torque < robot.torque_limit
    np.testing.assert_allclose(robot.foot_positions(out["q"]), STONES, atol=0.01)


def test_without_torques_solo12_collapses(sim: Simulator, robot: Solo12) -> None:
    """The standing test can fail: with zero torques the base drops by more than 2 cm within 0.5 s."""
    out = _stand(sim, robot, 500, None)
    assert out["dz"].min() < -0.02


def test_step_clips_torques_and_validates(sim: Simulator, robot: Solo12) -> None:
    sim.reset(robot.standing_configuration(ground_z=0.6), np.zeros(18))
    tau = np.zeros(12)
    tau[2] = 1e3  # FL knee: clipped to 10 N.m
    for _ in range(10):
        sim.step(tau)
    knee_speed = sim.state()[1][8]
    # 10 N.m on the ~5e-4 kg m^2 lower leg for 10 ms: ~200 rad/s; 1000 N.m would give ~100 times more.
    assert 50.0 < knee_speed < 600.0
    with pytest.raises(ValueError, match="tau"):
        sim.step(np.zeros(11))
    with pytest.raises(ValueError, match="q"):
        sim.reset(np.zeros(18), np.zeros(18))


def test_render_gives_an_rgb_image_or_none(sim: Simulator, robot: Solo12) -> None:
    sim.reset(_on_stones(robot), np.zeros(18))
    image = sim.render(
        width=64, height=48, target=np.array([0.0, 0.0, 0.2]), distance=1.0, yaw=30.0, pitch=-30.0
    )
    if image is not None:
        assert image.shape == (48, 64, 3) and image.dtype == np.uint8
        assert image.std() > 1.0  # not a blank frame
        # the stones show (PyBullet gives them their visual shapes at the first image)
        sim.remove_stones([0, 1, 2, 3])
        bare = sim.render(
            width=64, height=48, target=np.array([0.0, 0.0, 0.2]), distance=1.0, yaw=30.0, pitch=-30.0
        )
        assert np.abs(bare.astype(float) - image).max() > 50


def test_a_removed_stone_leaves_the_scene_while_it_runs(sim: Simulator, robot: Solo12) -> None:
    """The whole-body controller holds Solo12 on four stones; at 0.2 s stone 3 (under HR) vanishes: the
    HR foot falls below the stone's top, no contact names stone 3 again, the other stones still carry
    their feet, and the time and state go on (no reset)."""
    wbc = WholeBodyController(robot=robot)
    q0 = _on_stones(robot)
    sim.reset(q0, np.zeros(18))
    wbc.reset(q0)
    forces = np.tile([0.0, 0.0, robot.mass * 9.81 / 4], (4, 1))
    touched_after = set()
    for i in range(400):
        if i == 200:
            sim.remove_stones([3])
            sim.remove_stones([3])  # already out: ignored
            assert sim.time == pytest.approx(0.2)
        q, v = sim.state()
        sim.step(wbc.torques(q, v, com=robot.com(q0), feet=STONES, contact=np.ones(4, bool), forces=forces))
        if i > 200:
            touched_after |= {(c.foot, c.stone) for c in sim.contacts() if c.body == "stone"}
    feet = robot.foot_positions(sim.state()[0])
    assert feet[3, 2] < STONES[3, 2] - 0.02
    assert all(stone != 3 for _, stone in touched_after)
    assert {(0, 0), (1, 1)} <= touched_after
    with pytest.raises(ValueError, match="stones must hold stone indices"):
        sim.remove_stones([4])


def test_two_pybullet_simulators_coexist(robot: Solo12) -> None:
    a, b = _build("pybullet"), _build("pybullet")
    for sim in (a, b):
        sim.load(robot, stones=STONES, heights=STONES[:, 2], radius=RADIUS, removed=[])
    high, higher = robot.standing_configuration(ground_z=0.6), robot.standing_configuration(ground_z=1.0)
    a.reset(high, np.zeros(18))
    b.reset(higher, np.zeros(18))
    for i in range(100):
        a.step(np.zeros(12))
        if i % 2:
            b.step(np.zeros(12))
    # Each client falls freely for its own time: 0.1 s and 0.05 s.
    assert a.state()[0][2] - high[2] == pytest.approx(-0.5 * 9.81 * 0.1**2, abs=1e-3)
    assert b.state()[0][2] - higher[2] == pytest.approx(-0.5 * 9.81 * 0.05**2, abs=1e-3)
    assert (a.time, b.time) == pytest.approx((0.1, 0.05))
    a.close()
    b.close()


@pytest.mark.parametrize(
    ("name", "kwargs", "key"),
    [
        ("pybullet", {"dt": 0.0}, "dt"),
        ("pybullet", {"friction": -0.1}, "friction"),
        ("mujoco", {"solref": [0.001, 1.0]}, "solref"),
        ("mujoco", {"integrator": "leapfrog"}, "integrator"),
    ],
)
def test_bad_simulator_options_name_the_key(name: str, kwargs: dict, key: str) -> None:
    with pytest.raises(ValueError, match=key):
        SIMULATORS.get(name)(**kwargs)


def test_bad_scene_names_the_parameter(robot: Solo12) -> None:
    sim = _build("mujoco")
    with pytest.raises(ValueError, match="heights"):
        sim.load(robot, stones=STONES, heights=np.ones(3), radius=RADIUS, removed=[])
    with pytest.raises(ValueError, match="removed"):
        sim.load(robot, stones=STONES, heights=STONES[:, 2], radius=RADIUS, removed=[7])
