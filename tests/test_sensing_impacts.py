"""Collisions: the tracker's impact hypothesis keeps the track through velocity jumps."""

import dataclasses

import numpy as np
import pytest

from irss_mj.sensing import BatchTracker, FrontEnd, MagneticPoseSensor, TrackerConfig
from irss_mj.sensing.synthetic import Trajectory, drive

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
    off = TrackerConfig(impact_speed_std=0.0, impact_turn_std=0.0, reacquire_fixes=0)
    sensor_off, _ = run(off)
    sensor_on, _ = run(TrackerConfig())
    assert sensor_off.tracker.n_rejected.sum() > sensor_on.tracker.n_rejected.sum()
    assert sensor_off.n_restarts > sensor_on.n_restarts == 0


def spin_trajectory(y0, hit_at=0.25, spin=-25.0, duration_s=0.6, dt=1e-4):
    """Straight at 1 m/s, then within 4 ms slowed to 0.3 m/s and spun up to ``spin``
    rad/s, the spin fading to a fifth in 0.4 s: a robot rammed from the side (the
    simulator shows turn-rate jumps of 20-30 rad/s within one control tick)."""
    t = np.arange(0.0, duration_s, dt)
    v = np.where(t < hit_at, 1.0, np.interp(t, [hit_at, hit_at + 0.004], [1.0, 0.3]))
    w = np.interp(t, [hit_at, hit_at + 0.004, hit_at + 0.4], [0.0, spin, spin / 5])
    th = np.cumsum(w) * dt
    x = -0.5 + np.cumsum(v * np.cos(th)) * dt
    y = y0 + np.cumsum(v * np.sin(th)) * dt
    return Trajectory(t, np.stack([x, y, th, v, w], axis=1))


def spin_run(config):
    """Six robots (the 3 vs 3 slot cycle) all spun at t = 0.25 s: per-tick heading error
    (deg) and the sensor."""
    trajs = [spin_trajectory(-0.5 + 0.2 * r) for r in range(6)]
    sensor = MagneticPoseSensor(FrontEnd(), config, seed=0)
    sensor.reset(np.array([tr.state[0, :3] for tr in trajs]), 0.0,
                 np.array([tr.state[0, 3:] for tr in trajs]))
    log = drive(sensor, trajs, 0.5)
    e = (log.estimate[..., 2] - log.truth[..., 2] + np.pi) % (2 * np.pi) - np.pi
    return log.t, np.degrees(np.abs(e)), sensor


def test_a_spin_up_is_reacquired_from_a_coil_pair():
    """A 25 rad/s spin-up within 4 ms: the fixes after it fail the gate or are taken as
    impacts, the next coil pair shows the filter off, and it restarts from the pair. Every
    robot's heading error is back under 2 deg within two ticks (33 ms) and peaks below
    30 deg, no track lost; without the re-initialisation tracks are lost or far off
    (single-coil fixes cannot tell the turn from a forward shift)."""
    t, err, sensor = spin_run(TrackerConfig())
    after = t > 0.25
    late = err[after] > 2.0  # (ticks after the hit, robots)
    last_bad = np.array([t[after][late[:, r]].max(initial=0.25) for r in range(6)]) - 0.25
    assert np.isfinite(err).all() and sensor.n_restarts == 0
    assert sensor.tracker.n_reinitialised.sum() >= 1
    assert last_bad.max() <= 2 / 60 + 1e-9
    assert err.max() < 30.0
    _, err_off, off = spin_run(TrackerConfig(reacquire_fixes=0))
    assert off.tracker.n_reinitialised.sum() == 0
    assert off.n_restarts > 0 or np.nanmax(err_off) > 30.0  # lost, or far off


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


def test_impact_parameters_are_checked():
    with pytest.raises(ValueError, match="impact"):
        dataclasses.replace(TrackerConfig(), impact_speed_std=-1.0)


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
