"""The regulated 2 vs 2 situations of section 4.1 (tasks case1, case2)."""

from __future__ import annotations

import numpy as np
import pytest

from irss_mj import tasks
from irss_mj.tasks import cases


@pytest.mark.parametrize("name, placement", [("case1", cases.CASE1), ("case2", cases.CASE2)])
def test_case_tasks_place_the_robots_as_the_paper(name, placement):
    env = tasks.load(name, random=0, sensing="ideal")
    ts = env.reset()
    pose = ts.observation["robot_pose"]
    assert pose.shape == (4, 3)
    nominal = np.array(placement.ally + placement.opponent)
    assert np.abs(pose[:, :2] - nominal[:, :2]).max() <= 0.0101  # the 1 cm jitter
    assert np.allclose(ts.observation["ball_position"], placement.ball, atol=1e-6)
    # the operator's robot (ally0) is the ally nearest the ball
    d = np.hypot(*(pose[:2, :2] - placement.ball).T)
    assert d[0] < d[1]


def test_case1_shot_blocked_case2_shot_open():
    """The premise of each case: in Case 1 the opponent near the goal stands on the
    operator's line to the goal, in Case 2 it does not."""
    from irss_mj.agents.state import path_clear

    goal = np.array([0.75, 0.0])
    for placement, open_line in ((cases.CASE1, False), (cases.CASE2, True)):
        keeper = np.array(placement.opponent)[:1, :2]
        assert path_clear(np.array(placement.ball), goal, keeper, 0.06) is open_line


def test_trial_ends_on_goal_with_the_reward():
    env = tasks.load("case1", random=0, sensing="ideal")
    env.reset()
    env.physics.set_ball(np.array([0.70, 0.0]), velocity=np.array([1.5, 0.0]))
    ts = None
    for _ in range(60):
        ts = env.step(np.zeros((4, 2)))
        if ts.last():
            break
    assert ts.last() and ts.reward == 1.0 and ts.discount == 0.0
    assert env.task.outcome == "ally_goal"


def test_trial_ends_when_the_ball_goes_dead_or_time_runs_out():
    env = tasks.load("case2", random=0, sensing="ideal", trial_seconds=3.0)
    env.reset()
    steps = 0
    ts = env.step(np.zeros((4, 2)))
    while not ts.last():
        ts = env.step(np.zeros((4, 2)))
        steps += 1
    # nobody moves: the ball stays put and is dead after 2 s, before the 3 s limit
    assert env.task.outcome == "dead_ball"
    assert steps < 3.0 * 60
    env = tasks.load("case2", random=0, sensing="ideal", trial_seconds=1.0)
    env.reset()
    ts = env.step(np.zeros((4, 2)))
    while not ts.last():
        ts = env.step(np.zeros((4, 2)))
    assert env.task.outcome == "time_limit" and ts.discount == 1.0
