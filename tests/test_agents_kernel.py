"""The teams' compiled laws and ticks against the independent readable forms in
tests/reference_agents.py (Table 2 levels, Table 1 targets and completion, Figs. 4 and 5,
the push, drive and stick laws, the team view's turn), on random and hand-placed
situations, counting that every branch is reached.

Marked ``kernel``: the CI runs this module also with ``NUMBA_DISABLE_JIT=1`` (the same
functions as plain Python), so the sample counts stay small.
"""

import math
from collections import Counter

import numpy as np
import pytest
import reference_agents as ref

from irss_mj import agents
from irss_mj.agents import state
from irss_mj.agents.actions import ActionConfig
from irss_mj.agents.cooperative import (
    K_DONE,
    K_FRONT,
    K_ROLE,
    K_SKILL,
    K_STATE,
    NO_FACE,
    ROLE_ATTACKER,
    ROLE_DEFENDER,
    ROLE_NONE,
    CooperativeTeam,
    team_sense,
)
from irss_mj.agents.motion import StuckRecovery, drive_to_face, drive_toward, go_to_point
from irss_mj.agents.observation import TeamObservation, team_view, team_views
from irss_mj.agents.operator import INTENTS, OperatorStyle, SimulatedOperator
from irss_mj.agents.skills import (
    SKILLS,
    SkillConfig,
    detour,
    lead_point,
    meeting_point,
    own_line_aim,
    push_or_hold,
    push_target,
    push_targets,
    reach_time,
    redirect_face,
    rolling_position,
    rolls_in,
)
from irss_mj.agents.teleop import stick_to_wheels, teleop_to_wheels
from irss_mj.field import FIELD

pytestmark = pytest.mark.kernel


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


def sense(team, own, other, ball, ball_v, human, roles, own_v=None, receiving=None):
    out_i = np.zeros((3, K_DONE + 3), dtype=np.int64)
    out_f = np.zeros((3, 4, 4))
    own_v = np.zeros((3, 3)) if own_v is None else own_v
    receiving = np.zeros(3, dtype=np.int64) if receiving is None else receiving
    team_sense(own, own_v, other, ball, ball_v, human, roles, receiving, team.params(),
               out_i, out_f)
    return out_i, out_f


@pytest.fixture(scope="module")
def team():
    t = CooperativeTeam()
    t.reset(3, seed=0)
    return t


SIZES = {role: [len(levels) for _, levels in state.STATE_VARIABLES[role]]
         for role in state.ROLES}


def test_team_sense_equals_the_reference_states_targets_and_completion(team):
    cfg, actions = team.state_config, ActionConfig()
    roles = np.full(3, ROLE_NONE, dtype=np.int64)
    seen = {"attacker": set(), "defender": set()}
    for own, other, ball, ball_v, human in random_situations(300):
        out_i, out_f = sense(team, own, other, ball, ball_v, human, roles)
        s = ref.Situation.of(own, other, ball, ball_v, human)
        auto = [i for i in range(3) if i != human]
        assert out_i[human, K_ROLE] == ROLE_NONE
        assert sorted(out_i[auto, K_ROLE]) == [ROLE_ATTACKER, ROLE_DEFENDER]
        for i in auto:
            role = "attacker" if out_i[i, K_ROLE] == ROLE_ATTACKER else "defender"
            if role == "attacker":
                levels = ref.attacker_levels(own[i], own[human], s.human_marker, ball, ball_v,
                                             other[:, :2], cfg)
            else:
                levels = ref.defender_levels(own[i], own[human], s.ball_opponent, ball,
                                             ball_v, cfg)
            assert out_i[i, K_STATE] == ref.encode(levels, SIZES[role])
            seen[role].add(levels)
            for j, name in enumerate(agents.ACTIONS[role]):
                target, pace = ref.action_target(role, name, i, s, actions)
                drive = target if name == "intercept" else ref.detour(
                    own[i], target, ball, team.skills.ball_clearance_m)
                np.testing.assert_allclose(out_f[i, 1 + j, :3], [*drive, pace], atol=1e-12)
                assert out_f[i, 1 + j, 3] == NO_FACE
                done = ref.action_complete(name, i, s, target, actions.min_duration_s,
                                           actions)
                assert out_i[i, K_DONE + j] == int(done)
    # the random situations reach every level of every variable
    for role, levels in seen.items():
        columns = zip(*levels, strict=True)
        for column, size in zip(columns, SIZES[role], strict=True):
            assert set(column) == set(range(size)), role


