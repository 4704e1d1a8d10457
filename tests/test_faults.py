"""Physics faults are detected, counted and recovered from (the game goes on)."""

import numpy as np
import pytest

from irss_mj import tasks
from irss_mj.tasks.soccer import INCIDENT_KINDS

EXPECTED = {"non_finite": "physics_error", "physics_error": "physics_error",
            "left_field": "left_field", "tipped": "tipped"}


@pytest.mark.parametrize("fault", INCIDENT_KINDS)
def test_injected_fault_is_recovered(fault):
    env = tasks.load("match", random=0, game_seconds=2.0)
    ts = env.reset()
    steps = 0
    while not ts.last():
        if steps == 30:
            env.physics.inject_fault(fault, robot=2)
        ts = env.step(np.full((6, 2), 0.5))
        steps += 1
        assert np.isfinite(ts.observation["robot_pose"]).all()
    stats = env.task.stats
    assert stats.incidents[EXPECTED[fault]] == 1
    assert sum(stats.incidents.values()) == 1
    assert len(stats.incident_log) == 1
    assert steps == 120  # the game clock was not reset by the recovery
    assert env.physics.robot_uprightness().min() > 0.9


def test_unknown_fault_name():
    env = tasks.load("match", random=0)
    env.reset()
    with pytest.raises(ValueError, match="unknown fault"):
        env.physics.inject_fault("gremlins")


def test_repeated_faults_are_each_recovered():
    """A second blow-up after a first: MuJoCo's warning counters restart at zero on its
    reset, so only the clock shows it; the game must still recover both times."""
    env = tasks.load("match", random=0, game_seconds=3.0)
    ts = env.reset()
    steps = 0
    while not ts.last():
        if steps in (30, 60, 90):
            env.physics.inject_fault("physics_error", robot=steps // 30)
        ts = env.step(np.full((6, 2), 0.5))
        steps += 1
    assert env.task.stats.incidents["physics_error"] == 3
    assert steps == 180


def test_a_state_that_diverged_in_the_last_substep_is_caught_in_the_same_control_step():
    """Plain mj_step checks the state at the start of a step, so a blow-up in the control
    step's last substep is still there after it: the task's own check (MuJoCo's bound,
    mjMAXVAL) flags it as a physics error at once and the recovery resets the state."""
    import mujoco

    env = tasks.load("match", random=0, game_seconds=2.0)
    env.reset()
    for _ in range(10):
        env.step(np.full((6, 2), 0.5))
    p = env.physics
    wheel = p.model.joint(f"{p.layout.names[1]}/wheel_left").dofadr[0]
    p.data.qvel[wheel] = 5 * mujoco.mjMAXVAL  # finite, so only the bound catches it
    env.task.after_step(p)
    assert env.task.stats.incidents["physics_error"] == 1
    assert "beyond" in env.task.stats.incident_log[0][2]
    assert np.abs(p.data.qvel).max() < 1e3  # reset, then a kickoff
    ts = env.step(np.full((6, 2), 0.5))
    assert np.isfinite(ts.observation["robot_pose"]).all()
    assert sum(env.task.stats.incidents.values()) == 1


@pytest.mark.parametrize("wheel_speed", [1e4, 1e5])  # rad/s
def test_a_restart_stops_the_wheels_of_a_tipped_robot(wheel_speed):
    """A robot on its side whose wheels spin wildly: the restart places it at rest, wheels
    included, so play goes on after one incident. When the kickoff stopped only the free
    joint, the wheels kept their speed and threw the placed robot again at once: at
    1e5 rad/s 13 more incidents in the 0.65 s left, the first on consecutive control
    ticks; at 1e4 rad/s one more, 0.1 s later."""
    env = tasks.load("match", random=0, game_seconds=1.0)
    ts = env.reset()
    p = env.physics
    steps = 0
    while not ts.last():
        if steps == 20:
            p.inject_fault("tipped", robot=1)
            wheels = [p.model.joint(f"{p.layout.names[1]}/wheel_{side}").dofadr[0]
                      for side in ("left", "right")]
            p.data.qvel[wheels] = [wheel_speed, -wheel_speed]
        ts = env.step(np.full((6, 2), 0.5))
        steps += 1
    stats = env.task.stats
    assert sum(stats.incidents.values()) == 1, stats.incident_log
    assert env.physics.robot_uprightness().min() > 0.9
