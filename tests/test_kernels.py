"""The compiled per-step passes against independent numpy and step-by-step forms.

Each kernel's result is checked against a numpy computation, written here, of what it
stands for (the quaternion heading, the fault test, the sensor's general path); the
module also runs with ``NUMBA_DISABLE_JIT=1`` (the kernels as plain Python).
"""

import dataclasses
import logging

import mujoco
import numpy as np
import pytest

from irss_mj import tasks
from irss_mj.sensing import FrontEnd, MagneticPoseSensor
from irss_mj.sensing.camera import BallCamera, BallCameraConfig
from irss_mj.sensing.sensor import hermite_coils
from irss_mj.tasks import _kernel as tk
from irss_mj.tasks.observers import _observed_motion, observed_motion

pytestmark = pytest.mark.kernel


def numpy_pose(qpos, roots):
    q = qpos[roots[:, None] + np.arange(7)]
    w, x, y, z = q[:, 3], q[:, 4], q[:, 5], q[:, 6]
    return np.c_[q[:, :2], np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))]


def numpy_state_ok(physics) -> bool:
    """The per-step fault test as numpy expressions (the form the kernel replaced)."""
    d, lay, f, m = physics.data.ptr, physics.layout, physics.field, 0.05
    if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
        return False
    if max(np.abs(d.qpos).max(), np.abs(d.qvel).max()) > mujoco.mjMAXVAL:
        return False
    xy = np.abs(d.qpos[lay.planar_qpos])
    ax, ay = xy[:, 0], xy[:, 1]
    in_goal = (ax <= f.half_length + f.goal_depth_m + m) & (ay <= f.half_goal_width + m)
    inside = (ay <= f.half_width + m) & ((ax <= f.half_length + m) | in_goal)
    z = d.qpos[lay.height_qpos]
    tilt = d.qpos[lay.tilt_qpos]
    return bool(inside.all() and z.max() <= 0.2 and np.abs(z[:-1]).max() <= 0.1
                and (tilt * tilt).sum(axis=1).max() < 0.25)


@pytest.fixture(scope="module")
def env():
    e = tasks.load("match", random=0, sensing="ideal")
    e.reset()
    for _ in range(20):
        e.step(np.full((6, 2), 1.0))
    return e


def perturbed_states(physics, rng, n=200):
    """Random states around the current one: moved, lifted, tilted, NaN, into a goal."""
    base_q, base_v = physics.data.qpos.copy(), physics.data.qvel.copy()
    lay = physics.layout
    for k in range(n):
        q, v = base_q.copy(), base_v + rng.normal(0, 0.5, base_v.shape)
        i = rng.integers(len(lay.root_qpos))
        a = lay.root_qpos[i] if k % 7 else lay.ball_qpos
        kind = k % 5
        if kind == 0:
            q[a:a + 2] = rng.uniform(-1.2, 1.2, 2)  # anywhere, walls and goals included
        elif kind == 1:
            q[a + 2] = rng.uniform(-0.3, 0.4)
        elif kind == 2:
            quat = rng.normal(size=4)
            q[a + 3:a + 7] = quat / np.linalg.norm(quat)
        elif kind == 3 and k % 3 == 0:
            (q if k % 2 else v)[rng.integers(len(q if k % 2 else v))] = np.nan
        elif kind == 4 and k % 3 == 0:  # blown up but finite: beyond MuJoCo's mjMAXVAL
            v[rng.integers(len(v))] = rng.choice([-1, 1]) * 10 ** rng.uniform(9.5, 12)
        yield q, v


