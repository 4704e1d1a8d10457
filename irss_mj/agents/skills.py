"""Ball skills shared by every controller: shoot, pass, dribble, kick clear.

MiroSot robots have no kicker: a robot moves the ball by getting behind it on the line
to where the ball should go and driving through it. Every skill is that one motion
(:func:`push_targets`) with its own aim point and pace; they are vectorised over robots
(poses (n, 3), aims (n, 2)) and return drive targets (n, 2) and speeds (n,) for
:func:`irss_mj.agents.motion.go_to_point` (or, for an operator, a joystick deflection).
:func:`push_target` is the same law for one robot, compiled (the teams' per-tick path,
:mod:`irss_mj.agents._kernel`). All positions are in the team view (the team attacks +x).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from irss_mj.agents._kernel import push_target
from irss_mj.field import FIELD, FieldGeometry

__all__ = ["SkillConfig", "dribble", "goal_aim", "kick_clear", "pass_to", "push_target",
           "push_targets", "shoot"]


@dataclasses.dataclass(frozen=True)
class SkillConfig:
    """Paces (m/s) and distances (m) of the ball skills."""

    shoot_speed: float = 2.5  #: full rim speed: a strike
    pass_speed: float = 1.4  #: a pass the receiver can stop
    dribble_speed: float = 1.0  #: slow enough to keep the ball at the robot's face
    clear_speed: float = 2.5
    standoff_m: float = 0.075  #: behind the ball before pushing (robot half + ball radius)
    through_m: float = 0.15  #: how far past the ball the push aims
    clear_wing_y_m: float = 0.45  #: a clearance goes toward this |y| in the other half


def push_targets(pose: np.ndarray, ball: np.ndarray, aim: np.ndarray,
                 standoff_m: float = 0.075, through_m: float = 0.15) -> np.ndarray:
    """Where each robot should drive to push the ball toward its aim point (n, 2).

    Behind the ball on the aim-ball line: go there first; once behind and aligned, drive
    through the ball. A robot on the wrong side circles round the ball instead of pushing
    it the wrong way.
    """
    aim = np.broadcast_to(aim, (len(pose), 2))
    u = aim - ball
    u = u / np.maximum(np.hypot(u[:, 0], u[:, 1]), 1e-9)[:, None]
    rel = pose[:, :2] - ball
    along = rel[:, 0] * u[:, 0] + rel[:, 1] * u[:, 1]  # < 0 behind the ball
    across = rel[:, 1] * u[:, 0] - rel[:, 0] * u[:, 1]  # along n = (-u_y, u_x)
    aligned = (along < -0.02) & (np.abs(across) < 0.025)
    side = np.where(across >= 0, 1.0, -1.0)
    # behind, through and around points; n = (-u_y, u_x)
    k = np.where(aligned, through_m, -standoff_m)
    around = (along > -0.03) & ~aligned
    k = np.where(around, -0.5 * standoff_m, k)
    lateral = np.where(around, side * 1.2 * standoff_m, 0.0)
    out = np.empty((len(pose), 2))
    out[:, 0] = ball[0] + k * u[:, 0] - lateral * u[:, 1]
    out[:, 1] = ball[1] + k * u[:, 1] + lateral * u[:, 0]
    return out


def goal_aim(geometry: FieldGeometry = FIELD) -> np.ndarray:
    """The aim point of a shot: the centre of the attacked goal, a little inside it."""
    return np.array([geometry.half_length + 0.05, 0.0])


def shoot(pose: np.ndarray, ball: np.ndarray, config: SkillConfig = SkillConfig(),
          geometry: FieldGeometry = FIELD) -> tuple[np.ndarray, np.ndarray]:
    """Strike the ball at the attacked goal."""
    targets = push_targets(pose, ball, goal_aim(geometry), config.standoff_m, config.through_m)
    return targets, np.full(len(pose), config.shoot_speed)


def pass_to(pose: np.ndarray, ball: np.ndarray, receiver: np.ndarray,
            config: SkillConfig = SkillConfig()) -> tuple[np.ndarray, np.ndarray]:
    """Push the ball toward ``receiver`` (n, 2) at passing pace."""
    targets = push_targets(pose, ball, receiver, config.standoff_m, config.through_m)
    return targets, np.full(len(pose), config.pass_speed)


def dribble(pose: np.ndarray, ball: np.ndarray, config: SkillConfig = SkillConfig(),
            geometry: FieldGeometry = FIELD) -> tuple[np.ndarray, np.ndarray]:
    """Carry the ball toward the attacked goal at a pace that keeps it at the robot."""
    targets = push_targets(pose, ball, goal_aim(geometry), config.standoff_m,
                           0.5 * config.through_m)
    return targets, np.full(len(pose), config.dribble_speed)


def kick_clear(pose: np.ndarray, ball: np.ndarray, config: SkillConfig = SkillConfig(),
               geometry: FieldGeometry = FIELD) -> tuple[np.ndarray, np.ndarray]:
    """Strike the ball away from the own goal, toward the wing of the other half on the
    ball's side (away from the middle, where the opponents come from)."""
    side = 1.0 if ball[1] >= 0 else -1.0
    aim = np.array([geometry.half_length, side * config.clear_wing_y_m])
    targets = push_targets(pose, ball, aim, config.standoff_m, config.through_m)
    return targets, np.full(len(pose), config.clear_speed)
