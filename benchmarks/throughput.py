"""Throughput: raw ``mj_step`` on the compiled 3 vs 3 model against the dm_control
environment (task rules, observations) on the same model, interleaved in one run.

    python benchmarks/throughput.py [--rounds 7] [--seconds 2] [--json]

Both run the same random wheel commands, held for 0.5 s each, from the same kickoff, so
the physics does the same work; the ratio env/raw is the cost of everything that is not
MuJoCo. Medians over rounds; absolute rates drift on a shared machine, the ratio holds.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import mujoco
import numpy as np

from irss_mj import tasks


def commands(n_control_steps: int, n_robots: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    held = rng.uniform(-2.5, 2.5, size=(n_control_steps // 30 + 1, n_robots, 2))
    return np.repeat(held, 30, axis=0)[:n_control_steps]


def bench_raw(env, actions: np.ndarray, n_sub: int) -> float:
    """Physics steps per second of bare mj_step with the same controls."""
    p = env.physics
    m, d = p.model.ptr, mujoco.MjData(p.model.ptr)
    env.reset()
    mujoco.mj_copyData(d, m, p.data.ptr)
    ctrl_index = p.layout.ctrl
    start = time.perf_counter()
    for a in actions:
        d.ctrl[ctrl_index] = a
        mujoco.mj_step(m, d, n_sub)
    return len(actions) * n_sub / (time.perf_counter() - start)


def bench_env(env, actions: np.ndarray, n_sub: int) -> float:
    """Physics steps per second through ``Environment.step`` (rules + observations)."""
    env.reset()
    start = time.perf_counter()
    for a in actions:
        env.step(a)
    return len(actions) * n_sub / (time.perf_counter() - start)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--seconds", type=float, default=2.0, help="simulated s per round")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    # A game long enough that no round reaches the time limit.
    env = tasks.load("match", random=0, game_seconds=args.seconds + 1.0)
    n_sub = int(round(env.control_timestep() / env.physics.timestep()))
    steps = int(round(args.seconds / env.control_timestep()))
    raw, wrapped = [], []
    for r in range(args.rounds):
        actions = commands(steps, env.physics.n_robots, seed=r)
        raw.append(bench_raw(env, actions, n_sub))
        wrapped.append(bench_env(env, actions, n_sub))
    ratios = [w / r for w, r in zip(wrapped, raw, strict=True)]
    timestep = env.physics.timestep()
    result = {
        "model": "3v3 match", "timestep_s": timestep, "rounds": args.rounds,
        "raw_steps_per_s": statistics.median(raw),
        "env_steps_per_s": statistics.median(wrapped),
        "env_over_raw": statistics.median(ratios),
        "raw_realtime_factor": statistics.median(raw) * timestep,
        "env_realtime_factor": statistics.median(wrapped) * timestep,
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(f"3v3 model, timestep {timestep * 1e3:.4f} ms, {args.rounds} interleaved rounds "
              f"of {args.seconds:g} simulated s (medians)")
        print(f"  raw mj_step     {result['raw_steps_per_s']:9.0f} steps/s   "
              f"RTF {result['raw_realtime_factor']:5.1f}")
        print(f"  dm_control env  {result['env_steps_per_s']:9.0f} steps/s   "
              f"RTF {result['env_realtime_factor']:5.1f}")
        print(f"  env / raw       {result['env_over_raw']:9.3f}   (target >= 0.9)")
    return result


if __name__ == "__main__":
    main()
