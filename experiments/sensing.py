"""Beyond the paper: the effect of sensing on play. The learning team (3 vs 3, simulated
operator) with ``ideal`` sensing (true state), ``physical`` (the magnetic pose system and
the ball camera, the task default) and ``noisy`` (physical with 5x the wire noise and a
5 mm ball camera). On the current code physical sensing costs about as much per game as
ideal (20.8 against 20.5 wall seconds a game in the run of record,
docs/results/study-2026-12-18.md); the default size is the one the full study declares.

    python -m experiments sensing --out outputs/sensing --seeds 2 --games 20
"""

from __future__ import annotations

import numpy as np

from experiments import sim_human
from experiments._common import run_options
from experiments._verdict import beyond_paper
from irss_mj import stats

NAME = "sensing"
HELP = "ideal vs physical vs noisier sensing (learning team, 3 vs 3)"
DEFAULTS = {"seeds": 2, "games": 20}
QUICK = {"seeds": 1, "games": 1}
ARMS = ("ideal", "physical", "noisy")


def run(args, s: dict):
    config = sim_human.base_config(args.quick)
    if args.quick:
        config["game_seconds"] = 3.0
    specs = []
    for arm in ARMS:
        c = {**config, "ally": "learning", "sensing": arm}
        for seed in s["seed_list"]:
            specs.append(sim_human.RunSpec.in_module(sim_human.MODULE, f"{arm}_seed{seed}", c,
                                                     seed, s["games"],
                                                     {"arm": arm, "seed": seed}))
    results = sim_human.run_all(specs, args.out, **run_options(args))
    rows = [r for rr, _, _ in results.values() for r in rr]
    panels = (("ally_goals", "sensing_ally_goals.png", "ally goals per game", "sensing"),
              ("opponent_goals", "sensing_opponent_goals.png", "opponent goals per game",
               "sensing"))
    figs = sim_human.plot_panels(rows, s["seed_list"], ARMS, args.out, s["games"], panels)
    arms = {}
    for arm in ARMS:
        sel = [r for r in rows if r["arm"] == arm]
        gd = np.array([r["ally_goals"] - r["opponent_goals"] for r in sel], dtype=float)
        wall = sum(w for k, (_, _, w) in results.items() if k.startswith(arm + "_"))
        arms[arm] = {"ally_goals_mean": float(np.mean([r["ally_goals"] for r in sel])),
                     "opponent_goals_mean": float(np.mean([r["opponent_goals"] for r in sel])),
                     "goal_difference_mean": float(gd.mean()),
                     "wall_seconds_per_game": wall / max(len(sel), 1)}
    comp = {}
    for arm in ("physical", "noisy"):
        a = [r["ally_goals"] - r["opponent_goals"] for r in rows if r["arm"] == arm]
        b = [r["ally_goals"] - r["opponent_goals"] for r in rows if r["arm"] == "ideal"]
        if len(a) > 1 and len(b) > 1:
            comp[f"{arm}_minus_ideal"] = stats.difference(a, b).as_dict()
    sizes = {"arms": list(ARMS), "seeds": len(s["seed_list"]), "games_per_seed": s["games"],
             "game_seconds": config["game_seconds"], "quick": bool(args.quick)}
    summary = {"arms": arms, "comparisons": comp, **beyond_paper(sizes, {"comparisons": comp}),
               "config": {**config, "games": s["games"], "arms": list(ARMS)},
               "seeds": s["seed_list"], "timing": sim_human.timing(results, rows, args.out)}
    return rows, summary, figs


if __name__ == "__main__":
    import experiments.sensing as _self
    from experiments._common import standalone

    standalone(_self)