def test_state_levels_of_the_public_helpers_equal_the_reference():
    cfg = agents.StateConfig()
    for own, other, ball, ball_v, human in random_situations(60, seed=3):
        s = ref.Situation.of(own, other, ball, ball_v, human)
        assert state.attacker_levels(own[0], own[1], s.human_marker, ball, ball_v,
                                     other[:, :2], cfg) == ref.attacker_levels(
            own[0], own[1], s.human_marker, ball, ball_v, other[:, :2], cfg)
        assert state.defender_levels(own[0], own[1], s.ball_opponent, ball, ball_v,
                                     cfg) == ref.defender_levels(
            own[0], own[1], s.ball_opponent, ball, ball_v, cfg)
        assert state.path_clear(ball, own[0, :2], other[:, :2], 0.08) == ref.path_clear(
            ball, own[0, :2], other[:, :2], 0.08)


def on_the_ball(own, i, ball, rng):
    """Put robot ``i`` 8 cm behind the ball, facing it, roughly toward the attacked goal."""
    a = rng.uniform(-0.6, 0.6)
    own[i, :2] = ball - 0.08 * np.array([math.cos(a), math.sin(a)])
    own[i, 2] = a


def test_team_sense_rule_trees_equal_figures_4_and_5(team):
    """Every branch of both trees (and of the attacker's reception) is reached and agrees
    with the readable trees; the skills' drive targets, paces and faces equal the
    reference's (the pass leading R_t, every push on the ball's meeting point)."""
    roles = np.full(3, ROLE_NONE, dtype=np.int64)
    rng = np.random.default_rng(7)
    counts = Counter()
    sk, rules = team.skills, team.rules
    for own, other, ball, ball_v, human in random_situations(700, seed=1):
        if rng.random() < 0.6:
            on_the_ball(own, (human + 1 + int(rng.integers(2))) % 3, ball, rng)
        if rng.random() < 0.4:  # the operated robot ahead of the ball
            own[human, :2] = ball + rng.uniform([0.1, -0.3], [0.5, 0.3])
        if rng.random() < 0.3:  # a pass rolling toward an autonomous robot
            i = (human + 1 + int(rng.integers(2))) % 3
            aim = own[i, :2] + rng.normal(0, 0.08, 2)
            ball_v = (aim - ball) / max(np.linalg.norm(aim - ball), 1e-9) * rng.uniform(0.2, 2)
        elif rng.random() < 0.15:  # a ball rolling at the attacked goal's mouth
            ball = rng.uniform([0.2, -0.4], [0.6, 0.4])
            aim = np.array([ref.GOAL[0], rng.uniform(-0.25, 0.25)])
            ball_v = (aim - ball) / np.linalg.norm(aim - ball) * rng.uniform(0.2, 1.5)
        own_v = np.c_[rng.normal(0, 0.3, (3, 2)), np.zeros(3)]
        receiving = rng.integers(0, 2, 3)
        was = receiving.copy()
        out_i, out_f = sense(team, own, other, ball, ball_v, human, roles, own_v, receiving)
        assert receiving[human] == 0
        for i in range(3):
            if i == human:
                continue
            role = "attacker" if out_i[i, K_ROLE] == ROLE_ATTACKER else "defender"
            expected = ref.rule_tree(role, own[i], own[human, :2], other, ball, rules,
                                     team.state_config.clear_width_m, ball_v, sk,
                                     bool(was[i]))
            code = out_i[i, K_SKILL]
            got = SKILLS[code] if code >= 0 else "not in front"
            assert got == ("receive" if expected in ("redirect", "leave", "strike")
                           else expected), (got, expected)
            near = np.linalg.norm(ball - own[i, :2]) < rules.front_distance_m
            assert out_i[i, K_FRONT] == int(near and (role == "attacker" or ref.ball_in_front(
                own[i], ball, rules)))
            # receiving: on while receiving, or while striking a ball it was receiving
            assert receiving[i] == int(got == "receive" or (bool(was[i]) and near and
                                                            role == "attacker"))
            counts[role, expected] += 1
            if expected != "not in front":
                x, y, pace, face = ref.skill_drive(expected, own[i], own[human, :2],
                                                   own_v[human, :2], ball, ball_v, rules, sk)
                np.testing.assert_allclose(out_f[i, 0, :3], [x, y, pace], atol=1e-6)
                if face is None:
                    assert out_f[i, 0, 3] == NO_FACE
                else:
                    assert abs(ref.wrap(out_f[i, 0, 3] - face)) < 1e-9
    assert set(counts) == {("attacker", "shoot"), ("attacker", "pass"),
                           ("attacker", "redirect"), ("attacker", "strike"),
                           ("attacker", "leave"), ("attacker", "not in front"),
                           ("defender", "pass"), ("defender", "clear"),
                           ("defender", "not in front")}, counts
    assert min(counts.values()) >= 5, counts


