"""Tracked pose accuracy through collisions: held random match-like driving and the teams.

    python benchmarks/tracking_impacts.py [--seeds 8] [--seconds 20] [--kinds random teams]
           [--timestep 0.0010416667] [--reacquire-fixes 4] [--jobs 1]

Kinds: ``random``: all six robots on held random wheel commands (forward speed uniform in
+-80 % of the wheel range, turning at most +-20 %, a new command every 0.5 s), so they
collide often; ``teams``: the project's scripted teams against each other. Each episode is
``tasks.load("match", random=seed)`` with physical sensing (the defaults).

Per episode: position and heading RMSE of the observed (sensed) poses against the true
ones at every control tick; pooled over episodes: p99, p99.9 and max, the mean pose NEES
(x, y, heading) of the filters, and the impacts. An impact, from the true state: a robot's
contact with another robot begins, or its velocity jumps within one tick by more than
0.3 m/s or 6 rad/s (the motors give at most 0.1 m/s and 3.7 rad/s per tick), at most one
per robot per 0.1 s. Its recovery time is how long after it the error is above 2 deg or
2 mm before staying below both for three ticks (0 when it never leaves). Robot-ticks
tipped more than 10 deg are excluded (the flat-coil model does not hold there).
``--timestep`` overrides the physics timestep (the control tick stays 1/60 s);
``--reacquire-fixes 0`` turns off the re-initialisation from coil pairs (the filter
before it).
"""

from __future__ import annotations

import argparse
import multiprocessing
import time

import mujoco
import numpy as np

from irss_mj import tasks
from irss_mj.agents import make_team, team_view
from irss_mj.sensing import TrackerConfig, nees

HEAD_DEG, POS_M = 2.0, 2e-3  # recovered: below both
TIP_COS = float(np.cos(np.radians(10.0)))
JUMP_V, JUMP_W = 0.3, 6.0  # m/s, rad/s within one tick
REFRACTORY_S = 0.1
HOLD_S, SPEED_FRAC, TURN_FRAC = 0.5, 0.8, 0.2


def _robot_of_geom(physics) -> np.ndarray:
    """Robot index of every geom (-1: not part of a robot)."""
    m = physics.model.ptr
    robot_root = {}
    for i, name in enumerate(physics.layout.names):
        for b in range(m.nbody):
            body = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or ""
            if body.startswith(name + "/"):
                robot_root[int(m.body_rootid[b])] = i
    return np.array([robot_root.get(int(m.body_rootid[m.geom_bodyid[g]]), -1)
                     for g in range(m.ngeom)])


def _robot_contacts(physics, geom_robot: np.ndarray, n: int) -> np.ndarray:
    """(n, n) bool: robots i and j touch now."""
    d = physics.data.ptr
    touch = np.zeros((n, n), bool)
    if d.ncon:
        g1 = geom_robot[d.contact.geom1[:d.ncon]]
        g2 = geom_robot[d.contact.geom2[:d.ncon]]
        both = (g1 >= 0) & (g2 >= 0) & (g1 != g2)
        touch[g1[both], g2[both]] = True
        touch[g2[both], g1[both]] = True
    return touch


def episode(kind: str, seed: int, seconds: float, timestep: float | None = None,
            tracker=None) -> dict:
    from irss_mj.tasks.observers import SensingConfig

    env = tasks.load("match", random=seed, game_seconds=seconds,
                     sensing=SensingConfig(tracker=tracker))
    if timestep is not None:
        ctrl_s = env.control_timestep()
        env.physics.model.opt.timestep = timestep
        env._n_sub_steps = int(round(ctrl_s / timestep))
    n = env.task.n_robots
    rng = np.random.default_rng([seed, 20])
    vmax = env.physics.robot_geometry.max_wheel_speed
    if kind == "teams":
        teams = make_team("scripted"), make_team("scripted")
        teams[0].reset(3, seed)
        teams[1].reset(3, seed + 1)
    geom_robot = _robot_of_geom(env.physics)
    ts = env.reset()
    sensor = env.task.observer.sensor
    hold = int(round(HOLD_S / env.control_timestep()))
    tick_s = env.control_timestep()
    pos_e, head_e, valid, ne, ne_ok = [], [], [], [], []
    imp_tick: list[tuple[int, int]] = []
    last_imp = np.full(n, -1e9)
    prev_v = prev_w = None
    touch_prev = np.zeros((n, n), bool)
    k = 0
    action = np.zeros((n, 2))
    while not ts.last():
        if kind == "random":
            if k % hold == 0:
                v = rng.uniform(-SPEED_FRAC, SPEED_FRAC, n) * vmax
                w = rng.uniform(-TURN_FRAC, TURN_FRAC, n) * vmax
                action = np.c_[v - w, v + w]
        else:
            action = np.vstack([teams[0].act(team_view(ts.observation, "ally", 3)),
                                teams[1].act(team_view(ts.observation, "opponent", 3))])
        ts = env.step(action)
        p = env.physics
        true, seen = p.robot_pose(), ts.observation["robot_pose"]
        pos_e.append(np.hypot(*(seen[:, :2] - true[:, :2]).T))
        head_e.append((seen[:, 2] - true[:, 2] + np.pi) % (2 * np.pi) - np.pi)
        valid.append(p.robot_uprightness() >= TIP_COS)
        x, cov = sensor.states(p.data.time)
        truth = np.zeros_like(x)
        truth[:, :3] = true
        ne.append(nees(x, cov, truth))
        ne_ok.append(sensor.tracker.initialized.copy())
        vel = p.robot_velocity()
        v_xy = vel[:, :2]
        touch = _robot_contacts(p, geom_robot, n)
        onset = (touch & ~touch_prev).any(axis=1)
        touch_prev = touch
        jump = np.zeros(n, bool)
        if prev_v is not None:
            jump = (np.hypot(*(v_xy - prev_v).T) > JUMP_V) | (np.abs(vel[:, 2] - prev_w) > JUMP_W)
        prev_v, prev_w = v_xy.copy(), vel[:, 2].copy()
        t = k * tick_s
        for i in np.flatnonzero((onset | jump) & (t - last_imp >= REFRACTORY_S)):
            imp_tick.append((k, int(i)))
            last_imp[i] = t
        k += 1
    pos, head = np.array(pos_e), np.degrees(np.abs(np.array(head_e)))
    ok = np.array(valid)
    nes, nok = np.array(ne), np.array(ne_ok) & ok
    bad = (pos > POS_M) | (head > HEAD_DEG)
    rec, rec_head = [], []
    for k0, i in imp_tick:
        if not ok[k0:k0 + 30, i].all():
            continue
        rec.append(_recovery(bad[k0:, i]) * tick_s)
        rec_head.append(_recovery(head[k0:, i] > HEAD_DEG) * tick_s)
    tr = sensor.tracker
    return {"kind": kind, "seed": seed, "pos": pos[ok], "head": head[ok],
            "pos_rmse_mm": 1e3 * float(np.sqrt(np.mean(pos[ok] ** 2))),
            "head_rmse_deg": float(np.sqrt(np.mean(head[ok] ** 2))),
            "nees": nes[nok], "recovery_s": np.array(rec), "recovery_head_s": np.array(rec_head),
            "excluded": int((~ok).sum()), "restarts": sensor.n_restarts,
            "impacts_absorbed": int(tr.n_impacts.sum()), "rejected": int(tr.n_rejected.sum())}


