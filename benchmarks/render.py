"""Render cost: ``irss_mj.render.FrameRenderer`` (overlay text, operator halo, sensed-pose
markers) against a bare ``mujoco.Renderer`` at the same size and settings, interleaved in
one run; then the same frames streamed into H.264 through ffmpeg.

    python benchmarks/render.py [--sizes 640x480 320x240] [--frames 60] [--rounds 5] [--json]

Both renderers draw the same states (a scripted game, stepped between frames outside the
timing) with the model's visual settings (shadows on), from the ``top`` camera. Per round
and size: the bare renderer's frames per second, ours, their ratio (time per frame, ours
over bare; target <= 1.15) and ours with encoding (render + write to ffmpeg, which
encodes in its own process). Medians over rounds; absolute rates drift on a shared
machine, the ratio holds.
"""

# ruff: noqa: E402
from __future__ import annotations

import os

# mujoco.Renderer picks its OpenGL backend when mujoco is first imported: the same one as
# irss_mj (EGL unless MUJOCO_GL says otherwise), not GLFW, which needs a display.
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from irss_mj import render, tasks
from irss_mj.agents import make_team
from irss_mj.agents.motion import DriveLimits
from irss_mj.match import Game


def game_states(frames: int, seed: int = 0) -> list[np.ndarray]:
    """Physics states of a scripted game, two control steps (one 30 fps frame) apart."""
    env = tasks.load("match", random=seed, game_seconds=frames / 30.0 + 1.0)
    limits = DriveLimits.from_geometry(env.physics.robot_geometry)
    game = Game(env, make_team("scripted", limits), make_team("scripted", limits), seed)
    game.reset()
    size = mujoco.mj_stateSize(env.physics.model.ptr, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    states = []
    for _ in range(frames):
        state = np.empty(size)
        mujoco.mj_getState(env.physics.model.ptr, env.physics.data.ptr, state,
                           mujoco.mjtState.mjSTATE_FULLPHYSICS)
        states.append(state)
        for _ in range(2):
            game.step()
    return env, states


def _set(model, data, state) -> None:
    mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(model, data)


def bench_round(env, states, width: int, height: int) -> dict:
    model, data = env.physics.model.ptr, env.physics.data.ptr
    settings = render.VideoSettings(width=width, height=height)
    bare = mujoco.Renderer(model, height=height, width=width)
    ours = render.FrameRenderer(model, settings)
    sensed = env.physics.robot_pose()
    t_bare, t_ours = [], []
    for k, state in enumerate(states):
        _set(model, data, state)
        pose = env.physics.robot_pose()
        sensed[:] = pose
        sensed[:, :2] += 0.01  # a 1 cm sensing error: markers beside the robots
        overlay = render.match_overlay((k % 3, 1), float(data.time), 120.0, "ally0")
        for which in ((0, 1) if k % 2 else (1, 0)):  # alternate who goes first
            start = time.perf_counter()
            if which == 0:
                bare.update_scene(data, camera="top")
                bare.render()
                t_bare.append(time.perf_counter() - start)
            else:
                ours.render(data, overlay, operator_xy=pose[0, :2], sensed_pose=sensed,
                            n_ally=3)
                t_ours.append(time.perf_counter() - start)
    bare.close()
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        with render.VideoWriter(Path(tmp) / "bench.mp4", settings) as video:
            for k, state in enumerate(states):
                _set(model, data, state)
                pose = env.physics.robot_pose()
                overlay = render.match_overlay((k % 3, 1), float(data.time), 120.0, "ally0")
                video.write(ours.render(data, overlay, operator_xy=pose[0, :2],
                                        sensed_pose=pose, n_ally=3))
        t_video = time.perf_counter() - start  # includes ffmpeg finishing the file
    ours.close()
    # Medians of per-frame times: robust to the other jobs of a shared machine.
    bare_s, ours_s = statistics.median(t_bare), statistics.median(t_ours)
    return {"bare_fps": 1.0 / bare_s, "ours_fps": 1.0 / ours_s, "ratio": ours_s / bare_s,
            "video_fps": len(states) / t_video}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", nargs="+", default=["640x480", "320x240"])
    parser.add_argument("--frames", type=int, default=60, help="frames per round and size")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    sizes = [tuple(int(v) for v in s.lower().split("x")) for s in args.sizes]
    env, states = game_states(args.frames)
    rows = {f"{w}x{h}": [] for w, h in sizes}
    for _ in range(args.rounds):
        for w, h in sizes:
            rows[f"{w}x{h}"].append(bench_round(env, states, w, h))
    result = {"backend": render.gl_backend(), "frames": args.frames, "rounds": args.rounds,
              "sizes": {name: {key: statistics.median(r[key] for r in runs) for key in runs[0]}
                        for name, runs in rows.items()}}
    if args.json:
        print(json.dumps(result))
        return result
    print(f"offscreen {result['backend']}, top camera, shadows on, {args.rounds} interleaved "
          f"rounds of {args.frames} frames (medians of per-frame times)")
    print(f"  {'size':>9}  {'bare fps':>9}  {'ours fps':>9}  {'ours/bare':>9}  "
          f"{'+ H.264 fps':>11}")
    for name, r in result["sizes"].items():
        print(f"  {name:>9}  {r['bare_fps']:9.1f}  {r['ours_fps']:9.1f}  {r['ratio']:9.3f}  "
              f"{r['video_fps']:11.1f}")
    print("  ours/bare is time per frame (target <= 1.15)")
    return result


if __name__ == "__main__":
    main()
