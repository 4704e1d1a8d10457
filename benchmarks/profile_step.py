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
    "iter10": _option(iterations=10, ls_iterations=5),
    "iter4": _option(iterations=4, ls_iterations=4),
    "tol1e-6": _option(tolerance=1e-6),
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


def recorded_play(seconds: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The kickoff state ``qpos`` and the wheel commands (ticks, n, 2) of a recorded game
    (learning team against the balanced opponent, ideal sensing, the default model)."""
    from irss_mj import tasks
    from irss_mj.agents import make_team, team_view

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
    return qpos0, commands


def _ctrl_index(model: mujoco.MjModel) -> np.ndarray:
    names = scene.robot_names(3, 3)
    return np.array([[model.actuator(f"{n}/wheel_{s}").id for s in ("left", "right")]
                     for n in names])


def replay(model: mujoco.MjModel, qpos0: np.ndarray, commands: np.ndarray,
           counters: bool = False) -> tuple[float, mujoco.MjData, dict]:
    """Wall seconds of bare ``mj_step`` over the commands (at 60 Hz), the final data (its
    timers hold the whole replay) and, with ``counters``, per-step ncon/nefc/niter."""
    d = mujoco.MjData(model)
    d.qpos[:] = qpos0
    mujoco.mj_forward(model, d)
    for t in d.timer:
        t.duration, t.number = 0.0, 0
    n_sub = int(round(1.0 / (CONTROL_HZ * model.opt.timestep)))
    ctrl = _ctrl_index(model)
    stats: dict[str, list] = {"ncon": [], "nefc": [], "niter": []}
    cpu = time.thread_time()
    start = time.perf_counter()
    if not counters:
        for u in commands:
            d.ctrl[ctrl] = u
            mujoco.mj_step(model, d, n_sub)
    else:
        for u in commands:
            d.ctrl[ctrl] = u
            for _ in range(n_sub):
                mujoco.mj_step(model, d)
                stats["ncon"].append(d.ncon)
                stats["nefc"].append(d.nefc)
                stats["niter"].append(int(d.solver_niter[: max(d.nisland, 1)].max()))
    wall = time.perf_counter() - start
    stats["cpu_s"] = [time.thread_time() - cpu]
    return wall, d, stats


TIMERS = ("STEP", "POS_KINEMATICS", "POS_INERTIA", "POS_COLLISION", "COL_BROAD",
          "COL_NARROW", "POS_MAKE", "POS_PROJECT", "VELOCITY", "ACTUATION", "CONSTRAINT",
          "ADVANCE")


def timers(d: mujoco.MjData) -> dict[str, float]:
    """MuJoCo's stage timers of a replay, microseconds per step."""
    steps = max(d.timer[mujoco.mjtTimer.mjTIMER_STEP].number, 1)
    return {f"{name.lower()}_us": 1e6 * d.timer[getattr(mujoco.mjtTimer, f"mjTIMER_{name}")]
            .duration / steps for name in TIMERS}


def counters(model: mujoco.MjModel, qpos0: np.ndarray, commands: np.ndarray) -> dict:
    """Contacts, constraint rows and solver iterations per step over a replay (mean, max)."""
    stats = replay(model, qpos0, commands, counters=True)[2]
    del stats["cpu_s"]
    out = {}
    for k, v in stats.items():
        out[f"{k}_mean"] = float(np.mean(v))
        out[f"{k}_max"] = int(np.max(v))
    return out


def interleaved_cost(models: dict[str, mujoco.MjModel], qpos0: np.ndarray,
                     commands: np.ndarray, rounds: int) -> dict[str, dict[str, float]]:
    """Median ms per simulated second of bare ``mj_step``, of this thread's CPU time
    (``ms_per_sim_s``: what the step costs, whatever else the machine runs) and of wall
    time (``wall_ms_per_sim_s``), and the median stage timers (wall clock), the variants
    taking turns in every round (machine noise hits them alike)."""
    sim_s = len(commands) / CONTROL_HZ
    runs: dict[str, list[tuple[float, float, dict]]] = {k: [] for k in models}
    order = list(models)
    for r in range(rounds):
        for k in order[r % len(order):] + order[: r % len(order)]:  # rotate the start
            wall, d, stats = replay(models[k], qpos0, commands)
            runs[k].append((stats["cpu_s"][0], wall, timers(d)))
    out = {}
    for k, v in runs.items():
        out[k] = {"ms_per_sim_s": 1e3 * statistics.median(c for c, _, _ in v) / sim_s,
                  "wall_ms_per_sim_s": 1e3 * statistics.median(w for _, w, _ in v) / sim_s}
        out[k] |= {t: statistics.median(x[t] for _, _, x in v) for t in v[0][2]}
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--variants", default="base,dt480",
                        help="comma-separated variants, each a +-joined list of levers")
    parser.add_argument("--seconds", type=float, default=4.0, help="simulated s replayed")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    variants = args.variants.split(",")
    qpos0, commands = recorded_play(args.seconds, args.seed)
    models = {v: variant_model(v) for v in variants}
    rows = {v: counters(m, qpos0, commands) for v, m in models.items()}
    cost = interleaved_cost(models, qpos0, commands, args.rounds)
    base = cost[variants[0]]["ms_per_sim_s"]
    for v in variants:
        rows[v] |= cost[v]
        rows[v]["timestep_s"] = float(models[v].opt.timestep)
        rows[v]["cost_vs_first"] = cost[v]["ms_per_sim_s"] / base
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"{len(commands)} control ticks of recorded 3 vs 3 play, {args.rounds} interleaved "
          f"rounds (medians); MuJoCo's timers in us per step; cost in CPU ms per simulated s")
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
