"""Recovery of known parameters by the system identification, per parameter and data kind.

    python benchmarks/sysid_recovery.py [--cases wheels,wheels_stand,ball_friction,...]
           [--global-samples 8] [--coverage N] [--json FILE]

Each case records the targeted experiments on a model whose parameters are set off their
nominal values (the truth), noise-free, with 0.5 mm ideal-sensor noise and (wheels) through
the magnetic pose sensor, fits them with ``irss_mj.identification.fit`` and prints, per
parameter: the relative error of the fitted value, whether the 95 % interval holds the
truth, whether the fit flagged it identifiable, and the fit's wall time.  ``wheels_stand``
fits all six wheel parameters from floor runs and stand runs (wheels spinning free, encoders
logged).  ``--coverage N`` then repeats each case's noisy variant with N noise seeds and
prints, per parameter, how often the 95 % interval held the truth and the median error.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository's sysid/

from irss_mj import identification as ident  # noqa: E402
from sysid.record import record  # noqa: E402

# truth (off nominal), recorded sequences and data variants of each case
CASES = {
    "wheels": ({"wheel.kv": 12.0, "robot.mass": 0.45, "wheel.tau": 0.006},
               ["step_0.1", "spin_0.3", "spin_0.6"], ("noise-free", "noisy", "sensed")),
    "wheels_stand": ({"wheel.kv": 12.0, "robot.mass": 0.45, "wheel.tau": 0.006,
                      "wheel.damping": 1.3e-5, "wheel.armature": 2.5e-6, "wheel.friction": 1.0},
                     ["spin_0.1", "spin_0.3", "spin_0.6", "stand_0.1", "stand_0.5",
                      "stand_2.5"], ("noise-free", "noisy", "sensed")),
    "ball_friction": ({"ball.rolling_friction": 1.2e-3, "ball.sliding_friction": 0.36},
                      ["coast_rolling_1", "coast_sliding_1.5"], ("noise-free", "noisy")),
    "ball_wall": ({"ball.wall_damping": 60.0}, ["wall_90", "wall_60"],
                  ("noise-free", "noisy")),
    "ball_robot": ({"ball.robot_damping": 100.0}, ["robot_0", "robot_20"],
                   ("noise-free", "noisy")),
}
VARIANTS = {"noise-free": {"noise": 0.0}, "noisy": {"noise": 5e-4},
            "sensed": {"sensing": "physical"}}


def run_case(name: str, variant: str, global_samples: int, seed: int = 1) -> list[dict]:
    truth, runs, _ = CASES[name]
    kind = "wheels" if name.startswith("wheels") else "ball"
    rec = record(kind, truth, names=runs, seed=seed, **VARIANTS[variant])
    t0 = time.perf_counter()
    result = ident.fit([rec], list(truth), global_samples=global_samples)
    wall = time.perf_counter() - t0
    rows = []
    for pname, p in result.parameters.items():
        rows.append({"case": name, "data": variant, "parameter": pname, "truth": truth[pname],
                     "value": p.value, "error": p.value / truth[pname] - 1,
                     "ci_low": p.ci_low, "ci_high": p.ci_high,
                     "covered": bool(p.ci_low <= truth[pname] <= p.ci_high),
                     "identifiable": bool(p.identifiable), "fit_s": wall})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", default=",".join(CASES))
    parser.add_argument("--global-samples", type=int, default=8)
    parser.add_argument("--coverage", type=int, default=0, metavar="N",
                        help="also repeat each case's noisy variant over N noise seeds")
    parser.add_argument("--json", help="also write the rows to this file")
    args = parser.parse_args()
    names = [c for c in args.cases.split(",") if c]
    unknown = sorted(set(names) - set(CASES))
    if unknown:
        parser.error(f"unknown cases {unknown}; choose from {sorted(CASES)}")
    rows = []
    print(f"{'case':14s} {'data':10s} {'parameter':22s} {'error':>8s} {'95% CI holds truth':>19s}"
          f" {'identifiable':>12s} {'fit s':>6s}")
    for name in names:
        for variant in CASES[name][2]:
            for r in run_case(name, variant, args.global_samples):
                rows.append(r)
                print(f"{r['case']:14s} {r['data']:10s} {r['parameter']:22s} "
                      f"{100 * r['error']:+7.2f}% {str(r['covered']):>19s} "
                      f"{str(r['identifiable']):>12s} {r['fit_s']:6.1f}", flush=True)
    if args.coverage > 0:
        print(f"\n95% interval coverage over {args.coverage} noise seeds (noisy variant)")
        print(f"{'case':14s} {'parameter':22s} {'held truth':>10s} {'median |error|':>15s} "
              f"{'identifiable':>12s} {'held, of those':>14s} {'median fit s':>12s}")
        for name in names:
            runs = [run_case(name, "noisy", args.global_samples, seed=100 + i)
                    for i in range(args.coverage)]
            for j, first in enumerate(runs[0]):
                col = [run[j] for run in runs]
                cov = sum(r["covered"] for r in col)
                ok = sum(r["identifiable"] for r in col)
                ok_cov = sum(r["identifiable"] and r["covered"] for r in col)
                err = sorted(abs(r["error"]) for r in col)[len(col) // 2]
                fit_s = sorted(r["fit_s"] for r in col)[len(col) // 2]
                print(f"{name:14s} {first['parameter']:22s} {cov:>4d} / {len(col):<3d} "
                      f"{100 * err:14.2f}% {ok:>6d} / {len(col):<3d} {ok_cov:>7d} / {ok:<4d} "
                      f"{fit_s:12.1f}", flush=True)
                rows.append({"case": name, "data": "coverage", "parameter": first["parameter"],
                             "seeds": len(col), "covered": cov, "identifiable": ok,
                             "covered_when_identifiable": ok_cov,
                             "median_abs_error": err, "median_fit_s": fit_s})
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
