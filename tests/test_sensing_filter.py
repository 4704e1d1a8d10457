"""The compiled filter (irss_mj.sensing.tracking) and surrogate draw against independent
references: filterpy's EKF in tests/reference_tracking.py and numpy forms written here.

Also run with ``NUMBA_DISABLE_JIT=1`` (the kernels as plain Python).
"""

import numpy as np
import pytest
from reference_tracking import RobotTracker, unicycle
from test_sensing_impacts import collision_trajectory

from irss_mj.sensing import BatchTracker, FrontEnd
from irss_mj.sensing.synthetic import coil_positions, random_trajectory
from irss_mj.sensing.tracking import TrackerConfig

pytestmark = pytest.mark.kernel
FE = FrontEnd()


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


def test_batch_with_per_robot_slip_equals_filterpy_through_a_jump_and_outliers():
    """Three robots with different sideways-noise scales (as the sensor sets them), a
    collision (everyone jumps 8 mm, which restarts the filters from coil pairs) and
    outliers, fixes handed over per control tick: the batch filter's states, covariances,
    gate decisions and counters equal three filterpy filters fed the same fixes one by
    one."""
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
        assert (bt.n_accepted[i], bt.n_rejected[i], bt.n_impacts[i],
                bt.n_reinitialised[i]) == (ref.n_accepted, ref.n_rejected, ref.n_impacts,
                                          ref.n_reinitialised)
    # the branches were reached: gate, impact, restart from a coil pair
    assert bt.n_rejected.sum() > 0 and bt.n_impacts.sum() > 0 and bt.n_reinitialised.sum() > 0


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
