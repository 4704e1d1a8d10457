"""Pose tracking: filterpy reference vs batched filter, accuracy on a drive, consistency."""

from dataclasses import replace

import numpy as np
import pytest
from reference_tracking import RobotTracker
from scipy.stats import chi2

from irss_mj.sensing import BatchTracker, FrontEnd, MagneticPoseSensor, nees
from irss_mj.sensing.synthetic import drive, random_trajectory
from irss_mj.sensing.tracking import TrackerConfig, wrap_angle

pytestmark = pytest.mark.kernel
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


def test_gate_rejects_and_counts_an_outlier():
    off = FE.coil_offsets
    trk = BatchTracker(1, off)
    trk.init_robot(0, np.array([0.0, 0.0, 0.0, 1.0, 0.0]), 0.0, np.diag([1e-6] * 3 + [1e-2] * 2))
    r = np.eye(2)[None] * (0.3e-3) ** 2
    acc = trk.process(np.array([0.006]), np.array([0]), np.array([0]),
                      np.array([[0.006 + 0.02, 0.0325]]), r)
    assert not acc[0] and trk.n_rejected[0] == 1
    acc = trk.process(np.array([0.012]), np.array([0]), np.array([0]),
                      np.array([[0.012, 0.0325]]), r)
    assert acc[0] and trk.n_accepted[0] == 1


def test_filterpy_and_batched_filters_agree():
    """Same fixes, same equations: states and covariances equal within 1e-9."""
    rng = np.random.default_rng(9)
    tr = random_trajectory(1.0, rng)
    cfg = TrackerConfig()
    off = FE.coil_offsets
    t = (np.arange(160) + 0.5) * 0.006
    coil = np.arange(160) % 2
    st = tr.at(t)
    d = off[coil, :2]
    c, s = np.cos(st[:, 2]), np.sin(st[:, 2])
    z = np.c_[st[:, 0] + c * d[:, 0] - s * d[:, 1], st[:, 1] + s * d[:, 0] + c * d[:, 1]]
    z += rng.normal(scale=3e-4, size=z.shape)
    z[50] += 0.05  # one outlier both must gate
    r = np.broadcast_to(np.diag([9e-8, 7e-8]), (160, 2, 2))
    x0 = np.r_[st[0, :3] + [1e-3, -1e-3, 0.05], 0.0, 0.0]
    ref = RobotTracker(x0, 0.0, off, cfg)
    bat = BatchTracker(1, off, cfg)
    bat.init_robot(0, x0, 0.0)
    for k in range(160):
        a = ref.update(t[k], coil[k], z[k], r[k])
        b = bat.process(t[k : k + 1], np.array([0]), coil[k : k + 1], z[k : k + 1], r[k : k + 1])
        assert a == b[0]
        np.testing.assert_allclose(bat.x[0], ref.x, rtol=0, atol=1e-9)
        np.testing.assert_allclose(bat.P[0], ref.P, rtol=0, atol=1e-9)
    assert ref.n_rejected == 1 and bat.n_rejected[0] == 1
    # a many-robot batch gives each robot the answer it gets alone
    many = BatchTracker(3, off, cfg)
    many.init_robot(np.arange(3), np.tile(x0, (3, 1)), 0.0)
    many.process(np.tile(t, 3), np.repeat(np.arange(3), 160), np.tile(coil, 3),
                 np.tile(z, (3, 1)), np.tile(r, (3, 1, 1)))
    for i in range(3):
        np.testing.assert_allclose(many.x[i], ref.x, rtol=0, atol=1e-9)


def test_round_parallel_batches_equal_sequential_filterpy():
    """Three robots, fixes handed over in uneven batches (0-4 fixes per robot per batch,
    robots interleaved, one outlier): every robot's state and covariance equal a filterpy
    EKF fed its fixes one by one, within 1e-9, with the same gate decisions."""
    rng = np.random.default_rng(13)
    cfg = TrackerConfig()
    off = FE.coil_offsets
    n_rob, n_fix = 3, 120
    t, rob, coil, z, refs = [], [], [], [], []
    for r in range(n_rob):
        tr = random_trajectory(1.0, rng)
        tt = np.sort(rng.uniform(0.001, 0.9, n_fix))
        cc = rng.integers(0, 2, n_fix)
        st = tr.at(tt)
        d = off[cc, :2]
        c, s = np.cos(st[:, 2]), np.sin(st[:, 2])
        zz = np.c_[st[:, 0] + c * d[:, 0] - s * d[:, 1], st[:, 1] + s * d[:, 0] + c * d[:, 1]]
        zz += rng.normal(scale=3e-4, size=zz.shape)
        if r == 1:
            zz[40] += 0.05
        t.append(tt)
        rob.append(np.full(n_fix, r))
        coil.append(cc)
        z.append(zz)
        refs.append(RobotTracker(np.r_[tr.state[0, :3], 0.0, 0.0], 0.0, off, cfg))
    t, rob, coil, z = (np.concatenate(a) for a in (t, rob, coil, z))
    r = rng.uniform(0.5, 1.5, (len(t), 1, 1)) * np.diag([9e-8, 7e-8])
    bat = BatchTracker(n_rob, off, cfg)
    bat.init_robot(np.arange(n_rob), np.stack([ref.x for ref in refs]), 0.0)
    edges = np.r_[0.0, np.sort(rng.uniform(0, 0.9, 40)), 1.0]
    accepted = np.zeros(len(t), bool)
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sel = np.flatnonzero((t >= a) & (t < b))
        sel = sel[rng.permutation(len(sel))]  # any order inside a batch
        accepted[sel] = bat.process(t[sel], rob[sel], coil[sel], z[sel], r[sel])
    for k in np.argsort(t, kind="stable"):
        assert refs[rob[k]].update(t[k], coil[k], z[k], r[k]) == accepted[k]
    for i, ref in enumerate(refs):
        np.testing.assert_allclose(bat.x[i], ref.x, rtol=0, atol=1e-9)
        np.testing.assert_allclose(bat.P[i], ref.P, rtol=0, atol=1e-9)
        assert bat.n_rejected[i] == ref.n_rejected and bat.n_accepted[i] == ref.n_accepted
    assert bat.n_rejected.sum() == 1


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
