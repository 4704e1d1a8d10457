"""``irss-mj match``: play one game and print the score and statistics.

``--ally`` and ``--opponent`` name teams (:func:`irss_mj.agents.make_team`); with
``--qtable FILE`` a learning ally team loads its Q-tables from FILE when it exists and
saves them there after the match (a corrupt or mismatched file: one line, exit 2).
``--sensing ideal|physical`` picks the observation (default physical: the magnetic pose
system). For a learning ally, ``--json`` also reports the game's ``learning`` counts
({role: {evaluations, dropped, states, ended}}) and ``goal_log`` ([{time_s, team,
last_touch}]: last_touch is the robot last in contact with the ball, from the simulator's
contacts, by its role at the touch) from :class:`irss_mj.agents.cooperative.CooperativeTeam`;
every match also reports ``goal_last_touch`` (that robot's name per goal, the task's).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from irss_mj.commands import UsageError, non_negative_int, positive_float

HELP = "play a match and print the score and statistics"


def add_parser(sub) -> argparse.ArgumentParser:
    from irss_mj.tasks import TASKS

    p = sub.add_parser("match", help=HELP, description=HELP)
    p.add_argument("--task", default="match", help=f"task name ({', '.join(TASKS)})")
    p.add_argument("--seconds", type=positive_float("--seconds"), default=120.0,
                   help="game length in simulated seconds (default 120)")
    p.add_argument("--seed", type=non_negative_int("--seed"), default=0,
                   help="random seed (default 0)")
    p.add_argument("--ally", default="scripted",
                   help="ally team: learning, baseline, scripted or an opponent variant "
                        "(default scripted)")
    p.add_argument("--opponent", default="scripted",
                   help="opponent team, e.g. scripted, opponent_balanced, opponent_defensive, "
                        "opponent_aggressive (default scripted)")
    p.add_argument("--qtable", type=Path,
                   help="Q-table file of a learning ally: loaded if it exists, saved after")
    p.add_argument("--sensing", default="physical",
                   help="ideal or physical (default physical: the magnetic pose system)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", type=Path, help="also write the result as DIR/match.json")
    p.add_argument("--progress", action="store_true", help="show a progress bar")
    return p


def run(args: argparse.Namespace) -> int:
    from irss_mj import tasks
    from irss_mj.agents import make_team, team_names
    from irss_mj.agents.motion import DriveLimits
    from irss_mj.io import write_json
    from irss_mj.match import play_match

    if args.task not in tasks.TASKS:
        raise UsageError(f"unknown task {args.task!r}; known tasks: {', '.join(tasks.TASKS)}")
    for flag, name in (("--ally", args.ally), ("--opponent", args.opponent)):
        if name not in team_names():
            raise UsageError(f"{flag}: unknown team {name!r}; known teams: "
                             f"{', '.join(team_names())}")
    if args.sensing not in ("ideal", "physical"):
        raise UsageError(f"--sensing: {args.sensing!r} is not ideal or physical")
    env = tasks.load(args.task, random=args.seed, game_seconds=args.seconds,
                     sensing=args.sensing)
    limits = DriveLimits.from_geometry(env.physics.robot_geometry)
    ally = make_team(args.ally, limits)
    if args.qtable is not None:
        if not (hasattr(ally, "load") and hasattr(ally, "save")):
            raise UsageError(f"--qtable needs a learning ally team, not {args.ally!r}")
        if args.qtable.exists():
            ally.load(args.qtable)  # QTableFormatError (a ValueError): one line, exit 2
    result = play_match(env, ally, make_team(args.opponent, limits), seed=args.seed,
                        progress=args.progress)
    if args.qtable is not None:
        ally.save(args.qtable)
    out = {"task": args.task, "seed": args.seed, "sensing": args.sensing,
           "ally_team": args.ally, "opponent_team": args.opponent, **result.as_dict()}
    game_log = getattr(ally, "game_log", None)
    if game_log:
        out["learning"] = game_log[-1]["learning"]
        out["goal_log"] = game_log[-1]["goal_log"]
    if args.qtable is not None:
        out["qtable"] = {"path": str(args.qtable), "memory_bytes": ally.memory_bytes(),
                         "states": {role: len(t) for role, t in ally.tables.items()}}
    if args.out is not None:
        write_json(args.out / "match.json", out)
    if args.json:
        print(json.dumps(out))
        return 0
    s = result.score
    print(f"ally {s['ally']} - {s['opponent']} opponent   "
          f"({result.sim_seconds:.0f} s simulated in {result.wall_seconds:.1f} s, "
          f"{out['realtime_factor']:.1f} x real time)")
    bt, po = out["ball_time"], out["possession"]
    print(f"ball time: ally half {bt['ally_half']:.1f} s, "
          f"opponent half {bt['opponent_half']:.1f} s")
    print(f"possession: ally {po['ally']:.1f} s, opponent {po['opponent']:.1f} s, "
          f"loose {po['none']:.1f} s")
    print(f"shots: ally {out['shots']['ally']}, opponent {out['shots']['opponent']}; "
          f"passes: ally {out['passes']['ally']}, opponent {out['passes']['opponent']}; "
          f"free balls: {out['free_balls']}")
    if args.qtable is not None:
        q = out["qtable"]
        print(f"Q-tables saved to {args.qtable}: {q['states']['attacker']} attacker and "
              f"{q['states']['defender']} defender states, {q['memory_bytes']} bytes")
    if args.out is not None:
        print(f"result written to {args.out / 'match.json'}")
    return 0
