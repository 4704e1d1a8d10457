"""Where a physics step's time goes, by MuJoCo's own timers and counters, and what the
model's cost levers (timestep, solver, contact filtering) save, interleaved.

    python benchmarks/profile_step.py [--variants base,dt480,dt480+sparse] [--seconds 4]
                                      [--rounds 5] [--json]

The 3 vs 3 match model replays the wheel commands of a recorded 3 vs 3 game (the learning
team against the balanced opponent, ideal sensing), so the contacts are those of play:
wheels and casters on the floor, robots against robots and walls, the ball. For each model
variant it prints MuJoCo's stage timers (``data.timer[mjTIMER_*]``, microseconds per
step), the contacts (``ncon``), constraint rows (``nefc``) and solver iterations
(``solver_niter``) per step, and the cost per simulated second of bare ``mj_step``: the
variants take turns, round after round, from the same state (medians of the rounds).

A variant is a ``+``-joined list of the levers in :data:`LEVERS`, applied to the scene's
``MjSpec`` (``base`` is the model as it is).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import statistics
import time
from collections.abc import Callable, Iterator

import mujoco
import numpy as np

from irss_mj import scene

CONTROL_HZ = 60


def _timestep(n_sub: int) -> Callable[[mujoco.MjSpec], None]:
    def apply(spec: mujoco.MjSpec) -> None:
        spec.option.timestep = 1.0 / (CONTROL_HZ * n_sub)
    return apply


def _option(**values) -> Callable[[mujoco.MjSpec], None]:
    def apply(spec: mujoco.MjSpec) -> None:
        for k, v in values.items():
            setattr(spec.option, k, v)
    return apply


def _disable(flag) -> Callable[[mujoco.MjSpec], None]:
    def apply(spec: mujoco.MjSpec) -> None:
        spec.option.disableflags |= flag
    return apply


def _floor_touches_only_wheels(spec: mujoco.MjSpec) -> None:
    """The floor collides only with contype-2 geoms (wheels, casters): no chassis-floor
    narrowphase (the chassis stands 4 mm clear; a robot that falls is a fault anyway)."""
    floor = spec.geom("floor")
    floor.contype, floor.conaffinity = 0, 2


def _casters_off(spec: mujoco.MjSpec) -> None:
    for g in spec.geoms:
        if g.name.split("/")[-1] in ("caster_front", "caster_back"):
            g.contype = g.conaffinity = 0


def _drop_visual_geoms(spec: mujoco.MjSpec) -> None:
    """Delete the visual-only geoms (robot patches, noses, wheel discs, field markings):
    what placing them costs (a measurement, not a model change: they render). The ball
    has no collision bits of its own (explicit pairs) and stays."""
    for g in list(spec.geoms):
        if g.contype == 0 and g.conaffinity == 0 and g.name != "ball":
            spec.delete(g)


#: Lever name -> what it does to the spec.
LEVERS: dict[str, Callable[[mujoco.MjSpec], None]] = {
    "base": lambda spec: None,
    **{f"dt{n * CONTROL_HZ}": _timestep(n) for n in (4, 6, 8, 12, 16)},
    "sparse": _option(jacobian=mujoco.mjtJacobian.mjJAC_SPARSE),
    "dense": _option(jacobian=mujoco.mjtJacobian.mjJAC_DENSE),
    "cg": _option(solver=mujoco.mjtSolver.mjSOL_CG),
    "pgs": _option(solver=mujoco.mjtSolver.mjSOL_PGS),
    "euler": _option(integrator=mujoco.mjtIntegrator.mjINT_EULER),
    "implicitfast": _option(integrator=mujoco.mjtIntegrator.mjINT_IMPLICITFAST),
    "rk4": _option(integrator=mujoco.mjtIntegrator.mjINT_RK4),
    "iter10": _option(iterations=10, ls_iterations=5),
    "iter4": _option(iterations=4, ls_iterations=4),
    "tol1e-7": _option(tolerance=1e-7),
    "tol1e-6": _option(tolerance=1e-6),
    "tol1e-5": _option(tolerance=1e-5),
    "ls5": _option(ls_iterations=5),
    "pyramidal": _option(cone=mujoco.mjtCone.mjCONE_PYRAMIDAL),
    "noslip": _option(noslip_iterations=2),
    "noisland": _disable(mujoco.mjtDisableBit.mjDSBL_ISLAND),
    "nowarmstart": _disable(mujoco.mjtDisableBit.mjDSBL_WARMSTART),
    "floorwheels": _floor_touches_only_wheels,
    "nocasters": _casters_off,
    "novisual": _drop_visual_geoms,
}


def apply_variant(spec: mujoco.MjSpec, variant: str) -> None:
    for lever in variant.split("+"):
        if lever not in LEVERS:
            raise SystemExit(f"unknown lever {lever!r}; known: {', '.join(LEVERS)}")
        LEVERS[lever](spec)


@contextlib.contextmanager
def scene_variant(variant: str) -> Iterator[None]:
    """Every scene built inside (``irss_mj.scene.build_spec``) gets ``variant``'s levers."""
    original = scene.build_spec

    def build(config=None):
        spec = original(config)
        apply_variant(spec, variant)
        return spec

    scene.build_spec = build
    try:
        yield
    finally:
        scene.build_spec = original


