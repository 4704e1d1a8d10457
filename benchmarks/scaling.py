"""Worker start-up and steady-state scaling of a study's runs, locally and on Ray.

    python benchmarks/scaling.py [--game-seconds 10] [--play-seconds 30] [--workers 1 2]
                                 [--rounds 3] [--sensing ideal] [--no-ray]

Every worker plays runs of sim-human's learning arm through the runner the studies use
(:func:`irss_mj.runs.run_one`: checkpoint after every game), one run per worker.

1. **Warm-up**: one game in this process, so that the kernels are compiled and cached.
2. **Start-up of a fresh worker** (the runner's spawn context): seconds from submitting
   the job to the runner imported in the new process, to the game's modules imported, to
   the state built (environment and teams: ready to play), the first and the second game's
   wall time (their difference is what the first game pays to load kernels), and the
   numba cache hits and misses in that process (a miss is a compilation).
3. **Steady state**: ``--rounds`` rounds of 1, then 2 workers, each playing about
   ``--play-seconds``; the ratio is taken within each round (the host's speed drifts by
   tens of per cent within minutes) and its median over the rounds is the figure. The
   rate is aggregate simulated seconds per wall second inside the window in which every
   worker plays (the last worker's first game start to the first worker's last game end;
   a game cut by the window counts pro rata), so start-up is not in it; start-up per
   worker (submit to first game) and its share of the whole wall time are printed apart.
   Target: 2 workers >= 1.8 x one on 2 cores.
4. The same on a local Ray instance (``num_cpus`` = the most workers asked for).

The load average is printed with the figures: on a shared machine the ratio says more
about the other processes than about this code, and must be measured on a quiet one.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import math
import multiprocessing as mp
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def study_config(game_seconds: float, sensing: str) -> dict:
    from experiments import sim_human

    return {**sim_human.base_config(False), "game_seconds": game_seconds, "sensing": sensing,
            "ally": "learning"}


# ---- in the worker ---------------------------------------------------------------------
def numba_cache_counts() -> tuple[int, int, int]:
    """(kernels called, cache hits, cache misses) over every numba kernel of this process
    (all dispatchers alive, wherever they are held); a miss is a compilation."""
    import gc

    try:
        from numba.core.registry import CPUDispatcher
    except ImportError:
        return 0, 0, 0
    called = hits = misses = 0
    for obj in gc.get_objects():
        if isinstance(obj, CPUDispatcher) and obj.signatures:
            stats = obj.stats
            called += 1
            hits += sum(stats.cache_hits.values())
            misses += sum(stats.cache_misses.values())
    return called, hits, misses


def probe(t_submit: float, config: dict) -> dict:
    """A fresh worker's start-up, phase by phase (monotonic clock, shared by processes)."""
    t_runner = time.monotonic()  # the runner module is imported with this function's own
    import importlib

    from irss_mj.runs import game_seed

    match = importlib.import_module("experiments._match")
    t_imported = time.monotonic()
    state = match.setup(config, 0)
    t_ready = time.monotonic()
    walls = []
    for index in range(2):
        start = time.monotonic()
        match.play(state, config, index, game_seed(0, index))
        walls.append(time.monotonic() - start)
    called, hits, misses = numba_cache_counts()
    return {"to_runner_s": t_runner - t_submit, "imports_s": t_imported - t_runner,
            "setup_s": t_ready - t_imported, "ready_s": t_ready - t_submit,
            "first_game_s": walls[0], "second_game_s": walls[1], "kernels": called,
            "cache_hits": hits, "cache_misses": misses}


def play_run(t_submit: float, config: dict, seed: int, n_games: int, out: str) -> dict:
    """One run of ``n_games`` through the runner; each game's end time and wall seconds."""
    from irss_mj.runs import RunSpec, checkpoint_path, read_checkpoint, run_one

    ends: list[float] = []
    spec = RunSpec.in_module("experiments._match", f"bench_seed{seed}", config, seed, n_games)
    rows, _, _ = run_one(spec, out, report=lambda n: ends.append(time.monotonic()))
    walls = read_checkpoint(checkpoint_path(out, spec.key)).wall_s
    return {"t_submit": t_submit, "ends": ends, "walls": walls,
            "sim": [r["sim_seconds"] for r in rows]}


# ---- in the parent ---------------------------------------------------------------------
def steady_rate(results: list[dict]) -> dict:
    """Aggregate simulated s per wall s inside the window where every worker plays."""
    games = [[(e - w, e, s) for e, w, s in zip(r["ends"], r["walls"], r["sim"], strict=True)]
             for r in results]
    lo = max(g[0][0] for g in games)
    hi = min(g[-1][1] for g in games)
    sim = 0.0
    for g in games:
        for start, end, s in g:
            overlap = max(0.0, min(end, hi) - max(start, lo))
            sim += s * overlap / (end - start)
    startup = [g[0][0] - r["t_submit"] for g, r in zip(games, results, strict=True)]
    total = max(g[-1][1] for g in games) - min(r["t_submit"] for r in results)
    return {"rate": sim / (hi - lo) if hi > lo else math.nan, "window_s": hi - lo,
            "startup_s": startup, "total_s": total,
            "startup_share": sum(startup) / len(startup) / total}


