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
from irss_mj.agents.skills import push_target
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

    def __post_init__(self) -> None:
        object.__setattr__(self, "_limits", dict(self.time_limit_s))
        object.__setattr__(self, "_paces", dict(self.speed))

    def limit(self, action: str) -> float:
        return self._limits[action]

    def pace(self, action: str) -> float:
        return self._paces[action]


@dataclasses.dataclass
class Situation:
    """One tick of the game seen by a team: what the actions and rule trees need.

    With :func:`action_target` and :func:`action_complete` this is the readable form of
    the Table 1 geometry, for scripted use and as the reference the teams' compiled tick
    (:func:`irss_mj.agents._kernel.action_target`) is tested against.
    """

    own: np.ndarray  #: (k, 3) poses of the team's robots
    other: np.ndarray  #: (j, 3) poses of the other team's robots
    ball: np.ndarray  #: (2,)
    ball_velocity: np.ndarray  #: (2,)
    human: int  #: index of R_t in ``own``
    ball_opponent: tuple[float, float]  #: O_b's position (the attacked goal if no opponent)
    human_marker: tuple[float, float]  #: O_t's position (likewise)

    def __post_init__(self) -> None:
        self.own_list = self.own.tolist()
        self.other_list = self.other.tolist()
        self.ball_xy = (float(self.ball[0]), float(self.ball[1]))
        self.ball_velocity_xy = (float(self.ball_velocity[0]), float(self.ball_velocity[1]))
        self.ball_opponent_xy = (float(self.ball_opponent[0]), float(self.ball_opponent[1]))
        self.human_marker_xy = (float(self.human_marker[0]), float(self.human_marker[1]))


def action_target(role: str, action: str, robot: int, s: Situation,
                  config: ActionConfig, geometry: FieldGeometry = FIELD
                  ) -> tuple[tuple[float, float], float]:
    """Drive target (x, y) and pace (m/s) of ``robot`` doing ``action`` in ``role``."""
    x, y, _ = s.own_list[robot]
    bx, by = s.ball_xy
    half_length = geometry.half_length
    if action == "intercept":
        lead = min(math.hypot(bx - x, by - y) / 2.0, config.intercept_lead_s)
        vx, vy = s.ball_velocity_xy
        px = min(max(bx + vx * lead, -half_length), half_length)
        py = min(max(by + vy * lead, -geometry.half_width), geometry.half_width)
        return push_target(x, y, px, py, half_length + 0.05, 0.0), config.pace(action)
    if action == "blocking":
        if role == "attacker":  # O_t on its way to R_t
            (ox, oy), (gx, gy) = s.human_marker_xy, s.own_list[s.human][:2]
        else:  # O_b on its way to the own goal
            (ox, oy), (gx, gy) = s.ball_opponent_xy, (-half_length, 0.0)
        ux, uy = gx - ox, gy - oy
        n = math.hypot(ux, uy)
        step = min(config.block_offset_m, 0.5 * n) / max(n, 1e-9)
        return (ox + step * ux, oy + step * uy), config.pace(action)
    if action == "wait_for_pass":
        hx, hy, _ = s.own_list[s.human]
        tx = min(max(hx + config.wait_ahead_m, -0.3), half_length - 0.2)
        side = hy if abs(hy) > 0.05 else s.human_marker_xy[1]
        ty = -config.wait_lane_y_m if side > 0 else config.wait_lane_y_m
        return (tx, ty), config.pace(action)
    if action == "guard_the_goal":
        ux, uy = bx + half_length, by
        n = max(math.hypot(ux, uy), 1e-9)
        tx = max(-half_length + config.guard_radius_m * ux / n, -half_length + 0.06)
        return (tx, config.guard_radius_m * uy / n), config.pace(action)
    raise ValueError(f"unknown action {action!r}")


def action_complete(role: str, action: str, robot: int, s: Situation,
                    target: tuple[float, float], elapsed_s: float,
                    config: ActionConfig) -> bool:
    """The completion condition of ``action`` (see the module docstring)."""
    if elapsed_s < config.min_duration_s:
        return False
    x, y, _ = s.own_list[robot]
    bx, by = s.ball_xy
    if action == "intercept":
        return math.hypot(bx - x, by - y) < config.possession_m
    if action == "wait_for_pass":
        return math.hypot(bx - x, by - y) < config.receive_radius_m
    return math.hypot(target[0] - x, target[1] - y) < config.reach_m


def check_actions(role: str) -> tuple[str, ...]:
    """The actions of ``role`` (Table 1)."""
    try:
        return ACTIONS[role]
    except KeyError:
        raise ValueError(f"unknown role {role!r}") from None
