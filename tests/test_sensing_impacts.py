"""Collisions: the tracker's impact hypothesis keeps the track through velocity jumps."""

import dataclasses

import numpy as np
import pytest

from irss_mj.sensing import BatchTracker, FrontEnd, MagneticPoseSensor, RobotTracker, TrackerConfig
from irss_mj.sensing.synthetic import Trajectory, drive
from irss_mj.sensing.tracking import unicycle_predict


def collision_trajectory(duration_s=1.0, dt=1e-4, hit_at=0.5):
    """Straight at 1.8 m/s, then within 4 ms back at -1.0 m/s spinning at -15 rad/s: a
    head-on ram (the simulator showed +1.2 -> -0.6 m/s and -8 rad/s in 5 ms for a robot
    ramming another through the ball at 1.2 m/s)."""
    t = np.arange(0.0, duration_s, dt)
    v = np.where(t < hit_at, 1.8, np.interp(t, [hit_at, hit_at + 0.004], [1.8, -1.0]))
    w = np.where(t < hit_at, 0.0, np.interp(t, [hit_at, hit_at + 0.004], [0.0, -15.0]))
    th = np.cumsum(w) * dt
    x = -0.5 + np.cumsum(v * np.cos(th)) * dt
    y = 0.1 + np.cumsum(v * np.sin(th)) * dt
    return Trajectory(t, np.stack([x, y, th, v, w], axis=1))


def run(config, seed=0):
    fe = FrontEnd(n_robots=1)
    sensor = MagneticPoseSensor(frontend=fe, tracker=config, seed=seed)
    traj = collision_trajectory()
    sensor.reset(traj.state[:1, :3], 0.0, traj.state[:1, 3:])
    log = drive(sensor, [traj], 0.95)
    err = np.hypot(*(log.estimate[:, 0, :2] - log.truth[:, 0, :2]).T)
    return sensor, err


def test_impact_hypothesis_keeps_the_track_through_a_collision():
    sensor, err = run(TrackerConfig())
    assert sensor.n_restarts == 0
    assert sensor.tracker.n_impacts.sum() >= 1
    assert np.sqrt(np.mean(err**2)) < 2e-3 and err.max() < 6e-3


def test_without_it_the_collision_loses_the_track():
    off = TrackerConfig(impact_speed_std=0.0, impact_turn_std=0.0)
    sensor_off, _ = run(off)
    sensor_on, _ = run(TrackerConfig())
    assert sensor_off.tracker.n_rejected.sum() > sensor_on.tracker.n_rejected.sum()
    assert sensor_off.n_restarts > sensor_on.n_restarts == 0


def test_a_true_outlier_still_fails_both_gates():
    cfg = TrackerConfig()
    offsets = FrontEnd().coil_offsets
    bt = BatchTracker(1, offsets, cfg)
    bt.init_robot(0, np.array([0.0, 0.0, 0.0, 1.0, 0.0]), 0.0,
                  np.diag([1e-8, 1e-8, 1e-6, 1e-4, 1e-2]))
    r = np.eye(2)[None] * (3e-4) ** 2
    far = np.array([[0.006 + 0.05, 0.0325]])  # 5 cm off: no collision explains that in 6 ms
    acc = bt.process(np.array([0.006]), np.array([0]), np.array([0]), far, r)
    assert not acc[0] and bt.n_impacts[0] == 0 and bt.n_rejected[0] == 1


def test_filterpy_reference_agrees_through_impacts():
    cfg = TrackerConfig()
    fe = FrontEnd(n_robots=1)
    traj = collision_trajectory()
    times, _, coil = fe.slot_schedule(0.001, 0.9)
    from irss_mj.sensing.synthetic import coil_positions
    truth = traj.at(times)
    z = coil_positions(truth, fe.coil_offsets, coil)[:, :2]
    z += np.random.default_rng(0).normal(0, 3e-4, z.shape)
    r = np.broadcast_to(np.eye(2) * 9e-8, (len(z), 2, 2))
    x0 = traj.state[0].copy()
    p0 = np.diag([1e-8, 1e-8, 1e-6, 1e-4, 1e-2])
    ref = RobotTracker(x0, 0.0, fe.coil_offsets, cfg, p0)
    bt = BatchTracker(1, fe.coil_offsets, cfg)
    bt.init_robot(0, x0, 0.0, p0)
    acc_ref = [ref.update(t, c, zz, rr) for t, c, zz, rr in zip(times, coil, z, r, strict=True)]
    acc_bt = bt.process(times, np.zeros(len(times), int), coil, z, r)
    assert ref.n_impacts == bt.n_impacts[0] >= 1
    np.testing.assert_array_equal(acc_ref, acc_bt)
    np.testing.assert_allclose(bt.x[0], ref.x, atol=1e-9)
    np.testing.assert_allclose(bt.P[0], ref.P, atol=1e-9)


def test_impact_parameters_are_checked():
    with pytest.raises(ValueError, match="impact"):
        dataclasses.replace(TrackerConfig(), impact_speed_std=-1.0)


