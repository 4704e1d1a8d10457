"""A simple scripted team: one robot chases and pushes the ball at the goal, one keeps goal,
the rest support. It scores goals today and is the baseline every learner must beat.

Jobs: the keeper is the robot nearest its own goal (on its goal line, tracking the ball's
y within the goal mouth, at ``keeper_speed``); of the others, the nearest the ball chases
(:func:`irss_mj.agents.skills.push_target` toward the attacked goal); the rest support
0.3 m behind the ball in alternating lanes. Targets stay where a robot's centre can be (a
half-size plus 5 mm off the walls). One compiled call per tick (:func:`scripted_tick`).
"""

from __future__ import annotations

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
from irss_mj.agents.skills import push_target
from irss_mj.field import FIELD, FieldGeometry


def scripted_parts(speed: float, keeper_speed: float, limits: DriveLimits,
                   geometry: FieldGeometry, recovery: RecoveryConfig) -> dict:
    """The parts of the scripted team's record (:data:`SCRIPTED`)."""
    return {"speed": speed, "keeper_speed": keeper_speed, "field": field_fields(geometry),
            "box": target_box(geometry), "drive": limits.drive(), "recovery": recovery}


#: the schema of the scripted team's record
SCRIPTED = record_dtype(**scripted_parts(2.2, 0.8, DriveLimits(), FIELD, RecoveryConfig()))


@jit
def scripted_tick(pose, velocity, ball, params, recovery_state, out):
    """Wheel commands ``out`` (n, 2) of :class:`ScriptedTeam` (see the module docstring);
    ``params[0]``: paces, field, targets' box, drive and recovery."""
    c = params.view(SCRIPTED)[0]
    box, dr = c.box, c.drive
    n = pose.shape[0]
    bx, by = ball[0], ball[1]
    hl = c.field.half_length
    keeper = -1
    if n > 1:
        best = 0.0
        for i in range(n):
            d = math.hypot(pose[i, 0] + hl, pose[i, 1])
            if keeper < 0 or d < best:
                keeper, best = i, d
    d = np.empty(n)
    for i in range(n):
        d[i] = math.hypot(pose[i, 0] - bx, pose[i, 1] - by)
    job = 0
    for i in np.argsort(d, kind="mergesort"):
        if i == keeper:
            gw = c.field.half_goal_width
            tx, ty = -hl + 0.06, min(max(by, -gw), gw)
            speed = c.keeper_speed
        else:
            if job == 0:  # the chaser
                tx, ty = push_target(pose[i, 0], pose[i, 1], bx, by, hl + 0.05, 0.0)
            else:
                lane = 0.3 if (job - 1) % 2 else -0.3
                tx, ty = min(max(bx - 0.3, -0.5), 0.4), lane - 0.3 * by
            job += 1
            speed = c.speed
        tx = min(max(tx, box.lo_x), box.hi_x)  # where the robot's centre can be
        ty = min(max(ty, box.lo_y), box.hi_y)
        out[i, 0], out[i, 1] = drive_toward(pose[i, 0], pose[i, 1], pose[i, 2], tx, ty, speed,
                                            dr.max_wheel_speed, dr.half_track_gain,
                                            dr.slow_radius_m)
    recover(pose, velocity, out, recovery_state.view(RECOVERY_STATE), c.recovery)


class ScriptedTeam:
    """Chaser (nearest robot to the ball), goalkeeper (nearest to its own goal), supporters."""

    def __init__(self, limits: DriveLimits | None = None, geometry: FieldGeometry = FIELD,
                 speed: float = 2.2, keeper_speed: float = 0.8) -> None:
        self.limits = limits or DriveLimits()
        self.field = geometry
        self.speed = speed
        self.keeper_speed = keeper_speed  # a slow keeper: MiroSot keepers are beatable

    def reset(self, n_robots: int, seed: int | None = None) -> None:
        self.n_robots = n_robots
        self.recovery = StuckRecovery(n_robots)
        self._params = flat(record(dtype=SCRIPTED, **scripted_parts(
            self.speed, self.keeper_speed, self.limits, self.field, self.recovery.config)))

    def act(self, obs: TeamObservation) -> np.ndarray:
        if len(obs.own_pose) != len(self.recovery.state):
            raise ValueError(f"the team was reset for {len(self.recovery.state)} robots, "
                             f"the view has {len(obs.own_pose)}")
        out = np.empty((len(obs.own_pose), 2))
        scripted_tick(obs.own_pose, obs.own_velocity, obs.ball_position, self._params,
                      self.recovery.state_flat, out)
        return out
