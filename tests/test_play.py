"""Human play: keyboard and gamepad to field-frame joystick, the person's robot driven
through ground-frame teleoperation, on-line strategy switches, and the viewer session
itself under Xvfb."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from irss_mj import cli, play, tasks
from irss_mj.agents import make_team
from irss_mj.agents.motion import DriveLimits
from irss_mj.agents.observation import team_view

RIGHT, LEFT, UP, DOWN = play.KEY_RIGHT, play.KEY_LEFT, play.KEY_UP, play.KEY_DOWN


def test_arrow_and_wasd_keys_move_the_stick_in_field_coordinates():
    for right, up in ((RIGHT, UP), (play.KEY_D, play.KEY_W), (play.KEY_KP_6, play.KEY_KP_8)):
        js = play.KeyboardJoystick(speed=1.0)
        assert js.press(right) == "move"
        c = js.command()
        assert (c.vx, c.vy, c.kick) == (1.0, 0.0, False)
        js.press(up)  # diagonal: same speed, 45 degrees
        c = js.command()
        assert c.vx == pytest.approx(np.sqrt(0.5)) and c.vy == pytest.approx(np.sqrt(0.5))


def test_stick_is_notched_opposite_keys_step_through_zero():
    js = play.KeyboardJoystick(speed=2.0)
    js.press(RIGHT)
    js.press(RIGHT)  # key repeat while held: stays at full deflection
    assert js.command().vx == 2.0
    js.press(LEFT)
    assert js.command().vx == 0.0
    js.press(LEFT)
    assert js.command().vx == -2.0
    js.press(DOWN)
    js.press(play.KEY_END)  # stop
    c = js.command()
    assert (c.vx, c.vy) == (0.0, 0.0)


def test_kick_lasts_kick_s_along_the_last_direction():
    js = play.KeyboardJoystick(speed=1.0, kick_s=0.3)
    js.press(UP)
    js.press(play.KEY_END)
    assert js.press(play.KEY_ENTER, now_s=10.0) == "kick"
    c = js.command(10.1)
    assert c.kick and (c.vx, c.vy) == (0.0, 1.0)  # at rest: kicks the way it last drove
    assert not js.command(10.31).kick


def test_robot_and_strategy_keys_cycle():
    js = play.KeyboardJoystick(n_robots=3, n_strategies=len(play.STRATEGIES))
    assert [js.press(play.KEY_PAGE_DOWN) and js.robot for _ in range(3)] == [1, 2, 0]
    js.press(play.KEY_PAGE_UP)
    assert js.robot == 2
    seen = [js.strategy]
    for _ in play.STRATEGIES:
        assert js.press(play.KEY_HOME) == "strategy"
        seen.append(js.strategy)
    assert seen == [*range(len(play.STRATEGIES)), 0]
    assert js.press(ord("Q")) is None  # not ours: the viewer's


def test_gamepad_stick_dead_zone_and_screen_y():
    c = play.gamepad_command([0.05, -0.05], [0], speed=1.0)
    assert (c.vx, c.vy, c.kick) == (0.0, 0.0, False)
    c = play.gamepad_command([0.0, -1.0], [1], speed=1.5)  # stick pushed away: +y
    assert (c.vx, c.vy, c.kick) == (0.0, 1.5, True)
    c = play.gamepad_command([1.0, 1.0], [], speed=1.0)  # corners clipped to the circle
    assert np.hypot(c.vx, c.vy) == pytest.approx(1.0)


def test_human_operator_drives_through_ground_frame_teleoperation():
    js = play.KeyboardJoystick(speed=1.0)
    operator = play.HumanOperator(js, DriveLimits(), clock=lambda: 0.0)
    own = np.array([[0.0, 0.0, 0.0], [0.3, 0.2, np.pi / 2]])
    js.press(RIGHT)
    assert operator.select(np.ones(2)) == 0
    left, right = operator.act(own, own[:0], np.zeros(2))
    assert left == pytest.approx(right) and left > 0.5  # facing +x: straight ahead
    js.press(play.KEY_PAGE_DOWN)  # robot 1 faces +y: +x is to its right, it turns right
    assert operator.select(np.ones(2)) == 1
    left, right = operator.act(own, own[:0], np.zeros(2))
    assert left > right


def test_the_person_replaces_the_simulated_operator_and_drives_the_robot():
    env = tasks.load("match", random=0, game_seconds=5)
    limits = DriveLimits.from_geometry(env.physics.robot_geometry)
    js = play.KeyboardJoystick(speed=1.0)
    js.press(play.KEY_PAGE_DOWN)
    js.press(UP)  # drive robot 1 up the field (+y)
    team = play.human_team(make_team("learning", limits),
                           play.HumanOperator(js, limits, clock=lambda: 0.0))
    assert team.operator.robot == 0 and js.robot == 1
    opponent = make_team("scripted", limits)
    team.reset(3, 0)
    opponent.reset(3, 1)
    ts = env.reset()
    start = env.physics.robot_pose()[1].copy()
    goals = env.task.stats.goals
    played = 0
    while played < 90:
        played += 1
        action = np.vstack([team.act(team_view(ts.observation, "ally", 3)),
                            opponent.act(team_view(ts.observation, "opponent", 3))])
        before = sum(goals.values())
        pose = env.physics.robot_pose()[1].copy()
        ts = env.step(action)
        if sum(goals.values()) != before:  # a goal restarts play at a kickoff: judge before it
            break
        pose = env.physics.robot_pose()[1].copy()
    assert played > 60  # a second of driving at least
    moved = pose[:2] - start[:2]
    assert team.operator.robot == 1
    assert moved[1] > 0.3 and abs(moved[0]) < 0.5 * moved[1]


def test_scripted_team_gets_a_human_robot_by_override():
    js = play.KeyboardJoystick(speed=1.0)
    team = play.human_team(make_team("scripted"), play.HumanOperator(js, DriveLimits()))
    assert isinstance(team, play.HumanOnTeam) and team.controlled_robot == 0
    env = tasks.load("match", random=0, game_seconds=2)
    ts = env.reset()
    team.reset(3, 0)
    wheels = team.act(team_view(ts.observation, "ally", 3))
    assert np.all(wheels[0] == 0.0)  # stick at rest: the person's robot waits


def test_strategy_switch_changes_the_learning_team_on_line():
    team = make_team("learning")
    random_play = next(s for s in play.STRATEGIES if not s.learning)
    assert play.apply_strategy(team, random_play)
    assert team.learning is False and team.actions is random_play.actions
    assert play.apply_strategy(team, play.STRATEGIES[0]) and team.learning is True
    assert not play.apply_strategy(make_team("scripted"), play.STRATEGIES[0])


def test_play_without_a_display_says_so_and_exits_2(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert cli.main(["play", "--seconds", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "display" in err


def test_play_rejects_an_unknown_team(capsys):
    assert cli.main(["play", "--ally", "nobody"]) == 2
    assert "known teams" in capsys.readouterr().err


@pytest.mark.skipif(shutil.which("xvfb-run") is None,
                    reason="Xvfb is not installed (make test installs xvfb and xauth as root)")
def test_play_runs_a_few_seconds_under_xvfb():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    play_cmd = f"{sys.executable} -m irss_mj.cli play --seconds 4"
    keys = ""
    if shutil.which("xdotool"):  # press keys in the viewer window as a person would
        keys = ("sleep 2; xdotool search --sync --onlyvisible --name MuJoCo windowfocus --sync "
                "key Right Up Page_Down Home Return >/dev/null 2>&1;")
    proc = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1024x768x24", "sh", "-c",
                           f"{play_cmd} & {keys} wait"],
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout.strip()
    assert out.startswith("played"), out
    assert "ally" in out
    if keys:
        assert "5 key presses" in out
