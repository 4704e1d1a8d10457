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

The levels are compiled scalar laws (:func:`distance_level`, :func:`angle_level`,
:func:`lateral_level`, :func:`segment_clear`) composed by :func:`attacker_state` and
:func:`defender_state`, which the team's tick calls; :func:`attacker_levels`,
:func:`defender_levels` and :func:`path_clear` call them for arrays.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np

from irss_mj._jit import jit
from irss_mj.agents.records import field_fields, record
from irss_mj.field import FIELD, FieldGeometry

_PI = math.pi
_TWO_PI = 2.0 * math.pi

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


@jit
def distance_level(d, close_m, far_m):
    """Table 2 distance level of ``d`` (m): 0 = F, 1 = M, 2 = C."""
    return 2 if d < close_m else (1 if d < far_m else 0)


@jit
def angle_level(x, y, th, px, py, front_deg, behind_deg):
    """Table 2 angle level of (px, py) seen from a robot at (x, y, th): 0 = Fr, 1 = Le,
    2 = Ri, 3 = Be (the bearing, + to the left, split at ``front_deg`` and
    ``180 - behind_deg``)."""
    b = (math.atan2(py - y, px - x) - th + _PI) % _TWO_PI - _PI
    deg = math.degrees(b)
    if abs(deg) <= front_deg:
        return 0
    if abs(deg) >= 180.0 - behind_deg:
        return 3
    return 1 if deg > 0 else 2


@jit
def lateral_level(y, boundary_m):
    """Table 2 lateral level: 0 = LW (y > boundary, left facing the attacked goal),
    1 = Mid, 2 = RW."""
    return 0 if y > boundary_m else (2 if y < -boundary_m else 1)


@jit
def segment_clear(sx, sy, ex, ey, obstacles, width_m):
    """True when no obstacle centre (rows of ``obstacles``, x and y first) is within
    ``width_m`` of the segment (sx, sy)-(ex, ey): Table 2's goal clearance and the rule
    trees' open lanes."""
    dx, dy = ex - sx, ey - sy
    length2 = dx * dx + dy * dy
    w2 = width_m * width_m
    for k in range(obstacles.shape[0]):
        rx, ry = obstacles[k, 0] - sx, obstacles[k, 1] - sy
        t = min(max((rx * dx + ry * dy) / length2, 0.0), 1.0) if length2 > 0 else 0.0
        gx, gy = rx - t * dx, ry - t * dy
        if gx * gx + gy * gy < w2:
            return False
    return True


@jit
def attacker_state(x, y, th, hx, hy, hth, mx, my, bx, by, bvx, other, c):
    """Table 2 attacker state index of a robot at (x, y, th); R_t at (hx, hy, hth), O_t
    at (mx, my), opponents ``other`` (rows x, y, ...), the ball at (bx, by) moving at
    ``bvx``; ``c``: a record with ``c.state`` (:class:`StateConfig`) and ``c.field``."""
    st = c.state
    close, far = st.object_distance.close_m, st.object_distance.far_m
    front, behind = st.front_half_angle_deg, st.behind_half_angle_deg
    hl = c.field.half_length
    s = distance_level(math.hypot(bx - x, by - y), close, far)
    s = s * 4 + angle_level(x, y, th, bx, by, front, behind)
    s = s * 3 + distance_level(math.hypot(hl - x, -y), st.goal_distance.close_m,
                               st.goal_distance.far_m)
    s = s * 3 + distance_level(math.hypot(hx - x, hy - y), close, far)
    s = s * 4 + angle_level(x, y, th, hx, hy, front, behind)
    s = s * 2 + (0 if segment_clear(x, y, hl, 0.0, other, st.clear_width_m) else 1)
    s = s * 3 + distance_level(math.hypot(mx - hx, my - hy), close, far)
    s = s * 4 + angle_level(hx, hy, hth, mx, my, front, behind)
    return s * 2 + (0 if bvx >= 0 else 1)


@jit
def defender_state(x, y, th, hx, hy, ox, oy, bx, by, bvx, c):
    """Table 2 defender state index of a robot at (x, y, th); R_t at (hx, hy), O_b at
    (ox, oy), the ball at (bx, by) moving at ``bvx``; ``c`` as for
    :func:`attacker_state`."""
    st = c.state
    close, far = st.object_distance.close_m, st.object_distance.far_m
    gclose, gfar = st.goal_distance.close_m, st.goal_distance.far_m
    front, behind, wing = st.front_half_angle_deg, st.behind_half_angle_deg, st.wing_boundary_m
    gx = -c.field.half_length
    s = distance_level(math.hypot(bx - x, by - y), close, far)
    s = s * 4 + angle_level(x, y, th, bx, by, front, behind)
    s = s * 3 + distance_level(math.hypot(x - gx, y), gclose, gfar)
    s = s * 3 + lateral_level(y, wing)
    s = s * 3 + distance_level(math.hypot(ox - gx, oy), gclose, gfar)
    s = s * 3 + lateral_level(oy, wing)
    s = s * 3 + distance_level(math.hypot(ox - x, oy - y), close, far)
    s = s * 4 + angle_level(x, y, th, ox, oy, front, behind)
    s = s * 3 + distance_level(math.hypot(hx - gx, hy), gclose, gfar)
    s = s * 3 + lateral_level(hy, wing)
    return s * 2 + (0 if bvx >= 0 else 1)


def path_clear(start: np.ndarray, end: np.ndarray, obstacles: np.ndarray,
               width_m: float) -> bool:
    """True when no obstacle centre (k, 2) is within ``width_m`` of segment start-end
    (:func:`segment_clear` on arrays)."""
    obstacles = np.ascontiguousarray(np.asarray(obstacles, dtype=float).reshape(-1, 2))
    return bool(segment_clear(float(start[0]), float(start[1]), float(end[0]),
                              float(end[1]), obstacles, float(width_m)))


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


def _state_record(config: StateConfig, geometry: FieldGeometry):
    return record(state=config, field=field_fields(geometry))[0]


def attacker_levels(robot: np.ndarray, human: np.ndarray, human_marker: np.ndarray,
                    ball: np.ndarray, ball_velocity: np.ndarray, opponents: np.ndarray,
                    config: StateConfig, geometry: FieldGeometry = FIELD) -> tuple[int, ...]:
    """Table 2 attacker levels (:func:`attacker_state`, decoded). ``robot``, ``human`` are
    poses (3,); ``human_marker`` (O_t) and the other arguments positions, all in the team
    view."""
    f = [float(v) for v in (*robot[:3], *human[:3], *human_marker[:2], *ball[:2],
                            ball_velocity[0])]
    other = np.ascontiguousarray(np.asarray(opponents, dtype=float).reshape(-1, 2))
    return decode("attacker", int(attacker_state(*f, other, _state_record(config, geometry))))


def defender_levels(robot: np.ndarray, human: np.ndarray, ball_opponent: np.ndarray,
                    ball: np.ndarray, ball_velocity: np.ndarray, config: StateConfig,
                    geometry: FieldGeometry = FIELD) -> tuple[int, ...]:
    """Table 2 defender levels (:func:`defender_state`, decoded). ``robot`` and ``human``
    are poses (3,); ``ball_opponent`` (O_b) a position; all in the team view."""
    f = [float(v) for v in (*robot[:3], *human[:2], *ball_opponent[:2], *ball[:2],
                            ball_velocity[0])]
    return decode("defender", int(defender_state(*f, _state_record(config, geometry))))
