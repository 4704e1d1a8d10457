"""A team's view of the game: its own robots first, turned so that it attacks +x.

Every controller is written once, for a team that defends x < 0 and attacks the goal at
x = +0.75 m; :func:`team_view` turns the opponent team's observation by 180 degrees about
the centre spot (a rotation, not a mirror, so left and right keep their meaning), and the
wheel commands a controller returns need no transformation back.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from irss_mj._jit import jit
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
    #: the team's robot last in contact with the ball during the step (its index), -1: an
    #: opponent, -2: none (the task's ``ball_contact``: an instrument for goal logs that
    #: decisions do not read)
    ball_contact: int = -2


@jit
def turn_view(pose, vel, ball, ball_v, out):
    """The 180-degree turn about the centre spot of :func:`team_view` into ``out``
    (2 n + 2, 3): the poses (rows 0 to n - 1) and velocities (n to 2 n - 1) with x, y and
    the velocities negated and the heading + pi wrapped to (-pi, pi], the ball's position
    and velocity in the first two columns of rows 2 n and 2 n + 1 (one array for the
    whole turned view: one allocation and one call per tick)."""
    n = pose.shape[0]
    for i in range(n):
        h = pose[i, 2]
        out[i, 0], out[i, 1] = pose[i, 0] * -1.0, pose[i, 1] * -1.0
        out[i, 2] = h + (-math.pi if h > 0.0 else math.pi)
        out[n + i, 0], out[n + i, 1] = vel[i, 0] * -1.0, vel[i, 1] * -1.0
        out[n + i, 2] = vel[i, 2]
    for k in range(2):
        out[2 * n, k], out[2 * n + 1, k] = -ball[k], -ball_v[k]
    out[2 * n, 2] = out[2 * n + 1, 2] = 0.0


def _read(observation: Mapping[str, np.ndarray]) -> tuple:
    """The observation's entries as ``team_view`` uses them: ``(pose, velocity, ball,
    ball velocity, score, time left, the ball's last contact (-1: none))``.

    The soccer task's own observation (``irss_mj.tasks.soccer.Observation``) carries
    its scalar entries as Python numbers (``numbers``) and its arrays as float64
    already: those are taken as they are."""
    numbers = getattr(observation, "numbers", None)
    if numbers is not None:
        ally, opponent, time_left, toucher = numbers
        return (observation["robot_pose"], observation["robot_velocity"],
                observation["ball_position"], observation["ball_velocity"],
                (ally, opponent), time_left, toucher)
    pose = np.asarray(observation["robot_pose"], dtype=float)
    vel = np.asarray(observation["robot_velocity"], dtype=float)
    ball = np.asarray(observation["ball_position"], dtype=float)
    ball_v = np.asarray(observation["ball_velocity"], dtype=float)
    s = observation["score"]
    if isinstance(s, np.ndarray) and s.shape == (2,):
        score = (int(s[0]), int(s[1]))
    else:
        g = np.ravel(s)
        score = (int(g[0]), int(g[1]))
    t = observation["time_left"]
    time_left = float(t[0]) if isinstance(t, np.ndarray) and t.shape == (1,) else float(
        np.ravel(t)[0])
    c = observation.get("ball_contact")
    toucher = -1 if c is None else int(c[0] if isinstance(c, np.ndarray) and c.shape == (1,)
                                       else np.ravel(c)[0])
    return pose, vel, ball, ball_v, score, time_left, toucher


def _ally_view(read: tuple, n_ally: int) -> TeamObservation:
    pose, vel, ball, ball_v, score, time_left, toucher = read
    contact = -2 if toucher < 0 else toucher if toucher < n_ally else -1
    return TeamObservation("ally", pose[:n_ally], vel[:n_ally], pose[n_ally:], vel[n_ally:],
                           ball, ball_v, score, time_left, contact)


def _opponent_view(read: tuple, n_ally: int) -> TeamObservation:
    pose, vel, ball, ball_v, score, time_left, toucher = read
    contact = -2 if toucher < 0 else toucher - n_ally if toucher >= n_ally else -1
    n = pose.shape[0]
    turned = np.empty((2 * n + 2, 3))
    turn_view(pose, vel, ball, ball_v, turned)
    return TeamObservation("opponent", turned[n_ally:n], turned[n + n_ally:2 * n],
                           turned[:n_ally], turned[n:n + n_ally], turned[2 * n, :2],
                           turned[2 * n + 1, :2], (score[1], score[0]), time_left, contact)


def team_view(observation: Mapping[str, np.ndarray], team: Team, n_ally: int) -> TeamObservation:
    """The observation as ``team`` sees it (see the module docstring)."""
    read = _read(observation)
    return _ally_view(read, n_ally) if team == "ally" else _opponent_view(read, n_ally)


def team_views(observation: Mapping[str, np.ndarray], n_ally: int
               ) -> tuple[TeamObservation, TeamObservation]:
    """``(team_view(observation, "ally", n_ally), team_view(observation, "opponent",
    n_ally))``, the observation read once (the game loop's two views every tick)."""
    read = _read(observation)
    return _ally_view(read, n_ally), _opponent_view(read, n_ally)
