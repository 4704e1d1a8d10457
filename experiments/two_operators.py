"""Section 4.3 (Figs. 12-15): two operators of different skill, one per team; one team
learning, the other pre-programmed; 60 games; the operators swap teams every 10 games.

Operator A is the more skilled (steadier hand, quicker reactions), B the less skilled
(:class:`irss_mj.agents.OperatorStyle`, fields in the config). The pre-programmed team is
an operated ``opponent_balanced`` team (:class:`experiments._match.OperatedTeam`: the
operator drives the robot nearest the ball, the others keep the strategy's jobs). As in
sim-human, a non-learning baseline arm (uniform Table 1 choice) plays the same schedule,
and curves are means over seeds with 95% bands. Sensing ``ideal``.

    python -m experiments two-operators --out outputs/two_operators --seeds 3
"""

from __future__ import annotations

import numpy as np

from experiments import _verdict, sim_human
from experiments._common import run_options
from irss_mj import stats

NAME = "two-operators"
HELP = "Section 4.3 (Figs. 12-15): two operators swapping teams every 10 games"
DEFAULTS = {"seeds": 3, "games": 60}
QUICK = {"seeds": 1, "games": 2}
OPERATOR_A = {"skill": 0.9, "reaction_s": 0.10, "aggression": 0.6}
OPERATOR_B = {"skill": 0.6, "reaction_s": 0.25, "aggression": 0.4}

PANELS = tuple((col, fname.replace("fig8", "fig12").replace("fig9", "fig13")
                .replace("fig10", "fig14").replace("fig11", "fig15"), ylabel,
                paper.replace("8", "12").replace("9", "13").replace("10", "14")
                .replace("11", "15"))
               for col, fname, ylabel, paper in sim_human.PANELS)


def trend_verdict(rows: list[dict], s: dict, config: dict, quick: bool) -> dict:
    """The pre-registered section 4.3 verdict: the OLS slope of the learning team's goal
    difference per game over the games, pooled over seeds, read as a rise over 60 games;
    beside it learning minus baseline over the second half (games 31-60)."""
    learning = [r for r in rows if r["arm"] == "learning"]
    games = np.array([r["game"] for r in learning], dtype=float)
    gd = np.array([r["ally_goals"] - r["opponent_goals"] for r in learning], dtype=float)
    t = stats.trend(games, gd)
    g = _verdict.TREND_GAMES
    late = s["games"] // 2
    late_gd = {arm: np.array([r["ally_goals"] - r["opponent_goals"] for r in rows
                              if r["arm"] == arm and r["game"] >= late], dtype=float)
               for arm in sim_human.ARMS}
    detectable = (g * stats.detectable_effect(stats.slope_standard_error(t), t.n - 2)
                  if t.n > 2 else float("nan"))
    measured = {"goal_difference_trend_per_game": t.as_dict(),
                f"rise_over_{g}_games": {"rise": g * t.slope, "low": g * t.low,
                                         "high": g * t.high, "detectable_effect": detectable},
                "learning_minus_baseline_goal_difference_second_half": (
                    stats.difference(late_gd["learning"], late_gd["baseline"]).as_dict()
                    if min(map(len, late_gd.values())) > 1 else None)}
    sizes = {"seeds": len(s["seed_list"]), "games_per_seed": s["games"],
             "game_seconds": config["game_seconds"], "swap_every_games": config["swap_every"],
             "quick": bool(quick)}
    return _verdict.verdict_keys(NAME, measured, _verdict.trend_verdict(t.low, t.high),
                                 sizes)


def run(args, s: dict):
    config = {**sim_human.base_config(args.quick), "operators": [OPERATOR_A, OPERATOR_B],
              "swap_every": 1 if args.quick else 10, "opponent_operated": True}
    specs = sim_human.make_specs(config, s)
    results = sim_human.run_all(specs, args.out, **run_options(args))
    rows = [r for rr, _, _ in results.values() for r in rr]
    seeds = s["seed_list"]
    swap = config["swap_every"]

    def shade(ax):  # games in which the learning team has operator B
        for i, start in enumerate(range(swap, s["games"], 2 * swap)):
            # a pale sand, apart from the baseline's grey band; one legend entry
            ax.axvspan(start + 0.5, min(start + swap, s["games"]) + 0.5, color="#f1e9cf",
                       zorder=0, lw=0,
                       label="ally has\noperator B" if i == 0 else None)

    figs = sim_human.plot_panels(rows, seeds, sim_human.ARMS, args.out, s["games"], PANELS,
                                 shade=shade)
    head = sim_human.headline(rows, seeds, sim_human.ARMS, s["games"])
    by_operator = {}
    for arm in sim_human.ARMS:
        for op in "AB":
            sel = [r for r in rows if r["arm"] == arm and r["ally_operator"] == op]
            if sel:
                by_operator[f"{arm}_with_{op}"] = {
                    "ally_goals_mean": sum(r["ally_goals"] for r in sel) / len(sel),
                    "opponent_goals_mean": sum(r["opponent_goals"] for r in sel) / len(sel),
                    "games": len(sel)}
    summary = {**head, **trend_verdict(rows, s, config, args.quick), "by_operator": by_operator,
               "config": {**config, "games": s["games"], "arms": list(sim_human.ARMS),
                          "operator_A": "more skilled", "operator_B": "less skilled"},
               "seeds": seeds, "timing": sim_human.timing(results, rows, args.out)}
    return rows, summary, figs


if __name__ == "__main__":
    import experiments.two_operators as _self
    from experiments._common import standalone

    standalone(_self)
