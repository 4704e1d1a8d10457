"""``irss-mj play``: a person plays in the MuJoCo viewer (keyboard or gamepad)."""

from __future__ import annotations

import argparse

from irss_mj.commands import UsageError, non_negative_int, positive_float

HELP = "play a match yourself in the MuJoCo viewer"


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("play", help=HELP, description=HELP + ". Keys: arrows (or WASD) move "
                       "your robot in field coordinates, Enter kicks, End stops, Page Down / "
                       "Page Up change robot, Home changes the team's strategy.")
    p.add_argument("--seconds", type=positive_float("--seconds"), default=None,
                   help="end the session after this many seconds (default: when the window "
                   "closes)")
    p.add_argument("--ally", default="learning", help="your team (default learning)")
    p.add_argument("--opponent", default="scripted", help="opponent team (default scripted)")
    p.add_argument("--seed", type=non_negative_int("--seed"), default=0,
                   help="random seed (default 0)")
    p.add_argument("--speed", type=positive_float("--speed"), default=1.2,
                   help="stick speed in m/s (default 1.2)")
    return p


def run(args: argparse.Namespace) -> int:
    from irss_mj import play
    from irss_mj.agents import team_names

    for side in ("ally", "opponent"):
        if getattr(args, side) not in team_names():
            raise UsageError(f"unknown --{side} team {getattr(args, side)!r}; known teams: "
                             f"{', '.join(team_names())}")
    if not play.has_display():
        raise UsageError("play needs a display and none was found (DISPLAY is not set); "
                         "try `xvfb-run irss-mj play --seconds 5` for a headless check")
    result = play.play(args.seconds, args.ally, args.opponent, args.seed, speed=args.speed)
    print(f"played {result.wall_seconds:.1f} s ({result.sim_seconds:.1f} s of game, "
          f"{result.games} games finished): ally {result.goals['ally']} - "
          f"{result.goals['opponent']} opponent; {result.keys} key presses")
    return 0
