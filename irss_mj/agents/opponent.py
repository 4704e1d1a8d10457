"""Pre-programmed opponent teams (no learning), in a few named variants.

Every variant has a *chaser* (the robot nearest the ball, pushing it at the goal with the
shared skills) and gives the other robots fixed jobs:

* ``opponent_balanced``: a goalkeeper on the goal line tracking the ball, a supporter
  trailing the ball in the lane opposite to it (the scripted team's shape, leaner);
* ``opponent_defensive``: a goalkeeper and a second defender on the ball-goal line, a
  slower chaser: hard to score against, scores little;
* ``opponent_aggressive``: no goalkeeper; a second attacker waits for rebounds ahead of the
  ball, and the chaser runs at full speed.

Positions in the team view (the team attacks +x).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from irss_mj.agents.motion import DriveLimits, StuckRecovery, wheels_toward
from irss_mj.agents.observation import TeamObservation
from irss_mj.agents.skills import goal_aim, push_target
from irss_mj.field import FIELD, FieldGeometry


@dataclasses.dataclass(frozen=True)
class OpponentStyle:
    """Jobs and paces of a pre-programmed team (m/s, m)."""

    chaser_speed: float = 2.2
    keeper: bool = True
    keeper_speed: float = 0.8  #: a slow keeper: MiroSot keepers are beatable
    support: str = "trail"  #: "trail" (behind the ball), "defend" or "rebound"
    support_speed: float = 1.6
    support_offset_m: float = 0.30


#: The named variants (see the module docstring).
OPPONENT_STYLES: dict[str, OpponentStyle] = {
    "opponent_balanced": OpponentStyle(),
    "opponent_defensive": OpponentStyle(chaser_speed=1.8, keeper_speed=1.0, support="defend"),
    "opponent_aggressive": OpponentStyle(chaser_speed=2.5, keeper=False, support="rebound",
                                         support_speed=2.0),
}


class OpponentTeam:
    """A pre-programmed team playing one :class:`OpponentStyle`."""

    def __init__(self, limits: DriveLimits | None = None,
                 style: OpponentStyle | str = "opponent_balanced",
                 geometry: FieldGeometry = FIELD) -> None:
        if isinstance(style, str):
            try:
                style = OPPONENT_STYLES[style]
            except KeyError:
                raise ValueError(f"unknown opponent style {style!r}; known: "
                                 f"{', '.join(OPPONENT_STYLES)}") from None
        self.limits = limits or DriveLimits()
        self.style = style
        self.field = geometry
        self._aim = goal_aim(geometry)
        self._aim_xy = (float(self._aim[0]), float(self._aim[1]))
        margin = 0.0375 + 0.005  # a robot's half-size plus 5 mm off the walls
        self._lo = np.array([-geometry.half_length + margin, -geometry.half_width + margin])
        self._hi = -self._lo
        self._box = (tuple(self._lo.tolist()), tuple(self._hi.tolist()))

    def reset(self, n_robots: int, seed: int | None = None) -> None:
        self.n_robots = n_robots
        self.recovery = StuckRecovery(n_robots)
        st = self.style
        speeds = [st.chaser_speed]
        if n_robots > 1:
            speeds.append(st.keeper_speed if st.keeper else st.support_speed)
        speeds += [st.support_speed] * max(n_robots - 2, 0)
        self._speeds = speeds[:n_robots]

    def act(self, obs: TeamObservation) -> np.ndarray:
        # Per tick in Python floats: numpy's call overhead dominates arrays of three.
        pose = obs.own_pose.tolist()
        bx, by = float(obs.ball_position[0]), float(obs.ball_position[1])
        n = len(pose)
        st, half_length = self.style, self.field.half_length
        d = [math.hypot(p[0] - bx, p[1] - by) for p in pose]
        # Job order: chaser first (nearest the ball), then keeper (nearest the own goal).
        order = sorted(range(n), key=d.__getitem__)
        if n > 1 and st.keeper:
            keeper = 0
            for i in range(1, n):  # the robot deepest in its own half (first of equals)
                if pose[i][0] < pose[keeper][0]:
                    keeper = i
            if keeper == order[0] and pose[keeper][0] > -half_length + 0.25:
                keeper = order[1]  # out of its area and nearest the ball: it chases
            rest = [i for i in order if i != keeper]
            ranking = [rest[0], keeper, *rest[1:]]
        else:
            ranking = order
        lane = -0.3 if by > 0 else 0.3
        if st.support == "trail":
            support = (min(max(bx - st.support_offset_m, -0.5), 0.4), lane)
        elif st.support == "defend":
            ux, uy = bx + half_length, by
            k = 0.35 / max(math.hypot(ux, uy), 1e-9)
            support = (-half_length + k * ux, k * uy)
        else:  # rebound: ahead of the ball, toward the goal it attacks
            support = (min(max(bx + st.support_offset_m, -0.2), half_length - 0.2), 0.5 * lane)
        if st.keeper:
            gw = self.field.half_goal_width
            second = (-half_length + 0.06, min(max(by, -gw), gw))
            third = support
        else:  # the third robot of a keeper-less team trails instead of doubling up
            second = support
            third = (min(max(bx - st.support_offset_m, -0.5), 0.4), -lane)
        (lo_x, lo_y), (hi_x, hi_y) = self._box
        targets, speeds = [None] * n, [0.0] * n
        last = len(self._speeds) - 1
        for job, i in enumerate(ranking):
            if job == 0:
                tx, ty = push_target(pose[i][0], pose[i][1], bx, by, self._aim_xy[0],
                                     self._aim_xy[1])
            else:
                tx, ty = second if job == 1 else third
            # inside the walls (conditional clamps: cheaper than min/max calls)
            tx = lo_x if tx < lo_x else (hi_x if tx > hi_x else tx)
            ty = lo_y if ty < lo_y else (hi_y if ty > hi_y else ty)
            targets[i] = (tx, ty)
            speeds[i] = self._speeds[job if job < last else last]
        command = wheels_toward(pose, targets, speeds, self.limits)
        return self.recovery.apply(obs.own_pose, obs.own_velocity, command)


def opponent_factory(style: str):
    """A ``register_team`` factory for the named variant."""
    def factory(limits: DriveLimits | None = None, **kwargs) -> OpponentTeam:
        return OpponentTeam(limits, style=style, **kwargs)
    factory.__doc__ = f"The pre-programmed {style} team."
    return factory
