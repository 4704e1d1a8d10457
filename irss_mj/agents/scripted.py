"""A simple scripted team: one robot chases and pushes the ball at the goal, one keeps goal,
the rest support. It scores goals today and is the baseline every learner must beat.

Jobs: the keeper is the robot nearest its own goal (on its goal line, tracking the ball's
y within the goal mouth, at ``keeper_speed``); of the others, the nearest the ball chases
(:func:`irss_mj.agents.skills.push_targets` toward the attacked goal); the rest support
0.3 m behind the ball in alternating lanes. Targets stay where a robot's centre can be (a
half-size plus 5 mm off the walls). One compiled call per tick
(:func:`irss_mj.agents._kernel.scripted_tick`).
"""

from __future__ import annotations

import numpy as np

from irss_mj.agents import _kernel
from irss_mj.agents.motion import DriveLimits, StuckRecovery, target_box
from irss_mj.agents.observation import TeamObservation
from irss_mj.field import FIELD, FieldGeometry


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
        #: in the layout of ``_kernel.T_*``
        self._params = np.array([
            self.field.half_length, self.field.half_goal_width, self.speed, self.keeper_speed,
            *target_box(self.field), *self.limits.kernel_params()], dtype=float)

    def act(self, obs: TeamObservation) -> np.ndarray:
        if len(obs.own_pose) != len(self.recovery.state):
            raise ValueError(f"the team was reset for {len(self.recovery.state)} robots, "
                             f"the view has {len(obs.own_pose)}")
        out = np.empty((len(obs.own_pose), 2))
        _kernel.scripted_tick(obs.own_pose, obs.own_velocity, obs.ball_position, self._params,
                              self.recovery.state, self.recovery.params, out)
        return out
