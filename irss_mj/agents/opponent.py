"""Pre-programmed opponent teams (no learning), in a few named variants.

Every variant has a *chaser* (the robot nearest the ball, pushing it at the goal with the
shared skills) and gives the other robots fixed jobs:

* ``opponent_balanced``: a goalkeeper on the goal line tracking the ball, a supporter
  trailing the ball in the lane opposite to it (the scripted team's shape, leaner);
* ``opponent_defensive``: a goalkeeper and a second defender on the ball-goal line, a
  slower chaser: hard to score against, scores little;
* ``opponent_aggressive``: no goalkeeper; a second attacker waits for rebounds ahead of the
  ball, and the chaser runs at full speed.

One compiled call per tick (:func:`opponent_tick`). Positions in the team view (the team
attacks +x).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from irss_mj._jit import jit
from irss_mj.agents.motion import (
    RECOVERY_STATE,
    DriveLimits,
    RecoveryConfig,
    StuckRecovery,
    drive_toward,
    recover,
    target_box,
)
from irss_mj.agents.observation import TeamObservation
from irss_mj.agents.records import field_fields, flat, record, record_dtype
from irss_mj.agents.skills import goal_aim, push_target
from irss_mj.field import FIELD, FieldGeometry

#: the supporters' jobs by code
SUPPORT_CODES = {"trail": 0, "defend": 1, "rebound": 2}
TRAIL, DEFEND, REBOUND = range(3)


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
        if self.support not in SUPPORT_CODES:
            raise ValueError(f"support must be one of {', '.join(SUPPORT_CODES)}, "
                             f"got {self.support!r}")


@jit
def opponent_tick(pose, velocity, ball, params, speeds, recovery_state, out):
    """Wheel commands ``out`` (n, 2) of a pre-programmed team (see the module docstring);
    ``speeds`` per job (chaser, second, the rest), ``params[0]``: style, field, aim,
    targets' box, drive and recovery (:meth:`OpponentTeam.params`)."""
    c = params.view(OPPONENT)[0]
    st, box, dr = c.style, c.box, c.drive
    n = pose.shape[0]
    bx, by = ball[0], ball[1]
    half_length = c.field.half_length
    d = np.empty(n)
    for i in range(n):
        d[i] = math.hypot(pose[i, 0] - bx, pose[i, 1] - by)
    order = np.argsort(d, kind="mergesort")  # stable: first of equals
    ranking = order.copy()
    keeper_job = n > 1 and st.keeper
    if keeper_job:  # job order: chaser, keeper (deepest in its half), the rest
        keeper = 0
        for i in range(1, n):
            if pose[i, 0] < pose[keeper, 0]:
                keeper = i
        if keeper == order[0] and pose[keeper, 0] > -half_length + 0.25:
            keeper = order[1]  # out of its area and nearest the ball: it chases
        j = 0
        for i in order:
            if i != keeper:
                ranking[j] = i
                j += 1 if j != 0 else 2
        ranking[1] = keeper
    lane = -0.3 if by > 0 else 0.3
    support, offset = c.support_code, st.support_offset_m
    if support == TRAIL:
        sx, sy = min(max(bx - offset, -0.5), 0.4), lane
    elif support == DEFEND:  # on the ball-goal line
        ux, uy = bx + half_length, by
        k = 0.35 / max(math.hypot(ux, uy), 1e-9)
        sx, sy = -half_length + k * ux, k * uy
    else:  # rebound: ahead of the ball
        sx, sy = min(max(bx + offset, -0.2), half_length - 0.2), 0.5 * lane
    if st.keeper:
        gw = c.field.half_goal_width
        second_x, second_y = -half_length + 0.06, min(max(by, -gw), gw)
        third_x, third_y = sx, sy
    else:  # the third robot of a keeper-less team trails instead of doubling up
        second_x, second_y = sx, sy
        third_x, third_y = min(max(bx - offset, -0.5), 0.4), -lane
    last = speeds.shape[0] - 1
    for job in range(n):
        i = ranking[job]
        if job == 0:
            tx, ty = push_target(pose[i, 0], pose[i, 1], bx, by, c.aim.x, c.aim.y)
        elif job == 1:
            tx, ty = second_x, second_y
        else:
            tx, ty = third_x, third_y
        tx = min(max(tx, box.lo_x), box.hi_x)  # inside the walls
        ty = min(max(ty, box.lo_y), box.hi_y)
        out[i, 0], out[i, 1] = drive_toward(pose[i, 0], pose[i, 1], pose[i, 2], tx, ty,
                                            speeds[min(job, last)], dr.max_wheel_speed,
                                            dr.half_track_gain, dr.slow_radius_m)
    recover(pose, velocity, out, recovery_state.view(RECOVERY_STATE), c.recovery)


def opponent_parts(style: OpponentStyle, limits: DriveLimits, geometry: FieldGeometry,
                   recovery: RecoveryConfig) -> dict:
    """The parts of an opponent team's record (:data:`OPPONENT`)."""
    ax, ay = goal_aim(geometry).tolist()
    return {"style": style, "support_code": SUPPORT_CODES[style.support],
            "field": field_fields(geometry), "aim": {"x": ax, "y": ay},
            "box": target_box(geometry), "drive": limits.drive(), "recovery": recovery}


#: the schema of an opponent team's record
OPPONENT = record_dtype(**opponent_parts(OpponentStyle(), DriveLimits(), FIELD,
                                         RecoveryConfig()))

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

    def reset(self, n_robots: int, seed: int | None = None) -> None:
        self.n_robots = n_robots
        self.recovery = StuckRecovery(n_robots)
        self._params = self.params()
        st = self.style
        speeds = [st.chaser_speed]
        if n_robots > 1:
            speeds.append(st.keeper_speed if st.keeper else st.support_speed)
        speeds += [st.support_speed] * max(n_robots - 2, 0)
        self._speeds = np.array(speeds[:n_robots], dtype=float)

    def params(self) -> np.ndarray:
        """The record of :func:`opponent_tick`: style, field, aim, box, drive, recovery."""
        return flat(record(dtype=OPPONENT, **opponent_parts(
            self.style, self.limits, self.field, self.recovery.config)))

    def act(self, obs: TeamObservation) -> np.ndarray:
        if len(obs.own_pose) != len(self.recovery.state):
            raise ValueError(f"the team was reset for {len(self.recovery.state)} robots, "
                             f"the view has {len(obs.own_pose)}")
        out = np.empty((len(obs.own_pose), 2))
        opponent_tick(obs.own_pose, obs.own_velocity, obs.ball_position, self._params,
                      self._speeds, self.recovery.state_flat, out)
        return out


def opponent_factory(style: str):
    """A ``register_team`` factory for the named variant."""
    def factory(limits: DriveLimits | None = None, **kwargs) -> OpponentTeam:
        return OpponentTeam(limits, style=style, **kwargs)
    factory.__doc__ = f"The pre-programmed {style} team."
    return factory