def _recovery(bad: np.ndarray, hold: int = 3) -> int:
    """Ticks until ``bad`` is False for ``hold`` ticks in a row (0: never bad from the start)."""
    run = 0
    for k, b in enumerate(bad):
        run = 0 if b else run + 1
        if run == hold:
            return k - hold + 1
    return len(bad)


def _job(args):
    return episode(*args)


def summarise(rows: list[dict], title: str) -> None:
    pos = 1e3 * np.concatenate([r["pos"] for r in rows])
    head = np.concatenate([r["head"] for r in rows])
    ne = np.concatenate([r["nees"] for r in rows])
    rec = np.concatenate([r["recovery_s"] for r in rows])
    rec_h = np.concatenate([r["recovery_head_s"] for r in rows])
    pr = np.array([r["pos_rmse_mm"] for r in rows])
    hr = np.array([r["head_rmse_deg"] for r in rows])
    print(f"{title}: {len(rows)} episodes")
    print("  per episode position RMSE mm: " + " ".join(f"{v:.2f}" for v in pr))
    print("  per episode heading RMSE deg: " + " ".join(f"{v:.2f}" for v in hr))
    print("  per episode heading max deg:  " + " ".join(f"{r['head'].max():.1f}" for r in rows))
    print(f"  | worst episode RMSE | {pr.max():.2f} mm | {hr.max():.2f} deg |")
    for q in (99, 99.9):
        print(f"  | pooled p{q:g} | {np.percentile(pos, q):.2f} mm | "
              f"{np.percentile(head, q):.2f} deg |")
    print(f"  | pooled max | {pos.max():.1f} mm | {head.max():.1f} deg |")
    print(f"  | NEES (3 dof) | mean {ne.mean():.2f} | median {np.median(ne):.2f} | "
          f"p99 {np.percentile(ne, 99):.1f} |")
    print(f"  | impacts | {len(rec)} | heading < 2 deg within 100 ms "
          f"{np.mean(rec_h <= 0.1 + 1e-9):.1%} | both < 2 deg, 2 mm within 100 ms "
          f"{np.mean(rec <= 0.1 + 1e-9):.1%} | p95 recovery {1e3 * np.percentile(rec, 95):.0f} "
          f"ms |")
    print(f"  | restarts {sum(r['restarts'] for r in rows)} | absorbed impacts "
          f"{sum(r['impacts_absorbed'] for r in rows)} | rejected fixes "
          f"{sum(r['rejected'] for r in rows)} | excluded tipped robot-ticks "
          f"{sum(r['excluded'] for r in rows)} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--kinds", nargs="+", default=["random", "teams"],
                    choices=["random", "teams"])
    ap.add_argument("--timestep", type=float, default=None, help="physics timestep (s)")
    ap.add_argument("--reacquire-fixes", type=int, default=None,
                    help="TrackerConfig.reacquire_fixes (0: off)")
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args()
    if args.seeds < 1 or args.seconds <= 0 or args.jobs < 1:
        ap.error("--seeds, --seconds and --jobs must be positive")
    if args.reacquire_fixes is not None and args.reacquire_fixes < 0:
        ap.error("--reacquire-fixes must be >= 0")
    a = time.perf_counter()
    for kind in args.kinds:
        tracker = (None if args.reacquire_fixes is None
                   else TrackerConfig(reacquire_fixes=args.reacquire_fixes))
        todo = [(kind, s, args.seconds, args.timestep, tracker)
                for s in range(args.first_seed, args.first_seed + args.seeds)]
        if args.jobs > 1:
            with multiprocessing.Pool(args.jobs) as pool:
                rows = pool.map(_job, todo)
        else:
            rows = [_job(t) for t in todo]
        ts = "default" if args.timestep is None else f"{args.timestep:.6g} s"
        summarise(rows, f"{kind}, {args.seconds:g} s, timestep {ts}")
    print(f"({time.perf_counter() - a:.0f} s)")


if __name__ == "__main__":
    main()
