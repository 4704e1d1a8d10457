"""The teams' compiled ticks (irss_mj.agents._kernel) against the Python forms they stand for.

Each kernel is checked two ways: the numba build against the same function run as plain
Python (``py_func``), and its results against the public reference functions (Table 2
levels, Table 1 targets and completion, the vectorised motion laws) on random situations.
"""

import math

import numpy as np
import pytest

from irss_mj import agents
from irss_mj.agents import _kernel as k
from irss_mj.agents import state
from irss_mj.agents.actions import ActionConfig, Situation, action_complete, action_target
from irss_mj.agents.cooperative import CooperativeTeam
from irss_mj.agents.motion import StuckRecovery
from irss_mj.agents.observation import TeamObservation
from irss_mj.agents.operator import OperatorStyle, SimulatedOperator
from irss_mj.agents.skills import goal_aim

numba = pytest.importorskip("numba")


def random_situations(n, seed=0):
    """Poses of 3 own and 3 other robots, ball and its velocity, spread over the field
    and crowded near the ball (so the close bands, the front test and the blocked paths
    all occur)."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        ball = rng.uniform([-0.7, -0.6], [0.7, 0.6])
        spread = rng.choice([0.15, 0.8])
        own = np.column_stack([ball + rng.normal(0, spread, (3, 2)),
                               rng.uniform(-np.pi, np.pi, 3)])
        other = np.column_stack([ball + rng.normal(0, spread, (3, 2)),
                                 rng.uniform(-np.pi, np.pi, 3)])
        yield own, other, ball, rng.normal(0, 0.5, 2), int(rng.integers(3))


def sense(team, own, other, ball, ball_v, human, roles, fn=k.team_sense):
    out_i = np.zeros((3, k.K_DONE + 3), dtype=np.int64)
    out_f = np.zeros((3, 4, 3))
    fn(own, other, ball, ball_v, human, roles, team._params, out_i, out_f)
    return out_i, out_f


@pytest.fixture(scope="module")
def team():
    t = CooperativeTeam()
    t.reset(3, seed=0)
    return t


def test_team_sense_equals_the_reference_states_targets_and_completion(team):
    cfg, actions = team.state_config, ActionConfig()
    roles = np.full(3, k.ROLE_NONE, dtype=np.int64)
    seen = {"attacker": set(), "defender": set()}
    for own, other, ball, ball_v, human in random_situations(400):
        out_i, out_f = sense(team, own, other, ball, ball_v, human, roles)
        ob = other[np.argmin(np.hypot(*(other[:, :2] - ball).T)), :2]
        ot = other[np.argmin(np.hypot(*(other[:, :2] - own[human, :2]).T)), :2]
        s = Situation(own, other, ball, ball_v, human, tuple(ob), tuple(ot))
        auto = [i for i in range(3) if i != human]
        assert out_i[human, k.K_ROLE] == k.ROLE_NONE
        assert sorted(out_i[auto, k.K_ROLE]) == [k.ROLE_ATTACKER, k.ROLE_DEFENDER]
        for i in auto:
            role = "attacker" if out_i[i, k.K_ROLE] == k.ROLE_ATTACKER else "defender"
            if role == "attacker":
                levels = state.attacker_levels(own[i], own[human], ot, ball, ball_v,
                                               other[:, :2], cfg)
            else:
                levels = state.defender_levels(own[i], own[human], ob, ball, ball_v, cfg)
            assert out_i[i, k.K_STATE] == state.encode(role, levels)
            seen[role].add(levels)
            for j, name in enumerate(agents.ACTIONS[role]):
                target, pace = action_target(role, name, i, s, actions)
                np.testing.assert_allclose(out_f[i, 1 + j], [*target, pace], atol=1e-12)
                done = action_complete(role, name, i, s, target, actions.min_duration_s,
                                       actions)
                assert out_i[i, k.K_DONE + j] == int(done)
    # the random situations reach many distinct levels of every variable
    for role, levels in seen.items():
        columns = zip(*levels, strict=True)
        for column, (_, labels) in zip(columns, state.STATE_VARIABLES[role],
                                       strict=True):
            assert set(column) == set(range(len(labels))), role


def rule_skill(role, me, own, other, ball, human, team):
    """Figs. 4 and 5 with numpy's path test: the skill code, or None for a learned action."""
    goal = goal_aim()
    to_ball, to_goal = ball - me[:2], goal - me[:2]
    d = np.hypot(*to_ball)
    if not (d < team.rules.front_distance_m and to_ball @ to_goal >= math.cos(
            math.radians(team.rules.front_half_angle_deg)) * d * np.hypot(*to_goal)):
        return "not in front"
    width = team.state_config.clear_width_m
    hx = own[human, :2]
    human_ahead = hx[0] > ball[0] and state.path_clear(ball, hx, other[:, :2], width)
    if role == "attacker":
        if state.path_clear(ball, goal, other[:, :2], width):
            return 0
        return 1 if human_ahead else -1
    return 1 if human_ahead else 2


