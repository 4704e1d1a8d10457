"""Train a small PPO policy (Stable-Baselines3) for one ally robot and plot its learning curve.

    python examples/ppo_case.py [--task match_2v2] [--steps 20000] [--out outputs/ppo]

The robot learns through the Gymnasium view (``irss_mj.envs.gym_env``); its teammate and
the opponents are the built-in scripted team. Rewards are the game's (+1 per goal scored,
-1 per goal conceded), so a few thousand steps show little; a shaped reward (distance of
the ball to the goal) speeds learning and is on by default here.

Needs ``pip install torch stable-baselines3`` (not part of irss-mj's dependencies).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium
import numpy as np

from irss_mj import envs


class BallProgress(gymnasium.Wrapper):
    """Gymnasium wrapper adding a shaping reward: the ball's progress toward the goal,
    ``weight`` per metre the ball moves along +x in the learner's frame (it attacks +x)."""

    def __init__(self, env: gymnasium.Env, weight: float = 1.0) -> None:
        super().__init__(env)
        self.weight = weight
        self._x = 0.0

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._x = float(obs[7])  # ball x (envs module docstring: the observation layout)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        x = float(obs[7])
        reward += self.weight * (x - self._x)
        self._x = x
        return obs, reward, terminated, truncated, info


def train(task: str = "match_2v2", steps: int = 20_000, seed: int = 0,
          game_seconds: float = 20.0, out: Path | None = None) -> list[float]:
    """Train and return the mean episode return per rollout (the learning curve)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(BallProgress(envs.gym_env(task, game_seconds=game_seconds, sensing="ideal")))
    curve: list[float] = []

    class Curve(BaseCallback):
        def _on_rollout_end(self) -> None:
            rewards = [e["r"] for e in self.model.ep_info_buffer]
            if rewards:
                curve.append(float(np.mean(rewards)))

        def _on_step(self) -> bool:
            return True

    model = PPO("MlpPolicy", env, n_steps=256, batch_size=64, seed=seed, verbose=0)
    model.learn(total_timesteps=steps, callback=Curve())
    if out is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        out.mkdir(parents=True, exist_ok=True)
        fig, ax = plt.subplots(figsize=(5, 3.2))
        ax.plot(np.arange(1, len(curve) + 1) * 256, curve)
        ax.set_xlabel("environment steps (60 Hz)")
        ax.set_ylabel("mean episode return")
        ax.set_title(f"PPO, one robot, {task}")
        fig.tight_layout()
        fig.savefig(out / "learning_curve.png", dpi=120)
        print(f"learning curve written to {out / 'learning_curve.png'}")
    return curve


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="match_2v2")
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("outputs/ppo"))
    args = parser.parse_args()
    train(args.task, args.steps, args.seed, out=args.out)
