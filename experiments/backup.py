"""Beyond the paper: eq. (1) with the max backup (consistent with +1/-1 rewards, the
default) against the min backup exactly as printed, 3 vs 3 with the simulated operator.

Arms ``max`` and ``min`` (learning teams) and the non-learning ``baseline``; the headline
is each learner's goal difference over the second half of the games against the baseline.
Sensing ``ideal``.

    python -m experiments backup --out outputs/backup --seeds 3 --games 100
"""

from __future__ import annotations

import numpy as np

from experiments import sim_human
from experiments._common import run_options
from experiments._verdict import beyond_paper
from irss_mj import stats

NAME = "backup"
HELP = "max vs min backup in eq. (1) (3 vs 3, simulated operator)"
DEFAULTS = {"seeds": 3, "games": 100}
QUICK = {"seeds": 1, "games": 2}
ARMS = ("max", "min", "baseline")


def run(args, s: dict):
    config = sim_human.base_config(args.quick)
    specs = []
    for arm in ARMS:
        c = {**config, "ally": "baseline" if arm == "baseline" else "learning",
             "learning": {} if arm == "baseline" else {"backup": arm}}
        for seed in s["seed_list"]:
            specs.append(sim_human.RunSpec.in_module(sim_human.MODULE, f"{arm}_seed{seed}", c,
                                                     seed, s["games"],
                                                     {"arm": arm, "seed": seed}))
    results = sim_human.run_all(specs, args.out, **run_options(args))
    rows = [r for rr, _, _ in results.values() for r in rr]
    seeds = s["seed_list"]
    panels = (("ally_goals", "backup_ally_goals.png", "ally goals per game", "backup"),
              ("opponent_goals", "backup_opponent_goals.png", "opponent goals per game",
               "backup"))
    figs = sim_human.plot_panels(rows, seeds, ARMS, args.out, s["games"], panels)
    late = s["games"] // 2

    def gd(arm):
        return np.array([r["ally_goals"] - r["opponent_goals"] for r in rows
                         if r["arm"] == arm and r["game"] >= late], dtype=float)

    comp = {}
    if len(gd("baseline")) > 1:
        for a, b in (("max", "baseline"), ("min", "baseline"), ("max", "min")):
            comp[f"{a}_minus_{b}"] = stats.difference(gd(a), gd(b)).as_dict()
    sizes = {"arms": list(ARMS), "seeds": len(seeds), "games_per_seed": s["games"],
             "game_seconds": config["game_seconds"], "quick": bool(args.quick)}
    summary = {"goal_difference_second_half": {a: float(gd(a).mean()) for a in ARMS},
               "comparisons": comp, **beyond_paper(sizes, {"comparisons": comp}),
               "config": {**config, "games": s["games"], "arms": list(ARMS)},
               "seeds": seeds, "timing": sim_human.timing(results, rows, args.out)}
    return rows, summary, figs


if __name__ == "__main__":
    import experiments.backup as _self
    from experiments._common import standalone

    standalone(_self)
