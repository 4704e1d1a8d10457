"""Beyond the paper: which Table 2 variables can go (section 4.4: "the state variables
should be reduced within a limit not affecting the performance").

Each variant removes variables from the attacker's and the defender's state
(:class:`experiments._match.ReducedStateTeam`) and learns for ``--games`` games per seed,
3 vs 3 with the simulated operator. Plotted: the goal difference per game over the second
half of the games (mean, 95% interval over the pooled games) against the Q-table memory,
both the dense size of the reduced table (states x actions x 8 bytes) and the sparse table
actually held at the end. Two more arms on the full state: ``baseline`` (uniform choice,
no learning: the level to beat) and ``linear`` (the generalising learner of
:data:`experiments.sim_human.LINEAR_LEARNING`, beyond the paper; its memory is its
weights). Sensing ``ideal``.

    python -m experiments state-reduction --out outputs/state_reduction --seeds 2 --games 60
"""

from __future__ import annotations

import numpy as np

from experiments import sim_human
from experiments._common import run_options
from experiments._match import reduced_state_count
from experiments._verdict import beyond_paper
from irss_mj import figures, stats
from irss_mj.agents import ACTIONS, STATE_VARIABLES

NAME = "state-reduction"
HELP = "state-variable reduction: performance against Q-table memory"
DEFAULTS = {"seeds": 2, "games": 60}
QUICK = {"seeds": 1, "games": 1}


def _keep(role: str, kept: tuple[str, ...]) -> list[str]:
    return [name for name, _ in STATE_VARIABLES[role] if name not in kept]


#: Variant -> variables dropped per role.
VARIANTS: dict[str, dict[str, list[str]]] = {
    "full": {"attacker": [], "defender": []},
    "no_ball_direction": {"attacker": ["ball_direction"], "defender": ["ball_direction"]},
    "no_opponent_variables": {
        "attacker": ["human_marker_distance", "human_marker_angle"],
        "defender": ["ball_opponent_goal_distance", "ball_opponent_lateral",
                     "ball_opponent_distance", "ball_opponent_angle"]},
    "human_and_ball": {
        "attacker": _keep("attacker", ("ball_distance", "ball_angle", "human_distance",
                                       "human_angle", "goal_clearance")),
        "defender": _keep("defender", ("ball_distance", "ball_angle", "own_goal_distance",
                                       "human_goal_distance", "human_lateral"))},
    "ball_only": {"attacker": _keep("attacker", ("ball_distance", "ball_angle")),
                  "defender": _keep("defender", ("ball_distance", "ball_angle"))},
}


#: Arms on the full state beside the variants: the team they play, the learner.
ARMS: dict[str, dict] = {
    "baseline": {"ally": "baseline"},
    "linear": {"ally": "learning", "learning": sim_human.LINEAR_LEARNING},
}
DROPPED = {**VARIANTS, **{arm: VARIANTS["full"] for arm in ARMS}}


def dense_bytes(dropped: dict[str, list[str]]) -> int:
    return sum(reduced_state_count(role, dropped[role]) * len(ACTIONS[role]) * 8
               for role in ACTIONS)


def run(args, s: dict):
    config = sim_human.base_config(args.quick)
    variants = [*VARIANTS, *ARMS] if not args.quick else ["full", "ball_only", "linear"]
    extra = {v: {"ally": "learning", "dropped": DROPPED[v], **ARMS.get(v, {})}
             for v in variants}
    specs = []
    for v in variants:
        c = {**config, **extra[v]}
        for seed in s["seed_list"]:
            specs.append(sim_human.RunSpec.in_module(sim_human.MODULE, f"{v}_seed{seed}", c,
                                                     seed, s["games"],
                                                     {"arm": v, "seed": seed}))
    results = sim_human.run_all(specs, args.out, **run_options(args))
    rows = [r for rr, _, _ in results.values() for r in rr]
    late = s["games"] // 2
    table = {}
    for v in variants:
        sel = [r for r in rows if r["arm"] == v and r["game"] >= late]
        gd = np.array([r["ally_goals"] - r["opponent_goals"] for r in sel], dtype=float)
        mean, lo, hi = stats.mean_interval(gd)  # (one game: the mean itself)
        final = [r for r in rows if r["arm"] == v and r["game"] == s["games"] - 1]
        table[v] = {"dropped": DROPPED[v], "ally": extra[v]["ally"],
                    "learning": extra[v].get("learning", {}),
                    "states": {role: reduced_state_count(role, DROPPED[v][role])
                               for role in ACTIONS},
                    "dense_table_bytes": dense_bytes(DROPPED[v]),
                    "sparse_table_bytes_final": float(np.mean([r["q_memory_bytes"]
                                                               for r in final])),
                    "goal_difference_second_half": {"mean": mean, "low": lo, "high": hi,
                                                    "games": len(gd)},
                    "ally_goals_second_half": float(np.mean([r["ally_goals"] for r in sel]))}
    fig, ax = figures.figure(width_in=5.6, height_in=2.9)
    # The arms on the full state share one memory size: spread them a little along x.
    spread = {"linear": 1.3, "full": 1 / 1.3}
    for v in variants:
        t = table[v]
        g = t["goal_difference_second_half"]
        if v == "baseline":  # the level to beat, across the whole plot
            ax.axhspan(g["low"], g["high"], color="0.85", zorder=0,
                       label="uniform baseline (95% CI)")
            ax.axhline(g["mean"], color="0.5", lw=0.8, ls="--", zorder=0)
            continue
        ax.errorbar(t["dense_table_bytes"] * spread.get(v, 1.0), g["mean"],
                    yerr=[[g["mean"] - g["low"]], [g["high"] - g["mean"]]], fmt="o",
                    capsize=3, label=v.replace("_", " "))
    ax.set_xscale("log")
    ax.set_xlabel("dense Q-table memory, both roles (bytes)")
    ax.set_ylabel("goal difference per game\n(second half of the games)")
    ax.set_title(f"{len(s['seed_list'])} seed(s) x {s['games']} games, 95% CI")
    ax.axhline(0, color="k", lw=0.6)
    ax.legend(frameon=False, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    figures.save(fig, args.out / "state_reduction.png")
    sizes = {"variants": variants, "seeds": len(s["seed_list"]), "games_per_seed": s["games"],
             "game_seconds": config["game_seconds"], "quick": bool(args.quick)}
    measured = {v: t["goal_difference_second_half"] for v, t in table.items()}
    summary = {"variants": table, **beyond_paper(sizes, measured),
               "config": {**config, "games": s["games"], "variants": variants},
               "seeds": s["seed_list"], "timing": sim_human.timing(results, rows, args.out)}
    return rows, summary, ["state_reduction.png"]


if __name__ == "__main__":
    import experiments.state_reduction as _self
    from experiments._common import standalone

    standalone(_self)
