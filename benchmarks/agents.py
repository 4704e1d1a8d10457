"""Per-tick cost of the controllers against raw physics, in one run.

    python benchmarks/agents.py [--rounds 7] [--seconds 10] [--ally learning]
                                [--opponent opponent_balanced | NAME,NAME | all] [--json]
                                [--against COMMIT]

Each round plays ``--seconds`` of a 3 vs 3 game through the environment, timing only the
two teams' ``act`` and ``observe`` calls (six robots: operator, attacker, defender and
three opponents; the runner's ``team_view`` is not counted), and records the wheel
commands. It then replays those commands from the same start on a bare ``MjData`` with
``mj_step`` (the model's substeps per 60 Hz tick) and times that. The figure is the median over
rounds of controller time per tick / raw physics time per tick (target <= 0.10), one line
per opponent (``all``: every opponent variant and the scripted team).

``--against COMMIT`` compares the working tree with a commit: the commit's tree is
exported (``git archive``) and each round runs this benchmark once in a fresh process for
each tree, alternating, so both share the machine's load; it prints the median per-tick
cost of each team in each tree and their ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from irss_mj import agents, tasks
from irss_mj.agents.observation import team_view


def one_round(env, ally, opponent, steps: int, seed: int) -> dict:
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
        t0 = time.perf_counter()
        actions[k, :n_ally] = ally.act(av)
        t1 = time.perf_counter()
        actions[k, n_ally:] = opponent.act(ov)
        t2 = time.perf_counter()
        ts = env.step(actions[k])
        av = team_view(ts.observation, "ally", n_ally)
        ov = team_view(ts.observation, "opponent", n_ally)
        reward = ts.reward or 0.0
        t3 = time.perf_counter()
        for team, view, sign in ((ally, av, 1.0), (opponent, ov, -1.0)):
            observe = getattr(team, "observe", None)
            if observe is not None:
                observe(view, sign * reward)
        t4 = time.perf_counter()
        t_ally += (t1 - t0) + (t4 - t3)  # observe of both teams charged to the ally
        t_opp += t2 - t1
    n_sub = int(round(env.control_timestep() / p.timestep()))
    d = start
    index = p.layout.ctrl
    t0 = time.perf_counter()
    for a in actions:
        d.ctrl[index] = a
        mujoco.mj_step(m, d, n_sub)
    raw = time.perf_counter() - t0
    return {"ally_us": t_ally / steps * 1e6, "opponent_us": t_opp / steps * 1e6,
            "raw_us": raw / steps * 1e6, "ratio": (t_ally + t_opp) / raw}


def measure(env, ally_name: str, opponent_name: str, rounds: int, seconds: float) -> dict:
    limits = agents.DriveLimits.from_geometry(env.physics.robot_geometry)
    ally = agents.make_team(ally_name, limits)
    opponent = agents.make_team(opponent_name, limits)
    steps = int(round(seconds * 60))
    results = [one_round(env, ally, opponent, steps, seed=r) for r in range(rounds)]
    result = {"ally": ally_name, "opponent": opponent_name, "rounds": rounds,
              "ticks_per_round": steps,
              **{key: statistics.median(r[key] for r in results)
                 for key in ("ally_us", "opponent_us", "raw_us", "ratio")}}
    if hasattr(ally, "memory_bytes"):
        result["qtable_bytes"] = ally.memory_bytes()
    return result


def _export(repo: Path, commit: str, into: Path) -> Path:
    archive = subprocess.run(["git", "-C", str(repo), "archive", commit], check=True,
                             capture_output=True).stdout
    into.mkdir()
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into


def compare(commit: str, rounds: int, seconds: float, ally: str, opponent: str,
            here_commit: str | None = None) -> dict:
    """Median per-tick costs of this tree (or ``here_commit``'s) and ``commit``'s, one
    process per tree and round, alternating."""
    here = Path(__file__).resolve().parent.parent
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"base": _export(here, commit, Path(tmp) / "base"),
                 "here": here if here_commit is None
                 else _export(here, here_commit, Path(tmp) / "here")}
        runs: dict[str, list[dict]] = {name: [] for name in trees}
        for _ in range(rounds):
            for name, tree in trees.items():
                env = dict(os.environ, PYTHONPATH=str(tree))
                out = subprocess.run(
                    [sys.executable, str(tree / "benchmarks" / "agents.py"), "--rounds", "1",
                     "--seconds", str(seconds), "--ally", ally, "--opponent", opponent,
                     "--json"], env=env, check=True, capture_output=True, text=True).stdout
                runs[name].append(json.loads(out.strip().splitlines()[-1]))
    result = {"commit": commit, "rounds": rounds, "seconds": seconds}
    for key in ("ally_us", "opponent_us", "raw_us"):
        base = statistics.median(r[key] for r in runs["base"])
        now = statistics.median(r[key] for r in runs["here"])
        result[key] = {"base": base, "here": now, "ratio": now / base}
    return result


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated s per round")
    parser.add_argument("--ally", default="learning")
    parser.add_argument("--opponent", default="opponent_balanced",
                        help="a team name, names separated by commas, or all")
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
                         args.here)
        if args.json:
            print(json.dumps(result))
        else:
            for key, label in (("ally_us", args.ally), ("opponent_us", names[0]),
                               ("raw_us", "raw physics")):
                r = result[key]
                print(f"{label}: {r['base']:.1f} us per tick at {args.against}, "
                      f"{r['here']:.1f} us here (ratio {r['ratio']:.3f}, median of "
                      f"{args.rounds} interleaved rounds)")
        return [result]
    env = tasks.load("match", random=0, game_seconds=args.seconds + 1.0)
    results = []
    for name in names:
        result = measure(env, args.ally, name, args.rounds, args.seconds)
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
