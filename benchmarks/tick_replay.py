"""Per-call cost of the team ticks on recorded observations, tree against tree.

    python benchmarks/tick_replay.py --against COMMIT [--here COMMIT] [--rounds 7]
                                     [--passes 9] [--seconds 4]

The working tree plays ``--seconds`` of a seeded 3 vs 3 game (physical sensing, the
learning team against the balanced opponent) and records each tick's observation and
reward (outputs/benchmarks/tick_replay.npz). Then, per round, one fresh process per tree
(alternating) replays them: ``--passes`` passes, each with freshly made teams reset to the
same seed, call both teams' ``act`` on the tree's own ``team_view`` of every recorded
observation and ``observe`` with its reward, timed in this thread's CPU time; the first
pass (the kernels' first calls) is dropped and the figure of a round is the minimum over
the other passes, the least disturbed by the other processes on the machine. Printed:
the median over rounds of each tree's per-tick cost and their ratio.

Both trees see the same observations; each decides by its own code (so a tree whose
teams do more per tick, e.g. more skills, costs more on the same inputs).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

KEYS = ("robot_pose", "robot_velocity", "ball_position", "ball_velocity", "score",
        "time_left")
RECORDING = Path("outputs") / "benchmarks" / "tick_replay.npz"


def record(path: Path, seconds: float, seed: int = 0) -> None:
    from irss_mj import tasks
    from irss_mj.agents import make_team
    from irss_mj.match import Game

    env = tasks.load("match", random=seed, game_seconds=seconds + 1.0, sensing="physical")
    game = Game(env, make_team("learning"), make_team("opponent_balanced"), seed)
    ts = game.reset()
    frames: dict[str, list] = {k: [] for k in KEYS}
    rewards = []
    for _ in range(int(round(seconds * 60))):
        for k in KEYS:
            frames[k].append(np.array(ts.observation[k], dtype=float))
        ts = game.step()
        rewards.append(ts.reward or 0.0)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, rewards=np.array(rewards), **{k: np.stack(v) for k, v in frames.items()})


def replay(path: Path, passes: int, seed: int = 0) -> dict:
    """Per-tick CPU us of each team on the recording: minimum over passes 2..``passes``."""
    from irss_mj import agents, tasks
    from irss_mj.agents.observation import team_view

    data = np.load(path)
    ticks = len(data["rewards"])
    observations = [{k: data[k][i] for k in KEYS} for i in range(ticks)]
    env = tasks.load("match", random=seed, game_seconds=10.0)
    limits = agents.DriveLimits.from_geometry(env.physics.robot_geometry)
    n_ally, n_opp = env.task.scene.n_ally, env.task.scene.n_opponent
    costs = {"ally_us": [], "opponent_us": []}
    for _ in range(passes):
        ally = agents.make_team("learning", limits)
        opponent = agents.make_team("opponent_balanced", limits)
        ally.reset(n_ally, seed)
        opponent.reset(n_opp, seed + 1)
        t_ally = t_opp = 0.0
        clock = time.thread_time
        for obs, reward in zip(observations, data["rewards"].tolist(), strict=True):
            av = team_view(obs, "ally", n_ally)
            ov = team_view(obs, "opponent", n_ally)
            t0 = clock()
            ally.act(av)
            t1 = clock()
            opponent.act(ov)
            t2 = clock()
            for team, view, sign in ((ally, av, 1.0), (opponent, ov, -1.0)):
                observe = getattr(team, "observe", None)
                if observe is not None:
                    observe(view, sign * reward)
            t3 = clock()
            t_ally += (t1 - t0) + (t3 - t2)
            t_opp += t2 - t1
        costs["ally_us"].append(1e6 * t_ally / ticks)
        costs["opponent_us"].append(1e6 * t_opp / ticks)
    return {k: min(v[1:]) if len(v) > 1 else v[0] for k, v in costs.items()}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--against", metavar="COMMIT")
    parser.add_argument("--here", metavar="COMMIT")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--passes", type=int, default=9)
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--replay", metavar="NPZ", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.passes < 1 or args.rounds < 1:
        parser.error("--passes and --rounds must be at least 1")
    if args.replay:
        print(json.dumps(replay(Path(args.replay), args.passes)))
        return
    if not args.against:
        parser.error("--against COMMIT is required")
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from agents import alternate, medians  # shared with benchmarks/agents.py

    path = Path(__file__).resolve().parent.parent / RECORDING
    record(path, args.seconds)
    runs = alternate(Path(__file__), ["--replay", str(path), "--passes", str(args.passes)],
                     args.against, args.here, args.rounds)
    label = args.here or "the working tree"
    med = medians(runs, ("ally_us", "opponent_us"))
    for key, team in (("ally_us", "learning"), ("opponent_us", "opponent_balanced")):
        base, now = med[key]["base"], med[key]["here"]
        spread = sorted(h[key] / b[key] for h, b in zip(runs["here"], runs["base"],
                                                          strict=True))
        print(f"{team}: {base:.1f} us (CPU) per tick at {args.against}, {now:.1f} us at "
              f"{label} (ratio {now / base:.3f}; per-round ratios {spread[0]:.2f} to "
              f"{spread[-1]:.2f}; median of {args.rounds} interleaved rounds, each the "
              f"minimum of {args.passes - 1} passes over {len(np.load(path)['rewards'])} "
              "recorded ticks)")


if __name__ == "__main__":
    main()