def test_lead_point_equals_the_reference_on_reached_and_short_passes():
    rng = np.random.default_rng(14)
    counts = Counter()
    for _ in range(200):
        ball, receiver = rng.uniform(-0.6, 0.6, 2), rng.uniform(-0.6, 0.6, 2)
        velocity = rng.normal(0, 0.4, 2)
        speed = rng.uniform(0.3, 2.0)
        expected = ref.lead_point(ball, receiver, velocity, speed, 0.33, 1.5)
        got = lead_point(*ball, *receiver, *velocity, speed, 0.33, 1.5)
        np.testing.assert_allclose(got, expected, atol=1e-4)
        t = np.linalg.norm(expected - receiver) / max(np.linalg.norm(velocity), 1e-12)
        counts["horizon" if t > 1.5 - 1e-9 or t > speed / 0.33 - 1e-9 else "reached"] += 1
    assert min(counts["horizon"], counts["reached"]) >= 10, counts
    # a still receiver is aimed at; one moving across gets the ball ahead of it
    assert lead_point(0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 1.4, 0.33, 1.5) == (0.5, 0.0)
    x, y = lead_point(0.0, 0.0, 0.5, 0.0, 0.0, 0.5, 1.4, 0.33, 1.5)
    assert x == 0.5 and 0.15 < y < 0.3


def test_rolling_ball_and_reach_time_equal_the_reference():
    rng = np.random.default_rng(21)
    counts = Counter()
    for _ in range(200):
        ball, v = rng.uniform(-0.6, 0.6, 2), rng.normal(0, 0.8, 2)
        t = rng.uniform(0, 6)
        np.testing.assert_allclose(rolling_position(*ball, *v, t, 0.33),
                                   ref.rolling_position(ball, v, t, 0.33), atol=1e-12)
        counts["stopped" if t > np.linalg.norm(v) / 0.33 else "rolling"] += 1
        d = rng.uniform(0, 1.0)
        assert reach_time(d, 5.0, 2.2) == pytest.approx(ref.reach_time(d, 5.0, 2.2), abs=1e-12)
        counts["at pace" if d > 2.2**2 / 10 else "speeding up"] += 1
    assert min(counts.values()) >= 20, counts
    assert rolling_position(0.1, 0.2, 0.0, 0.0, 1.0, 0.33) == (0.1, 0.2)
    # a ball at 1 m/s stops after 1 / (2 x 0.33) m; a robot covers 0.1 m in 0.2 s
    assert rolling_position(0.0, 0.0, 1.0, 0.0, 9.0, 0.33)[0] == pytest.approx(1 / 0.66)
    assert reach_time(0.1, 5.0, 2.2) == pytest.approx(0.2)


def test_meeting_point_equals_the_reference_met_never_and_still(team):
    rng = np.random.default_rng(22)
    counts = Counter()
    sk, horizon = team.skills, team.rules.receive_horizon_s
    c = team.params().view(agents.cooperative.TEAM)[0]
    for _ in range(150):
        robot, ball = rng.uniform(-0.6, 0.6, 2), rng.uniform(-0.6, 0.6, 2)
        v = rng.normal(0, 1.0, 2) if rng.random() < 0.9 else np.zeros(2)
        aim, pace = rng.uniform(-0.8, 0.8, 2), rng.uniform(0.5, 2.5)
        (ex, ey), et = ref.meeting_point(robot, ball, v, aim, pace, sk, horizon)
        gx, gy, gt = meeting_point(*robot, *ball, *v, *aim, pace, c)
        np.testing.assert_allclose([gx, gy, gt], [ex, ey, et], atol=1e-9)
        counts["still" if not v.any() else ("never" if et < 0 else "met")] += 1
    assert min(counts.values()) >= 5, counts