def local_jobs(fn, args_list: list[tuple], workers: int) -> list[dict]:
    ctx = mp.get_context("spawn")  # as irss_mj.runs' pool
    with cf.ProcessPoolExecutor(workers, mp_context=ctx) as ex:
        futures = [ex.submit(fn, time.monotonic(), *args) for args in args_list]
        return [f.result() for f in futures]


def ray_jobs(ray, fn, args_list: list[tuple]) -> list[dict]:
    remote = ray.remote(fn)
    refs = [remote.remote(time.monotonic(), *args) for args in args_list]
    return ray.get(refs)


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} CPUs"


def report_probe(label: str, p: dict) -> None:
    print(f"  {label}: ready to play {p['ready_s']:.2f} s after submit (runner "
          f"{p['to_runner_s']:.2f} + game imports {p['imports_s']:.2f} + setup "
          f"{p['setup_s']:.2f}); first game {p['first_game_s']:.2f} s, second "
          f"{p['second_game_s']:.2f} s; numba: {p['kernels']} kernels called, "
          f"{p['cache_hits']} cache hits, {p['cache_misses']} misses (compilations)")


def scaling(label: str, run_jobs, config: dict, n_games: int, worker_counts, out: Path,
            rounds: int) -> None:
    """``rounds`` rounds, each measuring every worker count in turn (1, 2, 1, 2, ...): the
    host's speed drifts by tens of per cent within minutes, so the ratio is taken within
    each round and the median over rounds is the figure."""
    ratios = []
    for k in range(rounds):
        rates = {}
        for w in worker_counts:
            jobs = [(config, seed, n_games, str(out / f"{label}{k}_{w}")) for seed in range(w)]
            r = steady_rate(run_jobs(play_run, jobs, w))
            if not r["window_s"] > 0:
                print(f"  {label} {w} worker(s): the workers never all played at once "
                      f"(start-up {r['startup_s']} s): give them more --play-seconds")
                continue
            rates[w] = r["rate"]
            startup = ", ".join(f"{s:.2f}" for s in r["startup_s"])
            print(f"  {label} round {k + 1}, {w} worker(s): {r['rate']:6.2f} simulated s per "
                  f"wall s over a {r['window_s']:.0f} s window; start-up per worker {startup} s "
                  f"({100 * r['startup_share']:.1f} % of {r['total_s']:.0f} s); {load()}")
        if 1 in rates and 2 in rates:
            ratios.append(rates[2] / rates[1])
            print(f"  {label} round {k + 1}: 2 workers / 1 = x{ratios[-1]:.2f}")
    if ratios:
        each = ", ".join(f"x{q:.2f}" for q in ratios)
        print(f"  {label}: 2 workers / 1 = x{statistics.median(ratios):.2f} median of "
              f"{len(ratios)} rounds ({each}; target >= 1.8)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--game-seconds", type=float, default=10.0)
    parser.add_argument("--play-seconds", type=float, default=30.0,
                        help="wall seconds each worker plays in the steady-state runs")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--sensing", default="ideal", choices=["ideal", "physical"])
    parser.add_argument("--rounds", type=int, default=3,
                        help="rounds of alternating worker counts; the median ratio is reported")
    parser.add_argument("--no-ray", action="store_true")
    args = parser.parse_args()
    config = study_config(args.game_seconds, args.sensing)
    print(f"sim-human learning arm, {args.game_seconds:g} s games, {args.sensing} sensing; "
          f"{load()}")

    start = time.monotonic()
    probe(time.monotonic(), config)  # warm-up: kernels compiled and cached
    second = probe(time.monotonic(), config)  # in this process: the game itself
    game_wall = second["second_game_s"]
    print(f"warm-up {time.monotonic() - start:.1f} s; a game of {args.game_seconds:g} s "
          f"takes {game_wall:.2f} s here (real-time factor {args.game_seconds / game_wall:.1f})")
    n_games = max(3, math.ceil(args.play_seconds / game_wall))

    print("start-up of a fresh worker (warm caches)")
    fresh = local_jobs(probe, [(config,)], 1)[0]
    report_probe("local", fresh)
    # long enough that a worker's start-up (ready, plus the first game's kernel loading)
    # is under 5 % of the wall time
    startup = fresh["ready_s"] + fresh["first_game_s"] - fresh["second_game_s"]
    n_games = max(n_games, math.ceil(19 * startup / game_wall))
    with tempfile.TemporaryDirectory() as tmp:
        print(f"steady state: {n_games} games per worker ({n_games * game_wall:.0f} s)")
        scaling("local", lambda fn, jobs, w: local_jobs(fn, jobs, w), config, n_games,
                args.workers, Path(tmp), args.rounds)
        if args.no_ray:
            return
        try:
            import ray
        except ImportError:
            print("ray: not installed (pip install 'irss-mj[ray]'); skipped")
            return
        t = time.monotonic()
        ray.init(num_cpus=max(args.workers), include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": {"PYTHONPATH": os.pathsep.join(
                     [str(ROOT), os.environ.get("PYTHONPATH", "")])}})
        print(f"ray: a local instance started in {time.monotonic() - t:.1f} s")
        try:
            report_probe("ray", ray_jobs(ray, probe, [(config,)])[0])
            scaling("ray", lambda fn, jobs, w: ray_jobs(ray, fn, jobs), config, n_games,
                    args.workers, Path(tmp), args.rounds)
        finally:
            ray.shutdown()


if __name__ == "__main__":
    main()
