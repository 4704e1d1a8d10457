"""The ``irss-mj`` command: the library's own jobs.

    irss-mj match [--task match] [--seconds S] [--seed N] [--json] [--out DIR] [--progress]

Bad arguments print one line naming the problem and exit with status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from pathlib import Path

EXIT_USAGE = 2


class UsageError(Exception):
    """A bad argument or input: one line to the user, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump, exit 2
        raise UsageError(message)


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seconds must be a number, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"--seconds must be positive, got {text!r}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seed must be an integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"--seed must be >= 0, got {text!r}")
    return value


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename (never half-written)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def build_parser() -> argparse.ArgumentParser:
    from irss_mj.tasks import TASKS

    parser = _Parser(prog="irss-mj", description="Interactive robot soccer in MuJoCo.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    m = sub.add_parser("match", help="play a match and print the score and statistics")
    m.add_argument("--task", default="match", help=f"task name ({', '.join(TASKS)})")
    m.add_argument("--seconds", type=_positive_seconds, default=120.0,
                   help="game length in simulated seconds (default 120)")
    m.add_argument("--seed", type=_seed, default=0, help="random seed (default 0)")
    m.add_argument("--json", action="store_true", help="print one JSON object")
    m.add_argument("--out", type=Path, help="also write the result as DIR/match.json")
    m.add_argument("--progress", action="store_true", help="show a progress bar")
    return parser


def cmd_match(args: argparse.Namespace) -> int:
    from irss_mj import tasks
    from irss_mj.agents.motion import DriveLimits
    from irss_mj.agents.scripted import ScriptedTeam
    from irss_mj.match import play_match

    if args.task not in tasks.TASKS:
        raise UsageError(f"unknown task {args.task!r}; known tasks: {', '.join(tasks.TASKS)}")
    env = tasks.load(args.task, random=args.seed, game_seconds=args.seconds)
    limits = DriveLimits.from_geometry(env.physics.robot_geometry)
    result = play_match(env, ScriptedTeam(limits), ScriptedTeam(limits), seed=args.seed,
                        progress=args.progress)
    out = {"task": args.task, "seed": args.seed, **result.as_dict()}
    text = json.dumps(out, indent=None if args.json else 2)
    if args.out is not None:
        write_atomic(args.out / "match.json", json.dumps(out, indent=2) + "\n")
    if args.json:
        print(text)
    else:
        s = result.score
        print(f"ally {s['ally']} - {s['opponent']} opponent   "
              f"({result.sim_seconds:.0f} s simulated in {result.wall_seconds:.1f} s, "
              f"{out['realtime_factor']:.1f} x real time)")
        bt = out["ball_time"]
        po = out["possession"]
        print(f"ball time: ally half {bt['ally_half']:.1f} s, opponent half "
              f"{bt['opponent_half']:.1f} s")
        print(f"possession: ally {po['ally']:.1f} s, opponent {po['opponent']:.1f} s, "
              f"loose {po['none']:.1f} s")
        print(f"shots: ally {out['shots']['ally']}, opponent {out['shots']['opponent']}; "
              f"passes: ally {out['passes']['ally']}, opponent {out['passes']['opponent']}; "
              f"free balls: {out['free_balls']}")
        if args.out is not None:
            print(f"result written to {args.out / 'match.json'}")
    return 0


COMMANDS = {"match": cmd_match}


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except UsageError as e:
        print(f"irss-mj: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except ValueError as e:  # bad values found deeper (parameters, configs)
        print(f"irss-mj: error: {e}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
