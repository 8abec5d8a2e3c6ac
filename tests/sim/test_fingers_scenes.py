"""Two FingerPro fingers and a cube in PyBullet and MuJoCo: the scene, the eq. 3 impedance law, a scripted
push, and a make/break motion that keeps clear of the cube."""

from __future__ import annotations

import numpy as np
import pytest
from component_options import composed_option

import contactplan.simulators.mujoco_fingers  # noqa: F401  (registers "mujoco_fingers")
import contactplan.simulators.pybullet_fingers  # noqa: F401  (registers "pybullet_fingers")
from contactplan.config import ConfigError
from contactplan.controllers.cube_execution import ExecutionConfig, FreeMotion, PlanExecutor, SuccessConfig
from contactplan.controllers.impedance import ImpedanceController
from contactplan.registry import SIMULATORS
from contactplan.robots.two_fingers import TIP_FRAME, TIP_RADIUS, TwoFingerPlatform
from contactplan.simulators.finger_scene import CubeScene, FingerSimulator

pytestmark = pytest.mark.sim

BACKENDS = ["pybullet_fingers", "mujoco_fingers"]
REST = np.array([0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 1.0])  # the cube resting at the origin


@pytest.fixture(scope="module")
def robot() -> TwoFingerPlatform:
    return TwoFingerPlatform()


@pytest.fixture(scope="module", params=BACKENDS)
def sim(request: pytest.FixtureRequest, robot: TwoFingerPlatform) -> FingerSimulator:
    simulator = SIMULATORS.build(composed_option("simulator", request.param))
    simulator.load(robot, CubeScene())
    yield simulator
    simulator.close()


def _home(robot: TwoFingerPlatform) -> np.ndarray:
    return PlanExecutor(
        robot, ImpedanceController(robot=robot), ExecutionConfig(), SuccessConfig()
    ).home_posture()


def test_impedance_law_matches_a_hand_computed_case(robot: TwoFingerPlatform) -> None:
    import pinocchio as pin

    ctrl = ImpedanceController(
        robot=robot, stiffness=[100.0, 200.0, 300.0], damping=[2.0, 4.0, 6.0], gravity_compensation=False
    )
    q = np.array([[0.1, 0.9, -1.7], [-0.2, 0.8, -1.5]])
    dq = np.array([[0.5, 0.0, 0.0], [0.0, 0.0, 0.0]])
    tips = np.array([robot.tip_position(i, q[i]) for i in range(2)])
    r_c = tips + np.array([[0.01, 0.0, 0.0], [0.0, -0.02, 0.01]])
    rdot_c = np.zeros((2, 3))
    f_c = np.array([[0.0, 0.0, 1.0], [0.5, 0.0, 0.0]])
    tau = ctrl.torques(q, dq, r_c, rdot_c, f_c)
    for i in range(2):
        model = robot.models[i]
        data = model.createData()
        J = pin.computeFrameJacobian(
            model, data, q[i], model.getFrameId(TIP_FRAME), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )[:3]
        # by hand: K (r_c - r) = [1, 0, 0] and [0, -4, 3] N; D (0 - J dq); plus f_c
        spring = [np.array([1.0, 0.0, 0.0]), np.array([0.0, -4.0, 3.0])][i]
        force = spring - np.diag([2.0, 4.0, 6.0]) @ (J @ dq[i]) + f_c[i]
        np.testing.assert_allclose(tau[i], J.T @ force, atol=1e-9)
    # gravity compensation adds pinocchio's generalized gravity
    with_g = ImpedanceController(robot=robot, stiffness=[100.0, 200.0, 300.0], damping=[2.0, 4.0, 6.0])
    g = np.array([pin.computeGeneralizedGravity(m, m.createData(), q[i]) for i, m in enumerate(robot.models)])
    np.testing.assert_allclose(with_g.torques(q, dq, r_c, rdot_c, f_c) - tau, g, atol=1e-9)


def test_impedance_refuses_bad_gains_and_shapes(robot: TwoFingerPlatform) -> None:
    with pytest.raises(ConfigError, match="stiffness"):
        ImpedanceController(robot=robot, stiffness=[100.0, -1.0, 100.0])
    ctrl = ImpedanceController(robot=robot)
    with pytest.raises(ValueError, match="r_c"):
        ctrl.torques(np.zeros((2, 3)), np.zeros((2, 3)), np.zeros(3), np.zeros((2, 3)), np.zeros((2, 3)))


def test_scene_places_the_fingers_as_the_planner_does_and_holds_them(
    sim: FingerSimulator, robot: TwoFingerPlatform
) -> None:
    q = _home(robot)
    sim.reset(q, REST)
    ctrl = ImpedanceController(robot=robot)
    tips = np.array([robot.tip_position(i, q[i]) for i in range(2)])
    for _ in range(300):
        st = sim.state()
        sim.step(ctrl.torques(st.q, st.dq, tips, np.zeros((2, 3)), np.zeros((2, 3))))
    st = sim.state()
    held = np.array([robot.tip_position(i, st.q[i]) for i in range(2)])
    assert np.abs(held - tips).max() < 2e-3  # gravity compensated and the impedance holds the home point
    np.testing.assert_allclose(st.object_pose, REST, atol=2e-3)
    kinds = {(c.finger, c.other) for c in sim.contacts()}
    assert kinds == {(None, "ground")}  # the cube on the ground; no finger touches anything


