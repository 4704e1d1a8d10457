"""Sensed observations: the magnetic pose system and the ball camera wired into the task."""

import numpy as np
import pytest
from scipy.stats import chi2

from irss_mj import tasks
from irss_mj.sensing.camera import BallCamera, BallCameraConfig
from irss_mj.tasks.observers import SensingConfig


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def smooth_commands(steps, n, seed):
    """Wheel commands that change smoothly (no bang-bang): sums of slow sines."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps)[:, None, None] / 60.0
    f = rng.uniform(0.2, 0.8, (1, n, 2))
    phase = rng.uniform(0, 2 * np.pi, (1, n, 2))
    return 1.2 * np.sin(2 * np.pi * f * t + phase) + 0.6


def test_ideal_sensing_is_the_true_state():
    env = tasks.load("match", random=0, sensing="ideal")
    ts = env.reset()
    for _ in range(10):
        ts = env.step(np.full((6, 2), 1.0))
    np.testing.assert_array_equal(ts.observation["robot_pose"], env.physics.robot_pose())
    np.testing.assert_array_equal(ts.observation["ball_position"], env.physics.ball_position())


def test_physical_sensing_tracks_moving_robots():
    env = tasks.load("match", random=1, game_seconds=4.0)
    ts = env.reset()
    pos_err, head_err = [], []
    for action in smooth_commands(240, 6, seed=1):
        ts = env.step(action)
        true, sensed = env.physics.robot_pose(), ts.observation["robot_pose"]
        pos_err.append(np.hypot(*(sensed[:, :2] - true[:, :2]).T))
        head_err.append(wrap(sensed[:, 2] - true[:, 2]))
    pos_err, head_err = np.array(pos_err[30:]), np.array(head_err[30:])
    assert np.sqrt(np.mean(pos_err**2)) < 2e-3  # m
    assert np.degrees(np.sqrt(np.mean(head_err**2))) < 1.5
    assert np.abs(pos_err).max() > 1e-6  # it really is sensed, not the truth
    counters = env.task.observer.counters
    assert counters["slots"] == pytest.approx(4.0 / 1e-3, abs=2)  # one coil per 1 ms slot


def test_sensed_runs_are_reproducible():
    def run():
        env = tasks.load("match", random=5, game_seconds=1.0)
        ts = env.reset()
        for action in smooth_commands(60, 6, seed=5):
            ts = env.step(action)
        return ts.observation["robot_pose"], ts.observation["ball_position"]
    (a, b), (c, d) = run(), run()
    np.testing.assert_array_equal(a, c)
    np.testing.assert_array_equal(b, d)


def test_ball_camera_has_one_frame_latency_and_small_noise():
    cam = BallCamera(BallCameraConfig(noise_m=0.001), seed=0)
    cam.reset(np.zeros(2))
    truth = np.array([[0.01 * k, 0.0] for k in range(200)])  # 0.6 m/s along x
    seen = np.array([cam.observe(p)[0] for p in truth])
    err = seen[1:] - truth[:-1]  # delivered one frame late
    assert np.abs(err.mean(axis=0)).max() < 3e-4
    assert np.std(err[:, 0]) == pytest.approx(0.001, rel=0.2)
    _, v = cam.observe(truth[-1] + [0.01, 0.0])
    assert v[0] == pytest.approx(0.6, rel=0.15)


def test_unknown_sensing_mode():
    with pytest.raises(ValueError, match="unknown sensing 'sonar'"):
        tasks.load("match", sensing="sonar")
    with pytest.raises(ValueError, match="noise_m"):
        SensingConfig(camera=BallCameraConfig(noise_m=-1.0))


#: The physics timestep the seeded collision scenarios below were found at: a ram is an
#: event of one seeded game, and another timestep plays another game.
SCENARIO_TIMESTEP_S = 1 / 960


def play_tracked(ally, opponent, seed, seconds=10.0, drop_prob=0.0, tracker=None,
                 timestep_s=None):
    """One sensed game; per-tick position / heading errors of the observed poses, the pose
    NEES of the filters (mean over the robots, ticks where all are tracked), the sensor.
    ``timestep_s``: the physics timestep (default: the model's)."""
    from irss_mj.agents import make_team, team_view
    from irss_mj.sensing import FrontEnd, nees

    sensing = SensingConfig(frontend=FrontEnd(drop_prob=drop_prob), tracker=tracker)
    env = tasks.load("match", random=seed, game_seconds=seconds, sensing=sensing,
                     physics_timestep_s=timestep_s)
    teams = make_team(ally), make_team(opponent)
    teams[0].reset(3, seed)
    teams[1].reset(3, seed + 1)
    ts = env.reset()
    sensor = env.task.observer.sensor
    pos_err, head_err, ne = [], [], []
    while not ts.last():
        action = np.vstack([teams[0].act(team_view(ts.observation, "ally", 3)),
                            teams[1].act(team_view(ts.observation, "opponent", 3))])
        ts = env.step(action)
        true, sensed = env.physics.robot_pose(), ts.observation["robot_pose"]
        pos_err.append(np.hypot(*(sensed[:, :2] - true[:, :2]).T))
        head_err.append(wrap(sensed[:, 2] - true[:, 2]))
        x, p = sensor.states(env.physics.data.time)
        if sensor.tracker.initialized.all():
            truth = np.zeros_like(x)
            truth[:, :3] = true
            ne.append(nees(x, p, truth).mean())
    return np.array(pos_err), np.degrees(np.array(head_err)), np.array(ne), sensor


NEES_BAND = chi2.ppf([0.025, 0.975], 3 * 6) / 6  # per-tick mean over 6 robots, 3 dof


def test_tracking_in_scripted_3v3_play_with_collisions():
    """Robots at up to their top speed, ramming each other and the ball (velocity jumps of
    ~2 m/s in 5 ms). Targets: position RMSE <= 2 mm and heading RMSE <= 1.5 degrees, the
    per-tick pose NEES's mean inside its 95 % band; the filter is on the conservative side
    (median about 1.4, nominal 3), never over-confident (benchmarks/tracking_match.py over
    six 20 s games: see docs/sensing.md)."""
    pos, head, ne, sensor = play_tracked("scripted", "scripted", seed=1)
    assert np.sqrt(np.mean(pos**2)) < 2e-3 and np.percentile(pos, 95) < 2e-3
    assert np.sqrt(np.mean(head**2)) <= 1.5
    lo, hi = NEES_BAND
    assert lo <= ne.mean() <= hi and 1.0 <= np.median(ne) <= hi
    assert sensor.n_restarts == 0  # never lost (kickoffs start the filters from the pose)
    assert sensor.tracker.n_impacts.sum() > 0  # collisions happened and were absorbed


def test_tracking_in_pushing_play_with_radio_drops():
    """The learning team against the balanced opponent pushes and spins (sideways speeds up
    to 0.4 m/s, turn rates over 10 rad/s) and 5 % of the slots are lost. Stated bound:
    position RMSE <= 2 mm, heading RMSE <= 2 degrees, NEES mean inside the band, at most
    two restarts in 10 s. Without the side-slip term (q_lateral = 0; and without the
    re-acquisition from coil pairs, which would restart them inside the fix stream) the
    filters explain a push as a turn and lose the track again and again."""
    pos, head, ne, sensor = play_tracked("learning", "opponent_balanced", seed=0,
                                         drop_prob=0.05)
    assert np.sqrt(np.mean(pos**2)) <= 2e-3
    assert np.sqrt(np.mean(head**2)) <= 2.0
    lo, hi = NEES_BAND
    assert lo <= ne.mean() <= hi
    assert sensor.n_restarts <= 2
    from irss_mj.sensing import TrackerConfig

    # the mechanism, on the seeded game it was found in (both arms at its timestep)
    _, _, _, with_slip = play_tracked("learning", "opponent_balanced", seed=0,
                                      drop_prob=0.05, timestep_s=SCENARIO_TIMESTEP_S)
    _, _, _, no_slip = play_tracked("learning", "opponent_balanced", seed=0, drop_prob=0.05,
                                    tracker=TrackerConfig(q_lateral=0.0, q_skid=0.0,
                                                          reacquire_fixes=0),
                                    timestep_s=SCENARIO_TIMESTEP_S)
    assert no_slip.n_restarts >= 3 * max(1, with_slip.n_restarts)


def test_a_ram_that_spins_a_robot_does_not_lose_its_track():
    """Seeded scripted play (3.2 s; seed 15, the first of seeds 0-89 in which a ram makes
    the filter without re-initialisation lose a track): the ram turns a robot within one
    tick, the single-coil fixes turn its filter the wrong way and it is off by over 90 deg
    until the sensor drops and restarts the track. With re-initialisation from coil pairs
    (the default) no track is lost: no restart, and the error, which no filter can avoid
    for the tick in which the unobserved impact happens, stays far from a lost track's
    (under 45 deg) and is back under 5 deg within 3 ticks (50 ms; the re-initialisation
    window is 4 fixes within 20 ms). The sensed game differs from the impact on (the teams
    see other poses)."""
    from irss_mj.sensing import TrackerConfig

    _, head_off, _, off = play_tracked("scripted", "scripted", seed=15, seconds=3.2,
                                       tracker=TrackerConfig(reacquire_fixes=0),
                                       timestep_s=SCENARIO_TIMESTEP_S)
    assert np.abs(head_off).max() > 90.0 and off.n_restarts >= 1
    _, head, _, sensor = play_tracked("scripted", "scripted", seed=15, seconds=3.2,
                                      timestep_s=SCENARIO_TIMESTEP_S)
    err = np.abs(head)
    assert err.max() < 45.0
    for robot in range(err.shape[1]):
        for tick in np.nonzero(err[:, robot] > 5.0)[0]:
            assert (err[tick + 1:tick + 4, robot] < 5.0).any(), (robot, tick)
    assert sensor.n_restarts == 0 and sensor.tracker.n_reinitialised.sum() >= 1


def numpy_hermite_coils(times, robot, coil, t0, t1, p0, v0, p1, v1, offsets):
    """The coil-centre interpolation as numpy expressions (the kernels' reference)."""
    h = t1 - t0
    s = ((times - t0) / h)[:, None]
    s2, s3 = s * s, s * s * s
    a0, a1 = 2 * s3 - 3 * s2 + 1, -2 * s3 + 3 * s2
    b0, b1 = s3 - 2 * s2 + s, s3 - s2
    q0, q1 = p0[robot], p1[robot].copy()
    q1[:, 2] = q0[:, 2] + wrap(q1[:, 2] - q0[:, 2])  # unwrap the heading across the step
    pose = a0 * q0 + a1 * q1 + h * (b0 * v0[robot] + b1 * v1[robot])
    d = offsets[coil]
    c, sn = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    return np.stack([pose[:, 0] + c * d[:, 0] - sn * d[:, 1],
                     pose[:, 1] + sn * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)


def test_hermite_coil_positions_equal_numpy():
    from irss_mj.sensing.sensor import hermite_coils

    env = tasks.load("match", random=0, game_seconds=1.0)
    env.reset()
    obs = env.task.observer
    rng = np.random.default_rng(0)
    p0, p1 = rng.uniform(-0.5, 0.5, (6, 3)), rng.uniform(-0.5, 0.5, (6, 3))
    p0[:, 2], p1[:, 2] = 3.0, -3.0  # across the +-pi seam
    v0, v1 = rng.normal(size=(6, 3)), rng.normal(size=(6, 3))
    times, robot, coil = obs.sensor.slot_schedule(0.0, 1 / 60)
    args = (times, robot, coil, 0.0, 1 / 60, p0, v0, p1, v1, obs.coil_offsets)
    got = np.empty((len(times), 3))
    hermite_coils(*args, got)
    np.testing.assert_allclose(got, numpy_hermite_coils(*args), atol=1e-12)


def test_hermite_interpolation_is_exact_for_a_cubic_path():
    from irss_mj.sensing.sensor import hermite_coils

    # A straight drive at constant speed: Hermite is exact, so coil centres are too.
    t = np.array([0.004, 0.008, 0.012])
    p0 = np.array([[0.0, 0.0, 0.3]])
    v = np.array([[1.0 * np.cos(0.3), 1.0 * np.sin(0.3), 0.0]])
    p1 = p0 + v * (1 / 60)
    offsets = np.array([[0.0, 0.0325, 0.02], [0.0, -0.0325, 0.02]])
    got = np.empty((3, 3))
    hermite_coils(t, np.zeros(3, np.intp), np.array([0, 1, 0]), 0.0, 1 / 60, p0, v, p1, v,
                  offsets, got)
    centre = p0[0, :2] + v[0, :2] * t[:, None]
    expect_left = centre + 0.0325 * np.array([-np.sin(0.3), np.cos(0.3)])
    np.testing.assert_allclose(got[[0, 2], :2], expect_left[[0, 2]], atol=1e-12)
