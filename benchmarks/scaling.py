"""Sweep scaling: aggregate simulated seconds per wall second with 1 and 2 local workers,
and how a sweep's wall time grows with games and seeds.

    python benchmarks/scaling.py [--seconds 20] [--runs 4]

Each run is one game of ``--seconds`` of the learning team against the balanced opponent
on physical sensing (the full match). The same sweep is run with 1 worker and with 2,
then with twice the games and twice the seeds (2 workers). Target: 2 workers >= 1.8 x one.
"""

from __future__ import annotations

import argparse
import tempfile
import time

from irss_mj.sweep import SweepConfig, run_sweep


def timed(cfg: SweepConfig, workers: int) -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        # worker processes in both cases, so each pays the same start-up
        result = run_sweep(cfg, out, workers=workers, progress=False, inline=False)
        wall = time.perf_counter() - start
    if result.failures:
        raise SystemExit(f"a run failed: {result.failures[0]['error']}")
    sim = sum(r["sim_seconds"] for r in result.rows)
    return sim, wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--runs", type=int, default=4, help="seeds in the base sweep")
    args = parser.parse_args()

    def config(seeds: int, games: int) -> SweepConfig:
        return SweepConfig.from_mapping({
            "experiment": "match", "grid": {"ally": ["learning"]}, "seeds": seeds,
            "games": games, "settings": {"game_seconds": args.seconds,
                                         "opponent": "opponent_balanced"}})

    base = config(args.runs, 1)
    sim1, wall1 = timed(base, 1)
    sim2, wall2 = timed(base, 2)
    rate1, rate2 = sim1 / wall1, sim2 / wall2
    print(f"{args.runs} runs x 1 game x {args.seconds:g} s, full match")
    print(f"  1 worker : {rate1:6.1f} simulated s per wall s ({wall1:.1f} s)")
    print(f"  2 workers: {rate2:6.1f} simulated s per wall s ({wall2:.1f} s)   "
          f"x{rate2 / rate1:.2f} (target >= 1.8)")
    _, wall_g = timed(config(args.runs, 2), 2)
    _, wall_s = timed(config(2 * args.runs, 1), 2)
    print(f"  twice the games : wall x{wall_g / wall2:.2f}")
    print(f"  twice the seeds : wall x{wall_s / wall2:.2f}")


if __name__ == "__main__":
    main()
