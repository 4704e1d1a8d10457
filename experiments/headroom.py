"""The headroom control: how much the choice of Table 1 actions can matter.

The paper's team (operator + attacker + defender, its rule trees) plays with each of the 9
fixed attacker x defender policies (always the same Table 1 action per role,
:class:`experiments._match.FixedPolicyTeam`) and with the uniform choice (the baseline
team), on the same (paired) seeds against one opponent: game ``g`` of seed ``k`` is seeded
:func:`irss_mj.runs.game_seed` (k, g) for every policy. The spread of their goal
differences bounds what a learner choosing among these actions can show; ``best_fixed`` is
the best fixed policy. Each (policy, seed) is one checkpointed run of
:mod:`irss_mj.runs` (``--resume`` continues after the last finished game).

    python -m experiments headroom --out DIR [--games N] [--seeds K]
                                   [--opponent NAME] [--seconds S] [--quick]

summary.json: ``policies`` ({name: {goal_difference, ci_low, ci_high, games}}, ``uniform``
among them; the mean per game and its 95 % t interval), ``minus_uniform`` (each fixed
policy minus the uniform choice in the same games, paired, with its t interval) and
``best_fixed``, with the opponent, game length, sensing, seeds and games per seed actually
run; ``headroom.png`` plots the policies with their intervals.
"""

from __future__ import annotations

import itertools

from experiments import _match
from experiments._common import fail, mean_entry, run_options
from experiments._match import FixedPolicyTeam  # noqa: F401 (the policies' team)
from experiments._verdict import beyond_paper
from irss_mj import figures, runs
from irss_mj.agents import ACTIONS, OPPONENT_NAMES
from irss_mj.runs import RunSpec, run_all

NAME = "headroom"
HELP = "headroom control: the 9 fixed Table 1 policies and the uniform choice, paired seeds"
DEFAULTS = {"seeds": 1, "games": 100}
QUICK = {"seeds": 1, "games": 1}
GAME_SECONDS = 120.0  #: full games, as the learning studies play
QUICK_SECONDS = 4.0
SENSING = "ideal"  #: as the learning studies (case1, sim-human) play
MODULE = "experiments.headroom"


def policies() -> list[tuple[str, str | None, str | None]]:
    """(name, attacker action, defender action); ``uniform`` last (None, None)."""
    out = [(f"{a}+{d}", a, d) for a, d in itertools.product(ACTIONS["attacker"],
                                                           ACTIONS["defender"])]
    return out + [("uniform", None, None)]


def add_arguments(p) -> None:
    p.add_argument("--opponent", default="opponent_balanced",
                   help="opponent team (default opponent_balanced)")
    p.add_argument("--seconds", type=float, default=None,
                   help=f"game length (default {GAME_SECONDS:.0f} s; --quick {QUICK_SECONDS} s)")


def config_for(attacker: str | None, defender: str | None, opponent: str,
               seconds: float) -> dict:
    """The :mod:`experiments._match` configuration of one policy's games."""
    config = {"sensing": SENSING, "game_seconds": seconds, "opponent": opponent,
              "operator": {}, "learning": {}, "ally": "baseline"}
    if attacker is not None:
        config.update(ally="fixed", fixed_policy={"attacker": attacker, "defender": defender})
    return config


def make_specs(opponent: str, seconds: float, s: dict) -> list[RunSpec]:
    return [RunSpec.in_module(MODULE, f"{name}_seed{seed}",
                              config_for(a, d, opponent, seconds), seed, s["games"],
                              {"policy": name, "seed": seed})
            for name, a, d in policies() for seed in s["seed_list"]]


# ---- the RunSpec functions: the 3 vs 3 game of experiments/_match.py, plus goal sources --
setup = _match.setup
state_arrays = _match.state_arrays
restore = _match.restore


def play(state: dict, config: dict, index: int, seed: int) -> dict:
    """:func:`experiments._match.play`, plus the game's goal difference, the ally goals last
    touched by an autonomous robot and the eq. (1) evaluations and drops (all 0 updates:
    nothing learns here, but the counts say whether credit would be lost)."""
    row = _match.play(state, config, index, seed)
    log = state["ally"].game_log[-1]
    row["goal_difference"] = row["ally_goals"] - row["opponent_goals"]
    row["autonomous_ally_goals"] = sum(
        g["team"] == "ally" and g["last_touch"] in ("attacker", "defender")
        for g in log["goal_log"])
    row["evaluations"] = sum(c["evaluations"] for c in log["learning"].values())
    row["dropped"] = sum(c["dropped"] for c in log["learning"].values())
    return row


