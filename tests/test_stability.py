"""Two minutes of random wheel commands: the simulation stays sane."""

import numpy as np

from irss_mj import tasks


def test_two_minutes_of_random_commands_stay_stable():
    env = tasks.load("match", random=3, game_seconds=120.0, sensing="ideal")
    rng = np.random.default_rng(3)
    ts = env.reset()
    p = env.physics
    spec = env.action_spec()
    action = np.zeros(spec.shape)
    warnings0 = p.data.ptr.warning.number.copy()
    steps = 0
    while not ts.last():
        if steps % 30 == 0:  # a new random command every half second
            action = rng.uniform(spec.minimum, spec.maximum, size=spec.shape)
        ts = env.step(action)
        steps += 1
        q = p.data.qpos
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(p.data.qvel))
        assert np.all(p.robot_uprightness() > 0.9), "a robot tipped over"
        assert p.field.inside(p.ball_position(), margin_m=-0.005), "ball left the field"
        assert p.field.inside(p.robot_pose()[:, :2], margin_m=-0.03).all()
        assert abs(p.ball_height() - p.field.ball_radius_m) < 0.01
    assert steps == 7200
    assert np.all(p.data.ptr.warning.number == warnings0), "MuJoCo raised warnings"
