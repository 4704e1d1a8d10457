"""Field geometry of the FIRA MiroSot small league, in one place.

Field frame: origin at the centre spot, x toward the goal the ally team attacks, y across
(left when facing +x), z up, surface at z = 0. The ally team defends the goal at
x = -length/2 and attacks the one at x = +length/2; the opponent team the reverse.

The numbers live in ``models/field.xml``; :meth:`FieldGeometry.from_model` reads them back
from a compiled model, and :data:`FIELD` holds the same values for code that has no model
at hand (a test checks that the two agree). Nothing else in the package should carry a
field dimension as a bare number.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import mujoco
import numpy as np

Team = Literal["ally", "opponent"]
TEAMS: tuple[Team, Team] = ("ally", "opponent")

#: Lateral zones of Table 2 of the paper: left wing, midfield, right wing.
LATERAL_ZONES = ("LW", "Mid", "RW")


@dataclasses.dataclass(frozen=True)
class FieldGeometry:
    """Dimensions of the playing area, walls, goals and marked areas (metres)."""

    length_m: float = 1.50  #: playing area along x, goal line to goal line
    width_m: float = 1.30  #: playing area along y, wall to wall
    wall_height_m: float = 0.05
    wall_thickness_m: float = 0.025
    corner_leg_m: float = 0.07  #: legs of the corner triangles
    goal_width_m: float = 0.40  #: goal mouth, post to post
    goal_depth_m: float = 0.15
    goal_area_depth_m: float = 0.15  #: FIRA MiroSot small league: 15 cm x 50 cm
    goal_area_width_m: float = 0.50
    penalty_area_depth_m: float = 0.35  #: FIRA MiroSot small league: 35 cm x 80 cm
    penalty_area_width_m: float = 0.80
    ball_radius_m: float = 0.02135
    #: Ball-wall coefficient of restitution the ``ball_wall`` contact class is tuned for
    #: (golf ball on a painted wooden wall: 0.7 to 0.9, an assumption); the
    #: simulator's is checked within 10% at 0.5 to 2 m/s (tests/test_physics.py).
    wall_restitution: float = 0.8
    #: Free-ball spots: a quarter of the length from each goal line and 0.25 m off the
    #: long axis (an assumption close to the FIRA spots; the rule only needs one per
    #: quarter of the field).
    free_ball_x_m: float = 0.375
    free_ball_y_m: float = 0.25

    # ---- derived -----------------------------------------------------------------------
    @property
    def half_length(self) -> float:
        return self.length_m / 2

    @property
    def half_width(self) -> float:
        return self.width_m / 2

    @property
    def half_goal_width(self) -> float:
        return self.goal_width_m / 2

    def goal_center(self, team: Team) -> np.ndarray:
        """Centre of the goal mouth that ``team`` defends, shape (2,)."""
        sign = -1.0 if team == "ally" else 1.0
        return np.array([sign * self.half_length, 0.0])

    def attacked_goal_center(self, team: Team) -> np.ndarray:
        """Centre of the goal mouth that ``team`` attacks, shape (2,)."""
        return self.goal_center(other_team(team))

    def goal_scored(self, ball_xy: np.ndarray) -> Team | None:
        """The team that scores with the ball at ``ball_xy``, or None.

        A goal counts when the ball is wholly past the goal line (its centre more than one
        radius beyond it) and inside the mouth (the rule is the task's compiled
        :func:`irss_mj.tasks._kernel.goal_side`, imported here so that the field's geometry
        loads without numba).
        """
        from irss_mj.tasks._kernel import goal_side

        side = goal_side(float(ball_xy[0]), float(ball_xy[1]), self.half_length,
                         self.half_goal_width, self.ball_radius_m)
        return None if side == 0 else "ally" if side > 0 else "opponent"

    def lateral_zone(self, y: float | np.ndarray, team: Team = "ally",
                     boundary_m: float | None = None) -> np.ndarray:
        """Lateral zone index (0 = LW, 1 = Mid, 2 = RW) seen by ``team``.

        Left and right are taken facing the goal the team attacks, so for the ally team
        the left wing is +y. ``boundary_m`` is the |y| where a wing starts (default: a
        third of the width, splitting the field in three equal bands).
        """
        b = self.width_m / 6 if boundary_m is None else boundary_m
        yy = np.asarray(y, dtype=float) * (1.0 if team == "ally" else -1.0)
        return np.where(yy > b, 0, np.where(yy < -b, 2, 1))

    def in_penalty_area(self, xy: np.ndarray, team: Team) -> np.ndarray:
        """True where ``xy`` (..., 2) lies in the penalty area ``team`` defends."""
        xy = np.asarray(xy, dtype=float)
        sign = -1.0 if team == "ally" else 1.0
        depth = sign * xy[..., 0] - (self.half_length - self.penalty_area_depth_m)
        return (depth > 0) & (np.abs(xy[..., 1]) < self.penalty_area_width_m / 2)

    def inside(self, xy: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """True where ``xy`` (..., 2) is inside the walls (goals included), less a margin."""
        xy = np.asarray(xy, dtype=float)
        in_area = (np.abs(xy[..., 0]) <= self.half_length - margin_m) & (
            np.abs(xy[..., 1]) <= self.half_width - margin_m)
        in_goal = (np.abs(xy[..., 0]) <= self.half_length + self.goal_depth_m - margin_m) & (
            np.abs(xy[..., 1]) <= self.half_goal_width - margin_m)
        return in_area | in_goal

    def free_ball_spot(self, ball_xy: np.ndarray) -> np.ndarray:
        """The free-ball spot of the quarter of the field the ball is in, shape (2,)."""
        sx = 1.0 if ball_xy[0] >= 0 else -1.0
        sy = 1.0 if ball_xy[1] >= 0 else -1.0
        return np.array([sx * self.free_ball_x_m, sy * self.free_ball_y_m])

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> FieldGeometry:
        """Read the geometry back from a compiled field (see ``models/field.xml``)."""

        def geom(name: str) -> tuple[np.ndarray, np.ndarray]:
            g = model.geom(name)
            return np.array(g.pos), np.array(g.size)

        side_pos, side_size = geom("wall_left")
        end_pos, end_size = geom("wall_east_left")
        back_pos, back_size = geom("goal_east_back")
        post_pos, post_size = geom("goal_east_left")
        corner_pos, corner_size = geom("corner_ne")
        half_width = side_pos[1] - side_size[1]
        half_length = end_pos[0] - end_size[0]
        half_goal = post_pos[1] - post_size[1]
        return cls(
            length_m=float(2 * half_length),
            width_m=float(2 * half_width),
            wall_height_m=float(2 * side_size[2]),
            wall_thickness_m=float(2 * side_size[1]),
            corner_leg_m=float(corner_size[0] * np.sqrt(2)),
            goal_width_m=float(2 * half_goal),
            goal_depth_m=float(back_pos[0] - back_size[0] - half_length),
            ball_radius_m=float(model.geom("ball").size[0]),
        )


def other_team(team: Team) -> Team:
    return "opponent" if team == "ally" else "ally"


#: The default geometry, equal to ``models/field.xml``.
FIELD = FieldGeometry()


def kickoff_positions(n_per_team: int, kicking_team: Team,
                      geometry: FieldGeometry = FIELD) -> dict[Team, np.ndarray]:
    """Kickoff formation: poses (n, 3) per team (x, y, heading) in the field frame.

    Every robot stands in its own half facing the goal it attacks. The kicking team's
    first robot waits just behind the ball on the centre spot; the others take a
    defender's and a winger's spot.
    """
    # (x, y) in metres for the ally side (x < 0); the ally team attacks +x. The kicker
    # touches the ball on the centre spot; the receiving team stays 0.25 m off it.
    kicker = [(-0.09, 0.0), (-0.50, 0.0), (-0.25, 0.30)]
    receiver = [(-0.25, 0.0), (-0.60, 0.0), (-0.35, -0.30)]
    poses: dict[Team, np.ndarray] = {}
    for team in TEAMS:
        spots = kicker if team == kicking_team else receiver
        p = np.array(spots[:n_per_team], dtype=float)
        p[:, 0] *= geometry.half_length / FIELD.half_length
        heading = np.zeros((len(p), 1))
        pose = np.hstack([p, heading])
        if team == "opponent":  # the opponent's formation is the ally's turned 180 degrees
            pose[:, :2] *= -1.0
            pose[:, 2] = np.pi
        poses[team] = pose
    return poses
