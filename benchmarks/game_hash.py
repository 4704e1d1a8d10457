"""Hash of a seeded 20 s game's trajectory (qpos every control step and the sensed poses):
the check that a change which should not move the game does not (same hash before and after).

    python benchmarks/game_hash.py [physical|ideal]
"""
import hashlib
import sys

import numpy as np

from irss_mj import tasks
from irss_mj.agents import make_team
from irss_mj.match import Game


def game_hash(seconds=20.0, seed=0, sensing="physical"):
    env = tasks.load("match", random=seed, game_seconds=seconds, sensing=sensing)
    game = Game(env, make_team("learning"), make_team("opponent_balanced"), seed)
    game.reset()
    h = hashlib.sha256()
    while not game.over:
        ts = game.step()
        h.update(env.physics.data.qpos.tobytes())
        h.update(np.asarray(ts.observation["robot_pose"]).tobytes())
    return h.hexdigest()[:16], game.steps, env.task.stats.as_dict()["goals"]


if __name__ == "__main__":
    print(game_hash(sensing=sys.argv[1] if len(sys.argv) > 1 else "physical"))
