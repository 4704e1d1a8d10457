"""What every experiment's command line shares: the common options and the outputs."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from irss_mj.io import write_json


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a bad argument is one line on stderr and exit status 2 (no usage)."""

    def error(self, message: str):
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def fail(message: str):
    """Bad input found after parsing: one line on stderr, exit status 2."""
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)


def mean_entry(values) -> dict:
    """``{goal_difference, ci_low, ci_high, games}`` of per-game goal differences."""
    from irss_mj.stats import mean_interval

    mean, low, high = mean_interval(values)
    return {"goal_difference": mean, "ci_low": low, "ci_high": high, "games": len(values)}


def add_common_arguments(p: argparse.ArgumentParser, module) -> None:
    d = module.DEFAULTS
    p.add_argument("--out", type=Path, required=True, help="output folder (created)")
    p.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    p.add_argument("--seeds", type=int, default=None,
                   help=f"number of seeds, run in parallel (default {d['seeds']})")
    p.add_argument("--games", type=int, default=None,
                   help=f"games (or trials) per run (default {d['games']})")
    p.add_argument("--resume", action="store_true",
                   help="continue from the checkpoints in --out (same results as one run)")
    p.add_argument("--quick", action="store_true",
                   help="a small version for tests (seconds, not hours)")
    p.add_argument("--workers", type=int, default=None,
                   help="parallel processes (default: one per run, at most the cores)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--trust-pickle-checkpoints", action="store_true",
                   help="with --resume: convert old (format 1, pickle) checkpoints in --out "
                        "to the current format; loading a pickle runs any code it holds, so "
                        "only for files you wrote yourself")
    p.add_argument("--stop-after", type=int, default=None, help=argparse.SUPPRESS)


def run_options(args) -> dict:
    """The keyword arguments of :func:`irss_mj.runs.run_all` that the common options set."""
    return {"resume": args.resume, "workers": args.workers, "progress": not args.no_progress,
            "stop_after": args.stop_after, "trust_pickles": args.trust_pickle_checkpoints}


def settings(module, args) -> dict:
    """Seeds and game counts after --quick and the explicit options."""
    d = dict(module.DEFAULTS)
    if args.quick:
        d.update(module.QUICK)
    if args.seeds is not None:
        d["seeds"] = args.seeds
    if args.games is not None:
        d["games"] = args.games
    if d["seeds"] < 1 or d["games"] < 1:
        fail("--seeds and --games must be at least 1")
    d["seed_list"] = list(range(args.seed, args.seed + d["seeds"]))
    return d


def run_experiment(module, args) -> int:
    from irss_mj.runs import CheckpointError, Interrupted, package_versions, write_csv

    start = time.perf_counter()
    try:
        rows, summary, figures = module.run(args, settings(module, args))
    except Interrupted as e:
        print(f"interrupted: {e}", file=sys.stderr)
        return 3
    except CheckpointError as e:  # damaged, foreign, old or another run's: one line
        print(f"error: {e}", file=sys.stderr)
        return 2
    out: Path = args.out
    write_csv(out / "results.csv", rows)
    summary = {"experiment": module.NAME, **summary,
               "outputs": {"results": "results.csv", "figures": figures},
               "versions": package_versions(),
               "timing": {**summary.get("timing", {}),
                          "wall_seconds_this_call": time.perf_counter() - start}}
    write_json(out / "summary.json", summary)
    print(f"{module.NAME}: wrote {out / 'results.csv'}, {out / 'summary.json'}, "
          f"{len(figures)} figure(s)")
    return 0


def standalone(module) -> None:
    """``python -m experiments.MODULE ...`` (the same options as the dispatcher)."""
    p = OneLineParser(prog=f"python -m {module.__name__}", description=module.HELP)
    add_common_arguments(p, module)
    getattr(module, "add_arguments", lambda _: None)(p)  # its own options
    sys.exit(run_experiment(module, p.parse_args()))
