"""Pre-programmed opponent teams (no learning), in a few named variants.

Every variant has a *chaser* (the robot nearest the ball, pushing it at the goal with the
shared skills) and gives the other robots fixed jobs:

* ``opponent_balanced``: a goalkeeper on the goal line tracking the ball, a supporter
  trailing the ball in the lane opposite to it (the scripted team's shape, leaner);
* ``opponent_defensive``: a goalkeeper and a second defender on the ball-goal line, a
  slower chaser: hard to score against, scores little;
* ``opponent_aggressive``: no goalkeeper; a second attacker waits for rebounds ahead of the
  ball, and the chaser runs at full speed.

Vectorised over the team's robots; positions in the team view (the team attacks +x).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from irss_mj.agents.motion import DriveLimits, StuckRecovery, go_to_point
from irss_mj.agents.observation import TeamObservation
from irss_mj.agents.skills import goal_aim, push_targets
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
        margin = 0.0375 + 0.005  # a robot's half-size plus 5 mm off the walls
        self._lo = np.array([-geometry.half_length + margin, -geometry.half_width + margin])
        self._hi = -self._lo

    def reset(self, n_robots: int, seed: int | None = None) -> None:
        self.n_robots = n_robots
        self.recovery = StuckRecovery(n_robots)
        st = self.style
        speeds = [st.chaser_speed]
        if n_robots > 1:
            speeds.append(st.keeper_speed if st.keeper else st.support_speed)
        speeds += [st.support_speed] * max(n_robots - 2, 0)
        self._speeds = np.array(speeds[:n_robots])

    def act(self, obs: TeamObservation) -> np.ndarray:
        pose, ball = obs.own_pose, obs.ball_position
        n = len(pose)
        st, half_length = self.style, self.field.half_length
        d = np.hypot(pose[:, 0] - ball[0], pose[:, 1] - ball[1])
        # Job order: chaser first (nearest the ball), then keeper (nearest the own goal).
        order = np.argsort(d)
        jobs = np.empty(n, dtype=int)  # jobs[robot] = 0 chaser, 1 keeper/second, 2 support
        if n > 1 and st.keeper:
            keeper = int(np.argmin(pose[:, 0]))
            if keeper == order[0]:  # the keeper chases only when no one else is nearer
                keeper = int(order[1]) if pose[order[0], 0] > -half_length + 0.25 else keeper
            rest = [i for i in order if i != keeper]
            ranking = [rest[0], keeper] + rest[1:]
        else:
            ranking = list(order)
        jobs[ranking] = np.minimum(np.arange(n), 2)
        targets = np.empty((n, 2))
        targets[jobs == 0] = push_targets(pose[jobs == 0], ball, self._aim)
        gy = np.clip(ball[1], -self.field.half_goal_width, self.field.half_goal_width)
        keeper_spot = np.array([-half_length + 0.06, gy])
        lane = -0.3 if ball[1] > 0 else 0.3
        if st.support == "trail":
            support = np.array([np.clip(ball[0] - st.support_offset_m, -0.5, 0.4), lane])
        elif st.support == "defend":
            u = ball - np.array([-half_length, 0.0])
            u = u / max(np.hypot(u[0], u[1]), 1e-9)
            support = np.array([-half_length, 0.0]) + 0.35 * u
        else:  # rebound: ahead of the ball, toward the goal it attacks
            support = np.array([np.clip(ball[0] + st.support_offset_m, -0.2, half_length - 0.2),
                                0.5 * lane])
        second = keeper_spot if st.keeper else support
        targets[jobs == 1] = second
        targets[jobs == 2] = support
        # The third robot of an aggressive team trails instead of doubling the rebound.
        if not st.keeper and n > 2:
            targets[jobs == 2] = [np.clip(ball[0] - st.support_offset_m, -0.5, 0.4), -lane]
        np.clip(targets, self._lo, self._hi, out=targets)
        command = go_to_point(pose, targets, self.limits, speed=self._speeds[jobs])
        return self.recovery.apply(pose, obs.own_velocity, command)


def opponent_factory(style: str):
    """A ``register_team`` factory for the named variant."""
    def factory(limits: DriveLimits | None = None, **kwargs) -> OpponentTeam:
        return OpponentTeam(limits, style=style, **kwargs)
    factory.__doc__ = f"The pre-programmed {style} team."
    return factory