def test_team_sense_rule_trees_equal_figures_4_and_5(team):
    roles = np.full(3, k.ROLE_NONE, dtype=np.int64)
    counts = {}
    for own, other, ball, ball_v, human in random_situations(3000, seed=1):
        if np.random.default_rng(len(counts)).random() < 0.5:  # put a robot on the ball
            i = (human + 1) % 3
            own[i, :2] = ball - 0.08 * np.array([np.cos(own[i, 2]), np.sin(own[i, 2])])
            own[i, 2] = np.arctan2(*(ball - own[i, :2])[::-1])
        out_i, _ = sense(team, own, other, ball, ball_v, human, roles)
        for i in range(3):
            if i == human:
                continue
            role = "attacker" if out_i[i, k.K_ROLE] == k.ROLE_ATTACKER else "defender"
            expected = rule_skill(role, own[i], own, other, ball, human, team)
            front = expected != "not in front"
            assert out_i[i, k.K_FRONT] == int(front)
            if front:
                assert out_i[i, k.K_SKILL] == expected
                counts[role, expected] = counts.get((role, expected), 0) + 1
            else:
                assert out_i[i, k.K_SKILL] == -1
    # every branch of both trees was taken
    assert set(counts) == {("attacker", 0), ("attacker", 1), ("attacker", -1),
                           ("defender", 1), ("defender", 2)}


def test_team_sense_without_opponents_marks_the_attacked_goal(team):
    own = np.array([[-0.2, 0.0, 0.0], [0.3, 0.2, 0.0], [-0.5, 0.0, 0.0]])
    roles = np.full(3, k.ROLE_NONE, dtype=np.int64)
    out_i, out_f = sense(team, own, np.zeros((0, 3)), np.array([0.0, 0.0]), np.zeros(2), 0,
                         roles)
    assert out_i[1, k.K_ROLE] == k.ROLE_ATTACKER
    gx = goal_aim()[0]
    # attacker blocking stands in front of the stand-in O_t (the goal) toward R_t
    assert out_f[1, 1, 0] < gx and out_f[1, 1, 0] > gx - 0.13


def test_compiled_ticks_equal_plain_python(team):
    roles = np.array([k.ROLE_NONE, k.ROLE_ATTACKER, k.ROLE_DEFENDER])
    params = opponent_params()
    for own, other, ball, ball_v, human in random_situations(100, seed=2):
        a = sense(team, own, other, ball, ball_v, human, roles)
        b = sense(team, own, other, ball, ball_v, human, roles, fn=k.team_sense.py_func)
        assert np.array_equal(a[0], b[0])
        np.testing.assert_allclose(a[1], b[1], rtol=0, atol=1e-12)
        vel = np.zeros((3, 3))
        outs = []
        for fn in (k.opponent_tick, k.opponent_tick.py_func):
            out = np.empty((3, 2))
            fn(other, vel, ball, params, np.array([2.2, 0.8, 1.6]), np.zeros((3, 3)),
               StuckRecovery(3).params, out)
            outs.append(out)
        np.testing.assert_allclose(outs[0], outs[1], rtol=0, atol=1e-12)
        scripted_team = agents.ScriptedTeam()
        scripted_team.reset(3)
        scripted = scripted_team._params
        outs = []
        for fn in (k.scripted_tick, k.scripted_tick.py_func):
            out = np.empty((3, 2))
            fn(other, vel, ball, scripted, np.zeros((3, 3)), StuckRecovery(3).params, out)
            outs.append(out)
        np.testing.assert_allclose(outs[0], outs[1], rtol=0, atol=1e-12)


