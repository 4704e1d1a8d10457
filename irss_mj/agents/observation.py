"""A team's view of the game: its own robots first, turned so that it attacks +x.

Every controller is written once, for a team that defends x < 0 and attacks the goal at
x = +0.75 m; :func:`team_view` turns the opponent team's observation by 180 degrees about
the centre spot (a rotation, not a mirror, so left and right keep their meaning), and the
wheel commands a controller returns need no transformation back.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from irss_mj.field import Team


class TeamObservation(NamedTuple):
    """What one team's controller sees (field frame turned to the team's side).

    A named tuple (immutable, and several times cheaper to build than a frozen dataclass:
    two are built every control step)."""

    team: Team
    own_pose: np.ndarray  #: (k, 3) x, y, heading of the team's robots
    own_velocity: np.ndarray  #: (k, 3) vx, vy, turn rate
    other_pose: np.ndarray  #: (j, 3) the other team's robots
    other_velocity: np.ndarray
    ball_position: np.ndarray  #: (2,)
    ball_velocity: np.ndarray  #: (2,)
    score: tuple[int, int]  #: (own, other)
    time_left: float  #: seconds left in the game


_TURN = np.array([-1.0, -1.0, 1.0])  # a 180-degree turn of (x, y, angle) about the centre


def team_view(observation: Mapping[str, np.ndarray], team: Team, n_ally: int) -> TeamObservation:
    """The observation as ``team`` sees it (see the module docstring)."""
    pose = np.asarray(observation["robot_pose"], dtype=float)
    vel = np.asarray(observation["robot_velocity"], dtype=float)
    ball = np.asarray(observation["ball_position"], dtype=float)
    ball_v = np.asarray(observation["ball_velocity"], dtype=float)
    score = [int(g) for g in np.ravel(observation["score"])[:2].tolist()]
    time_left = float(np.ravel(observation["time_left"])[0])
    if team == "ally":
        return TeamObservation(team, pose[:n_ally], vel[:n_ally], pose[n_ally:], vel[n_ally:],
                               ball, ball_v, (score[0], score[1]), time_left)
    pose = pose * _TURN  # x, y negated; the heading gets + pi, wrapped, just below
    h = pose[:, 2]
    h += np.where(h > 0.0, -np.pi, np.pi)  # heading + pi in (-pi, pi]
    vel = vel * _TURN
    return TeamObservation(team, pose[n_ally:], vel[n_ally:], pose[:n_ally], vel[:n_ally],
                           -ball, -ball_v, (score[1], score[0]), time_left)