def test_redirect_face_bounces_the_ball_at_the_goal_as_the_reference():
    """The face's normal equals the root-found one, faces the ball, and the bounce law
    (speed along the face kept, e of it across) sends the ball along the wanted line."""
    rng = np.random.default_rng(23)
    e = agents.cooperative.SkillConfig().ball_robot_restitution
    turns = []
    for _ in range(200):
        d, n = (np.array([math.cos(a), math.sin(a)]) for a in rng.uniform(-np.pi, np.pi, 2))
        mx, my, theta = redirect_face(*d, *n, e)
        m_ref, theta_ref = ref.redirect_face(d, n, e)
        assert theta == pytest.approx(theta_ref, abs=1e-12)
        if theta < 1e-6 or theta > np.pi - 1e-3:
            continue  # no turn, or straight back: every normal works or one is exact
        np.testing.assert_allclose([mx, my], m_ref, atol=1e-9)
        assert d @ [mx, my] < 0  # it faces the ball
        out = ref.bounce(d, [mx, my], e)
        assert out @ n == pytest.approx(np.linalg.norm(out), rel=1e-9)
        turns.append(theta)
    assert min(turns) < 0.3 and max(turns) > 2.8  # from near grazing to near head-on


def test_rolls_in_equals_the_reference_in_wide_short_and_away(team):
    rng = np.random.default_rng(24)
    goal = team.params().view(agents.cooperative.TEAM)[0].goal
    counts = Counter()
    for _ in range(300):
        ball = rng.uniform([-0.2, -0.5], [0.74, 0.5])
        aim = np.array([0.8, rng.uniform(-0.4, 0.4)])
        v = (aim - ball) / np.linalg.norm(aim - ball) * rng.uniform(0.05, 1.5)
        if rng.random() < 0.15:
            v = -v
        expected = ref.rolls_in(ball, v, 0.33)
        assert rolls_in(*ball, *v, 0.33, goal.line_x, goal.mouth_m) == expected
        crossing = ball[1] + v[1] / v[0] * (goal.line_x - ball[0]) if v[0] > 0 else None
        counts["in" if expected else "away" if v[0] <= 0 else
               "wide" if abs(crossing) >= goal.mouth_m else "short"] += 1
    assert min(counts.values()) >= 10, counts


def test_drive_to_face_drives_then_turns_a_face_as_the_reference():
    rng = np.random.default_rng(25)
    lim = agents.DriveLimits()
    d = lim.drive()
    counts = Counter()
    for _ in range(200):
        pose = np.r_[rng.uniform(-0.6, 0.6, 2), rng.uniform(-np.pi, np.pi)]
        target = pose[:2] + rng.normal(0, rng.choice([0.01, 0.3]), 2)
        face, speed = rng.uniform(-np.pi, np.pi), rng.uniform(0.5, 2.5)
        expected, branch = ref.drive_to_face(pose, target, face, speed, 0.02)
        got = drive_to_face(*pose, *target, face, speed, d["max_wheel_speed"],
                            d["half_track_gain"], d["slow_radius_m"], 0.02)
        np.testing.assert_allclose(got, expected, atol=1e-12)
        counts[branch] += 1
    assert min(counts.values()) >= 30, counts


def test_team_sense_without_opponents_marks_the_attacked_goal(team):
    own = np.array([[-0.2, 0.0, 0.0], [0.3, 0.2, 0.0], [-0.5, 0.0, 0.0]])
    roles = np.full(3, ROLE_NONE, dtype=np.int64)
    out_i, out_f = sense(team, own, np.zeros((0, 3)), np.array([0.0, 0.0]), np.zeros(2), 0,
                         roles)
    assert out_i[1, K_ROLE] == ROLE_ATTACKER
    gx = ref.GOAL[0]
    # attacker blocking stands in front of the stand-in O_t (the goal) toward R_t
    assert out_f[1, 1, 0] < gx and out_f[1, 1, 0] > gx - 0.13