def test_scripted_jobs_keeper_chaser_supporter():
    team = agents.ScriptedTeam()
    team.reset(3)
    own = np.array([[0.1, 0.1, 0.0], [-0.7, 0.05, np.pi / 2], [0.5, -0.3, np.pi]])
    ball = np.array([0.3, 0.1])
    obs = TeamObservation("ally", own, np.zeros((3, 3)), own[:0], own[:0], ball,
                          np.zeros(2), (0, 0), 60.0)
    wheels = team.act(obs)
    lim = agents.DriveLimits()
    # the keeper (robot 1, nearest its goal) goes to the goal line at the ball's y
    keeper = agents.go_to_point(own[1:2], np.array([[-0.69, 0.1]]), lim, speed=0.8)
    np.testing.assert_allclose(wheels[1], keeper[0], atol=1e-12)
    # the chaser (robot 0, behind the ball) heads for the ball's far side, forward
    assert wheels[0].mean() > 1.0
    # the supporter (robot 2) drives to 0.3 m behind the ball, in the lane
    support = agents.go_to_point(own[2:3], np.array([[0.0, -0.33]]), lim, speed=2.2)
    np.testing.assert_allclose(wheels[2], support[0], atol=1e-12)


def opponent_params():
    return agents.OpponentTeam(agents.DriveLimits())._pack()


def test_opponent_jobs_chaser_keeper_and_supporter():
    team = agents.make_team("opponent_balanced")
    team.reset(3)
    own = np.array([[0.1, 0.1, 0.0], [-0.6, 0.0, 0.0], [-0.2, -0.3, 0.0]])
    ball = np.array([0.3, 0.1])
    obs = TeamObservation("ally", own, np.zeros((3, 3)), own[:0], own[:0], ball,
                          np.zeros(2), (0, 0), 60.0)
    wheels = team.act(obs)
    assert np.all(np.abs(wheels) <= agents.DriveLimits().max_wheel_speed + 1e-12)
    # chaser (robot 0, nearest the ball, behind it) drives forward at the ball
    assert wheels[0].mean() > 1.0
    # keeper (deepest) at the goal line already: slow; supporter heads for its lane
    assert abs(wheels[1]).max() < abs(wheels[0]).max()
    with pytest.raises(ValueError, match="support must be one of"):
        agents.OpponentStyle(support="sweep")


def test_operator_acts_on_what_it_saw_reaction_s_ago():
    """A delayed operator's stick at tick t is an immediate one's at t - delay (same
    heading, no hand noise): the ring buffer of its view."""
    delay = 6
    late = SimulatedOperator(OperatorStyle(skill=1.0, reaction_s=delay / 60))
    now = SimulatedOperator(OperatorStyle(skill=1.0, reaction_s=0.0))
    for op in (late, now):
        op.reset(np.random.default_rng(0))
        op.robot = 0
    rng = np.random.default_rng(5)
    frames = []
    for _ in range(40):
        own = np.column_stack([rng.uniform(-0.5, 0.5, (3, 2)), np.full(3, 0.3)])
        other = np.column_stack([rng.uniform(-0.5, 0.5, (3, 2)), np.zeros(3)])
        ball = own[0, :2] + rng.normal(0, 0.08, 2)  # often held, sometimes not
        frames.append((own, other, ball))
    late_out = [late.act(*f) for f in frames]
    now_out = [now.act(*frames[0]) for _ in range(delay)] + [now.act(*f) for f in frames]
    np.testing.assert_allclose(late_out, now_out[:len(late_out)], atol=1e-12)
    assert {late.intent, now.intent} <= set(k.INTENTS)


