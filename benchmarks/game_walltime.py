"""Wall time of a whole game against raw physics on the same commands, in one run.

    python benchmarks/game_walltime.py [--games 3] [--seconds 120] [--sensing ideal]
                                       [--ally learning] [--opponent opponent_balanced]

Each round plays one game through :func:`irss_mj.match.play_match` (the loop every
experiment uses: environment, team views, both teams' ``act`` and ``observe``) and times
raw physics two ways:

* the game's own physics steps (``Physics.step``: the MuJoCo calls and about 10 us of
  glue), which is raw physics on exactly the game's states;
* its commands replayed from the same start on a bare ``MjData`` with ``mj_step`` (16
  substeps per 60 Hz tick), every half simulated second, so game and replay alternate and
  machine noise hits both alike (the replays' time is taken out of the game's). After a
  goal the replay plays on without the kickoff and drifts into other states, often
  cheaper ones (robots pushing each other make more contacts than robots driving apart).

Reported: the medians over rounds of game wall time / each raw time, the figure behind
issue 5's target (200 sim-human games within 1.5 x the raw-physics time of 400 simulated
minutes; ``sim-human`` runs ``--sensing ideal``). The first round also pays numba's
start-up (a few seconds), which the median leaves out.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import mujoco
import numpy as np

from irss_mj import agents, tasks
from irss_mj.match import play_match


def one_round(env, ally, opponent, seed: int, chunk: int = 30) -> dict:
    p = env.physics
    m = p.model.ptr
    n_sub = int(round(env.control_timestep() / p.timestep()))
    index = p.layout.ctrl
    state = {"data": None, "pending": [], "raw_s": 0.0, "replay_wall_s": 0.0}
    step = env.step

    def replay() -> None:
        """Raw mj_step of the pending commands, timed (and kept out of the game's time)."""
        t0 = time.perf_counter()
        d = state["data"]
        for a in state["pending"]:
            d.ctrl[index] = a
            mujoco.mj_step(m, d, n_sub)
        t1 = time.perf_counter()
        state["raw_s"] += t1 - t0
        state["pending"].clear()
        state["replay_wall_s"] += time.perf_counter() - t0

    def recording_step(action):
        if state["data"] is None:  # the state the first command acts on (after the kickoff)
            state["data"] = mujoco.MjData(m)
            mujoco.mj_copyData(state["data"], m, p.data.ptr)
        state["pending"].append(np.array(action, dtype=float))
        if len(state["pending"]) == chunk:  # game and raw alternate every half second
            replay()
        return step(action)

    physics_step = p.step
    inside = [0.0]

    def timed_physics_step(nstep=1):  # the game's own mj_step calls (and ~10 us of glue)
        t0 = time.perf_counter()
        physics_step(nstep)
        inside[0] += time.perf_counter() - t0

    env.step, p.step = recording_step, timed_physics_step
    try:
        result = play_match(env, ally, opponent, seed=seed)
    finally:
        del env.step, p.step
    replay()
    game = result.wall_seconds - state["replay_wall_s"]
    raw = state["raw_s"]
    return {"game_s": game, "raw_s": raw, "ratio": game / raw, "sim_s": result.sim_seconds,
            "physics_in_game_s": inside[0], "ratio_in_game": game / inside[0],
            "score": result.score}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--games", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=120.0, help="simulated s per game")
    parser.add_argument("--sensing", default="ideal", choices=("ideal", "physical"))
    parser.add_argument("--ally", default="learning")
    parser.add_argument("--opponent", default="opponent_balanced")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    env = tasks.load("match", random=0, game_seconds=args.seconds, sensing=args.sensing)
    limits = agents.DriveLimits.from_geometry(env.physics.robot_geometry)
    ally = agents.make_team(args.ally, limits)
    opponent = agents.make_team(args.opponent, limits)
    rounds = [one_round(env, ally, opponent, seed=g) for g in range(args.games)]
    result = {"games": args.games, "seconds": args.seconds, "sensing": args.sensing,
              "ally": args.ally, "opponent": args.opponent,
              "ratio_median": statistics.median(r["ratio"] for r in rounds),
              "ratio_in_game_median": statistics.median(r["ratio_in_game"] for r in rounds),
              "rounds": rounds}
    if args.json:
        print(json.dumps(result))
    else:
        for r in rounds:
            print(f"game {r['sim_s']:.0f} s: wall {r['game_s']:.1f} s; its own physics steps "
                  f"{r['physics_in_game_s']:.1f} s (x{r['ratio_in_game']:.3f}); its commands "
                  f"replayed raw {r['raw_s']:.1f} s (x{r['ratio']:.3f})")
        print(f"game wall / its physics steps (median of {args.games}): "
              f"{result['ratio_in_game_median']:.3f}; / raw replay: {result['ratio_median']:.3f}"
              " (issue 5 target <= 1.5)")
    return result


if __name__ == "__main__":
    main()
