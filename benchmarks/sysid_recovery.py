"""Recovery of random truths over the plausible box by the system identification.

    python benchmarks/sysid_recovery.py run [--groups wheels,ball] [--draws 10] [--first 0]
           [--data noise-free,ideal,magnetic] [--out outputs/sysid_recovery] [--progress]
           [--ball-substeps 1]
    python benchmarks/sysid_recovery.py summary [--out outputs/sysid_recovery]

Each draw sets every parameter of the group independently to nominal x U, log-uniform in
0.7 .. 1.4 (inside its bounds), records the default experiments (``python -m sysid
record``) noise-free, with the ideal sensor's default noise (1 mm, encoders 1 mrad) or,
for wheels, through the magnetic pose sensor (the ball is always seen by the camera), and
fits them with the defaults (``python -m sysid fit``); ``--ball-substeps N`` records and
fits the ball at the match's physics step / N (``sysid ... --ball-substeps``).  A draw's
truth is the same for every data kind (draw ``i`` of a group always gets the same truth).

``run`` writes one JSON per draw (``OUT/GROUP_DATA_DRAW.json``, atomically) and skips the
draws already there, so it can be stopped and resumed; it runs the noise-free draws of
every group first.  ``summary`` prints, per group and data kind over the excited
parameters: draws, median and worst relative error, how often the 95 % interval held the
truth, how often a parameter called identifiable had the truth outside it, how many
parameter-draws were flagged and why, and the median fit wall time.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository's sysid/

from irss_mj import identification as ident  # noqa: E402
from irss_mj import params as registry  # noqa: E402
from irss_mj.io import write_json  # noqa: E402
from sysid.record import record  # noqa: E402

GROUPS = ("wheels", "ball")
#: Data kind -> record() arguments; magnetic sensing measures robots only.
DATA = {"noise-free": {"noise": 0.0}, "ideal": {"noise": 1e-3},
        "magnetic": {"sensing": "physical"}}
APPLIES = {"wheels": ("noise-free", "ideal", "magnetic"), "ball": ("noise-free", "ideal")}
#: The plausible box: each parameter nominal x 0.7 .. 1.4, log-uniform.
BOX = (0.7, 1.4)
#: Fit defaults of ``python -m sysid fit``.
GLOBAL_SAMPLES = 32
MAX_ITERS = 100


def truth_of(group: str, draw: int) -> dict[str, float]:
    """Draw ``draw``'s truth for ``group``: every parameter independently in the box."""
    rng = np.random.default_rng([GROUPS.index(group), draw])
    spec = ident.sysid_spec()
    out = {}
    for p in registry.sysid_parameters(group):
        nom = p.get(spec)
        factor = math.exp(rng.uniform(math.log(BOX[0]), math.log(BOX[1])))
        out[p.name] = float(min(max(nom * factor, p.min), p.max))
    return out


def run_draw(group: str, data: str, draw: int, progress=None, ball_substeps: int = 1
             ) -> dict:
    """Record and fit one draw; the per-parameter outcome and the costs.  ``progress``
    gets the fit's progress lines; ``ball_substeps`` applies to the ball group."""
    truth = truth_of(group, draw)
    sub = ball_substeps if group == "ball" else 1
    t0 = time.perf_counter()
    rec = record(group, truth, seed=1000 + draw, ball_substeps=sub, **DATA[data])
    record_s = time.perf_counter() - t0
    result = ident.fit([rec], global_samples=GLOBAL_SAMPLES, max_iters=MAX_ITERS,
                       ball_substeps=sub, progress=progress)
    params = {}
    for name, p in result.parameters.items():
        params[name] = {
            "truth": truth[name], "value": p.value, "nominal": p.nominal,
            "error": p.value / truth[name] - 1,
            "ci_low": p.ci_low if math.isfinite(p.ci_low) else None,
            "ci_high": p.ci_high if math.isfinite(p.ci_high) else None,
            "covered": bool(p.ci_low <= truth[name] <= p.ci_high),
            "excited": not p.reason.startswith("not excited"),
            "identifiable": bool(p.identifiable), "reason": p.reason}
    opt = result.opt_result
    return {"group": group, "data": data, "draw": draw, "ball_substeps": sub,
            "parameters": params,
            "fit_s": result.wall_s, "record_s": record_s,
            "cost": {"initial": result.cost_initial, "final": result.cost_final},
            "residual_variance": result.residual_variance,
            "converged": bool(opt.converged), "evaluations": int(opt.nfev),
            "kinks_crossed": list(result.kinks_crossed)}


