"""Discrete state of the autonomous robots, exactly as Table 2 of the paper.

Every variable is computed in the team's view (the team attacks +x, see
:mod:`irss_mj.agents.observation`) and discretised into the levels of Table 2:

* distances: ``F`` (far), ``M`` (middle), ``C`` (close), by two thresholds per kind of
  distance (:class:`DistanceBands`);
* angles: ``Fr``, ``Le``, ``Ri``, ``Be`` (front, left, right, behind), the bearing of the
  other object relative to the robot's heading, split at ``front_half_angle_deg`` and
  ``180 - behind_half_angle_deg``;
* lateral positions: ``LW``, ``Mid``, ``RW`` (left wing, midfield, right wing) facing the
  attacked goal, wings starting at ``|y| > wing_boundary_m``;
* clearance to the opponent's goal: ``Yes`` when no opponent robot lies within
  ``clear_width_m`` of the straight path from the robot to the goal centre;
* moving direction of the ball: ``Forward`` (toward the attacked goal, vx >= 0 in the team
  view) or ``Backward``.

The paper gives the levels but not the thresholds (section 3.2: "selected empirically");
the defaults of :class:`StateConfig` are ours and documented there. A state is one integer
(mixed radix over the variables in Table 2's order, the ball's direction last);
:func:`state_space_size` gives 20,736 attacker and 209,952 defender states.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np

from irss_mj.field import FIELD, FieldGeometry

Role = Literal["attacker", "defender"]
ROLES: tuple[Role, Role] = ("attacker", "defender")

DISTANCE = ("F", "M", "C")
ANGLE = ("Fr", "Le", "Ri", "Be")
LATERAL = ("LW", "Mid", "RW")
CLEARANCE = ("Yes", "No")
BALL_DIRECTION = ("Forward", "Backward")

#: Table 2, in its order: (variable name, levels). R_t = human-operated robot, O_t = the
#: opponent closest to R_t, O_b = the opponent closest to the ball.
STATE_VARIABLES: dict[str, tuple[tuple[str, tuple[str, ...]], ...]] = {
    "attacker": (
        ("ball_distance", DISTANCE),          # attacker - ball
        ("ball_angle", ANGLE),                # attacker - ball
        ("goal_distance", DISTANCE),          # attacker - opponent's goal
        ("human_distance", DISTANCE),         # attacker - R_t
        ("human_angle", ANGLE),               # attacker - R_t
        ("goal_clearance", CLEARANCE),        # attacker's path to the opponent's goal
        ("human_marker_distance", DISTANCE),  # R_t - O_t
        ("human_marker_angle", ANGLE),        # R_t - O_t (bearing of O_t from R_t)
        ("ball_direction", BALL_DIRECTION),
    ),
    "defender": (
        ("ball_distance", DISTANCE),                  # defender - ball
        ("ball_angle", ANGLE),                        # defender - ball
        ("own_goal_distance", DISTANCE),              # defender - own goal
        ("lateral_position", LATERAL),                # defender
        ("ball_opponent_goal_distance", DISTANCE),    # own goal - O_b
        ("ball_opponent_lateral", LATERAL),           # O_b
        ("ball_opponent_distance", DISTANCE),         # defender - O_b
        ("ball_opponent_angle", ANGLE),               # defender - O_b
        ("human_goal_distance", DISTANCE),            # own goal - R_t
        ("human_lateral", LATERAL),                   # R_t
        ("ball_direction", BALL_DIRECTION),
    ),
}


def state_space_size(role: Role) -> int:
    """Number of discrete states of ``role``: 20736 (attacker) or 209952 (defender)."""
    try:
        variables = STATE_VARIABLES[role]
    except KeyError:
        raise ValueError(f"unknown role {role!r}; roles: {', '.join(ROLES)}") from None
    return math.prod(len(levels) for _, levels in variables)


@dataclasses.dataclass(frozen=True)
class DistanceBands:
    """``C`` below ``close_m``, ``F`` from ``far_m`` on, ``M`` between (metres)."""

    close_m: float
    far_m: float

    def __post_init__(self) -> None:
        if not 0 < self.close_m < self.far_m:
            raise ValueError(f"need 0 < close_m < far_m, got {self.close_m}, {self.far_m}")

    def level(self, d: float) -> int:
        """0 = F, 1 = M, 2 = C."""
        return 2 if d < self.close_m else (1 if d < self.far_m else 0)


@dataclasses.dataclass(frozen=True)
class StateConfig:
    """Thresholds of the discretisation (our choices; the paper does not give them).

    Defaults on the 1.50 m x 1.30 m field: a robot is 7.5 cm wide and the ball reachable
    within about 9 cm, so *close* to the ball or a robot is within 15 cm (two robot
    lengths) and *far* beyond 45 cm (about a third of the field); *close* to a goal is
    inside 35 cm (the penalty area's depth) and *far* beyond 75 cm (the other half).
    Angles: front and behind are 90-degree sectors, left and right the rest. Wings start
    a sixth of the width off the long axis (three equal bands). A path is clear when no
    opponent's centre is within 8 cm of it (a robot's half-width plus the ball's radius
    and a margin).
    """

    object_distance: DistanceBands = DistanceBands(0.15, 0.45)  #: robot-ball, robot-robot
    goal_distance: DistanceBands = DistanceBands(0.35, 0.75)  #: anything to a goal
    front_half_angle_deg: float = 45.0
    behind_half_angle_deg: float = 45.0
    wing_boundary_m: float = FIELD.width_m / 6
    clear_width_m: float = 0.08

    def __post_init__(self) -> None:
        if not (0 < self.front_half_angle_deg and 0 < self.behind_half_angle_deg
                and self.front_half_angle_deg + self.behind_half_angle_deg < 180):
            raise ValueError("front and behind half-angles must be positive and sum below 180")
        if not self.wing_boundary_m > 0 or not self.clear_width_m > 0:
            raise ValueError("wing_boundary_m and clear_width_m must be positive")

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> StateConfig:
        d = dict(d)
        for key in ("object_distance", "goal_distance"):
            d[key] = DistanceBands(**d[key])
        return cls(**d)


def angle_level(bearing: float, config: StateConfig) -> int:
    """0 = Fr, 1 = Le, 2 = Ri, 3 = Be for a bearing (rad, wrapped, + to the left)."""
    deg = math.degrees(bearing)
    if abs(deg) <= config.front_half_angle_deg:
        return 0
    if abs(deg) >= 180.0 - config.behind_half_angle_deg:
        return 3
    return 1 if deg > 0 else 2


def lateral_level(y: float, config: StateConfig) -> int:
    """0 = LW (y > boundary, left facing the attacked goal), 1 = Mid, 2 = RW."""
    b = config.wing_boundary_m
    return 0 if y > b else (2 if y < -b else 1)


def bearing(pose: np.ndarray, xy: np.ndarray) -> float:
    """Bearing (rad, [-pi, pi)) of point ``xy`` from a robot at ``pose`` (x, y, heading)."""
    a = math.atan2(xy[1] - pose[1], xy[0] - pose[0]) - pose[2]
    return (a + math.pi) % (2 * math.pi) - math.pi


def path_clear(start: np.ndarray, end: np.ndarray, obstacles: np.ndarray,
               width_m: float) -> bool:
    """True when no obstacle centre (k, 2) is within ``width_m`` of segment start-end."""
    if len(obstacles) == 0:
        return True
    d = np.asarray(end, dtype=float) - start
    rel = obstacles - start
    length2 = float(d @ d)
    t = np.clip(rel @ d / length2, 0.0, 1.0) if length2 > 0 else np.zeros(len(rel))
    gap = rel - t[:, None] * d
    return bool(np.all(gap[:, 0] ** 2 + gap[:, 1] ** 2 >= width_m * width_m))


def encode(role: Role, levels: tuple[int, ...]) -> int:
    """Mixed-radix index of a tuple of level indices (Table 2 order)."""
    index = 0
    for (_, labels), level in zip(STATE_VARIABLES[role], levels, strict=True):
        if not 0 <= level < len(labels):
            raise ValueError(f"level {level} out of range for {labels}")
        index = index * len(labels) + int(level)
    return index


def decode(role: Role, index: int) -> tuple[int, ...]:
    """The level indices of a state index (inverse of :func:`encode`)."""
    if not 0 <= index < state_space_size(role):
        raise ValueError(f"state {index} out of range for {role}")
    levels = []
    for _, labels in reversed(STATE_VARIABLES[role]):
        index, level = divmod(index, len(labels))
        levels.append(level)
    return tuple(reversed(levels))


def state_labels(role: Role, index: int) -> dict[str, str]:
    """The state as ``{variable: label}``, e.g. ``{"ball_distance": "C", ...}``."""
    return {name: labels[level] for (name, labels), level in
            zip(STATE_VARIABLES[role], decode(role, index), strict=True)}


def attacker_levels(robot: np.ndarray, human: np.ndarray, human_marker: np.ndarray,
                    ball: np.ndarray, ball_velocity: np.ndarray, opponents: np.ndarray,
                    config: StateConfig, geometry: FieldGeometry = FIELD) -> tuple[int, ...]:
    """Table 2 attacker levels. ``robot``, ``human`` are poses (3,); ``human_marker`` (O_t)
    and the other arguments positions, all in the team view."""
    near, goals = config.object_distance, config.goal_distance
    goal = np.array([geometry.half_length, 0.0])
    return (
        near.level(math.hypot(ball[0] - robot[0], ball[1] - robot[1])),
        angle_level(bearing(robot, ball), config),
        goals.level(math.hypot(goal[0] - robot[0], goal[1] - robot[1])),
        near.level(math.hypot(human[0] - robot[0], human[1] - robot[1])),
        angle_level(bearing(robot, human), config),
        0 if path_clear(robot[:2], goal, opponents, config.clear_width_m) else 1,
        near.level(math.hypot(human_marker[0] - human[0], human_marker[1] - human[1])),
        angle_level(bearing(human, human_marker), config),
        0 if ball_velocity[0] >= 0 else 1,
    )


def defender_levels(robot: np.ndarray, human: np.ndarray, ball_opponent: np.ndarray,
                    ball: np.ndarray, ball_velocity: np.ndarray, config: StateConfig,
                    geometry: FieldGeometry = FIELD) -> tuple[int, ...]:
    """Table 2 defender levels. ``robot`` and ``human`` are poses (3,); ``ball_opponent``
    (O_b) a position; all in the team view."""
    near, goals = config.object_distance, config.goal_distance
    own_goal = (-geometry.half_length, 0.0)
    return (
        near.level(math.hypot(ball[0] - robot[0], ball[1] - robot[1])),
        angle_level(bearing(robot, ball), config),
        goals.level(math.hypot(robot[0] - own_goal[0], robot[1] - own_goal[1])),
        lateral_level(robot[1], config),
        goals.level(math.hypot(ball_opponent[0] - own_goal[0], ball_opponent[1] - own_goal[1])),
        lateral_level(ball_opponent[1], config),
        near.level(math.hypot(ball_opponent[0] - robot[0], ball_opponent[1] - robot[1])),
        angle_level(bearing(robot, ball_opponent), config),
        goals.level(math.hypot(human[0] - own_goal[0], human[1] - own_goal[1])),
        lateral_level(human[1], config),
        0 if ball_velocity[0] >= 0 else 1,
    )
