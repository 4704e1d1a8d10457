"""The premises of Cases 1 and 2 (section 4.1), checked with the attacker's action forced.

Before the learning runs are judged, each case's premise is measured with nothing learning:
from the case's placement and trial rules (:mod:`irss_mj.tasks.cases`, as ``case1`` and
``case2`` play them), the attacker plays one Table 1 action for the whole trial
(:class:`experiments._match.FixedPolicyTeam`: every decision is that action), and the
trials end on a goal, a dead ball or the 8 s limit. Per action: the ally-goal rate with its
Wilson 95 % interval, and the share of trials the operator scores alone (an ally goal whose
last touch, in the team's goal log, is the operator).

* Case 1 (``case1`` placement, the operator of ``experiments.case1``): the paper's premise
  is that the operator cannot easily score alone and that a received pass scores more.
* Case 2 (``case2`` placement): before the switch, the operator passing (case2's first
  style); after it, the operator shooting by itself (its second style).

Trial i of every action (and phase) is seeded ``game_seed(seed, i)``: the actions are
compared on the same placements' jitter and the same random streams (paired seeds). The
criteria are docs/experiments.md's pre-registration (``experiments._verdict``): Case 1
holds if wait_for_pass forced scores more than each other action (Newcombe interval of the
difference above 0) and the operator scores alone in at most 25 % of the trials; Case 2 if
before the switch wait_for_pass minus blocking is above 0 and after it blocking minus
wait_for_pass is not below 0.

    python -m experiments premise --out outputs/premise [--trials 40] [--quick]
"""

from __future__ import annotations

import numpy as np

from experiments import _verdict, case1, case2
from experiments._common import fail, run_options
from experiments._match import FixedPolicyTeam, restore_teams, teams_state
from irss_mj import figures, stats
from irss_mj.agents import OperatorStyle, make_team
from irss_mj.agents.motion import DriveLimits
from irss_mj.match import play_match
from irss_mj.runs import RunSpec, prepare_env, run_all
from irss_mj.tasks.cases import OUTCOMES

NAME = "premise"
HELP = "Premises of Cases 1 and 2: the ally-goal rate with each attacker action forced"
#: 40 forced trials per action and phase, one seed (docs/experiments.md).
DEFAULTS = {"seeds": 1, "games": 40}
QUICK = {"seeds": 1, "games": 3}
ATTACKER = case1.ATTACKER
#: The defender's action: never chosen (in 2 vs 2 the one autonomous robot is the
#: attacker), fixed only because the team needs one.
DEFENDER = "guard_the_goal"


def conditions() -> list[tuple[str, str, dict]]:
    """(case, phase, the operator's style) of each forced condition: Case 1's operator,
    and Case 2's before and after its style change (``experiments.case2``)."""
    c2 = case2.config_for(case2.DEFAULTS["games"])
    return [("case1", "trial", case1.base_config("case1")["operator"]),
            ("case2", "before_switch", c2["operator"]),
            ("case2", "after_switch", c2["style_schedule"][0][1])]


def config_for(case: str, action: str, operator: dict) -> dict:
    """A forced run's configuration: the case's trial, one attacker action, no learning."""
    c = case1.base_config(case)
    c.update({"operator": dict(operator), "style_schedule": [],
              "forced": {"attacker": action, "defender": DEFENDER}})
    return c


def setup(config: dict, seed: int) -> dict:
    env = case1._env(config)
    limits = DriveLimits.from_geometry(env.physics.robot_geometry)
    forced = config["forced"]
    team = FixedPolicyTeam(limits, forced["attacker"], forced["defender"],
                           operator_style=OperatorStyle(**config["operator"]))
    return {"team": team, "opponent": make_team(config["opponent"], limits)}


def state_arrays(state: dict) -> tuple[dict, dict[str, np.ndarray]]:
    """What a checkpoint keeps: the team's (empty) Q-tables, trials played and log."""
    return teams_state(state, ("team",))


def restore(state: dict, data: dict, arrays: dict[str, np.ndarray]) -> None:
    restore_teams(state, ("team",), data, arrays)


