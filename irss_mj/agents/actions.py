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
* ``wait_for_pass``: go to a spot the operator can pass to, ``wait_ahead_m`` from R_t
  toward a point ``wait_goal_offset_m`` in front of the attacked goal, ``wait_lane_y_m``
  across the goal axis from R_t, and wait there; complete when the ball arrives within
  ``receive_radius_m``.
* ``intercept``: chase the ball where it will be, from behind (toward the attacked goal);
  complete when the ball is within ``possession_m``.
* ``guard_the_goal``: stand on the line from the own goal centre to the ball,
  ``guard_radius_m`` out; complete when in position.

Completion only counts after ``min_duration_s``, so a robot that is already there (or
already has the ball) does not evaluate again at once. Every action ends at its time limit.
All positions are in the team view (the team attacks +x). :func:`action_target` and
:func:`action_reached` are the compiled laws the team's tick calls.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from irss_mj._jit import jit
from irss_mj.agents.qlearning import ACTIONS
from irss_mj.agents.skills import push_or_hold

#: Table 1 actions by code, and each role's actions (in :data:`ACTIONS`' order) as codes.
BLOCKING, WAIT_FOR_PASS, INTERCEPT, GUARD_THE_GOAL = range(4)
ACTION_CODES = {"blocking": BLOCKING, "wait_for_pass": WAIT_FOR_PASS,
                "intercept": INTERCEPT, "guard_the_goal": GUARD_THE_GOAL}
ROLE_ACTIONS = np.array([[ACTION_CODES[a] for a in ACTIONS["attacker"]],
                         [ACTION_CODES[a] for a in ACTIONS["defender"]]])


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
    #: the receiving spot: this far from R_t (inside the pass study's 0.3-0.6 m, so the
    #: operator, who passes to its nearest teammate, can reach it) toward a point ...
    wait_ahead_m: float = 0.35
    wait_goal_offset_m: float = 0.25  #: ... this far in front of the attacked goal line,
    wait_lane_y_m: float = 0.15  #: ... this far across the goal axis from R_t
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


@jit
def action_target(action, attacker, x, y, bx, by, bvx, bvy, hx, hy, mx, my, ox, oy, c):
    """(x, y, pace) of a robot at (x, y) doing Table 1 ``action`` (a code) as attacker or
    defender; the ball at (bx, by) moving at (bvx, bvy), R_t at (hx, hy), O_t at (mx, my),
    O_b at (ox, oy) (see the module docstring). ``c``: a record with ``c.actions``
    (:class:`ActionConfig`) and ``c.field``."""
    ac, hl = c.actions, c.field.half_length
    if action == INTERCEPT:
        lead = min(math.hypot(bx - x, by - y) / 2.0, ac.intercept_lead_s)
        px = min(max(bx + bvx * lead, -hl), hl)
        py = min(max(by + bvy * lead, -c.field.half_width), c.field.half_width)
        tx, ty = push_or_hold(x, y, px, py, hl + 0.05, 0.0, bx, by, 0.075, 0.15,
                              c.skills.round_step_deg * math.pi / 180.0, hl,
                              c.field.half_width, c.field.half_goal_width + 0.075,
                              c.skills.ball_clearance_m)
        return tx, ty, ac.speed.intercept
    if action == BLOCKING:
        if attacker:  # O_t on its way to R_t
            sx, sy, gx, gy = mx, my, hx, hy
        else:  # O_b on its way to the own goal
            sx, sy, gx, gy = ox, oy, -hl, 0.0
        ux, uy = gx - sx, gy - sy
        n = math.hypot(ux, uy)
        step = min(ac.block_offset_m, 0.5 * n) / max(n, 1e-9)
        return sx + step * ux, sy + step * uy, ac.speed.blocking
    if action == WAIT_FOR_PASS:
        side = hy if abs(hy) > 0.05 else my
        px = hl - ac.wait_goal_offset_m
        py = -ac.wait_lane_y_m if side > 0 else ac.wait_lane_y_m
        ux, uy = px - hx, py - hy
        n = math.hypot(ux, uy)
        step = min(ac.wait_ahead_m, n) / max(n, 1e-9)
        return hx + step * ux, hy + step * uy, ac.speed.wait_for_pass
    ux, uy = bx + hl, by  # guard the goal
    n = max(math.hypot(ux, uy), 1e-9)
    tx = max(-hl + ac.guard_radius_m * ux / n, -hl + 0.06)
    return tx, ac.guard_radius_m * uy / n, ac.speed.guard_the_goal


@jit
def action_reached(action, x, y, bx, by, tx, ty, c):
    """The geometry of ``action``'s completion condition for a robot at (x, y) with target
    (tx, ty) (the ``min_duration_s`` part is the caller's)."""
    if action == INTERCEPT:
        return math.hypot(bx - x, by - y) < c.actions.possession_m
    if action == WAIT_FOR_PASS:
        return math.hypot(bx - x, by - y) < c.actions.receive_radius_m
    return math.hypot(tx - x, ty - y) < c.actions.reach_m
