"""The actions of Table 1, each with a target, a completion condition and a time limit.

Attacker: ``blocking``, ``wait_for_pass``, ``intercept``. Defender: ``blocking``,
``intercept``, ``guard_the_goal``. Section 3.2 of the paper: Blocking = block the way of
an opponent robot; Intercept = chase and get the ball; Wait for Pass = move somewhere and
receive the ball; Guard the Goal = guard the own goal against an opponent's shot. The
paper gives no geometry; ours (see :class:`ActionConfig`):

* ``blocking`` (attacker): stand ``block_offset_m`` in front of O_t (the opponent
  closest to the human-operated robot R_t) on its way to R_t. Complete when in position.
* ``blocking`` (defender): stand in front of O_b (the opponent closest to the ball) on its
  way to the own goal. Complete when in position.
* ``wait_for_pass``: go to a spot ahead of R_t on the other side of the field from it
  and wait there; complete when the ball arrives within ``receive_radius_m``.
* ``intercept``: chase the ball where it will be, from behind (toward the attacked goal);
  complete when the ball is within ``possession_m``.
* ``guard_the_goal``: stand on the line from the own goal centre to the ball,
  ``guard_radius_m`` out; complete when in position.

Completion only counts after ``min_duration_s``, so a robot that is already there (or
already has the ball) does not evaluate again at once. Every action ends at its time limit.
All positions are in the team view (the team attacks +x).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from irss_mj.agents.qlearning import ACTIONS
from irss_mj.agents.skills import push_targets
from irss_mj.field import FIELD, FieldGeometry


@dataclasses.dataclass(frozen=True)
class ActionConfig:
    """Geometry, paces and time limits of the Table 1 actions (metres, m/s, seconds)."""

    time_limit_s: tuple[tuple[str, float], ...] = (
        ("blocking", 3.0), ("wait_for_pass", 4.0), ("intercept", 3.0), ("guard_the_goal", 3.0))
    min_duration_s: float = 0.5
    reach_m: float = 0.05  #: "in position"
    possession_m: float = 0.09  #: the task's possession radius: the ball is got
    receive_radius_m: float = 0.12  #: a pass is received
    block_offset_m: float = 0.12
    guard_radius_m: float = 0.18
    wait_ahead_m: float = 0.30  #: the receiving spot lies this far ahead of R_t
    wait_lane_y_m: float = 0.25
    intercept_lead_s: float = 0.4  #: longest look-ahead on the ball's motion
    speed: tuple[tuple[str, float], ...] = (
        ("blocking", 2.0), ("wait_for_pass", 1.6), ("intercept", 2.2), ("guard_the_goal", 1.6))

    def limit(self, action: str) -> float:
        return dict(self.time_limit_s)[action]

    def pace(self, action: str) -> float:
        return dict(self.speed)[action]


@dataclasses.dataclass
class Situation:
    """One tick of the game seen by a team: what the actions and rule trees need."""

    own: np.ndarray  #: (k, 3) poses of the team's robots
    other: np.ndarray  #: (j, 3) poses of the other team's robots
    ball: np.ndarray  #: (2,)
    ball_velocity: np.ndarray  #: (2,)
    human: int  #: index of R_t in ``own``
    ball_opponent: np.ndarray  #: (2,) O_b's position (the attacked goal if no opponent)
    human_marker: np.ndarray  #: (2,) O_t's position (likewise)


def action_target(role: str, action: str, robot: int, s: Situation,
                  config: ActionConfig, geometry: FieldGeometry = FIELD
                  ) -> tuple[np.ndarray, float]:
    """Drive target (2,) and pace (m/s) of ``robot`` doing ``action`` in ``role``."""
    me = s.own[robot]
    if action == "intercept":
        d = math.hypot(s.ball[0] - me[0], s.ball[1] - me[1])
        ahead = s.ball + s.ball_velocity * min(d / 2.0, config.intercept_lead_s)
        ahead = np.clip(ahead, [-geometry.half_length, -geometry.half_width],
                        [geometry.half_length, geometry.half_width])
        aim = np.array([geometry.half_length + 0.05, 0.0])
        return push_targets(me[None], ahead, aim)[0], config.pace(action)
    if action == "blocking":
        opp = s.human_marker if role == "attacker" else s.ball_opponent
        toward = s.own[s.human, :2] if role == "attacker" else np.array(
            [-geometry.half_length, 0.0])
        u = toward - opp
        n = math.hypot(u[0], u[1])
        step = min(config.block_offset_m, 0.5 * n) / max(n, 1e-9)
        return opp + step * u, config.pace(action)
    if action == "wait_for_pass":
        h = s.own[s.human]
        x = min(max(h[0] + config.wait_ahead_m, -0.3), geometry.half_length - 0.2)
        side = h[1] if abs(h[1]) > 0.05 else s.human_marker[1]
        y = -config.wait_lane_y_m if side > 0 else config.wait_lane_y_m
        return np.array([x, y]), config.pace(action)
    if action == "guard_the_goal":
        goal = np.array([-geometry.half_length, 0.0])
        u = s.ball - goal
        u = u / max(math.hypot(u[0], u[1]), 1e-9)
        spot = goal + config.guard_radius_m * u
        spot[0] = max(spot[0], -geometry.half_length + 0.06)
        return spot, config.pace(action)
    raise ValueError(f"unknown action {action!r}")


def action_complete(role: str, action: str, robot: int, s: Situation, target: np.ndarray,
                    elapsed_s: float, config: ActionConfig) -> bool:
    """The completion condition of ``action`` (see the module docstring)."""
    if elapsed_s < config.min_duration_s:
        return False
    me = s.own[robot]
    if action == "intercept":
        return math.hypot(s.ball[0] - me[0], s.ball[1] - me[1]) < config.possession_m
    if action == "wait_for_pass":
        return math.hypot(s.ball[0] - me[0], s.ball[1] - me[1]) < config.receive_radius_m
    return math.hypot(target[0] - me[0], target[1] - me[1]) < config.reach_m


def check_actions(role: str) -> tuple[str, ...]:
    """The actions of ``role`` (Table 1)."""
    try:
        return ACTIONS[role]
    except KeyError:
        raise ValueError(f"unknown role {role!r}") from None
