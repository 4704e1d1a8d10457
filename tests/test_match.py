"""The one game loop (irss_mj.match.Game) against the controller protocol written out by
hand: same commands, same views, same rewards, the hooks where they belong."""

from __future__ import annotations

import numpy as np
import pytest

from irss_mj import tasks
from irss_mj.agents import make_team, team_view
from irss_mj.match import Game, play_match


class Recording:
    """A team that records what the loop hands it (and plays like ``inner``)."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.calls: list[tuple] = []

    def reset(self, n_robots, seed=None):
        self.calls.append(("reset", n_robots, seed))
        self.inner.reset(n_robots, seed)

    def act(self, obs):
        wheels = np.array(self.inner.act(obs), dtype=float)
        self.calls.append(("act", obs.own_pose.copy(), wheels.copy()))
        return wheels

    def observe(self, obs, reward):
        self.calls.append(("observe", obs.own_pose.copy(), reward))

    def end_game(self, stats):
        self.calls.append(("end_game", dict(stats["goals"])))


def reference_game(seconds: float, seed: int):
    """The protocol of irss_mj/match.py's docstring, written out: reset both teams (seed,
    seed + 1), each acts on its own view, each observes its view and its signed reward
    after every step, end_game at the end. A ball is rolled into the ally's goal after
    20 steps so that the rewards are not all zero."""
    env = tasks.load("match", random=seed, game_seconds=seconds, sensing="ideal")
    ally, opponent = Recording(make_team("scripted")), Recording(make_team("scripted"))
    ally.reset(3, seed)
    opponent.reset(3, seed + 1)
    ts = env.reset()
    k = 0
    while not ts.last():
        if k == 20:
            env.physics.set_ball(np.array([-0.72, 0.0]), velocity=np.array([-1.5, 0.0]))
        action = np.vstack([ally.act(team_view(ts.observation, "ally", 3)),
                            opponent.act(team_view(ts.observation, "opponent", 3))])
        ts = env.step(action)
        r = ts.reward or 0.0
        ally.observe(team_view(ts.observation, "ally", 3), r)
        opponent.observe(team_view(ts.observation, "opponent", 3), -r)
        k += 1
    stats = env.task.stats.as_dict()
    ally.end_game(stats)
    opponent.end_game(stats)
    return ally.calls, opponent.calls, env.physics.data.qpos.copy()


def assert_same_calls(a, b):
    assert [c[0] for c in a] == [c[0] for c in b]
    for x, y in zip(a, b, strict=True):
        for u, v in zip(x[1:], y[1:], strict=True):
            np.testing.assert_array_equal(u, v)


def test_game_plays_the_protocol_as_written_out():
    seconds, seed = 1.0, 4
    ref_ally, ref_opponent, ref_qpos = reference_game(seconds, seed)
    env = tasks.load("match", random=seed, game_seconds=seconds, sensing="ideal")
    ally, opponent = Recording(make_team("scripted")), Recording(make_team("scripted"))
    game = Game(env, ally, opponent, seed)
    seen = []

    def before_step(g):
        seen.append((g.steps, float(g.env.physics.data.time)))
        if g.steps == 20:
            env.physics.set_ball(np.array([-0.72, 0.0]), velocity=np.array([-1.5, 0.0]))

    game.reset()
    game.play(before_step=before_step)
    game.finish()
    assert_same_calls(ally.calls, ref_ally)
    assert_same_calls(opponent.calls, ref_opponent)
    np.testing.assert_array_equal(env.physics.data.qpos, ref_qpos)
    rewards = [c[2] for c in ally.calls if c[0] == "observe"]
    assert rewards.count(-1.0) == 1 and len(rewards) == game.steps == 60  # the goal conceded
    assert [c[2] for c in opponent.calls if c[0] == "observe"] == [-r for r in rewards]
    # the hook runs before every step, on the state the step starts from
    assert [s for s, _ in seen] == list(range(60))
    assert seen[0][1] == 0.0 and seen[-1][1] == pytest.approx(59 / 60)


def test_play_stops_after_steps_and_plays_on():
    env = tasks.load("match", random=0, game_seconds=1.0, sensing="ideal")
    game = Game(env, make_team("scripted"), make_team("scripted"), 0)
    game.reset()
    game.play(steps=25)
    assert game.steps == 25 and not game.over
    game.play()
    assert game.steps == 60 and game.over


def test_a_given_action_replaces_the_teams_commands():
    env = tasks.load("match", random=0, game_seconds=1.0, sensing="ideal")
    ally = Recording(make_team("scripted"))
    game = Game(env, ally, make_team("scripted"), 0)
    game.reset()
    ally.calls.clear()
    spin = np.tile([-2.5, 2.5], (6, 1))  # every robot turns on the spot
    for _ in range(30):
        game.step(spin)
    assert not [c for c in ally.calls if c[0] == "act"]  # nobody was asked
    assert np.all(np.abs(env.physics.robot_velocity()[:, 2]) > 5.0)  # rad/s


def test_only_the_named_teams_act():
    env = tasks.load("match", random=0, game_seconds=1.0, sensing="ideal")
    ally, opponent = Recording(make_team("scripted")), Recording(make_team("scripted"))
    game = Game(env, ally, opponent, 0)
    game.reset()
    game.action[:] = 7.0
    action = game.act(("opponent",))
    assert np.all(action[:3] == 7.0) and not np.all(action[3:] == 7.0)
    assert [c[0] for c in ally.calls] == ["reset"]


def test_play_match_is_the_game_and_seeded():
    runs = [play_match(tasks.load("match", random=2, game_seconds=1.0), make_team("learning"),
                       make_team("opponent_balanced"), seed=2) for _ in range(2)]
    assert runs[0].steps == 60 and runs[0].sim_seconds == pytest.approx(1.0)
    a, b = (r.as_dict() for r in runs)
    for d in (a, b):
        del d["wall_seconds"], d["realtime_factor"]
    assert a == b
