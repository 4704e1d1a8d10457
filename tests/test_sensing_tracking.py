"""Pose tracking on a synthetic drive: accuracy, consistency, faults, the sensor's interface."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import chi2

from irss_mj.sensing import BatchTracker, FrontEnd, MagneticPoseSensor, nees
from irss_mj.sensing.synthetic import drive, random_trajectory
from irss_mj.sensing.tracking import TrackerConfig, wrap_angle

FE = FrontEnd()
# The synthetic drive is an exact unicycle: no sideways slip, so the statistics that judge
# the filter's tuning against its own model use the filter without the side-slip term (the
# default's q_lateral is tuned to pushes in 3 vs 3 play: tests/test_observers.py).
NO_SLIP = TrackerConfig(q_lateral=0.0, q_skid=0.0)
DURATION = 4.0
SETTLE = 0.5  # s, excluded from the statistics (filters start from one pair of fixes)


def _errors(log):
    keep = log.t > SETTLE
    e = log.estimate[keep] - log.truth[keep]
    pos = np.hypot(e[..., 0], e[..., 1])
    head = np.abs(wrap_angle(e[..., 2]))
    return pos, head, nees(log.estimate[keep], log.cov[keep], log.truth[keep])


@pytest.fixture(scope="module")
def trajectories():
    rng = np.random.default_rng(5)
    return [random_trajectory(DURATION, rng) for _ in range(FE.n_robots)]


@pytest.fixture(scope="module")
def clean_log(trajectories):
    return drive(MagneticPoseSensor(FE, NO_SLIP, seed=3), trajectories, DURATION)


@pytest.fixture(scope="module")
def adc_log(trajectories):
    sensor = MagneticPoseSensor(FE, NO_SLIP, seed=3, fix_model="adc")
    return drive(sensor, trajectories, DURATION)


def test_default_tracker_on_a_skidding_drive():
    """The drive with the cornering slip the simulated robots show (sideways velocity
    -0.023 s x v omega, fitted to 3 vs 3 play; here up to 0.5 m/s): the default filter,
    whose sideways noise grows with (v omega)^2, meets the accuracy targets and is never
    over-confident; the plain unicycle filter loses the tracks."""
    rng = np.random.default_rng(5)
    trajs = [random_trajectory(DURATION, rng, skid_s=0.023) for _ in range(FE.n_robots)]
    pos, head, n = _errors(drive(MagneticPoseSensor(FE, seed=3), trajs, DURATION))
    assert np.sqrt(np.mean(pos**2)) <= 2e-3 and np.percentile(pos, 95) <= 2e-3
    assert np.degrees(np.sqrt(np.mean(head**2))) <= 1.5
    _, hi = chi2.ppf([0.025, 0.975], 3 * n.shape[1]) / n.shape[1]
    assert n.mean(axis=1).mean() <= hi
    plain = MagneticPoseSensor(FE, NO_SLIP, seed=3)
    pos_u, _, _ = _errors(drive(plain, trajs, DURATION))
    assert not np.isfinite(pos_u).all() or np.sqrt(np.mean(pos_u**2)) > 3e-3


def test_drive_is_demanding(trajectories):
    st = np.concatenate([t.state for t in trajectories])
    assert st[:, 3].max() > 2.45  # up to 2.5 m/s
    assert np.abs(st[:, 4]).max() > 6.0  # real turns (rad/s)
    assert np.abs(st[:, 0]).max() < 0.72 and np.abs(st[:, 1]).max() < 0.62


@pytest.mark.parametrize("model", ["surrogate", "adc"])
def test_tracking_accuracy_on_a_fast_drive(model, clean_log, adc_log):
    pos, head, _ = _errors(clean_log if model == "surrogate" else adc_log)
    assert np.sqrt(np.mean(pos**2)) <= 2e-3
    assert np.degrees(np.sqrt(np.mean(head**2))) <= 1.5
    assert np.percentile(pos, 95) <= 2e-3
    assert np.degrees(np.percentile(head, 95)) <= 2.5
    # better than naive pairing of the last two fixes (5 mm at 1 m/s with 5 ms between slots)
    assert np.sqrt(np.mean(pos**2)) < 1e-3


@pytest.mark.parametrize("model", ["surrogate", "adc"])
def test_tracking_is_consistent(model, clean_log, adc_log):
    """Average NEES over the robots (independent runs) per tick: its mean over time lies in
    the two-sided 95 % chi-square band for R runs x 3 dof, and most ticks lie inside too.
    The filter is conservative, so the ticks outside are mostly below the band. With
    q_alpha = 60 rad^2/s^3, 82-90 % of the ticks were inside; q_alpha = 300 (the default
    since the robots' real turn-ins in 3 vs 3 play, up to ~220 rad/s^2, cost heading RMSE
    up to 2.5 degrees at 60 and at most 1.43 degrees at 300 over six 20 s games) puts
    71-75 % inside on this synthetic drive. The mean stays inside the band."""
    _, _, n = _errors(clean_log if model == "surrogate" else adc_log)
    runs = n.shape[1]
    lo, hi = chi2.ppf([0.025, 0.975], 3 * runs) / runs
    anees = n.mean(axis=1)
    assert lo <= anees.mean() <= hi
    assert np.mean((anees >= lo) & (anees <= hi)) >= 0.65


def test_surrogate_and_adc_track_alike(clean_log, adc_log):
    """Same drive, same seed: position RMSE and mean NEES of the two fix models agree
    (surrogate 0.42 mm / 2.14, ADC 0.44 mm / 2.26: the ADC's R, computed at its own noisy
    estimate, is a few % optimistic)."""
    (ps, _, ns), (pa, _, na) = _errors(clean_log), _errors(adc_log)
    rs, ra = np.sqrt(np.mean(ps**2)), np.sqrt(np.mean(pa**2))
    assert abs(rs / ra - 1) < 0.1
    assert abs(ns.mean() / na.mean() - 1) < 0.1


def test_faults_dropped_slots_and_dead_channel(trajectories):
    """20 % of slots lost over the radio and one dead x-wire under the centre: the filters
    coast through the gaps; stated bound: position RMSE <= 2 mm, heading RMSE <= 2 deg."""
    fe = replace(FE, drop_prob=0.2, dead_channels=(FE.grid.x_channel(0.0),))
    sensor = MagneticPoseSensor(fe, seed=4)
    log = drive(sensor, trajectories, DURATION)
    pos, head, _ = _errors(log)
    assert np.all(np.isfinite(pos))
    assert 0.15 < sensor.n_lost / sensor.n_slots < 0.25
    assert np.sqrt(np.mean(pos**2)) <= 2e-3
    assert np.degrees(np.sqrt(np.mean(head**2))) <= 2.0
    assert sensor.n_restarts == fe.n_robots  # only the start-up, never lost


def test_schedule_gives_80_hz_per_robot():
    sensor = MagneticPoseSensor(FE, seed=0, calibrate=False)
    t, ri, ci = sensor.slot_schedule(0.0, 1.0)
    assert len(t) == 1000 and np.all(np.diff(t) > 0)
    for r in range(FE.n_robots):
        for c in (0, 1):
            assert np.sum((ri == r) & (ci == c)) >= 80  # full pose updates per second
    assert FE.fix_rate_hz >= 160
    # consecutive intervals tile time without gaps or repeats
    t2 = np.concatenate([sensor.slot_schedule(k / 60, (k + 1) / 60)[0] for k in range(60)])
    np.testing.assert_array_equal(t2, t)


def test_sensor_is_deterministic(trajectories):
    logs = [drive(MagneticPoseSensor(FE, seed=8), trajectories, 0.3) for _ in range(2)]
    np.testing.assert_array_equal(logs[0].estimate, logs[1].estimate)


def test_sensor_bad_inputs_raise():
    sensor = MagneticPoseSensor(FE, seed=0, calibrate=False)
    with pytest.raises(ValueError, match="equal length"):
        sensor.step(np.zeros(2), np.zeros(2, int), np.zeros(2, int), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="out of range"):
        sensor.step(np.zeros(1), np.array([6]), np.zeros(1, int), np.zeros((1, 3)) + 0.02)
    with pytest.raises(ValueError, match="shape"):
        sensor.reset(np.zeros((2, 3)), 0.0)
    with pytest.raises(ValueError):
        TrackerConfig(q_accel=0.0)
    trk = BatchTracker(1, FE.coil_offsets)
    trk.init_robot(0, np.zeros(5), 1.0)
    with pytest.raises(ValueError, match="backwards"):
        trk.predict(np.array([0]), np.array([0.5]))


def test_reset_starts_from_known_poses(trajectories):
    sensor = MagneticPoseSensor(FE, seed=1)
    truth = np.stack([tr.state[0, :3] for tr in trajectories])
    sensor.reset(truth, 0.0)
    assert np.all(np.isfinite(sensor.poses(0.0)))
    np.testing.assert_allclose(sensor.poses(0.0), truth)


@pytest.mark.parametrize("model", ["surrogate", "adc"])
def test_faults_saturated_channels(trajectories, model):
    """Two channels stuck at the ADC rail (an x-wire under the centre and a y-wire): the
    calibration marks them unusable and the fits go on without them; stated bound:
    position RMSE <= 2 mm, heading RMSE <= 2 deg, no track lost."""
    fe = replace(FE, saturated_channels=(FE.grid.x_channel(0.0), FE.grid.y_channel(0.0)))
    sensor = MagneticPoseSensor(fe, seed=6, fix_model=model)
    log = drive(sensor, trajectories, DURATION)
    pos, head, _ = _errors(log)
    assert np.all(np.isfinite(pos))
    assert np.sqrt(np.mean(pos**2)) <= 2e-3
    assert np.degrees(np.sqrt(np.mean(head**2))) <= 2.0
    assert sensor.n_restarts == fe.n_robots  # only the start-up, never lost


def test_faults_stuck_coil(trajectories):
    """Robot 0's left coil never switches on: its filter runs on the right coil alone (the
    heading is then seen only through the motion); the others are untouched. Stated bound
    for the one-coil robot: position RMSE <= 3 mm and heading RMSE <= 5 deg; the others as
    the clean drive (<= 2 mm, <= 1.5 deg); no track lost. A one-coil robot cannot start
    its filter from fixes (that needs both coils), so the filters start from the known
    poses, as the tasks do at every kickoff."""
    fe = replace(FE, stuck_coils=((0, 0),))
    sensor = MagneticPoseSensor(fe, seed=8)
    start = np.array([tr.state[0] for tr in trajectories])
    sensor.reset(start[:, :3], 0.0, start[:, 3:])
    log = drive(sensor, trajectories, DURATION)
    pos, head, _ = _errors(log)
    assert np.all(np.isfinite(pos))
    one, rest = (slice(0, 1), slice(1, None))
    assert np.sqrt(np.mean(pos[:, one] ** 2)) <= 3e-3
    assert np.degrees(np.sqrt(np.mean(head[:, one] ** 2))) <= 5.0
    assert np.sqrt(np.mean(pos[:, rest] ** 2)) <= 2e-3
    assert np.degrees(np.sqrt(np.mean(head[:, rest] ** 2))) <= 1.5
    assert sensor.n_restarts == 0  # started from the known poses, never lost
    with pytest.raises(ValueError, match="stuck coil"):
        replace(FE, stuck_coils=((0, 2),))