# ---- scalar laws against the readable forms, every branch --------------------------------
def test_the_way_round_the_ball_equals_the_reference_on_every_branch():
    """push_target with the autonomous robots' round step: on the circle round the ball
    (from inside, on it, from farther out), to the strike spot at the end of the arc or
    round the ball from behind, through once aligned."""
    rng = np.random.default_rng(12)
    counts = Counter()
    step = SkillConfig().round_step_deg
    cases = []
    for _ in range(400):
        ball, aim = rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.8, 0.8, 2)
        cases.append((ball + rng.uniform(0.03, 0.4) * np.array(
            [math.cos(a := rng.uniform(-math.pi, math.pi)), math.sin(a)]), ball, aim))
    for _ in range(20):  # hand-placed: 1.5 cm out (overlapping: the only place the arc
        # ends short of the "behind" test), within half a step of the strike spot
        ball, aim = rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.8, 0.8, 2)
        back = math.atan2(*(ball - aim)[::-1]) + math.radians(rng.uniform(-25, 25))
        cases.append((ball + 0.015 * np.array([math.cos(back), math.sin(back)]), ball, aim))
    for robot, ball, aim in cases:
        expected, branch = ref.push_target(robot, ball, aim, 0.075, 0.15, step)
        got = push_target(*robot, *ball, *aim, 0.075, 0.15, math.radians(step))
        np.testing.assert_allclose(got, expected, atol=1e-12)
        counts[branch] += 1
        if branch == "arc":  # a waypoint on the circle, never nearer the ball
            assert np.linalg.norm(np.asarray(got) - ball) == pytest.approx(0.09)
    assert min(counts[b] for b in ("through", "behind", "behind, round", "arc",
                                   "arc end")) >= 10, counts


def test_detour_and_the_own_line_aim_equal_the_reference_on_every_branch():
    rng = np.random.default_rng(13)
    ways, aims = Counter(), Counter()
    for _ in range(300):
        robot, ball = rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.5, 0.5, 2)
        target = ball + (ball - robot) * rng.uniform(-0.5, 1.5) + rng.normal(0, 0.12, 2)
        got = detour(*robot, *target, *ball, 0.09)
        expected = ref.detour(robot, target, ball, 0.09)
        np.testing.assert_allclose(got, expected, atol=1e-12)
        ways["round" if not np.allclose(expected, target) else "straight"] += 1
    for _ in range(300):
        ball = np.array([rng.uniform(-0.75, -0.55), rng.uniform(-0.6, 0.6)])
        aim = np.array([rng.uniform(-0.2, 0.8), rng.uniform(-0.6, 0.6)])
        x, y, hold = own_line_aim(*ball, *aim, 0.075, FIELD.half_length, FIELD.half_width,
                                  FIELD.half_goal_width + 0.075)
        expected, branch = ref.own_line_aim(ball, aim, 0.075)
        np.testing.assert_allclose([x, y], expected, atol=1e-12)
        assert hold == (branch == "hold")
        aims[branch] += 1
    assert min(ways.values()) >= 30 and len(ways) == 2, ways
    assert min(aims[b] for b in ("aim", "hold", "along the line")) >= 20, aims


def test_push_or_hold_equals_the_reference_on_every_branch():
    """The autonomous robots' push: the push where the strike spot is on the field, the
    way round the present ball to the hold spot in the goal mouth, the push along the
    line farther out."""
    rng = np.random.default_rng(14)
    counts = Counter()
    step = SkillConfig().round_step_deg
    for _ in range(300):
        met = np.array([rng.uniform(-0.75, -0.4), rng.uniform(-0.5, 0.5)])
        now = met + rng.normal(0, 0.04, 2)  # the ball where it is, the push meets it later
        robot = now + rng.uniform(0.05, 0.4) * np.array(
            [math.cos(a := rng.uniform(-math.pi, math.pi)), math.sin(a)])
        aim = np.array([rng.uniform(-0.2, 0.8), rng.uniform(-0.6, 0.6)])
        got = push_or_hold(*robot, *met, *aim, *now, 0.075, 0.15, math.radians(step),
                           FIELD.half_length, FIELD.half_width, FIELD.half_goal_width + 0.075,
                           0.09)
        expected = ref.push_or_hold(robot, met, aim, 0.075, 0.15, 0.09, stay_clear_of=now)
        np.testing.assert_allclose(got, expected, atol=1e-12)
        counts[ref.own_line_aim(met, aim, 0.075)[1]] += 1
    assert min(counts[b] for b in ("aim", "hold", "along the line")) >= 20, counts


