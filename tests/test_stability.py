"""Random wheel commands: the simulation stays sane (irss_mj.probes). Two minutes (the
physics probe of docs/physics.md) under the slow marker; half a minute in every run."""

import pytest

from irss_mj import probes


def _check_stable(seconds: float) -> None:
    r = probes.random_play(seconds=seconds, seed=3)
    assert r.steps == round(seconds * 60)
    assert r.finite
    assert r.min_uprightness > 0.9, "a robot tipped over"
    assert r.ball_left_field == 0, "ball left the field"
    assert r.robot_left_field == 0, "a robot left the field"
    assert r.max_ball_lift_m < 0.01, "the ball bounced off the floor"
    assert r.new_warnings == 0, "MuJoCo raised warnings"


def test_half_a_minute_of_random_commands_stays_stable():
    _check_stable(30.0)


@pytest.mark.slow
def test_two_minutes_of_random_commands_stay_stable():
    _check_stable(120.0)
