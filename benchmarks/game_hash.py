"""Hash of a seeded 20 s game's trajectory (qpos every control step and the sensed poses):
the check that a change which should not move the game does not (same hash before and after).

    python benchmarks/game_hash.py [physical|ideal]
"""
import hashlib
import sys

import numpy as np

from irss_mj import tasks
from irss_mj.agents import make_team, team_view


def game_hash(seconds=20.0, seed=0, sensing="physical"):
    env = tasks.load("match", random=seed, game_seconds=seconds, sensing=sensing)
    ally, opp = make_team("learning"), make_team("opponent_balanced")
    n_ally = env.task.scene.n_ally
    ally.reset(n_ally, seed)
    opp.reset(env.task.scene.n_opponent, seed + 1)
    ts = env.reset()
    h = hashlib.sha256()
    action = np.zeros((env.task.n_robots, 2))
    steps = 0
    while not ts.last():
        action[:n_ally] = ally.act(team_view(ts.observation, "ally", n_ally))
        action[n_ally:] = opp.act(team_view(ts.observation, "opponent", n_ally))
        ts = env.step(action)
        ally.observe(team_view(ts.observation, "ally", n_ally), ts.reward or 0.0)
        h.update(env.physics.data.qpos.tobytes())
        h.update(np.asarray(ts.observation["robot_pose"]).tobytes())
        steps += 1
    return h.hexdigest()[:16], steps, env.task.stats.as_dict()["goals"]


if __name__ == "__main__":
    print(game_hash(sensing=sys.argv[1] if len(sys.argv) > 1 else "physical"))