def variant_model(variant: str) -> mujoco.MjModel:
    spec = scene.build_spec()
    apply_variant(spec, variant)
    return spec.compile()


#: A recorded game: the kickoff state ``qpos`` and the wheel commands (ticks, n, 2).
Game = tuple[np.ndarray, np.ndarray]


def recorded_play(seconds: float, seeds: tuple[int, ...] = (0,)) -> list[Game]:
    """Games of ``seconds`` (learning team against the balanced opponent, ideal sensing,
    the default model), one per seed: the cost of a replay depends on the contacts of
    its play, so several games average them."""
    from irss_mj import tasks
    from irss_mj.agents import make_team, team_view

    games = []
    for seed in seeds:
        env = tasks.load("match", random=seed, game_seconds=1e6, sensing="ideal")
        ally, opponent = make_team("learning"), make_team("opponent_balanced")
        n_ally = env.task.scene.n_ally
        ally.reset(n_ally, seed)
        opponent.reset(env.task.scene.n_opponent, seed + 1)
        ts = env.reset()
        qpos0 = env.physics.data.qpos.copy()
        ticks = int(round(seconds * CONTROL_HZ))
        commands = np.zeros((ticks, env.physics.n_robots, 2))
        for k in range(ticks):
            commands[k, :n_ally] = ally.act(team_view(ts.observation, "ally", n_ally))
            commands[k, n_ally:] = opponent.act(team_view(ts.observation, "opponent", n_ally))
            ts = env.step(commands[k])
        games.append((qpos0, commands))
    return games


def _ctrl_index(model: mujoco.MjModel) -> np.ndarray:
    names = scene.robot_names(3, 3)
    return np.array([[model.actuator(f"{n}/wheel_{s}").id for s in ("left", "right")]
                     for n in names])


TIMERS = ("STEP", "POS_KINEMATICS", "POS_INERTIA", "POS_COLLISION", "COL_BROAD",
          "COL_NARROW", "POS_MAKE", "POS_PROJECT", "VELOCITY", "ACTUATION", "CONSTRAINT",
          "ADVANCE")


def replay(model: mujoco.MjModel, games: list[Game], counters: bool = False) -> dict:
    """Bare ``mj_step`` over the games' commands (at 60 Hz), each from its kickoff state:
    ``cpu_s`` (this thread's CPU time), ``wall_s``, MuJoCo's stage timers summed
    (``timers``: seconds, steps) and, with ``counters``, per-step ncon/nefc/niter."""
    n_sub = int(round(1.0 / (CONTROL_HZ * model.opt.timestep)))
    ctrl = _ctrl_index(model)
    out: dict = {"cpu_s": 0.0, "wall_s": 0.0, "ncon": [], "nefc": [], "niter": [],
                 "timers": dict.fromkeys(TIMERS, 0.0), "steps": 0}
    for qpos0, commands in games:
        d = mujoco.MjData(model)
        d.qpos[:] = qpos0
        mujoco.mj_forward(model, d)
        for t in d.timer:
            t.duration, t.number = 0.0, 0
        cpu, start = time.thread_time(), time.perf_counter()
        if not counters:
            for u in commands:
                d.ctrl[ctrl] = u
                mujoco.mj_step(model, d, n_sub)
        else:
            for u in commands:
                d.ctrl[ctrl] = u
                for _ in range(n_sub):
                    mujoco.mj_step(model, d)
                    out["ncon"].append(d.ncon)
                    out["nefc"].append(d.nefc)
                    out["niter"].append(int(d.solver_niter[: max(d.nisland, 1)].max()))
        out["wall_s"] += time.perf_counter() - start
        out["cpu_s"] += time.thread_time() - cpu
        for name in TIMERS:
            out["timers"][name] += d.timer[getattr(mujoco.mjtTimer, f"mjTIMER_{name}")].duration
        out["steps"] += d.timer[mujoco.mjtTimer.mjTIMER_STEP].number
    return out


