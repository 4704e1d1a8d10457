"""Case 1 (paper section 4.1, Fig. 6): the operator cannot shoot past the blocking opponent.

2 vs 2 from the ``case1`` placement (:mod:`irss_mj.tasks.cases`): the simulated operator
has the ball, an opponent near the goal blocks its shot. Each trial ends on a goal, a dead
ball or the 8 s limit; the attacker's Q-table carries over from trial to trial. Plotted:
the attacker's Q-values of its three actions in the initial state after every trial (mean
over seeds, 95% band). The paper expects ``wait_for_pass`` to rise above the others.

    python -m experiments case1 --out outputs/case1 [--seeds 5] [--games 60]
"""

from __future__ import annotations

import numpy as np

from experiments import _verdict
from experiments._common import run_options
from experiments._match import restore_teams, teams_state
from irss_mj import figures, stats
from irss_mj.agents import ACTIONS, LearningConfig, OperatorStyle, StateConfig, make_team
from irss_mj.agents.motion import DriveLimits
from irss_mj.agents.state import attacker_levels, encode
from irss_mj.match import play_match
from irss_mj.runs import RunSpec, by_run, environment, prepare_env, run_all
from irss_mj.tasks import cases

NAME = "case1"
HELP = "Case 1 (Fig. 6): the attacker learns to wait for the operator's pass"
DEFAULTS = {"seeds": 5, "games": 60}
QUICK = {"seeds": 1, "games": 6}
ATTACKER = ACTIONS["attacker"]


def base_config(task: str = "case1") -> dict:
    return {"task": task, "sensing": "ideal", "trial_seconds": 8.0,
            "opponent": "opponent_balanced",
            "operator": {"pass_bias": 0.0}, "style_schedule": [],
            "learning": {}}


def _env(config: dict):
    return environment(config["task"], sensing=config["sensing"],
                       trial_seconds=config["trial_seconds"])


def initial_state(env, state_config: StateConfig) -> int:
    """The attacker's Table 2 state in the nominal placement (operator = ally0)."""
    p = env.task.placement
    own, other = np.array(p.ally), np.array(p.opponent)
    ball = np.array(p.ball)
    marker = other[np.argmin(np.hypot(*(other[:, :2] - own[0, :2]).T)), :2]
    levels = attacker_levels(own[1], own[0], marker, ball, np.zeros(2), other[:, :2],
                             state_config, env.physics.field)
    return encode("attacker", levels)


def setup(config: dict, seed: int) -> dict:
    env = _env(config)
    limits = DriveLimits.from_geometry(env.physics.robot_geometry)
    schedule = [(int(k), OperatorStyle(**s)) for k, s in config["style_schedule"]]
    team = make_team("learning", limits, operator_style=OperatorStyle(**config["operator"]),
                     style_schedule=schedule,
                     learning_config=LearningConfig(**config["learning"]))
    return {"team": team, "opponent": make_team(config["opponent"], limits),
            "state": initial_state(env, team.state_config)}


def state_arrays(state: dict) -> tuple[dict, dict[str, np.ndarray]]:
    """What a checkpoint keeps of a trial state: the learning team's (its Q-tables, trials
    played, log); the opponent and the initial state are rebuilt by :func:`setup`."""
    return teams_state(state, ("team",))


def restore(state: dict, data: dict, arrays: dict[str, np.ndarray]) -> None:
    """Put a checkpoint's :func:`state_arrays` back into a state fresh from :func:`setup`."""
    restore_teams(state, ("team",), data, arrays)


def play(state: dict, config: dict, index: int, seed: int) -> dict:
    env = _env(config)
    prepare_env(env, seed)
    team = state["team"]
    result = play_match(env, team, state["opponent"], seed=seed)
    table = team.tables["attacker"]
    q = table.values(state["state"])
    p = table.probabilities(state["state"])
    row = {"outcome": env.task.outcome, "ally_goals": result.score["ally"],
           "opponent_goals": result.score["opponent"],
           "duration_s": round(result.sim_seconds, 6),
           "operator_pass_bias": team.operator.style.pass_bias}
    row.update({f"q_{a}": float(v) for a, v in zip(ATTACKER, q, strict=True)})
    row.update({f"p_{a}": float(v) for a, v in zip(ATTACKER, p, strict=True)})
    row["preferred"] = ATTACKER[int(np.argmax(q))] if np.ptp(q) > 0 else "none"
    return row


