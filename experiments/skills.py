"""The skills study: does a pass reach a moving teammate, and does a received pass go in?

Randomised 2 vs 2 placements (docs/agents.md, "The skills study", fixes them and the
success conditions); ideal sensing; the opponents stand still deep in the ally half.

* ``pass_completion``: the simulated operator passes (lead pass) to a teammate 0.3-0.6 m
  away driving straight at up to 0.5 m/s; success when the ball is within the possession
  radius of the teammate within 1.5 s.
* ``one_timer_goal_rate``: the learning team's operator passes to its attacker, at most
  0.5 m from the attacked goal; success when the attacker scores within 3 s (the goal's
  last touch is the attacker's). ``ally_goal_rate`` counts any ally goal.

Each rate comes with its trial count and a 95 % Wilson interval in summary.json.

    python -m experiments skills --out outputs/skills [--trials N] [--quick]
"""

from __future__ import annotations

import math

import numpy as np

from experiments._verdict import beyond_paper
from irss_mj import stats, tasks
from irss_mj.agents import CooperativeTeam, OperatorStyle, SimulatedOperator, team_view
from irss_mj.agents.motion import DriveLimits
from irss_mj.agents.skills import SkillConfig

NAME = "skills"
HELP = "skills study: pass completion to a moving teammate and one-timer goals"
DEFAULTS = {"seeds": 1, "games": 100}
QUICK = {"seeds": 1, "games": 8}
TARGETS = {"pass_completion": 0.8, "one_timer_goal_rate": 0.6}

OPPONENTS = ((-0.6, 0.5, 0.0), (-0.6, -0.5, 0.0))  # standing still, out of the way
BALL_AHEAD_M = 0.06  # the ball in front of the passer's robot
INNER_MARGIN_M = 0.10  # placements stay this far off the walls
PASS_WINDOW_S = 1.5
ONE_TIMER_WINDOW_S = 3.0


def add_arguments(p) -> None:
    p.add_argument("--trials", type=int, default=None,
                   help=f"trials per skill (default {DEFAULTS['games']}; --games is the same)")


