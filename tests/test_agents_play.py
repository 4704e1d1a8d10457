"""Agents in physics: teleoperation, the simulated operator, teams playing whole games."""

import json

import numpy as np
import pytest
import reference_agents as ref

from irss_mj import agents, tasks
from irss_mj.agents.operator import OperatorStyle, SimulatedOperator
from irss_mj.agents.skills import SkillConfig
from irss_mj.agents.teleop import teleop_to_wheels
from irss_mj.match import play_match


@pytest.fixture(scope="module")
def one_v_one():
    return tasks.load("match", n_ally=1, n_opponent=1, random=0, game_seconds=60.0,
                      free_ball_seconds=60.0, sensing="ideal")


@pytest.mark.parametrize("heading_deg", [0, 90, 180, -135, 37])
@pytest.mark.parametrize("direction_deg", [0, 90, -150])
def test_teleoperation_follows_the_field_direction_whatever_the_heading(
        one_v_one, heading_deg, direction_deg):
    env = one_v_one
    p = env.physics
    env.reset()
    p.set_robot_poses([[-0.3, 0.0, np.radians(heading_deg)], [0.6, 0.55, 0.0]])
    p.set_ball([0.6, -0.5])
    p.forward()
    limits = agents.DriveLimits.from_geometry(p.robot_geometry)
    stick = 0.6 * np.array([np.cos(np.radians(direction_deg)), np.sin(np.radians(direction_deg))])
    start = p.robot_pose()[0, :2].copy()
    for _ in range(30):  # 0.5 s
        command = np.zeros((2, 2))
        command[0] = teleop_to_wheels(p.robot_pose()[:1], stick[None], limits)[0]
        env.step(command)
    moved = p.robot_pose()[0, :2] - start
    distance = np.linalg.norm(moved)
    assert distance > 0.12  # it went somewhere (0.6 m/s for 0.5 s, less the turn)
    cos = moved @ stick / (distance * np.linalg.norm(stick))
    assert cos > np.cos(np.radians(20)), (heading_deg, direction_deg, moved)
    # after the turn it moves along the stick at close to the commanded speed
    v = p.robot_velocity()[0, :2]
    assert np.linalg.norm(v - stick) < 0.15


def test_teleoperation_respects_wheel_limits_and_kick():
    limits = agents.DriveLimits()
    pose = np.array([[0.0, 0.0, 0.3], [0.1, 0.2, -2.0]])
    wheels = teleop_to_wheels(pose, np.array([[9.0, 9.0], [0.0, -5.0]]), limits)
    assert np.all(np.abs(wheels) <= limits.max_wheel_speed + 1e-12)
    kick = teleop_to_wheels(pose[:1], np.array([[0.1, 0.0]]), limits, kick=True)
    soft = teleop_to_wheels(pose[:1], np.array([[0.1, 0.0]]), limits)
    assert np.abs(kick).max() > 5 * np.abs(soft).max()
    assert np.all(teleop_to_wheels(pose, np.zeros((2, 2)), limits) == 0)


def test_operator_takes_the_robot_nearest_the_ball_with_hysteresis():
    op = SimulatedOperator(OperatorStyle(switch_margin_m=0.05, switch_hold_s=0.1))
    op.reset(np.random.default_rng(0))
    assert op.select(np.array([0.5, 0.2, 0.9])) == 1
    assert op.select(np.array([0.5, 0.22, 0.19])) == 1  # 3 cm nearer: inside the margin
    picks = [op.select(np.array([0.5, 0.3, 0.1])) for _ in range(8)]
    assert picks[0] == 1 and picks[-1] == 2  # switched after the hold time


def test_operator_passes_when_the_path_is_blocked_and_dribbles_when_clear():
    op = SimulatedOperator(OperatorStyle(reaction_s=0.0, aggression=0.0))
    op.reset(np.random.default_rng(0))
    own = np.array([[0.0, 0.0, 0.0], [0.2, 0.3, 0.0], [-0.5, 0.0, 0.0]])
    ball = np.array([0.06, 0.0])
    op.select(np.hypot(*(own[:, :2] - ball).T))
    op.act(own, np.array([[0.0, -0.5, 0.0]]), ball)
    assert op.intent == "dribble"
    op.act(own, np.array([[0.4, 0.0, 0.0]]), ball)
    assert op.intent == "pass"
    # a pass-first operator passes even on a clear path; a style change switches it off
    op.set_style(OperatorStyle(reaction_s=0.0, pass_bias=1.0))
    op.act(own, np.array([[0.0, -0.5, 0.0]]), ball + 0.5)  # lose the ball ...
    op.act(own, np.array([[0.0, -0.5, 0.0]]), ball)  # ... and win it back
    assert op.intent == "pass"