def test_snapshot_equals_the_numpy_reads_and_fault_test(env):
    p = env.physics
    rng = np.random.default_rng(0)
    saved_q, saved_v = p.data.qpos.copy(), p.data.qvel.copy()
    statuses = set()
    try:
        for q, v in perturbed_states(p, rng):
            p.data.qpos[:], p.data.qvel[:] = q, v
            status, pose, velocity, ball = p.snapshot()
            statuses.add(status)
            ok = numpy_state_ok(p)
            assert (status == tk.STATE_OK) == ok
            bad = max(np.abs(q).max(), np.abs(v).max()) > mujoco.mjMAXVAL
            if not np.isfinite(q).all() or not np.isfinite(v).all() or bad:
                assert status == tk.STATE_BAD
                assert env.task.check_faults(p, status)[0] == "physics_error"
                continue
            expected = numpy_pose(q, p.layout.root_qpos)
            np.testing.assert_array_equal(pose[:, :2], expected[:, :2])
            # libm's atan2 against numpy's (vector code on AVX-512 CPUs): the last bit
            np.testing.assert_allclose(pose[:, 2], expected[:, 2], rtol=0, atol=1e-15)
            np.testing.assert_array_equal(velocity, v[p.layout.velocity_qvel])
            b, bv = p.layout.ball_qpos, p.layout.ball_qvel
            np.testing.assert_array_equal(ball, np.r_[q[b:b + 2], v[bv:bv + 2]])
            if status != tk.STATE_OK:  # the named diagnosis agrees that something is wrong
                assert env.task.check_faults(p, status) is not None
    finally:
        p.data.qpos[:], p.data.qvel[:] = saved_q, saved_v
    assert statuses == {tk.STATE_OK, tk.STATE_BAD, tk.STATE_SUSPECT}


def test_wheel_commands_are_clipped_like_np_clip(env):
    p = env.physics
    vmax = p.robot_geometry.max_wheel_speed
    commands = np.array([[3.0, -3.0], [1.0, -1.0], [vmax, -vmax], [np.nan, 0.0],
                         [1e9, -1e9], [0.0, 2.4]])
    p.set_wheel_commands(commands)
    got = p.data.ctrl[p.layout.ctrl]
    np.testing.assert_array_equal(got, np.clip(commands, -vmax, vmax))
    p.set_wheel_commands(commands.ravel().tolist())  # any shape that reshapes to (n, 2)
    np.testing.assert_array_equal(p.data.ctrl[p.layout.ctrl], got)
    with pytest.raises(ValueError):
        p.set_wheel_commands(np.zeros(5))
    p.set_wheel_commands(np.zeros((6, 2)))


@pytest.mark.parametrize("suppressed", [False, True])
def test_physics_warning_is_flagged_or_inside_suppress_physics_errors_logged(suppressed,
                                                                              caplog):
    env = tasks.load("match", random=0, sensing="ideal")
    env.reset()
    p = env.physics
    t0 = p.data.time
    p.inject_fault("physics_error")
    with caplog.at_level(logging.WARNING):
        if suppressed:
            with p.suppress_physics_errors():
                p.step(4)
        else:
            p.step(4)
    if suppressed:  # dm_control's contract: logged, not raised (nor flagged)
        assert p.fault is None
        assert "Physics state is invalid. Warning(s) raised: mjWARN_BADQVEL" in caplog.text
    else:
        assert p.fault == "Physics state is invalid. Warning(s) raised: mjWARN_BADQVEL"
        assert p.data.time == pytest.approx(t0 + 4 * p.timestep())  # the clock goes on


def sensor_pair(drop_prob, stuck=()):
    fe = FrontEnd(n_robots=3, drop_prob=drop_prob, stuck_coils=stuck)
    return MagneticPoseSensor(fe, seed=4), MagneticPoseSensor(fe, seed=4)


