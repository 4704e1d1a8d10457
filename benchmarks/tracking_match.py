"""Tracked pose accuracy in 3 vs 3 play: scripted teams at up to top speed, with collisions.

    python benchmarks/tracking_match.py [--seeds 6] [--seconds 20] [--ally scripted]
           [--opponent scripted] [--drop-prob 0] [--dead-channel N]

Per seed: position and heading RMSE and 95th percentiles of the observed (sensed) poses
against the true ones at every control tick, the pose NEES (x, y, heading) of the filters
with its 95% chi-square band, filter restarts and impacts absorbed.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.stats import chi2

from irss_mj import tasks
from irss_mj.agents import make_team, team_view
from irss_mj.sensing import FrontEnd, nees
from irss_mj.tasks.observers import SensingConfig

LO, HI = chi2.ppf([0.025, 0.975], 3 * 6) / 6  # band of the per-tick mean over 6 robots, 3 dof


def run(seed: int, seconds: float, ally: str = "scripted", opponent: str = "scripted",
        frontend: FrontEnd | None = None) -> dict:
    env = tasks.load("match", random=seed, game_seconds=seconds,
                     sensing=SensingConfig(frontend=frontend))
    ally, opp = make_team(ally), make_team(opponent)
    ally.reset(3, seed)
    opp.reset(3, seed + 1)
    ts = env.reset()
    pos, head, ne = [], [], []
    sensor = env.task.observer.sensor
    while not ts.last():
        action = np.vstack([ally.act(team_view(ts.observation, "ally", 3)),
                            opp.act(team_view(ts.observation, "opponent", 3))])
        ts = env.step(action)
        true, seen = env.physics.robot_pose(), ts.observation["robot_pose"]
        pos.append(np.hypot(*(seen[:, :2] - true[:, :2]).T))
        head.append((seen[:, 2] - true[:, 2] + np.pi) % (2 * np.pi) - np.pi)
        x, p = sensor.states(env.physics.data.time)
        truth = np.zeros_like(x)
        truth[:, :3] = true
        ok = sensor.tracker.initialized
        if ok.all():
            ne.append(nees(x, p, truth).mean())  # mean over the 6 robots at this tick
    pos, head, ne = np.array(pos), np.degrees(np.abs(np.array(head))), np.array(ne)
    tr = sensor.tracker
    return {"pos_rmse_mm": 1e3 * np.sqrt(np.mean(pos**2)),
            "pos_p95_mm": 1e3 * np.percentile(pos, 95),
            "head_rmse_deg": np.sqrt(np.mean(head**2)), "head_p95_deg": np.percentile(head, 95),
            "nees_mean": float(ne.mean()), "nees_median": float(np.median(ne)),
            "nees_in_band": float(np.mean((ne >= LO) & (ne <= HI))),
            "restarts": sensor.n_restarts,
            "impacts": int(tr.n_impacts.sum()), "rejected": int(tr.n_rejected.sum())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=6)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--ally", default="scripted")
    parser.add_argument("--opponent", default="scripted")
    parser.add_argument("--drop-prob", type=float, default=0.0, help="radio slot loss")
    parser.add_argument("--dead-channel", type=int, action="append", default=[])
    args = parser.parse_args()
    frontend = FrontEnd(drop_prob=args.drop_prob, dead_channels=tuple(args.dead_channel))
    lo, hi = LO, HI
    print(f"{args.seeds} games of {args.seconds:g} s, {args.ally} vs {args.opponent}, "
          f"drop {args.drop_prob:g}, dead {args.dead_channel}; "
          f"NEES band for the 6-robot mean [{lo:.2f}, {hi:.2f}]")
    for seed in range(args.seeds):
        r = run(seed, args.seconds, args.ally, args.opponent, frontend)
        print(f"  seed {seed}: position RMSE {r['pos_rmse_mm']:.2f} mm (p95 "
              f"{r['pos_p95_mm']:.2f}), heading RMSE {r['head_rmse_deg']:.2f} deg (p95 "
              f"{r['head_p95_deg']:.2f}), NEES mean {r['nees_mean']:.2f} median "
              f"{r['nees_median']:.2f} in band {r['nees_in_band']:.0%}, restarts {r['restarts']}, "
              f"impacts {r['impacts']}, rejected {r['rejected']}")


if __name__ == "__main__":
    main()
