"""The headroom control: how much the choice of Table 1 actions can matter.

The paper's team (operator + attacker + defender, its rule trees) plays with each of the 9
fixed attacker x defender policies (always the same Table 1 action per role) and with the
uniform choice (the baseline team), on the same (paired) seeds against one opponent. The
spread of their goal differences bounds what a learner choosing among these actions can
show; ``best_fixed`` is the best fixed policy. docs/agents.md fixes the settings.

    python -m experiments headroom --out DIR [--games N] [--seeds K]
                                   [--opponent NAME] [--seconds S] [--quick]

summary.json: ``policies`` ({name: {goal_difference, ci_low, ci_high, games}}, ``uniform``
among them; the mean per game and its 95 % t interval) and ``best_fixed``.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy import stats as st

from irss_mj import tasks
from irss_mj.agents import ACTIONS, OPPONENT_NAMES, CooperativeTeam, make_team
from irss_mj.agents.motion import DriveLimits
from irss_mj.match import play_match
from irss_mj.runs import prepare_env

NAME = "headroom"
HELP = "headroom control: the 9 fixed Table 1 policies and the uniform choice, paired seeds"
DEFAULTS = {"seeds": 1, "games": 100}
QUICK = {"seeds": 1, "games": 1}
GAME_SECONDS = 120.0  #: full games, as the learning studies play
QUICK_SECONDS = 4.0
SENSING = "ideal"  #: as the learning studies (case1, sim-human) play


class FixedPolicyTeam(CooperativeTeam):
    """The paper's team, but each role always chooses the same Table 1 action (no
    learning: the Q-tables stay empty)."""

    def __init__(self, limits: DriveLimits | None = None, attacker: str = "intercept",
                 defender: str = "guard_the_goal", **kwargs) -> None:
        super().__init__(limits, learning=False, **kwargs)
        self.fixed = {"attacker": ACTIONS["attacker"].index(attacker),
                      "defender": ACTIONS["defender"].index(defender)}

    def _select(self, role: str, state: int) -> int:
        return self.fixed[role]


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


def interval(values: list[float], level: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high): the mean and its t interval (the mean itself for one game)."""
    x = np.asarray(values, dtype=float)
    mean = float(x.mean())
    if len(x) < 2:
        return mean, mean, mean
    half = float(st.t.ppf(0.5 + level / 2, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))
    return mean, mean - half, mean + half


def run(args, s: dict):
    from experiments._common import fail

    opponent = getattr(args, "opponent", "opponent_balanced")
    if opponent not in OPPONENT_NAMES:
        fail(f"--opponent: unknown team {opponent!r}; known: {', '.join(OPPONENT_NAMES)}")
    seconds = getattr(args, "seconds", None)
    seconds = seconds if seconds is not None else (QUICK_SECONDS if args.quick else GAME_SECONDS)
    if not seconds > 0:
        fail("--seconds must be positive")
    seeds = [1000 * k + g for k in s["seed_list"] for g in range(s["games"])]  # paired
    env = tasks.load("match", random=0, game_seconds=seconds, sensing=SENSING)
    limits = DriveLimits.from_geometry(env.physics.robot_geometry)
    rows = []
    for name, attacker, defender in policies():
        team = (make_team("baseline", limits) if attacker is None
                else FixedPolicyTeam(limits, attacker, defender))
        for seed in seeds:
            prepare_env(env, seed)
            result = play_match(env, team, make_team(opponent, limits), seed=seed)
            log = team.game_log[-1]
            goals = log["goal_log"]
            rows.append({"policy": name, "seed": seed, "ally_goals": result.score["ally"],
                         "opponent_goals": result.score["opponent"],
                         "goal_difference": result.score["ally"] - result.score["opponent"],
                         "autonomous_ally_goals": sum(
                             g["team"] == "ally" and g["last_touch"] in ("attacker", "defender")
                             for g in goals),
                         "evaluations": sum(c["evaluations"] for c in log["learning"].values()),
                         "dropped": sum(c["dropped"] for c in log["learning"].values())})
    table = {}
    for name, _, _ in policies():
        diffs = [r["goal_difference"] for r in rows if r["policy"] == name]
        mean, low, high = interval(diffs)
        table[name] = {"goal_difference": mean, "ci_low": low, "ci_high": high,
                       "games": len(diffs)}
    fixed = [n for n, a, _ in policies() if a is not None]
    best = max(fixed, key=lambda n: table[n]["goal_difference"])
    ally = sum(r["ally_goals"] for r in rows)
    summary = {"policies": table, "best_fixed": best, "opponent": opponent,
               "game_seconds": seconds, "sensing": SENSING, "seeds": seeds,
               "autonomous_share_of_ally_goals": (
                   sum(r["autonomous_ally_goals"] for r in rows) / ally if ally else None),
               "dropped": sum(r["dropped"] for r in rows)}
    return rows, summary, []


if __name__ == "__main__":
    import experiments.headroom as _self
    from experiments._common import standalone

    standalone(_self)
