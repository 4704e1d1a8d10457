"""Recovery of known parameters by the system identification, per parameter and data kind.

    python benchmarks/sysid_recovery.py [--cases wheels,ball_friction,ball_wall,ball_robot]
           [--global-samples 8] [--json FILE]

Each case records the targeted experiments on a model whose parameters are set off their
nominal values (the truth), noise-free, with 0.5 mm ideal-sensor noise and (wheels) through
the magnetic pose sensor, fits them with ``irss_mj.identification.fit`` and prints, per
parameter: the relative error of the fitted value, whether the 95 % interval holds the
truth, whether the fit flagged it identifiable, and the fit's wall time.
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
    "ball_friction": ({"ball.rolling_friction": 1.2e-3, "ball.sliding_friction": 0.36},
                      ["coast_rolling_1", "coast_sliding_1.5"], ("noise-free", "noisy")),
    "ball_wall": ({"ball.wall_damping": 60.0}, ["wall_90", "wall_60"],
                  ("noise-free", "noisy")),
    "ball_robot": ({"ball.robot_damping": 100.0}, ["robot_0", "robot_20"],
                   ("noise-free", "noisy")),
}
VARIANTS = {"noise-free": {"noise": 0.0}, "noisy": {"noise": 5e-4},
            "sensed": {"sensing": "physical"}}


def run_case(name: str, variant: str, global_samples: int) -> list[dict]:
    truth, runs, _ = CASES[name]
    kind = "wheels" if name == "wheels" else "ball"
    rec = record(kind, truth, names=runs, seed=1, **VARIANTS[variant])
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
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