def test_operator_leaves_the_robot_it_passed_to_alone_for_its_grace_time():
    """Extension: after a pass the receiver stays autonomous for pass_grace_s, then the
    operator may take it (here it is nearest the ball all along)."""
    op = SimulatedOperator(OperatorStyle(reaction_s=0.0, switch_hold_s=0.0,
                                         pass_grace_s=0.5))
    op.reset(np.random.default_rng(0))
    own = np.array([[0.0, 0.0, 0.0], [0.3, 0.1, 0.0], [-0.5, 0.0, 0.0]])
    blocker = np.array([[0.4, 0.0, 0.0]])
    ball = np.array([0.06, 0.0])
    op.select(np.hypot(*(own[:, :2] - ball).T))
    op.act(own, blocker, ball)
    assert op.robot == 0 and op.intent == "pass"
    ball = np.array([0.28, 0.1])  # the pass arrives at robot 1
    taken = []
    for _ in range(60):
        taken.append(op.select(np.hypot(*(own[:, :2] - ball).T)))
        op.act(own, blocker, ball)
    first = taken.index(1)  # 0.5 s = 30 ticks of grace, counted from the first tick away
    assert taken[:first] == [0] * first and 29 <= first <= 31
    assert set(taken[first:]) == {1}


def test_operator_pass_is_a_strike_then_a_release():
    """Extension: lined up, the operator drives through the ball for pass_strike_s, then
    lets the stick go (its robot stops); once the ball is away it holds for the grace
    time, then plays again; a ball that never left is lined up for again."""
    style = OperatorStyle(reaction_s=0.0, skill=1.0, pass_grace_s=0.5)
    op = SimulatedOperator(style)
    op.reset(np.random.default_rng(0))
    own = np.array([[0.0, 0.0, 0.0], [0.4, 0.1, 0.0]])
    blocker = np.array([[0.4, 0.0, 0.0]])  # the path to the goal is blocked: pass
    ball = np.array([0.06, 0.0])
    strike = round(style.pass_strike_s / op.dt)
    seen = []
    for _ in range(strike + 3):
        op.select(np.hypot(*(own[:, :2] - ball).T))
        wheels = op.act(own, blocker, ball)
        seen.append((op.intent, wheels))
    assert all(i == "pass" and abs(w).max() > 0.5 for i, w in seen[:strike - 1])
    assert all(i == "release" and not w.any() for i, w in seen[strike:])
    # the ball away: held for the grace time (robot 1 spared), then it chases again
    ball = np.array([0.3, 0.4])
    held = []
    for _ in range(round(style.pass_grace_s / op.dt) + 5):
        op.select(np.hypot(*(own[:, :2] - ball).T))
        wheels = op.act(own, blocker, ball)
        held.append(op.intent == "release" and not wheels.any())
    grace = round(style.pass_grace_s / op.dt)
    assert all(held[:grace - 1]) and not any(held[grace + 1:])
    assert op.intent == "chase" and op.robot == 0
    # a strike that never moved the ball: after the strike and the grace it lines up anew
    op.reset(np.random.default_rng(0))
    ball = np.array([0.06, 0.0])
    intents = []
    for _ in range(strike + grace + 5):
        op.select(np.hypot(*(own[:, :2] - ball).T))
        op.act(own, blocker, ball)
        intents.append(op.intent)
    assert intents[strike] == "release" and intents[-1] == "pass"


