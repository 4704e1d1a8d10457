"""Case 2 (paper section 4.1, Fig. 7): the operator passes for 15 trials, then shoots itself.

2 vs 2 from the ``case2`` placement (:mod:`irss_mj.tasks.cases`): a narrower angle to the
goal and an open shooting line. The simulated operator passes on every possession
(``pass_bias=1``) for the first ``switch`` trials, then plays alone (``pass_bias=0``: it
shoots when its path is clear), through the team's ``style_schedule``. The paper expects
the attacker's preference to move from ``wait_for_pass`` to ``blocking``.

    python -m experiments case2 --out outputs/case2 [--seeds 5] [--games 45]
"""

from __future__ import annotations

from experiments import _verdict, case1
from experiments._common import run_options
from irss_mj.runs import run_all

NAME = "case2"
HELP = "Case 2 (Fig. 7): the attacker follows the operator's change from passing to shooting"
DEFAULTS = {"seeds": 5, "games": 45}
QUICK = {"seeds": 1, "games": 6}
SWITCH = 15  #: trials before the operator changes style (paper: fifteen)
ATTACKER = case1.ATTACKER


def config_for(games: int) -> dict:
    switch = SWITCH if games > SWITCH else max(games // 2, 1)  # --quick: switch halfway
    c = case1.base_config("case2")
    c["operator"] = {"pass_bias": 1.0}
    c["style_schedule"] = [[switch, {"pass_bias": 0.0}]]
    c["switch_after_trials"] = switch
    return c


# The trial itself is Case 1's, on the case2 task.
setup, play = case1.setup, case1.play
state_arrays, restore = case1.state_arrays, case1.restore


def trials_to_settle(preferred: list[str], start: int, target: str) -> int | None:
    """Trials after ``start`` until ``preferred`` equals ``target`` and stays so."""
    for k in range(start, len(preferred)):
        if all(p == target for p in preferred[k:]):
            return k - start + 1
    return None


def run(args, s: dict):
    config = config_for(s["games"])
    switch = config["switch_after_trials"]
    specs = case1.specs(config, s, "experiments.case2")
    results = run_all(specs, args.out, **run_options(args))
    rows = [r for rr, _, _ in results.values() for r in rr]
    seeds = s["seed_list"]
    curves = case1.q_curves(rows, seeds)
    case1.plot_q(curves, args.out / "fig7_case2_q.png",
                 f"Case 2 (Fig. 7): mean of {len(seeds)} seeds, 95% band",
                 switch=switch)
    pref = [case1.preferred(curves, k) for k in range(s["games"])]
    before, end = pref[switch - 1], pref[-1]
    by_seed = {}
    for seed, (rr, _, _) in zip(seeds, results.values(), strict=True):
        p = [r["preferred"] for r in rr]
        by_seed[str(seed)] = {"before_switch": p[switch - 1], "at_end": p[-1],
                              "trials_to_blocking": trials_to_settle(p, switch, "blocking")}
    expected = _verdict.CASE2_EXPECTED
    measured = {"before_switch": case1.preference_at(rows, seeds, switch - 1,
                                                     expected["before_switch"]),
                "at_end": case1.preference_at(rows, seeds, -1, expected["at_end"])}
    sizes = {"seeds": len(seeds), "trials_per_seed": s["games"],
             "switch_after_trials": switch, "quick": bool(args.quick)}
    summary = {
        "preferred_before_switch": before, "preferred_at_end": end,
        **_verdict.verdict_keys(NAME, measured, _verdict.case2_verdict(
            measured["before_switch"], measured["at_end"]), sizes),
        "switch_after_trials": switch,
        "trials_to_switch": trials_to_settle(pref, switch, end) if end != before else None,
        "trials_to_blocking": trials_to_settle(pref, switch, "blocking"),
        "q_mean_before_switch": {a: float(curves[a][0][switch - 1]) for a in ATTACKER},
        "q_mean_at_end": {a: float(curves[a][0][-1]) for a in ATTACKER},
        "by_seed": by_seed,
        "outcomes_before_switch": case1.outcome_counts([r for r in rows if r["game"] < switch]),
        "outcomes_after_switch": case1.outcome_counts([r for r in rows if r["game"] >= switch]),
        "config": {**config, "trials": s["games"]}, "seeds": seeds,
        "timing": {"wall_seconds_games": sum(w for _, _, w in results.values())},
    }
    return rows, summary, ["fig7_case2_q.png"]


if __name__ == "__main__":
    import experiments.case2 as _self
    from experiments._common import standalone

    standalone(_self)