@pytest.mark.parametrize("drop_prob, stuck", [(0.0, ()), (0.1, ()), (0.0, ((1, 0),))])
def test_track_interval_equals_schedule_interpolate_and_step(drop_prob, stuck):
    """The one-pass interval gives the same fixes, filters and counters as the general
    path: slot_schedule, Hermite coil centres, step (the same random draws, in order)."""
    fast, slow = sensor_pair(drop_prob, stuck)
    offsets = fast.frontend.coil_offsets
    rng = np.random.default_rng(1)
    pose = np.c_[rng.uniform(-0.5, 0.5, (3, 2)), rng.uniform(-3, 3, 3)]
    for s in (fast, slow):
        s.reset(pose, 0.0)
    velocity = np.zeros((3, 3))
    h = 1 / 60
    for k in range(90):
        t0, t1 = k * h, (k + 1) * h
        v_new = velocity + rng.normal(0, 0.3, (3, 3))
        p_new = pose + h * 0.5 * (velocity + v_new)
        if k == 40:  # a kidnapped robot: its filter gates, is dropped and restarts
            p_new[2, :2] += 0.2
        x_fast = fast.track_interval(t0, t1, pose, velocity, p_new, v_new, offsets)
        times, ri, ci = slow.slot_schedule(t0, t1)
        xyz = np.empty((len(times), 3))
        hermite_coils(times, ri, ci, t0, t1, pose, velocity, p_new, v_new, offsets, xyz)
        slow.step(times, ri, ci, xyz, t_now=t1)
        x_slow, _ = slow.states(t1)
        np.testing.assert_allclose(x_fast, x_slow, rtol=0, atol=1e-12)
        pose, velocity = p_new, v_new
    assert (fast.n_slots, fast.n_lost, fast.n_restarts) == (
        slow.n_slots, slow.n_lost, slow.n_restarts)
    assert fast.n_restarts >= 1 and fast.n_slots == 1500
    np.testing.assert_array_equal(fast.tracker.n_rejected, slow.tracker.n_rejected)
    np.testing.assert_array_equal(fast.tracker.n_reinitialised, slow.tracker.n_reinitialised)
    if drop_prob or stuck:
        assert fast.n_lost > 0


def test_observed_motion_reads_the_filter_states():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(6, 5))
    x[4, 0] = np.nan
    tracked = np.array([True, False, True, True, True, True])
    prev_pose, prev_vel = rng.normal(size=(6, 3)), rng.normal(size=(6, 3))
    pose, vel = observed_motion(x, tracked, prev_pose, prev_vel)
    keep = ~tracked | ~np.isfinite(x[:, 0])
    np.testing.assert_array_equal(pose[keep], prev_pose[keep])
    np.testing.assert_array_equal(vel[keep], prev_vel[keep])
    new = ~keep
    np.testing.assert_array_equal(pose[new], x[new, :3])
    np.testing.assert_allclose(vel[new], np.c_[x[new, 3] * np.cos(x[new, 2]),
                                               x[new, 3] * np.sin(x[new, 2]), x[new, 4]],
                               atol=1e-15)
    # in place (the observer's own arrays): the same numbers
    in_pose, in_vel = prev_pose.copy(), prev_vel.copy()
    _observed_motion(x, tracked, in_pose, in_vel, in_pose, in_vel)
    np.testing.assert_array_equal(in_pose, pose)
    np.testing.assert_array_equal(in_vel, vel)


def test_ball_camera_block_noise_equals_one_draw_per_frame():
    """The float camera with noise drawn in blocks gives the numbers of the numpy
    alpha-beta filter drawing its noise frame by frame."""
    cfg = BallCameraConfig(noise_m=0.002, latency_frames=2, alpha=0.6, beta=0.2)
    cam = BallCamera(cfg, frame_s=1 / 60, seed=9)
    rng = np.random.default_rng(9)
    queue = [np.zeros(2)] * cfg.latency_frames
    position, velocity = np.zeros(2), np.zeros(2)
    truth = np.cumsum(np.random.default_rng(3).normal(0, 0.01, (600, 2)), axis=0)
    for xy in truth:  # 600 frames: more than two noise blocks
        queue.append(xy + rng.normal(0.0, cfg.noise_m, 2))
        z = queue.pop(0)
        predicted = position + velocity / 60
        residual = z - predicted
        position = predicted + cfg.alpha * residual
        velocity = velocity + cfg.beta * 60 * residual
        got_z, got_v = cam.observe(xy)
        np.testing.assert_allclose(got_z, z, rtol=0, atol=1e-15)
        np.testing.assert_allclose(got_v, velocity, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cam.position, position, atol=1e-12)