def wilson(successes: int, n: int) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion (:func:`irss_mj.stats.wilson`; no
    trials: the whole of [0, 1])."""
    if n == 0:
        return 0.0, 1.0
    ci = stats.wilson(successes, n)
    return ci.low, ci.high


def _inside(xy, field) -> bool:
    return (abs(xy[0]) <= field.half_length - INNER_MARGIN_M
            and abs(xy[1]) <= field.half_width - INNER_MARGIN_M)


def _place(env, ally, ball) -> None:
    p = env.physics
    p.set_robot_poses(np.array([*ally, *OPPONENTS], dtype=float))
    p.set_ball(np.asarray(ball, dtype=float))
    p.forward()


def _unit(a: float) -> np.ndarray:
    return np.array([math.cos(a), math.sin(a)])


def pass_trial(env, rng: np.random.Generator) -> dict:
    field = env.physics.field
    while True:
        passer = rng.uniform([-0.35, -0.4], [0.45, 0.4])
        direction = rng.uniform(-math.pi, math.pi)
        distance = rng.uniform(0.3, 0.6)
        mate = passer + distance * _unit(direction)
        heading = rng.uniform(-math.pi, math.pi)
        speed = rng.uniform(0.0, 0.5)
        end = mate + speed * PASS_WINDOW_S * _unit(heading)
        if _inside(passer, field) and _inside(mate, field) and _inside(end, field):
            break
    env.reset()
    _place(env, [(*passer, direction), (*mate, heading)],
           passer + BALL_AHEAD_M * _unit(direction))
    limits = DriveLimits.from_geometry(env.physics.robot_geometry)
    skills = SkillConfig(shoot_speed=limits.max_wheel_speed, clear_speed=limits.max_wheel_speed)
    operator = SimulatedOperator(OperatorStyle(pass_bias=1.0), limits, skills, field)
    operator.reset(rng)
    ts = env.step(np.zeros((4, 2)))
    success, steps = False, int(round(PASS_WINDOW_S * 60))
    p = env.physics
    for _ in range(steps):
        view = team_view(ts.observation, "ally", 2)
        bx, by = view.ball_position
        operator.select([math.hypot(x - bx, y - by) for x, y, _ in view.own_pose.tolist()])
        command = np.zeros((4, 2))
        if operator.robot == 0:
            command[0] = operator.act(view.own_pose, view.other_pose, view.ball_position,
                                      view.own_velocity)
        command[1] = speed
        ts = env.step(command)
        if np.linalg.norm(p.ball_position() - p.robot_pose()[1, :2]) < env.task.possession_radius_m:
            success = True
            break
    return {"skill": "pass_completion", "success": int(success), "distance_m": distance,
            "mate_speed": speed}


def one_timer_trial(env, rng: np.random.Generator, seed: int) -> dict:
    field = env.physics.field
    hl = field.half_length
    while True:
        r, bearing = rng.uniform(0.25, 0.5), math.radians(rng.uniform(-60, 60))
        attacker = np.array([hl - r * math.cos(bearing), r * math.sin(bearing)])
        d, turn = rng.uniform(0.3, 0.6), math.radians(rng.uniform(-60, 60))
        operator = attacker + d * _unit(math.pi + turn)
        if _inside(attacker, field) and _inside(operator, field):
            break
    to_attacker = math.atan2(*(attacker - operator)[::-1])
    env.reset()
    _place(env, [(*operator, to_attacker), (*attacker, rng.uniform(-math.pi, math.pi))],
           operator + BALL_AHEAD_M * _unit(to_attacker))
    limits = DriveLimits.from_geometry(env.physics.robot_geometry)
    team = CooperativeTeam(limits, learning=True, operator_style=OperatorStyle(pass_bias=1.0),
                           geometry=field)
    team.reset(2, seed)
    ts = env.step(np.zeros((4, 2)))
    outcome = "none"
    for _ in range(int(round(ONE_TIMER_WINDOW_S * 60))):
        command = np.zeros((4, 2))
        command[:2] = team.act(team_view(ts.observation, "ally", 2))
        ts = env.step(command)
        reward = ts.reward or 0.0
        team.observe(team_view(ts.observation, "ally", 2), reward)
        if reward:
            outcome = team._log["goal_log"][-1]["last_touch"] if reward > 0 else "conceded"
            break
    return {"skill": "one_timer_goal_rate", "success": int(outcome == "attacker"),
            "outcome": outcome, "distance_m": d, "goal_distance_m": r}


def rate(rows: list[dict], skill: str, key: str = "success") -> dict:
    n = sum(r["skill"] == skill for r in rows)
    k = sum(r[key] for r in rows if r["skill"] == skill)
    low, high = wilson(k, n)
    return {"rate": k / n if n else 0.0, "successes": k, "trials": n, "ci_low": low,
            "ci_high": high}


def run(args, s: dict):
    trials = args.trials if getattr(args, "trials", None) is not None else s["games"]
    if trials < 1:
        from experiments._common import fail
        fail("--trials must be at least 1")
    seed = s["seed_list"][0]
    env = tasks.load("match_2v2", random=seed, game_seconds=3600.0, free_ball_seconds=3600.0,
                     sensing="ideal")
    rng = np.random.default_rng(seed)
    rows = [dict(pass_trial(env, rng), trial=k) for k in range(trials)]
    rows += [dict(one_timer_trial(env, rng, seed + k), trial=k) for k in range(trials)]
    for r in rows:
        r.setdefault("outcome", "")
        r.setdefault("mate_speed", "")
        r.setdefault("goal_distance_m", "")
    one_timer = rate(rows, "one_timer_goal_rate")
    any_goal = [dict(r, success=int(r["outcome"] in ("attacker", "operator", "defender")))
                for r in rows if r["skill"] == "one_timer_goal_rate"]
    summary = {
        "pass_completion": {**rate(rows, "pass_completion"),
                            "target": TARGETS["pass_completion"]},
        "one_timer_goal_rate": {**one_timer, "target": TARGETS["one_timer_goal_rate"]},
        "ally_goal_rate": rate(any_goal, "one_timer_goal_rate"),
        "one_timer_outcomes": {o: sum(r["outcome"] == o for r in any_goal)
                               for o in ("attacker", "operator", "conceded", "none")},
        "trials": trials, "seed": seed,
    }
    summary.update(beyond_paper(
        {"seeds": 1, "trials_per_skill": trials, "quick": bool(args.quick)},
        {k: summary[k] for k in ("pass_completion", "one_timer_goal_rate")}))
    return rows, summary, []


if __name__ == "__main__":
    import experiments.skills as _self
    from experiments._common import standalone

    standalone(_self)