def path_of(out: Path, group: str, data: str, draw: int) -> Path:
    return out / f"{group}_{data}_{draw:03d}.json"


def run(args: argparse.Namespace) -> None:
    out = Path(args.out)
    todo = [(g, d, i) for d in args.data for i in range(args.first, args.draws)
            for g in args.groups if d in APPLIES[g]]
    for group, data, draw in todo:
        path = path_of(out, group, data, draw)
        if path.exists():
            continue
        say = ((lambda m, g=group, d=data, i=draw: print(f"  {g} {d} {i}: {m}",
                                                          file=sys.stderr, flush=True))
               if args.progress else None)
        row = run_draw(group, data, draw, say, args.ball_substeps)
        write_json(path, row)
        excited = [p for p in row["parameters"].values() if p["excited"]]
        print(f"{group:6s} {data:10s} draw {draw:3d}: worst error "
              f"{100 * max(abs(p['error']) for p in excited):6.2f} %, flagged "
              f"{sum(not p['identifiable'] for p in excited)}, fit {row['fit_s']:6.1f} s, "
              f"{row['evaluations']} evaluations", flush=True)


#: Flag reasons by what they say.
REASONS = (("iteration limit", "not converged"), ("noise-free data not reproduced", "stalled"),
           ("the cost is ragged", "ragged"), ("far from quadratic", "not quadratic"),
           ("does not explain", "poor fit"), ("95% interval +-", "wide interval"),
           ("near-null", "null direction"), ("correlation", "correlated"),
           ("noisy bounces", "noisy bounces"))


def why(reason: str) -> list[str]:
    return [label for key, label in REASONS if key in reason] or ["other"]


def summary(args: argparse.Namespace) -> None:
    rows = [json.loads(p.read_text()) for p in sorted(Path(args.out).glob("*.json"))]
    print("| group | data | draws | median error | worst error | interval holds truth "
          "| identifiable, truth outside | flagged (why) | median fit s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for group in GROUPS:
        for data in APPLIES[group]:
            sel = [r for r in rows if r["group"] == group and r["data"] == data]
            if not sel:
                continue
            ps = [p for r in sel for p in r["parameters"].values() if p["excited"]]
            errs = np.abs([p["error"] for p in ps])
            cov = sum(p["covered"] for p in ps)
            flagged = [p for p in ps if not p["identifiable"]]
            wrong = sum(p["identifiable"] and not p["covered"] for p in ps)
            counts: dict[str, int] = {}
            for p in flagged:
                for label in why(p["reason"]):
                    counts[label] = counts.get(label, 0) + 1
            reasons = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
            worst = max(ps, key=lambda p: abs(p["error"]))
            name = next(n for r in sel for n, p in r["parameters"].items() if p is worst)
            fit_s = float(np.median([r["fit_s"] for r in sel]))
            print(f"| {group} | {data} | {len(sel)} | {100 * np.median(errs):.3g} % | "
                  f"{100 * errs.max():.3g} % (`{name}`) | {cov} / {len(ps)} | {wrong} | "
                  f"{len(flagged)} / {len(ps)}{f' ({reasons})' if reasons else ''} | "
                  f"{fit_s:.0f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("run", "summary"):
        p = sub.add_parser(name)
        p.add_argument("--out", default="outputs/sysid_recovery")
        if name == "run":
            p.add_argument("--groups", default=",".join(GROUPS))
            p.add_argument("--data", default=",".join(DATA))
            p.add_argument("--draws", type=int, default=10)
            p.add_argument("--first", type=int, default=0,
                           help="skip the draws below this one (to split a run over "
                           "processes)")
            p.add_argument("--progress", action="store_true",
                           help="print each fit's progress on stderr")
            p.add_argument("--ball-substeps", type=int, default=1,
                           help="record and fit the ball at the match's step / N")
    args = parser.parse_args()
    if args.command == "run":
        args.groups = [g for g in re.split(r"[, ]+", args.groups) if g]
        args.data = [d for d in re.split(r"[, ]+", args.data) if d]
        bad = sorted(set(args.groups) - set(GROUPS)) + sorted(set(args.data) - set(DATA))
        if bad or args.draws < 1 or not 0 <= args.first < args.draws \
                or args.ball_substeps < 1:
            parser.error(f"unknown groups or data kinds {bad} (groups {GROUPS}, data "
                         f"{tuple(DATA)}), or --draws below 1, or --first not in 0 .. "
                         "draws - 1, or --ball-substeps below 1")
        run(args)
    else:
        summary(args)


if __name__ == "__main__":
    main()
