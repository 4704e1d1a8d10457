"""Own goals: an autonomous robot on the wrong side of a ball near its own goal must not
push it in (hand-placed situations in the simulator, and the commanded targets)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import reference_agents as ref

from irss_mj import tasks
from irss_mj.agents import CooperativeTeam, OperatorStyle, team_view
from irss_mj.agents.cooperative import K_ROLE, ROLE_ATTACKER, ROLE_DEFENDER, SLOT_SKILL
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


def _team_on(own, other, ball, ball_velocity):
    team = CooperativeTeam()
    team.reset(3, seed=0)
    team.operator.robot = 0
    team.operator.style = OperatorStyle(switch_hold_s=10.0)
    own, other = np.asarray(own, float), np.asarray(other, float)
    team.act(TeamObservation("ally", own, np.zeros_like(own), other, np.zeros_like(other),
                             np.asarray(ball, float), np.asarray(ball_velocity, float),
                             (0, 0), 60.0))
    assert team._sense_i[1, K_ROLE] == ROLE_ATTACKER
    return team


@pytest.mark.parametrize("attacker_y", [0.0, 0.03])
def test_a_ball_rolling_toward_the_own_goal_is_not_driven_through(attacker_y):
    """The attacker 10 cm on the field side of a ball rolling at 1.1 m/s toward its own
    goal, the ball at its feet: the push planned on the meeting point alone (where the
    ball will be, behind it) drives through the ball now; the shot's and the intercept's
    commanded ways pass the ball now outside a corner contact (7.4 cm)."""
    me = np.array([0.0, attacker_y, 0.0])
    ball, velocity = np.array([-0.1, 0.0]), np.array([-1.1, 0.0])
    team = _team_on([[0.5, 0.4, 0.0], me, [-0.6, 0.4, 0.0]],
                    [[0.6, -0.4, 0.0], [0.6, 0.5, 0.0]], ball, velocity)
    assert team.robots[1].skill == "shoot"
    meet, t = ref.meeting_point(me, ball, velocity, ref.GOAL, team.skills.shoot_speed,
                                team.skills, team.rules.receive_horizon_s)
    assert t > 0
    old_way = ref.push_target(me, meet, ref.GOAL, 0.075, 0.15, ref.ROUND_STEP_DEG)[0]
    assert _segment_distance(me[:2], old_way, ball) < 0.059  # through the ball now
    for slot in (SLOT_SKILL, 1 + ACTIONS["attacker"].index("intercept")):
        target = team._sense_f[1, slot, :2]
        assert _segment_distance(me[:2], target, ball) > 0.074, slot
        assert np.linalg.norm(target - ball) == pytest.approx(1.2 * 0.075)


@pytest.mark.parametrize("operator_x", [-0.55, 0.0])
def test_fig_4_passes_only_to_an_operator_ahead_of_the_ball(operator_x):
    """The attacker with the ball at its feet and the way to the goal blocked: Fig. 4
    passes to R_t; with R_t behind the ball (toward the own goal) it clears instead (our
    extension), and its push then goes toward the other half, not toward its goal."""
    ball = np.array([-0.3, 0.1])
    me = [-0.38, 0.1, 0.0]
    team = _team_on([[operator_x, 0.3, 0.0], me, [-0.6, -0.3, 0.0]],
                    [[-0.1, 0.08, 0.0], [0.6, -0.5, 0.0]], ball, [0.0, 0.0])
    if operator_x > ball[0]:
        assert team.robots[1].skill == "pass"
    else:
        assert team.robots[1].skill == "clear"
        target = team._sense_f[1, SLOT_SKILL, :2]  # its strike spot, a standoff behind
        assert np.linalg.norm(target - ball) == pytest.approx(0.075)
        push = (ball - target) / 0.075  # the way the ball will go
        wing = np.array([FIELD.half_length, 0.45]) - ball
        assert push @ wing / np.linalg.norm(wing) == pytest.approx(1.0)
