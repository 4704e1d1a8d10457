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

Sensing is ``ideal`` (true state) by default: the study is about learning, and the true
state keeps the sensors' errors out of what it compares; ``experiments sensing`` measures
their effect.

``--arms`` picks the arms among ``learning`` (the paper's Q-table), ``linear`` (the linear
learner over one-hot Table 2 features with the temperature scaled to the spread of Q,
:data:`LINEAR_LEARNING`; beyond the paper), ``baseline`` and ``fixed`` (one fixed Table 1
policy, ``--fixed-policy ATTACKER+DEFENDER``, e.g. the headroom control's ``best_fixed``).
``--evaluate-games N`` then plays each run's policy frozen (no update, greedy) for N more
games on evaluation seeds shared by every arm and run and apart from the learning games'
(:func:`irss_mj.runs.evaluation_seed`); summary.json's ``evaluation`` gives per arm the
mean goal difference with its 95 % interval and the games run, and each arm minus the
baseline paired by (run seed, evaluation game).

    python -m experiments sim-human --out outputs/sim_human --seeds 3
    python -m experiments sim-human --out DIR --arms learning,linear,baseline,fixed \
        --fixed-policy intercept+guard_the_goal --evaluate-games 50
"""

from __future__ import annotations

import numpy as np

from experiments import _verdict
from experiments._common import fail, mean_entry, run_options
from irss_mj import figures, runs, stats
from irss_mj.agents import ACTIONS
from irss_mj.runs import RunSpec, by_run, check_disjoint_seeds, run_all

NAME = "sim-human"
HELP = "Section 4.2 (Figs. 8-11): 200 games with the simulated operator, learning vs baseline"
DEFAULTS = {"seeds": 3, "games": 200}
QUICK = {"seeds": 1, "games": 2}
ARMS = ("learning", "baseline")
#: Every arm ``--arms`` may name.
ALL_ARMS = ("learning", "linear", "baseline", "fixed")
MODULE = "experiments._match"
#: The generalising arm's learner (docs/experiments.md, free choices): linear Q over
#: one-hot Table 2 features, the temperature 0.5 relative to the spread of Q in the state
#: (the best action e^2 = 7.4 times as likely as the worst, however small its Q are).
LINEAR_LEARNING = {"model": "linear", "temperature_scale": "spread", "temperature": 0.5}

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


def make_specs(config: dict, s: dict, arms=ARMS, extra: dict | None = None,
               evaluate_games: int = 0) -> list[RunSpec]:
    """One run per arm and seed; with ``evaluate_games`` N > 0, each run's G = games
    learning games are followed by N frozen evaluation games (config ``evaluation``)."""
    out = []
    n = s["games"] + evaluate_games
    for arm in arms:
        c = {**config, "ally": arm, **((extra or {}).get(arm, {}))}
        if evaluate_games:
            c["evaluation"] = {"after": s["games"], "games": evaluate_games}
        for seed in s["seed_list"]:
            out.append(RunSpec.in_module(MODULE, f"{arm}_seed{seed}", c, seed, n,
                                         {"arm": arm, "seed": seed}))
    return out


def arm_extra(fixed_policy: str | None) -> dict:
    """What each arm of :data:`ALL_ARMS` adds to the base configuration."""
    extra = {"linear": {"ally": "learning", "learning": LINEAR_LEARNING}}
    if fixed_policy is not None:
        attacker, defender = fixed_policy.split("+")
        extra["fixed"] = {"fixed_policy": {"attacker": attacker, "defender": defender}}
    return extra


def learning_rows(rows: list[dict]) -> list[dict]:
    """The rows of learning games (all rows of a run without evaluation games)."""
    return [r for r in rows if r.get("phase", "learning") == "learning"]


def evaluation_summary(rows: list[dict], arms, seeds, n_learning: int,
                       n_evaluation: int) -> dict:
    """Per arm: the frozen policies' goal difference over their evaluation games (pooled
    over runs) with its 95 % t interval; each arm minus ``baseline`` paired by (run seed,
    evaluation game)."""
    ev = [r for r in rows if r.get("phase") == "evaluation"]

    def gd(arm):
        return {(r["seed"], r["evaluation_game"]): r["ally_goals"] - r["opponent_goals"]
                for r in ev if r["arm"] == arm}

    out = {"learning_games_per_run": n_learning, "evaluation_games_per_run": n_evaluation,
           "runs_per_arm": len(seeds), "policy": "frozen: no update, greedy (ties uniform)",
           "evaluation_seeds": [runs.evaluation_seed(j) for j in range(n_evaluation)],
           "arms": {arm: mean_entry(list(gd(arm).values())) for arm in arms}}
    if "baseline" in arms:
        base = gd("baseline")
        out["minus_baseline_paired"] = {}
        for arm in arms:
            if arm == "baseline":
                continue
            own = gd(arm)
            diffs = [own[k] - base[k] for k in sorted(own) if k in base]
            entry = mean_entry(diffs)
            out["minus_baseline_paired"][arm] = {
                "difference": entry["goal_difference"], "ci_low": entry["ci_low"],
                "ci_high": entry["ci_high"], "pairs": entry["games"]}
    return out


def add_arguments(p) -> None:
    p.add_argument("--arms", default=",".join(ARMS),
                   help=f"comma-separated arms among {', '.join(ALL_ARMS)} "
                        f"(default {','.join(ARMS)})")
    p.add_argument("--fixed-policy", default=None, metavar="ATTACKER+DEFENDER",
                   help="the fixed arm's Table 1 actions, e.g. intercept+guard_the_goal")
    p.add_argument("--evaluate-games", type=int, default=0, metavar="N",
                   help="after learning, N games of each run's policy frozen and greedy on "
                        "paired evaluation seeds (default 0: none)")


def parse_arms(args) -> tuple[tuple[str, ...], str | None, int]:
    """``--arms``, ``--fixed-policy`` and ``--evaluate-games``, checked (exit 2)."""
    arms = tuple(a for a in getattr(args, "arms", ",".join(ARMS)).split(",") if a)
    unknown = [a for a in arms if a not in ALL_ARMS]
    if unknown or not arms or len(set(arms)) != len(arms):
        fail(f"--arms: {','.join(arms) or 'nothing'} is not a list of distinct arms among "
             f"{', '.join(ALL_ARMS)}")
    fixed = getattr(args, "fixed_policy", None)
    if ("fixed" in arms) != (fixed is not None):
        fail("--fixed-policy goes with the arm 'fixed' (and it with --fixed-policy)")
    if fixed is not None:
        attacker, _, defender = fixed.partition("+")
        if attacker not in ACTIONS["attacker"] or defender not in ACTIONS["defender"]:
            fail(f"--fixed-policy: {fixed!r} is not ATTACKER+DEFENDER of Table 1 (attacker: "
                 f"{', '.join(ACTIONS['attacker'])}; defender: "
                 f"{', '.join(ACTIONS['defender'])})")
    n = getattr(args, "evaluate_games", 0)
    if n < 0:
        fail("--evaluate-games must be at least 0")
    return arms, fixed, n


def window_for(n_games: int) -> int:
    return max(1, min(10, n_games // 10))


def plot_panels(rows, seeds, arms, out_dir, n_games, panels=PANELS, title_prefix="",
                shade=None) -> list[str]:
    names = []
    w = window_for(n_games)
    x = np.arange(1, n_games + 1)
    for col, fname, ylabel, paper in panels:
        outside = len(arms) > 2 or shade is not None  # no free corner for the legend
        fig, ax = figures.figure(width_in=5.4 if outside else 4.2, height_in=2.8)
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
        if outside:
            ax.legend(frameon=False, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        else:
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
    if "baseline" in arms and len(arms) > 2:  # every other arm against the baseline
        base = np.array([r["ally_goals"] - r["opponent_goals"] for r in rows
                         if r["arm"] == "baseline" and r["game"] >= late], dtype=float)
        out["minus_baseline_goal_difference_second_half"] = {}
        for arm in arms:
            own = np.array([r["ally_goals"] - r["opponent_goals"] for r in rows
                            if r["arm"] == arm and r["game"] >= late], dtype=float)
            if arm != "baseline" and len(own) > 1 and len(base) > 1:
                out["minus_baseline_goal_difference_second_half"][arm] = (
                    stats.difference(own, base).as_dict())
    return out


def second_half_verdict(rows: list[dict], head: dict, sizes: dict, name: str = NAME) -> dict:
    """The pre-registered section 4.2 verdict on :func:`headline`'s second-half goal
    difference, learning minus baseline (``not measured`` without both arms), with the
    games' spread and the smallest difference they detect (``rows``: learning games)."""
    d = head.get("learning_vs_baseline_goal_difference_second_half")
    if d is None:
        return _verdict.verdict_keys(name, None, _verdict.NOT_MEASURED, sizes)
    late = sizes["learning_games_per_run"] // 2
    gd = {arm: [r["ally_goals"] - r["opponent_goals"] for r in rows
                if r["arm"] == arm and r["game"] >= late] for arm in ("learning", "baseline")}
    measured = {"learning_minus_baseline_goal_difference_second_half": d,
                "second_half_from_game": late,
                "spread": _verdict.welch_detectable(gd["learning"], gd["baseline"])}
    return _verdict.verdict_keys(name, measured,
                                 _verdict.difference_verdict(d["low"], d["high"]), sizes)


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
    arms, fixed, n_eval = parse_arms(args)
    config = base_config(args.quick)
    seeds = s["seed_list"]
    if n_eval:
        try:
            check_disjoint_seeds([(k, g) for k in seeds for g in range(s["games"])], n_eval)
        except ValueError as e:
            fail(str(e))
    specs = make_specs(config, s, arms, arm_extra(fixed), n_eval)
    results = run_all(specs, args.out, **run_options(args))
    rows = [r for rr, _, _ in results.values() for r in rr]
    learned = learning_rows(rows)
    figs = plot_panels(learned, seeds, arms, args.out, s["games"])
    head = headline(learned, seeds, arms, s["games"])
    sizes = {"arms": list(arms), "seeds": len(seeds), "learning_games_per_run": s["games"],
             "evaluation_games_per_run": n_eval, "game_seconds": config["game_seconds"],
             "has_learning_and_baseline": "learning" in arms and "baseline" in arms,
             "quick": bool(args.quick)}
    summary = {**head, **second_half_verdict(learned, head, sizes),
               "config": {**config, "games": s["games"], "arms": list(arms),
                          "arm_config": {a: e for a, e in arm_extra(fixed).items()
                                         if a in arms}},
               "seeds": seeds,
               "timing": timing(results, rows, args.out)}
    if n_eval:
        summary["evaluation"] = evaluation_summary(rows, arms, seeds, s["games"], n_eval)
    return rows, summary, figs


if __name__ == "__main__":
    import experiments.sim_human as _self
    from experiments._common import standalone

    standalone(_self)