def test_push_target_equals_the_reference_on_every_branch():
    rng = np.random.default_rng(11)
    counts = Counter()
    cases = []
    for _ in range(150):  # random placements: mostly "behind" and "around"
        cases.append((rng.uniform(-0.6, 0.6, 2), rng.uniform(-0.6, 0.6, 2),
                      rng.uniform(-0.8, 0.8, 2)))
    for _ in range(30):  # hand-placed: aligned behind the ball, within 2.5 cm of the line
        ball, aim = rng.uniform(-0.5, 0.5, 2), rng.uniform(-0.8, 0.8, 2)
        u = (aim - ball) / np.linalg.norm(aim - ball)
        n = np.array([-u[1], u[0]])
        cases.append((ball - rng.uniform(0.025, 0.2) * u + rng.uniform(-0.02, 0.02) * n,
                      ball, aim))
    for robot, ball, aim in cases:
        for standoff, through in ((0.075, 0.15), (0.06, 0.075)):
            expected, branch = ref.push_target(robot, ball, aim, standoff, through)
            got = push_target(*robot, *ball, *aim, standoff, through)
            np.testing.assert_allclose(got, expected, atol=1e-12)
            counts[branch] += 1
    assert min(counts[b] for b in ("through", "behind", "around")) >= 20, counts
    pose = np.column_stack([[c[0] for c in cases], np.zeros(len(cases))])
    ball, aim = cases[0][1], cases[0][2]  # the vectorised helper loops over the law
    np.testing.assert_allclose(push_targets(pose, ball, aim),
                               [ref.push_target(p, ball, aim)[0] for p in pose], atol=1e-12)


def test_drive_toward_equals_the_reference_forwards_backwards_and_slowing():
    rng = np.random.default_rng(12)
    lim = agents.DriveLimits()
    counts = Counter()
    for _ in range(200):
        pose = np.r_[rng.uniform(-0.6, 0.6, 2), rng.uniform(-np.pi, np.pi)]
        target = pose[:2] + rng.normal(0, rng.choice([0.05, 0.5]), 2)
        speed = rng.uniform(0.2, 2.5)
        expected, branch = ref.go_to_point(pose, target, speed)
        np.testing.assert_allclose(go_to_point(pose, target, lim, speed)[0], expected,
                                   atol=1e-12)
        counts[branch, bool(np.hypot(*(target - pose[:2])) < 0.15)] += 1
    assert len(counts) == 4 and min(counts.values()) >= 10, counts
    # one robot: the scalar law itself (the scripted and opponent ticks call it)
    left, right = drive_toward(0.0, 0.0, 0.0, 0.5, 0.0, 2.0, 2.5, 0.33, 0.15)
    assert left == right == 2.0


def test_stick_to_wheels_equals_the_reference_with_dead_zone_and_kick():
    rng = np.random.default_rng(13)
    lim = agents.DriveLimits()
    counts = Counter()
    for _ in range(200):
        pose = np.r_[rng.uniform(-0.6, 0.6, 2), rng.uniform(-np.pi, np.pi)]
        stick = rng.normal(0, rng.choice([0.005, 0.01, 1.5]), 2)  # some inside 2 cm/s
        kick = bool(rng.random() < 0.2)
        expected, branch = ref.teleop(pose, stick, kick)
        np.testing.assert_allclose(
            stick_to_wheels(pose[2], *stick, kick, 2.5, 0.5 * 0.055 * 12.0, 0.02), expected,
            atol=1e-12)
        np.testing.assert_allclose(teleop_to_wheels(pose, stick, lim, kick=kick)[0], expected,
                                   atol=1e-12)
        counts[branch] += 1
    assert min(counts[b] for b in ("dead zone", "kick", "drive")) >= 10, counts


