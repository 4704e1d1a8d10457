"""Step rate of the Gymnasium and PettingZoo views against the dm_env environment.

    python benchmarks/adapters.py [--rounds 5] [--steps 600]

All three play the same game: one learner robot (ally 0) with random actions, every other
robot by the built-in scripted team, ideal sensing. The dm_env loop is the bare
:class:`irss_mj.match.Game` with robot 0's command replaced, so the ratios measure only
what the adapters add. Interleaved rounds,
medians.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from irss_mj import envs, tasks
from irss_mj.agents import make_team
from irss_mj.match import Game


def dm_env_rate(steps: int, seed: int) -> float:
    env = tasks.load("match", random=seed, game_seconds=1e6, sensing="ideal")
    game = Game(env, make_team("scripted"), make_team("scripted"), seed)
    rng = np.random.default_rng(seed)
    game.reset()
    start = time.perf_counter()
    for _ in range(steps):
        full = game.act()
        full[0] = rng.uniform(-1, 1, 2) * 2.5
        game.step(full)
    return steps / (time.perf_counter() - start)


def gym_rate(steps: int, seed: int) -> float:
    env = envs.gym_env(game_seconds=1e6, sensing="ideal")
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, 2).astype(np.float32))
    return steps / (time.perf_counter() - start)


def pettingzoo_rate(steps: int, seed: int) -> float:
    env = envs.parallel_env(game_seconds=1e6, agents=["ally_0"], sensing="ideal")
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    for _ in range(steps):
        env.step({"ally_0": rng.uniform(-1, 1, 2).astype(np.float32)})
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=600)
    args = parser.parse_args()
    rates = {"dm_env": [], "gymnasium": [], "pettingzoo": []}
    for r in range(args.rounds):
        rates["dm_env"].append(dm_env_rate(args.steps, r))
        rates["gymnasium"].append(gym_rate(args.steps, r))
        rates["pettingzoo"].append(pettingzoo_rate(args.steps, r))
    base = rates["dm_env"]
    print(f"{args.rounds} interleaved rounds of {args.steps} control steps (medians)")
    for name, values in rates.items():
        ratio = statistics.median(v / b for v, b in zip(values, base, strict=True))
        print(f"  {name:11s} {statistics.median(values):8.0f} steps/s   x{ratio:.3f} of dm_env")


if __name__ == "__main__":
    main()
