"""The jump gait: timing, force bounds, the CoM reference, swing-foot curves and the horizon's problem."""

from __future__ import annotations

import numpy as np
import pytest

from contactplan.controllers.gait import GRAVITY, JumpGait

NOMINAL = np.array([[0.19, 0.147, 0.1], [0.19, -0.147, 0.1], [-0.19, 0.147, 0.1], [-0.19, -0.147, 0.1]])


def footholds_forward(n=4, step=0.1, rise=0.02):
    return np.stack([NOMINAL + [max(s - 1, 0) * step, 0.0, max(s - 1, 0) * rise] for s in range(n)])


@pytest.mark.parametrize(
    ("t", "expected"),
    [
        (0.0, (0, True, 0.0)),
        (0.1, (0, True, 0.5)),
        (0.2, (0, False, 0.0)),
        (0.35, (0, False, 0.5)),
        (0.5, (1, True, 0.0)),
        (3 * 0.05, (0, True, 0.75)),  # 0.15000000000000002
        (0.95, (1, False, 0.25 / 0.3)),
    ],
)
def test_phase_follows_the_stance_and_flight_timing(t, expected):
    s, in_stance, ph = JumpGait().phase(t)
    assert (s, in_stance) == expected[:2]
    assert ph == pytest.approx(expected[2], abs=1e-9)


def test_last_stance_is_held_forever_and_duration():
    gait = JumpGait()
    assert gait.phase(0.6, 2)[:2] == (1, True)
    s, in_stance, ph = gait.phase(12.0, 2)
    assert (s, in_stance) == (1, True) and 0.0 <= ph < 1.0
    assert gait.phase(0.3, 2)[:2] == (0, False)  # the flight into the last stance still happens
    assert gait.duration(5) == pytest.approx(2.5)
    with pytest.raises(ValueError, match="t must"):
        gait.phase(-1.0)


def test_force_bounds_admit_a_periodic_jump_and_the_literal_reading_does_not():
    gait, m = JumpGait(), 2.98
    fmax = gait.force_max(m)
    np.testing.assert_allclose(fmax, np.array([0.15, 0.15, 0.3]) * m * m * GRAVITY)
    needed = m * GRAVITY / gait.stance_fraction  # average total normal force during stance of a periodic jump
    assert 4 * fmax[2] >= needed
    assert 4 * 0.3 * m * GRAVITY < needed  # "newtons per foot" could not lift the robot


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"stance_fraction": 1.0}, "stance_fraction"),
        ({"period": 0.52}, "knot_dt"),
        ({"period": -0.5}, "period"),
        ({"force_bounds": (0.1, 0.1)}, "force_bounds"),
        ({"horizon_stances": 0}, "horizon_stances"),
    ],
)
def test_bad_gait_parameters_name_the_key(kwargs, key):
    with pytest.raises(ValueError, match=key):
        JumpGait(**kwargs)


def test_horizon_problem_follows_the_schedule():
    gait = JumpGait()
    fh = footholds_forward()
    x0 = np.zeros(9)
    x0[:3] = NOMINAL.mean(axis=0) + [0, 0, gait.com_height]
    pb = gait.centroidal_problem(fh, t0=0.0, x0=x0, mass=2.98)
    assert pb.n_knots == 20 and pb.dt == 0.05 and pb.mu == gait.mu
    pattern = np.array([True] * 4 + [False] * 6)
    np.testing.assert_array_equal(pb.contact[:, 0], np.tile(pattern, 2))
    assert np.all(pb.contact == pb.contact[:, :1])  # all feet together
    np.testing.assert_allclose(pb.feet[:4], np.broadcast_to(fh[0], (4, 4, 3)))
    np.testing.assert_allclose(pb.feet[4:10], np.broadcast_to(fh[1], (6, 4, 3)))  # swing: the next stance
    np.testing.assert_allclose(pb.feet[10:14], np.broadcast_to(fh[1], (4, 4, 3)))
    np.testing.assert_allclose(pb.x_ref[:, 6:], 0.0)
    # a horizon that starts mid-plan, knots at 0.05 s
    later = gait.centroidal_problem(fh, t0=0.85, x0=x0, mass=2.98, n_knots=7)
    np.testing.assert_array_equal(later.contact[:, 0], [False, False, False, True, True, True, True])
    np.testing.assert_allclose(later.feet[0], fh[2])
    # the whole plan: every stance and flight, then one held period
    whole = gait.plan_problem(fh, x0=x0, mass=2.98)
    assert whole.n_knots == 40 and np.all(whole.contact[30:])


