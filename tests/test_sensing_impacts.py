"""Collisions: the tracker's impact hypothesis keeps the track through velocity jumps."""

import dataclasses

import numpy as np
import pytest
from reference_tracking import RobotTracker, unicycle

from irss_mj.sensing import BatchTracker, FrontEnd, MagneticPoseSensor, TrackerConfig
from irss_mj.sensing.synthetic import Trajectory, coil_positions, drive

pytestmark = pytest.mark.kernel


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


def test_batch_with_per_robot_slip_equals_filterpy_through_a_jump_and_outliers():
    """Three robots with different sideways-noise scales (as the sensor sets them), a
    collision (everyone jumps 8 mm) and outliers, fixes handed over per control tick: the
    batch filter's states, covariances, gate decisions and counters equal three filterpy
    filters fed the same fixes one by one."""
    rng = np.random.default_rng(3)
    fe = FrontEnd(n_robots=3)
    cfg = TrackerConfig()
    bt = BatchTracker(3, fe.coil_offsets, cfg)
    x0 = np.c_[rng.uniform(-0.5, 0.5, (3, 2)), rng.uniform(-3, 3, 3), np.ones(3), np.zeros(3)]
    start = x0 + [0, 0, 0, 0, 4.0]  # turning: skid noise on
    bt.init_robot(np.arange(3), start, 0.0)
    bt.slip_scale[:] = [1.0, 0.0, 2.0]
    refs = [RobotTracker(start[i], 0.0, fe.coil_offsets, cfg) for i in range(3)]
    for i, ref in enumerate(refs):
        ref.slip_scale = bt.slip_scale[i]
    t0 = 0.0
    for tick in range(40):
        times, robot, coil = fe.slot_schedule(t0, t0 + 1 / 60)
        truth = x0[robot].copy()
        truth[:, 0] += times * 1.0 * np.cos(truth[:, 2])
        truth[:, 1] += times * 1.0 * np.sin(truth[:, 2])
        if tick == 20:  # a collision: everyone jumps 8 mm
            x0[:, :2] += 0.008
        z = coil_positions(truth, fe.coil_offsets, coil)[:, :2] + rng.normal(0, 3e-4,
                                                                             (len(times), 2))
        z[rng.random(len(z)) < 0.05] += 0.05  # a few outliers
        r = np.broadcast_to(np.eye(2) * 9e-8, (len(z), 2, 2))
        acc = bt.process(times, robot, coil, z, r)
        for k in range(len(times)):
            assert refs[robot[k]].update(times[k], coil[k], z[k], r[k]) == acc[k]
        t0 += 1 / 60
    for i, ref in enumerate(refs):
        np.testing.assert_allclose(bt.x[i], ref.x, rtol=0, atol=1e-9)
        np.testing.assert_allclose(bt.P[i], ref.P, rtol=0, atol=1e-9)
        assert (bt.n_accepted[i], bt.n_rejected[i], bt.n_impacts[i]) == (
            ref.n_accepted, ref.n_rejected, ref.n_impacts)
    assert bt.n_rejected.sum() > 0 and bt.n_impacts.sum() > 0  # both branches were reached


def test_estimate_equals_the_reference_prediction():
    rng = np.random.default_rng(1)
    bt = BatchTracker(4, FrontEnd().coil_offsets)
    a = rng.normal(size=(4, 5, 5))
    bt.init_robot(np.arange(4), rng.normal(size=(4, 5)), rng.uniform(0, 0.01, 4),
                  a @ a.transpose(0, 2, 1))
    bt.slip_scale[:] = [1.0, 0.0, 0.5, 3.0]
    x, p = bt.estimate(0.02)
    for i in range(4):
        x_ref, f, q = unicycle(bt.x[i], 0.02 - bt.t[i], bt.cfg, bt.slip_scale[i])
        np.testing.assert_allclose(x[i], x_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(p[i], f @ bt.P[i] @ f.T + q, rtol=0, atol=1e-12)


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
    with pytest.raises(ValueError, match="max_coast_s"):
        TrackerConfig(max_coast_s=0.0)


def numpy_draw(table, xy, noise):
    """The surrogate draw as numpy expressions: bilinear interpolation of the nodes'
    covariance entries and Cholesky factors, truth plus the factor times the normals."""
    step = table.x[1] - table.x[0]
    ny = len(table.y)
    c = table.cov.reshape(-1, 3)
    a = np.sqrt(c[:, 0])
    b = c[:, 1] / a
    nodes = np.c_[c, a, b, np.sqrt(np.maximum(c[:, 2] - b * b, 0.0))]
    f = np.clip((xy - (table.x[0], table.y[0])) / step, 0.0,
                (len(table.x) - 1.000001, ny - 1.000001))
    i = f.astype(int)
    wx, wy = (f - i)[:, :1], (f - i)[:, 1:]
    k = i[:, 0] * ny + i[:, 1]
    lo = nodes[k] + wy * (nodes[k + 1] - nodes[k])
    hi = nodes[k + ny] + wy * (nodes[k + ny + 1] - nodes[k + ny])
    e = lo + wx * (hi - lo)
    fix = xy + e[:, 3:5] * noise[:, :1]
    fix[:, 1] += e[:, 5] * noise[:, 1]
    cov = e[:, [0, 1, 1, 2]].reshape(-1, 2, 2)
    x_lo, x_hi, y_lo, y_hi = table.region
    ok = (fix[:, 0] > x_lo) & (fix[:, 0] < x_hi) & (fix[:, 1] > y_lo) & (fix[:, 1] < y_hi)
    return fix, cov, ok


def test_surrogate_draw_equals_numpy():
    from irss_mj.sensing.surrogate import fix_table

    table = fix_table(FrontEnd())
    xy = np.random.default_rng(0).uniform([-0.85, -0.72], [0.85, 0.72], (500, 2))
    got = table.draw(xy, np.random.default_rng(5))
    expect = numpy_draw(table, xy, np.random.default_rng(5).standard_normal((500, 2)))
    for a, b in zip(got, expect, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)
    assert 0 < got[2].sum() < len(xy)  # both sides of the no-fix edge were drawn
    np.testing.assert_allclose(table.lookup(xy), expect[1].reshape(-1, 4)[:, [0, 1, 3]],
                               rtol=1e-12, atol=1e-15)