def test_operator_pass_leads_a_moving_teammate():
    """Extension: the pass aims where the teammate will be (its velocity as seen; the ball
    leaving the strike at its pace): the robot drives toward the push law's point for that
    aim (the readable forms in tests/reference_agents.py), straight through for a still
    teammate ahead, round to the far side of the ball for one moving across."""
    sk = SkillConfig()

    def first_pass(mate_velocity):
        op = SimulatedOperator(OperatorStyle(reaction_s=0.0, skill=1.0))
        op.reset(np.random.default_rng(0))
        own = np.array([[0.0, 0.0, 0.0], [0.4, 0.0, 0.0], [-0.5, 0.3, 0.0]])
        ball = np.array([0.06, 0.0])
        op.select(np.hypot(*(own[:, :2] - ball).T))
        velocity = np.zeros((3, 3))
        velocity[1, :2] = mate_velocity
        wheels = op.act(own, np.array([[0.3, -0.05, 0.0]]), ball, velocity)
        assert op.intent == "pass"
        aim = ref.lead_point(ball, own[1, :2], velocity[1, :2], sk.strike_ball_speed_mps,
                             sk.ball_deceleration_mps2, sk.lead_horizon_s)
        target, branch = ref.push_target(own[0], ball, aim, sk.standoff_m, sk.through_m)
        return wheels, target, branch

    wheels, target, branch = first_pass([0.0, 0.0])
    assert branch == "through" and target[1] == pytest.approx(0.0, abs=1e-12)
    assert wheels[0] == pytest.approx(wheels[1])  # straight at it
    for vy in (0.5, -0.5):
        wheels, target, branch = first_pass([0.0, vy])
        assert branch == "behind" and np.sign(target[1]) == -np.sign(vy)
        # it turns toward that point (heading 0: + y is a left turn, right wheel faster)
        assert np.sign(wheels[1] - wheels[0]) == np.sign(target[1])


def test_style_schedule_changes_the_operator_between_games():
    late = OperatorStyle(aggression=1.0, pass_bias=0.0)
    team = agents.make_team("learning", operator_style=OperatorStyle(pass_bias=1.0),
                            style_schedule=[(2, late)])
    for game in range(3):
        team.reset(3, seed=game)
        assert (team.operator.style == late) == (game >= 2)
        team.end_game({})


@pytest.mark.parametrize("opponent", agents.OPPONENT_NAMES)
def test_learning_team_plays_games_against_every_opponent(opponent):
    env = tasks.load("match", random=3, game_seconds=8.0, sensing="ideal")
    team = agents.make_team("learning")
    for game in range(2):
        result = play_match(env, team, agents.make_team(opponent), seed=game)
        assert result.steps == 8 * 60
    assert team.games_played == 2 and len(team.game_log) == 2
    log = team.game_log[-1]
    assert sum(sum(c) for c in log["started"].values()) > 0
    # the tables carry over from game to game
    assert log["q_states"]["attacker"] >= team.game_log[0]["q_states"]["attacker"]
    assert len(team.tables["attacker"]) + len(team.tables["defender"]) > 0
    # every learned action ended in an eq. (1) update: none dropped
    for role, counts in log["learning"].items():
        assert counts["dropped"] == 0, (role, counts)
        assert counts["evaluations"] == sum(log["started"][role]) > 0
        assert sum(counts["ended"].values()) == counts["evaluations"]
        assert counts["states"] == len(team.tables[role])
    scored = [g["team"] for g in log["goal_log"]]
    assert (scored.count("ally"), scored.count("opponent")) == (result.score["ally"],
                                                                 result.score["opponent"])


@pytest.mark.slow
@pytest.mark.parametrize("opponent", agents.OPPONENT_NAMES)
def test_learning_team_plays_full_two_minute_games(opponent):
    env = tasks.load("match", random=4)
    team = agents.make_team("learning")
    result = play_match(env, team, agents.make_team(opponent), seed=0)
    assert result.steps == 120 * 60


def test_two_v_two_operator_and_attacker_only():
    env = tasks.load("match_2v2", random=1, game_seconds=6.0)  # sensed poses
    team = agents.make_team("learning")
    play_match(env, team, agents.make_team("opponent_defensive"), seed=1)
    assert sum(team.game_log[-1]["started"]["defender"]) == 0
    assert sum(team.game_log[-1]["started"]["attacker"]) > 0