def test_com_reference_is_continuous_ballistic_in_flight_and_over_the_stances():
    gait = JumpGait()
    fh = footholds_forward()
    t = np.arange(0.0, gait.duration(4), 1e-3)
    c, v = gait.com_reference(fh, t)
    assert np.abs(np.diff(c, axis=0)).max() < 5e-3  # no jumps at 1 ms
    # velocity is the derivative of position (central differences away from the kinks at phase changes)
    fd = (c[2:] - c[:-2]) / 2e-3
    assert np.median(np.abs(fd - v[1:-1])) < 1e-6 and np.abs(fd - v[1:-1]).max() < 0.2
    for s in range(4):
        mid = s * gait.period + 0.5 * gait.stance_time
        ci, _ = gait.com_reference(fh, [mid])
        # the Hermite blend of the stance is off the centre by |Δv| T_s / 8 (v: 0 -> 0.2 m/s at stances 1, 3)
        off = 0.0 if s in (0, 2) else 0.2 * gait.stance_time / 8
        np.testing.assert_allclose(ci[0, :2], fh[s, :, :2].mean(axis=0), atol=off + 1e-12)
        start, _ = gait.com_reference(fh, [s * gait.period])
        assert start[0, 2] == pytest.approx(fh[s, :, 2].mean() + gait.com_height)
    # ballistic flight: z'' = −g, xy'' = 0
    tf = 1 * gait.period + gait.stance_time + np.linspace(0.02, 0.28, 30)
    cf, vf = gait.com_reference(fh, tf)
    np.testing.assert_allclose(np.diff(vf[:, 2]) / np.diff(tf), -GRAVITY, rtol=1e-9)
    np.testing.assert_allclose(np.diff(vf[:, :2], axis=0), 0.0, atol=1e-12)
    # at rest at the start and after the last stance
    _, v_end = gait.com_reference(fh, [0.0, 3.0, 10.0])
    np.testing.assert_allclose(v_end, 0.0, atol=1e-12)


def test_swing_curve_endpoints_apex_and_derivatives():
    gait = JumpGait()
    p0, p1 = np.array([0.1, 0.2, 0.1]), np.array([0.3, 0.1, 0.13])
    for s, target in ((0.0, p0), (1.0, p1)):
        pos, vel, acc = gait.swing_foot(p0, p1, s)
        np.testing.assert_allclose(pos, target, atol=1e-15)
        np.testing.assert_allclose(vel, 0.0, atol=1e-15)
        np.testing.assert_allclose(acc, 0.0, atol=1e-12)
    s = np.linspace(0.0, 1.0, 2001)
    pos, vel, acc = gait.swing_foot(np.broadcast_to(p0, (2001, 3)), np.broadcast_to(p1, (2001, 3)), s)
    assert pos[:, 2].max() == pytest.approx(0.13 + gait.swing_height)
    assert pos[1000, 2] == pytest.approx(0.13 + gait.swing_height)
    np.testing.assert_allclose(np.gradient(pos, s, axis=0)[1:-1], vel[1:-1], atol=2e-3)
    np.testing.assert_allclose(np.gradient(vel, s, axis=0)[2:-2], acc[2:-2], atol=2e-2)
    assert np.all(pos[:, 2] >= min(p0[2], p1[2]) - 1e-12)


def test_foot_targets_stand_on_the_stones_and_swing_between_them():
    gait = JumpGait()
    fh = footholds_forward()
    pos, vel, acc, contact = gait.foot_targets(fh, 0.1)
    assert contact.all() and np.allclose(pos, fh[0]) and not vel.any() and not acc.any()
    t = 0.5 + gait.stance_time + 0.1
    pos, vel, acc, contact = gait.foot_targets(fh, t)
    assert not contact.any()
    h = 1e-5
    p_plus, p_minus = gait.foot_targets(fh, t + h)[0], gait.foot_targets(fh, t - h)[0]
    np.testing.assert_allclose((p_plus - p_minus) / (2 * h), vel, atol=1e-4)
    assert np.all(pos[:, 2] > np.maximum(fh[1, :, 2], fh[2, :, 2]))
    # landing: the swing ends on the next stone
    end = gait.foot_targets(fh, 1.0 - 1e-12)[0]
    np.testing.assert_allclose(end, fh[2], atol=1e-6)
    pos, _, _, contact = gait.foot_targets(fh, 100.0)
    assert contact.all() and np.allclose(pos, fh[-1])


def test_foot_trajectory_is_foot_targets_at_every_time():
    gait = JumpGait()
    fh = footholds_forward()
    times = np.arange(0.0, gait.duration(len(fh)) + 0.3, 0.001)
    pos, vel, acc, contact = gait.foot_trajectory(fh, times)
    assert pos.shape == (len(times), 4, 3) and contact.shape == (len(times), 4)
    for i in range(0, len(times), 7):
        p, v, a, c = gait.foot_targets(fh, times[i])
        np.testing.assert_allclose(pos[i], p, atol=1e-12)
        np.testing.assert_allclose(vel[i], v, atol=1e-9)
        np.testing.assert_allclose(acc[i], a, atol=1e-7)
        assert (contact[i] == c).all()
    assert contact.any() and not contact.all()