def test_compiled_kernel_equals_the_numpy_rounds():
    pytest.importorskip("numba")
    rng = np.random.default_rng(3)
    fe = FrontEnd(n_robots=3)
    cfg = TrackerConfig()
    a, b = BatchTracker(3, fe.coil_offsets, cfg), BatchTracker(3, fe.coil_offsets, cfg)
    b.compiled = False
    x0 = np.c_[rng.uniform(-0.5, 0.5, (3, 2)), rng.uniform(-3, 3, 3), np.ones(3), np.zeros(3)]
    for tr in (a, b):
        tr.init_robot(np.arange(3), x0 + [0, 0, 0, 0, 4.0], 0.0)  # turning: skid noise on
        tr.slip_scale[:] = [1.0, 0.0, 2.0]  # per-robot sideways noise, as the sensor sets it
    t0 = 0.0
    for tick in range(40):
        times, robot, coil = fe.slot_schedule(t0, t0 + 1 / 60)
        truth = x0[robot].copy()
        truth[:, 0] += times * 1.0 * np.cos(truth[:, 2])
        truth[:, 1] += times * 1.0 * np.sin(truth[:, 2])
        if tick == 20:  # a collision: everyone jumps 8 mm
            x0[:, :2] += 0.008
        from irss_mj.sensing.synthetic import coil_positions
        z = coil_positions(truth, fe.coil_offsets, coil)[:, :2] + rng.normal(0, 3e-4,
                                                                             (len(times), 2))
        z[rng.random(len(z)) < 0.05] += 0.05  # a few outliers
        r = np.broadcast_to(np.eye(2) * 9e-8, (len(z), 2, 2))
        acc_a = a.process(times, robot, coil, z, r)
        acc_b = b.process(times, robot, coil, z, r)
        np.testing.assert_array_equal(acc_a, acc_b)
        t0 += 1 / 60
    np.testing.assert_allclose(a.x, b.x, atol=1e-9)
    np.testing.assert_allclose(a.P, b.P, atol=1e-12)
    for name in ("n_accepted", "n_rejected", "n_impacts", "consecutive_rejects"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_allclose(a.reject_rate, b.reject_rate, atol=1e-12)
    assert a.n_rejected.sum() > 0 and a.n_impacts.sum() > 0  # both paths were exercised


def test_compiled_estimate_equals_the_numpy_prediction():
    pytest.importorskip("numba")
    rng = np.random.default_rng(1)
    bt = BatchTracker(4, FrontEnd().coil_offsets)
    a = rng.normal(size=(4, 5, 5))
    bt.init_robot(np.arange(4), rng.normal(size=(4, 5)), rng.uniform(0, 0.01, 4),
                  a @ a.transpose(0, 2, 1))
    bt.slip_scale[:] = [1.0, 0.0, 0.5, 3.0]
    x1, p1 = bt.estimate(0.02)
    bt.compiled = False
    x2, p2 = bt.estimate(0.02)
    np.testing.assert_allclose(x1, x2, atol=1e-12)
    np.testing.assert_allclose(p1, p2, atol=1e-12)
    # and both equal unicycle_predict (the filterpy reference's model) robot by robot
    for i in range(4):
        x3, f, q = unicycle_predict(bt.x[i:i + 1], np.array([0.02 - bt.t[i]]), bt.cfg,
                                    bt.slip_scale[i])
        np.testing.assert_allclose(x2[i], x3[0], atol=1e-12)
        np.testing.assert_allclose(p2[i], f[0] @ bt.P[i] @ f[0].T + q[0], atol=1e-12)


def test_coasting_estimate_stops_after_max_coast_s():
    """No fix for longer than max_coast_s: the estimate is predicted that far, no further,
    and reported at rest (it does not run off at its last speed)."""
    bt = BatchTracker(1, FrontEnd().coil_offsets)
    bt.init_robot(0, np.array([0.0, 0.0, 0.0, 2.0, 0.0]), 0.0)
    cap = bt.cfg.max_coast_s
    x_short, _ = bt.estimate(0.5 * cap)
    assert x_short[0, 0] == pytest.approx(2.0 * 0.5 * cap) and x_short[0, 3] == 2.0
    x_long, _ = bt.estimate(10.0)
    assert x_long[0, 0] == pytest.approx(2.0 * cap) and x_long[0, 3] == 0.0
    bt.compiled = False
    x_np, _ = bt.estimate(10.0)
    np.testing.assert_allclose(x_np, x_long, atol=1e-12)
    with pytest.raises(ValueError, match="max_coast_s"):
        TrackerConfig(max_coast_s=0.0)


def test_compiled_surrogate_draw_equals_numpy():
    pytest.importorskip("numba")
    from irss_mj.sensing.surrogate import fix_table

    table = fix_table(FrontEnd())
    xy = np.random.default_rng(0).uniform([-0.85, -0.72], [0.85, 0.72], (500, 2))
    fast = table.draw(xy, np.random.default_rng(5))
    slow = dataclasses.replace(table, compiled=False).draw(xy, np.random.default_rng(5))
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)
    assert 0 < fast[2].sum() < len(xy)  # both sides of the no-fix edge were drawn
