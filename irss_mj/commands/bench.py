"""``irss-mj bench``: raw physics, environment and full-match throughput, interleaved."""

from __future__ import annotations

import argparse
import dataclasses
import json

from irss_mj.commands import non_negative_int, positive_float

HELP = "measure throughput: raw mj_step, the environment and the full match"


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("bench", help=HELP, description=HELP)
    p.add_argument("--rounds", type=non_negative_int("--rounds"), default=5,
                   help="interleaved rounds (default 5)")
    p.add_argument("--seconds", type=positive_float("--seconds"), default=2.0,
                   help="simulated seconds per round and loop (default 2)")
    p.add_argument("--no-render", action="store_true", help="skip the render measurement")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def run(args: argparse.Namespace) -> int:
    from irss_mj import bench
    from irss_mj.commands import UsageError

    if args.rounds < 1:
        raise UsageError("--rounds must be >= 1")
    result = bench.run(rounds=args.rounds, seconds=args.seconds, render=not args.no_render,
                       progress=not args.json)
    print(json.dumps(dataclasses.asdict(result)) if args.json else result.table())
    return 0