def test_seeded_games_are_reproducible():
    def run():
        env = tasks.load("match", random=5, game_seconds=6.0, sensing="ideal")
        team = agents.make_team("learning")
        r = play_match(env, team, agents.make_team("opponent_aggressive"), seed=9)
        states, q, _ = team.tables["defender"].items()
        return r.stats["ball_time"], r.stats["possession"], states, q

    a, b = run(), run()
    assert a[0] == b[0] and a[1] == b[1]
    assert np.array_equal(a[2], b[2]) and np.array_equal(a[3], b[3])


def test_baseline_does_not_learn():
    env = tasks.load("match", random=2, game_seconds=6.0, sensing="ideal")
    team = agents.make_team("baseline")
    play_match(env, team, agents.make_team("scripted"), seed=0)
    assert len(team.tables["attacker"]) == 0 and len(team.tables["defender"]) == 0
    assert sum(sum(c) for c in team.game_log[-1]["started"].values()) > 0


def test_unknown_team_lists_the_known_ones():
    with pytest.raises(ValueError, match="known teams: .*learning.*opponent_defensive"):
        agents.make_team("nobody")


def test_cli_learning_match_saves_and_reloads_its_qtables(tmp_path, capsys):
    from irss_mj import cli

    path = tmp_path / "q.npz"
    args = ["match", "--ally", "learning", "--opponent", "opponent_balanced", "--seconds", "3",
            "--qtable", str(path), "--json"]
    assert cli.main(args) == 0
    first = json.loads(capsys.readouterr().out)
    assert path.exists() and first["qtable"]["memory_bytes"] > 0
    assert cli.main(args) == 0  # loads the file, learns more, saves again
    second = json.loads(capsys.readouterr().out)
    for role in ("attacker", "defender"):
        assert second["qtable"]["states"][role] >= first["qtable"]["states"][role]
        counts = second["learning"][role]
        assert counts["dropped"] == 0 and counts["states"] == second["qtable"]["states"][role]
    assert second["sensing"] == "physical" and isinstance(second["goal_log"], list)