def _push(sim: FingerSimulator, robot: TwoFingerPlatform, *, duration: float, distance: float) -> np.ndarray:
    """Finger 0's tip on the +y face pushes the cube along -y by ``distance`` over ``duration``."""
    ctrl = ImpedanceController(robot=robot)
    sim.reset(_home(robot), REST)
    contact = REST[:3] + np.array([0.0, 0.05 + TIP_RADIUS, 0.0])
    outside = contact + np.array([0.0, 0.03, 0.0])
    start = robot.tip_position(0, sim.state().q[0])
    park = robot.tip_position(1, sim.state().q[1])
    n_approach, n_push = 800, int(duration / sim.dt)
    for k in range(n_approach + n_push + 300):
        if k < n_approach // 2:
            s = k / (n_approach // 2)
            target, f = start + (3 * s**2 - 2 * s**3) * (outside - start), np.zeros(3)
        elif k < n_approach:
            s = (k - n_approach // 2) / (n_approach // 2)
            target, f = outside + (3 * s**2 - 2 * s**3) * (contact - outside), np.zeros(3)
        else:
            s = min((k - n_approach) / n_push, 1.0)
            target = contact + np.array([0.0, -distance * (3 * s**2 - 2 * s**3), 0.0])
            f = np.array([0.0, -1.0, 0.0])
        st = sim.state()
        r_c = np.array([target, park])
        f_c = np.array([f, np.zeros(3)])
        sim.step(ctrl.torques(st.q, st.dq, r_c, np.zeros((2, 3)), f_c))
    return sim.state().object_pose


def test_a_scripted_push_moves_the_cube_the_planned_way(
    sim: FingerSimulator, robot: TwoFingerPlatform
) -> None:
    pose = _push(sim, robot, duration=1.0, distance=0.04)
    dy = pose[1] - REST[1]
    assert -0.05 < dy < -0.02, f"the cube moved {dy * 100:.1f} cm along y, the push asked for -4 cm"
    assert abs(pose[0] - REST[0]) < 0.01 and abs(pose[2] - REST[2]) < 0.002  # still on the ground
    yaw = 2 * np.degrees(np.arcsin(np.clip(abs(pose[5]), 0.0, 1.0)))
    assert yaw < 10.0


def test_a_finger_goes_from_one_surface_to_another_without_touching_the_cube(
    sim: FingerSimulator, robot: TwoFingerPlatform
) -> None:
    cfg = ExecutionConfig()
    half = np.full(3, 0.05)
    side = np.array([0.0, 0.05 + TIP_RADIUS, 0.0])  # finger 0's tip on the +y face (object frame)
    top = np.array([0.0, 0.02, 0.05 + TIP_RADIUS])  # then on the top face
    q0, err = robot.inverse_kinematics(0, REST[:3] + side)
    assert err < 1e-3
    q = _home(robot)
    q[0] = q0
    sim.reset(q, REST)
    motion = FreeMotion(side, np.array([0.0, 1.0, 0.0]), top, np.array([0.0, 0.0, 1.0]), 0.0, 0.8, half, cfg)
    ctrl = ImpedanceController(robot=robot)
    park = robot.tip_position(1, q[1])
    touched = []
    for k in range(1100):
        t = k * sim.dt
        p, dp = motion.position(t), (motion.position(t + 1e-3) - motion.position(t - 1e-3)) / 2e-3
        st = sim.state()
        r_c = np.array([REST[:3] + p, park])
        rdot_c = np.array([dp, np.zeros(3)])
        sim.step(ctrl.torques(st.q, st.dq, r_c, rdot_c, np.zeros((2, 3))))
        if 0.05 < t < 0.75:
            touched += [(round(t, 3), c.link) for c in sim.contacts() if c.finger is not None]
    assert not touched, f"finger links touched something during the motion: {touched[:5]}"
    tip = robot.tip_position(0, sim.state().q[0])
    assert np.linalg.norm(tip - (REST[:3] + top)) < 5e-3  # it arrived on the top face
    np.testing.assert_allclose(sim.state().object_pose, REST, atol=2e-3)  # and left the cube where it was


def test_a_link_clear_of_the_cube_is_no_contact(sim: FingerSimulator, robot: TwoFingerPlatform) -> None:
    """The cube raised under finger 0's lower link, 6 cm up from the tip (the tip outside the cube): the
    first height where the link pushes on it is the touch; 2 mm below that nothing touches (PyBullet also
    reports a mesh's points a few mm apart, with no force: they are no contact)."""
    q = _home(robot)
    tip = robot.tip_position(0, q[0])
    points = robot.link_points(0, q[0])
    point = points[np.argmin(np.abs(np.linalg.norm(points - tip, axis=1) - 0.06))]
    centre = point[:2] + np.sign(point[:2] - tip[:2]) * 0.045  # the point 5 mm inside the cube's corner

    def finger_contacts(top: float) -> list:
        sim.reset(q, np.array([*centre, top - 0.05, 0.0, 0.0, 0.0, 1.0]))
        sim.step(np.zeros((2, 3)))
        return [c for c in sim.contacts() if c.finger is not None]

    tops = point[2] - 0.03 + 2.5e-4 * np.arange(120)
    touch = next(top for top in tops if any(np.linalg.norm(c.force) > 0 for c in finger_contacts(top)))
    assert {(c.finger, c.link) for c in finger_contacts(touch)} == {(0, "finger_lower_link")}
    assert finger_contacts(touch - 0.002) == []