def test_team_view_turn_equals_the_reference():
    rng = np.random.default_rng(5)
    pose = np.c_[rng.uniform(-0.8, 0.8, (6, 2)), rng.uniform(-np.pi, np.pi, 6)]
    pose[0, 2], pose[1, 2], pose[2, 2] = 0.0, np.pi, -np.pi  # the wrap's edges
    obs = {"robot_pose": pose, "robot_velocity": rng.normal(size=(6, 3)),
           "ball_position": rng.normal(size=2), "ball_velocity": rng.normal(size=2),
           "score": np.array([2.0, 1.0]), "time_left": np.array([30.0])}
    view = team_view(obs, "opponent", 3)
    p, v, b, bv = ref.turn(pose, obs["robot_velocity"], obs["ball_position"],
                           obs["ball_velocity"])
    np.testing.assert_array_equal(view.own_pose, p[3:])
    np.testing.assert_array_equal(view.other_pose, p[:3])
    np.testing.assert_array_equal(view.own_velocity, v[3:])
    np.testing.assert_array_equal(view.ball_position, b)
    np.testing.assert_array_equal(view.ball_velocity, bv)
    assert view.score == (1, 2) and view.time_left == 30.0
    assert (np.abs(view.own_pose[:, 2]) <= np.pi).all()
    list_obs = {k: np.asarray(v).tolist() for k, v in obs.items()}  # plain lists work too
    np.testing.assert_array_equal(team_view(list_obs, "opponent", 3).own_pose, view.own_pose)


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
    keeper, _ = ref.go_to_point(own[1], [-0.69, 0.1], 0.8, lim.track_width_m,
                                lim.max_wheel_speed)
    np.testing.assert_allclose(wheels[1], keeper, atol=1e-12)
    # the chaser (robot 0, behind the ball) heads for the ball's far side, forward
    assert wheels[0].mean() > 1.0
    # the supporter (robot 2) drives to 0.3 m behind the ball, in the lane
    support, _ = ref.go_to_point(own[2], [0.0, -0.33], 2.2, lim.track_width_m,
                                 lim.max_wheel_speed)
    np.testing.assert_allclose(wheels[2], support, atol=1e-12)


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


@pytest.mark.parametrize("n_other", [3, 2])
def test_operator_acts_on_what_it_saw_reaction_s_ago(n_other):
    """A delayed operator's stick at tick t is an immediate one's at t - delay (same
    heading, no hand noise): the ring buffer of its view, also against fewer opponents."""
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
        other = np.column_stack([rng.uniform(-0.5, 0.5, (n_other, 2)), np.zeros(n_other)])
        ball = own[0, :2] + rng.normal(0, 0.08, 2)  # often held, sometimes not
        frames.append((own, other, ball))
    late_out, late_intent = [], []
    for f in frames:
        late_out.append(late.act(*f))
        late_intent.append(late.intent)
    now_out, now_intent = [], []
    for f in [frames[0]] * delay + frames:
        now_out.append(now.act(*f))
        now_intent.append(now.intent)
    np.testing.assert_allclose(late_out, now_out[:len(late_out)], atol=1e-12)
    assert late_intent == now_intent[:len(late_intent)]
    assert "chase" in late_intent and len(set(late_intent)) >= 2  # held and not held
    assert set(late_intent) <= set(INTENTS)


class _PlainOperator:
    """A simulated operator behind the plain protocol (``act`` without velocities, as a
    person's: irss_mj.play), given the view's velocities by the test."""

    def __init__(self, inner: SimulatedOperator) -> None:
        self.inner, self.velocity = inner, None

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def act(self, own, other, ball):
        return self.inner.act(own, other, ball, self.velocity)


def test_the_fused_operator_and_sense_call_equals_the_separate_calls():
    """team_think (the simulated operator's tick and team_sense in one compiled call)
    gives the same wheels, roles, intents and Q-tables over a game as the operator's
    own act followed by team_sense (the plain-protocol path)."""
    from irss_mj import tasks

    env = tasks.load("match", random=3, game_seconds=4.0, sensing="ideal")
    limits = agents.DriveLimits.from_geometry(env.physics.robot_geometry)
    fused, plain = agents.make_team("learning", limits), agents.make_team("learning", limits)
    opponent = agents.make_team("opponent_balanced", limits)
    for team in (fused, plain):
        team.reset(3, seed=4)
    plain.operator = _PlainOperator(plain.operator)
    opponent.reset(3, seed=5)
    ts = env.reset()
    intents, roles = Counter(), Counter()
    for _ in range(200):
        av, ov = team_view(ts.observation, "ally", 3), team_view(ts.observation, "opponent", 3)
        plain.operator.velocity = av.own_velocity
        wheels = fused.act(av)
        np.testing.assert_array_equal(plain.act(av), wheels)
        assert plain.operator.intent == fused.operator.intent
        assert [r.role for r in plain.robots] == [r.role for r in fused.robots]
        intents[fused.operator.intent] += 1
        roles.update(r.role for r in fused.robots)
        ts = env.step(np.concatenate([wheels, opponent.act(ov)]))
        av = team_view(ts.observation, "ally", 3)
        for team in (fused, plain):
            team.observe(av, ts.reward or 0.0)
    for role in agents.ACTIONS:
        for a, b in zip(fused.tables[role].items(), plain.tables[role].items(), strict=True):
            np.testing.assert_array_equal(a, b)
    assert len(intents) >= 2 and roles["attacker"] and roles["defender"]
    assert sum(len(t) for t in fused.tables.values()) > 0  # it learned something


