"""Gymnasium and PettingZoo views pass those libraries' own checkers."""

import subprocess
import sys
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

from irss_mj import envs, tasks  # noqa: E402  (envs registers the Gymnasium ids)


def registered_ids():
    return [i for i, task in envs.GYM_IDS.items() if task in tasks.TASKS]


@pytest.mark.parametrize("env_id", registered_ids())
def test_gymnasium_checker_passes_without_warnings(env_id):
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        length = {"trial_seconds": 1.0} if "Case" in env_id else {"game_seconds": 1.0}
        env = gymnasium.make(env_id, sensing="ideal", **length)
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []


def test_pettingzoo_parallel_api_test_passes():
    from pettingzoo.test import parallel_api_test

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(envs.parallel_env(game_seconds=1.0, sensing="ideal"), num_cycles=80)
    assert [str(w.message) for w in caught] == []


def rollout(env, seed, steps=40):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rng = np.random.default_rng(0)
    for _ in range(steps):
        obs, *_ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        out.append(obs)
    return np.array(out)


def test_reset_with_a_seed_is_reproducible():
    env = envs.gym_env(game_seconds=2.0)
    a, b = rollout(env, 3), rollout(env, 3)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, rollout(env, 4))


def test_observation_layout_matches_the_dm_env_state():
    env = envs.gym_env(game_seconds=2.0, robot=1, sensing="ideal")
    obs, _ = env.reset(seed=0)
    pose = env.match.timestep.observation["robot_pose"][1]
    np.testing.assert_allclose(obs[:4], [pose[0], pose[1], np.cos(pose[2]), np.sin(pose[2])],
                               atol=1e-6)
    assert env.observation_space.contains(obs)
    assert obs.shape == (envs.observation_size(3, 3),)


def test_terminated_at_game_end_truncated_at_max_steps():
    env = envs.gym_env(game_seconds=0.5, sensing="ideal")
    env.reset(seed=0)
    flags = [env.step(np.zeros(2, np.float32))[2:4] for _ in range(30)]
    assert flags[-1] == (True, False) and all(f == (False, False) for f in flags[:-1])
    env = envs.gym_env(game_seconds=5.0, max_steps=10, sensing="ideal")
    env.reset(seed=0)
    flags = [env.step(np.zeros(2, np.float32))[2:4] for _ in range(10)]
    assert flags[-1] == (False, True)


def test_learner_action_reaches_its_robot():
    env = envs.gym_env(game_seconds=2.0, robot=2, sensing="ideal")
    env.reset(seed=0)
    for _ in range(30):
        env.step(np.array([-1.0, 1.0], np.float32))  # spin in place at top speed
    turn = env.match.env.physics.robot_velocity()[2, 2]
    assert turn > 30.0  # 2 * 2.5 / 0.055 = 91 rad/s commanded


def test_parallel_env_leaves_the_rest_to_built_in_controllers():
    env = envs.parallel_env(game_seconds=1.0, agents=["ally_0", "opponent_1"], sensing="ideal")
    obs, _ = env.reset(seed=1)
    assert set(obs) == {"ally_0", "opponent_1"}
    # The opponent sees the field turned: its own pose first, attacking +x.
    true = env.match.timestep.observation["robot_pose"][4]
    np.testing.assert_allclose(obs["opponent_1"][:2], -true[:2], atol=1e-6)
    _, rewards, *_ = env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert rewards["ally_0"] == -rewards["opponent_1"]
    with pytest.raises(ValueError, match="unknown agents"):
        envs.parallel_env(agents=["ally_7"])


def test_rgb_array_render():
    from irss_mj.render import GLBackendError

    env = envs.gym_env(game_seconds=1.0, render_mode="rgb_array", sensing="ideal")
    env.reset(seed=0)
    try:
        frame = env.render()
    except GLBackendError as e:
        pytest.skip(f"no offscreen GL here: {e}")
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    assert frame.std() > 10  # not blank
    env.close()


def test_core_works_without_the_extras():
    code = ("import sys; sys.modules['gymnasium'] = None; sys.modules['pettingzoo'] = None\n"
            "import irss_mj; from irss_mj import tasks\n"
            "env = tasks.load('match', game_seconds=0.1); env.reset(); print('ok')\n"
            "from irss_mj import envs\n"
            "try:\n    envs.gym_env()\nexcept ImportError as e:\n    print(e)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == ["ok", "this needs the optional extra: pip install "
                                     "'irss-mj[gym]'"]


@pytest.mark.example
def test_ppo_example_trains_a_tiny_policy(tmp_path):
    pytest.importorskip("stable_baselines3")
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).parents[1] / "examples"))
    import ppo_case

    curve = ppo_case.train(steps=512, game_seconds=2.0, out=tmp_path)
    assert len(curve) >= 1 and all(np.isfinite(curve))
    assert (tmp_path / "learning_curve.png").stat().st_size > 1000


def test_ppo_example_wrapper_adds_the_ball_progress_to_the_reward():
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).parents[1] / "examples"))
    import ppo_case

    inner = envs.gym_env("match_2v2", game_seconds=1.0, sensing="ideal")
    env = ppo_case.BallProgress(inner, weight=2.0)
    assert isinstance(env, gymnasium.Wrapper) and env.unwrapped is inner
    obs, _ = env.reset(seed=1)
    inner.match.env.physics.set_ball(np.array([0.0, 0.0]), velocity=np.array([1.0, 0.0]))
    x = start = float(obs[7])
    shaping = 0.0
    for _ in range(20):
        obs, reward, *_ = env.step(np.zeros(2, np.float32))
        game = float(inner.match.timestep.reward or 0.0)
        assert reward == pytest.approx(game + 2.0 * (float(obs[7]) - x))
        shaping += reward - game
        x = float(obs[7])
    assert abs(x - start) > 0.05 and shaping == pytest.approx(2.0 * (x - start))