def specs(config: dict, s: dict, mod: str = "experiments.case1") -> list[RunSpec]:
    return [RunSpec.in_module(mod, f"seed{seed}", config, seed, s["games"], {"seed": seed})
            for seed in s["seed_list"]]


def q_curves(rows: list[dict], seeds: list[int]) -> dict[str, tuple]:
    """Per action: (mean, low, high) over seeds of Q in the initial state after each trial."""
    return {a: stats.mean_band(by_run(rows, f"q_{a}", seeds)) for a in ATTACKER}


def preferred(curves: dict, trial: int) -> str:
    """The action of the largest seed-mean Q after ``trial`` (``none``: all equal)."""
    return _verdict.preferred_action({a: float(curves[a][0][trial]) for a in ATTACKER})


def preference_at(rows: list[dict], seeds: list[int], trial: int, expected: str) -> dict:
    """:func:`experiments._verdict.preference` of the Q-values after ``trial``, per seed."""
    return _verdict.preference({a: by_run(rows, f"q_{a}", seeds)[:, trial]
                                for a in ATTACKER}, expected)


def plot_q(curves: dict, path, title: str, switch: int | None = None) -> None:
    fig, ax = figures.figure(width_in=4.2, height_in=3.3)
    n = len(next(iter(curves.values()))[0])
    x = np.arange(1, n + 1)
    for a in ATTACKER:
        figures.band(ax, x, *curves[a], label=a.replace("_", " "), color=figures.COLORS[a])
    if switch is not None:
        ax.axvline(switch + 0.5, color="k", lw=0.8, ls="--", label="operator changes style")
    ax.set_xlabel("trial")
    ax.set_ylabel("attacker Q in the initial state")
    ax.set_title(title)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, frameon=False)
    figures.save(fig, path)


def outcome_counts(rows: list[dict]) -> dict[str, int]:
    return {o: sum(r["outcome"] == o for r in rows) for o in cases.OUTCOMES}


def run(args, s: dict):
    config = base_config()
    results = run_all(specs(config, s), args.out, **run_options(args))
    rows = [r for rr, _, _ in results.values() for r in rr]
    seeds = s["seed_list"]
    curves = q_curves(rows, seeds)
    plot_q(curves, args.out / "fig6_case1_q.png",
           f"Case 1 (Fig. 6): mean of {len(seeds)} seeds, 95% band")
    final = {a: float(curves[a][0][-1]) for a in ATTACKER}
    at_end = preference_at(rows, seeds, -1, _verdict.CASE1_EXPECTED)
    sizes = {"seeds": len(seeds), "trials_per_seed": s["games"], "quick": bool(args.quick)}
    summary = {
        "final_preferred_action": preferred(curves, -1),
        **_verdict.verdict_keys(NAME, {"final": at_end}, _verdict.case1_verdict(at_end),
                                sizes),
        "final_q_mean": final,
        "final_preferred_by_seed": {str(k): rr[-1]["preferred"]
                                    for k, (rr, _, _) in zip(seeds, results.values(),
                                                             strict=True)},
        "outcomes": outcome_counts(rows),
        "ally_goal_rate": float(np.mean([r["outcome"] == "ally_goal" for r in rows])),
        "config": {**config, "trials": s["games"]}, "seeds": seeds,
        "timing": {"wall_seconds_games": sum(w for _, _, w in results.values())},
    }
    return rows, summary, ["fig6_case1_q.png"]


if __name__ == "__main__":
    import experiments.case1 as _self
    from experiments._common import standalone

    standalone(_self)