def play(state: dict, config: dict, index: int, seed: int) -> dict:
    """One forced trial: its outcome, who touched the ally goal's ball last, and how many
    attacker actions of each kind the team started (all of them the forced one)."""
    env = case1._env(config)
    prepare_env(env, seed)
    team = state["team"]
    result = play_match(env, team, state["opponent"], seed=seed)
    log = team.game_log[-1]
    ally_goal = env.task.outcome == "ally_goal"
    touches = [g["last_touch"] for g in log["goal_log"] if g["team"] == "ally"]
    row = {"outcome": env.task.outcome, "ally_goal": int(ally_goal),
           "last_touch": touches[-1] if ally_goal and touches else "",
           "operator_alone": int(ally_goal and bool(touches) and touches[-1] == "operator"),
           "duration_s": round(result.sim_seconds, 6)}
    row.update({f"started_{a}": n for a, n in zip(ATTACKER, log["started"]["attacker"],
                                                  strict=True)})
    row["started_defender"] = sum(log["started"]["defender"])
    return row


def make_specs(s: dict) -> list[RunSpec]:
    """One run per (case, phase, forced action, seed), each of ``s["games"]`` trials."""
    return [RunSpec.in_module("experiments.premise", f"{case}_{phase}_{action}_seed{seed}",
                              config_for(case, action, operator), seed, s["games"],
                              {"case": case, "phase": phase, "action": action,
                               "seed": seed})
            for case, phase, operator in conditions() for action in ATTACKER
            for seed in s["seed_list"]]


# ---- the summary -------------------------------------------------------------------------
def counts(rows: list[dict], case: str, phase: str) -> dict[str, dict[str, int]]:
    """Per forced action: trials, ally goals and goals the operator scored alone."""
    out = {}
    for a in ATTACKER:
        sel = [r for r in rows if r["case"] == case and r["phase"] == phase
               and r["action"] == a]
        out[a] = {"trials": len(sel), "ally_goals": sum(r["ally_goal"] for r in sel),
                  "operator_alone": sum(r["operator_alone"] for r in sel),
                  "outcomes": {o: sum(r["outcome"] == o for r in sel)
                               for o in OUTCOMES}}
    return out


def rates(c: dict[str, dict]) -> dict:
    """Per action: the goal rate and the operator-alone share with Wilson intervals."""
    return {a: {"ally_goal_rate": stats.wilson(n["ally_goals"], n["trials"]).as_dict(),
                "operator_alone": stats.wilson(n["operator_alone"], n["trials"]).as_dict(),
                "outcomes": n["outcomes"]} for a, n in c.items()}


def difference(c: dict[str, dict], a: str, b: str) -> dict:
    """Goal rate with ``a`` forced minus with ``b`` forced, Newcombe 95 % interval, and the
    smallest difference these trial counts detect at their pooled rate."""
    counts = (c[a]["ally_goals"], c[a]["trials"], c[b]["ally_goals"], c[b]["trials"])
    return {**stats.newcombe_difference(*counts).as_dict(),
            "detectable_effect": _verdict.detectable_difference(*counts)}


def pooled_alone(c: dict[str, dict]) -> dict:
    return stats.wilson(sum(n["operator_alone"] for n in c.values()),
                        sum(n["trials"] for n in c.values())).as_dict()


def case1_measured(rows: list[dict]) -> tuple[dict, str]:
    c = counts(rows, "case1", "trial")
    wait_minus = {b: difference(c, "wait_for_pass", b) for b in ATTACKER
                  if b != "wait_for_pass"}
    alone = pooled_alone(c)
    measured = {"per_action": rates(c), "wait_for_pass_minus": wait_minus,
                "operator_alone_all_trials": alone,
                "operator_alone_max": _verdict.OPERATOR_ALONE_MAX}
    return measured, _verdict.case1_premise_verdict(wait_minus, alone["rate"])


def case2_measured(rows: list[dict]) -> tuple[dict, str]:
    before, after = counts(rows, "case2", "before_switch"), counts(rows, "case2",
                                                                   "after_switch")
    d_before = difference(before, "wait_for_pass", "blocking")
    d_after = difference(after, "blocking", "wait_for_pass")
    measured = {"before_switch": {"per_action": rates(before),
                                  "wait_for_pass_minus_blocking": d_before,
                                  "operator_alone_all_trials": pooled_alone(before)},
                "after_switch": {"per_action": rates(after),
                                 "blocking_minus_wait_for_pass": d_after,
                                 "operator_alone_all_trials": pooled_alone(after)}}
    return measured, _verdict.case2_premise_verdict(d_before, d_after)


