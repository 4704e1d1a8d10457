"""Own goals: an autonomous robot on the wrong side of a ball near its own goal must not
push it in (hand-placed situations in the simulator, and the commanded targets)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from irss_mj import tasks
from irss_mj.agents import CooperativeTeam, OperatorStyle, team_view
from irss_mj.agents.cooperative import K_ROLE, ROLE_DEFENDER, SLOT_SKILL
from irss_mj.agents.motion import DriveLimits
from irss_mj.agents.observation import TeamObservation
from irss_mj.agents.qlearning import ACTIONS
from irss_mj.field import FIELD


def _segment_distance(a, b, p):
    a, b, p = (np.asarray(v, float) for v in (a, b, p))
    t = np.clip((p - a) @ (b - a) / max((b - a) @ (b - a), 1e-12), 0.0, 1.0)
    return float(np.linalg.norm(a + t * (b - a) - p))


@pytest.mark.parametrize("by", [0.15, 0.0, -0.1])
def test_a_ball_on_the_own_goal_line_is_not_pushed_in_from_the_field_side(by):
    """The attacker stands 8.5 cm in front of a ball on its own goal line, facing it: to
    shoot it would have to stand inside its goal. It holds 1.5 standoffs in front of the
    ball instead; over 2 s the ball is not touched and no goal is conceded."""
    env = tasks.load("match_2v2", random=0, sensing="ideal", game_seconds=10.0)
    env.reset()
    p = env.physics
    ball = np.array([-FIELD.half_length + 0.025, by])
    p.set_robot_poses([[0.55, 0.45, 0.0], [ball[0] + 0.085, by, math.pi],
                       [0.55, -0.45, 0.0], [0.2, 0.45, 0.0]])
    p.set_ball(ball)
    p.forward()
    team = CooperativeTeam(DriveLimits.from_geometry(p.robot_geometry),
                           operator_style=OperatorStyle(switch_hold_s=100.0))
    team.reset(2, seed=0)
    team.operator.robot = 0  # held on the far robot: robot 1 stays autonomous
    ts = env.step(np.zeros((4, 2)))
    for k in range(120):
        command = np.zeros((4, 2))
        command[:2] = team.act(team_view(ts.observation, "ally", 2))
        if k == 0:
            assert team.robots[1].skill in ("shoot", "pass")
            target = team._sense_f[1, SLOT_SKILL, :2]
            np.testing.assert_allclose(target, ball + [1.5 * 0.075, 0.0], atol=1e-9)
        command[0] = 0.0  # the operated robot stands still
        ts = env.step(command)
        assert int(ts.observation["ball_contact"][0]) != 1, f"touched at step {k}"
    assert env.task.stats.goals["opponent"] == 0
    np.testing.assert_allclose(p.ball_position(), ball, atol=1e-3)


def _obs(own, other, ball):
    own, other = np.asarray(own, float), np.asarray(other, float)
    return TeamObservation("ally", own, np.zeros_like(own), other, np.zeros_like(other),
                           np.asarray(ball, float), np.zeros(2), (0, 0), 60.0)


@pytest.mark.parametrize("action", ["guard_the_goal", "blocking"])
def test_the_defender_s_way_to_its_spot_goes_round_the_ball(action):
    """The defender on the field side of a ball, its spot beyond the ball toward the own
    goal: the commanded way passes the ball outside the 9 cm circle (a corner contact is
    7.4 cm), where the straight way to the spot would go through it."""
    team = CooperativeTeam()
    team.reset(3, seed=0)
    team.operator.robot = 0
    team.operator.style = OperatorStyle(switch_hold_s=10.0)
    own = [[0.4, 0.4, 0.0], [0.3, -0.3, 0.0], [-0.2, 0.01, math.pi]]
    ball = [-0.4, 0.0]
    opponents = [[-0.3, 0.05, math.pi], [0.5, -0.5, 0.0]]  # O_b, near the ball
    team.act(_obs(own, opponents, ball))
    assert team._sense_i[2, K_ROLE] == ROLE_DEFENDER
    goal = np.array([-FIELD.half_length, 0.0])
    if action == "guard_the_goal":  # on the goal-ball line, 18 cm out
        spot = goal + 0.18 * (np.array(ball) - goal) / np.linalg.norm(np.array(ball) - goal)
    else:  # 12 cm in front of O_b toward the own goal
        ob = np.array(opponents[0][:2])
        spot = ob + 0.12 * (goal - ob) / np.linalg.norm(goal - ob)
    assert _segment_distance(own[2][:2], spot, ball) < 0.059  # straight: through the ball
    target = team._sense_f[2, 1 + ACTIONS["defender"].index(action), :2]
    assert _segment_distance(own[2][:2], target, ball) > 0.074
    assert np.linalg.norm(target - ball) == pytest.approx(0.09)
