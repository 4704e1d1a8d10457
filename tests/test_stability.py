"""Two minutes of random wheel commands: the simulation stays sane (irss_mj.probes)."""

from irss_mj import probes


def test_two_minutes_of_random_commands_stay_stable():
    r = probes.random_play(seconds=120.0, seed=3)
    assert r.steps == 7200
    assert r.finite
    assert r.min_uprightness > 0.9, "a robot tipped over"
    assert r.ball_left_field == 0, "ball left the field"
    assert r.robot_left_field == 0, "a robot left the field"
    assert r.max_ball_lift_m < 0.01, "the ball bounced off the floor"
    assert r.new_warnings == 0, "MuJoCo raised warnings"
