"""``irss-mj render``: play a game offscreen and write it as an H.264 MP4."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

from irss_mj.commands import UsageError, non_negative_int, positive_float

HELP = "render a match offscreen to an MP4 video"
#: Set in the environment of the restarted process, so a fallback happens once.
FALLBACK_ENV = "IRSS_MJ_GL_FALLBACK"


def _even_size(name: str):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if value < 16 or value % 2:
            raise argparse.ArgumentTypeError(f"{name} must be an even integer >= 16, got {text!r}")
        return value
    return parse


def add_parser(sub) -> argparse.ArgumentParser:
    from irss_mj.render import CAMERAS

    p = sub.add_parser("render", help=HELP, description=HELP)
    p.add_argument("--task", default="match", help="task name (default match)")
    p.add_argument("--seconds", type=positive_float("--seconds"), default=120.0,
                   help="game length in simulated seconds (default 120)")
    p.add_argument("--out", type=Path, required=True, help="the video file to write (.mp4)")
    p.add_argument("--width", type=_even_size("--width"), default=640, help="pixels (default 640)")
    p.add_argument("--height", type=_even_size("--height"), default=480,
                   help="pixels (default 480)")
    p.add_argument("--fps", type=positive_float("--fps"), default=30.0,
                   help="frames per second, at most 60 (default 30)")
    p.add_argument("--camera", choices=CAMERAS, default="top", help="camera (default top)")
    p.add_argument("--ally", default="scripted", help="ally team (default scripted)")
    p.add_argument("--opponent", default="scripted", help="opponent team (default scripted)")
    p.add_argument("--seed", type=non_negative_int("--seed"), default=0,
                   help="random seed (default 0)")
    p.add_argument("--sensed-markers", action="store_true",
                   help="mark the poses the controllers see over the true robots")
    p.add_argument("--no-shadows", action="store_true", help="faster frames without shadows")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _argv(args: argparse.Namespace) -> list[str]:
    """The command line of ``args`` (to restart with another OpenGL backend)."""
    argv = ["render", "--task", args.task, "--seconds", repr(args.seconds), "--out",
            str(args.out), "--width", str(args.width), "--height", str(args.height), "--fps",
            repr(args.fps), "--camera", args.camera, "--ally", args.ally, "--opponent",
            args.opponent, "--seed", str(args.seed)]
    flags = (("sensed_markers", "--sensed-markers"), ("no_shadows", "--no-shadows"),
             ("quiet", "--quiet"))
    return argv + [flag for attr, flag in flags if getattr(args, attr)]


def run(args: argparse.Namespace) -> int:
    from irss_mj import render, tasks
    from irss_mj.agents import make_team, team_names
    from irss_mj.agents.motion import DriveLimits

    if args.task not in tasks.TASKS:
        raise UsageError(f"unknown task {args.task!r}; known tasks: {', '.join(tasks.TASKS)}")
    for side in ("ally", "opponent"):
        if getattr(args, side) not in team_names():
            raise UsageError(f"unknown --{side} team {getattr(args, side)!r}; known teams: "
                             f"{', '.join(team_names())}")
    if args.out.suffix.lower() != ".mp4":
        raise UsageError(f"--out must be an .mp4 file, got {str(args.out)!r}")
    settings = render.VideoSettings(width=args.width, height=args.height, fps=args.fps,
                                    camera=args.camera, shadows=not args.no_shadows)
    try:
        render.gl_backend()
    except render.GLBackendError as e:
        if e.fallback is None or os.environ.get(FALLBACK_ENV):
            print(f"irss-mj: error: {e}", file=sys.stderr)
            return 1
        # PyOpenGL cannot change platform inside a process: restart with the one that works.
        print(f"irss-mj: {e}; restarting with MUJOCO_GL={e.fallback}", file=sys.stderr)
        env = dict(os.environ, MUJOCO_GL=e.fallback, PYOPENGL_PLATFORM=e.fallback,
                   **{FALLBACK_ENV: "1"})
        return subprocess.call([sys.executable, "-m", "irss_mj.cli", *_argv(args)], env=env)
    env = tasks.load(args.task, random=args.seed, game_seconds=args.seconds)
    limits = DriveLimits.from_geometry(env.physics.robot_geometry)
    ally, opponent = make_team(args.ally, limits), make_team(args.opponent, limits)
    result = render.render_match(env, ally, opponent, args.out, settings, seed=args.seed,
                                 show_sensed=args.sensed_markers, progress=not args.quiet)
    score = result.score or {"ally": 0, "opponent": 0}
    print(f"wrote {result.path}: {result.frames} frames, {result.width}x{result.height} at "
          f"{result.fps:g} fps, {result.sim_seconds:.0f} s of play rendered in "
          f"{result.wall_seconds:.1f} s ({result.frames_per_second:.1f} frames/s, "
          f"{result.backend}); ally {score['ally']} - {score['opponent']} opponent")
    return 0
