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

import numpy as np

from irss_mj.agents import _kernel
from irss_mj.agents.motion import DriveLimits, StuckRecovery, target_box
from irss_mj.agents.observation import TeamObservation
from irss_mj.agents.skills import goal_aim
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

    def __post_init__(self) -> None:
        if self.support not in _kernel.SUPPORT_CODES:
            raise ValueError(f"support must be one of {', '.join(_kernel.SUPPORT_CODES)}, "
                             f"got {self.support!r}")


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

    def reset(self, n_robots: int, seed: int | None = None) -> None:
        self.n_robots = n_robots
        self._params = self._pack()
        self.recovery = StuckRecovery(n_robots)
        st = self.style
        speeds = [st.chaser_speed]
        if n_robots > 1:
            speeds.append(st.keeper_speed if st.keeper else st.support_speed)
        speeds += [st.support_speed] * max(n_robots - 2, 0)
        self._speeds = np.array(speeds[:n_robots], dtype=float)

    def _pack(self) -> np.ndarray:
        """The style, field and wheels in the layout of ``_kernel.O_*``."""
        st, f = self.style, self.field
        return np.array([
            f.half_length, f.half_goal_width, *self._aim_xy, 1.0 if st.keeper else 0.0,
            _kernel.SUPPORT_CODES[st.support], st.support_offset_m, *target_box(f),
            *self.limits.kernel_params()], dtype=float)

    def act(self, obs: TeamObservation) -> np.ndarray:
        """One compiled call (:func:`irss_mj.agents._kernel.opponent_tick`)."""
        if len(obs.own_pose) != len(self.recovery.state):
            raise ValueError(f"the team was reset for {len(self.recovery.state)} robots, "
                             f"the view has {len(obs.own_pose)}")
        out = np.empty((len(obs.own_pose), 2))
        _kernel.opponent_tick(obs.own_pose, obs.own_velocity, obs.ball_position, self._params,
                              self._speeds, self.recovery.state, self.recovery.params, out)
        return out


def opponent_factory(style: str):
    """A ``register_team`` factory for the named variant."""
    def factory(limits: DriveLimits | None = None, **kwargs) -> OpponentTeam:
        return OpponentTeam(limits, style=style, **kwargs)
    factory.__doc__ = f"The pre-programmed {style} team."
    return factory
