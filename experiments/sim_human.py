"""Section 4.2 (Figs. 8-11): 3 vs 3 with the simulated operator against the pre-programmed
opponent, 200 games of 2 minutes; the learning team against the non-learning baseline.

Each arm (``learning``: Q-learning attacker and defender; ``baseline``: the same rule trees
and operator, Table 1 actions chosen uniformly) plays ``--games`` games per seed; a seed's
games share one learner. Per game: goals of each team and the ball's staying time in each
half (``ally_half`` is the half the ally team defends, x < 0). Reported: per-game curves
(moving average over ``window`` games, mean over seeds with a 95% band), the slope of the
ally's goals per game against the game index with its 95% interval (pooled over seeds),
and learning against baseline on the goal difference over the second half of the games
(Welch, per-game samples pooled over seeds).

Sensing is ``ideal`` (true state) by default: the study is about learning, and the
physical sensing costs several times more per game; ``experiments sensing`` measures its
effect.

    python -m experiments sim-human --out outputs/sim_human --seeds 3
"""

from __future__ import annotations

import numpy as np

from experiments._common import run_options
from irss_mj import figures, runs, stats
from irss_mj.runs import RunSpec, by_run, run_all

NAME = "sim-human"
HELP = "Section 4.2 (Figs. 8-11): 200 games with the simulated operator, learning vs baseline"
DEFAULTS = {"seeds": 3, "games": 200}
QUICK = {"seeds": 1, "games": 2}
ARMS = ("learning", "baseline")
MODULE = "experiments._match"

#: (column, figure file, y label, paper figure)
PANELS = (
    ("ally_goals", "fig8_ally_goals.png", "ally goals per game", "Fig. 8"),
    ("opponent_goals", "fig9_opponent_goals.png", "opponent goals per game", "Fig. 9"),
    ("ball_time_ally_half_s", "fig10_ball_time_ally_half.png",
     "ball time in the ally half (s/game)", "Fig. 10"),
    ("ball_time_opponent_half_s", "fig11_ball_time_opponent_half.png",
     "ball time in the opponent half (s/game)", "Fig. 11"),
)


def base_config(quick: bool) -> dict:
    return {"sensing": "ideal", "game_seconds": 10.0 if quick else 120.0,
            "opponent": "opponent_balanced", "operator": {}, "learning": {}}


def make_specs(config: dict, s: dict, arms=ARMS, extra: dict | None = None) -> list[RunSpec]:
    out = []
    for arm in arms:
        c = {**config, "ally": arm, **((extra or {}).get(arm, {}))}
        for seed in s["seed_list"]:
            out.append(RunSpec.in_module(MODULE, f"{arm}_seed{seed}", c, seed, s["games"],
                                         {"arm": arm, "seed": seed}))
    return out


def window_for(n_games: int) -> int:
    return max(1, min(10, n_games // 10))


def plot_panels(rows, seeds, arms, out_dir, n_games, panels=PANELS, title_prefix="",
                shade=None) -> list[str]:
    names = []
    w = window_for(n_games)
    x = np.arange(1, n_games + 1)
    for col, fname, ylabel, paper in panels:
        fig, ax = figures.figure(width_in=4.2, height_in=2.8)
        for arm in arms:
            mean, lo, hi = stats.window_band(by_run(rows, col, seeds, arm=arm), w)
            # counts and durations are never negative: the t band is cut at zero
            figures.band(ax, x, mean, np.maximum(lo, 0.0), hi, label=arm,
                         color=figures.COLORS.get(arm), start=w - 1)
        if shade is not None:
            shade(ax)
        ax.set_xlabel("game")
        ax.set_ylabel(ylabel)
        smooth = f"{w}-game mean" if w > 1 else "per game"
        ax.set_title(f"{title_prefix}{paper}: {len(seeds)} seed(s), {smooth}, 95% band",
                     fontsize="medium")
        ax.legend(frameon=False)
        figures.save(fig, out_dir / fname)
        names.append(fname)
    return names


def headline(rows, seeds, arms, n_games) -> dict:
    """Per arm: means, trends; learning vs baseline on the second half's goal difference."""
    out = {"arms": {}}
    late = n_games // 2
    for arm in arms:
        sel = [r for r in rows if r["arm"] == arm]
        g = np.array([r["game"] for r in sel], dtype=float)
        a = {}
        for col in ("ally_goals", "opponent_goals", "ball_time_ally_half_s",
                    "ball_time_opponent_half_s"):
            y = np.array([r[col] for r in sel], dtype=float)
            a[col] = {"mean": float(y.mean()),
                      "mean_first_half": float(y[g < late].mean()) if late else None,
                      "mean_second_half": float(y[g >= late].mean()),
                      "trend_per_game": stats.trend(g, y).as_dict()}
        a["q_states_final"] = {role: [r[f"q_states_{role}"] for r in sel
                                      if r["game"] == n_games - 1]
                               for role in ("attacker", "defender")}
        out["arms"][arm] = a
    if "learning" in arms and "baseline" in arms:
        def gd(arm):
            return np.array([r["ally_goals"] - r["opponent_goals"] for r in rows
                             if r["arm"] == arm and r["game"] >= late], dtype=float)
        if len(gd("learning")) > 1 and len(gd("baseline")) > 1:
            d = stats.difference(gd("learning"), gd("baseline"))
            out["learning_vs_baseline_goal_difference_second_half"] = d.as_dict()
            out["learning_beats_baseline"] = bool(d.low > 0)
        t = out["arms"]["learning"]["ally_goals"]["trend_per_game"]
        out["ally_goals_trend_per_100_games"] = {k: 100 * t[k] for k in ("slope", "low",
                                                                         "high")}
    return out


def timing(results, rows, out_dir) -> dict:
    """Wall time of the games, and of the games whose checkpoints time their physics, the
    wall time over the time in MuJoCo's step (issue 5's figure: within 1.5 x raw physics)."""
    wall = sum(w for _, _, w in results.values())
    sim = float(sum(r["sim_seconds"] for r in rows))
    physics = runs.timing(out_dir, list(results))
    return {"wall_seconds_games": wall, "sim_seconds": sim,
            "realtime_factor_per_core": sim / wall if wall else None,
            "wall_seconds_per_game": wall / max(len(rows), 1),
            "games_with_physics_time": physics["games_with_physics_time"],
            "physics_seconds_games": physics["physics_seconds"],
            "wall_over_physics": physics["wall_over_physics"]}


def run(args, s: dict):
    config = base_config(args.quick)
    specs = make_specs(config, s)
    results = run_all(specs, args.out, **run_options(args))
    rows = [r for rr, _, _ in results.values() for r in rr]
    seeds = s["seed_list"]
    figs = plot_panels(rows, seeds, ARMS, args.out, s["games"])
    summary = {**headline(rows, seeds, ARMS, s["games"]),
               "config": {**config, "games": s["games"], "arms": list(ARMS)},
               "seeds": seeds, "timing": timing(results, rows, args.out)}
    return rows, summary, figs


if __name__ == "__main__":
    import experiments.sim_human as _self
    from experiments._common import standalone

    standalone(_self)
