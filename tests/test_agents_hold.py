"""The shot hold (an extension beyond the paper's operator, docs/agents.md): a teammate
with Fig. 4's shot on is not taken by the operator for ``shot_hold_s`` or until the ball
leaves its feet, and the operated robot yields meanwhile. Hand-placed situations, no
physics."""

import numpy as np
import pytest

from irss_mj import agents
from irss_mj.agents.cooperative import CooperativeTeam
from irss_mj.agents.observation import TeamObservation
from irss_mj.agents.operator import OperatorStyle, SimulatedOperator

#: the operator's robot 0 far from the ball, robot 1 with the ball at its feet, robot 2 back
OWN = np.array([[-0.3, 0.3, 0.0], [0.28, 0.0, 0.0], [-0.6, 0.0, 0.0]])
BALL = np.array([0.35, 0.0])
CLEAR = np.array([[0.0, -0.5, 0.0]])  #: an opponent off the ball-goal line


def _distances(own, ball):
    return np.hypot(*(own[:, :2] - ball).T)


def _operator(**style):
    op = SimulatedOperator(OperatorStyle(reaction_s=0.0, **style))
    op.reset(np.random.default_rng(0))
    op.robot = 0
    return op


def test_operator_does_not_take_a_teammate_with_a_shot_on_until_its_hold_ends():
    op = _operator(switch_hold_s=0.0, shot_hold_s=0.5)
    taken, intents, wheels = [], [], []
    for _ in range(40):
        taken.append(op.select(_distances(OWN, BALL), 1))
        wheels.append(op.act(OWN, CLEAR, BALL))
        intents.append(op.intent)
    hold = round(0.5 / op.dt)
    assert taken.index(1) == hold and set(taken[hold:]) == {1}
    # meanwhile the operated robot lets go of the stick (it does not have the ball)
    assert set(intents[:hold]) == {"yield"} and not np.any(wheels[:hold])
    # without a shot on (or with the hold off) rule 1 takes the nearest robot at once
    for op in (_operator(switch_hold_s=0.0), _operator(switch_hold_s=0.0, shot_hold_s=0.0)):
        shooter = -1 if op.style.shot_hold_s > 0 else 1
        assert op.select(_distances(OWN, BALL), shooter) == 1


def test_shot_hold_starts_again_only_after_the_ball_left_the_teammates_feet():
    op = _operator(switch_hold_s=10.0, shot_hold_s=0.25)  # rule 1 never switches here
    hold = round(0.25 / op.dt)
    intents = []
    for shooter in [1] * (hold + 5) + [-1] + [1] * 3:
        op.select(_distances(OWN, BALL), shooter)
        op.act(OWN, CLEAR, BALL)
        intents.append(op.intent)
    assert set(intents[:hold]) == {"yield"}
    assert "yield" not in intents[hold:hold + 6]  # spent: it plays again
    assert intents[-3:] == ["yield"] * 3  # the ball left and came back: a new hold


def test_operated_robot_with_the_ball_keeps_playing_during_a_shot_hold():
    op = _operator(switch_hold_s=0.0)
    own = OWN.copy()
    own[0, :2] = BALL - [0.07, 0.03]  # robot 0 has the ball too (within has_ball_m)
    assert op.select(_distances(own, BALL), 1) == 0
    wheels = op.act(own, CLEAR, BALL)
    assert op.intent != "yield" and np.any(wheels)


def _obs(own, ball):
    return TeamObservation("ally", own, np.zeros_like(own), CLEAR, np.zeros_like(CLEAR),
                           ball, np.zeros(2), (0, 0), 60.0)


@pytest.mark.parametrize("hold_s", [1.0, 0.0])
def test_team_keeps_its_attacker_on_its_shot_for_the_hold(hold_s):
    """The team names its attacker with Fig. 4's shot on to the operator: with the default
    1 s hold the attacker stays autonomous (shooting) and the operated robot stops; with the
    hold off rule 1 takes it after its 0.3 s, as on the paper's operator."""
    team = CooperativeTeam(operator_style=OperatorStyle(shot_hold_s=hold_s))
    team.reset(3, seed=0)
    team.operator.robot = 0
    operated, skills, stopped = [], [], []
    for _ in range(90):
        wheels = team.act(_obs(OWN, BALL))
        operated.append(team.operator.robot)
        skills.append(team.robots[1].skill)
        stopped.append(not wheels[0].any())
    switch = round(agents.OperatorStyle().switch_hold_s / team.dt)
    if hold_s == 0.0:
        assert operated.index(1) <= switch + 1
        return
    held = round(hold_s / team.dt)
    assert operated[:held] == [0] * held and set(skills[:held]) == {"shoot"}
    assert all(stopped[1:held])  # yields from the tick after its shot came on
    assert operated[-1] == 1  # the hold spent, rule 1 takes the robot nearest the ball


def test_attacker_gives_way_to_a_ball_the_operated_robot_holds():
    """Extension: with the operated robot within give_way_m of the ball at the attacker's
    feet the attacker stands (no shot, no pass, no learned action), so the two do not push
    the ball in turn; with the operated robot away it shoots (Fig. 4)."""
    team = CooperativeTeam(operator_style=OperatorStyle(switch_hold_s=10.0))
    team.reset(3, seed=0)
    own = OWN.copy()
    own[0, :2] = BALL + [0.02, 0.09]  # R_t holds the ball (9 cm), nearer than robot 1
    team.operator.robot = 0
    wheels = team.act(_obs(own, BALL))
    attacker = team.robots[1]
    assert team.operator.robot == 0 and attacker.role == "attacker"
    assert attacker.skill == "give_way" and attacker.action < 0
    assert not wheels[1].any()  # where it stands, the face it has
    own[0, :2] = BALL + [0.0, 0.2]  # R_t 20 cm off: the attacker's shot
    team.act(_obs(own, BALL))
    assert attacker.skill == "shoot"
    assert sum(team._log["started"]["attacker"]) == 0