def test_fix_table_kernel_arguments_are_the_tables():
    s = MagneticPoseSensor(FrontEnd(n_robots=1), seed=0)
    x0, y0, step, nx, ny, flat, region = s.table.kernel_args
    t = s.table
    assert (x0, y0, nx, ny) == (t.x[0], t.y[0], len(t.x), len(t.y))
    assert step == pytest.approx(t.x[1] - t.x[0])
    np.testing.assert_array_equal(region, t.region)
    assert flat.shape == (nx * ny, 6)
    np.testing.assert_array_equal(flat[:, :3], t.cov.reshape(-1, 3))
    table = dataclasses.replace(t, region=(0.0, 0.1, 0.0, 0.1))  # rebuilds the arguments
    np.testing.assert_array_equal(table.kernel_args[6], [0.0, 0.1, 0.0, 0.1])


def test_plain_mj_step_plays_the_legacy_steps_game_and_the_clock_counts_it():
    """The environment steps with plain ``mj_step`` (derived quantities one substep
    behind); dm_control's legacy step (a trailing ``mj_step1``) gives the same game bit for
    bit, and :func:`physics_seconds` grows by the time spent stepping."""
    from irss_mj.tasks.soccer import physics_seconds

    rng = np.random.default_rng(1)
    commands = rng.uniform(-2.0, 2.0, size=(90, 6, 2))
    states = []
    for legacy in (False, True):
        env = tasks.load("match", random=4, sensing="ideal",
                         environment_kwargs={"legacy_step": legacy})
        assert env.physics.legacy_step is legacy
        env.reset()
        clock = physics_seconds()
        for u in commands:
            ts = env.step(u)
        assert physics_seconds() > clock
        p = env.physics
        states.append((p.data.qpos.copy(), p.data.qvel.copy(), ts.observation["robot_pose"]))
        if not legacy:  # xpos lags the state until forward() (as the renderer calls it)
            chassis = p.model.body(f"{p.layout.names[0]}/chassis").id
            lagging = p.data.xpos[chassis].copy()
            p.forward()
            assert not np.array_equal(lagging, p.data.xpos[chassis])
    for a, b in zip(*states, strict=True):
        np.testing.assert_array_equal(a, b)
    assert tasks.load("match", random=0).physics.legacy_step is False


@pytest.mark.parametrize("drop_prob", [0.0, 0.05])
def test_sensor_interval_draws_are_one_draw_per_interval(drop_prob):
    """The interval's normals (drawn ahead in blocks without radio drops) are the numbers
    of one draw per interval from the sensor's generator, in the order normals, drops."""
    import copy

    s = MagneticPoseSensor(FrontEnd(n_robots=2, drop_prob=drop_prob), seed=4)
    s.NORMAL_BLOCK = 50  # several refills, each leaving part of an interval behind
    reference = copy.deepcopy(s.rng)
    for n in [16, 17, 16, 17, 17] * 12:
        noise, drop, *_ = s._draws(n)
        np.testing.assert_array_equal(noise, reference.standard_normal((n, 2)))
        if drop_prob > 0:
            np.testing.assert_array_equal(drop, reference.random(n))


def test_step_state_saves_and_compares_the_warning_counters(env):
    """Before a step ``step_state`` copies the counters and returns the snapshot's status;
    after it, it marks the counters that grew (numpy's ``>``) and returns STATE_WARNED
    when any did."""
    p = env.physics
    lay = p.layout
    d = p.data.ptr
    rng = np.random.default_rng(2)
    bufs = (np.empty((6, 3)), np.empty((6, 3)), np.empty(4))
    for k in range(20):
        warnings = rng.integers(0, 4, 8).astype(p._warnings.dtype)
        before, new = np.full(8, -1, warnings.dtype), np.zeros(8, bool)
        args = (d.qpos, d.qvel, lay.root_qpos, lay.root_qvel, lay.ball_qpos, lay.ball_qvel,
                p._state_limits, *bufs)
        assert tk.step_state(0, warnings, before, new, *args) == p.snapshot()[0]
        np.testing.assert_array_equal(before, warnings)
        grown = (warnings + (rng.random(8) < (0.3 if k % 2 else 0.0))).astype(warnings.dtype)
        status = tk.step_state(1, grown, before, new, *args)
        np.testing.assert_array_equal(new, grown > warnings)
        assert (status == tk.STATE_WARNED) == bool((grown > warnings).any())
        if k % 2 == 0:
            assert status == p.snapshot()[0]