def plot(measured: dict, verdicts: dict, path) -> None:
    """Goal rate per forced action with its Wilson interval; the operator-alone part of it
    hatched; one panel per case and phase."""
    panels = (("Case 1", measured["case1"], verdicts["case1"]),
              ("Case 2, before the switch", measured["case2"]["before_switch"],
               verdicts["case2"]),
              ("Case 2, after the switch", measured["case2"]["after_switch"],
               verdicts["case2"]))
    fig, axes = figures.figure(ncols=3, width_in=2.6, height_in=3.0, sharey=True)
    axes = axes.ravel()
    x = np.arange(len(ATTACKER))
    for ax, (title, m, verdict) in zip(axes, panels, strict=True):
        per = m["per_action"]
        rate = np.array([per[a]["ally_goal_rate"]["rate"] for a in ATTACKER])
        low = np.array([per[a]["ally_goal_rate"]["low"] for a in ATTACKER])
        high = np.array([per[a]["ally_goal_rate"]["high"] for a in ATTACKER])
        alone = np.array([per[a]["operator_alone"]["rate"] for a in ATTACKER])
        colors = [figures.COLORS[a] for a in ATTACKER]
        ax.bar(x, rate, color=colors, alpha=0.85, width=0.6)
        ax.bar(x, alone, color="none", edgecolor="k", hatch="///", lw=0, width=0.6,
               label="operator scored alone")
        ax.errorbar(x, rate, yerr=[rate - low, high - rate], fmt="none", ecolor="k",
                    capsize=4, lw=1)
        n = per[ATTACKER[0]]["ally_goal_rate"]["trials"]
        ax.set_xticks(x, [a.replace("_", "\n") for a in ATTACKER])
        case = title.split(",")[0]  # the verdict is the case's, not the phase's
        ax.set_title(f"{title}\n{n} trials per action\n{case}'s premise {verdict}",
                     fontsize=8)
        ax.set_ylim(0, 1.02)
    axes[0].set_ylabel("ally-goal rate, 95 % Wilson interval", fontsize=8)
    fig.legend(*axes[0].get_legend_handles_labels(), frameon=False, loc="lower right",
               fontsize=8)
    fig.supxlabel("the attacker's Table 1 action, forced for the whole trial", fontsize=8)
    figures.save(fig, path)


def add_arguments(p) -> None:
    p.add_argument("--trials", type=int, default=None,
                   help=f"forced trials per action and phase (default {DEFAULTS['games']}; "
                        f"--games is the same)")


def run(args, s: dict):
    trials = getattr(args, "trials", None)
    if trials is not None:
        if trials < 1:
            fail("--trials must be at least 1")
        s = {**s, "games": trials}
    results = run_all(make_specs(s), args.out, **run_options(args))
    rows = [r for rr, _, _ in results.values() for r in rr]
    m1, v1 = case1_measured(rows)
    m2, v2 = case2_measured(rows)
    measured, verdicts = {"case1": m1, "case2": m2}, {"case1": v1, "case2": v2}
    plot(measured, verdicts, args.out / "premise_goal_rates.png")
    sizes = {"seeds": len(s["seed_list"]), "trials_per_seed": s["games"],
             "trials_per_action_and_phase": s["games"] * len(s["seed_list"]),
             "actions": list(ATTACKER), "quick": bool(args.quick)}
    summary = {**_verdict.verdict_keys(NAME, measured, verdicts, sizes),
               "config": {"conditions": [{"case": c, "phase": p, "operator": o}
                                         for c, p, o in conditions()],
                          **{k: v for k, v in case1.base_config().items()
                             if k in ("sensing", "trial_seconds", "opponent")},
                          "defender_action": DEFENDER, "paired_trial_seeds": True},
               "seeds": s["seed_list"],
               "timing": {"wall_seconds_games": sum(w for _, _, w in results.values())}}
    return rows, summary, ["premise_goal_rates.png"]


if __name__ == "__main__":
    import experiments.premise as _self
    from experiments._common import standalone

    standalone(_self)
