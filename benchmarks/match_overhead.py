"""The full match against raw physics of the same play, and where the rest of a tick goes.

    python benchmarks/match_overhead.py [--ticks 300] [--rounds 5] [--seed 0] [--parts]
                                        [--layers] [--json]
                                        [--against COMMIT [--here COMMIT]]

The full match (:class:`irss_mj.match.Game`: physical sensing, tracking, the learning team
against the balanced opponent) plays ``--ticks`` control steps per round after a warm-up
of 60 (the sensor's tables and the kernels' first calls), alternating every half
simulated second with bare ``mj_step`` (the model's substeps per tick) replaying that
half second's wheel commands from its start state on a bare ``MjData``. Both are timed
in this thread's CPU time, so the time the process waits for a core on a shared machine
is left out. ``full_over_raw`` is raw time / full
time (the rate ratio of ``irss-mj bench``, but over the same play instead of random
commands), the median over rounds.

``step_over_raw`` relates the physics time that the runs' checkpoints record
(:func:`irss_mj.tasks.soccer.physics_seconds`: wall time inside ``Physics.step``'s
compiled call, its contact reads and state reads included) to bare ``mj_step``: the
clock's growth over the full match's chunks / the bare replay's wall time, median over
rounds.

``--layers`` also replays each half second on the environment alone (no controllers)
with ideal and with physical sensing: the task's rules and the dm_control step, then the
sensing, then the controllers and their views, as layers of the cost over raw.

``--parts`` plays one more stretch with the step path's methods wrapped and prints each
one's own CPU time per simulated second (wrapping adds about a microsecond per call).
The substeps run inside ``Physics.step``'s compiled call (``_kernel.physics_step``),
so MuJoCo's time is that call's, with its state and contact reads.

``--against COMMIT`` runs this file once per round in a fresh process for each tree (the
working tree or ``--here COMMIT``'s, and ``COMMIT``'s, exported as benchmarks/agents.py
does), alternating, and prints both trees' medians and their ratio (with ``--layers``,
the layers' too).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

CONTROL_HZ = 60


def _game(seed: int):
    from irss_mj import tasks
    from irss_mj.agents import make_team
    from irss_mj.match import Game

    env = tasks.load("match", random=seed, game_seconds=1e6, sensing="physical")
    game = Game(env, make_team("learning"), make_team("opponent_balanced"), seed)
    game.reset()
    game.play(60)
    return env, game


def _layer(seed: int, sensing: str):
    """The environment alone (no controllers) with ``sensing``, for ``--layers``."""
    from irss_mj import tasks

    env = tasks.load("match", random=seed, game_seconds=1e6, sensing=sensing)
    env.reset()
    return env


def rounds(ticks: int, n_rounds: int, seed: int, chunk: int = 30,
           layers: bool = False) -> dict:
    """Per round: CPU us per tick of the full match and of bare ``mj_step`` replaying its
    commands; medians and the median ratio.

    A round alternates the two every ``chunk`` ticks (half a simulated second): the full
    match plays ``chunk`` ticks, then a bare ``MjData`` copied from the state at the
    chunk's start replays their wheel commands, so both meet the same contacts (a goal's
    kickoff inside a chunk is not replayed) and a change of the machine's load within a
    round hits both alike.

    ``layers``: the environment alone with ideal sensing (the task's rules and the
    dm_control step) and with physical sensing (and the sensing) replay each chunk's
    commands from its start state too: the layers of the full match's cost over raw.
    """
    from irss_mj.tasks.soccer import physics_seconds

    env, game = _game(seed)
    envs = {s: _layer(seed, s) for s in ("ideal", "physical")} if layers else {}
    spent: dict[str, list[float]] = {s: [] for s in envs}
    p = env.physics
    m, ctrl = p.model.ptr, p.layout.ctrl
    n_sub = int(round(env.control_timestep() / p.timestep()))
    start = mujoco.MjData(m)
    commands = np.zeros((chunk, *ctrl.shape))
    full, raw, step_over_raw = [], [], []
    for _ in range(n_rounds):
        t_full = t_raw = in_step = raw_wall = 0.0
        layer_s = dict.fromkeys(envs, 0.0)
        for c in range(0, ticks, chunk):
            n = min(chunk, ticks - c)
            mujoco.mj_copyData(start, m, p.data.ptr)
            clock = physics_seconds()
            t = time.thread_time()
            for k in range(n):
                game.step()
                commands[k] = p.data.ctrl[ctrl]
            t_full += time.thread_time() - t
            in_step += physics_seconds() - clock
            w, t = time.perf_counter(), time.thread_time()
            for u in commands[:n]:
                start.ctrl[ctrl] = u
                mujoco.mj_step(m, start, n_sub)
            t_raw += time.thread_time() - t
            raw_wall += time.perf_counter() - w
            for sensing, e in envs.items():
                ep = e.physics
                mujoco.mj_copyData(ep.data.ptr, m, p.data.ptr)
                e.task.observer.reset(ep)
                t = time.thread_time()
                for u in commands[:n]:
                    e.step(u)
                layer_s[sensing] += time.thread_time() - t
        full.append(t_full)
        raw.append(t_raw)
        step_over_raw.append(in_step / raw_wall)
        for sensing in envs:
            spent[sensing].append(layer_s[sensing])
    out = {"ticks": ticks, "rounds": n_rounds,
           "full_us": 1e6 * statistics.median(full) / ticks,
           "raw_us": 1e6 * statistics.median(raw) / ticks,
           "full_over_raw": statistics.median(r / f for r, f in zip(raw, full, strict=True)),
           "step_over_raw": statistics.median(step_over_raw)}
    for sensing, times in spent.items():
        out[f"{sensing}_env_us"] = 1e6 * statistics.median(times) / ticks
        out[f"{sensing}_env_over_raw"] = statistics.median(
            r / e for r, e in zip(raw, times, strict=True))
    return out


def parts(ticks: int, seed: int) -> dict[str, float]:
    """Each wrapped method's own CPU ms per simulated second (its callees' wrapped time
    taken out) over ``ticks`` steps of the full match; ``rest``: the unwrapped remainder."""
    from irss_mj import match as match_module
    from irss_mj.tasks import _kernel as tasks_kernel
    from irss_mj.tasks import observers

    env, game = _game(seed)
    task, physics = env.task, env.physics
    observer = task.observer
    own: dict[str, float] = {}
    stack = [0.0]
    patched = []

    def wrap(obj, name: str, label: str) -> None:
        original = getattr(obj, name)
        own[label] = 0.0

        def wrapper(*args, **kwargs):
            stack.append(0.0)
            start = time.thread_time()
            try:
                return original(*args, **kwargs)
            finally:
                elapsed = time.thread_time() - start
                own[label] += elapsed - stack.pop()
                stack[-1] += elapsed

        patched.append((obj, name, original, name in vars(obj)))
        setattr(obj, name, wrapper)

    wrap(mujoco, "mj_step", "mj_step (from Python)")
    wrap(tasks_kernel, "physics_step", "mj_step substeps, contact, state reads (one call)")
    wrap(physics, "step", "Physics.step (rest: warning check, timing)")
    wrap(physics, "snapshot", "Physics.snapshot (state reads)")
    wrap(physics, "set_wheel_commands", "Physics.set_wheel_commands")
    wrap(task, "before_step", "Soccer.before_step (rest)")
    wrap(task, "after_step", "Soccer.after_step (rest: fault status, events)")
    wrap(tasks_kernel, "play_rules", "the rules (goal, half, possession, passes, shots, clock)")
    wrap(task, "get_observation", "Soccer.get_observation")
    wrap(env, "step", "SoccerEnvironment.step (rest)")
    wrap(observer, "begin_step", "Observer.begin_step (rest)")
    wrap(observer, "end_step", "Observer.end_step (rest)")
    wrap(observer.sensor, "track_interval", "MagneticPoseSensor.track_interval")
    wrap(observers, "_observe", "observed motion and ball camera (one kernel)")
    views = "team_views" if hasattr(match_module, "team_views") else "team_view"
    wrap(match_module, views, "team views (both teams)")
    wrap(game.ally, "act", "learning team act")
    wrap(game.opponent, "act", "opponent act")
    wrap(game, "observe", "Game.observe (teams' observe)")
    start = time.thread_time()
    try:
        game.play(ticks)
    finally:
        total = time.thread_time() - start
        for obj, name, original, had in reversed(patched):
            if had:  # a module's or class's own attribute
                setattr(obj, name, original)
            else:  # a method reached through the class: drop the instance's wrapper
                delattr(obj, name)
    sim_s = ticks / CONTROL_HZ
    out = {k: 1e3 * v / sim_s for k, v in own.items()}
    out["rest (Game.step, act and play loops)"] = 1e3 * (total - sum(own.values())) / sim_s
    out["whole"] = 1e3 * total / sim_s
    return out


#: ``--against``'s figures: (key, label), the layers' with ``--layers``.
COMPARED = (("full_us", "full match, CPU us per tick"),
            ("raw_us", "raw mj_step of the same play, CPU us per tick"),
            ("full_over_raw", "full / raw (rate)"),
            ("step_over_raw", "the game's physics clock / raw (wall)"))
COMPARED_LAYERS = (("ideal_env_over_raw", "environment alone, ideal sensing: raw / it"),
                   ("physical_env_over_raw", "environment alone, physical sensing: raw / it"))


def compare(commit: str, ticks: int, n_rounds: int, seed: int,
            here_commit: str | None = None, layers: bool = False) -> dict:
    """Both trees' medians, one fresh process per tree and round, alternating (with
    ``layers``, the environment-alone layers of each round too)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from agents import alternate, medians  # shared with benchmarks/agents.py

    args = ["--ticks", str(ticks), "--rounds", "1", "--seed", str(seed), "--json"]
    runs = alternate(Path(__file__), args + ["--layers"] * layers, commit, here_commit,
                     n_rounds)
    result = {"commit": commit, "here": here_commit or "working tree", "rounds": n_rounds,
              "ticks": ticks}
    keys = [k for k, _ in COMPARED + COMPARED_LAYERS * layers]
    return result | medians(runs, keys) | {"runs": runs}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ticks", type=int, default=300, help="control steps per round")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--parts", action="store_true")
    parser.add_argument("--layers", action="store_true",
                        help="also the environment alone, ideal and physical sensing")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--against", metavar="COMMIT")
    parser.add_argument("--here", metavar="COMMIT")
    args = parser.parse_args(argv)
    if args.ticks < 1 or args.rounds < 1:
        parser.error("--ticks and --rounds must be at least 1")
    if args.against:
        result = compare(args.against, args.ticks, args.rounds, args.seed, args.here,
                         args.layers)
        if args.json:
            print(json.dumps(result))
            return
        for key, label in COMPARED + COMPARED_LAYERS * args.layers:
            r = result[key]
            print(f"{label}: {r['base']:.3f} at {args.against}, {r['here']:.3f} at "
                  f"{result['here']} (ratio {r['ratio']:.3f}, median of {args.rounds} "
                  "interleaved rounds)")
        return
    result = rounds(args.ticks, args.rounds, args.seed, layers=args.layers)
    if args.parts:
        result["parts_ms_per_sim_s"] = parts(args.ticks, args.seed)
    if args.json:
        print(json.dumps(result))
        return
    print(f"full match {result['full_us']:.0f} CPU us per tick, raw mj_step of the same "
          f"play {result['raw_us']:.0f}: full / raw {result['full_over_raw']:.3f} (median "
          f"of {args.rounds} rounds of {args.ticks} ticks)")
    print(f"the game's physics clock (physics_seconds: the compiled step, wall) / raw "
          f"mj_step's wall time: {result['step_over_raw']:.3f}")
    for sensing in ("ideal", "physical") if args.layers else ():
        print(f"environment alone, {sensing} sensing: {result[sensing + '_env_us']:.0f} CPU "
              f"us per tick, raw / it {result[sensing + '_env_over_raw']:.3f}")
    if args.parts:
        print("own CPU ms per simulated second:")
        for k, v in sorted(result["parts_ms_per_sim_s"].items(), key=lambda kv: -kv[1]):
            print(f"  {k:58s} {v:7.2f}")


if __name__ == "__main__":
    main()