def test_cli_match_ideal_sensing_reports_the_goal_log(capsys):
    from irss_mj import cli

    assert cli.main(["match", "--ally", "learning", "--opponent", "opponent_aggressive",
                     "--seconds", "12", "--seed", "1", "--sensing", "ideal", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["sensing"] == "ideal"
    assert len(out["goal_log"]) == out["score"]["ally"] + out["score"]["opponent"]
    for goal in out["goal_log"]:
        assert goal["team"] in ("ally", "opponent") and 0 < goal["time_s"] <= 12
        assert goal["last_touch"] in ("operator", "attacker", "defender", "opponent", "none")


@pytest.mark.parametrize("args,needle", [
    (["--ally", "learning", "--qtable", "CORRUPT"], "not a readable Q-table file"),
    (["--ally", "scripted", "--qtable", "CORRUPT"], "needs a learning ally team"),
    (["--opponent", "nobody"], "--opponent: unknown team 'nobody'"),
    (["--sensing", "perfect"], "--sensing: 'perfect' is not ideal or physical"),
])
def test_cli_bad_team_or_qtable_is_one_line_and_exit_2(tmp_path, capsys, args, needle):
    from irss_mj import cli

    bad = tmp_path / "bad.npz"
    bad.write_text("not a q-table")
    args = [str(bad) if a == "CORRUPT" else a for a in args]
    assert cli.main(["match", "--seconds", "1", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err and "Traceback" not in err


def test_go_to_pose_arrives_at_the_pose(one_v_one):
    env = one_v_one
    p = env.physics
    env.reset()
    p.set_robot_poses([[-0.4, -0.3, 2.5], [0.6, 0.55, 0.0]])
    p.set_ball([0.6, -0.5])
    p.forward()
    limits = agents.DriveLimits.from_geometry(p.robot_geometry)
    target = np.array([[0.1, 0.2, np.pi / 2]])
    for _ in range(150):  # 2.5 s
        command = np.zeros((2, 2))
        command[0] = agents.go_to_pose(p.robot_pose()[:1], target, limits, speed=1.0)[0]
        env.step(command)
    pose = p.robot_pose()[0]
    assert np.hypot(*(pose[:2] - target[0, :2])) < 0.03
    error = (pose[2] - target[0, 2] + np.pi / 2) % np.pi - np.pi / 2  # either face
    assert abs(error) < np.radians(15)


def test_team_commands_stay_inside_the_wheel_limits():
    rng = np.random.default_rng(7)
    limits = agents.DriveLimits(max_wheel_speed=1.5)
    for name in ("learning", "baseline", *agents.OPPONENT_NAMES):
        team = agents.make_team(name, limits)
        team.reset(3, seed=0)
        for _ in range(60):
            own = np.column_stack([rng.uniform(-0.7, 0.7, (3, 2)), rng.uniform(-4, 4, 3)])
            other = np.column_stack([rng.uniform(-0.7, 0.7, (3, 2)), rng.uniform(-4, 4, 3)])
            obs = agents.TeamObservation("ally", own, rng.normal(0, 0.3, (3, 3)), other,
                                         np.zeros((3, 3)), rng.uniform(-0.7, 0.7, 2),
                                         rng.normal(0, 1, 2), (0, 0), 60.0)
            wheels = team.act(obs)
            assert wheels.shape == (3, 2)
            assert np.all(np.abs(wheels) <= 1.5 + 1e-9), name


def test_skills_study_quick_reports_rates_with_intervals(tmp_path):
    from experiments.__main__ import main

    assert main(["skills", "--out", str(tmp_path), "--quick", "--trials", "3"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key, target in (("pass_completion", 0.8), ("one_timer_goal_rate", 0.6)):
        r = summary[key]
        assert r["trials"] == 3 and r["target"] == target
        assert r["rate"] == r["successes"] / 3
        assert 0 <= r["ci_low"] <= r["rate"] <= r["ci_high"] <= 1
        assert r["ci_high"] - r["ci_low"] > 0.3  # three trials cannot pin a rate down
    assert sum(summary["one_timer_outcomes"].values()) == 3


def test_wilson_interval_of_known_proportions():
    from scipy.stats import binomtest

    from experiments.skills import wilson

    for k, n in ((80, 100), (3, 8), (0, 10), (10, 10)):
        ci = binomtest(k, n).proportion_ci(method="wilson")
        assert wilson(k, n) == pytest.approx((ci.low, ci.high), abs=1e-8)


def test_fixed_policy_team_only_starts_its_actions():
    from experiments.headroom import FixedPolicyTeam

    env = tasks.load("match", random=2, game_seconds=6.0, sensing="ideal")
    team = FixedPolicyTeam(attacker="wait_for_pass", defender="blocking")
    play_match(env, team, agents.make_team("opponent_balanced"), seed=2)
    started = team.game_log[-1]["started"]
    assert started["attacker"][0] == started["attacker"][2] == 0 < started["attacker"][1]
    assert started["defender"][1] == started["defender"][2] == 0 < started["defender"][0]
    assert len(team.tables["attacker"]) == len(team.tables["defender"]) == 0  # no learning


@pytest.mark.slow  # about 35 s on the loaded 2-core box; the tests above and below stay
def test_headroom_quick_reports_every_policy_with_intervals(tmp_path):
    from experiments.__main__ import main

    assert main(["headroom", "--out", str(tmp_path), "--quick", "--seconds", "2"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    policies = summary["policies"]
    assert len(policies) == 10 and "uniform" in policies
    assert summary["best_fixed"] in policies and summary["best_fixed"] != "uniform"
    for p in policies.values():
        assert p["games"] == 1 and p["ci_low"] <= p["goal_difference"] <= p["ci_high"]
    assert summary["dropped"] == 0
    best = policies[summary["best_fixed"]]["goal_difference"]
    assert all(best >= v["goal_difference"] for k, v in policies.items() if k != "uniform")


def test_headroom_interval_is_the_t_interval_of_the_mean():
    from scipy.stats import ttest_1samp

    from irss_mj.stats import mean_interval as interval

    games = [1, -2, 0, 3, 1, -1, 2]
    mean, low, high = interval(games)
    ci = ttest_1samp(games, 0.0).confidence_interval(0.95)
    assert mean == pytest.approx(np.mean(games))
    assert (low, high) == pytest.approx((ci.low, ci.high), abs=1e-12)
    assert interval([2]) == (2.0, 2.0, 2.0)