def timers(run: dict) -> dict[str, float]:
    """MuJoCo's stage timers of a replay (wall clock), microseconds per step."""
    steps = max(run["steps"], 1)
    return {f"{name.lower()}_us": 1e6 * run["timers"][name] / steps for name in TIMERS}


def counters(model: mujoco.MjModel, games: list[Game]) -> dict:
    """Contacts, constraint rows and solver iterations per step over a replay (mean, max)."""
    run = replay(model, games, counters=True)
    out = {}
    for k in ("ncon", "nefc", "niter"):
        out[f"{k}_mean"] = float(np.mean(run[k]))
        out[f"{k}_max"] = int(np.max(run[k]))
    return out


def interleaved_cost(models: dict[str, mujoco.MjModel], games: list[Game],
                     rounds: int) -> dict[str, dict[str, float]]:
    """Median ms per simulated second of bare ``mj_step``, of this thread's CPU time
    (``ms_per_sim_s``: what the step costs, whatever else the machine runs) and of wall
    time (``wall_ms_per_sim_s``), and the median stage timers (wall clock, so inflated
    where other processes take the CPU), the variants taking turns in every round."""
    sim_s = sum(len(c) for _, c in games) / CONTROL_HZ
    runs: dict[str, list[dict]] = {k: [] for k in models}
    order = list(models)
    for r in range(rounds):
        for k in order[r % len(order):] + order[: r % len(order)]:  # rotate the start
            runs[k].append(replay(models[k], games))
    out = {}
    for k, v in runs.items():
        out[k] = {"ms_per_sim_s": 1e3 * statistics.median(x["cpu_s"] for x in v) / sim_s,
                  "wall_ms_per_sim_s": 1e3 * statistics.median(x["wall_s"] for x in v) / sim_s}
        per_run = [timers(x) for x in v]
        out[k] |= {t: statistics.median(x[t] for x in per_run) for t in per_run[0]}
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--variants", default="base,dt480",
                        help="comma-separated variants, each a +-joined list of levers")
    parser.add_argument("--seconds", type=float, default=8.0, help="simulated s per game")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--seeds", default="0,1,2", help="recorded games, one per seed")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    variants = args.variants.split(",")
    games = recorded_play(args.seconds, tuple(int(x) for x in args.seeds.split(",")))
    models = {v: variant_model(v) for v in variants}
    rows = {v: counters(m, games) for v, m in models.items()}
    cost = interleaved_cost(models, games, args.rounds)
    base = cost[variants[0]]["ms_per_sim_s"]
    for v in variants:
        rows[v] |= cost[v]
        rows[v]["timestep_s"] = float(models[v].opt.timestep)
        rows[v]["cost_vs_first"] = cost[v]["ms_per_sim_s"] / base
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    ticks = sum(len(c) for _, c in games)
    print(f"{ticks} control ticks of recorded 3 vs 3 play ({len(games)} games), "
          f"{args.rounds} interleaved rounds (medians); MuJoCo's timers in us per step; "
          "cost in CPU ms per simulated s")
    cols = ("step", "pos_kinematics", "pos_inertia", "pos_collision", "col_narrow",
            "pos_make", "velocity", "constraint", "advance")
    head = "variant".ljust(28) + "".join(c.replace("pos_", "")[:10].rjust(11) for c in cols)
    print(head + "   ncon  nefc niter   ms/sim-s  vs first")
    for v in variants:
        r = rows[v]
        print(v.ljust(28) + "".join(f"{r[c + '_us']:11.2f}" for c in cols)
              + f" {r['ncon_mean']:6.1f} {r['nefc_mean']:5.1f} {r['niter_mean']:5.2f}"
              + f" {r['ms_per_sim_s']:10.1f}  {r['cost_vs_first']:7.3f}")


if __name__ == "__main__":
    main()