def test_operator_noise_is_seeded_and_skill_scaled():
    def sticks(skill, seed):
        op = SimulatedOperator(OperatorStyle(skill=skill, reaction_s=0.0))
        op.reset(np.random.default_rng(seed))
        op.robot = 0
        own = np.array([[0.0, 0.0, 0.0], [0.3, 0.3, 0.0]])
        return np.array([op.act(own, np.zeros((0, 3)), np.array([0.4, 0.0]))
                         for _ in range(1500)])  # > one pre-drawn block
    a, b, c = sticks(0.5, 1), sticks(0.5, 1), sticks(0.5, 2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    perfect = sticks(1.0, 1)
    assert np.ptp(perfect, axis=0).max() < 1e-12  # no hand noise: a constant stick
    assert np.ptp(a, axis=0).max() > 0.05


def test_stuck_recovery_backs_off_toward_the_centre():
    rec = StuckRecovery(2)
    pose = np.array([[0.6, 0.0, 0.0], [0.0, 0.0, 0.0]])  # robot 0 faces the +x wall
    push = np.array([[1.0, 1.0], [1.0, 1.0]])
    out = []
    for t in range(60):  # robot 0 pushes without moving for 40 ticks; robot 1 moves
        velocity = np.array([[0.0 if t < 40 else 0.5, 0.0, 0.0], [0.5, 0.0, 0.0]])
        out.append(rec.apply(pose, velocity, push))
    ticks = [t for t, o in enumerate(out) if o[0, 0] != 1.0]
    # stuck after patience 0.5 s (30 ticks), backs off 0.3 s (18 ticks) at 1 m/s away
    # from the wall (toward the centre: backwards here), then pushes again
    assert ticks[0] in (29, 30) and len(ticks) in (18, 19)
    assert ticks == list(range(ticks[0], ticks[0] + len(ticks)))
    assert all(out[t][0].tolist() == [-1.0, -1.0] for t in ticks)
    assert all(o[1].tolist() == [1.0, 1.0] for o in out)
    assert not rec.backing_off.any()


def test_team_of_more_than_three_is_a_clear_error():
    with pytest.raises(ValueError, match="1 to 3 robots"):
        CooperativeTeam().reset(4)


def test_actions_replaced_mid_game_take_effect_at_once():
    """irss_mj.play switches a team's ActionConfig on-line: the next tick's targets use it."""
    team = CooperativeTeam()
    team.reset(3, seed=0)
    own = np.array([[-0.2, 0.3, 0.0], [0.1, -0.2, 0.0], [-0.5, 0.0, 0.0]])
    obs = TeamObservation("ally", own, np.zeros((3, 3)), np.array([[0.3, 0.3, 0.0]]),
                          np.zeros((1, 3)), np.array([-0.25, 0.3]), np.zeros(2), (0, 0), 60.0)
    team.act(obs)
    before = team._sense_f.copy()
    team.actions = ActionConfig(wait_ahead_m=0.5, guard_radius_m=0.25)
    team.act(obs)
    attacker = [i for i, r in enumerate(team.robots) if r.role == "attacker"][0]
    defender = [i for i, r in enumerate(team.robots) if r.role == "defender"][0]
    wait = 1 + agents.ACTIONS["attacker"].index("wait_for_pass")
    guard = 1 + agents.ACTIONS["defender"].index("guard_the_goal")
    assert team._sense_f[attacker, wait, 0] == pytest.approx(before[attacker, wait, 0] + 0.2)
    assert team._sense_f[defender, guard, 0] > before[defender, guard, 0]


@pytest.mark.parametrize("name", ["learning", "scripted", "opponent_balanced"])
def test_a_view_with_more_robots_than_the_reset_is_a_clear_error(name):
    team = agents.make_team(name)
    team.reset(2, seed=0)
    own = np.zeros((3, 3))
    own[:, 0] = [-0.3, 0.0, 0.3]
    obs = TeamObservation("ally", own, np.zeros((3, 3)), own[:0], own[:0], np.zeros(2),
                          np.zeros(2), (0, 0), 60.0)
    with pytest.raises(ValueError, match="reset for 2 robots, the view has 3"):
        team.act(obs)
