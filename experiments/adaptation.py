"""Beyond the paper: how many trials the attacker needs to adapt after the operator
changes style (Case 2's switch from passing to playing alone), over many seeds, for two
floors of the learning rate (eta_min 0.05, the default, and 0.2).

Per seed: the number of trials after the switch until the attacker's preferred action in
the initial state becomes the one it prefers at the end of the run and stays so
(``trials_to_settle``), and until it becomes ``blocking`` (``None`` if never).

    python -m experiments adaptation --out outputs/adaptation --seeds 8 --games 45
"""

from __future__ import annotations

import numpy as np

from experiments import case2
from experiments._common import run_options
from experiments._verdict import beyond_paper
from irss_mj import figures, stats
from irss_mj.runs import RunSpec, by_run, run_all

NAME = "adaptation"
HELP = "trials the team needs to adapt after the operator changes style"
DEFAULTS = {"seeds": 8, "games": 45}
QUICK = {"seeds": 1, "games": 4}
ETA_MIN = (0.05, 0.2)


def run(args, s: dict):
    base = case2.config_for(s["games"])
    switch = base["switch_after_trials"]
    specs = []
    for eta in ETA_MIN:
        c = {**base, "learning": {"eta_min": eta}}
        for seed in s["seed_list"]:
            specs.append(RunSpec.in_module("experiments.case2", f"eta{eta}_seed{seed}", c,
                                           seed, s["games"],
                                           {"arm": f"eta_min={eta}", "seed": seed}))
    results = run_all(specs, args.out, **run_options(args))
    rows = [r for rr, _, _ in results.values() for r in rr]
    seeds = s["seed_list"]
    out = {}
    fig, ax = figures.figure(width_in=4.2, height_in=2.8)
    x = np.arange(1, s["games"] + 1)
    for eta in ETA_MIN:
        arm = f"eta_min={eta}"
        settle, block = [], []
        for seed in seeds:
            p = [r["preferred"] for r in rows if r["arm"] == arm and r["seed"] == seed]
            settle.append(case2.trials_to_settle(p, switch, p[-1]))
            block.append(case2.trials_to_settle(p, switch, "blocking"))
        reached = [b for b in block if b is not None]
        out[arm] = {"trials_to_settle": settle, "trials_to_blocking": block,
                    "fraction_reaching_blocking": len(reached) / len(block),
                    "median_trials_to_blocking": float(np.median(reached)) if reached
                    else None}
        margin = (by_run(rows, "q_blocking", seeds, arm=arm)
                  - by_run(rows, "q_wait_for_pass", seeds, arm=arm))
        figures.band(ax, x, *stats.mean_band(margin), label=arm)
    ax.axvline(switch + 0.5, color="k", lw=0.8, ls="--", label="operator changes style")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("trial")
    ax.set_ylabel("Q(blocking) - Q(wait for pass)\nin the initial state")
    ax.set_title(f"After the style change: {len(seeds)} seeds, 95% band")
    ax.legend(frameon=False, fontsize=7)
    figures.save(fig, args.out / "adaptation.png")
    sizes = {"arms": list(out), "seeds": len(seeds), "trials_per_seed": s["games"],
             "switch_after_trials": switch, "quick": bool(args.quick)}
    summary = {"arms": out, "switch_after_trials": switch, **beyond_paper(sizes, out),
               "config": {**base, "eta_min": list(ETA_MIN), "trials": s["games"]},
               "seeds": seeds,
               "timing": {"wall_seconds_games": sum(w for _, _, w in results.values())}}
    return rows, summary, ["adaptation.png"]


if __name__ == "__main__":
    import experiments.adaptation as _self
    from experiments._common import standalone

    standalone(_self)
