"""Per-tick cost of the controllers against raw physics, in one run.

    python benchmarks/agents.py [--rounds 7] [--seconds 10] [--ally learning]
                                [--opponent opponent_balanced | NAME,NAME | all] [--json]
                                [--warmup 1] [--clock cpu|wall]
                                [--against COMMIT [--here COMMIT]]

Each round plays ``--seconds`` of a 3 vs 3 game through the environment, timing only the
two teams' ``act`` and ``observe`` calls (six robots: operator, attacker, defender and
three opponents; the runner's ``team_view`` is not counted) in this thread's CPU time
(``--clock wall``: wall time, which on a shared machine takes in the time the process
waits for a core), and records the wheel commands. It then replays those commands from
the same start on a bare ``MjData`` with ``mj_step`` (the model's substeps per 60 Hz
tick) and times that. The figure is the median over rounds of controller time per tick /
raw physics time per tick (target <= 0.10), one line per opponent (``all``: every
opponent variant and the scripted team).

Each process first plays ``--warmup`` untimed games (default 1) of the same seeds: a
kernel's first call in a process loads it from numba's cache (or compiles it), which over
a 5 s game adds 0.2 to 0.6 ms per tick, more for a tree with more kernels. That is a
start-up cost, reported apart (``first_*``: the first game's per-tick cost).

``--against COMMIT`` compares the working tree (or ``--here COMMIT``'s) with a commit:
the commit's tree is exported (``git archive``, kept under outputs/benchmarks/trees/ so
that it compiles once) and each round runs this file once in a fresh process for each
tree, alternating, so both share the machine's load; it prints the median per-tick cost
of each team in each tree and their ratio, and each tree's median controllers / raw.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from irss_mj import agents, tasks
from irss_mj.agents.observation import team_view


def one_round(env, ally, opponent, steps: int, seed: int, clock=time.thread_time) -> dict:
    """One game of ``steps`` ticks: per-tick ``act``/``observe`` cost of each team and of
    raw physics replaying its commands, by ``clock`` (default this thread's CPU time)."""
    p = env.physics
    n_ally = env.task.scene.n_ally
    n_opp = env.task.scene.n_opponent
    ally.reset(n_ally, seed)
    opponent.reset(n_opp, seed + 1)
    ts = env.reset()
    m = p.model.ptr
    start = mujoco.MjData(m)
    mujoco.mj_copyData(start, m, p.data.ptr)
    actions = np.zeros((steps, n_ally + n_opp, 2))
    t_ally = t_opp = 0.0
    for k in range(steps):
        av = team_view(ts.observation, "ally", n_ally)
        ov = team_view(ts.observation, "opponent", n_ally)
        t0 = clock()
        actions[k, :n_ally] = ally.act(av)
        t1 = clock()
        actions[k, n_ally:] = opponent.act(ov)
        t2 = clock()
        ts = env.step(actions[k])
        av = team_view(ts.observation, "ally", n_ally)
        ov = team_view(ts.observation, "opponent", n_ally)
        reward = ts.reward or 0.0
        t3 = clock()
        for team, view, sign in ((ally, av, 1.0), (opponent, ov, -1.0)):
            observe = getattr(team, "observe", None)
            if observe is not None:
                observe(view, sign * reward)
        t4 = clock()
        t_ally += (t1 - t0) + (t4 - t3)  # observe of both teams charged to the ally
        t_opp += t2 - t1
    n_sub = int(round(env.control_timestep() / p.timestep()))
    d = start
    index = p.layout.ctrl
    t0 = clock()
    for a in actions:
        d.ctrl[index] = a
        mujoco.mj_step(m, d, n_sub)
    raw = clock() - t0
    return {"ally_us": t_ally / steps * 1e6, "opponent_us": t_opp / steps * 1e6,
            "raw_us": raw / steps * 1e6, "ratio": (t_ally + t_opp) / raw}


def measure(env, ally_name: str, opponent_name: str, rounds: int, seconds: float,
            warmup: int = 1, clock=time.thread_time) -> dict:
    """Median per-tick costs over ``rounds`` games (seeds 0, 1, ...) after ``warmup``
    untimed games of the same seeds with their own fresh teams: a kernel's first call in
    a process loads or compiles it (0.2 to 0.6 ms per tick over a 5 s game), a start-up
    cost, not a tick's. ``first_*`` report the first warm-up game's costs."""
    limits = agents.DriveLimits.from_geometry(env.physics.robot_geometry)
    steps = int(round(seconds * 60))
    first = None
    for r in range(warmup):
        warm = one_round(env, agents.make_team(ally_name, limits),
                         agents.make_team(opponent_name, limits), steps, seed=r % rounds,
                         clock=clock)
        first = warm if first is None else first
    ally = agents.make_team(ally_name, limits)
    opponent = agents.make_team(opponent_name, limits)
    results = [one_round(env, ally, opponent, steps, seed=r, clock=clock)
               for r in range(rounds)]
    result = {"ally": ally_name, "opponent": opponent_name, "rounds": rounds,
              "warmup": warmup, "ticks_per_round": steps,
              **{key: statistics.median(r[key] for r in results)
                 for key in ("ally_us", "opponent_us", "raw_us", "ratio")}}
    if first is not None:
        result.update(first_ally_us=first["ally_us"], first_opponent_us=first["opponent_us"])
    if hasattr(ally, "memory_bytes"):
        result["qtable_bytes"] = ally.memory_bytes()
    return result


#: The clocks a round can time with: this thread's CPU time leaves out the time the
#: process waits for a core (on a shared machine a 10 ms preemption inside a 20 us call
#: adds 30 us to the mean of a 300-tick game); wall time includes it.
CLOCKS = {"cpu": time.thread_time, "wall": time.perf_counter}

TREES = Path("outputs") / "benchmarks" / "trees"


def _export(repo: Path, commit: str) -> Path:
    """``commit``'s tree under ``outputs/benchmarks/trees/<sha>`` (kept, so its numba
    cache is compiled once, not in every comparison)."""
    sha = subprocess.run(["git", "-C", str(repo), "rev-parse", commit], check=True,
                         capture_output=True, text=True).stdout.strip()
    into = repo / TREES / sha
    if (into / "irss_mj").is_dir():
        return into
    archive = subprocess.run(["git", "-C", str(repo), "archive", sha], check=True,
                             capture_output=True).stdout
    part = into.with_name(sha + ".part")
    part.mkdir(parents=True, exist_ok=True)
    subprocess.run(["tar", "-x", "-C", str(part)], input=archive, check=True)
    part.rename(into)
    return into


def alternate(script: Path, args: list[str], commit: str, here_commit: str | None,
              rounds: int) -> dict[str, list[dict]]:
    """Run ``script args`` once per round in a fresh process for each tree, alternating
    (``base``: ``commit``'s exported tree; ``here``: the working tree or ``here_commit``'s),
    with the tree's package first on the path; each run's last stdout line, parsed as
    JSON, per tree. The benchmarks that compare trees share it (and the exported trees)."""
    repo = Path(__file__).resolve().parent.parent
    trees = {"base": _export(repo, commit),
             "here": repo if here_commit is None else _export(repo, here_commit)}
    runs: dict[str, list[dict]] = {name: [] for name in trees}
    for _ in range(rounds):
        for name, tree in trees.items():
            out = subprocess.run([sys.executable, str(Path(script).resolve()), *args],
                                 env=dict(os.environ, PYTHONPATH=str(tree)), cwd=tree,
                                 check=True, capture_output=True, text=True).stdout
            runs[name].append(json.loads(out.strip().splitlines()[-1]))
    return runs


def medians(runs: dict[str, list[dict]], keys) -> dict[str, dict]:
    """{key: {base, here, ratio}}: each tree's median of ``key`` over its runs."""
    result = {}
    for key in keys:
        base = statistics.median(r[key] for r in runs["base"])
        now = statistics.median(r[key] for r in runs["here"])
        result[key] = {"base": base, "here": now, "ratio": now / base}
    return result


def compare(commit: str, rounds: int, seconds: float, ally: str, opponent: str,
            here_commit: str | None = None, warmup: int = 1, clock: str = "cpu") -> dict:
    """Median per-tick costs of this tree (or ``here_commit``'s) and ``commit``'s, one
    process per tree and round, alternating. Each process runs this file (the same
    timing and warm-up for both trees) with the tree's package first on the path."""
    runs = alternate(Path(__file__), ["--rounds", "1", "--warmup", str(warmup), "--clock",
                                      clock, "--seconds", str(seconds), "--ally", ally,
                                      "--opponent", opponent, "--json"],
                     commit, here_commit, rounds)
    result = {"commit": commit, "rounds": rounds, "seconds": seconds, "warmup": warmup,
              "clock": clock}
    keys = ["ally_us", "opponent_us", "raw_us", "ratio"]
    if warmup:
        keys += ["first_ally_us", "first_opponent_us"]
    return result | medians(runs, keys)


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated s per round")
    parser.add_argument("--ally", default="learning")
    parser.add_argument("--opponent", default="opponent_balanced",
                        help="a team name, names separated by commas, or all")
    parser.add_argument("--warmup", type=int, default=1,
                        help="untimed games first (0: time kernels' first calls too)")
    parser.add_argument("--clock", choices=tuple(CLOCKS), default="cpu",
                        help="cpu: this thread's CPU time (default); wall: perf_counter")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--against", metavar="COMMIT",
                        help="compare with this commit's tree, interleaved")
    parser.add_argument("--here", metavar="COMMIT",
                        help="with --against: measure this commit's tree, not the working one")
    args = parser.parse_args(argv)
    names = (list(agents.OPPONENT_NAMES) if args.opponent == "all"
             else args.opponent.split(","))
    for name in (args.ally, *names):
        if name not in agents.team_names():
            parser.error(f"unknown team {name!r}; known: {', '.join(agents.team_names())}")
    if args.against:
        result = compare(args.against, args.rounds, args.seconds, args.ally, names[0],
                         args.here, args.warmup, args.clock)
        if args.json:
            print(json.dumps(result))
        else:
            for key, label in (("ally_us", args.ally), ("opponent_us", names[0]),
                               ("raw_us", "raw physics"),
                               ("ratio", "controllers / raw physics"),
                               ("first_ally_us", f"{args.ally}, first game (first calls)"),
                               ("first_opponent_us", f"{names[0]}, first game (first calls)")):
                if key not in result:
                    continue
                r = result[key]
                if key == "ratio":
                    print(f"{label}: {r['base']:.3f} at {args.against}, {r['here']:.3f} here "
                          f"(median of {args.rounds} interleaved rounds; target <= 0.10)")
                    continue
                print(f"{label}: {r['base']:.1f} us ({args.clock}) per tick at {args.against}, "
                      f"{r['here']:.1f} us here (ratio {r['ratio']:.3f}, median of "
                      f"{args.rounds} interleaved rounds)")
        return [result]
    env = tasks.load("match", random=0, game_seconds=args.seconds + 1.0)
    results = []
    for name in names:
        result = measure(env, args.ally, name, args.rounds, args.seconds, args.warmup,
                         CLOCKS[args.clock])
        results.append(result)
        if args.json:
            print(json.dumps(result))
            continue
        print(f"controllers per tick: {args.ally} {result['ally_us']:.1f} us, "
              f"{name} {result['opponent_us']:.1f} us; raw physics "
              f"{result['raw_us']:.1f} us per tick")
        print(f"controllers / raw physics (median of {args.rounds}): {result['ratio']:.3f} "
              "(target <= 0.10)")
    return results


if __name__ == "__main__":
    main()
