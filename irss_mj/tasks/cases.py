"""The regulated 2 vs 2 situations of the paper's section 4.1 (Figs. 6 and 7): ``case1``, ``case2``.

A *trial* starts from a fixed placement (plus a small jitter from the task's seed) and
ends at the first of:

* a goal, by either team (reward +1 / -1 for the ally team, as in the match);
* the ball going dead: it moves less than ``dead_ball_distance_m`` in
  ``dead_ball_seconds`` (the match would restart with a free ball; a trial just ends);
* the time limit ``trial_seconds`` (8 s: long enough for a pass, a receive and a shot at
  the robots' 1.5 to 2.5 m/s, short enough that play from the placement still decides it).

A goal or a dead ball ends the episode by termination (discount 0), the time limit by
truncation, so ``play_match`` plays one trial per call. ``stats.as_dict()["outcome"]`` says
which it was: ``"ally_goal"``, ``"opponent_goal"``, ``"dead_ball"`` or ``"time_limit"``.

Placements (field frame, the ally team attacks +x; poses x, y in metres, heading in rad;
ally0 is the robot the operator drives because it starts nearest the ball, ally1 the
autonomous attacker; opponent0 the robot near the goal, opponent1 the one marking the
operator):

* Case 1 (Fig. 6): the operator has the ball at (0.30, 0.19), turned toward the
  attacker; the opponent near the goal stands at (0.62, 0.10), within 5 cm of the line
  from the ball to the goal centre, so the operator cannot shoot past it; the attacker
  starts on the other side of the field at (0.20, -0.15); the second opponent marks the
  operator from behind at (0.10, 0.35).
* Case 2 (Fig. 7): a similar situation with the operator closer to the goal axis, at
  (0.35, 0.08) with the ball at (0.41, 0.07): the angle between the goal and the operator
  is narrower, and the opponent near the goal stands off the shooting line at
  (0.62, -0.17), so the operator can shoot by itself.

The placements were fixed before any learning run; docs/experiments.md reports how each
Table 1 action fares from them when forced (the premise of each case).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from dm_control.rl import control
from dm_control.utils import containers

from irss_mj.tasks.soccer import Physics, Soccer, make_environment

#: The factories of this module's tasks (:func:`irss_mj.tasks.load`).
SUITE = containers.TaggedTasks()


@dataclasses.dataclass(frozen=True)
class Placement:
    """Initial poses of a regulated situation (field frame)."""

    ally: tuple[tuple[float, float, float], ...]
    opponent: tuple[tuple[float, float, float], ...]
    ball: tuple[float, float]


#: Case 1 (Fig. 6): the operator's shot is blocked by the opponent near the goal.
CASE1 = Placement(ally=((0.25, 0.22, -0.6), (0.20, -0.15, 0.0)),
                  opponent=((0.62, 0.10, np.pi), (0.10, 0.35, 0.0)),
                  ball=(0.30, 0.19))
#: Case 2 (Fig. 7): a narrower angle to the goal, the shooting line open.
CASE2 = Placement(ally=((0.35, 0.08, -0.2), (0.25, -0.18, 0.0)),
                  opponent=((0.62, -0.17, np.pi), (0.22, 0.28, 0.0)),
                  ball=(0.41, 0.07))

OUTCOMES = ("ally_goal", "opponent_goal", "dead_ball", "time_limit")


class RegulatedSituation(Soccer):
    """A 2 vs 2 trial from a fixed :class:`Placement` (see the module docstring)."""

    def __init__(self, placement: Placement, trial_seconds: float = 8.0,
                 dead_ball_seconds: float = 2.0, dead_ball_distance_m: float = 0.05,
                 placement_jitter_m: float = 0.01, random=None, **kwargs) -> None:
        super().__init__(n_ally=len(placement.ally), n_opponent=len(placement.opponent),
                         game_seconds=trial_seconds, free_ball_seconds=dead_ball_seconds,
                         stuck_distance_m=dead_ball_distance_m,
                         kickoff_jitter_m=placement_jitter_m, random=random, **kwargs)
        self.placement = placement
        self.outcome = "time_limit"

    def initialize_episode(self, physics: Physics) -> None:
        self.outcome = "time_limit"
        super().initialize_episode(physics)

    def kickoff(self, physics: Physics, kicking_team) -> None:
        """The trial's placement (also after a physics incident); a goal ends the trial."""
        p = self.placement
        poses = np.array(p.ally + p.opponent, dtype=float)
        poses[:, :2] += self.random.uniform(-1, 1, size=(self.n_robots, 2)) * self.kickoff_jitter_m
        physics.set_robot_poses(poses)
        physics.set_ball(np.array(p.ball))
        physics.data.ctrl[:] = 0.0
        physics.forward()
        self._pose_at = None
        self.observer.reset(physics)
        self.restart_stuck_clock(p.ball)

    def after_step(self, physics: Physics) -> None:
        if self.outcome != "time_limit":
            return
        super().after_step(physics)
        if self._reward:
            self.outcome = "ally_goal" if self._reward > 0 else "opponent_goal"

    def free_ball(self, physics: Physics) -> None:
        self.outcome = "dead_ball"

    def get_termination(self, physics: Physics):
        return 0.0 if self.outcome != "time_limit" else None


def _situation(placement: Placement, trial_seconds: float = 8.0, random=None,
               overrides: dict | None = None, environment_kwargs: dict | None = None,
               **task_kwargs) -> control.Environment:
    task = RegulatedSituation(placement, trial_seconds=trial_seconds, random=random,
                              **task_kwargs)
    return make_environment(task, overrides, environment_kwargs)


@SUITE.add("trial")
def case1(trial_seconds: float = 8.0, random=None, overrides: dict | None = None,
          environment_kwargs: dict | None = None, **task_kwargs) -> control.Environment:
    """Case 1 (Fig. 6): the operator cannot shoot past the opponent near the goal."""
    return _situation(CASE1, trial_seconds, random, overrides, environment_kwargs,
                      **task_kwargs)


@SUITE.add("trial")
def case2(trial_seconds: float = 8.0, random=None, overrides: dict | None = None,
          environment_kwargs: dict | None = None, **task_kwargs) -> control.Environment:
    """Case 2 (Fig. 7): a narrower angle; the operator can shoot by itself."""
    return _situation(CASE2, trial_seconds, random, overrides, environment_kwargs,
                      **task_kwargs)