def summarise(rows: list[dict]) -> dict:
    table = {name: mean_entry([r["goal_difference"] for r in rows if r["policy"] == name])
             for name, _, _ in policies()}
    fixed = [n for n, a, _ in policies() if a is not None]
    best = max(fixed, key=lambda n: table[n]["goal_difference"])  # a tie: the first listed
    ally = sum(r["ally_goals"] for r in rows)
    return {"policies": table, "best_fixed": best,
            "minus_uniform": minus_uniform(rows),
            "autonomous_share_of_ally_goals": (
                sum(r["autonomous_ally_goals"] for r in rows) / ally if ally else None),
            "dropped": sum(r["dropped"] for r in rows)}


def minus_uniform(rows: list[dict]) -> dict:
    """Per fixed policy: its goal difference minus the uniform choice's in the same game
    (paired by seed and game index), ``{difference, ci_low, ci_high, games}`` (t interval
    of the per-game differences)."""
    uniform = {(r["seed"], r["game"]): r["goal_difference"] for r in rows
               if r["policy"] == "uniform"}
    out = {}
    for name, a, _ in policies():
        if a is None:
            continue
        d = [r["goal_difference"] - uniform[(r["seed"], r["game"])] for r in rows
             if r["policy"] == name and (r["seed"], r["game"]) in uniform]
        if d:
            e = mean_entry(d)
            out[name] = {"difference": e["goal_difference"], "ci_low": e["ci_low"],
                         "ci_high": e["ci_high"], "games": e["games"]}
    return out


def plot(summary: dict, path) -> None:
    """Each policy's goal difference per game with its 95 % interval, best first, the
    uniform choice marked."""
    table = summary["policies"]
    names = sorted(table, key=lambda n: table[n]["goal_difference"])
    fig, ax = figures.figure(width_in=4.6, height_in=3.4)
    for i, n in enumerate(names):
        e = table[n]
        color = figures.COLORS["baseline"] if n == "uniform" else figures.COLORS["learning"]
        ax.errorbar(e["goal_difference"], i, xerr=[[e["goal_difference"] - e["ci_low"]],
                                                    [e["ci_high"] - e["goal_difference"]]],
                    fmt="o", color=color, capsize=3, ms=4)
    ax.set_yticks(range(len(names)), [n.replace("+", " + ").replace("_", " ") for n in names],
                  fontsize=7)
    ax.axvline(table["uniform"]["goal_difference"], color=figures.COLORS["baseline"], lw=0.8,
               ls="--")
    games = table[names[0]]["games"]
    ax.set_xlabel("goal difference per game, 95 % interval")
    ax.set_ylabel("attacker + defender policy")
    ax.set_title(f"Headroom against {summary['opponent']}\n{games} paired games per policy",
                 loc="right")
    figures.save(fig, path)


def run(args, s: dict):
    opponent = getattr(args, "opponent", "opponent_balanced")
    if opponent not in OPPONENT_NAMES:
        fail(f"--opponent: unknown team {opponent!r}; known: {', '.join(OPPONENT_NAMES)}")
    seconds = getattr(args, "seconds", None)
    seconds = seconds if seconds is not None else (QUICK_SECONDS if args.quick else GAME_SECONDS)
    if not seconds > 0:
        fail("--seconds must be positive")
    results = run_all(make_specs(opponent, seconds, s), args.out, **run_options(args))
    rows = [r for rr, _, _ in results.values() for r in rr]
    head = summarise(rows)
    sizes = {"policies": len(head["policies"]), "seeds": len(s["seed_list"]),
             "games_per_seed": s["games"], "game_seconds": seconds, "quick": bool(args.quick)}
    summary = {**head, **beyond_paper(sizes, {"policies": head["policies"],
                                              "best_fixed": head["best_fixed"]}),
               "opponent": opponent, "game_seconds": seconds,
               "sensing": SENSING, "seeds": s["seed_list"], "games_per_seed": s["games"],
               "timing": runs.timing(args.out, list(results))}
    plot(summary, args.out / "headroom.png")
    return rows, summary, ["headroom.png"]


if __name__ == "__main__":
    import experiments.headroom as _self
    from experiments._common import standalone

    standalone(_self)
