"""A simple scripted team: one robot chases and pushes the ball at the goal, one keeps goal,
the rest support. It scores goals today and is the baseline every learner must beat."""

from __future__ import annotations

import numpy as np

from irss_mj.agents.motion import DriveLimits, StuckRecovery, go_to_point
from irss_mj.agents.observation import TeamObservation
from irss_mj.field import FIELD, FieldGeometry


def push_ball_targets(pose: np.ndarray, ball: np.ndarray, goal: np.ndarray,
                      standoff_m: float = 0.075) -> np.ndarray:
    """Where each robot should drive to push the ball toward ``goal`` (n, 2).

    Behind the ball on the goal-ball line: go there first; once behind and aligned, drive
    through the ball. A robot on the wrong side circles around the ball instead of pushing
    it the wrong way.
    """
    u = goal - ball
    u = u / max(np.linalg.norm(u), 1e-9)
    n = np.array([-u[1], u[0]])
    rel = pose[:, :2] - ball
    along = rel @ u  # < 0 behind the ball
    across = rel @ n
    behind = ball - standoff_m * u
    aligned = (along < -0.02) & (np.abs(across) < 0.025)
    through = ball + 0.15 * u
    side = np.where(across >= 0, 1.0, -1.0)[:, None]
    around = ball - 0.5 * standoff_m * u + side * 1.2 * standoff_m * n
    targets = np.where(aligned[:, None], through, behind)
    return np.where((along > -0.03)[:, None] & ~aligned[:, None], around, targets)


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

    def act(self, obs: TeamObservation) -> np.ndarray:
        pose, ball = obs.own_pose, obs.ball_position
        n = len(pose)
        goal = np.array([self.field.half_length + 0.05, 0.0])
        own_goal = np.array([-self.field.half_length, 0.0])
        targets = np.empty((n, 2))
        to_ball = np.linalg.norm(pose[:, :2] - ball, axis=1)
        keeper = int(np.argmin(np.linalg.norm(pose[:, :2] - own_goal, axis=1))) if n > 1 else -1
        order = [i for i in np.argsort(to_ball) if i != keeper]
        chaser = order[0]
        targets[chaser] = push_ball_targets(pose[chaser:chaser + 1], ball, goal)[0]
        if keeper >= 0:
            gy = np.clip(ball[1], -self.field.half_goal_width, self.field.half_goal_width)
            targets[keeper] = [own_goal[0] + 0.06, gy]
        for k, i in enumerate(order[1:]):
            lane = 0.3 if k % 2 else -0.3
            targets[i] = [np.clip(ball[0] - 0.3, -0.5, 0.4), lane - 0.3 * ball[1]]
        # Keep targets where the robot's centre can be (a half-size plus 5 mm off the walls).
        margin = 0.0375 + 0.005
        targets[:, 0] = np.clip(targets[:, 0], -self.field.half_length + margin,
                                self.field.half_length - margin)
        targets[:, 1] = np.clip(targets[:, 1], -self.field.half_width + margin,
                                self.field.half_width - margin)
        speed = np.full(n, self.speed)
        if keeper >= 0:
            speed[keeper] = self.keeper_speed
        command = go_to_point(pose, targets, self.limits, speed=speed)
        return self.recovery.apply(pose, obs.own_velocity, command)
