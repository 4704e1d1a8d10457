"""Throughput: raw ``mj_step`` on the compiled 3 vs 3 model against the dm_control
environment (task rules, observations, ideal sensing) on the same model, interleaved.

    python benchmarks/throughput.py [--rounds 7] [--seconds 2]

Both run the same random wheel commands, held for 0.5 s each, from the same kickoff, so
the physics does the same work; env/raw is the cost of everything that is not MuJoCo.
Medians over rounds. ``irss-mj bench`` adds the full match (sensing, tracking,
controllers), render speed and memory.
"""

from __future__ import annotations

import argparse
import statistics

from irss_mj import tasks
from irss_mj.bench import env_rate, held_commands, raw_rate


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated s per round")
    args = parser.parse_args(argv)
    env = tasks.load("match", random=0, game_seconds=1e6, sensing="ideal")
    n_sub = int(round(env.control_timestep() / env.physics.timestep()))
    steps = int(round(args.seconds / env.control_timestep()))
    raw, wrapped = [], []
    for r in range(args.rounds):
        actions = held_commands(steps, env.physics.n_robots, seed=r)
        raw.append(raw_rate(env, actions, n_sub))
        wrapped.append(env_rate(env, actions, n_sub))
    ratio = statistics.median(w / r for w, r in zip(wrapped, raw, strict=True))
    timestep = env.physics.timestep()
    print(f"3v3 model, timestep {timestep * 1e3:.4f} ms, {args.rounds} interleaved rounds "
          f"of {args.seconds:g} simulated s (medians)")
    print(f"  raw mj_step     {statistics.median(raw):9.0f} steps/s   "
          f"RTF {statistics.median(raw) * timestep:5.1f}")
    print(f"  dm_control env  {statistics.median(wrapped):9.0f} steps/s   "
          f"RTF {statistics.median(wrapped) * timestep:5.1f}")
    print(f"  env / raw       {ratio:9.3f}   (target >= 0.9)")


if __name__ == "__main__":
    main()
