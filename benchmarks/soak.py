"""Soak: many games with faults injected at a set rate; incidents, recoveries, data lost.

    python benchmarks/soak.py [--games 200] [--seconds 120] [--fault-rate 0.02] [--out DIR]

Every game is a learning team against the balanced opponent on physical sensing with a
faulty front end (dropped radio slots, a dead wire channel). During play, physics faults
of every kind (``irss_mj.tasks.soccer.INCIDENT_KINDS``) are injected at random, at
``--fault-rate`` per simulated second. After each game its row is appended to
``DIR/soak.csv`` through an atomic rewrite, so a killed soak loses nothing and
``--resume`` carries on. The report: games played, faults injected, incidents detected and
recovered (by kind), games that crashed, rows lost (must be 0).
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from irss_mj import tasks
from irss_mj.agents import make_team
from irss_mj.io import write_atomic
from irss_mj.match import Game
from irss_mj.sensing import FrontEnd
from irss_mj.tasks.observers import SensingConfig
from irss_mj.tasks.soccer import INCIDENT_KINDS

FIELDS = ["game", "seed", "ally_goals", "opponent_goals", "faults_injected",
          *[f"incident_{k}" for k in INCIDENT_KINDS], "lost_slots", "filter_restarts",
          "crashed", "wall_s"]


def play_game(game_index: int, seconds: float, fault_rate: float, seed: int,
              sensing) -> dict:
    rng = np.random.default_rng([seed, game_index])
    env = tasks.load("match", random=int(rng.integers(2**31)), game_seconds=seconds,
                     sensing=sensing)
    game = Game(env, make_team("learning"), make_team("opponent_balanced"), seed=game_index)
    start = time.perf_counter()
    row = {"game": game_index, "seed": seed, "faults_injected": 0, "crashed": 0}
    p_fault = fault_rate * env.control_timestep()

    def inject(game: Game) -> None:
        if rng.random() < p_fault:
            env.physics.inject_fault(str(rng.choice(INCIDENT_KINDS)),
                                     robot=int(rng.integers(env.physics.n_robots)))
            row["faults_injected"] += 1

    try:
        game.reset()
        game.play(before_step=inject)
        stats = env.task.stats
        row.update(ally_goals=stats.goals["ally"], opponent_goals=stats.goals["opponent"])
        row.update({f"incident_{k}": v for k, v in stats.incidents.items()})
        counters = env.task.observer.counters
        row.update(lost_slots=counters.get("lost_slots", 0),
                   filter_restarts=counters.get("restarts", 0))
    except Exception as e:  # noqa: BLE001 - a crash is what the soak counts
        row["crashed"] = 1
        print(f"game {game_index} crashed: {type(e).__name__}: {e}", file=sys.stderr)
    row["wall_s"] = round(time.perf_counter() - start, 3)
    return row


def write_rows(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=FIELDS, restval="")
    w.writeheader()
    w.writerows(rows)
    write_atomic(path, buf.getvalue())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--games", type=int, default=200)
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--fault-rate", type=float, default=0.02, help="faults per sim s")
    parser.add_argument("--drop-prob", type=float, default=0.05, help="radio slot loss")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("outputs/soak"))
    parser.add_argument("--resume", action="store_true")
    args = parser.parse_args()
    path = args.out / "soak.csv"
    rows = []
    if args.resume and path.exists():
        with path.open() as f:
            rows = list(csv.DictReader(f))
    centre_wire = FrontEnd().grid.x_channel(0.0)
    sensing = SensingConfig(frontend=FrontEnd(drop_prob=args.drop_prob,
                                              dead_channels=(centre_wire,)))
    for game in tqdm(range(len(rows), args.games), desc="soak", initial=len(rows),
                     total=args.games):
        rows.append(play_game(game, args.seconds, args.fault_rate, args.seed, sensing))
        write_rows(path, rows)
    with path.open() as f:
        saved = list(csv.DictReader(f))
    lost = args.games - len(saved)
    injected = sum(int(r["faults_injected"]) for r in saved)
    detected = {k: sum(int(r[f"incident_{k}"] or 0) for r in saved) for k in INCIDENT_KINDS}
    crashed = sum(int(r["crashed"]) for r in saved)
    print(f"games {len(saved)} of {args.games} x {args.seconds:g} s, faults injected "
          f"{injected}, incidents recovered {sum(detected.values())} {detected}, crashed games "
          f"{crashed}, rows lost {lost}")
    print(f"radio slots lost {sum(int(r['lost_slots'] or 0) for r in saved)}, filter restarts "
          f"{sum(int(r['filter_restarts'] or 0) for r in saved)}; rows in {path}")


if __name__ == "__main__":
    main()