def test_operator_noise_is_seeded_and_skill_scaled():
    def sticks(skill, seed):
        op = SimulatedOperator(OperatorStyle(skill=skill, reaction_s=0.0))
        op.reset(np.random.default_rng(seed))
        op.robot = 0
        own = np.array([[0.0, 0.0, 0.0], [0.3, 0.3, 0.0]])
        return np.array([op.act(own, np.zeros((0, 3)), np.array([0.4, 0.0]))
                         for _ in range(1100)])  # > one pre-drawn block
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
    human = own[team.operator.robot, :2]
    assert np.hypot(*(before[attacker, wait, :2] - human)) == pytest.approx(0.35)
    assert np.hypot(*(team._sense_f[attacker, wait, :2] - human)) == pytest.approx(0.5)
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


def test_team_views_are_the_two_team_views():
    """team_views (the game loop's one call per tick) is team_view of each team."""
    rng = np.random.default_rng(8)
    pose = np.c_[rng.uniform(-0.8, 0.8, (6, 2)), rng.uniform(-np.pi, np.pi, 6)]
    obs = {"robot_pose": pose, "robot_velocity": rng.normal(size=(6, 3)),
           "ball_position": rng.normal(size=2), "ball_velocity": rng.normal(size=2),
           "score": np.array([3.0, 1.0]), "time_left": np.array([12.5]),
           "ball_contact": np.array([4.0])}
    ally, opponent = team_views(obs, 3)
    for got, team in ((ally, "ally"), (opponent, "opponent")):
        want = team_view(obs, team, 3)
        assert got.team == want.team == team
        for field in ("own_pose", "own_velocity", "other_pose", "other_velocity",
                      "ball_position", "ball_velocity"):
            np.testing.assert_array_equal(getattr(got, field), getattr(want, field))
        assert (got.score, got.time_left, got.ball_contact) == (
            want.score, want.time_left, want.ball_contact)
    assert ally.ball_contact == -1 and opponent.ball_contact == 1  # robot 4: opponent 1


def test_the_task_s_observation_reads_as_its_entries_do():
    """The soccer task's observation carries its score, time left and ball contact as
    Python numbers (``Observation.numbers``), which team_views reads instead of the
    arrays: the views equal those of the same entries in a plain dict, in a game with
    ball contacts, the clock running and a score (set by hand halfway, so that the
    check does not hang on a goal being scored)."""
    from irss_mj import tasks
    from irss_mj.match import Game

    env = tasks.load("match", random=2, game_seconds=20.0, sensing="physical")
    game = Game(env, agents.make_team("learning"), agents.make_team("opponent_balanced"), 2)
    ts = game.reset()
    seen = Counter()
    while not game.over:
        if game.steps == 600:
            env.task.stats.goals.update(ally=2, opponent=1)
        obs = ts.observation
        assert isinstance(obs, tasks.soccer.Observation)
        plain = {k: v.copy() for k, v in obs.items()}
        for got, want in zip(team_views(obs, 3), team_views(plain, 3), strict=True):
            for field in TeamObservation._fields:
                np.testing.assert_array_equal(getattr(got, field), getattr(want, field))
            assert type(got.score[0]) is int and type(got.ball_contact) is int
        seen["contact"] += obs.numbers[3] >= 0
        seen["scored"] += sum(obs.numbers[:2]) > 0
        ts = game.step()
    assert seen["contact"] > 0 and seen["scored"] > 0
