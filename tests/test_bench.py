"""irss-mj bench runs and reports consistent figures (no wall-clock thresholds)."""

import json

import numpy as np
import pytest

from irss_mj import bench, cli, tasks
from irss_mj.agents import make_team
from irss_mj.match import Game


def test_bench_json_is_consistent(capsys):
    assert cli.main(["bench", "--rounds", "1", "--seconds", "0.2", "--no-render", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("raw_steps_per_s", "env_steps_per_s", "full_steps_per_s"):
        assert out[key] > 0
    # 0.2 s is 12 control steps of 1/60 s, each a whole number of the model's physics steps
    assert out["sim_seconds_per_round"] == pytest.approx(12 / 60)
    env = tasks.load("match", sensing="ideal")
    assert out["timestep_s"] == pytest.approx(env.physics.timestep())
    assert (1 / 60) / out["timestep_s"] == pytest.approx(round((1 / 60) / out["timestep_s"]))
    assert out["render_fps_640x480"] is None  # --no-render
    parts = out["sensing_ms_per_sim_s"] + out["tracking_ms_per_sim_s"]
    # the parts of the full match fit inside it: its cost per simulated second
    full_ms = 1e3 / (out["full_steps_per_s"] * out["timestep_s"])
    assert 0 < parts + out["controllers_ms_per_sim_s"] < full_ms
    assert out["peak_memory_mb"] > 10


def test_the_timed_full_match_is_the_game_itself():
    """The bench's timing (wrapped act, observe and sensor calls) plays exactly the game
    that Game plays untimed, in resumed chunks, and leaves nothing wrapped behind."""
    def game_state(chunks):
        env = tasks.load("match", random=5, game_seconds=1e6)
        loop = bench.FullMatch(env, make_team("learning"), make_team("opponent_balanced"), 5)
        for steps in chunks:
            loop.run(steps)
        assert loop.steps == sum(chunks) == loop.game.steps
        assert 0 < loop.controllers[0] < loop.wall and 0 < loop.fixes[0] < loop.wall
        assert not {"act", "observe"} & set(vars(loop.game))
        assert "track_interval" not in vars(env.task.observer.sensor)
        assert "set_wheel_commands" not in vars(env.physics)
        assert len(loop.commands) == loop.steps
        return env.physics.data.qpos.copy(), env.task.stats.as_dict()

    env = tasks.load("match", random=5, game_seconds=1e6)
    game = Game(env, make_team("learning"), make_team("opponent_balanced"), 5)
    game.reset()
    for _ in range(45):
        game.step()
    for qpos, stats in (game_state([45]), game_state([30, 15])):
        np.testing.assert_array_equal(qpos, env.physics.data.qpos)
        assert stats == env.task.stats.as_dict()


def test_the_raw_reference_replays_the_full_match_s_own_play():
    """``replay_rate``'s bare ``mj_step`` over the recorded commands from the kickoff state
    retraces the full match's states exactly (no goal in these steps)."""
    env = tasks.load("match", random=3, game_seconds=1e6)
    loop = bench.FullMatch(env, make_team("learning"), make_team("opponent_balanced"), 3)
    loop.run(20)
    loop.run(20)
    assert sum(env.task.stats.goals.values()) == 0 and env.task.stats.free_balls == 0
    n_sub = int(round(env.control_timestep() / env.physics.timestep()))
    assert bench.replay_rate(env, loop, n_sub) > 0
    np.testing.assert_array_equal(loop.start.qpos, env.physics.data.qpos)


def test_bench_rejects_zero_rounds(capsys):
    assert cli.main(["bench", "--rounds", "0"]) == 2
    assert "--rounds" in capsys.readouterr().err


def test_agents_benchmark_reports_each_opponent(capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[1] / "benchmarks" / "agents.py"
    spec = importlib.util.spec_from_file_location("bench_agents", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    results = bench.main(["--rounds", "1", "--seconds", "0.2", "--json",
                          "--opponent", "scripted,opponent_aggressive"])
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert lines == results and [r["opponent"] for r in results] == [
        "scripted", "opponent_aggressive"]
    for r in results:  # one round: the ratio is the parts' sum over the raw physics
        assert r["ratio"] == pytest.approx((r["ally_us"] + r["opponent_us"]) / r["raw_us"])
        assert r["qtable_bytes"] > 0 and r["ticks_per_round"] == 12
    with pytest.raises(SystemExit):
        bench.main(["--opponent", "nobody"])
    assert "unknown team 'nobody'" in capsys.readouterr().err
